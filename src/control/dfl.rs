//! Dynamic feedback linearization (Caracciolo, De Luca, Iannitti, ICRA 1999; MODEL.md §7).
//!
//! A compensator state ζ (the commanded η̇1) extends the reduced model: `u1 = ζ`, `ζ̇ = w1`.
//! Then `ξ̈ = R (ζ, η1 ω)` and `ξ⃛ = R (w1 − η1 ω², 2ζω + η1 ū2)`; per axis
//!
//! ```text
//! ν_i = ξ⃛r,i + ka_i (ξ̈r,i − ξ̈_i) + kv_i (ξ̇r,i − ξ̇_i) + kp_i (ξr,i − ξ_i)
//! (n1, n2) = Rᵀ ν,   w1 = n1 + η1 ω²,   ū2 = (n2 − 2ζω)/η1,   u2 = −d0 ū2
//! ```
//!
//! The decoupling matrix is singular at η1 = 0: the division uses η1 clamped away from zero to
//! `±eta_min` (keeping its sign; `+eta_min` at exactly 0), and such updates are counted.
//! The compensator integrates by forward Euler over the hold: `ζ ← ζ + hold · w1`.

use super::gains::DflGains;
use crate::model::{body_velocity, Kinematics};
use crate::reference::RefSample;

/// DFL controller with its compensator state.
#[derive(Clone, Copy, Debug)]
pub struct Dfl {
    gains: DflGains,
    d0: f64,
    eta_min: f64,
    zeta: f64,
    guard_hits: u64,
}

impl Dfl {
    /// With validated gains, nominal `d0` (m) and the singularity guard `eta_min` (m/s).
    /// ζ(0) = 0.
    pub fn new(gains: DflGains, d0_m: f64, eta_min_mps: f64) -> Self {
        Dfl {
            gains,
            d0: d0_m,
            eta_min: eta_min_mps,
            zeta: 0.0,
            guard_hits: 0,
        }
    }

    /// Updates at which |η1| < eta_min and the guard was used.
    pub fn guard_hits(&self) -> u64 {
        self.guard_hits
    }

    /// Compensator state ζ, m/s².
    pub fn zeta(&self) -> f64 {
        self.zeta
    }

    /// `u = (ζ, u2)` for the coming hold period, then `ζ ← ζ + hold_s · w1`.
    #[inline]
    pub fn update(&mut self, kin: &Kinematics, r: &RefSample, hold_s: f64) -> [f64; 2] {
        let g = &self.gains;
        let (sn, cs) = kin[2].sin_cos();
        let (eta1, _) = body_velocity(cs, sn, kin[3], kin[4]);
        let w = kin[5];
        let zeta = self.zeta;
        let xi = [kin[0] + self.d0 * cs, kin[1] + self.d0 * sn];
        let xid = [eta1 * cs, eta1 * sn];
        let (b1, b2) = (zeta, eta1 * w);
        let xidd = [cs * b1 - sn * b2, sn * b1 + cs * b2];
        let mut nu = [0.0; 2];
        for i in 0..2 {
            nu[i] = r.j[i]
                + g.ka[i] * (r.a[i] - xidd[i])
                + g.kv[i] * (r.v[i] - xid[i])
                + g.kp[i] * (r.p[i] - xi[i]);
        }
        let n1 = cs * nu[0] + sn * nu[1];
        let n2 = -sn * nu[0] + cs * nu[1];
        let w1 = n1 + eta1 * w * w;
        let eta1_safe = if eta1.abs() < self.eta_min {
            self.guard_hits += 1;
            if eta1 < 0.0 {
                -self.eta_min
            } else {
                self.eta_min
            }
        } else {
            eta1
        };
        let u2bar = (n2 - 2.0 * zeta * w) / eta1_safe;
        self.zeta = zeta + hold_s * w1;
        [zeta, -self.d0 * u2bar]
    }
}
