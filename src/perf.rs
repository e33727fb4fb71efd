//! Throughput measurement shared by `skidlab bench` and `cargo bench`.

use crate::control::ControllerKind;
use crate::model::RobotParams;
use crate::paper::SCENARIOS;
use crate::sim::run;
use std::time::Instant;

/// Single-thread runs per second of the paper's hardest scenario (Lissajous, paper noise,
/// 10 ms hold, 10 ms delay; 40 s of 5 ms steps) for `controller`, over `runs` seeds.
/// Failing runs are simulated to the horizon (no early stop), so the figure is the full cost.
pub fn single_thread_runs_per_sec(controller: ControllerKind, runs: u64) -> (f64, f64) {
    let mut cfg = SCENARIOS[3].config(controller, RobotParams::default());
    cfg.metrics.stop_on_failure = false;
    let p = cfg.prepare().expect("paper scenario is valid");
    // Warm-up.
    let mut sink = 0.0;
    sink += run(&p, u64::MAX).rms_error;
    let t0 = Instant::now();
    for s in 0..runs {
        sink += run(&p, s).rms_error;
    }
    let dt = t0.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    (runs as f64 / dt, dt / runs as f64 * 1e3)
}
