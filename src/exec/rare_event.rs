//! Running a `[rare_event]` experiment: subset simulation ([`crate::rare::subset`]) in every
//! cell (grid point × controller), the cells advanced together one batch at a time, each
//! batch of every cell simulated on all cores and written as one Parquet part of ordinary run
//! rows (with `ss_*` columns) before the algorithm sees its `g`.
//!
//! `_rare_event.json` records the settings, every part with its SHA-256, and each cell's
//! estimate once final. The algorithm is a pure function of the master seed and the `g`
//! values it has seen, so `--resume` (after Ctrl-C or kill -9) re-reads the parts on disk in
//! order, verifies their hashes, feeds their margins back (regenerating each point's normals
//! rather than storing them) and carries on: the rows and estimates equal those of an
//! uninterrupted run, whatever the thread count. A part written but not yet recorded (killed
//! between the two) is redone and replaced. [`point_normals`] rebuilds any run's input the same
//! way, for `replay`.
//!
//! Memory: each live cell holds at most 3·N_c vectors of its dimension (see
//! [`crate::rare::subset`]); with the measurement noise as input that is 6 normals per
//! controller update, 48 000 for the paper's 40 s at a 5 ms hold, so 115 MB per cell at
//! N_c = 100.

use super::error::RunnerError;
use super::record::{self, RunRecord};
use crate::experiment::plan::SubsetTag;
use crate::experiment::{Plan, RunSpec};
use crate::rare::{Point, Subset, SubsetEstimate, SubsetSettings};
use crate::seeds;
use crate::sim;
use crate::store::sink;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The state file in a rare-event directory.
pub const STATE_FILE: &str = "_rare_event.json";

/// Format tag of [`STATE_FILE`].
pub const STATE_FORMAT: &str = "skidlab-rare-event/1";

/// What `_rare_event.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RareEventState {
    pub format: String,
    pub experiment_name: String,
    pub experiment_hash: String,
    pub experiment_toml: String,
    /// As a string: JSON readers outside Rust lose integers above 2⁵³.
    pub master_seed: String,
    pub skidlab_version: String,
    pub schema_version: u32,
    /// "running", "interrupted" or "complete".
    pub status: String,
    pub settings: SubsetSettings,
    pub noise: bool,
    /// Every part, in the order written (batch step 0, 1, …).
    pub parts: Vec<PartEntry>,
    pub cells: Vec<CellState>,
    /// Runs in the parts.
    pub runs: u64,
    /// Wall time of the runs, s, summed over sessions.
    pub wall_s: f64,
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
pub struct CellState {
    pub grid_index: u64,
    pub controller: String,
    /// Its grid axis values, `key=value`.
    pub grid: Vec<String>,
    /// Standard normal inputs: the random axes, then the noise's normals.
    pub dims: u64,
    /// The seed its normals derive from (a string, as `master_seed`).
    pub seed: String,
    /// The estimate, once final.
    pub estimate: Option<SubsetEstimate>,
}

/// Errors of a rare-event run.
#[derive(Debug, thiserror::Error)]
pub enum RareEventError {
    #[error("the experiment has no [rare_event] section")]
    NotRareEvent,
    #[error("{dir} already holds a rare-event run of experiment \"{name}\" ({status}); pass --resume to finish it, or choose another --out")]
    Exists {
        dir: PathBuf,
        name: String,
        status: String,
    },
    #[error("{dir} holds a run of another experiment (hash {found}, this file's is {ours}); choose another --out")]
    Mismatch {
        dir: PathBuf,
        found: String,
        ours: String,
    },
    #[error("{path}: {message}; the directory cannot be resumed as it is (move the file away to redo that step)")]
    Corrupt { path: PathBuf, message: String },
    #[error("cell {cell}: {message}")]
    Cell { cell: String, message: String },
    #[error(transparent)]
    Runner(#[from] RunnerError),
}

/// A cell's algorithm and what its runs share.
struct CellRun {
    grid_index: u64,
    controller: usize,
    axes: usize,
    subset: Subset,
}

/// What [`run_rare_event`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RareEventReport {
    /// Runs found on disk (resume).
    pub skipped: u64,
    /// Runs simulated now.
    pub simulated: u64,
    pub interrupted: bool,
    pub complete: bool,
    pub wall_s: f64,
}

/// Progress callbacks, no-op by default.
pub trait RareEventObserver: Sync {
    /// After each part: the runs so far and the cells still running.
    fn on_step(&self, _runs: u64, _open_cells: usize) {}
}

impl RareEventObserver for super::Quiet {}

/// The seed a cell's normals derive from: the master seed and the cell's index, through their
/// own purpose so that no sweep's run seeds collide with them.
pub fn cell_seed(master: u64, cell: u64) -> u64 {
    seeds::run_seed(
        seeds::splitmix64(master ^ seeds::Purpose::RareEvent as u64),
        cell,
    )
}

/// The cells' algorithms, fresh.
fn cells(plan: &Plan, re: &SubsetSettings, noise: bool) -> Result<Vec<CellRun>, RareEventError> {
    let nc = plan.controllers.len() as u64;
    let mut out = vec![];
    for grid_index in 0..plan.grid_points() {
        for controller in 0..nc as usize {
            let template = plan.run_spec((grid_index * plan.replicates) * nc + controller as u64);
            let name = cell_name(plan, grid_index, controller);
            let noise_len = match (&template.prepared, noise) {
                (Some(p), true) => p.noise_normals(),
                _ => 0,
            };
            let axes = plan.random.len();
            let seed = cell_seed(plan.seed, grid_index * nc + controller as u64);
            let subset = Subset::new(re.clone(), axes + noise_len, seed).map_err(|e| {
                RareEventError::Cell {
                    cell: name.clone(),
                    message: format!("{e} (give it random axes or noise)"),
                }
            })?;
            out.push(CellRun {
                grid_index,
                controller,
                axes,
                subset,
            });
        }
    }
    Ok(out)
}

/// "controller at key=value, …".
fn cell_name(plan: &Plan, grid_index: u64, controller: usize) -> String {
    let grid = grid_labels(plan, grid_index);
    let name = plan.controllers[controller].name();
    if grid.is_empty() {
        name.to_string()
    } else {
        format!("{name} at {}", grid.join(", "))
    }
}

fn grid_labels(plan: &Plan, grid_index: u64) -> Vec<String> {
    plan.grid_values(grid_index)
        .iter()
        .map(|(a, v)| format!("{}={v}", a.key()))
        .collect()
}

/// The run id of a cell's point.
fn run_id(plan: &Plan, cell: &CellRun, index: u64) -> u64 {
    run_id_at(plan, cell.grid_index, cell.controller, index)
}

fn run_id_at(plan: &Plan, grid_index: u64, controller: usize, index: u64) -> u64 {
    (grid_index * plan.replicates + index) * plan.controllers.len() as u64 + controller as u64
}

/// The run of one point.
fn spec_of(plan: &Plan, cell: &CellRun, p: &Point) -> RunSpec {
    let id = run_id(plan, cell, p.index);
    let tag = SubsetTag {
        level: p.level as u64,
        chain: p.chain as u64,
        step: p.step as u64,
        parent_run: p.parent.map(|q| run_id(plan, cell, q)),
    };
    // The seed of the point's own normals (see `Subset`): its cell's seed and its index.
    let seed = seeds::run_seed(cell.subset.seed(), p.index);
    plan.rare_event_spec(id, &p.z[..cell.axes], seed, tag)
}

/// Simulate the points of one step (every open cell's batch), on the pool.
fn simulate_step(plan: &Plan, jobs: &[Job]) -> Vec<RunRecord> {
    jobs.par_chunks(super::simulate::RUNS_PER_TASK)
        .flat_map_iter(|task| {
            let t0 = Instant::now();
            let runnable: Vec<(&sim::PreparedRun, &[f64])> = task
                .iter()
                .filter_map(|(s, z, axes)| s.prepared.as_ref().map(|p| (p, &z[*axes..])))
                .collect();
            let mut metrics = sim::run_batch_normals(&runnable)
                .expect("every cell's vectors hold its runs' normals")
                .into_iter();
            let wall = t0.elapsed().as_secs_f64() / task.len() as f64;
            task.iter()
                .map(|(s, _, _)| {
                    let m = match s.prepared {
                        Some(_) => metrics.next().expect("one result per runnable job"),
                        None => super::simulate::invalid_metrics(),
                    };
                    RunRecord::new(plan, s.clone(), m, wall)
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The part file of batch step `step`.
fn part_path(dir: &Path, step: u64) -> PathBuf {
    dir.join(crate::store::layout::RUNS_DIR)
        .join(format!("part-ss-b{step:06}.parquet"))
}

fn state_path(dir: &Path) -> PathBuf {
    dir.join(STATE_FILE)
}

/// Read `_rare_event.json`, if `dir` has one.
pub fn read_state(dir: &Path) -> Result<Option<RareEventState>, RareEventError> {
    let path = state_path(dir);
    let mut text = String::new();
    match crate::store::layout::open_regular(&path)
        .and_then(|mut f| std::io::Read::read_to_string(&mut f, &mut text))
    {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(RunnerError::Io {
                what: "cannot read the rare-event state",
                path,
                source,
            }
            .into())
        }
        Ok(_) => {}
    }
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| RareEventError::Corrupt {
            path,
            message: format!("not a rare-event state file: {e}"),
        })
}

fn write_state(dir: &Path, state: &RareEventState) -> Result<(), RareEventError> {
    sink::write_bytes_atomic(
        &state_path(dir),
        &serde_json::to_vec_pretty(state).expect("the state serialises"),
    )
    .map_err(|e| RareEventError::Runner(e.into()))
}

fn new_state(
    plan: &Plan,
    settings: &SubsetSettings,
    noise: bool,
    cells: &[CellRun],
) -> RareEventState {
    RareEventState {
        format: STATE_FORMAT.into(),
        experiment_name: plan.name.clone(),
        experiment_hash: plan.hash.clone(),
        experiment_toml: plan.source.clone(),
        master_seed: plan.seed.to_string(),
        skidlab_version: env!("CARGO_PKG_VERSION").into(),
        schema_version: record::SCHEMA_VERSION,
        status: "running".into(),
        settings: settings.clone(),
        noise,
        parts: vec![],
        cells: cells
            .iter()
            .map(|c| CellState {
                grid_index: c.grid_index,
                controller: plan.controllers[c.controller].name().into(),
                grid: grid_labels(plan, c.grid_index),
                dims: c.subset.dims() as u64,
                seed: c.subset.seed().to_string(),
                estimate: None,
            })
            .collect(),
        runs: 0,
        wall_s: 0.0,
    }
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RareEventOptions {
    pub out_dir: PathBuf,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    pub resume: bool,
}

/// Run (or resume) `plan`'s `[rare_event]` into `opts.out_dir`, stopping cleanly after the
/// step in flight when `interrupt` becomes true.
pub fn run_rare_event(
    plan: &Plan,
    opts: &RareEventOptions,
    obs: &dyn RareEventObserver,
    interrupt: &AtomicBool,
) -> Result<RareEventReport, RareEventError> {
    let t0 = Instant::now();
    let re = plan
        .rare_event
        .as_ref()
        .ok_or(RareEventError::NotRareEvent)?;
    let dir = &opts.out_dir;
    let mut cells = cells(plan, &re.settings, re.noise)?;
    let runs_dir = dir.join(crate::store::layout::RUNS_DIR);
    std::fs::create_dir_all(&runs_dir).map_err(|source| RunnerError::Io {
        what: "cannot create the output directory",
        path: runs_dir.clone(),
        source,
    })?;
    let _lock = lock(dir)?;
    let mut state = open_state(plan, opts, &cells)?;
    let skipped = replay_parts(plan, dir, &state, &mut cells)?;
    let pool = super::sweep::thread_pool_of(opts.threads)?;
    let counters = plan.counter_columns();
    let mut report = RareEventReport {
        skipped,
        ..Default::default()
    };
    let mut step = state.parts.len() as u64;
    loop {
        record_estimates(&mut state, &cells);
        let open: Vec<usize> = (0..cells.len())
            .filter(|&i| !cells[i].subset.is_done())
            .collect();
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
        let entry = write_part(plan, dir, step, &counters, &records)?;
        state.runs += entry.rows;
        state.parts.push(entry);
        state.wall_s += t_step.elapsed().as_secs_f64();
        feed(&mut cells, &open, &owners, &g)?;
        record_estimates(&mut state, &cells);
        write_state(dir, &state)?;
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
    write_state(dir, &state)?;
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// The runs of one step: each open cell's next batch, cell by cell, with the cell of each.
fn step_jobs(plan: &Plan, cells: &mut [CellRun], open: &[usize]) -> (Vec<Job>, Vec<usize>) {
    let mut jobs = vec![];
    let mut owners = vec![];
    for &i in open {
        let points = cells[i]
            .subset
            .next_batch()
            .expect("an open cell has a batch")
            .to_vec();
        for p in points {
            jobs.push((spec_of(plan, &cells[i], &p), p.z.clone(), cells[i].axes));
            owners.push(i);
        }
    }
    (jobs, owners)
}

/// A run to simulate: its spec, its point (axes' coordinates, then the noise's normals), and
/// how many of the point's coordinates are axes.
type Job = (RunSpec, std::sync::Arc<[f64]>, usize);

/// The state in `opts.out_dir`: this experiment's (with `--resume`), or a fresh one.
fn open_state(
    plan: &Plan,
    opts: &RareEventOptions,
    cells: &[CellRun],
) -> Result<RareEventState, RareEventError> {
    let dir = &opts.out_dir;
    let re = plan
        .rare_event
        .as_ref()
        .ok_or(RareEventError::NotRareEvent)?;
    match read_state(dir)? {
        Some(s) if s.experiment_hash != plan.hash => Err(RareEventError::Mismatch {
            dir: dir.clone(),
            found: s.experiment_hash,
            ours: plan.hash.clone(),
        }),
        Some(s) if !opts.resume => Err(RareEventError::Exists {
            dir: dir.clone(),
            name: s.experiment_name,
            status: s.status,
        }),
        Some(s) => Ok(s),
        None => Ok(new_state(plan, &re.settings, re.noise, cells)),
    }
}

/// The directory lock (one writer at a time).
fn lock(dir: &Path) -> Result<crate::store::integrity::FileLock, RareEventError> {
    Ok(super::output::lock(dir.join("_rare_event.lock"))?)
}

/// Give each open cell its points' `g` (jobs were laid out cell by cell, in `open`'s order).
fn feed(
    cells: &mut [CellRun],
    open: &[usize],
    owners: &[usize],
    g: &[f64],
) -> Result<(), RareEventError> {
    for &i in open {
        let gi: Vec<f64> = owners
            .iter()
            .zip(g)
            .filter(|(o, _)| **o == i)
            .map(|(_, g)| *g)
            .collect();
        cells[i]
            .subset
            .observe(&gi)
            .map_err(|e| RareEventError::Cell {
                cell: i.to_string(),
                message: e.to_string(),
            })?;
    }
    Ok(())
}

fn record_estimates(state: &mut RareEventState, cells: &[CellRun]) {
    for (s, c) in state.cells.iter_mut().zip(cells) {
        if c.subset.is_done() && s.estimate.is_none() {
            s.estimate = Some(c.subset.estimate());
        }
    }
}

/// Write one step's rows as a part (temporary, synced, renamed) and return its entry.
fn write_part(
    plan: &Plan,
    dir: &Path,
    step: u64,
    counters: &[record::CounterColumn],
    records: &[RunRecord],
) -> Result<PartEntry, RareEventError> {
    let batch = record::to_batch(counters, records).map_err(|source| RunnerError::Batch {
        path: dir.to_path_buf(),
        source,
    })?;
    let path = part_path(dir, step);
    let kv = vec![
        kv("skidlab.experiment_hash", &plan.hash),
        kv("skidlab.experiment_name", &plan.name),
        kv("skidlab.experiment_toml", &plan.source),
        kv("skidlab.master_seed", &plan.seed.to_string()),
        kv("skidlab.rare_event_step", &step.to_string()),
        kv(
            "skidlab.schema_version",
            &record::SCHEMA_VERSION.to_string(),
        ),
        kv("skidlab.version", env!("CARGO_PKG_VERSION")),
    ];
    let tmp = sink::TempPart::write(&path, dir, &batch, kv).map_err(RunnerError::from)?;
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

fn kv(k: &str, v: &str) -> parquet::file::metadata::KeyValue {
    parquet::file::metadata::KeyValue::new(k.to_string(), v.to_string())
}

/// Feed the parts on disk back into the cells, in order: each part's hash must match its
/// entry and its rows must be exactly the points the algorithm asks for. Returns their runs.
fn replay_parts(
    plan: &Plan,
    dir: &Path,
    state: &RareEventState,
    cells: &mut [CellRun],
) -> Result<u64, RareEventError> {
    let mut runs = 0;
    for entry in &state.parts {
        let path = dir.join(crate::store::layout::RUNS_DIR).join(&entry.file);
        let corrupt = |message: String| RareEventError::Corrupt {
            path: path.clone(),
            message,
        };
        let (sha, _) = crate::store::integrity::sha256_file(&path)
            .map_err(|e| corrupt(format!("cannot read it: {e}")))?;
        if sha != entry.sha256 {
            return Err(corrupt(format!(
                "its SHA-256 is {sha}, the state file recorded {}",
                entry.sha256
            )));
        }
        let rows = read_margins(&path).map_err(|e| corrupt(e.to_string()))?;
        let open: Vec<usize> = (0..cells.len())
            .filter(|&i| !cells[i].subset.is_done())
            .collect();
        let mut expected = vec![];
        let mut owners = vec![];
        for &i in &open {
            let (gi, ci) = (cells[i].grid_index, cells[i].controller);
            let points = cells[i]
                .subset
                .next_batch()
                .expect("an open cell has a batch");
            for p in points {
                expected.push(run_id_at(plan, gi, ci, p.index));
                owners.push(i);
            }
        }
        let mut g = Vec::with_capacity(expected.len());
        for id in &expected {
            match rows.binary_search_by_key(id, |r| r.0) {
                Ok(k) => g.push(rows[k].1),
                Err(_) => return Err(corrupt(format!("run {id} is missing"))),
            }
        }
        if rows.len() != expected.len() {
            return Err(corrupt(format!(
                "{} rows; the algorithm's step {} has {}",
                rows.len(),
                entry.step,
                expected.len()
            )));
        }
        feed(cells, &open, &owners, &g)?;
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

/// A run's spec and its point in standard normal space.
pub type PointRun = (RunSpec, std::sync::Arc<[f64]>);

/// The standard normal input of run `run_id` of the rare-event run in `dir` (random axes'
/// coordinates, then the noise's normals), rebuilt by replaying the algorithm on the rows on
/// disk up to it; with the spec to simulate it. `None` if no part holds that run.
pub fn point_normals(
    plan: &Plan,
    dir: &Path,
    wanted: u64,
) -> Result<Option<PointRun>, RareEventError> {
    let re = plan
        .rare_event
        .as_ref()
        .ok_or(RareEventError::NotRareEvent)?;
    let Some(state) = read_state(dir)? else {
        return Ok(None);
    };
    let mut cells = cells(plan, &re.settings, re.noise)?;
    for k in 0..state.parts.len() {
        let partial = RareEventState {
            parts: state.parts[k..k + 1].to_vec(),
            ..state.clone()
        };
        for c in cells.iter_mut().filter(|c| !c.subset.is_done()) {
            let points = c.subset.next_batch().expect("open").to_vec();
            if let Some(p) = points.iter().find(|p| run_id(plan, c, p.index) == wanted) {
                return Ok(Some((spec_of(plan, c, p), p.z.clone())));
            }
        }
        replay_parts(plan, dir, &partial, &mut cells)?;
    }
    Ok(None)
}

/// What `check` reports of a rare-event directory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RareEventCheck {
    pub experiment_name: String,
    /// The state file's status ("running", "interrupted", "complete").
    pub status: String,
    pub parts: u64,
    /// Parts whose bytes or rows differ from their record, with why.
    pub bad_parts: Vec<(String, String)>,
    pub runs: u64,
    pub cells: u64,
    /// Cells whose estimate is final.
    pub cells_done: u64,
    /// Every part intact and every cell's estimate final.
    pub complete: bool,
}

/// Verify every part of the rare-event run in `dir` against its recorded SHA-256 and rows.
/// `None` if `dir` holds no rare-event run.
pub fn check(dir: &Path) -> Result<Option<RareEventCheck>, RareEventError> {
    let Some(state) = read_state(dir)? else {
        return Ok(None);
    };
    let mut bad = vec![];
    for e in &state.parts {
        let path = dir.join(crate::store::layout::RUNS_DIR).join(&e.file);
        match crate::store::integrity::sha256_file(&path) {
            Err(err) => bad.push((e.file.clone(), format!("cannot read it: {err}"))),
            Ok((sha, _)) if sha != e.sha256 => bad.push((
                e.file.clone(),
                format!("SHA-256 {sha}, recorded {}", e.sha256),
            )),
            Ok(_) => {}
        }
    }
    let cells_done = state.cells.iter().filter(|c| c.estimate.is_some()).count() as u64;
    let cells = state.cells.len() as u64;
    Ok(Some(RareEventCheck {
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
