//! The reduced model of MODEL.md §4 as a plant: the constraint `ẏ + d0 θ̇ = 0` holds exactly and
//! the input is the pseudo-acceleration `u` itself. Both controllers are designed on this model,
//! so on it they must converge (MODEL.md §9); used by tests and studies of the design itself.

use super::{Kinematics, Plant};
use crate::numeric::Real;

/// State `(X, Y, θ, η1, η2)`: `Ẋ = cosθ η1 − sinθ η2`, `Ẏ = sinθ η1 + cosθ η2`,
/// `θ̇ = −η2/d0`, `η̇ = u`.
#[derive(Clone, Copy, Debug)]
pub struct ReducedPlant<T = f64> {
    /// Constraint offset `d0`, m.
    pub d0_m: T,
}

impl<T: Real> ReducedPlant<T> {
    /// The reduced state on the constraint that has the same pose and the same `(Ẋ, Ẏ)`-derived
    /// body longitudinal velocity and yaw rate as the full state `x`: η1 = ẋ, η2 = −d0 θ̇.
    pub fn project(&self, x: &[T; 6]) -> [T; 5] {
        let (s, c) = x[2].sin_cos();
        let (vx, _) = super::body_velocity(c, s, x[3], x[4]);
        [x[0], x[1], x[2], vx, -self.d0_m * x[5]]
    }
}

impl<T: Real> Plant<T, 5> for ReducedPlant<T> {
    const TAKES_TORQUE: bool = false;

    #[inline(always)]
    fn rhs(&self, x: &[T; 5], u: &[T; 2]) -> [T; 5] {
        let (s, c) = x[2].sin_cos();
        [
            c * x[3] - s * x[4],
            s * x[3] + c * x[4],
            -x[4] / self.d0_m,
            u[0],
            u[1],
        ]
    }

    #[inline(always)]
    fn kinematics(&self, x: &[T; 5]) -> Kinematics<T> {
        let (s, c) = x[2].sin_cos();
        [
            x[0],
            x[1],
            x[2],
            c * x[3] - s * x[4],
            s * x[3] + c * x[4],
            -x[4] / self.d0_m,
        ]
    }
}
