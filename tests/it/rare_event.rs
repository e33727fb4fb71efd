//! `[rare_event]` experiments as a user runs them: subset simulation that does not depend on
//! the thread count, resumes bit-identically after an interruption or a kill between a part and
//! its record, refuses a corrupted part, replays any run bit for bit, and — on the simulator —
//! agrees with a 10⁶-run brute-force Monte Carlo estimate.

use crate::common::{skidlab, text};
use skidlab::exec::rare_event::{
    read_state, run_rare_event, RareEventObserver, RareEventOptions, RareEventState,
};
use skidlab::exec::Quiet;
use skidlab::experiment::Plan;
use skidlab::store::dataset::{read_rows, Cell};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Two cells (noise ×2 and ×2.5, the mass error random), the Lyapunov law in 8 s runs with a
/// 30 ms delay: p ≈ 4·10⁻³ and 4·10⁻² at N = 100, three and two levels.
const EXP: &str = r#"
name = "rare-t"
seed = 4
horizon_s = 8.0
controllers = ["lyapunov"]
[loop]
hold_s = 0.01
delay_s = 0.03
[metrics]
t_skip_s = 2.0
e_fail_m = 1.0
[axes]
noise_scale = { values = [2.0, 2.5] }
mass_error = { uniform = [-0.2, 0.2] }
[rare_event]
samples_per_level = 100
max_levels = 6
"#;

fn plan() -> Plan {
    Plan::from_toml(EXP, "rare.toml").unwrap()
}

fn opts(dir: &Path, threads: usize, resume: bool) -> RareEventOptions {
    RareEventOptions {
        out_dir: dir.to_path_buf(),
        threads: Some(threads),
        resume,
        shard: skidlab::store::Shard::ALL,
    }
}

/// The rows by run id, wall time blanked.
fn rows(dir: &Path) -> Vec<Vec<Cell>> {
    let (names, mut rows) = read_rows(&[dir.to_path_buf()]).unwrap();
    let w = names.iter().position(|n| n == "wall_time_s").unwrap();
    let id = names.iter().position(|n| n == "run_id").unwrap();
    for r in &mut rows {
        r[w] = Cell::Null;
    }
    rows.sort_by_key(|r| match r[id] {
        Cell::U64(i) => i,
        _ => panic!("run ids are u64"),
    });
    rows
}

/// What must not depend on how the run went: the estimates and the parts' rows.
fn outcome(dir: &Path) -> (Vec<String>, Vec<Vec<Cell>>) {
    let s: RareEventState = read_state(dir).unwrap().unwrap();
    assert_eq!(s.status, skidlab::store::Status::Complete);
    let est = s
        .cells
        .iter()
        .map(|c| serde_json::to_string(&c.result).unwrap())
        .collect();
    (est, rows(dir))
}

/// `skidlab replay DIR ID` of the first row that `pick` chooses (given the row and the index
/// of a column by name) re-simulates it bit for bit.
fn replays_bit_for_bit(dir: &Path, pick: impl Fn(&[Cell], &dyn Fn(&str) -> usize) -> bool) {
    let (names, all) = read_rows(&[dir.to_path_buf()]).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let id = all
        .iter()
        .find(|r| pick(r, &col))
        .map(|r| match r[col("run_id")] {
            Cell::U64(i) => i,
            _ => unreachable!(),
        })
        .expect("a row to replay");
    let o = skidlab()
        .args(["replay", dir.to_str().unwrap(), &id.to_string()])
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success() && t.contains("bit for bit"), "{t}");
}

/// `skidlab summarize DIRS --format json`, which must succeed.
fn summarize_json(dirs: &[&str]) -> serde_json::Value {
    let mut args = vec!["summarize"];
    args.extend(dirs);
    args.extend(["--format", "json"]);
    let o = skidlab().args(&args).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `skidlab summarize DIR --plots PLOTS`, which must succeed; returns PLOTS.
fn summarize_plots(dir: &str, plots: &Path) -> std::path::PathBuf {
    let o = skidlab()
        .args(["summarize", dir, "--plots", plots.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    plots.to_path_buf()
}

/// Stops the run after `n` steps.
struct StopAfter<'a>(usize, &'a AtomicBool, AtomicUsize);
impl RareEventObserver for StopAfter<'_> {
    fn on_step(&self, _p: &skidlab::exec::search::SearchProgress) {
        if self.2.fetch_add(1, Ordering::SeqCst) + 1 == self.0 {
            self.1.store(true, Ordering::SeqCst);
        }
    }
}

/// One thread or two, in one go or stopped after 4 and after 13 steps and resumed, or with the
/// state file's last part entry lost (a kill between the part's rename and its record): the
/// same rows and estimates, bit for bit. The estimates are sane: every cell reached g ≤ 0
/// through at least two levels, and the rows carry their level, chain and parent.
#[test]
fn rare_event_runs_are_deterministic_and_resume_bit_identically() {
    let plan = plan();
    let tmp = tempfile::tempdir().unwrap();
    let never = AtomicBool::new(false);
    let one = tmp.path().join("one");
    let r = run_rare_event(&plan, &opts(&one, 1, false), &Quiet, &never).unwrap();
    assert!(r.complete && r.skipped == 0);
    let want = outcome(&one);
    let state = read_state(&one).unwrap().unwrap();
    for c in &state.cells {
        let e = c.result.as_ref().unwrap();
        assert!(e.reached && e.levels.len() >= 2, "{e:?}");
        assert!(e.probability > 1e-4 && e.probability < 0.1, "{e:?}");
    }
    let two = tmp.path().join("two");
    run_rare_event(&plan, &opts(&two, 2, false), &Quiet, &never).unwrap();
    assert_eq!(outcome(&two), want, "two threads");

    let stopped = tmp.path().join("stopped");
    for n in [4, 13] {
        let flag = AtomicBool::new(false);
        let obs = StopAfter(n - 4 * (n > 4) as usize, &flag, AtomicUsize::new(0));
        let r = run_rare_event(&plan, &opts(&stopped, 2, n > 4), &obs, &flag).unwrap();
        assert!(r.interrupted && !r.complete, "stopped after {n}");
        assert_eq!(
            read_state(&stopped).unwrap().unwrap().status,
            skidlab::store::Status::Interrupted
        );
    }
    // Without --resume an existing run is refused.
    let e = run_rare_event(&plan, &opts(&stopped, 1, false), &Quiet, &never).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");
    let r = run_rare_event(&plan, &opts(&stopped, 1, true), &Quiet, &never).unwrap();
    assert!(r.complete && r.skipped > 0);
    assert_eq!(outcome(&stopped), want, "stopped twice and resumed");

    // The last part on disk but not in the state file: redone and replaced.
    let lost = tmp.path().join("lost");
    let flag = AtomicBool::new(false);
    let obs = StopAfter(6, &flag, AtomicUsize::new(0));
    run_rare_event(&plan, &opts(&lost, 1, false), &obs, &flag).unwrap();
    let path = lost.join(skidlab::exec::rare_event::STATE_FILE);
    let mut s: RareEventState = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let dropped = s.parts.pop().unwrap();
    s.runs -= dropped.rows;
    std::fs::write(&path, serde_json::to_vec(&s).unwrap()).unwrap();
    assert!(lost.join("runs").join(&dropped.file).exists());
    run_rare_event(&plan, &opts(&lost, 1, true), &Quiet, &never).unwrap();
    assert_eq!(outcome(&lost), want, "a part written but not recorded");

    // Level and chain columns: level 0 has no parent, later levels name a run of the level
    // before or of their own chain.
    let (names, all) = read_rows(std::slice::from_ref(&one)).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let levels: std::collections::BTreeSet<u64> = all
        .iter()
        .map(|r| match r[col("ss_level")] {
            Cell::U64(l) => l,
            ref c => panic!("ss_level {c:?}"),
        })
        .collect();
    assert_eq!(levels.len(), 3, "levels 0, 1, 2 of the first cell");
    for r in &all {
        let parent = &r[col("ss_parent")];
        match r[col("ss_level")] {
            Cell::U64(0) => assert_eq!(*parent, Cell::Null),
            _ => assert!(
                matches!(parent, Cell::U64(p) if *p < match r[col("run_id")] { Cell::U64(i) => i, _ => 0 })
            ),
        }
    }
}

/// A part whose bytes changed is found on resume, named, and moved (bytes intact) into
/// `_corrupt/` with every later part; their steps are redone, and the rows then equal an
/// uninterrupted run's (it used to be refused with advice that did not help).
#[test]
fn a_corrupted_part_is_redone_on_resume() {
    let plan = plan();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let flag = AtomicBool::new(false);
    let obs = StopAfter(3, &flag, AtomicUsize::new(0));
    run_rare_event(&plan, &opts(&dir, 1, false), &obs, &flag).unwrap();
    let part = dir.join("runs").join("part-ss-b000001.parquet");
    let mut bytes = std::fs::read(&part).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&part, &bytes).unwrap();
    let report =
        run_rare_event(&plan, &opts(&dir, 1, true), &Quiet, &AtomicBool::new(false)).unwrap();
    let (file, why) = report.redone_from.expect("the corrupt part is reported");
    assert!(
        file == "part-ss-b000001.parquet" && why.contains("SHA-256"),
        "{file}: {why}"
    );
    let kept: Vec<Vec<u8>> = std::fs::read_dir(dir.join("_corrupt"))
        .unwrap()
        .map(|e| std::fs::read(e.unwrap().path()).unwrap())
        .collect();
    assert!(kept.contains(&bytes), "the corrupt part is kept as it was");
    let clean = tmp.path().join("clean");
    run_rare_event(
        &plan,
        &opts(&clean, 1, false),
        &Quiet,
        &AtomicBool::new(false),
    )
    .unwrap();
    assert!(rows(&dir) == rows(&clean), "redone rows differ");
}

/// Through the binary: `run` on a `[rare_event]` file, `summarize` (table and JSON) and
/// `replay` of a level-2 run (its normals rebuilt from the chain) equal to the stored row.
#[test]
fn run_summarize_and_replay_through_the_cli() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("rare.toml");
    std::fs::write(&file, EXP).unwrap();
    let dir = tmp.path().join("out");
    let (f, d) = (file.to_str().unwrap(), dir.to_str().unwrap());
    let o = skidlab()
        .args(["run", f, "--out", d, "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = skidlab().args(["summarize", d]).output().unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("noise_scale=2.5") && t.contains("reached g ≤ 0"),
        "{t}"
    );
    let o = skidlab()
        .args(["summarize", d, "--format", "json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "complete");
    assert_eq!(v["schema"], "skidlab.summarize.rare_event/2");
    // Level 0 is drawn in g ≤ +∞: null, never a string in a numeric field.
    assert_eq!(v["levels"][0]["level"], 0);
    assert!(v["levels"][0]["threshold_m"].is_null());
    assert!(v["levels"][0]["acceptance"].is_null());
    let c = &v["cells"][0];
    assert_eq!(c["grid"]["noise_scale"], 2.0);
    for c in v["cells"].as_array().unwrap() {
        assert_eq!(c["reached"], true, "{c}");
        assert_eq!(c["stopped"], "reached");
        let (p, d) = (
            c["probability"].as_f64().unwrap(),
            c["cov"].as_f64().unwrap(),
        );
        assert!(
            c["upper_bound"].is_null() && c["ancestors"].as_u64().unwrap() >= 1,
            "{c}"
        );
        // p̂·exp(±t δ), t with 1/(δ² + 1/N) − 1 degrees of freedom, at least 1.
        let (lo, hi) = (
            c["probability_lo"].as_f64().unwrap(),
            c["probability_hi"].as_f64().unwrap(),
        );
        let t = (hi / p).ln() / d;
        assert!(
            lo < p && p < hi && (t - (p / lo).ln() / d).abs() < 1e-9,
            "{c}"
        );
        assert!(t > 1.96 && t <= 12.71, "{c}");
    }
    // A run of the first cell's level 2, from its rows.
    replays_bit_for_bit(&dir, |r, col| r[col("ss_level")] == Cell::U64(2));
    // The report and the levels figures: one per cell.
    let html = tmp.path().join("r.html");
    let o = skidlab()
        .args([
            "report",
            d,
            "--out",
            html.to_str().unwrap(),
            "--no-timestamp",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let h = std::fs::read_to_string(&html).unwrap();
    assert!(h.contains("<h2>Failure probabilities</h2>") && h.contains("noise_scale=2.5"));
    assert_eq!(h.matches("<figure>").count(), 2, "a levels figure per cell");
    let plots = summarize_plots(d, &tmp.path().join("plots"));
    assert!(
        plots.join("levels_cell000_lyapunov.svg").exists()
            && plots.join("levels_cell001_lyapunov.svg").exists()
    );
    // The cells split into shards: the same estimates as the whole run, and one shard alone
    // is incomplete (exit 3).
    let shards: Vec<String> = (1..=2)
        .map(|k| tmp.path().join(format!("s{k}")).display().to_string())
        .collect();
    for (k, s) in shards.iter().enumerate() {
        let o = skidlab()
            .args([
                "run",
                f,
                "--out",
                s,
                "--shard",
                &format!("{}/2", k + 1),
                "-q",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    let whole = summarize_json(&[d]);
    let split = summarize_json(&[&shards[0], &shards[1]]);
    assert_eq!(whole["cells"], split["cells"]);
    assert_eq!(split["status"], "complete");
    let o = skidlab().args(["check", &shards[1]]).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
}

/// A `[rare_event]` table that cannot work is an error naming the key.
#[test]
fn bad_rare_event_tables_name_their_key() {
    let bad = |extra: &str, key: &str| {
        let text = format!("name = \"x\"\nseed = 1\n{extra}");
        let e = Plan::from_toml(&text, "x.toml").unwrap_err().to_string();
        assert!(e.contains(key), "{extra}: {e}");
    };
    bad(
        "[rare_event]\nsamples_per_level = 15",
        "rare_event.samples_per_level",
    );
    bad(
        "[rare_event]\nlevel_probability = 0.9",
        "rare_event.level_probability",
    );
    bad("[rare_event]\nmethod = \"importance\"", "rare_event.method");
    bad("[rare_event]\ncorrelation = 1.5", "rare_event.correlation");
    bad(
        "[rare_event]\nmoves_per_sample = 0",
        "rare_event.moves_per_sample",
    );
    bad("[rare_event]\nbogus = 1", "bogus");
    bad("replicates = 10\n[rare_event]", "replicates");
    bad(
        "[axes]\nhold_s = { choice = [0.005, 0.01] }\n[rare_event]",
        "axes.hold_s",
    );
    bad(
        "[sensitivity]\nbase_samples = 8\n[rare_event]",
        "rare_event",
    );
}

/// The simulator against brute force (the CI-sized version of analysis/study/rare_event_vs_mc.md):
/// DFL with the paper's noise, 5 ms hold, 50 ms delay, where 10⁶ plain Monte Carlo runs gave
/// 4154 failures (p = 4.154·10⁻³, Wilson 95 % [4.030, 4.282]·10⁻³). Four independent subset
/// estimates at N = 1000: their mean lies within 3 standard errors of it, the standard error
/// taken from the estimates' own δ (inflated by 1.3, the most the repeated analytic tests saw
/// Au & Beck's δ under-estimate the spread).
#[test]
fn subset_simulation_agrees_with_a_million_monte_carlo_runs() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/rare_event_dfl.toml"),
    )
    .unwrap();
    let p_mc = 4154.0 / 1e6;
    let tmp = tempfile::tempdir().unwrap();
    let mut estimates = vec![];
    for seed in 101..105 {
        let t = text.replace("seed = 1\n", &format!("seed = {seed}\n"));
        let plan = Plan::from_toml(&t, "rare_event_dfl.toml").unwrap();
        let dir = tmp.path().join(seed.to_string());
        run_rare_event(
            &plan,
            &opts(&dir, 2, false),
            &Quiet,
            &AtomicBool::new(false),
        )
        .unwrap();
        let s = read_state(&dir).unwrap().unwrap();
        estimates.push(s.cells[0].result.clone().unwrap());
    }
    let k = estimates.len() as f64;
    let mean = estimates.iter().map(|e| e.probability).sum::<f64>() / k;
    let cov = estimates.iter().map(|e| e.cov).sum::<f64>() / k;
    let se = 1.3 * cov * p_mc / k.sqrt();
    println!(
        "subset mean {mean:.4e} (δ ≈ {cov:.3}) vs Monte Carlo {p_mc:.4e}: {:+.2} se",
        (mean - p_mc) / se
    );
    assert!(estimates.iter().all(|e| e.reached && e.runs <= 5000));
    assert!(
        (mean - p_mc).abs() < 3.0 * se,
        "mean {mean:e} vs {p_mc:e} (se {se:e})"
    );
}

/// `repetitions = 3`: three independent estimates per grid point, each a cell with its own
/// seed. Shards split them like cells and give the same estimates and pooled table bit for
/// bit; the pooled mean and empirical δ are the estimates' own (recomputed here); a run of the
/// last repetition replays bit for bit; its levels figures are one per repetition; and
/// `repetitions = 1` is the experiment without the key (same identity, same cells).
#[test]
fn repetitions_are_independent_cells_pooled_and_sharded() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("reps.toml");
    std::fs::write(
        &file,
        EXP.replace("max_levels = 6", "max_levels = 6\nrepetitions = 3"),
    )
    .unwrap();
    let f = file.to_str().unwrap();
    let run = |out: &str, shard: Option<&str>| {
        let mut args = vec!["run", f, "--out", out, "-q"];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        let o = skidlab().args(&args).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    };
    let dir = tmp.path().join("all");
    let d = dir.to_str().unwrap();
    run(d, None);
    let s: RareEventState = read_state(&dir).unwrap().unwrap();
    assert_eq!(s.cells.len(), 6);
    let reps: Vec<(u64, u64)> = s
        .cells
        .iter()
        .map(|c| (c.grid_index, c.repetition))
        .collect();
    assert_eq!(reps, [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]);
    let seeds: std::collections::BTreeSet<&str> = s.cells.iter().map(|c| c.seed.as_str()).collect();
    assert_eq!(seeds.len(), 6, "a seed per repetition");

    let whole = summarize_json(&[d]);
    assert_eq!(whole["repetitions"], 3);
    let pooled = whole["pooled"].as_array().unwrap();
    assert_eq!(pooled.len(), 2);
    for (g, p) in pooled.iter().enumerate() {
        let est: Vec<f64> = s.cells[3 * g..3 * g + 3]
            .iter()
            .map(|c| c.result.as_ref().unwrap().probability)
            .collect();
        assert_eq!(p["repetitions"], 3);
        assert_eq!(p["reached"], 3);
        let mean = est.iter().sum::<f64>() / 3.0;
        let sd = (est.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        let close = |key: &str, want: f64| {
            let got = p[key].as_f64().unwrap();
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "{key}: {got} vs {want}"
            );
        };
        close("probability", mean);
        close("empirical_cov", sd / mean);
        assert!(p["empirical_cov_lo"].as_f64().unwrap() < sd / mean);
        assert!(p["empirical_cov_hi"].as_f64().unwrap() > sd / mean);
    }
    let t = text(&skidlab().args(["summarize", d]).output().unwrap());
    assert!(
        t.contains("3 independent estimates per cell, pooled"),
        "{t}"
    );

    let shards: Vec<String> = (1..=2)
        .map(|k| tmp.path().join(format!("s{k}")).display().to_string())
        .collect();
    for (k, s) in shards.iter().enumerate() {
        run(s, Some(&format!("{}/2", k + 1)));
    }
    let split = summarize_json(&[&shards[0], &shards[1]]);
    assert_eq!(whole["cells"], split["cells"]);
    assert_eq!(whole["pooled"], split["pooled"]);

    // A run of the last repetition (its replicate in the third block of N · max_levels).
    replays_bit_for_bit(&dir, |r, col| {
        matches!(r[col("replicate")], Cell::U64(k) if k / 600 == 2)
            && r[col("ss_level")] == Cell::U64(1)
    });
    let plots = summarize_plots(d, &tmp.path().join("plots"));
    let figures = std::fs::read_dir(&plots)
        .unwrap()
        .filter(|e| {
            let n = e.as_ref().unwrap().file_name();
            let n = n.to_string_lossy();
            n.starts_with("levels_cell") && n.ends_with(".svg")
        })
        .count();
    assert_eq!(figures, 6, "a levels figure per repetition");

    let one = Plan::from_toml(
        &EXP.replace("max_levels = 6", "max_levels = 6\nrepetitions = 1"),
        "rare.toml",
    )
    .unwrap();
    assert_eq!(
        one.hash,
        plan().hash,
        "repetitions = 1 is the file without it"
    );
    let bad = Plan::from_toml(
        &EXP.replace("max_levels = 6", "max_levels = 6\nrepetitions = 0"),
        "rare.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(bad.contains("rare_event.repetitions"), "{bad}");
}

/// A state file written before the genealogy (format 2: no `genealogy` in its estimates and
/// levels) still verifies on the keys it has and summarizes, with the genealogy's δ and its
/// interval null and Au & Beck's δ given; an edited probability in it is still refused.
#[test]
fn a_state_file_of_format_2_still_reads() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("rare.toml");
    std::fs::write(&file, EXP).unwrap();
    let dir = tmp.path().join("out");
    let d = dir.to_str().unwrap();
    let o = skidlab()
        .args(["run", file.to_str().unwrap(), "--out", d, "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let path = dir.join("_rare_event.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v["format"] = "skidlab-rare-event/2".into();
    for c in v["cells"].as_array_mut().unwrap() {
        let r = c["result"].as_object_mut().unwrap();
        r.remove("genealogy");
        for l in r["levels"].as_array_mut().unwrap() {
            l.as_object_mut().unwrap().remove("genealogy");
        }
    }
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let o = skidlab()
        .args(["summarize", d, "--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for c in s["cells"].as_array().unwrap() {
        assert!(c["cov"].is_null() && c["probability_lo"].is_null(), "{c}");
        assert!(c["cov_au_beck"].as_f64().unwrap() > 0.0, "{c}");
    }
    v["cells"][0]["result"]["probability"] = 0.9.into();
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let o = skidlab().args(["summarize", d]).output().unwrap();
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("recorded result is not what"),
        "{}",
        text(&o)
    );
}

/// `plan` bounds a search's memory by what its cells hold: 3·N·p0 input vectors of each
/// cell's inputs (random axes + noise normals), 8 bytes a number. The inputs per cell are the
/// ones the search itself records in its state file (`dims`), so the bound follows the cells
/// the search really runs. (The README's 20-repetition headline run: bound 6.9 GB, 5.4 GB RSS.)
#[test]
fn plan_bounds_a_searchs_memory_by_the_inputs_its_cells_use() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("rare.toml");
    std::fs::write(
        &file,
        EXP.replace("max_levels = 6", "max_levels = 1\nrepetitions = 2"),
    )
    .unwrap();
    let (f, d) = (file.to_str().unwrap(), tmp.path().join("out"));
    let o = skidlab()
        .args(["plan", f, "--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = skidlab()
        .args(["run", f, "-q", "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("_rare_event.json")).unwrap()).unwrap();
    let cells = state["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4, "2 grid points × 2 repetitions");
    let chains = (100.0_f64 * 0.1).round() as u64;
    let want: u64 = cells
        .iter()
        .map(|c| 3 * chains * c["dims"].as_u64().unwrap() * 8)
        .sum();
    assert_eq!(p["rare_event"]["memory_bytes"], want, "{}", p["rare_event"]);
    assert_eq!(p["rare_event"]["repetitions"], 2);
    let o = skidlab().args(["plan", f]).output().unwrap();
    assert!(
        text(&o).contains("× 2 repetitions") && text(&o).contains("memory      at most about"),
        "{}",
        text(&o)
    );
}

/// A search whose samples may not fit says so before it starts: under `ulimit -v`, a shard
/// whose bound exceeds the limit is warned of (it used to abort with only "memory allocation
/// failed", E4). The run is stopped once the warning is out.
#[test]
fn a_search_that_may_not_fit_in_memory_is_warned_of() {
    use std::io::BufRead;
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("m.toml");
    // 10 000 cells × 3·2 vectors × 2 400 inputs × 8 B = 1.15 GB, over a 800 MB limit.
    std::fs::write(
        &file,
        "name='m'\nseed=1\nhorizon_s=4.0\ncontrollers=['lyapunov']\n[loop]\nhold_s=0.01\n[metrics]\nt_skip_s=1.0\n[axes]\nmass_error={uniform=[-0.2,0.2]}\n[rare_event]\nsamples_per_level=20\nmax_levels=2\nrepetitions=10000\n",
    )
    .unwrap();
    let cmd = format!(
        "ulimit -v 800000 && exec '{}' run '{}' -q -j 1 --out '{}'",
        env!("CARGO_BIN_EXE_skidlab"),
        file.display(),
        tmp.path().join("out").display()
    );
    let mut child = std::process::Command::new("sh")
        .args(["-c", &cmd])
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = std::io::BufReader::new(child.stderr.take().unwrap())
        .lines()
        .next()
        .and_then(Result::ok)
        .unwrap_or_default();
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        first.starts_with("warning: this shard's searches may hold up to 1.15 GB")
            && first.contains("of its address-space limit (ulimit -v)")
            && first.contains("--shard K/N"),
        "{first}"
    );
}

/// Thinning (`moves_per_sample = 2`, two repetitions): levels ≥ 1 spend 2·N runs, each row
/// on disk once, the repetitions' blocks of `replicate` are `max_runs` = N + 5·2N wide; the
/// search resumes after a stop and splits into shards with the same estimates, and a row of
/// the second repetition's first level (an unrecorded move among them) replays bit for bit.
/// `moves_per_sample = 1` is the file without it; 2 is another experiment.
#[test]
fn thinned_searches_resume_shard_and_replay_bit_for_bit() {
    let thinned = EXP.replace(
        "max_levels = 6",
        "max_levels = 6\nmoves_per_sample = 2\nrepetitions = 2",
    );
    let thin = Plan::from_toml(&thinned, "thin.toml").unwrap();
    let re = thin.layout.rare_event().unwrap();
    assert_eq!(re.settings.max_runs(), 100 + 5 * 200);
    let tmp = tempfile::tempdir().unwrap();
    let never = AtomicBool::new(false);
    let one = tmp.path().join("one");
    run_rare_event(&thin, &opts(&one, 2, false), &Quiet, &never).unwrap();
    let want = outcome(&one);
    let s: RareEventState = read_state(&one).unwrap().unwrap();
    let mut total = 0;
    for c in &s.cells {
        let e = c.result.as_ref().unwrap();
        assert!(e.reached && e.levels.len() >= 2, "{e:?}");
        assert_eq!(e.levels[0].runs, 100);
        assert!(e.levels[1..].iter().all(|l| l.runs == 200), "{e:?}");
        total += e.runs;
    }
    assert_eq!(
        want.1.len() as u64,
        total,
        "a row per run, unrecorded moves too"
    );

    let stopped = tmp.path().join("stopped");
    let flag = AtomicBool::new(false);
    let obs = StopAfter(7, &flag, AtomicUsize::new(0));
    run_rare_event(&thin, &opts(&stopped, 1, false), &obs, &flag).unwrap();
    run_rare_event(&thin, &opts(&stopped, 1, true), &Quiet, &never).unwrap();
    assert_eq!(outcome(&stopped), want, "stopped and resumed");

    let file = tmp.path().join("thin.toml");
    std::fs::write(&file, &thinned).unwrap();
    let shards: Vec<String> = (1..=2)
        .map(|k| tmp.path().join(format!("s{k}")).display().to_string())
        .collect();
    for (k, out) in shards.iter().enumerate() {
        let shard = format!("{}/2", k + 1);
        let args = [
            "run",
            file.to_str().unwrap(),
            "--out",
            out,
            "-q",
            "--shard",
            &shard,
        ];
        let o = skidlab().args(args).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    let whole = summarize_json(&[one.to_str().unwrap()]);
    let split = summarize_json(&[&shards[0], &shards[1]]);
    assert_eq!(whole["cells"], split["cells"]);
    assert_eq!(whole["pooled"], split["pooled"]);

    replays_bit_for_bit(&one, |r, col| {
        matches!(r[col("replicate")], Cell::U64(k) if k / 1100 == 1)
            && r[col("ss_level")] == Cell::U64(1)
            && r[col("ss_step")] == Cell::U64(0)
    });
    let with = |k: u32| {
        Plan::from_toml(
            &EXP.replace(
                "max_levels = 6",
                &format!("max_levels = 6\nmoves_per_sample = {k}"),
            ),
            "rare.toml",
        )
        .unwrap()
        .hash
    };
    assert_eq!(with(1), plan().hash, "moves_per_sample = 1 is the default");
    assert_ne!(with(2), plan().hash);
}
