//! The extension point for tracking laws: a [`Controller`] names a law, its parameters and how
//! to build it for one run or a batch's lanes; its [`ControllerLanes`] computes the
//! pseudo-acceleration `u` at each controller update.
//!
//! A law is written once, generic over [`Real`], like the built-in ones: the same code runs a
//! single run (`T = f64`) and a batch in lock-step (`T = Lanes<4>`), and lane `i` of a batch is
//! bit-identical to the run alone as long as the law only uses [`Real`]'s operations (which are
//! the scalar IEEE operations lane by lane). A law that branches must use [`Real::select`].
//!
//! The loop ([`crate::sim`]) owns everything else: measurement noise, the zero-order hold, the
//! delay line, the torque map and saturation, scoring and failure. A law sees the (noisy)
//! measured kinematics and the reference sample, and returns `u = (u1, u2) = η̇` of the reduced
//! model (MODEL.md §4), which the loop maps to wheel torques with the nominal model.
//!
//! ```
//! use skidlab::control::{Controller, ControllerLanes, LaneSetup};
//! use skidlab::model::Kinematics;
//! use skidlab::numeric::Real;
//! use skidlab::reference::RefSample;
//!
//! /// A (poor) law for illustration: `u = k (ξ̇r − ξ̇)` along the body axis, no turning.
//! #[derive(Clone, Copy, Debug)]
//! struct Damper<T = f64> {
//!     k: T,
//! }
//!
//! #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
//! #[serde(deny_unknown_fields, default)]
//! struct DamperParams {
//!     /// Velocity gain, 1/s.
//!     k: f64,
//! }
//! impl Default for DamperParams {
//!     fn default() -> Self { DamperParams { k: 2.0 } }
//! }
//!
//! impl Controller for Damper {
//!     const NAME: &'static str = "damper";
//!     type Params = DamperParams;
//!     type Lanes<T: Real> = Damper<T>;
//!     fn build<T: Real>(lanes: &[LaneSetup<'_, DamperParams>]) -> Damper<T> {
//!         Damper { k: T::from_fn(|l| lanes[l].params.k) }
//!     }
//! }
//!
//! impl<T: Real> ControllerLanes<T> for Damper<T> {
//!     fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, _hold_s: f64) -> [T; 2] {
//!         let (s, c) = kin[2].sin_cos();
//!         let speed_error = (r.v[0] - kin[3]) * c + (r.v[1] - kin[4]) * s;
//!         [self.k * speed_error, T::splat(0.0)]
//!     }
//! }
//!
//! // Registered, it is a controller like the built-in ones:
//! let registry = skidlab::Registry::builtin().with_controller::<Damper>();
//! assert!(registry.controller_names().contains(&"damper"));
//! ```

use crate::model::{Kinematics, RobotParams};
use crate::numeric::Real;
use crate::param::ParamError;
use crate::reference::RefSample;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;

/// The most per-run counters a law may declare ([`Controller::COUNTERS`]).
pub const MAX_COUNTERS: usize = 4;

/// What a law is built from, per lane: its parameters (from `[gains.<name>]`) and the
/// controller's nominal model (`[nominal]`, with `d0_m` the control point's offset).
#[derive(Clone, Copy, Debug)]
pub struct LaneSetup<'a, P> {
    /// The law's validated parameters.
    pub params: &'a P,
    /// The model the controller believes in (not the simulated plant).
    pub nominal: &'a RobotParams,
}

/// A tracking law: its name, parameters and constructor. Implement it on the law's `f64`
/// instance (`MyLaw` for `MyLaw<f64>`), with `Lanes<T> = MyLaw<T>`, and register it with
/// [`crate::registry::Registry::with_controller`].
pub trait Controller: 'static {
    /// Name in experiment files (`controllers = [...]`, `[gains.<NAME>]`), in the `controller`
    /// column and on the command line. Lower case, `[a-z0-9_]`.
    const NAME: &'static str;
    /// Per-run counters, each a `u64` record column `<NAME>_<counter>` (at most
    /// [`MAX_COUNTERS`]). Rows of other laws in the same sweep hold 0 there.
    const COUNTERS: &'static [&'static str] = &[];
    /// Names of the law's internal state (a compensator's, e.g. DFL's `zeta_mps2`), in the
    /// order [`ControllerLanes::state`] reports them.
    const STATE: &'static [&'static str] = &[];
    /// Whether the law needs paper Assumption 1 (`|ξ̇r| ≥ δr > 0` over the horizon): runs of a
    /// law that does are refused on a reference that stops.
    const NEEDS_MOVING_REFERENCE: bool = false;
    /// Keys of `[gains]` besides `NAME` that this law reads (see
    /// [`Controller::params_from_gains`]); any other key there is an error.
    const GAIN_KEYS: &'static [&'static str] = &[];

    /// The law's parameters, read from `[gains.<NAME>]` (all keys optional: `Default` is the
    /// law's published tuning). Use `#[serde(deny_unknown_fields, default)]` so a misspelt key
    /// is an error that names it.
    type Params: Clone + Debug + PartialEq + Default + Serialize + DeserializeOwned + Send + Sync;
    /// The running law over `T`'s lanes, one run per lane.
    type Lanes<T: Real>: ControllerLanes<T>;

    /// Check parameters; the error's `param` is the key within `[gains.<NAME>]`.
    fn validate(params: &Self::Params) -> Result<(), ParamError> {
        let _ = params;
        Ok(())
    }

    /// A fresh law (compensator state at its initial value) for `lanes.len() == T::LANES`
    /// runs. Build lane parameters with `T::from_fn(|l| lanes[l].params.k)`.
    fn build<T: Real>(lanes: &[LaneSetup<'_, Self::Params>]) -> Self::Lanes<T>;

    /// Parameters from the experiment file's whole `[gains]` table. The default reads
    /// `[gains.<NAME>]` (the paper's tuning where absent); override it to accept other forms
    /// (the Lyapunov law also takes `[gains.lyapunov_poles]`), listing their keys in
    /// [`Controller::GAIN_KEYS`]. Errors name the key relative to `[gains]`.
    fn params_from_gains(gains: &toml::Table) -> Result<Self::Params, ParamError> {
        params_from_table::<Self::Params>(gains, Self::NAME)
    }
}

/// `[gains.<key>]` as `P`, or `P::default()` when absent; errors name `key.<field>`.
pub fn params_from_table<P: DeserializeOwned + Default>(
    gains: &toml::Table,
    key: &str,
) -> Result<P, ParamError> {
    match gains.get(key) {
        None => Ok(P::default()),
        Some(v) => v
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| ParamError::new(key, e.message().trim().to_string())),
    }
}

/// A law running over `T`'s lanes.
pub trait ControllerLanes<T: Real> {
    /// `u = (u1, u2)` (m/s², m/s²) for the hold period of `hold_s` seconds that starts now,
    /// from the measured kinematics `kin = (X, Y, θ, Ẋ, Ẏ, θ̇)` and the reference sample `r`.
    /// A compensator advances its state here, over `hold_s`.
    fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, hold_s: f64) -> [T; 2];

    /// Lane `lane`'s counters, in [`Controller::COUNTERS`]' order (unused entries 0).
    fn counters(&self, lane: usize) -> [u64; MAX_COUNTERS] {
        let _ = lane;
        [0; MAX_COUNTERS]
    }

    /// Lane `lane`'s internal state, in [`Controller::STATE`]' order (empty by default).
    fn state(&self, lane: usize) -> Vec<f64> {
        let _ = lane;
        Vec::new()
    }
}
