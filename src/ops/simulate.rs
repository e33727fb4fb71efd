//! `simulate` and `replay`: one run's metrics, and a stored row against its re-simulation, as
//! typed results.

use super::output::Output;
use crate::analysis::render::{Align, Table};
use crate::integrate::Integrator;
use crate::model::{FrictionLaw, RobotParams};
use crate::param::ParamError;
use crate::registry::Registry;
use crate::sim::{ControllerSpec, FailureRule, PlantModel, RunConfig, RunMetrics, PAPER_SIGMA};
use crate::store::dataset::Cell;
use crate::text::{shortest, Num};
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

/// One run described as `simulate`'s flags (and the Python package's `simulate`'s keywords)
/// describe it: a law and a reference with their defaults, the paper's robot and loop, and the
/// changes asked for. [`SimulateSpec::config`] turns it into the run; both front ends build
/// the same [`RunConfig`] from the same values, so their results are the same bits.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulateSpec {
    /// A registered controller's name, with its default parameters. Default `lyapunov`.
    pub controller: String,
    /// A registered reference kind, with its defaults. Default `lissajous`.
    pub reference: String,
    /// Multiple of the paper's σ (0: no noise, 1: the paper's). Default 0.
    pub noise_scale: f64,
    /// Control delay, s (a multiple of `step_s`). Default 0.
    pub delay_s: f64,
    /// Zero-order-hold period, s (a multiple of `step_s`). Default 0.005.
    pub hold_s: f64,
    /// The robot's friction coefficients and torque limit. Default the ATRV-2's.
    pub robot: RobotParams,
    /// Per-side torque limit, N·m: `None` keeps the robot's, `Some(None)` removes it.
    pub torque_limit_nm: Option<Option<f64>>,
    /// Friction law of plant and controller. Default Coulomb.
    pub friction: FrictionLaw,
    /// Which model is the plant. Default the full one.
    pub plant: PlantModel,
    /// Default Dormand–Prince 5.
    pub integrator: Integrator,
    /// Simulated horizon, s. Default 40.
    pub horizon_s: f64,
    /// Integration step, s. Default 0.005.
    pub step_s: f64,
    /// Start of the scoring window, s; `None`: the paper's 5 s (which needs a horizon of 5 s
    /// or more).
    pub t_skip_s: Option<f64>,
    /// The failure rule; `None`: the default's (exceed).
    pub failure: Option<FailureRule>,
    /// Stop at the first failure (the default), or simulate to the horizon.
    pub stop_on_failure: bool,
}

/// The start of the scoring window unless told otherwise, s (the paper's: the first 5 s are
/// the transient).
pub const DEFAULT_T_SKIP_S: f64 = 5.0;

impl Default for SimulateSpec {
    fn default() -> Self {
        SimulateSpec {
            controller: "lyapunov".into(),
            reference: "lissajous".into(),
            noise_scale: 0.0,
            delay_s: 0.0,
            hold_s: 0.005,
            robot: RobotParams::atrv2(),
            torque_limit_nm: None,
            friction: FrictionLaw::Coulomb,
            plant: PlantModel::Full,
            integrator: Integrator::DormandPrince5,
            horizon_s: 40.0,
            step_s: 0.005,
            t_skip_s: None,
            failure: None,
            stop_on_failure: true,
        }
    }
}

impl SimulateSpec {
    /// The run these values describe, not yet prepared (`RunConfig::prepare` checks the
    /// ranges and names the parameter). Errors name the field: `reference`, `controller`,
    /// `noise_scale`, `horizon_s`.
    ///
    /// `t_skip_name` is how the caller's users spell the start of the scoring window (`--t-skip`
    /// on the command line, `t_skip_s` in Python), which the horizon's message advises them to
    /// set.
    pub fn config(&self, reg: &Registry, t_skip_name: &str) -> Result<RunConfig, ParamError> {
        let reference = reg
            .default_reference(&self.reference)
            .map_err(|e| ParamError::new("reference", e.message))?;
        let controller = reg
            .controller(&self.controller, &toml::Table::new())
            .map_err(|e| ParamError::new("controller", e.message))?;
        check_noise_scale(self.noise_scale).map_err(|m| ParamError::new("noise_scale", m))?;
        let mut plant = self.robot;
        plant.friction_law = self.friction;
        if let Some(l) = self.torque_limit_nm {
            plant.torque_limit_nm = l;
        }
        let mut cfg = RunConfig::paper(controller, reference);
        cfg.plant = plant;
        cfg.nominal = plant;
        cfg.plant_model = self.plant;
        cfg.sampling.integrator = self.integrator;
        cfg.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * self.noise_scale);
        cfg.sampling.hold_s = self.hold_s;
        cfg.sampling.delay_s = self.delay_s;
        cfg.sampling.step_s = self.step_s;
        cfg.metrics.horizon_s = self.horizon_s;
        cfg.metrics.t_skip_s = match self.t_skip_s {
            Some(t) => t,
            // A horizon that is no time at all is refused as itself (the metrics' own check
            // says so), not with advice to score from a negative time.
            None if self.horizon_s.is_nan() || self.horizon_s <= 0.0 => 0.0,
            // The default start of the scoring window must not read as a value the user gave.
            None if self.horizon_s < DEFAULT_T_SKIP_S => {
                let h = shortest(self.horizon_s);
                return Err(ParamError::new(
                    "horizon_s",
                    format!("{h} s ends before the scoring window's default start ({DEFAULT_T_SKIP_S} s); pass {t_skip_name} below {h} too (e.g. {t_skip_name} {})", shortest(self.horizon_s / 2.0)),
                ));
            }
            None => DEFAULT_T_SKIP_S,
        };
        if let Some(rule) = self.failure {
            cfg.metrics.failure = rule;
        }
        if !self.stop_on_failure {
            cfg.metrics.stop_on_failure = false;
        }
        Ok(cfg)
    }
}

/// A noise scale multiplies standard deviations: finite and ≥ 0.
fn check_noise_scale(x: f64) -> Result<(), String> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(format!(
            "the noise scale must be finite and ≥ 0 (it multiplies standard deviations), got {}",
            Num(x)
        ))
    }
}

/// A noise level as text: `none`, `paper` (the paper's σ) or a multiple of the paper's σ.
pub fn parse_noise(s: &str) -> Result<f64, String> {
    let x = match s.trim().to_ascii_lowercase().as_str() {
        "none" => 0.0,
        "paper" => 1.0,
        v => v.parse().map_err(|_| {
            format!("'{s}' is not none, paper or a number (a multiple of the paper's σ)")
        })?,
    };
    check_noise_scale(x).map(|()| x)
}

/// A failure rule as text: `exceed`, `persist:SECONDS` or `window:FROM:TO`.
pub fn parse_failure(s: &str) -> Result<FailureRule, String> {
    let parts: Vec<&str> = s.trim().split(':').collect();
    let num = |v: &str| {
        v.parse::<f64>()
            .map_err(|_| format!("'{v}' in '{s}' is not a number of seconds"))
    };
    match parts[..] {
        ["exceed"] => Ok(FailureRule::Exceed),
        ["persist", p] => Ok(FailureRule::Persist { persist_s: num(p)? }),
        ["window", a, b] => Ok(FailureRule::Window {
            t_from_s: num(a)?,
            t_to_s: num(b)?,
        }),
        _ => Err(format!(
            "'{s}' is not exceed, persist:SECONDS or window:FROM:TO (e.g. persist:2)"
        )),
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
