//! `skidlab sensitivity`: Sobol' indices of a `[sensitivity]` sweep.

use super::super::export::{check_parquet_out, emit};
use super::super::prelude::*;
use crate::analysis::sensitivity::Options;

pub(crate) fn sensitivity(a: SensitivityArgs, reg: &Registry) -> Result<()> {
    check_parquet_out(a.output.format, a.output.out.as_deref())?;
    check_confidence(a.confidence)?;
    if (1..100).contains(&a.resamples) {
        return Err(UsageError(format!(
            "--resamples: 0 (no intervals) or at least 100 (a percentile interval of fewer resamples can exclude its own estimate); got {}",
            a.resamples
        ))
        .into());
    }
    if a.resamples > 100_000 {
        return Err(UsageError(format!(
            "--resamples: at most 100000 (1000 give intervals to about ±0.01); got {}",
            a.resamples
        ))
        .into());
    }
    // --plots checked before anything is printed, naming the directory given (S18).
    if let Some(dir) = a.figures.plots.as_ref().filter(|_| !a.given_data) {
        scale(a.figures.dpi)?;
        crate::store::sink::refuse_dir_inside_sweep(dir)
            .map_err(|e| UsageError(format!("--plots: {e}")))?;
    }
    let mut set = open_set(&a.dirs, a.dedupe)?;
    let c = verified(&mut set)?;
    for p in c.problems() {
        errln!("warning: {p}");
    }
    let opts = Options {
        resamples: a.resamples,
        confidence: a.confidence,
    };
    if a.given_data {
        return given_data(&a, &set, reg, opts);
    }
    let r = crate::ops::sensitivity::sensitivity(&set, reg, opts).map_err(usage_if_input)?;
    emit(&r, a.output.format, a.output.out.as_deref(), "sensitivity")?;
    if let Some(dir) = &a.figures.plots {
        let sc = scale(a.figures.dpi)?;
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("creating --plots directory {}: {e}", dir.display()))?;
        let figs = crate::analysis::plot::sobol::SobolBars::all(
            &r.cells,
            a.confidence,
            crate::analysis::plot::sobol::MAX_FIGURES,
        );
        for (stem, fig) in &figs {
            crate::analysis::plot::figure::save_png_and_svg(&dir.join(stem), fig, &sc)?;
        }
        errln!("{} figures written to {}", 2 * figs.len(), dir.display());
    }
    Ok(())
}

/// The sweep is not one the estimator can use (a usage error), or reading it failed.
fn usage_if_input(e: crate::ops::sensitivity::SensitivityOpError) -> anyhow::Error {
    use crate::analysis::sensitivity::SensitivityError as E;
    match e {
        crate::ops::sensitivity::SensitivityOpError::Estimate(
            E::NotADesign | E::NoRandomAxes | E::NotDrawn(_) | E::IsADesign,
        ) => anyhow::Error::new(UsageError(e.to_string())),
        other => anyhow::Error::new(other),
    }
}

/// `--given-data`: first-order indices of the random axes from the rows as they are.
fn given_data(
    a: &SensitivityArgs,
    set: &crate::store::sweep_set::SweepSet,
    reg: &Registry,
    opts: Options,
) -> Result<()> {
    if a.figures.plots.is_some() {
        return Err(UsageError(
            "--plots: the bar figures show first- and total-order indices of a [sensitivity] design; with --given-data use --format json or csv and plot the first-order column"
                .into(),
        )
        .into());
    }
    let r = crate::ops::sensitivity::given_data(set, reg, opts).map_err(usage_if_input)?;
    emit(&r, a.output.format, a.output.out.as_deref(), "sensitivity")
}
