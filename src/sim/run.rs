//! One run: simulate it through its law's monomorphic loop.

use super::config::PreparedRun;
use super::metrics::RunMetrics;
use super::trace::{Observer, Trace};

/// Simulate `run` with measurement noise from `seed`'s noise stream. Deterministic: the same
/// `(run, seed)` gives bit-identical metrics on any machine, thread or split.
pub fn run(run: &PreparedRun, seed: u64) -> RunMetrics {
    run.config.controller.erased().simulate_one(run, seed, None)
}

/// [`run`], recording every step.
pub fn run_traced(run: &PreparedRun, seed: u64) -> (RunMetrics, Trace) {
    let mut trace = Trace {
        samples: Vec::with_capacity(run.steps as usize + 1),
    };
    let m = run_observed(run, seed, &mut trace);
    (m, trace)
}

/// [`run`] with any observer (an inactive one costs nothing; an active one a call per step).
pub fn run_observed<O: Observer>(run: &PreparedRun, seed: u64, obs: &mut O) -> RunMetrics {
    if !O::ACTIVE {
        return self::run(run, seed);
    }
    let mut forward = |s: &super::TraceSample| obs.on_step(s);
    run.config
        .controller
        .erased()
        .simulate_one(run, seed, Some(&mut forward))
}
