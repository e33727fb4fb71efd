//! The extension point end to end: `examples/custom_controller.rs` registers a third law, and
//! the unchanged commands (run, summarize, check, replay, plan, simulate) work for it.

use crate::common;

use crate::example_law as example;

use common::{rows, text};
use skidlab::store::dataset::{read_rows, Cell};
use std::path::PathBuf;
use std::process::Command;

/// The example binary, which `cargo test` builds next to the test binaries.
fn example() -> Command {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
    let path: PathBuf = dir
        .join("examples")
        .join(format!("custom_controller{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.exists(),
        "{} is missing: `cargo test` builds examples; run it rather than one test binary alone",
        path.display()
    );
    Command::new(path)
}

/// The paper's cells, short: three laws, both references, with and without noise and delay.
const SHORT: &str = r#"
name = "three_short"
seed = 5
horizon_s = 8.0
controllers = ["lyapunov", "dfl", "kanayama"]
replicates = 3
[metrics]
t_skip_s = 2.0
[gains.kanayama]
kv = 25.0
[axes]
reference = { values = ["circle", "lissajous"] }
noise_scale = { values = [0.0, 1.0] }
delay_s = { values = [0.0, 0.01] }
"#;

fn run(dir: &std::path::Path, file: &std::path::Path, threads: &str) {
    let o = example()
        .args(["run", file.to_str().unwrap(), "--quiet", "-j", threads])
        .args(["--chunk-runs", "16", "-o", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_third_law_runs_through_every_command_and_is_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("three.toml");
    std::fs::write(&file, SHORT).unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run(&a, &file, "1");
    run(&b, &file, "2");

    // Rows are well-formed: 8 cells × 3 replicates × 3 laws, each law a third, its counter a
    // column of its own that other laws' rows hold 0 in.
    let (names, all) = read_rows(std::slice::from_ref(&a)).unwrap();
    assert_eq!(all.len(), 72);
    let col = |n: &str| {
        names
            .iter()
            .position(|c| c == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let (ctrl, rev, guard, rms, failed) = (
        col("controller"),
        col("kanayama_reversed_updates"),
        col("dfl_guard_hits"),
        col("rms_error_m"),
        col("failed"),
    );
    let of = |law: &'static str| all.iter().filter(move |r| r[ctrl] == Cell::Str(law.into()));
    assert_eq!(of("kanayama").count(), 24);
    assert!(of("lyapunov")
        .chain(of("dfl"))
        .all(|r| r[rev] == Cell::U64(0)));
    assert!(of("kanayama")
        .chain(of("lyapunov"))
        .all(|r| r[guard] == Cell::U64(0)));
    // The law tracks: no failure and centimetre-level RMS error without noise or delay on the
    // circle (the paper's two laws reach 1 cm there).
    for r in of("kanayama") {
        assert_eq!(r[failed], Cell::Bool(false), "{r:?}");
        match r[rms] {
            Cell::F64(e) => assert!(e.is_finite() && e < 0.5, "{r:?}"),
            ref c => panic!("rms {c:?}"),
        }
    }
    // Bit-identical whatever the thread count (wall time aside).
    assert_eq!(rows(&a), rows(&b));

    // The unchanged commands, on the third law's rows.
    let ok = |args: &[&str]| {
        let o = example().args(args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", text(&o));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let a_s = a.to_str().unwrap();
    let summary = ok(&["summarize", a_s, "--format", "csv"]);
    assert!(summary.contains("kanayama"), "{summary}");
    ok(&["check", a_s]);
    // Run ids cycle through the laws in file order: id 2 is the first kanayama run.
    let replay = ok(&["replay", a_s, "2", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&replay).unwrap();
    assert_eq!(v["matches"], true, "{replay}");
    let plan = ok(&["plan", file.to_str().unwrap()]);
    assert!(plan.contains("kanayama"), "{plan}");
    let sim = ok(&[
        "simulate",
        "--controller",
        "kanayama",
        "--horizon",
        "5",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&sim).unwrap();
    assert!(v["kanayama_reversed_updates"].is_u64(), "{sim}");
}

#[test]
fn the_plain_binary_refuses_an_unknown_law_and_lists_the_registered_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("three.toml");
    std::fs::write(&file, SHORT).unwrap();
    let o = common::skidlab()
        .args(["plan", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("gains.kanayama") && t.contains("lyapunov, "),
        "{t}"
    );
    // Without the gains table, the name itself is the error.
    std::fs::write(&file, SHORT.replace("[gains.kanayama]\nkv = 25.0\n", "")).unwrap();
    let o = common::skidlab()
        .args(["plan", file.to_str().unwrap()])
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("controllers")
            && t.contains("unknown controller 'kanayama'; registered: lyapunov, dfl"),
        "{t}"
    );
}

#[test]
fn the_third_law_is_bit_identical_batched_and_alone() {
    use skidlab::sim::{run, run_batch_with, ControllerSpec, RunConfig, Simd, PAPER_SIGMA};
    let law = ControllerSpec::paper::<example::Kanayama>();
    let jobs: Vec<(skidlab::sim::PreparedRun, u64)> = (0..6u64)
        .map(|k| {
            let mut c =
                RunConfig::paper(law.clone(), skidlab::reference::ReferenceSpec::lissajous());
            c.metrics.horizon_s = 6.0;
            c.metrics.t_skip_s = 1.0;
            c.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * (k as f64) * 0.5);
            c.initial_state[0] += 0.1 * k as f64;
            (c.prepare().unwrap(), 100 + k)
        })
        .collect();
    let refs: Vec<_> = jobs.iter().map(|(p, s)| (p, *s)).collect();
    let bits = |m: &skidlab::sim::RunMetrics| {
        (
            m.rms_error.to_bits(),
            m.max_error.to_bits(),
            m.peak_torque_nm.to_bits(),
            m.counters,
        )
    };
    for simd in [Simd::Best, Simd::Baseline] {
        let batched = run_batch_with(&refs, simd);
        for ((p, s), b) in jobs.iter().zip(&batched) {
            assert_eq!(bits(&run(p, *s)), bits(b), "seed {s}, {simd:?}");
        }
    }
    // Its parameters are validated with the key named.
    let bad = example::KanayamaParams {
        kv: -1.0,
        ..Default::default()
    };
    assert_eq!(
        ControllerSpec::new::<example::Kanayama>(bad)
            .unwrap_err()
            .param,
        "kv"
    );
}
