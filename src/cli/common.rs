//! What several commands share: error kinds and exit codes, resolving flags (shard, threads,
//! formats), loading plans, and number formatting.

use super::args::*;
use crate::experiment::Plan;
use crate::model::RobotParams;
use crate::registry::Registry;
use crate::sim::{self, RunConfig};
use crate::store::sweep_set::{SweepSet, SweepSetError};
use crate::store::Shard;
use anyhow::Result;
use std::path::Path;

/// Write `text` to standard output, flushed: a full device or a closed descriptor is an
/// error naming standard output (exit code 1), never a panic.
pub(crate) fn write_stdout(text: &str) -> Result<()> {
    write_stdout_bytes(text.as_bytes())
}

/// [`write_stdout`] for bytes (a Parquet table sent to `--out -`).
fn write_stdout_bytes(bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    match o.write_all(bytes).and_then(|()| o.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => die_of_sigpipe(),
        r => r.map_err(|e| anyhow::Error::new(e).context("writing to standard output")),
    }
}

/// Standard output's reader has gone (`skidlab summarize … | head`): end quietly, by SIGPIPE,
/// as Unix tools do. Only here: SIGPIPE stays ignored otherwise, so that a sweep whose stderr
/// pipe closes keeps running ([`errln`]). Nothing is lost: a command prints after its files
/// are written.
fn die_of_sigpipe() -> ! {
    #[cfg(unix)]
    // SAFETY: restoring SIGPIPE's default disposition and raising it ends the process at once;
    // no other thread's state is read or written.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        libc::raise(libc::SIGPIPE);
    }
    std::process::exit(141)
}

/// Write a file the user named with `flag` (`--out`, `--trace`): `-` is standard output; a
/// regular or new file is replaced atomically, a device or FIFO written through, and a path
/// inside a sweep's own files refused (a usage error). See [`crate::store::sink::write_user_file`].
pub(crate) fn write_out(path: &Path, bytes: &[u8], flag: &str) -> Result<()> {
    use crate::store::sink::{write_user_file, SinkError};
    if path.as_os_str() == "-" {
        return write_stdout_bytes(bytes);
    }
    write_user_file(path, bytes).map_err(|e| match e {
        SinkError::Refused { .. } => UsageError(format!("{flag}: {e}")).into(),
        other => anyhow::Error::new(other).context(format!("writing {flag} {}", path.display())),
    })
}

/// `print!` that returns an error instead of panicking (see [`write_stdout`]).
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::common::write_stdout(&format!($($t)*)) };
}

/// `println!` that returns an error instead of panicking (see [`write_stdout`]).
macro_rules! outln {
    () => { $crate::cli::common::write_stdout("\n") };
    ($($t:tt)*) => { $crate::cli::common::write_stdout(&format!("{}\n", format_args!($($t)*))) };
}
/// `eprintln!` that never panics nor stops the work: a closed or full standard error drops the
/// line (a sweep whose log pipe has gone keeps running; its rows are what matters).
macro_rules! errln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}
pub(crate) use {errln, out, outln};

/// Invalid input from the user (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// A signal stopped a sweep before its end: what is on disk and the command that finishes it
/// (printed as it is, not as an error), and the exit code, 128 + the signal.
#[derive(Debug, thiserror::Error)]
#[error("{hint}")]
pub struct Interrupted {
    pub hint: String,
    pub code: i32,
}

/// What kind of failure an error is: the one table from errors to exit codes (see [`Cli`]'s
/// documentation for the codes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ErrorKind {
    /// A run-time failure: I/O, corrupt output (1).
    Failure,
    /// Invalid input: a flag, an experiment file, an output directory in use (2).
    Usage,
    /// `check` found the sweep incomplete (3).
    Incomplete,
    /// Stopped by a signal (128 + the signal).
    Interrupted(i32),
}

impl ErrorKind {
    /// The kind of `e`, from the first cause in its chain that has one.
    pub(crate) fn of(e: &anyhow::Error) -> ErrorKind {
        for c in e.chain() {
            if let Some(i) = c.downcast_ref::<Interrupted>() {
                return ErrorKind::Interrupted(i.code);
            }
            if c.is::<Incomplete>() {
                return ErrorKind::Incomplete;
            }
            if c.is::<UsageError>() {
                return ErrorKind::Usage;
            }
            // Library errors that are the user's input (a directory in use, sweeps that do
            // not belong together), wherever in the chain they are.
            let set_error = c.downcast_ref::<SweepSetError>().or_else(|| {
                match c.downcast_ref::<crate::ops::check::CheckError>() {
                    Some(crate::ops::check::CheckError::Set(e)) => Some(e),
                    _ => None,
                }
            });
            if let Some(e) = set_error {
                if matches!(
                    e,
                    SweepSetError::Different(_)
                        | SweepSetError::ShardCounts(_)
                        | SweepSetError::NotASweep(..)
                ) {
                    return ErrorKind::Usage;
                }
            }
            if c.downcast_ref::<crate::ops::OpError>()
                .is_some_and(|e| e.is_usage())
            {
                return ErrorKind::Usage;
            }
            if c.downcast_ref::<crate::exec::search::SearchError>()
                .is_some_and(|e| e.is_usage())
            {
                return ErrorKind::Usage;
            }
            if c.downcast_ref::<crate::exec::RunnerError>()
                .is_some_and(|e| e.is_usage())
                || c.downcast_ref::<crate::exec::adaptive::AdaptiveError>()
                    .is_some_and(|e| e.is_usage())
            {
                return ErrorKind::Usage;
            }
        }
        ErrorKind::Failure
    }

    /// The process's exit code.
    pub(crate) fn exit_code(self) -> u8 {
        match self {
            ErrorKind::Failure => 1,
            ErrorKind::Usage => 2,
            ErrorKind::Incomplete => 3,
            ErrorKind::Interrupted(code) => u8::try_from(code).unwrap_or(1),
        }
    }
}

/// `check` found the sweep incomplete (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("the sweep is incomplete")]
pub struct Incomplete;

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
    if id < min {
        return Err(UsageError(format!(
            "--shard slurm: SLURM_ARRAY_TASK_ID = {id} is below SLURM_ARRAY_TASK_MIN = {min}"
        ))
        .into());
    }
    Shard::new(id - min + 1, count).map_err(|e| {
        UsageError(format!(
            "--shard slurm: {e} (use a contiguous array such as --array=0-{})",
            count.saturating_sub(1)
        ))
        .into()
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
