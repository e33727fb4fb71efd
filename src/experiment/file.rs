//! The raw experiment file, exactly as written: serde structs with `deny_unknown_fields`, so a
//! misspelt key is an error that names it. Meaning and validation are in `plan`.
//!
//! ```toml
//! name = "delay-sweep"          # required
//! seed = 42                     # required: the master seed
//! horizon_s = 40.0              # default 40
//! step_s = 0.005                # default 0.005
//! controllers = ["lyapunov", "dfl"]   # default both
//! reference = "lissajous"       # circle | lissajous | fourier | a [references] name; default lissajous
//! replicates = 50               # per grid point, default 1
//! plant_model = "full"          # full | reduced, default full
//! initial_state = [8, 5, 1.5708, 0.5, 0.5, 0.1]   # default: the paper's
//! traces = [0, 1]               # run ids whose time series are also written
//!
//! [plant]      # overrides of the simulated robot (every RobotParams field; friction = "coulomb"
//!              # or "smooth:<eps>"; torque_limit_nm = number or "none")
//! [nominal]    # overrides of the controllers' model; starts equal to the plant
//! [loop]       # noise_scale (default 0), noise_sigma (default the paper's), hold_s, delay_s,
//!              # integrator = "dp5" | "rk4"
//! [metrics]    # t_skip_s, e_fail_m, stop_on_failure, icr_min_rate_radps, reference_min_speed_mps,
//!              # failure = "exceed" | "persist" (with persist_s) | "window" (t_from_s, t_to_s)
//! [gains.lyapunov]        # k1, k2, kappa3, k4, kappa5, k6, kappa7
//! [gains.lyapunov_poles]  # long = [l1, l2], k1, yaw = [l1, l2, l3], k2 (instead of the above)
//! [gains.dfl]             # kp, kv, ka (each [x, y]), eta_min_mps
//! [gains.<law>]           # a registered law's parameters (see `skidlab::Registry`)
//! [references.eight]    # kind = "fourier", base_freq_radps, center_m, x = { cos = [...], sin = [...] }, y
//! [axes]       # name = [...] | { values = [...] } | { linspace = [a, b, n] } | { logspace = [a, b, n] }
//!              #      | { uniform = [a, b] } | { normal = [mean, sd] } | { log_uniform = [a, b] }
//!              #      | { choice = [...] }
//!              # gains.<law>.<key> = ... : a gain as an axis (skidlab::experiment::gain_axes)
//! [adaptive]   # round_replicates, max_replicates, decide = { threshold, confidence } | halfwidth,
//!              # refine = { axis, tolerance }  (see skidlab::adaptive::settings)
//! ```

use serde::Deserialize;
use std::collections::BTreeMap;

/// A number, or a string (for `reference` values and `torque_limit_nm = "none"`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged, expecting = "expected a number or a string")]
pub enum NumOrStr {
    Num(f64),
    Str(String),
}

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an experiment file (a TOML table)")]
pub struct ExperimentFile {
    pub name: String,
    pub seed: u64,
    pub horizon_s: Option<f64>,
    pub step_s: Option<f64>,
    pub controllers: Option<Vec<String>>,
    pub reference: Option<String>,
    pub replicates: Option<u64>,
    pub plant_model: Option<String>,
    pub initial_state: Option<[f64; 6]>,
    pub traces: Option<Vec<u64>>,
    pub plant: Option<RobotOverrides>,
    pub nominal: Option<RobotOverrides>,
    #[serde(rename = "loop")]
    pub loop_: Option<LoopOverrides>,
    pub metrics: Option<MetricOverrides>,
    /// `[gains.<law>]` tables (and legacy forms a law accepts), resolved by the registry.
    pub gains: Option<toml::Table>,
    /// Named reference paths, `[references.<name>]` with `kind = "fourier"` (or another
    /// registered kind) and its parameters.
    #[serde(default)]
    pub references: BTreeMap<String, toml::Table>,
    #[serde(default)]
    pub axes: AxesFile,
    /// `[adaptive]`: run the grid in rounds, stopping each cell when decided (see
    /// [`crate::adaptive::settings`]).
    pub adaptive: Option<crate::adaptive::AdaptiveFile>,
    /// How random axes are sampled: `"iid"` (default), `"lhs"` or `"sobol"` (see
    /// [`crate::design`]).
    pub design: Option<crate::design::DesignKind>,
    /// `[sensitivity]`: a Saltelli design for Sobol' indices (see
    /// [`crate::experiment::saltelli`]).
    pub sensitivity: Option<crate::experiment::saltelli::SensitivityFile>,
    /// `[rare_event]`: each cell's failure probability by subset simulation (see
    /// [`crate::experiment::rare_event`]).
    pub rare_event: Option<crate::experiment::rare_event::RareEventFile>,
    /// `[worst_case]`: each cell's worst margin over a box of parameters (see
    /// [`crate::experiment::worst_case`]).
    pub worst_case: Option<crate::experiment::worst_case::WorstCaseFile>,
}

/// Overrides of [`crate::model::RobotParams`].
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table of robot parameters, e.g. [plant] with mass_kg = 116.0"
)]
pub struct RobotOverrides {
    pub mass_kg: Option<f64>,
    pub inertia_kgm2: Option<f64>,
    pub a_m: Option<f64>,
    pub b_m: Option<f64>,
    pub t_m: Option<f64>,
    pub wheel_radius_m: Option<f64>,
    pub d0_m: Option<f64>,
    pub gravity_mps2: Option<f64>,
    pub rolling_friction: Option<f64>,
    pub lateral_friction: Option<f64>,
    pub friction: Option<String>,
    pub torque_limit_nm: Option<NumOrStr>,
    /// "default" (fr 0.05, μ 0.5, τmax 150) or "alternative" (fr 0.12, μ 0.88, τmax 250):
    /// the starting set the other keys override.
    pub set: Option<String>,
}

/// Overrides of [`crate::sim::LoopParams`].
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table, e.g. [loop] with hold_s = 0.01"
)]
pub struct LoopOverrides {
    pub noise_scale: Option<f64>,
    pub noise_sigma: Option<[f64; 6]>,
    pub hold_s: Option<f64>,
    pub delay_s: Option<f64>,
    pub integrator: Option<String>,
}

/// Overrides of [`crate::sim::MetricParams`] (horizon is top-level).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table, e.g. [metrics] with t_skip_s = 5.0"
)]
pub struct MetricOverrides {
    /// The failure rule (see [`crate::sim::failure`]): "exceed" (default), "persist", "window".
    pub failure: Option<String>,
    /// `persist`: how long an excursion above e_fail must last, s.
    pub persist_s: Option<f64>,
    /// `window`: the interval in which an excursion fails the run, s.
    pub t_from_s: Option<f64>,
    pub t_to_s: Option<f64>,
    pub t_skip_s: Option<f64>,
    pub e_fail_m: Option<f64>,
    pub stop_on_failure: Option<bool>,
    pub icr_min_rate_radps: Option<f64>,
    pub reference_min_speed_mps: Option<f64>,
}

/// One axis: exactly one of the keys, or a bare list, shorthand for `{ values = [...] }`.
///
/// The table form is read by the derived (`remote = "Self"`) deserializer; the trait impl
/// below routes a list to `values` and a table to it, so that a list is never read
/// positionally as the struct's fields (serde's default for a sequence).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(
    remote = "Self",
    deny_unknown_fields,
    expecting = "an axis table, e.g. { values = [0.0, 0.01] }"
)]
pub struct AxisFile {
    pub values: Option<Vec<NumOrStr>>,
    pub linspace: Option<(f64, f64, u64)>,
    pub logspace: Option<(f64, f64, u64)>,
    pub uniform: Option<(f64, f64)>,
    pub normal: Option<(f64, f64)>,
    pub log_uniform: Option<(f64, f64)>,
    pub choice: Option<Vec<NumOrStr>>,
}

impl<'de> Deserialize<'de> for AxisFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = AxisFile;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a list of values, e.g. [0.0, 0.01], or an axis table, e.g. { linspace = [0.0, 0.05, 6] }",
                )
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<AxisFile, A::Error> {
                let values = Vec::<NumOrStr>::deserialize(SeqAccessDeserializer::new(seq))?;
                Ok(AxisFile {
                    values: Some(values),
                    ..AxisFile::default()
                })
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<AxisFile, A::Error> {
                AxisFile::deserialize(MapAccessDeserializer::new(map))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[axes]`: each axis by its key. Gain axes may be written nested under `gains`
/// (`[axes.gains.lyapunov]` with `k1 = [2, 3]`, or `gains.dfl.kp.0 = [...]`) or as one quoted
/// key (`"gains.lyapunov.k1" = [...]`); both are read as the dotted key `gains.lyapunov.k1`.
#[derive(Clone, Debug, Default)]
pub struct AxesFile(pub BTreeMap<String, AxisFile>);

/// The keys that make a table an axis (rather than a level of nested gain keys).
const AXIS_KEYS: [&str; 7] = [
    "values",
    "linspace",
    "logspace",
    "uniform",
    "normal",
    "log_uniform",
    "choice",
];

impl<'de> Deserialize<'de> for AxesFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = AxesFile;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table of axes, e.g. [axes] with delay_s = [0.0, 0.01]")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<AxesFile, A::Error> {
                let mut out = BTreeMap::new();
                while let Some(key) = map.next_key::<String>()? {
                    let entries = if key == "gains" {
                        let t = map.next_value::<toml::Table>()?;
                        let mut flat = Vec::new();
                        flatten_gains("gains", toml::Value::Table(t), &mut flat)
                            .map_err(serde::de::Error::custom)?;
                        flat
                    } else {
                        vec![(key, map.next_value::<AxisFile>()?)]
                    };
                    for (k, a) in entries {
                        if out.insert(k.clone(), a).is_some() {
                            return Err(serde::de::Error::custom(format!(
                                "axis `{k}` is given twice (nested and as a quoted key)"
                            )));
                        }
                    }
                }
                Ok(AxesFile(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// The gain axes under `prefix` (a dotted key), each leaf an axis.
fn flatten_gains(
    prefix: &str,
    v: toml::Value,
    out: &mut Vec<(String, AxisFile)>,
) -> Result<(), String> {
    let is_axis = match &v {
        toml::Value::Array(_) => true,
        toml::Value::Table(t) => t.keys().any(|k| AXIS_KEYS.contains(&k.as_str())),
        _ => false,
    };
    if is_axis {
        let a = <AxisFile as Deserialize>::deserialize(v)
            .map_err(|e| format!("axes.{prefix}: {}", e.message()))?;
        out.push((prefix.to_string(), a));
        return Ok(());
    }
    let toml::Value::Table(t) = v else {
        return Err(format!(
            "axes.{prefix}: an axis is a list of values or a table such as {{ values = [...] }}; got {}",
            v.type_str()
        ));
    };
    for (k, child) in t {
        flatten_gains(&format!("{prefix}.{k}"), child, out)?;
    }
    Ok(())
}

impl AxesFile {
    /// The axes by key (gain axes by their dotted key).
    pub fn iter(&self) -> impl Iterator<Item = (&String, &AxisFile)> {
        self.0.iter()
    }
}
