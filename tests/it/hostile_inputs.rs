//! Hostile but fair input, table-driven through the binary: every case must exit 2 with a
//! message naming the key or flag, never panic, and never write what it refused.

use crate::common;

use common::skidlab;
use std::path::{Path, PathBuf};

/// A small sweep with a two-value grid axis, a one-value grid axis and a random axis: the
/// directory the `summarize` cases point at.
const TINY: &str = "name = 'tiny'\nseed = 3\nhorizon_s = 2.0\nreplicates = 2\n[metrics]\nt_skip_s = 1.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\nhold_s = { values = [0.01] }\nmass_error = { uniform = [-0.1, 0.1] }\n";

const OK: &str = "name = 'ok'\nseed = 1\nhorizon_s = 2.0\n[metrics]\nt_skip_s = 1.0\n";

struct Case {
    what: &'static str,
    args: Vec<String>,
    env: Vec<(&'static str, &'static str)>,
    /// Text the error must contain (the key or flag, and the fix where there is one).
    expect: Vec<&'static str>,
    /// Text it must not contain (internal type names, duplicated hints).
    forbid: Vec<&'static str>,
    /// Paths that must not exist afterwards (nothing written for a refused command).
    absent: Vec<PathBuf>,
}

fn case(what: &'static str, args: &[&str], expect: &[&'static str]) -> Case {
    Case {
        what,
        args: args.iter().map(|s| s.to_string()).collect(),
        env: vec![],
        expect: expect.to_vec(),
        forbid: vec![],
        absent: vec![],
    }
}

/// Write an experiment file `name` into `dir` and return its path as a string.
fn file(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn plan_file(dir: &Path, what: &'static str, body: &str, expect: &[&'static str]) -> Case {
    let f = file(
        dir,
        &format!("{}.toml", what.replace(' ', "_")),
        &format!("seed = 1\n{body}"),
    );
    case(what, &["plan", &f], expect)
}

#[test]
fn every_hostile_input_is_a_clear_usage_error() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // Fixtures: a finished tiny sweep; a directory holding a lookalike part and no manifest; a
    // sweep whose manifest was edited; a sweep split 1 way.
    let tiny = file(d, "tiny.toml", TINY);
    let sweep = d.join("sweep");
    let st = skidlab()
        .args(["run", &tiny, "--quiet", "--out", &s(&sweep)])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let lookalike = d.join("lookalike");
    std::fs::create_dir_all(&lookalike).unwrap();
    std::fs::write(
        lookalike.join("part-s0001of0001-c000000.parquet"),
        b"PAR1 not really",
    )
    .unwrap();
    let edited = d.join("edited");
    assert!(skidlab()
        .args(["run", &tiny, "--quiet", "--out", &s(&edited)])
        .status()
        .unwrap()
        .success());
    let mpath = edited.join("_manifest-s0001of0001.json");
    let m = std::fs::read_to_string(&mpath).unwrap();
    std::fs::write(&mpath, m.replace("\"shard_runs\": 8", "\"shard_runs\": 4")).unwrap();
    let ok = file(d, "ok.toml", OK);
    let nd = |n: &str| s(&d.join(n));

    let mut cases = vec![
        // Experiment names are one safe path component.
        plan_file(d, "name traversal", "name = '../../etc/evil'\n", &["key `name`", "out/<name>"]),
        plan_file(d, "name absolute", "name = '/tmp/evil'\n", &["key `name`"]),
        plan_file(d, "name with space", "name = 'my sweep'\n", &["key `name`"]),
        plan_file(d, "name empty", "name = ''\n", &["key `name`"]),
        plan_file(d, "name dotdot", "name = '..'\n", &["key `name`"]),
        // A log period a Duration cannot hold is a usage error, not a panic.
        case("log every 1e300", &["run", &tiny, "--out", &nd("log1e300"), "--log-every", "1e300"], &["--log-every", "a year"]),
        case("log every inf", &["run", &tiny, "--out", &nd("loginf"), "--log-every", "inf"], &["--log-every"]),
        // A column or a grid value given twice is refused.
        case("by twice", &["summarize", &s(&sweep), "--by", "controller,controller"], &["--by", "`controller` is given twice"]),
        plan_file(d, "grid value twice", "name = 'x'\n[axes]\ndelay_s = { values = [0.0, 0.01, 0.0] }\n", &["axes.delay_s", "listed twice"]),
        case("shard count beyond the runs", &["run", &file(d, "ok.toml", OK), "--out", &s(&d.join("many")), "--shard", "1/18446744073709551615"], &["--shard 1/18446744073709551615", "shards for 2 runs", "at most 2"]),
        plan_file(d, "grid value twice at 12 digits", "name = 'x'\n[axes]\ndelay_s = [0.0, 0.01, 0.010000000000000002]\n", &["axes.delay_s", "(the same as 0.01) is listed twice"]),
        plan_file(d, "minus zero twice", "name = 'x'\n[axes]\nmass_error = [0.0, -0.0]\n", &["axes.mass_error", "listed twice"]),
        plan_file(d, "collapsed linspace", "name = 'x'\n[axes]\nnoise_scale = { linspace = [1.0, 1.0, 3] }\n", &["axes.noise_scale", "comes out of linspace twice"]),
        plan_file(d, "collapsed logspace", "name = 'x'\n[axes]\nnoise_scale = { logspace = [1.0, 1.0000000000001, 3] }\n", &["axes.noise_scale", "comes out of logspace twice"]),
        // Grids stay bounded.
        plan_file(d, "linspace 1e12", "name = 'x'\n[axes]\nnoise_scale = { linspace = [0.0, 1.0, 1000000000000] }\n", &["axes.noise_scale", "at most 1000000"]),
        plan_file(d, "logspace 1e9", "name = 'x'\n[axes]\nd0_m = { logspace = [0.1, 0.3, 1000000000] }\n", &["axes.d0_m", "at most"]),
        plan_file(d, "replicates beyond 2^53", "name = 'x'\nreplicates = 9007199254740993\n", &["replicates", "2^53"]),
        // Delay and hold above the horizon; plan rejects what run rejects.
        plan_file(d, "loop delay 1e9", "name = 'x'\n[loop]\ndelay_s = 1e9\n", &["loop.delay_s", "longer than the horizon"]),
        plan_file(d, "axis delay 1e9", "name = 'x'\n[axes]\ndelay_s = { values = [0.0, 1e9] }\n", &["axes.delay_s", "longer than the horizon"]),
        plan_file(d, "loop hold 1e9", "name = 'x'\n[loop]\nhold_s = 1e9\n", &["loop.hold_s", "longer than the horizon"]),
        // Step counts are bounded.
        plan_file(d, "step 1e-300", "name = 'x'\nstep_s = 1e-300\n", &["step_s", "steps per run", "1e9"]),
        plan_file(d, "horizon 1e300", "name = 'x'\nhorizon_s = 1e300\n", &["step_s", "shorter horizon"]),
        // Axes that write the same parameter, or cannot change a run.
        plan_file(d, "mass twice", "name = 'x'\n[axes]\nmass_error = { values = [0.1] }\nmass_error_kg = { values = [5.0] }\n", &["axes.mass_error_kg", "plant.mass_kg", "axes.mass_error"]),
        plan_file(d, "rolling twice", "name = 'x'\n[axes]\nrolling_friction = { values = [0.05] }\nplant_rolling_friction = { values = [0.1] }\n", &["axes.rolling_friction", "plant.rolling_friction"]),
        plan_file(d, "lateral twice", "name = 'x'\n[axes]\nlateral_friction = { values = [0.5] }\nnominal_lateral_friction = { uniform = [0.4, 0.6] }\n", &["nominal.lateral_friction"]),
        plan_file(d, "plant d0 on full", "name = 'x'\n[axes]\nplant_d0_m = { values = [0.1, 0.2] }\n", &["axes.plant_d0_m", "no effect"]),
        plan_file(d, "torque on reduced", "name = 'x'\nplant_model = 'reduced'\n[axes]\ntorque_limit_nm = { values = [100.0, 150.0] }\n", &["axes.torque_limit_nm", "no effect"]),
        // Messages say what TOML shape was wanted.
        plan_file(d, "loop is a number", "name = 'x'\nloop = 5\n", &["expected a table", "[loop]"]),
        plan_file(d, "axis is a number", "name = 'x'\n[axes]\ndelay_s = 5\n", &["axis table"]),
        plan_file(d, "t_skip beyond horizon", "name = 'x'\nhorizon_s = 2.0\n", &["metrics.t_skip_s"]),
        plan_file(d, "unknown controller", "name = 'x'\ncontrollers = ['pid']\n", &["controllers", "lyapunov"]),
        plan_file(d, "hold below one step", "name = 'x'\n[loop]\nhold_s = 0.001\n", &["loop.hold_s", "use e.g. 0.005 s"]),
        // Flags.
        case("simulate delay 1e9", &["simulate", "--delay", "1e9"], &["--delay", "longer than the horizon"]),
        case("simulate hold 1e9", &["simulate", "--hold", "1e9"], &["--hold"]),
        case("simulate step 1e-300", &["simulate", "--step", "1e-300"], &["--step", "steps per run"]),
        // The default t_skip past a short horizon is said as the flag given.
        case("simulate short horizon", &["simulate", "--horizon", "2"], &["--horizon", "default start (5 s)", "--t-skip below 2"]),
        case("simulate t-skip past horizon", &["simulate", "--horizon", "2", "--t-skip", "3"], &["--t-skip", "[0, horizon_s = 2]"]),
        case("simulate zero horizon", &["simulate", "--horizon", "0"], &["--horizon", "must be a positive number"]),
        case("simulate t-skip negative", &["simulate", "--t-skip", "-1"], &["--t-skip"]),
        case("run threads 100000", &["run", &ok, "--threads", "100000", "--out", &nd("t1")], &["--threads", "is more than", "SKIDLAB_MAX_THREADS"]),
        case("run threads 0", &["run", &ok, "--threads", "0", "--out", &nd("t0")], &["--threads", "at least 1"]),
        case("plan threads 0", &["plan", &ok, "--threads", "0"], &["--threads", "at least 1"]),
        case("plan threads 100000", &["plan", &ok, "--threads", "100000"], &["--threads"]),
        case("bench threads 0", &["bench", "--threads", "0", "--runs", "1", "--sweep-runs", "0"], &["--threads"]),
        case("run chunk-runs 0", &["run", &ok, "--chunk-runs", "0", "--out", &nd("c0")], &["--chunk-runs"]),
        case("run shard 0/2", &["run", &ok, "--shard", "0/2", "--out", &nd("s0")], &["--shard"]),
        case("run shard 3/2", &["run", &ok, "--shard", "3/2", "--out", &nd("s3")], &["--shard"]),
        case("run traces out of range", &["run", &ok, "--traces", "999999", "--out", &nd("tr")], &["--traces", "out of range"]),
        // summarize: only grid axes with two or more values have a boundary.
        case("boundary on controller", &["summarize", &s(&sweep), "--boundary", "controller"], &["--boundary", "delay_s"]),
        case("boundary on failed", &["summarize", &s(&sweep), "--boundary", "failed"], &["--boundary", "use one of: delay_s"]),
        case("boundary on seed", &["summarize", &s(&sweep), "--boundary", "seed"], &["--boundary"]),
        case("boundary on a metric", &["summarize", &s(&sweep), "--boundary", "rms_error"], &["--boundary"]),
        case("boundary on a random axis", &["summarize", &s(&sweep), "--boundary", "mass_error"], &["--boundary", "use one of: delay_s"]),
        case("boundary on a constant", &["summarize", &s(&sweep), "--boundary", "hold_s"], &["--boundary", "two or more values"]),
        case("threshold 2", &["summarize", &s(&sweep), "--threshold", "2"], &["--threshold"]),
        // Output directories that do not fit the command.
        case("another shard count", &["run", &tiny, "--quiet", "--resume", "--shard", "1/2", "--out", &s(&sweep)], &["--shard K/1", "one shard count"]),
        case("lookalike part, no manifest", &["run", &ok, "--quiet", "--out", &s(&lookalike)], &["no manifest accounts for", "part-s0001of0001-c000000.parquet"]),
        case("manifest edited", &["run", &tiny, "--quiet", "--resume", "--out", &s(&edited)], &["`shard_runs`", "is 4", "8"]),
        case("another experiment", &["run", &ok, "--quiet", "--out", &s(&sweep)], &["different experiment"]),
        case("exists without resume", &["run", &tiny, "--quiet", "--out", &s(&sweep)], &["--resume"]),
    ];
    // Validation happens before any output is written.
    let mut c = case(
        "heatmap column unknown",
        &[
            "summarize",
            &s(&sweep),
            "--heatmap",
            "delay_s,nope",
            "--plots",
            &nd("figs1"),
            "--out",
            &nd("table1.txt"),
        ],
        &["--heatmap", "nope"],
    );
    c.absent = vec![d.join("figs1"), d.join("table1.txt")];
    cases.push(c);
    let mut c = case(
        "a bad dpi before anything is written",
        &[
            "summarize",
            &s(&sweep),
            "--out",
            &nd("table3.csv"),
            "--dpi",
            "0",
            "--plots",
            &nd("figs3"),
        ],
        &["--dpi"],
    );
    c.absent = vec![d.join("figs3"), d.join("table3.csv")];
    cases.push(c);
    cases.push(case(
        "log lines too often",
        &["run", &tiny, "--out", &nd("logs"), "--log-every", "1e-9"],
        &["--log-every", "from 0.01"],
    ));
    let a_file = file(d, "a_file.txt", "not a directory");
    cases.push(case(
        "out is a file",
        &["run", &tiny, "--out", &a_file],
        &["--out", "is a file, not a directory"],
    ));
    cases.push(case(
        "too few resamples",
        &[
            "sensitivity",
            &s(&sweep),
            "--given-data",
            "--resamples",
            "1",
        ],
        &["--resamples", "at least 100"],
    ));
    let mut c = case(
        "rms-vs column unknown",
        &[
            "summarize",
            &s(&sweep),
            "--rms-vs",
            "nope",
            "--plots",
            &nd("figs2"),
            "--out",
            &nd("table2.txt"),
        ],
        &["--rms-vs"],
    );
    c.absent = vec![d.join("figs2"), d.join("table2.txt")];
    cases.push(c);
    let mut c = case(
        "max threads from the environment",
        &["plan", &ok, "--threads", "3"],
        &["--threads", "more than 2"],
    );
    c.env = vec![("SKIDLAB_MAX_THREADS", "2")];
    cases.push(c);
    // A bound that is set but not a positive whole number is an error, not ignored.
    for bad in ["abc", "0", "-1", ""] {
        let mut c = case(
            "bad max threads",
            &["plan", &ok, "--threads", "1"],
            &["SKIDLAB_MAX_THREADS", "whole number"],
        );
        c.env = vec![("SKIDLAB_MAX_THREADS", bad)];
        cases.push(c);
    }
    // Past the ceiling a pool's start-up is quadratic in its size: -j 5000
    // once took minutes to start a 4-run sweep.
    let mut c = case(
        "max threads past the ceiling",
        &["run", &ok, "--threads", "5000", "--out", &nd("t5000")],
        &["SKIDLAB_MAX_THREADS", "more than 1024", "square"],
    );
    c.env = vec![("SKIDLAB_MAX_THREADS", "5000")];
    c.absent = vec![d.join("t5000")];
    cases.push(c);
    let mut c = case(
        "no duplicated hint",
        &["simulate", "--hold", "0.001"],
        &["use e.g. 0.005 s"],
    );
    c.forbid = vec!["0.005 or 0.005"];
    cases.push(c);
    // A horizon of no time is refused as itself, not with advice to score from t < 0 (X35).
    let mut c = case(
        "simulate zero horizon, no advice",
        &["simulate", "--horizon", "0"],
        &["--horizon"],
    );
    c.forbid = vec!["--t-skip below 0"];
    cases.push(c);
    // Numbers in a message as the user wrote them, not 300 zeros (E2, E3).
    let mut c = plan_file(
        d,
        "level probability 1e-300",
        "name = 'x'\n[rare_event]\nlevel_probability = 1e-300\n",
        &[
            "rare_event.samples_per_level",
            "level_probability 1e-300 = 1e-297 chains",
        ],
    );
    c.forbid = vec!["0.0000000000"];
    cases.push(c);
    cases.push(plan_file(
        d,
        "three samples per level",
        "name = 'x'\n[rare_event]\nsamples_per_level = 3\n",
        &["3 × level_probability 0.1 = 0.3 chains"],
    ));
    // A search's size is named by its own key, not `replicates` (W6).
    cases.push(plan_file(d, "budget beyond 2^53", "name = 'x'\ncontrollers = ['lyapunov']\n[axes]\nmass_error = { uniform = [-0.3, 0.3] }\n[worst_case]\nbudget_runs = 9007199254740993\n", &["key `worst_case.budget_runs`", "grid points × budget_runs"]));
    for c in &mut cases {
        c.forbid
            .extend(["panicked", "RUST_BACKTRACE", "struct ", "Overrides"]);
    }
    assert!(cases.len() >= 40, "{} cases", cases.len());

    let mut failures = vec![];
    for c in &cases {
        let out = skidlab()
            .args(&c.args)
            .envs(c.env.iter().copied())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let mut why = vec![];
        if out.status.code() != Some(2) {
            why.push(format!("exit {:?}", out.status.code()));
        }
        for e in &c.expect {
            if !err.contains(e) {
                why.push(format!("no `{e}`"));
            }
        }
        for f in &c.forbid {
            if err.contains(f) {
                why.push(format!("contains `{f}`"));
            }
        }
        for p in &c.absent {
            if p.exists() {
                why.push(format!("wrote {}", p.display()));
            }
        }
        if !why.is_empty() {
            failures.push(format!("{}: {} — stderr: {err}", c.what, why.join(", ")));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // Nothing refused touched the existing outputs.
    assert_eq!(
        std::fs::read(lookalike.join("part-s0001of0001-c000000.parquet")).unwrap(),
        b"PAR1 not really"
    );
    assert_eq!(
        skidlab::store::dataset::part_files(&edited).unwrap().len(),
        1
    );
    assert!(skidlab()
        .args(["check", &s(&sweep)])
        .status()
        .unwrap()
        .success());
}

/// An extreme number the user wrote is echoed short in the error that refuses
/// it, from every layer that checks values (the run's loop and metrics, the plant, gains, the
/// command line), never as hundreds of digits.
#[test]
fn extreme_numbers_in_errors_print_short() {
    let t = tempfile::tempdir().unwrap();
    let base = "name = 'n'\nseed = 1\nhorizon_s = 10.0\n";
    let cases: &[(&str, &str)] = &[
        ("horizon_s = -1e308\nname = 'n'\nseed = 1\n", "-1e308"),
        ("[metrics]\ne_fail_m = -5e-324\n", "-5e-324"),
        ("[plant]\nmass_kg = -1e300\n", "-1e300"),
        ("[gains.lyapunov]\nk2 = -1e300\n", "-1e300"),
        ("step_s = -1e300\n", "-1e300"),
        (
            "[axes]\nmass_error = { uniform = [1e300, -1e300] }\n",
            "[1e300, -1e300]",
        ),
        (
            "[axes]\nd0_m = { log_uniform = [1e-300, 5e-324] }\n",
            "[1e-300, 5e-324]",
        ),
    ];
    for (i, (body, shown)) in cases.iter().enumerate() {
        let text = if body.starts_with("horizon_s") {
            body.to_string()
        } else {
            format!("{base}{body}")
        };
        let f = file(t.path(), &format!("e{i}.toml"), &text);
        let o = skidlab().args(["plan", &f]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(&format!("got {shown}")), "{text}: {err}");
        assert!(err.lines().all(|l| l.len() < 300), "{text}: {err}");
    }
    for args in [
        &["simulate", "--noise", "-1e300"][..],
        &["run", "--log-every", "1e300", "--quiet"][..],
    ] {
        let o = skidlab().args(args).current_dir(t.path()).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("got 1e300") || err.contains("got -1e300"),
            "{args:?}: {err}"
        );
        assert!(err.lines().all(|l| l.len() < 300), "{args:?}: {err}");
    }
}

/// (part): extreme numbers print short (shortest round trip, exponent form
/// outside [1e-5, 1e16)), control characters in a name or path never reach the terminal raw,
/// and `_corrupt` being a file is named, with the fix.
#[test]
fn numbers_print_short_controls_are_escaped_and_a_file_named_corrupt_is_explained() {
    let t = tempfile::tempdir().unwrap();
    let f = file(
        t.path(),
        "num.toml",
        "name = 'n'\nseed = 1\nhorizon_s = 10.0\n[axes]\nnoise_scale = { values = [5e-324, 1e-300, 1e15] }\n",
    );
    let o = skidlab().args(["plan", &f]).output().unwrap();
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("5e-324, 1e-300, 1000000000000000"), "{out}");
    assert!(out.lines().all(|l| l.len() < 200), "{out}");
    // A path with an escape sequence (it would clear the screen).
    let odd = t.path().join("a\u{1b}[2Jb");
    std::fs::create_dir(&odd).unwrap();
    let o = skidlab().arg("check").arg(&odd).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        !o.stderr.contains(&0x1b),
        "{:?}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("\\u{1b}[2Jb"));
    // `_corrupt` is a file: the resume that would move a bad part there says so.
    let exp = file(t.path(), "ok.toml", OK);
    let out = t.path().join("out");
    let run = |extra: &[&str]| {
        skidlab()
            .args(["run", &exp, "--quiet", "--out", out.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(run(&[]).status.success());
    let part = skidlab::store::dataset::part_files(&out).unwrap()[0].clone();
    std::fs::write(&part, b"not parquet").unwrap();
    std::fs::write(out.join("_corrupt"), b"").unwrap();
    let o = run(&["--resume"]);
    assert_ne!(o.status.code(), Some(0));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        msg.contains("_corrupt exists but is not a directory")
            && msg.contains("rename or remove it"),
        "{msg}"
    );
}

/// An argument that is not UTF-8 (a file name from another locale) is an ordinary usage error
/// naming it, not a panic at start-up (exit 101).
#[test]
fn a_non_utf8_argument_is_a_usage_error_not_a_panic() {
    use std::os::unix::ffi::OsStrExt;
    let bad = std::ffi::OsStr::from_bytes(b"exp\xff.toml");
    for args in [vec!["plan".as_ref(), bad], vec!["check".as_ref(), bad]] {
        let o = skidlab().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", common::text(&o));
        assert!(
            !common::text(&o).contains("panicked"),
            "{}",
            common::text(&o)
        );
    }
}

/// Commands that `summarize` and `run` print for pasting quote their paths: a directory named
/// `w c;touch PWNED` stays one argument (the command used to run the injected `touch`).
#[test]
fn printed_commands_quote_their_paths() {
    let t = tempfile::tempdir().unwrap();
    let f = file(
        t.path(),
        "wc.toml",
        "name = 'wc'\nseed = 3\nhorizon_s = 3.0\ncontrollers = ['lyapunov']\n[metrics]\nt_skip_s = 1.0\n[axes]\nmass_error = { uniform = [-0.3, 0.3] }\n[worst_case]\nbudget_runs = 8\n",
    );
    let dir = t.path().join("w c;touch PWNED");
    let o = skidlab()
        .args(["run", &f, "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::text(&o));
    let quoted = format!("'{}'", dir.display());
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("skidlab summarize {quoted}")));
    let o = skidlab().arg("summarize").arg(&dir).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("skidlab replay "))
        .unwrap();
    assert!(
        line.starts_with(&format!("skidlab replay {quoted} ")),
        "{line}"
    );
    // Pasted into a shell, it names the directory and runs nothing else.
    let cmd = line
        .split("  #")
        .next()
        .unwrap()
        .replace("skidlab replay", "printf '%s\\n'");
    let sh = std::process::Command::new("sh")
        .arg("-c")
        .arg(&cmd)
        .current_dir(t.path())
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&sh.stdout).lines().next(),
        Some(dir.to_str().unwrap())
    );
    assert!(!t.path().join("PWNED").exists());
}

/// A long explicit list is checked for repeats in one pass: 10⁵ values plan at once (the
/// pairwise check took 3.3 s at 10⁵ values and over a minute at 10⁶).
#[test]
fn a_long_value_list_plans_at_once() {
    let t = tempfile::tempdir().unwrap();
    let values: Vec<String> = (0..100_000).map(|i| format!("{}.5", i)).collect();
    let f = file(
        t.path(),
        "long.toml",
        &format!(
            "name = 'long'\nseed = 1\n[axes]\nmass_error_kg = [{}]\n",
            values.join(", ")
        ),
    );
    let o = skidlab()
        .args(["plan", &f, "--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["total_runs"], 200_000);
}
