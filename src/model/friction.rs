//! The sign function of the friction forces: the paper's discontinuous Coulomb law, or a smooth
//! `tanh(v/ε)` regularisation for smooth-ODE checks and studies (never the silent default).

use crate::numeric::Real;
use crate::text::Num;
use serde::{Deserialize, Serialize};

/// Which `sgn` the friction forces use (MODEL.md §1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "law")]
pub enum FrictionLaw {
    /// `sgn(v)` with `sgn(0) = 0`: the paper's model. Default.
    #[default]
    Coulomb,
    /// `tanh(v / epsilon_mps)`; `epsilon_mps > 0` is the velocity scale of the transition, m/s.
    Smooth { epsilon_mps: f64 },
}

impl FrictionLaw {
    /// The law's `sgn(v)` (lane-wise; NaN gives 0 under Coulomb, NaN under the smooth law).
    #[inline(always)]
    pub fn sgn<T: Real>(self, v: T) -> T {
        match self {
            FrictionLaw::Coulomb => v.sign(),
            FrictionLaw::Smooth { epsilon_mps } => (v / epsilon_mps).tanh(),
        }
    }

    /// Parse `coulomb` or `smooth:<ε>` (the CLI's and experiment files' spelling).
    pub fn parse(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("coulomb") {
            return Ok(FrictionLaw::Coulomb);
        }
        if let Some(eps) = s.strip_prefix("smooth:") {
            let e: f64 = eps.trim().parse().map_err(|_| {
                format!("'{eps}' is not a number; use smooth:<epsilon in m/s>, e.g. smooth:0.01")
            })?;
            if !(e.is_finite() && e > 0.0) {
                return Err(format!(
                    "epsilon must be a positive finite number of m/s, got {}",
                    Num(e)
                ));
            }
            return Ok(FrictionLaw::Smooth { epsilon_mps: e });
        }
        Err(format!(
            "unknown friction law '{s}'; allowed: coulomb, smooth:<epsilon_mps>"
        ))
    }

    /// The spelling [`FrictionLaw::parse`] accepts.
    pub fn label(self) -> String {
        match self {
            FrictionLaw::Coulomb => "coulomb".into(),
            FrictionLaw::Smooth { epsilon_mps } => format!("smooth:{epsilon_mps}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coulomb_sign_is_zero_at_zero() {
        let c = FrictionLaw::Coulomb;
        assert_eq!(c.sgn(0.0), 0.0);
        assert_eq!(c.sgn(1e-300), 1.0);
        assert_eq!(c.sgn(-2.0), -1.0);
        let l = c.sgn(crate::numeric::Lanes([2.0, 0.0, -3.0, -0.0]));
        assert_eq!(l.0, [1.0, 0.0, -1.0, 0.0]);
        // +0 for both zeros and for NaN, bit for bit (what the selects it replaced gave).
        for v in [0.0, -0.0, f64::NAN] {
            assert_eq!(c.sgn(v).to_bits(), 0.0f64.to_bits());
        }
    }

    #[test]
    fn smooth_law_approaches_coulomb() {
        let s = FrictionLaw::Smooth { epsilon_mps: 1e-3 };
        assert!((s.sgn(0.05f64) - 1.0).abs() < 1e-12);
        assert!((s.sgn(-0.05f64) + 1.0).abs() < 1e-12);
        assert_eq!(s.sgn(0.0f64), 0.0);
        assert!((s.sgn(1e-3f64) - 1f64.tanh()).abs() < 1e-15);
    }

    #[test]
    fn parse_round_trips_and_rejects() {
        assert_eq!(FrictionLaw::parse("coulomb").unwrap(), FrictionLaw::Coulomb);
        let s = FrictionLaw::parse("smooth:0.02").unwrap();
        assert_eq!(FrictionLaw::parse(&s.label()).unwrap(), s);
        assert!(FrictionLaw::parse("smooth:-1").is_err());
        assert!(FrictionLaw::parse("viscous").is_err());
    }
}
