//! The vocabulary of a search: what tells its kinds of directory apart, its errors, a cell's
//! place and seed, the [`Algorithm`] trait every method implements, and the options and
//! progress the driver ([`super::run`]) reports. Apart from the driver, so that the state file
//! ([`super::state`]) uses these without using it.

use crate::exec::error::RunnerError;
use crate::experiment::{Plan, RunSpec};
use crate::seeds;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What tells one kind of search from another: its files on disk, and what its cells run.
#[derive(Clone, Copy, Debug)]
pub struct Kind {
    /// The state file, lock and part names ([`crate::store::layout::SearchFiles`]).
    pub files: crate::store::layout::SearchFiles,
    /// Seeds of the cells' algorithms come from this purpose's stream.
    pub purpose: seeds::Purpose,
    /// What a cell's [`Algorithm::stage`] counts, in progress lines: "level", "batch".
    pub stage_name: &'static str,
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
        status: crate::store::Status,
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
    #[error("{path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("{path}: {message}; the parts are intact: `skidlab run … --resume` rewrites the results from them")]
    Edited { path: PathBuf, message: String },
    #[error("cell {cell}: {message}")]
    Cell { cell: String, message: String },
    /// A cell's algorithm refused the batch's `g` (its own typed error is the source).
    #[error("cell {cell}: {source}")]
    Observe {
        cell: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Reading the directory's state (or a set of shards' states) failed.
    #[error(transparent)]
    Dir(#[from] crate::store::search_dir::SearchDirError),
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
            | SearchError::Version { .. }
            | SearchError::OtherShard { .. } => true,
            SearchError::Corrupt { .. }
            | SearchError::Edited { .. }
            | SearchError::Cell { .. }
            | SearchError::Observe { .. } => false,
            SearchError::Dir(e) => e.is_usage(),
            SearchError::Runner(e) => e.is_usage(),
        }
    }
}

/// Where a cell sits in the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Place {
    pub grid_index: u64,
    pub controller: usize,
    /// Which of the layout's independent repetitions of the cell ([`Layout::repetitions`]).
    ///
    /// [`Layout::repetitions`]: crate::experiment::Layout::repetitions
    pub repetition: u64,
}

impl Place {
    /// The run id of the cell's point `index` (the plain layout, `replicate` = the
    /// repetition's block of `replicates / repetitions` indices, then `index`).
    pub fn run_id(&self, plan: &Plan, index: u64) -> u64 {
        let block = plan.replicates / plan.layout.repetitions();
        (self.grid_index * plan.replicates + self.repetition * block + index)
            * plan.controllers.len() as u64
            + self.controller as u64
    }

    /// "controller at key=value, …" (", repetition r of K" with repetitions).
    pub fn name(&self, plan: &Plan) -> String {
        let grid = grid_labels(plan, self.grid_index);
        let name = plan.controllers[self.controller].name();
        let mut s = if grid.is_empty() {
            name.to_string()
        } else {
            format!("{name} at {}", grid.join(", "))
        };
        let k = plan.layout.repetitions();
        if k > 1 {
            s += &format!(", repetition {} of {k}", self.repetition + 1);
        }
        s
    }

    /// The cell's index among all cells (grid-major, then controller, then repetition).
    pub fn index(&self, plan: &Plan) -> u64 {
        (self.grid_index * plan.controllers.len() as u64 + self.controller as u64)
            * plan.layout.repetitions()
            + self.repetition
    }

    /// Every cell of `plan`, in [`Place::index`] order.
    pub fn all(plan: &Plan) -> Vec<Place> {
        let k = plan.layout.repetitions();
        (0..plan.grid_points())
            .flat_map(|grid_index| {
                (0..plan.controllers.len()).flat_map(move |controller| {
                    (0..k).map(move |repetition| Place {
                        grid_index,
                        controller,
                        repetition,
                    })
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
    /// What [`Algorithm::observe`] refuses (the algorithm's own error, kept as the source).
    type Error: std::error::Error + Send + Sync + 'static;
    fn is_done(&self) -> bool;
    /// The indices (in the cell) of the batch in flight, asking for the next if none is.
    fn batch_indices(&mut self) -> Vec<u64>;
    /// The runs of the batch in flight.
    fn batch_jobs(&mut self, plan: &Plan, place: Place) -> Vec<Job>;
    /// The batch's `g`, in its order.
    fn observe(&mut self, g: &[f64]) -> Result<(), Self::Error>;
    /// The result (final once done).
    fn result(&self, plan: &Plan, place: Place) -> Self::Result;
    /// Inputs per point, and the seed it draws from.
    fn dims(&self) -> usize;
    fn seed(&self) -> u64;
    /// How far the cell has got: a subset simulation's level, a worst-case search's batches.
    fn stage(&self) -> u64;
    /// The most runs the cell can use (its budget).
    fn max_runs(&self) -> u64;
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
    /// With `--resume`: the first part that failed verification (its file, why), moved with
    /// every later part into `_corrupt/`, whose steps were then redone.
    pub redone_from: Option<(String, String)>,
    /// Where the search stood after its last step (none if no step ran).
    pub last: Option<SearchProgress>,
}

/// Where a search stands after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchProgress {
    /// Runs on disk (this process's and a resumed run's).
    pub runs: u64,
    /// The most runs the shard's cells can use (their budgets): `runs` cannot pass it.
    pub max_runs: u64,
    /// Runs simulated by this process, and its seconds doing so (the rate's clock).
    pub runs_now: u64,
    pub elapsed_s: f64,
    pub cells: usize,
    pub open_cells: usize,
    /// The furthest stage of any cell (a level, or a batch; see `stage_name`).
    pub stage: u64,
    pub stage_name: &'static str,
}

/// Progress callbacks, no-op by default.
pub trait SearchObserver: Sync {
    /// After each part.
    fn on_step(&self, _p: &SearchProgress) {}
}

impl SearchObserver for crate::exec::Quiet {}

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
