//! First-order Sobol' indices from given data (no designed matrices): the correlation ratio
//! of each input with equal-frequency bins,
//!
//! ```text
//! Ŝ_i = Σ_j (n_j / N) (ȳ_j − ȳ)² / Var(y),
//! ```
//!
//! where the N rows are split by the rank of x_i into M bins of (nearly) equal count `n_j`
//! and `ȳ_j` is bin j's mean output (Plischke 2010; Plischke, Borgonovo and Smith 2013). It is
//! the estimator SALib's `delta.analyze` reports as `S1`, with the same bins: ranks 1…N,
//! bin j holding the ranks in (jN/M, (j+1)N/M], M = round(min(⌈N^(2/(7 + tanh((1500 − N)/500)))⌉, 48)).
//!
//! It needs no design, so any sweep with random axes gets a first look; but it is biased
//! upwards by about (M − 1)/(N − 1), the expected value for an input that has no effect (the
//! between-bin share of a sum of squares of pure noise), which [`null_level`] reports so that
//! a reader can tell an effect from the floor. Total-order indices cannot be had this way.

use rand::RngExt;

/// SALib's number of bins for N rows.
pub fn salib_bins(n: usize) -> usize {
    let nf = n as f64;
    let exp = 2.0 / (7.0 + ((1500.0 - nf) / 500.0).tanh());
    (nf.powf(exp).ceil().min(48.0)).round().max(1.0) as usize
}

/// The estimator's expected value for an input without effect, (M − 1)/(N − 1).
pub fn null_level(n: usize, bins: usize) -> f64 {
    if n < 2 {
        return f64::NAN;
    }
    (bins.saturating_sub(1)) as f64 / (n - 1) as f64
}

/// Ŝ of input `x` for output `y` with `bins` equal-frequency bins (0 for a constant output or
/// a constant input, NaN for fewer than two rows). Ties in `x` are broken by row order, as SALib's ordinal
/// ranks do.
pub fn first_order(x: &[f64], y: &[f64], bins: usize) -> f64 {
    let rows: Vec<usize> = (0..x.len()).collect();
    first_order_of(x, y, bins, &rows, &Ranked::of(x))
}

/// Each row's ordinal rank in `x` (ties by row order) and the rows in rank order: computed once
/// per input, so that a bootstrap resample is put in rank order by counting, in O(N), not by
/// sorting it again.
struct Ranked {
    rank: Vec<usize>,
}

impl Ranked {
    fn of(x: &[f64]) -> Ranked {
        let mut order: Vec<usize> = (0..x.len()).collect();
        order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
        let mut rank = vec![0; x.len()];
        for (k, &r) in order.iter().enumerate() {
            rank[r] = k;
        }
        Ranked { rank }
    }

    /// `rows` (repeats allowed) in rank order: a counting sort on the precomputed ranks (a row's
    /// copies stay together; rows never share a rank).
    fn order(&self, rows: &[usize]) -> Vec<usize> {
        let mut count = vec![0u32; self.rank.len()];
        for &r in rows {
            count[self.rank[r]] += 1;
        }
        let mut by_rank = vec![usize::MAX; self.rank.len()];
        for &r in rows {
            by_rank[self.rank[r]] = r;
        }
        let mut out = Vec::with_capacity(rows.len());
        for (k, &c) in count.iter().enumerate() {
            out.extend(std::iter::repeat_n(by_rank[k], c as usize));
        }
        out
    }
}

/// Ŝ over the rows `rows` of `x` and `y` (a bootstrap resample repeats some), `ranked` being
/// `x`'s ranks.
fn first_order_of(x: &[f64], y: &[f64], bins: usize, rows: &[usize], ranked: &Ranked) -> f64 {
    let n = rows.len();
    if n < 2 {
        return f64::NAN;
    }
    let mean = rows.iter().map(|&r| y[r]).sum::<f64>() / n as f64;
    let var = rows.iter().map(|&r| (y[r] - mean).powi(2)).sum::<f64>() / n as f64;
    let (lo, hi) = rows
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
            (a.min(y[r]), b.max(y[r]))
        });
    let (xlo, xhi) = rows
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
            (a.min(x[r]), b.max(x[r]))
        });
    // A constant output has nothing to explain: its index is undefined (NaN; SALib returns 0,
    // which would read as "no effect"). An input that took one value carries no
    // information: 0 (SALib's ordinal ranks would bin a constant input by row order instead).
    if lo == hi {
        return f64::NAN;
    }
    if xlo == xhi {
        return 0.0;
    }
    let order = ranked.order(rows);
    let mut between = 0.0;
    let mut start = 0usize;
    let step = n as f64 / bins as f64;
    for j in 0..bins {
        // Ranks r (1-based) with m_j < r ≤ m_{j+1}, the edges m_j = j·(N/M) computed as
        // numpy's linspace does (the last one exactly N), so that the bins are SALib's.
        let edge = if j + 1 == bins {
            n as f64
        } else {
            (j + 1) as f64 * step
        };
        let end = (edge.floor() as usize).clamp(start, n);
        let cnt = end - start;
        if cnt > 0 {
            let m = order[start..end].iter().map(|&r| y[r]).sum::<f64>() / cnt as f64;
            between += cnt as f64 / n as f64 * (m - mean).powi(2);
        }
        start = end;
    }
    between / var
}

/// Ŝ and its bootstrap interval at `confidence` over `resamples` resamples of the rows (NaN
/// bounds for none), drawn from `seed`: Ŝ ± z·sd, sd the resampled estimates' standard
/// deviation, as SALib's `S1_conf`. Not the percentile interval: resampling with replacement
/// repeats rows, which raises the between-bin share, so the resampled estimates sit above Ŝ
/// and a percentile interval can miss the estimate itself. The bounds are not clipped to
/// [0, 1].
pub fn with_interval(
    x: &[f64],
    y: &[f64],
    bins: usize,
    resamples: usize,
    confidence: f64,
    seed: u64,
) -> (f64, f64, f64) {
    let s = first_order(x, y, bins);
    if resamples == 0 || x.len() < 2 {
        return (s, f64::NAN, f64::NAN);
    }
    let mut rng = crate::seeds::stream(seed, crate::seeds::Purpose::Bootstrap);
    let n = x.len();
    let ranked = Ranked::of(x);
    let mut rows = vec![0usize; n];
    let mut v = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = rng.random_range(0..n);
        }
        v.push(first_order_of(x, y, bins, &rows, &ranked));
    }
    // A resample whose output happens to be constant has no index: left out.
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return (s, f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let sd =
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt();
    let half = crate::stats::normal_quantile(0.5 + confidence / 2.0) * sd;
    (s, s - half, s + half)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::f64::consts::PI;

    /// SALib's bin counts at a few sizes (from its formula, evaluated by hand: N = 100 gives
    /// exp = 2/(7 + tanh(2.8)) = 0.2506, ⌈100^0.2506⌉ = 4).
    #[test]
    fn bins_follow_salib() {
        assert_eq!(salib_bins(100), 4);
        assert_eq!(salib_bins(1000), 6);
        assert_eq!(salib_bins(16384), 26);
        assert_eq!(salib_bins(1_000_000), 48);
    }

    /// A hand-computed case: x ranks the rows into two bins of two, y = (0, 0, 2, 2) in rank
    /// order: the bins' means are 0 and 2, the grand mean 1, so Vi = 1 = Var(y) and Ŝ = 1; with
    /// y = (0, 2, 0, 2) the bins' means are both 1 and Ŝ = 0.
    #[test]
    fn a_case_by_hand() {
        let x = [0.3, 0.1, 0.9, 0.7];
        assert_eq!(first_order(&x, &[0.0, 0.0, 2.0, 2.0], 2), 1.0);
        assert_eq!(first_order(&x, &[2.0, 0.0, 0.0, 2.0], 2), 0.0);
        // A constant output: undefined, not "no effect".
        assert!(first_order(&x, &[5.0; 4], 2).is_nan());
        assert_eq!(first_order(&[0.5; 4], &[0.0, 0.0, 2.0, 2.0], 2), 0.0);
        // Three rows in two bins: ranks 1 in (0, 1.5], ranks 2, 3 in (1.5, 3].
        let s = first_order(&[1.0, 2.0, 3.0], &[0.0, 3.0, 3.0], 2);
        assert!((s - 1.0).abs() < 1e-15, "{s}");
    }

    fn ishigami(x: &[f64; 3]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    /// The Ishigami function on 2¹⁴ i.i.d. uniform points of [−π, π]³ and a fourth input it
    /// ignores: each Ŝ within 0.03 of the analytic S1 (0.3139, 0.4424, 0, 0). At N = 2¹⁴ and
    /// M = 26 the upward bias is about (M − 1)/(N − 1) = 0.0015 and the sampling error about
    /// 0.007 (the bootstrap interval's half-width here), so 0.03 is four standard errors; the
    /// interval covers the analytic value, and the ignored input reads near the null level.
    #[test]
    fn ishigami_first_order_indices() {
        let n = 1 << 14;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let pts: Vec<[f64; 4]> = (0..n)
            .map(|_| std::array::from_fn(|_| rng.random_range(-PI..PI)))
            .collect();
        let y: Vec<f64> = pts.iter().map(|p| ishigami(&[p[0], p[1], p[2]])).collect();
        let v1 = 0.5 * (1.0 + 0.1 * PI.powi(4) / 5.0).powi(2);
        let v2 = 49.0 / 8.0;
        let v13 = 0.01 * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let v = v1 + v2 + v13;
        let want = [v1 / v, v2 / v, 0.0, 0.0];
        let bins = salib_bins(n);
        assert_eq!(bins, 26);
        for (i, w) in want.iter().enumerate() {
            let x: Vec<f64> = pts.iter().map(|p| p[i]).collect();
            let (s, lo, hi) = with_interval(&x, &y, bins, 200, 0.99, 5 + i as u64);
            assert!((s - w).abs() < 0.03, "S1[{i}] = {s}, analytic {w}");
            // The interval sits above the truth by the estimator's bias at most.
            let bias = null_level(n, bins);
            assert!(
                lo - bias <= *w && *w <= hi,
                "S1[{i}] {w} outside [{lo}, {hi}] (bias allowance {bias})"
            );
            if *w == 0.0 {
                assert!(s < 4.0 * null_level(n, bins), "an ignored input reads {s}");
            }
        }
    }

    /// An input that has no effect on pure noise reads, on average, the null level
    /// (M − 1)/(N − 1): 400 repetitions at N = 500 (M = 5), mean within 3 standard errors.
    #[test]
    fn an_input_without_effect_reads_the_null_level() {
        let (n, reps) = (500, 400);
        let bins = salib_bins(n);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let vals: Vec<f64> = (0..reps)
            .map(|_| {
                let x: Vec<f64> = (0..n).map(|_| rng.random()).collect();
                let y: Vec<f64> = (0..n).map(|_| rng.random()).collect();
                first_order(&x, &y, bins)
            })
            .collect();
        let mean = vals.iter().sum::<f64>() / reps as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (reps - 1) as f64).sqrt();
        let want = null_level(n, bins);
        assert!(
            (mean - want).abs() < 3.0 * sd / (reps as f64).sqrt(),
            "mean {mean} vs (M-1)/(N-1) = {want}"
        );
    }
}
