//! The sweep on disk, in both directions, and nothing else: file names, manifests, Parquet parts
//! (atomic writes, identity, reading), the ledger, locks, verification, multi-directory sets and
//! trace files. It knows the plan (to name what a directory must hold) but not how runs are made.

pub mod adaptive_state;
pub mod completeness;
pub mod dataset;
pub mod identity;
pub mod integrity;
pub mod layout;
pub mod ledger;
pub mod lock;
pub mod manifest;
pub mod part_problem;
pub mod row_checksum;
pub mod search_dir;
pub mod search_state;
pub mod shard;
pub mod sink;
pub mod status;
pub mod sweep_set;
pub mod trace_check;
pub mod trace_file;

pub use shard::{Shard, ShardError};
pub use status::Status;
