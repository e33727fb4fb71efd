//! `skidlab plan`: what an experiment file will run, and what it will cost.

use super::super::args::*;
use super::super::common::*;
use crate::registry::Registry;
use crate::summary::render::{Align, Table};
use anyhow::Result;

pub(crate) fn plan(a: PlanArgs, reg: &Registry) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "plan")?;
    let plan = load_plan(a.file.as_deref(), reg)?;
    let threads = resolve_threads(a.threads)?.unwrap_or_else(logical_cpus);
    let total = plan.total_runs();
    let steps = (plan.base.metrics.horizon_s / plan.base.sampling.step_s).round();
    let est_s = estimate_s(&plan, total, threads);
    let controllers: Vec<&str> = plan.controllers.iter().map(|c| c.name()).collect();
    let mut axes = Table::new(&["axis", "values"], &[Align::Left, Align::Left]);
    for (k, d) in plan.describe_axes() {
        axes.push(vec![k, d]);
    }
    let runs = first_runs(&plan, a.list.min(total));
    if a.format == FormatArg::Json {
        print_json(&serde_json::json!({
            "experiment": plan.name,
            "source": plan.source_name,
            "hash": plan.hash,
            "seed": plan.seed,
            "controllers": controllers,
            "reference": plan.base.reference.name(),
            "horizon_s": plan.base.metrics.horizon_s,
            "step_s": plan.base.sampling.step_s,
            "steps_per_run": steps,
            "grid_points": plan.grid_points(),
            "replicates": plan.replicates,
            "total_runs": total,
            "axes": axes.to_json(),
            "threads": threads,
            "estimate_s": est_s,
            "estimate_bytes": total as f64 * 150.0,
            "runs": runs.to_json(),
        }));
        return Ok(());
    }
    println!("experiment  {} ({})", plan.name, plan.source_name);
    println!("hash        {}", plan.hash);
    println!("seed        {}", plan.seed);
    println!("controllers {}", controllers.join(", "));
    println!("reference   {}", plan.base.reference.name());
    println!(
        "horizon     {} s in steps of {} s ({} steps per run)",
        plan.base.metrics.horizon_s, plan.base.sampling.step_s, steps
    );
    println!(
        "grid points {}  × replicates {}  × controllers {}  = {} runs",
        plan.grid_points(),
        plan.replicates,
        plan.controllers.len(),
        total
    );
    if !axes.rows.is_empty() {
        print!("{}", axes.to_aligned());
    }
    println!("estimate    {} on {threads} thread(s) (release build, runs that do not stop early), about {} of Parquet",
        human_duration(est_s), human_bytes(total as f64 * 150.0));
    if !runs.rows.is_empty() {
        print!("{}", runs.to_aligned());
    }
    Ok(())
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
            "mass_kg",
            "valid",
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
            r.invalid.clone().unwrap_or_else(|| "yes".into()),
        ]);
    }
    runs
}
