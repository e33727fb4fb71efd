//! The laws (`controllers`, `[gains]`) and the references (`[references.<name>]`) of an
//! experiment file.

use crate::experiment::file::ExperimentFile;
use crate::experiment::limits::check_name;
use crate::param::ParamError;
use crate::reference::ReferenceSpec;
use crate::registry::Registry;
use crate::sim::ControllerSpec;
use crate::sim::RunConfig;

/// The laws of `controllers = [...]` (default: the built-in two), with their parameters from
/// `[gains]`. Every key of `[gains]` must belong to a registered law, and each law's table is
/// checked even when the law is not listed, so a typo never passes silently.
pub(super) fn resolve_controllers(
    raw: &ExperimentFile,
    registry: &Registry,
) -> Result<Vec<ControllerSpec>, ParamError> {
    let gains = raw.gains.clone().unwrap_or_default();
    let gains_error = |e: ParamError| {
        let message = crate::text::with_suggestion(&e.message);
        ParamError::new(format!("gains.{}", e.param), message)
    };
    let mut laws_with_gains: Vec<&'static str> = Vec::new();
    for key in gains.keys() {
        match registry.law_of_gain_key(key) {
            Some(law) if !laws_with_gains.contains(&law) => laws_with_gains.push(law),
            Some(_) => {}
            None => {
                return Err(ParamError::new(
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
        return Err(ParamError::new(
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
            return Err(ParamError::new(
                "controllers",
                format!("\"{n}\" is listed twice"),
            ));
        }
        let spec = match parsed.iter().find(|c| c.name() == name) {
            Some(c) => c.clone(),
            None => registry
                .controller_from_gains(&name, &gains)
                .map_err(gains_error)?
                .ok_or_else(|| {
                    ParamError::new("controllers", registry.unknown_controller(&name))
                })?,
        };
        controllers.push(spec);
    }
    Ok(controllers)
}

/// Assumption 1 for every reference of the plan, as a run of `base` by a law that needs it.
pub(super) fn reference_checks(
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
pub(super) fn resolve_references(
    raw: &ExperimentFile,
    registry: &Registry,
) -> Result<Vec<ReferenceSpec>, ParamError> {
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
        check_name(name).map_err(|e| ParamError::new(key.clone(), e))?;
        if out.iter().any(|r| r.name() == name) {
            return Err(ParamError::new(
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
            ParamError::new(k, e.message)
        })?;
        out.push(r);
    }
    Ok(out)
}
