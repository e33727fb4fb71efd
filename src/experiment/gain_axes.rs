//! Controller gains as axes: `[axes] gains.<law>.<key>…`, for built-in and registered laws.
//!
//! A gain axis names a number in the experiment's `[gains]` table by its dotted path, e.g.
//! `gains.lyapunov.k1`, `gains.dfl.kp.0` (component 0, the x axis, of DFL's `kp = [x, y]`),
//! `gains.lyapunov_poles.long` or `gains.dfl.eta_min_mps`. In the file it is written nested
//! (`[axes.gains.lyapunov]` with `k1 = { values = [2, 3, 4] }`, or `gains.lyapunov.k1 = [2, 3]`
//! under `[axes]`), or as one quoted key (`"gains.lyapunov.k1" = [2, 3]`).
//!
//! Each run's law is rebuilt from `[gains]` with the axis values set, through the [`Registry`],
//! so it is validated exactly as a file's own gains are: a value that the law refuses (a
//! negative Lyapunov gain; DFL gains whose per-axis polynomial is not Hurwitz, i.e. an unstable
//! designed closed loop; a pole that breaks `0 < k1 < −max(λ1, λ2)`) is an error at plan time
//! naming the axis and the value (random axes: the ends of their support; an unbounded draw
//! that the law refuses is an `invalid_parameters` row).
//!
//! Conventions (documented choices):
//! - **What a path reaches.** The first segment is a registered law's name or one of the keys
//!   the law reads besides its table (`lyapunov_poles`, `eta_min_mps`:
//!   [`Registry::describe_gain_keys`]). Under the law's own name, a key the file does not set
//!   takes the law's resolved value (its published default), so `gains.dfl.kp.1` needs no
//!   `[gains.dfl]`; under another key (`lyapunov_poles`) the file must give that table, since
//!   it has no default. A number in an array is addressed by its index (`kp.0`, `kp.1`).
//! - **A scalar on an array** sets every component: `gains.lyapunov_poles.long = [-3, -5]`
//!   places a double longitudinal pole at −3, then −5.
//! - **Only that law's runs change.** The other laws of the plan run unchanged at every value
//!   (their rows repeat, with the same seeds).
//! - **Paired seeds.** Runs at different values of a gain grid axis share their seeds (noise and
//!   random-axis draws): the seed of a sample is keyed by its grid point *without* the gain
//!   axes, so a gain comparison is paired, like the laws of one sample. Searches
//!   (`[rare_event]`, `[worst_case]`) keep one seed per cell.
//! - **The column** of an axis is `gains_<path with '_' for '.'>` (`gains_lyapunov_k1`):
//!   Float64, the value at the run's grid point or draw, in the rows of every law (it changes
//!   only its own law's runs; the rows of the others carry it so that grouping by it never
//!   pools their repeated runs).

use crate::registry::Registry;
use crate::sim::ControllerSpec;
use serde::Serialize;
use std::collections::BTreeSet;
use std::sync::{Mutex, OnceLock};

/// The prefix of a gain axis's key in `[axes]`.
pub const PREFIX: &str = "gains.";

/// One gain axis: its key and the law it changes. `Copy`, like every axis name, because its
/// strings are interned (one allocation per distinct key for the life of the process).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct GainAxis {
    key: &'static str,
    law: &'static str,
    column: &'static str,
    stream: u64,
}

/// `s` as a `&'static str`, allocated once per distinct string.
fn intern(s: &str) -> &'static str {
    static STRINGS: OnceLock<Mutex<BTreeSet<&'static str>>> = OnceLock::new();
    let mut set = STRINGS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    if let Some(&s) = set.get(s) {
        return s;
    }
    let s: &'static str = Box::leak(s.to_string().into_boxed_str());
    set.insert(s);
    s
}

impl GainAxis {
    /// The axis `key` (`gains.<law or law key>.<path>`), its law looked up in `registry`.
    /// Errors say what is wrong with the key (the values are checked by [`GainSet`]).
    pub fn parse(key: &str, registry: &Registry) -> Result<GainAxis, String> {
        let path = key.strip_prefix(PREFIX).unwrap_or(key);
        let segments: Vec<&str> = path.split('.').collect();
        // A law's name needs a key below it (`lyapunov.k1`); a law's other keys may be numbers
        // themselves (`eta_min_mps`).
        let bare_law = segments.len() == 1 && registry.controller_names().contains(&segments[0]);
        if bare_law || segments.iter().any(|s| s.is_empty()) {
            return Err(format!(
                "a gain axis names a number of [gains] by its path, gains.<law>.<key> (e.g. gains.lyapunov.k1, gains.dfl.kp.0); [gains] holds {}",
                registry.describe_gain_keys()
            ));
        }
        let ok = |s: &str| s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_');
        if let Some(bad) = segments.iter().find(|s| !ok(s)) {
            return Err(format!(
                "`{bad}` is not a key of [gains] (letters, digits and '_', or an index)"
            ));
        }
        let Some(law) = registry.law_of_gain_key(segments[0]) else {
            return Err(format!(
                "`{}` is not a key of [gains], which holds {}",
                segments[0],
                registry.describe_gain_keys()
            ));
        };
        let key = format!("{PREFIX}{path}");
        let column = format!("gains_{}", path.replace('.', "_"));
        let stream = (1 << 63) | super::fnv1a64(key.as_bytes());
        Ok(GainAxis {
            key: intern(&key),
            law,
            column: intern(&column),
            stream,
        })
    }

    /// The key in `[axes]`: `gains.lyapunov.k1`.
    pub fn key(self) -> &'static str {
        self.key
    }

    /// The path within `[gains]`: `lyapunov.k1`.
    pub fn path(self) -> &'static str {
        &self.key[PREFIX.len()..]
    }

    /// The law whose runs the axis changes.
    pub fn law(self) -> &'static str {
        self.law
    }

    /// The output column: `gains_lyapunov_k1`.
    pub fn column(self) -> &'static str {
        self.column
    }

    /// The random-stream id of a random gain axis: FNV-1a 64 of its key with the top bit set,
    /// so it is fixed by the name alone and never meets a model axis's small id.
    pub const fn stream_id(self) -> u64 {
        self.stream
    }

    /// Whether setting `self` and `other` would set one number twice (`kp` and `kp.0`).
    pub fn overlaps(self, other: GainAxis) -> bool {
        let (a, b) = (self.path(), other.path());
        a == b || b.starts_with(&format!("{a}.")) || a.starts_with(&format!("{b}."))
    }
}

/// The plan's `[gains]` and how to rebuild a law from it with gain axes set.
#[derive(Clone, Debug, Default)]
pub struct GainSet {
    /// The file's `[gains]` table, as written.
    table: toml::Table,
    registry: Registry,
}

impl GainSet {
    pub fn new(table: toml::Table, registry: Registry) -> Self {
        GainSet { table, registry }
    }

    /// The file's `[gains]` (part of a gain sweep's identity).
    pub fn table(&self) -> &toml::Table {
        &self.table
    }

    /// `base` (the plan's resolved law) with the gain axes among `values` that belong to it
    /// set; `base` itself when none does. The error names the gain and says what is wrong.
    pub fn controller(
        &self,
        base: &ControllerSpec,
        values: &[(GainAxis, f64)],
    ) -> Result<ControllerSpec, String> {
        let own: Vec<&(GainAxis, f64)> = values
            .iter()
            .filter(|(g, _)| g.law == base.name())
            .collect();
        if own.is_empty() {
            return Ok(base.clone());
        }
        let mut table = self.table.clone();
        let defaults = toml::Value::try_from(base.params_json())
            .map_err(|e| format!("{}'s parameters as a table: {e}", base.name()))?;
        for (g, v) in own {
            let fill = (g.path().split('.').next() == Some(base.name())).then_some(&defaults);
            set_number(&mut table, g.path(), *v, fill)?;
        }
        self.registry
            .controller_from_gains(base.name(), &table)
            .map_err(|e| {
                format!(
                    "gains.{}: {}",
                    e.param,
                    crate::text::with_suggestion(&e.message)
                )
            })?
            .ok_or_else(|| self.registry.unknown_controller(base.name()))
    }
}

/// Set the number at dotted `path` of `table` to `v` (every component, for an array). Under
/// the law's own name, a key the table lacks is first copied from `defaults` (the law's
/// resolved parameters, without the law's name).
fn set_number(
    table: &mut toml::Table,
    path: &str,
    v: f64,
    defaults: Option<&toml::Value>,
) -> Result<(), String> {
    let segments: Vec<&str> = path.split('.').collect();
    let (head, rest) = segments
        .split_first()
        .expect("parsed: two segments or more");
    let mut default = defaults;
    if !table.contains_key(*head) {
        let Some(d) = defaults else {
            return Err(format!(
                "varies gains.{head}, which the file does not give and which has no default to start from; write [gains.{head}] in full (its other values stay fixed while the axis varies this one)"
            ));
        };
        table.insert(head.to_string(), toml::Value::Table(toml::Table::new()));
        default = Some(d);
    }
    let mut node = table.get_mut(*head).expect("present");
    let mut walked = head.to_string();
    for seg in rest {
        let parent_default = default;
        default = default.and_then(|d| child(d, seg));
        node = match node {
            toml::Value::Table(t) => {
                if !t.contains_key(*seg) {
                    let Some(d) = default else {
                        // What could have been named: the file's keys and the defaults'.
                        let mut keys: Vec<&str> = t.keys().map(|k| k.as_str()).collect();
                        if let Some(toml::Value::Table(d)) = parent_default {
                            keys.extend(d.keys().map(|k| k.as_str()));
                        }
                        keys.sort_unstable();
                        keys.dedup();
                        return Err(format!(
                            "[gains.{walked}] has no key `{seg}`{}",
                            if keys.is_empty() {
                                String::new()
                            } else {
                                format!("; it has {}", keys.join(", "))
                            }
                        ));
                    };
                    t.insert(seg.to_string(), d.clone());
                }
                t.get_mut(*seg).expect("present")
            }
            toml::Value::Array(a) => {
                let n = a.len();
                match seg.parse::<usize>() {
                    Ok(i) if i < n => &mut a[i],
                    _ => {
                        return Err(format!(
                        "gains.{walked} is a list of {n}; address a component by its index 0…{}",
                        n.saturating_sub(1)
                    ))
                    }
                }
            }
            other => {
                return Err(format!(
                    "gains.{walked} is {}, which has no key `{seg}`",
                    describe(other)
                ))
            }
        };
        walked = format!("{walked}.{seg}");
    }
    set_leaf(node, v).map_err(|what| format!("gains.{walked} is {what}, not a number"))
}

/// A default's child at `seg` (a key, or an index into an array).
fn child<'a>(v: &'a toml::Value, seg: &str) -> Option<&'a toml::Value> {
    match v {
        toml::Value::Table(t) => t.get(seg),
        toml::Value::Array(a) => seg.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => None,
    }
}

/// Set a number (or every number of an array of numbers) to `v`.
fn set_leaf(node: &mut toml::Value, v: f64) -> Result<(), String> {
    match node {
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            *node = toml::Value::Float(v);
            Ok(())
        }
        toml::Value::Array(a)
            if !a.is_empty()
                && a.iter()
                    .all(|x| matches!(x, toml::Value::Float(_) | toml::Value::Integer(_))) =>
        {
            a.iter_mut().for_each(|x| *x = toml::Value::Float(v));
            Ok(())
        }
        other => Err(describe(other)),
    }
}

fn describe(v: &toml::Value) -> String {
    match v {
        toml::Value::Table(t) => format!(
            "a table (of {})",
            t.keys().map(|k| k.as_str()).collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Array(_) => "a list of non-numbers".into(),
        toml::Value::String(_) => "a string".into(),
        toml::Value::Boolean(_) => "a boolean".into(),
        toml::Value::Datetime(_) => "a date".into(),
        _ => "a number".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Dfl, Lyapunov};

    fn gains(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    fn axis(key: &str) -> GainAxis {
        GainAxis::parse(key, &Registry::builtin()).unwrap()
    }

    #[test]
    fn keys_name_their_law_column_and_a_fixed_stream() {
        let k1 = axis("gains.lyapunov.k1");
        assert_eq!(
            (k1.key(), k1.path(), k1.law(), k1.column()),
            (
                "gains.lyapunov.k1",
                "lyapunov.k1",
                "lyapunov",
                "gains_lyapunov_k1"
            )
        );
        assert_eq!(axis("gains.lyapunov_poles.long").law(), "lyapunov");
        assert_eq!(axis("gains.eta_min_mps").law(), "dfl");
        // Interned: parsing again gives the same strings, and the stream is the name's.
        assert!(std::ptr::eq(k1.key(), axis("gains.lyapunov.k1").key()));
        // Pinned: a gain axis's draws are part of what a seed means.
        assert_eq!(k1.stream_id(), 0x9f97_2018_9c37_234f);
        assert!(axis("gains.dfl.kp").overlaps(axis("gains.dfl.kp.0")));
        assert!(!axis("gains.dfl.kp.1").overlaps(axis("gains.dfl.kp.0")));
        assert!(!axis("gains.dfl.kp").overlaps(axis("gains.dfl.kpx")));
        for (bad, says) in [
            ("gains.lyapunov", "gains.<law>.<key>"),
            ("gains.", "gains.<law>.<key>"),
            ("gains.pid.kp", "`pid` is not a key of [gains]"),
            ("gains.dfl..kp", "gains.<law>.<key>"),
            ("gains.dfl.k-p", "`k-p`"),
        ] {
            let e = GainAxis::parse(bad, &Registry::builtin()).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn a_gain_is_set_from_the_defaults_and_validated() {
        let set = GainSet::new(toml::Table::new(), Registry::builtin());
        let base = ControllerSpec::lyapunov();
        let c = set
            .controller(&base, &[(axis("gains.lyapunov.k1"), 2.5)])
            .unwrap();
        let p = c.params::<Lyapunov>().unwrap();
        let d = crate::control::LyapunovGains::default();
        assert_eq!((p.k1, p.k2, p.k6), (2.5, d.k2, d.k6));
        // Another law's axis leaves this law alone (the same shared spec).
        let dfl = crate::registry::Registry::builtin().default_controllers()[1].clone();
        let same = set
            .controller(&dfl, &[(axis("gains.lyapunov.k1"), 2.5)])
            .unwrap();
        assert_eq!(same.params::<Dfl>(), dfl.params::<Dfl>());
        // A component of an array, and a value the law refuses (not Hurwitz: kp_x < 0).
        let c = set
            .controller(&dfl, &[(axis("gains.dfl.kp.1"), 500.0)])
            .unwrap();
        assert_eq!(c.params::<Dfl>().unwrap().kp, [325.0, 500.0]);
        let e = set
            .controller(&dfl, &[(axis("gains.dfl.kp.0"), -1.0)])
            .unwrap_err();
        assert!(e.starts_with("gains.dfl"), "{e}");
        let e = set
            .controller(&base, &[(axis("gains.lyapunov.k1"), -1.0)])
            .unwrap_err();
        assert!(e.contains("gains.lyapunov.k1") && e.contains("-1"), "{e}");
        // A law's key outside its table: a number of [gains] itself, with no default.
        let eta = axis("gains.eta_min_mps");
        let e = set.controller(&dfl, &[(eta, 0.01)]).unwrap_err();
        assert!(
            e.contains("varies gains.eta_min_mps, which the file does not give"),
            "{e}"
        );
        let legacy = GainSet::new(gains("eta_min_mps = 0.002"), Registry::builtin());
        let c = legacy.controller(&dfl, &[(eta, 0.01)]).unwrap();
        assert_eq!(c.params::<Dfl>().unwrap().eta_min_mps, 0.01);
        for (key, says) in [
            (
                "gains.lyapunov.k9",
                "no key `k9`; it has k1, k2, k4, k6, kappa3",
            ),
            (
                "gains.dfl.kp.2",
                "a list of 2; address a component by its index 0…1",
            ),
            ("gains.dfl.kp.0.x", "is a number, which has no key `x`"),
        ] {
            let law = if key.contains("dfl") { &dfl } else { &base };
            let e = set.controller(law, &[(axis(key), 1.0)]).unwrap_err();
            assert!(e.contains(says), "{key}: {e}");
        }
    }

    /// A scalar on an array sets every component; a table without defaults must be in the
    /// file; the file's other values stay.
    #[test]
    fn pole_axes_place_repeated_poles_from_the_files_table() {
        let reg = Registry::builtin();
        let base = reg.controller("lyapunov", &toml::Table::new()).unwrap();
        let none = GainSet::new(toml::Table::new(), reg.clone());
        let e = none
            .controller(&base, &[(axis("gains.lyapunov_poles.long"), -5.0)])
            .unwrap_err();
        assert!(e.contains("write [gains.lyapunov_poles] in full"), "{e}");
        let t = gains("[lyapunov_poles]\nlong = [-4, -4]\nk1 = 3\nyaw = [-4, -4, -4]\nk2 = 15.8\n");
        let set = GainSet::new(t.clone(), reg.clone());
        let c = set
            .controller(&base, &[(axis("gains.lyapunov_poles.long"), -5.0)])
            .unwrap();
        let mut expect = t;
        expect["lyapunov_poles"]["long"] = toml::Value::try_from([-5.0, -5.0]).unwrap();
        assert_eq!(c, reg.controller("lyapunov", &expect).unwrap());
        // k1 = 3 needs both longitudinal poles below −3.
        let e = set
            .controller(&base, &[(axis("gains.lyapunov_poles.long"), -2.0)])
            .unwrap_err();
        assert!(
            e.contains("gains.lyapunov_poles.k1") && e.contains("got 3"),
            "{e}"
        );
    }
}
