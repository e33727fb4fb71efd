//! The coefficient of variation of subset simulation's estimate (Au & Beck 2001, §5).
//!
//! Level ℓ holds N = N_c·N_s samples: N_c chains of N_s states (level 0: N independent
//! samples). Its conditional probability is estimated by the mean of the indicators
//! `I(c, s) = [g(c, s) ≤ b]` of the next threshold b:
//!
//! ```text
//! P̂ = (1/N) Σ_c Σ_s I(c, s)
//! δ² = (1 − P̂)/(N P̂) · (1 + γ),     γ = 2 Σ_{k=1}^{N_s−1} (1 − k/N_s) ρ(k)
//! ρ(k) = R(k)/R(0),  R(k) = (1/(N_c (N_s − k))) Σ_c Σ_{s<N_s−k} I(c, s) I(c, s+k) − P̂²,
//! R(0) = P̂(1 − P̂)
//! ```
//!
//! γ = 0 for independent samples (level 0). Au & Beck take the estimate's δ over all levels as
//! √(Σ δ_ℓ²), which treats the levels' estimates as uncorrelated. They are not: a level's seeds
//! are the previous level's best states, so a line of descent that the chains cannot leave
//! carries its luck down every level. Where the chains mix slowly (the measurement noise's
//! 12 000 dimensions, ρ → 0.99) that under-estimates the spread several-fold.
//!
//! [`genealogy_cov`] estimates δ from the genealogy instead (the ancestral, "Eve", variance
//! estimator of sequential Monte Carlo: Chan & Lai 2013, Ann. Statist. 41; Lee & Whiteley 2018,
//! Biometrika 105; subset simulation is such a sampler, its selection keeping the best N_c and
//! its mutation the chains). Every sample descends from one level-0 point, its ancestor j.
//! With c_j the samples of the last level below its next threshold that descend from j, and
//! C = Σ c_j, the estimate is p̂ = (1/N) Σ_j Y_j with Y_j = Π_{ℓ<L} P̂_ℓ · c_j: a mean over
//! the N level-0 points of what each one's line contributes. The variance of such a mean,
//! estimated from its terms, gives
//!
//! ```text
//! δ̂² = (1/N²) Σ_j (Y_j/p̂ − 1)² = Σ_j (c_j/C)² − 1/N
//! ```
//!
//! the concentration of the failures over their ancestors. At level 0 it is the binomial
//! (1 − p̂)/(N p̂); with chains that mix perfectly it grows as Au & Beck's does (each level's
//! selection merges lines at rate about 1/N_c); with chains that do not move, the lines merge
//! fast and δ̂ grows with them, which is the spread the formula above leaves out. It is bounded
//! by √(1 − 1/N): an estimate resting on one line of descent reads δ̂ ≈ 1 whatever its true
//! spread, which is why the number of ancestors ([`GenealogyCov::ancestors`]) is reported
//! beside it.

/// One level's estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelCov {
    /// P̂: fraction of the level's samples below the next threshold.
    pub probability: f64,
    /// γ: the chains' correlation factor (0 for independent samples).
    pub gamma: f64,
    /// δ of P̂ (∞ when P̂ = 0).
    pub cov: f64,
}

/// δ of a level from its indicators, laid out `[s · chains + c]` (step-major: what the
/// algorithm produces, one step of every chain at a time). `chains = indicators.len()` means
/// independent samples (γ = 0).
pub fn level_cov(indicators: &[bool], chains: usize) -> LevelCov {
    let n = indicators.len();
    assert!(chains > 0 && n.is_multiple_of(chains), "whole chains");
    let steps = n / chains;
    let p = indicators.iter().filter(|i| **i).count() as f64 / n as f64;
    let mut gamma = 0.0;
    let r0 = p * (1.0 - p);
    if steps > 1 && r0 > 0.0 {
        for k in 1..steps {
            let mut sum = 0usize;
            for s in 0..steps - k {
                for c in 0..chains {
                    sum +=
                        (indicators[s * chains + c] && indicators[(s + k) * chains + c]) as usize;
                }
            }
            let r = sum as f64 / (chains * (steps - k)) as f64 - p * p;
            gamma += 2.0 * (1.0 - k as f64 / steps as f64) * (r / r0);
        }
    }
    let cov = if p > 0.0 {
        ((1.0 - p) / (n as f64 * p) * (1.0 + gamma)).max(0.0).sqrt()
    } else {
        f64::INFINITY
    };
    LevelCov {
        probability: p,
        gamma,
        cov,
    }
}

/// The genealogy's δ of p̂ (see the module doc) and the number of distinct ancestors it
/// rests on.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GenealogyCov {
    /// δ̂ = √(Σ_j (c_j/C)² − 1/N); ∞ when no sample is below the threshold.
    #[serde(with = "super::json::float")]
    pub cov: f64,
    /// Distinct level-0 ancestors of the samples below the threshold.
    pub ancestors: u64,
}

/// [`GenealogyCov`] of a level's `indicators` (below the next threshold), given each sample's
/// level-0 ancestor (`roots[i] < n`, else a panic: the caller's invariant) and `n` = N, the
/// level-0 sample count.
pub fn genealogy_cov(indicators: &[bool], roots: &[u64], n: usize) -> GenealogyCov {
    assert_eq!(indicators.len(), roots.len(), "one ancestor per sample");
    // Counted and summed in ancestor order: the same bits in every process.
    let mut counts = vec![0u64; n];
    for (_, &r) in indicators.iter().zip(roots).filter(|(i, _)| **i) {
        counts[r as usize] += 1;
    }
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return GenealogyCov {
            cov: f64::INFINITY,
            ancestors: 0,
        };
    }
    let c = total as f64;
    let concentration: f64 = counts.iter().map(|&k| (k as f64 / c).powi(2)).sum();
    GenealogyCov {
        cov: (concentration - 1.0 / n as f64).max(0.0).sqrt(),
        ancestors: counts.iter().filter(|&&k| k > 0).count() as u64,
    }
}

/// The interval of a subset estimate from its genealogy's δ at level `confidence`:
/// p̂·exp(±t δ), t Student's with k_eff − 1 degrees of freedom, where k_eff = 1/Σ_j (c_j/C)²
/// = 1/(δ² + 1/N) is the effective number of lines of descent the estimate rests on (Kish's
/// effective sample size, of its ancestors). δ is a variance estimated from those k_eff
/// lines, so it carries about k_eff − 1 degrees of freedom: with many (chains that mix)
/// t → z, the log-normal interval p̂·exp(±z δ) that stays positive; with a handful it widens,
/// as it must (on the Lyapunov law at twice the paper's noise, N = 3000, the mean of 20
/// repetitions was held by 18 of their t intervals, 13 of their z intervals, and 5 of Au &
/// Beck's). Below two effective lines the degrees of freedom stay
/// at 1 (t = 12.7 at 95 %): an interval that wide says that one run cannot tell its spread.
/// `None` when p̂ = 0 or δ is not finite.
pub fn genealogy_interval(
    p: f64,
    cov: f64,
    samples_per_level: u64,
    confidence: f64,
) -> Option<(f64, f64)> {
    let k_eff = 1.0 / (cov * cov + 1.0 / samples_per_level as f64);
    if !(p > 0.0 && cov.is_finite()) {
        return None;
    }
    let t = crate::stats::t_quantile(0.5 + confidence / 2.0, (k_eff - 1.0).max(1.0));
    Some((p * (-t * cov).exp(), p * (t * cov).exp()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent samples: the binomial δ, γ = 0.
    #[test]
    fn independent_samples_have_the_binomial_cov() {
        let ind: Vec<bool> = (0..1000).map(|i| i % 10 == 0).collect();
        let l = level_cov(&ind, 1000);
        assert_eq!(l.probability, 0.1);
        assert_eq!(l.gamma, 0.0);
        assert!((l.cov - (0.9f64 / 100.0).sqrt()).abs() < 1e-15);
    }

    /// Chains that never move (every state repeats its seed) are fully correlated: γ equals
    /// Σ 2(1 − k/N_s) = N_s − 1, so δ² is N_s times the independent one.
    #[test]
    fn frozen_chains_are_fully_correlated() {
        let (chains, steps) = (100, 10);
        let ind: Vec<bool> = (0..chains * steps).map(|j| (j % chains) < 10).collect();
        let l = level_cov(&ind, chains);
        assert_eq!(l.probability, 0.1);
        assert!((l.gamma - (steps as f64 - 1.0)).abs() < 1e-12, "{l:?}");
        let independent = level_cov(&ind, chains * steps).cov;
        assert!((l.cov / independent - (steps as f64).sqrt()).abs() < 1e-12);
    }

    /// Chains whose states alternate are anti-correlated at odd lags: γ < 0.
    #[test]
    fn alternating_chains_have_negative_gamma() {
        let (chains, steps) = (10, 10);
        let ind: Vec<bool> = (0..chains * steps).map(|j| (j / chains) % 2 == 0).collect();
        let l = level_cov(&ind, chains);
        assert!(l.gamma < 0.0, "{l:?}");
        assert!(level_cov(&[false; 100], 10).cov.is_infinite());
    }

    /// Level 0 (every sample its own ancestor): the genealogy's δ is the binomial one.
    #[test]
    fn genealogy_of_independent_samples_is_binomial() {
        let ind: Vec<bool> = (0..1000).map(|i| i % 10 == 0).collect();
        let roots: Vec<u64> = (0..1000).collect();
        let g = genealogy_cov(&ind, &roots, 1000);
        assert_eq!(g.ancestors, 100);
        assert!((g.cov - level_cov(&ind, 1000).cov).abs() < 1e-15, "{g:?}");
        assert!(genealogy_cov(&[false; 4], &[0, 1, 2, 3], 4)
            .cov
            .is_infinite());
    }

    /// Failures spread evenly over k ancestors: δ̂² = 1/k − 1/N, whatever the count per line;
    /// one line reads √(1 − 1/N).
    #[test]
    fn genealogy_cov_is_the_concentration_over_ancestors() {
        let n = 1000;
        for k in [1u64, 4, 25] {
            let roots: Vec<u64> = (0..500).map(|i| (i % k) * 7).collect();
            let g = genealogy_cov(&[true; 500], &roots, n);
            assert_eq!(g.ancestors, k);
            let want = (1.0 / k as f64 - 1.0 / n as f64).sqrt();
            assert!((g.cov - want).abs() < 1e-12, "k = {k}: {g:?}");
        }
    }
}
