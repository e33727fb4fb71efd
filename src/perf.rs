//! Throughput measurement shared by `skidlab bench` and `cargo bench`.

use crate::model::RobotParams;
use crate::paper::SCENARIOS;
use crate::sim::{run, run_batch, ControllerSpec};
use std::time::Instant;

/// How the single-thread figure simulates its runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// One run at a time (`sim::run`: the path of traced runs).
    Alone,
    /// [`crate::sim::BATCH_LANES`] runs in lock-step (`sim::run_batch`: the path sweeps take).
    Batched,
}

/// Single-thread runs per second of the paper's hardest scenario (Lissajous, paper noise,
/// 10 ms hold, 10 ms delay; 40 s of 5 ms steps) for `controller`, over `runs` seeds, and the
/// milliseconds per run. Failing runs are simulated to the horizon (no early stop), so the
/// figure is the full cost.
pub fn single_thread_runs_per_sec(
    controller: &ControllerSpec,
    runs: u64,
    mode: Mode,
) -> (f64, f64) {
    let mut cfg = SCENARIOS[3].config(controller, RobotParams::default());
    cfg.metrics.stop_on_failure = false;
    let p = cfg.prepare().expect("paper scenario is valid");
    let seeds: Vec<u64> = (0..runs).collect();
    let simulate = |seeds: &[u64]| -> f64 {
        match mode {
            Mode::Alone => seeds.iter().map(|&s| run(&p, s).rms_error).sum(),
            Mode::Batched => {
                let jobs: Vec<_> = seeds.iter().map(|&s| (&p, s)).collect();
                run_batch(&jobs).iter().map(|m| m.rms_error).sum()
            }
        }
    };
    // Warm-up.
    let mut sink = simulate(&[u64::MAX - 3, u64::MAX - 2, u64::MAX - 1, u64::MAX]);
    let t0 = Instant::now();
    sink += simulate(&seeds);
    let dt = t0.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    (runs as f64 / dt, dt / runs as f64 * 1e3)
}

/// The end-to-end benchmark sweep: paper-length runs (40 s, 5 ms DP5 steps), paper noise,
/// 10 ms hold, 10 ms delay, half each controller, every run to the horizon.
pub fn bench_plan(runs: u64) -> crate::experiment::Plan {
    let text = format!(
        "name = \"bench\"\nseed = 7\nhorizon_s = 40.0\ncontrollers = [\"lyapunov\", \"dfl\"]\nreference = \"lissajous\"\nreplicates = {}\n[loop]\nnoise_scale = 1.0\nhold_s = 0.01\ndelay_s = 0.01\n[metrics]\nstop_on_failure = false\n",
        runs.div_ceil(2).max(1)
    );
    crate::experiment::Plan::from_toml(&text, "<bench>").expect("the bench plan is valid")
}

/// End-to-end runs per second of [`bench_plan`] with `threads` workers, Parquet parts written
/// to a fresh temporary directory (removed afterwards, also when `stop` interrupts it, which
/// gives `None`).
pub fn sweep_runs_per_sec(
    runs: u64,
    threads: Option<usize>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Option<f64>, crate::exec::RunnerError> {
    let plan = bench_plan(runs);
    let dir = std::env::temp_dir().join(format!(
        "skidlab-bench-{}-{}",
        std::process::id(),
        threads.unwrap_or(0)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let mut opts = crate::exec::SweepOptions::new(&dir);
    opts.threads = threads;
    let t0 = Instant::now();
    let report = crate::exec::run_sweep(&plan, &opts, &crate::exec::Quiet, stop);
    let dt = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let report = report?;
    Ok((!report.interrupted).then(|| report.simulated as f64 / dt))
}
