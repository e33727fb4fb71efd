//! The classical 4th-order Runge–Kutta method (an option; DP5 is the default).

use super::{axpy_sum, FixedStep, Rhs};
use crate::numeric::Real;

/// Classical RK4, 4 stages.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rk4;

impl FixedStep for Rk4 {
    const STAGES: usize = 4;

    #[inline(always)]
    fn step<T: Real, const N: usize, F: Rhs<T, N>>(f: &F, x: &[T; N], h: f64) -> [T; N] {
        let k1 = f.eval(x);
        let k2 = f.eval(&axpy_sum(x, h, [0.5], [&k1]));
        let k3 = f.eval(&axpy_sum(x, h, [0.5], [&k2]));
        let k4 = f.eval(&axpy_sum(x, h, [1.0], [&k3]));
        axpy_sum(
            x,
            h,
            [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
            [&k1, &k2, &k3, &k4],
        )
    }
}
