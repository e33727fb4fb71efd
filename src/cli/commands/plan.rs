//! `skidlab plan`: what an experiment file will run, and what it will cost.

use super::super::args::*;
use super::super::common::*;
use crate::analysis::render::{Align, Table};
use crate::registry::Registry;
use anyhow::Result;

pub(crate) fn plan(a: PlanArgs, reg: &Registry) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "plan")?;
    let plan = load_plan(a.file.as_deref(), reg)?;
    let threads = resolve_threads(a.threads)?.unwrap_or_else(logical_cpus);
    let est = Estimate::of(&plan, threads);
    let (total, steps) = (est.total, est.steps);
    let controllers: Vec<&str> = plan.controllers.iter().map(|c| c.name()).collect();
    let mut axes = Table::new(&["axis", "values"], &[Align::Left, Align::Left]);
    for (k, d) in plan.describe_axes() {
        axes.push(vec![k, d]);
    }
    let runs = first_runs(&plan, a.list.min(plan.total_runs()));
    if a.format == FormatArg::Json {
        return print_json(&plan_json(&plan, &est, &axes, &runs));
    }
    outln!("experiment  {} ({})", plan.name, plan.source_name)?;
    outln!(
        "hash        {} (identity of the resolved plan; text {})",
        plan.hash,
        plan.text_hash
    )?;
    outln!("seed        {}", plan.seed)?;
    outln!("controllers {}", controllers.join(", "))?;
    outln!("reference   {}", plan.base.reference.name())?;
    outln!(
        "horizon     {} s in steps of {} s ({} steps per run)",
        plan.base.metrics.horizon_s,
        plan.base.sampling.step_s,
        steps
    )?;
    use crate::experiment::Layout;
    match (&plan.layout, est.estimate) {
        (Layout::Adaptive(d), Some((worst, typical))) => print_adaptive(&plan, d, worst, typical)?,
        (Layout::RareEvent(r), _) => print_rare_event(&plan, r, total)?,
        (Layout::WorstCase(w), _) => print_worst_case(&plan, w, total)?,
        _ => outln!(
            "grid points {}  × replicates {}  × controllers {}  = {} runs",
            plan.grid_points(),
            plan.replicates,
            plan.controllers.len(),
            total
        )?,
    }
    if !axes.rows.is_empty() {
        out!("{}", axes.to_aligned())?;
    }
    for note in plan.gain_notes() {
        outln!("note        {note}")?;
    }
    if let Layout::Sensitivity(s) = &plan.layout {
        outln!(
            "sensitivity Saltelli design: {} base rows × {} matrices (A, B, one AB per factor) per grid point and law; factors {}",
            s.base_samples,
            s.matrices(),
            s.factors.join(", ")
        )?;
    } else if plan.sampling.kind() != crate::design::DesignKind::Iid {
        outln!(
            "design      {}: the replicates of each grid point are the design's points",
            plan.sampling.kind().name()
        )?;
    }
    print_estimate(&est, plan.traces.len() as u64)?;
    if !runs.rows.is_empty() {
        out!("{}", runs.to_aligned())?;
    }
    Ok(())
}

/// The estimate line, and a warning when the sweep would write more than [`WARN_BYTES`].
fn print_estimate(e: &Estimate, traces: u64) -> Result<()> {
    let bytes = e.bytes;
    outln!(
        "estimate    {} on {} thread(s) (measured on {} of its runs here, release build), about {} of Parquet",
        human_duration(e.est_s),
        e.threads,
        e.sampled,
        human_bytes(bytes)
    )?;
    if bytes > WARN_BYTES {
        errln!(
            "warning: this sweep writes about {} (rows, parts and {traces} trace(s)); check the disk, or trace fewer runs",
            human_bytes(bytes)
        );
    }
    Ok(())
}

/// Above this many bytes, `plan` warns.
const WARN_BYTES: f64 = 10e9;

/// What `plan` estimates, as both formats print it.
struct Estimate {
    total: u64,
    threads: usize,
    est_s: f64,
    /// Rows, parts' overhead and traces, bytes.
    bytes: f64,
    steps: f64,
    /// An adaptive plan's (worst, typical) runs.
    estimate: Option<(u64, u64)>,
    /// Runs timed for `est_s`.
    sampled: u64,
}

impl Estimate {
    /// `plan`'s runs (an adaptive sweep's depend on its results: the typical case, with the
    /// worst beside), their time from a timed sample here and their size.
    fn of(plan: &crate::experiment::Plan, threads: usize) -> Estimate {
        use crate::exec::estimate;
        let adaptive = plan.layout.adaptive().map(|d| d.estimate_runs());
        let total = adaptive.map_or_else(|| plan.total_runs(), |e| e.1);
        let calibration = estimate::calibrate(plan);
        let traces = plan.traces.len() as u64;
        Estimate {
            total,
            threads,
            est_s: calibration.map_or(0.0, |c| estimate::seconds(&c, total, threads)),
            bytes: estimate::bytes(plan, total, crate::exec::DEFAULT_CHUNK_RUNS, traces),
            steps: (plan.base.metrics.horizon_s / plan.base.sampling.step_s).round(),
            estimate: adaptive,
            sampled: calibration.map_or(0, |c| c.sampled),
        }
    }
}

/// `plan --format json`.
fn plan_json(
    plan: &crate::experiment::Plan,
    e: &Estimate,
    axes: &Table,
    runs: &Table,
) -> serde_json::Value {
    let controllers: Vec<&str> = plan.controllers.iter().map(|c| c.name()).collect();
    let (total, threads, est_s, steps, estimate) =
        (e.total, e.threads, e.est_s, e.steps, e.estimate);
    serde_json::json!({
        "experiment": plan.name,
        "source": plan.source_name,
        "hash": plan.hash,
        "text_hash": plan.text_hash,
        "seed": plan.seed.to_string(),
        "controllers": controllers,
        "reference": plan.base.reference.name(),
        "horizon_s": plan.base.metrics.horizon_s,
        "step_s": plan.base.sampling.step_s,
        "steps_per_run": steps,
        "grid_points": plan.grid_points(),
        "replicates": plan.replicates,
        "total_runs": total,
        "axes": axes.to_json(),
        "notes": plan.gain_notes(),
        "threads": threads,
        "estimate_s": est_s,
        "estimate_bytes": e.bytes,
        "runs": runs.to_json(),
        "adaptive": plan.layout.adaptive().zip(estimate).map(|(d, (worst, typical))| serde_json::json!({
            "settings": d.settings,
            "worst_case_runs": worst,
            "typical_runs": typical,
            "clear_cell_runs": d.clear_runs(),
        })),
        "design": plan.sampling.kind().name(),
        "sensitivity": plan.layout.sensitivity().map(|s| serde_json::json!({
            "base_samples": s.base_samples,
            "factors": s.factors,
            "matrices": s.matrices(),
        })),
    })
}

/// An adaptive plan's rounds, stopping rule and cost.
fn print_adaptive(
    plan: &crate::experiment::Plan,
    d: &crate::adaptive::Design,
    worst: u64,
    typical: u64,
) -> Result<()> {
    let s = &d.settings;
    let rule = match s.rule {
        crate::adaptive::StopRule::Decide {
            threshold,
            confidence,
        } => format!(
            "decide each cell below or above {}% failures at {}% confidence",
            100.0 * threshold,
            100.0 * confidence
        ),
        crate::adaptive::StopRule::Halfwidth {
            halfwidth,
            confidence,
        } => format!(
            "stop each cell at ±{}% ({}% confidence)",
            100.0 * halfwidth,
            100.0 * confidence
        ),
    };
    outln!(
        "adaptive    rounds of {} runs per undecided cell, at most {}; {rule} (anytime-valid, Beta({}, {}) mixture)",
        s.round_replicates, s.max_replicates, s.prior[0], s.prior[1]
    )?;
    if let (Some(r), Some(f)) = (&d.refine, &s.refine) {
        outln!(
            "search      {} refined between its {} values to brackets ≤ {} ({} levels of midpoints)",
            f.axis,
            r.coarse.len(),
            f.tolerance,
            r.depth
        )?;
    }
    outln!(
        "runs        typical {typical} (a clear cell takes {}), worst case {worst}; {} controllers",
        d.clear_runs(),
        plan.controllers.len()
    )
}

/// The first `n` runs as a table: id, law, seed and the parameters axes most often vary.
fn first_runs(plan: &crate::experiment::Plan, n: u64) -> Table {
    let mut runs = Table::new(
        &[
            "run_id",
            "controller",
            "seed",
            "noise_scale",
            "hold_s",
            "delay_s",
            "plant_mass_kg",
            "valid",
            "invalid_reason",
        ],
        &[
            Align::Right,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Left,
            Align::Left,
        ],
    );
    for id in 0..n {
        let r = plan.run_spec(id);
        let c = &r.config;
        runs.push(vec![
            id.to_string(),
            c.controller.name().into(),
            r.seed.to_string(),
            format!("{}", r.noise_scale),
            format!("{}", c.sampling.hold_s),
            format!("{}", c.sampling.delay_s),
            format!("{:.3}", c.plant.mass_kg),
            r.invalid.is_none().to_string(),
            r.invalid.clone().unwrap_or_default(),
        ]);
    }
    runs
}

/// A `[rare_event]` plan: the cells, N, p0 and the most runs a cell can use.
fn print_rare_event(
    plan: &crate::experiment::Plan,
    r: &crate::experiment::rare_event::RareEvent,
    total: u64,
) -> Result<()> {
    let cells = plan.grid_points() * plan.controllers.len() as u64;
    outln!(
        "rare event  subset simulation per cell ({cells} cells): N = {} runs per level, p0 = {}, at most {} levels; a cell uses about N·(1 + log(p)/log(p0)) runs, at most {} ({} in all, the bound the estimate below assumes)",
        r.settings.samples_per_level,
        r.settings.level_probability,
        r.settings.max_levels,
        r.settings.max_runs(),
        total
    )?;
    Ok(())
}

/// A `[worst_case]` plan: the cells, the method, the budget and the box.
fn print_worst_case(
    plan: &crate::experiment::Plan,
    w: &crate::experiment::worst_case::WorstCase,
    total: u64,
) -> Result<()> {
    let cells = plan.grid_points() * plan.controllers.len() as u64;
    let dims = plan.random.len();
    outln!(
        "worst case  {} per cell ({cells} cells) over the box of {dims} random axes: {} runs per cell in batches of {}, noise seed {} ({} runs in all at most)",
        w.settings.method.name(),
        w.settings.budget_runs,
        w.settings.population_for(dims),
        w.noise_seed,
        total
    )?;
    Ok(())
}
