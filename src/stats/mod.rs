//! Statistics, a leaf of the crate (it imports nothing of skidlab but [`crate::param::ParamError`]):
//! fixed-n intervals and quantiles ([`intervals`]) for the summary tables, and the anytime-valid
//! confidence sequence ([`sequential`]) that adaptive sweeps decide with.

pub mod intervals;
pub mod sequential;
pub mod spread;
pub mod two_sample;

pub use intervals::*;
