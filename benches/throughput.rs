//! `cargo bench`: single-thread runs/second of the paper's hardest scenario for each controller,
//! one run at a time and in SIMD batches (the same measurement as `skidlab bench`).

use skidlab::perf::Mode;
use skidlab::sim::ControllerSpec;

fn main() {
    // `cargo test --benches` passes no --bench flag; do a tiny run then.
    let runs = if std::env::args().any(|a| a == "--bench") {
        500
    } else {
        2
    };
    for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        for (mode, label) in [(Mode::Alone, "alone"), (Mode::Batched, "batched")] {
            let (rps, ms) = skidlab::perf::single_thread_runs_per_sec(&kind, runs, mode);
            println!(
                "{:<9} {label:<8} {rps:>8.1} runs/s  {ms:>6.3} ms/run  ({runs} runs, one thread)",
                kind.name()
            );
        }
    }
}
