//! Replay one row of a sweep: re-simulate its run from the directory's manifest alone (the
//! experiment's text is in it) and compare every column with the stored row, bit for bit.
//!
//! A run's numbers depend only on the plan and its run id (never on threads, chunks, shards or
//! the SIMD batch it ran in), so a replay by the same skidlab reproduces the row exactly; a
//! difference means another skidlab version or a changed model, and names the columns.

use super::record::{self, RunRecord};
use crate::experiment::Plan;
use crate::sim;
use crate::store::dataset::{self, Cell};
use crate::store::integrity::{self, Verify};
use crate::store::manifest::Manifest;
use crate::store::Shard;
use std::path::{Path, PathBuf};

/// Errors of a replay, naming the file or the run.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The directory, and what it holds instead ([`crate::store::layout::describe_without_manifest`]).
    #[error("{0}: no skidlab manifest (_manifest-*.json) here; {1}")]
    NotASweep(PathBuf, String),
    #[error("run id {run_id} is out of range: the sweep has {total} runs (ids 0..{total})")]
    OutOfRange { run_id: u64, total: u64 },
    #[error("{path}: the manifest's experiment no longer parses with this skidlab: {message}")]
    Experiment { path: PathBuf, message: String },
    #[error("run {run_id} is not on disk: {why}")]
    NotOnDisk { run_id: u64, why: String },
    #[error(transparent)]
    Manifest(#[from] crate::store::manifest::ManifestError),
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
    #[error(transparent)]
    Search(#[from] super::search::SearchError),
}

/// One column of a replayed row.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnReplay {
    pub column: String,
    pub stored: Cell,
    pub replayed: Cell,
}

impl ColumnReplay {
    /// Equal bit for bit (floats by their bits, so NaN equals NaN and −0 ≠ +0).
    pub fn matches(&self) -> bool {
        self.stored == self.replayed
    }

    /// replayed − stored, for numbers.
    pub fn difference(&self) -> Option<f64> {
        let num = |c: &Cell| match c {
            Cell::F64(v) => Some(*v),
            Cell::U64(v) => Some(*v as f64),
            _ => None,
        };
        Some(num(&self.replayed)? - num(&self.stored)?)
    }
}

/// The result of replaying one run.
#[derive(Debug)]
pub struct Replay {
    pub run_id: u64,
    /// The part file the stored row came from.
    pub part: PathBuf,
    /// Every column but `wall_time_s` (the one that differs between identical runs).
    pub columns: Vec<ColumnReplay>,
    /// The replayed run's record and, if asked for, its trace.
    pub record: RunRecord,
    pub trace: Option<sim::Trace>,
    /// The explicit noise normals the run read (a `[rare_event]` run), if not its seed's.
    pub normals: Option<Vec<f64>>,
}

impl Replay {
    /// The run simulated again to the horizon, past its failure (as `stop_on_failure =
    /// false`), with its trace: what it would have done had the sweep not stopped it. `None`
    /// for a run whose parameters were invalid.
    pub fn past_failure(&self) -> Option<Result<(sim::RunMetrics, sim::Trace), ReplayError>> {
        let mut p = self.record.spec.prepared.clone()?;
        p.config.metrics.stop_on_failure = false;
        Some(match &self.normals {
            Some(z) => sim::run_traced_with_normals(&p, z).map_err(|e| ReplayError::NotOnDisk {
                run_id: self.run_id,
                why: e.to_string(),
            }),
            None => Ok(sim::run_traced(&p, self.record.spec.seed)),
        })
    }
}

impl Replay {
    /// The columns that differ.
    pub fn mismatches(&self) -> Vec<&ColumnReplay> {
        self.columns.iter().filter(|c| !c.matches()).collect()
    }
}

/// Replay run `run_id` of the sweep in `dir` (one directory holding the run's shard).
/// Re-simulate run `run_id` of the sweep in `dir` (its laws resolved through `registry`) and
/// compare it with its stored row.
pub fn replay(
    dir: &Path,
    run_id: u64,
    trace: bool,
    registry: &crate::registry::Registry,
) -> Result<Replay, ReplayError> {
    if let Some(state) = super::rare_event::read_state(dir)? {
        return replay_rare_event(dir, &state, run_id, trace, registry);
    }
    if let Some(state) = super::worst_case::read_state(dir)? {
        return replay_worst_case(dir, &state, run_id, trace, registry);
    }
    let manifests = Manifest::read_all(dir)?;
    let Some((mpath, any)) = manifests.first() else {
        return Err(ReplayError::NotASweep(
            dir.to_path_buf(),
            crate::store::layout::describe_without_manifest(dir),
        ));
    };
    if any.round.is_none() && run_id >= any.total_runs {
        return Err(ReplayError::OutOfRange {
            run_id,
            total: any.total_runs,
        });
    }
    let plan = Plan::from_toml_with(&any.experiment_toml, &any.experiment_source, registry)
        .map_err(|e| ReplayError::Experiment {
            path: mpath.clone(),
            message: e.to_string(),
        })?;
    let (m, part, chunk) = locate(dir, &manifests, run_id)?;
    let ledger = crate::store::ledger::read_ledger(dir, &m.shard_name()).map_err(|e| {
        ReplayError::NotOnDisk {
            run_id,
            why: e.to_string(),
        }
    })?;
    integrity::verify_part(&part, m, chunk, &ledger, Verify::Full).map_err(|why| {
        ReplayError::NotOnDisk {
            run_id,
            why: format!("{}: {why}", part.display()),
        }
    })?;
    let stored = stored_row(&part, run_id)?;
    let (mut rec, tr) = super::simulate_run(&plan, run_id, trace);
    rec.round = m.round.as_ref().map_or(0, |r| r.round);
    let columns = compare(&plan, &rec, &stored);
    Ok(Replay {
        run_id,
        part,
        columns,
        record: rec,
        trace: tr,
        normals: None,
    })
}

/// Replay a `[rare_event]` run: its input rebuilt by replaying subset simulation on the rows
/// before it ([`super::rare_event::point_normals`]), then simulated with those normals.
fn replay_rare_event(
    dir: &Path,
    state: &super::rare_event::RareEventState,
    run_id: u64,
    trace: bool,
    registry: &crate::registry::Registry,
) -> Result<Replay, ReplayError> {
    let plan = search_plan(
        dir,
        super::rare_event::STATE_FILE,
        &state.experiment_toml,
        &state.experiment_name,
        registry,
    )?;
    let (spec, z) = super::rare_event::point_normals(&plan, dir, run_id)?
        .ok_or_else(|| not_run(dir, run_id, "rare-event"))?;
    let normals = z[plan.random.len()..].to_vec();
    replay_search(dir, &plan, &state.parts, spec, Some(&normals), trace)
}

/// Replay a `[worst_case]` run: its point rebuilt by replaying the search on the rows before
/// it ([`super::worst_case::find_run`]), then simulated with the search's noise seed.
fn replay_worst_case(
    dir: &Path,
    state: &super::worst_case::WorstCaseState,
    run_id: u64,
    trace: bool,
    registry: &crate::registry::Registry,
) -> Result<Replay, ReplayError> {
    let plan = search_plan(
        dir,
        super::worst_case::STATE_FILE,
        &state.experiment_toml,
        &state.experiment_name,
        registry,
    )?;
    let spec = super::worst_case::find_run(&plan, dir, run_id)?
        .ok_or_else(|| not_run(dir, run_id, "worst-case"))?;
    replay_search(dir, &plan, &state.parts, spec, None, trace)
}

fn search_plan(
    dir: &Path,
    state_file: &str,
    toml: &str,
    name: &str,
    registry: &crate::registry::Registry,
) -> Result<Plan, ReplayError> {
    Plan::from_toml_with(toml, name, registry).map_err(|e| ReplayError::Experiment {
        path: dir.join(state_file),
        message: e.to_string(),
    })
}

fn not_run(dir: &Path, run_id: u64, kind: &str) -> ReplayError {
    ReplayError::NotOnDisk {
        run_id,
        why: format!("no step of the {kind} run in {} ran it", dir.display()),
    }
}

/// Simulate a search's run `spec` (with explicit `normals`, or its seed's stream) and compare
/// it with its row in the parts `parts` of `dir`.
fn replay_search(
    dir: &Path,
    plan: &Plan,
    parts: &[super::search::PartEntry],
    spec: crate::experiment::RunSpec,
    normals: Option<&[f64]>,
    trace: bool,
) -> Result<Replay, ReplayError> {
    let run_id = spec.run_id;
    let not_on_disk = |why: String| ReplayError::NotOnDisk { run_id, why };
    let t0 = std::time::Instant::now();
    let (metrics, tr) = match (&spec.prepared, normals) {
        (None, _) => (super::simulate::invalid_metrics(), None),
        (Some(p), Some(z)) if trace => {
            let (m, t) =
                sim::run_traced_with_normals(p, z).map_err(|e| not_on_disk(e.to_string()))?;
            (m, Some(t))
        }
        (Some(p), Some(z)) => (
            sim::run_with_normals(p, z).map_err(|e| not_on_disk(e.to_string()))?,
            None,
        ),
        (Some(p), None) if trace => {
            let (m, t) = sim::run_traced(p, spec.seed);
            (m, Some(t))
        }
        (Some(p), None) => (sim::run(p, spec.seed), None),
    };
    let rec = RunRecord::new(plan, spec, metrics, t0.elapsed().as_secs_f64());
    let runs_dir = dir.join(crate::store::layout::RUNS_DIR);
    for entry in parts {
        let part = runs_dir.join(&entry.file);
        if let Ok(stored) = stored_row(&part, run_id) {
            let columns = compare(plan, &rec, &stored);
            return Ok(Replay {
                run_id,
                part,
                columns,
                record: rec,
                trace: tr,
                normals: normals.map(<[f64]>::to_vec),
            });
        }
    }
    Err(not_on_disk("no part holds its row".into()))
}

/// The manifest of the shard that owns `run_id`, the part holding it and its chunk: the run's
/// position in its sweep's (or its round's) id list, the shard that owns that position, and
/// its chunk there.
fn locate<'m>(
    dir: &Path,
    manifests: &'m [(PathBuf, Manifest)],
    run_id: u64,
) -> Result<(&'m Manifest, PathBuf, u64), ReplayError> {
    let position = |m: &Manifest| match &m.round {
        None => Some(run_id),
        Some(r) => r.run_ids().binary_search(&run_id).ok().map(|p| p as u64),
    };
    let owner_of = |m: &Manifest| position(m).map(|p| (Shard::owner(p, m.shard_count), p));
    let Some((m, pos)) = manifests.iter().find_map(|(_, m)| {
        owner_of(m).and_then(|(owner, p)| (owner == m.shard_index).then_some((m, p)))
    }) else {
        let why = match manifests
            .iter()
            .find_map(|(_, m)| owner_of(m).map(|o| (m, o.0)))
        {
            Some((m, owner)) => format!(
                "its shard {} has no manifest in {}",
                crate::store::manifest::ShardName {
                    index: owner,
                    ..m.shard_name()
                }
                .describe(),
                dir.display()
            ),
            None => format!("no round of the adaptive sweep in {} ran it", dir.display()),
        };
        return Err(ReplayError::NotOnDisk { run_id, why });
    };
    let j = pos / m.shard_count; // Shard::run_id(j) lies in block j
    let chunk = j / m.chunk_runs.max(1);
    let shard = m.shard_name();
    let in_runs = super::part_path(dir, &shard, chunk);
    // Schema 1 kept parts in DIR.
    let in_dir = dir.join(in_runs.file_name().expect("a file name"));
    let part = [in_runs, in_dir]
        .into_iter()
        .find(|p| p.exists())
        .ok_or_else(|| ReplayError::NotOnDisk {
            run_id,
            why: format!(
                "its part (chunk {chunk} of shard {}) is missing",
                shard.describe()
            ),
        })?;
    Ok((m, part, chunk))
}

/// Each column of the replayed record beside the stored row's (but the wall time).
fn compare(plan: &Plan, rec: &RunRecord, stored: &[(String, Cell)]) -> Vec<ColumnReplay> {
    let batch = record::to_batch(&plan.plan_columns(), std::slice::from_ref(rec))
        .expect("one record makes a batch");
    let mut columns = vec![];
    for (i, field) in batch.schema().fields().iter().enumerate() {
        let name = field.name();
        if name == "wall_time_s" {
            continue;
        }
        let legacy = crate::columns::legacy_name_of(name);
        let found = stored
            .iter()
            .find(|(n, _)| n == name || Some(n.as_str()) == legacy)
            .map(|(_, c)| c.clone());
        let stored_cell = match found {
            Some(c) => c,
            // Parts before schema 3 have no `round`: a plain sweep's rows are round 0.
            None if name == "round" => Cell::U64(0),
            // A column added after the part was written: nothing stored to compare.
            None => continue,
        };
        columns.push(ColumnReplay {
            column: name.clone(),
            stored: stored_cell,
            replayed: dataset::cell(batch.column(i).as_ref(), 0),
        });
    }
    columns
}

/// The row of `run_id` in `part`, as (column, cell).
fn stored_row(part: &Path, run_id: u64) -> Result<Vec<(String, Cell)>, ReplayError> {
    let mut found = None;
    dataset::for_each_batch(part, None, |b| {
        let ids = b
            .column_by_name(crate::columns::col::RUN_ID)
            .expect("every part has run_id");
        for r in 0..b.num_rows() {
            if dataset::cell(ids.as_ref(), r) == Cell::U64(run_id) {
                found = Some(
                    b.schema()
                        .fields()
                        .iter()
                        .enumerate()
                        .map(|(i, f)| (f.name().clone(), dataset::cell(b.column(i).as_ref(), r)))
                        .collect(),
                );
            }
        }
        Ok(())
    })?;
    found.ok_or_else(|| ReplayError::NotOnDisk {
        run_id,
        why: format!("{} has no row for it", part.display()),
    })
}
