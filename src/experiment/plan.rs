//! The validated plan: an experiment file resolved into a base run, controllers, axes and
//! replicates, expanding lazily — by run id — into fully specified runs.
//!
//! Run ids: `run_id = (grid_index × replicates + replicate) × n_controllers + controller_index`,
//! where `grid_index` enumerates grid points in mixed radix over the grid axes in
//! [`AxisName`] order (the first axis varies slowest). The pair (grid point, replicate) is a
//! *sample*, `sample_id = grid_index × replicates + replicate`; all controllers of a sample share
//! its seed, so they see the same noise and the same random-axis draws (common random numbers:
//! controller comparisons are paired). Seeds derive only from `(master seed, sample_id)`.

use super::axes::{AxisName, AxisValue, Distribution};
use super::file::{AxisFile, ExperimentFile, NumOrStr, RobotOverrides};
use crate::integrate::Integrator;
use crate::model::{FrictionLaw, RobotParams};
use crate::reference::ReferenceSpec;
use crate::registry::Registry;
use crate::seeds;
use crate::sim::ControllerSpec;
use crate::sim::{PlantModel, RunConfig, PAPER_SIGMA};
use crate::ParamError;
use serde::Serialize;

/// A problem with an experiment file: which file, which key, what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    /// The TOML did not parse or did not fit the schema (unknown key, wrong type); the message
    /// carries the parser's line and column.
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A value is out of range or inconsistent.
    #[error("{file}: key `{key}`: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
}

/// The most values one grid axis may have. Grid values are held in memory and every one is
/// validated at plan time, so a typo such as `linspace = [0, 1, 1e12]` must be an error, not an
/// allocation; a million values is far beyond any grid a study can fill with replicates.
pub const MAX_GRID_VALUES: u64 = 1_000_000;

/// The longest experiment name, in bytes.
pub const MAX_NAME_LEN: usize = 100;

/// Whether `name` can be an experiment's name: it becomes the default output directory
/// `out/<name>`, so it must be one path component of safe characters (letters, digits, `.`,
/// `_`, `-`, starting with a letter or digit), never `..`, `/` or an absolute path.
pub fn check_name(name: &str) -> Result<(), String> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-');
    if name.is_empty() {
        return Err("must not be empty".into());
    }
    if name.len() > MAX_NAME_LEN {
        return Err(format!(
            "is {} bytes long; at most {MAX_NAME_LEN}",
            name.len()
        ));
    }
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric()) || !name.chars().all(ok_char) {
        return Err(format!(
            "\"{name}\" is not allowed: the name becomes the directory out/<name>, so use letters, digits, '.', '_' and '-', starting with a letter or digit (e.g. \"delay-sweep\")"
        ));
    }
    Ok(())
}

/// A grid axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridAxis {
    pub axis: AxisName,
    pub values: Vec<AxisValue>,
}

/// A random axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RandomAxis {
    pub axis: AxisName,
    pub dist: Distribution,
}

/// The validated experiment.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Experiment name.
    pub name: String,
    /// Master seed.
    pub seed: u64,
    /// The file's text, kept for the manifest.
    pub source: String,
    /// Where the text came from (a path, or `<built-in default>`).
    pub source_name: String,
    /// FNV-1a 64 of `source`, hex: the experiment's identity across shards and resumes.
    pub hash: String,
    /// Every run starts from this (its controller is replaced per run).
    pub base: RunConfig,
    /// σ vector that `noise_scale` multiplies.
    pub unit_sigma: [f64; 6],
    /// `noise_scale` of the base run.
    pub base_noise_scale: f64,
    pub controllers: Vec<ControllerSpec>,
    /// Grid axes in application order.
    pub grid: Vec<GridAxis>,
    /// Random axes in application order.
    pub random: Vec<RandomAxis>,
    pub replicates: u64,
    /// Run ids to trace.
    pub traces: Vec<u64>,
    /// Every reference a run can name: each registered kind with its defaults (under the
    /// kind's name), then the file's `[references]`.
    pub references: Vec<ReferenceSpec>,
    /// The adaptive design, if the file has an `[adaptive]` section: its grid's refined axis
    /// then holds the whole lattice, and `replicates` is `max_replicates` (the run-id layout),
    /// while rounds decide which of those runs happen.
    pub adaptive: Option<crate::adaptive::Design>,
    /// Assumption 1 for every reference a run can have, checked once with the base horizon,
    /// step and δr.
    reference_checks: Vec<(ReferenceSpec, Result<(), ParamError>)>,
}

/// One run of the plan, fully specified.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    pub run_id: u64,
    pub sample_id: u64,
    pub grid_index: u64,
    pub replicate: u64,
    /// Seed of this run's random streams (shared by the sample's controllers).
    pub seed: u64,
    /// Effective noise scale.
    pub noise_scale: f64,
    pub config: RunConfig,
    /// The validated run, unless the axis values made it invalid.
    pub prepared: Option<crate::sim::PreparedRun>,
    /// Why the axis values made an invalid run (possible only for unbounded random axes such
    /// as a normal mass error); the runner records it as a failed run.
    pub invalid: Option<String>,
    /// The axis values of this run, in application order (as written or drawn).
    pub axis_values: Vec<(AxisName, AxisValue)>,
}

impl RunSpec {
    /// The value this run took on numeric `axis`, if the plan varies it.
    pub fn axis_number(&self, axis: AxisName) -> Option<f64> {
        self.axis_values
            .iter()
            .find(|(a, _)| *a == axis)
            .and_then(|(_, v)| match v {
                AxisValue::Num(x) => Some(*x),
                AxisValue::Str(_) => None,
            })
    }
}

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
            message: readable_parse_message(e.to_string().trim_end()),
        })?;
        resolve(raw, text, file, registry)
    }

    /// The per-run counter columns of the plan's laws: `(column, law, index)`, with column
    /// `<law>_<counter>`, in the order of `controllers`.
    pub fn counter_columns(&self) -> Vec<(String, &'static str, usize)> {
        self.controllers
            .iter()
            .flat_map(|c| {
                c.counters()
                    .iter()
                    .enumerate()
                    .map(|(i, k)| (format!("{}_{k}", c.name()), c.name(), i))
            })
            .collect()
    }

    /// The built-in default experiment.
    pub fn builtin_default() -> Plan {
        Plan::from_toml(super::DEFAULT_EXPERIMENT, "<built-in default>")
            .expect("the built-in experiment is valid")
    }

    /// Number of grid points (1 with no grid axes).
    pub fn grid_points(&self) -> u64 {
        self.grid.iter().map(|g| g.values.len() as u64).product()
    }

    /// Total runs.
    pub fn total_runs(&self) -> u64 {
        self.grid_points() * self.replicates * self.controllers.len() as u64
    }

    /// The run with id `run_id` (< `total_runs()`).
    pub fn run_spec(&self, run_id: u64) -> RunSpec {
        let nc = self.controllers.len() as u64;
        let controller = (run_id % nc) as usize;
        let sample_id = run_id / nc;
        let replicate = sample_id % self.replicates;
        let grid_index = sample_id / self.replicates;
        let seed = seeds::run_seed(self.seed, sample_id);
        let mut cfg = self.base.clone();
        cfg.controller = self.controllers[controller].clone();
        let mut noise_scale = self.base_noise_scale;
        // Grid coordinates, first axis slowest.
        let mut coords = vec![0usize; self.grid.len()];
        let mut rest = grid_index;
        for (k, g) in self.grid.iter().enumerate().rev() {
            let n = g.values.len() as u64;
            coords[k] = (rest % n) as usize;
            rest /= n;
        }
        // Apply grid and random axes together in AxisName order.
        let mut values: Vec<(AxisName, AxisValue)> = self
            .grid
            .iter()
            .zip(&coords)
            .map(|(g, &c)| (g.axis, g.values[c].clone()))
            .collect();
        for r in &self.random {
            let mut rng = seeds::stream(
                seeds::run_seed(seed, seeds::splitmix64(r.axis.stream_id())),
                seeds::Purpose::AxisSampling,
            );
            values.push((r.axis, r.dist.sample(&mut rng)));
        }
        values.sort_by_key(|(a, _)| *a);
        let mut invalid = None;
        for (axis, v) in &values {
            if let Err(e) = axis.apply(
                v,
                &mut cfg,
                &self.unit_sigma,
                &mut noise_scale,
                &self.references,
            ) {
                invalid = Some(format!("axes.{}: {e}", axis.key()));
            }
        }
        let mut prepared = None;
        if invalid.is_none() {
            match cfg.prepare_with(&|c| self.check_reference(c)) {
                Ok(p) => prepared = Some(p),
                Err(e) => {
                    invalid = Some(format!(
                        "{} (from axis values {})",
                        e,
                        values
                            .iter()
                            .map(|(a, v)| format!("{}={v}", a.key()))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                }
            }
        }
        RunSpec {
            run_id,
            sample_id,
            grid_index,
            replicate,
            seed,
            noise_scale,
            config: cfg,
            prepared,
            invalid,
            axis_values: values,
        }
    }

    /// `c.check_reference()`, from the plan's cache when it holds the answer.
    fn check_reference(&self, c: &RunConfig) -> Result<(), ParamError> {
        let b = &self.base;
        let same_window = c.metrics.horizon_s == b.metrics.horizon_s
            && c.sampling.step_s == b.sampling.step_s
            && c.metrics.reference_min_speed_mps == b.metrics.reference_min_speed_mps;
        if c.controller.needs_moving_reference() && same_window {
            if let Some((_, r)) = self
                .reference_checks
                .iter()
                .find(|(r, _)| *r == c.reference)
            {
                return r.clone();
            }
        }
        c.check_reference()
    }

    /// The (axis, value) pairs of the grid, for listing.
    pub fn describe_axes(&self) -> Vec<(String, String)> {
        let refined = self
            .adaptive
            .as_ref()
            .and_then(|d| d.refine.as_ref())
            .map(|r| (r.index, r));
        let mut out: Vec<(AxisName, String)> = self
            .grid
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let list = |v: &mut dyn Iterator<Item = String>| v.collect::<Vec<_>>().join(", ");
                let text = match refined {
                    Some((i, r)) if i == k => format!(
                        "search between {} values: {} (a lattice of {} for the midpoints)",
                        r.coarse.len(),
                        list(&mut r.coarse.iter().map(|v| v.to_string())),
                        g.values.len()
                    ),
                    _ => format!(
                        "grid of {}: {}",
                        g.values.len(),
                        list(&mut g.values.iter().map(|v| v.to_string()))
                    ),
                };
                (g.axis, text)
            })
            .chain(
                self.random
                    .iter()
                    .map(|r| (r.axis, format!("random, {}", r.dist.describe()))),
            )
            .collect();
        out.sort_by_key(|(a, _)| *a);
        out.into_iter()
            .map(|(a, d)| (a.key().to_string(), d))
            .collect()
    }
}

/// serde names the Rust type it wanted ("expected struct LoopOverrides"); a user wrote TOML,
/// so say which TOML shape it should have been.
fn readable_parse_message(msg: &str) -> String {
    const SHAPES: &[(&str, &str)] = &[
        ("struct ExperimentFile", "an experiment file (a TOML table)"),
        (
            "struct RobotOverrides",
            "a table of robot parameters, e.g. [plant] with mass_kg = 116.0",
        ),
        (
            "struct LoopOverrides",
            "a table, e.g. [loop] with hold_s = 0.01",
        ),
        (
            "struct MetricOverrides",
            "a table, e.g. [metrics] with t_skip_s = 5.0",
        ),
        (
            "struct GainsFile",
            "a table of gain tables, e.g. [gains.dfl]",
        ),
        (
            "struct LyapunovPoles",
            "a table with long = [l1, l2], k1, yaw = [l1, l2, l3], k2",
        ),
        (
            "struct LyapunovGains",
            "a table with k1, k2, kappa3, k4, kappa5, k6, kappa7",
        ),
        ("struct DflGains", "a table with kp, kv, ka (each [x, y])"),
        (
            "struct AxisFile",
            "an axis table, e.g. { values = [0.0, 0.01] }",
        ),
        ("untagged enum NumOrStr", "a number or a string"),
    ];
    let mut out = msg.to_string();
    for (rust, toml) in SHAPES {
        out = out.replace(rust, toml);
    }
    out
}

fn invalid(file: &str, key: impl Into<String>, message: impl Into<String>) -> ExperimentError {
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

use crate::text::tidy;

fn to_values(v: &[NumOrStr]) -> Vec<AxisValue> {
    v.iter()
        .map(|x| match x {
            NumOrStr::Num(n) => AxisValue::Num(*n),
            NumOrStr::Str(s) => AxisValue::Str(s.clone()),
        })
        .collect()
}

enum AxisKind {
    Grid(Vec<AxisValue>),
    Random(Distribution),
}

/// Where an axis's errors point: the file and `axes.<name>`.
struct AxisSite<'a> {
    name: &'a str,
    file: &'a str,
}

impl AxisSite<'_> {
    fn err(&self, message: impl Into<String>) -> ExperimentError {
        invalid(self.file, format!("axes.{}", self.name), message)
    }

    fn finite(&self, v: f64, what: &str) -> Result<(), ExperimentError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(format!("{what} must be finite, got {v}")))
        }
    }

    fn bounded(&self, n: u64, what: &str) -> Result<(), ExperimentError> {
        if n > MAX_GRID_VALUES {
            Err(self.err(format!("{what} asks for {n} values; a grid axis takes at most {MAX_GRID_VALUES} (use a random axis, e.g. uniform = [a, b], for dense sampling)")))
        } else {
            Ok(())
        }
    }
}

fn resolve_axis(name: &str, a: &AxisFile, file: &str) -> Result<AxisKind, ExperimentError> {
    let site = AxisSite { name, file };
    let set = [
        a.values.is_some(),
        a.linspace.is_some(),
        a.logspace.is_some(),
        a.uniform.is_some(),
        a.normal.is_some(),
        a.log_uniform.is_some(),
        a.choice.is_some(),
    ];
    let n_set = set.iter().filter(|b| **b).count();
    if n_set != 1 {
        return Err(site.err(format!("needs exactly one of values, linspace, logspace, uniform, normal, log_uniform, choice (found {n_set})")));
    }
    match grid_axis(&site, a)? {
        Some(values) => Ok(AxisKind::Grid(values)),
        None => random_axis(&site, a).map(AxisKind::Random),
    }
}

/// The values of a grid axis (`values`, `linspace`, `logspace`), or `None` for a random one.
fn grid_axis(site: &AxisSite, a: &AxisFile) -> Result<Option<Vec<AxisValue>>, ExperimentError> {
    if let Some(v) = &a.values {
        if v.is_empty() {
            return Err(site.err("empty grid: give at least one value"));
        }
        return Ok(Some(to_values(v)));
    }
    if let Some((lo, hi, n)) = a.linspace {
        site.finite(lo, "linspace start")?;
        site.finite(hi, "linspace end")?;
        if n == 0 {
            return Err(site.err("linspace = [start, end, n] needs n ≥ 1"));
        }
        site.bounded(n, "linspace")?;
        let at = |i: u64| lo + (hi - lo) * i as f64 / (n - 1) as f64;
        let vals = (0..n)
            .map(|i| if n == 1 { lo } else { at(i) })
            .map(|v| AxisValue::Num(tidy(v)))
            .collect();
        return Ok(Some(vals));
    }
    if let Some((lo, hi, n)) = a.logspace {
        if !(lo > 0.0 && hi > 0.0 && lo.is_finite() && hi.is_finite()) || n == 0 {
            return Err(site.err("logspace = [first, last, n] needs positive finite first and last (the values themselves, as numpy.geomspace) and n ≥ 1"));
        }
        site.bounded(n, "logspace")?;
        let at = |i: u64| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1) as f64).exp();
        let vals = (0..n)
            .map(|i| if n == 1 { lo } else { at(i) })
            .map(|v| AxisValue::Num(tidy(v)))
            .collect();
        return Ok(Some(vals));
    }
    Ok(None)
}

/// The distribution of a random axis (`choice`, `uniform`, `normal`, `log_uniform`).
fn random_axis(site: &AxisSite, a: &AxisFile) -> Result<Distribution, ExperimentError> {
    if let Some(c) = &a.choice {
        site.bounded(c.len() as u64, "the list")?;
        if c.is_empty() {
            return Err(site.err("empty choice: give at least one value"));
        }
        return Ok(Distribution::Choice(to_values(c)));
    }
    let name = site.name;
    let axis = AxisName::from_key(name).expect("checked by caller");
    if !axis.allows_continuous() {
        return Err(site.err(format!("`{name}` takes only values, linspace, logspace or choice (hold and delay must be multiples of the step; references are names)")));
    }
    if let Some((lo, hi)) = a.uniform {
        site.finite(lo, "uniform low")?;
        site.finite(hi, "uniform high")?;
        if !(lo < hi) {
            return Err(site.err(format!(
                "uniform = [low, high] needs low < high, got [{lo}, {hi}]"
            )));
        }
        return Ok(Distribution::Uniform(lo, hi));
    }
    if let Some((m, s)) = a.normal {
        site.finite(m, "normal mean")?;
        if !(s > 0.0 && s.is_finite()) {
            return Err(site.err(format!("normal = [mean, sd] needs sd > 0, got {s}")));
        }
        return Ok(Distribution::Normal(m, s));
    }
    let (lo, hi) = a.log_uniform.expect("one key is set");
    if !(lo > 0.0 && lo < hi && hi.is_finite()) {
        return Err(site.err(format!(
            "log_uniform = [low, high] needs 0 < low < high, got [{lo}, {hi}]"
        )));
    }
    Ok(Distribution::LogUniform(lo, hi))
}

fn resolve(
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
    let (mut grid, random) = resolve_axes(&raw, base.plant_model, file)?;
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
    let plan = Plan {
        name: raw.name.clone(),
        seed: raw.seed,
        source: text.to_string(),
        source_name: file.to_string(),
        hash: format!("{:016x}", super::fnv1a64(text.as_bytes())),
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
    };
    // The size first: it is cheap, and checking every value of a huge grid is not.
    check_size(&plan, file)?;
    check_axis_values(&plan, file)?;
    Ok(plan)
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
    file: &str,
) -> Result<(Vec<GridAxis>, Vec<RandomAxis>), ExperimentError> {
    let mut grid = Vec::new();
    let mut random = Vec::new();
    for (name, a) in &raw.axes {
        let Some(axis) = AxisName::from_key(name) else {
            let allowed: Vec<&str> = AxisName::ALL.iter().map(|a| a.key()).collect();
            return Err(invalid(
                file,
                format!("axes.{name}"),
                format!("unknown axis; allowed: {}", allowed.join(", ")),
            ));
        };
        match resolve_axis(name, a, file)? {
            AxisKind::Grid(values) => grid.push(GridAxis { axis, values }),
            AxisKind::Random(dist) => random.push(RandomAxis { axis, dist }),
        }
    }
    grid.sort_by_key(|g| g.axis);
    random.sort_by_key(|r| r.axis);
    check_axes_independent(&grid, &random, plant_model, file)?;
    Ok((grid, random))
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
            for c in &plan.controllers {
                let mut cfg = plan.base.clone();
                cfg.controller = c.clone();
                let mut ns = plan.base_noise_scale;
                let key = format!("axes.{}", axis.key());
                axis.apply(&v, &mut cfg, &plan.unit_sigma, &mut ns, &plan.references)
                    .map_err(|e| invalid(file, key.clone(), e))?;
                cfg.prepare().map_err(|e| match refined_axis {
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
    let gains_error = |e: ParamError| invalid(file, format!("gains.{}", e.param), e.message);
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
                        "unknown key; [gains] holds tables of the registered controllers: {}",
                        registry.gain_keys().join(", ")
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
