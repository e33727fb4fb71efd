//! `skidlab summarize`: tables, boundaries and figures of one or more sweep directories (see
//! [`crate::ops::summarize`]).

use super::super::export::{check_parquet_out, emit};
use super::super::prelude::*;
use crate::ops::{figures, summarize as op, view};
use anyhow::{Context, Result};

pub(crate) fn summarize(mut a: SummarizeArgs, reg: &Registry) -> Result<()> {
    a.dirs = super::search::dedupe_searches(&a.dirs, a.view.dedupe)?;
    if super::search::summarize(&a, reg)? {
        return Ok(());
    }
    // Flags checked before anything is written (a bad --dpi used to fail after --out).
    if let Some(dir) = &a.figures.plots {
        scale(a.figures.dpi)?;
        crate::store::sink::refuse_dir_inside_sweep(dir)
            .map_err(|e| UsageError(format!("--plots: {e}")))?;
    }
    let mut set = open_set(&a.dirs, a.view.dedupe)?;
    let r = view::resolve(&a.view.view(), &set, reg)?;
    check_parquet_out(a.output.format, a.output.out.as_deref())?;
    let c = verified(&mut set)?;
    for p in c.problems() {
        errln!("warning: {p}");
    }
    let s = op::summarize(&set, &r, reg)?;
    if let Some(p) = s.adaptive.as_ref().map(|a| &a.progress).filter(|p| !p.done) {
        errln!(
            "warning: {}: {}; every table is provisional: cells marked open will get more runs",
            set.dirs[0].display(),
            p.describe()
        );
    }
    emit(&s, a.output.format, a.output.out.as_deref(), "summarize")?;
    if let Some(dir) = &a.figures.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        if set.part_files()?.is_empty() {
            errln!("note: no sweep figures: the sweep has no rows yet");
        }
        let written = figures::write_figures(dir, &set, &r, reg, &scale(a.figures.dpi)?)?;
        errln!(
            "{} figure files written to {}",
            written.len(),
            dir.display()
        );
    }
    Ok(())
}
