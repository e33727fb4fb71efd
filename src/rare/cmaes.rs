//! CMA-ES (Hansen & Ostermeier 2001; Hansen, "The CMA Evolution Strategy: A Tutorial", 2016),
//! the (μ/μ_w, λ) variant with rank-one and rank-μ updates and cumulative step-size adaptation,
//! as an ask/tell state machine: [`CmaEs::ask`] gives a generation's λ points, [`CmaEs::tell`]
//! takes their values.
//!
//! The `cmaes` crate runs its own loop and calls the objective point by point (or through its
//! own rayon pool), which leaves no room for what the executor must own here: one batch of
//! lock-stepped simulations per generation, a Parquet part per generation written before the
//! algorithm sees its values, and resume by feeding those values back. It also brings a second
//! nalgebra and rand. The update is short; it follows the tutorial's `purecma` line by line,
//! and the tests check it against pycma's numbers.
//!
//! With `n` dimensions, generation `g` samples
//!
//! ```text
//! x_k = m + σ B D z_k,   z_k ~ N(0, I),   k = 1 … λ,   C = B D² Bᵀ
//! ```
//!
//! and with the μ = ⌊λ/2⌋ best `x_{i:λ}` (weights `w_i ∝ ln((λ+1)/2) − ln i`, `μ_eff = 1/Σw²`):
//!
//! ```text
//! m' = Σ w_i x_{i:λ},                  y_w = (m' − m)/σ
//! p_σ ← (1 − c_σ) p_σ + √(c_σ(2 − c_σ) μ_eff) C^{−1/2} y_w
//! p_c ← (1 − c_c) p_c + h_σ √(c_c(2 − c_c) μ_eff) y_w
//! C   ← (1 − c_1 − c_μ + (1 − h_σ) c_1 c_c(2 − c_c)) C + c_1 p_c p_cᵀ + c_μ Σ w_i y_i y_iᵀ
//! σ   ← σ exp(min(1, (c_σ/d_σ)(‖p_σ‖²/n − 1)/2))
//! ```
//!
//! with `h_σ = [‖p_σ‖²/n / (1 − (1 − c_σ)^{2g}) < 2 + 4/(n + 1)]` and the constants of
//! `purecma` (the tutorial's, with `d_σ = 2μ_eff/λ + 0.3 + c_σ`); C is decomposed every
//! generation (the dimensions here are few), where `purecma` postpones it. Every number is a pure function of the seed and the
//! values told: point `k` of the run draws `z_k` from the normal stream of `run_seed(seed, k)`,
//! and the transcendental functions are `libm`'s (the same bits on every platform).

use crate::seeds::run_seed;
use crate::sim::noise::stream_normals;
use nalgebra::{DMatrix, DVector};

/// The strategy's state.
#[derive(Clone, Debug)]
pub struct CmaEs {
    n: usize,
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_c: f64,
    c_sigma: f64,
    c_1: f64,
    c_mu: f64,
    d_sigma: f64,
    mean: DVector<f64>,
    sigma: f64,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    generation: u64,
    seed: u64,
    /// Index of the next point's normals (across generations).
    next_index: u64,
    pending: Option<Vec<DVector<f64>>>,
}

/// λ = 4 + ⌊3 ln n⌋, the tutorial's default population.
pub fn default_population(n: usize) -> usize {
    4 + (3.0 * libm::log(n.max(1) as f64)).floor() as usize
}

impl CmaEs {
    /// A strategy in `n ≥ 1` dimensions starting at `mean` with step `sigma > 0`, λ = `lambda`
    /// (≥ 2) points per generation; the points' normals come from `seed`, the first at index
    /// `first_index` (so that restarts continue the same numbering).
    pub fn new(mean: &[f64], sigma: f64, lambda: usize, seed: u64, first_index: u64) -> CmaEs {
        let n = mean.len();
        assert!(
            n >= 1 && lambda >= 2 && sigma > 0.0,
            "checked by the settings"
        );
        let mu = lambda / 2;
        let ln = libm::log;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ln((lambda as f64 + 1.0) / 2.0) - ln(i as f64))
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let c_1 = 2.0 / ((nf + 1.3) * (nf + 1.3) + mu_eff);
        let c_mu = (1.0 - c_1)
            .min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0) * (nf + 2.0) + mu_eff));
        let d_sigma = 2.0 * mu_eff / lambda as f64 + 0.3 + c_sigma;
        CmaEs {
            n,
            lambda,
            weights,
            mu_eff,
            c_c,
            c_sigma,
            c_1,
            c_mu,
            d_sigma,
            mean: DVector::from_column_slice(mean),
            sigma,
            p_sigma: DVector::zeros(n),
            p_c: DVector::zeros(n),
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            generation: 0,
            seed,
            next_index: first_index,
            pending: None,
        }
    }

    pub fn population(&self) -> usize {
        self.lambda
    }

    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    pub fn mean(&self) -> &[f64] {
        self.mean.as_slice()
    }

    /// Index of the next generation's first point.
    pub fn next_index(&self) -> u64 {
        self.next_index
    }

    /// Generations told.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// σ times the longest principal axis: the search's spread in its widest direction.
    pub fn spread(&self) -> f64 {
        self.sigma * self.d.max()
    }

    /// The generation's λ points (the same again until told), with the index of the first.
    pub fn ask(&mut self) -> (u64, Vec<Vec<f64>>) {
        if self.pending.is_none() {
            let xs = (0..self.lambda as u64)
                .map(|k| {
                    let z = stream_normals(run_seed(self.seed, self.next_index + k), self.n);
                    let bdz = &self.b
                        * DVector::from_iterator(self.n, (0..self.n).map(|i| self.d[i] * z[i]));
                    &self.mean + self.sigma * bdz
                })
                .collect();
            self.pending = Some(xs);
        }
        let xs = self.pending.as_ref().expect("just set");
        (
            self.next_index,
            xs.iter().map(|x| x.as_slice().to_vec()).collect(),
        )
    }

    /// The values of the asked points, in their order (lower is better; NaN ranks last, ties
    /// by index). Panics if nothing was asked or the count differs: callers hold the batch.
    pub fn tell(&mut self, f: &[f64]) {
        let xs = self.pending.take().expect("tell after ask");
        assert_eq!(f.len(), xs.len(), "one value per asked point");
        let order = ranking(f);
        let old = self.mean.clone();
        let ys: Vec<DVector<f64>> = order[..self.weights.len()]
            .iter()
            .map(|&i| (&xs[i] - &old) / self.sigma)
            .collect();
        let mut y_w = DVector::zeros(self.n);
        for (w, y) in self.weights.iter().zip(&ys) {
            y_w += *w * y;
        }
        self.mean = &old + self.sigma * &y_w;
        // C^{-1/2} y_w = B D^{-1} Bᵀ y_w.
        let bt_y = self.b.transpose() * &y_w;
        let inv_sqrt_c_y =
            &self.b * DVector::from_iterator(self.n, (0..self.n).map(|i| bt_y[i] / self.d[i]));
        let cs = self.c_sigma;
        self.p_sigma =
            (1.0 - cs) * &self.p_sigma + (cs * (2.0 - cs) * self.mu_eff).sqrt() * inv_sqrt_c_y;
        self.generation += 1;
        let nf = self.n as f64;
        let ps2 = self.p_sigma.norm_squared();
        let decay = 1.0 - libm::pow(1.0 - cs, 2.0 * self.generation as f64);
        let h_sigma = ps2 / nf / decay < 2.0 + 4.0 / (nf + 1.0);
        let h = if h_sigma { 1.0 } else { 0.0 };
        let cc = self.c_c;
        self.p_c = (1.0 - cc) * &self.p_c + h * (cc * (2.0 - cc) * self.mu_eff).sqrt() * &y_w;
        let keep = 1.0 - self.c_1 - self.c_mu + (1.0 - h) * self.c_1 * cc * (2.0 - cc);
        let mut c = keep * &self.c + self.c_1 * (&self.p_c * self.p_c.transpose());
        for (w, y) in self.weights.iter().zip(&ys) {
            c += (self.c_mu * w) * (y * y.transpose());
        }
        // Symmetric by construction up to rounding; make it exactly so for the eigensolver.
        self.c = (&c + c.transpose()) * 0.5;
        self.sigma *= libm::exp(((cs / self.d_sigma) * (ps2 / nf - 1.0) / 2.0).min(1.0));
        self.decompose();
        self.next_index += xs.len() as u64;
    }

    /// B and D of C = B D² Bᵀ (eigenvalues floored at a tiny positive number: rounding can
    /// make the smallest slightly negative).
    fn decompose(&mut self) {
        let eig = nalgebra::SymmetricEigen::new(self.c.clone());
        let floor = 1e-300;
        self.d = eig.eigenvalues.map(|v| v.max(floor).sqrt());
        self.b = eig.eigenvectors;
    }
}

/// Indices of `f` from best (lowest) to worst; NaN after +∞, ties by index.
pub fn ranking(f: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..f.len()).collect();
    order.sort_by(|&a, &b| {
        (f[a].is_nan().cmp(&f[b].is_nan()))
            .then(f[a].total_cmp(&f[b]))
            .then(a.cmp(&b))
    });
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimise(
        f: impl Fn(&[f64]) -> f64,
        x0: &[f64],
        sigma: f64,
        seed: u64,
        target: f64,
        budget: u64,
    ) -> (f64, u64) {
        let n = x0.len();
        let mut es = CmaEs::new(x0, sigma, default_population(n), seed, 0);
        let mut best = f64::INFINITY;
        let mut evals = 0;
        while evals < budget {
            let (_, xs) = es.ask();
            let v: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            evals += v.len() as u64;
            best = v.iter().copied().fold(best, f64::min);
            es.tell(&v);
            if best < target {
                break;
            }
        }
        (best, evals)
    }

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    fn ellipsoid(x: &[f64]) -> f64 {
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, v)| 10f64.powf(6.0 * i as f64 / (n - 1.0)) * v * v)
            .sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
            .sum()
    }

    fn median(mut v: Vec<u64>) -> f64 {
        v.sort();
        let n = v.len();
        (v[(n - 1) / 2] + v[n / 2]) as f64 / 2.0
    }

    /// Evaluations to reach f < 1e-8 from x0 = 0.5·1 (Rosenbrock from 0), σ0 = 0.5, median
    /// over 21 seeds, against pycma's `purecma.fmin` (the tutorial's reference implementation)
    /// on the same problems: `analysis/cmaes_vs_pycma.py` printed the reference medians.
    /// The two implementations draw different random numbers, so the medians agree only to
    /// sampling error: 21 runs of a spread of about ±10 % give a median within ±15 %.
    #[test]
    fn evaluations_to_target_match_pycma() {
        type Case = (&'static str, fn(&[f64]) -> f64, usize, f64, f64);
        let cases: [Case; 4] = [
            ("sphere", sphere, 10, 0.5, PYCMA_SPHERE_10),
            ("ellipsoid", ellipsoid, 10, 0.5, PYCMA_ELLIPSOID_10),
            ("rosenbrock", rosenbrock, 5, 0.0, PYCMA_ROSENBROCK_5),
            ("sphere", sphere, 3, 0.5, PYCMA_SPHERE_3),
        ];
        for (name, f, n, x0, reference) in cases {
            let runs: Vec<u64> = (0..21)
                .map(|s| {
                    let (best, evals) = minimise(f, &vec![x0; n], 0.5, 1000 + s, 1e-8, 200_000);
                    assert!(best < 1e-8, "{name} {n}-d seed {s}: stuck at {best}");
                    evals
                })
                .collect();
            let m = median(runs);
            let ratio = m / reference;
            eprintln!("{name} {n}-d: median {m} evaluations, pycma {reference}");
            assert!(
                (0.85..=1.15).contains(&ratio),
                "{name} {n}-d: median {m} evaluations, pycma {reference} (ratio {ratio:.3})"
            );
        }
    }

    // Medians of pycma 4.x `cma.purecma.fmin` (see `analysis/cmaes_vs_pycma.py`).
    const PYCMA_SPHERE_10: f64 = 1360.0;
    const PYCMA_ELLIPSOID_10: f64 = 5710.0;
    const PYCMA_ROSENBROCK_5: f64 = 2040.0;
    const PYCMA_SPHERE_3: f64 = 385.0;

    #[test]
    fn same_seed_same_bits_and_a_rotated_ellipsoid_is_learnt() {
        let run = |seed| {
            let mut es = CmaEs::new(&[1.0, -1.0, 0.5], 0.3, 8, seed, 0);
            let mut out = vec![];
            for _ in 0..200 {
                let (_, xs) = es.ask();
                let v: Vec<f64> = xs.iter().map(|x| ellipsoid(x)).collect();
                out.extend(v.iter().map(|v| v.to_bits()));
                es.tell(&v);
            }
            (out, es)
        };
        let (a, es) = run(7);
        assert_eq!(a, run(7).0);
        assert_ne!(a, run(8).0);
        // Learnt, C approaches the inverse Hessian: its axis ratio tends to the ellipsoid's
        // √1e6 = 1000 (within a factor 2: C also carries the last generations' noise).
        let ratio = es.d.max() / es.d.min();
        assert!((500.0..2000.0).contains(&ratio), "axis ratio {ratio}");
    }

    #[test]
    fn ranking_puts_nan_last_and_keeps_ties_in_order() {
        let f = [3.0, f64::NAN, f64::NEG_INFINITY, 3.0, f64::INFINITY, -1.0];
        assert_eq!(ranking(&f), vec![2, 5, 0, 3, 4, 1]);
    }
}
