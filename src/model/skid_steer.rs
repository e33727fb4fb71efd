//! The full dynamic model of the paper, eq. (1): `M q̈ + c(q, q̇) = E(q) τ` (MODEL.md §1).

use super::matrices::rotate;
use super::params::{Resistance, RobotParams};
use super::{body_velocity, Kinematics, Plant};
use crate::numeric::{gather_lanes, Real};

/// The full skid-steer plant with state `x = (X, Y, θ, Ẋ, Ẏ, θ̇)` (inertial velocities) and input
/// `τ = (τ1, τ2)` in N·m. By E's third row, τ1 is the side whose torque yaws the robot positively
/// (counter-clockwise); the paper's "τ_i = 2 r F_xi" side labelling is inconsistent with E, and
/// skidlab follows E everywhere.
///
/// `T` is `f64` for one run, or [`Lanes`](crate::numeric::Lanes) for a batch
/// ([`SkidSteerPlant::gather`]).
#[derive(Clone, Copy, Debug)]
pub struct SkidSteerPlant<T = f64> {
    inv_m: T,
    inv_i: T,
    inv_r: T,
    t_over_r: T,
    res: Resistance<T>,
}

impl SkidSteerPlant {
    /// Precompute the constants of `params` (call once per run).
    pub fn new(params: &RobotParams) -> Self {
        SkidSteerPlant {
            inv_m: 1.0 / params.mass_kg,
            inv_i: 1.0 / params.inertia_kgm2,
            inv_r: 1.0 / params.wheel_radius_m,
            t_over_r: params.t_m / params.wheel_radius_m,
            res: params.resistance(),
        }
    }
}

gather_lanes!(SkidSteerPlant {
    lanes: [inv_m, inv_i, inv_r, t_over_r],
    nested: [res: Resistance],
});

impl<T: Real> SkidSteerPlant<T> {
    /// Generalised acceleration `q̈ = M⁻¹ (E τ − c)` at state `x`.
    #[inline(always)]
    pub fn acceleration(&self, x: &[T; 6], tau: &[T; 2]) -> [T; 3] {
        let (s, c) = x[2].sin_cos();
        let (vx, vy) = body_velocity(c, s, x[3], x[4]);
        let (rx, fy, mr) = self.res.forces(vx, vy, x[5]);
        let sum = (tau[0] + tau[1]) * self.inv_r;
        // The resistance in the inertial frame, R(θ) (Rx, Fy).
        let f = rotate(c, s, [rx, fy]);
        [
            (c * sum - f[0]) * self.inv_m,
            (s * sum - f[1]) * self.inv_m,
            (self.t_over_r * (tau[0] - tau[1]) - mr) * self.inv_i,
        ]
    }
}

impl<T: Real> Plant<T, 6> for SkidSteerPlant<T> {
    const TAKES_TORQUE: bool = true;

    #[inline(always)]
    fn rhs(&self, x: &[T; 6], tau: &[T; 2]) -> [T; 6] {
        let q = self.acceleration(x, tau);
        [x[3], x[4], x[5], q[0], q[1], q[2]]
    }

    #[inline(always)]
    fn kinematics(&self, x: &[T; 6]) -> Kinematics<T> {
        *x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At rest with equal torques the robot accelerates straight ahead at (τ1+τ2)/(r m) once the
    /// torque overcomes nothing (sgn(0) = 0 means no static resistance at rest).
    #[test]
    fn equal_torques_accelerate_straight() {
        let p = RobotParams::default();
        let plant = SkidSteerPlant::new(&p);
        let theta: f64 = 0.7;
        let x = [1.0, 2.0, theta, 0.0, 0.0, 0.0];
        let a = plant.acceleration(&x, &[10.0, 10.0]);
        let along = 20.0 / (p.wheel_radius_m * p.mass_kg);
        assert!((a[0] - along * theta.cos()).abs() < 1e-12);
        assert!((a[1] - along * theta.sin()).abs() < 1e-12);
        assert_eq!(a[2], 0.0);
    }

    /// τ1 yaws the robot positively (E's third row is (t/r, −t/r)).
    #[test]
    fn tau1_yaws_counter_clockwise() {
        let p = RobotParams::default();
        let plant = SkidSteerPlant::new(&p);
        let a = plant.acceleration(&[0.0; 6], &[10.0, -10.0]);
        assert!((a[2] - 2.0 * 10.0 * p.t_m / p.wheel_radius_m / p.inertia_kgm2).abs() < 1e-12);
    }

    /// Friction opposes motion: coasting forward decelerates, spinning decays.
    #[test]
    fn friction_dissipates() {
        let p = RobotParams::default();
        let plant = SkidSteerPlant::new(&p);
        let a = plant.acceleration(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], &[0.0, 0.0]);
        assert!(a[0] < 0.0);
        let a = plant.acceleration(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0], &[0.0, 0.0]);
        assert!(a[2] < 0.0);
    }
}
