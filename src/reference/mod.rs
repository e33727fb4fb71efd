//! Reference trajectories for the control point `ξ = (X + d0 cosθ, Y + d0 sinθ)` (MODEL.md §5),
//! given with analytic derivatives up to third order.
//!
//! Built in: the paper's [`Circle`] and [`Lissajous`], and a general [`Fourier`] series that
//! an experiment file can define (`[references.<name>]`). Users add their own kind by
//! implementing [`ReferenceKind`] and registering it ([`crate::registry::Registry::with_reference`]).
//! A run holds its reference as a [`ReferenceSpec`].

pub mod circle;
pub mod fourier;
pub mod lissajous;

pub use circle::Circle;
pub use fourier::{Fourier, FourierAxis};
pub use lissajous::Lissajous;

use crate::numeric::Real;
use crate::text::Num;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::sync::Arc;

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
) -> Result<f64, crate::param::ParamError> {
    let n = (horizon_s / dt_s).ceil() as usize;
    let mut min = f64::INFINITY;
    for k in 0..=n {
        let t = (k as f64 * dt_s).min(horizon_s);
        let v = r.sample(t).v;
        let s = v[0].hypot(v[1]);
        if !(s >= delta_r_mps) {
            return Err(crate::param::ParamError::new(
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

/// A reference kind a user can add: the struct is its own parameter set (read from
/// `[references.<name>]` with `kind = "<KIND>"`, or used with its defaults when a file names the
/// kind itself) and evaluates the path with analytic derivatives up to the third
/// ([`Reference`]). Register it with [`crate::registry::Registry::with_reference`].
pub trait ReferenceKind:
    Reference
    + Clone
    + std::fmt::Debug
    + PartialEq
    + Default
    + Serialize
    + DeserializeOwned
    + Send
    + Sync
    + 'static
{
    /// The `kind` key's value; the default instance is also available under this name.
    const KIND: &'static str;
    /// Check the parameters (and precompute what evaluation needs); the error names the key.
    fn validate(&mut self) -> Result<(), crate::param::ParamError> {
        Ok(())
    }
}

impl ReferenceKind for Circle {
    const KIND: &'static str = "circle";
    fn validate(&mut self) -> Result<(), crate::param::ParamError> {
        finite_params(&[("radius_m", self.radius_m), ("rate_radps", self.rate_radps)])?;
        finite_params(&[
            ("center_m", self.center_m[0]),
            ("center_m", self.center_m[1]),
        ])
    }
}

impl ReferenceKind for Lissajous {
    const KIND: &'static str = "lissajous";
    fn validate(&mut self) -> Result<(), crate::param::ParamError> {
        let v = [self.center_m, self.amplitude_m, self.freq_radps];
        for (name, pair) in ["center_m", "amplitude_m", "freq_radps"].iter().zip(v) {
            finite_params(&[(name, pair[0]), (name, pair[1])])?;
        }
        Ok(())
    }
}

impl ReferenceKind for Fourier {
    const KIND: &'static str = "fourier";
    fn validate(&mut self) -> Result<(), crate::param::ParamError> {
        Fourier::validate(self)
    }
}

fn finite_params(v: &[(&str, f64)]) -> Result<(), crate::param::ParamError> {
    match v.iter().find(|(_, x)| !x.is_finite()) {
        Some((name, x)) => Err(crate::param::ParamError::new(
            *name,
            format!("must be finite, got {}", Num(*x)),
        )),
        None => Ok(()),
    }
}

/// A named reference of any kind, type-erased, as a run's configuration holds it. The built-in
/// circle and Lissajous are evaluated inline (no dynamic dispatch in the hot loop); other kinds
/// through one virtual call per evaluation, shared by a batch's lanes.
#[derive(Clone)]
pub struct ReferenceSpec {
    name: Arc<str>,
    path: Path,
}

#[derive(Clone)]
enum Path {
    Circle(Circle),
    Lissajous(Lissajous),
    Other(Arc<dyn DynReference>),
}

/// What a run needs of a reference kind, without knowing its type.
trait DynReference: Send + Sync {
    fn kind(&self) -> &'static str;
    fn sample(&self, t: f64) -> RefSample;
    fn position(&self, t: f64) -> [f64; 2];
    fn params_json(&self) -> serde_json::Value;
}

struct Erased<R>(R);

impl<R: ReferenceKind> DynReference for Erased<R> {
    fn kind(&self) -> &'static str {
        R::KIND
    }
    fn sample(&self, t: f64) -> RefSample {
        self.0.sample(t)
    }
    fn position(&self, t: f64) -> [f64; 2] {
        self.0.position(t)
    }
    fn params_json(&self) -> serde_json::Value {
        serde_json::to_value(&self.0).unwrap_or(serde_json::Value::Null)
    }
}

impl ReferenceSpec {
    /// Reference `path`, named `name` in outputs (the `reference` column).
    pub fn new<R: ReferenceKind>(
        name: &str,
        mut path: R,
    ) -> Result<Self, crate::param::ParamError> {
        path.validate()?;
        let any: &dyn std::any::Any = &path;
        let path = if let Some(c) = any.downcast_ref::<Circle>() {
            Path::Circle(*c)
        } else if let Some(l) = any.downcast_ref::<Lissajous>() {
            Path::Lissajous(*l)
        } else {
            Path::Other(Arc::new(Erased(path)))
        };
        Ok(ReferenceSpec {
            name: name.into(),
            path,
        })
    }

    /// `circle` or `lissajous` with the paper's parameters.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "circle" => Ok(ReferenceSpec::circle()),
            "lissajous" => Ok(ReferenceSpec::lissajous()),
            other => Err(format!(
                "unknown reference '{other}'; allowed: circle, lissajous"
            )),
        }
    }

    /// The paper's circle.
    pub fn circle() -> Self {
        ReferenceSpec::new("circle", Circle::default()).expect("the paper's circle")
    }

    /// The paper's eight-shaped Lissajous curve.
    pub fn lissajous() -> Self {
        ReferenceSpec::new("lissajous", Lissajous::default()).expect("the paper's Lissajous")
    }

    /// The name, as in output tables.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The kind (`circle`, `lissajous`, `fourier`, or a registered one).
    pub fn kind(&self) -> &'static str {
        match &self.path {
            Path::Circle(_) => Circle::KIND,
            Path::Lissajous(_) => Lissajous::KIND,
            Path::Other(r) => r.kind(),
        }
    }

    /// The parameters as JSON.
    pub fn params_json(&self) -> serde_json::Value {
        match &self.path {
            Path::Circle(c) => serde_json::to_value(c).unwrap_or_default(),
            Path::Lissajous(l) => serde_json::to_value(l).unwrap_or_default(),
            Path::Other(r) => r.params_json(),
        }
    }
}

/// The reference named `name` among `references` (a plan's: the kinds' defaults and the file's
/// `[references]`); the error lists the names there are.
pub fn find_named<'a>(
    references: &'a [ReferenceSpec],
    name: &str,
) -> Result<&'a ReferenceSpec, String> {
    references.iter().find(|r| r.name() == name).ok_or_else(|| {
        let names: Vec<&str> = references.iter().map(|r| r.name()).collect();
        format!(
            "unknown reference '{name}'; the built-in kinds and the file's [references]: {}",
            names.join(", ")
        )
    })
}

impl PartialEq for ReferenceSpec {
    fn eq(&self, o: &Self) -> bool {
        if self.name != o.name {
            return false;
        }
        match (&self.path, &o.path) {
            (Path::Circle(a), Path::Circle(b)) => a == b,
            (Path::Lissajous(a), Path::Lissajous(b)) => a == b,
            (Path::Other(a), Path::Other(b)) => {
                Arc::ptr_eq(a, b) || (a.kind() == b.kind() && a.params_json() == b.params_json())
            }
            _ => false,
        }
    }
}

impl std::fmt::Debug for ReferenceSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}) {}", self.name, self.kind(), self.params_json())
    }
}

impl Serialize for ReferenceSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("ReferenceSpec", 3)?;
        st.serialize_field("name", self.name())?;
        st.serialize_field("kind", self.kind())?;
        st.serialize_field("params", &self.params_json())?;
        st.end()
    }
}

impl Reference for ReferenceSpec {
    #[inline(always)]
    fn sample(&self, t: f64) -> RefSample {
        match &self.path {
            Path::Circle(c) => c.sample(t),
            Path::Lissajous(l) => l.sample(t),
            Path::Other(r) => r.sample(t),
        }
    }
    #[inline(always)]
    fn position(&self, t: f64) -> [f64; 2] {
        match &self.path {
            Path::Circle(c) => c.position(t),
            Path::Lissajous(l) => l.position(t),
            Path::Other(r) => r.position(t),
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
        check_derivatives(&ReferenceSpec::parse("circle").unwrap());
        check_derivatives(&ReferenceSpec::parse("lissajous").unwrap());
    }

    #[test]
    fn assumption_one_holds_for_builtins_and_fails_for_a_stopping_reference() {
        let l = ReferenceSpec::parse("lissajous").unwrap();
        let s = check_min_speed(&l, 40.0, 0.01, 1e-3).unwrap();
        assert!(s > 1.0, "{s}");
        let c = ReferenceSpec::parse("circle").unwrap();
        assert!((check_min_speed(&c, 40.0, 0.01, 1e-3).unwrap() - 1.0).abs() < 1e-12);
        let still = Circle {
            rate_radps: 0.0,
            ..Circle::default()
        };
        let e = check_min_speed(&still, 40.0, 0.01, 1e-3).unwrap_err();
        assert_eq!(e.param, "reference");
    }
}
