//! Running a plan: rayon fan-out over runs, deterministic shards, Parquet part files written as
//! the sweep goes (bounded memory), manifests, resume and clean interruption.
//!
//! A shard `K/N` owns the run ids `r = q·N + p` with `(p + q) mod N = K − 1` (a diagonal, Latin-
//! square assignment: each block of N consecutive ids gives one run to every shard, and which
//! position it takes rotates, so shards get both controllers and every grid region evenly even
//! when N is a multiple of the number of controllers). Its runs are cut, in id order, into
//! chunks of `chunk_runs`; chunk `c` becomes the part file `runs/part-sKKKKofNNNN-cCCCCCC.parquet`
//! once all its runs are done. A part file exists only complete (atomic rename, its hash in the
//! ledger first), and `--resume` keeps exactly the parts that pass [`integrity::verify_part`]
//! and redoes the rest: every run ends up exactly once. A run's numbers depend only on the plan
//! and its run id, never on threads, chunks or shards.

pub mod adaptive;
pub mod record;
pub mod replay;

use crate::experiment::{Plan, RunSpec};
use crate::sim;
use crate::store::integrity::{self, FileLock, LedgerEntry, LockAttempt, PartIdentity, Verify};
use crate::store::manifest::{self, now_unix_s, Manifest, ManifestError, ShardName};
use crate::store::sink::{self, SinkError};
pub use crate::store::Shard;
use rayon::prelude::*;
use record::RunRecord;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    pub out_dir: PathBuf,
    pub shard: Shard,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// Finish an interrupted sweep in `out_dir` (or start it if there is none).
    pub resume: bool,
    /// Runs per part file (ignored on resume: the manifest's value is kept).
    pub chunk_runs: u64,
    /// Extra run ids to trace (besides the plan's `traces`).
    pub traces: Vec<u64>,
    /// In an adaptive sweep: the round to run, whose planned runs replace the plan's ids.
    pub round: Option<crate::adaptive::RoundPlan>,
}

impl SweepOptions {
    /// Defaults: whole sweep, all cores, 2048 runs per part.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        SweepOptions {
            out_dir: out_dir.into(),
            shard: Shard::ALL,
            threads: None,
            resume: false,
            chunk_runs: 2048,
            traces: vec![],
            round: None,
        }
    }

    /// The name of the shard these options run.
    pub fn shard_name(&self) -> ShardName {
        ShardName {
            round: self.round.as_ref().map(|r| r.round),
            index: self.shard.index,
            count: self.shard.count,
        }
    }

    /// Runs of the sweep (or of the round) these options run, before sharding.
    pub fn total_runs(&self, plan: &Plan) -> u64 {
        self.round
            .as_ref()
            .map_or_else(|| plan.total_runs(), |r| r.runs())
    }
}

/// What a shard holds when its runs start.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StartInfo {
    /// Runs in this shard.
    pub shard_runs: u64,
    /// Runs already on disk (resume), verified.
    pub already_done: u64,
    /// Failed runs among those, per controller (every controller of the plan, in its order).
    pub failed_on_disk: Vec<(String, u64)>,
}

/// Progress callbacks, all optional with no-op defaults (argmin's observers are the model).
/// `on_run` is called from worker threads, `on_part` from the writer thread.
pub trait SweepObserver: Sync {
    /// Before the first run.
    fn on_start(&self, _info: &StartInfo) {}
    /// After each run simulated now.
    fn on_run(&self, _controller: &str, _failed: bool) {}
    /// After part `chunk` (of `rows` runs) is on disk.
    fn on_part(&self, _chunk: u64, _rows: u64) {}
    /// After a round of an adaptive sweep ran (or was stopped), with its report: once per round
    /// of [`adaptive::run_adaptive`], after that round's `on_start`, `on_run`s and `on_part`s.
    fn on_round(&self, _round: &crate::adaptive::RoundPlan, _report: &SweepReport) {}
}

/// The no-op observer.
#[derive(Debug)]
pub struct Quiet;
impl SweepObserver for Quiet {}

/// Errors that stop a sweep (a failing run never does).
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    #[error("{dir} already holds shard {shard} of experiment \"{name}\" ({status}); pass --resume to finish it, or choose another --out")]
    Exists {
        dir: PathBuf,
        shard: String,
        name: String,
        status: String,
    },
    #[error("{dir} holds results of a different experiment (\"{name}\", hash {found}; this one is {expected}); choose another --out")]
    Mismatch {
        dir: PathBuf,
        name: String,
        found: String,
        expected: String,
    },
    #[error("{dir} holds a sweep split into {found} shard(s) ({example}); one directory holds one shard count: run with --shard K/{found} (K = 1..{found}), or choose another --out")]
    ShardCount {
        dir: PathBuf,
        found: u64,
        example: String,
    },
    #[error("{dir} holds part files that no manifest accounts for (e.g. {example}); they may be another sweep's rows and are never adopted: move them away, or choose another --out")]
    Orphans { dir: PathBuf, example: String },
    #[error("{path}: the manifest's `{field}` is {found}, but the experiment and --shard give {expected}; the manifest does not describe this sweep (nothing was changed): restore it, or choose another --out")]
    ManifestDisagrees {
        path: PathBuf,
        field: &'static str,
        found: String,
        expected: String,
    },
    #[error("{path}: written by skidlab {found} (schema {schema}); this is skidlab {ours} (schema {ours_schema}), and one sweep's rows must come from one version: finish it with skidlab {found}, or start afresh in another --out (`check` and `summarize` still read it)")]
    Version {
        path: PathBuf,
        found: String,
        schema: u32,
        ours: String,
        ours_schema: u32,
    },
    #[error("{path} is held by {holder}: another skidlab is writing this shard; wait for it, or stop it first")]
    Locked { path: PathBuf, holder: String },
    /// An I/O failure on the output, naming what was being done.
    #[error("{what} {path}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Dataset(#[from] crate::store::dataset::DatasetError),
    #[error(transparent)]
    Trace(#[from] crate::store::trace_file::TraceFileError),
    #[error("building the rows of {path}")]
    Batch {
        path: PathBuf,
        source: arrow_schema::ArrowError,
    },
    #[error(transparent)]
    Sink(#[from] SinkError),
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    #[error("creating the thread pool: {0}")]
    Threads(String),
}

impl RunnerError {
    /// Whether the error is the user's to fix (an output directory that does not fit the
    /// command), as opposed to a failure while running.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            RunnerError::Exists { .. }
                | RunnerError::Mismatch { .. }
                | RunnerError::ShardCount { .. }
                | RunnerError::Orphans { .. }
                | RunnerError::ManifestDisagrees { .. }
                | RunnerError::Version { .. }
                | RunnerError::Locked { .. }
        )
    }
}

/// What a sweep did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepReport {
    pub shard_runs: u64,
    /// Runs found already on disk (resume).
    pub skipped: u64,
    /// Runs simulated now.
    pub simulated: u64,
    /// Failed runs among those simulated now.
    pub failed: u64,
    /// Whether the shard is complete.
    pub complete: bool,
    /// Stopped early by the interrupt flag.
    pub interrupted: bool,
    pub wall_s: f64,
    /// Per controller, over the runs simulated now: (name, runs, failures, mean RMS error of
    /// the runs that did not fail).
    pub by_controller: Vec<ControllerTally>,
    /// Parts that failed verification on resume and were moved aside (then redone): (from,
    /// to, why).
    pub moved_aside: Vec<(PathBuf, PathBuf, String)>,
}

/// Running totals for one controller.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControllerTally {
    pub controller: String,
    pub runs: u64,
    pub failures: u64,
    pub rms_sum: f64,
}

impl ControllerTally {
    /// An empty tally per controller of `plan`.
    pub fn for_plan(plan: &Plan) -> Vec<ControllerTally> {
        plan.controllers
            .iter()
            .map(|c| ControllerTally {
                controller: c.name().into(),
                ..Default::default()
            })
            .collect()
    }

    /// Mean RMS error of the runs that did not fail (NaN if none).
    pub fn mean_rms(&self) -> f64 {
        let ok = self.runs - self.failures;
        if ok == 0 {
            f64::NAN
        } else {
            self.rms_sum / ok as f64
        }
    }
}

pub use crate::store::layout::{part_path, shard_lock_path};

/// A fresh manifest for `plan`'s shard (of `round`, in an adaptive sweep).
pub fn new_manifest(
    plan: &Plan,
    shard: Shard,
    chunk_runs: u64,
    round: Option<&crate::adaptive::RoundPlan>,
) -> Manifest {
    let total = round.map_or_else(|| plan.total_runs(), |r| r.runs());
    let mut varied: Vec<String> = plan
        .grid
        .iter()
        .map(|g| g.axis)
        .chain(plan.random.iter().map(|r| r.axis))
        .map(|a| crate::columns::of_axis(a).to_string())
        .collect();
    varied.sort();
    varied.dedup();
    let grid: Vec<String> = plan
        .grid
        .iter()
        .map(|g| crate::columns::of_axis(g.axis).to_string())
        .collect();
    let now = now_unix_s();
    Manifest {
        format: manifest::FORMAT.into(),
        skidlab_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: crate::build_info::GIT_REVISION.map(String::from),
        rustc_version: crate::build_info::RUSTC_VERSION.map(String::from),
        target: crate::build_info::TARGET.map(String::from),
        simd: Some(crate::build_info::simd()),
        schema_version: record::SCHEMA_VERSION,
        experiment_name: plan.name.clone(),
        experiment_source: plan.source_name.clone(),
        experiment_hash: plan.hash.clone(),
        experiment_toml: plan.source.clone(),
        master_seed: plan.seed,
        total_runs: total,
        shard_index: shard.index,
        shard_count: shard.count,
        shard_runs: shard.runs(total),
        chunk_runs,
        varied_columns: varied,
        grid_columns: grid,
        controllers: plan
            .controllers
            .iter()
            .map(|c| c.name().to_string())
            .collect(),
        status: "running".into(),
        completed_runs: 0,
        started_unix_s: now,
        updated_unix_s: now,
        round: round.cloned(),
        adaptive: round
            .and(plan.adaptive.as_ref())
            .map(|d| d.settings.clone()),
        threads: None,
    }
}

/// Simulate one run of the plan on its own (the path traced runs take).
pub fn simulate_run(plan: &Plan, run_id: u64, trace: bool) -> (RunRecord, Option<sim::Trace>) {
    let t0 = Instant::now();
    let spec = plan.run_spec(run_id);
    let (metrics, tr) = match &spec.prepared {
        None => (invalid_metrics(), None),
        Some(prepared) if trace => {
            let (m, t) = sim::run_traced(prepared, spec.seed);
            (m, Some(t))
        }
        Some(prepared) => (sim::run(prepared, spec.seed), None),
    };
    let wall = t0.elapsed().as_secs_f64();
    (RunRecord::new(plan, spec, metrics, wall), tr)
}

/// Runs handed to one worker at a time: enough for full batches of each controller, few enough
/// that the workers finish a chunk together.
const RUNS_PER_TASK: usize = 32;

/// Simulate the runs `run_ids` of the plan, batching those that can share SIMD lanes
/// ([`sim::run_batch_timed`]); runs in `traced` go alone and bring their trace. Results are in
/// `run_ids`' order and do not depend on the batching. A batched run's wall time is its
/// batch's wall time divided by the runs in it.
pub fn simulate_runs(
    plan: &Plan,
    run_ids: &[u64],
    traced: &std::collections::BTreeSet<u64>,
) -> Vec<(RunRecord, Option<sim::Trace>)> {
    let specs: Vec<RunSpec> = run_ids.iter().map(|&id| plan.run_spec(id)).collect();
    let batched: Vec<usize> = (0..specs.len())
        .filter(|&i| specs[i].prepared.is_some() && !traced.contains(&specs[i].run_id))
        .collect();
    let jobs: Vec<(&sim::PreparedRun, u64)> = batched
        .iter()
        .map(|&i| (specs[i].prepared.as_ref().expect("filtered"), specs[i].seed))
        .collect();
    let mut by_index: Vec<Option<(sim::RunMetrics, f64)>> = vec![None; specs.len()];
    for (&i, m) in batched.iter().zip(sim::run_batch_timed(&jobs)) {
        by_index[i] = Some(m);
    }
    specs
        .into_iter()
        .zip(by_index)
        .map(|(spec, m)| match m {
            Some((m, wall)) => (RunRecord::new(plan, spec, m, wall), None),
            None => simulate_run(plan, spec.run_id, traced.contains(&spec.run_id)),
        })
        .collect()
}

fn invalid_metrics() -> sim::RunMetrics {
    sim::RunMetrics {
        rms_error: f64::NAN,
        max_error: f64::NAN,
        final_error: f64::NAN,
        failed: true,
        failure_reason: None,
        failure_time_s: None,
        peak_torque_nm: f64::NAN,
        mean_abs_torque_nm: f64::NAN,
        saturated_fraction: f64::NAN,
        icr_outside_fraction: f64::NAN,
        counters: [0; crate::control::MAX_COUNTERS],
        simulated_s: 0.0,
    }
}

/// Take the lock at `path`, or say who holds it.
fn lock(path: PathBuf) -> Result<FileLock, RunnerError> {
    FileLock::try_acquire(&path).map_err(|e| match e {
        LockAttempt::Held(h) => RunnerError::Locked { path, holder: h.0 },
        LockAttempt::Io(source) => RunnerError::Io {
            what: "cannot take the lock",
            path,
            source,
        },
    })
}

/// One sweep's rows come from one skidlab and one schema: refuse a manifest of another.
fn check_version(m: &Manifest, path: &Path) -> Result<(), RunnerError> {
    if m.schema_version == record::SCHEMA_VERSION && m.skidlab_version == env!("CARGO_PKG_VERSION")
    {
        return Ok(());
    }
    Err(RunnerError::Version {
        path: path.to_path_buf(),
        found: m.skidlab_version.clone(),
        schema: m.schema_version,
        ours: env!("CARGO_PKG_VERSION").into(),
        ours_schema: record::SCHEMA_VERSION,
    })
}

/// Check that manifest `m` describes `plan`'s shard `shard`, field by field (its version is
/// checked with every manifest's in [`open_output`]). A disagreement is an error naming the
/// field, never a reason to touch data.
fn check_manifest(
    m: &Manifest,
    path: &Path,
    plan: &Plan,
    opts: &SweepOptions,
) -> Result<(), RunnerError> {
    let (shard, total) = (opts.shard, opts.total_runs(plan));
    let checks: [(&'static str, u64, u64); 5] = [
        ("master_seed", m.master_seed, plan.seed),
        ("total_runs", m.total_runs, total),
        ("shard_index", m.shard_index, shard.index),
        ("shard_count", m.shard_count, shard.count),
        ("shard_runs", m.shard_runs, shard.runs(total)),
    ];
    for (field, found, expected) in checks {
        if found != expected {
            return Err(RunnerError::ManifestDisagrees {
                path: path.to_path_buf(),
                field,
                found: found.to_string(),
                expected: expected.to_string(),
            });
        }
    }
    if m.round != opts.round {
        return Err(RunnerError::ManifestDisagrees {
            path: path.to_path_buf(),
            field: "round",
            found: m.round.as_ref().map_or("none".into(), |r| {
                format!("round {} of {} runs", r.round, r.runs())
            }),
            expected: opts.round.as_ref().map_or("none".into(), |r| {
                format!("round {} of {} runs", r.round, r.runs())
            }),
        });
    }
    if m.chunk_runs == 0 {
        return Err(RunnerError::ManifestDisagrees {
            path: path.to_path_buf(),
            field: "chunk_runs",
            found: "0".into(),
            expected: "at least 1".into(),
        });
    }
    Ok(())
}

/// Check `dir` against `plan`, lock this shard, and return the manifest to continue with.
/// A directory holds one experiment at one shard count; part files no manifest accounts for
/// are refused, never adopted or overwritten.
fn open_output(plan: &Plan, opts: &SweepOptions) -> Result<(Manifest, FileLock), RunnerError> {
    let dir = &opts.out_dir;
    std::fs::create_dir_all(dir).map_err(|source| RunnerError::Io {
        what: "cannot create the output directory",
        path: dir.clone(),
        source,
    })?;
    let me = opts.shard_name();
    let shard_lock = lock(shard_lock_path(dir, &me))?;
    // Shards of one sweep may start together in one directory (a job array): deciding what
    // the directory holds and registering this shard's manifest happen under a directory lock,
    // so two different experiments cannot both find it empty.
    let dir_lock_path = crate::store::layout::dir_lock_path(dir);
    let dir_lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&dir_lock_path)
        .and_then(|f| f.lock().map(|()| f))
        .map_err(|source| RunnerError::Io {
            what: "cannot take the directory lock",
            path: dir_lock_path.clone(),
            source,
        })?;
    let mine = dir.join(me.manifest_file());
    let manifests = Manifest::read_all(dir)?;
    for (p, m) in &manifests {
        check_version(m, p)?;
        if m.experiment_hash != plan.hash {
            return Err(RunnerError::Mismatch {
                dir: dir.clone(),
                name: m.experiment_name.clone(),
                found: m.experiment_hash.clone(),
                expected: plan.hash.clone(),
            });
        }
    }
    // One shard count per round (rounds of an adaptive sweep may differ).
    if let Some((p, m)) = manifests
        .iter()
        .find(|(_, m)| m.shard_name().round == me.round && m.shard_count != opts.shard.count)
    {
        return Err(RunnerError::ShardCount {
            dir: dir.clone(),
            found: m.shard_count,
            example: p
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
        });
    }
    let registered: std::collections::BTreeSet<ShardName> =
        manifests.iter().map(|(_, m)| m.shard_name()).collect();
    let mine_registered = registered.contains(&me);
    for f in crate::store::dataset::part_files(dir)? {
        let name = f
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        // This version writes parts only into runs/: one directly in DIR is not its own.
        let in_runs = f.parent() == Some(dir.join(crate::store::dataset::RUNS_DIR).as_path());
        let known = in_runs
            && integrity::parse_part_name(&name)
                .is_some_and(|(name, _)| registered.contains(&name));
        if !known {
            return Err(RunnerError::Orphans {
                dir: dir.clone(),
                example: name,
            });
        }
    }
    let runs = dir.join(crate::store::dataset::RUNS_DIR);
    std::fs::create_dir_all(&runs).map_err(|source| RunnerError::Io {
        what: "cannot create the runs directory",
        path: runs.clone(),
        source,
    })?;
    let m = if mine_registered {
        let m = Manifest::read(&mine)?;
        if !opts.resume {
            return Err(RunnerError::Exists {
                dir: dir.clone(),
                shard: format!("{}/{}", m.shard_index, m.shard_count),
                name: m.experiment_name,
                status: m.status,
            });
        }
        check_manifest(&m, &mine, plan, opts)?;
        m
    } else {
        let m = new_manifest(
            plan,
            opts.shard,
            opts.chunk_runs.max(1),
            opts.round.as_ref(),
        );
        sink::write_bytes_atomic(
            &mine,
            &serde_json::to_vec_pretty(&m).expect("manifest serialises"),
        )?;
        m
    };
    drop(dir_lock);
    Ok((m, shard_lock))
}

/// A chunk already on disk.
struct DoneChunk {
    rows: u64,
    /// Failed runs in it, per controller.
    failed: Vec<(String, u64)>,
}

/// Failed runs in a part, per controller (for progress that covers the whole sweep on resume).
fn failures_by_controller(
    path: &Path,
) -> Result<Vec<(String, u64)>, crate::store::dataset::DatasetError> {
    use crate::store::dataset::{cell, for_each_batch, Cell};
    let mut out: Vec<(String, u64)> = vec![];
    for_each_batch(path, Some(&["controller", "failed"]), |b| {
        let (c, f) = (
            b.column_by_name("controller").expect("projected"),
            b.column_by_name("failed").expect("projected"),
        );
        for r in 0..b.num_rows() {
            if let (Cell::Str(name), Cell::Bool(true)) = (cell(c.as_ref(), r), cell(f.as_ref(), r))
            {
                match out.iter_mut().find(|(n, _)| *n == name) {
                    Some(t) => t.1 += 1,
                    None => out.push((name, 1)),
                }
            }
        }
        Ok(())
    })?;
    Ok(out)
}

/// The chunks of this shard already on disk and verified, with their rows. Start-up work is
/// proportional to the files present, not to the chunks planned: the directory is listed once.
/// Stale temporaries of this shard (from a killed writer; this process holds the shard's lock,
/// so no live writer owns them) are removed; parts that fail verification are moved aside into
/// `_corrupt/` and redone. Returns `None` if interrupted.
fn verified_chunks(
    dir: &Path,
    m: &Manifest,
    interrupt: &AtomicBool,
    moved: &mut Vec<(PathBuf, PathBuf, String)>,
) -> Result<Option<std::collections::BTreeMap<u64, DoneChunk>>, RunnerError> {
    let io = |source: std::io::Error| RunnerError::Io {
        what: "reading the shard's parts in",
        path: dir.to_path_buf(),
        source,
    };
    let me = m.shard_name();
    let (part_prefix, manifest_name) = (me.part_prefix(), me.manifest_file());
    let mut candidates = vec![];
    // Temporaries live in DIR (never in runs/, which readers open as a directory); parts in
    // DIR/runs.
    let runs = dir.join(crate::store::dataset::RUNS_DIR);
    for scan in [dir, runs.as_path()] {
        for (i, e) in std::fs::read_dir(scan).map_err(io)?.enumerate() {
            if i % 4096 == 0 && interrupt.load(Ordering::SeqCst) {
                return Ok(None);
            }
            let e = e.map_err(io)?;
            let name = e.file_name().to_string_lossy().into_owned();
            if sink::is_temp_for(&name, &part_prefix) || sink::is_temp_for(&name, &manifest_name) {
                let _ = std::fs::remove_file(e.path());
            } else if let Some((name, c)) = integrity::parse_part_name(&name) {
                if name == me && scan == runs {
                    candidates.push((c, e.path()));
                }
            }
        }
    }
    candidates.sort();
    let ledger = integrity::read_ledger(dir, &me).map_err(io)?;
    let mut done = std::collections::BTreeMap::new();
    for (c, path) in candidates {
        if interrupt.load(Ordering::SeqCst) {
            return Ok(None);
        }
        match integrity::verify_part(&path, m, c, &ledger, Verify::Full) {
            Ok(rows) => {
                let failed = failures_by_controller(&path)?;
                done.insert(c, DoneChunk { rows, failed });
            }
            Err(why) => {
                let to = integrity::move_aside(&path, dir).map_err(io)?;
                moved.push((path, to, why));
            }
        }
    }
    Ok(Some(done))
}

/// A simulated chunk on its way to disk.
struct Pending {
    chunk: u64,
    records: Vec<RunRecord>,
    traces: Vec<(u64, sim::PlantModel, sim::Trace)>,
}

/// The writer side of [`run_sweep`]: for each chunk, its traces, its part file, then the
/// manifest counting it. Returns the manifest and the runs completed (including `skipped`).
fn write_chunks(
    rx: std::sync::mpsc::Receiver<Pending>,
    counters: &[record::CounterColumn],
    mut manifest: Manifest,
    skipped: u64,
    dir: &Path,
    obs: &dyn SweepObserver,
) -> Result<(Manifest, u64), RunnerError> {
    let shard = manifest.shard_name();
    let manifest_path = dir.join(shard.manifest_file());
    let mut completed = skipped;
    for p in rx {
        for (id, plant, t) in &p.traces {
            let path = crate::store::layout::trace_path(dir, *id);
            let info = crate::store::trace_file::TraceInfo {
                run_id: Some(*id),
                plant: *plant,
            };
            crate::store::trace_file::write_trace(&path, &t.samples, info)?;
        }
        let batch =
            record::to_batch(counters, &p.records).map_err(|source| RunnerError::Batch {
                path: dir.to_path_buf(),
                source,
            })?;
        // Identity in the file; its hash in the ledger, synced before the file takes its name,
        // so that every part on disk has been recorded.
        let path = part_path(dir, &shard, p.chunk);
        let id = PartIdentity::expected(&manifest, p.chunk)
            .expect("the runner writes only its own chunks");
        debug_assert_eq!(id.rows, p.records.len() as u64);
        let kv = id.to_key_values(&manifest.experiment_toml, manifest.git_revision.as_deref());
        let tmp = sink::TempPart::write(&path, dir, &batch, kv)?;
        let entry = LedgerEntry {
            chunk: p.chunk,
            file: path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            sha256: tmp.sha256.clone(),
            bytes: tmp.bytes,
            rows: id.rows,
        };
        integrity::append_ledger(dir, &shard, &entry).map_err(|source| RunnerError::Io {
            what: "appending to the ledger",
            path: dir.join(shard.ledger_file()),
            source,
        })?;
        tmp.commit(&path)?;
        obs.on_part(p.chunk, id.rows);
        completed += p.records.len() as u64;
        manifest.completed_runs = completed;
        manifest.updated_unix_s = now_unix_s();
        sink::write_bytes_atomic(
            &manifest_path,
            &serde_json::to_vec_pretty(&manifest).expect("manifest serialises"),
        )?;
    }
    Ok((manifest, completed))
}

/// Run (or resume) `plan`'s shard into `opts.out_dir`. Stops cleanly after the chunk in flight
/// when `interrupt` becomes true. Never fails because a run diverged: that is a row.
pub fn run_sweep(
    plan: &Plan,
    opts: &SweepOptions,
    obs: &dyn SweepObserver,
    interrupt: &AtomicBool,
) -> Result<SweepReport, RunnerError> {
    let t0 = Instant::now();
    let (mut manifest, _shard_lock) = open_output(plan, opts)?;
    let dir = &opts.out_dir;
    let shard_runs = manifest.shard_runs;
    let chunk = manifest.chunk_runs;
    let round_index = opts.round.as_ref().map_or(0, |r| r.round);
    let id_at = shard_run_ids(opts);

    let mut moved_aside = vec![];
    let Some(done) = verified_chunks(dir, &manifest, interrupt, &mut moved_aside)? else {
        // Stopped while verifying the parts already there.
        let wall_s = t0.elapsed().as_secs_f64();
        let interrupted = true;
        return Ok(SweepReport {
            shard_runs,
            interrupted,
            moved_aside,
            wall_s,
            ..Default::default()
        });
    };
    let skipped: u64 = done.values().map(|d| d.rows).sum();
    obs.on_start(&StartInfo {
        shard_runs,
        already_done: skipped,
        failed_on_disk: failed_on_disk(plan, &done),
    });
    let trace_ids = trace_ids(plan, opts)?;
    let pool = thread_pool(opts)?;
    let mut report = SweepReport {
        shard_runs,
        skipped,
        moved_aside,
        by_controller: ControllerTally::for_plan(plan),
        ..Default::default()
    };
    // Simulation and output overlap: a writer thread writes chunk c (traces, part file, then
    // the manifest that counts it) while the pool simulates chunk c + 1. At most one finished
    // chunk waits in the channel, so memory stays bounded by two chunks.
    let counters = plan.counter_columns();
    manifest.threads = Some(pool.current_num_threads() as u64);
    let (manifest_out, written) = std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Pending>(1);
        let writer = scope.spawn(|| write_chunks(rx, &counters, manifest, skipped, dir, obs));
        for c in 0..shard_runs.div_ceil(chunk) {
            if done.contains_key(&c) {
                continue;
            }
            if interrupt.load(Ordering::SeqCst) {
                report.interrupted = true;
                break;
            }
            let lo = c * chunk;
            let hi = (lo + chunk).min(shard_runs);
            let ids: Vec<u64> = (lo..hi).map(&id_at).collect();
            let results = pool.install(|| simulate_chunk(plan, &ids, &trace_ids, obs));
            let pending = tally_chunk(c, results, round_index, &mut report);
            if tx.send(pending).is_err() {
                break; // the writer stopped on an error, which join returns
            }
        }
        drop(tx);
        writer.join().expect("the writer thread does not panic")
    })?;
    report.simulated = written - skipped;
    report.complete = written == shard_runs;
    if report.complete {
        mark_complete(manifest_out, &dir.join(opts.shard_name().manifest_file()))?;
    }
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// The run id at position `j` of the shard: a plain shard's, or in a round, the round's ids at
/// the positions a plain shard would take.
fn shard_run_ids(opts: &SweepOptions) -> impl Fn(u64) -> u64 + '_ {
    let round_ids = opts.round.as_ref().map(|r| r.run_ids());
    let shard = opts.shard;
    move |j| match &round_ids {
        None => shard.run_id(j),
        Some(ids) => ids[shard.run_id(j) as usize],
    }
}

/// The runs to trace (the plan's and `--trace`'s), with the traces directory made for them.
fn trace_ids(
    plan: &Plan,
    opts: &SweepOptions,
) -> Result<std::collections::BTreeSet<u64>, RunnerError> {
    let ids: std::collections::BTreeSet<u64> =
        plan.traces.iter().chain(&opts.traces).copied().collect();
    if !ids.is_empty() {
        let trace_dir = opts.out_dir.join(crate::store::layout::TRACES_DIR);
        std::fs::create_dir_all(&trace_dir).map_err(|source| RunnerError::Io {
            what: "cannot create the traces directory",
            path: trace_dir,
            source,
        })?;
    }
    Ok(ids)
}

/// Record in the manifest that every run of its shard is on disk.
fn mark_complete(mut manifest: Manifest, path: &Path) -> Result<(), RunnerError> {
    if manifest.status != "complete" {
        manifest.status = "complete".into();
        manifest.updated_unix_s = now_unix_s();
        sink::write_bytes_atomic(
            path,
            &serde_json::to_vec_pretty(&manifest).expect("manifest serialises"),
        )?;
    }
    Ok(())
}

/// The failures per controller in the parts already on disk.
fn failed_on_disk(
    plan: &Plan,
    done: &std::collections::BTreeMap<u64, DoneChunk>,
) -> Vec<(String, u64)> {
    let mut failed: Vec<(String, u64)> = plan
        .controllers
        .iter()
        .map(|c| (c.name().to_string(), 0))
        .collect();
    for d in done.values() {
        for (name, n) in &d.failed {
            if let Some(t) = failed.iter_mut().find(|(c, _)| c == name) {
                t.1 += n;
            }
        }
    }
    failed
}

/// The sweep's worker pool (`opts.threads`, or rayon's default of one per logical CPU).
fn thread_pool(opts: &SweepOptions) -> Result<rayon::ThreadPool, RunnerError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = opts.threads {
        b = b.num_threads(n);
    }
    b.build().map_err(|e| RunnerError::Threads(e.to_string()))
}

/// Simulate the runs `ids` on the current pool, in tasks of [`RUNS_PER_TASK`], telling the
/// observer of each; the records come back in id order.
fn simulate_chunk(
    plan: &Plan,
    ids: &[u64],
    trace_ids: &std::collections::BTreeSet<u64>,
    obs: &dyn SweepObserver,
) -> Vec<(RunRecord, Option<sim::Trace>)> {
    ids.par_chunks(RUNS_PER_TASK)
        .flat_map_iter(|task| {
            let out = simulate_runs(plan, task, trace_ids);
            for (rec, _) in &out {
                obs.on_run(
                    rec.spec.config.controller.name(),
                    rec.metrics.failed || rec.spec.invalid.is_some(),
                );
            }
            out
        })
        .collect()
}

/// Chunk `chunk`'s simulated runs as the writer's next job (its records stamped with the
/// round), counted into the report.
fn tally_chunk(
    chunk: u64,
    results: Vec<(RunRecord, Option<sim::Trace>)>,
    round: u64,
    report: &mut SweepReport,
) -> Pending {
    let mut pending = Pending {
        chunk,
        records: Vec::with_capacity(results.len()),
        traces: Vec::new(),
    };
    for (mut rec, tr) in results {
        rec.round = round;
        if let Some(t) = tr {
            pending
                .traces
                .push((rec.spec.run_id, rec.spec.config.plant_model, t));
        }
        let failed = rec.metrics.failed || rec.spec.invalid.is_some();
        report.failed += failed as u64;
        if let Some(t) = report
            .by_controller
            .iter_mut()
            .find(|t| t.controller == rec.spec.config.controller.name())
        {
            t.runs += 1;
            t.failures += failed as u64;
            if !failed {
                t.rms_sum += rec.metrics.rms_error;
            }
        }
        pending.records.push(rec);
    }
    pending
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_run_ids() {
        for total in [0u64, 1, 7, 100] {
            for n in 1..5 {
                let mut all: Vec<u64> = (1..=n)
                    .flat_map(|k| {
                        let s = Shard::new(k, n).unwrap();
                        (0..s.runs(total)).map(move |j| s.run_id(j))
                    })
                    .collect();
                all.sort();
                assert_eq!(
                    all,
                    (0..total).collect::<Vec<_>>(),
                    "total {total}, {n} shards"
                );
            }
        }
    }

    /// With two controllers (ids alternate) and two shards, each shard gets both controllers.
    #[test]
    fn shards_balance_controllers() {
        for k in 1..=2 {
            let s = Shard::new(k, 2).unwrap();
            let even = (0..s.runs(100))
                .filter(|&j| s.run_id(j).is_multiple_of(2))
                .count();
            assert_eq!(even, 25);
        }
    }

    #[test]
    fn shard_parsing() {
        assert_eq!(Shard::parse("3/8").unwrap(), Shard { index: 3, count: 8 });
        assert!(Shard::parse("0/8").is_err());
        assert!(Shard::parse("9/8").is_err());
        assert!(Shard::parse("3").is_err());
    }
}
