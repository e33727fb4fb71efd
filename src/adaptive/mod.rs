//! Adaptive sweeps: a grid run in rounds, each cell (grid point × controller) stopping as soon
//! as its failure rate is decided, and a boundary search that adds grid points only where the
//! answer changes.
//!
//! - [`settings`]: the `[adaptive]` section of an experiment file.
//! - [`planner`]: the pure planner (round `k`'s runs from the tallies of rounds `0..k`) and the
//!   boundary table.
//!
//! Decisions use the anytime-valid confidence sequence of
//! [`crate::summary::sequential::ConfidenceSequence`] (Robbins' beta-binomial mixture), so
//! looking after every round and stopping early keeps the error rate of each decision at most
//! `1 − confidence`. Running the rounds (local, resumable, or one Slurm job array per round) is
//! the runner's: [`crate::runner::adaptive`].

pub mod planner;
pub mod settings;

pub use planner::{
    Boundary, BoundaryKind, CellState, Design, RefinedAxis, RoundCell, RoundPlan, Tallies, Tally,
};
pub use settings::{AdaptiveFile, AdaptiveSettings, Refine, StopRule};

/// The replicates a fixed-n design needs to decide a cell whose failure rate is `p` against
/// `threshold` at `confidence`: the smallest `n` whose two-sided Wilson interval around `p`
/// excludes the threshold (`None` if `p` is the threshold, or beyond `limit`). Used to compare
/// a boundary search with the uniform grid that reaches the same resolution, giving the grid
/// the benefit of a fixed-n interval (narrower than an anytime-valid one).
pub fn fixed_n_to_decide(p: f64, threshold: f64, confidence: f64, limit: u64) -> Option<u64> {
    use crate::summary::stats::{normal_quantile, wilson_at};
    let z = normal_quantile(0.5 + confidence / 2.0);
    let excludes = |n: u64| {
        let (lo, hi) = wilson_at(p, n, z);
        threshold < lo || threshold > hi
    };
    if !excludes(limit) {
        return None;
    }
    // Exclusion is monotone in n for fixed p: bisect.
    let (mut lo, mut hi) = (0u64, limit);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if excludes(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}
