//! Running a `[worst_case]` experiment: a search for the smallest margin `g`
//! ([`crate::rare::worst_case`]) in every cell (grid point × controller), driven by the search
//! executor ([`super::search`]): one part per batch step, `runs/part-wc-bSSSSSS.parquet`, of
//! ordinary run rows (`replicate` = the point's index in its search), and `_worst_case.json`
//! with the settings, the parts' hashes and each cell's result: the worst point found (its run
//! id and axis values), its `g`, the best `g` against runs spent.
//!
//! A point's coordinates are never stored: they are a function of the cell's seed and the
//! margins before them, so `--resume` and [`find_run`] rebuild them by replaying the search
//! on the rows on disk. Memory: a cell holds its CMA-ES state (a d × d matrix) and one batch.

use super::search::{self, Algorithm, Cell, Job, Kind, Place};
use crate::experiment::{Plan, RunSpec};
use crate::rare::WorstCase;
use crate::seeds;
use std::path::Path;
use std::sync::atomic::AtomicBool;

pub use super::search::{
    SearchCheck as WorstCaseCheck, SearchError, SearchObserver as WorstCaseObserver,
    SearchOptions as WorstCaseOptions, SearchReport as WorstCaseReport,
};
pub use crate::store::search_state::{
    BoxAxis, WorstCaseCellState as CellState, WorstCaseMethod, WorstCaseOutcome, WorstCaseState,
};

/// The state file in a worst-case directory.
pub const STATE_FILE: &str = crate::store::layout::WORST_CASE_STATE_FILE;

/// Format tag of [`STATE_FILE`].
pub const STATE_FORMAT: &str = crate::store::layout::WORST_CASE_STATE_FORMAT;

/// A worst-case directory.
pub const KIND: Kind = Kind {
    files: crate::store::layout::WORST_CASE_FILES,
    purpose: seeds::Purpose::WorstCase,
    stage_name: "batch",
};

/// The search in one cell, and the noise seed its runs share.
#[derive(Debug)]
pub struct BoxSearch {
    search: WorstCase,
    noise_seed: u64,
}

impl BoxSearch {
    fn spec(&self, plan: &Plan, place: Place, index: u64, u: &[f64]) -> RunSpec {
        plan.worst_case_spec(place.run_id(plan, index), u, self.noise_seed)
    }
}

impl Algorithm for BoxSearch {
    type Result = WorstCaseOutcome;
    type Error = crate::rare::WorstCaseError;

    fn is_done(&self) -> bool {
        self.search.is_done()
    }

    fn batch_indices(&mut self) -> Vec<u64> {
        let batch = self.search.next_batch().unwrap_or_default();
        batch.iter().map(|c| c.index).collect()
    }

    fn batch_jobs(&mut self, plan: &Plan, place: Place) -> Vec<Job> {
        let batch = self.search.next_batch().unwrap_or_default().to_vec();
        batch
            .iter()
            .map(|c| Job {
                spec: self.spec(plan, place, c.index, &c.u),
                normals: None,
            })
            .collect()
    }

    fn observe(&mut self, g: &[f64]) -> Result<(), crate::rare::WorstCaseError> {
        self.search.observe(g)
    }

    fn result(&self, plan: &Plan, place: Place) -> WorstCaseOutcome {
        let search = self.search.result();
        let best_run_id = place.run_id(plan, search.best_index);
        let best_values = if search.best_u.len() == plan.random.len() {
            self.spec(plan, place, search.best_index, &search.best_u)
                .axis_values
                .iter()
                .map(|(a, v)| format!("{}={v}", a.key()))
                .collect()
        } else {
            vec![]
        };
        WorstCaseOutcome {
            search,
            best_run_id,
            best_values,
        }
    }

    fn dims(&self) -> usize {
        self.search.dims()
    }

    fn seed(&self) -> u64 {
        self.search.seed()
    }

    fn stage(&self) -> u64 {
        let s = self.search.settings();
        self.search.spent() / s.population_for(self.search.dims()).max(1)
    }

    fn max_runs(&self) -> u64 {
        self.search.settings().budget_runs
    }
}

/// The seed a cell's search draws from.
pub fn cell_seed(master: u64, cell: u64) -> u64 {
    search::cell_seed(master, KIND.purpose, cell)
}

fn section(plan: &Plan) -> Result<&crate::experiment::worst_case::WorstCase, SearchError> {
    plan.layout
        .worst_case()
        .ok_or(SearchError::NoSection(KIND.files.section))
}

/// The cells' searches, fresh.
fn cells(plan: &Plan) -> Result<Vec<Cell<BoxSearch>>, SearchError> {
    let wc = section(plan)?;
    Place::all(plan)
        .into_iter()
        .map(|place| {
            let seed = cell_seed(plan.seed, place.index(plan));
            let search =
                WorstCase::new(wc.settings.clone(), plan.random.len(), seed).map_err(|e| {
                    SearchError::Cell {
                        cell: place.name(plan),
                        message: e.to_string(),
                    }
                })?;
            Ok(Cell {
                place,
                algo: BoxSearch {
                    search,
                    noise_seed: wc.noise_seed,
                },
            })
        })
        .collect()
}

/// The search in `dir` (if any) verified against its parts ([`search::verify`]): the stray
/// files in its `runs/`, or the first problem.
pub fn verify(
    dir: &Path,
    registry: &crate::registry::Registry,
) -> Result<Option<Vec<String>>, SearchError> {
    search::verify_dir::<_, WorstCaseMethod>(dir, &KIND, registry, cells)
}

/// Read `_worst_case.json`, if `dir` has one.
pub fn read_state(dir: &Path) -> Result<Option<WorstCaseState>, SearchError> {
    Ok(search::read_state(dir, &KIND.files)?)
}

/// Run (or resume) `plan`'s `[worst_case]` into `opts.out_dir`, stopping cleanly after the
/// step in flight when `interrupt` becomes true.
pub fn run_worst_case(
    plan: &Plan,
    opts: &WorstCaseOptions,
    obs: &dyn WorstCaseObserver,
    interrupt: &AtomicBool,
) -> Result<WorstCaseReport, SearchError> {
    let wc = section(plan)?;
    let method = WorstCaseMethod {
        settings: wc.settings.clone(),
        noise_seed: wc.noise_seed.to_string(),
        bounds: plan
            .random
            .iter()
            .map(|r| BoxAxis {
                axis: r.axis.key().into(),
                bounds: r.dist.describe(),
            })
            .collect(),
    };
    search::run(plan, &KIND, method, cells(plan)?, opts, obs, interrupt)
}

/// The spec of run `wanted` of the worst-case search in `dir`, rebuilt by replaying the
/// searches on the rows on disk up to it. `None` if no part holds that run.
pub fn find_run(plan: &Plan, dir: &Path, wanted: u64) -> Result<Option<RunSpec>, SearchError> {
    let Some(state) = read_state(dir)? else {
        return Ok(None);
    };
    let job = search::find_job(plan, dir, &state.shard, &state.parts, cells(plan)?, wanted)?;
    Ok(job.map(|j| j.spec))
}

/// Verify every part of the worst-case search in `dir` against its recorded SHA-256. `None`
/// if `dir` holds none.
pub fn check(dir: &Path) -> Result<Option<WorstCaseCheck>, SearchError> {
    Ok(search::check(dir, &KIND.files)?)
}
