//! One run: simulate it through its law's monomorphic loop.

use super::config::PreparedRun;
use super::metrics::RunMetrics;
use super::noise::Noise;
use super::trace::{Observer, Trace};
use crate::param::ParamError;

/// Simulate `run` with measurement noise from `seed`'s noise stream. Deterministic: the same
/// `(run, seed)` gives bit-identical metrics on any machine, thread or split.
pub fn run(run: &PreparedRun, seed: u64) -> RunMetrics {
    run.config
        .controller
        .erased()
        .simulate_one(run, Noise::Seed(seed), None)
}

/// Simulate `run` with explicit measurement noise: `normals` are read in order, six per
/// controller update (X, Y, θ, Ẋ, Ẏ, θ̇, each scaled by its σ), as a seeded run reads its
/// stream; so a buffer holding a stream's normals gives that seed's bits. Errors if `normals`
/// is shorter than [`PreparedRun::noise_normals`] (longer is fine: the rest is unread).
pub fn run_with_normals(run: &PreparedRun, normals: &[f64]) -> Result<RunMetrics, ParamError> {
    check_normals(run, normals)?;
    Ok(run
        .config
        .controller
        .erased()
        .simulate_one(run, Noise::Normals(normals), None))
}

/// That `normals` cover every update of `run`.
pub(crate) fn check_normals(run: &PreparedRun, normals: &[f64]) -> Result<(), ParamError> {
    let needed = run.noise_normals();
    if normals.len() < needed {
        return Err(ParamError::new(
            "noise",
            format!(
                "{} explicit normals given; the run reads {needed} (six per update)",
                normals.len()
            ),
        ));
    }
    Ok(())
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
    run_observed_with(run, Noise::Seed(seed), obs)
}

/// [`run_observed`] with any noise (explicit normals must have been checked).
pub(crate) fn run_observed_with<O: Observer>(
    run: &PreparedRun,
    noise: Noise<'_>,
    obs: &mut O,
) -> RunMetrics {
    let law = run.config.controller.erased();
    if !O::ACTIVE {
        return law.simulate_one(run, noise, None);
    }
    let mut forward = |s: &super::TraceSample| obs.on_step(s);
    law.simulate_one(run, noise, Some(&mut forward))
}

/// [`run_with_normals`], recording every step.
pub fn run_traced_with_normals(
    run: &PreparedRun,
    normals: &[f64],
) -> Result<(RunMetrics, Trace), ParamError> {
    check_normals(run, normals)?;
    let mut trace = Trace {
        samples: Vec::with_capacity(run.steps as usize + 1),
    };
    let m = run_observed_with(run, Noise::Normals(normals), &mut trace);
    Ok((m, trace))
}
