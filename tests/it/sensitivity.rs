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

fn indices(dirs: &[&Path]) -> serde_json::Value {
    let o = skidlab()
        .args(["sensitivity", "--format", "json", "--resamples", "200"])
        .args(dirs.iter().map(|d| s(d)))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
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
    let html = t.path().join("r.html");
    let o = skidlab()
        .args(["report", "--no-timestamp", "--out", s(&html), s(&whole)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let h = std::fs::read_to_string(&html).unwrap();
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
            "50",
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
