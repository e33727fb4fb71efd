//! The sampled closed loop, one run at a time or a batch in lock-step: configuration, loop,
//! metrics and trace.
//! No I/O here: a run takes a [`PreparedRun`] and a seed and returns [`RunMetrics`].

pub mod batch;
pub mod config;
pub mod metrics;
pub mod run;
mod sampled_loop;
pub mod trace;

pub use batch::{run_batch, run_batch_timed, run_batch_with, BatchKey, Simd, BATCH_LANES};
pub use config::{
    LoopParams, MetricParams, PlantModel, PreparedRun, RunConfig, PAPER_INITIAL_STATE, PAPER_SIGMA,
};
pub use metrics::{FailureReason, RunMetrics};
pub use run::{run, run_observed, run_traced};
pub use trace::{Observer, Trace, TraceSample};
