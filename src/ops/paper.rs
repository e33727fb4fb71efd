//! `paper`: the paper's four scenarios with every law, as one typed result.

use super::output::Output;
use crate::analysis::records::{finite, opt_f64, Kind, Records};
use crate::analysis::render::{Align, Table};
use crate::paper::SCENARIOS;
use crate::store::dataset::Cell;
use schemars::JsonSchema;
use serde::Serialize;

/// One scenario with one law.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PaperRow {
    pub scenario: String,
    pub title: String,
    pub controller: String,
    pub rms_error_m: Option<f64>,
    pub max_error_m: Option<f64>,
    pub failed: bool,
    pub failure_time_s: Option<f64>,
    pub saturated_fraction: Option<f64>,
}

/// What `paper` found.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PaperReport {
    /// The robot's friction and torque limit, in words.
    pub robot: String,
    /// The noise seed, as a string (JSON readers outside Rust lose integers above 2⁵³).
    pub seed: String,
    /// Start of the scoring window, s.
    pub t_skip_s: f64,
    pub horizon_s: f64,
    /// The failure threshold on the tracking error, m.
    pub e_fail_m: f64,
    pub rows: Vec<PaperRow>,
}

/// A figure writer for each simulated trace: (file stem, title, configuration, metrics,
/// trace).
pub type FigureSink<'a> = dyn FnMut(
        &str,
        &str,
        &crate::sim::RunConfig,
        &crate::sim::RunMetrics,
        &crate::sim::Trace,
    ) -> Result<(), super::OpError>
    + 'a;

/// Every scenario with every law of `reg` on robot `params` (named `robot`), noise seed
/// `seed`, simulated past a failure to the horizon (the paper's figures show all 40 s); each
/// trace handed to `figures`.
pub fn paper(
    params: crate::model::RobotParams,
    robot: &str,
    seed: u64,
    reg: &crate::registry::Registry,
    figures: &mut FigureSink<'_>,
) -> Result<PaperReport, super::OpError> {
    let mut rows = vec![];
    for sc in &SCENARIOS {
        for law in reg.default_controllers() {
            let mut cfg = sc.config(&law, params);
            cfg.metrics.stop_on_failure = false;
            let p = cfg
                .prepare()
                .map_err(|e| super::OpError::option("scenario", format!("{}: {e}", sc.id)))?;
            let (m, trace) = crate::sim::run_traced(&p, seed);
            figures(
                &format!("{}_{}", sc.id, law.name()),
                &format!("{}, {}", law.name(), sc.title),
                &cfg,
                &m,
                &trace,
            )?;
            rows.push(PaperRow {
                scenario: sc.id.to_string(),
                title: sc.title.to_string(),
                controller: law.name().to_string(),
                rms_error_m: finite(m.rms_error),
                max_error_m: finite(m.max_error),
                failed: m.failed,
                failure_time_s: m.failure_time_s.and_then(finite),
                saturated_fraction: finite(m.saturated_fraction),
            });
        }
    }
    let base = SCENARIOS[0].config(&reg.default_controllers()[0], params);
    Ok(PaperReport {
        robot: robot.to_string(),
        seed: seed.to_string(),
        t_skip_s: base.metrics.t_skip_s,
        horizon_s: base.metrics.horizon_s,
        e_fail_m: base.metrics.e_fail_m,
        rows,
    })
}

impl Output for PaperReport {
    const SCHEMA: &'static str = "skidlab.paper/1";

    fn to_text(&self, markdown: bool) -> String {
        let mut t = Table::new(
            &[
                "scenario",
                "controller",
                "RMS error [m]",
                "max error [m]",
                "failed",
                "saturated",
            ],
            &[
                Align::Left,
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Left,
                Align::Right,
            ],
        );
        let m = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.4}"));
        for r in &self.rows {
            t.push(vec![
                r.title.clone(),
                r.controller.clone(),
                m(r.rms_error_m),
                m(r.max_error_m),
                match (r.failed, r.failure_time_s) {
                    (true, Some(t)) => format!("yes (t = {t:.2} s)"),
                    _ => "no".into(),
                },
                r.saturated_fraction
                    .map_or("-".into(), |s| format!("{:.1}%", 100.0 * s)),
            ]);
        }
        let head = format!(
            "Paper comparison ({}; seed {}; error metrics over t ∈ [{}, {}] s; failure: e > {} m after {} s)\n",
            self.robot, self.seed, self.t_skip_s, self.horizon_s, self.e_fail_m, self.t_skip_s
        );
        head + &if markdown {
            t.to_markdown()
        } else {
            t.to_aligned()
        }
    }

    /// One row per scenario and law.
    fn records(&self) -> Option<Records> {
        let mut r = Records::new(&[
            ("scenario", Kind::Str),
            ("title", Kind::Str),
            ("controller", Kind::Str),
            ("rms_error_m", Kind::F64),
            ("max_error_m", Kind::F64),
            ("failed", Kind::Bool),
            ("failure_time_s", Kind::F64),
            ("saturated_fraction", Kind::F64),
        ]);
        for x in &self.rows {
            r.push(vec![
                Cell::Str(x.scenario.clone()),
                Cell::Str(x.title.clone()),
                Cell::Str(x.controller.clone()),
                opt_f64(x.rms_error_m),
                opt_f64(x.max_error_m),
                Cell::Bool(x.failed),
                opt_f64(x.failure_time_s),
                opt_f64(x.saturated_fraction),
            ]);
        }
        Some(r)
    }
}
