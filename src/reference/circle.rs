//! Circle reference: `ξr = c + ρ (cos ωt, sin ωt)`. Default (MODEL.md §5): centre (5, 5) m,
//! radius 5 m, rate 0.2 rad/s.

use super::{RefSample, Reference};
use crate::numeric::sincos::sin_cos;
use serde::{Deserialize, Serialize};

/// A circle traversed at constant angular rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a circle table with center_m = [x, y], radius_m, rate_radps"
)]
pub struct Circle {
    /// Centre, m. Default (5, 5).
    pub center_m: [f64; 2],
    /// Radius ρ, m. Default 5.
    pub radius_m: f64,
    /// Angular rate ω, rad/s (positive = counter-clockwise). Default 0.2.
    pub rate_radps: f64,
}

impl Default for Circle {
    fn default() -> Self {
        Circle {
            center_m: [5.0, 5.0],
            radius_m: 5.0,
            rate_radps: 0.2,
        }
    }
}

impl Reference for Circle {
    #[inline(always)]
    fn sample(&self, t: f64) -> RefSample {
        let w = self.rate_radps;
        let (s, c) = sin_cos(w * t);
        let r = self.radius_m;
        RefSample {
            p: [self.center_m[0] + r * c, self.center_m[1] + r * s],
            v: [-r * w * s, r * w * c],
            a: [-r * w * w * c, -r * w * w * s],
            j: [r * w * w * w * s, -r * w * w * w * c],
        }
    }
    #[inline(always)]
    fn position(&self, t: f64) -> [f64; 2] {
        let (s, c) = sin_cos(self.rate_radps * t);
        [
            self.center_m[0] + self.radius_m * c,
            self.center_m[1] + self.radius_m * s,
        ]
    }
}
