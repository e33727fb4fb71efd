//! Simulating a plan's runs by id: alone (traced runs), or batched into SIMD lanes.

use super::record::RunRecord;
use crate::experiment::{Plan, RunSpec};
use crate::sim;
use std::time::Instant;

/// Simulate one run of the plan on its own (the path traced runs take).
pub fn simulate_run(plan: &Plan, run_id: u64, trace: bool) -> (RunRecord, Option<sim::Trace>) {
    simulate_spec(plan, plan.run_spec(run_id), trace)
}

/// [`simulate_run`] of a run already specified.
fn simulate_spec(plan: &Plan, spec: RunSpec, trace: bool) -> (RunRecord, Option<sim::Trace>) {
    let t0 = Instant::now();
    let (metrics, tr) = match &spec.prepared {
        None => (invalid_metrics(), None),
        Some(prepared) if trace => {
            let (m, t) = sim::run_traced(prepared, spec.seed);
            (m, Some(t))
        }
        Some(prepared) => (sim::run(prepared, spec.seed), None),
    };
    let wall = t0.elapsed().as_secs_f64();
    (RunRecord::new(plan, spec, metrics, wall), tr)
}

/// Runs handed to one worker at a time: enough for full batches of each controller, few enough
/// that the workers finish a chunk together.
pub(super) const RUNS_PER_TASK: usize = 32;

/// Simulate the runs `run_ids` of the plan, batching those that can share SIMD lanes
/// ([`sim::run_batch_timed`]); runs in `traced` go alone and bring their trace. Results are in
/// `run_ids`' order and do not depend on the batching. A batched run's wall time is its
/// batch's wall time divided by the runs in it.
pub fn simulate_runs(
    plan: &Plan,
    run_ids: &[u64],
    traced: &std::collections::BTreeSet<u64>,
) -> Vec<(RunRecord, Option<sim::Trace>)> {
    let specs: Vec<RunSpec> = run_ids.iter().map(|&id| plan.run_spec(id)).collect();
    simulate_specs(plan, specs, traced)
}

/// [`simulate_runs`] of runs already specified (a sweep's by id, or the points of
/// [`Plan::point_spec`]): batched into SIMD lanes but for those in `traced`, in `specs`' order.
pub fn simulate_specs(
    plan: &Plan,
    specs: Vec<RunSpec>,
    traced: &std::collections::BTreeSet<u64>,
) -> Vec<(RunRecord, Option<sim::Trace>)> {
    let batched: Vec<usize> = (0..specs.len())
        .filter(|&i| specs[i].prepared.is_some() && !traced.contains(&specs[i].run_id))
        .collect();
    let jobs: Vec<(&sim::PreparedRun, u64)> = batched
        .iter()
        .map(|&i| (specs[i].prepared.as_ref().expect("filtered"), specs[i].seed))
        .collect();
    let mut by_index: Vec<Option<(sim::RunMetrics, f64)>> = vec![None; specs.len()];
    for (&i, m) in batched.iter().zip(sim::run_batch_timed(&jobs)) {
        by_index[i] = Some(m);
    }
    specs
        .into_iter()
        .zip(by_index)
        .map(|(spec, m)| match m {
            Some((m, wall)) => (RunRecord::new(plan, spec, m, wall), None),
            None => {
                let trace = traced.contains(&spec.run_id);
                simulate_spec(plan, spec, trace)
            }
        })
        .collect()
}

pub(super) fn invalid_metrics() -> sim::RunMetrics {
    sim::RunMetrics {
        rms_error: f64::NAN,
        max_error: f64::NAN,
        final_error: f64::NAN,
        failed: true,
        failure_reason: None,
        failure_time_s: None,
        failed_at_start: false,
        margin_m: f64::NAN,
        peak_torque_nm: f64::NAN,
        mean_abs_torque_nm: f64::NAN,
        saturated_fraction: f64::NAN,
        icr_outside_fraction: f64::NAN,
        counters: [0; crate::control::MAX_COUNTERS],
        simulated_s: 0.0,
    }
}
