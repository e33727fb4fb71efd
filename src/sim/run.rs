//! One run, or a batch of runs in lock-step: pick the monomorphic loop for the configuration and
//! go.

use super::batch::BatchKey;
use super::config::{PlantModel, PreparedRun};
use super::metrics::RunMetrics;
use super::sampled_loop::{simulate, LoopParts};
use super::trace::{Observer, Trace};
use crate::control::{Controller, TorqueMap};
use crate::integrate::{DormandPrince5, Integrator, Rk4};
use crate::model::{ReducedPlant, SkidSteerPlant};
use crate::numeric::{gather, Real};
use crate::seeds;

/// Simulate `run` with measurement noise from `seed`'s noise stream. Deterministic: the same
/// `(run, seed)` gives bit-identical metrics on any machine thread or split.
pub fn run(run: &PreparedRun, seed: u64) -> RunMetrics {
    run_observed(run, seed, &mut ())
}

/// [`run`], recording every step.
pub fn run_traced(run: &PreparedRun, seed: u64) -> (RunMetrics, Trace) {
    let mut trace = Trace {
        samples: Vec::with_capacity(run.steps as usize + 1),
    };
    let m = run_observed(run, seed, &mut trace);
    (m, trace)
}

/// [`run`] with any observer.
pub fn run_observed<O: Observer>(run: &PreparedRun, seed: u64, obs: &mut O) -> RunMetrics {
    run_lanes::<f64, O>(&[run], &[seed], obs)[0]
}

/// Simulate `runs` (with their noise seeds) in lock-step, `T::LANES` of them: the runs must share
/// one [`BatchKey`]. Lane `i`'s metrics are bit-identical to `run(runs[i], seeds[i])`.
///
/// # Panics
/// If the lengths differ from `T::LANES` or the runs do not share a key (a caller's bug: group
/// with [`BatchKey`] first).
#[inline(always)]
pub(crate) fn run_lanes<T: Real, O: Observer>(
    runs: &[&PreparedRun],
    seeds: &[u64],
    obs: &mut O,
) -> Vec<RunMetrics> {
    assert!(runs.len() == T::LANES && seeds.len() == T::LANES);
    let key = BatchKey::of(runs[0]);
    assert!(
        runs.iter().all(|r| BatchKey::of(r) == key),
        "a batch's runs share their batch key"
    );
    let cfg = &runs[0].config;
    let noise = seeds
        .iter()
        .map(|s| seeds::stream(*s, seeds::Purpose::MeasurementNoise))
        .collect();
    let controllers: Vec<Controller> = runs
        .iter()
        .map(|r| r.config.controller.build(r.config.nominal.d0_m))
        .collect();
    let controller = Controller::<T>::gather(&controllers).expect("one law per batch");
    let maps: Vec<TorqueMap> = runs
        .iter()
        .map(|r| TorqueMap::new(&r.config.nominal))
        .collect();
    let torque_map = TorqueMap::<T>::gather(&maps);
    let initial: [T; 6] = std::array::from_fn(|k| gather(runs, |r| r.config.initial_state[k]));
    match cfg.plant_model {
        PlantModel::Full => {
            let plants: Vec<SkidSteerPlant> = runs
                .iter()
                .map(|r| SkidSteerPlant::new(&r.config.plant))
                .collect();
            let parts = LoopParts {
                runs,
                plant: SkidSteerPlant::<T>::gather(&plants),
                reference: cfg.reference,
                controller,
                torque_map,
                noise,
            };
            match cfg.sampling.integrator {
                Integrator::DormandPrince5 => {
                    simulate::<T, 6, _, DormandPrince5, _, _>(parts, initial, obs)
                }
                Integrator::Rk4 => simulate::<T, 6, _, Rk4, _, _>(parts, initial, obs),
            }
        }
        PlantModel::Reduced => {
            let plant = ReducedPlant {
                d0_m: gather::<T, _>(runs, |r| r.config.plant.d0_m),
            };
            let x0 = plant.project(&initial);
            let parts = LoopParts {
                runs,
                plant,
                reference: cfg.reference,
                controller,
                torque_map,
                noise,
            };
            match cfg.sampling.integrator {
                Integrator::DormandPrince5 => {
                    simulate::<T, 5, _, DormandPrince5, _, _>(parts, x0, obs)
                }
                Integrator::Rk4 => simulate::<T, 5, _, Rk4, _, _>(parts, x0, obs),
            }
        }
    }
}
