//! Lissajous (figure-eight) reference of the paper:
//! `ξr = (cx + Ax sin(ωx t), cy + Ay sin(ωy t))`, default `(5(1 + sin(√0.4 t)), 5(1 + sin(√0.4 t/2)))`.

use super::{RefSample, Reference};
use crate::numeric::sincos::sin_cos;
use serde::{Deserialize, Serialize};

/// A Lissajous curve with independent sine frequencies per axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a Lissajous table with center_m, amplitude_m, freq_radps (each [x, y])"
)]
pub struct Lissajous {
    /// Centre (cx, cy), m. Default (5, 5).
    pub center_m: [f64; 2],
    /// Amplitudes (Ax, Ay), m. Default (5, 5).
    pub amplitude_m: [f64; 2],
    /// Angular frequencies (ωx, ωy), rad/s. Default (√0.4, √0.4/2).
    pub freq_radps: [f64; 2],
}

impl Default for Lissajous {
    fn default() -> Self {
        let w = 0.4f64.sqrt();
        Lissajous {
            center_m: [5.0, 5.0],
            amplitude_m: [5.0, 5.0],
            freq_radps: [w, w / 2.0],
        }
    }
}

impl Reference for Lissajous {
    #[inline(always)]
    fn sample(&self, t: f64) -> RefSample {
        let mut out = RefSample::default();
        for i in 0..2 {
            let (w, a) = (self.freq_radps[i], self.amplitude_m[i]);
            let (s, c) = sin_cos(w * t);
            out.p[i] = self.center_m[i] + a * s;
            out.v[i] = a * w * c;
            out.a[i] = -a * w * w * s;
            out.j[i] = -a * w * w * w * c;
        }
        out
    }
    #[inline(always)]
    fn position(&self, t: f64) -> [f64; 2] {
        [
            self.center_m[0] + self.amplitude_m[0] * sin_cos(self.freq_radps[0] * t).0,
            self.center_m[1] + self.amplitude_m[1] * sin_cos(self.freq_radps[1] * t).0,
        ]
    }
}
