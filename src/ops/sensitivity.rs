//! `sensitivity`: Sobol' indices of a `[sensitivity]` sweep (see
//! [`crate::analysis::sensitivity`]), with what the estimate rests on.

use crate::analysis::sensitivity::{self, CellIndices, Options, SensitivityError};
use crate::experiment::Plan;
use crate::store::sweep_set::SweepSet;
use serde::Serialize;

/// What `sensitivity` found.
#[derive(Clone, Debug, Serialize)]
pub struct SensitivityReport {
    pub experiment: String,
    /// N, the Saltelli design's base rows.
    pub base_samples: u64,
    /// The factors, in the design's order.
    pub factors: Vec<String>,
    /// Whether the measurement noise is a factor (its seed, grouped).
    pub noise_factor: bool,
    pub resamples: usize,
    pub confidence: f64,
    /// Estimators used, for the record.
    pub first_order: &'static str,
    pub total_order: &'static str,
    pub cells: Vec<CellIndices>,
}

/// Why `sensitivity` could not report.
#[derive(Debug, thiserror::Error)]
pub enum SensitivityOpError {
    #[error(transparent)]
    Estimate(#[from] SensitivityError),
    #[error("{source_name}: the experiment text in the manifest no longer reads")]
    Experiment {
        source_name: String,
        #[source]
        source: crate::experiment::ExperimentError,
    },
}

/// The indices of the verified rows of `set` (its experiment read with `reg`'s laws).
pub fn sensitivity(
    set: &SweepSet,
    reg: &crate::registry::Registry,
    opts: Options,
) -> Result<SensitivityReport, SensitivityOpError> {
    let plan = plan_of(set, reg)?;
    let s = plan
        .layout
        .sensitivity()
        .ok_or(SensitivityError::NotADesign)?;
    Ok(SensitivityReport {
        experiment: plan.name.clone(),
        base_samples: s.base_samples,
        factors: s.factors.clone(),
        noise_factor: s.noise,
        resamples: opts.resamples,
        confidence: opts.confidence,
        first_order: "Saltelli et al. 2010 (scipy saltelli_2010)",
        total_order: "Jansen 1999",
        cells: sensitivity::sensitivity(set, &plan, opts)?,
    })
}

/// What `sensitivity --given-data` found.
#[derive(Clone, Debug, Serialize)]
pub struct GivenDataReport {
    pub experiment: String,
    /// The random axes, in the experiment's order.
    pub factors: Vec<String>,
    /// The random axes' sampling design (`iid`, `lhs`, `sobol`).
    pub design: String,
    pub resamples: usize,
    pub confidence: f64,
    /// Estimator used, for the record.
    pub first_order: &'static str,
    pub cells: Vec<sensitivity::GivenDataCell>,
}

/// First-order indices of the random axes of `set`'s verified rows, as they are (see
/// [`crate::analysis::binned_indices`]).
pub fn given_data(
    set: &SweepSet,
    reg: &crate::registry::Registry,
    opts: Options,
) -> Result<GivenDataReport, SensitivityOpError> {
    let plan = plan_of(set, reg)?;
    let cells = sensitivity::given_data(set, &plan, opts)?;
    Ok(GivenDataReport {
        experiment: plan.name.clone(),
        factors: plan
            .random
            .iter()
            .map(|r| crate::columns::of_axis(r.axis).to_string())
            .collect(),
        design: plan.sampling.kind().name().to_string(),
        resamples: opts.resamples,
        confidence: opts.confidence,
        first_order: "equal-frequency binned correlation ratio (SALib delta's S1; Plischke 2010)",
        cells,
    })
}

/// The plan of the experiment `set`'s manifest carries, read with `reg`'s laws.
fn plan_of(set: &SweepSet, reg: &crate::registry::Registry) -> Result<Plan, SensitivityOpError> {
    let m = set.manifest();
    Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg).map_err(|source| {
        SensitivityOpError::Experiment {
            source_name: m.experiment_source.clone(),
            source,
        }
    })
}
