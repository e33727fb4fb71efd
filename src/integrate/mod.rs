//! Fixed-step explicit Runge–Kutta integrators over stack arrays (MODEL.md §2).
//!
//! The right-hand side is autonomous within a step (the input is held over it), so a stepper
//! takes `f(x)` only. Steppers are zero-sized types behind the [`FixedStep`] trait, chosen once
//! per run, so the step loop is monomorphic.

pub mod dormand_prince;
pub mod rk4;

pub use dormand_prince::DormandPrince5;
pub use rk4::Rk4;

use crate::numeric::Real;
use serde::{Deserialize, Serialize};

/// A right-hand side `ẋ = f(x)`: any closure `Fn(&[T; N]) -> [T; N]`, or a type whose
/// evaluation must be inlined into the step (the sampled loop's plant with its held input:
/// a closure that big stays an out-of-line call, and its arguments go through memory at every
/// stage).
pub trait Rhs<T, const N: usize> {
    /// `f(x)`.
    fn eval(&self, x: &[T; N]) -> [T; N];
}

impl<T, const N: usize, F: Fn(&[T; N]) -> [T; N]> Rhs<T, N> for F {
    #[inline(always)]
    fn eval(&self, x: &[T; N]) -> [T; N] {
        self(x)
    }
}

/// One explicit fixed step `x(t) → x(t + h)`, for one run (`T = f64`) or a batch in lock-step.
pub trait FixedStep {
    /// Advance `x` by `h` under `ẋ = f(x)`.
    fn step<T: Real, const N: usize, F: Rhs<T, N>>(f: &F, x: &[T; N], h: f64) -> [T; N];
    /// Right-hand-side evaluations per step.
    const STAGES: usize;
}

/// Which integrator a run uses. Default: Dormand–Prince 5 (MATLAB's `ode5`), as MODEL.md fixes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Dormand–Prince, 5th-order solution, 6 stages.
    #[default]
    DormandPrince5,
    /// Classical Runge–Kutta, 4th order, 4 stages.
    Rk4,
}

impl Integrator {
    /// One step with the chosen method (convenience; hot loops dispatch once on the enum instead).
    pub fn step<T: Real, const N: usize, F: Rhs<T, N>>(self, f: &F, x: &[T; N], h: f64) -> [T; N] {
        match self {
            Integrator::DormandPrince5 => DormandPrince5::step(f, x, h),
            Integrator::Rk4 => Rk4::step(f, x, h),
        }
    }
}

/// `x + h Σ b_j k_j` without allocation, summed in `j` order from `b_1 k_1`.
#[inline(always)]
pub(crate) fn axpy_sum<T: Real, const N: usize, const S: usize>(
    x: &[T; N],
    h: f64,
    b: [f64; S],
    k: [&[T; N]; S],
) -> [T; N] {
    let mut out = *x;
    for i in 0..N {
        let mut acc = k[0][i] * b[0];
        for j in 1..S {
            acc += k[j][i] * b[j];
        }
        out[i] += acc * h;
    }
    out
}

#[cfg(test)]
pub(crate) mod order_tests {
    //! Global error order on a smooth nonlinear ODE with a known solution: `y' = y cos t`,
    //! `y(0) = 1`, so `y = exp(sin t)`, made autonomous with time as a state (`t' = 1`).
    use super::*;

    const T_END: f64 = 4.0;

    fn f(x: &[f64; 2]) -> [f64; 2] {
        [1.0, x[1] * Real::sin_cos(x[0]).1]
    }

    fn exact(t: f64) -> [f64; 2] {
        [t, t.sin().exp()]
    }

    fn global_error(method: Integrator, n: usize) -> f64 {
        let h = T_END / n as f64;
        let mut x = exact(0.0);
        for _ in 0..n {
            x = method.step(&f, &x, h);
        }
        (x[1] - exact(T_END)[1]).abs()
    }

    /// Least-squares slope of log(error) against log(h) over step halvings.
    pub(crate) fn measured_order(method: Integrator, ns: &[usize]) -> f64 {
        let pts: Vec<(f64, f64)> = ns
            .iter()
            .map(|&n| ((T_END / n as f64).ln(), global_error(method, n).ln()))
            .collect();
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
        let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let den: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        num / den
    }

    #[test]
    fn dormand_prince_has_global_order_five() {
        // h from 0.2 to 0.025: errors from ~2e-8 down to ~1e-12, far above rounding.
        let p = measured_order(Integrator::DormandPrince5, &[20, 40, 80, 160]);
        assert!((p - 5.0).abs() < 0.3, "measured order {p}");
    }

    #[test]
    fn rk4_has_global_order_four() {
        let p = measured_order(Integrator::Rk4, &[20, 40, 80, 160]);
        assert!((p - 4.0).abs() < 0.3, "measured order {p}");
    }

    #[test]
    fn both_methods_are_exact_on_a_constant_field() {
        let g = |_: &[f64; 1]| [2.0f64];
        // Weights sum to one up to rounding of the rational tableau.
        assert!((Integrator::DormandPrince5.step(&g, &[1.0], 0.5)[0] - 2.0).abs() < 1e-15);
        assert!((Integrator::Rk4.step(&g, &[1.0], 0.5)[0] - 2.0).abs() < 1e-15);
    }
}
