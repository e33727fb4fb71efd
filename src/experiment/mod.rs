//! Experiment files: the raw TOML ([`file`](mod@file)), its axes ([`axes`]), and the validated [`Plan`]
//! that expands lazily, by run id, into fully specified runs.

pub mod axes;
mod axis_file;
mod error;
pub mod file;
pub mod gain_axes;
pub mod identity;
mod layout;
pub mod limits;
pub mod plan;
pub mod rare_event;
mod resolve;
pub mod saltelli;
pub mod worst_case;

pub use axes::{AxisName, AxisValue, Distribution};
pub use error::ExperimentError;
pub use file::ExperimentFile;
pub use gain_axes::GainAxis;
pub use layout::Layout;
pub use plan::{Plan, RunSpec};

/// The built-in default experiment (`skidlab run` with no file): small enough for a quick start.
pub const DEFAULT_EXPERIMENT: &str = include_str!("../../experiments/default.toml");

/// FNV-1a 64-bit hash (identity of an experiment file's text in manifests; not cryptographic).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
