//! The worst case in a box: minimise the margin `g` over bounded uncertain parameters, by
//! CMA-ES ([`super::cmaes`]) or by random search at the same budget, as a state machine
//! ([`WorstCase::next_batch`] gives the points, [`WorstCase::observe`] takes their `g`).
//!
//! The search works in the unit cube `[0, 1]^d`; the caller maps a coordinate `u` to its
//! parameter (`lo + (hi − lo) u` for `uniform = [lo, hi]`). CMA-ES samples the whole real line
//! and each coordinate is folded into the cube by reflection at its faces (`u = x mod 2`,
//! reflected when above 1), so that it can reach a face, where worst cases of monotone effects
//! lie, without a penalty that would mix units with `g`. It starts at the cube's centre with
//! `σ₀ = sigma0` (a third of the width by default, pycma's advice for a bounded search) and
//! restarts with the population doubled (IPOP, Auger & Hansen 2005) from a uniform random
//! mean when it has converged (its spread below `tol_x`, 10⁻³ box widths by default) or
//! stagnated (its best `g` improved by less than `tol_g` over the last `10 + ⌈30 d/λ⌉`
//! generations); the best point over all restarts is the result. Random search draws
//! batches of λ uniform points.
//!
//! A search stops when its budget of runs is spent, or at the first `g = −∞` (a state that
//! became non-finite: nothing is worse). Every number is a pure function of the seed and the
//! `g` values observed: point `k` draws its numbers from `run_seed(seed, k)`, the mean of
//! restart `r` from `run_seed(splitmix64(seed), r)`, so feeding back the rows on disk replays
//! the search exactly.

use super::cmaes::{default_population, ranking, CmaEs};
use super::stop::StopReason;
use crate::param::ParamError;
use crate::seeds::{self, run_seed, splitmix64};
use crate::text::Num;
use rand::RngExt;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How to search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SearchMethod {
    /// CMA-ES with reflection at the box's faces and IPOP restarts.
    Cmaes,
    /// Independent uniform points.
    Random,
}

impl SearchMethod {
    pub fn name(self) -> &'static str {
        match self {
            SearchMethod::Cmaes => "cmaes",
            SearchMethod::Random => "random",
        }
    }
}

/// The search's parameters (`[worst_case]` in an experiment file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WorstCaseSettings {
    /// Default CMA-ES.
    pub method: SearchMethod,
    /// Runs per cell. Default 400.
    pub budget_runs: u64,
    /// λ: points per generation (CMA-ES's first population; random search's batch). Default
    /// `4 + ⌊3 ln d⌋`.
    pub population: Option<u64>,
    /// CMA-ES's initial step, in box widths; in (0, 1]. Default 0.3.
    pub sigma0: f64,
    /// CMA-ES restarts (IPOP) once its spread, σ times the longest principal axis, falls
    /// below this many box widths; in (0, 1). Default 10⁻³: a worst case located to 0.1 % of
    /// each range is located; the rest of the budget is better spent elsewhere in the box.
    #[serde(default = "default_tol_x")]
    pub tol_x: f64,
    /// CMA-ES first spends this many runs on uniform points, then starts at the best of them
    /// instead of the box's centre (a space-filling start against a margin with several
    /// basins). Default 0; at most the budget.
    #[serde(default)]
    pub initial_samples: u64,
    /// CMA-ES also restarts when its last `10 + ⌈30 d/λ⌉` generations improved its best `g`
    /// by less than this, m; ≥ 0. Default 10⁻⁴ (0.1 mm, below what a margin in metres means).
    #[serde(default = "default_tol_g")]
    pub tol_g: f64,
}

fn default_tol_g() -> f64 {
    1e-4
}

fn default_tol_x() -> f64 {
    1e-3
}

impl Default for WorstCaseSettings {
    fn default() -> Self {
        WorstCaseSettings {
            method: SearchMethod::Cmaes,
            budget_runs: 400,
            population: None,
            sigma0: 0.3,
            tol_x: default_tol_x(),
            initial_samples: 0,
            tol_g: default_tol_g(),
        }
    }
}

impl WorstCaseSettings {
    /// Check the values; the error names the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        if let Some(l) = self.population {
            if l < 2 {
                return Err(ParamError::new(
                    "population",
                    format!("{l} points per generation is too few: give 2 or more"),
                ));
            }
            if l > self.budget_runs {
                return Err(ParamError::new(
                    "population",
                    format!(
                        "{l} points per generation exceed budget_runs = {}: raise the budget or lower the population",
                        self.budget_runs
                    ),
                ));
            }
        }
        if self.budget_runs < 2 {
            return Err(ParamError::new(
                "budget_runs",
                format!("{} runs cannot search: give 2 or more", self.budget_runs),
            ));
        }
        if !(self.sigma0 > 0.0 && self.sigma0 <= 1.0) {
            return Err(ParamError::new(
                "sigma0",
                format!("must be in (0, 1] (box widths), got {}", Num(self.sigma0)),
            ));
        }
        if self.initial_samples > self.budget_runs {
            return Err(ParamError::new(
                "initial_samples",
                format!(
                    "{} exceed budget_runs = {}: give at most the budget",
                    self.initial_samples, self.budget_runs
                ),
            ));
        }
        if !(self.tol_g >= 0.0 && self.tol_g.is_finite()) {
            return Err(ParamError::new(
                "tol_g",
                format!("must be finite and ≥ 0 (m), got {}", Num(self.tol_g)),
            ));
        }
        if !(self.tol_x > 0.0 && self.tol_x < 1.0) {
            return Err(ParamError::new(
                "tol_x",
                format!("must be in (0, 1) (box widths), got {}", Num(self.tol_x)),
            ));
        }
        Ok(())
    }

    /// λ in `dims` dimensions.
    pub fn population_for(&self, dims: usize) -> u64 {
        self.population
            .unwrap_or(default_population(dims) as u64)
            .min(self.budget_runs)
    }
}

/// A point to evaluate: its index in the search (0, 1, … in order of asking) and its
/// coordinates in the unit cube.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    pub index: u64,
    pub u: Arc<[f64]>,
}

/// The best value after a batch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestSoFar {
    /// Runs spent.
    pub runs: u64,
    /// The smallest `g` among them, m.
    #[serde(with = "super::json::float")]
    pub g: f64,
}

/// The search's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstCaseResult {
    pub method: SearchMethod,
    /// The smallest `g` found, m (−∞: a state became non-finite).
    #[serde(with = "super::json::float")]
    pub best_g: f64,
    /// Its point's index, and its coordinates in the unit cube.
    pub best_index: u64,
    pub best_u: Vec<f64>,
    pub runs: u64,
    /// Runs spent until the first `g ≤ 0` (a failure), if any.
    pub runs_to_failure: Option<u64>,
    /// CMA-ES restarts (0 for random search).
    pub restarts: u32,
    /// Why it stopped ([`StopReason::Budget`] or [`StopReason::NonFinite`]); `None` while it
    /// runs.
    pub stopped: Option<StopReason>,
    /// The best `g` after each batch.
    pub history: Vec<BestSoFar>,
}

/// Errors of [`WorstCase::observe`].
#[derive(Debug, thiserror::Error)]
pub enum WorstCaseError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("observe() without a batch in flight")]
    NoBatch,
    #[error("{given} values for a batch of {expected} points")]
    BatchSize { given: usize, expected: usize },
}

/// The state machine (see the module doc).
#[derive(Debug)]
pub struct WorstCase {
    settings: WorstCaseSettings,
    dims: usize,
    seed: u64,
    cma: Option<CmaEs>,
    /// CMA-ES's unfolded points of the batch in flight.
    pending: Option<(Vec<Candidate>, Vec<Vec<f64>>)>,
    spent: u64,
    restarts: u32,
    /// Best values of the current CMA-ES run's generations (stagnation test).
    recent: Vec<f64>,
    best: Option<(f64, u64, Arc<[f64]>)>,
    runs_to_failure: Option<u64>,
    history: Vec<BestSoFar>,
    stopped: Option<StopReason>,
}

/// `x` folded into [0, 1] by reflection at 0 and 1.
pub fn reflect(x: f64) -> f64 {
    let t = x.rem_euclid(2.0);
    if t > 1.0 {
        2.0 - t
    } else {
        t
    }
}

impl WorstCase {
    /// A search over `dims ≥ 1` unit coordinates seeded by `seed`.
    pub fn new(
        settings: WorstCaseSettings,
        dims: usize,
        seed: u64,
    ) -> Result<WorstCase, ParamError> {
        settings.validate()?;
        if dims == 0 {
            return Err(ParamError::new(
                "dims",
                "no bounded parameter to search: give random axes with uniform = [lo, hi]",
            ));
        }
        let cma = match settings.method {
            SearchMethod::Cmaes if settings.initial_samples == 0 => Some(CmaEs::new(
                &vec![0.5; dims],
                settings.sigma0,
                settings.population_for(dims) as usize,
                seed,
                0,
            )),
            _ => None,
        };
        Ok(WorstCase {
            settings,
            dims,
            seed,
            cma,
            pending: None,
            spent: 0,
            restarts: 0,
            recent: vec![],
            best: None,
            runs_to_failure: None,
            history: vec![],
            stopped: None,
        })
    }

    pub fn settings(&self) -> &WorstCaseSettings {
        &self.settings
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn is_done(&self) -> bool {
        self.stopped.is_some()
    }

    /// Runs spent so far.
    pub fn spent(&self) -> u64 {
        self.spent
    }

    /// The next points (the same batch again until observed); `None` once done. The last
    /// batch is cut to the budget.
    pub fn next_batch(&mut self) -> Option<&[Candidate]> {
        if self.stopped.is_some() {
            return None;
        }
        if self.pending.is_none() {
            let left = self.settings.budget_runs - self.spent;
            let cmaes = self.settings.method == SearchMethod::Cmaes;
            if cmaes && self.cma.is_none() && self.spent >= self.settings.initial_samples {
                // The initial samples are spent: CMA-ES from the best of them.
                let start = self
                    .best
                    .as_ref()
                    .map_or(vec![0.5; self.dims], |b| b.2.to_vec());
                let lambda = self.settings.population_for(self.dims) as usize;
                let es = CmaEs::new(&start, self.settings.sigma0, lambda, self.seed, self.spent);
                self.cma = Some(es);
            }
            let (points, raw) = match &mut self.cma {
                Some(es) => {
                    let (first, xs) = es.ask();
                    let points = xs
                        .iter()
                        .take(left as usize)
                        .enumerate()
                        .map(|(k, x)| Candidate {
                            index: first + k as u64,
                            u: x.iter().map(|v| reflect(*v)).collect(),
                        })
                        .collect();
                    (points, xs)
                }
                None => {
                    let mut n = self.settings.population_for(self.dims).min(left);
                    if cmaes {
                        n = n.min(self.settings.initial_samples - self.spent);
                    }
                    (self.uniform(n), vec![])
                }
            };
            self.pending = Some((points, raw));
        }
        self.pending.as_ref().map(|(p, _)| p.as_slice())
    }

    /// `n` uniform points of the unit cube, the next indices.
    fn uniform(&self, n: u64) -> Vec<Candidate> {
        (self.spent..self.spent + n)
            .map(|index| {
                let mut rng = seeds::stream(run_seed(self.seed, index), seeds::Purpose::WorstCase);
                Candidate {
                    index,
                    u: (0..self.dims).map(|_| rng.random::<f64>()).collect(),
                }
            })
            .collect()
    }

    /// The `g` of the batch's points, in its order (NaN: a run that could not be scored,
    /// ranked last).
    pub fn observe(&mut self, g: &[f64]) -> Result<(), WorstCaseError> {
        let (points, raw) = self.pending.take().ok_or(WorstCaseError::NoBatch)?;
        if g.len() != points.len() {
            let expected = points.len();
            self.pending = Some((points, raw));
            return Err(WorstCaseError::BatchSize {
                given: g.len(),
                expected,
            });
        }
        for (p, &v) in points.iter().zip(g) {
            self.spent += 1;
            if v <= 0.0 && self.runs_to_failure.is_none() {
                self.runs_to_failure = Some(self.spent);
            }
            if self.best.as_ref().is_none_or(|b| v < b.0) {
                self.best = Some((v, p.index, p.u.clone()));
            }
        }
        let best_g = self.best.as_ref().map_or(f64::NAN, |b| b.0);
        self.history.push(BestSoFar {
            runs: self.spent,
            g: best_g,
        });
        if best_g == f64::NEG_INFINITY {
            self.stopped = Some(StopReason::NonFinite);
        } else if self.spent >= self.settings.budget_runs {
            self.stopped = Some(StopReason::Budget);
        } else if self.cma.is_some() && !raw.is_empty() {
            self.tell(g);
        }
        Ok(())
    }

    /// CMA-ES's update, and a restart when it has converged or gone flat.
    fn tell(&mut self, g: &[f64]) {
        let es = self.cma.as_mut().expect("CMA-ES");
        es.tell(g);
        let best = g[ranking(g)[0]];
        self.recent.push(best);
        // Stagnation (the tutorial's TolHistFun horizon, 10 + ⌈30 n/λ⌉ generations): the last
        // H generations bettered the run's earlier best by less than `tol_g`.
        let h = 10 + (30 * self.dims).div_ceil(es.population());
        let n = self.recent.len();
        let stagnant = n > h && {
            let before = self.recent[..n - h]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let last = self.recent[n - h..]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            !(last < before - self.settings.tol_g)
        };
        if stagnant || es.spread() < self.settings.tol_x {
            self.restarts += 1;
            let lambda = 2 * es.population();
            let mut rng = seeds::stream(
                run_seed(splitmix64(self.seed), self.restarts as u64),
                seeds::Purpose::WorstCase,
            );
            let mean: Vec<f64> = (0..self.dims).map(|_| rng.random::<f64>()).collect();
            let first = es.next_index();
            self.cma = Some(CmaEs::new(
                &mean,
                self.settings.sigma0,
                lambda,
                self.seed,
                first,
            ));
            self.recent.clear();
        }
    }

    /// The result so far (final once [`Self::is_done`]).
    pub fn result(&self) -> WorstCaseResult {
        let (best_g, best_index, best_u) = match &self.best {
            Some((g, i, u)) => (*g, *i, u.to_vec()),
            None => (f64::NAN, 0, vec![]),
        };
        WorstCaseResult {
            method: self.settings.method,
            best_g,
            best_index,
            best_u,
            runs: self.spent,
            runs_to_failure: self.runs_to_failure,
            restarts: self.restarts,
            stopped: self.stopped,
            history: self.history.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(
        method: SearchMethod,
        budget: u64,
        seed: u64,
        f: impl Fn(&[f64]) -> f64,
    ) -> WorstCaseResult {
        // Convergence to 1e-6 is what these problems test: restarts only once converged far
        // below the simulator's default tolerances, or on a margin that stopped improving.
        let settings = WorstCaseSettings {
            method,
            budget_runs: budget,
            tol_x: 1e-9,
            tol_g: 0.0,
            ..Default::default()
        };
        let mut s = WorstCase::new(settings, 4, seed).unwrap();
        while let Some(b) = s.next_batch() {
            let g: Vec<f64> = b.iter().map(|c| f(&c.u)).collect();
            s.observe(&g).unwrap();
        }
        s.result()
    }

    /// A smooth margin with its minimum −1 at an interior point, off the diagonal, and a
    /// rotated, ill-conditioned valley: CMA-ES must find it to 1e-6, random search cannot.
    fn valley(u: &[f64]) -> f64 {
        let c = [0.3, 0.7, 0.55, 0.2];
        let d: Vec<f64> = u.iter().zip(c).map(|(a, b)| a - b).collect();
        let s = d[0] + d[1];
        let t = d[0] - d[1];
        -1.0 + 100.0 * s * s + t * t + 10.0 * d[2] * d[2] + d[3] * d[3]
    }

    #[test]
    fn reflection_folds_the_line_into_the_cube() {
        for (x, u) in [
            (0.25, 0.25),
            (1.25, 0.75),
            (-0.25, 0.25),
            (2.5, 0.5),
            (-1.75, 0.25),
            (1.0, 1.0),
            (0.0, 0.0),
        ] {
            assert!((reflect(x) - u).abs() < 1e-15, "{x} → {}", reflect(x));
        }
    }

    #[test]
    fn cmaes_finds_an_interior_minimum_and_beats_random_search() {
        let mut wins = 0;
        for seed in 0..10 {
            let c = run(SearchMethod::Cmaes, 1200, seed, valley);
            let r = run(SearchMethod::Random, 1200, seed, valley);
            assert_eq!((c.runs, r.runs), (1200, 1200));
            assert!(
                c.best_g < -1.0 + 1e-6,
                "seed {seed}: CMA-ES at {}",
                c.best_g
            );
            // The true minimum is −1: nothing found may lie below it.
            assert!(c.best_g >= -1.0 && r.best_g >= -1.0);
            wins += (c.best_g < r.best_g) as u32;
        }
        assert_eq!(wins, 10);
    }

    #[test]
    fn reaches_a_corner_through_reflection() {
        // Worst at u = (1, 0, 1, 0): a monotone effect per parameter.
        let corner = |u: &[f64]| u[1] + u[3] - u[0] - u[2];
        let c = run(SearchMethod::Cmaes, 800, 3, corner);
        assert!(c.best_g < -2.0 + 1e-4, "{}", c.best_g);
    }

    #[test]
    fn budget_is_exact_and_the_search_is_a_function_of_its_seed() {
        let f = |u: &[f64]| u.iter().map(|v| (v - 0.4).powi(2)).sum::<f64>();
        let a = run(SearchMethod::Cmaes, 101, 5, f);
        assert_eq!(a.runs, 101);
        assert_eq!(a.history.last().unwrap().runs, 101);
        assert!(
            a.history.windows(2).all(|w| w[1].g <= w[0].g),
            "best so far never rises"
        );
        let b = run(SearchMethod::Cmaes, 101, 5, f);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert_ne!(a.best_u, run(SearchMethod::Cmaes, 101, 6, f).best_u);
        let r = run(SearchMethod::Random, 101, 5, f);
        assert_eq!(r.runs, 101);
        assert!(r.best_u.iter().all(|u| (0.0..1.0).contains(u)));
    }

    #[test]
    fn stops_at_a_non_finite_state_and_counts_runs_to_failure() {
        let f = |u: &[f64]| {
            if u[0] > 0.9 {
                f64::NEG_INFINITY
            } else {
                1.0 - u[0]
            }
        };
        let c = run(SearchMethod::Cmaes, 2000, 1, f);
        assert_eq!(c.best_g, f64::NEG_INFINITY);
        assert_eq!(c.stopped, Some(StopReason::NonFinite));
        assert!(c.runs < 2000);
        // g ≤ 0 first happens at the first −∞ here (g > 0.1 elsewhere).
        assert!(c.runs_to_failure.unwrap() <= c.runs);
    }

    #[test]
    fn a_flat_margin_restarts_with_a_doubled_population() {
        let c = run(SearchMethod::Cmaes, 600, 2, |_| 0.5);
        assert!(c.restarts >= 2, "{c:?}");
        assert_eq!(c.runs, 600);
        assert_eq!(c.best_index, 0, "ties keep the first point");
    }

    #[test]
    fn settings_are_checked_by_name() {
        let bad = [
            (
                WorstCaseSettings {
                    budget_runs: 1,
                    ..Default::default()
                },
                "budget_runs",
            ),
            (
                WorstCaseSettings {
                    population: Some(1),
                    ..Default::default()
                },
                "population",
            ),
            (
                WorstCaseSettings {
                    population: Some(500),
                    ..Default::default()
                },
                "population",
            ),
            (
                WorstCaseSettings {
                    sigma0: 0.0,
                    ..Default::default()
                },
                "sigma0",
            ),
            (
                WorstCaseSettings {
                    sigma0: 1.5,
                    ..Default::default()
                },
                "sigma0",
            ),
        ];
        for (s, param) in bad {
            assert_eq!(s.validate().unwrap_err().param, param);
        }
        assert!(WorstCase::new(WorstCaseSettings::default(), 0, 1).is_err());
    }
}
