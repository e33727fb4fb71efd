//! Rare-event estimation: how small a small failure probability is.
//!
//! Plain Monte Carlo needs about `(1 − p)/(p δ²)` runs for a coefficient of variation δ: 10⁸
//! runs for p = 10⁻⁶ at δ = 0.1. Subset simulation (Au & Beck 2001) writes p as a product of
//! conditional probabilities of nested events `g ≤ b₁ ⊃ g ≤ b₂ ⊃ … ⊃ g ≤ 0`, each about p₀,
//! and estimates each from a level of N samples, the later levels drawn by Markov chains that
//! stay in the previous event, so the runs grow with `log p`, not `1/p`.
//!
//! [`subset::Subset`] is the algorithm as a state machine (argmin's shape: the caller owns the
//! loop, I/O and parallelism, the algorithm only says which points to evaluate next and learns
//! their `g`). It works in standard normal space: the caller maps a point to its inputs (a random
//! axis through its distribution's quantile of Φ(z), the measurement noise as the normals
//! themselves) and returns the margin `g` (positive when safe).

pub mod cmaes;
pub mod estimate;
pub mod json;
mod stop;
pub mod subset;
pub mod worst_case;

pub use estimate::{genealogy_cov, genealogy_interval, level_cov, GenealogyCov, LevelCov};
pub use stop::{StopReason, UnknownStopReason};
pub use subset::{Point, Subset, SubsetError, SubsetEstimate, SubsetLevel, SubsetSettings};
pub use worst_case::{
    Candidate, SearchMethod, WorstCase, WorstCaseError, WorstCaseResult, WorstCaseSettings,
};
