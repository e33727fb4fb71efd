//! Bad experiment files: each gives an error naming the file, the key, and what is allowed.

use skidlab::experiment::{ExperimentError, Plan};

use crate::example_law as custom_controller;

const BASE: &str = "name = 'x'\nseed = 1\n";

/// (file text, expected key or parse-message fragment, fragment of the explanation).
const CASES: &[(&str, &str, &str)] = &[
    ("seed = 1\n", "missing field `name`", "name"),
    ("name='x'\nseed=1\nseeds = 2\n", "unknown field `seeds`", "line 3"),
    ("name='x'\nseed=1\nreplicates = 'ten'\n", "replicates", "line 3"),
    ("name='x'\nseed=1\n[loop]\nnoise_sigma = [-0.1, 0, 0, 0, 0, 0]\n", "loop.noise_sigma[0]", "≥ 0"),
    ("name='x'\nseed=1\n[loop]\nhold_s = 0.007\n", "loop.hold_s", "not a multiple"),
    ("name='x'\nseed=1\n[loop]\nnoise_scale = -1\n", "loop.noise_scale", "≥ 0"),
    ("name='x'\nseed=1\n[loop]\nintegrator = 'euler'\n", "loop.integrator", "dp5"),
    ("name='x'\nseed=1\nstep_s = -0.005\n", "step_s", "positive"),
    ("name='x'\nseed=1\nhorizon_s = 40.001\n", "horizon_s", "multiple"),
    ("name='x'\nseed=1\n[axes]\ndelay_s = { values = [] }\n", "axes.delay_s", "empty grid"),
    ("name='x'\nseed=1\n[axes]\nmass = { values = [1] }\n", "axes.mass", "allowed: noise_scale"),
    ("name='x'\nseed=1\n[axes]\nmass_error = { values = [0.1], uniform = [0, 1] }\n", "axes.mass_error", "exactly one"),
    ("name='x'\nseed=1\n[axes]\nhold_s = { uniform = [0.005, 0.02] }\n", "axes.hold_s", "multiples of the step"),
    ("name='x'\nseed=1\n[axes]\ndelay_s = { values = [0.0, 0.0125] }\n", "axes.delay_s", "value 0.0125"),
    ("name='x'\nseed=1\n[axes]\nmass_error = { uniform = [0.2, -0.2] }\n", "axes.mass_error", "low < high"),
    ("name='x'\nseed=1\n[axes]\nmass_error = { uniform = [-1.5, 0.0] }\n", "axes.mass_error", "mass_kg"),
    ("name='x'\nseed=1\n[axes]\nnoise_scale = { values = [1, -2] }\n", "axes.noise_scale", "noise_sigma"),
    ("name='x'\nseed=1\n[axes]\nmass_error = { normal = [0, 0] }\n", "axes.mass_error", "sd > 0"),
    ("name='x'\nseed=1\n[axes]\nreference = { values = ['square'] }\n", "axes.reference", "circle, lissajous, fourier"),
    ("name='x'\nseed=1\n[axes]\nreference = { values = [1.0] }\n", "axes.reference", "expects a name"),
    ("name='x'\nseed=1\n[axes]\nlinspace_typo = { linspace = [0, 1, 0] }\n", "axes.linspace_typo", "unknown axis"),
    ("name='x'\nseed=1\n[axes]\nd0_m = { linspace = [0.1, 0.2, 0] }\n", "axes.d0_m", "n ≥ 1"),
    ("name='x'\nseed=1\ncontrollers = ['pid']\n", "controllers", "unknown controller 'pid'; registered: lyapunov, dfl"),
    ("name='x'\nseed=1\ncontrollers = []\n", "controllers", "at least one"),
    ("name='x'\nseed=1\nreplicates = 0\n", "replicates", "at least 1"),
    ("name='x'\nseed=1\n[plant]\nmass_kg = -3\n", "plant.mass_kg", "positive"),
    ("name='x'\nseed=1\n[plant]\ntorque_limit_nm = 'lots'\n", "plant.torque_limit_nm", "none"),
    ("name='x'\nseed=1\n[plant]\nfriction = 'sticky'\n", "plant.friction", "coulomb"),
    ("name='x'\nseed=1\n[plant]\nset = 'heavy'\n", "plant.set", "alternative"),
    ("name='x'\nseed=1\n[plant]\nmas_kg = 3\n", "unknown field `mas_kg`", "mass_kg"),
    ("name='x'\nseed=1\n[gains.lyapunov_poles]\nlong = [-4, -4]\nk1 = 3\nyaw = [-4, -4, -4]\nk2 = 20\n", "gains.lyapunov_poles.kappa5", "not positive"),
    ("name='x'\nseed=1\n[gains.dfl]\nkp = [325, 580]\nkv = [131, 1]\nka = [20, 67]\n", "gains.dfl", "Hurwitz"),
    ("name='x'\nseed=1\ntraces = [5]\n", "traces", "out of range"),
    // Each key [gains] takes, said as what it is (eta_min_mps was listed as
    // a controller's table).
    ("name='x'\nseed=1\n[gains.pid]\nkp = 1\n", "gains.pid", "[gains] holds a table per registered controller (lyapunov, dfl) and the laws' own keys lyapunov_poles (lyapunov), eta_min_mps (dfl)"),
    ("name='x'\nseed=1\n[gains.dfl]\nkq = [1, 2]\n", "gains.dfl", "unknown field `kq`"),
    ("name='x'\nseed=1\n[gains.dfl]\nkpp = [1, 2]\n", "gains.dfl", "did you mean `kp`?"),
    ("name='x'\nseed=1\nhorizn_s = 3\n", "unknown field `horizn_s`", "did you mean `horizon_s`?"),
    ("name='x'\nseed=1\n[axes]\ndelay_s = { valus = [0.0] }\n", "unknown field `valus`", "did you mean `values`?"),
    ("name='x'\nseed=1\n[axes]\nnoise_scale = [[0.0, 1.0]]\n", "line 4", "expected a number or a string"),
    ("name='x'\nseed=1\neta_min_mps = 1\n", "unknown field `eta_min_mps`", "name"),
    ("name='x'\nseed=1\n[gains]\neta_min_mps = -1\n", "gains.dfl.eta_min_mps", "positive"),
    ("name='x'\nseed=1\n[references.e]\nkind = 'spline'\n", "references.e.kind", "circle, lissajous, fourier"),
    ("name='x'\nseed=1\n[references.e]\nbase_freq_radps = 1\n", "references.e.kind", "missing"),
    ("name='x'\nseed=1\n[references.e]\nkind = 'fourier'\nx = { cos = [1], tan = [2] }\n", "references.e", "unknown field `tan`"),
    ("name='x'\nseed=1\n[references.e]\nkind = 'fourier'\nbase_freq_radps = 0\n", "references.e.base_freq_radps", "positive"),
    ("name='x'\nseed=1\n[references.e]\nkind = 'fourier'\ny = { sin = [0] }\n", "references.e.y", "nonzero"),
    ("name='x'\nseed=1\n[references.circle]\nkind = 'fourier'\n", "references.circle", "built-in reference kind"),
    ("name='x'\nseed=1\nreference = 'still'\n[references.still]\nkind = 'circle'\nrate_radps = 0\n", "reference", "Assumption 1"),
    ("name='x'\nseed=1\nreference = 'square'\n", "reference", "circle, lissajous"),
    ("name='x'\nseed=1\nplant_model = 'kinematic'\n", "plant_model", "reduced"),
    ("name='x'\nseed=1\nreplicates = 9223372036854775807\n", "replicates", "2^53"),
    ("name='x'\nseed=1\nreplicates = 9000000000000000000\n[axes]\ndelay_s = { values = [0.0, 0.005, 0.01] }\n", "replicates", "2^53"),
    // A section that lays out its own runs refuses `replicates` and `design`, naming its reason.
    ("name='x'\nseed=1\nreplicates = 4\n[axes]\nmass_error = { uniform = [-0.2, 0.2] }\n[sensitivity]\nbase_samples = 8\n", "replicates", "[sensitivity] sets the runs per grid point itself (base_samples × (factors + 2)); remove `replicates`"),
    ("name='x'\nseed=1\ndesign = 'lhs'\n[axes]\nmass_error = { uniform = [-0.2, 0.2] }\n[sensitivity]\nbase_samples = 8\n", "design", "Saltelli design on a scrambled Sobol' sequence; remove `design`"),
    ("name='x'\nseed=1\nreplicates = 4\n[rare_event]\nmethod = 'subset'\nsamples_per_level = 100\n", "replicates", "[rare_event] decides the runs per cell itself (samples_per_level per level); remove `replicates`"),
    ("name='x'\nseed=1\ndesign = 'sobol'\n[rare_event]\nmethod = 'subset'\nsamples_per_level = 100\n", "design", "standard normal space itself; remove `design`"),
    ("name='x'\nseed=1\nreplicates = 4\n[axes]\nmass_error = { uniform = [-0.2, 0.2] }\n[worst_case]\nmethod = 'cmaes'\nbudget_runs = 40\n", "replicates", "[worst_case] decides the runs per cell itself (budget_runs); remove `replicates`"),
    ("name='x'\nseed=1\ndesign = 'lhs'\n[axes]\nmass_error = { uniform = [-0.2, 0.2] }\n[worst_case]\nmethod = 'cmaes'\nbudget_runs = 40\n", "design", "[worst_case] places its points itself; remove `design`"),
    // Failure rules: each rule's keys, and only those.
    ("name='x'\nseed=1\n[metrics]\nfailure = 'persist'\n", "metrics.persist_s", "failure = \"persist\" needs `persist_s`"),
    ("name='x'\nseed=1\n[metrics]\nfailure = 'last'\n", "metrics.failure", "allowed: \"exceed\""),
    ("name='x'\nseed=1\n[metrics]\npersist_s = 2.0\n", "metrics.persist_s", "is not used by failure = \"exceed\""),
    ("name='x'\nseed=1\n[metrics]\nfailure = 'persist'\npersist_s = 36.0\n", "metrics.persist_s", "fit in the scoring window"),
    ("name='x'\nseed=1\n[metrics]\nfailure = 'window'\nt_from_s = 10.0\n", "metrics.t_to_s", "needs `t_to_s`"),
    ("name='x'\nseed=1\n[metrics]\nfailure = 'window'\nt_from_s = 10.0\nt_to_s = 5.0\n", "metrics.t_from_s", "0 ≤ t_from_s ≤ t_to_s"),
    // At most one section decides which runs happen; the second is named, with the first.
    ("name='x'\nseed=1\n[axes]\nmass_error = { uniform = [-0.2, 0.2] }\n[sensitivity]\nbase_samples = 8\n[worst_case]\nmethod = 'cmaes'\nbudget_runs = 40\n", "worst_case", "cannot be combined with [sensitivity] (each decides which runs happen)"),
    ("name='x'\nseed=1\n[adaptive]\n[rare_event]\nmethod = 'subset'\nsamples_per_level = 100\n", "rare_event", "cannot be combined with [adaptive]"),
    // A prior worth more runs than a cell can get decided cells after one round by the prior
    // alone (1e17: zero-width intervals).
    ("name='x'\nseed=1\n[axes]\ndelay_s = [0.0, 0.02]\n[adaptive]\ndecide = { threshold = 0.05, confidence = 0.95 }\nprior = [1e17, 1e17]\n", "adaptive.prior", "more than a cell can get (max_replicates = 1024)"),
    ("name='x'\nseed=1\n[axes]\ndelay_s = [0.0, 0.02]\n[adaptive]\ndecide = { threshold = 0.05, confidence = 0.95 }\nmax_replicates = 64\nprior = [10.0, 60.0]\n", "adaptive.prior", "keep a + b at most 64"),
];

#[test]
fn every_bad_file_gives_its_documented_error() {
    assert!(Plan::from_toml(BASE, "ok.toml").is_ok());
    let mut wrong = vec![];
    for (text, key, why) in CASES {
        let Err(err) = Plan::from_toml(text, "bad.toml") else {
            wrong.push(format!("accepted: {text:?}"));
            continue;
        };
        let msg = err.to_string();
        let key_ok = match &err {
            ExperimentError::Invalid { key: k, .. } => k == key,
            ExperimentError::Parse { .. } => msg.contains(key),
        };
        if !(msg.starts_with("bad.toml: ") && key_ok && msg.contains(why)) {
            wrong.push(format!(
                "{text:?}: expected key '{key}' and '{why}', got: {msg}"
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn shipped_experiments_are_valid() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read_to_string(&p).unwrap();
            let name = p.display().to_string();
            let registry =
                skidlab::Registry::builtin().with_controller::<custom_controller::Kanayama>();
            let plan =
                Plan::from_toml_with(&text, &name, &registry).unwrap_or_else(|e| panic!("{e}"));
            if plan.controllers.iter().any(|c| c.name() == "kanayama") {
                // The plain binary's registry refuses it, naming the unknown law's table.
                let e = Plan::from_toml(&text, &name).unwrap_err().to_string();
                assert!(e.contains("gains.kanayama"), "{e}");
            }
            assert!(plan.total_runs() > 0);
            n += 1;
        }
    }
    assert!(n >= 6, "expected the shipped sweeps, found {n}");
}

#[test]
fn cli_reports_bad_files_with_exit_code_2() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("bad.toml");
    std::fs::write(&f, "name='x'\nseed=1\n[loop]\nhold_s = 0.007\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["run", f.to_str().unwrap(), "--out"])
        .arg(t.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("loop.hold_s"),
        "{err}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["plan", "/nonexistent.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.toml"));
}

/// A bare list is shorthand for `{ values = [...] }`: the same grid, the same runs.
#[test]
fn a_bare_list_is_a_values_axis() {
    let bare = Plan::from_toml(
        &format!("{BASE}[axes]\nnoise_scale = [0.0, 1.0]\nreference = ['circle', 'lissajous']\n"),
        "a.toml",
    )
    .unwrap();
    let table = Plan::from_toml(
        &format!("{BASE}[axes]\nnoise_scale = {{ values = [0.0, 1.0] }}\nreference = {{ values = ['circle', 'lissajous'] }}\n"),
        "b.toml",
    )
    .unwrap();
    assert_eq!(bare.total_runs(), 2 * 2 * 2);
    assert_eq!(bare.total_runs(), table.total_runs());
    for id in 0..bare.total_runs() {
        let (a, b) = (bare.run_spec(id), table.run_spec(id));
        assert_eq!(
            format!("{:?}", a.axis_values),
            format!("{:?}", b.axis_values)
        );
        assert_eq!(a.noise_scale.to_bits(), b.noise_scale.to_bits());
        assert_eq!(format!("{:?}", a.config), format!("{:?}", b.config));
    }
}

/// A parse error says which TOML shape was expected, never the Rust type that reads it
/// (`#[serde(expecting)]` on every file type).
#[test]
fn parse_errors_name_toml_shapes_not_rust_types() {
    let cases = [
        ("loop = 3\n", "[loop] with hold_s"),
        ("plant = 3\n", "[plant] with mass_kg"),
        ("metrics = 3\n", "[metrics] with t_skip_s"),
        ("[gains]\nlyapunov = 3\n", "k1, k2, kappa3"),
        ("[gains]\ndfl = 3\n", "kp, kv, ka"),
        ("[gains]\nlyapunov_poles = 3\n", "long = [l1, l2]"),
        (
            "[references.r]\nkind = 'circle'\ncenter_m = 3\n",
            "an array of length 2",
        ),
        (
            "[axes]\ndelay_s = 3\n",
            "a list of values, e.g. [0.0, 0.01]",
        ),
        (
            "[axes]\ndelay_s = { values = [true] }\n",
            "a number or a string",
        ),
    ];
    for (tail, shape) in cases {
        let text = format!("{BASE}{tail}");
        let e = Plan::from_toml(&text, "x.toml").unwrap_err().to_string();
        assert!(e.contains(shape), "{tail:?}: {e}");
        for rust in [
            "struct ",
            "enum ",
            "Overrides",
            "NumOrStr",
            "AxisFile",
            "Gains",
            "Params",
        ] {
            assert!(!e.contains(rust), "{tail:?} names a Rust type: {e}");
        }
    }
}
