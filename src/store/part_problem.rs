//! Why a part file cannot be trusted, one sentence each: the verdict of
//! [`super::integrity::verify_part`] and of a part's own checksum ([`super::row_checksum`]).
//! In a file of its own so that both, and the identity check, use it without using each other.

use super::layout::KEY_PREFIX;

/// Why a part file cannot be trusted: the verdict of [`super::integrity::verify_part`], one sentence each, in
/// the words `check`, `summarize` and `--resume` print.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PartProblem {
    #[error("chunk {chunk} does not exist in shard {shard} ({shard_runs} runs in chunks of {chunk_runs})")]
    NoSuchChunk {
        chunk: u64,
        shard: String,
        shard_runs: u64,
        chunk_runs: u64,
    },
    #[error("no checksum is recorded for it in {ledger}: this sweep's writer did not write it")]
    NoChecksum { ledger: String },
    #[error("the shard's checksum ledger {ledger} is missing, so its bytes cannot be checked (a part without a recorded checksum cannot be told from a corrupt one)")]
    NoLedger { ledger: String },
    #[error("the shard's checksum ledger {ledger} is missing, and its rows do not match the checksum it recorded when it was written (corrupt: they hash to {found_prefix}…, it recorded {recorded_prefix}…)")]
    RowsMismatch {
        ledger: String,
        found_prefix: String,
        recorded_prefix: String,
    },
    #[error("the shard's checksum ledger {ledger} is missing, and its bytes differ from what its own rows and metadata encode to from byte {offset} (corrupt: a column's statistics or the file's layout changed)")]
    EncodingMismatch { ledger: String, offset: u64 },
    #[error(transparent)]
    ContentMismatch(super::ledger::HashMismatch),
    /// It cannot be opened or read (the OS's or the reader's words).
    #[error("cannot {what} it: {detail}")]
    Unreadable { what: &'static str, detail: String },
    #[error("not a readable Parquet file (torn, corrupt or not Parquet): {detail}")]
    NotParquet { detail: String },
    #[error("not a skidlab part file: it uses a Parquet feature skidlab never writes ({feature} compression)")]
    ForeignFeature { feature: String },
    #[error("not a skidlab part file: it carries no skidlab identity (written by {created_by})")]
    NoIdentity { created_by: String },
    #[error("its metadata lacks `{KEY_PREFIX}{key}`")]
    IdentityKeyMissing { key: String },
    #[error("its metadata `{KEY_PREFIX}{key}` is not a whole number")]
    IdentityKeyNotANumber { key: String },
    #[error("its identity differs from the manifest's: {}", .differences.join("; "))]
    IdentityDiffers { differences: Vec<String> },
    #[error("it holds {rows} rows; chunk {chunk} has {want}")]
    WrongRows { rows: u64, chunk: u64, want: u64 },
    #[error("row {row} has run id {got}; expected {want}")]
    WrongRunId { row: usize, got: String, want: u64 },
}
