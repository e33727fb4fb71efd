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
use super::law::{params_from_table, Controller, ControllerLanes, LaneSetup, MAX_COUNTERS};
use crate::model::matrices::{rotate, rotate_back};
use crate::model::{body_velocity, Kinematics};
use crate::numeric::{gather_lanes, Real};
use crate::param::ParamError;
use crate::reference::RefSample;
use crate::text::Num;
use serde::{Deserialize, Serialize};

/// The DFL law's parameters, `[gains.dfl]`: the paper's gains and the singularity guard.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a table with kp, kv, ka (each [x, y]) and eta_min_mps"
)]
pub struct DflParams {
    /// Position gains (x, y), 1/s³. Paper: (325, 580).
    pub kp: [f64; 2],
    /// Velocity gains (x, y), 1/s². Paper: (131, 210).
    pub kv: [f64; 2],
    /// Acceleration gains (x, y), 1/s. Paper: (20, 67).
    pub ka: [f64; 2],
    /// Guard: |η1| is clamped to at least this in the decoupling division, m/s. Default 1e-3.
    pub eta_min_mps: f64,
}

impl Default for DflParams {
    fn default() -> Self {
        DflParams::from_gains(DflGains::default())
    }
}

impl DflParams {
    /// Gains with the default guard.
    pub fn from_gains(g: DflGains) -> Self {
        DflParams {
            kp: g.kp,
            kv: g.kv,
            ka: g.ka,
            eta_min_mps: 1e-3,
        }
    }

    /// The per-axis gains.
    pub fn gains(&self) -> DflGains {
        DflGains {
            kp: self.kp,
            kv: self.kv,
            ka: self.ka,
        }
    }
}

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

impl Controller for Dfl {
    const NAME: &'static str = "dfl";
    const COUNTERS: &'static [&'static str] = &["guard_hits"];
    const STATE: &'static [&'static str] = &["zeta_mps2"];
    const GAIN_KEYS: &'static [&'static str] = &["eta_min_mps"];
    type Params = DflParams;
    type Lanes<T: Real> = Dfl<T>;

    /// The Hurwitz test per axis (the error names the law: `dfl`), and a positive guard.
    fn validate(p: &DflParams) -> Result<(), ParamError> {
        p.gains().validate()?;
        if !(p.eta_min_mps > 0.0 && p.eta_min_mps.is_finite()) {
            return Err(ParamError::new(
                "eta_min_mps",
                format!("must be positive, got {}", Num(p.eta_min_mps)),
            ));
        }
        Ok(())
    }

    fn build<T: Real>(lanes: &[LaneSetup<'_, DflParams>]) -> Dfl<T> {
        let runs: Vec<Dfl> = lanes
            .iter()
            .map(|s| Dfl::new(s.params.gains(), s.nominal.d0_m, s.params.eta_min_mps))
            .collect();
        Dfl::gather(&runs)
    }

    /// `[gains.dfl]`; the guard may also be given as `gains.eta_min_mps` (schema-1 files).
    fn params_from_gains(gains: &toml::Table) -> Result<DflParams, ParamError> {
        let mut p = params_from_table::<DflParams>(gains, "dfl")?;
        if let Some(v) = gains.get("eta_min_mps") {
            let in_table = gains
                .get("dfl")
                .and_then(|d| d.as_table())
                .is_some_and(|t| t.contains_key("eta_min_mps"));
            if in_table {
                return Err(ParamError::new(
                    "eta_min_mps",
                    "give the guard once: gains.eta_min_mps or gains.dfl.eta_min_mps",
                ));
            }
            p.eta_min_mps = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| ParamError::new("eta_min_mps", "needs a number of m/s"))?;
        }
        Ok(p)
    }
}

impl<T: Real> ControllerLanes<T> for Dfl<T> {
    #[inline(always)]
    fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, hold_s: f64) -> [T; 2] {
        Dfl::update(self, kin, r, hold_s)
    }

    fn counters(&self, lane: usize) -> [u64; MAX_COUNTERS] {
        [self.guard_hits_lane(lane), 0, 0, 0]
    }

    fn state(&self, lane: usize) -> Vec<f64> {
        vec![self.zeta.lane(lane)]
    }
}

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
        let xidd = rotate(cs, sn, [b1, b2]);
        // A loop rather than `array::from_fn`, whose closure the compiler leaves out of line
        // (and so out of the batch's AVX2 code).
        let mut nu = [T::splat(0.0); 2];
        for i in 0..2 {
            nu[i] = r.j[i]
                + self.ka[i] * (r.a[i] - xidd[i])
                + self.kv[i] * (r.v[i] - xid[i])
                + self.kp[i] * (r.p[i] - xi[i]);
        }
        let n = rotate_back(cs, sn, nu);
        let (n1, n2) = (n[0], n[1]);
        let w1 = n1 + eta1 * w * w;
        // |η1| < η_min → ±η_min keeping the sign (+η_min at 0 and −0).
        let guarded = eta1.abs().lt(self.eta_min);
        let clamped = T::select(eta1.lt(T::splat(0.0)), -self.eta_min, self.eta_min);
        let eta1_safe = T::select(guarded, clamped, eta1);
        self.guard_hits += T::select(guarded, T::splat(1.0), T::splat(0.0));
        let u2bar = (n2 - zeta * 2.0 * w) / eta1_safe;
        self.zeta = zeta + w1 * hold_s;
        [zeta, -self.d0 * u2bar]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotParams;
    use crate::numeric::Lanes;

    /// The law declares its compensator state and its counter, and reports them per lane:
    /// ζ advances by hold · w1 at each update (u1 is the ζ held before it), and an update at
    /// η1 = 0 counts a guard hit.
    #[test]
    fn declared_state_and_counter_are_reported_per_lane() {
        assert_eq!(<Dfl as Controller>::STATE, ["zeta_mps2"]);
        assert_eq!(<Dfl as Controller>::COUNTERS, ["guard_hits"]);
        let p = DflParams::default();
        let nominal = RobotParams::default();
        let setup = [LaneSetup {
            params: &p,
            nominal: &nominal,
        }; 2];
        let mut law = <Dfl as Controller>::build::<Lanes<2>>(&setup);
        let z = Lanes([0.0, 0.0]);
        let r = RefSample {
            p: [Lanes([1.0, 1.0]), z],
            v: [Lanes([0.5, 0.5]), z],
            a: [z, z],
            j: [z, z],
        };
        // Lane 0 moves forward (η1 = 0.5), lane 1 stands still (η1 = 0: the guard).
        let kin = [z, z, z, Lanes([0.5, 0.0]), z, z];
        let u = ControllerLanes::update(&mut law, &kin, &r, 0.01);
        assert_eq!(u[0], z, "u1 is ζ before the update");
        assert_eq!(ControllerLanes::<Lanes<2>>::counters(&law, 0), [0, 0, 0, 0]);
        assert_eq!(ControllerLanes::<Lanes<2>>::counters(&law, 1), [1, 0, 0, 0]);
        let zeta: Vec<f64> = (0..2)
            .map(|l| ControllerLanes::<Lanes<2>>::state(&law, l)[0])
            .collect();
        assert!(zeta.iter().all(|z| z.is_finite() && *z != 0.0), "{zeta:?}");
        let u = ControllerLanes::update(&mut law, &kin, &r, 0.01);
        assert_eq!([u[0].lane(0), u[0].lane(1)], [zeta[0], zeta[1]]);
    }
}
