//! Controller gains and their tuning by pole placement (paper §III-B, MODEL.md §6–§7).

use crate::param::ParamError;
use crate::text::Num;
use nalgebra::{Complex, DMatrix};
use serde::{Deserialize, Serialize};

/// Roots of the monic polynomial `sⁿ + c₀ sⁿ⁻¹ + … + cₙ₋₁`, as the eigenvalues of its companion
/// matrix (ones on the subdiagonal, `−c` reversed in the last column), sorted by real then
/// imaginary part. A root of multiplicity m is found to about ε^(1/m) relative (≈ 6e-6 for the
/// paper's triple poles): the companion matrix is then defective.
pub fn polynomial_roots(c: &[f64]) -> Vec<Complex<f64>> {
    let n = c.len();
    let mut m = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    for (i, ci) in c.iter().rev().enumerate() {
        m[(i, n - 1)] = -ci;
    }
    let mut roots: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
    roots.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    roots
}

/// Gains of the Lyapunov/backstepping law (MODEL.md §6). Defaults: the paper's rounded gains.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a table with k1, k2, kappa3, k4, kappa5, k6, kappa7"
)]
pub struct LyapunovGains {
    /// Longitudinal position-error gain `k1`, 1/s. Paper: 3.
    pub k1: f64,
    /// Lateral-error gain `k2`, 1/m·s (multiplies `s ξ̄2`). Paper: 15.8.
    pub k2: f64,
    /// `κ3` (so `k3 = κ3/s`), 1/m. Paper: 7.95.
    pub kappa3: f64,
    /// `k4`, 1/s². Paper: 1.
    pub k4: f64,
    /// `κ5` (so `k5 = κ5 s²`). Paper: 0.0005.
    pub kappa5: f64,
    /// `k6`, 1/s. Paper: 5.
    pub k6: f64,
    /// `κ7` (so `k7 = κ7 s`), 1/m. Paper: 4.05.
    pub kappa7: f64,
}

impl Default for LyapunovGains {
    fn default() -> Self {
        LyapunovGains {
            k1: 3.0,
            k2: 15.8,
            kappa3: 7.95,
            k4: 1.0,
            kappa5: 0.0005,
            k6: 5.0,
            kappa7: 4.05,
        }
    }
}

impl LyapunovGains {
    /// Gains from the longitudinal poles `(λ1, λ2)` with `k1`, and the yaw poles `(λ̄1, λ̄2, λ̄3)`
    /// with `k2`. The paper's gains are `from_poles([-4, -4], 3, [-4, -4, -4], 15.8)`.
    pub fn from_poles(
        long_poles: [f64; 2],
        k1: f64,
        yaw_poles: [f64; 3],
        k2: f64,
    ) -> Result<Self, ParamError> {
        let (k4, k6) = tune_longitudinal(long_poles, k1)?;
        let (kappa3, kappa5, kappa7) = tune_yaw(yaw_poles, k2)?;
        Ok(LyapunovGains {
            k1,
            k2,
            kappa3,
            k4,
            kappa5,
            k6,
            kappa7,
        })
    }

    /// The closed-loop poles of the design (paper §III-B, MODEL.md §6): the roots of the
    /// longitudinal `s² + (k1 + k6) s + (k4 + k1 k6)` and of the yaw
    /// `s³ + (κ3 + κ7) s² + (κ5/k2 + κ3 κ7 + k2) s + k2 κ7` characteristic polynomials, which
    /// [`LyapunovGains::from_poles`] places. Returns `(longitudinal, yaw)`.
    pub fn closed_loop_poles(&self) -> (Vec<Complex<f64>>, Vec<Complex<f64>>) {
        let long = polynomial_roots(&[self.k1 + self.k6, self.k4 + self.k1 * self.k6]);
        let yaw = polynomial_roots(&[
            self.kappa3 + self.kappa7,
            self.kappa5 / self.k2 + self.kappa3 * self.kappa7 + self.k2,
            self.k2 * self.kappa7,
        ]);
        (long, yaw)
    }

    /// All gains must be positive and finite (the Lyapunov argument needs it).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v) in [
            ("k1", self.k1),
            ("k2", self.k2),
            ("kappa3", self.kappa3),
            ("k4", self.k4),
            ("kappa5", self.kappa5),
            ("k6", self.k6),
            ("kappa7", self.kappa7),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError::new(
                    name,
                    format!("Lyapunov gain must be positive and finite, got {}", Num(v)),
                ));
            }
        }
        Ok(())
    }
}

/// `k6 = −λ1 − λ2 − k1`, `k4 = (k1 + λ1)(k1 + λ2)` from negative poles λ1, λ2 and
/// `0 < k1 < −max(λ1, λ2)`. Returns `(k4, k6)`.
pub fn tune_longitudinal(poles: [f64; 2], k1: f64) -> Result<(f64, f64), ParamError> {
    let [l1, l2] = poles;
    if !(l1 < 0.0 && l2 < 0.0) || !l1.is_finite() || !l2.is_finite() {
        return Err(ParamError::new(
            "long_poles",
            format!("both poles must be negative and finite, got ({l1}, {l2})"),
        ));
    }
    let bound = -l1.max(l2);
    if !(k1 > 0.0 && k1 < bound) {
        return Err(ParamError::new(
            "k1",
            format!(
                "needs 0 < k1 < −max(λ1, λ2) = {}, got {}",
                Num(bound),
                Num(k1)
            ),
        ));
    }
    Ok(((k1 + l1) * (k1 + l2), -l1 - l2 - k1))
}

/// `κ7 = −λ̄1λ̄2λ̄3 / k2`, `κ3 = −(λ̄1+λ̄2+λ̄3) − κ7`,
/// `κ5 = k2 (λ̄1λ̄2 + λ̄1λ̄3 + λ̄2λ̄3 − κ3κ7 − k2)`. Returns `(κ3, κ5, κ7)`; each must be positive,
/// else the error names the condition that failed.
pub fn tune_yaw(poles: [f64; 3], k2: f64) -> Result<(f64, f64, f64), ParamError> {
    let [a, b, c] = poles;
    if !(a < 0.0 && b < 0.0 && c < 0.0) || !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return Err(ParamError::new(
            "yaw_poles",
            format!("all three poles must be negative and finite, got ({a}, {b}, {c})"),
        ));
    }
    if !(k2 > 0.0 && k2.is_finite()) {
        return Err(ParamError::new(
            "k2",
            format!("must be positive, got {}", Num(k2)),
        ));
    }
    let kappa7 = -a * b * c / k2;
    let kappa3 = -(a + b + c) - kappa7;
    if !(kappa3 > 0.0) {
        return Err(ParamError::new(
            "kappa3",
            format!("κ3 = −(λ̄1+λ̄2+λ̄3) − κ7 = {kappa3} is not positive: increase k2 (κ7 = −λ̄1λ̄2λ̄3/k2 = {kappa7} is too large)"),
        ));
    }
    let kappa5 = k2 * (a * b + a * c + b * c - kappa3 * kappa7 - k2);
    if !(kappa5 > 0.0) {
        return Err(ParamError::new(
            "kappa5",
            format!("κ5 = k2(λ̄1λ̄2+λ̄1λ̄3+λ̄2λ̄3 − κ3κ7 − k2) = {kappa5} is not positive for k2 = {k2}: choose k2 or the poles so that the bracket is positive"),
        ));
    }
    Ok((kappa3, kappa5, kappa7))
}

/// Per-axis gains of the DFL law (MODEL.md §7): the error polynomial of axis i is
/// `s³ + ka_i s² + kv_i s + kp_i`. Defaults: the paper's `kp = (325, 580)`, `kv = (131, 210)`,
/// `ka = (20, 67)` for (x, y).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a table with kp, kv, ka (each [x, y])"
)]
pub struct DflGains {
    /// Position gains (x, y), 1/s³.
    pub kp: [f64; 2],
    /// Velocity gains (x, y), 1/s².
    pub kv: [f64; 2],
    /// Acceleration gains (x, y), 1/s.
    pub ka: [f64; 2],
}

impl Default for DflGains {
    fn default() -> Self {
        DflGains {
            kp: [325.0, 580.0],
            kv: [131.0, 210.0],
            ka: [20.0, 67.0],
        }
    }
}

impl DflGains {
    /// Gains placing each axis's three poles: `s³ + ka s² + kv s + kp = Π (s − λ)`.
    pub fn from_poles(x_poles: [f64; 3], y_poles: [f64; 3]) -> Result<Self, ParamError> {
        let coeffs = |p: [f64; 3]| {
            (
                -(p[0] + p[1] + p[2]),
                p[0] * p[1] + p[0] * p[2] + p[1] * p[2],
                -p[0] * p[1] * p[2],
            )
        };
        let (ax, vx, px) = coeffs(x_poles);
        let (ay, vy, py) = coeffs(y_poles);
        let g = DflGains {
            kp: [px, py],
            kv: [vx, vy],
            ka: [ax, ay],
        };
        g.validate()?;
        Ok(g)
    }

    /// The closed-loop poles of each axis's error dynamics `s³ + ka s² + kv s + kp`, `[x, y]`.
    pub fn closed_loop_poles(&self) -> [Vec<Complex<f64>>; 2] {
        [0, 1].map(|i| polynomial_roots(&[self.ka[i], self.kv[i], self.kp[i]]))
    }

    /// Routh–Hurwitz for a cubic: all coefficients positive and `ka kv > kp`, per axis.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (i, axis) in ["x", "y"].iter().enumerate() {
            let (kp, kv, ka) = (self.kp[i], self.kv[i], self.ka[i]);
            if !(kp > 0.0 && kv > 0.0 && ka > 0.0)
                || !(kp.is_finite() && kv.is_finite() && ka.is_finite())
            {
                return Err(ParamError::new(
                    "dfl",
                    format!("axis {axis}: kp, kv, ka must all be positive, got ({kp}, {kv}, {ka})"),
                ));
            }
            if !(ka * kv > kp) {
                return Err(ParamError::new(
                    "dfl",
                    format!("axis {axis}: s³ + {ka} s² + {kv} s + {kp} is not Hurwitz (needs ka·kv = {} > kp = {kp})", ka * kv),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pole_placement_reproduces_the_papers_gains() {
        let g = LyapunovGains::from_poles([-4.0, -4.0], 3.0, [-4.0, -4.0, -4.0], 15.8).unwrap();
        assert_eq!((g.k4, g.k6), (1.0, 5.0));
        // MODEL.md §6: κ3 = 7.9494, κ5 = 0.000506, κ7 = 4.0506 unrounded.
        assert!((g.kappa3 - 7.9494).abs() < 5e-5, "{}", g.kappa3);
        assert!((g.kappa7 - 4.0506).abs() < 5e-5, "{}", g.kappa7);
        assert!((g.kappa5 - 0.000506).abs() < 5e-7, "{}", g.kappa5);
        // And the paper's rounded values are those, rounded.
        let p = LyapunovGains::default();
        assert!((g.kappa3 - p.kappa3).abs() < 0.01 && (g.kappa7 - p.kappa7).abs() < 0.01);
    }

    #[test]
    fn tuning_names_the_violated_condition() {
        assert_eq!(
            tune_longitudinal([-4.0, -4.0], 5.0).unwrap_err().param,
            "k1"
        );
        assert_eq!(
            tune_longitudinal([-4.0, 1.0], 1.0).unwrap_err().param,
            "long_poles"
        );
        // Large k2 makes κ5's bracket negative.
        assert_eq!(
            tune_yaw([-4.0, -4.0, -4.0], 20.0).unwrap_err().param,
            "kappa5"
        );
        // Tiny k2 makes κ7 huge and κ3 negative.
        assert_eq!(
            tune_yaw([-4.0, -4.0, -4.0], 1.0).unwrap_err().param,
            "kappa3"
        );
    }

    fn close(got: &[Complex<f64>], want: &[f64], tol: f64) -> bool {
        got.len() == want.len()
            && got
                .iter()
                .zip(want)
                .all(|(g, w)| (g.re - w).abs() < tol * w.abs().max(1.0) && g.im.abs() < tol * 10.0)
    }

    /// Gains placed from poles have those poles: companion-matrix eigenvalues of the
    /// characteristic polynomials (triple roots to ε^(1/3), hence 1e-4).
    #[test]
    fn designed_poles_are_the_closed_loop_eigenvalues() {
        let g = LyapunovGains::from_poles([-4.0, -4.0], 3.0, [-4.0, -4.0, -4.0], 15.8).unwrap();
        let (long, yaw) = g.closed_loop_poles();
        assert!(close(&long, &[-4.0, -4.0], 1e-6), "{long:?}");
        assert!(close(&yaw, &[-4.0, -4.0, -4.0], 1e-4), "{yaw:?}");
        let g = LyapunovGains::from_poles([-6.0, -2.0], 1.5, [-5.0, -3.0, -1.0], 2.0).unwrap();
        let (long, yaw) = g.closed_loop_poles();
        assert!(close(&long, &[-6.0, -2.0], 1e-10), "{long:?}");
        assert!(close(&yaw, &[-5.0, -3.0, -1.0], 1e-10), "{yaw:?}");
        let d = DflGains::from_poles([-7.0, -5.0, -3.0], [-2.0, -2.0, -9.0]).unwrap();
        let [x, y] = d.closed_loop_poles();
        assert!(close(&x, &[-7.0, -5.0, -3.0], 1e-10), "{x:?}");
        assert!(close(&y, &[-9.0, -2.0, -2.0], 1e-6), "{y:?}");
        // The paper's rounded gains sit next to their designed poles.
        let (long, yaw) = LyapunovGains::default().closed_loop_poles();
        assert!(
            long.iter().chain(&yaw).all(|p| (p.re + 4.0).abs() < 0.1),
            "{long:?} {yaw:?}"
        );
    }

    /// Routh–Hurwitz and the eigenvalues agree on stability, for gains on both sides of it.
    #[test]
    fn hurwitz_test_agrees_with_the_eigenvalues() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
        let mut seen = [0; 2];
        for _ in 0..2000 {
            let g = DflGains {
                kp: [rng.random_range(0.1..600.0); 2],
                kv: [rng.random_range(0.1..60.0); 2],
                ka: [rng.random_range(0.1..30.0); 2],
            };
            let stable = g.closed_loop_poles()[0].iter().all(|p| p.re < 0.0);
            let margin = (g.ka[0] * g.kv[0] - g.kp[0]).abs() / g.kp[0];
            if margin > 1e-6 {
                assert_eq!(g.validate().is_ok(), stable, "{g:?}");
                seen[stable as usize] += 1;
            }
        }
        assert!(seen[0] > 100 && seen[1] > 100, "{seen:?}");
    }

    #[test]
    fn dfl_hurwitz_check() {
        assert!(DflGains::default().validate().is_ok());
        let bad = DflGains {
            kp: [325.0, 580.0],
            kv: [131.0, 8.0],
            ka: [20.0, 67.0],
        };
        let e = bad.validate().unwrap_err();
        assert!(e.message.contains("axis y"), "{e}");
        let g = DflGains::from_poles([-5.0, -5.0, -5.0], [-1.0, -2.0, -3.0]).unwrap();
        assert_eq!((g.ka[0], g.kv[0], g.kp[0]), (15.0, 75.0, 125.0));
        assert_eq!((g.ka[1], g.kv[1], g.kp[1]), (6.0, 11.0, 6.0));
    }
}
