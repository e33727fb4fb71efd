//! Variance-based sensitivity indices from a Saltelli design: first-order indices by Saltelli
//! et al. (2010) and total-order indices by Jansen (1999), with bootstrap intervals over the
//! base rows. Pure functions of the outputs f(A), f(B) and f(AB⁽ⁱ⁾), so any model can use them
//! (the simulator's rows, or the Ishigami function in the tests).
//!
//! With N base rows, outputs centred on the mean of f(A) and f(B) together (Sobol' and
//! Levitan 1999, as `scipy.stats.sobol_indices` does) and V = Var[f(A) ∪ f(B)] (population
//! variance, ddof 0):
//!
//! S_i = (1/N) Σ_j f(B)_j (f(AB⁽ⁱ⁾)_j − f(A)_j) / V,
//! S_Ti = (1/2N) Σ_j (f(A)_j − f(AB⁽ⁱ⁾)_j)² / V.
//!
//! These are scipy's `saltelli_2010` to the last bits. SALib's `sobol.analyze` centres on the
//! mean of every output (A, B and AB) and scales to unit variance first: its S_Ti is the same,
//! its S_i differs by the centring term, which CI's cross-check reconciles exactly. An output
//! with zero variance (a failure indicator where no run fails) has no indices: they are NaN,
//! undefined (printed so, null in JSON), where scipy and SALib return 0, which reads as
//! "no effect" of every factor on an output that never varied.

use rand::RngExt;

/// First- and total-order indices, one per factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Indices {
    pub first: Vec<f64>,
    pub total: Vec<f64>,
}

/// The outputs of one Saltelli design: f(A)_j, f(B)_j and f(AB⁽ⁱ⁾)_j for base rows j < N.
#[derive(Clone, Debug, PartialEq)]
pub struct SaltelliOutputs {
    pub f_a: Vec<f64>,
    pub f_b: Vec<f64>,
    /// One vector per factor.
    pub f_ab: Vec<Vec<f64>>,
}

impl SaltelliOutputs {
    /// Base rows.
    pub fn n(&self) -> usize {
        self.f_a.len()
    }

    /// The indices of the rows `rows` (base-row indices, repeats allowed: a bootstrap sample).
    fn indices_of(&self, rows: &[usize]) -> Indices {
        let n = rows.len() as f64;
        let mean = rows.iter().map(|&j| self.f_a[j] + self.f_b[j]).sum::<f64>() / (2.0 * n);
        let var = rows
            .iter()
            .map(|&j| (self.f_a[j] - mean).powi(2) + (self.f_b[j] - mean).powi(2))
            .sum::<f64>()
            / (2.0 * n);
        let zero = !(var > 0.0) || !var.is_finite();
        let (mut first, mut total) = (vec![], vec![]);
        for ab in &self.f_ab {
            let (mut s, mut st) = (0.0, 0.0);
            for &j in rows {
                let (a, b, c) = (self.f_a[j] - mean, self.f_b[j] - mean, ab[j] - mean);
                s += b * (c - a);
                st += (a - c) * (a - c);
            }
            if zero {
                first.push(f64::NAN);
                total.push(f64::NAN);
            } else {
                first.push(s / n / var);
                total.push(0.5 * st / n / var);
            }
        }
        Indices { first, total }
    }

    /// The point estimates.
    pub fn indices(&self) -> Indices {
        let rows: Vec<usize> = (0..self.n()).collect();
        self.indices_of(&rows)
    }

    /// Percentile bootstrap intervals at `confidence`: `resamples` resamples of the N base
    /// rows with replacement (each row keeps its A, B and AB values together), drawn from a
    /// stream seeded by `seed`. Returns (first, total) intervals per factor.
    ///
    /// The rows of a scrambled Sobol' design are not independent, and their estimator's error
    /// is smaller than i.i.d. rows' (randomised QMC): intervals that treat them as i.i.d. are
    /// conservative, which the Ishigami coverage test measures.
    pub fn bootstrap(&self, resamples: usize, confidence: f64, seed: u64) -> Intervals {
        let n = self.n();
        let mut rng = crate::seeds::stream(seed, crate::seeds::Purpose::Bootstrap);
        let d = self.f_ab.len();
        let mut first: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); d];
        let mut total: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); d];
        let mut rows = vec![0usize; n];
        for _ in 0..resamples {
            for r in rows.iter_mut() {
                *r = rng.random_range(0..n);
            }
            let ix = self.indices_of(&rows);
            for i in 0..d {
                first[i].push(ix.first[i]);
                total[i].push(ix.total[i]);
            }
        }
        let tail = (1.0 - confidence) / 2.0;
        // A resample whose output happens to be constant has no indices: left out.
        let interval = |mut v: Vec<f64>| {
            v.retain(|x| !x.is_nan());
            if v.is_empty() {
                return (f64::NAN, f64::NAN);
            }
            v.sort_by(f64::total_cmp);
            (
                crate::stats::quantile_sorted(&v, tail),
                crate::stats::quantile_sorted(&v, 1.0 - tail),
            )
        };
        Intervals {
            first: first.into_iter().map(interval).collect(),
            total: total.into_iter().map(interval).collect(),
        }
    }
}

/// Bootstrap intervals of [`Indices`], (low, high) per factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Intervals {
    pub first: Vec<(f64, f64)>,
    pub total: Vec<(f64, f64)>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::sobol::Sobol;
    use std::f64::consts::PI;

    const A: f64 = 7.0;
    const B: f64 = 0.1;

    fn ishigami(x: &[f64]) -> f64 {
        x[0].sin() + A * x[1].sin().powi(2) + B * x[2].powi(4) * x[0].sin()
    }

    /// Analytic indices of the Ishigami function (Ishigami and Homma 1990; Sobol' and Levitan
    /// 1999), plus a fourth factor the function ignores.
    fn analytic() -> Indices {
        let v1 = 0.5 * (1.0 + B * PI.powi(4) / 5.0).powi(2);
        let v2 = A * A / 8.0;
        let v13 = 8.0 * B * B * PI.powi(8) / 225.0;
        let v = v1 + v2 + v13;
        Indices {
            first: vec![v1 / v, v2 / v, 0.0, 0.0],
            total: vec![(v1 + v13) / v, v2 / v, v13 / v, 0.0],
        }
    }

    /// The Saltelli design of the Ishigami function on a 2d-dimensional scrambled Sobol'
    /// sequence: A from its first d dimensions, B from the last d, x ∈ [−π, π]^d.
    fn outputs(n: u64, scramble: u64) -> SaltelliOutputs {
        let d = 4;
        let s = Sobol::new(2 * d, Some(scramble)).unwrap();
        let x = |j: u64, k: usize| -PI + 2.0 * PI * s.point_open(j, k);
        let row = |j: u64, from_b: &dyn Fn(usize) -> bool| {
            let v: Vec<f64> = (0..d)
                .map(|k| x(j, if from_b(k) { d + k } else { k }))
                .collect();
            ishigami(&v)
        };
        SaltelliOutputs {
            f_a: (0..n).map(|j| row(j, &|_| false)).collect(),
            f_b: (0..n).map(|j| row(j, &|_| true)).collect(),
            f_ab: (0..d)
                .map(|i| (0..n).map(|j| row(j, &|k| k == i)).collect())
                .collect(),
        }
    }

    /// At N = 2¹², every index lies within its bootstrap interval of the analytic value, and
    /// within 0.02 of it; the ignored factor's total index is exactly 0.
    #[test]
    fn ishigami_indices_match_the_analytic_values() {
        let o = outputs(1 << 12, 3);
        let ix = o.indices();
        let ci = o.bootstrap(500, 0.95, 1);
        let truth = analytic();
        for i in 0..4 {
            for (est, (lo, hi), t, what) in [
                (ix.first[i], ci.first[i], truth.first[i], "S1"),
                (ix.total[i], ci.total[i], truth.total[i], "ST"),
            ] {
                assert!(
                    lo <= t && t <= hi,
                    "{what}[{i}] = {est}: [{lo}, {hi}] misses {t}"
                );
                assert!((est - t).abs() < 0.02, "{what}[{i}] = {est}, truth {t}");
            }
        }
        assert_eq!(ix.total[3], 0.0);
        assert_eq!(ci.total[3], (0.0, 0.0));
    }

    /// Over 100 independent scrambles at N = 2¹², each interval covers its analytic value at
    /// least 90 times (nominal 95 %; conservative on randomised QMC rows). The ignored fourth
    /// factor's f(AB) equals f(A) row for row, so both its intervals are exactly [0, 0].
    #[test]
    fn ishigami_intervals_cover() {
        let truth = analytic();
        let mut covered = [[0u32; 4]; 2];
        let reps = 100;
        for rep in 0..reps {
            let o = outputs(1 << 12, 1000 + rep);
            let ci = o.bootstrap(200, 0.95, rep);
            #[allow(clippy::needless_range_loop)] // i indexes four parallel tables
            for i in 0..4 {
                let (lo, hi) = ci.first[i];
                covered[0][i] += (lo <= truth.first[i] && truth.first[i] <= hi) as u32;
                let (lo, hi) = ci.total[i];
                covered[1][i] += (lo <= truth.total[i] && truth.total[i] <= hi) as u32;
            }
        }
        for (what, c) in ["S1", "ST"].iter().zip(covered) {
            for (i, k) in c.iter().enumerate() {
                assert!(*k >= 90, "{what}[{i}] covered {k} of {reps}");
            }
        }
    }

    /// A constant output has zero variance and no indices (NaN) and no intervals; it used to
    /// print 0.000 [0.000, 0.000], "no effect".
    #[test]
    fn a_constant_output_has_undefined_indices() {
        let o = SaltelliOutputs {
            f_a: vec![2.0; 8],
            f_b: vec![2.0; 8],
            f_ab: vec![vec![2.0; 8]; 2],
        };
        let ix = o.indices();
        assert!(
            ix.first.iter().chain(&ix.total).all(|v| v.is_nan()),
            "{ix:?}"
        );
        let ci = o.bootstrap(50, 0.95, 1);
        assert!(ci.first.iter().all(|(a, b)| a.is_nan() && b.is_nan()));
    }
}
