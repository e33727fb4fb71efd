//! Gains as axes (`[axes] gains.<law>.<key>`): one law rebuilt per run and validated per value,
//! seeds paired across gain values, the value in a column, the same rows however the sweep is
//! split, and errors that name the key and the value.

use crate::example_law::Kanayama;
use skidlab::control::{Dfl, Lyapunov};
use skidlab::exec::{run_sweep, Quiet, Shard, SweepOptions};
use skidlab::experiment::{AxisName, ExperimentError, Plan};
use skidlab::store::dataset::{read_rows, Cell};
use skidlab::Registry;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Lyapunov's k1 on a grid, DFL's kp_x random, a delay grid, noise: 2 × 2 × 3 × 2 = 24 runs.
const GAINS: &str = r#"
name = "gains"
seed = 11
horizon_s = 6.0
replicates = 3
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
delay_s = [0.0, 0.01]
[axes.gains.lyapunov]
k1 = [2.5, 3.0]
[axes.gains.dfl]
kp.0 = { uniform = [300.0, 350.0] }
"#;

fn plan(text: &str) -> Result<Plan, ExperimentError> {
    Plan::from_toml(text, "gains.toml")
}

/// A complete in-process sweep in parts of 5 runs.
fn sweep(plan: &Plan, dir: &Path, shard: Shard, threads: usize) {
    crate::common::sweep(plan, dir, shard, threads, 5)
}

fn rows(dirs: &[PathBuf]) -> (Vec<String>, Vec<Vec<Cell>>) {
    crate::common::rows_without_wall_time(dirs)
}

fn invalid(text: &str) -> (String, String) {
    match plan(text).unwrap_err() {
        ExperimentError::Invalid { key, message, .. } => (key, message),
        other => panic!("{other}"),
    }
}

/// A run at k1 = 2.5 and its twin at k1 = 3 share their seed and DFL draw; only Lyapunov's
/// law changes (to exactly the file's gains with k1 set), DFL's runs are the same law.
#[test]
fn a_gain_axis_rebuilds_its_law_and_pairs_the_seeds() {
    let p = plan(GAINS).unwrap();
    assert_eq!(p.total_runs(), 24);
    let k1 =
        |s: &skidlab::experiment::RunSpec| s.config.controller.params::<Lyapunov>().map(|g| g.k1);
    let defaults = skidlab::control::LyapunovGains::default();
    // Gains vary fastest among the grid axes: grid point 2g is k1 = 2.5, 2g + 1 is k1 = 3.
    for sample in 0..3u64 {
        for (c, law) in [(0u64, "lyapunov"), (1, "dfl")] {
            let a = p.run_spec(sample * 2 + c);
            let b = p.run_spec((3 + sample) * 2 + c);
            assert_eq!((a.grid_index, b.grid_index), (0, 1));
            assert_eq!(a.config.controller.name(), law);
            assert_eq!(a.seed, b.seed, "gain values must share seeds");
            assert_eq!(a.axis_values[1], b.axis_values[1], "and random draws");
            if law == "lyapunov" {
                assert_eq!((k1(&a), k1(&b)), (Some(2.5), Some(3.0)));
                let g = a.config.controller.params::<Lyapunov>().unwrap();
                assert_eq!((g.k2, g.k6), (defaults.k2, defaults.k6));
            } else {
                assert_eq!(a.config.controller, b.config.controller);
                let kp = a.config.controller.params::<Dfl>().unwrap().kp;
                let drawn = a.axis_values.iter().find_map(|(ax, v)| match (ax, v) {
                    (AxisName::Gain(g), skidlab::experiment::AxisValue::Num(x))
                        if g.key() == "gains.dfl.kp.0" =>
                    {
                        Some(*x)
                    }
                    _ => None,
                });
                assert_eq!((Some(kp[0]), kp[1]), (drawn, 580.0));
            }
        }
    }
    // The delay grid is not a gain: its points have their own seeds, as before.
    assert_ne!(p.run_spec(0).seed, p.run_spec(12).seed);
    // `plan` says that DFL's runs repeat across Lyapunov's k1 (the random kp draw is no grid).
    assert_eq!(
        p.gain_notes(),
        ["gains.lyapunov.k1 changes only lyapunov's runs: the runs of dfl repeat at each of its 2 values (same seeds, same rows)"]
    );
}

/// The rows: the same for one thread, two, and three shards; a column per gain axis; DFL's
/// rows repeat across Lyapunov's k1 (the same runs), Lyapunov's do not.
#[test]
fn gain_sweeps_write_their_values_and_split_bit_identically() {
    let p = plan(GAINS).unwrap();
    let t = tempfile::tempdir().unwrap();
    let (one, two) = (t.path().join("one"), t.path().join("two"));
    sweep(&p, &one, Shard::ALL, 1);
    sweep(&p, &two, Shard::ALL, 2);
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let d = t.path().join(format!("s{k}"));
            sweep(&p, &d, Shard::new(k, 3).unwrap(), 2);
            d
        })
        .collect();
    // Interrupted after 7 runs, then resumed.
    let part = t.path().join("resumed");
    let flag = AtomicBool::new(false);
    let mut o = SweepOptions::new(&part);
    (o.chunk_runs, o.threads) = (5, Some(2));
    let stop = crate::common::StopAfter::new(7, &flag);
    assert!(run_sweep(&p, &o, &stop, &flag).unwrap().interrupted);
    o.resume = true;
    let r = run_sweep(&p, &o, &Quiet, &AtomicBool::new(false)).unwrap();
    assert!(r.complete && r.skipped > 0, "{r:?}");
    let (names, a) = rows(&[one]);
    assert!(a == rows(&[two]).1, "1 vs 2 threads differ");
    assert!(a == rows(&shards).1, "shards differ");
    assert!(a == rows(&[part]).1, "the resumed sweep differs");
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (k1, kp, rms, id) = (
        col("gains_lyapunov_k1"),
        col("gains_dfl_kp_0"),
        col("rms_error_m"),
        col("run_id"),
    );
    let num = |c: &Cell| match c {
        Cell::F64(v) => *v,
        other => panic!("{other:?}"),
    };
    for sample in 0..3usize {
        for c in 0..2usize {
            let (x, y) = (&a[sample * 2 + c], &a[(3 + sample) * 2 + c]);
            assert_eq!((num(&x[k1]), num(&y[k1])), (2.5, 3.0));
            assert_eq!(num(&x[kp]), num(&y[kp]));
            let same: Vec<usize> = (0..names.len())
                .filter(|&i| x[i] != y[i])
                .filter(|&i| i != id && i != k1)
                .filter(|&i| !["grid_index", "sample_id"].contains(&names[i].as_str()))
                .collect();
            if c == 1 {
                assert!(same.is_empty(), "DFL's rows differ in {same:?}");
            } else {
                assert_ne!(x[rms], y[rms], "k1 changed nothing");
            }
        }
    }
}

/// Nested tables, dotted keys and one quoted key are the same axis, with one identity; a file
/// that gives it twice is refused.
#[test]
fn a_gain_axis_is_written_nested_dotted_or_quoted() {
    let base = "name = 'g'\nseed = 1\nhorizon_s = 4.0\n[metrics]\nt_skip_s = 1.0\n";
    let forms = [
        "[axes.gains.lyapunov]\nk1 = [2.0, 3.0]\n",
        "[axes]\ngains.lyapunov.k1 = [2.0, 3.0]\n",
        "[axes]\n\"gains.lyapunov.k1\" = { values = [2.0, 3.0] }\n",
    ];
    let hashes: Vec<String> = forms
        .iter()
        .map(|f| plan(&format!("{base}{f}")).unwrap().hash)
        .collect();
    assert!(hashes.iter().all(|h| *h == hashes[0]), "{hashes:?}");
    let without = plan(base).unwrap().hash;
    assert_ne!(hashes[0], without);
    let twice = format!("{base}[axes]\n\"gains.lyapunov.k1\" = [2.0]\ngains.lyapunov.k1 = [3.0]\n");
    match plan(&twice).unwrap_err() {
        ExperimentError::Parse { message, .. } => {
            assert!(message.contains("given twice"), "{message}")
        }
        other => panic!("{other}"),
    }
}

/// Each bad gain axis names its key and says what to do; a value that the law refuses (an
/// unstable DFL design, a negative Lyapunov gain, a pole that k1 cannot go with) names the
/// value.
#[test]
fn bad_gain_axes_name_the_key_the_value_and_the_fix() {
    let base = "name = 'g'\nseed = 1\nhorizon_s = 4.0\n[metrics]\nt_skip_s = 1.0\n";
    let poles = "[gains.lyapunov_poles]\nlong = [-4, -4]\nk1 = 3\nyaw = [-4, -4, -4]\nk2 = 15.8\n";
    let cases: [(String, &str, &[&str]); 8] = [
        (
            "[axes]\ngains.lyapunov.k1 = [3.0, -1.0]\n".into(),
            "axes.gains.lyapunov.k1",
            &["value -1", "positive"],
        ),
        (
            "[axes]\ngains.dfl.kp.0 = [325.0, 3000.0]\n".into(),
            "axes.gains.dfl.kp.0",
            &["value 3000", "not Hurwitz"],
        ),
        (
            "[axes]\ngains.pid.kp = [1.0]\n".into(),
            "axes.gains.pid.kp",
            &["`pid` is not a key of [gains]", "lyapunov, dfl"],
        ),
        (
            "controllers = ['dfl']\n[axes]\ngains.lyapunov.k1 = [2.0]\n".into(),
            "axes.gains.lyapunov.k1",
            &["does not run", "add \"lyapunov\" to controllers"],
        ),
        (
            "[axes]\ngains.dfl.kp = [300.0]\n\"gains.dfl.kp.1\" = [500.0]\n".into(),
            "axes.gains.dfl.kp.1",
            &["also sets"],
        ),
        (
            "[axes]\ngains.lyapunov_poles.long = [-5.0]\n".into(),
            "axes.gains.lyapunov_poles.long",
            &["write [gains.lyapunov_poles] in full"],
        ),
        (
            format!("{poles}[axes]\ngains.lyapunov_poles.long = [-5.0, -2.0]\n"),
            "axes.gains.lyapunov_poles.long",
            &["value -2", "k1", "got 3"],
        ),
        (
            "[axes]\ngains.lyapunov.k9 = [1.0]\n".into(),
            "axes.gains.lyapunov.k9",
            &["no key `k9`", "k1, k2"],
        ),
    ];
    for (axes, key, says) in cases {
        // A top-level line (`controllers = …`) goes before the base's tables.
        let (top, axes) = match axes.strip_prefix("controllers") {
            Some(_) => axes.split_once('\n').unwrap(),
            None => ("", axes.as_str()),
        };
        let (k, m) = invalid(&format!("{top}\n{base}{axes}"));
        assert_eq!(k, key, "{axes}: {m}");
        for s in says {
            assert!(m.contains(s), "{axes}: `{s}` not in: {m}");
        }
    }
    // The poles themselves are an axis: a repeated longitudinal pole, placed from the table.
    let p = plan(&format!(
        "{base}{poles}[axes]\ngains.lyapunov_poles.long = [-5.0, -6.0]\n"
    ))
    .unwrap();
    let g = p
        .run_spec(2)
        .config
        .controller
        .params::<Lyapunov>()
        .copied();
    let placed = skidlab::control::LyapunovGains::from_poles([-6.0, -6.0], 3.0, [-4.0; 3], 15.8);
    assert_eq!(g, Some(placed.unwrap()));
}

/// A registered law's parameters are axes too, named from the registry.
#[test]
fn a_registered_laws_gain_is_an_axis() {
    let text = "name = 'k'\nseed = 2\nhorizon_s = 4.0\ncontrollers = ['kanayama']\n[metrics]\nt_skip_s = 1.0\n[axes]\ngains.kanayama.kv = [10.0, 25.0]\n";
    let reg = Registry::builtin().with_controller::<Kanayama>();
    let p = Plan::from_toml_with(text, "k.toml", &reg).unwrap();
    let kv = |id| {
        p.run_spec(id)
            .config
            .controller
            .params::<Kanayama>()
            .map(|k| k.kv)
    };
    assert_eq!((kv(0), kv(1)), (Some(10.0), Some(25.0)));
    let bad = text.replace("[10.0, 25.0]", "[0.0]");
    match Plan::from_toml_with(&bad, "k.toml", &reg).unwrap_err() {
        ExperimentError::Invalid { key, message, .. } => {
            assert_eq!(key, "axes.gains.kanayama.kv");
            assert!(
                message.contains("value 0") && message.contains("positive"),
                "{message}"
            );
        }
        other => panic!("{other}"),
    }
    // Without the law registered, the key is unknown, and the error says what [gains] holds.
    let (k, m) = match Plan::from_toml(text, "k.toml").unwrap_err() {
        ExperimentError::Invalid { key, message, .. } => (key, message),
        other => panic!("{other}"),
    };
    assert!(
        k == "controllers" || k.starts_with("axes.gains"),
        "{k}: {m}"
    );
}

/// The sensitivity of a law's error to its gains is one experiment file: random gain axes
/// are factors of a `[sensitivity]` design like any other, named by their key.
#[test]
fn gains_are_factors_of_a_sensitivity_design() {
    let text = r#"
name = "sa-gains"
seed = 5
horizon_s = 6.0
controllers = ["lyapunov"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
mass_error = { uniform = [-0.2, 0.2] }
gains.lyapunov.k1 = { uniform = [1.0, 5.0] }
[sensitivity]
base_samples = 16
"#;
    let t = tempfile::tempdir().unwrap();
    let (file, out) = (t.path().join("sa.toml"), t.path().join("sa"));
    std::fs::write(&file, text).unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let o = crate::common::skidlab()
        .args(["run", &s(&file), "--quiet", "--out", &s(&out)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", crate::common::text(&o));
    let o = crate::common::skidlab()
        .args(["sensitivity", "--format", "json", &s(&out)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", crate::common::text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Named as the rows name the factor, with its AB matrix as `sa_matrix` names it.
    assert_eq!(
        v["factors"],
        serde_json::json!(["mass_error", "gains_lyapunov_k1", "noise"]),
        "{v}"
    );
    assert_eq!(v["factor_matrices"][1], "AB:gains.lyapunov.k1", "{v}");
    // The k1 draws are in their column, inside the axis's range, and differ per base row.
    let (names, rows) = read_rows(&[out]).unwrap();
    let k = names.iter().position(|n| n == "gains_lyapunov_k1").unwrap();
    let k1: Vec<f64> = rows
        .iter()
        .map(|r| match r[k] {
            Cell::F64(v) => v,
            ref other => panic!("{other:?}"),
        })
        .collect();
    // N(d + 2) runs: the factors are mass_error, k1 and the noise.
    assert_eq!(k1.len(), 16 * (3 + 2));
    assert!(k1.iter().all(|v| (1.0..=5.0).contains(v)));
    assert!(k1.iter().any(|v| *v != k1[0]));
}

/// The independent check of what a gain axis does: its rows at k1 = v are exactly the rows of
/// the experiment that writes `k1 = v` in `[gains.lyapunov]` and has no gain axis (same seeds,
/// because gain axes do not enter them; same law, because both go through the registry).
#[test]
fn a_gain_value_gives_the_runs_of_the_file_that_writes_it() {
    let head = "name = 'pair'\nseed = 21\nhorizon_s = 6.0\nreplicates = 3\n[loop]\nnoise_scale = 1.0\nhold_s = 0.01\n[metrics]\nt_skip_s = 2.0\n";
    let swept = plan(&format!(
        "{head}[axes]\ndelay_s = [0.0, 0.02]\ngains.lyapunov.k1 = [2.5, 4.0]\n"
    ))
    .unwrap();
    let t = tempfile::tempdir().unwrap();
    sweep(&swept, &t.path().join("swept"), Shard::ALL, 2);
    let (names, all) = rows(&[t.path().join("swept")]);
    let k1 = names.iter().position(|x| x == "gains_lyapunov_k1").unwrap();
    let compared = [
        "seed",
        "controller",
        "delay_s",
        "replicate",
        "rms_error_m",
        "max_error_m",
        "final_error_m",
        "failed",
        "margin_m",
        "peak_torque_nm",
    ];
    // The compared columns of a row, by name.
    let pick = |names: &[String], r: &[Cell]| -> Vec<Cell> {
        compared
            .iter()
            .map(|n| r[names.iter().position(|x| x == n).unwrap()].clone())
            .collect()
    };
    for v in [2.5, 4.0] {
        let fixed = plan(&format!(
            "{head}[gains.lyapunov]\nk1 = {v:?}\n[axes]\ndelay_s = [0.0, 0.02]\n"
        ))
        .unwrap();
        let dir = t.path().join(format!("fixed-{v}"));
        sweep(&fixed, &dir, Shard::ALL, 1);
        let (fixed_names, fixed_rows) = rows(&[dir]);
        let ours: Vec<Vec<Cell>> = all
            .iter()
            .filter(|r| r[k1] == Cell::F64(v))
            .map(|r| pick(&names, r))
            .collect();
        let theirs: Vec<Vec<Cell>> = fixed_rows.iter().map(|r| pick(&fixed_names, r)).collect();
        assert_eq!(ours.len(), 12);
        assert!(
            ours == theirs,
            "k1 = {v}: the swept rows differ from the file's"
        );
    }
}
