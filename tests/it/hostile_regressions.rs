//! Cases of the last hostile pass (`tests/hostile/verdicts.md`) that no other file tests: each
//! fails on the build the pass was made on.

use crate::common::{ok, skidlab, text};
use std::path::{Path, PathBuf};
use std::process::Output;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

fn sk(args: &[&str]) -> Output {
    skidlab().args(args).output().unwrap()
}

const TINY: &str = "name='t'\nseed=3\nhorizon_s=2.0\nreplicates=2\n[metrics]\nt_skip_s=1.0\n[axes]\ndelay_s={values=[0.0,0.01]}\n";

fn tiny(root: &Path) -> PathBuf {
    run_exp(root, "d", TINY)
}

/// Run the experiment `toml` (written as `root/<name>.toml`) into `root/<name>`.
fn run_exp(root: &Path, name: &str, toml: &str) -> PathBuf {
    let f = file(root, &format!("{name}.toml"), toml);
    let d = root.join(name);
    ok(sk(&["run", s(&f), "-q", "--out", s(&d)]));
    d
}

/// P4, P5: a copy of a part under another name, notes and a folder in `runs/` are named by
/// `check` (exit 1) and warned of by `summarize`: `DIR/runs` readers would take them as rows.
#[test]
fn stray_files_in_runs_are_named() {
    let t = tempfile::tempdir().unwrap();
    let d = tiny(t.path());
    let runs = d.join("runs");
    std::fs::copy(
        runs.join("part-s0001of0001-c000000.parquet"),
        runs.join("copy.parquet"),
    )
    .unwrap();
    std::fs::write(runs.join("notes.txt"), "hi").unwrap();
    std::fs::create_dir(runs.join("subdir")).unwrap();
    let c = sk(&["check", s(&d)]);
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    for name in ["copy.parquet", "notes.txt", "subdir"] {
        assert!(
            text(&c)
                .lines()
                .any(|l| l.contains(name) && l.contains("move it out of runs/")),
            "{name}: {}",
            text(&c)
        );
    }
    let j = sk(&["check", s(&d), "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["stray_files"].as_array().unwrap().len(), 3, "{v}");
    assert_eq!(v["complete"], false);
    let sm = ok(sk(&["summarize", s(&d)]));
    assert!(text(&sm).contains("warning: ") && text(&sm).contains("copy.parquet"));
    for name in ["copy.parquet", "notes.txt"] {
        std::fs::remove_file(runs.join(name)).unwrap();
    }
    std::fs::remove_dir(runs.join("subdir")).unwrap();
    ok(sk(&["check", s(&d)]));
}

/// C2: a cell with no run on one side of `compare` has no failure rate there (null, "-"), not
/// 0 %: a killed sweep's missing cells were printed as "failed A 0.0%".
#[test]
fn compare_gives_no_rate_to_a_side_without_runs() {
    let t = tempfile::tempdir().unwrap();
    let f = file(
        t.path(),
        "c.toml",
        "name='c'\nseed=3\nhorizon_s=2.0\nreplicates=4\n[metrics]\nt_skip_s=1.0\n[axes]\ndelay_s={values=[0.0,0.01]}\n",
    );
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    ok(sk(&[
        "run",
        s(&f),
        "-q",
        "--chunk-runs",
        "4",
        "--out",
        s(&b),
    ]));
    ok(sk(&[
        "run",
        s(&f),
        "-q",
        "--chunk-runs",
        "4",
        "--out",
        s(&a),
    ]));
    // A keeps only its first two chunks: delay 0's runs (ids 0..8; delay 0.01 has 8..16).
    for c in [2, 3] {
        std::fs::remove_file(a.join(format!("runs/part-s0001of0001-c00000{c}.parquet"))).unwrap();
    }
    let o = ok(sk(&["compare", s(&a), s(&b), "--format", "json"]));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cells = v["cells"].as_array().unwrap();
    let empty: Vec<&serde_json::Value> = cells.iter().filter(|c| c["runs_a"] == 0).collect();
    assert!(!empty.is_empty(), "{v}");
    for c in &empty {
        assert!(c["failure_rate_a"].is_null(), "{c}");
        assert!(c["failure_rate_b"].is_number(), "{c}");
    }
    for c in cells.iter().filter(|c| c["runs_a"] != 0) {
        assert!(c["failure_rate_a"].is_number(), "{c}");
    }
}

/// S7: a confidence level is labelled as given, never rounded to "100%".
#[test]
fn a_confidence_near_one_is_labelled_as_given() {
    let t = tempfile::tempdir().unwrap();
    let d = tiny(t.path());
    let o = ok(sk(&["summarize", s(&d), "--confidence", "0.999999999"]));
    assert!(text(&o).contains("99.9999999% CI"), "{}", text(&o));
    assert!(!text(&o).contains("100% CI"), "{}", text(&o));
}

/// X8: flags that shape a sweep's tables are refused on a search's directory (they were
/// ignored silently).
#[test]
fn sweep_only_flags_are_refused_for_a_search() {
    let t = tempfile::tempdir().unwrap();
    let d = run_exp(
        t.path(),
        "w",
        "name = 'wa'\nseed = 3\nhorizon_s = 4.0\ncontrollers = ['lyapunov']\n[metrics]\nt_skip_s = 1.0\n[axes]\nmass_error = { uniform = [-0.3, 0.3] }\n[worst_case]\nbudget_runs = 12\n",
    );
    for flags in [
        &["--by", "controller"][..],
        &["--boundary", "delay_s"],
        &["--heatmap", "a,b"],
    ] {
        let mut args = vec!["summarize", s(&d)];
        args.extend_from_slice(flags);
        let o = sk(&args);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", text(&o));
        assert!(text(&o).contains(flags[0]), "{flags:?}: {}", text(&o));
    }
}

/// Y4: an adaptive sweep's `summarize --format csv` is one table with one header, every row
/// as wide as it (it was three titled tables in one stream).
#[test]
fn an_adaptive_sweeps_csv_is_one_table() {
    let t = tempfile::tempdir().unwrap();
    let d = run_exp(
        t.path(),
        "ad",
        "name='ad'\nseed=3\nhorizon_s=2.0\n[metrics]\nt_skip_s=1.0\n[axes]\ndelay_s={values=[0.0,0.05]}\n[adaptive]\nround_replicates=8\nmax_replicates=16\ndecide = { threshold = 0.05, confidence = 0.95 }\n",
    );
    let o = ok(sk(&["summarize", s(&d), "--format", "csv"]));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines.len() >= 3, "{out}");
    let width = lines[0].split(',').count();
    assert!(lines[0].starts_with("controller,"), "{out}");
    for l in &lines {
        assert!(!l.is_empty(), "a blank line: {out}");
        assert_eq!(l.split(',').count(), width, "{l}");
    }
}

/// P11: `replay` of a manifest whose experiment text was edited names the manifest and the
/// parse error (it said only "missing field `seed`").
#[test]
fn replay_of_an_edited_manifest_names_it() {
    let t = tempfile::tempdir().unwrap();
    let d = tiny(t.path());
    let mp = d.join("_manifest-s0001of0001.json");
    let mut m: serde_json::Value = serde_json::from_slice(&std::fs::read(&mp).unwrap()).unwrap();
    m["experiment_toml"] = "name = \"x\"".into();
    std::fs::write(&mp, serde_json::to_vec(&m).unwrap()).unwrap();
    let o = sk(&["replay", s(&d), "1"]);
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("_manifest-s0001of0001.json") && text(&o).contains("no longer parses"),
        "{}",
        text(&o)
    );
}

/// S18: `sensitivity --plots DIR/runs` is refused before any table is printed, naming the
/// directory given (it printed the table, then named `DIR/runs/x`, a path never given).
#[test]
fn sensitivity_plots_inside_a_sweep_are_refused_first_naming_the_directory() {
    let t = tempfile::tempdir().unwrap();
    let d = run_exp(
        t.path(),
        "se",
        "name='se'\nseed=1\nhorizon_s=2.0\n[metrics]\nt_skip_s=1.0\n[axes]\nmass_error={uniform=[-0.2,0.2]}\nd0_m={uniform=[0.1,0.3]}\n[sensitivity]\nbase_samples=4\n",
    );
    let runs = d.join("runs");
    let o = sk(&["sensitivity", s(&d), "--plots", s(&runs)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(o.stdout.is_empty(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("--plots: {}:", runs.display())),
        "{err}"
    );
    assert!(!err.contains("runs/x"), "{err}");
    assert_eq!(
        std::fs::read_dir(&runs).unwrap().count(),
        1,
        "only the part"
    );
}
