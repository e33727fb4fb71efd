//! What stops a sweep (a failing run never does).

use crate::store::manifest::ManifestError;
use crate::store::sink::SinkError;
use std::path::PathBuf;

/// Errors that stop a sweep (a failing run never does).
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    #[error("{dir} already holds shard {shard} of experiment \"{name}\" ({status}); pass --resume to finish it, or choose another --out")]
    Exists {
        dir: PathBuf,
        shard: String,
        name: String,
        status: crate::store::Status,
    },
    #[error("{dir} holds results of a different experiment (\"{name}\", hash {found}; this one is {expected}){differences}; choose another --out, or restore those values to resume (the text it was run with is in its manifests, `experiment_toml`)")]
    Mismatch {
        dir: PathBuf,
        name: String,
        found: String,
        expected: String,
        /// ": they differ in …" (empty when the directory's manifests do not say).
        differences: String,
    },
    #[error("{dir} holds a sweep split into {found} shard(s) ({example}); one directory holds one shard count: run with --shard K/{found} (K = 1..{found}), or choose another --out")]
    ShardCount {
        dir: PathBuf,
        found: u64,
        example: String,
    },
    #[error("{dir} holds {what}: another run's, which this one never writes into (nothing was changed); choose another --out")]
    Claimed { dir: PathBuf, what: String },
    #[error("{dir} holds part files that no manifest accounts for (e.g. {example}); they may be another sweep's rows and are never adopted: move them away, or choose another --out")]
    Orphans { dir: PathBuf, example: String },
    #[error("{path}: the manifest's `{field}` is {found}, but the experiment and --shard give {expected}; the manifest does not describe this sweep (nothing was changed): restore it, or choose another --out")]
    ManifestDisagrees {
        path: PathBuf,
        field: &'static str,
        found: String,
        expected: String,
    },
    #[error("{path}: written by skidlab {found} (schema {schema}); this is skidlab {ours} (schema {ours_schema}), and one sweep's rows must come from one version: finish it with skidlab {found}, or start afresh in another --out (`check` and `summarize` still read it)")]
    Version {
        path: PathBuf,
        found: String,
        schema: u32,
        ours: String,
        ours_schema: u32,
    },
    #[error("{path} is held by {holder}: another skidlab is writing this shard; wait for it, or stop it first")]
    Locked { path: PathBuf, holder: String },
    /// An I/O failure on the output, naming what was being done.
    #[error("{what} {path}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Dataset(#[from] crate::store::dataset::DatasetError),
    #[error(transparent)]
    Trace(#[from] crate::store::trace_file::TraceFileError),
    #[error("building the rows of {path}")]
    Batch {
        path: PathBuf,
        source: arrow_schema::ArrowError,
    },
    #[error(transparent)]
    Sink(#[from] SinkError),
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    #[error("creating the thread pool: {0}")]
    Threads(String),
}

impl RunnerError {
    /// Whether the error is the user's to fix (an output directory that does not fit the
    /// command), as opposed to a failure while running.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            RunnerError::Exists { .. }
                | RunnerError::Mismatch { .. }
                | RunnerError::ShardCount { .. }
                | RunnerError::Orphans { .. }
                | RunnerError::Claimed { .. }
                | RunnerError::ManifestDisagrees { .. }
                | RunnerError::Version { .. }
                | RunnerError::Locked { .. }
        )
    }
}
