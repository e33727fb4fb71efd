//! An experiment file resolved into a [`Plan`]: the base run, the laws, the axes and the
//! layouts (adaptive, sensitivity, rare-event, worst-case designs), every value checked, every
//! error naming the file and the key. One file per part of the file: `base.rs` (robot, loop,
//! metrics), `laws.rs` (controllers and references), `axes.rs` (grid and random axes and the
//! checks across them), `layouts.rs` (how runs are laid out over replicates).

mod axes;
mod base;
mod laws;
mod layouts;

use crate::experiment::error::ExperimentError;
use crate::experiment::file::ExperimentFile;
use crate::experiment::limits::check_name;
use crate::experiment::plan::Plan;
use crate::experiment::Layout;
use crate::param::ParamError;
use crate::registry::Registry;
use axes::{check_axis_values, check_size, resolve_axes};
use base::resolve_base;
use laws::{reference_checks, resolve_controllers, resolve_references};
use layouts::{resolve_design, resolve_layout};

/// Reading an experiment file is resolving it: the parsers live beside the resolver, so that
/// [`Plan`]'s own file needs neither.
impl Plan {
    /// Parse and validate an experiment's text with the built-in laws. `file` names it in
    /// errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Plan, ExperimentError> {
        Plan::from_toml_with(text, file, &Registry::builtin())
    }

    /// [`Plan::from_toml`], resolving controller names through `registry`.
    pub fn from_toml_with(
        text: &str,
        file: &str,
        registry: &Registry,
    ) -> Result<Plan, ExperimentError> {
        let raw: ExperimentFile = toml::from_str(text).map_err(|e| ExperimentError::Parse {
            file: file.into(),
            // Each file type names the TOML shape it wants (`#[serde(expecting)]`), not its Rust
            // name.
            message: crate::text::with_suggestion(e.to_string().trim_end()),
        })?;
        // The resolvers name the key; the file is attached here, once.
        let mut plan = resolve(raw, text, registry).map_err(|e| ExperimentError::Invalid {
            file: file.into(),
            key: e.param,
            message: e.message,
        })?;
        plan.source_name = file.into();
        Ok(plan)
    }

    /// The built-in default experiment.
    pub fn builtin_default() -> Plan {
        Plan::from_toml(crate::experiment::DEFAULT_EXPERIMENT, "<built-in default>")
            .expect("the built-in experiment is valid")
    }
}

/// The plan `raw` describes (its `source_name` left empty); an error names the key.
fn resolve(raw: ExperimentFile, text: &str, registry: &Registry) -> Result<Plan, ParamError> {
    check_name(&raw.name).map_err(|e| ParamError::new("name", e))?;
    let references = resolve_references(&raw, registry)?;
    let (base, unit_sigma, base_noise_scale) = resolve_base(&raw, &references)?;
    let controllers = resolve_controllers(&raw, registry)?;
    if raw.replicates == Some(0) {
        return Err(ParamError::new("replicates", "must be at least 1"));
    }
    let (mut grid, random) = resolve_axes(&raw, base.plant_model, (registry, &controllers))?;
    // The base run must be valid for every controller ...
    for c in &controllers {
        let mut cfg = base.clone();
        cfg.controller = c.clone();
        cfg.prepare()
            .map_err(|e| ParamError::new(file_key_for(&e.param), e.message))?;
    }
    let (layout, replicates) = resolve_layout(&raw, &random, &mut grid, controllers.len())?;
    let adaptive = matches!(layout, Layout::Adaptive(_));
    let sampling = resolve_design(&raw, adaptive, random.len(), replicates)?;
    let mut plan = Plan {
        name: raw.name.clone(),
        seed: raw.seed,
        source: text.to_string(),
        source_name: String::new(),
        hash: String::new(),
        text_hash: format!("{:016x}", crate::experiment::fnv1a64(text.as_bytes())),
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
        layout,
        sampling,
        gains: crate::experiment::gain_axes::GainSet::new(
            raw.gains.clone().unwrap_or_default(),
            registry.clone(),
        ),
    };
    // The size first: it is cheap, and checking every value of a huge grid is not.
    check_size(&plan)?;
    check_axis_values(&plan)?;
    plan.hash = crate::experiment::identity::identity_hash(&plan, &plan.identity());
    Ok(plan)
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
