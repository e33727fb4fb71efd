//! A configured controller, type-erased: which law and its parameters. A run's configuration
//! holds one; the batcher asks it to simulate a batch, and it calls the loop monomorphised for
//! its law, so the hot path has no dynamic dispatch (one virtual call per batch).

use super::config::PreparedRun;
use super::lanes::{run_lanes, simulate_batch};
use super::metrics::RunMetrics;
use super::noise::Noise;
use super::trace::{Observer, TraceSample};
use super::Simd;
use crate::control::{Controller, Dfl, Lyapunov};
use crate::param::ParamError;
use serde::Serialize;
use std::any::{Any, TypeId};
use std::fmt;
use std::sync::Arc;

/// One law with its validated parameters. Cheap to clone (shared).
#[derive(Clone)]
pub struct ControllerSpec(Arc<dyn DynController>);

/// What the loop needs of a configured law, without knowing its type.
pub(crate) trait DynController: Send + Sync + 'static {
    fn name(&self) -> &'static str;
    fn counters(&self) -> &'static [&'static str];
    fn needs_moving_reference(&self) -> bool;
    fn law(&self) -> TypeId;
    fn params_json(&self) -> serde_json::Value;
    fn as_any(&self) -> &dyn Any;
    /// A full batch (`BATCH_LANES` runs sharing this law and a batch key).
    fn simulate_batch(
        &self,
        runs: &[&PreparedRun],
        noise: &[Noise<'_>],
        simd: Simd,
    ) -> Vec<RunMetrics>;
    /// One run, every step reported to `obs` when given.
    fn simulate_one(
        &self,
        run: &PreparedRun,
        noise: Noise<'_>,
        obs: Option<&mut dyn FnMut(&TraceSample)>,
    ) -> RunMetrics;
}

/// A law `C` with its parameters.
struct Configured<C: Controller> {
    params: C::Params,
}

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

impl ControllerSpec {
    /// Law `C` with `params`, validated (the error names the key within `[gains.<name>]`).
    pub fn new<C: Controller>(params: C::Params) -> Result<Self, ParamError> {
        C::validate(&params)?;
        Ok(ControllerSpec(Arc::new(Configured::<C> { params })))
    }

    /// Law `C` with its default (published) parameters.
    ///
    /// # Panics
    /// If `C`'s default parameters do not pass its own validation (a bug in the law).
    pub fn paper<C: Controller>() -> Self {
        ControllerSpec::new::<C>(C::Params::default())
            .unwrap_or_else(|e| panic!("{}'s default parameters are invalid: {e}", C::NAME))
    }

    /// The paper's Lyapunov law with its gains.
    pub fn lyapunov() -> Self {
        ControllerSpec::paper::<Lyapunov>()
    }

    /// Caracciolo et al.'s DFL with the paper's gains.
    pub fn dfl() -> Self {
        ControllerSpec::paper::<Dfl>()
    }

    /// The law's name ([`Controller::NAME`]).
    pub fn name(&self) -> &'static str {
        self.0.name()
    }

    /// The law's counters ([`Controller::COUNTERS`]).
    pub fn counters(&self) -> &'static [&'static str] {
        self.0.counters()
    }

    /// Whether the law needs paper Assumption 1 ([`Controller::NEEDS_MOVING_REFERENCE`]).
    pub fn needs_moving_reference(&self) -> bool {
        self.0.needs_moving_reference()
    }

    /// The parameters, if the law is `C`.
    pub fn params<C: Controller>(&self) -> Option<&C::Params> {
        self.0
            .as_any()
            .downcast_ref::<Configured<C>>()
            .map(|c| &c.params)
    }

    /// Whether the law is `C`.
    pub fn is<C: Controller>(&self) -> bool {
        self.0.law() == TypeId::of::<C>()
    }

    /// The parameters as JSON (as written to manifests and `simulate --json`).
    pub fn params_json(&self) -> serde_json::Value {
        self.0.params_json()
    }

    pub(crate) fn law(&self) -> TypeId {
        self.0.law()
    }

    pub(crate) fn erased(&self) -> &dyn DynController {
        &*self.0
    }
}

impl PartialEq for ControllerSpec {
    fn eq(&self, o: &Self) -> bool {
        self.law() == o.law() && self.params_json() == o.params_json()
    }
}

impl fmt::Debug for ControllerSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.name(), self.params_json())
    }
}

impl Serialize for ControllerSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("ControllerSpec", 2)?;
        st.serialize_field("name", self.name())?;
        st.serialize_field("params", &self.params_json())?;
        st.end()
    }
}

/// Parameters of law `C` from JSON (as [`ControllerSpec`] serialises them).
pub(crate) fn spec_from_json<C: Controller>(
    params: serde_json::Value,
) -> Result<ControllerSpec, crate::param::ParamError> {
    let p: C::Params = serde_json::from_value(params)
        .map_err(|e| crate::param::ParamError::new("params", e.to_string()))?;
    ControllerSpec::new::<C>(p).map_err(|e| e.prefixed("params"))
}
