//! One run: pick the monomorphic loop for the configuration and go.

use super::config::{PlantModel, PreparedRun};
use super::metrics::RunMetrics;
use super::sampled_loop::{simulate, LoopParts};
use super::trace::{Observer, Trace};
use crate::control::TorqueMap;
use crate::integrate::{DormandPrince5, Integrator, Rk4};
use crate::model::{ReducedPlant, SkidSteerPlant};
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
    let cfg = &run.config;
    let noise = seeds::stream(seed, seeds::Purpose::MeasurementNoise);
    let controller = cfg.controller.build(cfg.nominal.d0_m);
    let torque_map = TorqueMap::new(&cfg.nominal);
    match cfg.plant_model {
        PlantModel::Full => {
            let parts = LoopParts {
                run,
                plant: SkidSteerPlant::new(&cfg.plant),
                reference: cfg.reference,
                controller,
                torque_map,
                noise,
            };
            match cfg.sampling.integrator {
                Integrator::DormandPrince5 => {
                    simulate::<6, _, DormandPrince5, _, _>(parts, cfg.initial_state, obs)
                }
                Integrator::Rk4 => simulate::<6, _, Rk4, _, _>(parts, cfg.initial_state, obs),
            }
        }
        PlantModel::Reduced => {
            let plant = ReducedPlant {
                d0_m: cfg.plant.d0_m,
            };
            let x0 = plant.project(&cfg.initial_state);
            let parts = LoopParts {
                run,
                plant,
                reference: cfg.reference,
                controller,
                torque_map,
                noise,
            };
            match cfg.sampling.integrator {
                Integrator::DormandPrince5 => {
                    simulate::<5, _, DormandPrince5, _, _>(parts, x0, obs)
                }
                Integrator::Rk4 => simulate::<5, _, Rk4, _, _>(parts, x0, obs),
            }
        }
    }
}
