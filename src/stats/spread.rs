//! The spread of independent repetitions of one estimator (subset simulation's K estimates of
//! one cell): their mean with its t interval, and their coefficient of variation with the
//! χ² interval of the standard deviation.
//!
//! With K values of mean x̄ and standard deviation s (divisor K − 1), the CoV of one estimate
//! is s/x̄, and for normal values (K − 1)s²/σ² ~ χ²_{K−1}, so
//!
//! ```text
//! σ ∈ [ s √((K−1)/χ²_{K−1}(1 − α/2)),  s √((K−1)/χ²_{K−1}(α/2)) ]
//! ```
//!
//! divided by x̄ (whose own error, a factor 1 ± CoV/√K, is left out). Subset estimates are
//! skewed to the right, which makes the true interval of s wider than this one; the measured
//! coverage is in the tests.

/// The mean and CoV of K repetitions, each with its interval at the level asked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub mean: f64,
    pub mean_lo: f64,
    pub mean_hi: f64,
    pub cov: f64,
    pub cov_lo: f64,
    pub cov_hi: f64,
}

/// [`Spread`] of `values` at level `confidence`; `None` for fewer than 2 values or a mean of
/// 0.
pub fn spread(values: &[f64], confidence: f64) -> Option<Spread> {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let k = values.len();
    let (mean, mean_lo, mean_hi) = super::mean_interval_at(values, confidence);
    if k < 2 || mean == 0.0 || !mean.is_finite() {
        return None;
    }
    let dof = (k - 1) as f64;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / dof).sqrt();
    let chi = ChiSquared::new(dof).ok()?;
    let a = 1.0 - confidence;
    let cov = sd / mean;
    Some(Spread {
        mean,
        mean_lo,
        mean_hi,
        cov,
        cov_lo: cov * (dof / chi.inverse_cdf(1.0 - a / 2.0)).sqrt(),
        cov_hi: cov * (dof / chi.inverse_cdf(a / 2.0)).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Known values: 1, 2, 3 have mean 2, s = 1, CoV 0.5; the χ²₂ quantiles at 2.5 % and
    /// 97.5 % are 0.0506356 and 7.377759 (tables).
    #[test]
    fn known_values() {
        let s = spread(&[1.0, 2.0, 3.0], 0.95).unwrap();
        assert_eq!((s.mean, s.cov), (2.0, 0.5));
        assert!(
            (s.cov_lo - 0.5 * (2.0 / 7.377759f64).sqrt()).abs() < 1e-6,
            "{s:?}"
        );
        assert!(
            (s.cov_hi - 0.5 * (2.0 / 0.0506356f64).sqrt()).abs() < 1e-5,
            "{s:?}"
        );
        assert!(spread(&[1.0], 0.95).is_none());
        assert!(spread(&[0.0, 0.0], 0.95).is_none());
    }

    /// The CoV interval covers the true σ/μ at its level for normal values: over 4000 sets of
    /// K = 20 (μ = 1, σ = 0.2), 95 % within ±1 % (4.6 binomial standard errors of 0.34 %
    /// each, less the x̄ term's small effect), and 80 % at level 0.8.
    #[test]
    fn cov_interval_covers_at_its_level_for_normal_values() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let normal = Normal::new(1.0, 0.2).unwrap();
        for (level, tol) in [(0.95, 0.012), (0.8, 0.02)] {
            let hits = (0..4000)
                .filter(|_| {
                    let v: Vec<f64> = (0..20).map(|_| normal.sample(&mut rng)).collect();
                    let s = spread(&v, level).unwrap();
                    (s.cov_lo..=s.cov_hi).contains(&0.2)
                })
                .count() as f64
                / 4000.0;
            assert!((hits - level).abs() < tol, "level {level}: {hits}");
        }
    }
}
