//! Adaptive sweeps: a grid run in rounds, each cell (grid point × controller) stopping as soon
//! as its failure rate is decided, and a boundary search that adds grid points only where the
//! answer changes.
//!
//! - [`settings`]: the `[adaptive]` section of an experiment file.
//! - [`planner`]: the pure planner (round `k`'s runs from the tallies of rounds `0..k`) and the
//!   boundary table.
//!
//! Decisions use the anytime-valid confidence sequence of
//! [`crate::stats::sequential::ConfidenceSequence`] (Robbins' beta-binomial mixture), so
//! looking after every round and stopping early keeps the error rate of each decision at most
//! `1 − confidence`. Running the rounds (local, resumable, or one Slurm job array per round) is
//! the runner's: [`crate::exec::adaptive`].

pub mod planner;
pub mod settings;

pub use planner::{
    Boundary, BoundaryKind, CellState, Design, RefinedAxis, RoundCell, RoundPlan, Tallies, Tally,
};
pub use settings::{AdaptiveFile, AdaptiveSettings, Refine, StopRule};

/// The replicates a fixed-n design needs to decide a cell whose failure rate is `p` against
/// `threshold` at `confidence`, with probability `power`: the smallest `n` at which the
/// two-sided Wilson interval of `Binomial(n, p)` failures excludes the threshold with at least
/// that probability (`None` if `p` is the threshold, or beyond `limit`). Used to compare a
/// boundary search with the uniform grid that reaches the same resolution: the grid holds the
/// search's bracket ends as neighbours and must decide them, and a fixed-n interval gives it
/// the benefit of being narrower than an anytime-valid one.
pub fn fixed_n_to_decide(
    p: f64,
    threshold: f64,
    confidence: f64,
    power: f64,
    limit: u64,
) -> Option<u64> {
    use crate::stats::{normal_quantile, wilson};
    let z = normal_quantile(0.5 + confidence / 2.0);
    // P(the interval excludes the threshold) at n: the binomial mass of the k that do.
    let decided = |n: u64| -> f64 {
        let (lp, lq) = (p.max(1e-300).ln(), (1.0 - p).max(1e-300).ln());
        let mut ln_c = 0.0; // ln C(n, k)
        let mut mass = 0.0;
        for k in 0..=n {
            if k > 0 {
                ln_c += ((n - k + 1) as f64).ln() - (k as f64).ln();
            }
            let (lo, hi) = wilson(k, n, z);
            if threshold < lo || threshold > hi {
                mass += (ln_c + k as f64 * lp + (n - k) as f64 * lq).exp();
            }
        }
        mass
    };
    if p == threshold || decided(limit) < power {
        return None;
    }
    // Bisect on n (the probability grows with n, up to the binomial's lattice wiggles).
    let (mut lo, mut hi) = (0u64, limit);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if decided(mid) >= power {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::fixed_n_to_decide;

    #[test]
    fn fixed_n_grows_near_the_threshold_and_with_power() {
        // A cell that never fails: n = 73 decides it at 5 % (Wilson: z²/(n + z²) < 0.05).
        assert_eq!(fixed_n_to_decide(0.0, 0.05, 0.95, 0.9, 1 << 20), Some(73));
        let far = fixed_n_to_decide(0.02, 0.05, 0.95, 0.9, 1 << 20).unwrap();
        let near = fixed_n_to_decide(0.035, 0.05, 0.95, 0.9, 1 << 20).unwrap();
        let coin = fixed_n_to_decide(0.035, 0.05, 0.95, 0.5, 1 << 20).unwrap();
        assert!(far < near && coin < near, "{far} {near} {coin}");
        // The normal approximation of the binomial test's sample size at 90 % power:
        // ((z₀.₉₇₅ √(p₀q₀) + z₀.₉ √(pq)) / (p₀ − p))² ≈ 1 886 at p = 3.5 %.
        assert!((1700..2100).contains(&near), "{near}");
        assert_eq!(fixed_n_to_decide(0.05, 0.05, 0.95, 0.9, 1 << 20), None);
    }
}
