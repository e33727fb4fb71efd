//! What a sweep will cost, before it runs: wall time from a short measurement of the plan's
//! own runs on this machine, and disk from the rows, the parts' fixed overhead and the traces.
//!
//! A constant per step (the earlier model) ran 4–17× short on a slower machine and on short
//! horizons, where the per-run work (building the run, its record and its row) dominates.
//! Measuring a sample of the plan's runs through the sweep's own path (batched simulation,
//! record, Arrow batch) on one thread captures both terms and early stops of failing runs;
//! the estimate divides by the threads (sweeps scale close to linearly, see the README's
//! bench) and so stays an estimate, not a promise.

use super::{record, simulate_runs};
use crate::experiment::Plan;
use std::time::{Duration, Instant};

/// Sample runs measured at most (spread evenly over the plan's ids).
pub const SAMPLE_RUNS: u64 = 64;

/// Measurement budget: sampling stops after the first batch past it.
pub const BUDGET: Duration = Duration::from_millis(400);

/// Bytes of a run row in a zstd Parquet part of the default 2 048 runs. Measured: 73 for a
/// 20 000-run sweep with paper noise and a random axis (10 parts of 1.67 MB in all), 23 for a
/// 10⁷-run noiseless sweep; rows with more varied columns compress less. The estimate is a
/// round figure in between, within a factor of 2 of both.
pub const ROW_BYTES: f64 = 100.0;

/// Fixed bytes of a part (footer, schema, identity and statistics; measured: about 20 kB with
/// `--chunk-runs 1`), besides the experiment text it may carry.
pub const PART_BYTES: f64 = 20e3;

/// Bytes per step of a trace (27 columns of f64 with zstd, which noisy measurements defeat;
/// measured: 1.56 MB for 8 000 steps at the paper's noise, 195 bytes a step; the figure was
/// 8.5, which put 2 such traces at 156 kB).
pub const TRACE_BYTES_PER_STEP: f64 = 195.0;

/// The measured cost of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// Mean single-thread seconds per run of the sample (simulation, record and row).
    pub per_run_s: f64,
    /// Runs measured.
    pub sampled: u64,
}

/// Time a sample of `plan`'s runs on this thread (see the module docs). `None` for a plan
/// with no runs.
pub fn calibrate(plan: &Plan) -> Option<Calibration> {
    let total = plan.total_runs();
    if total == 0 {
        return None;
    }
    let n = total.min(SAMPLE_RUNS);
    // Evenly spread ids, so every grid region (and every controller) is in the sample.
    let ids: Vec<u64> = (0..n).map(|i| i * total / n).collect();
    let counters = plan.plan_columns();
    let none = Default::default();
    // Warm-up: one batch, not timed (page faults, first-touch allocations).
    let warm = ids.len().min(crate::sim::BATCH_LANES);
    std::hint::black_box(simulate_runs(plan, &ids[..warm], &none));
    let t0 = Instant::now();
    let mut done = 0;
    for batch in ids.chunks(crate::sim::BATCH_LANES) {
        let records: Vec<_> = simulate_runs(plan, batch, &none)
            .into_iter()
            .map(|(r, _)| r)
            .collect();
        std::hint::black_box(record::to_batch(&counters, &records).ok());
        done += batch.len() as u64;
        if t0.elapsed() > BUDGET {
            break;
        }
    }
    Some(Calibration {
        per_run_s: t0.elapsed().as_secs_f64() / done as f64,
        sampled: done,
    })
}

/// Wall time of `runs` runs on `threads` threads, at `c`'s rate.
pub fn seconds(c: &Calibration, runs: u64, threads: usize) -> f64 {
    runs as f64 * c.per_run_s / threads.max(1) as f64
}

/// Bytes a sweep of `runs` runs in parts of `chunk_runs` writes: rows, each part's fixed
/// overhead and its copy of the experiment text (up to
/// [`crate::store::identity::MAX_TEXT_IN_PART`]), and `traces` traces of the plan's length.
pub fn bytes(plan: &Plan, runs: u64, chunk_runs: u64, traces: u64) -> f64 {
    let parts = runs.div_ceil(chunk_runs.max(1)) as f64;
    let text = plan
        .source
        .len()
        .min(crate::store::identity::MAX_TEXT_IN_PART) as f64;
    let steps = (plan.base.metrics.horizon_s / plan.base.sampling.step_s).round();
    runs as f64 * ROW_BYTES
        + parts * (PART_BYTES + text)
        + traces as f64 * steps * TRACE_BYTES_PER_STEP
}
