//! What several commands share: opening sweep sets, loading plans, resolving flags (shard,
//! threads, robot, dpi), preparing a run. Errors and exit codes are in `error.rs`, writing to
//! standard output in `output.rs`; a command file takes all of them from `prelude.rs`.

use super::args::*;
use super::error::UsageError;
use super::output::{errln, write_out};
use crate::experiment::Plan;
use crate::model::RobotParams;
use crate::registry::Registry;
use crate::sim::{self, RunConfig};
use crate::store::sweep_set::SweepSet;
use crate::store::Shard;
use anyhow::Result;
use std::path::Path;

/// The sweep set of `dirs` (a set of different sweeps is a usage error, see [`ErrorKind`]),
/// keeping one copy of runs held twice if `dedupe`.
pub(crate) fn open_set(dirs: &[std::path::PathBuf], dedupe: bool) -> Result<SweepSet> {
    Ok(SweepSet::open(dirs)?.dedupe(dedupe))
}

/// Verify every part in full: only parts that pass are summarised, and a corrupt one is an
/// error (each named once).
pub(crate) fn verified(set: &mut SweepSet) -> Result<crate::store::sweep_set::Completeness> {
    let c = set.verify(crate::store::integrity::Verify::Full)?;
    if c.is_corrupt() {
        for (f, why) in &c.bad_parts {
            errln!("error: {}: {why}", f.display());
        }
        return Err(CorruptParts(c.bad_parts.len()).into());
    }
    if c.is_over_complete() {
        return Err(UsageError(c.problems().remove(0)).into());
    }
    for note in c.notes() {
        errln!("note: {note}");
    }
    Ok(c)
}

/// Some part files failed verification (exit code 1: corrupt output).
#[derive(Debug, thiserror::Error)]
#[error("{0} part or trace file(s) failed verification (corrupt, foreign or not skidlab's; see above): `skidlab run … --resume` moves them aside into _corrupt/ and redoes their runs or traces")]
pub(crate) struct CorruptParts(pub(crate) usize);

/// Read and validate an experiment file (or the built-in default).
pub(crate) fn load_plan(file: Option<&Path>, reg: &Registry) -> Result<Plan> {
    match file {
        None => Ok(Plan::builtin_default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| {
                UsageError(format!(
                    "{}: cannot read the experiment file: {e}",
                    p.display()
                ))
            })?;
            Plan::from_toml_with(&text, &p.display().to_string(), reg)
                .map_err(|e| UsageError(e.to_string()).into())
        }
    }
}

/// `--shard K/N`, or `--shard slurm` from the job-array environment.
pub(crate) fn resolve_shard(arg: Option<&str>) -> Result<Shard> {
    let Some(s) = arg else { return Ok(Shard::ALL) };
    if s != "slurm" {
        return Shard::parse(s).map_err(|e| UsageError(format!("--shard: {e}")).into());
    }
    let var = |k: &str| -> Result<u64> {
        let v = std::env::var(k).map_err(|_| {
            UsageError(format!(
                "--shard slurm: {k} is not set (is this a Slurm job array task?)"
            ))
        })?;
        v.trim().parse::<u64>().map_err(|_| {
            UsageError(format!("--shard slurm: {k} = '{v}' is not a whole number")).into()
        })
    };
    let id = var("SLURM_ARRAY_TASK_ID")?;
    let min = std::env::var("SLURM_ARRAY_TASK_MIN")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .unwrap_or(0);
    let count = var("SLURM_ARRAY_TASK_COUNT")?;
    Shard::of_array_task(id, min, count).map_err(|e| {
        let advice = match e {
            crate::store::ShardError::BelowArray { .. } => {
                "SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN".to_string()
            }
            _ => format!(
                "use a contiguous array such as --array=0-{}",
                count.saturating_sub(1)
            ),
        };
        UsageError(format!("--shard slurm: {e} ({advice})")).into()
    })
}

/// The most threads any pool gets, whatever `SKIDLAB_MAX_THREADS` says: rayon's idle workers
/// look for work in every other worker's queue, so waking a pool costs the square of its size
/// (rayon-rs/rayon#394). Measured on 2 cores for a 4-run sweep: 250 threads 0.11 s, 500
/// 0.28 s, 1 000 0.83 s, 2 000 4.0 s, 5 000 still starting after a minute.
pub(crate) const THREADS_CEILING: usize = 1024;

/// The most worker threads `--threads` may ask for, and where the bound comes from: 4 × the
/// logical CPUs, or `SKIDLAB_MAX_THREADS` where set, up to [`THREADS_CEILING`]
/// (oversubscription past that only thrashes the machine: `--threads 100000` once brought one
/// to a load average of 3 000).
pub(crate) fn max_threads() -> Result<(usize, String)> {
    match std::env::var("SKIDLAB_MAX_THREADS") {
        Err(std::env::VarError::NotPresent) => Ok((
            4 * logical_cpus(),
            format!(
                "4 × the {} logical CPUs here; set SKIDLAB_MAX_THREADS to raise it",
                logical_cpus()
            ),
        )),
        // Set but not a positive whole number: say so, rather than use the default silently.
        Ok(v) if v.trim().parse::<usize>().is_ok_and(|n| n > THREADS_CEILING) => {
            Err(UsageError(format!(
                "SKIDLAB_MAX_THREADS: {} is more than {THREADS_CEILING}, the most threads skidlab starts (a pool's start-up grows with the square of its size); set it to {THREADS_CEILING} or less",
                v.trim()
            ))
            .into())
        }
        Ok(v) if v.trim().parse::<usize>().is_ok_and(|n| n > 0) => Ok((
            v.trim().parse().expect("checked"),
            "set by SKIDLAB_MAX_THREADS".into(),
        )),
        Ok(v) => Err(UsageError(format!(
            "SKIDLAB_MAX_THREADS: needs a whole number ≥ 1, got {v:?}; unset it for the default (4 × the logical CPUs)"
        ))
        .into()),
        Err(std::env::VarError::NotUnicode(v)) => Err(UsageError(format!(
            "SKIDLAB_MAX_THREADS: needs a whole number ≥ 1, got {v:?}"
        ))
        .into()),
    }
}

pub(crate) fn logical_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// `--threads N`, checked: at least 1, at most [`max_threads`].
pub(crate) fn resolve_threads(arg: Option<usize>) -> Result<Option<usize>> {
    let (max, why) = max_threads()?;
    match arg {
        Some(0) => Err(UsageError("--threads: needs at least 1".into()).into()),
        Some(n) if n > max => Err(UsageError(format!(
            "--threads: {n} is more than {max}, the bound ({why})"
        ))
        .into()),
        other => Ok(other),
    }
}

pub(crate) use crate::text::{human_bytes, human_duration};

/// `--confidence`: a level in (0, 1).
pub(crate) fn check_confidence(c: f64) -> Result<()> {
    if c > 0.0 && c < 1.0 {
        return Ok(());
    }
    Err(UsageError(format!(
        "--confidence: needs a level in (0, 1), e.g. 0.95; got {}",
        crate::text::Num(c)
    ))
    .into())
}

pub(crate) fn robot(r: RobotArg) -> RobotParams {
    match r {
        RobotArg::Default => RobotParams::atrv2(),
        RobotArg::Alternative => RobotParams::atrv2_alternative(),
    }
}

/// The command-line flag that sets a run parameter, for error messages.
pub(crate) fn flag_for(param: &str) -> &'static str {
    match param {
        p if p.starts_with("sampling.hold_s") => "--hold",
        p if p.starts_with("sampling.delay_s") => "--delay",
        p if p.starts_with("sampling.step_s") => "--step",
        p if p.starts_with("sampling.noise_sigma") => "--noise",
        p if p.starts_with("metrics.horizon_s") => "--horizon",
        p if p.starts_with("metrics.t_skip_s") => "--t-skip",
        p if p.ends_with("torque_limit_nm") => "--torque-limit",
        p if p.contains("friction_law") => "--friction",
        p if p.starts_with("reference") => "--reference",
        _ => "a parameter",
    }
}

pub(crate) fn prepare_cli(cfg: &RunConfig) -> Result<sim::PreparedRun> {
    cfg.prepare().map_err(|e| {
        UsageError(format!(
            "invalid value for {}: {} ({})",
            flag_for(&e.param),
            e.message,
            e.param
        ))
        .into()
    })
}

/// `--trace FILE`: the time series in the format its extension names (an unknown extension is
/// a usage error).
pub(crate) fn write_trace_file(
    path: &Path,
    samples: &[crate::sim::TraceSample],
    info: crate::store::trace_file::TraceInfo,
) -> Result<()> {
    use crate::store::trace_file::{encode_trace, TraceFileError};
    let bytes = encode_trace(path, samples, info).map_err(|e| match e {
        TraceFileError::UnknownFormat { .. } => {
            anyhow::Error::new(UsageError(format!("--trace: {e}")))
        }
        other => anyhow::Error::new(other).context("writing --trace"),
    })?;
    write_out(path, &bytes, "--trace")
}

/// `--dpi`, checked: the figures' scale.
pub(crate) fn scale(dpi: f64) -> anyhow::Result<crate::analysis::plot::style::Scale> {
    if !(dpi.is_finite() && (50.0..=1200.0).contains(&dpi)) {
        return Err(UsageError(format!(
            "--dpi: needs dots per inch between 50 and 1200 (150 for screens, 300 for print), got {dpi}"
        ))
        .into());
    }
    Ok(crate::analysis::plot::style::Scale { dpi })
}
