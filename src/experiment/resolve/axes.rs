//! `[axes]`: grid and random axes, and the checks across them (independence, size, every
//! value a valid run).

use crate::experiment::axes::AxisName;
use crate::experiment::axis_file::{resolve_axis, AxisKind};
use crate::experiment::file::ExperimentFile;
use crate::experiment::gain_axes;
use crate::experiment::plan::{GridAxis, Plan, RandomAxis};
use crate::param::ParamError;
use crate::registry::Registry;
use crate::sim::ControllerSpec;
use crate::sim::PlantModel;

/// `[axes]`: grid and random axes, each in `AxisName` order, checked independent.
pub(super) fn resolve_axes(
    raw: &ExperimentFile,
    plant_model: PlantModel,
    (registry, controllers): (&Registry, &[ControllerSpec]),
) -> Result<(Vec<GridAxis>, Vec<RandomAxis>), ParamError> {
    let mut grid = Vec::new();
    let mut random = Vec::new();
    for (name, a) in raw.axes.iter() {
        let axis = axis_of_key(name, registry, controllers)?;
        match resolve_axis((name, axis), a)? {
            AxisKind::Grid(values) => grid.push(GridAxis { axis, values }),
            AxisKind::Random(dist) => random.push(RandomAxis { axis, dist }),
        }
    }
    grid.sort_by_key(|g| g.axis);
    random.sort_by_key(|r| r.axis);
    check_axes_independent(&grid, &random, plant_model)?;
    Ok((grid, random))
}

/// The axis of `[axes]` key `name`: a model axis, or a gain of a law the plan runs.
pub(super) fn axis_of_key(
    name: &str,
    registry: &Registry,
    controllers: &[ControllerSpec],
) -> Result<AxisName, ParamError> {
    if let Some(axis) = AxisName::from_key(name) {
        return Ok(axis);
    }
    if !name.starts_with(gain_axes::PREFIX) {
        let allowed: Vec<&str> = AxisName::ALL.iter().map(|a| a.key()).collect();
        return Err(ParamError::new(
            format!("axes.{name}"),
            format!(
                "unknown axis; allowed: {}, and gains.<law>.<key> (a gain, e.g. gains.lyapunov.k1)",
                allowed.join(", ")
            ),
        ));
    }
    let key = format!("axes.{name}");
    let g = gain_axes::GainAxis::parse(name, registry).map_err(|m| ParamError::new(&key, m))?;
    if !controllers.iter().any(|c| c.name() == g.law()) {
        let names: Vec<&str> = controllers.iter().map(|c| c.name()).collect();
        return Err(ParamError::new(key,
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
pub(super) fn check_axis_values(plan: &Plan) -> Result<(), ParamError> {
    let refined_axis = plan
        .layout
        .adaptive()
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
                    .map_err(|(_, e)| ParamError::new(key.clone(), format!("value {v}: {e}")))?;
                // Assumption 1 from the plan's cache: a 10⁶-value axis is then checked in
                // seconds, not re-sampling the reference a thousand times per value.
                cfg.prepare_with(&|c| plan.check_reference(c)).map_err(|e| match refined_axis {
                    Some(a) if a == axis => ParamError::new("adaptive.refine.tolerance",
                        format!(
                            "the search along {} would try {v}, which is not a valid value: {e}; choose grid values and a tolerance whose midpoints are valid (for a delay or hold: coarse steps of step_s × 2^k)",
                            axis.key()
                        ),
                    ),
                    _ => ParamError::new(key.clone(), format!("value {v}: {e}")),
                })?;
            }
        }
    }
    Ok(())
}

/// Run ids are u64 and every count multiplies: refuse sweeps whose size overflows 2^53 (so
/// that counts stay exact as f64 in summaries and notebooks), and traces of runs it lacks.
pub(super) fn check_size(plan: &Plan) -> Result<(), ParamError> {
    let total = plan
        .grid
        .iter()
        .try_fold(plan.replicates, |acc, g| {
            acc.checked_mul(g.values.len() as u64)
        })
        .and_then(|n| n.checked_mul(plan.controllers.len() as u64));
    if total.is_none_or(|n| n > 1 << 53) {
        let key = plan.layout.replicates_key();
        return Err(ParamError::new(key,
            format!("grid points × {} × controllers exceeds 2^53 runs; split the sweep into smaller experiments", key.rsplit('.').next().unwrap_or(key)),
        ));
    }
    if let Some(&bad) = plan.traces.iter().find(|&&t| t >= plan.total_runs()) {
        return Err(ParamError::new(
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

/// Refuse axes that write the same run parameter (one would silently win while both are
/// recorded), and axes that cannot change a run on the chosen plant model.
pub(super) fn check_axes_independent(
    grid: &[GridAxis],
    random: &[RandomAxis],
    plant_model: PlantModel,
) -> Result<(), ParamError> {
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
            return Err(ParamError::new(format!("axes.{}", a.key()),
                format!("has no effect on the {model} plant (plant_model = \"{model}\"): every run would be the same; remove the axis or change plant_model"),
            ));
        }
        for b in &axes[i + 1..] {
            if let (AxisName::Gain(ga), AxisName::Gain(gb)) = (a, b) {
                if ga.overlaps(*gb) {
                    return Err(ParamError::new(format!("axes.{}", b.key()),
                        format!("sets a number that axes.{} also sets; one would silently override the other while rows record both; keep one of them", a.key()),
                    ));
                }
            }
            if let Some(p) = a.writes().iter().find(|p| b.writes().contains(p)) {
                return Err(ParamError::new(format!("axes.{}", b.key()),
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
