//! An adaptive sweep's state file, `_adaptive.json`, as data and on disk: the settings, every
//! round planned so far and, once no round is needed, the boundary table. The driver that
//! plans the rounds and computes this state is `crate::exec::adaptive`; readers (`summarize`,
//! `check`) take it from here.

use super::layout::{adaptive_state_path, read_state_json, StateFileRead};
use super::sink::{write_bytes_atomic, SinkError};
use super::Status;
use crate::adaptive::{AdaptiveSettings, Boundary};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What `_adaptive.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveState {
    /// [`super::layout::ADAPTIVE_STATE_FORMAT`].
    pub format: String,
    pub experiment_name: String,
    pub experiment_hash: String,
    pub settings: AdaptiveSettings,
    /// Every round planned so far.
    pub rounds: Vec<RoundSummary>,
    /// Running, or complete (no round is needed).
    pub status: Status,
    /// Runs over all rounds planned so far.
    pub planned_runs: u64,
    /// The boundaries found, once complete (refined sweeps only).
    #[serde(default)]
    pub boundaries: Vec<Boundary>,
}

/// One round in [`AdaptiveState`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RoundSummary {
    pub round: u64,
    /// Cells given runs.
    pub cells: u64,
    /// Cells new in this round (coarse points in round 0, midpoints after).
    pub new_cells: u64,
    pub runs: u64,
}

/// Errors reading or writing `_adaptive.json`.
#[derive(Debug, thiserror::Error)]
pub enum AdaptiveStateError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not an adaptive state file: {message}")]
    Corrupt { path: PathBuf, message: String },
    /// The sweep directory could not be made.
    #[error("{source}")]
    CreateDir { source: std::io::Error },
    #[error(transparent)]
    Write(#[from] SinkError),
}

/// Read `_adaptive.json`, if `dir` has one.
pub fn read(dir: &Path) -> Result<Option<AdaptiveState>, AdaptiveStateError> {
    let path = adaptive_state_path(dir);
    read_state_json(&path).map_err(|e| match e {
        StateFileRead::Io(source) => AdaptiveStateError::Io { path, source },
        StateFileRead::Json(e) => AdaptiveStateError::Corrupt {
            path,
            message: e.to_string(),
        },
    })
}

/// Write `state` as `dir`'s `_adaptive.json` (atomically: a reader sees the old file or the
/// whole new one), making `dir` if need be.
pub fn write(dir: &Path, state: &AdaptiveState) -> Result<(), AdaptiveStateError> {
    std::fs::create_dir_all(dir).map_err(|source| AdaptiveStateError::CreateDir { source })?;
    write_bytes_atomic(
        &adaptive_state_path(dir),
        &serde_json::to_vec_pretty(state).expect("the state serialises"),
    )?;
    Ok(())
}
