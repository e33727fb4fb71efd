//! The paper's matrices in nalgebra, so the code reads like the equations (MODEL.md §1, §4):
//!
//! ```text
//! M q̈ + c(q, q̇) = E(q) τ,      M = diag(m, m, I),   E(q) = (1/r) [cosθ cosθ; sinθ sinθ; t −t]
//! q̇ = N(q) η,                  N(q) = [R(θ) ; (0, −1/d0)],   R(θ) = [cosθ −sinθ; sinθ cosθ]
//! τ = (NᵀE)⁻¹ (NᵀMN u + NᵀMṄη + Nᵀc)    (the torque map that makes η̇ = u)
//! ```
//!
//! [`rotation`] is generic over the lane type and serves the hot path. The rest are `f64` and
//! evaluated as written (an LU solve for the torque map): they are the reference the hand-folded
//! hot versions ([`super::SkidSteerPlant::acceleration`], and the control layer's torque map) are tested
//! against, because folding the constants is measurably faster (the figures are in
//! `cargo bench`: the torque map by LU solve against folded, per call).

use super::params::RobotParams;
use crate::numeric::Real;
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector2, Vector3};

/// `R(θ)` from `(cos θ, sin θ)`: body-frame vectors to inertial ones.
#[inline(always)]
pub fn rotation<T: Real>(cos_t: T, sin_t: T) -> Matrix2<T> {
    Matrix2::new(cos_t, -sin_t, sin_t, cos_t)
}

/// `R(θ) v`, exactly as nalgebra computes `rotation(c, s) * v` (`y_i = m_i0 v_0 + m_i1 v_1`),
/// written out: the hot loop's product must inline under every lane type, and nalgebra's
/// generic `gemv` stays an out-of-line call there (with AVX2 lanes, a call per operation).
/// The tests hold the two bit-equal.
#[inline(always)]
pub fn rotate<T: Real>(cos_t: T, sin_t: T, v: [T; 2]) -> [T; 2] {
    [cos_t * v[0] + (-sin_t) * v[1], sin_t * v[0] + cos_t * v[1]]
}

/// `Rᵀ(θ) v`, as nalgebra computes `rotation(c, s).transpose() * v` (see [`rotate`]).
#[inline(always)]
pub fn rotate_back<T: Real>(cos_t: T, sin_t: T, v: [T; 2]) -> [T; 2] {
    [cos_t * v[0] + sin_t * v[1], (-sin_t) * v[0] + cos_t * v[1]]
}

/// `M = diag(m, m, I)`.
pub fn inertia(p: &RobotParams) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(p.mass_kg, p.mass_kg, p.inertia_kgm2))
}

/// `E(q)`: wheel torques `(τ1, τ2)` to generalised forces (τ1 yaws positively).
pub fn input_matrix(p: &RobotParams, theta: f64) -> Matrix3x2<f64> {
    let (s, c) = theta.sin_cos();
    let (r, t) = (p.wheel_radius_m, p.t_m);
    Matrix3x2::new(c, c, s, s, t, -t) / r
}

/// `N(q)`: the basis of the constraint `ẏ + d0 θ̇ = 0`, `q̇ = N η` with `η = (ẋ, ẏ)` in the body
/// frame.
pub fn constraint_basis(theta: f64, d0_m: f64) -> Matrix3x2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3x2::new(c, -s, s, c, 0.0, -1.0 / d0_m)
}

/// `Ṅ(q, q̇)` at yaw rate `omega`.
pub fn constraint_basis_rate(theta: f64, omega: f64) -> Matrix3x2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3x2::new(-s, -c, c, -s, 0.0, 0.0) * omega
}

/// `c(q, q̇)`: the resistive generalised forces (rolling resistance, lateral friction and
/// their moment) at kinematics `kin`.
pub fn resistance(p: &RobotParams, kin: &[f64; 6]) -> Vector3<f64> {
    let (s, c) = kin[2].sin_cos();
    let body = rotation(c, s).transpose() * Vector2::new(kin[3], kin[4]);
    let (rx, fy, mr) = p.resistance().forces(body[0], body[1], kin[5]);
    let inertial = rotation(c, s) * Vector2::new(rx, fy);
    Vector3::new(inertial[0], inertial[1], mr)
}

/// `q̈ = M⁻¹ (E τ − c)` as written.
pub fn acceleration(p: &RobotParams, kin: &[f64; 6], tau: [f64; 2]) -> Vector3<f64> {
    let rhs = input_matrix(p, kin[2]) * Vector2::from(tau) - resistance(p, kin);
    inertia(p)
        .try_inverse()
        .expect("M is diagonal with positive entries")
        * rhs
}

/// The torque map as written: `τ = (NᵀE)⁻¹ (NᵀMN u + NᵀMṄη + Nᵀc)`, by an LU solve. `None` if
/// `NᵀE` is singular (it is not for `d0 ≠ 0`).
pub fn torque_by_solve(p: &RobotParams, u: [f64; 2], kin: &[f64; 6]) -> Option<Vector2<f64>> {
    let (s, c) = kin[2].sin_cos();
    let eta = rotation(c, s).transpose() * Vector2::new(kin[3], kin[4]);
    let n = constraint_basis(kin[2], p.d0_m);
    let n_dot = constraint_basis_rate(kin[2], kin[5]);
    let m = inertia(p);
    let nt = n.transpose();
    let rhs = nt * m * n * Vector2::from(u) + nt * m * n_dot * eta + nt * resistance(p, kin);
    (nt * input_matrix(p, kin[2])).lu().solve(&rhs)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::SkidSteerPlant;
    use crate::numeric::Lanes;
    use rand::{RngExt, SeedableRng};

    /// A random state, off the constraint (shared with the torque map's tests).
    pub(crate) fn random_kin(rng: &mut rand::rngs::ChaCha8Rng) -> [f64; 6] {
        std::array::from_fn(|k| match k {
            2 => rng.random_range(-4.0..4.0),
            5 => rng.random_range(-1.5..1.5),
            _ => rng.random_range(-3.0..3.0),
        })
    }

    /// The folded plant equals `M⁻¹(Eτ − c)` as written, to rounding.
    #[test]
    fn plant_acceleration_is_the_matrix_equation() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for p in [RobotParams::default(), RobotParams::atrv2_alternative()] {
            let plant = SkidSteerPlant::new(&p);
            for _ in 0..1000 {
                let x = random_kin(&mut rng);
                let tau = [
                    rng.random_range(-150.0..150.0),
                    rng.random_range(-150.0..150.0),
                ];
                let folded = plant.acceleration(&x, &tau);
                let written = acceleration(&p, &x, tau);
                for k in 0..3 {
                    let tol = 1e-12 * (1.0 + written[k].abs());
                    assert!(
                        (folded[k] - written[k]).abs() < tol,
                        "{k}: {folded:?} vs {written}"
                    );
                }
            }
        }
    }

    /// `R(θ)` over lanes is the scalar `R(θ)` lane by lane, bit for bit, and orthogonal.
    #[test]
    fn rotation_over_lanes_is_the_scalar_rotation() {
        let th = [0.3, -2.0, 1.0e-9, 3.1];
        let (s, c) = Lanes(th).sin_cos();
        let v = Vector2::new(Lanes([1.0, -2.0, 0.5, 7.0]), Lanes([0.25, 3.0, -1.0, 0.0]));
        let w = rotation(c, s).transpose() * v;
        for (l, &t) in th.iter().enumerate() {
            // The in-crate kernel, as the lanes use (not std's sin_cos).
            let (sl, cl) = Real::sin_cos(t);
            let scalar = rotation(cl, sl).transpose() * Vector2::new(v[0].lane(l), v[1].lane(l));
            assert_eq!(w[0].lane(l).to_bits(), scalar[0].to_bits());
            assert_eq!(w[1].lane(l).to_bits(), scalar[1].to_bits());
        }
        let r = rotation(0.6f64.cos(), 0.6f64.sin());
        assert!((r.transpose() * r - Matrix2::identity()).norm() < 1e-15);
    }

    /// The written-out products are nalgebra's, bit for bit (signed zeros, NaN and ∞ included).
    #[test]
    fn written_out_rotations_are_nalgebras_products() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(31);
        let special = [0.0, -0.0, 1.0, -1.0, f64::NAN, f64::INFINITY, 1e-310];
        let pick = |rng: &mut rand::rngs::ChaCha8Rng| {
            if rng.random_range(0..4) == 0 {
                special[rng.random_range(0..special.len())]
            } else {
                rng.random_range(-10.0..10.0)
            }
        };
        let bits = |v: [f64; 2]| v.map(f64::to_bits);
        for _ in 0..100_000 {
            let (c, s, v0, v1) = (
                pick(&mut rng),
                pick(&mut rng),
                pick(&mut rng),
                pick(&mut rng),
            );
            let fwd = rotation(c, s) * Vector2::new(v0, v1);
            let back = rotation(c, s).transpose() * Vector2::new(v0, v1);
            assert_eq!(bits(rotate(c, s, [v0, v1])), bits([fwd[0], fwd[1]]));
            assert_eq!(bits(rotate_back(c, s, [v0, v1])), bits([back[0], back[1]]));
        }
    }
}
