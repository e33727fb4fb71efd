//! `[rare_event]`: each cell's failure probability by subset simulation ([`crate::rare`]).
//!
//! The cells are the grid points × controllers, as in a plain sweep. The random inputs of a
//! cell are the experiment's random axes, each mapped from a standard normal `z` to its
//! distribution (a normal axis as `μ + σz`, any other as its quantile of Φ(z)), and, unless
//! `noise = false`, the measurement noise: the run's six normals per controller update
//! themselves. A point in standard normal space is then one run, and its margin `margin_m`
//! (`e_fail − max error`, −∞ for a non-finite state, an invalid run as a failure) is the `g`
//! the levels condition on; the failure event is `g ≤ 0`, the sweep's own failure rule.
//!
//! `repetitions = K` runs K independent estimates per grid point × controller, each a cell of
//! its own with its own seed (sharded like any cell), so that the spread of the estimates can
//! be measured beside what each one prints.
//!
//! Run ids keep the plain layout with `replicate` = `r · M + i` for the point of index `i`
//! ([`crate::rare::Point::index`]: `level · N + k` when every move is recorded) of repetition
//! `r`, `M` = [`SubsetSettings::max_runs`] (`N · max_levels`, or `N + (max_levels − 1) · N · K`
//! with `moves_per_sample = K`), and `replicates = repetitions · M`, so a row's `grid_index`,
//! `controller` and axis columns read as in any sweep (its repetition is `replicate div M`); `ss_level`, `ss_chain`, `ss_step` and `ss_parent` place
//! it in the algorithm.

use crate::rare::SubsetSettings;
use serde::Deserialize;

/// The `[rare_event]` table of an experiment file.
#[derive(Clone, Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a [rare_event] table, e.g. method = \"subset\" and samples_per_level = 1000"
)]
pub struct RareEventFile {
    /// Only `"subset"` (subset simulation) for now.
    pub method: Option<String>,
    pub level_probability: Option<f64>,
    pub samples_per_level: Option<u64>,
    pub max_levels: Option<u32>,
    pub correlation: Option<f64>,
    pub target_acceptance: Option<f64>,
    pub block_fraction: Option<f64>,
    pub moves_per_sample: Option<u32>,
    /// Whether the measurement noise is a random input (default true).
    pub noise: Option<bool>,
    /// Independent estimates per grid point × controller (default 1).
    pub repetitions: Option<u64>,
}

/// The most repetitions a `[rare_event]` may ask for.
pub const MAX_REPETITIONS: u64 = 10_000;

/// A resolved `[rare_event]`.
#[derive(Clone, Debug, PartialEq)]
pub struct RareEvent {
    pub settings: SubsetSettings,
    /// The measurement noise is part of the input (after the random axes' coordinates).
    pub noise: bool,
    /// K: independent estimates per grid point × controller, each its own cell (1: one).
    pub repetitions: u64,
}

impl RareEvent {
    /// Validate the table (the error names the key under `rare_event.`).
    pub fn new(raw: &RareEventFile) -> Result<RareEvent, crate::param::ParamError> {
        match raw.method.as_deref() {
            None | Some("subset") => {}
            Some(m) => {
                return Err(crate::param::ParamError::new(
                    "rare_event.method",
                    format!("\"{m}\" is not a method; use \"subset\" (subset simulation)"),
                ))
            }
        }
        let d = SubsetSettings::default();
        let settings = SubsetSettings {
            level_probability: raw.level_probability.unwrap_or(d.level_probability),
            samples_per_level: raw.samples_per_level.unwrap_or(d.samples_per_level),
            max_levels: raw.max_levels.unwrap_or(d.max_levels),
            correlation: raw.correlation.unwrap_or(d.correlation),
            target_acceptance: raw.target_acceptance.unwrap_or(d.target_acceptance),
            block_fraction: raw.block_fraction.unwrap_or(d.block_fraction),
            moves_per_sample: raw.moves_per_sample.unwrap_or(d.moves_per_sample),
        };
        settings.validate().map_err(|e| e.prefixed("rare_event"))?;
        let repetitions = raw.repetitions.unwrap_or(1);
        if !(1..=MAX_REPETITIONS).contains(&repetitions) {
            return Err(crate::param::ParamError::new(
                "rare_event.repetitions",
                format!("{repetitions} is outside 1..={MAX_REPETITIONS}; 20 independent estimates measure a spread to about ±16 %"),
            ));
        }
        Ok(RareEvent {
            settings,
            noise: raw.noise.unwrap_or(true),
            repetitions,
        })
    }

    /// Replicates in the run-id layout: every index the repetitions of a cell can use.
    pub fn replicates(&self) -> u64 {
        self.repetitions * self.settings.max_runs()
    }
}
