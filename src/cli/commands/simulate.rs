//! `skidlab simulate`: one run from flags, or from a `simulate --json` object.

use super::super::args::*;
use super::super::common::*;
use super::super::export::emit;
use crate::integrate::Integrator;
use crate::registry::Registry;
use crate::sim::{self, PlantModel, RunConfig, PAPER_SIGMA};
use anyhow::{Context, Result};

pub(crate) fn simulate(a: SimulateArgs, reg: &Registry) -> Result<()> {
    let format = if a.json { FormatArg::Json } else { a.format };
    let (mut cfg, seed) = match &a.from_json {
        Some(path) => from_json(path, reg)?,
        None => (from_flags(&a, reg)?, a.seed),
    };
    if a.no_stop {
        cfg.metrics.stop_on_failure = false;
    }
    if let Some(rule) = a.failure {
        cfg.metrics.failure = rule;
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
    let want_trace = a.trace.is_some() || a.plots.is_some();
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

/// The run the flags describe: the law and reference with their defaults, the robot, noise,
/// hold, delay, step and horizon.
fn from_flags(a: &SimulateArgs, reg: &Registry) -> Result<RunConfig> {
    let reference = reg
        .default_reference(&a.reference)
        .map_err(|e| UsageError(format!("--reference: {}", e.message)))?;
    let controller = reg
        .controller(&a.controller, &toml::Table::new())
        .map_err(|e| UsageError(format!("--controller: {}", e.message)))?;
    let mut plant = robot(a.robot);
    plant.friction_law = a.friction;
    if let Some(TorqueLimit(l)) = a.torque_limit {
        plant.torque_limit_nm = l;
    }
    let mut cfg = RunConfig::paper(controller, reference);
    cfg.plant = plant;
    cfg.nominal = plant;
    cfg.plant_model = match a.plant {
        PlantArg::Full => PlantModel::Full,
        PlantArg::Reduced => PlantModel::Reduced,
    };
    cfg.sampling.integrator = match a.integrator {
        IntegratorArg::Dp5 => Integrator::DormandPrince5,
        IntegratorArg::Rk4 => Integrator::Rk4,
    };
    cfg.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * a.noise);
    cfg.sampling.hold_s = a.hold;
    cfg.sampling.delay_s = a.delay;
    cfg.sampling.step_s = a.step;
    cfg.metrics.horizon_s = a.horizon;
    cfg.metrics.t_skip_s = match a.t_skip {
        Some(t) => t,
        // The default start of the scoring window must not read as a flag the user passed.
        None if a.horizon < DEFAULT_T_SKIP_S => {
            return Err(UsageError(format!(
                "--horizon: {} s ends before the scoring window's default start ({DEFAULT_T_SKIP_S} s); pass --t-skip below {} too (e.g. --t-skip {})",
                crate::text::shortest(a.horizon),
                crate::text::shortest(a.horizon),
                crate::text::shortest(a.horizon / 2.0)
            ))
            .into())
        }
        None => DEFAULT_T_SKIP_S,
    };
    Ok(cfg)
}

/// `--t-skip`'s default, s (the paper's: the first 5 s are the transient).
const DEFAULT_T_SKIP_S: f64 = 5.0;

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
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        let (k, r) = (cfg.controller.name(), cfg.reference.name());
        crate::analysis::plot::figures::paper_figures(
            dir,
            &format!("{r}_{k}"),
            &crate::analysis::plot::figures::TraceContext::of(cfg, None, failure_time_s),
            &t.samples,
            &scale(a.dpi)?,
        )?;
    }
    Ok(())
}
