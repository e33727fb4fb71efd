//! Sampling designs for an experiment's random axes: how the unit coordinate u ∈ (0, 1) behind
//! each random draw is chosen. Each axis maps u to its value through its quantile function.
//!
//! - `iid` (the default): each sample's draw comes from its own seeded stream, independent of
//!   every other (the rows of every sweep before designs existed, bit for bit).
//! - `lhs`: a Latin hypercube over the replicates of each grid point: with R replicates, axis
//!   k's unit interval is cut into R strata, replicate j takes stratum π_k(j) (a seeded
//!   permutation per axis, [`lhs::permute`]) and a uniform position inside it from its own
//!   stream. Every axis's R values cover its R strata once.
//! - `sobol`: replicate j takes point j of a scrambled Sobol' sequence ([`sobol::Sobol`]) whose
//!   dimension k is random axis k (in the plan's axis order). Balanced in blocks of 2^m
//!   points, so R must be a power of two (refused otherwise).
//!
//! Both designs are the same at every grid point (the measurement-noise seeds are not): grid
//! points are compared on common parameter draws. Each point is a pure function of the master
//! seed, the axis and the replicate, so threads, shards, resumes and Slurm give the same rows.

pub mod joe_kuo;
pub mod lhs;
pub mod sobol;

use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The design named in an experiment file (`design = "iid" | "lhs" | "sobol"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DesignKind {
    #[default]
    Iid,
    Lhs,
    Sobol,
}

impl DesignKind {
    /// The name an experiment file uses.
    pub fn name(self) -> &'static str {
        match self {
            DesignKind::Iid => "iid",
            DesignKind::Lhs => "lhs",
            DesignKind::Sobol => "sobol",
        }
    }
}

/// A resolved design: what a plan consults for each random draw.
#[derive(Clone, Debug, PartialEq)]
pub enum RandomDesign {
    Iid,
    Lhs {
        /// Strata per axis (the replicates).
        points: u64,
        /// Key of the strata permutations (from the master seed).
        key: u64,
    },
    Sobol(Arc<sobol::Sobol>),
}

/// Why a design cannot be built for a plan.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DesignError {
    #[error("`{0}` needs at least one random axis (an axis with `uniform`, `normal`, `log_uniform` or `choice`)")]
    NoRandomAxes(&'static str),
    #[error("a Sobol' design is balanced in blocks of 2^m points: `replicates` must be a power of two, got {got} (use {below} or {above})")]
    NotPowerOfTwo { got: u64, below: u64, above: u64 },
    #[error("a Sobol' design has at most 2^30 points per grid point, got {0} replicates")]
    TooManyPoints(u64),
    #[error(transparent)]
    Sobol(#[from] sobol::SobolError),
}

impl RandomDesign {
    /// The kind the experiment file named (`design = "…"`).
    pub fn kind(&self) -> DesignKind {
        match self {
            RandomDesign::Iid => DesignKind::Iid,
            RandomDesign::Lhs { .. } => DesignKind::Lhs,
            RandomDesign::Sobol(_) => DesignKind::Sobol,
        }
    }

    /// The design `kind` for `dims` random axes and `points` replicates under `master_seed`.
    pub fn new(
        kind: DesignKind,
        dims: usize,
        points: u64,
        master_seed: u64,
    ) -> Result<RandomDesign, DesignError> {
        if kind != DesignKind::Iid && dims == 0 {
            return Err(DesignError::NoRandomAxes(kind.name()));
        }
        let key = crate::seeds::splitmix64(master_seed ^ 0x6465_7369_676e); // "design"
        Ok(match kind {
            DesignKind::Iid => RandomDesign::Iid,
            DesignKind::Lhs => RandomDesign::Lhs { points, key },
            DesignKind::Sobol => {
                if points > sobol::MAX_POINTS {
                    return Err(DesignError::TooManyPoints(points));
                }
                if !points.is_power_of_two() {
                    let above = points.next_power_of_two();
                    return Err(DesignError::NotPowerOfTwo {
                        got: points,
                        below: above / 2,
                        above,
                    });
                }
                RandomDesign::Sobol(Arc::new(sobol::Sobol::new(dims, Some(key))?))
            }
        })
    }

    /// The unit coordinate of replicate `j` on random axis `k` (whose stream id is
    /// `axis_stream`), or `None` for i.i.d. draws (the caller draws from `rng` as before).
    /// `rng` is the sample's own stream for the axis: a Latin hypercube takes its position in
    /// the stratum from it.
    pub fn unit(
        &self,
        j: u64,
        k: usize,
        axis_stream: u64,
        rng: &mut rand::rngs::ChaCha8Rng,
    ) -> Option<f64> {
        use rand::RngExt;
        match self {
            RandomDesign::Iid => None,
            RandomDesign::Lhs { points, key } => {
                let stratum = lhs::permute(
                    j % points,
                    *points,
                    key ^ crate::seeds::splitmix64(axis_stream),
                );
                let within: f64 = rng.random();
                // In (0, 1): a quantile function never sees 0.
                Some(((stratum as f64 + within) / *points as f64).max(f64::MIN_POSITIVE))
            }
            RandomDesign::Sobol(s) => Some(s.point_open(j, k)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Every axis of a Latin hypercube covers each of its R strata exactly once.
    #[test]
    fn a_latin_hypercube_fills_every_stratum_once() {
        let r = 50u64;
        let d = RandomDesign::new(DesignKind::Lhs, 3, r, 9).unwrap();
        for k in 0..3 {
            let mut hit = vec![false; r as usize];
            for j in 0..r {
                let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(j);
                let u = d.unit(j, k, 12 + k as u64, &mut rng).unwrap();
                assert!(u > 0.0 && u < 1.0);
                let s = (u * r as f64) as usize;
                assert!(!hit[s], "axis {k}: stratum {s} twice");
                hit[s] = true;
            }
        }
    }

    #[test]
    fn sobol_needs_a_power_of_two_and_random_axes() {
        assert_eq!(
            RandomDesign::new(DesignKind::Sobol, 2, 100, 1).unwrap_err(),
            DesignError::NotPowerOfTwo {
                got: 100,
                below: 64,
                above: 128
            }
        );
        assert_eq!(
            RandomDesign::new(DesignKind::Lhs, 0, 8, 1).unwrap_err(),
            DesignError::NoRandomAxes("lhs")
        );
        assert!(RandomDesign::new(DesignKind::Iid, 0, 100, 1).is_ok());
    }
}
