//! The sampled closed loop of MODEL.md §3, generic over the number type (one run, or a batch of
//! runs in lock-step), plant, integrator, reference and observer, so that each combination
//! compiles to its own allocation-free step loop.
//!
//! At integration step i (t = i·h), in this order:
//! 1. score the true state (error, ICR) and check for failure;
//! 2. if i is a multiple of hold/h: measure (true kinematics + fresh Gaussian noise), compute
//!    `u`, map it to torques with the nominal model and saturate (full plant), and queue the
//!    command to apply from step i + delay/h;
//! 3. apply every queued command whose time has come (the latest wins), τ = (0, 0) before the
//!    first;
//! 4. take one integration step with that input held.
//!
//! A batch's lanes share everything that decides the loop's control flow (step, hold, delay,
//! horizon, scoring window, early stop: see [`super::batch::BatchKey`]); everything else is
//! per lane. A lane that has finished keeps being advanced with its initial state and zero
//! input (so it stays finite and cheap) until the last lane finishes; its metrics are frozen.

use super::config::PreparedRun;
use super::judge::Judge;
use super::metrics::{MetricsAccumulator, RunMetrics};
use super::noise::{LaneNormals, Source};
use super::trace::{Observer, TraceSample};
use crate::control::{ControllerLanes, TorqueMap};
use crate::integrate::{FixedStep, Rhs};
use crate::model::{body_velocity, Plant};
use crate::numeric::Real;
use crate::reference::Reference;
use std::collections::VecDeque;

/// Everything the loop needs, built once per run (or batch: one entry of `runs`/`noise` per
/// lane).
pub(crate) struct LoopParts<'a, T, P, R, C> {
    pub runs: &'a [&'a PreparedRun],
    pub plant: P,
    pub reference: R,
    pub controller: C,
    pub torque_map: TorqueMap<T>,
    pub noise: Vec<Source<'a>>,
}

/// Run the loop from `x0` to the horizon (or each lane's first failure, if asked), reporting
/// lane 0's steps to `obs`. Never panics on divergence: a non-finite state ends that lane's run
/// as a failure. Returns one [`RunMetrics`] per lane.
#[inline(always)]
pub(crate) fn simulate<
    T: Real,
    const N: usize,
    P: Plant<T, N>,
    S: FixedStep,
    R: Reference,
    C: ControllerLanes<T>,
    O: Observer,
>(
    parts: LoopParts<'_, T, P, R, C>,
    x0: [T; N],
    obs: &mut O,
) -> Vec<RunMetrics> {
    let LoopParts {
        runs,
        plant,
        reference,
        mut controller,
        torque_map,
        mut noise,
    } = parts;
    let lanes = T::LANES;
    assert_eq!(runs.len(), lanes, "one run per lane");
    let first = runs[0];
    let cfg = &first.config;
    let h = cfg.sampling.step_s;
    let hold_s = cfg.sampling.hold_s;
    let stop_on_failure = cfg.metrics.stop_on_failure;
    let (hold, delay, steps, skip) = (
        first.hold_steps,
        first.delay_steps,
        first.steps,
        first.skip_steps,
    );
    let lane = |f: &dyn Fn(&PreparedRun) -> f64| T::from_fn(|l| f(runs[l]));
    let sigma: [T; 6] = std::array::from_fn(|k| lane(&|r| r.config.sampling.noise_sigma[k]));
    let noisy: Vec<bool> = runs
        .iter()
        .map(|r| r.config.sampling.noise_sigma.iter().any(|s| *s != 0.0))
        .collect();
    // Every lane reads its normals whenever any lane is noisy (see `noise`); a noiseless
    // batch draws none.
    let mut normals = noisy
        .contains(&true)
        .then(|| LaneNormals::<T>::from_sources(std::mem::take(&mut noise)));
    // An unlimited actuator is a limit of +∞: no finite command and no NaN compares above it.
    let limit = lane(&|r| match r.config.plant.torque_limit_nm {
        Some(l) if P::TAKES_TORQUE => l,
        _ => f64::INFINITY,
    });
    // The tracked point is the controller's control point (nominal d0): on the full plant d0 is a
    // design choice, not a physical parameter.
    let d0 = lane(&|r| r.config.nominal.d0_m);

    let mut acc = MetricsAccumulator::<T>::new(
        lane(&|r| r.config.plant.a_m),
        lane(&|r| r.config.plant.b_m),
        lane(&|r| r.config.metrics.icr_min_rate_radps),
    );
    let mut judge = Judge::<T>::new(runs, first.skip_steps);
    let mut out: Vec<Option<RunMetrics>> = vec![None; lanes];
    let mut live = lanes;
    let zero = T::splat(0.0);
    // Lanes that have finished; rebuilt only when `live` drops below `done_live`.
    let mut done = T::gt(zero, zero);
    let mut done_live = lanes;
    let mask_of = |on: &dyn Fn(usize) -> bool| T::gt(T::from_fn(|l| on(l) as u8 as f64), zero);
    let done_of = |out: &[Option<RunMetrics>]| mask_of(&|l| out[l].is_some());
    let noisy_mask = mask_of(&|l| noisy[l]);

    let mut queue: VecDeque<(u64, [T; 2])> = VecDeque::with_capacity((delay / hold + 2) as usize);
    let mut input = [zero; 2];
    let mut meas = [zero; 6];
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
        judge.observe(i, in_window, e, t, |l| out[l].is_none());
        for (l, slot) in out.iter_mut().enumerate() {
            if slot.is_some() {
                continue;
            }
            if i == steps || (judge.failed(l) && stop_on_failure) {
                let verdict = judge.verdict(l, acc.max_error(l));
                *slot = Some(acc.finish(l, P::TAKES_TORQUE, verdict, controller.counters(l), t));
                live -= 1;
            }
        }
        if live < done_live {
            done = done_of(&out);
            done_live = live;
        }
        if live == 0 {
            if O::ACTIVE {
                obs.on_step(&trace_sample(t, &kin, xr, &xi, &meas, &input, &err));
            }
            break;
        }

        // `%` rather than `is_multiple_of`: hold ≥ 1 is validated, and the hot loop needs no
        // zero check.
        #[allow(clippy::manual_is_multiple_of)]
        if i % hold == 0 {
            meas = kin;
            if let Some(normals) = normals.as_mut() {
                let z = normals.update();
                for k in 0..6 {
                    meas[k] = T::select(noisy_mask, kin[k] + sigma[k] * z[k], kin[k]);
                }
            }
            let rs = reference.sample(t).splat::<T>();
            let u = controller.update(&meas, &rs, hold_s);
            let mut cmd = if P::TAKES_TORQUE {
                torque_map.torque(u, &meas)
            } else {
                u
            };
            // NaN stays NaN (and the state then fails as non-finite), never clipped to a bound.
            let mut sat = done & !done;
            for c in cmd.iter_mut() {
                let (hi, lo) = (c.gt(limit), c.lt(-limit));
                *c = T::select(hi, limit, T::select(lo, -limit, *c));
                sat = sat | hi | lo;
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
        if live < lanes {
            for c in input.iter_mut() {
                *c = T::select(done, zero, *c);
            }
        }
        if P::TAKES_TORQUE {
            acc.torque(&input);
        }
        if O::ACTIVE {
            obs.on_step(&trace_sample(t, &kin, xr, &xi, &meas, &input, &err));
        }

        x = S::step(
            &Held {
                plant: &plant,
                input,
            },
            &x,
            h,
        );
        i += 1;
        let mut finite = x[0].finite();
        for v in &x[1..] {
            finite = finite & v.finite();
        }
        for (l, slot) in out.iter_mut().enumerate() {
            if slot.is_none() && !T::mask_lane(finite, l) {
                judge.non_finite(l, i as f64 * h);
                let verdict = judge.verdict(l, acc.max_error(l));
                *slot = Some(acc.finish(
                    l,
                    P::TAKES_TORQUE,
                    verdict,
                    controller.counters(l),
                    i as f64 * h,
                ));
                live -= 1;
            }
        }
        if live == 0 {
            break;
        }
        if live < done_live {
            done = done_of(&out);
            done_live = live;
        }
        if live < lanes {
            // A loop, not `array::from_fn`: its closure stays out of line (out of AVX2 code).
            for k in 0..N {
                x[k] = T::select(done, x0[k], x[k]);
            }
        }
    }
    out.into_iter()
        .map(|m| m.expect("every lane finishes before the loop ends"))
        .collect()
}

/// The plant with its input held over a step, inlined into every stage of the step.
struct Held<'p, T, P> {
    plant: &'p P,
    input: [T; 2],
}

impl<T: Real, const N: usize, P: Plant<T, N>> Rhs<T, N> for Held<'_, T, P> {
    #[inline(always)]
    fn eval(&self, x: &[T; N]) -> [T; N] {
        self.plant.rhs(x, &self.input)
    }
}

/// Lane 0 of a step, as an observer sees it (observers watch single runs).
#[inline(always)]
fn trace_sample<T: Real>(
    t: f64,
    kin: &[T; 6],
    xr: [f64; 2],
    xi: &[T; 2],
    meas: &[T; 6],
    input: &[T; 2],
    err: &[T; 2],
) -> TraceSample {
    TraceSample {
        t,
        state: kin.map(|v| v.lane(0)),
        reference: xr,
        control_point: xi.map(|v| v.lane(0)),
        measurement: meas.map(|v| v.lane(0)),
        input: input.map(|v| v.lane(0)),
        error: err.map(|v| v.lane(0)),
    }
}
