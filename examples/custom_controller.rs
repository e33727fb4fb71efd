//! A third tracking law, added from a user's own crate, with the whole skidlab command line
//! (run, plan, summarize, check, replay, paper, the Slurm scripts) working unchanged for it:
//!
//! ```text
//! cargo run --release --example custom_controller -- run experiments/three_laws.toml
//! cargo run --release --example custom_controller -- summarize out/three_laws
//! ```
//!
//! The law is a cascade of the kind the paper's introduction attributes to Kozłowski &
//! Pazderski ("Modeling and control of a 4-wheel skid-steering mobile robot", Int. J. Appl.
//! Math. Comput. Sci. 14(4), 2004): a kinematic tracking law produces velocity commands, and a
//! high-gain inner loop makes the dynamics follow them. The kinematic law is Kanayama, Kimura,
//! Miyazaki & Noguchi's ("A stable tracking control method for an autonomous mobile robot",
//! ICRA 1990), applied to the control point ξ. With the reference heading θr = atan2(ẏr, ẋr),
//! speed vr = |ξ̇r|, yaw rate ωr = (ẋr ÿr − ẏr ẍr)/vr², the error in the robot's frame
//! `(ex, ey) = Rᵀ(θ)(ξr − ξ)` and eθ = θr − θ:
//!
//! ```text
//! v_c = vr cos eθ + kx ex,     ω_c = ωr + vr (ky ey + kθ sin eθ)
//! u1 = kv (v_c − η1),          u2 = −d0 kw (ω_c − ω)
//! ```
//!
//! `u = (η̇1, η̇2)` of the reduced model (MODEL.md §4, η2 = −d0 θ̇). High `kv`, `kw` give tight
//! tracking and, the paper argues, amplify noise, hold and delay: exactly what a sweep measures.

use skidlab::control::MAX_COUNTERS;
use skidlab::model::body_velocity;
use skidlab::Registry;
use skidlab::{Controller, ControllerLanes, Kinematics, LaneSetup, ParamError, Real, RefSample};

/// The cascade, one run per lane of `T`.
#[derive(Clone, Copy, Debug)]
pub struct Kanayama<T = f64> {
    g: [T; 5],
    d0: T,
    /// Updates at which the robot faced away from the reference (cos eθ < 0), per lane.
    reversed: T,
}

/// `[gains.kanayama]`: every gain positive.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a table with kx, ky, ktheta, kv, kw"
)]
pub struct KanayamaParams {
    /// Longitudinal error gain, 1/s. Default 2.
    pub kx: f64,
    /// Lateral error gain, 1/m². Default 6.
    pub ky: f64,
    /// Heading error gain, 1/m. Default 4.
    pub ktheta: f64,
    /// Inner-loop speed gain, 1/s. Default 20.
    pub kv: f64,
    /// Inner-loop yaw-rate gain, 1/s. Default 20.
    pub kw: f64,
}

impl Default for KanayamaParams {
    fn default() -> Self {
        KanayamaParams {
            kx: 2.0,
            ky: 6.0,
            ktheta: 4.0,
            kv: 20.0,
            kw: 20.0,
        }
    }
}

impl Controller for Kanayama {
    const NAME: &'static str = "kanayama";
    const COUNTERS: &'static [&'static str] = &["reversed_updates"];
    // θr and ωr divide by |ξ̇r|: the reference must keep moving (paper Assumption 1).
    const NEEDS_MOVING_REFERENCE: bool = true;
    type Params = KanayamaParams;
    type Lanes<T: Real> = Kanayama<T>;

    fn validate(p: &KanayamaParams) -> Result<(), ParamError> {
        for (key, v) in [
            ("kx", p.kx),
            ("ky", p.ky),
            ("ktheta", p.ktheta),
            ("kv", p.kv),
            ("kw", p.kw),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ParamError::new(
                    key,
                    format!("must be positive and finite, got {v}"),
                ));
            }
        }
        Ok(())
    }

    fn build<T: Real>(lanes: &[LaneSetup<'_, KanayamaParams>]) -> Kanayama<T> {
        let lane = |f: fn(&KanayamaParams) -> f64| T::from_fn(|l| f(lanes[l].params));
        Kanayama {
            g: [
                lane(|p| p.kx),
                lane(|p| p.ky),
                lane(|p| p.ktheta),
                lane(|p| p.kv),
                lane(|p| p.kw),
            ],
            d0: T::from_fn(|l| lanes[l].nominal.d0_m),
            reversed: T::splat(0.0),
        }
    }
}

impl<T: Real> ControllerLanes<T> for Kanayama<T> {
    fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, _hold_s: f64) -> [T; 2] {
        let [kx, ky, kth, kv, kw] = self.g;
        let (sn, cs) = kin[2].sin_cos();
        let (eta1, _) = body_velocity(cs, sn, kin[3], kin[4]);
        let w = kin[5];
        let (dx, dy) = (
            r.p[0] - (kin[0] + self.d0 * cs),
            r.p[1] - (kin[1] + self.d0 * sn),
        );
        let (ex, ey) = (cs * dx + sn * dy, -sn * dx + cs * dy);
        let vr = (r.v[0] * r.v[0] + r.v[1] * r.v[1]).sqrt();
        let wr = (r.v[0] * r.a[1] - r.v[1] * r.a[0]) / (vr * vr);
        // cos eθ and sin eθ from the reference's unit tangent: no atan2 needed.
        let (ct, st) = (r.v[0] / vr, r.v[1] / vr);
        let (cos_e, sin_e) = (ct * cs + st * sn, st * cs - ct * sn);
        let one = T::splat(1.0);
        let zero = T::splat(0.0);
        self.reversed += T::select(cos_e.lt(zero), one, zero);
        let v_c = vr * cos_e + kx * ex;
        let w_c = wr + vr * (ky * ey + kth * sin_e);
        [kv * (v_c - eta1), -self.d0 * (kw * (w_c - w))]
    }

    fn counters(&self, lane: usize) -> [u64; MAX_COUNTERS] {
        [self.reversed.lane(lane) as u64, 0, 0, 0]
    }
}

fn main() -> std::process::ExitCode {
    skidlab::main_with(Registry::builtin().with_controller::<Kanayama>())
}
