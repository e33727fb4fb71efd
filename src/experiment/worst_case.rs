//! `[worst_case]`: in each cell, the smallest margin `g` over a box of uncertain parameters,
//! by CMA-ES or random search ([`crate::rare::worst_case`]).
//!
//! The box is the experiment's random axes, each given as `uniform = [lo, hi]` (or
//! `log_uniform`): the search moves a point of the unit cube, and coordinate `u` of an axis is
//! its quantile, `lo + (hi − lo) u`. Grid axes and controllers make cells as in any sweep, so
//! a hold, a delay or a reference is compared cell by cell. The measurement noise is whatever
//! the file sets (`[loop] noise_scale`, default 0: none), with one realisation for every run
//! of the search, that of `noise_seed` (default the master seed): the margin is then a
//! deterministic function of the parameters, which a search needs.
//!
//! Run ids keep the plain layout with `replicate` = the point's index in its cell's search
//! (0, 1, … in the order evaluated) and `replicates = budget_runs`.

use crate::rare::{SearchMethod, WorstCaseSettings};
use serde::Deserialize;

/// The `[worst_case]` table of an experiment file.
#[derive(Clone, Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a [worst_case] table, e.g. method = \"cmaes\" and budget_runs = 400"
)]
pub struct WorstCaseFile {
    /// `"cmaes"` (default) or `"random"`.
    pub method: Option<String>,
    pub budget_runs: Option<u64>,
    pub population: Option<u64>,
    pub sigma0: Option<f64>,
    pub tol_x: Option<f64>,
    pub initial_samples: Option<u64>,
    pub tol_g: Option<f64>,
    /// The seed of the one noise realisation all runs share (default the master seed).
    pub noise_seed: Option<u64>,
}

/// A resolved `[worst_case]`.
#[derive(Clone, Debug, PartialEq)]
pub struct WorstCase {
    pub settings: WorstCaseSettings,
    pub noise_seed: u64,
}

impl WorstCase {
    /// Validate the table (the error names the key under `worst_case.`).
    pub fn new(
        raw: &WorstCaseFile,
        master_seed: u64,
    ) -> Result<WorstCase, crate::param::ParamError> {
        let method = match raw.method.as_deref() {
            None | Some("cmaes") => SearchMethod::Cmaes,
            Some("random") => SearchMethod::Random,
            Some(m) => {
                return Err(crate::param::ParamError::new(
                    "worst_case.method",
                    format!("\"{m}\" is not a method; use \"cmaes\" or \"random\""),
                ))
            }
        };
        let d = WorstCaseSettings::default();
        let settings = WorstCaseSettings {
            method,
            budget_runs: raw.budget_runs.unwrap_or(d.budget_runs),
            population: raw.population,
            sigma0: raw.sigma0.unwrap_or(d.sigma0),
            tol_x: raw.tol_x.unwrap_or(d.tol_x),
            initial_samples: raw.initial_samples.unwrap_or(d.initial_samples),
            tol_g: raw.tol_g.unwrap_or(d.tol_g),
        };
        settings.validate().map_err(|e| e.prefixed("worst_case"))?;
        Ok(WorstCase {
            settings,
            noise_seed: raw.noise_seed.unwrap_or(master_seed),
        })
    }
}
