//! The executor of cell-by-cell searches, `[rare_event]` ([`super::rare_event`]) and
//! `[worst_case]` ([`super::worst_case`]): in every cell (grid point × controller) an
//! algorithm that says which runs to make next and learns their margin `g`. The cells advance
//! together one batch at a time; each batch of every cell is simulated on all cores and
//! written as one Parquet part of ordinary run rows before the algorithms see their `g`.
//!
//! The state file records the settings, every part with its SHA-256, and each cell's result
//! once final. An algorithm is a pure function of the master seed and the `g` values it has
//! seen, so `--resume` (after Ctrl-C or kill -9) re-reads the parts on disk in order, verifies
//! their hashes, feeds their margins back and carries on: the rows and results equal those of
//! an uninterrupted run, whatever the thread count. A part written but not yet recorded
//! (killed between the two) is redone and replaced. [`find_job`] rebuilds any run's input the
//! same way, for `replay`.

use super::error::RunnerError;
use super::record::{self, RunRecord};
use crate::experiment::{Plan, RunSpec};
use crate::seeds;
use crate::sim;
use crate::store::sink;
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// What tells one kind of search directory from another.
#[derive(Clone, Copy, Debug)]
pub struct Kind {
    /// In messages: "rare-event", "worst-case".
    pub name: &'static str,
    /// The experiment file's section.
    pub section: &'static str,
    pub state_file: &'static str,
    /// The state file's format tag.
    pub format: &'static str,
    pub lock_file: &'static str,
    /// Part files are `runs/part-<tag>-bSSSSSS.parquet`.
    pub part_tag: &'static str,
    /// Seeds of the cells' algorithms come from this purpose's stream.
    pub purpose: seeds::Purpose,
}

/// What a state file holds: `M` the method's settings (flattened into the top level), `E` a
/// cell's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchState<M, E> {
    pub format: String,
    pub experiment_name: String,
    /// The experiment's identity ([`crate::experiment::Plan::hash`]).
    pub experiment_hash: String,
    /// What `experiment_hash` hashes: lets a mismatch name the fields that differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_identity: Option<serde_json::Value>,
    pub experiment_toml: String,
    /// As a string: JSON readers outside Rust lose integers above 2⁵³.
    pub master_seed: String,
    pub skidlab_version: String,
    pub schema_version: u32,
    /// "running", "interrupted" or "complete".
    pub status: String,
    /// The shard `K/N` of the cells this directory holds (cell `c` belongs to shard
    /// `c mod N + 1`); "1/1" for all.
    #[serde(default = "whole")]
    pub shard: String,
    #[serde(flatten)]
    pub method: M,
    /// Every part, in the order written (batch step 0, 1, …).
    pub parts: Vec<PartEntry>,
    pub cells: Vec<CellState<E>>,
    /// Runs in the parts.
    pub runs: u64,
    /// Wall time of the runs, s, summed over sessions.
    pub wall_s: f64,
}

fn whole() -> String {
    "1/1".into()
}

/// One part: all cells' points of one batch step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartEntry {
    pub step: u64,
    pub file: String,
    pub rows: u64,
    pub sha256: String,
    pub bytes: u64,
}

/// One cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellState<E> {
    /// Its index among the plan's cells (grid-major), which decides its shard.
    #[serde(default)]
    pub cell: u64,
    pub grid_index: u64,
    pub controller: String,
    /// Its grid axis values, `key=value`.
    pub grid: Vec<String>,
    /// The algorithm's inputs per point.
    pub dims: u64,
    /// The seed its algorithm draws from (a string, as `master_seed`).
    pub seed: String,
    /// The result, once final.
    pub result: Option<E>,
    /// The directory it was read from (set by [`read_set`]; not stored).
    #[serde(skip)]
    pub dir: Option<PathBuf>,
}

/// Errors of a search run.
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    #[error("the experiment has no [{0}] section")]
    NoSection(&'static str),
    #[error("{dir} already holds a {kind} run of experiment \"{name}\" ({status}); pass --resume to finish it, or choose another --out")]
    Exists {
        kind: &'static str,
        dir: PathBuf,
        name: String,
        status: String,
    },
    #[error("{dir} holds a run of another experiment (hash {found}, this file's is {ours}){differences}; choose another --out")]
    Mismatch {
        dir: PathBuf,
        found: String,
        ours: String,
        /// ": they differ in …" (empty when the state does not say).
        differences: String,
    },
    #[error("{dir} was written by skidlab {found}; this is {ours}, which resumes only its own runs (they stay readable); finish it with skidlab {found}, or choose another --out")]
    Version {
        dir: PathBuf,
        found: String,
        ours: &'static str,
    },
    #[error(
        "{dir} holds shard {found} of this experiment, not {ours}; give each shard its own --out"
    )]
    OtherShard {
        dir: PathBuf,
        found: String,
        ours: String,
    },
    #[error(
        "{dir} holds no {kind} run, unlike the first directory named; name the shards of one run"
    )]
    NotInSet { dir: PathBuf, kind: &'static str },
    #[error("{message}")]
    SetShards { message: String },
    #[error("{path}: {message}; the directory cannot be resumed as it is (move the file away to redo that step)")]
    Corrupt { path: PathBuf, message: String },
    #[error("cell {cell}: {message}")]
    Cell { cell: String, message: String },
    #[error(transparent)]
    Runner(#[from] RunnerError),
}

impl SearchError {
    /// Whether the error is the user's input (a directory in use by another run or shard,
    /// directories that do not belong together), not a failure of the run.
    pub fn is_usage(&self) -> bool {
        match self {
            SearchError::NoSection(_)
            | SearchError::Exists { .. }
            | SearchError::Mismatch { .. }
            | SearchError::Version { .. }
            | SearchError::OtherShard { .. }
            | SearchError::NotInSet { .. }
            | SearchError::SetShards { .. } => true,
            SearchError::Corrupt { .. } | SearchError::Cell { .. } => false,
            SearchError::Runner(e) => e.is_usage(),
        }
    }
}

/// Where a cell sits in the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Place {
    pub grid_index: u64,
    pub controller: usize,
}

impl Place {
    /// The run id of the cell's point `index` (the plain layout, `replicate` = `index`).
    pub fn run_id(&self, plan: &Plan, index: u64) -> u64 {
        (self.grid_index * plan.replicates + index) * plan.controllers.len() as u64
            + self.controller as u64
    }

    /// "controller at key=value, …".
    pub fn name(&self, plan: &Plan) -> String {
        let grid = grid_labels(plan, self.grid_index);
        let name = plan.controllers[self.controller].name();
        if grid.is_empty() {
            name.to_string()
        } else {
            format!("{name} at {}", grid.join(", "))
        }
    }

    /// The cell's index among all cells (grid-major).
    pub fn index(&self, plan: &Plan) -> u64 {
        self.grid_index * plan.controllers.len() as u64 + self.controller as u64
    }

    /// Every cell of `plan`, grid-major.
    pub fn all(plan: &Plan) -> Vec<Place> {
        (0..plan.grid_points())
            .flat_map(|grid_index| {
                (0..plan.controllers.len()).map(move |controller| Place {
                    grid_index,
                    controller,
                })
            })
            .collect()
    }
}

/// A cell's grid axis values, `key=value`.
pub fn grid_labels(plan: &Plan, grid_index: u64) -> Vec<String> {
    plan.grid_values(grid_index)
        .iter()
        .map(|(a, v)| format!("{}={v}", a.key()))
        .collect()
}

/// The seed a cell's algorithm draws from: the master seed and the cell's index, through the
/// kind's own purpose, so that no sweep's run seeds collide with them.
pub fn cell_seed(master: u64, purpose: seeds::Purpose, cell: u64) -> u64 {
    seeds::run_seed(seeds::splitmix64(master ^ purpose as u64), cell)
}

/// A run to simulate, and its measurement noise: explicit normals (`Some((z, k))`: `z[k..]`),
/// or the stream of its spec's seed.
#[derive(Debug)]
pub struct Job {
    pub spec: RunSpec,
    pub normals: Option<(Arc<[f64]>, usize)>,
}

/// One cell's algorithm, as the executor drives it.
pub trait Algorithm {
    type Result;
    fn is_done(&self) -> bool;
    /// The indices (in the cell) of the batch in flight, asking for the next if none is.
    fn batch_indices(&mut self) -> Vec<u64>;
    /// The runs of the batch in flight.
    fn batch_jobs(&mut self, plan: &Plan, place: Place) -> Vec<Job>;
    /// The batch's `g`, in its order.
    fn observe(&mut self, g: &[f64]) -> Result<(), String>;
    /// The result (final once done).
    fn result(&self, plan: &Plan, place: Place) -> Self::Result;
    /// Inputs per point, and the seed it draws from.
    fn dims(&self) -> usize;
    fn seed(&self) -> u64;
}

/// A cell: where, and its algorithm.
#[derive(Debug)]
pub struct Cell<A> {
    pub place: Place,
    pub algo: A,
}

/// What a search run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SearchReport {
    /// Runs found on disk (resume).
    pub skipped: u64,
    /// Runs simulated now.
    pub simulated: u64,
    pub interrupted: bool,
    pub complete: bool,
    pub wall_s: f64,
}

/// Progress callbacks, no-op by default.
pub trait SearchObserver: Sync {
    /// After each part: the runs so far and the cells still running.
    fn on_step(&self, _runs: u64, _open_cells: usize) {}
}

impl SearchObserver for super::Quiet {}

/// How to run.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    pub out_dir: PathBuf,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    pub resume: bool,
    /// The cells to run: cell `c` (grid-major index) belongs to shard `c mod N + 1`. Cells are
    /// independent, so a shard's rows and results are those of the whole run's cells.
    pub shard: crate::store::Shard,
}

impl SearchOptions {
    /// All cells into `out_dir`, on every core, fresh.
    pub fn new(out_dir: &Path) -> SearchOptions {
        SearchOptions {
            out_dir: out_dir.to_path_buf(),
            threads: None,
            resume: false,
            shard: crate::store::Shard::ALL,
        }
    }
}

/// Whether `opts`'s shard holds `place`.
fn owns(plan: &Plan, shard: crate::store::Shard, place: &Place) -> bool {
    place.index(plan) % shard.count == shard.index - 1
}

/// Run (or resume) a search of `kind` with settings `method` over `cells` into
/// `opts.out_dir`, stopping cleanly after the step in flight when `interrupt` becomes true.
pub fn run<A, M>(
    plan: &Plan,
    kind: &Kind,
    method: M,
    mut cells: Vec<Cell<A>>,
    opts: &SearchOptions,
    obs: &dyn SearchObserver,
    interrupt: &AtomicBool,
) -> Result<SearchReport, SearchError>
where
    A: Algorithm,
    A::Result: Serialize + DeserializeOwned,
    M: Serialize + DeserializeOwned,
{
    let t0 = Instant::now();
    cells.retain(|c| owns(plan, opts.shard, &c.place));
    let dir = &opts.out_dir;
    let runs_dir = dir.join(crate::store::layout::RUNS_DIR);
    std::fs::create_dir_all(&runs_dir).map_err(|source| RunnerError::Io {
        what: "cannot create the output directory",
        path: runs_dir.clone(),
        source,
    })?;
    let _lock = super::output::lock(dir.join(kind.lock_file))?;
    let mut state = open_state(plan, kind, method, opts, &cells)?;
    let skipped = replay_parts(plan, dir, &state.parts, &mut cells)?;
    let pool = super::sweep::thread_pool_of(opts.threads)?;
    let counters = plan.plan_columns();
    let mut report = SearchReport {
        skipped,
        ..Default::default()
    };
    let mut step = state.parts.len() as u64;
    loop {
        record_results(plan, &mut state, &cells);
        let open = open_cells(&cells);
        if open.is_empty() {
            report.complete = true;
            break;
        }
        if interrupt.load(Ordering::SeqCst) {
            report.interrupted = true;
            break;
        }
        let t_step = Instant::now();
        let (jobs, owners) = step_jobs(plan, &mut cells, &open);
        let mut records = pool.install(|| simulate_step(plan, &jobs));
        drop(jobs);
        let g: Vec<f64> = records.iter().map(crate::columns::margin).collect();
        records.sort_by_key(|r| r.spec.run_id);
        let entry = write_part(plan, kind, dir, step, &counters, &records)?;
        state.runs += entry.rows;
        state.parts.push(entry);
        state.wall_s += t_step.elapsed().as_secs_f64();
        feed(plan, &mut cells, &open, &owners, &g)?;
        record_results(plan, &mut state, &cells);
        write_state(dir, kind, &state)?;
        report.simulated += records.len() as u64;
        step += 1;
        obs.on_step(state.runs, open.len());
    }
    state.status = if report.complete {
        "complete"
    } else {
        "interrupted"
    }
    .into();
    write_state(dir, kind, &state)?;
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}

fn open_cells<A: Algorithm>(cells: &[Cell<A>]) -> Vec<usize> {
    (0..cells.len())
        .filter(|&i| !cells[i].algo.is_done())
        .collect()
}

/// The runs of one step: each open cell's next batch, cell by cell, with the cell of each.
fn step_jobs<A: Algorithm>(
    plan: &Plan,
    cells: &mut [Cell<A>],
    open: &[usize],
) -> (Vec<Job>, Vec<usize>) {
    let mut jobs = vec![];
    let mut owners = vec![];
    for &i in open {
        let place = cells[i].place;
        for j in cells[i].algo.batch_jobs(plan, place) {
            jobs.push(j);
            owners.push(i);
        }
    }
    (jobs, owners)
}

/// Simulate the runs of one step on the pool.
fn simulate_step(plan: &Plan, jobs: &[Job]) -> Vec<RunRecord> {
    jobs.par_chunks(super::simulate::RUNS_PER_TASK)
        .flat_map_iter(|task| {
            let t0 = Instant::now();
            let mut metrics = simulate_task(task).into_iter();
            let wall = t0.elapsed().as_secs_f64() / task.len() as f64;
            task.iter()
                .map(|j| {
                    let m = match j.spec.prepared {
                        Some(_) => metrics.next().expect("one result per runnable job"),
                        None => super::simulate::invalid_metrics(),
                    };
                    RunRecord::new(plan, j.spec.clone(), m, wall)
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The metrics of a task's runnable jobs, in order (a kind's jobs all carry normals or none).
fn simulate_task(task: &[Job]) -> Vec<sim::RunMetrics> {
    let runnable = task
        .iter()
        .filter_map(|j| j.spec.prepared.as_ref().map(|p| (p, j)));
    if task.iter().any(|j| j.normals.is_some()) {
        let with: Vec<(&sim::PreparedRun, &[f64])> = runnable
            .map(|(p, j)| {
                let (z, k) = j
                    .normals
                    .as_ref()
                    .expect("every job of a kind carries normals");
                (p, &z[*k..])
            })
            .collect();
        sim::run_batch_normals(&with).expect("every cell's vectors hold its runs' normals")
    } else {
        let with: Vec<(&sim::PreparedRun, u64)> = runnable.map(|(p, j)| (p, j.spec.seed)).collect();
        sim::run_batch(&with)
    }
}

/// The part file of batch step `step`.
fn part_path(dir: &Path, kind: &Kind, step: u64) -> PathBuf {
    dir.join(crate::store::layout::RUNS_DIR)
        .join(format!("part-{}-b{step:06}.parquet", kind.part_tag))
}

/// Read `kind`'s state file, if `dir` has one.
pub fn read_state<M: DeserializeOwned, E: DeserializeOwned>(
    dir: &Path,
    kind: &Kind,
) -> Result<Option<SearchState<M, E>>, SearchError> {
    let path = dir.join(kind.state_file);
    let mut text = String::new();
    match crate::store::layout::open_regular(&path)
        .and_then(|mut f| std::io::Read::read_to_string(&mut f, &mut text))
    {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(RunnerError::Io {
                what: "cannot read the search's state",
                path,
                source,
            }
            .into())
        }
        Ok(_) => {}
    }
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| SearchError::Corrupt {
            path,
            message: format!("not a {} state file: {e}", kind.name),
        })
}

fn write_state<M: Serialize, E: Serialize>(
    dir: &Path,
    kind: &Kind,
    state: &SearchState<M, E>,
) -> Result<(), SearchError> {
    sink::write_bytes_atomic(
        &dir.join(kind.state_file),
        &serde_json::to_vec_pretty(state).expect("the state serialises"),
    )
    .map_err(|e| SearchError::Runner(e.into()))
}

/// The state in `opts.out_dir`: this experiment's (with `--resume`), or a fresh one.
fn open_state<A: Algorithm, M, E>(
    plan: &Plan,
    kind: &Kind,
    method: M,
    opts: &SearchOptions,
    cells: &[Cell<A>],
) -> Result<SearchState<M, E>, SearchError>
where
    M: DeserializeOwned,
    E: DeserializeOwned,
{
    let dir = &opts.out_dir;
    match read_state::<M, E>(dir, kind)? {
        Some(s) if s.skidlab_version != env!("CARGO_PKG_VERSION") => Err(SearchError::Version {
            dir: dir.clone(),
            found: s.skidlab_version,
            ours: env!("CARGO_PKG_VERSION"),
        }),
        Some(s) if s.experiment_hash != plan.hash => Err(SearchError::Mismatch {
            dir: dir.clone(),
            differences: crate::experiment::identity::describe_differences(
                s.experiment_identity.as_ref(),
                Some(&plan.identity()),
            ),
            found: s.experiment_hash,
            ours: plan.hash.clone(),
        }),
        Some(s) if s.shard != opts.shard.describe() => Err(SearchError::OtherShard {
            dir: dir.clone(),
            found: s.shard,
            ours: opts.shard.describe(),
        }),
        Some(s) if !opts.resume => Err(SearchError::Exists {
            kind: kind.name,
            dir: dir.clone(),
            name: s.experiment_name,
            status: s.status,
        }),
        Some(s) => Ok(s),
        None => Ok(SearchState {
            format: kind.format.into(),
            experiment_name: plan.name.clone(),
            experiment_hash: plan.hash.clone(),
            experiment_identity: crate::experiment::identity::for_storage(plan),
            experiment_toml: plan.source.clone(),
            master_seed: plan.seed.to_string(),
            skidlab_version: env!("CARGO_PKG_VERSION").into(),
            schema_version: record::SCHEMA_VERSION,
            status: "running".into(),
            shard: opts.shard.describe(),
            method,
            parts: vec![],
            cells: cells
                .iter()
                .map(|c| CellState {
                    cell: c.place.index(plan),
                    grid_index: c.place.grid_index,
                    controller: plan.controllers[c.place.controller].name().into(),
                    grid: grid_labels(plan, c.place.grid_index),
                    dims: c.algo.dims() as u64,
                    seed: c.algo.seed().to_string(),
                    result: None,
                    dir: None,
                })
                .collect(),
            runs: 0,
            wall_s: 0.0,
        }),
    }
}

/// Give each open cell its points' `g` (jobs were laid out cell by cell, in `open`'s order).
fn feed<A: Algorithm>(
    plan: &Plan,
    cells: &mut [Cell<A>],
    open: &[usize],
    owners: &[usize],
    g: &[f64],
) -> Result<(), SearchError> {
    for &i in open {
        let gi: Vec<f64> = owners
            .iter()
            .zip(g)
            .filter(|(o, _)| **o == i)
            .map(|(_, g)| *g)
            .collect();
        let place = cells[i].place;
        cells[i]
            .algo
            .observe(&gi)
            .map_err(|message| SearchError::Cell {
                cell: place.name(plan),
                message,
            })?;
    }
    Ok(())
}

fn record_results<A: Algorithm, M>(
    plan: &Plan,
    state: &mut SearchState<M, A::Result>,
    cells: &[Cell<A>],
) {
    for (s, c) in state.cells.iter_mut().zip(cells) {
        if c.algo.is_done() && s.result.is_none() {
            s.result = Some(c.algo.result(plan, c.place));
        }
    }
}

/// Write one step's rows as a part (temporary, synced, renamed) and return its entry.
fn write_part(
    plan: &Plan,
    kind: &Kind,
    dir: &Path,
    step: u64,
    counters: &[record::PlanColumn],
    records: &[RunRecord],
) -> Result<PartEntry, SearchError> {
    let batch = record::to_batch(counters, records).map_err(|source| RunnerError::Batch {
        path: dir.to_path_buf(),
        source,
    })?;
    let path = part_path(dir, kind, step);
    let kv =
        |k: &str, v: &str| parquet::file::metadata::KeyValue::new(k.to_string(), v.to_string());
    let mut meta = vec![
        kv("skidlab.experiment_hash", &plan.hash),
        kv("skidlab.experiment_name", &plan.name),
        kv("skidlab.master_seed", &plan.seed.to_string()),
        kv(&format!("skidlab.{}_step", kind.section), &step.to_string()),
        kv(
            "skidlab.schema_version",
            &record::SCHEMA_VERSION.to_string(),
        ),
        kv("skidlab.version", env!("CARGO_PKG_VERSION")),
    ];
    for (k, v) in crate::store::identity::experiment_text(&plan.source) {
        meta.push(kv(
            &format!("{}{k}", crate::store::identity::KEY_PREFIX),
            &v,
        ));
    }
    let tmp = sink::TempPart::write(&path, dir, &batch, meta).map_err(RunnerError::from)?;
    let entry = PartEntry {
        step,
        file: path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned(),
        rows: records.len() as u64,
        sha256: tmp.sha256.clone(),
        bytes: tmp.bytes,
    };
    tmp.commit(&path).map_err(RunnerError::from)?;
    Ok(entry)
}

/// Feed the parts `parts` on disk back into the cells, in order: each part's hash must match
/// its entry and its rows must be exactly the points the algorithms ask for. Returns their
/// runs.
fn replay_parts<A: Algorithm>(
    plan: &Plan,
    dir: &Path,
    parts: &[PartEntry],
    cells: &mut [Cell<A>],
) -> Result<u64, SearchError> {
    let mut runs = 0;
    for entry in parts {
        let path = dir.join(crate::store::layout::RUNS_DIR).join(&entry.file);
        let corrupt = |message: String| SearchError::Corrupt {
            path: path.clone(),
            message,
        };
        let (sha, _) = crate::store::ledger::sha256_file(&path)
            .map_err(|e| corrupt(format!("cannot read it: {e}")))?;
        if sha != entry.sha256 {
            return Err(corrupt(format!(
                "its SHA-256 is {sha}, the state file recorded {}",
                entry.sha256
            )));
        }
        let rows = read_margins(&path).map_err(|e| corrupt(e.to_string()))?;
        let open = open_cells(cells);
        let mut expected = vec![];
        let mut owners = vec![];
        for &i in &open {
            let place = cells[i].place;
            for index in cells[i].algo.batch_indices() {
                expected.push(place.run_id(plan, index));
                owners.push(i);
            }
        }
        let mut g = Vec::with_capacity(expected.len());
        for id in &expected {
            match rows.binary_search_by_key(id, |r| r.0) {
                Ok(k) => g.push(rows[k].1),
                Err(_) => {
                    return Err(corrupt(format!(
                        "run {id} is missing: the part does not hold the points the algorithm asks for at step {} (a part of another step, or written by a skidlab whose algorithm differs from this one's)",
                        entry.step
                    )))
                }
            }
        }
        if rows.len() != expected.len() {
            return Err(corrupt(format!(
                "{} rows; the algorithms' step {} has {}",
                rows.len(),
                entry.step,
                expected.len()
            )));
        }
        feed(plan, cells, &open, &owners, &g)?;
        runs += rows.len() as u64;
    }
    Ok(runs)
}

/// (run_id, margin_m) of a part, sorted by run id.
fn read_margins(path: &Path) -> Result<Vec<(u64, f64)>, crate::store::dataset::DatasetError> {
    use crate::store::dataset::{cell, for_each_batch, Cell};
    let mut out = vec![];
    for_each_batch(path, Some(&["run_id", "margin_m"]), |b| {
        let (id, m) = (
            b.column_by_name("run_id").expect("projected"),
            b.column_by_name("margin_m").expect("projected"),
        );
        for r in 0..b.num_rows() {
            if let (Cell::U64(i), Cell::F64(g)) = (cell(id.as_ref(), r), cell(m.as_ref(), r)) {
                out.push((i, g));
            }
        }
        Ok(())
    })?;
    out.sort_by_key(|r| r.0);
    Ok(out)
}

/// The run `wanted` of the search in `dir` with its input, rebuilt by replaying the cells'
/// algorithms on the parts on disk up to it. `None` if no part holds that run.
pub fn find_job<A: Algorithm>(
    plan: &Plan,
    dir: &Path,
    shard: &str,
    parts: &[PartEntry],
    mut cells: Vec<Cell<A>>,
    wanted: u64,
) -> Result<Option<Job>, SearchError> {
    let shard = crate::store::Shard::parse(shard).map_err(|e| SearchError::Corrupt {
        path: dir.to_path_buf(),
        message: format!("its state file's shard: {e}"),
    })?;
    cells.retain(|c| owns(plan, shard, &c.place));
    for k in 0..parts.len() {
        for c in cells.iter_mut().filter(|c| !c.algo.is_done()) {
            let place = c.place;
            let indices = c.algo.batch_indices();
            if let Some(pos) = indices
                .iter()
                .position(|i| place.run_id(plan, *i) == wanted)
            {
                return Ok(c.algo.batch_jobs(plan, place).into_iter().nth(pos));
            }
        }
        replay_parts(plan, dir, &parts[k..k + 1], &mut cells)?;
    }
    Ok(None)
}

/// What `check` reports of a search directory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchCheck {
    /// "rare-event" or "worst-case".
    pub kind: String,
    pub experiment_name: String,
    /// The state file's status ("running", "interrupted", "complete").
    pub status: String,
    pub parts: u64,
    /// Parts whose bytes differ from their record, with why.
    pub bad_parts: Vec<(String, String)>,
    pub runs: u64,
    pub cells: u64,
    /// Cells whose result is final.
    pub cells_done: u64,
    /// Every part intact and every cell's result final.
    pub complete: bool,
}

/// Verify every part of the search in `dir` against its recorded SHA-256. `None` if `dir`
/// holds no search of `kind`.
pub fn check(dir: &Path, kind: &Kind) -> Result<Option<SearchCheck>, SearchError> {
    let Some(state) = read_state::<serde::de::IgnoredAny, serde::de::IgnoredAny>(dir, kind)? else {
        return Ok(None);
    };
    let mut bad = vec![];
    for e in &state.parts {
        let path = dir.join(crate::store::layout::RUNS_DIR).join(&e.file);
        match crate::store::ledger::sha256_file(&path) {
            Err(err) => bad.push((e.file.clone(), format!("cannot read it: {err}"))),
            Ok((sha, _)) if sha != e.sha256 => bad.push((
                e.file.clone(),
                format!("SHA-256 {sha}, recorded {}", e.sha256),
            )),
            Ok(_) => {}
        }
    }
    let cells_done = state.cells.iter().filter(|c| c.result.is_some()).count() as u64;
    let cells = state.cells.len() as u64;
    Ok(Some(SearchCheck {
        kind: kind.name.into(),
        experiment_name: state.experiment_name.clone(),
        complete: bad.is_empty() && cells_done == cells && state.status == "complete",
        status: state.status,
        parts: state.parts.len() as u64,
        bad_parts: bad,
        runs: state.runs,
        cells,
        cells_done,
    }))
}

/// The search directories `dirs` (one per shard, or one for all) read as one: their cells in
/// plan order, runs and wall time summed. `Ok(None)` if the first holds no search of `kind`.
/// All must be shards of one experiment, each shard once; the merged status is "complete"
/// only when every shard is there and complete, and names the missing shards otherwise.
pub fn read_set<M, E>(
    dirs: &[PathBuf],
    kind: &Kind,
) -> Result<Option<SearchState<M, E>>, SearchError>
where
    M: DeserializeOwned,
    E: DeserializeOwned,
{
    let mut states = vec![];
    for (k, dir) in dirs.iter().enumerate() {
        match read_state::<M, E>(dir, kind)? {
            Some(mut s) => {
                for c in &mut s.cells {
                    c.dir = Some(dir.clone());
                }
                states.push((dir, s))
            }
            None if k == 0 => return Ok(None),
            None => {
                return Err(SearchError::NotInSet {
                    dir: dir.clone(),
                    kind: kind.name,
                })
            }
        }
    }
    let (first_dir, mut merged) = states.remove(0);
    if states.is_empty() && merged.shard == "1/1" {
        return Ok(Some(merged));
    }
    let several = !states.is_empty();
    let shard_of = |dir: &Path, s: &str| {
        crate::store::Shard::parse(s).map_err(|e| SearchError::Corrupt {
            path: dir.join(kind.state_file),
            message: format!("its shard: {e}"),
        })
    };
    let count = shard_of(first_dir, &merged.shard)?.count;
    let mut seen = vec![None::<&Path>; count as usize];
    seen[shard_of(first_dir, &merged.shard)?.index as usize - 1] = Some(first_dir);
    let mut complete = merged.status == "complete";
    for (dir, s) in states {
        let sh = shard_of(dir, &s.shard)?;
        check_member(first_dir, &merged, dir, &s, sh, &mut seen)?;
        complete &= s.status == "complete";
        merged.runs += s.runs;
        merged.wall_s += s.wall_s;
        merged.cells.extend(s.cells);
    }
    merged.cells.sort_by_key(|c| c.cell);
    let missing: Vec<String> = (0..count)
        .filter(|k| seen[*k as usize].is_none())
        .map(|k| format!("{}/{count}", k + 1))
        .collect();
    if several {
        // The merged state stands for no one directory's parts.
        merged.parts.clear();
    }
    if missing.is_empty() {
        merged.shard = "1/1".into();
    }
    merged.status = match (missing.is_empty(), complete) {
        (true, true) => "complete".into(),
        (true, false) => "running".into(),
        (false, _) => format!("incomplete: shard(s) {} missing", missing.join(", ")),
    };
    Ok(Some(merged))
}

/// Whether state `s` (shard `sh`, from `dir`) belongs in the set that `first` (from
/// `first_dir`) opened: the same experiment and N, a shard not yet seen (marked in `seen`).
fn check_member<'a, M, E>(
    first_dir: &Path,
    first: &SearchState<M, E>,
    dir: &'a Path,
    s: &SearchState<M, E>,
    sh: crate::store::Shard,
    seen: &mut [Option<&'a Path>],
) -> Result<(), SearchError> {
    if s.experiment_hash != first.experiment_hash {
        return Err(SearchError::Mismatch {
            dir: dir.to_path_buf(),
            found: s.experiment_hash.clone(),
            ours: first.experiment_hash.clone(),
            differences: crate::experiment::identity::describe_differences(
                s.experiment_identity.as_ref(),
                first.experiment_identity.as_ref(),
            ),
        });
    }
    if sh.count != seen.len() as u64 {
        return Err(SearchError::SetShards {
            message: format!(
                "{} holds shard {} but {} holds shard {}: the shards of one run share their N",
                dir.display(),
                s.shard,
                first_dir.display(),
                first.shard
            ),
        });
    }
    if let Some(other) = seen[sh.index as usize - 1] {
        return Err(SearchError::SetShards {
            message: format!(
                "{} and {} both hold shard {}: name each shard's directory once",
                other.display(),
                dir.display(),
                s.shard
            ),
        });
    }
    seen[sh.index as usize - 1] = Some(dir);
    Ok(())
}

/// [`check`] over the shards `dirs` of one search: every part of each, and whether the set
/// holds every shard once. `None` if the first holds no search of `kind`.
pub fn check_set(dirs: &[PathBuf], kind: &Kind) -> Result<Option<SearchCheck>, SearchError> {
    let Some(merged) = read_set::<serde::de::IgnoredAny, serde::de::IgnoredAny>(dirs, kind)? else {
        return Ok(None);
    };
    let mut all: Option<SearchCheck> = None;
    for dir in dirs {
        let mut c = check(dir, kind)?.expect("read_set read it");
        if dirs.len() > 1 {
            for (f, _) in &mut c.bad_parts {
                *f = dir
                    .join(crate::store::layout::RUNS_DIR)
                    .join(&*f)
                    .display()
                    .to_string();
            }
        }
        all = Some(match all {
            None => c,
            Some(mut a) => {
                a.parts += c.parts;
                a.runs += c.runs;
                a.cells += c.cells;
                a.cells_done += c.cells_done;
                a.bad_parts.extend(c.bad_parts);
                a.complete &= c.complete;
                a
            }
        });
    }
    let mut all = all.expect("at least one directory");
    all.status = merged.status;
    all.complete &= all.status == "complete";
    Ok(Some(all))
}
