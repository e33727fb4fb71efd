//! `[worst_case]` experiments as a user runs them: a search whose rows and results do not
//! depend on the thread count, on an interruption and `--resume`, or on splitting the cells
//! into shards; the CLI's run, summarize, check and replay; bad tables named by key; and, on the
//! simulator, a failure found in a box where brute force shows DFL fails.

use crate::common::{skidlab, text};
use skidlab::exec::search::SearchOptions;
use skidlab::exec::worst_case::{read_state, run_worst_case, WorstCaseObserver, STATE_FILE};
use skidlab::exec::Quiet;
use skidlab::experiment::Plan;
use skidlab::store::dataset::{read_rows, Cell};
use skidlab::store::Shard;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Four cells (two delays × two laws), the mass and inertia errors in a box, 8 s runs.
const EXP: &str = r#"
name = "wc-t"
seed = 3
horizon_s = 8.0
controllers = ["lyapunov", "dfl"]
[loop]
hold_s = 0.01
[metrics]
t_skip_s = 2.0
e_fail_m = 1.0
[axes]
delay_s = { values = [0.02, 0.04] }
mass_error = { uniform = [-0.3, 0.3] }
inertia_error = { uniform = [-0.3, 0.3] }
[worst_case]
budget_runs = 45
"#;

fn plan() -> Plan {
    Plan::from_toml(EXP, "wc.toml").unwrap()
}

fn opts(dir: &Path, threads: usize, resume: bool, shard: Shard) -> SearchOptions {
    let mut o = SearchOptions::new(dir);
    (o.threads, o.resume, o.shard) = (Some(threads), resume, shard);
    o
}

/// The rows by run id, wall time blanked.
fn rows(dirs: &[&Path]) -> Vec<Vec<Cell>> {
    let dirs: Vec<_> = dirs.iter().map(|d| d.to_path_buf()).collect();
    let (names, mut rows) = read_rows(&dirs).unwrap();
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

/// The cells' results as JSON, in plan order, from one directory or a set of shards.
fn results(dirs: &[&Path]) -> Vec<String> {
    let dirs: Vec<_> = dirs.iter().map(|d| d.to_path_buf()).collect();
    let s: skidlab::exec::worst_case::WorstCaseState =
        skidlab::store::search_dir::read_set(&dirs, &skidlab::store::layout::WORST_CASE_FILES)
            .unwrap()
            .unwrap();
    assert_eq!(s.status, skidlab::store::Status::Complete);
    s.cells
        .iter()
        .map(|c| serde_json::to_string(&c.result).unwrap())
        .collect()
}

struct StopAfter<'a>(usize, &'a AtomicBool, AtomicUsize);
impl WorstCaseObserver for StopAfter<'_> {
    fn on_step(&self, _p: &skidlab::exec::search::SearchProgress) {
        if self.2.fetch_add(1, Ordering::SeqCst) + 1 == self.0 {
            self.1.store(true, Ordering::SeqCst);
        }
    }
}

/// One thread or two, stopped after 3 steps and resumed, or as shards 1/3, 2/3, 3/3: the same
/// rows and results, bit for bit. The results are sane: 45 runs per cell, the best g the
/// smallest margin of the cell's rows, its run id and values those of that row.
#[test]
fn worst_case_searches_are_deterministic_across_threads_resume_and_shards() {
    let plan = plan();
    let tmp = tempfile::tempdir().unwrap();
    let never = AtomicBool::new(false);
    let one = tmp.path().join("one");
    let r = run_worst_case(&plan, &opts(&one, 1, false, Shard::ALL), &Quiet, &never).unwrap();
    assert!(r.complete && r.simulated == 4 * 45, "{r:?}");
    let (want_rows, want) = (rows(&[&one]), results(&[&one]));
    let two = tmp.path().join("two");
    run_worst_case(&plan, &opts(&two, 2, false, Shard::ALL), &Quiet, &never).unwrap();
    assert_eq!(
        (rows(&[&two]), results(&[&two])),
        (want_rows.clone(), want.clone())
    );

    let stopped = tmp.path().join("stopped");
    let flag = AtomicBool::new(false);
    let obs = StopAfter(3, &flag, AtomicUsize::new(0));
    let r = run_worst_case(&plan, &opts(&stopped, 2, false, Shard::ALL), &obs, &flag).unwrap();
    assert!(r.interrupted && !r.complete);
    let e =
        run_worst_case(&plan, &opts(&stopped, 1, false, Shard::ALL), &Quiet, &never).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");
    let r = run_worst_case(&plan, &opts(&stopped, 1, true, Shard::ALL), &Quiet, &never).unwrap();
    assert!(r.complete && r.skipped > 0);
    assert_eq!(
        (rows(&[&stopped]), results(&[&stopped])),
        (want_rows.clone(), want.clone())
    );

    let shards: Vec<_> = (1..=3).map(|k| tmp.path().join(format!("s{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        let sh = Shard {
            index: k as u64 + 1,
            count: 3,
        };
        run_worst_case(&plan, &opts(d, 1, false, sh), &Quiet, &never).unwrap();
    }
    let set: Vec<&Path> = shards.iter().map(|p| p.as_path()).collect();
    assert_eq!((rows(&set), results(&set)), (want_rows.clone(), want));
    // Another shard into a shard's directory is refused.
    let e = run_worst_case(
        &plan,
        &opts(&shards[0], 1, true, Shard::ALL),
        &Quiet,
        &never,
    )
    .unwrap_err();
    assert!(e.to_string().contains("its own --out"), "{e}");

    let (names, all) = read_rows(std::slice::from_ref(&one)).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let num = |c: &Cell| match c {
        Cell::F64(v) => *v,
        Cell::U64(v) => *v as f64,
        c => panic!("{c:?}"),
    };
    let state = read_state(&one).unwrap().unwrap();
    for c in &state.cells {
        let r = c.result.as_ref().unwrap();
        assert_eq!(r.search.runs, 45);
        let mine: Vec<&Vec<Cell>> = all
            .iter()
            .filter(|row| {
                num(&row[col("grid_index")]) == c.grid_index as f64
                    && row[col("controller")] == Cell::Str(c.controller.clone())
            })
            .collect();
        assert_eq!(mine.len(), 45);
        let worst = mine
            .iter()
            .min_by(|a, b| num(&a[col("margin_m")]).total_cmp(&num(&b[col("margin_m")])))
            .unwrap();
        assert_eq!(num(&worst[col("margin_m")]), r.search.best_g);
        assert_eq!(num(&worst[col("run_id")]), r.best_run_id as f64);
        let mass = format!("mass_error={}", num(&worst[col("mass_error")]));
        assert!(
            r.best_values.contains(&mass),
            "{mass} in {:?}",
            r.best_values
        );
    }
}

/// Through the binary: `plan`, `run`, `summarize` (table, JSON), `check` (complete, and a
/// missing shard), and `replay` of each cell's worst run equal to its stored row.
#[test]
fn run_summarize_check_and_replay_through_the_cli() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("wc.toml");
    std::fs::write(&file, EXP).unwrap();
    let dir = tmp.path().join("out");
    let (f, d) = (file.to_str().unwrap(), dir.to_str().unwrap());
    let o = skidlab().args(["plan", f]).output().unwrap();
    assert!(
        text(&o).contains("worst case  cmaes per cell (4 cells)"),
        "{}",
        text(&o)
    );
    let o = skidlab()
        .args(["run", f, "--out", d, "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = skidlab().args(["summarize", d]).output().unwrap();
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("worst g [m]") && t.contains("delay_s=0.04"),
        "{t}"
    );
    let o = skidlab()
        .args(["summarize", d, "--format", "json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "complete");
    assert_eq!(v["box"][0]["axis"], "mass_error");
    let o = skidlab().args(["check", d]).output().unwrap();
    assert!(
        o.status.success() && text(&o).contains("every cell has its result"),
        "{}",
        text(&o)
    );
    for cell in v["cells"].as_array().unwrap() {
        let id = cell["best_run_id"].as_u64().unwrap().to_string();
        assert!(cell["worst_point"]["mass_error"].is_f64(), "{cell}");
        assert!(t.contains(&format!("skidlab replay {d} {id}")), "{t}");
        let o = skidlab().args(["replay", d, &id]).output().unwrap();
        assert!(
            o.status.success() && text(&o).contains("bit for bit"),
            "{}",
            text(&o)
        );
    }
    // The report: the table, the progress figure and each cell's worst run replayed (a
    // tracking and an error figure each); the figures of summarize --plots.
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
    assert!(
        h.contains("<h2>Worst cases</h2>") && h.contains("Worst runs, replayed"),
        "{h}"
    );
    assert_eq!(h.matches("<figure>").count(), 1 + 2 * 4);
    assert!(!h.contains("did not replay bit for bit"));
    let plots = tmp.path().join("plots");
    let o = skidlab()
        .args(["summarize", d, "--plots", plots.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        o.status.success() && plots.join("best_so_far.svg").exists(),
        "{}",
        text(&o)
    );
    // One shard of two: check says incomplete (exit 3) and names the missing shard.
    let s1 = tmp.path().join("s1");
    let o = skidlab()
        .args([
            "run",
            f,
            "--out",
            s1.to_str().unwrap(),
            "--shard",
            "1/2",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = skidlab()
        .args(["check", s1.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("2/2 missing"), "{}", text(&o));
    assert!(s1.join(STATE_FILE).exists());
}

/// A `[worst_case]` table that cannot work is an error naming the key.
#[test]
fn bad_worst_case_tables_name_their_key() {
    let bad = |extra: &str, key: &str| {
        let text = format!("name = \"x\"\nseed = 1\n{extra}");
        let e = Plan::from_toml(&text, "x.toml").unwrap_err().to_string();
        assert!(e.contains(key), "{extra}: {e}");
    };
    let axes = "[axes]\nmass_error = { uniform = [-0.2, 0.2] }\n";
    bad(
        &format!("{axes}[worst_case]\nmethod = \"annealing\""),
        "worst_case.method",
    );
    bad(
        &format!("{axes}[worst_case]\nbudget_runs = 1"),
        "worst_case.budget_runs",
    );
    bad(
        &format!("{axes}[worst_case]\npopulation = 1"),
        "worst_case.population",
    );
    bad(
        &format!("{axes}[worst_case]\nsigma0 = 2.0"),
        "worst_case.sigma0",
    );
    bad(
        &format!("{axes}[worst_case]\ntol_x = 0"),
        "worst_case.tol_x",
    );
    bad(
        &format!("{axes}[worst_case]\nbudget_runs = 10\ninitial_samples = 20"),
        "worst_case.initial_samples",
    );
    bad(&format!("{axes}[worst_case]\nbogus = 1"), "bogus");
    bad(&format!("replicates = 4\n{axes}[worst_case]"), "replicates");
    bad("[worst_case]", "axes");
    bad(
        "[axes]\nmass_error = { normal = [0.0, 0.1] }\n[worst_case]",
        "axes.mass_error",
    );
    bad(&format!("{axes}[rare_event]\n[worst_case]"), "worst_case");
}

/// On the simulator, the shipped model box (mass and inertia ±30 %, 5 ms hold, 50 ms delay,
/// no noise): a 13 × 13 brute-force grid of that box has DFL failing at 55 % of its points and
/// Lyapunov at none (smallest margin 0.775 m). CMA-ES, at a tenth of experiments' budget,
/// must find a DFL failure, and no Lyapunov one; every margin it reports is a row's.
#[test]
fn cmaes_finds_dfl_failing_in_the_model_box() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/worst_case_model.toml"),
    )
    .unwrap()
    .replace("budget_runs = 400", "budget_runs = 40");
    let plan = Plan::from_toml(&text, "worst_case_model.toml").unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("m");
    run_worst_case(
        &plan,
        &opts(&dir, 2, false, Shard::ALL),
        &Quiet,
        &AtomicBool::new(false),
    )
    .unwrap();
    let s = read_state(&dir).unwrap().unwrap();
    let by = |law: &str| {
        s.cells
            .iter()
            .find(|c| c.controller == law)
            .and_then(|c| c.result.clone())
            .unwrap()
    };
    let (dfl, lyap) = (by("dfl"), by("lyapunov"));
    assert!(
        dfl.search.best_g <= 0.0 && dfl.search.runs_to_failure.unwrap() <= 40,
        "{dfl:?}"
    );
    assert!(
        lyap.search.best_g > 0.7 && lyap.search.runs_to_failure.is_none(),
        "{lyap:?}"
    );
}

/// With noise, every run of a search shares the one realisation of `noise_seed`: the rows'
/// `seed` is that seed, so `g` is a function of the parameters (the same point, the same g).
#[test]
fn noise_is_one_realisation_per_search() {
    let text = EXP
        .replace("[loop]\n", "[loop]\nnoise_scale = 1.0\n")
        .replace("budget_runs = 45", "budget_runs = 12\nnoise_seed = 5");
    let plan = Plan::from_toml(&text, "wc.toml").unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("n");
    run_worst_case(
        &plan,
        &opts(&dir, 2, false, Shard::ALL),
        &Quiet,
        &AtomicBool::new(false),
    )
    .unwrap();
    let (names, all) = read_rows(std::slice::from_ref(&dir)).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    assert_eq!(all.len(), 4 * 12);
    assert!(all.iter().all(|r| r[col("seed")] == Cell::U64(5)));
    assert!(all.iter().all(|r| r[col("noise_scale")] == Cell::F64(1.0)));
    // Another noise seed: the same first point (the search's numbers do not depend on it),
    // another margin.
    let plan6 =
        Plan::from_toml(&text.replace("noise_seed = 5", "noise_seed = 6"), "wc.toml").unwrap();
    let dir6 = tmp.path().join("n6");
    run_worst_case(
        &plan6,
        &opts(&dir6, 2, false, Shard::ALL),
        &Quiet,
        &AtomicBool::new(false),
    )
    .unwrap();
    let first = |d: &Path| {
        let (names, rows) = read_rows(&[d.to_path_buf()]).unwrap();
        let c = |n: &str| names.iter().position(|x| x == n).unwrap();
        let r = rows
            .iter()
            .find(|r| r[c("run_id")] == Cell::U64(0))
            .unwrap()
            .clone();
        (r[c("mass_error")].clone(), r[c("margin_m")].clone())
    };
    let (a, b) = (first(&dir), first(&dir6));
    assert_eq!(a.0, b.0);
    assert_ne!(a.1, b.1);
}
