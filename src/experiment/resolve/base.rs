//! The base run of an experiment file: robot parameters, plant model, horizon, step, initial
//! state, `[loop]` and `[metrics]`.

use crate::experiment::file::{ExperimentFile, NumOrStr, RobotOverrides};
use crate::integrate::Integrator;
use crate::model::{FrictionLaw, RobotParams};
use crate::param::ParamError;
use crate::reference::ReferenceSpec;
use crate::sim::ControllerSpec;
use crate::sim::{PlantModel, RunConfig, PAPER_SIGMA};
use crate::text::Num;

pub(super) fn apply_robot(
    base: RobotParams,
    o: &RobotOverrides,
    table: &str,
) -> Result<RobotParams, ParamError> {
    let mut p = match o.set.as_deref() {
        None => base,
        Some("default") => RobotParams {
            friction_law: base.friction_law,
            ..RobotParams::atrv2()
        },
        Some("alternative") => RobotParams {
            friction_law: base.friction_law,
            ..RobotParams::atrv2_alternative()
        },
        Some(other) => {
            return Err(ParamError::new(
                format!("{table}.set"),
                format!("unknown set \"{other}\"; allowed: \"default\", \"alternative\""),
            ))
        }
    };
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = o.$f { p.$f = v; } )* };
    }
    set!(
        mass_kg,
        inertia_kgm2,
        a_m,
        b_m,
        t_m,
        wheel_radius_m,
        d0_m,
        gravity_mps2,
        rolling_friction,
        lateral_friction
    );
    if let Some(f) = &o.friction {
        p.friction_law =
            FrictionLaw::parse(f).map_err(|e| ParamError::new(format!("{table}.friction"), e))?;
    }
    match &o.torque_limit_nm {
        None => {}
        Some(NumOrStr::Num(v)) => p.torque_limit_nm = Some(*v),
        Some(NumOrStr::Str(s)) if s == "none" => p.torque_limit_nm = None,
        Some(NumOrStr::Str(s)) => {
            return Err(ParamError::new(
                format!("{table}.torque_limit_nm"),
                format!("\"{s}\" is neither a number of N·m nor \"none\""),
            ))
        }
    }
    p.validate()
        .map_err(|e| ParamError::new(format!("{table}.{}", e.param), e.message))?;
    Ok(p)
}

/// The base run of the file: robot, plant model, horizon, step, initial state, the loop and
/// the metrics. Returns it with the unit σ vector and the base noise scale.
pub(super) fn resolve_base(
    raw: &ExperimentFile,
    references: &[ReferenceSpec],
) -> Result<(RunConfig, [f64; 6], f64), ParamError> {
    let base_name = raw.reference.as_deref().unwrap_or("lissajous");
    let reference = crate::reference::find_named(references, base_name)
        .map_err(|e| ParamError::new("reference", e))?
        .clone();
    let plant = apply_robot(
        RobotParams::default(),
        raw.plant.as_ref().unwrap_or(&RobotOverrides::default()),
        "plant",
    )?;
    let nominal = apply_robot(
        plant,
        raw.nominal.as_ref().unwrap_or(&RobotOverrides::default()),
        "nominal",
    )?;
    let mut base = RunConfig::paper(ControllerSpec::lyapunov(), reference);
    base.plant = plant;
    base.nominal = nominal;
    base.plant_model = match raw.plant_model.as_deref() {
        None | Some("full") => PlantModel::Full,
        Some("reduced") => PlantModel::Reduced,
        Some(o) => {
            return Err(ParamError::new(
                "plant_model",
                format!("unknown model \"{o}\"; allowed: \"full\", \"reduced\""),
            ))
        }
    };
    if let Some(h) = raw.horizon_s {
        base.metrics.horizon_s = h;
    }
    if let Some(s) = raw.step_s {
        base.sampling.step_s = s;
    }
    if let Some(x0) = raw.initial_state {
        base.initial_state = x0;
    }
    let (unit_sigma, base_noise_scale) = resolve_loop(&mut base, raw)?;
    if let Some(m) = &raw.metrics {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = m.$f { base.metrics.$f = v; } )* };
        }
        set!(
            t_skip_s,
            e_fail_m,
            stop_on_failure,
            icr_min_rate_radps,
            reference_min_speed_mps
        );
        base.metrics.failure = failure_rule(m)?;
    }
    Ok((base, unit_sigma, base_noise_scale))
}

/// `failure` with the keys its rule takes; a key of another rule is an error, not ignored.
fn failure_rule(
    m: &crate::experiment::file::MetricOverrides,
) -> Result<crate::sim::FailureRule, ParamError> {
    use crate::sim::FailureRule;
    let rule = m.failure.as_deref().unwrap_or("exceed");
    let need = |key: &str, v: Option<f64>| {
        v.ok_or_else(|| {
            ParamError::new(
                format!("metrics.{key}"),
                format!("failure = \"{rule}\" needs `{key}` (seconds)"),
            )
        })
    };
    let unused = |key: &str, v: Option<f64>| {
        match v {
        Some(_) => Err(ParamError::new(format!("metrics.{key}"),
            format!("is not used by failure = \"{rule}\"; remove it, or choose the rule that takes it (persist_s: \"persist\"; t_from_s, t_to_s: \"window\")"),
        )),
        None => Ok(()),
    }
    };
    let r = match rule {
        "exceed" => FailureRule::Exceed,
        "persist" => FailureRule::Persist {
            persist_s: need("persist_s", m.persist_s)?,
        },
        "window" => FailureRule::Window {
            t_from_s: need("t_from_s", m.t_from_s)?,
            t_to_s: need("t_to_s", m.t_to_s)?,
        },
        other => {
            return Err(ParamError::new("metrics.failure",
                format!("unknown rule \"{other}\"; allowed: \"exceed\" (the default: e > e_fail at any t ≥ t_skip), \"persist\" (for persist_s seconds), \"window\" (within [t_from_s, t_to_s])"),
            ))
        }
    };
    if !matches!(r, FailureRule::Persist { .. }) {
        unused("persist_s", m.persist_s)?;
    }
    if !matches!(r, FailureRule::Window { .. }) {
        unused("t_from_s", m.t_from_s)?;
        unused("t_to_s", m.t_to_s)?;
    }
    Ok(r)
}

/// `[loop]` onto `base`: noise (unit σ and scale), hold, delay, integrator.
pub(super) fn resolve_loop(
    base: &mut RunConfig,
    raw: &ExperimentFile,
) -> Result<([f64; 6], f64), ParamError> {
    let lp = raw.loop_.clone().unwrap_or_default();
    let unit_sigma = lp.noise_sigma.unwrap_or(PAPER_SIGMA);
    if let Some((i, s)) = unit_sigma
        .iter()
        .enumerate()
        .find(|(_, s)| !(s.is_finite() && **s >= 0.0))
    {
        return Err(ParamError::new(
            format!("loop.noise_sigma[{i}]"),
            format!(
                "a standard deviation must be finite and ≥ 0, got {}",
                Num(*s)
            ),
        ));
    }
    let base_noise_scale = lp.noise_scale.unwrap_or(0.0);
    if !(base_noise_scale >= 0.0 && base_noise_scale.is_finite()) {
        return Err(ParamError::new(
            "loop.noise_scale",
            format!("must be finite and ≥ 0, got {}", Num(base_noise_scale)),
        ));
    }
    base.sampling.noise_sigma = unit_sigma.map(|s| s * base_noise_scale);
    if let Some(h) = lp.hold_s {
        base.sampling.hold_s = h;
    }
    if let Some(d) = lp.delay_s {
        base.sampling.delay_s = d;
    }
    if let Some(i) = lp.integrator.as_deref() {
        base.sampling.integrator = match i {
            "dp5" => Integrator::DormandPrince5,
            "rk4" => Integrator::Rk4,
            o => {
                return Err(ParamError::new(
                    "loop.integrator",
                    format!("unknown integrator \"{o}\"; allowed: \"dp5\", \"rk4\""),
                ))
            }
        };
    }
    Ok((unit_sigma, base_noise_scale))
}
