//! Running a `[rare_event]` experiment: subset simulation ([`crate::rare::subset`]) in every
//! cell (grid point × controller), driven by the search executor ([`super::search`]): one part
//! per batch step, `runs/part-ss-bSSSSSS.parquet`, of ordinary run rows with `ss_*` columns,
//! and `_rare_event.json` with the settings, the parts' hashes and each cell's estimate.
//!
//! A point's standard normal input is never stored: it is a function of the cell's seed, the
//! point's index and the margins before it, so `--resume` and [`point_normals`] rebuild it by
//! replaying the algorithm on the rows on disk.
//!
//! Memory: each live cell holds at most 3·N_c vectors of its dimension (see
//! [`crate::rare::subset`]); with the measurement noise as input that is 6 normals per
//! controller update, 48 000 for the paper's 40 s at a 5 ms hold, so 115 MB per cell at
//! N_c = 100.

use super::search::{self, Algorithm, Cell, Job, Kind, Place};
use crate::experiment::plan::SubsetTag;
use crate::experiment::{Plan, RunSpec};
use crate::rare::{Point, Subset, SubsetError, SubsetEstimate};
use crate::seeds;
use std::path::Path;
use std::sync::atomic::AtomicBool;

pub use super::search::{
    PartEntry, SearchCheck as RareEventCheck, SearchError, SearchObserver as RareEventObserver,
    SearchOptions as RareEventOptions, SearchReport as RareEventReport,
};
pub use crate::store::search_state::{
    RareEventCellState as CellState, RareEventMethod, RareEventState,
};

/// The state file in a rare-event directory.
pub const STATE_FILE: &str = crate::store::layout::RARE_EVENT_STATE_FILE;

/// Format tag of [`STATE_FILE`].
pub const STATE_FORMAT: &str = crate::store::layout::RARE_EVENT_STATE_FORMAT;

/// A rare-event directory.
pub const KIND: Kind = Kind {
    files: crate::store::layout::RARE_EVENT_FILES,
    purpose: seeds::Purpose::RareEvent,
    stage_name: "level",
};

/// Subset simulation in one cell: the algorithm and how many of a point's coordinates are
/// random axes (the rest are the noise's normals).
#[derive(Debug)]
pub struct SubsetCell {
    subset: Subset,
    axes: usize,
}

impl Algorithm for SubsetCell {
    type Result = SubsetEstimate;
    type Error = SubsetError;

    fn is_done(&self) -> bool {
        self.subset.is_done()
    }

    fn batch_indices(&mut self) -> Vec<u64> {
        self.points().iter().map(|p| p.index).collect()
    }

    fn batch_jobs(&mut self, plan: &Plan, place: Place) -> Vec<Job> {
        let (axes, seed) = (self.axes, self.subset.seed());
        self.points()
            .iter()
            .map(|p| Job {
                spec: spec_of(plan, place, seed, axes, p),
                normals: Some((p.z.clone(), axes)),
            })
            .collect()
    }

    fn observe(&mut self, g: &[f64]) -> Result<(), SubsetError> {
        self.subset.observe(g)
    }

    fn result(&self, _: &Plan, _: Place) -> SubsetEstimate {
        self.subset.estimate()
    }

    fn dims(&self) -> usize {
        self.subset.dims()
    }

    fn seed(&self) -> u64 {
        self.subset.seed()
    }

    fn stage(&self) -> u64 {
        self.subset.level() as u64
    }

    fn max_runs(&self) -> u64 {
        self.subset.settings().max_runs()
    }
}

impl SubsetCell {
    fn points(&mut self) -> Vec<Point> {
        self.subset
            .next_batch()
            .map(<[Point]>::to_vec)
            .unwrap_or_default()
    }
}

/// The seed a cell's normals derive from.
pub fn cell_seed(master: u64, cell: u64) -> u64 {
    search::cell_seed(master, KIND.purpose, cell)
}

/// The cells' algorithms, fresh; with `vectors` false their points carry no vectors
/// ([`Subset::without_vectors`]: enough to replay recorded margins, not to simulate).
fn cells(plan: &Plan, vectors: bool) -> Result<Vec<Cell<SubsetCell>>, SearchError> {
    let re = plan
        .layout
        .rare_event()
        .ok_or(SearchError::NoSection(KIND.files.section))?;
    let nc = plan.controllers.len() as u64;
    Place::all(plan)
        .into_iter()
        .map(|place| {
            let axes = plan.random.len();
            let seed = cell_seed(plan.seed, place.index(plan));
            let dims = cell_dims(plan, re, nc, place);
            let subset = Subset::new(re.settings.clone(), dims, seed)
                .map_err(|e| SearchError::Cell {
                    cell: place.name(plan),
                    message: format!("{e} (give it random axes or noise)"),
                })?
                .always_moving(axes);
            let subset = if vectors {
                subset
            } else {
                subset.without_vectors()
            };
            Ok(Cell {
                place,
                algo: SubsetCell { subset, axes },
            })
        })
        .collect()
}

/// The inputs of `place`'s cell: its random axes' coordinates, then (with `re.noise`) the
/// noise's normals of its run.
fn cell_dims(
    plan: &Plan,
    re: &crate::experiment::rare_event::RareEvent,
    nc: u64,
    place: Place,
) -> usize {
    let template =
        plan.run_spec((place.grid_index * plan.replicates) * nc + place.controller as u64);
    let noise_len = match (&template.prepared, re.noise) {
        (Some(p), true) => p.noise_normals(),
        _ => 0,
    };
    plan.random.len() + noise_len
}

/// The most memory the cells' samples take in a process that runs shard `shard`'s cells
/// (`None` without a `[rare_event]`): each cell holds at most 3·N·p0 vectors of its inputs (the
/// chains' states, the batch in flight, and the level's best samples so far; see [`Subset`]),
/// 8 bytes a number, and every cell of a shard is in flight together.
pub fn memory_bound_bytes(plan: &Plan, shard: crate::store::Shard) -> Option<u64> {
    let re = plan.layout.rare_event()?;
    let nc = plan.controllers.len() as u64;
    let vectors = 3 * re.settings.chains() as u64;
    // Repetitions of a grid point × controller share its inputs' count.
    let mut dims = std::collections::BTreeMap::new();
    Some(
        Place::all(plan)
            .into_iter()
            .filter(|place| place.index(plan) % shard.count == shard.index - 1)
            .map(|place| {
                let d = *dims
                    .entry((place.grid_index, place.controller))
                    .or_insert_with(|| cell_dims(plan, re, nc, place));
                vectors * d as u64 * 8
            })
            .sum(),
    )
}

/// The run of one point.
fn spec_of(plan: &Plan, place: Place, cell_seed: u64, axes: usize, p: &Point) -> RunSpec {
    let tag = SubsetTag {
        level: p.level as u64,
        chain: p.chain as u64,
        step: p.step as u64,
        parent_run: p.parent.map(|q| place.run_id(plan, q)),
    };
    // The seed of the point's own normals (see `Subset`): its cell's seed and its index.
    let seed = seeds::run_seed(cell_seed, p.index);
    plan.rare_event_spec(place.run_id(plan, p.index), &p.z[..axes], seed, tag)
}

/// The search in `dir` (if any) verified against its parts ([`search::verify`]): the stray
/// files in its `runs/`, or the first problem.
pub fn verify(
    dir: &Path,
    registry: &crate::registry::Registry,
) -> Result<Option<Vec<String>>, SearchError> {
    // Verification feeds the rows' margins back and never simulates, so its points need no
    // vectors: that skips drawing `dims` normals per run on disk, most of the time a
    // `summarize` or `check` of a large search took.
    let bare = |plan: &Plan| cells(plan, false);
    search::verify_dir::<_, RareEventMethod>(dir, &KIND, registry, bare)
}

/// Read `_rare_event.json`, if `dir` has one.
pub fn read_state(dir: &Path) -> Result<Option<RareEventState>, SearchError> {
    Ok(search::read_state(dir, &KIND.files)?)
}

/// Run (or resume) `plan`'s `[rare_event]` into `opts.out_dir`, stopping cleanly after the
/// step in flight when `interrupt` becomes true.
pub fn run_rare_event(
    plan: &Plan,
    opts: &RareEventOptions,
    obs: &dyn RareEventObserver,
    interrupt: &AtomicBool,
) -> Result<RareEventReport, SearchError> {
    let re = plan
        .layout
        .rare_event()
        .ok_or(SearchError::NoSection(KIND.files.section))?;
    let method = RareEventMethod {
        settings: re.settings.clone(),
        noise: re.noise,
    };
    search::run(
        plan,
        &KIND,
        method,
        cells(plan, true)?,
        opts,
        obs,
        interrupt,
    )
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
) -> Result<Option<PointRun>, SearchError> {
    let Some(state) = read_state(dir)? else {
        return Ok(None);
    };
    let job = search::find_job(
        plan,
        dir,
        &state.shard,
        &state.parts,
        cells(plan, true)?,
        wanted,
    )?;
    Ok(job.map(|j| (j.spec, j.normals.expect("subset runs carry normals").0)))
}

/// Verify every part of the rare-event run in `dir` against its recorded SHA-256. `None` if
/// `dir` holds no rare-event run.
pub fn check(dir: &Path) -> Result<Option<RareEventCheck>, SearchError> {
    Ok(search::check(dir, &KIND.files)?)
}
