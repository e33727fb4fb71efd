//! Reference trajectories for the control point `ξ = (X + d0 cosθ, Y + d0 sinθ)` (MODEL.md §5),
//! given with analytic derivatives up to third order.
//!
//! Users add their own by implementing [`Reference`]; the built-in ones are the enum
//! [`BuiltinReference`], so the hot loop is monomorphic.

pub mod circle;
pub mod lissajous;

pub use circle::Circle;
pub use lissajous::Lissajous;

use crate::numeric::Real;
use serde::{Deserialize, Serialize};

/// `ξr(t)` and its first three time derivatives, inertial frame (m, m/s, m/s², m/s³).
///
/// The reference is a function of time only, so the runs of a batch share it: a batch evaluates
/// it once and [`RefSample::splat`]s it to its lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefSample<T = f64> {
    pub p: [T; 2],
    pub v: [T; 2],
    pub a: [T; 2],
    pub j: [T; 2],
}

impl RefSample {
    /// The same sample in every lane of `T`.
    #[inline(always)]
    pub fn splat<T: Real>(&self) -> RefSample<T> {
        let s = |v: [f64; 2]| [T::splat(v[0]), T::splat(v[1])];
        RefSample {
            p: s(self.p),
            v: s(self.v),
            a: s(self.a),
            j: s(self.j),
        }
    }
}

/// A reference trajectory with analytic derivatives.
pub trait Reference {
    /// Position and derivatives up to third order at time `t` (s).
    fn sample(&self, t: f64) -> RefSample;
    /// Position only (used at every integration step for the error metric); override when it
    /// is cheaper than a full sample.
    fn position(&self, t: f64) -> [f64; 2] {
        self.sample(t).p
    }
}

/// Paper Assumption 1: `|ξ̇r(t)| ≥ δr > 0`. Checks it on a grid of spacing `dt_s` over
/// `[0, horizon_s]` and returns the smallest speed seen, or an error naming the time it fails.
pub fn check_min_speed<R: Reference + ?Sized>(
    r: &R,
    horizon_s: f64,
    dt_s: f64,
    delta_r_mps: f64,
) -> Result<f64, crate::ParamError> {
    let n = (horizon_s / dt_s).ceil() as usize;
    let mut min = f64::INFINITY;
    for k in 0..=n {
        let t = (k as f64 * dt_s).min(horizon_s);
        let v = r.sample(t).v;
        let s = v[0].hypot(v[1]);
        if !(s >= delta_r_mps) {
            return Err(crate::ParamError::new(
                "reference",
                format!(
                    "reference speed |ξ̇r| = {s:.3e} m/s at t = {t:.3} s is below δr = {delta_r_mps:e} m/s; the Lyapunov controller needs a reference that never stops (paper Assumption 1)"
                ),
            ));
        }
        min = min.min(s);
    }
    Ok(min)
}

/// The built-in references.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BuiltinReference {
    Circle(Circle),
    Lissajous(Lissajous),
}

impl BuiltinReference {
    /// Parse `circle` or `lissajous` (paper defaults).
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "circle" => Ok(BuiltinReference::Circle(Circle::default())),
            "lissajous" => Ok(BuiltinReference::Lissajous(Lissajous::default())),
            other => Err(format!(
                "unknown reference '{other}'; allowed: circle, lissajous"
            )),
        }
    }

    /// Short name, as in output tables.
    pub fn name(&self) -> &'static str {
        match self {
            BuiltinReference::Circle(_) => "circle",
            BuiltinReference::Lissajous(_) => "lissajous",
        }
    }
}

impl Reference for BuiltinReference {
    #[inline(always)]
    fn sample(&self, t: f64) -> RefSample {
        match self {
            BuiltinReference::Circle(c) => c.sample(t),
            BuiltinReference::Lissajous(l) => l.sample(t),
        }
    }
    #[inline(always)]
    fn position(&self, t: f64) -> [f64; 2] {
        match self {
            BuiltinReference::Circle(c) => c.position(t),
            BuiltinReference::Lissajous(l) => l.position(t),
        }
    }
}

#[cfg(test)]
pub(crate) mod derivative_tests {
    //! Analytic derivatives against central differences of the next-lower derivative.
    use super::*;

    pub(crate) fn check_derivatives<R: Reference>(r: &R) {
        let h = 1e-5;
        for k in 0..50 {
            let t = 0.37 + k as f64 * 0.83;
            let (m, p, c) = (r.sample(t - h), r.sample(t + h), r.sample(t));
            for i in 0..2 {
                let d1 = (p.p[i] - m.p[i]) / (2.0 * h);
                let d2 = (p.v[i] - m.v[i]) / (2.0 * h);
                let d3 = (p.a[i] - m.a[i]) / (2.0 * h);
                assert!(
                    (d1 - c.v[i]).abs() < 1e-7,
                    "v[{i}] at t={t}: {d1} vs {}",
                    c.v[i]
                );
                assert!(
                    (d2 - c.a[i]).abs() < 1e-7,
                    "a[{i}] at t={t}: {d2} vs {}",
                    c.a[i]
                );
                assert!(
                    (d3 - c.j[i]).abs() < 1e-7,
                    "j[{i}] at t={t}: {d3} vs {}",
                    c.j[i]
                );
            }
            assert_eq!(r.position(t), c.p);
        }
    }

    #[test]
    fn builtin_references_have_consistent_derivatives() {
        check_derivatives(&BuiltinReference::parse("circle").unwrap());
        check_derivatives(&BuiltinReference::parse("lissajous").unwrap());
    }

    #[test]
    fn assumption_one_holds_for_builtins_and_fails_for_a_stopping_reference() {
        let l = BuiltinReference::parse("lissajous").unwrap();
        let s = check_min_speed(&l, 40.0, 0.01, 1e-3).unwrap();
        assert!(s > 1.0, "{s}");
        let c = BuiltinReference::parse("circle").unwrap();
        assert!((check_min_speed(&c, 40.0, 0.01, 1e-3).unwrap() - 1.0).abs() < 1e-12);
        let still = BuiltinReference::Circle(Circle {
            rate_radps: 0.0,
            ..Circle::default()
        });
        let e = check_min_speed(&still, 40.0, 0.01, 1e-3).unwrap_err();
        assert_eq!(e.param, "reference");
    }
}
