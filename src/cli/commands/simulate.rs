//! `skidlab simulate`: one run from flags, or from a `simulate --json` object.

use super::super::prelude::*;
use crate::integrate::Integrator;
use crate::sim::{self, PlantModel, RunConfig};
use anyhow::{Context, Result};

pub(crate) fn simulate(a: SimulateArgs, reg: &Registry) -> Result<()> {
    let format = if a.json { FormatArg::Json } else { a.format };
    let (mut cfg, seed) = match &a.from_json {
        Some(path) => from_json(path, reg)?,
        None => (from_flags(&a, reg)?, a.seed),
    };
    if a.from_json.is_some() {
        // From a file, the flags still say how to stop and what fails.
        if a.no_stop {
            cfg.metrics.stop_on_failure = false;
        }
        if let Some(rule) = a.failure {
            cfg.metrics.failure = rule;
        }
    }
    let prepared = match &a.from_json {
        // The parameters came from the file, not from flags: name its key.
        Some(path) => cfg.prepare().map_err(|e| {
            UsageError(format!(
                "--from-json {}: key `parameters.{}`: {}",
                path.display(),
                e.param,
                e.message
            ))
        })?,
        None => prepare_cli(&cfg)?,
    };
    let want_trace = a.trace.is_some() || a.figures.plots.is_some();
    let (m, trace) = if want_trace {
        let (m, t) = sim::run_traced(&prepared, seed);
        (m, Some(t))
    } else {
        (sim::run(&prepared, seed), None)
    };
    if let Some(t) = &trace {
        write_trace_outputs(&a, &cfg, t, m.failure_time_s)?;
    }
    let r = crate::ops::simulate::SimulateResult::new(&cfg, seed, &m);
    emit(&r, format, None, "simulate")
}

/// The run the flags describe (the law and reference with their defaults, the robot, noise,
/// hold, delay, step and horizon), as the Python package's `simulate` builds it.
fn from_flags(a: &SimulateArgs, reg: &Registry) -> Result<RunConfig> {
    let spec = crate::ops::simulate::SimulateSpec {
        controller: a.controller.clone(),
        reference: a.reference.clone(),
        noise_scale: a.noise,
        delay_s: a.delay,
        hold_s: a.hold,
        robot: robot(a.robot),
        torque_limit_nm: a.torque_limit.map(|TorqueLimit(l)| l),
        friction: a.friction,
        plant: match a.plant {
            PlantArg::Full => PlantModel::Full,
            PlantArg::Reduced => PlantModel::Reduced,
        },
        integrator: match a.integrator {
            IntegratorArg::Dp5 => Integrator::DormandPrince5,
            IntegratorArg::Rk4 => Integrator::Rk4,
        },
        horizon_s: a.horizon,
        step_s: a.step,
        t_skip_s: a.t_skip,
        failure: a.failure,
        stop_on_failure: !a.no_stop,
    };
    spec.config(reg, "--t-skip").map_err(|e| {
        let flag = match e.param.as_str() {
            "horizon_s" => "horizon",
            p => p,
        };
        UsageError(format!("--{flag}: {}", e.message)).into()
    })
}

/// Everything from a `simulate --json` object: the run's parameters and seed.
fn from_json(path: &std::path::Path, reg: &Registry) -> Result<(RunConfig, u64)> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("--from-json {}: {e}", path.display())))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| UsageError(format!("--from-json {}: not JSON: {e}", path.display())))?;
    let cfg = reg.run_config_from_json(&v["parameters"]).map_err(|e| {
        UsageError(format!(
            "--from-json {}: key `{}`: {} (expected the object `simulate --json` prints)",
            path.display(),
            if e.param.is_empty() {
                "parameters".to_string()
            } else {
                format!("parameters.{}", e.param)
            },
            e.message
        ))
    })?;
    // A string (what `simulate --json` writes) or, from older files, a number.
    let seed = match &v["seed"] {
        serde_json::Value::String(s) => s.parse::<u64>().ok(),
        n => n.as_u64(),
    }
    .ok_or_else(|| {
        UsageError(format!(
            "--from-json {}: key `seed`: needs a whole number from 0 to 2^64 − 1 (as a string, e.g. \"42\")",
            path.display()
        ))
    })?;
    Ok((cfg, seed))
}

/// `--trace FILE` and `--plots DIR`.
fn write_trace_outputs(
    a: &SimulateArgs,
    cfg: &RunConfig,
    t: &sim::Trace,
    failure_time_s: Option<f64>,
) -> Result<()> {
    if let Some(path) = &a.trace {
        let info = crate::store::trace_file::TraceInfo {
            run_id: None,
            plant: cfg.plant_model,
        };
        write_trace_file(path, &t.samples, info)?;
    }
    if let Some(dir) = &a.figures.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        let (k, r) = (cfg.controller.name(), cfg.reference.name());
        crate::analysis::plot::figures::paper_figures(
            dir,
            &format!("{r}_{k}"),
            &crate::analysis::plot::figures::TraceContext::of(cfg, None, failure_time_s),
            &t.samples,
            &scale(a.figures.dpi)?,
        )?;
    }
    Ok(())
}
