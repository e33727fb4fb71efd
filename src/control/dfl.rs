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
use crate::numeric::{gather_lanes, Real};
use crate::reference::RefSample;

/// DFL controller with its compensator state. `T`: one run or a batch's lanes.
#[derive(Clone, Copy, Debug)]
pub struct Dfl<T = f64> {
    kp: [T; 2],
    kv: [T; 2],
    ka: [T; 2],
    d0: T,
    eta_min: T,
    zeta: T,
    /// Guard hits, counted in a float so that lanes count without branches (exact to 2⁵³).
    guard_hits: T,
}

impl Dfl {
    /// With validated gains, nominal `d0` (m) and the singularity guard `eta_min` (m/s).
    /// ζ(0) = 0.
    pub fn new(gains: DflGains, d0_m: f64, eta_min_mps: f64) -> Self {
        Dfl {
            kp: gains.kp,
            kv: gains.kv,
            ka: gains.ka,
            d0: d0_m,
            eta_min: eta_min_mps,
            zeta: 0.0,
            guard_hits: 0.0,
        }
    }

    /// Updates at which |η1| < eta_min and the guard was used.
    pub fn guard_hits(&self) -> u64 {
        self.guard_hits as u64
    }

    /// Compensator state ζ, m/s².
    pub fn zeta(&self) -> f64 {
        self.zeta
    }
}

gather_lanes!(Dfl {
    lanes: [d0, eta_min, zeta, guard_hits],
    pairs: [kp, kv, ka],
});

impl<T: Real> Dfl<T> {
    /// Guard hits of lane `i`.
    pub fn guard_hits_lane(&self, i: usize) -> u64 {
        self.guard_hits.lane(i) as u64
    }

    /// `u = (ζ, u2)` for the coming hold period, then `ζ ← ζ + hold_s · w1`.
    #[inline(always)]
    pub fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, hold_s: f64) -> [T; 2] {
        let (sn, cs) = kin[2].sin_cos();
        let (eta1, _) = body_velocity(cs, sn, kin[3], kin[4]);
        let w = kin[5];
        let zeta = self.zeta;
        let xi = [kin[0] + self.d0 * cs, kin[1] + self.d0 * sn];
        let xid = [eta1 * cs, eta1 * sn];
        let (b1, b2) = (zeta, eta1 * w);
        let xidd = [cs * b1 - sn * b2, sn * b1 + cs * b2];
        let nu: [T; 2] = std::array::from_fn(|i| {
            r.j[i]
                + self.ka[i] * (r.a[i] - xidd[i])
                + self.kv[i] * (r.v[i] - xid[i])
                + self.kp[i] * (r.p[i] - xi[i])
        });
        let n1 = cs * nu[0] + sn * nu[1];
        let n2 = -sn * nu[0] + cs * nu[1];
        let w1 = n1 + eta1 * w * w;
        // |η1| < η_min → ±η_min keeping the sign (+η_min at 0 and −0).
        let guarded = eta1.abs().lt(self.eta_min);
        let clamped = T::select(eta1.lt(T::splat(0.0)), -self.eta_min, self.eta_min);
        let eta1_safe = T::select(guarded, clamped, eta1);
        self.guard_hits = self.guard_hits + T::select(guarded, T::splat(1.0), T::splat(0.0));
        let u2bar = (n2 - zeta * 2.0 * w) / eta1_safe;
        self.zeta = zeta + w1 * hold_s;
        [zeta, -self.d0 * u2bar]
    }
}
