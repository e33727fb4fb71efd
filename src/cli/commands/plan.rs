//! `skidlab plan`: what an experiment file will run, and what it will cost.

use super::super::export::{check_parquet_out, emit};
use super::super::prelude::*;

pub(crate) fn plan(a: PlanArgs, reg: &Registry) -> Result<()> {
    check_parquet_out(a.format, a.out.as_deref())?;
    let plan = load_plan(a.file.as_deref(), reg)?;
    let threads = resolve_threads(a.threads)?.unwrap_or_else(logical_cpus);
    let r = crate::ops::plan::plan(&plan, threads, a.list);
    emit(&r, a.format, a.out.as_deref(), "plan")?;
    if r.estimate_bytes > WARN_BYTES {
        errln!(
            "warning: this sweep writes about {} (rows, parts and {} trace(s)); check the disk, or trace fewer runs",
            human_bytes(r.estimate_bytes),
            plan.traces.len()
        );
    }
    Ok(())
}

/// Above this many bytes, `plan` warns.
const WARN_BYTES: f64 = 10e9;
