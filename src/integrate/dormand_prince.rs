//! Fixed-step Dormand–Prince 5(4), using only the 5th-order solution: MATLAB's `ode5`.
//!
//! Tableau from J. R. Dormand and P. J. Prince, "A family of embedded Runge–Kutta formulae",
//! J. Comp. Appl. Math. 6 (1980), as in Hairer–Nørsett–Wanner, *Solving ODEs I*, Table 5.2.
//! The 7th (FSAL) stage only feeds the embedded 4th-order error estimate, which a fixed-step
//! method does not need, so a step costs 6 evaluations.

use super::{axpy_sum, FixedStep, Rhs};
use crate::numeric::Real;

/// Dormand–Prince 5th order, 6 stages.
#[derive(Clone, Copy, Debug, Default)]
pub struct DormandPrince5;

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;

impl FixedStep for DormandPrince5 {
    const STAGES: usize = 6;

    #[inline(always)]
    fn step<T: Real, const N: usize, F: Rhs<T, N>>(f: &F, x: &[T; N], h: f64) -> [T; N] {
        let k1 = f.eval(x);
        let k2 = f.eval(&axpy_sum(x, h, [A21], [&k1]));
        let k3 = f.eval(&axpy_sum(x, h, [A31, A32], [&k1, &k2]));
        let k4 = f.eval(&axpy_sum(x, h, [A41, A42, A43], [&k1, &k2, &k3]));
        let k5 = f.eval(&axpy_sum(x, h, [A51, A52, A53, A54], [&k1, &k2, &k3, &k4]));
        let k6 = f.eval(&axpy_sum(
            x,
            h,
            [A61, A62, A63, A64, A65],
            [&k1, &k2, &k3, &k4, &k5],
        ));
        axpy_sum(x, h, [B1, B3, B4, B5, B6], [&k1, &k3, &k4, &k5, &k6])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Row sums equal the nodes c = (1/5, 3/10, 4/5, 8/9, 1) and the weights sum to one:
    /// a mistyped coefficient breaks one of these.
    #[test]
    fn tableau_is_consistent() {
        let rows = [
            A21,
            A31 + A32,
            A41 + A42 + A43,
            A51 + A52 + A53 + A54,
            A61 + A62 + A63 + A64 + A65,
        ];
        let c = [0.2, 0.3, 0.8, 8.0 / 9.0, 1.0];
        for (r, c) in rows.iter().zip(c) {
            assert!((r - c).abs() < 1e-14, "{r} vs {c}");
        }
        assert!((B1 + B3 + B4 + B5 + B6 - 1.0).abs() < 1e-15);
    }
}
