//! A search directory's state file (`_rare_event.json`, `_worst_case.json`) as data: the
//! settings, every part with its SHA-256, each cell's result once final, and what `check`
//! reports of it. Readers (`summarize`, `report`, `check`) take these types from here; the
//! executor that writes them is `crate::exec::search`.

use super::Status;
use crate::rare::{SubsetEstimate, SubsetSettings, WorstCaseResult, WorstCaseSettings};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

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
    /// Where the writer stands; for a set of shards read as one, complete only when every shard
    /// is there and complete.
    pub status: Status,
    /// For a set of shards read as one ([`crate::store::search_dir::read_set`]): the shards `K/N` not among
    /// them. Never in a state file.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_shards: Vec<String>,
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

impl<M, E> SearchState<M, E> {
    /// The status for people: the word, or the shards a set lacks.
    pub fn status_text(&self) -> String {
        status_text(self.status, &self.missing_shards)
    }
}

/// A status for people: the word, or the shards `K/N` a set lacks.
pub fn status_text(status: Status, missing_shards: &[String]) -> String {
    if missing_shards.is_empty() {
        status.to_string()
    } else {
        format!("incomplete: shard(s) {} missing", missing_shards.join(", "))
    }
}

fn is_zero(x: &u64) -> bool {
    *x == 0
}

pub(crate) fn whole() -> String {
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
    /// Which repetition of its grid point × controller it is (0 without repetitions; not
    /// written then, so that such a state file reads as before).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub repetition: u64,
    /// The algorithm's inputs per point.
    pub dims: u64,
    /// The seed its algorithm draws from (a string, as `master_seed`).
    pub seed: String,
    /// The result, once final.
    pub result: Option<E>,
    /// The directory it was read from (set by [`read_set`](crate::store::search_dir::read_set); not stored).
    #[serde(skip)]
    pub dir: Option<PathBuf>,
}

/// What `check` reports of a search directory.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SearchCheck {
    /// "rare-event" or "worst-case".
    pub kind: String,
    pub experiment_name: String,
    /// The state file's status (of a set: complete only when every shard is there and
    /// complete).
    pub status: Status,
    /// Of a set of shards: the shards `K/N` not among them.
    pub missing_shards: Vec<String>,
    pub parts: u64,
    /// Parts whose bytes differ from their record (or files that should not be there), with
    /// why.
    pub bad_parts: Vec<BadFile>,
    pub runs: u64,
    pub cells: u64,
    /// Cells whose result is final.
    pub cells_done: u64,
    /// Every part intact and every cell's result final.
    pub complete: bool,
    /// Some part (or a file beside them) is not what its record says.
    pub corrupt: bool,
    /// The shards (1-based) to run again: those missing and those not complete (their cells
    /// unfinished, or their state not `complete`). A search decides its runs as it goes, so
    /// there is no count of missing runs as a sweep has.
    pub shards_to_resubmit: Vec<u64>,
    /// Each shard's state, in the order of the directories named.
    pub shards: Vec<SearchShard>,
}

/// One shard of a search as `check` found it.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SearchShard {
    pub index: u64,
    pub count: u64,
    pub directory: String,
    pub status: Status,
    pub cells: u64,
    pub cells_done: u64,
}

/// A file of a search directory that is not what its record says, and why.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct BadFile {
    pub file: String,
    pub problem: String,
}

impl BadFile {
    pub fn new(file: impl Into<String>, problem: impl Into<String>) -> BadFile {
        BadFile {
            file: file.into(),
            problem: problem.into(),
        }
    }
}

// The two kinds of search.

/// The method's part of `_rare_event.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RareEventMethod {
    pub settings: SubsetSettings,
    /// The measurement noise is part of the input.
    pub noise: bool,
}

/// What `_rare_event.json` holds.
pub type RareEventState = SearchState<RareEventMethod, SubsetEstimate>;

/// One cell of it.
pub type RareEventCellState = CellState<SubsetEstimate>;

/// One side of the box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BoxAxis {
    pub axis: String,
    /// The distribution as the file gave it, e.g. `uniform [-0.2, 0.2]`.
    pub bounds: String,
}

/// The method's part of `_worst_case.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstCaseMethod {
    pub settings: WorstCaseSettings,
    /// The seed of the noise realisation every run shares (a string, as `master_seed`).
    pub noise_seed: String,
    /// The searched box, in the order of a point's coordinates.
    #[serde(rename = "box")]
    pub bounds: Vec<BoxAxis>,
}

/// A cell's result: the search's, with the worst point as a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstCaseOutcome {
    #[serde(flatten)]
    pub search: WorstCaseResult,
    /// The run id of the worst point (`skidlab replay DIR ID` re-simulates it).
    pub best_run_id: u64,
    /// Its axis values, `key=value`, grid axes included.
    pub best_values: Vec<String>,
}

impl WorstCaseOutcome {
    /// The worst point's values of the searched axes of `method`'s box only (`key=value`): the
    /// grid's are the cell's own.
    pub fn box_values<'a>(&'a self, method: &WorstCaseMethod) -> Vec<&'a str> {
        self.best_values
            .iter()
            .filter(|v| {
                v.split_once('=')
                    .is_some_and(|(k, _)| method.bounds.iter().any(|b| b.axis == k))
            })
            .map(String::as_str)
            .collect()
    }
}

/// What `_worst_case.json` holds.
pub type WorstCaseState = SearchState<WorstCaseMethod, WorstCaseOutcome>;

/// One cell of it.
pub type WorstCaseCellState = CellState<WorstCaseOutcome>;
