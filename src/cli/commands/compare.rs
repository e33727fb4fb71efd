//! `skidlab compare A B`: two sweeps cell by cell (see [`crate::analysis::compare`]).

use super::super::export::{check_parquet_out, emit};
use super::super::prelude::*;

pub(crate) fn compare(a: CompareArgs) -> Result<()> {
    check_parquet_out(a.output.format, a.output.out.as_deref())?;
    check_confidence(a.confidence)?;
    let mut sa = open_set(std::slice::from_ref(&a.a), false)?;
    let mut sb = open_set(std::slice::from_ref(&a.b), false)?;
    for set in [&mut sa, &mut sb] {
        let c = verified(set)?;
        for p in c.problems() {
            errln!("warning: {p}");
        }
    }
    let r = crate::ops::compare::compare((&a.a, &sa), (&a.b, &sb), &a.by, a.confidence)?;
    emit(&r, a.output.format, a.output.out.as_deref(), "compare")?;
    if let Some(dir) = &a.figures.plots {
        plot(dir, r.cells, &a)?;
    }
    Ok(())
}

/// `--plots DIR`: the differences as a forest plot.
fn plot(
    dir: &std::path::Path,
    rows: Vec<crate::analysis::compare::CompareRow>,
    a: &CompareArgs,
) -> Result<()> {
    use crate::analysis::plot::compare::{CompareForest, MAX_ROWS};
    let sc = scale(a.figures.dpi)?;
    if rows.len() > MAX_ROWS {
        return Err(UsageError(format!(
            "--plots: {} cells, more than the {MAX_ROWS} one figure shows (a row each); group by fewer columns with --by",
            rows.len()
        ))
        .into());
    }
    crate::store::sink::refuse_inside_sweep(&dir.join("x"))
        .map_err(|e| UsageError(format!("--plots: {e}")))?;
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("creating --plots directory {}: {e}", dir.display()))?;
    let fig = CompareForest {
        rows,
        confidence: a.confidence,
        a: a.a.display().to_string(),
        b: a.b.display().to_string(),
    };
    let written = crate::analysis::plot::figure::save_png_and_svg(&dir.join("compare"), &fig, &sc)?;
    errln!(
        "{} figure files written to {}",
        written.len(),
        dir.display()
    );
    Ok(())
}
