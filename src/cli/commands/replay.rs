//! `skidlab replay`: re-simulate one stored run and compare it with its row.

use super::super::prelude::*;
use crate::analysis::plot::figures;
use anyhow::{Context, Result};

/// A replayed run differs from its stored row (exit code 1).
#[derive(Debug, thiserror::Error)]
#[error("run {run_id}: {n} column(s) differ from the stored row: {names} (another skidlab version or a changed model?)")]
pub struct ReplayMismatch {
    run_id: u64,
    n: usize,
    names: String,
}

pub(crate) fn replay(a: ReplayArgs, reg: &Registry) -> Result<()> {
    use crate::exec::replay::{self, ReplayError};
    let format = if a.json { FormatArg::Json } else { a.format };
    let want_trace = a.trace.is_some() || a.figures.plots.is_some();
    if let Some(dir) = &a.figures.plots {
        crate::store::sink::refuse_dir_inside_sweep(dir)
            .map_err(|e| UsageError(format!("--plots: {e}")))?;
    }
    if a.no_stop && !want_trace {
        return Err(UsageError(
            "--no-stop: changes what is traced and drawn; give --trace FILE or --plots DIR".into(),
        )
        .into());
    }
    let r = replay::replay(&a.dir, a.run_id, want_trace, reg).map_err(|e| match e {
        ReplayError::NotASweep(..) | ReplayError::OutOfRange { .. } => {
            anyhow::Error::new(UsageError(e.to_string()))
        }
        other => anyhow::Error::new(other),
    })?;
    match (&r.trace, a.no_stop) {
        (Some(_), true) => match r.past_failure() {
            Some(past) => {
                let (m, t) = past?;
                if let Some(at) = r.record.metrics.failure_time_s {
                    errln!(
                        "--no-stop: the trace goes on past the failure at {} s to {} s (final error {} m); the columns below are the stored run's",
                        crate::text::Num(at),
                        crate::text::Num(m.simulated_s),
                        crate::text::Num(m.final_error)
                    );
                }
                write_trace_outputs(&a, &r, &t)?;
            }
            None => write_trace_outputs(&a, &r, r.trace.as_ref().expect("traced"))?,
        },
        (Some(t), false) => write_trace_outputs(&a, &r, t)?,
        (None, _) => {}
    }
    emit(
        &crate::ops::simulate::ReplayResult::of(&r),
        format,
        None,
        "replay",
    )?;
    let bad = r.mismatches();
    if !bad.is_empty() {
        return Err(ReplayMismatch {
            run_id: r.run_id,
            n: bad.len(),
            names: bad
                .iter()
                .map(|c| c.column.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }
        .into());
    }
    Ok(())
}

/// `--trace FILE` and `--plots DIR` of the replayed run.
fn write_trace_outputs(
    a: &ReplayArgs,
    r: &crate::exec::replay::Replay,
    t: &crate::sim::Trace,
) -> Result<()> {
    let cfg = &r.record.spec.config;
    if let Some(path) = &a.trace {
        let info = crate::store::trace_file::TraceInfo {
            run_id: Some(r.run_id),
            plant: cfg.plant_model,
        };
        write_trace_file(path, &t.samples, info)?;
    }
    if let Some(dir) = &a.figures.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        figures::paper_figures(
            dir,
            &crate::store::layout::trace_file_stem(r.run_id),
            &figures::TraceContext::of(cfg, Some(r.run_id), r.record.metrics.failure_time_s)
                .with_axis_values(&r.record.spec.axis_values),
            &t.samples,
            &scale(a.figures.dpi)?,
        )?;
    }
    Ok(())
}
