//! Random streams. Every stream derives only from a 64-bit seed and a purpose, so adding an axis
//! or a noise source never reshuffles another's numbers, and nothing depends on threads, chunks
//! or shards.
//!
//! A run's seed is `run_seed(master_seed, run_id)`; its streams are ChaCha8 keyed by that seed
//! (via `seed_from_u64`) with the purpose as the ChaCha stream number.
//!
//! ChaCha8 comes from rand's `chacha` feature rather than the rand_chacha crate the design
//! card names: the two give the same stream for the same seed and stream number (tested
//! against rand_chacha, a dev-dependency only), and the feature builds one crate fewer.

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

/// What a stream is used for (its ChaCha stream id).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Measurement noise of the sampled loop.
    MeasurementNoise = 1,
    /// Sampling of random experiment axes.
    AxisSampling = 2,
    /// Scrambles and permutations of a sampling design (Sobol', Latin hypercube).
    Design = 3,
    /// Bootstrap resampling of an estimator's rows (sensitivity intervals).
    Bootstrap = 4,
    /// Subset simulation's cells (the seeds their normals derive from).
    RareEvent = 5,
    /// Worst-case searches' uniform points and restart means.
    WorstCase = 6,
}

/// The stream for `purpose` under `seed`.
pub fn stream(seed: u64, purpose: Purpose) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(purpose as u64);
    r
}

/// A run's seed from the master seed and its run id: SplitMix64 finalisation of the pair, so
/// neighbouring ids give unrelated seeds.
pub fn run_seed(master_seed: u64, run_id: u64) -> u64 {
    splitmix64(master_seed ^ splitmix64(run_id.wrapping_add(0x9E37_79B9_7F4A_7C15)))
}

/// SplitMix64's output function (Steele, Lea, Flood 2014).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_by_purpose_and_seed_and_repeat() {
        let a: u64 = stream(1, Purpose::MeasurementNoise).random();
        let b: u64 = stream(1, Purpose::AxisSampling).random();
        let c: u64 = stream(2, Purpose::MeasurementNoise).random();
        let a2: u64 = stream(1, Purpose::MeasurementNoise).random();
        assert_eq!(a, a2);
        assert_ne!(a, b);
        assert_ne!(a, c);
    }

    /// rand's ChaCha8 (the `chacha` feature) is rand_chacha's ChaCha8, stream for stream.
    #[test]
    fn rands_chacha8_is_rand_chachas_stream() {
        use rand::Rng;
        for seed in [0u64, 1, 42, u64::MAX] {
            for purpose in [Purpose::MeasurementNoise, Purpose::AxisSampling] {
                let mut ours = stream(seed, purpose);
                let mut theirs = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                theirs.set_stream(purpose as u64);
                for _ in 0..1000 {
                    assert_eq!(ours.next_u64(), theirs.next_u64());
                }
            }
        }
    }

    #[test]
    fn run_seeds_are_distinct_for_neighbouring_ids() {
        let s: std::collections::HashSet<u64> = (0..10_000).map(|i| run_seed(42, i)).collect();
        assert_eq!(s.len(), 10_000);
        assert_ne!(run_seed(42, 0), run_seed(43, 0));
    }
}
