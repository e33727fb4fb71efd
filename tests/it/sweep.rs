//! The runner: expansion, determinism across threads and shards, resume, output schema.

use crate::common::{rows_without_wall_time, sweep, StopAfter};
use skidlab::exec::{run_sweep, Quiet, Shard, SweepOptions};
use skidlab::experiment::{AxisValue, Plan};
use skidlab::store::dataset::{read_rows, Cell};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64};

/// A small but real sweep: short horizon, grid × random × replicates × both controllers.
const SMALL: &str = r#"
name = "small"
seed = 42
horizon_s = 8.0
replicates = 3
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
delay_s = { values = [0.0, 0.01] }
noise_scale = { values = [0.5, 1.5] }
mass_error = { uniform = [-0.2, 0.2] }
"#;

fn small() -> Plan {
    Plan::from_toml(SMALL, "small.toml").unwrap()
}

#[test]
fn expansion_counts_ids_and_paired_samples() {
    let p = small();
    assert_eq!(p.grid_points(), 4);
    assert_eq!(p.total_runs(), 4 * 3 * 2);
    // Controllers alternate; both runs of a sample share seed and random draws.
    let a = p.run_spec(10);
    let b = p.run_spec(11);
    assert_eq!(a.sample_id, 5);
    assert_eq!(a.sample_id, b.sample_id);
    assert_ne!(a.config.controller.name(), b.config.controller.name());
    assert_eq!(a.seed, b.seed);
    assert_eq!(
        a.config.plant.mass_kg.to_bits(),
        b.config.plant.mass_kg.to_bits()
    );
    // Grid: noise_scale (declared first in AxisName order) varies slowest; replicate fastest.
    assert_eq!((a.grid_index, a.replicate), (1, 2));
    assert_eq!(a.noise_scale, 0.5);
    assert_eq!(a.config.sampling.delay_s, 0.01);
    let last = p.run_spec(p.total_runs() - 1);
    assert_eq!(
        (
            last.grid_index,
            last.replicate,
            last.noise_scale,
            last.config.sampling.delay_s
        ),
        (3, 2, 1.5, 0.01)
    );
    // Random axes: reproducible, different across samples, inside the support.
    let masses: Vec<f64> = (0..p.total_runs())
        .step_by(2)
        .map(|id| p.run_spec(id).config.plant.mass_kg)
        .collect();
    let again: Vec<f64> = (0..p.total_runs())
        .step_by(2)
        .map(|id| small().run_spec(id).config.plant.mass_kg)
        .collect();
    assert_eq!(masses, again);
    let distinct: std::collections::HashSet<u64> = masses.iter().map(|m| m.to_bits()).collect();
    assert_eq!(distinct.len(), masses.len());
    assert!(masses
        .iter()
        .all(|m| *m >= 116.0 * 0.8 && *m <= 116.0 * 1.2));
    // Seeds differ between samples.
    assert_ne!(p.run_spec(0).seed, p.run_spec(2).seed);
}

#[test]
fn axis_order_in_the_file_does_not_matter() {
    let reordered = SMALL.replace(
        "delay_s = { values = [0.0, 0.01] }\nnoise_scale = { values = [0.5, 1.5] }",
        "noise_scale = { values = [0.5, 1.5] }\ndelay_s = { values = [0.0, 0.01] }",
    );
    let (a, b) = (small(), Plan::from_toml(&reordered, "r.toml").unwrap());
    for id in 0..a.total_runs() {
        assert_eq!(a.run_spec(id).config, b.run_spec(id).config);
    }
}

#[test]
fn grid_generators() {
    let p = Plan::from_toml(
        "name='g'\nseed=1\n[axes]\nd0_m = { linspace = [0.1, 0.3, 3] }\ntorque_limit_nm = { logspace = [10.0, 1000.0, 3] }\nreference = { values = ['circle', 'lissajous'] }\n",
        "g.toml",
    )
    .unwrap();
    assert_eq!(p.total_runs(), 3 * 3 * 2 * 2);
    let d0: Vec<AxisValue> = p
        .grid
        .iter()
        .find(|g| g.axis.key() == "d0_m")
        .unwrap()
        .values
        .clone();
    let d0: Vec<f64> = d0
        .iter()
        .map(|v| {
            if let AxisValue::Num(x) = v {
                *x
            } else {
                panic!()
            }
        })
        .collect();
    assert_eq!(d0.len(), 3);
    for (got, want) in d0.iter().zip([0.1, 0.2, 0.3]) {
        assert!((got - want).abs() < 1e-15, "{d0:?}");
    }
    let tl = &p
        .grid
        .iter()
        .find(|g| g.axis.key() == "torque_limit_nm")
        .unwrap()
        .values;
    match (&tl[0], &tl[1], &tl[2]) {
        (AxisValue::Num(a), AxisValue::Num(b), AxisValue::Num(c)) => {
            assert!(
                (a - 10.0).abs() < 1e-9 && (b - 100.0).abs() < 1e-9 && (c - 1000.0).abs() < 1e-9
            );
        }
        _ => panic!(),
    }
}

#[test]
fn same_rows_for_one_and_two_threads_and_three_shards() {
    let p = small();
    let t = tempfile::tempdir().unwrap();
    let one = t.path().join("one");
    let two = t.path().join("two");
    sweep(&p, &one, Shard::ALL, 1, 7);
    sweep(&p, &two, Shard::ALL, 2, 5);
    let shard_dirs: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let d = t.path().join(format!("s{k}"));
            sweep(&p, &d, Shard::new(k, 3).unwrap(), 2, 4);
            d
        })
        .collect();
    let a = rows_without_wall_time(&[one]);
    let b = rows_without_wall_time(&[two]);
    let c = rows_without_wall_time(&shard_dirs);
    assert_eq!(a.1.len(), 24);
    assert!(a.1 == b.1, "1 vs 2 threads differ");
    assert!(a.1 == c.1, "sharded rows differ from unsharded");
    // Shards may also share one directory.
    let shared = t.path().join("shared");
    for k in 1..=3 {
        sweep(&p, &shared, Shard::new(k, 3).unwrap(), 1, 3);
    }
    assert!(rows_without_wall_time(&[shared]).1 == a.1);
}

#[test]
fn interrupted_and_killed_sweeps_resume_to_exactly_the_full_result() {
    let p = small();
    let t = tempfile::tempdir().unwrap();
    let full = t.path().join("full");
    sweep(&p, &full, Shard::ALL, 2, 4);

    let part = t.path().join("part");
    let flag = AtomicBool::new(false);
    let mut o = SweepOptions::new(&part);
    o.chunk_runs = 4;
    o.threads = Some(2);
    let r = run_sweep(
        &p,
        &o,
        &StopAfter {
            after: 9,
            seen: AtomicU64::new(0),
            flag: &flag,
        },
        &flag,
    )
    .unwrap();
    assert!(r.interrupted && !r.complete);
    assert_eq!(r.simulated, 12, "stops after the chunk in flight");
    // Simulate a kill -9 mid-write and a torn file: a stray temporary and a truncated part.
    let parts = skidlab::store::dataset::part_files(&part).unwrap();
    std::fs::write(
        part.join(".part-s0001of0001-c000004.parquet.tmp"),
        b"half a file",
    )
    .unwrap();
    let torn = &parts[2];
    let bytes = std::fs::read(torn).unwrap();
    std::fs::write(torn, &bytes[..bytes.len() / 2]).unwrap();

    // Without --resume the directory is not touched.
    let err = run_sweep(&p, &o, &Quiet, &AtomicBool::new(false)).unwrap_err();
    assert!(err.to_string().contains("--resume"), "{err}");

    o.resume = true;
    o.chunk_runs = 999; // ignored on resume: the manifest's chunking is kept
    let r = run_sweep(&p, &o, &Quiet, &AtomicBool::new(false)).unwrap();
    assert!(r.complete);
    assert_eq!(r.skipped, 8, "two intact chunks kept");
    assert_eq!(r.simulated, 16);
    assert!(!part.join(".part-s0001of0001-c000004.parquet.tmp").exists());
    let a = rows_without_wall_time(&[full]);
    let b = rows_without_wall_time(std::slice::from_ref(&part));
    assert!(
        a.1 == b.1,
        "resumed sweep differs from the uninterrupted one"
    );
    // Resuming a complete sweep does nothing.
    let r = run_sweep(&p, &o, &Quiet, &AtomicBool::new(false)).unwrap();
    assert_eq!((r.simulated, r.complete), (0, true));
}

#[test]
fn a_different_experiment_is_refused_in_the_same_directory() {
    let t = tempfile::tempdir().unwrap();
    sweep(&small(), t.path(), Shard::ALL, 1, 100);
    let other = Plan::from_toml(&SMALL.replace("seed = 42", "seed = 43"), "other.toml").unwrap();
    let mut o = SweepOptions::new(t.path());
    o.resume = true;
    let err = run_sweep(&other, &o, &Quiet, &AtomicBool::new(false)).unwrap_err();
    assert!(err.to_string().contains("different experiment"), "{err}");
    // The message names what differs.
    assert!(err.to_string().contains("they differ in `seed`"), "{err}");
    let other = SMALL
        .replace("replicates = 3", "replicates = 2")
        .replace("[0.5, 1.5]", "[0.5, 2.5]");
    let other = Plan::from_toml(&other, "other.toml").unwrap();
    let err = run_sweep(&other, &o, &Quiet, &AtomicBool::new(false)).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("`axes.noise_scale.values[1]` and `replicates`"),
        "{msg}"
    );
}

/// The identity is the resolved plan's, not the text's: a comment, a reordered key or a
/// default spelt out does not block `--resume`, and the rows are those of
/// the uninterrupted sweep; the manifest keeps the text the shard started with.
#[test]
fn an_edited_but_equivalent_file_resumes() {
    let t = tempfile::tempdir().unwrap();
    let (full, part) = (t.path().join("full"), t.path().join("part"));
    sweep(&small(), &full, Shard::ALL, 2, 4);
    // Part of the shard, then stop (a cancel flag raised by the observer).
    let flag = AtomicBool::new(false);
    let mut o = SweepOptions::new(&part);
    o.chunk_runs = 4;
    o.threads = Some(2);
    let stop = StopAfter {
        after: 9,
        seen: AtomicU64::new(0),
        flag: &flag,
    };
    let r = run_sweep(&small(), &o, &stop, &flag).unwrap();
    assert!(r.interrupted && !r.complete);
    let edited = format!(
        "# the same sweep, commented\n{}",
        SMALL
            .replace(
                "delay_s = { values = [0.0, 0.01] }",
                "delay_s = [0.0, 0.01]   # ms grid"
            )
            .replace("horizon_s = 8.0", "horizon_s = 8.0\nstep_s = 0.005")
    );
    let edited = Plan::from_toml(&edited, "edited.toml").unwrap();
    assert_ne!(edited.text_hash, small().text_hash);
    assert_eq!(edited.hash, small().hash);
    o.resume = true;
    let r = run_sweep(&edited, &o, &Quiet, &AtomicBool::new(false)).unwrap();
    assert!(r.complete && r.skipped > 0, "{r:?}");
    // The closing tallies cover the whole shard: the runs on disk before, and this process's
    //, equal to an uninterrupted sweep's.
    let whole = skidlab::exec::ControllerTally::sum(&r.on_disk, &r.by_controller);
    let fresh = run_sweep(
        &small(),
        &SweepOptions::new(t.path().join("fresh")),
        &Quiet,
        &AtomicBool::new(false),
    )
    .unwrap();
    assert!(r.on_disk.iter().map(|t| t.runs).sum::<u64>() == r.skipped);
    for (w, f) in whole.iter().zip(&fresh.by_controller) {
        assert_eq!(
            (&w.controller, w.runs, w.failures),
            (&f.controller, f.runs, f.failures)
        );
        assert!(
            (w.rms_sum - f.rms_sum).abs() <= 1e-12 * f.rms_sum.abs().max(1.0),
            "{w:?} {f:?}"
        );
    }
    assert_eq!(
        rows_without_wall_time(&[full]).1,
        rows_without_wall_time(std::slice::from_ref(&part)).1
    );
    let m = std::fs::read_to_string(part.join("_manifest-s0001of0001.json")).unwrap();
    assert!(
        m.contains(&format!(
            "\"experiment_text_hash\": \"{}\"",
            small().text_hash
        )),
        "{m}"
    );
}

#[test]
fn failing_and_invalid_runs_are_rows() {
    // DFL with a long delay diverges; a normal mass error can draw an impossible (negative)
    // plant mass: both are failure rows, the sweep completes.
    let text = "name='f'\nseed=3\nhorizon_s=8.0\nreplicates=40\ncontrollers=['dfl']\n[loop]\nhold_s=0.01\ndelay_s=0.02\n[metrics]\nt_skip_s=1.0\n[axes]\nmass_error = { normal = [0.0, 0.6] }\n";
    let p = Plan::from_toml(text, "f.toml").unwrap();
    let t = tempfile::tempdir().unwrap();
    sweep(&p, t.path(), Shard::ALL, 2, 16);
    let (names, rows) = read_rows(&[t.path().to_path_buf()]).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    assert_eq!(rows.len(), 40);
    assert!(rows.iter().all(|r| r[col("failed")] == Cell::Bool(true)));
    let reasons: std::collections::HashSet<String> = rows
        .iter()
        .map(|r| match &r[col("failure_reason")] {
            Cell::Str(s) => s.clone(),
            other => panic!("{other:?}"),
        })
        .collect();
    assert!(reasons.contains("invalid_parameters"), "{reasons:?}");
    assert!(
        reasons.contains("error_exceeded") || reasons.contains("non_finite_state"),
        "{reasons:?}"
    );
}

#[test]
fn traces_of_chosen_runs_are_written() {
    let t = tempfile::tempdir().unwrap();
    let mut o = SweepOptions::new(t.path());
    o.traces = vec![3];
    run_sweep(&small(), &o, &Quiet, &AtomicBool::new(false)).unwrap();
    let f = t.path().join("_traces/run-00000003.parquet");
    assert!(f.exists());
    // The traced run's row equals what an untraced run gives.
    let (names, rows) = rows_without_wall_time(&[t.path().to_path_buf()]);
    let rms = names.iter().position(|n| n == "rms_error_m").unwrap();
    let spec = small().run_spec(3);
    let m = skidlab::sim::run(spec.prepared.as_ref().unwrap(), spec.seed);
    assert_eq!(rows[3][rms], Cell::F64(m.rms_error));
}

/// The output schema is a contract with notebooks: pinned here. Change it only on purpose and
/// bump `record::SCHEMA_VERSION`.
#[test]
fn output_schema_is_pinned() {
    use arrow_schema::DataType::*;
    let s = skidlab::exec::record::schema_of(&skidlab::experiment::Plan::builtin_default());
    let got: Vec<(String, arrow_schema::DataType, bool)> = s
        .fields()
        .iter()
        .map(|f| (f.name().clone(), f.data_type().clone(), f.is_nullable()))
        .collect();
    let f = |n: &str| (n.to_string(), Float64, false);
    // Categories: dictionary-encoded strings with 32-bit keys (pandas `category`).
    let cat = Dictionary(Box::new(Int32), Box::new(Utf8));
    let mut want = vec![
        ("run_id".to_string(), UInt64, false),
        ("sample_id".into(), UInt64, false),
        ("grid_index".into(), UInt64, false),
        ("replicate".into(), UInt64, false),
        ("round".into(), UInt64, false),
        ("sa_matrix".into(), cat.clone(), true),
        ("sa_base".into(), UInt64, true),
        ("ss_level".into(), UInt64, true),
        ("ss_chain".into(), UInt64, true),
        ("ss_step".into(), UInt64, true),
        ("ss_parent".into(), UInt64, true),
        ("seed".into(), UInt64, false),
        ("controller".into(), cat.clone(), false),
        ("reference".into(), cat.clone(), false),
        ("plant_model".into(), cat.clone(), false),
        ("integrator".into(), cat.clone(), false),
        ("friction_law".into(), cat.clone(), false),
    ];
    for n in [
        "noise_scale",
        "sigma_x_m",
        "sigma_y_m",
        "sigma_theta_rad",
        "sigma_xdot_mps",
        "sigma_ydot_mps",
        "sigma_thetadot_radps",
        "step_s",
        "hold_s",
        "delay_s",
        "horizon_s",
        "t_skip_s",
        "e_fail_m",
    ] {
        want.push(f(n));
    }
    want.push(f("torque_limit_nm"));
    for n in [
        "plant_mass_kg",
        "nominal_mass_kg",
        "mass_error",
        "mass_error_kg",
        "plant_inertia_kgm2",
        "nominal_inertia_kgm2",
        "inertia_error",
        "plant_d0_m",
        "d0_m",
        "rolling_friction",
        "lateral_friction",
        "plant_rolling_friction",
        "plant_lateral_friction",
        "nominal_rolling_friction",
        "nominal_lateral_friction",
        "x0_offset_m",
        "y0_offset_m",
        "theta0_offset_rad",
        "x0_m",
        "y0_m",
        "theta0_rad",
        "rms_error_m",
        "max_error_m",
        "final_error_m",
        "margin_m",
    ] {
        want.push(f(n));
    }
    want.push(("failed".into(), Boolean, false));
    want.push(("failure_reason".into(), cat.clone(), true));
    want.push(("failure_rule".into(), cat.clone(), true));
    want.push(("failed_at_start".into(), Boolean, false));
    want.push(("failure_detail".into(), Utf8, true));
    want.push(("failure_time_s".into(), Float64, true));
    for n in [
        "peak_torque_nm",
        "mean_abs_torque_nm",
        "saturated_fraction",
        "icr_outside_fraction",
    ] {
        want.push(f(n));
    }
    want.push(("dfl_guard_hits".into(), UInt64, false));
    want.push(f("simulated_s"));
    want.push(f("wall_time_s"));
    assert_eq!(got, want);
    // And the files on disk carry it.
    let t = tempfile::tempdir().unwrap();
    sweep(&small(), t.path(), Shard::ALL, 1, 100);
    let (names, _) = read_rows(&[t.path().to_path_buf()]).unwrap();
    assert_eq!(names, want.iter().map(|w| w.0.clone()).collect::<Vec<_>>());
}

/// The runner simulates in SIMD batches; every run's record equals the run simulated alone
/// (only the wall time differs).
#[test]
fn batched_records_equal_runs_simulated_alone() {
    use skidlab::exec::{simulate_run, simulate_runs};
    let p = small();
    let ids: Vec<u64> = (0..p.total_runs()).collect();
    let batched = simulate_runs(&p, &ids, &Default::default());
    assert_eq!(batched.len(), ids.len());
    for (id, (rec, trace)) in ids.iter().zip(batched) {
        assert!(trace.is_none());
        let (alone, _) = simulate_run(&p, *id, false);
        assert_eq!(rec.spec.run_id, *id);
        let bits = |m: &skidlab::sim::RunMetrics| {
            format!(
                "{:?}",
                [m.rms_error, m.max_error, m.final_error, m.peak_torque_nm]
            ) + &format!(
                "{:?}",
                (m.failed, m.failure_time_s, m.counters, m.simulated_s)
            )
        };
        assert_eq!(bits(&rec.metrics), bits(&alone.metrics), "run {id}");
    }
}

/// Designs: a Sobol' or Latin hypercube sweep gives the same rows on one and
/// two threads, in three shards and after an interrupted run is resumed; and each grid point's
/// replicates are the design's points (one per stratum of every random axis).
#[test]
fn designed_sweeps_are_deterministic_and_stratified() {
    for (design, replicates) in [("sobol", 4u64), ("lhs", 3)] {
        let text = SMALL
            .replace(
                "replicates = 3",
                &format!("replicates = {replicates}\ndesign = \"{design}\""),
            )
            .replace(
                "mass_error = { uniform = [-0.2, 0.2] }",
                "mass_error = { uniform = [-0.2, 0.2] }\ninertia_error = { normal = [0.0, 0.1] }",
            );
        let p = Plan::from_toml(&text, "designed.toml").unwrap();
        let t = tempfile::tempdir().unwrap();
        let one = t.path().join("one");
        sweep(&p, &one, Shard::ALL, 1, 7);
        let two = t.path().join("two");
        sweep(&p, &two, Shard::ALL, 2, 5);
        let shards: Vec<PathBuf> = (1..=3)
            .map(|k| {
                let d = t.path().join(format!("s{k}"));
                sweep(&p, &d, Shard::new(k, 3).unwrap(), 2, 4);
                d
            })
            .collect();
        let part = t.path().join("part");
        let flag = AtomicBool::new(false);
        let mut o = SweepOptions::new(&part);
        o.chunk_runs = 4;
        let stop = StopAfter {
            after: 5,
            seen: AtomicU64::new(0),
            flag: &flag,
        };
        assert!(run_sweep(&p, &o, &stop, &flag).unwrap().interrupted);
        o.resume = true;
        assert!(
            run_sweep(&p, &o, &Quiet, &AtomicBool::new(false))
                .unwrap()
                .complete
        );
        let (names, a) = rows_without_wall_time(&[one]);
        for other in [vec![two], shards, vec![part]] {
            assert!(
                rows_without_wall_time(&other).1 == a,
                "{design}: rows differ"
            );
        }
        // Per grid point, the replicates' mass errors fall one per stratum of [-0.2, 0.2].
        let col = |n: &str| names.iter().position(|c| c == n).unwrap();
        let (g, m, c) = (col("grid_index"), col("mass_error"), col("controller"));
        let mut by_point: std::collections::BTreeMap<u64, Vec<f64>> = Default::default();
        for r in a.iter().filter(|r| r[c] == Cell::Str("lyapunov".into())) {
            let (Cell::U64(gi), Cell::F64(v)) = (&r[g], &r[m]) else {
                panic!("types")
            };
            by_point.entry(*gi).or_default().push(*v);
        }
        for (gi, vs) in &by_point {
            let mut strata: Vec<u64> = vs
                .iter()
                .map(|v| ((v + 0.2) / 0.4 * replicates as f64) as u64)
                .collect();
            strata.sort();
            assert_eq!(
                strata,
                (0..replicates).collect::<Vec<_>>(),
                "{design}, grid point {gi}: {vs:?}"
            );
        }
    }
    // A Sobol' design needs a power of two; the error names the key and the fix.
    let bad = SMALL.replace("replicates = 3", "replicates = 3\ndesign = \"sobol\"");
    let e = Plan::from_toml(&bad, "bad.toml").unwrap_err().to_string();
    assert!(
        e.contains("`replicates`") && e.contains("use 2 or 4"),
        "{e}"
    );
}

/// the failure margin g = e_fail − max error is a column, negative exactly
/// for the runs that failed by their error, −∞ for a non-finite state, NaN for a run never
/// simulated; positive for every run that did not fail.
#[test]
fn the_failure_margin_is_negative_exactly_when_a_run_fails() {
    let p = small();
    let t = tempfile::tempdir().unwrap();
    sweep(&p, t.path(), Shard::ALL, 2, 8);
    let (names, rows) = rows_without_wall_time(&[t.path().to_path_buf()]);
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let f = |r: &Vec<Cell>, n: &str| match r[col(n)] {
        Cell::F64(v) => v,
        ref o => panic!("{n}: {o:?}"),
    };
    let (mut failed, mut ok) = (0, 0);
    for r in &rows {
        let g = f(r, "margin_m");
        let reason = &r[col("failure_reason")];
        match reason {
            Cell::Str(s) if s == "non_finite_state" => assert_eq!(g, f64::NEG_INFINITY),
            Cell::Str(s) if s == "invalid_parameters" => assert!(g.is_nan()),
            Cell::Str(_) => {
                failed += 1;
                assert!(g < 0.0, "a failed run has g = {g}");
            }
            _ => {
                ok += 1;
                assert!(g > 0.0, "a run that did not fail has g = {g}");
                assert_eq!(
                    g.to_bits(),
                    (f(r, "e_fail_m") - f(r, "max_error_m")).to_bits()
                );
            }
        }
    }
    assert!(failed > 0 && ok > 0, "{failed} failed, {ok} not");
}
