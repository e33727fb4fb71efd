//! Everything that defines one closed-loop run (its law included: [`ControllerSpec`]), and
//! its validation into a [`PreparedRun`] whose integer step counts the hot loop uses without
//! re-checking.

use super::metrics::RunMetrics;
use super::noise::Noise;
use super::trace::TraceSample;
use crate::control::{Controller, Dfl, Lyapunov};
use crate::integrate::Integrator;
use crate::model::RobotParams;
use crate::param::ParamError;
use crate::reference::{check_min_speed, ReferenceSpec};
use crate::text::Num;
use serde::{Deserialize, Serialize};
use std::any::{Any, TypeId};
use std::fmt;
use std::sync::Arc;

/// The most integration steps one run may take (horizon / step). At about 0.1 µs per step in a
/// batch that is minutes per run; anything beyond is a typo (`step_s = 1e-300`), not a study.
pub const MAX_STEPS_PER_RUN: u64 = 1_000_000_000;

/// The most commands a run's delay line may hold at once (delay / hold): bounds its memory
/// (one entry per pending command) at a few tens of MB for a batch.
pub const MAX_COMMANDS_IN_FLIGHT: u64 = 1_000_000;

/// The paper's measurement-noise standard deviations for (X, Y, θ, Ẋ, Ẏ, θ̇):
/// (0.02 m, 0.02 m, 0.01 rad, 0.08 m/s, 0.08 m/s, 0.01 rad/s).
pub const PAPER_SIGMA: [f64; 6] = [0.02, 0.02, 0.01, 0.08, 0.08, 0.01];

/// The paper's initial state (§IV): X = 8, Y = 5, θ = π/2, and `(ẋo, ẏo, θ̇o) = (0.5, 0.5, 0.1)`
/// read as inertial `(Ẋ, Ẏ, θ̇)` (MODEL.md §1).
pub const PAPER_INITIAL_STATE: [f64; 6] = [8.0, 5.0, std::f64::consts::FRAC_PI_2, 0.5, 0.5, 0.1];

/// Which model is simulated as the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantModel {
    /// The full dynamic model (MODEL.md §1). Default.
    #[default]
    Full,
    /// The reduced model `η̇ = u` (MODEL.md §4): for checks of the control design itself. The
    /// initial state is projected onto the constraint (η1 = ẋ, η2 = −d0 θ̇), and torque limits
    /// and torque metrics do not apply (torque metrics are NaN).
    Reduced,
}

/// The sampled control loop (MODEL.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopParams {
    /// Integration step `h`, s. Default 0.005.
    pub step_s: f64,
    /// Zero-order-hold period: the controller runs at t = 0, hold, 2·hold, …; a multiple of
    /// `step_s`. s. Default 0.005.
    pub hold_s: f64,
    /// Control delay: a command computed at step i applies from step i + delay/h on; a multiple
    /// of `step_s` (0 allowed), independent of `hold_s`. s. Default 0.
    pub delay_s: f64,
    /// Standard deviation of the Gaussian noise added to each measured component
    /// (X, Y, θ, Ẋ, Ẏ, θ̇), in m, m, rad, m/s, m/s, rad/s; drawn fresh at each update.
    /// Default: zero (no noise). [`PAPER_SIGMA`] is the paper's.
    pub noise_sigma: [f64; 6],
    /// Integration method. Default Dormand–Prince 5.
    pub integrator: Integrator,
}

impl Default for LoopParams {
    fn default() -> Self {
        LoopParams {
            step_s: 0.005,
            hold_s: 0.005,
            delay_s: 0.0,
            noise_sigma: [0.0; 6],
            integrator: Integrator::DormandPrince5,
        }
    }
}

/// How a run is scored (MODEL.md §8).
#[derive(Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricParams {
    /// Simulated horizon `T`, s; a multiple of the step. Default 40.
    pub horizon_s: f64,
    /// Start of the scoring window `t_skip`, s (the first step at or after it). Default 5.
    pub t_skip_s: f64,
    /// Failure threshold `e_fail` on the control-point error for t ≥ t_skip, m. Default 1.
    pub e_fail_m: f64,
    /// Stop a run at its first failure (saves time in sweeps); metrics then cover what was
    /// simulated. Default true.
    pub stop_on_failure: bool,
    /// Which excursions of the error fail a run, and the margin `g` of that rule
    /// ([`super::failure`]). Default `exceed`: e > e_fail at any t ≥ t_skip (the paper's).
    /// Absent from the serialised form when it is the default, so that the identity of every
    /// experiment written before the rules existed is unchanged.
    #[serde(skip_serializing_if = "super::failure::FailureRule::is_exceed")]
    pub failure: super::failure::FailureRule,
    /// Yaw rate below which the ICR `x_ICR = −ẏ/θ̇` is not evaluated (counts as inside), rad/s.
    /// Default 1e-3.
    pub icr_min_rate_radps: f64,
    /// `δr` of Assumption 1: the Lyapunov controller rejects references slower than this, m/s.
    /// Default 1e-3.
    pub reference_min_speed_mps: f64,
}

/// As derived, but without `failure` when it is the default: an experiment's identity hashes
/// this text ([`crate::experiment::identity::identity_hash`]), and every identity minted
/// before the failure rules existed must stand.
impl std::fmt::Debug for MetricParams {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("MetricParams");
        d.field("horizon_s", &self.horizon_s)
            .field("t_skip_s", &self.t_skip_s)
            .field("e_fail_m", &self.e_fail_m)
            .field("stop_on_failure", &self.stop_on_failure);
        if !self.failure.is_exceed() {
            d.field("failure", &self.failure);
        }
        d.field("icr_min_rate_radps", &self.icr_min_rate_radps)
            .field("reference_min_speed_mps", &self.reference_min_speed_mps)
            .finish()
    }
}

impl Default for MetricParams {
    fn default() -> Self {
        MetricParams {
            horizon_s: 40.0,
            t_skip_s: 5.0,
            e_fail_m: 1.0,
            stop_on_failure: true,
            failure: super::failure::FailureRule::Exceed,
            icr_min_rate_radps: 1e-3,
            reference_min_speed_mps: 1e-3,
        }
    }
}

/// One closed-loop run, completely specified (with a seed for the noise).
///
/// Serialises completely; deserialising needs the registry that knows the law
/// ([`crate::registry::Registry::run_config_from_json`]), since plain serde cannot name a user's law.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// The simulated robot.
    pub plant: RobotParams,
    /// The controller's nominal model (torque map, d0). Equal to `plant` unless a study sets
    /// them apart.
    pub nominal: RobotParams,
    /// Which model is the plant.
    pub plant_model: PlantModel,
    /// The law and its parameters. Plain serde leaves the Lyapunov law here; use
    /// [`crate::registry::Registry::run_config_from_json`], which reads it.
    #[serde(skip_deserializing, default = "ControllerSpec::lyapunov")]
    pub controller: ControllerSpec,
    /// The reference path. Plain serde leaves the Lissajous here; use
    /// [`crate::registry::Registry::run_config_from_json`], which reads it.
    #[serde(skip_deserializing, default = "ReferenceSpec::lissajous")]
    pub reference: ReferenceSpec,
    pub sampling: LoopParams,
    pub metrics: MetricParams,
    /// Initial state `(X, Y, θ, Ẋ, Ẏ, θ̇)`. Default [`PAPER_INITIAL_STATE`].
    pub initial_state: [f64; 6],
}

impl RunConfig {
    /// The paper's setting for `controller` on `reference`: default plant = nominal, no noise,
    /// no delay, hold = step = 5 ms, 40 s.
    pub fn paper(controller: ControllerSpec, reference: ReferenceSpec) -> Self {
        RunConfig {
            plant: RobotParams::default(),
            nominal: RobotParams::default(),
            plant_model: PlantModel::Full,
            controller,
            reference,
            sampling: LoopParams::default(),
            metrics: MetricParams::default(),
            initial_state: PAPER_INITIAL_STATE,
        }
    }

    /// Check everything once and fold it into integer step counts. Errors name the parameter
    /// (`sampling.hold_s`, `plant.mass_kg`, …) and what is allowed.
    pub fn prepare(&self) -> Result<PreparedRun, ParamError> {
        self.prepare_with(&RunConfig::check_reference)
    }

    /// Paper Assumption 1, for a law that needs it (the Lyapunov law): `δr > 0` and the
    /// reference's speed stays at or above it over the horizon (1000 samples). Always `Ok` for
    /// other laws.
    pub fn check_reference(&self) -> Result<(), ParamError> {
        let m = &self.metrics;
        if self.controller.needs_moving_reference() {
            if !(m.reference_min_speed_mps > 0.0) {
                return Err(ParamError::new(
                    "metrics.reference_min_speed_mps",
                    "δr must be positive",
                ));
            }
            check_min_speed(
                &self.reference,
                m.horizon_s,
                // 1000 samples: references vary over seconds.
                (m.horizon_s / 1000.0).max(self.sampling.step_s),
                m.reference_min_speed_mps,
            )?;
        }
        Ok(())
    }

    /// [`RunConfig::prepare`] with the reference check supplied by the caller: a sweep checks
    /// each of its few references once instead of once per run (1000 reference samples cost
    /// a few percent of a batched run).
    pub fn prepare_with(
        &self,
        check_reference: &dyn Fn(&RunConfig) -> Result<(), ParamError>,
    ) -> Result<PreparedRun, ParamError> {
        self.plant.validate().map_err(|e| e.prefixed("plant"))?;
        self.nominal.validate().map_err(|e| e.prefixed("nominal"))?;
        let (hold_steps, delay_steps) = self.sampling_steps()?;
        let steps = self.metric_steps()?;
        if self.initial_state.iter().any(|v| !v.is_finite()) {
            return Err(ParamError::new(
                "initial_state",
                "all six components must be finite",
            ));
        }
        let (l, m) = (&self.sampling, &self.metrics);
        check_reference(self)?;
        let skip_steps = ((m.t_skip_s / l.step_s) - 1e-9).ceil().max(0.0) as u64;
        let rule = m
            .failure
            .steps(l.step_s, steps, skip_steps, m.horizon_s, m.t_skip_s)?;
        Ok(PreparedRun {
            config: self.clone(),
            steps,
            hold_steps,
            delay_steps,
            skip_steps,
            rule,
        })
    }

    /// The loop's timing and noise checked: step, horizon (bounded in steps), hold and delay
    /// (whole steps, bounded in commands in flight), σ. Returns (hold, delay) in steps.
    fn sampling_steps(&self) -> Result<(u64, u64), ParamError> {
        let l = &self.sampling;
        let m = &self.metrics;
        if !(l.step_s.is_finite() && l.step_s > 0.0) {
            return Err(ParamError::new(
                "sampling.step_s",
                format!(
                    "must be a positive number of seconds, got {}",
                    Num(l.step_s)
                ),
            ));
        }
        // Bounds that keep a run finite in time and memory, checked before anything is sized
        // by them: the step count (time) and the commands in flight in the delay line (memory).
        if !(m.horizon_s.is_finite() && m.horizon_s > 0.0) {
            return Err(ParamError::new(
                "metrics.horizon_s",
                format!(
                    "must be a positive number of seconds, got {}",
                    Num(m.horizon_s)
                ),
            ));
        }
        let step_count = m.horizon_s / l.step_s;
        if !(step_count <= MAX_STEPS_PER_RUN as f64) {
            return Err(ParamError::new(
                "sampling.step_s",
                format!(
                    "{:?} s in steps of {:?} s is {step_count:.3e} steps per run, above the bound of {MAX_STEPS_PER_RUN:.0e}; use a larger step or a shorter horizon",
                    m.horizon_s, l.step_s
                ),
            ));
        }
        for (param, v) in [
            ("sampling.hold_s", l.hold_s),
            ("sampling.delay_s", l.delay_s),
        ] {
            if v > m.horizon_s {
                return Err(ParamError::new(
                    param,
                    format!("{v:?} s is longer than the horizon ({:?} s)", m.horizon_s),
                ));
            }
        }
        let hold_steps = multiple_of_step("sampling.hold_s", l.hold_s, l.step_s)?;
        if hold_steps == 0 {
            return Err(ParamError::new(
                "sampling.hold_s",
                format!(
                    "must be at least one step ({} s), got {}",
                    Num(l.step_s),
                    Num(l.hold_s)
                ),
            ));
        }
        let delay_steps = multiple_of_step("sampling.delay_s", l.delay_s, l.step_s)?;
        if delay_steps / hold_steps > MAX_COMMANDS_IN_FLIGHT {
            return Err(ParamError::new(
                "sampling.delay_s",
                format!(
                    "a delay of {} s is {} hold periods of {} s, more commands in flight than the bound of {MAX_COMMANDS_IN_FLIGHT}; use a longer hold or a shorter delay",
                    l.delay_s,
                    delay_steps / hold_steps,
                    l.hold_s
                ),
            ));
        }
        for (i, s) in l.noise_sigma.iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(ParamError::new(
                    format!("sampling.noise_sigma[{i}]"),
                    format!(
                        "a standard deviation must be finite and ≥ 0, got {}",
                        Num(*s)
                    ),
                ));
            }
        }
        Ok((hold_steps, delay_steps))
    }

    /// The scoring checked: horizon in whole steps, t_skip, e_fail, the ICR rate. Returns the
    /// run's steps.
    fn metric_steps(&self) -> Result<u64, ParamError> {
        let (l, m) = (&self.sampling, &self.metrics);
        let steps = multiple_of_step("metrics.horizon_s", m.horizon_s, l.step_s)?;
        if steps == 0 {
            return Err(ParamError::new("metrics.horizon_s", "must be positive"));
        }
        if !(m.t_skip_s.is_finite() && m.t_skip_s >= 0.0 && m.t_skip_s <= m.horizon_s) {
            return Err(ParamError::new(
                "metrics.t_skip_s",
                format!(
                    "must lie in [0, horizon_s = {}], got {}",
                    Num(m.horizon_s),
                    Num(m.t_skip_s)
                ),
            ));
        }
        if !(m.e_fail_m.is_finite() && m.e_fail_m > 0.0) {
            return Err(ParamError::new(
                "metrics.e_fail_m",
                format!("must be positive, got {}", Num(m.e_fail_m)),
            ));
        }
        if !(m.icr_min_rate_radps >= 0.0 && m.icr_min_rate_radps.is_finite()) {
            return Err(ParamError::new(
                "metrics.icr_min_rate_radps",
                format!("must be ≥ 0, got {}", Num(m.icr_min_rate_radps)),
            ));
        }
        Ok(steps)
    }
}

/// `value / step` as an integer, or an error naming `param` if it is not a whole multiple
/// (to 1e-9 relative) or is negative.
fn multiple_of_step(param: &str, value: f64, step: f64) -> Result<u64, ParamError> {
    if !(value.is_finite() && value >= 0.0) {
        return Err(ParamError::new(
            param,
            format!("must be a finite number of seconds ≥ 0, got {}", Num(value)),
        ));
    }
    let k = (value / step).round();
    if (k * step - value).abs() > 1e-9 * value.max(step) {
        // The multiples on either side (only the upper one when the lower is zero), printed to
        // 12 significant digits so that 3 × 0.005 reads 0.015.
        let below = (value / step).floor() * step;
        let above = below + step;
        let tidy = |v: f64| format!("{v:.11e}").parse::<f64>().unwrap_or(v);
        let hint = if below > 0.0 {
            format!("{} or {} s", tidy(below), tidy(above))
        } else {
            format!("{} s", tidy(above))
        };
        return Err(ParamError::new(
            param,
            format!(
                "{value} s is not a multiple of the integration step {step} s; use e.g. {hint}"
            ),
        ));
    }
    Ok(k as u64)
}

/// A validated run: the configuration and its step counts.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedRun {
    pub config: RunConfig,
    /// Integration steps to the horizon.
    pub steps: u64,
    /// Steps per controller update.
    pub hold_steps: u64,
    /// Steps between computing a command and applying it.
    pub delay_steps: u64,
    /// First step index of the scoring window.
    pub skip_steps: u64,
    /// The failure rule in steps.
    pub rule: super::failure::RuleSteps,
}

impl PreparedRun {
    /// Controller updates over the horizon (at steps 0, hold, 2·hold, … before the last).
    pub fn updates(&self) -> u64 {
        self.steps.div_ceil(self.hold_steps)
    }

    /// Standard normals a noisy run reads: six per update (a noiseless run reads none, but a
    /// buffer of this length is still what [`crate::sim::run_with_normals`] asks for).
    pub fn noise_normals(&self) -> usize {
        (self.updates() as usize) * super::noise::PER_UPDATE
    }
}

// ---------------------------------------------------------------------------------------
// The law of a run, type-erased. In this file because the types are one recursion: a run's
// configuration holds its law, and the law simulates prepared runs (which hold their
// configuration). The batcher asks the law to simulate a batch, and it calls the loop
// monomorphised for its type (`lanes.rs` implements [`DynController`]), so the hot path has
// no dynamic dispatch (one virtual call per batch).

/// One law with its validated parameters. Cheap to clone (shared).
#[derive(Clone)]
pub struct ControllerSpec(Arc<dyn DynController>);

/// What the loop needs of a configured law, without knowing its type.
pub(crate) trait DynController: Send + Sync + 'static {
    fn name(&self) -> &'static str;
    fn counters(&self) -> &'static [&'static str];
    fn needs_moving_reference(&self) -> bool;
    fn law(&self) -> TypeId;
    fn params_json(&self) -> serde_json::Value;
    fn as_any(&self) -> &dyn Any;
    /// A full batch (`BATCH_LANES` runs sharing this law and a batch key).
    fn simulate_batch(
        &self,
        runs: &[&PreparedRun],
        noise: &[Noise<'_>],
        simd: Simd,
    ) -> Vec<RunMetrics>;
    /// One run, every step reported to `obs` when given.
    fn simulate_one(
        &self,
        run: &PreparedRun,
        noise: Noise<'_>,
        obs: Option<&mut dyn FnMut(&TraceSample)>,
    ) -> RunMetrics;
}

/// A law `C` with its parameters.
pub(super) struct Configured<C: Controller> {
    pub(super) params: C::Params,
}

impl ControllerSpec {
    /// Law `C` with `params`, validated (the error names the key within `[gains.<name>]`).
    pub fn new<C: Controller>(params: C::Params) -> Result<Self, ParamError> {
        C::validate(&params)?;
        Ok(ControllerSpec(Arc::new(Configured::<C> { params })))
    }

    /// Law `C` with its default (published) parameters.
    ///
    /// # Panics
    /// If `C`'s default parameters do not pass its own validation (a bug in the law).
    pub fn paper<C: Controller>() -> Self {
        ControllerSpec::new::<C>(C::Params::default())
            .unwrap_or_else(|e| panic!("{}'s default parameters are invalid: {e}", C::NAME))
    }

    /// The paper's Lyapunov law with its gains.
    pub fn lyapunov() -> Self {
        ControllerSpec::paper::<Lyapunov>()
    }

    /// Caracciolo et al.'s DFL with the paper's gains.
    pub fn dfl() -> Self {
        ControllerSpec::paper::<Dfl>()
    }

    /// The law's name ([`Controller::NAME`]).
    pub fn name(&self) -> &'static str {
        self.0.name()
    }

    /// The law's counters ([`Controller::COUNTERS`]).
    pub fn counters(&self) -> &'static [&'static str] {
        self.0.counters()
    }

    /// Whether the law needs paper Assumption 1 ([`Controller::NEEDS_MOVING_REFERENCE`]).
    pub fn needs_moving_reference(&self) -> bool {
        self.0.needs_moving_reference()
    }

    /// The parameters, if the law is `C`.
    pub fn params<C: Controller>(&self) -> Option<&C::Params> {
        self.0
            .as_any()
            .downcast_ref::<Configured<C>>()
            .map(|c| &c.params)
    }

    /// Whether the law is `C`.
    pub fn is<C: Controller>(&self) -> bool {
        self.0.law() == TypeId::of::<C>()
    }

    /// The parameters as JSON (as written to manifests and `simulate --json`).
    pub fn params_json(&self) -> serde_json::Value {
        self.0.params_json()
    }

    pub(crate) fn law(&self) -> TypeId {
        self.0.law()
    }

    pub(crate) fn erased(&self) -> &dyn DynController {
        &*self.0
    }
}

impl PartialEq for ControllerSpec {
    fn eq(&self, o: &Self) -> bool {
        self.law() == o.law() && self.params_json() == o.params_json()
    }
}

impl fmt::Debug for ControllerSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.name(), self.params_json())
    }
}

impl Serialize for ControllerSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("ControllerSpec", 2)?;
        st.serialize_field("name", self.name())?;
        st.serialize_field("params", &self.params_json())?;
        st.end()
    }
}

/// Parameters of law `C` from JSON (as [`ControllerSpec`] serialises them).
pub(crate) fn spec_from_json<C: Controller>(
    params: serde_json::Value,
) -> Result<ControllerSpec, crate::param::ParamError> {
    let p: C::Params = serde_json::from_value(params)
        .map_err(|e| crate::param::ParamError::new("params", e.to_string()))?;
    ControllerSpec::new::<C>(p).map_err(|e| e.prefixed("params"))
}

/// Which instruction set a batch may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// AVX2 where the CPU has it, else the baseline (SSE2 on x86-64).
    Best,
    /// The target's baseline only (for tests that compare the two).
    Baseline,
}

#[cfg(test)]
mod tests {
    use super::*;
    fn base() -> RunConfig {
        RunConfig::paper(
            ControllerSpec::lyapunov(),
            ReferenceSpec::parse("circle").unwrap(),
        )
    }

    #[test]
    fn paper_run_has_8000_steps() {
        let p = base().prepare().unwrap();
        assert_eq!(
            (p.steps, p.hold_steps, p.delay_steps, p.skip_steps),
            (8000, 1, 0, 1000)
        );
    }

    #[test]
    fn hold_and_delay_must_be_multiples_of_the_step() {
        let mut c = base();
        c.sampling.hold_s = 0.007;
        assert_eq!(c.prepare().unwrap_err().param, "sampling.hold_s");
        let mut c = base();
        c.sampling.delay_s = 0.0125;
        assert_eq!(c.prepare().unwrap_err().param, "sampling.delay_s");
        let mut c = base();
        c.sampling.hold_s = 0.01;
        c.sampling.delay_s = 0.015;
        let p = c.prepare().unwrap();
        assert_eq!((p.hold_steps, p.delay_steps), (2, 3));
    }

    #[test]
    fn negative_sigma_is_rejected_by_component() {
        let mut c = base();
        c.sampling.noise_sigma[4] = -0.1;
        assert_eq!(c.prepare().unwrap_err().param, "sampling.noise_sigma[4]");
    }

    #[test]
    fn nested_parameter_errors_are_prefixed() {
        let mut c = base();
        c.nominal.mass_kg = 0.0;
        assert_eq!(c.prepare().unwrap_err().param, "nominal.mass_kg");
    }
}
