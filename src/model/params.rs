//! The robot's physical parameters: one documented struct, used both for the simulated plant and
//! for a controller's nominal model (they are equal by default; a study may set them apart).

use super::friction::FrictionLaw;
use crate::numeric::{gather_lanes, Real};
use crate::text::Num;
use serde::{Deserialize, Serialize};

/// Physical parameters of the four-wheel skid-steering robot (MODEL.md §1).
///
/// Defaults are the paper's ATRV-2 values; the paper gives no `g`, friction coefficients or
/// actuator limit, so those defaults are MODEL.md's conventions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotParams {
    /// Mass `m`, kg. Default 116.
    pub mass_kg: f64,
    /// Yaw inertia about the body z axis `I`, kg·m². Default 20.
    pub inertia_kgm2: f64,
    /// Distance `a` from the centre of mass forward to the front axle, m. Default 0.37.
    pub a_m: f64,
    /// Distance `b` from the centre of mass back to the rear axle, m. Default 0.55.
    pub b_m: f64,
    /// Half track width `t`, m. Default 0.315.
    pub t_m: f64,
    /// Wheel radius `r`, m. Default 0.2.
    pub wheel_radius_m: f64,
    /// Longitudinal ICR offset `d0` of the operational constraint `ẏ + d0 θ̇ = 0`, and the
    /// control-point distance, m. Default 0.18. Only the controllers use it; for the plant it
    /// matters only when the reduced model is the plant.
    pub d0_m: f64,
    /// Gravitational acceleration `g`, m/s². Default 9.81.
    pub gravity_mps2: f64,
    /// Rolling-resistance coefficient `fr`, dimensionless. Default 0.05.
    pub rolling_friction: f64,
    /// Lateral friction coefficient `μ`, dimensionless. Default 0.5.
    pub lateral_friction: f64,
    /// The `sgn` used in the friction forces. Default Coulomb (the paper's discontinuous law).
    pub friction_law: FrictionLaw,
    /// Per-side actuator limit `τmax`, N·m: each τi is clipped to `[−τmax, τmax]` after the
    /// controller. `None` = unlimited. Default `Some(150)`. Used for the plant only.
    pub torque_limit_nm: Option<f64>,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self::atrv2()
    }
}

impl RobotParams {
    /// The paper's ATRV-2 with MODEL.md's default friction (fr = 0.05, μ = 0.5, τmax = 150 N·m).
    pub fn atrv2() -> Self {
        RobotParams {
            mass_kg: 116.0,
            inertia_kgm2: 20.0,
            a_m: 0.37,
            b_m: 0.55,
            t_m: 0.315,
            wheel_radius_m: 0.2,
            d0_m: 0.18,
            gravity_mps2: 9.81,
            rolling_friction: 0.05,
            lateral_friction: 0.5,
            friction_law: FrictionLaw::Coulomb,
            torque_limit_nm: Some(150.0),
        }
    }

    /// The alternative set used for this robot in public implementations of the Caracciolo
    /// scheme: fr = 0.12, μ = 0.88, τmax = 250 N·m (MODEL.md §1).
    pub fn atrv2_alternative() -> Self {
        RobotParams {
            rolling_friction: 0.12,
            lateral_friction: 0.88,
            torque_limit_nm: Some(250.0),
            ..Self::atrv2()
        }
    }

    /// Check every field; the error names the field and what is allowed.
    pub fn validate(&self) -> Result<(), crate::param::ParamError> {
        use crate::param::ParamError as E;
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(E::new(
                    name,
                    format!("must be a positive finite number, got {}", Num(v)),
                ))
            }
        };
        let nonneg = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(E::new(
                    name,
                    format!("must be a finite number ≥ 0, got {}", Num(v)),
                ))
            }
        };
        pos("mass_kg", self.mass_kg)?;
        pos("inertia_kgm2", self.inertia_kgm2)?;
        pos("a_m", self.a_m)?;
        pos("b_m", self.b_m)?;
        pos("t_m", self.t_m)?;
        pos("wheel_radius_m", self.wheel_radius_m)?;
        pos("d0_m", self.d0_m)?;
        nonneg("gravity_mps2", self.gravity_mps2)?;
        nonneg("rolling_friction", self.rolling_friction)?;
        nonneg("lateral_friction", self.lateral_friction)?;
        if let FrictionLaw::Smooth { epsilon_mps } = self.friction_law {
            pos("friction_law.epsilon_mps", epsilon_mps)?;
        }
        if let Some(l) = self.torque_limit_nm {
            pos("torque_limit_nm", l)?;
        }
        Ok(())
    }

    /// Friction constants precomputed once per run.
    pub fn resistance(&self) -> Resistance {
        let mg = self.mass_kg * self.gravity_mps2;
        let ab = self.a_m + self.b_m;
        Resistance {
            law: self.friction_law,
            t: self.t_m,
            a: self.a_m,
            b: self.b_m,
            rx_k: self.rolling_friction * mg / 2.0,
            fy_kb: self.lateral_friction * mg / ab * self.b_m,
            fy_ka: self.lateral_friction * mg / ab * self.a_m,
            mr_lat: self.lateral_friction * self.a_m * self.b_m * mg / ab,
            mr_roll: self.rolling_friction * self.t_m * mg / 2.0,
        }
    }
}

/// The resistive forces of MODEL.md §1 with their constants folded, so that evaluating them costs
/// four `sgn`s and a few multiply-adds. Shared by the plant and the controllers' torque map.
/// `T` is one run's `f64` or a batch's lanes (see [`Resistance::gather`]).
#[derive(Clone, Copy, Debug)]
pub struct Resistance<T = f64> {
    law: FrictionLaw,
    t: T,
    a: T,
    b: T,
    rx_k: T,
    fy_kb: T,
    fy_ka: T,
    mr_lat: T,
    mr_roll: T,
}

gather_lanes!(Resistance {
    lanes: [t, a, b, rx_k, fy_kb, fy_ka, mr_lat, mr_roll],
    shared: [law],
});

impl<T: Real> Resistance<T> {
    /// `(Rx, Fy, Mr)` from the body velocities `(ẋ, ẏ)` and yaw rate `θ̇`:
    ///
    /// `Rx = fr (mg/2)(sgn ẋ1 + sgn ẋ2)`, `Fy = μ (mg/(a+b))(b sgn ẏ1 + a sgn ẏ3)`,
    /// `Mr = μ (abmg/(a+b))(sgn ẏ1 − sgn ẏ3) + fr (tmg/2)(sgn ẋ2 − sgn ẋ1)`,
    /// with `ẋ1 = ẋ − tθ̇`, `ẋ2 = ẋ + tθ̇`, `ẏ1 = ẏ + aθ̇`, `ẏ3 = ẏ − bθ̇`.
    #[inline(always)]
    pub fn forces(&self, vx: T, vy: T, omega: T) -> (T, T, T) {
        let s1 = self.law.sgn(vx - self.t * omega);
        let s2 = self.law.sgn(vx + self.t * omega);
        let l1 = self.law.sgn(vy + self.a * omega);
        let l3 = self.law.sgn(vy - self.b * omega);
        let rx = self.rx_k * (s1 + s2);
        let fy = self.fy_kb * l1 + self.fy_ka * l3;
        let mr = self.mr_lat * (l1 - l3) + self.mr_roll * (s2 - s1);
        (rx, fy, mr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_atrv2() {
        let p = RobotParams::default();
        assert_eq!(
            (
                p.mass_kg,
                p.inertia_kgm2,
                p.a_m,
                p.b_m,
                p.t_m,
                p.wheel_radius_m,
                p.d0_m
            ),
            (116.0, 20.0, 0.37, 0.55, 0.315, 0.2, 0.18)
        );
        assert_eq!(p.torque_limit_nm, Some(150.0));
        assert!(p.validate().is_ok());
    }

    #[test]
    fn validation_names_the_field() {
        let p = RobotParams {
            inertia_kgm2: -1.0,
            ..RobotParams::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.param, "inertia_kgm2");
    }

    #[test]
    fn pure_forward_motion_has_rolling_resistance_only() {
        let p = RobotParams::default();
        let (rx, fy, mr) = p.resistance().forces(1.0, 0.0, 0.0);
        assert!((rx - 0.05 * 116.0 * 9.81).abs() < 1e-9);
        assert_eq!(fy, 0.0);
        assert_eq!(mr, 0.0);
    }

    #[test]
    fn resistance_matches_the_unfolded_formula() {
        let p = RobotParams::atrv2_alternative();
        let (vx, vy, w) = (0.3, -0.05, 0.4);
        let sg = |v: f64| v.signum();
        let mg = p.mass_kg * p.gravity_mps2;
        let (a, b, t) = (p.a_m, p.b_m, p.t_m);
        let rx = p.rolling_friction * mg / 2.0 * (sg(vx - t * w) + sg(vx + t * w));
        let fy = p.lateral_friction * mg / (a + b) * (b * sg(vy + a * w) + a * sg(vy - b * w));
        let mr = p.lateral_friction * a * b * mg / (a + b) * (sg(vy + a * w) - sg(vy - b * w))
            + p.rolling_friction * t * mg / 2.0 * (sg(vx + t * w) - sg(vx - t * w));
        let got = p.resistance().forces(vx, vy, w);
        assert!(
            (got.0 - rx).abs() < 1e-9 && (got.1 - fy).abs() < 1e-9 && (got.2 - mr).abs() < 1e-9
        );
    }
}
