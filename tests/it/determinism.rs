//! Determinism is a contract: the same configuration and seed give bit-identical metrics.

use skidlab::reference::ReferenceSpec;
use skidlab::sim::ControllerSpec;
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
        m.counters[0],
        m.failed as u64,
        m.simulated_s.to_bits(),
    ]
}

fn noisy(kind: ControllerSpec) -> RunConfig {
    let mut c = RunConfig::paper(kind, ReferenceSpec::parse("lissajous").unwrap());
    c.sampling.noise_sigma = PAPER_SIGMA;
    c.sampling.hold_s = 0.01;
    c.sampling.delay_s = 0.01;
    c
}

#[test]
fn same_seed_is_bit_identical_and_tracing_does_not_change_results() {
    for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        let p = noisy(kind.clone()).prepare().unwrap();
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
    let p = noisy(ControllerSpec::lyapunov()).prepare().unwrap();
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

/// Golden values: the paper's Lissajous + noise + delay + hold for seed 7, pinned to the bit,
/// and the same without noise for both laws. Re-mint only on purpose (a deliberate change of
/// model, loop or stream), never to make a test pass: `cargo test --test it determinism::golden
/// -- --nocapture` prints the new values. History: the noisy value was re-minted when the
/// measurement noise moved from rand_distr's scalar ziggurat to Box–Muller in lanes (issue
/// 14); the noiseless values were minted then from the code before that change and did not
/// move with the AVX2 registers, the eight-lane batches or the vectorised metrics.
#[test]
fn golden_metrics() {
    let p = noisy(ControllerSpec::lyapunov()).prepare().unwrap();
    let m = run(&p, 7);
    let quiet = |kind| {
        let mut c = noisy(kind);
        c.sampling.noise_sigma = [0.0; 6];
        run(&c.prepare().unwrap(), 7).rms_error
    };
    let (ql, qd) = (
        quiet(ControllerSpec::lyapunov()),
        quiet(ControllerSpec::dfl()),
    );
    println!(
        "golden rms_error bits: {:#x} ({}); noiseless lyapunov {:#x} ({ql}), dfl {:#x} ({qd})",
        m.rms_error.to_bits(),
        m.rms_error,
        ql.to_bits(),
        qd.to_bits(),
    );
    assert_eq!(
        m.rms_error.to_bits(),
        GOLDEN_LYAPUNOV_RMS_BITS,
        "rms_error = {}",
        m.rms_error
    );
    assert_eq!(ql.to_bits(), GOLDEN_NOISELESS_LYAPUNOV_RMS_BITS, "{ql}");
    assert_eq!(qd.to_bits(), GOLDEN_NOISELESS_DFL_RMS_BITS, "{qd}");
}

const GOLDEN_LYAPUNOV_RMS_BITS: u64 = 0x3fb2ecaa932daedf;
const GOLDEN_NOISELESS_LYAPUNOV_RMS_BITS: u64 = 0x3fb2225f25897201;
const GOLDEN_NOISELESS_DFL_RMS_BITS: u64 = 0x401ada5c2eaa5ccf;

/// The experiment file whose random-axis draws [`golden_random_axis_draws`] pins: one axis of
/// each distribution kind, on axes from the start, middle and end of `AxisName`'s list.
const RANDOM_AXES_PLAN: &str = r#"
name = "draws"
seed = 2024
replicates = 6
[axes]
noise_scale = { uniform = [0.0, 3.0] }
sigma_theta_rad = { normal = [0.001, 0.0002] }
mass_error = { uniform = [-0.2, 0.2] }
d0_m = { log_uniform = [0.1, 0.3] }
plant_lateral_friction = { choice = [0.4, 0.5, 0.6] }
theta0_offset_rad = { normal = [0.0, 0.05] }
delay_s = { values = [0.0, 0.01] }
"#;

/// Golden random-axis draws: the bits of every drawn value of 24 runs, hashed. A seed means the
/// same plant and noise across versions only if this holds; it pins the axis stream ids
/// (`AxisName::stream_id`) and the samplers. Minted from 0.2.0's code (identical rows from the
/// binary before the stream ids were written out). Re-mint only on purpose.
#[test]
fn golden_random_axis_draws() {
    let plan = skidlab::experiment::Plan::from_toml(RANDOM_AXES_PLAN, "draws.toml").unwrap();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut drawn = 0;
    for id in 0..plan.total_runs() {
        for (axis, v) in plan.run_spec(id).axis_values {
            let bits = match v {
                skidlab::experiment::AxisValue::Num(x) => x.to_bits(),
                skidlab::experiment::AxisValue::Str(s) => s.len() as u64,
            };
            for b in axis.key().bytes().chain(bits.to_le_bytes()) {
                h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
            drawn += 1;
        }
    }
    println!("golden random-axis draws: {h:#x} over {drawn} values");
    assert_eq!(drawn, 24 * 7, "every run carries its seven axis values");
    assert_eq!(h, GOLDEN_RANDOM_AXIS_DRAWS, "random-axis draws changed");
}

const GOLDEN_RANDOM_AXIS_DRAWS: u64 = 0x1ede2ca56617eedd;

/// A batch's lanes are the runs simulated alone, bit for bit, whatever their neighbours: lanes
/// differ in seed, noise (including none), plant mass, torque limit (including none), d0, initial
/// pose and failure threshold; some fail early (and stop) while others run on; jobs of three
/// batch keys are interleaved and make full batches, padded batches and a run alone; and the
/// portable and AVX2 code paths agree.
#[test]
fn batched_runs_equal_single_runs_bit_for_bit() {
    use skidlab::integrate::Integrator;
    use skidlab::model::FrictionLaw;
    use skidlab::sim::{run_batch_with, PlantModel, PreparedRun, Simd};
    let mut configs = Vec::new();
    // 13 per controller: three full batches and a run alone.
    for k in 0..13u32 {
        for kind in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
            let mut c = noisy(kind.clone());
            let f = k as f64;
            c.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * (k % 3) as f64);
            c.plant.mass_kg *= 1.0 + 0.03 * (f - 5.0);
            c.plant.torque_limit_nm = match k % 4 {
                0 => None,
                1 => Some(60.0),
                _ => Some(150.0 + 10.0 * f),
            };
            c.nominal.d0_m = 0.15 + 0.01 * f;
            c.initial_state[0] += 0.1 * f;
            c.initial_state[2] -= 0.05 * f;
            c.metrics.e_fail_m = if k == 5 { 0.05 } else { 1.0 };
            c.metrics.horizon_s = 12.0;
            configs.push(c);
        }
    }
    // A second key: reduced plant, RK4, circle, smooth friction, no early stop; seven runs: a
    // full batch and a padded one of three.
    for k in 0..7u32 {
        let mut c = RunConfig::paper(
            ControllerSpec::dfl(),
            ReferenceSpec::parse("circle").unwrap(),
        );
        c.plant_model = PlantModel::Reduced;
        c.sampling.integrator = Integrator::Rk4;
        c.plant.friction_law = FrictionLaw::Smooth { epsilon_mps: 0.01 };
        c.nominal.friction_law = FrictionLaw::Smooth { epsilon_mps: 0.01 };
        c.sampling.noise_sigma = PAPER_SIGMA;
        c.metrics.stop_on_failure = false;
        c.metrics.horizon_s = 6.0;
        c.initial_state[1] += 0.2 * k as f64;
        configs.push(c);
    }
    // A third key, two runs: one padded batch.
    for k in 0..2u32 {
        let mut c = noisy(ControllerSpec::lyapunov());
        c.reference = ReferenceSpec::parse("circle").unwrap();
        c.metrics.horizon_s = 6.0;
        c.initial_state[0] -= k as f64;
        configs.push(c);
    }
    let prepared: Vec<PreparedRun> = configs.iter().map(|c| c.prepare().unwrap()).collect();
    let jobs: Vec<(&PreparedRun, u64)> = prepared
        .iter()
        .enumerate()
        .map(|(i, p)| (p, 1000 + i as u64))
        .collect();
    let alone: Vec<Vec<u64>> = jobs.iter().map(|(p, s)| bits(&run(p, *s))).collect();
    let failed = jobs.iter().filter(|(p, s)| run(p, *s).failed).count();
    assert!(
        failed > 0 && failed < jobs.len(),
        "{failed} failures: want a mix"
    );
    for simd in [Simd::Best, Simd::Baseline] {
        let batched: Vec<Vec<u64>> = run_batch_with(&jobs, simd).iter().map(bits).collect();
        for (i, (a, b)) in alone.iter().zip(&batched).enumerate() {
            assert_eq!(a, b, "job {i} ({simd:?}) differs batched");
        }
    }
    explicit_normals_are_the_seeded_stream(&jobs, &alone);
}

/// Explicit normals (subset simulation's input) holding each seed's stream give the seeded
/// runs' bits, batched and alone; other normals give other results; a short buffer is an
/// error naming the job, never a silently noiseless tail.
fn explicit_normals_are_the_seeded_stream(
    jobs: &[(&skidlab::sim::PreparedRun, u64)],
    alone: &[Vec<u64>],
) {
    use skidlab::sim::noise::stream_normals;
    use skidlab::sim::{run_batch_normals, run_with_normals};
    let buffers: Vec<Vec<f64>> = jobs
        .iter()
        .map(|(p, s)| stream_normals(*s, p.noise_normals()))
        .collect();
    let with: Vec<(&skidlab::sim::PreparedRun, &[f64])> = jobs
        .iter()
        .zip(&buffers)
        .map(|((p, _), z)| (*p, z.as_slice()))
        .collect();
    let batched: Vec<Vec<u64>> = run_batch_normals(&with).unwrap().iter().map(bits).collect();
    for (i, (a, b)) in alone.iter().zip(&batched).enumerate() {
        assert_eq!(a, b, "job {i} differs with its stream as explicit normals");
        let one = run_with_normals(with[i].0, with[i].1).unwrap();
        assert_eq!(a, &bits(&one), "job {i} alone with explicit normals");
    }
    // Negated normals are other noise: a noisy run's error changes.
    let k = jobs
        .iter()
        .position(|(p, _)| p.config.sampling.noise_sigma.iter().any(|s| *s != 0.0))
        .expect("a noisy job");
    let flipped: Vec<f64> = buffers[k].iter().map(|z| -z).collect();
    let m = run_with_normals(jobs[k].0, &flipped).unwrap();
    assert_ne!(bits(&m), alone[k], "the normals are read");
    let short = &buffers[1][..buffers[1].len() - 1];
    let err = run_batch_normals(&[with[0], (with[1].0, short)]).unwrap_err();
    assert_eq!(err.param, "jobs[1].noise", "{err}");
}
