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
//! γ = 0 for independent samples (level 0). The estimate's δ over all levels is taken as
//! √(Σ δ_ℓ²), which treats the levels' estimates as uncorrelated (Au & Beck's approximation;
//! they are positively correlated through the seeds, so it is a slight under-estimate, which
//! the repeated-run validation measures).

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
}
