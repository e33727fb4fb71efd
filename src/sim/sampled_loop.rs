//! The sampled closed loop of MODEL.md §3, generic over plant, integrator, reference and
//! observer so that each combination compiles to its own allocation-free step loop.
//!
//! At integration step i (t = i·h), in this order:
//! 1. score the true state (error, ICR) and check for failure;
//! 2. if i is a multiple of hold/h: measure (true kinematics + fresh Gaussian noise), compute
//!    `u`, map it to torques with the nominal model and saturate (full plant), and queue the
//!    command to apply from step i + delay/h;
//! 3. apply every queued command whose time has come (the latest wins), τ = (0, 0) before the
//!    first;
//! 4. take one integration step with that input held.

use super::config::PreparedRun;
use super::metrics::{FailureReason, MetricsAccumulator, RunMetrics};
use super::trace::{Observer, TraceSample};
use crate::control::{Controller, TorqueMap};
use crate::integrate::FixedStep;
use crate::model::{body_velocity, Plant};
use crate::reference::Reference;
use rand::rngs::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// Everything the loop needs, built once per run.
pub(crate) struct LoopParts<'a, P, R> {
    pub run: &'a PreparedRun,
    pub plant: P,
    pub reference: R,
    pub controller: Controller,
    pub torque_map: TorqueMap,
    pub noise: ChaCha8Rng,
}

/// Run the loop from `x0` to the horizon (or the first failure, if asked), reporting steps to
/// `obs`. Never panics on divergence: a non-finite state ends the run as a failure.
pub(crate) fn simulate<const N: usize, P: Plant<N>, S: FixedStep, R: Reference, O: Observer>(
    parts: LoopParts<'_, P, R>,
    x0: [f64; N],
    obs: &mut O,
) -> RunMetrics {
    let LoopParts {
        run,
        plant,
        reference,
        mut controller,
        torque_map,
        mut noise,
    } = parts;
    let cfg = &run.config;
    let h = cfg.sampling.step_s;
    let hold_s = cfg.sampling.hold_s;
    let sigma = cfg.sampling.noise_sigma;
    let noisy = sigma.iter().any(|s| *s != 0.0);
    let limit = if P::TAKES_TORQUE {
        cfg.plant.torque_limit_nm
    } else {
        None
    };
    // The tracked point is the controller's control point (nominal d0): on the full plant d0 is a
    // design choice, not a physical parameter.
    let d0 = cfg.nominal.d0_m;
    let e_fail = cfg.metrics.e_fail_m;
    let stop_on_failure = cfg.metrics.stop_on_failure;
    let (hold, delay, steps, skip) = (run.hold_steps, run.delay_steps, run.steps, run.skip_steps);

    let mut acc =
        MetricsAccumulator::new(cfg.plant.a_m, cfg.plant.b_m, cfg.metrics.icr_min_rate_radps);
    let mut queue: VecDeque<(u64, [f64; 2])> = VecDeque::with_capacity((delay / hold + 2) as usize);
    let mut input = [0.0f64; 2];
    let mut meas = [0.0f64; 6];
    let mut failure: Option<(FailureReason, f64)> = None;
    let mut x = x0;
    let mut i: u64 = 0;

    loop {
        let t = i as f64 * h;
        let kin = plant.kinematics(&x);
        let (sn, cs) = kin[2].sin_cos();
        let xi = [kin[0] + d0 * cs, kin[1] + d0 * sn];
        let xr = reference.position(t);
        let err = [xi[0] - xr[0], xi[1] - xr[1]];
        // sqrt(x² + y²) rather than hypot: errors are metres, far from overflow, and hypot costs
        // ~5% of a run.
        let e = (err[0] * err[0] + err[1] * err[1]).sqrt();
        let in_window = i >= skip;
        let (_, vy) = body_velocity(cs, sn, kin[3], kin[4]);
        acc.error(e, in_window, vy, kin[5]);
        if failure.is_none() && in_window && !(e <= e_fail) {
            failure = Some((FailureReason::ErrorExceeded, t));
        }
        // What an observer sees of this step; measurement and input are updated below.
        let mut sample = TraceSample {
            t,
            state: kin,
            reference: xr,
            control_point: xi,
            measurement: meas,
            input,
            error: err,
        };
        if i == steps || (failure.is_some() && stop_on_failure) {
            if O::ACTIVE {
                obs.on_step(&sample);
            }
            break;
        }

        if i % hold == 0 {
            meas = kin;
            if noisy {
                for k in 0..6 {
                    let z: f64 = StandardNormal.sample(&mut noise);
                    meas[k] += sigma[k] * z;
                }
            }
            let rs = reference.sample(t);
            let u = controller.update(&meas, &rs, hold_s);
            let mut cmd = if P::TAKES_TORQUE {
                torque_map.torque(u, &meas)
            } else {
                u
            };
            let mut sat = false;
            if let Some(l) = limit {
                for c in cmd.iter_mut() {
                    // NaN stays NaN (and the state then fails as non-finite), never clipped to a bound.
                    if *c > l {
                        *c = l;
                        sat = true;
                    } else if *c < -l {
                        *c = -l;
                        sat = true;
                    }
                }
            }
            acc.update(sat);
            queue.push_back((i + delay, cmd));
        }
        while let Some(&(at, cmd)) = queue.front() {
            if at > i {
                break;
            }
            input = cmd;
            queue.pop_front();
        }
        if P::TAKES_TORQUE {
            acc.torque(&input);
        }
        if O::ACTIVE {
            sample.measurement = meas;
            sample.input = input;
            obs.on_step(&sample);
        }

        let held = input;
        x = S::step(&|s: &[f64; N]| plant.rhs(s, &held), &x, h);
        i += 1;
        if x.iter().any(|v| !v.is_finite()) {
            if failure.is_none() {
                failure = Some((FailureReason::NonFiniteState, i as f64 * h));
            }
            break;
        }
    }
    acc.finish(
        P::TAKES_TORQUE,
        failure,
        controller.guard_hits(),
        i as f64 * h,
    )
}
