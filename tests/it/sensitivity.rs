//! `[sensitivity]` sweeps as a user runs them: the Saltelli design in the rows, indices that
//! do not depend on how the sweep was split, a factor that cannot matter gets exactly zero,
//! and a sweep without the design is refused.

use crate::common;
use common::{skidlab, text};
use skidlab::store::dataset::{read_rows, Cell};
use std::collections::BTreeMap;
use std::path::Path;

/// Both laws, three random axes, the noise: 2 × 32 × (4 + 2) runs of 6 s. `inertia_error` has
/// one possible value (zero width), so it can change nothing.
const EXP: &str = r#"
name = "sa"
seed = 3
horizon_s = 6.0
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
mass_error = { uniform = [-0.2, 0.2] }
d0_m = { uniform = [0.05, 0.25] }
inertia_error = { choice = [0.1] }
[sensitivity]
base_samples = 32
"#;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn run(file: &Path, out: &Path, extra: &[&str]) {
    let o = skidlab()
        .args(["run", s(file), "--quiet", "--out", s(out)])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
}

/// `sensitivity --format json` of `dirs` with `extra` flags, parsed.
fn sensitivity_json(dirs: &[&Path], extra: &[&str]) -> serde_json::Value {
    let o = skidlab()
        .args(["sensitivity", "--format", "json"])
        .args(extra)
        .args(dirs.iter().map(|d| s(d)))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `report --no-timestamp` of `dir`, written in `tmp`: the page.
fn report(tmp: &Path, dir: &Path) -> String {
    let html = tmp.join("r.html");
    let o = skidlab()
        .args(["report", "--no-timestamp", "--out", s(&html), s(dir)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read_to_string(&html).unwrap()
}

fn indices(dirs: &[&Path]) -> serde_json::Value {
    sensitivity_json(dirs, &["--resamples", "200"])
}

#[test]
fn a_sensitivity_sweep_is_a_saltelli_design_and_its_indices_are_reproducible() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("sa.toml");
    std::fs::write(&f, EXP).unwrap();
    let whole = t.path().join("whole");
    run(&f, &whole, &[]);
    // The rows: each AB:<factor> row takes that factor from B's row and the rest from A's.
    let (names, rows) = read_rows(std::slice::from_ref(&whole)).unwrap();
    let col = |n: &str| names.iter().position(|c| c == n).unwrap();
    let mut by: BTreeMap<(String, String, u64), &Vec<Cell>> = BTreeMap::new();
    for r in &rows {
        let (Cell::Str(c), Cell::Str(m), Cell::U64(j)) = (
            &r[col("controller")],
            &r[col("sa_matrix")],
            &r[col("sa_base")],
        ) else {
            panic!(
                "a sensitivity row lacks its matrix: {:?}",
                r[col("sa_matrix")]
            )
        };
        by.insert((c.clone(), m.clone(), *j), r);
    }
    assert_eq!(by.len(), 2 * 32 * 6);
    let factors = ["d0_m", "mass_error", "inertia_error", "noise"];
    for j in 0..32 {
        let get = |m: &str| by[&("dfl".to_string(), m.to_string(), j)];
        let (a, b) = (get("A"), get("B"));
        for f in factors {
            let ab = get(&format!("AB:{f}"));
            for k in ["d0_m", "mass_error"] {
                let want = if k == f { b } else { a };
                assert_eq!(ab[col(k)], want[col(k)], "AB:{f} row {j}: {k}");
            }
            let want = if f == "noise" { b } else { a };
            assert_eq!(
                ab[col("seed")],
                want[col("seed")],
                "AB:{f} row {j}: noise seed"
            );
        }
        assert_ne!(a[col("seed")], b[col("seed")]);
    }
    let v = indices(&[&whole]);
    assert_eq!(v["factors"], serde_json::json!(factors));
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2 * 3, "two laws × three outputs");
    for c in cells {
        // An output with no variance (no run of the law fails): every index undefined, null.
        if c["variance"] == 0.0 {
            for x in c["factors"].as_array().unwrap() {
                assert!(x["first"].is_null() && x["total"].is_null(), "{c}");
            }
            continue;
        }
        // The zero-width factor: its AB matrix's outputs equal A's exactly.
        let tl = &c["factors"][2];
        assert_eq!(
            (tl["first"].as_f64(), tl["total"].as_f64()),
            (Some(0.0), Some(0.0)),
            "{c}"
        );
        assert_eq!(
            (tl["total_lo"].as_f64(), tl["total_hi"].as_f64()),
            (Some(0.0), Some(0.0))
        );
    }
    // Lyapunov's RMS error is driven by d0 (the control point's offset), not by the noise.
    let lyap = cells
        .iter()
        .find(|c| c["controller"] == "lyapunov" && c["metric"] == "rms_error_m")
        .unwrap();
    let total = |i: usize| lyap["factors"][i]["total"].as_f64().unwrap();
    assert!(total(0) > 0.3 && total(0) > 5.0 * total(3), "{lyap}");
    // Split in shards, two threads: the same indices to the bit.
    let shards: Vec<_> = (1..=3).map(|k| t.path().join(format!("s{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        run(&f, d, &["--shard", &format!("{}/3", k + 1), "-j", "2"]);
    }
    let refs: Vec<&Path> = shards.iter().map(|p| p.as_path()).collect();
    assert_eq!(indices(&refs), v);
    // The report's section: the table and one bar figure per output; `--plots` writes them.
    let h = report(t.path(), &whole);
    assert!(h.contains("<h2>Sensitivity: Sobol' indices</h2>"));
    for m in ["rms_error_m", "max_error_m", "failed"] {
        assert!(h.contains(&format!("<figure id=\"sobol_{m}\">")), "{m}");
    }
    let figs = t.path().join("figs");
    let o = skidlab()
        .args([
            "sensitivity",
            s(&whole),
            "--resamples",
            "100",
            "--plots",
            s(&figs),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_dir(&figs).unwrap().count(), 6);
    // A sweep without [sensitivity] is refused, naming the section.
    let plain = t.path().join("plain.toml");
    std::fs::write(
        &plain,
        EXP.replace("[sensitivity]\nbase_samples = 32\n", "")
            .replace("seed = 3\n", "seed = 3\nreplicates = 2\n"),
    )
    .unwrap();
    let pd = t.path().join("plain");
    run(&plain, &pd, &[]);
    let o = skidlab().args(["sensitivity", s(&pd)]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[sensitivity]"), "{}", text(&o));
}

#[test]
fn sensitivity_tables_are_refused_with_the_key_and_the_fix() {
    let t = tempfile::tempdir().unwrap();
    for (edit, key) in [
        ("base_samples = 32", "base_samples = 30"),
        ("seed = 3", "seed = 3\nreplicates = 4"),
        ("seed = 3", "seed = 3\ndesign = \"lhs\""),
    ]
    .map(|(a, b)| (EXP.replace(a, b), a))
    {
        let f = t.path().join("bad.toml");
        std::fs::write(&f, &edit).unwrap();
        let o = skidlab().args(["plan", s(&f)]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{key}: {}", text(&o));
        let msg = text(&o);
        assert!(
            msg.contains("sensitivity.base_samples")
                || msg.contains("`replicates`")
                || msg.contains("`design`"),
            "{msg}"
        );
    }
}

fn given(dirs: &[&Path]) -> serde_json::Value {
    sensitivity_json(dirs, &["--given-data", "--resamples", "100"])
}

/// `--given-data` on a sweep with random axes but no design: a cell per law and output, SALib's
/// bin rule, the estimator of the rows on disk (recomputed here from the Parquet), exactly 0
/// for the axis that took one value, the same numbers however the sweep was split; refused for
/// a Saltelli design and with `--plots`. (Its agreement with SALib is checked in CI by
/// analysis/check_sensitivity.py; its known answer, the Ishigami function, in the unit tests.)
#[test]
fn given_data_indices_of_a_plain_sweep() {
    use skidlab::analysis::binned_indices::{first_order, salib_bins};
    let t = tempfile::tempdir().unwrap();
    let plain = t.path().join("plain.toml");
    std::fs::write(
        &plain,
        EXP.replace("[sensitivity]\nbase_samples = 32\n", "")
            .replace("seed = 3\n", "seed = 3\nreplicates = 120\n"),
    )
    .unwrap();
    let whole = t.path().join("whole");
    run(&plain, &whole, &[]);
    let v = given(&[&whole]);
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2 * 3);
    let factors: Vec<&str> = v["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    let mut sorted = factors.clone();
    sorted.sort();
    assert_eq!(sorted, ["d0_m", "inertia_error", "mass_error"]);
    let at = |name: &str| factors.iter().position(|f| *f == name).unwrap();
    // The rows as a user reads them: per law, in run-id order.
    let mut by_law: BTreeMap<String, Vec<(u64, f64, f64)>> = BTreeMap::new();
    let names = skidlab::store::dataset::column_names(
        &std::fs::read_dir(whole.join("runs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "parquet"))
            .unwrap(),
    )
    .unwrap();
    let col = |n: &str| names.iter().position(|c| c == n).unwrap();
    for r in common::rows(&whole) {
        let (Cell::Str(c), Cell::U64(id), Cell::F64(x), Cell::F64(y)) = (
            r[col("controller")].clone(),
            r[col("run_id")].clone(),
            r[col("mass_error")].clone(),
            r[col("rms_error_m")].clone(),
        ) else {
            panic!("row types");
        };
        by_law.entry(c).or_default().push((id, x, y));
    }
    for c in cells {
        let n = c["rows"].as_u64().unwrap() as usize;
        assert_eq!(c["bins"].as_u64().unwrap() as usize, salib_bins(n));
        let f = c["factors"].as_array().unwrap();
        if f.iter().all(|x| x["first"].is_null()) {
            continue; // an output with no variance: undefined
        }
        for x in f {
            let (s1, lo, hi) = (
                x["first"].as_f64().unwrap(),
                x["first_lo"].as_f64().unwrap(),
                x["first_hi"].as_f64().unwrap(),
            );
            assert!((0.0..=1.0).contains(&s1) && lo <= s1 && s1 <= hi, "{x}");
        }
        assert_eq!(
            f[at("inertia_error")]["first"].as_f64(),
            Some(0.0),
            "a one-valued axis explains nothing"
        );
        if c["metric"] == "rms_error_m" {
            let mut rows = by_law[c["controller"].as_str().unwrap()].clone();
            rows.sort_by_key(|r| r.0);
            rows.retain(|r| r.2.is_finite());
            let x: Vec<f64> = rows.iter().map(|r| r.1).collect();
            let y: Vec<f64> = rows.iter().map(|r| r.2).collect();
            assert_eq!(rows.len(), n);
            assert_eq!(
                f[at("mass_error")]["first"].as_f64(),
                Some(first_order(&x, &y, salib_bins(n)))
            );
        }
    }
    // Split in three shards, run on two threads: the same numbers, intervals included.
    let shards: Vec<_> = (1..=3).map(|k| t.path().join(format!("s{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        run(&plain, d, &["--shard", &format!("{}/3", k + 1), "-j", "2"]);
    }
    let refs: Vec<&Path> = shards.iter().map(|p| p.as_path()).collect();
    assert_eq!(given(&refs), v);
    // The report's section: the same table, each S1 to three decimals.
    let h = report(t.path(), &whole);
    assert!(h.contains("<h2>Sensitivity from the rows: first-order indices</h2>"));
    assert!(h.contains("sensitivity-given"));
    let s1 = cells
        .iter()
        .find(|c| c["metric"] == "rms_error_m")
        .map(|c| c["factors"][at("mass_error")]["first"].as_f64().unwrap())
        .unwrap();
    assert!(h.contains(&format!("{s1:.3}")), "{s1:.3}");
    // Too few runs per cell: the section says why it shows no table.
    let few = t.path().join("few.toml");
    std::fs::write(
        &few,
        EXP.replace("[sensitivity]\nbase_samples = 32\n", "")
            .replace("seed = 3\n", "seed = 3\nreplicates = 20\n"),
    )
    .unwrap();
    let fd = t.path().join("few");
    run(&few, &fd, &[]);
    let h = report(t.path(), &fd);
    assert!(h.contains("Not shown: the random axes"), "no note");
    assert!(!h.contains("sensitivity-given"));
    // Refused: with --plots (the bars are a design's S1 and ST), and on a Saltelli design.
    let o = skidlab()
        .args(["sensitivity", "--given-data", s(&whole), "--plots"])
        .arg(t.path().join("figs"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--plots"), "{}", text(&o));
    let f = t.path().join("sa.toml");
    std::fs::write(&f, EXP).unwrap();
    let sa = t.path().join("sa");
    run(&f, &sa, &[]);
    let o = skidlab()
        .args(["sensitivity", "--given-data", s(&sa)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("without --given-data"), "{}", text(&o));
}
