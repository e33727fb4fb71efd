//! `summarize` and `check`: grouping and statistics, snapshots, shard merging, figures.

use crate::common;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use skidlab::analysis::group::{boundaries, summarize, Key};
use skidlab::analysis::report;
use skidlab::exec::{run_sweep, Quiet, Shard, SweepOptions};
use skidlab::experiment::Plan;
use skidlab::store::integrity::Verify;
use skidlab::store::sweep_set::SweepSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// A hand-made "sweep": 8 rows, manifest included.
fn handmade(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let plan = Plan::from_toml(
        "name='hand'\nseed=1\nreplicates=4\ncontrollers=['lyapunov','dfl']\n",
        "hand.toml",
    )
    .unwrap();
    let mut m = skidlab::exec::new_manifest(&plan, Shard::ALL, 100, None);
    m.status = skidlab::store::Status::Complete;
    m.varied_columns = vec!["delay_s".into()];
    std::fs::write(
        dir.join("_manifest-s0001of0001.json"),
        serde_json::to_vec(&m).unwrap(),
    )
    .unwrap();
    let f64s = |v: Vec<f64>| Arc::new(Float64Array::from(v)) as ArrayRef;
    let cols: Vec<(&str, ArrayRef)> = vec![
        (
            "run_id",
            Arc::new(UInt64Array::from((0..8).collect::<Vec<u64>>())),
        ),
        (
            "controller",
            Arc::new(StringArray::from(vec![
                "lyapunov", "dfl", "lyapunov", "dfl", "lyapunov", "dfl", "lyapunov", "dfl",
            ])),
        ),
        (
            "delay_s",
            f64s(vec![0.0, 0.0, 0.0, 0.0, 0.01, 0.01, 0.01, 0.01]),
        ),
        (
            "failed",
            Arc::new(BooleanArray::from(vec![
                false, false, false, true, false, true, false, true,
            ])),
        ),
        (
            "rms_error",
            f64s(vec![0.1, 0.2, 0.3, 5.0, 0.5, 9.0, 0.7, 9.0]),
        ),
        (
            "max_error",
            f64s(vec![0.2, 0.4, 0.6, 9.0, 1.0, 9.0, 0.9, 9.0]),
        ),
        (
            "peak_torque_nm",
            f64s(vec![100.0, 150.0, 120.0, 150.0, 150.0, 150.0, 150.0, 150.0]),
        ),
        (
            "mean_abs_torque_nm",
            f64s(vec![10.0, 20.0, 30.0, 0.0, 50.0, 0.0, 70.0, 0.0]),
        ),
        (
            "saturated_fraction",
            f64s(vec![0.0, 0.1, 0.2, 1.0, 0.4, 1.0, 0.6, 1.0]),
        ),
    ];
    let schema = Schema::new(
        cols.iter()
            .map(|(n, a)| Field::new(*n, a.data_type().clone(), false))
            .collect::<Vec<_>>(),
    );
    let batch =
        RecordBatch::try_new(Arc::new(schema), cols.into_iter().map(|c| c.1).collect()).unwrap();
    skidlab::store::sink::write_atomic(&dir.join("part-s0001of0001-c000000.parquet"), &batch)
        .unwrap();
    let _ = DataType::Utf8;
}

#[test]
fn grouping_a_hand_made_table() {
    let t = tempfile::tempdir().unwrap();
    handmade(t.path());
    let set = SweepSet::open(&[t.path().to_path_buf()]).unwrap();
    let s = summarize(&set, &["controller".into(), "delay_s".into()], 0.95).unwrap();
    assert_eq!(s.rows.len(), 4);
    // Sorted by key: dfl before lyapunov, delays ascending.
    let r = &s.rows[0];
    assert_eq!(r.key, vec![Key::Str("dfl".into()), Key::F64(0.0)]);
    assert_eq!((r.runs, r.failures), (2, 1));
    assert_eq!(r.failure_rate, 0.5);
    assert_eq!(r.rms_median, 0.2, "only the run that did not fail counts");
    assert_eq!(r.max_error_max, 0.4);
    let r = &s.rows[1];
    assert_eq!((r.runs, r.failures), (2, 2));
    assert!(r.rms_median.is_nan() && r.max_error_max.is_nan());
    let r = &s.rows[2];
    assert_eq!(r.key, vec![Key::Str("lyapunov".into()), Key::F64(0.0)]);
    assert_eq!((r.runs, r.failures, r.failure_rate_lo), (2, 0, 0.0));
    assert!((r.rms_mean - 0.2).abs() < 1e-15 && (r.rms_median - 0.2).abs() < 1e-15);
    assert!((r.rms_p95 - 0.29).abs() < 1e-12, "{}", r.rms_p95);
    // Two surviving runs: no interval (t(1) would give ± 12.706 · 0.1, far below 0).
    assert!(r.rms_mean_lo.is_nan() && r.rms_mean_hi.is_nan());
    assert_eq!(r.peak_torque_mean_nm, 110.0);
    assert!((r.saturated_fraction_mean - 0.1).abs() < 1e-15);
    // Grouping by controller alone pools the delays.
    let s = summarize(&set, &["controller".into()], 0.95).unwrap();
    assert_eq!(
        s.rows
            .iter()
            .map(|r| (r.runs, r.failures))
            .collect::<Vec<_>>(),
        vec![(4, 3), (4, 0)]
    );
    // Boundaries: lyapunov never fails; dfl fails at the smallest delay already (50% ≥ 5%).
    let s = summarize(&set, &["controller".into(), "delay_s".into()], 0.95).unwrap();
    let b = boundaries(&s, 0.05, false);
    assert_eq!(
        (
            b[0].controller.as_str(),
            b[0].last_ok.clone(),
            b[0].first_failing.clone()
        ),
        ("dfl", None, Some(Key::F64(0.0)))
    );
    assert_eq!(
        (b[1].last_ok.clone(), b[1].first_failing.clone()),
        (Some(Key::F64(0.01)), None)
    );
    // With only 2 runs per cell the 95% upper bound never gets below 5%.
    assert_eq!(b[1].last_confident, None);
    // Descending (an axis that gets harder as it decreases): scan from the largest value down.
    let b = boundaries(&s, 0.6, true);
    assert_eq!(
        (b[0].last_ok.clone(), b[0].first_failing.clone()),
        (None, Some(Key::F64(0.01)))
    );
    assert_eq!(
        (b[1].last_ok.clone(), b[1].first_failing.clone()),
        (Some(Key::F64(0.0)), None)
    );
    let b = boundaries(&s, 0.6, false);
    assert_eq!(
        (b[0].last_ok.clone(), b[0].first_failing.clone()),
        (Some(Key::F64(0.0)), Some(Key::F64(0.01)))
    );
}

const TINY: &str = "name = 'tiny'\nseed = 11\nhorizon_s = 8.0\nreplicates = 4\n[loop]\nnoise_scale = 1.0\nhold_s = 0.01\n[metrics]\nt_skip_s = 2.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n";

fn tiny_sweep(dir: &Path, shard: Shard) {
    let p = Plan::from_toml(TINY, "tiny.toml").unwrap();
    let mut o = SweepOptions::new(dir);
    o.shard = shard;
    assert!(
        run_sweep(&p, &o, &Quiet, &AtomicBool::new(false))
            .unwrap()
            .complete
    );
}

/// Snapshot of the Markdown table of a small fixed sweep. Deterministic to the bit; re-mint only
/// when the model, loop, seeds or table layout change on purpose (last: the noise generator;
/// then no RMS interval from fewer than 3 surviving runs).
#[test]
fn markdown_snapshot_of_a_small_sweep() {
    let t = tempfile::tempdir().unwrap();
    tiny_sweep(t.path(), Shard::ALL);
    let set = SweepSet::open(&[t.path().to_path_buf()]).unwrap();
    let s = summarize(&set, &["controller".into(), "delay_s".into()], 0.95).unwrap();
    let md = report::readable_table(&s).to_markdown();
    println!("{md}");
    assert_eq!(md, SNAPSHOT);
}

const SNAPSHOT: &str = concat!(
    "| delay_s |     dfl failed (%, 95% CI) | dfl RMS median [m] | dfl RMS mean [95% CI] | lyapunov failed (%, 95% CI) | lyapunov RMS median [m] | lyapunov RMS mean [95% CI] |\n",
    "| :------ | -------------------------: | -----------------: | --------------------: | --------------------------: | ----------------------: | -------------------------: |\n",
    "| 0       |   2/4 = 50.0% [15.0, 85.0] |             0.2535 |         0.2535 [-, -] |      0/4 = 0.0% [0.0, 49.0] |                  0.0918 |    0.0916 [0.0910, 0.0922] |\n",
    "| 0.01    | 4/4 = 100.0% [51.0, 100.0] |                  - |              - [-, -] |      0/4 = 0.0% [0.0, 49.0] |                  0.0905 |    0.0904 [0.0898, 0.0910] |\n",
);

#[test]
fn merging_shards_equals_the_unsharded_summary() {
    let t = tempfile::tempdir().unwrap();
    let whole = t.path().join("whole");
    tiny_sweep(&whole, Shard::ALL);
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let d = t.path().join(format!("s{k}"));
            tiny_sweep(&d, Shard::new(k, 3).unwrap());
            d
        })
        .collect();
    let by = ["controller".to_string(), "delay_s".to_string()];
    let a = summarize(&SweepSet::open(&[whole]).unwrap(), &by, 0.95).unwrap();
    let mut set = SweepSet::open(&shards).unwrap();
    assert!(set.verify(Verify::Full).unwrap().is_complete());
    let b = summarize(&set, &by, 0.95).unwrap();
    assert_eq!(
        report::long_table(&a).to_csv(),
        report::long_table(&b).to_csv()
    );
    // Without one shard: incomplete, and the shard is named.
    let c = SweepSet::open(&shards[..2])
        .unwrap()
        .verify(Verify::Full)
        .unwrap();
    assert!(!c.is_complete());
    assert_eq!(c.missing_shards, vec![3]);
    assert_eq!(c.shards_with_missing, vec![3]);
    // Duplicated: a copy of shard 1 under another name.
    let copy = t.path().join("s1copy");
    for sub in ["", "runs"] {
        std::fs::create_dir_all(copy.join(sub)).unwrap();
        for e in std::fs::read_dir(shards[0].join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, copy.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    let mut dirs = shards.clone();
    dirs.push(copy);
    let d = SweepSet::open(&dirs).unwrap().verify(Verify::Full).unwrap();
    assert!(!d.is_complete());
    assert!(d.is_over_complete());
    assert_eq!(
        d.overlapping_parts.len(),
        skidlab::store::dataset::part_files(&shards[0])
            .unwrap()
            .len()
    );
    assert_eq!(d.rows, d.total_runs, "each run counted once");
    assert!(
        d.problems()[0].contains("over-complete"),
        "{:?}",
        d.problems()
    );
    // With --dedupe: complete, the copy left out, and the choice reported.
    let mut set = SweepSet::open(&dirs).unwrap().dedupe(true);
    let e = set.verify(Verify::Full).unwrap();
    assert!(e.is_complete() && !e.is_over_complete());
    assert!(e.notes()[0].contains("s1copy"), "{:?}", e.notes());
    let b2 = summarize(&set, &by, 0.95).unwrap();
    assert_eq!(
        report::long_table(&a).to_csv(),
        report::long_table(&b2).to_csv()
    );
    // The same directory named twice (once through `.`) is one directory.
    let twice = vec![
        shards[0].clone(),
        shards[0].join("."),
        shards[1].clone(),
        shards[2].clone(),
    ];
    assert!(SweepSet::open(&twice)
        .unwrap()
        .verify(Verify::Full)
        .unwrap()
        .is_complete());
}

#[test]
fn different_experiments_are_not_merged() {
    let t = tempfile::tempdir().unwrap();
    let a = t.path().join("a");
    let b = t.path().join("b");
    tiny_sweep(&a, Shard::ALL);
    handmade(&b);
    let err = SweepSet::open(&[a.clone(), b]).unwrap_err();
    assert!(err.to_string().contains("different experiments"), "{err}");
    // Both identities known: the message names what differs.
    assert!(err.to_string().contains(": they differ in `"), "{err}");
    // A manifest from before 0.3.0 (its hash the text's, no identity) merges with a newer one
    // of the same text, and not with one of another text.
    let legacy = t.path().join("legacy");
    tiny_sweep(&legacy, Shard::ALL);
    let mpath = legacy.join("_manifest-s0001of0001.json");
    let mut m: serde_json::Value = serde_json::from_slice(&std::fs::read(&mpath).unwrap()).unwrap();
    let text_hash = m["experiment_text_hash"].clone();
    let o = m.as_object_mut().unwrap();
    o.remove("experiment_text_hash");
    o.remove("experiment_identity");
    o.insert("experiment_hash".into(), text_hash);
    std::fs::write(&mpath, serde_json::to_vec(&m).unwrap()).unwrap();
    assert!(SweepSet::open(&[a.clone(), legacy.clone()]).is_ok());
    let other = t.path().join("other");
    handmade(&other);
    assert!(SweepSet::open(&[legacy, other]).is_err());
}

fn skidlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cli_formats_figures_and_check() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("run");
    let file = t.path().join("tiny.toml");
    std::fs::write(&file, TINY).unwrap();
    let out = skidlab(&[
        "run",
        file.to_str().unwrap(),
        "--quiet",
        "--traces",
        "0",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ds = d.to_str().unwrap();
    // CSV keeps the group columns and names the statistics.
    let out = skidlab(&["summarize", ds, "--format", "csv"]);
    let csv = String::from_utf8(out.stdout).unwrap();
    let header = csv.lines().next().unwrap();
    for c in [
        "controller",
        "delay_s",
        "runs",
        "failures",
        "failure_rate",
        "failure_rate_lo",
        "failure_rate_hi",
        "rms_mean_m",
        "rms_median_m",
        "rms_p95_m",
        "rms_mean_lo_m",
        "rms_mean_hi_m",
        "max_error_max_m",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "{c} missing from {header}"
        );
    }
    assert_eq!(csv.lines().count(), 1 + 4);
    // Parquet output.
    let pq = t.path().join("s.parquet");
    assert!(skidlab(&[
        "summarize",
        ds,
        "--format",
        "parquet",
        "--out",
        pq.to_str().unwrap()
    ])
    .status
    .success());
    assert_eq!(skidlab::store::sink::parquet_rows(&pq).unwrap(), 4);
    // Unknown column: usage error naming the flag.
    let out = skidlab(&["summarize", ds, "--by", "controller,massive"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--by"));
    // A near miss is named; a far one is not guessed at.
    let out = skidlab(&["summarize", ds, "--by", "controler"]);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("no column `controler`; did you mean `controller`?"),
        "{err}"
    );
    let out = skidlab(&["summarize", ds, "--by", "qqq"]);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(err.contains("no column `qqq`; columns are:"), "{err}");
    // Figures.
    let figs = t.path().join("figs");
    let out = skidlab(&[
        "summarize",
        ds,
        "--plots",
        figs.to_str().unwrap(),
        "--heatmap",
        "delay_s,controller",
        "--boundary",
        "delay_s",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("Robustness boundary along delay_s"));
    for name in [
        "failure_heatmap_delay_s_controller",
        "rms_vs_delay_s",
        "run-00000000_tracking",
        "run-00000000_error",
    ] {
        let png = std::fs::read(figs.join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        assert!(
            w >= 640 && png.len() > 5_000,
            "{name}: width {w}, {} bytes",
            png.len()
        );
        let svg = std::fs::read_to_string(figs.join(format!("{name}.svg"))).unwrap();
        assert!(
            svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{name}"
        );
    }
    // check: complete → 0; a part deleted → 3 with the run ids named.
    assert!(skidlab(&["check", ds]).status.success());
    let part = skidlab::store::dataset::part_files(&d).unwrap()[0].clone();
    std::fs::remove_file(part).unwrap();
    let out = skidlab(&["check", ds]);
    assert_eq!(out.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("runs missing: run ids 0, 1, 2"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let out = skidlab(&["summarize", ds]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("warning: 16 of 16 runs missing"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `compare`: a sweep against a rerun of itself is paired run for run and
/// differs by exactly 0; against another master seed its runs are independent (Newcombe).
#[test]
fn compare_pairs_runs_by_seed_and_finds_no_difference_in_a_rerun() {
    use crate::common::{skidlab, text};
    let t = tempfile::tempdir().unwrap();
    let (a, b, c) = (t.path().join("a"), t.path().join("b"), t.path().join("c"));
    tiny_sweep(&a, Shard::ALL);
    tiny_sweep(&b, Shard::ALL);
    let p = Plan::from_toml(&TINY.replace("seed = 11", "seed = 12"), "tiny.toml").unwrap();
    let mut o = SweepOptions::new(&c);
    o.shard = Shard::ALL;
    assert!(
        run_sweep(&p, &o, &Quiet, &AtomicBool::new(false))
            .unwrap()
            .complete
    );
    let cells = |x: &Path, y: &Path| -> Vec<serde_json::Value> {
        let o = skidlab()
            .args(["compare", "--format", "json"])
            .arg(x)
            .arg(y)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["cells"].as_array().unwrap().clone()
    };
    let same = cells(&a, &b);
    assert_eq!(same.len(), 4, "two laws × two delays");
    for cell in &same {
        assert_eq!(cell["method"], "paired", "{cell}");
        assert_eq!(cell["pairs"], cell["runs_a"]);
        // The same runs: no difference, and an interval that still says how large a difference
        // these pairs could hide (McNemar's collapsed to [0, 0]); symmetric, as A and B are.
        assert_eq!(cell["failure_rate_diff"].as_f64(), Some(0.0), "{cell}");
        let (lo, hi) = (
            cell["failure_rate_diff_lo"].as_f64().unwrap(),
            cell["failure_rate_diff_hi"].as_f64().unwrap(),
        );
        assert!(lo < 0.0 && hi > 0.0 && (lo + hi).abs() < 1e-15, "{cell}");
        assert_eq!(
            (
                cell["failed_a_only"].as_u64(),
                cell["failed_b_only"].as_u64()
            ),
            (Some(0), Some(0))
        );
    }
    for cell in cells(&a, &c) {
        assert_eq!(cell["method"], "independent", "{cell}");
        let (lo, d, hi) = (
            cell["failure_rate_diff_lo"].as_f64().unwrap(),
            cell["failure_rate_diff"].as_f64().unwrap(),
            cell["failure_rate_diff_hi"].as_f64().unwrap(),
        );
        assert!(lo <= d && d <= hi && lo >= -1.0 && hi <= 1.0, "{cell}");
    }
    let o = skidlab()
        .args(["compare", "--by", "nope"])
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = skidlab()
        .args(["compare", "--by", "controler"])
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("did you mean `controller`?"),
        "{}",
        text(&o)
    );
    // The figure: one row per cell, named, the independent cells' markers hollow.
    let figs = t.path().join("figs");
    let o = skidlab()
        .args(["compare", "--plots"])
        .arg(&figs)
        .arg(&a)
        .arg(&c)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(figs.join("compare.png").is_file());
    let svg = std::fs::read_to_string(figs.join("compare.svg")).unwrap();
    for cell in cells(&a, &c) {
        let label = format!(
            "{}, delay_s = {}",
            cell["cell"]["controller"].as_str().unwrap(),
            cell["cell"]["delay_s"].as_f64().unwrap()
        );
        assert!(svg.contains(&label), "{label}");
    }
    assert!(svg.contains("independent"));
}

/// and 4, as the SVGs say: the failure-rate axis runs 0–100 % in integer
/// ticks (never 110, never "100.0"); the RMS CDF counts failed runs, so DFL's curve ends at
/// its survival fraction, labelled.
#[test]
fn failure_axis_is_0_to_100_and_the_cdf_is_unconditional() {
    use crate::common::{skidlab, text};
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("s");
    tiny_sweep(&d, Shard::ALL);
    let plots = t.path().join("p");
    let o = skidlab()
        .args(["summarize", "--plots"])
        .arg(&plots)
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let svg = std::fs::read_to_string(plots.join("failure_vs_delay_s.svg")).unwrap();
    let lines: Vec<&str> = svg.lines().map(|l| l.trim()).collect();
    assert!(
        lines.contains(&"100") && lines.contains(&"50"),
        "integer ticks to 100"
    );
    assert!(
        !lines.contains(&"110") && !lines.contains(&"100.0"),
        "no tick past 100 %"
    );
    let cdf = std::fs::read_to_string(plots.join("rms_cdf.svg")).unwrap();
    // DFL: 2 of 8 runs survive.
    assert!(
        cdf.lines().any(|l| l.trim() == "dfl (→ 25 %)"),
        "{}",
        cdf.len()
    );
}

/// `compare` lists its cells in `summarize`'s order: numbers numerically (2 before 10), not as
/// text, and the same table for the same sweeps every time.
#[test]
fn compare_orders_cells_as_summarize_does() {
    use crate::common::{skidlab, text};
    let t = tempfile::tempdir().unwrap();
    let a = t.path().join("a");
    let toml = TINY
        .replace("horizon_s = 8.0", "horizon_s = 3.0")
        .replace("replicates = 4", "replicates = 2")
        .replace(
            "delay_s = { values = [0.0, 0.01] }",
            "noise_scale = [2.0, 10.0, 0.5]",
        );
    let p = Plan::from_toml(&toml, "tiny.toml").unwrap();
    assert!(
        run_sweep(&p, &SweepOptions::new(&a), &Quiet, &AtomicBool::new(false))
            .unwrap()
            .complete
    );
    let json = |args: &[&str]| -> serde_json::Value {
        let o = skidlab().args(args).arg(&a).arg(&a).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let cells = json(&["compare", "--format", "json"]);
    let order: Vec<&serde_json::Value> = cells["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| &c["cell"])
        .collect();
    let noise: Vec<f64> = order
        .iter()
        .filter(|c| c["controller"] == "lyapunov")
        .map(|c| c["noise_scale"].as_f64().unwrap_or_else(|| panic!("{c}")))
        .collect();
    assert_eq!(noise, [0.5, 2.0, 10.0], "{order:?}");
    assert_eq!(
        json(&["compare", "--format", "json"]),
        cells,
        "the same table every time"
    );
}

/// `--boundary` holds per condition: on the built-in default, DFL's boundary along the delay at
/// noise 0 is [0, 10 ms) (it fails 0 of 25 runs at no delay), not the pooled "< 0" that
/// averaging over the noise gave; `--pool` pools and says so.
#[test]
fn boundaries_are_per_condition_unless_pooled() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d");
    let o = common::skidlab()
        .args(["run", "--quiet", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::text(&o));
    let json = |extra: &[&str]| -> serde_json::Value {
        let o = common::skidlab()
            .arg("summarize")
            .arg(&d)
            .args(["--boundary", "delay_s", "--format", "json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", common::text(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let v = json(&[]);
    let b = &v["boundary"];
    assert_eq!(b["conditions"], serde_json::json!(["noise_scale"]));
    assert_eq!(b["pooled_over"], serde_json::json!([]));
    let rows = b["rows"].as_array().unwrap();
    let dfl0 = rows
        .iter()
        .find(|r| r["controller"] == "dfl" && r["condition"]["noise_scale"] == 0.0)
        .unwrap();
    assert_eq!(dfl0["last_ok"], 0.0);
    assert_eq!(dfl0["bracket"], "between");
    assert_eq!(dfl0["safe"], serde_json::json!([[0.0, 0.0]]));
    let v = json(&["--pool"]);
    assert_eq!(
        v["boundary"]["pooled_over"],
        serde_json::json!(["noise_scale"])
    );
    let dfl = v["boundary"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["controller"] == "dfl")
        .unwrap();
    assert_eq!(dfl["bracket"], "all_fail");
    assert_eq!(dfl["condition"], serde_json::json!({}));
    let o = common::skidlab()
        .arg("summarize")
        .arg(&d)
        .args(["--boundary", "delay_s", "--pool"])
        .output()
        .unwrap();
    assert!(
        common::text(&o).contains("pooled over noise_scale"),
        "{}",
        common::text(&o)
    );
}

#[test]
fn failures_at_the_scoring_start_are_counted_per_group_and_null_for_old_sweeps() {
    // The built-in default: DFL's failures are mostly at t = t_skip (start-up transients).
    let t = tempfile::tempdir().unwrap();
    let plan = Plan::builtin_default();
    let stop = AtomicBool::new(false);
    run_sweep(&plan, &SweepOptions::new(t.path()), &Quiet, &stop).unwrap();
    let mut set = SweepSet::open(&[t.path().to_path_buf()]).unwrap();
    set.verify(Verify::Full).unwrap();
    let by = vec!["controller".to_string(), "delay_s".to_string()];
    let sm = summarize(&set, &by, 0.95).unwrap();
    // Recounted from the rows themselves.
    let (cols, rows) = skidlab::store::dataset::read_rows(&[t.path().to_path_buf()]).unwrap();
    let col = |n: &str| cols.iter().position(|c| c == n).unwrap();
    let (law, delay, failed, at) = (
        col("controller"),
        col("delay_s"),
        col("failed"),
        col("failed_at_start"),
    );
    use skidlab::store::dataset::Cell;
    let mut total = 0;
    for r in &sm.rows {
        let same = |c: &Cell, k: &Key| match (c, k) {
            (Cell::Str(a), Key::Str(b)) => a == b,
            (Cell::F64(a), Key::F64(b)) => a.to_bits() == b.to_bits(),
            _ => false,
        };
        let n = rows
            .iter()
            .filter(|x| same(&x[law], &r.key[0]) && same(&x[delay], &r.key[1]))
            .filter(|x| x[failed] == Cell::Bool(true) && x[at] == Cell::Bool(true))
            .count() as u64;
        assert_eq!(r.failed_at_start, Some(n), "{:?}", r.key);
        assert!(n <= r.failures);
        total += n;
    }
    assert!(total > 0, "the default has failures at the scoring start");
    // The CSV (and so Parquet and the report, which share its columns) carries the count.
    let csv = report::long_table(&sm).to_csv();
    let counts: Vec<Option<u64>> = csv_column(&csv, "failed_at_start")
        .iter()
        .map(|v| v.parse().ok())
        .collect();
    let want: Vec<Option<u64>> = sm.rows.iter().map(|r| r.failed_at_start).collect();
    assert_eq!(counts, want);
    let note = report::at_start_note(&sm).unwrap();
    assert!(note.contains(&format!("{total} of the")), "{note}");
    // A sweep written before the column (schema 2): unknown, not zero.
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/schema2");
    let o = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["summarize", fixtures.to_str().unwrap(), "--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let groups = v["groups"].as_array().unwrap();
    assert!(!groups.is_empty());
    assert!(groups.iter().all(|g| g["failed_at_start"].is_null()), "{v}");
    let o = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["summarize", fixtures.to_str().unwrap(), "--format", "csv"])
        .output()
        .unwrap();
    let csv = String::from_utf8(o.stdout).unwrap();
    assert!(
        csv_column(&csv, "failed_at_start")
            .iter()
            .all(String::is_empty),
        "unknown is an empty field, not 0: {csv}"
    );
}

/// The fields of column `name` of a CSV table (which must have it).
fn csv_column(csv: &str, name: &str) -> Vec<String> {
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let k = reader
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    reader
        .records()
        .map(|r| r.unwrap()[k].to_string())
        .collect()
}
