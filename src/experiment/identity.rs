//! An experiment's identity: what determines its rows, as one JSON value, and its hash.
//!
//! Two files that resolve to the same [`Plan`] — differing only in comments, layout, key order,
//! in writing a default out or a list as `{ values = [...] }` — have the same identity, so
//! either resumes, merges with or replays the other's sweep. The file's text is kept beside it
//! (in every manifest) for provenance; it no longer decides.
//!
//! The value holds every resolved field that a row depends on: the master seed, the base run
//! (plant, nominal model, loop, metrics, initial state), the σ vector and its scale, the laws
//! with their parameters, every axis with its values or distribution (keyed by the axis's
//! file key, in the plan's application order), the replicates, the traced run ids, every
//! reference a run can name, and the adaptive, design, sensitivity, rare-event and
//! worst-case layouts; with gain axes, the file's `[gains]` table too. A non-finite axis value (an unlimited torque, `inf`) is written as the
//! string `"inf"`, so that it neither vanishes nor collides.
//!
//! The hash ([`identity_hash`]) is FNV-1a 64 of the value's compact JSON text (object keys
//! sorted), so it is the same on every machine and for every build that resolves the file
//! alike. A build whose
//! resolution differs (a changed default) gives a different identity, which is the point:
//! its rows would differ too.

use super::axes::{AxisValue, Distribution};
use super::plan::Plan;
use serde_json::{json, Map, Value};

impl Plan {
    /// What determines this plan's rows, as JSON (see [this module](self)); `hash` is its hash.
    pub fn identity(&self) -> serde_json::Value {
        identity(self)
    }
}

/// The identity of `plan` (see the module docs).
pub fn identity(plan: &Plan) -> Value {
    let mut axes = Map::new();
    for g in &plan.grid {
        let values: Vec<Value> = g.values.iter().map(axis_value).collect();
        axes.insert(g.axis.key().into(), json!({ "values": values }));
    }
    for r in &plan.random {
        let d = match &r.dist {
            Distribution::Uniform(a, b) => json!({ "uniform": [number(*a), number(*b)] }),
            Distribution::Normal(m, s) => json!({ "normal": [number(*m), number(*s)] }),
            Distribution::LogUniform(a, b) => json!({ "log_uniform": [number(*a), number(*b)] }),
            Distribution::Choice(v) => {
                json!({ "choice": v.iter().map(axis_value).collect::<Vec<_>>() })
            }
        };
        axes.insert(r.axis.key().into(), d);
    }
    let order: Vec<&str> = plan
        .grid
        .iter()
        .map(|g| g.axis.key())
        .chain(plan.random.iter().map(|r| r.axis.key()))
        .collect();
    let debug = |v: Option<String>| v.map_or(Value::Null, Value::String);
    let mut id = json!({
        "name": plan.name,
        "seed": plan.seed.to_string(),
        "base": plan.base,
        "unit_sigma": plan.unit_sigma,
        "base_noise_scale": plan.base_noise_scale,
        "controllers": plan.controllers,
        "axes": axes,
        "axis_order": order,
        "replicates": plan.replicates,
        "traces": plan.traces,
        "references": plan.references,
        // These layouts are compared by their full debug text: every number in them, and no
        // serialisation format to keep in step.
        "adaptive": debug(plan.layout.adaptive().map(|a| format!("{a:?}"))),
        "design": format!("{:?}", plan.sampling),
        "design_kind": plan.sampling.kind(),
        "sensitivity": debug(plan.layout.sensitivity().map(|s| format!("{s:?}"))),
        // As written before `repetitions` existed (which `replicates` carries, and the key
        // below when it is not 1), so that older identities stand.
        "rare_event": debug(plan.layout.rare_event().map(|r| format!(
            "RareEvent {{ settings: {:?}, noise: {:?} }}",
            r.settings, r.noise
        ))),
        "worst_case": debug(plan.layout.worst_case().map(|w| format!("{w:?}"))),
    });
    if let Some(r) = plan.layout.rare_event().filter(|r| r.repetitions != 1) {
        id["rare_event_repetitions"] = Value::from(r.repetitions);
    }
    // A gain axis rebuilds its law from `[gains]` as written (e.g. the poles it places): with
    // one, that table decides rows too. (Absent otherwise, so older identities stand.)
    let has_gains = order
        .iter()
        .any(|k| k.starts_with(super::gain_axes::PREFIX));
    if has_gains {
        id["gains"] = serde_json::to_value(plan.gains.table()).unwrap_or(Value::Null);
    }
    id
}

/// The identity to store beside a sweep (manifests, search states) so that a later mismatch can
/// name the fields that differ: `None` when its JSON exceeds 64 KiB (a grid of 10⁶ values),
/// which would otherwise be rewritten with every manifest update; the hash still decides.
pub fn for_storage(plan: &Plan) -> Option<Value> {
    const MAX_BYTES: usize = 64 * 1024;
    let v = identity(plan);
    let len = serde_json::to_string(&v).map_or(usize::MAX, |t| t.len());
    (len <= MAX_BYTES).then_some(v)
}

/// A number, or `"inf"`/`"-inf"`/`"NaN"` (JSON has none of them; serde_json would write null).
fn number(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or_else(|| Value::String(format!("{v}")), Value::Number)
}

fn axis_value(v: &AxisValue) -> Value {
    match v {
        AxisValue::Num(x) => number(*x),
        AxisValue::Str(s) => Value::String(s.clone()),
    }
}

/// The hash of `plan`'s identity: FNV-1a 64, 16 hex digits, of the identity's compact JSON
/// followed by the base run's debug text (which keeps any non-finite number that JSON would
/// write as null).
pub fn identity_hash(plan: &Plan, identity: &Value) -> String {
    let text = format!("{}\n{:?}", identity, plan.base);
    format!("{:016x}", super::fnv1a64(text.as_bytes()))
}

/// The dotted paths (`base.sampling.hold_s`, `axes.delay_s.values[2]`, `replicates`) at which
/// two identities differ, in order; a path whose whole subtree is new or gone is named once.
pub fn differences(a: &Value, b: &Value) -> Vec<String> {
    let mut out = vec![];
    diff(a, b, String::new(), &mut out);
    out
}

fn diff(a: &Value, b: &Value, path: String, out: &mut Vec<String>) {
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => diff(p, q, join(k), out),
                    _ => out.push(join(k)),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                diff(p, q, format!("{path}[{i}]"), out);
            }
        }
        _ if a != b => out.push(if path.is_empty() {
            "(all)".into()
        } else {
            path
        }),
        _ => {}
    }
}

/// ": they differ in `a`, `b` and 3 more" for two identities, or "" when either is unknown
/// (a state written before identities were stored) or no path differs (a non-finite number
/// only the hash sees).
pub fn describe_differences(a: Option<&Value>, b: Option<&Value>) -> String {
    const SHOWN: usize = 8;
    let (Some(a), Some(b)) = (a, b) else {
        return String::new();
    };
    let d = differences(a, b);
    if d.is_empty() {
        return String::new();
    }
    let mut names: Vec<String> = d.iter().take(SHOWN).map(|p| format!("`{p}`")).collect();
    if d.len() > SHOWN {
        names.push(format!("{} more", d.len() - SHOWN));
    }
    format!(": they differ in {}", crate::text::and_list(&names))
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: &str = "name = 'id'\nseed = 7\nreplicates = 3\n[loop]\nhold_s = 0.01\n[axes]\ndelay_s = [0.0, 0.01]\n";

    fn plan(text: &str) -> Plan {
        Plan::from_toml(text, "id.toml").unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn layout_comments_order_and_spelt_out_defaults_keep_the_identity() {
        let a = plan(A);
        let same = [
            // A comment and blank lines.
            format!("# a study\n\n{A}# end\n"),
            // Keys in another order, the table form of the axis.
            "replicates = 3\nseed = 7\nname = 'id'\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n[loop]\nhold_s = 0.01\n".to_string(),
            // Defaults written out: the step and the horizon.
            A.replace("[loop]\n", "step_s = 0.005\nhorizon_s = 40\n[loop]\ndelay_s = 0.0\n"),
        ];
        for text in same {
            let b = plan(&text);
            assert_ne!(a.text_hash, b.text_hash, "{text}");
            assert_eq!(
                a.hash,
                b.hash,
                "{text}\n{:?}",
                differences(&a.identity(), &b.identity())
            );
        }
    }

    #[test]
    fn what_changes_a_row_changes_the_identity_and_is_named() {
        let a = plan(A);
        let cases = [
            (A.replace("seed = 7", "seed = 8"), vec!["seed"]),
            (
                A.replace("replicates = 3", "replicates = 4"),
                vec!["replicates"],
            ),
            (
                A.replace("hold_s = 0.01", "hold_s = 0.005"),
                vec!["base.sampling.hold_s"],
            ),
            (
                A.replace("[0.0, 0.01]", "[0.0, 0.02]"),
                vec!["axes.delay_s.values[1]"],
            ),
            (
                A.replace("[axes]\n", "[plant]\nmass_kg = 31\n[axes]\n"),
                vec!["base.plant.mass_kg"],
            ),
            (
                format!("{A}mass_error = {{ uniform = [-0.1, 0.1] }}\n"),
                vec!["axes.mass_error", "axis_order"],
            ),
        ];
        for (text, paths) in cases {
            let b = plan(&text);
            assert_ne!(a.hash, b.hash, "{text}");
            let d = differences(&a.identity(), &b.identity());
            for p in &paths {
                assert!(
                    d.iter().any(|x| x == p || x.starts_with(&format!("{p}["))),
                    "{text}: {d:?}"
                );
            }
            assert!(
                describe_differences(Some(&a.identity()), Some(&b.identity()))
                    .starts_with(": they differ in `")
            );
        }
    }

    #[test]
    fn an_unlimited_torque_is_not_a_large_one() {
        let t = |v: &str| {
            plan(&format!(
                "name = 'x'\nseed = 1\n[axes]\ntorque_limit_nm = {{ choice = [100.0, {v}] }}\n"
            ))
        };
        let (inf, big) = (t("inf"), t("1e300"));
        assert_ne!(inf.hash, big.hash);
        assert_eq!(
            inf.identity()["axes"]["torque_limit_nm"]["choice"][1],
            "inf"
        );
    }

    #[test]
    fn a_huge_identity_is_not_stored_but_still_hashed() {
        assert!(for_storage(&plan(A)).is_some());
        let big =
            plan("name = 'b'\nseed = 1\n[axes]\nnoise_scale = { linspace = [0.0, 1.0, 100000] }\n");
        assert!(for_storage(&big).is_none());
        assert_eq!(big.hash.len(), 16);
    }

    /// The built-in default's identity, pinned: a change here breaks `--resume` of every sweep
    /// on disk, so it is re-minted only on purpose (with the version).
    #[test]
    fn the_default_experiments_identity_is_pinned() {
        assert_eq!(Plan::builtin_default().hash, "76af990462799761");
    }
}
