//! `[sensitivity]`: Saltelli's design for Sobol' indices, laid out as ordinary replicates.
//!
//! The factors are the experiment's random axes (in the plan's axis order) and, unless
//! `noise = false`, the measurement noise as one grouped factor (its seed). With N base rows
//! (`base_samples`, a power of two) and F factors, each grid point and controller gets
//! N (F + 2) runs: replicate r is row j = r mod N of matrix m = ⌊r / N⌋, where m = 0 is A,
//! m = 1 is B and m = 2 + i is AB⁽ⁱ⁾ (A with factor i taken from B). A and B are the first and
//! last d dimensions of one 2d-dimensional scrambled Sobol' sequence (d random axes), so
//! A_j and B_j are independent points; the noise of A_j and B_j comes from two seeds, and
//! AB⁽ⁱ⁾_j takes A_j's unless i is the noise factor. Rows record their matrix (`sa_matrix`:
//! `A`, `B` or `AB:<factor>`) and base row (`sa_base`).
//!
//! Without the noise factor every run gets its own noise seed: the noise then acts as
//! measurement error on the output, which the indices do not attribute (it lowers the
//! first-order indices and widens their intervals).

use crate::design::sobol::Sobol;
use serde::Deserialize;
use std::sync::Arc;

/// The `[sensitivity]` table of an experiment file.
#[derive(Clone, Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a [sensitivity] table, e.g. base_samples = 256"
)]
pub struct SensitivityFile {
    /// N: base rows of the Saltelli design (a power of two, 2 to 2²⁰).
    pub base_samples: u64,
    /// Whether the measurement noise (its seed) is a factor. Default true.
    pub noise: Option<bool>,
}

/// The factor name of the measurement noise.
pub const NOISE_FACTOR: &str = "noise";

/// A resolved Saltelli design.
#[derive(Clone, Debug, PartialEq)]
pub struct Saltelli {
    /// N.
    pub base_samples: u64,
    /// Factor names: the random axes' columns, then `noise` if it is a factor.
    pub factors: Vec<String>,
    /// Random axes (the first `axes` factors).
    pub axes: usize,
    /// Whether the noise is the last factor.
    pub noise: bool,
    /// The 2d-dimensional scrambled sequence (`None` without random axes).
    sobol: Option<Arc<Sobol>>,
}

impl Saltelli {
    /// The design for `axes` (random axis column names) under `master_seed`.
    pub fn new(
        raw: &SensitivityFile,
        axes: Vec<String>,
        master_seed: u64,
    ) -> Result<Saltelli, crate::param::ParamError> {
        let n = raw.base_samples;
        if !(2..=1 << 20).contains(&n) || !n.is_power_of_two() {
            return Err(crate::param::ParamError::new(
                "sensitivity.base_samples",
                format!("needs a power of two from 2 to 2^20 (Sobol' points are balanced in blocks of 2^m), got {n}"),
            ));
        }
        let noise = raw.noise.unwrap_or(true);
        let d = axes.len();
        let mut factors = axes;
        if noise {
            factors.push(NOISE_FACTOR.to_string());
        }
        if factors.is_empty() {
            return Err(crate::param::ParamError::new(
                "sensitivity",
                "has no factor: give the experiment random axes (e.g. mass_error = { uniform = [-0.2, 0.2] }) or keep noise = true",
            ));
        }
        let sobol = if d == 0 {
            None
        } else {
            let key = crate::seeds::splitmix64(master_seed ^ 0x7361_6c74_656c_6c69); // "saltelli"
            Some(Arc::new(Sobol::new(2 * d, Some(key)).map_err(|e| {
                crate::param::ParamError::new(
                    "axes",
                    format!("{e} ([sensitivity] takes two dimensions per random axis)"),
                )
            })?))
        };
        Ok(Saltelli {
            base_samples: n,
            factors,
            axes: d,
            noise,
            sobol,
        })
    }

    /// Matrices: A, B and one AB per factor.
    pub fn matrices(&self) -> u64 {
        self.factors.len() as u64 + 2
    }

    /// Runs per grid point and controller: N (F + 2).
    pub fn replicates(&self) -> u64 {
        self.base_samples * self.matrices()
    }

    /// (matrix, base row) of replicate `r`.
    pub fn cell(&self, replicate: u64) -> (u64, u64) {
        (replicate / self.base_samples, replicate % self.base_samples)
    }

    /// How rows name matrix `m`: `A`, `B`, `AB:<factor>`.
    pub fn matrix_name(&self, m: u64) -> String {
        match m {
            0 => "A".into(),
            1 => "B".into(),
            _ => format!("AB:{}", self.factors[(m - 2) as usize]),
        }
    }

    /// Whether factor `i` of matrix `m` comes from B.
    pub fn from_b(&self, m: u64, i: usize) -> bool {
        m == 1 || m == 2 + i as u64
    }

    /// The unit coordinate of random axis `k` in row `j` of matrix `m`.
    pub fn unit(&self, m: u64, j: u64, k: usize) -> f64 {
        let s = self.sobol.as_ref().expect("random axes have a sequence");
        let dim = if self.from_b(m, k) { self.axes + k } else { k };
        s.point_open(j, dim)
    }

    /// Whether row `j` of matrix `m` takes B's noise seed (only where the noise is a factor).
    pub fn noise_from_b(&self, m: u64) -> bool {
        self.noise && self.from_b(m, self.axes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(n: u64, axes: &[&str], noise: bool) -> Result<Saltelli, crate::param::ParamError> {
        Saltelli::new(
            &SensitivityFile {
                base_samples: n,
                noise: Some(noise),
            },
            axes.iter().map(|s| s.to_string()).collect(),
            9,
        )
    }

    /// AB⁽ⁱ⁾ is A but for factor i, which is B's: the defining property of the design.
    #[test]
    fn each_ab_matrix_is_a_with_one_column_of_b() {
        let s = design(8, &["mass_error", "d0_m"], true).unwrap();
        assert_eq!(s.matrices(), 5);
        assert_eq!(s.replicates(), 40);
        assert_eq!(s.cell(17), (2, 1));
        assert_eq!(s.matrix_name(4), "AB:noise");
        for j in 0..8 {
            for i in 0..2 {
                for k in 0..2 {
                    let want = if i == k {
                        s.unit(1, j, k)
                    } else {
                        s.unit(0, j, k)
                    };
                    assert_eq!(s.unit(2 + i as u64, j, k), want);
                }
                assert!(!s.noise_from_b(2 + i as u64));
            }
            assert_ne!(s.unit(0, j, 0), s.unit(1, j, 0));
        }
        assert!(s.noise_from_b(1) && s.noise_from_b(4) && !s.noise_from_b(0));
    }

    #[test]
    fn bad_tables_name_the_key() {
        assert_eq!(
            design(100, &["a"], true).unwrap_err().param,
            "sensitivity.base_samples"
        );
        assert_eq!(design(8, &[], false).unwrap_err().param, "sensitivity");
        assert!(design(8, &[], true).is_ok());
    }
}
