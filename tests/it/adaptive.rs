//! Adaptive sweeps as a user runs them: rows that depend only on the experiment (not on
//! threads, chunking, sharding, or a kill -9 and `--resume`), paired seeds, round-by-round
//! sharded runs equal to a local run, and summaries that count each cell over its rounds.

use crate::common;
use common::{rows, skidlab, spawn, text};
use skidlab::store::dataset::{read_rows, Cell};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Both laws along a delay axis at the paper's noise, short runs: DFL's failure rate crosses
/// 20 % inside the range, so the search refines.
const EXP: &str = r#"
name = "adapt"
seed = 7
horizon_s = 10.0
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[axes]
delay_s = { values = [0.0, 0.02, 0.04, 0.06, 0.08] }
[adaptive]
round_replicates = 16
max_replicates = 256
decide = { threshold = 0.2, confidence = 0.9 }
refine = { axis = "delay_s", tolerance = 0.005 }
"#;

fn setup() -> (tempfile::TempDir, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("adapt.toml");
    std::fs::write(&f, EXP).unwrap();
    (t, f)
}

fn run(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let o = skidlab()
        .args(["run", file.to_str().unwrap(), "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    o
}

fn col(dir: &Path, name: &str) -> Vec<Cell> {
    let (names, rows) = read_rows(&[dir.to_path_buf()]).unwrap();
    let i = names.iter().position(|n| n == name).unwrap();
    rows.into_iter().map(|r| r[i].clone()).collect()
}

fn u(c: &Cell) -> u64 {
    match c {
        Cell::U64(v) => *v,
        o => panic!("not a u64: {o:?}"),
    }
}

#[test]
fn rows_do_not_depend_on_threads_or_chunking() {
    let (t, f) = setup();
    let a = t.path().join("a");
    let b = t.path().join("b");
    let o = run(&f, &a, &["-j", "1"]);
    assert!(text(&o).contains("adaptive sweep complete"), "{}", text(&o));
    run(&f, &b, &["-j", "2", "--chunk-runs", "7"]);
    let (ra, rb) = (rows(&a), rows(&b));
    assert!(ra.len() > 300, "{} rows", ra.len());
    assert!(ra == rb, "rows differ between -j1 and -j2 --chunk-runs 7");
    // More than one round ran, and the search added points between the coarse values.
    let rounds: BTreeSet<u64> = col(&a, "round").iter().map(u).collect();
    assert!(rounds.len() > 3, "{rounds:?}");
    let delays: BTreeSet<String> = col(&a, "delay_s")
        .iter()
        .map(|c| format!("{c:?}"))
        .collect();
    assert!(delays.len() > 4, "no refined points: {delays:?}");
    let st: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("_adaptive.json")).unwrap()).unwrap();
    assert_eq!(st["status"], "complete");
    assert_eq!(st["planned_runs"].as_u64().unwrap(), ra.len() as u64);
    // Each round's manifest records its plan and the settings.
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("_manifest-r0001-s0001of0001.json")).unwrap())
            .unwrap();
    assert_eq!(m["round"]["round"], 1);
    assert!(!m["round"]["cells"].as_array().unwrap().is_empty());
    assert_eq!(m["adaptive"]["max_replicates"], 256);
    assert_eq!(m["schema_version"], skidlab::exec::record::SCHEMA_VERSION);
}

#[test]
fn a_sample_has_one_seed_for_both_laws_and_run_ids_are_unique() {
    let (t, f) = setup();
    let a = t.path().join("a");
    run(&f, &a, &[]);
    let (ids, seeds, g, rep) = (
        col(&a, "run_id"),
        col(&a, "seed"),
        col(&a, "grid_index"),
        col(&a, "replicate"),
    );
    let unique: BTreeSet<u64> = ids.iter().map(u).collect();
    assert_eq!(unique.len(), ids.len(), "a run id appears twice");
    let mut by_sample: BTreeMap<(u64, u64), BTreeSet<u64>> = BTreeMap::new();
    for i in 0..ids.len() {
        by_sample
            .entry((u(&g[i]), u(&rep[i])))
            .or_default()
            .insert(u(&seeds[i]));
    }
    assert!(by_sample.values().all(|s| s.len() == 1), "unpaired seeds");
    // Both laws ran some samples (the coarse grid), so pairing was exercised.
    let ctl = col(&a, "controller");
    let paired = (0..ids.len())
        .filter(|&i| ctl[i] == Cell::Str("lyapunov".into()))
        .filter(|&i| {
            (0..ids.len())
                .any(|j| ctl[j] == Cell::Str("dfl".into()) && g[j] == g[i] && rep[j] == rep[i])
        })
        .count();
    assert!(paired >= 64, "{paired} paired samples");
}

/// `run f --out part` on one thread in chunks of 8, returned once a part of round 2 exists
/// (rounds 0 and 1 on disk, round 2 in flight), or after a minute.
fn spawn_until_round_2(f: &Path, part: &Path) -> std::process::Child {
    let child = spawn(&[
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "-j",
        "1",
        "--chunk-runs",
        "8",
        "--out",
        part.to_str().unwrap(),
    ]);
    let t0 = Instant::now();
    let in_round_2 = || {
        skidlab::store::dataset::part_files(part)
            .unwrap_or_default()
            .iter()
            .any(|p| p.to_string_lossy().contains("part-r0002"))
    };
    while !in_round_2() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child
}

#[test]
fn kill_9_mid_sweep_then_resume_equals_an_uninterrupted_run() {
    let (t, f) = setup();
    let full = t.path().join("full");
    run(&f, &full, &["--chunk-runs", "8"]);
    let part = t.path().join("part");
    // Kill once a part of round 2 exists: rounds 0 and 1 are on disk, round 2 is in flight.
    let mut child = spawn_until_round_2(&f, &part);
    child.kill().unwrap();
    let status = child.wait().unwrap();
    if !status.success() {
        // Refused without --resume (exit 2, naming it), finished with it.
        let o = skidlab()
            .args(["run", f.to_str().unwrap(), "--quiet", "--out"])
            .arg(&part)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("--resume"), "{}", text(&o));
        run(&f, &part, &["--resume"]);
    }
    assert!(
        rows(&full) == rows(&part),
        "resumed rows differ from the uninterrupted run"
    );
    let st = |d: &Path| std::fs::read_to_string(d.join("_adaptive.json")).unwrap();
    assert_eq!(st(&full), st(&part));
}

/// Ctrl-C after some rounds: the message says how many rounds finished and where the stopped
/// one stood (it said "stopped during start-up, before any run" after many
/// rounds), exit 130, and `--resume` finishes with the rows of an uninterrupted run.
#[test]
fn sigint_between_rounds_says_what_finished() {
    let (t, f) = setup();
    let part = t.path().join("part");
    let child = spawn_until_round_2(&f, &part);
    let _ = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().unwrap();
    if out.status.success() {
        return; // finished before the signal arrived
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("stopped after 2 round(s) run now")
            || err.contains("stopped after 3 round(s) run now"),
        "{err}"
    );
    assert!(!err.contains("before any run"), "{err}");
    assert!(err.contains("--resume"), "{err}");
    run(&f, &part, &["--resume"]);
    let full = t.path().join("full");
    run(&f, &full, &["--chunk-runs", "8"]);
    assert!(rows(&full) == rows(&part));
}

#[test]
fn rounds_run_shard_by_shard_equal_a_local_run() {
    let (t, f) = setup();
    let local = t.path().join("local");
    run(&f, &local, &[]);
    let split = t.path().join("split");
    // What a scheduler does: plan, run each round's shards as separate processes, repeat.
    for _ in 0..100 {
        let o = run(&f, &split, &["--plan-next"]);
        let line = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if line.starts_with("done") {
            break;
        }
        let round = line
            .strip_prefix("round=")
            .and_then(|r| r.split_whitespace().next())
            .unwrap_or_else(|| panic!("unexpected plan line {line:?}"))
            .to_string();
        for k in ["2/3", "1/3", "3/3"] {
            run(&f, &split, &["--round", &round, "--shard", k, "-j", "1"]);
        }
    }
    assert!(rows(&local) == rows(&split), "sharded rounds differ");
    let st = |d: &Path| std::fs::read_to_string(d.join("_adaptive.json")).unwrap();
    assert_eq!(st(&local), st(&split));
    let o = skidlab().arg("check").arg(&split).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // A round whose predecessor is unfinished cannot run: the error names it.
    let o = skidlab()
        .args(["run", f.to_str().unwrap(), "--quiet", "--out"])
        .arg(t.path().join("fresh"))
        .args(["--round", "1", "--shard", "1/2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("round 0 is not complete"), "{}", text(&o));
    // A round past the end of a finished search says the search is done (it said "round 5 is
    // not complete (it has not started)", X23).
    let o = skidlab()
        .args(["run", f.to_str().unwrap(), "--quiet", "--out"])
        .arg(&split)
        .args(["--round", "99"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("the adaptive search is done after")
            && text(&o).contains("there is no round 99")
            && !text(&o).contains("not complete"),
        "{}",
        text(&o)
    );
}

#[test]
fn summarize_counts_each_cell_over_its_rounds_and_shows_its_decision() {
    let (t, f) = setup();
    let a = t.path().join("a");
    run(&f, &a, &[]);
    let o = skidlab()
        .args(["summarize", "--format", "json"])
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cells = v["adaptive"]["cells"].as_array().unwrap();
    // Runs per (controller, delay) counted from the rows themselves.
    let (names, rows) = read_rows(std::slice::from_ref(&a)).unwrap();
    let (ci, di) = (
        names.iter().position(|n| n == "controller").unwrap(),
        names.iter().position(|n| n == "delay_s").unwrap(),
    );
    let mut counted: BTreeMap<(String, u64), u64> = BTreeMap::new();
    for r in &rows {
        let (Cell::Str(c), Cell::F64(d)) = (&r[ci], &r[di]) else {
            panic!("types")
        };
        *counted.entry((c.clone(), d.to_bits())).or_default() += 1;
    }
    assert_eq!(cells.len(), counted.len());
    let mut counts = BTreeSet::new();
    for c in cells {
        let key = (
            c["controller"].as_str().unwrap().to_string(),
            c["delay_s"].as_f64().unwrap().to_bits(),
        );
        let runs = c["runs"].as_u64().unwrap();
        assert_eq!(counted[&key], runs, "{key:?}");
        counts.insert(runs);
        let d = c["decision"].as_str().unwrap();
        assert!(["below", "above", "undecided"].contains(&d), "{d}");
        // Fixed keys: fractions, the interval around the rate, at the experiment's level.
        let (lo, hi) = (
            c["anytime_lo"].as_f64().unwrap(),
            c["anytime_hi"].as_f64().unwrap(),
        );
        let p = c["failure_rate"].as_f64().unwrap();
        assert!(0.0 <= lo && lo <= p && p <= hi && hi <= 1.0, "{c}");
        assert_eq!(c["confidence"], 0.9);
    }
    assert!(counts.len() >= 3, "cells should differ in runs: {counts:?}");
    // The grouped table counts the same runs (it pools rounds by cell).
    let groups = v["groups"].as_array().unwrap();
    let total: u64 = groups.iter().map(|g| g["runs"].as_u64().unwrap()).sum();
    assert_eq!(total, rows.len() as u64);
    // …and prints, for each cell, the anytime-valid interval that decided it (it printed a
    // fixed-n Wilson interval beside it), labelled so.
    assert_eq!(v["failure_rate_interval"], "anytime");
    for c in cells {
        let g = groups
            .iter()
            .find(|g| g["controller"] == c["controller"] && g["delay_s"] == c["delay_s"])
            .unwrap();
        assert_eq!(
            (&g["failure_rate_lo"], &g["failure_rate_hi"]),
            (&c["anytime_lo"], &c["anytime_hi"]),
            "{g} vs {c}"
        );
    }
    let o = skidlab().arg("summarize").arg(&a).output().unwrap();
    assert!(
        text(&o).contains("failed (%, 90% anytime-valid CI)"),
        "{}",
        text(&o)
    );
    let b = v["adaptive"]["boundaries"].as_array().unwrap();
    assert!(!b.is_empty());
    // Fixed keys, numbers for the ends (not the table's headers, which name the threshold).
    let kinds = [
        "bracket",
        "all_below",
        "all_above",
        "no_decision",
        "running",
    ];
    for x in b {
        assert!(kinds.contains(&x["kind"].as_str().unwrap()), "{x}");
        assert_eq!(x["threshold"], 0.2, "{x}");
        assert_eq!(x["axis"], "delay_s", "{x}");
        if x["kind"] == "bracket" {
            assert!(x["below"].is_f64() && x["above"].is_f64() && x["rising"].is_boolean());
        }
    }
}

#[test]
fn adaptive_flags_and_keys_are_checked() {
    let t = tempfile::tempdir().unwrap();
    let plain = t.path().join("plain.toml");
    std::fs::write(
        &plain,
        "name='p'\nseed=1\nhorizon_s=2.0\n[metrics]\nt_skip_s=1.0\n",
    )
    .unwrap();
    let o = skidlab()
        .args(["run", plain.to_str().unwrap(), "--round", "0", "--out"])
        .arg(t.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[adaptive]"), "{}", text(&o));
    for (bad, key) in [
        (
            EXP.replace("axis = \"delay_s\"", "axis = \"hold_s\""),
            "adaptive.refine.axis",
        ),
        (
            EXP.replace("max_replicates = 256", "max_replicates = 8"),
            "adaptive.max_replicates",
        ),
        (
            EXP.replace(
                "decide = { threshold = 0.2, confidence = 0.9 }",
                "halfwidth = 0.05",
            ),
            "adaptive.refine",
        ),
        (
            EXP.replace("threshold = 0.2", "threshold = 1.5"),
            "adaptive.decide.threshold",
        ),
        (
            EXP.replace("seed = 7", "seed = 7\nreplicates = 3"),
            "replicates",
        ),
    ] {
        let f = t.path().join("bad.toml");
        std::fs::write(&f, &bad).unwrap();
        let o = skidlab()
            .args(["plan", f.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(key), "{key}: {}", text(&o));
        assert!(text(&o).contains("bad.toml"), "{}", text(&o));
    }
}

/// The adaptive sweep run off a terminal with start and end lines only: (its temporary
/// directory, the output directory, the finished process).
fn logged_run() -> (tempfile::TempDir, PathBuf, std::process::Output) {
    let (t, f) = setup();
    let out = t.path().join("out");
    let o = skidlab()
        .args(["run", f.to_str().unwrap(), "--log-every", "0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    (t, out, o)
}

/// Off a terminal, an adaptive sweep logs each round's start and finish once, and no empty
/// "finished: 0/0 runs" line when the search is decided; its stdout has one line per round.
#[test]
fn each_round_is_logged_once_and_nothing_after_the_search_is_decided() {
    let (_t, _out, o) = logged_run();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    let rounds = stdout.lines().filter(|l| l.starts_with("round ")).count();
    let starts = stderr.lines().filter(|l| l.contains(" start: ")).count();
    let finished = stderr
        .lines()
        .filter(|l| l.contains(" finished (round "))
        .count();
    assert!(rounds >= 2, "{stdout}");
    assert_eq!(starts, rounds, "{stderr}");
    assert_eq!(finished, rounds, "{stderr}");
    assert!(!stderr.contains("finished: 0/0"), "{stderr}");
}

/// After round 0 only, the sweep is not complete: `check` says where the
/// search stands and exits 3, its JSON says `"complete": false` with the next round, and
/// `report` marks its tables and figures provisional. Finished, `check` passes and says done.
#[test]
fn an_unfinished_adaptive_sweep_is_not_reported_complete() {
    let (t, f) = setup();
    let a = t.path().join("a");
    run(&f, &a, &["--round", "0"]);
    let o = skidlab().arg("check").arg(&a).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(
        text(&o).contains("adaptive search not finished: 1 rounds complete, round 1 to run next"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("complete: every run"), "{}", text(&o));
    let o = skidlab()
        .args(["check", "--format", "json"])
        .arg(&a)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["complete"], false);
    assert_eq!(v["adaptive"]["done"], false);
    assert_eq!(v["adaptive"]["next_round"]["round"], 1);
    assert!(v["adaptive"]["open_cells"].as_u64().unwrap() > 0);
    let html = t.path().join("r.html");
    let o = skidlab()
        .args(["report", "--no-timestamp", "--out"])
        .arg(&html)
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let h = std::fs::read_to_string(&html).unwrap();
    for heading in ["Summary", "Robustness boundaries", "Figures"] {
        assert!(
            h.contains(&format!("<h2>{heading} <span class=\"provisional\">")),
            "{heading} not marked"
        );
    }
    assert!(h.contains("adaptive search not finished"));
    run(&f, &a, &["--resume"]);
    let o = skidlab().args(["check"]).arg(&a).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("adaptive search done after"),
        "{}",
        text(&o)
    );
    let o = skidlab()
        .args(["report", "--no-timestamp", "--out"])
        .arg(&html)
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(!std::fs::read_to_string(&html)
        .unwrap()
        .contains("<span class=\"provisional\">"));
}

/// Off a terminal, each round's start line names the round, its cells and runs, how many of
/// the cells seen so far are decided and the most runs the search can still take; its end
/// line names the round.
#[test]
fn adaptive_log_lines_say_where_the_search_stands() {
    let (_t, out, o) = logged_run();
    let err = String::from_utf8_lossy(&o.stderr);
    let starts: Vec<&str> = err.lines().filter(|l| l.contains(" start: ")).collect();
    let ends: Vec<&str> = err
        .lines()
        .filter(|l| l.contains(" finished (round "))
        .collect();
    assert!(starts.len() >= 2 && starts.len() == ends.len(), "{err}");
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("_adaptive.json")).unwrap())
            .unwrap();
    let mut remaining = u64::MAX;
    for (k, line) in starts.iter().enumerate() {
        let r = &state["rounds"][k];
        let want = format!(
            "round {k}: {} cells, {} runs; ",
            r["cells"].as_u64().unwrap(),
            r["runs"].as_u64().unwrap()
        );
        assert!(line.contains(&want), "{line}\nwanted {want}");
        assert!(
            line.contains("cells seen so far decided") && line.contains("at most"),
            "{line}"
        );
        if k == 0 {
            assert!(
                line.contains("; 0 of "),
                "nothing is decided before round 0: {line}"
            );
        }
        // The worst case left never grows.
        let at_most: u64 = line
            .split("at most ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(at_most <= remaining, "{line}");
        remaining = at_most;
        assert!(
            ends[k].contains(&format!("finished (round {k}): ")),
            "{}",
            ends[k]
        );
    }
}

/// The failure figure of an adaptive sweep draws the intervals its decisions were made with
/// (the confidence sequence at the experiment's level), and says so; the table's boundary
/// bracket is the figure's.
#[test]
fn the_failure_figure_draws_the_decisions_anytime_intervals() {
    let (t, f) = setup();
    let a = t.path().join("a");
    run(&f, &a, &[]);
    let plots = t.path().join("plots");
    let o = skidlab()
        .arg("summarize")
        .arg(&a)
        .arg("--plots")
        .arg(&plots)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let svg = std::fs::read_to_string(plots.join("failure_vs_delay_s.svg")).unwrap();
    assert!(svg.contains("90 % anytime-valid"), "legend: {svg}");
    assert!(
        !svg.contains("95 % interval"),
        "a fixed-n Wilson band is drawn"
    );
    // The search's threshold and brackets, as its table prints them: DFL's two brackets (one
    // legend entry), none for Lyapunov, whose last value stays undecided.
    let o = skidlab()
        .args(["summarize", "--format", "json"])
        .arg(&a)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let brackets: Vec<&str> = v["adaptive"]["boundaries"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|b| b["kind"] == "bracket")
        .map(|b| b["controller"].as_str().unwrap())
        .collect();
    assert!(svg.contains("threshold 20 %"), "the search's threshold");
    for law in ["dfl", "lyapunov"] {
        let drawn = svg.matches(&format!("{law} boundary")).count();
        let found = brackets.contains(&law) as usize;
        assert_eq!(drawn, found, "{law}: brackets {brackets:?}");
    }
}
