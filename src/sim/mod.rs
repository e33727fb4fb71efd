//! The sampled closed loop, one run at a time or a batch in lock-step: configuration, loop,
//! metrics and trace.
//! No I/O here: a run takes a [`PreparedRun`] and a seed (or explicit normals) and returns
//! [`RunMetrics`].

pub mod batch;
pub mod config;
pub mod failure;
mod judge;
mod lanes;
pub mod metrics;
pub mod noise;
pub mod run;
mod sampled_loop;
pub mod trace;

pub use batch::{run_batch, run_batch_normals, run_batch_timed, run_batch_with, BATCH_LANES};
pub(crate) use config::spec_from_json;
pub use config::ControllerSpec;
pub use config::Simd;
pub use config::{
    LoopParams, MetricParams, PlantModel, PreparedRun, RunConfig, PAPER_INITIAL_STATE, PAPER_SIGMA,
};
pub use failure::FailureRule;
pub use lanes::{instruction_set, BatchKey};
pub use metrics::{FailureReason, RunMetrics};
pub use noise::Noise;
pub use run::{run, run_observed, run_traced, run_traced_with_normals, run_with_normals};
pub use trace::{Observer, Trace, TraceSample};
