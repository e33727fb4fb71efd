//! `cargo bench`: single-thread runs/second of the paper's hardest scenario for each controller,
//! one run at a time and in SIMD batches (the same measurement as `skidlab bench`); and the
//! torque map folded by hand (the hot path) against nalgebra's LU solve of the paper's matrices.

use skidlab::perf::Mode;
use skidlab::sim::ControllerSpec;

fn main() {
    // `cargo test --benches` passes no --bench flag; do a tiny run then.
    let runs = if std::env::args().any(|a| a == "--bench") {
        500
    } else {
        2
    };
    torque_map(if runs > 2 { 2_000_000 } else { 100 });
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

/// ns per torque-map evaluation, folded (`TorqueMap::torque`) and written as the matrices
/// (`model::matrices::torque_by_solve`), over `n` states.
fn torque_map(n: usize) {
    use skidlab::model::RobotParams;
    use std::hint::black_box;
    let p = RobotParams::default();
    let map = skidlab::control::TorqueMap::new(&p);
    let states: Vec<[f64; 6]> = (0..1024)
        .map(|k| {
            let t = k as f64 * 0.37;
            [
                t.sin(),
                t.cos(),
                t,
                0.5 * t.cos(),
                0.3 * t.sin(),
                0.1 * t.sin(),
            ]
        })
        .collect();
    let time = |f: &dyn Fn(&[f64; 6]) -> f64| {
        let t0 = std::time::Instant::now();
        let mut acc = 0.0;
        for i in 0..n {
            acc += f(black_box(&states[i % states.len()]));
        }
        black_box(acc);
        t0.elapsed().as_secs_f64() / n as f64 * 1e9
    };
    let folded = time(&|x| map.torque([0.3, -0.2], x)[0]);
    let solved =
        time(&|x| skidlab::model::matrices::torque_by_solve(&p, [0.3, -0.2], x).unwrap()[0]);
    println!("torque map: folded {folded:.1} ns/call, nalgebra LU solve of (NᵀE) τ = … {solved:.1} ns/call ({n} calls)");
}
