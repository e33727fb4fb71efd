//! A general periodic path: a finite Fourier series per axis with exact derivatives,
//!
//! ```text
//! x(t) = cx + Σₖ aₖ cos(k ω₀ t) + bₖ sin(k ω₀ t),   k = 1, 2, …   (y likewise)
//! ```
//!
//! so a path is a few numbers in the experiment file (`[references.<name>] kind = "fourier"`).
//! The paper's circle is `x = {cos = [r]}, y = {sin = [r]}` at ω₀ = its rate, and its Lissajous
//! `x = {sin = [0, A]}, y = {sin = [A]}` at ω₀ = ω/2. Terms are evaluated as the circle and the
//! Lissajous evaluate theirs, in the same order, and zero coefficients are skipped, so those two
//! come out bit for bit (tested).

use super::{RefSample, Reference};
use crate::numeric::sincos::sin_cos;
use crate::param::ParamError;
use crate::text::Num;
use serde::{Deserialize, Serialize};

/// One axis: cosine and sine coefficients of harmonics 1, 2, …, m.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a Fourier axis table with cos = [...] and sin = [...]"
)]
pub struct FourierAxis {
    /// `aₖ`, m: `cos[0]` multiplies cos(ω₀ t).
    pub cos: Vec<f64>,
    /// `bₖ`, m: `sin[0]` multiplies sin(ω₀ t).
    pub sin: Vec<f64>,
}

/// The path. Default: the paper's Lissajous.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a Fourier table with center_m, base_freq_radps, x = { cos, sin } and y = { cos, sin }"
)]
pub struct Fourier {
    /// `(cx, cy)`, m. Default (5, 5).
    pub center_m: [f64; 2],
    /// Base angular frequency ω₀, rad/s. Default √0.4 / 2 (the Lissajous's y frequency).
    pub base_freq_radps: f64,
    /// x coefficients.
    pub x: FourierAxis,
    /// y coefficients.
    pub y: FourierAxis,
    /// Nonzero terms per axis, `(k ω₀, amplitude, is_sine)`, built by [`Fourier::validate`].
    #[serde(skip)]
    terms: [Vec<(f64, f64, bool)>; 2],
}

impl Default for Fourier {
    fn default() -> Self {
        let w = 0.4f64.sqrt();
        Fourier::new(
            [5.0, 5.0],
            w / 2.0,
            FourierAxis {
                cos: vec![],
                sin: vec![0.0, 5.0],
            },
            FourierAxis {
                cos: vec![],
                sin: vec![5.0],
            },
        )
        .expect("the default series is valid")
    }
}

/// The most harmonics per axis (a path, not a signal).
pub const MAX_HARMONICS: usize = 64;

impl Fourier {
    /// A validated series.
    pub fn new(
        center_m: [f64; 2],
        base_freq_radps: f64,
        x: FourierAxis,
        y: FourierAxis,
    ) -> Result<Self, ParamError> {
        let mut f = Fourier {
            center_m,
            base_freq_radps,
            x,
            y,
            terms: [vec![], vec![]],
        };
        f.validate()?;
        Ok(f)
    }

    /// Check the coefficients (finite, at most [`MAX_HARMONICS`], at least one nonzero) and
    /// precompute the terms. Must be called after deserialising.
    pub fn validate(&mut self) -> Result<(), ParamError> {
        if !(self.base_freq_radps.is_finite() && self.base_freq_radps > 0.0) {
            return Err(ParamError::new(
                "base_freq_radps",
                format!("must be positive, got {}", Num(self.base_freq_radps)),
            ));
        }
        if !self.center_m.iter().all(|c| c.is_finite()) {
            return Err(ParamError::new("center_m", "must be finite"));
        }
        for (i, (name, axis)) in [("x", &self.x), ("y", &self.y)].into_iter().enumerate() {
            let mut terms = vec![];
            for (kind, coeffs) in [("cos", &axis.cos), ("sin", &axis.sin)] {
                if coeffs.len() > MAX_HARMONICS {
                    return Err(ParamError::new(
                        format!("{name}.{kind}"),
                        format!("at most {MAX_HARMONICS} harmonics, got {}", coeffs.len()),
                    ));
                }
                if let Some(c) = coeffs.iter().find(|c| !c.is_finite()) {
                    return Err(ParamError::new(
                        format!("{name}.{kind}"),
                        format!("coefficients must be finite, got {}", Num(*c)),
                    ));
                }
            }
            // Harmonic by harmonic, cosine before sine, so evaluation order is fixed.
            let m = axis.cos.len().max(axis.sin.len());
            for k in 0..m {
                let wk = (k + 1) as f64 * self.base_freq_radps;
                for (coeffs, sine) in [(&axis.cos, false), (&axis.sin, true)] {
                    match coeffs.get(k) {
                        Some(&a) if a != 0.0 => terms.push((wk, a, sine)),
                        _ => {}
                    }
                }
            }
            if terms.is_empty() {
                return Err(ParamError::new(
                    name,
                    "needs at least one nonzero coefficient (a path that does not move on an axis is a line; give that axis one term)",
                ));
            }
            self.terms[i] = terms;
        }
        Ok(())
    }
}

/// `a + x`, or `x` for the first term (so a one-term axis equals the closed form, −0 included).
#[inline(always)]
fn add(acc: Option<f64>, x: f64) -> Option<f64> {
    Some(match acc {
        None => x,
        Some(a) => a + x,
    })
}

impl Reference for Fourier {
    fn sample(&self, t: f64) -> RefSample {
        let mut out = RefSample::default();
        for i in 0..2 {
            let (mut p, mut v, mut a, mut j) = (None, None, None, None);
            for &(w, amp, sine) in &self.terms[i] {
                let (s, c) = sin_cos(w * t);
                if sine {
                    p = add(p, amp * s);
                    v = add(v, amp * w * c);
                    a = add(a, -amp * w * w * s);
                    j = add(j, -amp * w * w * w * c);
                } else {
                    p = add(p, amp * c);
                    v = add(v, -amp * w * s);
                    a = add(a, -amp * w * w * c);
                    j = add(j, amp * w * w * w * s);
                }
            }
            out.p[i] = self.center_m[i] + p.unwrap_or(0.0);
            out.v[i] = v.unwrap_or(0.0);
            out.a[i] = a.unwrap_or(0.0);
            out.j[i] = j.unwrap_or(0.0);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Circle, Lissajous};

    fn same_bits(a: &RefSample, b: &RefSample) -> bool {
        let bits = |s: &RefSample| {
            [s.p, s.v, s.a, s.j]
                .iter()
                .flat_map(|v| v.map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        bits(a) == bits(b)
    }

    #[test]
    fn circle_and_lissajous_are_special_cases_bit_for_bit() {
        let c = Circle::default();
        let fc = Fourier::new(
            c.center_m,
            c.rate_radps,
            FourierAxis {
                cos: vec![c.radius_m],
                sin: vec![],
            },
            FourierAxis {
                cos: vec![],
                sin: vec![c.radius_m],
            },
        )
        .unwrap();
        let l = Lissajous::default();
        let fl = Fourier::default();
        assert_eq!(l.freq_radps[0], 2.0 * fl.base_freq_radps);
        for k in 0..20_000 {
            let t = k as f64 * 0.002_5 - 1.0;
            assert!(same_bits(&c.sample(t), &fc.sample(t)), "circle at t = {t}");
            assert!(
                same_bits(&l.sample(t), &fl.sample(t)),
                "lissajous at t = {t}"
            );
            assert_eq!(fl.position(t), fl.sample(t).p);
        }
    }

    #[test]
    fn a_several_harmonic_series_has_consistent_derivatives() {
        let f = Fourier::new(
            [1.0, -2.0],
            0.3,
            FourierAxis {
                cos: vec![2.0, 0.0, -0.5],
                sin: vec![4.0, 1.0],
            },
            FourierAxis {
                cos: vec![0.0, 0.7],
                sin: vec![3.0, 0.0, 0.25],
            },
        )
        .unwrap();
        crate::reference::derivative_tests::check_derivatives(&f);
    }

    #[test]
    fn bad_series_name_their_key() {
        let ax = |c: Vec<f64>| FourierAxis {
            cos: c,
            sin: vec![],
        };
        let e = Fourier::new([0.0; 2], 0.0, ax(vec![1.0]), ax(vec![1.0])).unwrap_err();
        assert_eq!(e.param, "base_freq_radps");
        let e = Fourier::new([0.0; 2], 1.0, ax(vec![f64::NAN]), ax(vec![1.0])).unwrap_err();
        assert_eq!(e.param, "x.cos");
        let e = Fourier::new([0.0; 2], 1.0, ax(vec![1.0]), ax(vec![0.0, 0.0])).unwrap_err();
        assert_eq!(e.param, "y");
    }
}
