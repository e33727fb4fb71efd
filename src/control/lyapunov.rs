//! The paper's Lyapunov/backstepping tracking law (MODEL.md §6). It uses position and velocity
//! only. With `R = R(θ)`, `ω` the measured yaw rate and `s = |ξ̇r|`:
//!
//! ```text
//! ξ̄ = Rᵀ(ξ − ξr),  v = Rᵀ ξ̇r,  a = Rᵀ ξ̈r
//! ξ̄̇1 = ω ξ̄2 + η1 − v1,   ξ̄̇2 = −ω ξ̄1 − v2,   v̇1 = ω v2 + a1,   v̇2 = −ω v1 + a2
//! ωr = (ẋr ÿr − ẏr ẍr)/s²,  ω̇r = (ẋr y⃛r − ẏr x⃛r)/s² − 2 (ẋr ÿr − ẏr ẍr)(ξ̇r·ξ̈r)/s⁴
//! η1d = v1 − k1 ξ̄1,          η̇1d = v̇1 − k1 ξ̄̇1
//! ωd = ωr − k2 s ξ̄2 + κ3 v2,  ω̇d = ω̇r − k2 (ṡ ξ̄2 + s ξ̄̇2) + κ3 v̇2
//! u1 = η̇1d − k4 ξ̄1 − k6 (η1 − η1d)
//! ū2 = ω̇d + (k5/k2) v2/s + (ṡ/s − k7)(ω − ωd),   k5 = κ5 s², k7 = κ7 s,   u2 = −d0 ū2
//! ```

use super::gains::LyapunovGains;
use super::law::{params_from_table, Controller, ControllerLanes, LaneSetup};
use crate::model::matrices::rotate_back;
use crate::model::{body_velocity, Kinematics};
use crate::numeric::{gather_lanes, Real};
use crate::param::ParamError;
use crate::reference::RefSample;

/// The Lyapunov controller; stateless between updates. `T`: one run or a batch's lanes.
#[derive(Clone, Copy, Debug)]
pub struct Lyapunov<T = f64> {
    k1: T,
    k2: T,
    kappa3: T,
    k4: T,
    kappa5: T,
    k6: T,
    kappa7: T,
    d0: T,
}

impl Lyapunov {
    /// With validated gains and the nominal `d0` (m).
    pub fn new(g: LyapunovGains, d0_m: f64) -> Self {
        Lyapunov {
            k1: g.k1,
            k2: g.k2,
            kappa3: g.kappa3,
            k4: g.k4,
            kappa5: g.kappa5,
            k6: g.k6,
            kappa7: g.kappa7,
            d0: d0_m,
        }
    }
}

gather_lanes!(Lyapunov {
    lanes: [k1, k2, kappa3, k4, kappa5, k6, kappa7, d0],
});

impl Controller for Lyapunov {
    const NAME: &'static str = "lyapunov";
    const NEEDS_MOVING_REFERENCE: bool = true;
    const GAIN_KEYS: &'static [&'static str] = &["lyapunov_poles"];
    type Params = LyapunovGains;
    type Lanes<T: Real> = Lyapunov<T>;

    fn validate(params: &LyapunovGains) -> Result<(), ParamError> {
        params.validate()
    }

    fn build<T: Real>(lanes: &[LaneSetup<'_, LyapunovGains>]) -> Lyapunov<T> {
        let runs: Vec<Lyapunov> = lanes
            .iter()
            .map(|s| Lyapunov::new(*s.params, s.nominal.d0_m))
            .collect();
        Lyapunov::gather(&runs)
    }

    /// `[gains.lyapunov]`, or the gains placed by `[gains.lyapunov_poles]` (`long`, `k1`,
    /// `yaw`, `k2`: paper §III-B), not both.
    fn params_from_gains(gains: &toml::Table) -> Result<LyapunovGains, ParamError> {
        let direct = params_from_table::<LyapunovGains>(gains, "lyapunov")?;
        let Some(poles) = gains.get("lyapunov_poles") else {
            return Ok(direct);
        };
        if gains.contains_key("lyapunov") {
            return Err(ParamError::new(
                "lyapunov_poles",
                "give either [gains.lyapunov] or [gains.lyapunov_poles], not both",
            ));
        }
        let p: LyapunovPoles = poles.clone().try_into().map_err(|e: toml::de::Error| {
            ParamError::new("lyapunov_poles", e.message().trim().to_string())
        })?;
        LyapunovGains::from_poles(p.long, p.k1, p.yaw, p.k2)
            .map_err(|e| e.prefixed("lyapunov_poles"))
    }
}

/// Lyapunov gains by pole placement (paper §III-B): `[gains.lyapunov_poles]`.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table with long = [l1, l2], k1, yaw = [l1, l2, l3], k2"
)]
struct LyapunovPoles {
    long: [f64; 2],
    k1: f64,
    yaw: [f64; 3],
    k2: f64,
}

impl<T: Real> ControllerLanes<T> for Lyapunov<T> {
    #[inline(always)]
    fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, _hold_s: f64) -> [T; 2] {
        Lyapunov::update(self, kin, r)
    }
}

impl<T: Real> Lyapunov<T> {
    /// Pseudo-acceleration `u = (u1, u2)` from a measurement and the reference sample.
    #[inline(always)]
    pub fn update(&self, kin: &Kinematics<T>, r: &RefSample<T>) -> [T; 2] {
        let g = self;
        let (sn, cs) = kin[2].sin_cos();
        let (eta1, _) = body_velocity(cs, sn, kin[3], kin[4]);
        let w = kin[5];
        let xi = [kin[0] + self.d0 * cs, kin[1] + self.d0 * sn];
        let (ex, ey) = (xi[0] - r.p[0], xi[1] - r.p[1]);
        // Rᵀ(θ) applied to inertial vectors.
        let rt = |x: T, y: T| {
            let b = rotate_back(cs, sn, [x, y]);
            (b[0], b[1])
        };
        let (xb1, xb2) = rt(ex, ey);
        let (v1, v2) = rt(r.v[0], r.v[1]);
        let (a1, a2) = rt(r.a[0], r.a[1]);
        let xb1d = w * xb2 + eta1 - v1;
        let xb2d = -w * xb1 - v2;
        let v1d = w * v2 + a1;
        let v2d = -w * v1 + a2;
        let s2 = r.v[0] * r.v[0] + r.v[1] * r.v[1];
        let s = s2.sqrt();
        let dot = r.v[0] * r.a[0] + r.v[1] * r.a[1];
        let sd = dot / s;
        let cross = r.v[0] * r.a[1] - r.v[1] * r.a[0];
        let wr = cross / s2;
        let wrd = (r.v[0] * r.j[1] - r.v[1] * r.j[0]) / s2 - cross * 2.0 * dot / (s2 * s2);
        let eta1_d = v1 - g.k1 * xb1;
        let eta1_dd = v1d - g.k1 * xb1d;
        let wd = wr - g.k2 * s * xb2 + g.kappa3 * v2;
        let wdd = wrd - g.k2 * (sd * xb2 + s * xb2d) + g.kappa3 * v2d;
        let k5 = g.kappa5 * s2;
        let k7 = g.kappa7 * s;
        let u1 = eta1_dd - g.k4 * xb1 - g.k6 * (eta1 - eta1_d);
        let u2bar = wdd + (k5 / g.k2) * v2 / s + (sd / s - k7) * (w - wd);
        [u1, -self.d0 * u2bar]
    }
}
