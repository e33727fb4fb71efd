//! Determinism is a contract: the same configuration and seed give bit-identical metrics.

use skidlab::control::{ControllerKind, ControllerSpec};
use skidlab::reference::BuiltinReference;
use skidlab::sim::{run, run_traced, RunConfig, RunMetrics, PAPER_SIGMA};

fn bits(m: &RunMetrics) -> Vec<u64> {
    vec![
        m.rms_error.to_bits(),
        m.max_error.to_bits(),
        m.final_error.to_bits(),
        m.peak_torque_nm.to_bits(),
        m.mean_abs_torque_nm.to_bits(),
        m.saturated_fraction.to_bits(),
        m.icr_outside_fraction.to_bits(),
        m.dfl_guard_hits,
        m.failed as u64,
        m.simulated_s.to_bits(),
    ]
}

fn noisy(kind: ControllerKind) -> RunConfig {
    let mut c = RunConfig::paper(
        ControllerSpec::paper(kind),
        BuiltinReference::parse("lissajous").unwrap(),
    );
    c.sampling.noise_sigma = PAPER_SIGMA;
    c.sampling.hold_s = 0.01;
    c.sampling.delay_s = 0.01;
    c
}

#[test]
fn same_seed_is_bit_identical_and_tracing_does_not_change_results() {
    for kind in [ControllerKind::Lyapunov, ControllerKind::Dfl] {
        let p = noisy(kind).prepare().unwrap();
        let a = run(&p, 12345);
        let b = run(&p, 12345);
        assert_eq!(bits(&a), bits(&b));
        let (c, _) = run_traced(&p, 12345);
        assert_eq!(bits(&a), bits(&c));
        // Across threads too.
        let h = std::thread::spawn(move || run(&p, 12345)).join().unwrap();
        assert_eq!(bits(&a), bits(&h));
    }
}

#[test]
fn different_seeds_give_different_noise() {
    let p = noisy(ControllerKind::Lyapunov).prepare().unwrap();
    let (_, t1) = run_traced(&p, 1);
    let (_, t2) = run_traced(&p, 2);
    assert_ne!(t1.samples[0].measurement, t2.samples[0].measurement);
    // Noise is zero-mean with the configured σ: check the first component's sample std.
    let d: Vec<f64> = t1
        .samples
        .iter()
        .step_by(2)
        .map(|s| s.measurement[0] - s.state[0])
        .collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(
        (sd - PAPER_SIGMA[0]).abs() < 0.1 * PAPER_SIGMA[0],
        "sample sd {sd}"
    );
    assert!(
        mean.abs() < 4.0 * PAPER_SIGMA[0] / n.sqrt(),
        "sample mean {mean}"
    );
    assert_ne!(bits(&run(&p, 1)), bits(&run(&p, 2)));
}

/// Golden values: the paper's Lissajous + noise + delay + hold for seed 7, pinned to the bit.
/// Re-mint only on purpose (a deliberate change of model, loop or stream), never to make a
/// test pass: `cargo test --test determinism -- --nocapture golden` prints the new values.
#[test]
fn golden_metrics() {
    let p = noisy(ControllerKind::Lyapunov).prepare().unwrap();
    let m = run(&p, 7);
    println!(
        "golden rms_error bits: {:#x} ({})",
        m.rms_error.to_bits(),
        m.rms_error
    );
    assert_eq!(
        m.rms_error.to_bits(),
        GOLDEN_LYAPUNOV_RMS_BITS,
        "rms_error = {}",
        m.rms_error
    );
}

const GOLDEN_LYAPUNOV_RMS_BITS: u64 = 0x3fb3280f8cdad2f4;
