//! Intervals for the difference of two failure rates: exact (Clopper–Pearson) intervals for
//! a binomial proportion, McNemar's exact conditional interval for paired runs, and Newcombe's
//! hybrid score interval for independent ones.

/// P(X ≤ k) for X ~ Bin(n, p), its terms built by the ratio of neighbours in log space
/// (no underflow for large n, O(k)).
fn binom_cdf(k: u64, n: u64, p: f64) -> f64 {
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return if k >= n { 1.0 } else { 0.0 };
    }
    let odds = (p / (1.0 - p)).ln();
    let mut ln_t = n as f64 * (1.0 - p).ln();
    let mut logs = Vec::with_capacity(k.min(n) as usize + 1);
    for j in 0..=k.min(n) {
        logs.push(ln_t);
        ln_t += ((n - j) as f64 / (j + 1) as f64).ln() + odds;
    }
    let m = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (m + logs.iter().map(|l| (l - m).exp()).sum::<f64>().ln())
        .min(0.0)
        .exp()
}

/// The p in (0, 1) where the decreasing function `f` crosses `target`, by bisection.
fn solve_decreasing(f: impl Fn(f64) -> f64, target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The exact (Clopper–Pearson) interval for a proportion, `k` of `n`, at `confidence`: the p
/// where P(X ≥ k) = α/2 and where P(X ≤ k) = α/2. `(NaN, NaN)` for n = 0.
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let a = (1.0 - confidence) / 2.0;
    let lo = if k == 0 {
        0.0
    } else {
        // P(X ≥ k) = 1 − P(X ≤ k − 1) increases in p.
        solve_decreasing(|p| binom_cdf(k - 1, n, p), 1.0 - a)
    };
    let hi = if k == n {
        1.0
    } else {
        solve_decreasing(|p| binom_cdf(k, n, p), a)
    };
    (lo, hi)
}

/// The difference p_B − p_A of paired failure rates over `n` pairs, with McNemar's exact
/// conditional interval: of the m = `a_only` + `b_only` discordant pairs (A failed and B did
/// not, or the reverse), `b_only` ~ Bin(m, π) given m, and p_B − p_A = (m/n)(2π − 1); the
/// Clopper–Pearson interval for π maps to one for the difference (conditional on m).
pub fn mcnemar_difference(a_only: u64, b_only: u64, n: u64, confidence: f64) -> (f64, f64, f64) {
    let m = a_only + b_only;
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let d = (b_only as f64 - a_only as f64) / n as f64;
    if m == 0 {
        return (0.0, 0.0, 0.0);
    }
    let (lo, hi) = clopper_pearson(b_only, m, confidence);
    let scale = m as f64 / n as f64;
    (d, scale * (2.0 * lo - 1.0), scale * (2.0 * hi - 1.0))
}

/// The difference p_B − p_A of independent failure rates, with Newcombe's hybrid score
/// interval (Newcombe 1998, method 10) built from each rate's Wilson interval at `z`.
pub fn newcombe_difference(ka: u64, na: u64, kb: u64, nb: u64, z: f64) -> (f64, f64, f64) {
    if na == 0 || nb == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let (pa, pb) = (ka as f64 / na as f64, kb as f64 / nb as f64);
    let (la, ua) = super::wilson(ka, na, z);
    let (lb, ub) = super::wilson(kb, nb, z);
    let d = pb - pa;
    let lo = d - ((pb - lb).powi(2) + (ua - pa).powi(2)).sqrt();
    let hi = d + ((ub - pb).powi(2) + (pa - la).powi(2)).sqrt();
    (d, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Clopper–Pearson limits are Beta quantiles: for k = 0 the upper limit has the closed form
    /// 1 − (α/2)^(1/n); for k = n the lower one (α/2)^(1/n); and the interval is exact (its
    /// tail probabilities are α/2 at its ends).
    #[test]
    fn clopper_pearson_is_exact() {
        let (lo, hi) = clopper_pearson(0, 20, 0.95);
        assert_eq!(lo, 0.0);
        assert!(
            (hi - (1.0 - 0.025f64.powf(1.0 / 20.0))).abs() < 1e-12,
            "{hi}"
        );
        let (lo, hi) = clopper_pearson(20, 20, 0.95);
        assert!((lo - 0.025f64.powf(1.0 / 20.0)).abs() < 1e-12 && hi == 1.0);
        let (lo, hi) = clopper_pearson(7, 50, 0.95);
        assert!((1.0 - binom_cdf(6, 50, lo) - 0.025).abs() < 1e-10);
        assert!((binom_cdf(7, 50, hi) - 0.025).abs() < 1e-10);
        // A large n stays finite (log-space sums).
        let (lo, hi) = clopper_pearson(5_000, 100_000, 0.95);
        assert!(lo < 0.05 && hi > 0.05 && hi - lo < 0.003, "{lo} {hi}");
    }

    /// McNemar: symmetric discordance gives a difference of 0 with a symmetric interval;
    /// no discordant pair gives exactly 0.
    #[test]
    fn mcnemar_is_symmetric_and_zero_without_discordance() {
        let (d, lo, hi) = mcnemar_difference(10, 10, 200, 0.95);
        assert_eq!(d, 0.0);
        assert!((lo + hi).abs() < 1e-12 && lo < 0.0);
        assert_eq!(mcnemar_difference(0, 0, 50, 0.95), (0.0, 0.0, 0.0));
        let (d, lo, hi) = mcnemar_difference(2, 30, 100, 0.95);
        assert!((d - 0.28).abs() < 1e-12 && lo > 0.0 && hi < 0.32);
    }

    /// Newcombe's interval contains the difference and lies in [−1, 1]; it is the known value
    /// of Newcombe (1998), Table II, example (a): 56/70 vs 48/80 → [0.0524, 0.3339].
    #[test]
    fn newcombe_matches_the_paper() {
        let (d, lo, hi) = newcombe_difference(48, 80, 56, 70, crate::stats::Z95);
        assert!((d - 0.2).abs() < 1e-12);
        assert!(
            (lo - 0.0524).abs() < 5e-5 && (hi - 0.3339).abs() < 5e-5,
            "{lo} {hi}"
        );
    }
}
