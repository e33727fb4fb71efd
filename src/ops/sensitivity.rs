//! `sensitivity`: Sobol' indices of a `[sensitivity]` sweep (see
//! [`crate::analysis::sensitivity`]), with what the estimate rests on.

use super::output::Output;
use crate::analysis::records::{f64_cell, Kind, Point, Records};
use crate::analysis::sensitivity::{self, CellIndices, Options, SensitivityError};
use crate::experiment::Plan;
use crate::store::dataset::Cell;
use crate::store::sweep_set::SweepSet;
use schemars::JsonSchema;
use serde::Serialize;

/// What `sensitivity` found.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SensitivityReport {
    pub experiment: String,
    /// N, the Saltelli design's base rows.
    pub base_samples: u64,
    /// The factors, in the design's order, named as the rows' columns (`noise`: the
    /// measurement noise).
    pub factors: Vec<String>,
    /// Each factor's `AB` matrix as the rows' `sa_matrix` names it (`AB:<axis key>`).
    pub factor_matrices: Vec<String>,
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
        factors: sensitivity::factor_columns(&plan),
        factor_matrices: s.factors.iter().map(|f| format!("AB:{f}")).collect(),
        noise_factor: s.noise,
        resamples: opts.resamples,
        confidence: opts.confidence,
        first_order: "Saltelli et al. 2010 (scipy saltelli_2010)",
        total_order: "Jansen 1999",
        cells: sensitivity::sensitivity(set, &plan, opts)?,
    })
}

/// What `sensitivity --given-data` found.
#[derive(Clone, Debug, Serialize, JsonSchema)]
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

impl Output for SensitivityReport {
    const SCHEMA: &'static str = "skidlab.sensitivity/1";

    fn to_text(&self, markdown: bool) -> String {
        let t = sensitivity::table(&self.cells, self.confidence);
        if markdown {
            return t.to_markdown();
        }
        format!(
            "Sobol' indices of \"{}\": {} base rows × ({} factors + 2) runs per cell; S1 Saltelli 2010, ST Jansen 1999, {} % bootstrap intervals over {} resamples of the base rows\n{}",
            self.experiment,
            self.base_samples,
            self.factors.len(),
            crate::text::level_percent(self.confidence),
            self.resamples,
            t.to_aligned()
        )
    }

    /// A row per controller, grid point, metric and factor.
    fn records(&self) -> Option<Records> {
        let rest = [
            ("grid_index", Kind::U64),
            ("metric", Kind::Str),
            ("factor", Kind::Str),
            ("first", Kind::F64),
            ("first_lo", Kind::F64),
            ("first_hi", Kind::F64),
            ("total", Kind::F64),
            ("total_lo", Kind::F64),
            ("total_hi", Kind::F64),
            ("base_rows", Kind::U64),
            ("mean", Kind::F64),
            ("variance", Kind::F64),
        ];
        let mut rows = vec![];
        for c in &self.cells {
            for f in &c.factors {
                rows.push((
                    with_controller(&c.controller, &c.grid),
                    vec![
                        Cell::U64(c.grid_index),
                        Cell::Str(c.metric.into()),
                        Cell::Str(f.factor.clone()),
                        f64_cell(f.first),
                        f64_cell(f.first_lo),
                        f64_cell(f.first_hi),
                        f64_cell(f.total),
                        f64_cell(f.total_lo),
                        f64_cell(f.total_hi),
                        Cell::U64(c.base_rows),
                        f64_cell(c.mean),
                        f64_cell(c.variance),
                    ],
                ));
            }
        }
        Some(Records::of_points(&rest, rows))
    }
}

impl Output for GivenDataReport {
    const SCHEMA: &'static str = "skidlab.sensitivity.given_data/1";

    fn to_text(&self, markdown: bool) -> String {
        let t = sensitivity::given_data_table(&self.cells, self.confidence);
        if markdown {
            return t.to_markdown();
        }
        format!(
            "First-order indices of \"{}\" from its rows as they are ({} design; no Saltelli matrices): equal-frequency bins of each random axis (SALib delta's S1), {} % bootstrap intervals (± z·sd over {} resamples of the rows, as SALib's S1_conf). An axis without effect reads about the null level (bins − 1)/(rows − 1); the noise and any interaction are in the remainder. Total-order indices need a [sensitivity] design.\n{}",
            self.experiment,
            self.design,
            crate::text::level_percent(self.confidence),
            self.resamples,
            t.to_aligned()
        )
    }

    /// A row per controller, grid point, metric and factor.
    fn records(&self) -> Option<Records> {
        let rest = [
            ("grid_index", Kind::U64),
            ("metric", Kind::Str),
            ("factor", Kind::Str),
            ("first", Kind::F64),
            ("first_lo", Kind::F64),
            ("first_hi", Kind::F64),
            ("null_level", Kind::F64),
            ("rows", Kind::U64),
            ("bins", Kind::U64),
        ];
        let mut rows = vec![];
        for c in &self.cells {
            for f in &c.factors {
                rows.push((
                    with_controller(&c.controller, &c.grid),
                    vec![
                        Cell::U64(c.grid_index),
                        Cell::Str(c.metric.into()),
                        Cell::Str(f.factor.clone()),
                        f64_cell(f.first),
                        f64_cell(f.first_lo),
                        f64_cell(f.first_hi),
                        f64_cell(c.null_level),
                        Cell::U64(c.rows),
                        Cell::U64(c.bins as u64),
                    ],
                ));
            }
        }
        Some(Records::of_points(&rest, rows))
    }
}

/// A cell's controller and grid point as one point (the first columns of a machine table).
fn with_controller(controller: &str, grid: &Point) -> Point {
    let mut p = vec![(
        "controller".to_string(),
        crate::analysis::group::Key::Str(controller.into()),
    )];
    p.extend(grid.0.iter().cloned());
    Point(p)
}
