//! Overnight and cluster runs, as their user meets them: progress lines a log can hold, a bar
//! whose rate and ETA are this process's on resume, and `check` reporting a sweep in progress
//! (also as JSON).

use crate::common;

use common::{skidlab, text};
use std::path::{Path, PathBuf};

const SLOW: &str = "name = 'night'\nseed = 5\nhorizon_s = 10.0\nreplicates = 200\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 2.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n";

fn exp(dir: &Path) -> PathBuf {
    let p = dir.join("night.toml");
    std::fs::write(&p, SLOW).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `2026-12-13T16:26:23Z` at the start of the line.
fn starts_with_rfc3339(line: &str) -> bool {
    let b = line.as_bytes();
    b.len() > 20
        && b[4] == b'-'
        && b[7] == b'-'
        && b[10] == b'T'
        && b[13] == b':'
        && b[16] == b':'
        && b[19] == b'Z'
        && [0, 1, 2, 3, 5, 6, 8, 9, 11, 12, 14, 15, 17, 18]
            .iter()
            .all(|&i| b[i].is_ascii_digit())
}

/// Failures per controller over every row of a sweep directory.
fn failures(dir: &Path) -> Vec<(String, u64)> {
    let (names, rows) = skidlab::store::dataset::read_rows(&[dir.to_path_buf()]).unwrap();
    let (c, f) = (
        names.iter().position(|n| n == "controller").unwrap(),
        names.iter().position(|n| n == "failed").unwrap(),
    );
    let mut out: Vec<(String, u64)> = vec![("lyapunov".into(), 0), ("dfl".into(), 0)];
    for r in rows {
        if let (
            skidlab::store::dataset::Cell::Str(name),
            skidlab::store::dataset::Cell::Bool(true),
        ) = (&r[c], &r[f])
        {
            out.iter_mut().find(|(n, _)| n == name).unwrap().1 += 1;
        }
    }
    out
}

#[test]
fn off_a_terminal_run_prints_timestamped_progress_lines() {
    let t = tempfile::tempdir().unwrap();
    let e = exp(t.path());
    let dir = t.path().join("out");
    let o = skidlab()
        .args([
            "run",
            s(&e),
            "--threads",
            "1",
            "--chunk-runs",
            "100",
            "--log-every",
            "0.05",
            "--out",
            s(&dir),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert!(
        lines.iter().all(|l| starts_with_rfc3339(l)),
        "every line is timestamped:\n{err}"
    );
    let start = lines[0];
    for field in [
        "start:",
        "800 runs in this shard",
        "0 already done",
        "1 thread(s)",
        "estimate",
    ] {
        assert!(start.contains(field), "start line lacks {field}: {start}");
    }
    let progress: Vec<&&str> = lines.iter().filter(|l| l.contains(" progress: ")).collect();
    assert!(!progress.is_empty(), "no periodic line:\n{err}");
    for l in progress.iter().chain(
        lines
            .iter()
            .filter(|l| l.contains(" finished: "))
            .collect::<Vec<_>>()
            .iter(),
    ) {
        for field in [
            "/800 runs (",
            "%)",
            "runs/s",
            "ETA",
            "failed: lyapunov",
            ", dfl ",
            "elapsed",
        ] {
            assert!(l.contains(field), "a line lacks {field}: {l}");
        }
    }
    let last = lines.last().unwrap();
    let f = failures(&dir);
    assert!(last.contains(" finished: 800/800 runs (100.0%)"), "{last}");
    assert!(
        last.contains(&format!("failed: lyapunov {}, dfl {}", f[0].1, f[1].1)),
        "{last} vs {f:?}"
    );
    // Parts every 100 runs are more frequent than the 0.05 s lines here? Either way, a line per
    // part appears only when parts are rarer than the periodic lines; with --log-every 0 they
    // are the only lines besides the first and the last.
    let o = skidlab()
        .args([
            "run",
            s(&e),
            "--threads",
            "1",
            "--chunk-runs",
            "400",
            "--log-every",
            "0",
            "--out",
            s(&t.path().join("b")),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains(" progress: "), "{err}");
    assert_eq!(
        err.matches(" part ").count(),
        2,
        "one line per part:\n{err}"
    );
    // --quiet: nothing.
    let o = skidlab()
        .args([
            "run",
            s(&e),
            "--quiet",
            "--log-every",
            "0.01",
            "--out",
            s(&t.path().join("c")),
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(String::from_utf8_lossy(&o.stderr), "");
    // A resume estimates what is left to do, not the whole shard.
    let o = skidlab()
        .args([
            "run",
            s(&e),
            "--resume",
            "--log-every",
            "0",
            "--out",
            s(&dir),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    let start = err.lines().next().unwrap_or_default();
    assert!(
        start.contains("800 already done, estimate 0.0 s for the 0 to do"),
        "{start}"
    );
}

/// The size estimate counts rows, each part's fixed overhead and the traces: within 2× of what
/// a sweep with one run per part and two traces writes.
#[test]
fn the_size_estimate_counts_parts_and_traces() {
    let t = tempfile::tempdir().unwrap();
    let e = exp(t.path());
    let toml = std::fs::read_to_string(&e).unwrap();
    let plan = skidlab::experiment::Plan::from_toml(&toml, "e.toml").unwrap();
    let dir = t.path().join("out");
    let o = skidlab()
        .args([
            "run",
            s(&e),
            "--quiet",
            "--chunk-runs",
            "20",
            "--traces",
            "0,1",
            "--out",
            s(&dir),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let actual = written_bytes(&dir);
    let est = skidlab::exec::estimate::bytes(&plan, plan.total_runs(), 20, 2);
    assert!(
        est / actual < 2.0 && actual / est < 2.0,
        "estimate {est} B, actual {actual} B"
    );
    // Rows alone (the earlier estimate) were far short of it.
    assert!(plan.total_runs() as f64 * skidlab::exec::estimate::ROW_BYTES < actual / 4.0);
}

/// Interrupt a sweep after its first part; return the directory.
fn interrupted(t: &Path, e: &Path) -> PathBuf {
    let dir = t.join("resumed");
    let child = common::spawn_until_first_part(e, &dir);
    std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    dir
}

#[test]
fn on_resume_the_log_counts_failures_of_the_whole_shard_and_rates_of_this_process() {
    let t = tempfile::tempdir().unwrap();
    let e = exp(t.path());
    let dir = interrupted(t.path(), &e);
    let before = failures(&dir);
    let on_disk: u64 = skidlab::store::dataset::read_rows(std::slice::from_ref(&dir))
        .unwrap()
        .1
        .len() as u64;
    let o = skidlab()
        .args([
            "run",
            s(&e),
            "--resume",
            "--threads",
            "1",
            "--log-every",
            "0",
            "--out",
            s(&dir),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let first = err.lines().next().unwrap();
    assert!(
        first.contains(&format!("{on_disk} already done")),
        "{first}"
    );
    let last = err.lines().last().unwrap();
    let after = failures(&dir);
    assert!(
        after[1].1 > before[1].1 || before[1].1 > 0,
        "the sweep has DFL failures"
    );
    assert!(
        last.contains(&format!(
            "failed: lyapunov {}, dfl {}",
            after[0].1, after[1].1
        )),
        "{last} vs {after:?}"
    );
    // The rate is this process's: far below what counting the resumed runs would give.
    let rate: f64 = last
        .split(", ")
        .nth(1)
        .unwrap()
        .trim_end_matches(" runs/s")
        .parse()
        .unwrap();
    assert!(rate > 0.0 && rate < 100_000.0, "{last}");
}

/// The terminal bar, through a pseudo-terminal (`script`): on resume its rate counts only this
/// process's runs, and it shows no ETA before the first batch has finished.
#[test]
fn the_bar_on_resume_shows_this_process_rate() {
    let t = tempfile::tempdir().unwrap();
    let e = exp(t.path());
    let dir = interrupted(t.path(), &e);
    let cmd = format!(
        "{} run {} --resume --threads 1 --out {}",
        env!("CARGO_BIN_EXE_skidlab"),
        s(&e),
        s(&dir)
    );
    let typescript = t.path().join("typescript");
    let o = std::process::Command::new("script")
        .args(["-qec", &cmd, s(&typescript)])
        .env("TERM", "xterm")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let screen = String::from_utf8_lossy(&std::fs::read(&typescript).unwrap()).into_owned();
    let frames: Vec<&str> = screen
        .split(['\r', '\n'])
        .filter(|l| l.contains(" runs ("))
        .collect();
    assert!(!frames.is_empty(), "no bar drawn: {screen:?}");
    assert!(
        frames[0].contains("- runs/s, ETA -"),
        "no rate or ETA before the first batch: {}",
        frames[0]
    );
    for f in &frames {
        if let Some(r) = f.split(", ").nth(1).and_then(|x| x.strip_suffix(" runs/s")) {
            if let Ok(r) = r.parse::<f64>() {
                assert!(r < 100_000.0, "an absurd rate on resume: {f}");
            }
        }
    }
}

#[test]
fn check_reports_a_running_sweep_and_its_writer_as_json() {
    let t = tempfile::tempdir().unwrap();
    let e = exp(t.path());
    let dir = t.path().join("running");
    let child = common::spawn_until_first_part(&e, &dir);
    let o = skidlab()
        .args(["check", "--fast", "--format", "json", s(&dir)])
        .output()
        .unwrap();
    let pid = child.id();
    let done = child.wait_with_output().unwrap();
    assert!(done.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let shard = &v["shards"][0];
    if shard["status"] == "complete" {
        return; // the sweep finished before check looked (a very fast machine)
    }
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert_eq!(v["complete"], false);
    assert_eq!(v["total_runs"], 800);
    assert!(shard["verified_runs"].as_u64().unwrap() >= 40);
    assert!(
        shard["writer"]
            .as_str()
            .unwrap()
            .contains(&format!("PID {pid}")),
        "{shard}"
    );
    assert!(
        starts_with_rfc3339(&format!("{} ", shard["last_write"].as_str().unwrap())),
        "{shard}"
    );
    // Finished: complete, no writer.
    let o = skidlab()
        .args(["check", "--format", "json", s(&dir)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["complete"], true);
    assert_eq!(v["verified_runs"], 800);
    assert!(v["shards"][0]["writer"].is_null());
}

/// Bytes of a sweep's parts and traces on disk.
fn written_bytes(dir: &Path) -> f64 {
    let size = |d: &Path| -> u64 {
        std::fs::read_dir(d)
            .map(|r| {
                r.map(|e| std::fs::metadata(e.unwrap().path()).unwrap().len())
                    .sum()
            })
            .unwrap_or(0)
    };
    (size(&dir.join("runs")) + size(&dir.join("_traces"))) as f64
}

/// Two full-length traces (8 000 steps at the paper's noise) dominate what a small sweep
/// writes, and the estimate says so: within 2× of the bytes on disk (it said 156 kB for
/// 3.1 MB).
#[test]
fn the_size_estimate_counts_long_traces() {
    let t = tempfile::tempdir().unwrap();
    let e = t.path().join("tr.toml");
    let toml =
        "name = 'tr'\nseed = 1\nreplicates = 1\ntraces = [0, 1]\n[loop]\nnoise_scale = 1.0\n";
    std::fs::write(&e, toml).unwrap();
    let plan = skidlab::experiment::Plan::from_toml(toml, "tr.toml").unwrap();
    let dir = t.path().join("out");
    let o = skidlab()
        .args(["run", s(&e), "--quiet", "--out", s(&dir)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let actual = written_bytes(&dir);
    let est = skidlab::exec::estimate::bytes(&plan, plan.total_runs(), 2048, 2);
    assert!(
        est / actual < 2.0 && actual / est < 2.0,
        "estimate {est} B, actual {actual} B"
    );
}
