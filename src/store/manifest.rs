//! The manifest of a sweep's shard: what produced the rows beside it, and how far it got.
//! Stored as `_manifest-sKKKKofNNNN.json` (the leading underscore keeps pyarrow/pandas dataset
//! readers from taking it for data).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format tag of manifests.
pub const FORMAT: &str = "skidlab-sweep/1";

/// One shard's manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub skidlab_version: String,
    /// `git describe --dirty` revision of the skidlab build, if known.
    pub git_revision: Option<String>,
    /// `rustc --version` of the build.
    #[serde(default)]
    pub rustc_version: Option<String>,
    /// Target triple and the SIMD instruction set batched runs used where the shard started.
    #[serde(default)]
    pub target: Option<String>,
    #[serde(default)]
    pub simd: Option<String>,
    pub schema_version: u32,
    pub experiment_name: String,
    /// Where the experiment came from (path or `<built-in default>`).
    pub experiment_source: String,
    /// The experiment's identity: the hash of what determines its rows
    /// ([`crate::experiment::Plan::hash`]), hex. Shards, resumes and merges must agree on it.
    /// (Before 0.3.0 it was the hash of the text, now `experiment_text_hash`.)
    pub experiment_hash: String,
    /// FNV-1a 64 of `experiment_toml`, hex: which text this was (provenance only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_text_hash: Option<String>,
    /// What `experiment_hash` hashes ([`crate::experiment::Plan::identity`]): lets a mismatch
    /// name the fields that differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_identity: Option<serde_json::Value>,
    /// The experiment file's full text.
    pub experiment_toml: String,
    /// Written as a string (JSON readers outside Rust lose integers above 2⁵³); a number, as
    /// manifests before 0.3.0 wrote it, reads too.
    #[serde(with = "u64_as_string")]
    pub master_seed: u64,
    /// Runs in the whole sweep.
    pub total_runs: u64,
    /// 1-based shard index.
    pub shard_index: u64,
    pub shard_count: u64,
    /// Runs in this shard.
    pub shard_runs: u64,
    /// Runs per part file (resume keeps it).
    pub chunk_runs: u64,
    /// Set by [`Manifest::read_all`] when the file's `chunk_runs` was contradicted by every
    /// part of the shard (the manifest was edited, and the parts, which record the chunk size
    /// they were written with, agree on another): the file's value, while `chunk_runs` holds
    /// the parts'. Never written; `--resume` writes the parts' value back.
    #[serde(skip)]
    pub chunk_runs_in_file: Option<u64>,
    /// Columns of every axis this experiment varies (grid and random).
    pub varied_columns: Vec<String>,
    /// Columns of its grid axes: what summaries group by by default (random axes take a new
    /// value in every sample, so they are averaged over, not grouped by).
    #[serde(default)]
    pub grid_columns: Vec<String>,
    pub controllers: Vec<String>,
    /// "running", "interrupted" (stopped by a signal; finish with `--resume`) or "complete".
    pub status: super::status::Status,
    /// Rows written so far by this shard.
    pub completed_runs: u64,
    /// Unix time the shard started and last updated, s.
    pub started_unix_s: u64,
    pub updated_unix_s: u64,
    /// In an adaptive sweep: the round this shard belongs to and the runs that round plans
    /// (the shard's runs are the plan's, split as a plain sweep's ids are). Absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub round: Option<crate::adaptive::RoundPlan>,
    /// In an adaptive sweep: its settings (also in `experiment_toml`; here for readers of the
    /// manifest alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<crate::adaptive::AdaptiveSettings>,
    /// Worker threads of the last process that wrote this shard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<u64>,
    /// The runs of this shard whose traces it writes (the experiment's `traces` and `--trace`'s
    /// that fall in the shard), ascending. Each trace's SHA-256 goes to the shard's trace
    /// ledger before the file takes its name, and `check` and every reader verify it.
    /// `None` in manifests written before trace checksums (0.4.0 before this field): their
    /// traces are read unverified, and `check` says so.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traces: Option<Vec<u64>>,
}

pub use super::layout::ShardName;

impl Manifest {
    /// The shard (and round) this manifest describes.
    pub fn shard_name(&self) -> ShardName {
        ShardName {
            round: self.round.as_ref().map(|r| r.round),
            index: self.shard_index,
            count: self.shard_count,
        }
    }

    /// The id of the shard's `j`-th run: [`super::Shard::run_id`] over the sweep's ids, or,
    /// in a round, over the positions of the round's run list.
    pub fn run_id(&self, j: u64) -> Option<u64> {
        let shard = super::Shard::new(self.shard_index, self.shard_count).ok()?;
        match &self.round {
            None => Some(shard.run_id(j)),
            Some(r) => r.run_id(shard.run_id(j)),
        }
    }

    /// The shard-local index of run `run_id`, if this shard owns it (the inverse of
    /// [`Manifest::run_id`]).
    pub fn local_index(&self, run_id: u64) -> Option<u64> {
        let n = self.shard_count.max(1);
        // Run j of a shard is j·N + (an offset below N): j = position / N.
        let position = match &self.round {
            None => run_id,
            Some(r) => r.run_ids().binary_search(&run_id).ok()? as u64,
        };
        (super::Shard::owner(position, n) == self.shard_index && position / n < self.shard_runs)
            .then_some(position / n)
    }

    /// What [`Manifest::chunk_runs_in_file`] means for the user, if set: one sentence.
    pub fn chunk_runs_note(&self, path: &Path) -> Option<String> {
        let file = self.chunk_runs_in_file?;
        Some(format!(
            "{}: it says chunk_runs = {file}, but every part of shard {} was written with {} runs per part (the manifest was edited): its parts are verified as chunks of {}, and `skidlab run … --resume` writes {} back",
            path.display(),
            self.shard_name().describe(),
            self.chunk_runs,
            self.chunk_runs,
            self.chunk_runs
        ))
    }

    /// Read one manifest.
    pub fn read(path: &Path) -> Result<Manifest, ManifestError> {
        let io = |source| ManifestError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut text = String::new();
        std::io::Read::read_to_string(
            &mut super::layout::open_regular(path).map_err(io)?,
            &mut text,
        )
        .map_err(io)?;
        serde_json::from_str(&text).map_err(|e| ManifestError::Corrupt {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }
}

/// Errors reading manifests.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("reading {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a skidlab manifest: {message}")]
    Corrupt { path: PathBuf, message: String },
}

/// Seconds since the Unix epoch.
pub fn now_unix_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// A `u64` written as a JSON string and read from a string or a number.
mod u64_as_string {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &u64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.to_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Either {
            Number(u64),
            Text(String),
        }
        match Either::deserialize(d)? {
            Either::Number(n) => Ok(n),
            Either::Text(t) => t.parse().map_err(|_| {
                serde::de::Error::custom(format!(
                    "master_seed: {t:?} is not a whole number from 0 to 2^64 − 1"
                ))
            }),
        }
    }
}
