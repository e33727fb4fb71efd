//! An anytime-valid confidence sequence for a failure rate, so that a sweep may look at a cell
//! after every round of runs and stop as soon as the answer is clear without inflating its error
//! rate (the groundwork of adaptive sweeps).
//!
//! Method: Robbins' beta-binomial mixture (H. Robbins, "Statistical methods related to the law of
//! the iterated logarithm", Ann. Math. Statist. 41, 1970; as a confidence sequence in S. R.
//! Howard, A. Ramdas, J. McAuliffe, J. Sekhon, "Time-uniform, nonparametric, nonasymptotic
//! confidence sequences", Ann. Statist. 49, 2021, §3). After `n` runs with `k` failures, the
//! mixture of likelihood ratios against a rate `p` under a Beta(a, b) prior,
//!
//! ```text
//! M_n(p) = B(a + k, b + n − k) / (B(a, b) · pᵏ (1 − p)ⁿ⁻ᵏ),
//! ```
//!
//! is a nonnegative martingale with mean 1 when the true rate is `p`, so by Ville's inequality
//! `P(∃ n: M_n(p) ≥ 1/α) ≤ α`. The confidence sequence is `Cₙ = {p : M_n(p) < 1/α}`, an interval
//! (`−ln M_n` is concave in `p`), and it covers the true rate at every `n` at once with
//! probability at least `1 − α`: looking after each round, and stopping when `Cₙ` lies wholly
//! below or above a threshold, decides wrongly with probability at most `α` however the looks
//! are scheduled. A fixed-n interval (Wilson) used the same way does not (tested below).

use crate::param::ParamError;
use crate::text::Num;

/// Whether a cell's failure rate is shown to lie below or above a threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// The whole interval lies below the threshold.
    Below,
    /// The whole interval lies above the threshold.
    Above,
    /// The interval still straddles it.
    Undecided,
}

/// The beta-binomial mixture confidence sequence at level `1 − α`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfidenceSequence {
    /// `ln(1/α)`.
    log_inv_alpha: f64,
    /// Prior Beta(a, b).
    a: f64,
    b: f64,
}

impl ConfidenceSequence {
    /// Level `confidence` (e.g. 0.95) with the uniform prior Beta(1, 1).
    pub fn new(confidence: f64) -> Result<Self, ParamError> {
        ConfidenceSequence::with_prior(confidence, 1.0, 1.0)
    }

    /// Level `confidence` with prior Beta(a, b): its mass near the rates that matter (the
    /// threshold) sharpens the sequence there; validity holds for any prior.
    pub fn with_prior(confidence: f64, a: f64, b: f64) -> Result<Self, ParamError> {
        if !(confidence > 0.0 && confidence < 1.0) {
            return Err(ParamError::new(
                "confidence",
                format!("must lie in (0, 1), got {}", Num(confidence)),
            ));
        }
        for (name, v) in [("a", a), ("b", b)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ParamError::new(
                    name,
                    format!("must be positive, got {}", Num(v)),
                ));
            }
        }
        Ok(ConfidenceSequence {
            log_inv_alpha: -(1.0 - confidence).ln(),
            a,
            b,
        })
    }

    /// `ln M_n(p)` after `k` failures in `n` runs, given `lr = ln B(a + k, b + n − k) − ln B(a, b)`
    /// (which does not depend on `p`).
    fn log_mixture(lr: f64, k: u64, n: u64, p: f64) -> f64 {
        let (k, n) = (k as f64, n as f64);
        let lp = if k > 0.0 { k * p.ln() } else { 0.0 };
        let lq = if n - k > 0.0 {
            (n - k) * (-p).ln_1p()
        } else {
            0.0
        };
        lr - lp - lq
    }

    /// `Cₙ = [lo, hi]` after `k` failures in `n` runs (`[0, 1]` before any run).
    pub fn interval(&self, k: u64, n: u64) -> (f64, f64) {
        assert!(k <= n, "{k} failures in {n} runs");
        if n == 0 {
            return (0.0, 1.0);
        }
        let lr = self.log_prior_ratio(k, n);
        let inside = |p: f64| Self::log_mixture(lr, k, n, p) < self.log_inv_alpha;
        let p_hat = k as f64 / n as f64;
        // M_n is smallest at p̂ (where the likelihood peaks), so p̂ is inside; bisect each side.
        let edge = |mut inner: f64, mut outer: f64| {
            if inside(outer) {
                return outer;
            }
            for _ in 0..60 {
                let mid = 0.5 * (inner + outer);
                if inside(mid) {
                    inner = mid;
                } else {
                    outer = mid;
                }
            }
            inner
        };
        (edge(p_hat, 0.0), edge(p_hat, 1.0))
    }

    /// `ln B(a + k, b + n − k) − ln B(a, b)`.
    fn log_prior_ratio(&self, k: u64, n: u64) -> f64 {
        let (k, n) = (k as f64, n as f64);
        ln_beta(self.a + k, self.b + n - k) - ln_beta(self.a, self.b)
    }

    /// Below, above, or not yet: where the interval lies against `threshold`. Since `Cₙ` is an
    /// interval around p̂, it lies wholly on p̂'s side exactly when it excludes the threshold,
    /// so this needs one evaluation of `M_n`, not the interval.
    pub fn decide(&self, k: u64, n: u64, threshold: f64) -> Decision {
        if n == 0 {
            return Decision::Undecided;
        }
        let m = Self::log_mixture(self.log_prior_ratio(k, n), k, n, threshold);
        let p_hat = k as f64 / n as f64;
        match (m >= self.log_inv_alpha, p_hat < threshold) {
            (false, _) => Decision::Undecided,
            (true, true) => Decision::Below,
            (true, false) => Decision::Above,
        }
    }
}

/// `ln B(x, y) = ln Γ(x) + ln Γ(y) − ln Γ(x + y)`.
fn ln_beta(x: f64, y: f64) -> f64 {
    ln_gamma(x) + ln_gamma(y) - ln_gamma(x + y)
}

/// `ln Γ(x)` for `x > 0`: Lanczos (g = 7, 9 terms; relative error below 1e-14), with
/// `Γ(x) = Γ(x + 1)/x` below 0.5.
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return ln_gamma(x + 1.0) - x.ln();
    }
    let x = x - 1.0;
    let mut s = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        s += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::wilson;
    use rand::SeedableRng;
    use rand_distr::{Binomial, Distribution};

    #[test]
    fn ln_gamma_matches_factorials() {
        let mut f = 0.0f64;
        for n in 1..200u64 {
            // ln Γ(n + 1) = ln n!
            f += (n as f64).ln();
            let g = ln_gamma(n as f64 + 1.0);
            assert!((g - f).abs() < 1e-12 * f.max(1.0), "n = {n}: {g} vs {f}");
        }
        // Γ(1/2) = √π.
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
    }

    /// The interval contains p̂, shrinks as runs accrue, and is wider than Wilson's fixed-n
    /// interval at the same level (the price of being valid at every look).
    #[test]
    fn intervals_contain_the_estimate_shrink_and_are_wider_than_wilsons() {
        let cs = ConfidenceSequence::new(0.95).unwrap();
        let mut last = 1.0;
        for n in [32u64, 128, 512, 2048, 8192] {
            let k = n / 20;
            let (lo, hi) = cs.interval(k, n);
            let p = k as f64 / n as f64;
            assert!(lo < p && p < hi, "{lo} {p} {hi}");
            assert!(hi - lo < last);
            last = hi - lo;
            let (wl, wh) = wilson(k, n, 1.959964);
            assert!(
                lo <= wl && hi >= wh,
                "n = {n}: CS [{lo}, {hi}] vs Wilson [{wl}, {wh}]"
            );
        }
        assert_eq!(cs.interval(0, 0), (0.0, 1.0));
        assert_eq!(cs.decide(0, 2048, 0.05), Decision::Below);
        assert_eq!(cs.decide(1024, 2048, 0.05), Decision::Above);
        assert_eq!(cs.decide(3, 32, 0.05), Decision::Undecided);
        // The one-evaluation decision agrees with the interval's.
        for (k, n) in [
            (0, 64),
            (3, 256),
            (40, 512),
            (100, 1024),
            (60, 1024),
            (2, 32),
        ] {
            let (lo, hi) = cs.interval(k, n);
            let want = if hi < 0.05 {
                Decision::Below
            } else if lo > 0.05 {
                Decision::Above
            } else {
                Decision::Undecided
            };
            assert_eq!(cs.decide(k, n, 0.05), want, "{k}/{n}: [{lo}, {hi}]");
        }
        assert_eq!(
            ConfidenceSequence::new(1.0).unwrap_err().param,
            "confidence"
        );
    }

    /// Rounds of 32 runs up to 4096 (128 looks), stopping at the first decision. Returns the
    /// rate of wrong decisions over `streams` streams at true rate `p` (any decision is wrong at
    /// `p = threshold`).
    fn wrong_rate(
        p: f64,
        threshold: f64,
        streams: u64,
        decide: &dyn Fn(u64, u64) -> Decision,
    ) -> f64 {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64((p * 1e6) as u64);
        let round = Binomial::new(32, p).unwrap();
        let mut wrong = 0u64;
        for _ in 0..streams {
            let (mut k, mut n) = (0u64, 0u64);
            while n < 4096 {
                k += round.sample(&mut rng);
                n += 32;
                match decide(k, n) {
                    Decision::Undecided => continue,
                    Decision::Below => wrong += (p >= threshold) as u64,
                    Decision::Above => wrong += (p <= threshold) as u64,
                }
                break;
            }
        }
        wrong as f64 / streams as f64
    }

    /// The coverage contract of adaptive cells: at the threshold, just below and just above it,
    /// over 10 000 streams each, wrong decisions are at most α = 5 % within three standard
    /// errors of a 5 % rate (0.65 points) …
    #[test]
    fn sequential_decisions_are_wrong_at_most_alpha_of_the_time() {
        let (threshold, streams) = (0.05, 10_000);
        let bound = 0.05 + 3.0 * (0.05 * 0.95 / streams as f64).sqrt();
        // The uniform prior, and the adaptive sweeps' default: Beta centred on the threshold
        // with a prior sample size of 10.
        for (a, b) in [(1.0, 1.0), (0.5, 9.5)] {
            let cs = ConfidenceSequence::with_prior(0.95, a, b).unwrap();
            for p in [0.04, 0.05, 0.06] {
                let r = wrong_rate(p, threshold, streams, &|k, n| cs.decide(k, n, threshold));
                println!("confidence sequence, Beta({a}, {b}), p = {p}: wrong decisions {r}");
                assert!(
                    r <= bound,
                    "Beta({a}, {b}), p = {p}: wrong decisions {r} > {bound}"
                );
            }
        }
    }

    /// … while the fixed-n Wilson interval, looked at after every round the same way, is wrong
    /// far more often at the threshold: the test above can fail.
    #[test]
    fn the_naive_wilson_rule_used_sequentially_exceeds_alpha() {
        let (threshold, streams) = (0.05, 10_000);
        let bound = 0.05 + 3.0 * (0.05 * 0.95 / streams as f64).sqrt();
        let naive = |k: u64, n: u64| {
            let (lo, hi) = wilson(k, n, 1.959964);
            if hi < threshold {
                Decision::Below
            } else if lo > threshold {
                Decision::Above
            } else {
                Decision::Undecided
            }
        };
        let r = wrong_rate(threshold, threshold, streams, &naive);
        println!("naive Wilson, p = {threshold}: wrong decisions {r}");
        assert!(r > bound, "naive Wilson: wrong decisions {r} ≤ {bound}");
    }
}

#[cfg(test)]
mod prior_tests {
    use super::*;

    /// Runs without a failure a cell needs before it is decided below `threshold`.
    fn runs_to_clear(cs: &ConfidenceSequence, threshold: f64) -> u64 {
        (1..100_000)
            .find(|&n| cs.decide(0, n, threshold) == Decision::Below)
            .unwrap()
    }

    /// The adaptive sweeps' default prior (mean at the threshold, prior sample size 10) clears
    /// a failure-free cell at 5 % in about half the runs of the uniform prior; the fixed-n
    /// Wilson bound needs 73 (3.84 · 19), which no anytime-valid sequence can beat by much.
    #[test]
    fn a_prior_at_the_threshold_clears_failure_free_cells_sooner() {
        let uniform = runs_to_clear(&ConfidenceSequence::new(0.95).unwrap(), 0.05);
        let tuned = runs_to_clear(
            &ConfidenceSequence::with_prior(0.95, 0.5, 9.5).unwrap(),
            0.05,
        );
        println!("runs to clear a failure-free cell at 5 %: uniform {uniform}, tuned {tuned}");
        assert_eq!((uniform, tuned), (158, 81));
    }
}
