//! Runs in lock-step: what a batch's runs must share ([`BatchKey`]), and the monomorphic loop
//! for a law, a plant model and an integrator, over one run (`f64`) or a batch's lanes.
//!
//! Dependencies point one way: [`super::run`] and [`super::batch`] call into this module (through
//! [`super::ControllerSpec`], which knows the law's type); this module calls only the loop.

use super::config::{Configured, DynController, PlantModel, PreparedRun, Simd};
use super::metrics::RunMetrics;
use super::noise::{Noise, Source};
use super::sampled_loop::{simulate, LoopParts};
use super::trace::Observer;
use super::trace::TraceSample;
use crate::control::{Controller, ControllerLanes, LaneSetup, TorqueMap};
use crate::integrate::{DormandPrince5, Integrator, Rk4};
use crate::model::{FrictionLaw, Plant, ReducedPlant, SkidSteerPlant};
use crate::numeric::{gather, Lanes, Real};
use crate::reference::ReferenceSpec;
use std::any::Any;
use std::any::TypeId;

/// The loop behind a type-erased law ([`super::ControllerSpec`]): each law's configured
/// parameters simulate through the loop monomorphised for its type.
/// Forwards steps to a closure (observers of single runs, not the batched path).
struct DynObserver<'a>(&'a mut dyn FnMut(&TraceSample));

impl Observer for DynObserver<'_> {
    const ACTIVE: bool = true;
    fn on_step(&mut self, s: &TraceSample) {
        (self.0)(s)
    }
}

impl<C: Controller> DynController for Configured<C> {
    fn name(&self) -> &'static str {
        C::NAME
    }
    fn counters(&self) -> &'static [&'static str] {
        C::COUNTERS
    }
    fn needs_moving_reference(&self) -> bool {
        C::NEEDS_MOVING_REFERENCE
    }
    fn law(&self) -> TypeId {
        TypeId::of::<C>()
    }
    fn params_json(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or(serde_json::Value::Null)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn simulate_batch(
        &self,
        runs: &[&PreparedRun],
        noise: &[Noise<'_>],
        simd: Simd,
    ) -> Vec<RunMetrics> {
        simulate_batch::<C>(runs, noise, simd)
    }
    fn simulate_one(
        &self,
        run: &PreparedRun,
        noise: Noise<'_>,
        obs: Option<&mut dyn FnMut(&TraceSample)>,
    ) -> RunMetrics {
        match obs {
            None => run_lanes::<f64, C, ()>(&[run], &[noise], &mut ())[0],
            Some(f) => run_lanes::<f64, C, _>(&[run], &[noise], &mut DynObserver(f))[0],
        }
    }
}

/// Runs per batch: two AVX2 registers of four `f64` lanes (two independent chains: see
/// [`crate::numeric::pair`]); without AVX2, eight lanes of the baseline.
pub const BATCH_LANES: usize = 8;

/// What the runs of one batch must share (floats compared by their bits).
#[derive(Clone, Debug, PartialEq)]
pub struct BatchKey {
    controller: TypeId,
    plant_model: PlantModel,
    integrator: Integrator,
    plant_friction: (u8, u64),
    nominal_friction: (u8, u64),
    /// Evaluated once per step for all lanes.
    reference: ReferenceSpec,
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

impl BatchKey {
    /// The key of a prepared run.
    pub fn of(run: &PreparedRun) -> BatchKey {
        let c = &run.config;
        BatchKey {
            controller: c.controller.law(),
            plant_model: c.plant_model,
            integrator: c.sampling.integrator,
            plant_friction: friction_bits(c.plant.friction_law),
            nominal_friction: friction_bits(c.nominal.friction_law),
            reference: c.reference.clone(),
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

/// Simulate `runs` (with their noise) in lock-step under law `C`, `T::LANES` of them: the
/// runs must share one [`BatchKey`]. Lane `i`'s metrics are bit-identical to the run alone.
///
/// # Panics
/// If the lengths differ from `T::LANES`, the runs do not share a key, or a run's law is not `C`
/// (a caller's bug: group with [`BatchKey`] first).
#[inline(always)]
pub(crate) fn run_lanes<T: Real, C: Controller, O: Observer>(
    runs: &[&PreparedRun],
    noise: &[Noise<'_>],
    obs: &mut O,
) -> Vec<RunMetrics> {
    assert!(runs.len() == T::LANES && noise.len() == T::LANES);
    let key = BatchKey::of(runs[0]);
    assert!(
        runs.iter().all(|r| BatchKey::of(r) == key),
        "a batch's runs share their batch key"
    );
    let cfg = &runs[0].config;
    let noise = noise.iter().map(|n| Source::of(*n)).collect();
    let setups: Vec<LaneSetup<'_, C::Params>> = runs
        .iter()
        .map(|r| LaneSetup {
            params: r
                .config
                .controller
                .params::<C>()
                .expect("a batch's runs share their law"),
            nominal: &r.config.nominal,
        })
        .collect();
    let controller = C::build::<T>(&setups);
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
                reference: cfg.reference.clone(),
                controller,
                torque_map,
                noise,
            };
            integrate(cfg.sampling.integrator, parts, initial, obs)
        }
        PlantModel::Reduced => {
            let plant = ReducedPlant {
                d0_m: gather::<T, _>(runs, |r| r.config.plant.d0_m),
            };
            let x0 = plant.project(&initial);
            let parts = LoopParts {
                runs,
                plant,
                reference: cfg.reference.clone(),
                controller,
                torque_map,
                noise,
            };
            integrate(cfg.sampling.integrator, parts, x0, obs)
        }
    }
}

/// The loop with the chosen integrator, monomorphised for it.
#[inline(always)]
fn integrate<T: Real, const N: usize, P: Plant<T, N>, C: ControllerLanes<T>, O: Observer>(
    integrator: Integrator,
    parts: LoopParts<'_, T, P, ReferenceSpec, C>,
    x0: [T; N],
    obs: &mut O,
) -> Vec<RunMetrics> {
    match integrator {
        Integrator::DormandPrince5 => simulate::<T, N, _, DormandPrince5, _, _, _>(parts, x0, obs),
        Integrator::Rk4 => simulate::<T, N, _, Rk4, _, _, _>(parts, x0, obs),
    }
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
pub(crate) fn simulate_batch<C: Controller>(
    runs: &[&PreparedRun],
    noise: &[Noise<'_>],
    simd: Simd,
) -> Vec<RunMetrics> {
    #[cfg(target_arch = "x86_64")]
    {
        if simd == Simd::Best && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { simulate_batch_avx2::<C>(runs, noise) };
        }
    }
    let _ = simd; // only x86-64 has a second instruction set to choose
    run_lanes::<Lanes<BATCH_LANES>, C, ()>(runs, noise, &mut ())
}

/// The batch in explicit AVX2 registers.
///
/// # Safety
/// The CPU must support AVX2 (`is_x86_feature_detected!("avx2")`): the function is compiled
/// for it and executes AVX2 instructions.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn simulate_batch_avx2<C: Controller>(
    runs: &[&PreparedRun],
    noise: &[Noise<'_>],
) -> Vec<RunMetrics> {
    // Explicit AVX2 registers: the compiler does not vectorise `Lanes` in the loop.
    const _: () = assert!(BATCH_LANES == 8, "two F64x4 hold eight lanes");
    use crate::numeric::{avx2::F64x4, pair::Pair};
    run_lanes::<Pair<F64x4>, C, ()>(runs, noise, &mut ())
}
