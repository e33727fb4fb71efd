//! Running a plan: rayon fan-out over runs, deterministic shards, Parquet part files written as
//! the sweep goes (bounded memory), manifests, resume and clean interruption.
//!
//! A shard `K/N` owns the run ids `r = q·N + p` with `(p + q) mod N = K − 1` (a diagonal, Latin-
//! square assignment: each block of N consecutive ids gives one run to every shard, and which
//! position it takes rotates, so shards get both controllers and every grid region evenly even
//! when N is a multiple of the number of controllers). Its runs are cut, in id order, into
//! chunks of `chunk_runs`; chunk `c` becomes the part file `runs/part-sKKKKofNNNN-cCCCCCC.parquet`
//! once all its runs are done. A part file exists only complete (atomic rename, its hash in the
//! ledger first), and `--resume` keeps exactly the parts that pass [`verify_part`](crate::store::integrity::verify_part)
//! and redoes the rest: every run ends up exactly once. A run's numbers depend only on the plan
//! and its run id, never on threads, chunks or shards.

pub mod adaptive;
mod error;
pub mod estimate;
mod output;
pub mod rare_event;
pub mod record;
pub mod replay;
pub mod search;
mod simulate;
mod sweep;
mod sweep_options;
mod traces;
pub mod worst_case;

pub use crate::store::layout::{part_path, shard_lock_path};
pub use crate::store::Shard;
pub use error::RunnerError;
pub use output::new_manifest;
pub use simulate::{simulate_run, simulate_runs, simulate_specs};
pub use sweep::run_sweep;
pub use sweep_options::{
    ControllerTally, Quiet, RoundOutlook, StartInfo, SweepObserver, SweepOptions, SweepReport,
    DEFAULT_CHUNK_RUNS,
};
