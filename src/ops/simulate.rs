//! `simulate` and `replay`: one run's metrics, and a stored row against its re-simulation, as
//! typed results.

use super::output::Output;
use crate::analysis::render::{Align, Table};
use crate::sim::{ControllerSpec, RunConfig, RunMetrics};
use crate::store::dataset::Cell;
use schemars::JsonSchema;
use serde::Serialize;
use std::collections::BTreeMap;

/// A run's metrics, named as the run rows name them (unit suffix included); every value that
/// is not finite (NaN, −∞ for a state that became non-finite) is null.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct Metrics {
    pub rms_error_m: Option<f64>,
    pub max_error_m: Option<f64>,
    pub final_error_m: Option<f64>,
    pub failed: bool,
    /// Why the run failed (`error`, `non_finite`, …), null when it did not.
    pub failure_reason: Option<String>,
    pub failure_time_s: Option<f64>,
    /// The failure's first exceedance is at the first scored instant (a start-up transient?).
    pub failed_at_start: bool,
    /// The failure rule's continuous margin, m (≤ 0 exactly when the run fails).
    pub margin_m: Option<f64>,
    pub peak_torque_nm: Option<f64>,
    pub mean_abs_torque_nm: Option<f64>,
    pub saturated_fraction: Option<f64>,
    pub icr_outside_fraction: Option<f64>,
    /// The law's event counters, `<law>_<counter>`.
    #[serde(flatten)]
    pub counters: BTreeMap<String, u64>,
    pub simulated_s: Option<f64>,
}

impl Metrics {
    pub fn of(m: &RunMetrics, law: &ControllerSpec) -> Metrics {
        let f = crate::analysis::records::finite;
        Metrics {
            rms_error_m: f(m.rms_error),
            max_error_m: f(m.max_error),
            final_error_m: f(m.final_error),
            failed: m.failed,
            failure_reason: m.failure_reason.map(|r| r.as_str().to_string()),
            failure_time_s: m.failure_time_s.and_then(f),
            failed_at_start: m.failed_at_start,
            margin_m: f(m.margin_m),
            peak_torque_nm: f(m.peak_torque_nm),
            mean_abs_torque_nm: f(m.mean_abs_torque_nm),
            saturated_fraction: f(m.saturated_fraction),
            icr_outside_fraction: f(m.icr_outside_fraction),
            counters: law
                .counters()
                .iter()
                .enumerate()
                .map(|(i, name)| (format!("{}_{name}", law.name()), m.counters[i]))
                .collect(),
            simulated_s: f(m.simulated_s),
        }
    }

    /// (name, value) for people, in the rows' order.
    fn rows(&self) -> Vec<(String, String)> {
        let num = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.6}"));
        let mut r = vec![
            ("rms_error_m".into(), num(self.rms_error_m)),
            ("max_error_m".into(), num(self.max_error_m)),
            ("final_error_m".into(), num(self.final_error_m)),
            ("failed".into(), self.failed.to_string()),
            (
                "failure_reason".into(),
                self.failure_reason.clone().unwrap_or_else(|| "-".into()),
            ),
            ("failure_time_s".into(), num(self.failure_time_s)),
            ("failed_at_start".into(), self.failed_at_start.to_string()),
            ("margin_m".into(), num(self.margin_m)),
            ("peak_torque_nm".into(), num(self.peak_torque_nm)),
            ("mean_abs_torque_nm".into(), num(self.mean_abs_torque_nm)),
            ("saturated_fraction".into(), num(self.saturated_fraction)),
            (
                "icr_outside_fraction".into(),
                num(self.icr_outside_fraction),
            ),
        ];
        r.extend(
            self.counters
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string())),
        );
        r.push(("simulated_s".into(), num(self.simulated_s)));
        r
    }
}

/// What `simulate` ran and measured.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SimulateResult {
    pub controller: String,
    pub reference: String,
    /// The noise seed, as a string (JSON readers outside Rust lose integers above 2⁵³).
    pub seed: String,
    /// The effective parameters: with the seed, enough to rerun it (`skidlab simulate
    /// --from-json FILE`).
    #[schemars(with = "serde_json::Map<String, serde_json::Value>")]
    pub parameters: RunConfig,
    #[serde(flatten)]
    pub metrics: Metrics,
}

impl SimulateResult {
    pub fn new(cfg: &RunConfig, seed: u64, m: &RunMetrics) -> SimulateResult {
        SimulateResult {
            controller: cfg.controller.name().to_string(),
            reference: cfg.reference.name().to_string(),
            seed: seed.to_string(),
            parameters: cfg.clone(),
            metrics: Metrics::of(m, &cfg.controller),
        }
    }
}

impl Output for SimulateResult {
    const SCHEMA: &'static str = "skidlab.simulate/1";

    fn to_text(&self, markdown: bool) -> String {
        let mut t = Table::new(&["metric", "value"], &[Align::Left, Align::Right]);
        t.push(vec!["controller".into(), self.controller.clone()]);
        t.push(vec!["reference".into(), self.reference.clone()]);
        t.push(vec!["seed".into(), self.seed.clone()]);
        for (k, v) in self.metrics.rows() {
            t.push(vec![k, v]);
        }
        if markdown {
            t.to_markdown()
        } else {
            t.to_aligned()
        }
    }
}

/// One column of a replayed row.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct ReplayColumn {
    pub column: String,
    /// The stored value: a number, a name, a boolean, or null (missing or non-finite; whole
    /// numbers above 2⁵³, the seeds, as strings).
    #[schemars(with = "serde_json::Value")]
    pub stored: serde_json::Value,
    #[schemars(with = "serde_json::Value")]
    pub replayed: serde_json::Value,
    /// Equal bit for bit.
    #[serde(rename = "match")]
    pub matches: bool,
    /// replayed − stored, for a number that differs.
    pub difference: Option<f64>,
}

/// What `replay` found: each column of the stored row against the re-simulated one.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct ReplayResult {
    pub run_id: u64,
    /// The part file that holds the row.
    pub part: String,
    /// Every column equal (wall time aside).
    pub matches: bool,
    pub mismatched: Vec<String>,
    pub columns: Vec<ReplayColumn>,
}

/// A cell as JSON: a non-finite float null (JSON has no such number), a whole number above
/// 2⁵³ (a run seed, mostly) a string, which JSON readers outside Rust would round.
pub fn cell_json(c: &Cell) -> serde_json::Value {
    match c {
        Cell::U64(v) if *v > 1 << 53 => v.to_string().into(),
        other => crate::analysis::records::key_json(&crate::analysis::group::Key::from_cell(
            other.clone(),
        )),
    }
}

impl ReplayResult {
    pub fn of(r: &crate::exec::replay::Replay) -> ReplayResult {
        let columns: Vec<ReplayColumn> = r
            .columns
            .iter()
            .map(|c| ReplayColumn {
                column: c.column.clone(),
                stored: cell_json(&c.stored),
                replayed: cell_json(&c.replayed),
                matches: c.matches(),
                difference: c.difference().filter(|d| d.is_finite()),
            })
            .collect();
        let mismatched: Vec<String> = columns
            .iter()
            .filter(|c| !c.matches)
            .map(|c| c.column.clone())
            .collect();
        ReplayResult {
            run_id: r.run_id,
            part: r.part.display().to_string(),
            matches: mismatched.is_empty(),
            mismatched,
            columns,
        }
    }
}

impl Output for ReplayResult {
    const SCHEMA: &'static str = "skidlab.replay/1";

    fn to_text(&self, markdown: bool) -> String {
        let mut t = Table::new(
            &["column", "stored", "replayed", ""],
            &[Align::Left, Align::Right, Align::Right, Align::Left],
        );
        let show = |v: &serde_json::Value| match v {
            serde_json::Value::Null => "-".to_string(),
            serde_json::Value::String(s) => s.clone(),
            v => v.to_string(),
        };
        for c in &self.columns {
            let mark = match (c.matches, c.difference) {
                (true, _) => "=".to_string(),
                (false, Some(d)) => format!("differs by {d:e}"),
                (false, None) => "differs".to_string(),
            };
            t.push(vec![
                c.column.clone(),
                show(&c.stored),
                show(&c.replayed),
                mark,
            ]);
        }
        if markdown {
            return t.to_markdown();
        }
        let mut s = t.to_aligned();
        if self.matches {
            s.push_str(&format!(
                "run {}: all {} columns equal the stored row in {} bit for bit (wall_time_s aside)\n",
                self.run_id,
                self.columns.len(),
                self.part
            ));
        }
        s
    }
}
