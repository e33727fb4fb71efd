//! The robot: parameters, friction law, the full dynamic model (MODEL.md §1) and the reduced
//! model (MODEL.md §4) as plants.

pub mod friction;
pub mod params;
pub mod reduced;
pub mod skid_steer;

pub use friction::FrictionLaw;
pub use params::RobotParams;
pub use reduced::ReducedPlant;
pub use skid_steer::SkidSteerPlant;

/// Planar rigid-body kinematics in the inertial frame, `(X, Y, θ, Ẋ, Ẏ, θ̇)`.
///
/// This is what a sensor measures (plus noise) and what controllers read, whatever the plant.
/// Units: m, m, rad, m/s, m/s, rad/s.
pub type Kinematics = [f64; 6];

/// Body-frame velocities `(ẋ, ẏ)` from inertial ones: `ẋ = cosθ Ẋ + sinθ Ẏ`,
/// `ẏ = −sinθ Ẋ + cosθ Ẏ`.
#[inline(always)]
pub fn body_velocity(cos_t: f64, sin_t: f64, xd: f64, yd: f64) -> (f64, f64) {
    (cos_t * xd + sin_t * yd, -sin_t * xd + cos_t * yd)
}

/// A simulated robot: an ODE in its own state, driven by a two-component input held over a step.
///
/// `N` is the state dimension. The loop only needs the right-hand side, the kinematics a sensor
/// would see, and how the controller's pseudo-acceleration `u` becomes the plant's input.
pub trait Plant<const N: usize> {
    /// `ẋ = f(x, input)`.
    fn rhs(&self, x: &[f64; N], input: &[f64; 2]) -> [f64; N];
    /// The inertial kinematics of state `x`.
    fn kinematics(&self, x: &[f64; N]) -> Kinematics;
    /// Whether the input is a wheel torque (full model: torque map + saturation apply) or the
    /// pseudo-acceleration `u` itself (reduced model).
    const TAKES_TORQUE: bool;
}
