//! # skidlab
//!
//! Seeded, parallel robustness studies of trajectory-tracking controllers for a four-wheel
//! skid-steering robot: the paper's full dynamic model (Jun, Hua, Benamar) in closed loop with
//! its Lyapunov/backstepping controller or Caracciolo et al.'s dynamic feedback linearization,
//! under measurement noise, zero-order hold, control delay, actuator limits and model errors.
//!
//! Data flows one way:
//! ```text
//! experiment file (TOML) ─parse─▶ ExperimentFile ─validate─▶ Plan (expands lazily to runs by id)
//!   ─runner (rayon)─▶ RunRecord per run [core: no I/O] ─sink─▶ Parquet parts + manifest
//!   ─summary─▶ tables and figures
//! ```
//! The simulation core — [`numeric`], [`model`], [`reference`](mod@reference), [`control`], [`integrate`], [`sim`] — does
//! no I/O: it takes parameters and returns data. See `../shared/MODEL.md` (copied in spirit in
//! the README) for the equations and conventions.

#![warn(missing_debug_implementations)]
// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::nonminimal_bool)]

pub mod build_info;
pub mod cli;
pub mod control;
pub mod dataset;
pub mod experiment;
pub mod integrate;
pub mod model;
pub mod numeric;
pub mod output;
pub mod paper;
pub mod perf;
pub mod plot;
pub mod reference;
pub mod registry;
pub mod runner;
pub mod seeds;
pub mod sim;
pub mod summary;

pub use registry::Registry;

/// A parameter that is out of range, with the parameter's name and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{param}: {message}")]
pub struct ParamError {
    /// Dotted name of the parameter, e.g. `sampling.hold_s`.
    pub param: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl ParamError {
    /// A new error for `param`.
    pub fn new(param: impl Into<String>, message: impl Into<String>) -> Self {
        ParamError {
            param: param.into(),
            message: message.into(),
        }
    }

    /// The same error, with `prefix.` in front of the parameter name.
    pub fn prefixed(self, prefix: &str) -> Self {
        ParamError {
            param: format!("{prefix}.{}", self.param),
            message: self.message,
        }
    }
}
