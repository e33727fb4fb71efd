//! The robot: parameters, friction law, the full dynamic model (MODEL.md §1) and the reduced
//! model (MODEL.md §4) as plants.

pub mod friction;
pub mod matrices;
pub mod params;
pub mod reduced;
pub mod skid_steer;

pub use friction::FrictionLaw;
pub use params::RobotParams;
pub use reduced::ReducedPlant;
pub use skid_steer::SkidSteerPlant;

use crate::numeric::Real;

/// Planar rigid-body kinematics in the inertial frame, `(X, Y, θ, Ẋ, Ẏ, θ̇)`.
///
/// This is what a sensor measures (plus noise) and what controllers read, whatever the plant.
/// Units: m, m, rad, m/s, m/s, rad/s.
pub type Kinematics<T = f64> = [T; 6];

/// Body-frame velocities `(ẋ, ẏ) = Rᵀ(θ) (Ẋ, Ẏ)`: `ẋ = cosθ Ẋ + sinθ Ẏ`,
/// `ẏ = −sinθ Ẋ + cosθ Ẏ`.
#[inline(always)]
pub fn body_velocity<T: Real>(cos_t: T, sin_t: T, xd: T, yd: T) -> (T, T) {
    let v = matrices::rotate_back(cos_t, sin_t, [xd, yd]);
    (v[0], v[1])
}

/// A simulated robot: an ODE in its own state, driven by a two-component input held over a step.
///
/// `T` is the number type (one run, or a batch of runs in lock-step); `N` the state dimension. The loop only needs the right-hand side, the kinematics a sensor
/// would see, and how the controller's pseudo-acceleration `u` becomes the plant's input.
pub trait Plant<T: Real, const N: usize> {
    /// `ẋ = f(x, input)`.
    fn rhs(&self, x: &[T; N], input: &[T; 2]) -> [T; N];
    /// The inertial kinematics of state `x`.
    fn kinematics(&self, x: &[T; N]) -> Kinematics<T>;
    /// Whether the input is a wheel torque (full model: torque map + saturation apply) or the
    /// pseudo-acceleration `u` itself (reduced model).
    const TAKES_TORQUE: bool;
}
