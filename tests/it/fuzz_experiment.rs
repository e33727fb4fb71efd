//! A fuzzer for the experiment-file path: TOML text → validated plan → the first runs'
//! expansion. Inputs come from two generators (proptest strategies, on the stable toolchain):
//! experiment files built from the file's own grammar with hostile values, and mutations of a
//! corpus (`experiments/*.toml` and `tests/fuzz_corpus/*.toml`). For every input:
//!
//! - parsing and planning never panic, and a rejection names the file;
//! - an accepted plan stays inside its documented bounds (≤ 2^53 runs, grid axes of at most
//!   `MAX_GRID_VALUES` values), and its first and last runs expand without panicking into runs
//!   that are either valid and bounded (≤ `MAX_STEPS_PER_RUN` steps, hold and delay within the
//!   horizon) or flagged invalid with a reason.
//!
//! It runs for `SKIDLAB_FUZZ_SECONDS` (default 3 under `cargo test`; `.ci/run` gives it 60) and
//! prints how many inputs ran. A failing input is written to `target/fuzz-failures/` so that it
//! can join the corpus.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestRng, TestRunner};
use skidlab::experiment::limits::MAX_GRID_VALUES;
use skidlab::experiment::Plan;
use skidlab::sim::config::MAX_STEPS_PER_RUN;
use std::path::Path;
use std::time::{Duration, Instant};

const NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "1",
    "-1",
    "2",
    "3",
    "0.005",
    "0.01",
    "0.0125",
    "0.3",
    "-0.3",
    "5.0",
    "40.0",
    "116",
    "1e-300",
    "1e300",
    "inf",
    "-inf",
    "nan",
    "1e9",
    "1e12",
    "9007199254740993",
    "9223372036854775807",
    "-5",
    "0.5",
    "150.0",
    "1.5e-3",
    "2251799813685248",
];
const STRINGS: &[&str] = &[
    "'lyapunov'",
    "'dfl'",
    "'circle'",
    "'lissajous'",
    "'none'",
    "'smooth:0.01'",
    "'smooth:0'",
    "'coulomb'",
    "'default'",
    "'alternative'",
    "'reduced'",
    "'full'",
    "'rk4'",
    "'dp5'",
    "'../x'",
    "''",
    "'/abs'",
    "'a b'",
    "'x'",
];
const TOP_KEYS: &[&str] = &[
    "horizon_s",
    "step_s",
    "replicates",
    "plant_model",
    "reference",
    "controllers",
    "traces",
    "initial_state",
    "seeds",
    "seed",
];
const ROBOT_KEYS: &[&str] = &[
    "mass_kg",
    "inertia_kgm2",
    "a_m",
    "b_m",
    "t_m",
    "wheel_radius_m",
    "d0_m",
    "gravity_mps2",
    "rolling_friction",
    "lateral_friction",
    "friction",
    "torque_limit_nm",
    "set",
    "mas_kg",
];
const LOOP_KEYS: &[&str] = &[
    "noise_scale",
    "noise_sigma",
    "hold_s",
    "delay_s",
    "integrator",
];
const METRIC_KEYS: &[&str] = &[
    "t_skip_s",
    "e_fail_m",
    "stop_on_failure",
    "icr_min_rate_radps",
    "reference_min_speed_mps",
];
const AXES: &[&str] = &[
    "noise_scale",
    "sigma_x_m",
    "sigma_thetadot_radps",
    "hold_s",
    "delay_s",
    "d0_m",
    "plant_d0_m",
    "mass_error",
    "mass_error_kg",
    "inertia_error",
    "rolling_friction",
    "lateral_friction",
    "plant_rolling_friction",
    "nominal_lateral_friction",
    "torque_limit_nm",
    "x0_offset_m",
    "theta0_offset_rad",
    "reference",
    "bogus",
];
const AXIS_SPECS: &[&str] = &[
    "values",
    "linspace",
    "logspace",
    "uniform",
    "normal",
    "log_uniform",
    "choice",
];

fn pick(v: &'static [&'static str]) -> impl Strategy<Value = String> {
    proptest::sample::select(v).prop_map(str::to_string)
}

/// A value of any shape: number, string, bool, array of numbers or strings.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => pick(NUMBERS),
        2 => pick(STRINGS),
        1 => Just("true".to_string()),
        2 => proptest::collection::vec(pick(NUMBERS), 0..7).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => proptest::collection::vec(pick(STRINGS), 0..3).prop_map(|v| format!("[{}]", v.join(", "))),
    ]
}

fn table(name: &'static str, keys: &'static [&'static str]) -> impl Strategy<Value = String> {
    proptest::collection::vec((pick(keys), value()), 0..4).prop_map(move |kv| {
        let mut s = format!("[{name}]\n");
        let mut seen = std::collections::BTreeSet::new();
        for (k, v) in kv {
            if seen.insert(k.clone()) {
                s.push_str(&format!("{k} = {v}\n"));
            }
        }
        s
    })
}

fn axes() -> impl Strategy<Value = String> {
    proptest::collection::vec(
        (
            pick(AXES),
            proptest::collection::vec((pick(AXIS_SPECS), value()), 1..3),
        ),
        0..4,
    )
    .prop_map(|axes| {
        let mut s = "[axes]\n".to_string();
        let mut seen = std::collections::BTreeSet::new();
        for (a, specs) in axes {
            if !seen.insert(a.clone()) {
                continue;
            }
            let mut inner = std::collections::BTreeMap::new();
            for (k, v) in specs {
                inner.insert(k, v);
            }
            let body: Vec<String> = inner.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            s.push_str(&format!("{a} = {{ {} }}\n", body.join(", ")));
        }
        s
    })
}

/// An experiment file from the grammar, with hostile values.
fn grammar() -> impl Strategy<Value = String> {
    (
        prop_oneof![3 => Just("'fuzz'".to_string()), 1 => pick(STRINGS)],
        pick(NUMBERS),
        proptest::collection::vec((pick(TOP_KEYS), value()), 0..4),
        table("plant", ROBOT_KEYS),
        table("nominal", ROBOT_KEYS),
        table("loop", LOOP_KEYS),
        table("metrics", METRIC_KEYS),
        axes(),
    )
        .prop_map(|(name, seed, top, plant, nominal, lp, metrics, axes)| {
            let mut s = format!("name = {name}\n");
            if !seed.contains('.')
                && !seed.contains("inf")
                && !seed.contains("nan")
                && !seed.starts_with('-')
            {
                s.push_str(&format!("seed = {seed}\n"));
            } else {
                s.push_str("seed = 1\n");
            }
            let mut seen = std::collections::BTreeSet::new();
            for (k, v) in top {
                if k != "seed" && seen.insert(k.clone()) {
                    s.push_str(&format!("{k} = {v}\n"));
                }
            }
            for t in [plant, nominal, lp, metrics, axes] {
                s.push_str(&t);
            }
            s
        })
}

fn corpus() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = vec![];
    for dir in ["experiments", "tests/fuzz_corpus"] {
        let Ok(rd) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut files: Vec<_> = rd.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        files.sort();
        for f in files {
            if f.extension().is_some_and(|x| x == "toml") {
                out.push(std::fs::read_to_string(f).unwrap());
            }
        }
    }
    assert!(out.len() >= 8, "the corpus has {} files", out.len());
    out
}

/// A corpus file with a few line-level mutations: replace a value, delete, duplicate or swap a
/// line, or insert a line from the grammar.
fn mutated(corpus: Vec<String>) -> impl Strategy<Value = String> {
    let n = corpus.len();
    (
        0..n,
        proptest::collection::vec(
            (0..4u8, any::<prop::sample::Index>(), value(), pick(AXES)),
            1..5,
        ),
    )
        .prop_map(move |(i, edits)| {
            let mut lines: Vec<String> = corpus[i].lines().map(str::to_string).collect();
            for (op, at, v, axis) in edits {
                if lines.is_empty() {
                    break;
                }
                let k = at.index(lines.len());
                match op {
                    0 => {
                        if let Some((key, _)) = lines[k].clone().split_once('=') {
                            lines[k] = format!("{}= {v}", key);
                        }
                    }
                    1 => {
                        lines.remove(k);
                    }
                    2 => {
                        let l = lines[k].clone();
                        lines.insert(k, l);
                    }
                    _ => lines.insert(k, format!("{axis} = {{ values = [{v}] }}")),
                }
            }
            lines.join("\n") + "\n"
        })
}

/// The property: no panic, rejections name the file, accepted plans stay in bounds.
fn check(text: &str) -> Result<bool, String> {
    let r = std::panic::catch_unwind(|| Plan::from_toml(text, "fuzz.toml"));
    let plan = match r {
        Err(_) => return Err("Plan::from_toml panicked".into()),
        Ok(Err(e)) => {
            let msg = e.to_string();
            return if msg.starts_with("fuzz.toml") {
                Ok(false)
            } else {
                Err(format!("error does not name the file: {msg}"))
            };
        }
        Ok(Ok(p)) => p,
    };
    let total = plan.total_runs();
    if total == 0 || total > 1 << 53 {
        return Err(format!("accepted a plan of {total} runs"));
    }
    if let Some(g) = plan
        .grid
        .iter()
        .find(|g| g.values.len() as u64 > MAX_GRID_VALUES)
    {
        return Err(format!("accepted a grid axis of {} values", g.values.len()));
    }
    let ids: Vec<u64> = (0..total.min(4)).chain([total - 1]).collect();
    for id in ids {
        let spec = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| plan.run_spec(id)))
            .map_err(|_| format!("run_spec({id}) panicked"))?;
        match (&spec.prepared, &spec.invalid) {
            (Some(p), None) => {
                let c = &p.config;
                if p.steps > MAX_STEPS_PER_RUN
                    || c.sampling.delay_s > c.metrics.horizon_s
                    || c.sampling.hold_s > c.metrics.horizon_s
                {
                    return Err(format!(
                        "run {id} is out of bounds: {} steps, hold {}, delay {}",
                        p.steps, c.sampling.hold_s, c.sampling.delay_s
                    ));
                }
            }
            (None, Some(_)) => {}
            _ => return Err(format!("run {id}: prepared and invalid disagree")),
        }
    }
    Ok(true)
}

#[test]
fn experiment_files_never_panic_and_plans_stay_in_bounds() {
    let budget = std::env::var("SKIDLAB_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(3.0);
    // Quiet panics: a caught panic is reported with its input below, not as noise.
    std::panic::set_hook(Box::new(|_| {}));
    let seed: u64 = std::env::var("SKIDLAB_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed);
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &seed_bytes),
    );
    let g = grammar();
    let m = mutated(corpus());
    let t0 = Instant::now();
    let (mut inputs, mut accepted) = (0u64, 0u64);
    let mut failures = vec![];
    while t0.elapsed() < Duration::from_secs_f64(budget) {
        let text = if inputs % 2 == 0 {
            g.new_tree(&mut runner).unwrap().current()
        } else {
            m.new_tree(&mut runner).unwrap().current()
        };
        inputs += 1;
        match check(&text) {
            Ok(a) => accepted += a as u64,
            Err(why) => {
                let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(dir.join(format!("failure-{inputs}.toml")), &text).unwrap();
                failures.push(format!("{why}\n--- input ---\n{text}"));
                if failures.len() >= 5 {
                    break;
                }
            }
        }
    }
    let _ = std::panic::take_hook();
    println!(
        "fuzz: {inputs} inputs in {:.1} s (seed {seed:#x}): {accepted} accepted, {} rejected with a message naming the file, {} failures",
        t0.elapsed().as_secs_f64(),
        inputs - accepted - failures.len() as u64,
        failures.len()
    );
    assert!(inputs >= 50, "only {inputs} inputs ran");
    assert!(
        accepted > 0 && accepted < inputs,
        "the generators should reach both sides: {accepted} of {inputs} accepted"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
