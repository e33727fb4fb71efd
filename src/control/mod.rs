//! Tracking controllers designed on the reduced model (MODEL.md §4, §6, §7), and the torque map
//! they share.

pub mod dfl;
pub mod gains;
pub mod lyapunov;
pub mod torque_map;

pub use dfl::Dfl;
pub use gains::{DflGains, LyapunovGains};
pub use lyapunov::Lyapunov;
pub use torque_map::TorqueMap;

use crate::model::Kinematics;
use crate::numeric::Real;
use crate::reference::RefSample;
use serde::{Deserialize, Serialize};

/// Which control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's Lyapunov/backstepping law.
    Lyapunov,
    /// Caracciolo et al.'s dynamic feedback linearization.
    Dfl,
}

impl ControllerKind {
    /// Name as used on the command line and in output.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Lyapunov => "lyapunov",
            ControllerKind::Dfl => "dfl",
        }
    }

    /// Parse `lyapunov` or `dfl`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "lyapunov" => Ok(ControllerKind::Lyapunov),
            "dfl" => Ok(ControllerKind::Dfl),
            other => Err(format!(
                "unknown controller '{other}'; allowed: lyapunov, dfl"
            )),
        }
    }
}

/// A controller's full configuration: law, gains of both laws (only the chosen one is used), and
/// the DFL singularity guard.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which law.
    pub kind: ControllerKind,
    /// Lyapunov gains. Default: the paper's.
    #[serde(default)]
    pub lyapunov: LyapunovGains,
    /// DFL gains. Default: the paper's.
    #[serde(default)]
    pub dfl: DflGains,
    /// DFL guard: |η1| is clamped to at least this in the decoupling division, m/s. Default 1e-3.
    #[serde(default = "default_eta_min")]
    pub eta_min_mps: f64,
}

fn default_eta_min() -> f64 {
    1e-3
}

impl ControllerSpec {
    /// The law with the paper's gains.
    pub fn paper(kind: ControllerKind) -> Self {
        ControllerSpec {
            kind,
            lyapunov: LyapunovGains::default(),
            dfl: DflGains::default(),
            eta_min_mps: default_eta_min(),
        }
    }

    /// Validate the gains of the chosen law.
    pub fn validate(&self) -> Result<(), crate::ParamError> {
        match self.kind {
            ControllerKind::Lyapunov => self.lyapunov.validate(),
            ControllerKind::Dfl => {
                self.dfl.validate()?;
                if !(self.eta_min_mps > 0.0 && self.eta_min_mps.is_finite()) {
                    return Err(crate::ParamError::new(
                        "eta_min_mps",
                        format!("must be positive, got {}", self.eta_min_mps),
                    ));
                }
                Ok(())
            }
        }
    }

    /// A fresh controller (compensator state zero) with nominal constraint offset `d0_m`.
    pub fn build(&self, d0_m: f64) -> Controller {
        match self.kind {
            ControllerKind::Lyapunov => Controller::Lyapunov(Lyapunov::new(self.lyapunov, d0_m)),
            ControllerKind::Dfl => Controller::Dfl(Dfl::new(self.dfl, d0_m, self.eta_min_mps)),
        }
    }
}

/// A running controller (enum, so the loop has no dynamic dispatch). `T`: one run or a batch's
/// lanes, all with the same law.
#[derive(Clone, Copy, Debug)]
pub enum Controller<T = f64> {
    Lyapunov(Lyapunov<T>),
    Dfl(Dfl<T>),
}

impl<T: Real> Controller<T> {
    /// One lane per run; `None` unless all use the same law.
    pub fn gather(lanes: &[Controller]) -> Option<Self> {
        let mut lyap = Vec::new();
        let mut dfl = Vec::new();
        for c in lanes {
            match c {
                Controller::Lyapunov(l) => lyap.push(*l),
                Controller::Dfl(d) => dfl.push(*d),
            }
        }
        if lyap.len() == lanes.len() {
            Some(Controller::Lyapunov(Lyapunov::gather(&lyap)))
        } else if dfl.len() == lanes.len() {
            Some(Controller::Dfl(Dfl::gather(&dfl)))
        } else {
            None
        }
    }

    /// Pseudo-acceleration `u` for the next hold period of `hold_s` seconds.
    #[inline(always)]
    pub fn update(&mut self, kin: &Kinematics<T>, r: &RefSample<T>, hold_s: f64) -> [T; 2] {
        match self {
            Controller::Lyapunov(c) => c.update(kin, r),
            Controller::Dfl(c) => c.update(kin, r, hold_s),
        }
    }

    /// DFL singularity-guard hits so far of lane `i` (0 for Lyapunov).
    pub fn guard_hits(&self, i: usize) -> u64 {
        match self {
            Controller::Lyapunov(_) => 0,
            Controller::Dfl(c) => c.guard_hits_lane(i),
        }
    }
}
