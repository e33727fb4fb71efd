//! Closed-loop behaviour of both controllers: MODEL.md §9 on the reduced model, and the full
//! model's outcomes with and without delay/hold.

use skidlab::reference::ReferenceSpec;
use skidlab::sim::ControllerSpec;
use skidlab::sim::{run, run_traced, PlantModel, RunConfig, PAPER_SIGMA};

fn config(kind: ControllerSpec, reference: &str, plant: PlantModel) -> RunConfig {
    let mut c = RunConfig::paper(kind, ReferenceSpec::parse(reference).unwrap());
    c.plant_model = plant;
    c.metrics.stop_on_failure = false;
    c
}

/// Largest error over t ≥ t0 from a trace.
fn max_error_after(c: &RunConfig, t0: f64) -> f64 {
    let (_, trace) = run_traced(&c.prepare().unwrap(), 0);
    trace
        .samples
        .iter()
        .filter(|s| s.t >= t0)
        .map(|s| s.error[0].hypot(s.error[1]))
        .fold(0.0, f64::max)
}

/// MODEL.md §9: on the reduced model from the projected paper initial state, both controllers
/// keep e < 5e-3 m for all t ≥ 20 s on the circle and the Lissajous (h = hold = 5 ms, no noise,
/// no delay, no saturation). A sign error or a wrong feedforward derivative in either law leaves
/// a steady error far above that on the Lissajous, whose curvature changes continuously.
#[test]
fn reduced_model_both_controllers_converge() {
    for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        for r in ["circle", "lissajous"] {
            let c = config(kind.clone(), r, PlantModel::Reduced);
            let e = max_error_after(&c, 20.0);
            assert!(e < 5e-3, "{kind:?} on {r}: max error after 20 s = {e}");
        }
    }
}

/// On the circle the reduced-model error decays to rounding: exponential convergence, as both
/// designs promise for the model they are designed on.
#[test]
fn reduced_model_circle_error_vanishes() {
    for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        let e = max_error_after(&config(kind.clone(), "circle", PlantModel::Reduced), 30.0);
        assert!(e < 1e-9, "{kind:?}: {e}");
    }
}

/// Full model, defaults (Coulomb friction, τmax = 150 N·m): both track the circle to about a
/// centimetre, but do not converge exactly (the paper's observed oscillation: the missing
/// constraint force).
#[test]
fn full_model_circle_both_track_within_centimetres() {
    for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        let m = run(
            &config(kind.clone(), "circle", PlantModel::Full)
                .prepare()
                .unwrap(),
            0,
        );
        assert!(!m.failed, "{kind:?}: {m:?}");
        assert!(m.rms_error < 0.03, "{kind:?}: rms {}", m.rms_error);
        assert!(
            m.rms_error > 1e-3,
            "{kind:?}: the full model should not converge exactly, rms {}",
            m.rms_error
        );
    }
}

/// Full model with a 10 ms delay and 10 ms hold (no noise), as this model produces it:
/// the Lyapunov law still tracks both references to within a few cm RMS, the DFL law diverges
/// (its error exceeds e_fail = 1 m). The bounds are tight enough that a wrong gain sign or a
/// missing feedforward term moves the Lyapunov RMS out of them.
#[test]
fn full_model_delay_and_hold_lyapunov_tracks_dfl_fails() {
    for (r, lo, hi) in [("circle", 0.005, 0.02), ("lissajous", 0.05, 0.10)] {
        let mut c = config(ControllerSpec::lyapunov(), r, PlantModel::Full);
        c.sampling.hold_s = 0.01;
        c.sampling.delay_s = 0.01;
        let m = run(&c.prepare().unwrap(), 0);
        assert!(
            !m.failed && m.rms_error > lo && m.rms_error < hi,
            "Lyapunov on {r}: {m:?}"
        );
        c.controller = ControllerSpec::dfl();
        let m = run(&c.prepare().unwrap(), 0);
        assert!(m.failed, "DFL on {r} with delay+hold should fail: {m:?}");
        assert_eq!(m.failure_reason.unwrap().as_str(), "error_exceeded");
        assert!(m.max_error > 1.0);
    }
}

/// Without delay, a 10 ms hold alone is harmless to both on the full model.
#[test]
fn full_model_hold_alone_both_track() {
    for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        let mut c = config(kind.clone(), "lissajous", PlantModel::Full);
        c.sampling.hold_s = 0.01;
        let m = run(&c.prepare().unwrap(), 0);
        assert!(!m.failed && m.rms_error < 0.25, "{kind:?}: {m:?}");
    }
}

/// With the paper's noise on the Lissajous, the Lyapunov law keeps tracking for every seed tried.
#[test]
fn full_model_noise_lyapunov_tracks_across_seeds() {
    let mut c = config(ControllerSpec::lyapunov(), "lissajous", PlantModel::Full);
    c.sampling.noise_sigma = PAPER_SIGMA;
    let p = c.prepare().unwrap();
    for seed in 0..8 {
        let m = run(&p, seed);
        assert!(!m.failed && m.rms_error < 0.12, "seed {seed}: {m:?}");
    }
}

/// The error metric on a failing run: a diverging run is a failure row, not a panic, and its
/// failure time lies inside the horizon.
#[test]
fn diverging_run_is_a_failure_with_a_time() {
    let mut c = config(ControllerSpec::dfl(), "circle", PlantModel::Reduced);
    c.sampling.hold_s = 0.01;
    c.sampling.delay_s = 0.01;
    c.metrics.stop_on_failure = true;
    let m = run(&c.prepare().unwrap(), 0);
    assert!(m.failed);
    let t = m.failure_time_s.unwrap();
    assert!(t > 0.0 && t <= 40.0, "{t}");
    assert!(m.simulated_s <= 40.0);
}

/// Saturation is applied: with a 50 N·m limit the peak applied torque is the limit and some
/// updates are clipped; with none the peak exceeds 150 N·m at the start.
#[test]
fn torque_limit_is_enforced() {
    let mut c = config(ControllerSpec::lyapunov(), "circle", PlantModel::Full);
    c.plant.torque_limit_nm = Some(50.0);
    let m = run(&c.prepare().unwrap(), 0);
    assert_eq!(m.peak_torque_nm, 50.0);
    assert!(m.saturated_fraction > 0.0);
    c.plant.torque_limit_nm = None;
    let m = run(&c.prepare().unwrap(), 0);
    assert!(m.peak_torque_nm > 150.0, "{}", m.peak_torque_nm);
    assert_eq!(m.saturated_fraction, 0.0);
}

/// MODEL.md §3 timing: a command computed at step i applies from step i + delay/h; before the
/// first arrives τ = (0, 0); with hold = 2 steps the applied input changes only every 2 steps.
#[test]
fn delay_and_hold_timing() {
    let mut c = config(ControllerSpec::lyapunov(), "lissajous", PlantModel::Full);
    c.metrics.horizon_s = 0.2;
    c.metrics.t_skip_s = 0.0;
    c.metrics.e_fail_m = 100.0;
    c.sampling.hold_s = 0.01;
    c.sampling.delay_s = 0.015; // 3 steps, longer than the hold
    c.plant.torque_limit_nm = None; // saturated commands would repeat ±τmax and hide the timing
    let (_, delayed) = run_traced(&c.prepare().unwrap(), 0);
    c.sampling.delay_s = 0.0;
    let (_, prompt) = run_traced(&c.prepare().unwrap(), 0);
    let s = &delayed.samples;
    for (k, sample) in s.iter().take(3).enumerate() {
        assert_eq!(
            sample.input,
            [0.0, 0.0],
            "step {k}: nothing has arrived yet"
        );
    }
    // The first command was computed at step 0 from the same state in both runs, so it is the
    // same command, arriving 3 steps later.
    assert_eq!(s[3].input, prompt.samples[0].input);
    assert_ne!(s[3].input, [0.0, 0.0]);
    // Commands computed at steps 0, 2, 4, … arrive at 3, 5, 7, …: the input is constant over
    // each pair of steps (3, 4), (5, 6), … and changes between them.
    for k in (3..30).step_by(2) {
        assert_eq!(s[k].input, s[k + 1].input, "held over steps {k}, {}", k + 1);
        assert_ne!(
            s[k + 1].input,
            s[k + 2].input,
            "a new command arrives at step {}",
            k + 2
        );
    }
    // Without delay the input changes exactly at multiples of the hold.
    let p = &prompt.samples;
    assert_eq!(p[0].input, p[1].input);
    assert_ne!(p[1].input, p[2].input);
}
