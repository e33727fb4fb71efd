//! Runs advanced in lock-step, [`BATCH_LANES`] at a time, one run per SIMD lane.
//!
//! Runs can share a batch when they share everything that decides the loop's control flow or is
//! evaluated once for all lanes: the [`BatchKey`]. Everything else (plant and nominal parameters,
//! gains, d0, noise σ and seed, torque limit, initial state, failure threshold) is per lane. The
//! lane arithmetic is the scalar arithmetic lane by lane ([`crate::numeric`]), so a run's metrics
//! do not depend on whether, or with which other runs, it was batched.

use super::config::{PlantModel, PreparedRun};
use super::metrics::RunMetrics;
use super::run::{run, run_lanes};
use crate::control::ControllerKind;
use crate::integrate::Integrator;
use crate::model::FrictionLaw;
use crate::numeric::Lanes;
use crate::reference::BuiltinReference;
use std::time::Instant;

/// Runs per batch: four `f64` lanes fill an AVX2 register (two SSE2 registers without AVX2).
pub const BATCH_LANES: usize = 4;

/// What the runs of one batch must share (floats compared by their bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BatchKey {
    controller: ControllerKind,
    plant_model: PlantModel,
    integrator: Integrator,
    plant_friction: (u8, u64),
    nominal_friction: (u8, u64),
    reference: (u8, [u64; 6]),
    step_s: u64,
    hold_s: u64,
    steps: u64,
    hold_steps: u64,
    delay_steps: u64,
    skip_steps: u64,
    stop_on_failure: bool,
}

fn friction_bits(law: FrictionLaw) -> (u8, u64) {
    match law {
        FrictionLaw::Coulomb => (0, 0),
        FrictionLaw::Smooth { epsilon_mps } => (1, epsilon_mps.to_bits()),
    }
}

fn reference_bits(r: &BuiltinReference) -> (u8, [u64; 6]) {
    match r {
        BuiltinReference::Circle(c) => (
            0,
            [
                c.center_m[0].to_bits(),
                c.center_m[1].to_bits(),
                c.radius_m.to_bits(),
                c.rate_radps.to_bits(),
                0,
                0,
            ],
        ),
        BuiltinReference::Lissajous(l) => (
            1,
            [
                l.center_m[0].to_bits(),
                l.center_m[1].to_bits(),
                l.amplitude_m[0].to_bits(),
                l.amplitude_m[1].to_bits(),
                l.freq_radps[0].to_bits(),
                l.freq_radps[1].to_bits(),
            ],
        ),
    }
}

impl BatchKey {
    /// The key of a prepared run.
    pub fn of(run: &PreparedRun) -> BatchKey {
        let c = &run.config;
        BatchKey {
            controller: c.controller.kind,
            plant_model: c.plant_model,
            integrator: c.sampling.integrator,
            plant_friction: friction_bits(c.plant.friction_law),
            nominal_friction: friction_bits(c.nominal.friction_law),
            reference: reference_bits(&c.reference),
            step_s: c.sampling.step_s.to_bits(),
            hold_s: c.sampling.hold_s.to_bits(),
            steps: run.steps,
            hold_steps: run.hold_steps,
            delay_steps: run.delay_steps,
            skip_steps: run.skip_steps,
            stop_on_failure: c.metrics.stop_on_failure,
        }
    }
}

/// Simulate every `(run, noise seed)` of `jobs`, batching runs that share a [`BatchKey`] (in
/// order of appearance, [`BATCH_LANES`] at a time; a remainder of two or three fills a padded
/// batch, a remainder of one runs alone). The result
/// is in `jobs`' order and equals `jobs.iter().map(|(r, s)| run(r, *s))` bit for bit.
pub fn run_batch(jobs: &[(&PreparedRun, u64)]) -> Vec<RunMetrics> {
    run_batch_with(jobs, Simd::Best)
}

/// [`run_batch`] with each run's wall time, s: a batched run's is its batch's divided by the
/// runs in it (the lanes run together, so nothing finer exists).
pub fn run_batch_timed(jobs: &[(&PreparedRun, u64)]) -> Vec<(RunMetrics, f64)> {
    batch_jobs(jobs, Simd::Best)
}

/// Which instruction set a batch may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// AVX2 where the CPU has it, else the baseline (SSE2 on x86-64).
    Best,
    /// The target's baseline only (for tests that compare the two).
    Baseline,
}

/// [`run_batch`] with a chosen instruction set; the results are the same bits for either.
pub fn run_batch_with(jobs: &[(&PreparedRun, u64)], simd: Simd) -> Vec<RunMetrics> {
    batch_jobs(jobs, simd).into_iter().map(|(m, _)| m).collect()
}

fn batch_jobs(jobs: &[(&PreparedRun, u64)], simd: Simd) -> Vec<(RunMetrics, f64)> {
    let mut groups: Vec<(BatchKey, Vec<usize>)> = Vec::new();
    for (i, (r, _)) in jobs.iter().enumerate() {
        let k = BatchKey::of(r);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => g.1.push(i),
            None => groups.push((k, vec![i])),
        }
    }
    let mut out: Vec<Option<(RunMetrics, f64)>> = vec![None; jobs.len()];
    for (_, members) in &groups {
        for lanes in members.chunks(BATCH_LANES) {
            let t0 = Instant::now();
            if lanes.len() == 1 {
                let i = lanes[0];
                out[i] = Some((run(jobs[i].0, jobs[i].1), t0.elapsed().as_secs_f64()));
                continue;
            }
            // Two or three runs: a batch padded with copies of the last (whose results are
            // dropped) still costs less than running them one by one.
            let padded = |k: usize| lanes[k.min(lanes.len() - 1)];
            let runs: Vec<&PreparedRun> = (0..BATCH_LANES).map(|k| jobs[padded(k)].0).collect();
            let seeds: Vec<u64> = (0..BATCH_LANES).map(|k| jobs[padded(k)].1).collect();
            let metrics = simulate_lanes(&runs, &seeds, simd);
            let wall = t0.elapsed().as_secs_f64() / lanes.len() as f64;
            for (&i, m) in lanes.iter().zip(metrics) {
                out[i] = Some((m, wall));
            }
        }
    }
    out.into_iter()
        .map(|m| m.expect("every job is simulated"))
        .collect()
}

/// The instruction set [`Simd::Best`] picks on this CPU: "avx2", or the target's baseline.
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            return "avx2";
        }
        "sse2 (x86-64 baseline)"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "the target's baseline"
    }
}

/// One full batch, with AVX2 where the CPU has it (the same IEEE operations, so the same bits:
/// no FMA is enabled).
fn simulate_lanes(runs: &[&PreparedRun], seeds: &[u64], simd: Simd) -> Vec<RunMetrics> {
    #[cfg(target_arch = "x86_64")]
    {
        if simd == Simd::Best && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { simulate_lanes_avx2(runs, seeds) };
        }
    }
    let _ = simd; // only x86-64 has a second instruction set to choose
    run_lanes::<Lanes<BATCH_LANES>, ()>(runs, seeds, &mut ())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn simulate_lanes_avx2(runs: &[&PreparedRun], seeds: &[u64]) -> Vec<RunMetrics> {
    run_lanes::<Lanes<BATCH_LANES>, ()>(runs, seeds, &mut ())
}
