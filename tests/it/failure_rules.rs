//! The failure rules through the plan and the simulator: `persist` fails a subset of the runs
//! `exceed` fails (an excursion that lasts P seconds is an excursion), with a margin at least
//! as large (a window's minimum is at most its maximum), on the same seeds; `window` over
//! [t_skip, T] is `exceed` bit for bit; and a rule is part of the experiment's identity.

use skidlab::experiment::Plan;

const BASE: &str = "name = 'rules'\nseed = 11\nhorizon_s = 12.0\nreplicates = 12\ncontrollers = ['lyapunov', 'dfl']\n[loop]\nnoise_scale = 3.0\nhold_s = 0.02\ndelay_s = 0.05\n[metrics]\nt_skip_s = 2.0\nstop_on_failure = false\n";

fn outcomes(extra: &str) -> (Plan, Vec<(bool, f64, bool)>) {
    let plan = Plan::from_toml(&format!("{BASE}{extra}"), "rules.toml").unwrap();
    let v = (0..plan.total_runs())
        .map(|id| {
            let spec = plan.run_spec(id);
            let m = skidlab::sim::run(spec.prepared.as_ref().unwrap(), spec.seed);
            (m.failed, m.margin_m, m.failed_at_start)
        })
        .collect();
    (plan, v)
}

#[test]
fn persist_fails_a_subset_of_exceed_with_larger_margins() {
    let (exceed_plan, exceed) = outcomes("");
    let (persist_plan, persist) = outcomes("failure = 'persist'\npersist_s = 0.5\n");
    let (window_plan, window) = outcomes("failure = 'window'\nt_from_s = 2.0\nt_to_s = 12.0\n");
    assert_ne!(exceed_plan.hash, persist_plan.hash);
    assert_ne!(exceed_plan.hash, window_plan.hash);
    let (mut fe, mut fp) = (0, 0);
    for (k, ((e, p), w)) in exceed.iter().zip(&persist).zip(&window).enumerate() {
        assert!(!p.0 || e.0, "run {k}: persist failed where exceed did not");
        assert!(
            p.1 >= e.1,
            "run {k}: persist margin {} below exceed's {}",
            p.1,
            e.1
        );
        assert_eq!(
            (w.0, w.1.to_bits(), w.2),
            (e.0, e.1.to_bits(), e.2),
            "run {k}"
        );
        for (failed, g, _) in [e, p] {
            assert_eq!(
                *failed,
                *g < 0.0,
                "run {k}: failed {failed} with margin {g}"
            );
        }
        fe += e.0 as u32;
        fp += p.0 as u32;
    }
    // The experiment is hard enough that both rules fail some runs and differ on others.
    assert!(fe > fp && fp > 0, "exceed failed {fe} runs, persist {fp}");
}

/// A sweep whose failures all begin at the first scored instant says so in its closing
/// summary (a start-up transient, not a loss of tracking), and its rows flag them.
#[test]
fn failures_at_the_scoring_start_are_said() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("s.toml");
    std::fs::write(&f, "name = 'start'\nseed = 1\nhorizon_s = 3.0\nreplicates = 2\ncontrollers = ['lyapunov']\n[metrics]\nt_skip_s = 0.5\n").unwrap();
    let d = t.path().join("d");
    let o = crate::common::skidlab()
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains("2 of the failures at the scoring start"),
        "{out}"
    );
    let (names, rows) = skidlab::store::dataset::read_rows(&[d]).unwrap();
    let k = names.iter().position(|n| n == "failed_at_start").unwrap();
    assert!(rows
        .iter()
        .all(|r| r[k] == skidlab::store::dataset::Cell::Bool(true)));
}
