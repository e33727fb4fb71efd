//! An experiment file resolved into a [`Plan`]: the base run, the laws, the axes and the
//! adaptive design, every value checked, every error naming the file and the key.

use super::axes::{AxisName, AxisValue};
use super::axis_file::{resolve_axis, AxisKind};
use super::file::{ExperimentFile, NumOrStr, RobotOverrides};
use super::plan::{check_name, ExperimentError, GridAxis, Plan, RandomAxis};
use crate::integrate::Integrator;
use crate::model::{FrictionLaw, RobotParams};
use crate::reference::ReferenceSpec;
use crate::registry::Registry;
use crate::sim::ControllerSpec;
use crate::sim::{PlantModel, RunConfig, PAPER_SIGMA};
use crate::text::tidy;
use crate::ParamError;

pub(super) fn invalid(
    file: &str,
    key: impl Into<String>,
    message: impl Into<String>,
) -> ExperimentError {
    ExperimentError::Invalid {
        file: file.into(),
        key: key.into(),
        message: message.into(),
    }
}

fn apply_robot(
    base: RobotParams,
    o: &RobotOverrides,
    file: &str,
    table: &str,
) -> Result<RobotParams, ExperimentError> {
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
            return Err(invalid(
                file,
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
            FrictionLaw::parse(f).map_err(|e| invalid(file, format!("{table}.friction"), e))?;
    }
    match &o.torque_limit_nm {
        None => {}
        Some(NumOrStr::Num(v)) => p.torque_limit_nm = Some(*v),
        Some(NumOrStr::Str(s)) if s == "none" => p.torque_limit_nm = None,
        Some(NumOrStr::Str(s)) => {
            return Err(invalid(
                file,
                format!("{table}.torque_limit_nm"),
                format!("\"{s}\" is neither a number of N·m nor \"none\""),
            ))
        }
    }
    p.validate()
        .map_err(|e| invalid(file, format!("{table}.{}", e.param), e.message))?;
    Ok(p)
}

pub(super) fn resolve(
    raw: ExperimentFile,
    text: &str,
    file: &str,
    registry: &Registry,
) -> Result<Plan, ExperimentError> {
    check_name(&raw.name).map_err(|e| invalid(file, "name", e))?;
    let references = resolve_references(&raw, registry, file)?;
    let (base, unit_sigma, base_noise_scale) = resolve_base(&raw, &references, file)?;
    let controllers = resolve_controllers(&raw, registry, file)?;
    let replicates = raw.replicates.unwrap_or(1);
    if replicates == 0 {
        return Err(invalid(file, "replicates", "must be at least 1"));
    }
    let (mut grid, random) = resolve_axes(&raw, base.plant_model, (registry, &controllers), file)?;
    // The base run must be valid for every controller ...
    for c in &controllers {
        let mut cfg = base.clone();
        cfg.controller = c.clone();
        cfg.prepare()
            .map_err(|e| invalid(file, file_key_for(&e.param), e.message))?;
    }
    let adaptive = match &raw.adaptive {
        None => None,
        Some(a) => Some(resolve_adaptive(
            a,
            &raw,
            &mut grid,
            controllers.len(),
            file,
        )?),
    };
    let replicates = adaptive
        .as_ref()
        .map_or(replicates, |d| d.settings.max_replicates);
    let (sensitivity, rare_event, replicates) =
        resolve_layouts(&raw, &random, adaptive.is_some(), replicates, file)?;
    let other = adaptive.is_some() || sensitivity.is_some() || rare_event.is_some();
    let worst_case = resolve_worst_case(&raw, &random, other, file)?;
    let replicates = worst_case
        .as_ref()
        .map_or(replicates, |w| w.settings.budget_runs);
    let (design_kind, design) =
        resolve_design(&raw, adaptive.is_some(), random.len(), replicates, file)?;
    let mut plan = Plan {
        name: raw.name.clone(),
        seed: raw.seed,
        source: text.to_string(),
        source_name: file.to_string(),
        hash: String::new(),
        text_hash: format!("{:016x}", super::fnv1a64(text.as_bytes())),
        reference_checks: reference_checks(&base, &references),
        references,
        base,
        unit_sigma,
        base_noise_scale,
        controllers,
        grid,
        random,
        replicates,
        traces: raw.traces.clone().unwrap_or_default(),
        adaptive,
        design,
        design_kind,
        sensitivity,
        rare_event,
        worst_case,
        gains: super::gain_axes::GainSet::new(
            raw.gains.clone().unwrap_or_default(),
            registry.clone(),
        ),
    };
    // The size first: it is cheap, and checking every value of a huge grid is not.
    check_size(&plan, file)?;
    check_axis_values(&plan, file)?;
    plan.hash = super::identity::identity_hash(&plan, &plan.identity());
    Ok(plan)
}

/// `design`: how the random axes are sampled (refused with `[adaptive]`, which adds replicates
/// round by round).
fn resolve_design(
    raw: &ExperimentFile,
    adaptive: bool,
    dims: usize,
    replicates: u64,
    file: &str,
) -> Result<(crate::design::DesignKind, crate::design::RandomDesign), ExperimentError> {
    let design_kind = raw.design.unwrap_or_default();
    if adaptive && design_kind != crate::design::DesignKind::Iid {
        return Err(invalid(
            file,
            "design",
            format!("`{}` fixes the replicates in advance, while [adaptive] adds them round by round; use design = \"iid\" (the default) with [adaptive]", design_kind.name()),
        ));
    }
    let design = crate::design::RandomDesign::new(design_kind, dims, replicates, raw.seed)
        .map_err(|e| {
            let key = match e {
                crate::design::DesignError::NotPowerOfTwo { .. }
                | crate::design::DesignError::TooManyPoints(_) => "replicates",
                _ => "design",
            };
            invalid(file, key, e.to_string())
        })?;
    Ok((design_kind, design))
}

/// What `[sensitivity]` or `[rare_event]` resolve to, with the replicates they set.
type Layouts = (
    Option<super::saltelli::Saltelli>,
    Option<super::rare_event::RareEvent>,
    u64,
);

/// `[sensitivity]` and `[rare_event]`, each of which sets the replicates (the run-id layout)
/// itself.
fn resolve_layouts(
    raw: &ExperimentFile,
    random: &[super::plan::RandomAxis],
    adaptive: bool,
    replicates: u64,
    file: &str,
) -> Result<Layouts, ExperimentError> {
    let sensitivity = resolve_sensitivity(raw, random, adaptive, file)?;
    let replicates = sensitivity.as_ref().map_or(replicates, |s| s.replicates());
    let rare_event = resolve_rare_event(raw, random, adaptive || sensitivity.is_some(), file)?;
    let replicates = rare_event.as_ref().map_or(replicates, |r| r.replicates());
    Ok((sensitivity, rare_event, replicates))
}

/// `[rare_event]`: subset simulation per cell, which sets the run-id layout itself.
fn resolve_rare_event(
    raw: &ExperimentFile,
    random: &[super::plan::RandomAxis],
    other_design: bool,
    file: &str,
) -> Result<Option<super::rare_event::RareEvent>, ExperimentError> {
    let Some(r) = &raw.rare_event else {
        return Ok(None);
    };
    if random.iter().any(|r| r.axis == super::AxisName::HoldS) {
        return Err(invalid(file, "axes.hold_s", "cannot be random with [rare_event]: the hold sets how many noise normals a run reads, which must be the same for every point of a cell; make it a grid axis"));
    }
    if other_design {
        return Err(invalid(file, "rare_event", "cannot be combined with [adaptive] or [sensitivity] (each decides which runs happen); run them as separate experiments"));
    }
    if raw.replicates.is_some() {
        return Err(invalid(file, "replicates", "[rare_event] decides the runs per cell itself (samples_per_level per level); remove `replicates`"));
    }
    if raw
        .design
        .is_some_and(|d| d != crate::design::DesignKind::Iid)
    {
        return Err(invalid(
            file,
            "design",
            "[rare_event] moves its random inputs in standard normal space itself; remove `design`",
        ));
    }
    super::rare_event::RareEvent::new(r)
        .map(Some)
        .map_err(|(key, message)| invalid(file, &key, message))
}

/// `[worst_case]`: a search per cell over the box the random axes span, which sets the run-id
/// layout itself.
fn resolve_worst_case(
    raw: &ExperimentFile,
    random: &[super::plan::RandomAxis],
    other_design: bool,
    file: &str,
) -> Result<Option<super::worst_case::WorstCase>, ExperimentError> {
    use super::axes::Distribution;
    let Some(w) = &raw.worst_case else {
        return Ok(None);
    };
    if other_design {
        return Err(invalid(file, "worst_case", "cannot be combined with [adaptive], [sensitivity] or [rare_event] (each decides which runs happen); run them as separate experiments"));
    }
    if raw.replicates.is_some() {
        return Err(invalid(
            file,
            "replicates",
            "[worst_case] decides the runs per cell itself (budget_runs); remove `replicates`",
        ));
    }
    if raw
        .design
        .is_some_and(|d| d != crate::design::DesignKind::Iid)
    {
        return Err(invalid(
            file,
            "design",
            "[worst_case] places its points itself; remove `design`",
        ));
    }
    if random.is_empty() {
        return Err(invalid(file, "axes", "[worst_case] searches the box its random axes span, and there is none: give e.g. mass_error = { uniform = [-0.2, 0.2] }"));
    }
    for r in random {
        if !matches!(
            r.dist,
            Distribution::Uniform(..) | Distribution::LogUniform(..)
        ) {
            return Err(invalid(
                file,
                format!("axes.{}", r.axis.key()),
                format!("is {}, which has no box to search; give its bounds as uniform = [lo, hi] (or log_uniform), or make it a grid axis", r.dist.describe()),
            ));
        }
    }
    super::worst_case::WorstCase::new(w, raw.seed)
        .map(Some)
        .map_err(|(key, message)| invalid(file, &key, message))
}

/// `[sensitivity]`: a Saltelli design over the random axes (and the noise), which fixes the
/// replicates itself.
fn resolve_sensitivity(
    raw: &ExperimentFile,
    random: &[super::plan::RandomAxis],
    adaptive: bool,
    file: &str,
) -> Result<Option<super::saltelli::Saltelli>, ExperimentError> {
    let Some(s) = &raw.sensitivity else {
        return Ok(None);
    };
    if adaptive {
        return Err(invalid(file, "sensitivity", "cannot be combined with [adaptive] (rounds add replicates; a Saltelli design fixes them); run them as two experiments"));
    }
    if raw.replicates.is_some() {
        return Err(invalid(file, "replicates", "[sensitivity] sets the runs per grid point itself (base_samples × (factors + 2)); remove `replicates`"));
    }
    if raw
        .design
        .is_some_and(|d| d != crate::design::DesignKind::Iid)
    {
        return Err(invalid(file, "design", "[sensitivity] samples its own Saltelli design on a scrambled Sobol' sequence; remove `design`"));
    }
    let axes = random.iter().map(|r| r.axis.key().to_string()).collect();
    super::saltelli::Saltelli::new(s, axes, raw.seed)
        .map(Some)
        .map_err(|(key, message)| invalid(file, key, message))
}

/// The base run of the file: robot, plant model, horizon, step, initial state, the loop and
/// the metrics. Returns it with the unit σ vector and the base noise scale.
fn resolve_base(
    raw: &ExperimentFile,
    references: &[ReferenceSpec],
    file: &str,
) -> Result<(RunConfig, [f64; 6], f64), ExperimentError> {
    let base_name = raw.reference.as_deref().unwrap_or("lissajous");
    let reference = crate::reference::find_named(references, base_name)
        .map_err(|e| invalid(file, "reference", e))?
        .clone();
    let plant = apply_robot(
        RobotParams::default(),
        raw.plant.as_ref().unwrap_or(&RobotOverrides::default()),
        file,
        "plant",
    )?;
    let nominal = apply_robot(
        plant,
        raw.nominal.as_ref().unwrap_or(&RobotOverrides::default()),
        file,
        "nominal",
    )?;
    let mut base = RunConfig::paper(ControllerSpec::lyapunov(), reference);
    base.plant = plant;
    base.nominal = nominal;
    base.plant_model = match raw.plant_model.as_deref() {
        None | Some("full") => PlantModel::Full,
        Some("reduced") => PlantModel::Reduced,
        Some(o) => {
            return Err(invalid(
                file,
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
    let (unit_sigma, base_noise_scale) = resolve_loop(&mut base, raw, file)?;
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
    }
    Ok((base, unit_sigma, base_noise_scale))
}

/// `[loop]` onto `base`: noise (unit σ and scale), hold, delay, integrator.
fn resolve_loop(
    base: &mut RunConfig,
    raw: &ExperimentFile,
    file: &str,
) -> Result<([f64; 6], f64), ExperimentError> {
    let lp = raw.loop_.clone().unwrap_or_default();
    let unit_sigma = lp.noise_sigma.unwrap_or(PAPER_SIGMA);
    if let Some((i, s)) = unit_sigma
        .iter()
        .enumerate()
        .find(|(_, s)| !(s.is_finite() && **s >= 0.0))
    {
        return Err(invalid(
            file,
            format!("loop.noise_sigma[{i}]"),
            format!("a standard deviation must be finite and ≥ 0, got {s}"),
        ));
    }
    let base_noise_scale = lp.noise_scale.unwrap_or(0.0);
    if !(base_noise_scale >= 0.0 && base_noise_scale.is_finite()) {
        return Err(invalid(
            file,
            "loop.noise_scale",
            format!("must be finite and ≥ 0, got {base_noise_scale}"),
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
                return Err(invalid(
                    file,
                    "loop.integrator",
                    format!("unknown integrator \"{o}\"; allowed: \"dp5\", \"rk4\""),
                ))
            }
        };
    }
    Ok((unit_sigma, base_noise_scale))
}

/// `[axes]`: grid and random axes, each in `AxisName` order, checked independent.
fn resolve_axes(
    raw: &ExperimentFile,
    plant_model: PlantModel,
    (registry, controllers): (&Registry, &[ControllerSpec]),
    file: &str,
) -> Result<(Vec<GridAxis>, Vec<RandomAxis>), ExperimentError> {
    let mut grid = Vec::new();
    let mut random = Vec::new();
    for (name, a) in raw.axes.iter() {
        let axis = axis_of_key(name, registry, controllers, file)?;
        match resolve_axis((name, axis), a, file)? {
            AxisKind::Grid(values) => grid.push(GridAxis { axis, values }),
            AxisKind::Random(dist) => random.push(RandomAxis { axis, dist }),
        }
    }
    grid.sort_by_key(|g| g.axis);
    random.sort_by_key(|r| r.axis);
    check_axes_independent(&grid, &random, plant_model, file)?;
    Ok((grid, random))
}

/// The axis of `[axes]` key `name`: a model axis, or a gain of a law the plan runs.
fn axis_of_key(
    name: &str,
    registry: &Registry,
    controllers: &[ControllerSpec],
    file: &str,
) -> Result<AxisName, ExperimentError> {
    if let Some(axis) = AxisName::from_key(name) {
        return Ok(axis);
    }
    if !name.starts_with(super::gain_axes::PREFIX) {
        let allowed: Vec<&str> = AxisName::ALL.iter().map(|a| a.key()).collect();
        return Err(invalid(
            file,
            format!("axes.{name}"),
            format!(
                "unknown axis; allowed: {}, and gains.<law>.<key> (a gain, e.g. gains.lyapunov.k1)",
                allowed.join(", ")
            ),
        ));
    }
    let key = format!("axes.{name}");
    let g =
        super::gain_axes::GainAxis::parse(name, registry).map_err(|m| invalid(file, &key, m))?;
    if !controllers.iter().any(|c| c.name() == g.law()) {
        let names: Vec<&str> = controllers.iter().map(|c| c.name()).collect();
        return Err(invalid(
            file,
            key,
            format!(
                "varies a gain of {}, which this experiment does not run (controllers = [{}]); add \"{}\" to controllers or remove the axis",
                g.law(),
                names.join(", "),
                g.law()
            ),
        ));
    }
    Ok(AxisName::Gain(g))
}

/// Each axis value must make a valid run on its own, for every controller (random axes: their
/// support's ends; a boundary search: every value of its lattice, so that no midpoint is an
/// invalid run).
fn check_axis_values(plan: &Plan, file: &str) -> Result<(), ExperimentError> {
    let refined_axis = plan
        .adaptive
        .as_ref()
        .and_then(|d| d.refine.as_ref())
        .map(|r| plan.grid[r.index].axis);
    for (axis, vals) in plan
        .grid
        .iter()
        .map(|g| (g.axis, g.values.clone()))
        .chain(plan.random.iter().map(|r| (r.axis, r.dist.extremes())))
    {
        for v in vals {
            for c in 0..plan.controllers.len() {
                let key = format!("axes.{}", axis.key());
                let values = [(axis, v.clone())];
                let (cfg, _) = plan
                    .configure(c, &values)
                    .map_err(|(_, e)| invalid(file, key.clone(), format!("value {v}: {e}")))?;
                // Assumption 1 from the plan's cache: a 10⁶-value axis is then checked in
                // seconds, not re-sampling the reference a thousand times per value.
                cfg.prepare_with(&|c| plan.check_reference(c)).map_err(|e| match refined_axis {
                    Some(a) if a == axis => invalid(
                        file,
                        "adaptive.refine.tolerance",
                        format!(
                            "the search along {} would try {v}, which is not a valid value: {e}; choose grid values and a tolerance whose midpoints are valid (for a delay or hold: coarse steps of step_s × 2^k)",
                            axis.key()
                        ),
                    ),
                    _ => invalid(file, key.clone(), format!("value {v}: {e}")),
                })?;
            }
        }
    }
    Ok(())
}

/// Run ids are u64 and every count multiplies: refuse sweeps whose size overflows 2^53 (so
/// that counts stay exact as f64 in summaries and notebooks), and traces of runs it lacks.
fn check_size(plan: &Plan, file: &str) -> Result<(), ExperimentError> {
    let total = plan
        .grid
        .iter()
        .try_fold(plan.replicates, |acc, g| {
            acc.checked_mul(g.values.len() as u64)
        })
        .and_then(|n| n.checked_mul(plan.controllers.len() as u64));
    if total.is_none_or(|n| n > 1 << 53) {
        return Err(invalid(
            file,
            "replicates",
            "grid points × replicates × controllers exceeds 2^53 runs; split the sweep into smaller experiments",
        ));
    }
    if let Some(&bad) = plan.traces.iter().find(|&&t| t >= plan.total_runs()) {
        return Err(invalid(
            file,
            "traces",
            format!(
                "run id {bad} is out of range (the plan has {} runs, ids 0..{})",
                plan.total_runs(),
                plan.total_runs()
            ),
        ));
    }
    Ok(())
}

/// Validate `[adaptive]` and, for a boundary search, put the refined axis on its lattice.
fn resolve_adaptive(
    a: &crate::adaptive::AdaptiveFile,
    raw: &ExperimentFile,
    grid: &mut [GridAxis],
    controllers: usize,
    file: &str,
) -> Result<crate::adaptive::Design, ExperimentError> {
    use crate::adaptive::{AdaptiveSettings, Design, RefinedAxis};
    let settings = AdaptiveSettings::resolve(a).map_err(|(k, m)| invalid(file, k, m))?;
    if raw.replicates.is_some() {
        return Err(invalid(
            file,
            "replicates",
            "an [adaptive] sweep sets its replicates with adaptive.round_replicates and adaptive.max_replicates; remove `replicates`",
        ));
    }
    let mut refined = None;
    if let Some(r) = &settings.refine {
        let key = "adaptive.refine.axis";
        let Some(index) = grid.iter().position(|g| g.axis.key() == r.axis) else {
            let names: Vec<&str> = grid.iter().map(|g| g.axis.key()).collect();
            return Err(invalid(
                file,
                key,
                format!(
                    "\"{}\" is not a grid axis of [axes] (grid axes: {}); refine one of them",
                    r.axis,
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ),
            ));
        };
        let coarse: Vec<f64> = grid[index]
            .values
            .iter()
            .map(|v| match v {
                AxisValue::Num(x) => Ok(*x),
                AxisValue::Str(_) => Err(invalid(
                    file,
                    key,
                    format!(
                        "axis \"{}\" has named values; refine a numeric axis",
                        r.axis
                    ),
                )),
            })
            .collect::<Result<_, _>>()?;
        let lattice = RefinedAxis::new(index, coarse, r.tolerance, tidy)
            .map_err(|m| invalid(file, format!("axes.{}", r.axis), m))?;
        grid[index].values = lattice.values.iter().map(|&v| AxisValue::Num(v)).collect();
        refined = Some(lattice);
    }
    Ok(Design {
        settings,
        controllers: controllers as u64,
        axis_lengths: grid.iter().map(|g| g.values.len() as u64).collect(),
        refine: refined,
    })
}

/// Refuse axes that write the same run parameter (one would silently win while both are
/// recorded), and axes that cannot change a run on the chosen plant model.
fn check_axes_independent(
    grid: &[GridAxis],
    random: &[RandomAxis],
    plant_model: PlantModel,
    file: &str,
) -> Result<(), ExperimentError> {
    let mut axes: Vec<AxisName> = grid
        .iter()
        .map(|g| g.axis)
        .chain(random.iter().map(|r| r.axis))
        .collect();
    axes.sort();
    for (i, a) in axes.iter().enumerate() {
        if !a.affects(plant_model) {
            let model = match plant_model {
                PlantModel::Full => "full",
                PlantModel::Reduced => "reduced",
            };
            return Err(invalid(
                file,
                format!("axes.{}", a.key()),
                format!("has no effect on the {model} plant (plant_model = \"{model}\"): every run would be the same; remove the axis or change plant_model"),
            ));
        }
        for b in &axes[i + 1..] {
            if let (AxisName::Gain(ga), AxisName::Gain(gb)) = (a, b) {
                if ga.overlaps(*gb) {
                    return Err(invalid(
                        file,
                        format!("axes.{}", b.key()),
                        format!("sets a number that axes.{} also sets; one would silently override the other while rows record both; keep one of them", a.key()),
                    ));
                }
            }
            if let Some(p) = a.writes().iter().find(|p| b.writes().contains(p)) {
                return Err(invalid(
                    file,
                    format!("axes.{}", b.key()),
                    format!(
                        "sets `{p}`, which axes.{} also sets; one would silently override the other while rows record both; keep one of them",
                        a.key()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The file key for a run parameter named by `RunConfig::prepare`.
fn file_key_for(param: &str) -> String {
    if let Some(rest) = param.strip_prefix("sampling.") {
        if rest == "step_s" {
            return "step_s".into();
        }
        return format!("loop.{rest}");
    }
    if param == "metrics.horizon_s" {
        return "horizon_s".into();
    }
    if let Some(rest) = param.strip_prefix("controller.") {
        return format!("gains.{rest}");
    }
    param.to_string()
}

/// The laws of `controllers = [...]` (default: the built-in two), with their parameters from
/// `[gains]`. Every key of `[gains]` must belong to a registered law, and each law's table is
/// checked even when the law is not listed, so a typo never passes silently.
fn resolve_controllers(
    raw: &ExperimentFile,
    registry: &Registry,
    file: &str,
) -> Result<Vec<ControllerSpec>, ExperimentError> {
    let gains = raw.gains.clone().unwrap_or_default();
    let gains_error = |e: ParamError| {
        let message = crate::text::with_suggestion(&e.message);
        invalid(file, format!("gains.{}", e.param), message)
    };
    let mut laws_with_gains: Vec<&'static str> = Vec::new();
    for key in gains.keys() {
        match registry.law_of_gain_key(key) {
            Some(law) if !laws_with_gains.contains(&law) => laws_with_gains.push(law),
            Some(_) => {}
            None => {
                return Err(invalid(
                    file,
                    format!("gains.{key}"),
                    format!(
                        "unknown key; [gains] holds {}",
                        registry.describe_gain_keys()
                    ),
                ))
            }
        }
    }
    // Each law whose tables are present, parsed and validated once.
    let mut parsed: Vec<ControllerSpec> = Vec::new();
    for law in laws_with_gains {
        let spec = registry
            .controller_from_gains(law, &gains)
            .map_err(gains_error)?;
        parsed.extend(spec);
    }
    let names = raw
        .controllers
        .clone()
        .unwrap_or_else(|| vec!["lyapunov".into(), "dfl".into()]);
    if names.is_empty() {
        return Err(invalid(
            file,
            "controllers",
            format!(
                "needs at least one of {}",
                registry
                    .controller_names()
                    .iter()
                    .map(|n| format!("\"{n}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let mut controllers: Vec<ControllerSpec> = Vec::new();
    for n in &names {
        let name = n.trim().to_ascii_lowercase();
        if controllers.iter().any(|c| c.name() == name) {
            return Err(invalid(
                file,
                "controllers",
                format!("\"{n}\" is listed twice"),
            ));
        }
        let spec = match parsed.iter().find(|c| c.name() == name) {
            Some(c) => c.clone(),
            None => registry
                .controller_from_gains(&name, &gains)
                .map_err(gains_error)?
                .ok_or_else(|| invalid(file, "controllers", registry.unknown_controller(&name)))?,
        };
        controllers.push(spec);
    }
    Ok(controllers)
}

/// Assumption 1 for every reference of the plan, as a run of `base` by a law that needs it.
fn reference_checks(
    base: &RunConfig,
    references: &[ReferenceSpec],
) -> Vec<(ReferenceSpec, Result<(), ParamError>)> {
    let mut cfg = base.clone();
    cfg.controller = ControllerSpec::lyapunov();
    references
        .iter()
        .map(|r| {
            cfg.reference = r.clone();
            (r.clone(), cfg.check_reference())
        })
        .collect()
}

/// The references a file can name: each registered kind with its defaults, then the file's
/// `[references.<name>]` tables (whose names may not shadow a kind's).
fn resolve_references(
    raw: &ExperimentFile,
    registry: &Registry,
    file: &str,
) -> Result<Vec<ReferenceSpec>, ExperimentError> {
    let mut out: Vec<ReferenceSpec> = registry
        .reference_kinds()
        .iter()
        .map(|k| {
            registry
                .default_reference(k)
                .expect("a kind's defaults are valid")
        })
        .collect();
    for (name, table) in &raw.references {
        let key = format!("references.{name}");
        check_name(name).map_err(|e| invalid(file, key.clone(), e))?;
        if out.iter().any(|r| r.name() == name) {
            return Err(invalid(
                file,
                key,
                format!("`{name}` is a built-in reference kind; give the path another name"),
            ));
        }
        let r = registry.reference(name, table).map_err(|e| {
            let k = if e.param.is_empty() {
                key.clone()
            } else {
                format!("{key}.{}", e.param)
            };
            invalid(file, k, e.message)
        })?;
        out.push(r);
    }
    Ok(out)
}
