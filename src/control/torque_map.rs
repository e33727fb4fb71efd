//! The static feedback of MODEL.md §4 that turns the full model into `η̇ = u` on the constraint:
//!
//! `τ = (NᵀE)⁻¹ (NᵀMN u + NᵀMṄη + Nᵀc)`, i.e.
//! `τ1 = (r/2) w1 − (r d0/(2t)) w2`, `τ2 = (r/2) w1 + (r d0/(2t)) w2`,
//! `w1 = m u1 − m θ̇ η2 + Rx`, `w2 = (m + I/d0²) u2 + m θ̇ η1 + Fy − Mr/d0`.
//!
//! Every controller goes through this one map, evaluated on the measurement with the
//! controller's own nominal parameters.
//!
//! Folded by hand rather than solved with nalgebra as written ([`crate::model::matrices::
//! torque_by_solve`], which the tests hold it equal to): 20.7 ns against 89.1 ns per call on this
//! machine (`cargo bench`), at one call per controller update, i.e. about 0.28 ms of a 2.6 ms
//! paper-length run alone.

use crate::model::params::{Resistance, RobotParams};
use crate::model::{body_velocity, Kinematics};
use crate::numeric::{gather_lanes, Real};

/// The torque map with the nominal model's constants folded. `T`: one run or a batch's lanes.
#[derive(Clone, Copy, Debug)]
pub struct TorqueMap<T = f64> {
    m: T,
    m_yaw: T,
    inv_d0: T,
    half_r: T,
    r_d0_2t: T,
    res: Resistance<T>,
}

impl TorqueMap {
    /// Fold the constants of the controller's nominal model.
    pub fn new(nominal: &RobotParams) -> Self {
        let d0 = nominal.d0_m;
        TorqueMap {
            m: nominal.mass_kg,
            m_yaw: nominal.mass_kg + nominal.inertia_kgm2 / (d0 * d0),
            inv_d0: 1.0 / d0,
            half_r: nominal.wheel_radius_m / 2.0,
            r_d0_2t: nominal.wheel_radius_m * d0 / (2.0 * nominal.t_m),
            res: nominal.resistance(),
        }
    }
}

gather_lanes!(TorqueMap {
    lanes: [m, m_yaw, inv_d0, half_r, r_d0_2t],
    nested: [res: Resistance],
});

impl<T: Real> TorqueMap<T> {
    /// Wheel torques `(τ1, τ2)`, N·m, realising pseudo-acceleration `u` at kinematics `kin`
    /// (η1 = body longitudinal velocity, η2 = body lateral velocity, θ̇ = yaw rate).
    #[inline(always)]
    pub fn torque(&self, u: [T; 2], kin: &Kinematics<T>) -> [T; 2] {
        let (s, c) = kin[2].sin_cos();
        let (eta1, eta2) = body_velocity(c, s, kin[3], kin[4]);
        let w = kin[5];
        let (rx, fy, mr) = self.res.forces(eta1, eta2, w);
        let w1 = self.m * u[0] - self.m * w * eta2 + rx;
        let w2 = self.m_yaw * u[1] + self.m * w * eta1 + fy - mr * self.inv_d0;
        [
            self.half_r * w1 - self.r_d0_2t * w2,
            self.half_r * w1 + self.r_d0_2t * w2,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::matrices::{tests::random_kin, torque_by_solve};
    use crate::model::SkidSteerPlant;
    use rand::{RngExt, SeedableRng};

    /// The folded torque map equals the LU solve of `(NᵀE) τ = NᵀMNu + NᵀMṄη + Nᵀc`, off the
    /// constraint too (the map is applied to noisy measurements).
    #[test]
    fn torque_map_is_the_solve_as_written() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(12);
        for p in [RobotParams::default(), RobotParams::atrv2_alternative()] {
            let map = TorqueMap::new(&p);
            for _ in 0..1000 {
                let x = random_kin(&mut rng);
                let u = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
                let folded = map.torque(u, &x);
                let solved = torque_by_solve(&p, u, &x).expect("NᵀE is regular");
                for k in 0..2 {
                    let tol = 1e-9 * (1.0 + solved[k].abs());
                    assert!(
                        (folded[k] - solved[k]).abs() < tol,
                        "{folded:?} vs {solved}"
                    );
                }
            }
        }
    }

    /// For random states on the constraint (q̇ = Nη) and zero friction, the full model driven by
    /// τ(u) has body longitudinal acceleration u1 exactly and Nᵀ M (q̈ − N u − Ṅ η) = 0.
    #[test]
    fn torque_map_realises_u_on_the_constraint() {
        let p = RobotParams {
            rolling_friction: 0.0,
            lateral_friction: 0.0,
            ..RobotParams::default()
        };
        let plant = SkidSteerPlant::new(&p);
        let map = TorqueMap::new(&p);
        let (m, i, d0) = (p.mass_kg, p.inertia_kgm2, p.d0_m);
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..1000 {
            let th: f64 = rng.random_range(-4.0..4.0);
            let (eta1, eta2): (f64, f64) =
                (rng.random_range(-2.0..2.0), rng.random_range(-0.5..0.5));
            let u = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
            let (s, c) = th.sin_cos();
            let omega = -eta2 / d0;
            let x = [
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                th,
                c * eta1 - s * eta2,
                s * eta1 + c * eta2,
                omega,
            ];
            let tau = map.torque(u, &x);
            let qdd = plant.acceleration(&x, &tau);
            // Body longitudinal acceleration: d/dt(cosθ Ẋ + sinθ Ẏ) = cosθ Ẍ + sinθ Ÿ + θ̇ ẏ.
            let ax = c * qdd[0] + s * qdd[1] + omega * eta2;
            assert!(
                (ax - u[0]).abs() < 1e-12 * (1.0 + u[0].abs()),
                "{ax} vs {}",
                u[0]
            );
            // r = q̈ − N u − Ṅ η, with Ṅ η = θ̇ (−s η1 − c η2, c η1 − s η2, 0).
            let nu = [c * u[0] - s * u[1], s * u[0] + c * u[1], -u[1] / d0];
            let ndot = [
                omega * (-s * eta1 - c * eta2),
                omega * (c * eta1 - s * eta2),
                0.0,
            ];
            let r = [
                qdd[0] - nu[0] - ndot[0],
                qdd[1] - nu[1] - ndot[1],
                qdd[2] - nu[2] - ndot[2],
            ];
            let mr = [m * r[0], m * r[1], i * r[2]];
            let nt = [c * mr[0] + s * mr[1], -s * mr[0] + c * mr[1] - mr[2] / d0];
            assert!(nt[0].abs() < 1e-9 && nt[1].abs() < 1e-9, "Nᵀ M r = {nt:?}");
            // The residual is the missing constraint force, along Aᵀ = (−sinθ, cosθ, d0) after M.
            let along = [-s, c, d0];
            let lam = mr[1] * c - mr[0] * s; // projection coefficient on the first two components
            assert!((mr[0] - lam * along[0]).abs() < 1e-9 && (mr[1] - lam * along[1]).abs() < 1e-9);
            assert!((mr[2] - lam * along[2]).abs() < 1e-9);
        }
    }
}
