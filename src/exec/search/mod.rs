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

mod algorithm;
mod state;

pub use algorithm::{
    cell_seed, grid_labels, Algorithm, Cell, Job, Kind, Place, SearchError, SearchObserver,
    SearchOptions, SearchProgress, SearchReport,
};

pub use crate::store::search_dir::{
    check, check_set, dedupe_dirs, read_set, read_state, SearchDirError,
};
pub use crate::store::search_state::{
    status_text, BadFile, CellState, PartEntry, SearchCheck, SearchShard, SearchState,
};
use crate::store::Status;
use state::{open_state, read_margins, write_part, write_state};

use super::error::RunnerError;
use super::record::RunRecord;
use crate::experiment::Plan;
use crate::sim;
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Remove the temporaries of this kind's parts (`.part-ss-b….tmp`) a killed writer left in
/// `dir`: with the search's lock held no one else writes them, and the step is redone.
fn remove_temporaries(dir: &Path, kind: &Kind) -> Result<(), SearchError> {
    let prefix = format!("part-{}-b", kind.files.part_tag);
    let io = |source| RunnerError::Io {
        what: "removing a temporary in",
        path: dir.to_path_buf(),
        source,
    };
    for e in std::fs::read_dir(dir).map_err(io)? {
        let e = e.map_err(io)?;
        if crate::store::sink::is_temp_for(&e.file_name().to_string_lossy(), &prefix) {
            std::fs::remove_file(e.path()).map_err(io)?;
        }
    }
    Ok(())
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
    create_runs_dir(dir)?;
    let _lock = super::output::lock(dir.join(kind.files.lock_file))?;
    remove_temporaries(dir, kind)?;
    let mut state = open_state(plan, kind, method, opts, &cells)?;
    let (skipped, bad) = replay_prefix(plan, dir, &state.parts, &mut cells);
    let redone_from = match bad {
        None => None,
        Some((k, e)) if opts.resume => Some(redo_from(dir, kind, &mut state, k, e)?),
        Some((_, e)) => return Err(e),
    };
    // What the parts give, not what the file says (an edited result is rewritten).
    for (s, c) in state.cells.iter_mut().zip(&cells) {
        s.result = c.algo.is_done().then(|| c.algo.result(plan, c.place));
    }
    let pool = super::sweep::thread_pool_of(opts.threads)?;
    let counters = plan.plan_columns();
    let mut report = SearchReport {
        skipped,
        redone_from,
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
        let progress = progress_of(kind, &cells, state.runs, report.simulated, t0);
        obs.on_step(&progress);
        report.last = Some(progress);
    }
    state.status = if report.complete {
        Status::Complete
    } else {
        Status::Interrupted
    };
    write_state(dir, kind, &state)?;
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}

fn open_cells<A: Algorithm>(cells: &[Cell<A>]) -> Vec<usize> {
    (0..cells.len())
        .filter(|&i| !cells[i].algo.is_done())
        .collect()
}

/// `dir/runs/`, made if missing.
fn create_runs_dir(dir: &Path) -> Result<(), RunnerError> {
    let runs_dir = dir.join(crate::store::layout::RUNS_DIR);
    std::fs::create_dir_all(&runs_dir).map_err(|source| RunnerError::Io {
        what: "cannot create the output directory",
        path: runs_dir,
        source,
    })
}

/// Where the search stands: `runs` on disk, `simulated` of them by this process since `t0`.
fn progress_of<A: Algorithm>(
    kind: &Kind,
    cells: &[Cell<A>],
    runs: u64,
    simulated: u64,
    t0: Instant,
) -> SearchProgress {
    SearchProgress {
        runs,
        max_runs: cells.iter().map(|c| c.algo.max_runs()).sum(),
        runs_now: simulated,
        elapsed_s: t0.elapsed().as_secs_f64(),
        cells: cells.len(),
        open_cells: open_cells(cells).len(),
        stage: cells.iter().map(|c| c.algo.stage()).max().unwrap_or(0),
        stage_name: kind.stage_name,
    }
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
            .map_err(|e| SearchError::Observe {
                cell: place.name(plan),
                source: Box::new(e),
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

/// [`replay_parts`] part by part: the runs of the parts that replayed, and the first that did
/// not (its index and why); the cells stand after the parts before it.
fn replay_prefix<A: Algorithm>(
    plan: &Plan,
    dir: &Path,
    parts: &[PartEntry],
    cells: &mut [Cell<A>],
) -> (u64, Option<(usize, SearchError)>) {
    let mut runs = 0;
    for k in 0..parts.len() {
        match replay_parts(plan, dir, &parts[k..k + 1], cells) {
            Ok(n) => runs += n,
            Err(e) => return (runs, Some((k, e))),
        }
    }
    (runs, None)
}

/// `--resume` past a part that failed verification: that part and every later one (each step
/// depends on the ones before) are moved into `_corrupt/` (never deleted), the state keeps the
/// parts before it, and their steps are redone.
fn redo_from<M: Serialize, E: Serialize>(
    dir: &Path,
    kind: &Kind,
    state: &mut SearchState<M, E>,
    k: usize,
    why: SearchError,
) -> Result<(String, String), SearchError> {
    let first = state.parts[k].file.clone();
    for e in state.parts.drain(k..) {
        let path = dir.join(crate::store::layout::RUNS_DIR).join(&e.file);
        if path.exists() {
            crate::store::integrity::move_aside(&path, dir).map_err(|source| RunnerError::Io {
                what: "cannot move a corrupt part aside",
                path: path.clone(),
                source,
            })?;
        }
    }
    state.runs = state.parts.iter().map(|p| p.rows).sum();
    state.cells.iter_mut().for_each(|c| c.result = None);
    write_state(dir, kind, state)?;
    Ok((first, why.to_string()))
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
        let corrupt = |message: String| {
            SearchError::Corrupt {
            path: path.clone(),
            message: format!("{message}; `skidlab run … --resume` moves this part and the later ones into _corrupt/ and redoes their steps"),
        }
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

/// [`verify`] of the search of `kind` in `dir`, if it holds one: its plan rebuilt from the
/// state file's experiment text (with `registry`'s laws) and its cells from `cells`.
pub fn verify_dir<A, M>(
    dir: &Path,
    kind: &Kind,
    registry: &crate::registry::Registry,
    cells: impl FnOnce(&Plan) -> Result<Vec<Cell<A>>, SearchError>,
) -> Result<Option<Vec<String>>, SearchError>
where
    A: Algorithm,
    A::Result: Serialize + DeserializeOwned,
    M: DeserializeOwned,
{
    let Some(state) = read_state::<M, A::Result>(dir, &kind.files)? else {
        return Ok(None);
    };
    let plan = Plan::from_toml_with(&state.experiment_toml, &state.experiment_name, registry)
        .map_err(|e| SearchError::Corrupt {
            path: dir.join(kind.files.state_file),
            message: format!("its experiment_toml: {e}"),
        })?;
    let cells = cells(&plan)?;
    verify(&plan, kind, dir, &state, cells).map(Some)
}

/// The state file in `dir` checked against its parts, as `check`, `summarize` and `report`
/// must before they print a number of it: every part's SHA-256 and rows replayed through fresh
/// algorithms (so a flipped byte, a missing part or one copied under another step's name is
/// found), and every cell's recorded result equal to what its parts give (so an edited
/// probability or margin is found). Files in `runs/` that the state does not list (a stray
/// copy, notes, a folder), which a reader of `runs/` would also read, are returned as
/// `Ok(strays)`.
pub fn verify<A, M>(
    plan: &Plan,
    kind: &Kind,
    dir: &Path,
    state: &SearchState<M, A::Result>,
    mut cells: Vec<Cell<A>>,
) -> Result<Vec<String>, SearchError>
where
    A: Algorithm,
    A::Result: Serialize,
{
    let state_path = dir.join(kind.files.state_file);
    let shard = crate::store::Shard::parse(&state.shard).map_err(|e| SearchError::Corrupt {
        path: state_path.clone(),
        message: format!("its shard: {e}"),
    })?;
    cells.retain(|c| owns(plan, shard, &c.place));
    if cells.len() != state.cells.len() {
        return Err(SearchError::Corrupt {
            path: state_path,
            message: format!(
                "it lists {} cells, the experiment's shard {} has {}",
                state.cells.len(),
                state.shard,
                cells.len()
            ),
        });
    }
    replay_parts(plan, dir, &state.parts, &mut cells)?;
    for (s, c) in state.cells.iter().zip(&cells) {
        let given = c.algo.is_done().then(|| c.algo.result(plan, c.place));
        let json = |v: &Option<A::Result>| serde_json::to_value(v).unwrap_or_default();
        let (mut given, recorded) = (json(&given), json(&s.result));
        if state.format != kind.files.format {
            // An older writer did not know the keys added since; compare the ones it wrote.
            prune_to(&mut given, &recorded);
        }
        if given != recorded {
            return Err(SearchError::Edited {
                path: state_path,
                message: format!(
                    "cell {} ({}): its recorded result is not what its {} part(s) give (the state file was edited or damaged)",
                    s.cell,
                    c.place.name(plan),
                    state.parts.len()
                ),
            });
        }
    }
    let listed: std::collections::BTreeSet<&str> =
        state.parts.iter().map(|p| p.file.as_str()).collect();
    let holdings = crate::store::layout::holdings(dir).map_err(|source| RunnerError::Io {
        what: "cannot read the directory",
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(holdings
        .run_files
        .iter()
        .filter(|p| !listed.contains(p.file_name().unwrap_or_default().to_string_lossy().as_ref()))
        .map(|p| p.display().to_string())
        .collect())
}

/// Drop from `given` every object key that `recorded` lacks, at any depth (arrays element by
/// element): what a state file of an older format can be compared on.
fn prune_to(given: &mut serde_json::Value, recorded: &serde_json::Value) {
    use serde_json::Value;
    match (given, recorded) {
        (Value::Object(g), Value::Object(r)) => {
            g.retain(|k, _| r.contains_key(k));
            for (k, v) in g.iter_mut() {
                prune_to(v, &r[k]);
            }
        }
        (Value::Array(g), Value::Array(r)) => {
            for (v, w) in g.iter_mut().zip(r) {
                prune_to(v, w);
            }
        }
        _ => {}
    }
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
