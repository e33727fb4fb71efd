//! How an experiment's runs are laid out over replicates: the sampling `design`, and the
//! `[adaptive]`, `[sensitivity]`, `[rare_event]` and `[worst_case]` layouts, each of which
//! fixes the replicates itself.

use crate::experiment::axes::{AxisName, AxisValue, Distribution};
use crate::experiment::file::ExperimentFile;
use crate::experiment::plan::{GridAxis, RandomAxis};
use crate::experiment::rare_event::RareEvent;
use crate::experiment::saltelli::Saltelli;
use crate::experiment::worst_case::WorstCase;
use crate::experiment::Layout;
use crate::param::ParamError;
use crate::text::tidy;

/// `design`: how the random axes are sampled (refused with `[adaptive]`, which adds replicates
/// round by round).
pub(super) fn resolve_design(
    raw: &ExperimentFile,
    adaptive: bool,
    dims: usize,
    replicates: u64,
) -> Result<crate::design::RandomDesign, ParamError> {
    let design_kind = raw.design.unwrap_or_default();
    if adaptive && design_kind != crate::design::DesignKind::Iid {
        return Err(ParamError::new("design",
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
            ParamError::new(key, e.to_string())
        })?;
    Ok(design)
}

/// The file's layout section, at most one of `[adaptive]`, `[sensitivity]`, `[rare_event]` and
/// `[worst_case]` (each decides which runs happen), resolved with the replicates it sets (the
/// run-id layout); without one, a plain grid of `replicates` (default 1).
pub(super) fn resolve_layout(
    raw: &ExperimentFile,
    random: &[RandomAxis],
    grid: &mut [GridAxis],
    controllers: usize,
) -> Result<(Layout, u64), ParamError> {
    let present: Vec<&str> = [
        ("adaptive", raw.adaptive.is_some()),
        ("sensitivity", raw.sensitivity.is_some()),
        ("rare_event", raw.rare_event.is_some()),
        ("worst_case", raw.worst_case.is_some()),
    ]
    .into_iter()
    .filter_map(|(section, here)| here.then_some(section))
    .collect();
    if let [first, second, ..] = present[..] {
        return Err(ParamError::new(second,
            format!("cannot be combined with [{first}] (each decides which runs happen); run them as separate experiments"),
        ));
    }
    if let Some(a) = &raw.adaptive {
        let d = resolve_adaptive(a, raw, grid, controllers)?;
        let replicates = d.settings.max_replicates;
        return Ok((Layout::Adaptive(d), replicates));
    }
    if let Some(s) = &raw.sensitivity {
        let s = resolve_sensitivity(s, raw, random)?;
        let replicates = s.replicates();
        return Ok((Layout::Sensitivity(s), replicates));
    }
    if let Some(r) = &raw.rare_event {
        let r = resolve_rare_event(r, raw, random)?;
        let replicates = r.replicates();
        return Ok((Layout::RareEvent(r), replicates));
    }
    if let Some(w) = &raw.worst_case {
        let w = resolve_worst_case(w, raw, random)?;
        let replicates = w.settings.budget_runs;
        return Ok((Layout::WorstCase(w), replicates));
    }
    Ok((Layout::Grid, raw.replicates.unwrap_or(1)))
}

/// A section that lays out its own runs refuses `replicates` and a sampling `design` (either
/// would silently be ignored), each with the section's reason and the fix.
fn lays_out_its_own_runs(
    raw: &ExperimentFile,
    why_replicates: &str,
    why_design: &str,
) -> Result<(), ParamError> {
    if raw.replicates.is_some() {
        return Err(ParamError::new(
            "replicates",
            format!("{why_replicates}; remove `replicates`"),
        ));
    }
    if raw
        .design
        .is_some_and(|d| d != crate::design::DesignKind::Iid)
    {
        return Err(ParamError::new(
            "design",
            format!("{why_design}; remove `design`"),
        ));
    }
    Ok(())
}

/// `[rare_event]`: subset simulation per cell, which sets the run-id layout itself.
fn resolve_rare_event(
    r: &crate::experiment::rare_event::RareEventFile,
    raw: &ExperimentFile,
    random: &[RandomAxis],
) -> Result<RareEvent, ParamError> {
    if random.iter().any(|r| r.axis == AxisName::HoldS) {
        return Err(ParamError::new("axes.hold_s", "cannot be random with [rare_event]: the hold sets how many noise normals a run reads, which must be the same for every point of a cell; make it a grid axis"));
    }
    lays_out_its_own_runs(
        raw,
        "[rare_event] decides the runs per cell itself (samples_per_level per level)",
        "[rare_event] moves its random inputs in standard normal space itself",
    )?;
    RareEvent::new(r).map_err(|e| ParamError::new(&e.param, e.message))
}

/// `[worst_case]`: a search per cell over the box the random axes span, which sets the run-id
/// layout itself.
fn resolve_worst_case(
    w: &crate::experiment::worst_case::WorstCaseFile,
    raw: &ExperimentFile,
    random: &[RandomAxis],
) -> Result<WorstCase, ParamError> {
    lays_out_its_own_runs(
        raw,
        "[worst_case] decides the runs per cell itself (budget_runs)",
        "[worst_case] places its points itself",
    )?;
    if random.is_empty() {
        return Err(ParamError::new("axes", "[worst_case] searches the box its random axes span, and there is none: give e.g. mass_error = { uniform = [-0.2, 0.2] }"));
    }
    for r in random {
        if !matches!(
            r.dist,
            Distribution::Uniform(..) | Distribution::LogUniform(..)
        ) {
            return Err(ParamError::new(format!("axes.{}", r.axis.key()),
                format!("is {}, which has no box to search; give its bounds as uniform = [lo, hi] (or log_uniform), or make it a grid axis", r.dist.describe()),
            ));
        }
    }
    WorstCase::new(w, raw.seed).map_err(|e| ParamError::new(&e.param, e.message))
}

/// `[sensitivity]`: a Saltelli design over the random axes (and the noise), which fixes the
/// replicates itself.
fn resolve_sensitivity(
    s: &crate::experiment::saltelli::SensitivityFile,
    raw: &ExperimentFile,
    random: &[RandomAxis],
) -> Result<Saltelli, ParamError> {
    lays_out_its_own_runs(
        raw,
        "[sensitivity] sets the runs per grid point itself (base_samples × (factors + 2))",
        "[sensitivity] samples its own Saltelli design on a scrambled Sobol' sequence",
    )?;
    let axes = random.iter().map(|r| r.axis.key().to_string()).collect();
    Saltelli::new(s, axes, raw.seed).map_err(|e| ParamError::new(&e.param, e.message))
}

/// Validate `[adaptive]` and, for a boundary search, put the refined axis on its lattice.
fn resolve_adaptive(
    a: &crate::adaptive::AdaptiveFile,
    raw: &ExperimentFile,
    grid: &mut [GridAxis],
    controllers: usize,
) -> Result<crate::adaptive::Design, ParamError> {
    use crate::adaptive::{AdaptiveSettings, Design, RefinedAxis};
    let settings =
        AdaptiveSettings::resolve(a).map_err(|e| ParamError::new(&e.param, e.message))?;
    if raw.replicates.is_some() {
        return Err(ParamError::new("replicates",
            "an [adaptive] sweep sets its replicates with adaptive.round_replicates and adaptive.max_replicates; remove `replicates`",
        ));
    }
    let mut refined = None;
    if let Some(r) = &settings.refine {
        let key = "adaptive.refine.axis";
        let Some(index) = grid.iter().position(|g| g.axis.key() == r.axis) else {
            let names: Vec<&str> = grid.iter().map(|g| g.axis.key()).collect();
            return Err(ParamError::new(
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
                AxisValue::Str(_) => Err(ParamError::new(
                    key,
                    format!(
                        "axis \"{}\" has named values; refine a numeric axis",
                        r.axis
                    ),
                )),
            })
            .collect::<Result<_, _>>()?;
        let lattice = RefinedAxis::new(index, coarse, r.tolerance, tidy)
            .map_err(|m| ParamError::new(format!("axes.{}", r.axis), m))?;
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
