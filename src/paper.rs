//! The paper's comparison (§IV): four scenarios × both controllers.

use crate::model::RobotParams;
use crate::reference::ReferenceSpec;
use crate::sim::{ControllerSpec, RunConfig, PAPER_SIGMA};

/// One of the paper's scenarios.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    /// Short identifier, used in file names.
    pub id: &'static str,
    /// Human-readable description.
    pub title: &'static str,
    pub reference: &'static str,
    /// Multiplier of [`PAPER_SIGMA`].
    pub noise_scale: f64,
    pub hold_s: f64,
    pub delay_s: f64,
}

/// Circle; Lissajous; Lissajous + paper noise; Lissajous + noise + 10 ms delay + 10 ms hold.
pub const SCENARIOS: [Scenario; 4] = [
    Scenario {
        id: "circle",
        title: "circle",
        reference: "circle",
        noise_scale: 0.0,
        hold_s: 0.005,
        delay_s: 0.0,
    },
    Scenario {
        id: "lissajous",
        title: "Lissajous",
        reference: "lissajous",
        noise_scale: 0.0,
        hold_s: 0.005,
        delay_s: 0.0,
    },
    Scenario {
        id: "lissajous_noise",
        title: "Lissajous + noise",
        reference: "lissajous",
        noise_scale: 1.0,
        hold_s: 0.005,
        delay_s: 0.0,
    },
    Scenario {
        id: "lissajous_noise_delay_hold",
        title: "Lissajous + noise + 10 ms delay + 10 ms hold",
        reference: "lissajous",
        noise_scale: 1.0,
        hold_s: 0.01,
        delay_s: 0.01,
    },
];

impl Scenario {
    /// The run configuration for `controller` on robot `robot` (plant = nominal).
    pub fn config(&self, controller: &ControllerSpec, robot: RobotParams) -> RunConfig {
        let reference = ReferenceSpec::parse(self.reference).expect("built-in reference name");
        let mut c = RunConfig::paper(controller.clone(), reference);
        c.plant = robot;
        c.nominal = robot;
        c.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * self.noise_scale);
        c.sampling.hold_s = self.hold_s;
        c.sampling.delay_s = self.delay_s;
        c
    }
}
