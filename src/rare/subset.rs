//! Subset simulation (Au & Beck 2001) with a preconditioned Crank–Nicolson move, as a state
//! machine: [`Subset::next_batch`] gives the points to evaluate, [`Subset::observe`] takes their
//! `g`, until [`Subset::estimate`] is final.
//!
//! Level 0 is plain Monte Carlo: N points `z ~ N(0, I)`. Its N_c = p₀·N smallest `g` seed
//! N_c chains, and the threshold `b₁` is the midpoint between the N_c-th and (N_c+1)-th smallest
//! `g`. Level ℓ ≥ 1 runs each chain N_s = N/N_c steps of the move
//!
//! ```text
//! z' = ρ z + √(1 − ρ²) ξ,   ξ ~ N(0, I);   accept z' iff g(z') ≤ b_ℓ, else stay at z
//! ```
//!
//! which leaves N(0, I) restricted to `g ≤ b_ℓ` invariant (the pCN proposal is reversible with
//! respect to N(0, I), so the Metropolis–Hastings ratio is the indicator alone; the move works
//! in any dimension, which the measurement noise's tens of thousands of normals need). A level's
//! N samples are the chains' states after each step (a rejected step repeats its state); with
//! `moves_per_sample = K` > 1 each chain makes N_s·K steps and its states after every K-th are
//! the samples (thinning: N·K runs for N samples). When at
//! least N_c of a level's samples have `g ≤ 0`, the last conditional probability is their
//! fraction and
//!
//! ```text
//! p̂ = Π_{ℓ<m} P̂_ℓ · P̂_m,   P̂_ℓ = #{g ≤ b_{ℓ+1}}/N (= p₀ without ties)
//! ```
//!
//! with the coefficient of variation of [`super::estimate`].
//!
//! Every number is a pure function of the seed and the `g` values observed: point `k` of a
//! level draws its normals (a level-0 point, or a chain step's ξ) from the noise stream of
//! `run_seed(seed, s_ℓ + k)`, `s_ℓ` = [`SubsetSettings::level_start`] (ℓ·N when K = 1), so
//! feeding back the `g` of rows on disk replays the algorithm exactly (resume, replay of one
//! run). Memory is bounded by 3·N_c vectors of `dims` normals:
//! the chains' states, the batch in flight, and the N_c best samples of the level so far.

#[cfg(test)]
use super::estimate::genealogy_interval;
use super::estimate::{genealogy_cov, level_cov, GenealogyCov};
use super::stop::StopReason;
use crate::param::ParamError;
use crate::seeds::run_seed;
use crate::sim::noise::stream_normals;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The algorithm's parameters (`[rare_event]` in an experiment file). Its `Debug` text is part
/// of an experiment's identity, so it leaves out `block_fraction` at its default (as the text
/// read before that setting existed).
#[derive(Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SubsetSettings {
    /// p₀: the conditional probability of each intermediate level. Default 0.1; in (0, 0.5].
    #[serde(default = "default_level_probability")]
    pub level_probability: f64,
    /// N: samples (runs) per level. Default 1000; N·p₀ must be a whole number ≥ 2 that
    /// divides N (the chains, each N/(N·p₀) steps long).
    #[serde(default = "default_samples_per_level")]
    pub samples_per_level: u64,
    /// Most levels, level 0 included; a search that has not reached `g ≤ 0` by then reports
    /// the bound its last level gives. Default 12 (p down to about p₀¹²).
    #[serde(default = "default_max_levels")]
    pub max_levels: u32,
    /// ρ of the pCN move: 0 proposes independent points, values near 1 small steps. Default
    /// 0.8 (Au & Beck's and Papaioannou et al.'s experience: acceptance of about 0.2–0.5 on
    /// the intermediate levels, which `acceptance` in each level's summary reports).
    #[serde(default = "default_correlation")]
    pub correlation: f64,
    /// Acceptance rate the move's step adapts to, level by level and step by step (the
    /// adaptive conditional sampling of Papaioannou, Betz, Zwirglmaier & Straub 2015: after
    /// each step of the chains, σ = √(1 − ρ²) is multiplied by exp((â − target)/√k), â the
    /// step's acceptance and k the step's number within the level; σ ∈ [10⁻³, 1]). Default
    /// 0.44; 0 keeps ρ = `correlation` fixed.
    #[serde(default = "default_target_acceptance")]
    pub target_acceptance: f64,
    /// The share of the time-ordered inputs (the noise's normals) one move changes, in
    /// (0, 1]. Default 1: every coordinate, the whole-vector pCN move. Below 1, each chain step
    /// moves one contiguous window of that share (a stretch of the run, its start drawn afresh
    /// each step) and the random axes' coordinates; the rest stay (block-wise conditional
    /// sampling). Each such move leaves the restricted N(0, I) invariant, so only the mixing
    /// changes: on the simulator's 2σ cell, 0.1 mixed worse than 1
    /// (`analysis/study/rare_event_samplers.md`).
    #[serde(
        default = "default_block_fraction",
        skip_serializing_if = "is_whole_block"
    )]
    pub block_fraction: f64,
    /// K: chain moves per recorded sample on the levels ≥ 1 (thinning), in 1..=100. Default
    /// 1: every move's state is a sample. With K > 1 each chain makes N_s·K moves and a level's
    /// samples are its states after every K-th, so a chain's samples are K moves apart and the
    /// lines of descent more varied, for K times the runs of those levels. The unrecorded moves
    /// are runs like any other (rows on disk, in `runs`). On the simulator's slowly mixing
    /// cells, 10 made the printed δ the real spread (`analysis/study/rare_event_spread.md`).
    #[serde(
        default = "default_moves_per_sample",
        skip_serializing_if = "is_one_move"
    )]
    pub moves_per_sample: u32,
}

impl std::fmt::Debug for SubsetSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("SubsetSettings");
        d.field("level_probability", &self.level_probability)
            .field("samples_per_level", &self.samples_per_level)
            .field("max_levels", &self.max_levels)
            .field("correlation", &self.correlation)
            .field("target_acceptance", &self.target_acceptance);
        if !is_whole_block(&self.block_fraction) {
            d.field("block_fraction", &self.block_fraction);
        }
        if !is_one_move(&self.moves_per_sample) {
            d.field("moves_per_sample", &self.moves_per_sample);
        }
        d.finish()
    }
}

fn default_block_fraction() -> f64 {
    1.0
}

/// Whether the move is the whole-vector default (kept out of identities and state files, so
/// that experiments written before the setting existed keep their hash).
fn is_whole_block(f: &f64) -> bool {
    *f == 1.0
}

fn default_moves_per_sample() -> u32 {
    1
}

/// Whether every move is recorded (the default, kept out of identities and state files as
/// `block_fraction`'s).
fn is_one_move(k: &u32) -> bool {
    *k == 1
}

fn default_level_probability() -> f64 {
    0.1
}
fn default_samples_per_level() -> u64 {
    1000
}
fn default_max_levels() -> u32 {
    12
}
fn default_correlation() -> f64 {
    0.8
}
fn default_target_acceptance() -> f64 {
    0.44
}

impl Default for SubsetSettings {
    fn default() -> Self {
        SubsetSettings {
            level_probability: default_level_probability(),
            samples_per_level: default_samples_per_level(),
            max_levels: default_max_levels(),
            correlation: default_correlation(),
            target_acceptance: default_target_acceptance(),
            block_fraction: default_block_fraction(),
            moves_per_sample: default_moves_per_sample(),
        }
    }
}

impl SubsetSettings {
    /// Check every parameter; the error names it.
    pub fn validate(&self) -> Result<(), ParamError> {
        let p0 = self.level_probability;
        if !(p0 > 0.0 && p0 <= 0.5) {
            return Err(ParamError::new(
                "level_probability",
                format!("{p0} is outside (0, 0.5]; 0.1 is the usual choice"),
            ));
        }
        let n = self.samples_per_level;
        if n > MAX_SAMPLES_PER_LEVEL {
            return Err(ParamError::new(
                "samples_per_level",
                format!(
                    "{n} is more than {MAX_SAMPLES_PER_LEVEL}; 1000 to 10 000 is the usual range"
                ),
            ));
        }
        let chains = n as f64 * p0;
        if chains.fract().abs() > 1e-9 || chains < 2.0 || !n.is_multiple_of(chains.round() as u64) {
            // Numbers as the user would write them (1e-300, not 300 zeros; 0.3, not
            // 0.30000000000000004).
            let short = |v: f64| crate::text::shortest(crate::text::tidy(v));
            return Err(ParamError::new(
                "samples_per_level",
                format!("{n} × level_probability {} = {} chains; it must be a whole number of at least 2 that divides {n} (e.g. 1000 with 0.1)", short(p0), short(chains)),
            ));
        }
        if self.max_levels < 1 || self.max_levels > 64 {
            return Err(ParamError::new(
                "max_levels",
                format!("{} is outside 1..=64", self.max_levels),
            ));
        }
        if !(self.correlation >= 0.0 && self.correlation < 1.0) {
            return Err(ParamError::new(
                "correlation",
                format!("{} is outside [0, 1)", self.correlation),
            ));
        }
        if !(self.target_acceptance >= 0.0 && self.target_acceptance < 1.0) {
            return Err(ParamError::new(
                "target_acceptance",
                format!(
                    "{} is outside [0, 1); 0.44 is the usual target, 0 turns adaptation off",
                    self.target_acceptance
                ),
            ));
        }
        if !(self.block_fraction > 0.0 && self.block_fraction <= 1.0) {
            return Err(ParamError::new(
                "block_fraction",
                format!(
                    "{} is outside (0, 1]; 1 moves every input, 0.1 a tenth of the run at a time",
                    self.block_fraction
                ),
            ));
        }
        if !(1..=MAX_MOVES_PER_SAMPLE).contains(&self.moves_per_sample) {
            return Err(ParamError::new(
                "moves_per_sample",
                format!(
                    "{} is outside 1..={MAX_MOVES_PER_SAMPLE}; 1 records every move, 5 every fifth",
                    self.moves_per_sample
                ),
            ));
        }
        Ok(())
    }

    /// N_c: chains per level (= seeds).
    pub fn chains(&self) -> usize {
        (self.samples_per_level as f64 * self.level_probability).round() as usize
    }

    /// N_s: steps per chain.
    pub fn steps(&self) -> usize {
        self.samples_per_level as usize / self.chains()
    }

    /// Runs of level `level`: N at level 0, N·K above (K = `moves_per_sample`).
    pub fn level_runs(&self, level: u32) -> u64 {
        match level {
            0 => self.samples_per_level,
            _ => self.samples_per_level * self.moves_per_sample as u64,
        }
    }

    /// The index of level `level`'s first point: the runs of the levels below.
    pub fn level_start(&self, level: u32) -> u64 {
        match level {
            0 => 0,
            _ => self.level_runs(0) + (level as u64 - 1) * self.level_runs(1),
        }
    }

    /// The most points one cell can use: its `max_levels` levels' runs (N per level when
    /// every move is recorded).
    pub fn max_runs(&self) -> u64 {
        self.level_start(self.max_levels)
    }
}

/// The most samples per level `samples_per_level` may ask for (so that a cell's run count,
/// at most this × `MAX_MOVES_PER_SAMPLE` × 64 levels, and its repetitions' fit in a run id).
pub const MAX_SAMPLES_PER_LEVEL: u64 = 1_000_000_000;

/// The most moves per recorded sample `moves_per_sample` may ask for.
pub const MAX_MOVES_PER_SAMPLE: u32 = 100;

/// Errors of the state machine (a caller's misuse, reported rather than panicking).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SubsetError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("{given} values of g for a batch of {expected} points")]
    BatchSize { given: usize, expected: usize },
    #[error("no batch is waiting for its g values")]
    NoBatch,
}

/// A point to evaluate.
#[derive(Clone, Debug)]
pub struct Point {
    /// Index within the cell: `level_start(level) + k` (`level · N + k` when every move is
    /// recorded; the `run_seed` index of its normals).
    pub index: u64,
    pub level: u32,
    /// The chain (level ≥ 1) or, at level 0, the point's batch slot.
    pub chain: u32,
    /// Step within its chain (level ≥ 1), or the batch at level 0.
    pub step: u32,
    /// The index of the state the move started from (level ≥ 1).
    pub parent: Option<u64>,
    /// The point in standard normal space.
    pub z: Arc<[f64]>,
}

/// One level of the estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubsetLevel {
    pub level: u32,
    /// The event the level's samples were drawn in: `g ≤ threshold` (+∞ at level 0).
    #[serde(with = "super::json::float")]
    pub threshold: f64,
    /// The threshold the level's samples estimate the probability of (0 at the last level).
    pub next_threshold: f64,
    /// P̂ of `g ≤ next_threshold` given `g ≤ threshold`.
    pub conditional_probability: f64,
    /// The chains' correlation factor γ.
    pub gamma: f64,
    /// δ of the level's P̂ (∞ when it is 0).
    #[serde(with = "super::json::float")]
    pub cov: f64,
    /// Fraction of chain moves accepted (level ≥ 1; NaN at level 0).
    #[serde(with = "super::json::float")]
    pub acceptance: f64,
    /// ρ of the move, averaged over the level's steps (NaN at level 0).
    #[serde(with = "super::json::float")]
    pub correlation: f64,
    /// Samples with `g ≤ 0` in the level.
    pub failures: u64,
    /// Runs spent on the level.
    pub runs: u64,
    /// `g` quantiles of the level's samples: 5 %, 25 %, 50 %, 75 %, 95 %.
    #[serde(with = "super::json::floats")]
    pub g_quantiles: [f64; 5],
    /// δ of p̂ up to this level from the genealogy of the level's samples below
    /// `next_threshold`, and how many distinct level-0 ancestors they have
    /// ([`super::estimate::genealogy_cov`]). Absent in state files written before 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub genealogy: Option<GenealogyCov>,
}

/// The estimate so far (final once [`Subset::is_done`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubsetEstimate {
    /// p̂ (with an unreached target: the bound Π P̂_ℓ · (failures of the last level)/N, which
    /// may be 0).
    pub probability: f64,
    /// δ = √(Σ δ_ℓ²).
    #[serde(with = "super::json::float")]
    pub cov: f64,
    /// δ of p̂ from the genealogy of the last level, and the distinct level-0 ancestors it
    /// rests on ([`super::estimate::genealogy_cov`]): the δ to print, since it also counts
    /// the correlation between levels that `cov` leaves out. Absent in state files written
    /// before 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub genealogy: Option<GenealogyCov>,
    /// Whether a level reached `g ≤ 0` with at least N_c samples (the estimate is then
    /// complete); false when `max_levels` ran out or the thresholds stopped falling.
    pub reached: bool,
    /// Why the search stopped (`None` while it runs): [`StopReason::Reached`] exactly when
    /// `reached`, else [`StopReason::MaxLevels`] or [`StopReason::Stalled`].
    pub stopped: Option<StopReason>,
    pub levels: Vec<SubsetLevel>,
    pub runs: u64,
    /// Runs plain Monte Carlo needs for the same δ: (1 − p̂)/(p̂ δ²).
    #[serde(with = "super::json::float")]
    pub monte_carlo_runs: f64,
}

impl SubsetEstimate {
    /// With no failure in the last level: the estimated probability of the last event
    /// reached, P(g ≤ b) = Π of the levels' conditional probabilities before the last. The
    /// failure event g ≤ 0 lies inside it, so p is at most that (an estimate of a bound, with
    /// the levels' δ; no factor for the last level's zero count is claimed, because a search
    /// that stalled had chains that stopped moving, whose zero is not N independent draws).
    pub fn last_event_probability(&self) -> f64 {
        let levels = &self.levels;
        levels[..levels.len().saturating_sub(1)]
            .iter()
            .map(|l| l.conditional_probability)
            .product()
    }
}

/// A level's sample: its `g`, the index of the state, its level-0 ancestor, its vector.
#[derive(Clone, Debug)]
struct Sample {
    g: f64,
    index: u64,
    /// The level-0 point the sample descends from (its own index at level 0).
    root: u64,
    z: Arc<[f64]>,
}

/// The state machine (see the module doc).
#[derive(Debug)]
pub struct Subset {
    settings: SubsetSettings,
    dims: usize,
    seed: u64,
    level: u32,
    /// The event the current level samples in (+∞ at level 0).
    threshold: f64,
    /// Batches of the current level observed.
    batch: usize,
    /// The chains' current states (level ≥ 1).
    chains: Vec<Sample>,
    /// The level's samples' `g`, step-major.
    level_g: Vec<f64>,
    /// The level's samples' level-0 ancestors, as `level_g`.
    level_root: Vec<u64>,
    /// The level's N_c smallest samples so far, ascending by (g, index).
    best: Vec<Sample>,
    accepted: u64,
    /// σ = √(1 − ρ²) of the move now, and the sum of ρ over the level's steps.
    sigma: f64,
    rho_sum: f64,
    pending: Option<Vec<Point>>,
    levels: Vec<SubsetLevel>,
    stopped: Option<StopReason>,
    /// Leading coordinates every move changes, whatever the block ([`Subset::always_moving`]).
    always_moved: usize,
    /// Whether points carry their vectors (false: [`Subset::without_vectors`]).
    vectors: bool,
}

impl Subset {
    /// The algorithm for `dims` inputs with its normals seeded by `seed`.
    pub fn new(settings: SubsetSettings, dims: usize, seed: u64) -> Result<Subset, SubsetError> {
        settings.validate()?;
        if dims == 0 {
            return Err(ParamError::new("dims", "no random inputs to move").into());
        }
        let rho = settings.correlation;
        Ok(Subset {
            sigma: (1.0 - rho * rho).sqrt(),
            rho_sum: 0.0,
            best: Vec::with_capacity(settings.chains() + 1),
            settings,
            dims,
            seed,
            level: 0,
            threshold: f64::INFINITY,
            batch: 0,
            chains: vec![],
            level_g: vec![],
            level_root: vec![],
            accepted: 0,
            pending: None,
            levels: vec![],
            stopped: None,
            always_moved: 0,
            vectors: true,
        })
    }

    /// The same algorithm, its points without their vectors (an empty `z`): for replaying
    /// recorded `g` values only, as verification does. Every decision (acceptance, the levels'
    /// best samples, the lines of descent, the indices) depends on the `g` values and indices
    /// alone, so the estimate is the same to the bit, without drawing `dims` normals per point.
    pub fn without_vectors(mut self) -> Subset {
        self.vectors = false;
        self
    }

    /// The same algorithm with its first `n` coordinates moved at every step (the random axes,
    /// which are few and not ordered in time), the block move windowing only the rest.
    pub fn always_moving(mut self, n: usize) -> Subset {
        self.always_moved = n.min(self.dims);
        self
    }

    /// The coordinates `[lo, hi)` that point `index`'s move windows (besides the always-moved
    /// ones): all of them for the whole-vector move, else a window of `block_fraction` of the
    /// rest at a start drawn from the point's seed (a stream apart from its normals').
    fn window(&self, index: u64) -> (usize, usize) {
        let (fixed, f) = (self.always_moved, self.settings.block_fraction);
        let n = self.dims - fixed;
        if f >= 1.0 || n == 0 {
            return (fixed, self.dims);
        }
        let w = ((f * n as f64).ceil() as usize).clamp(1, n);
        const WINDOW_STREAM: u64 = 0x5EED_B10C_0000_0001;
        let draw = crate::seeds::splitmix64(run_seed(self.seed, index) ^ WINDOW_STREAM);
        let start = fixed + (draw % (n - w + 1) as u64) as usize;
        (start, start + w)
    }

    pub fn settings(&self) -> &SubsetSettings {
        &self.settings
    }

    /// Standard normal inputs per point.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// The seed the points' normals derive from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Whether the estimate is final.
    /// The level in flight (0: plain Monte Carlo).
    pub fn level(&self) -> u32 {
        self.level
    }

    pub fn is_done(&self) -> bool {
        self.stopped.is_some()
    }

    /// The event the current level samples in: `g ≤ threshold` (+∞ at level 0).
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The next N_c points to evaluate (the same batch again until it is observed); `None`
    /// once done. Level 0 gives N/N_c batches of independent points, each later level N_s
    /// batches, one step of every chain each.
    pub fn next_batch(&mut self) -> Option<&[Point]> {
        if self.stopped.is_some() {
            return None;
        }
        if self.pending.is_none() {
            let nc = self.settings.chains();
            let base = self.settings.level_start(self.level);
            let (rho, s) = self.step_coefficients();
            let points = (0..nc)
                .map(|c| {
                    let index = base + (self.batch * nc + c) as u64;
                    let parent = self.chains.get(c).map(|state| state.index);
                    if !self.vectors {
                        let z: Arc<[f64]> = Arc::from([]);
                        return self.point(index, c, parent, z);
                    }
                    let xi = stream_normals(run_seed(self.seed, index), self.dims);
                    let z = match self.chains.get(c) {
                        None => xi,
                        Some(state) => {
                            let (lo, hi) = self.window(index);
                            let moved = |j: usize| j < self.always_moved || (lo..hi).contains(&j);
                            let z = state.z.iter().zip(&xi).enumerate().map(|(j, (z, x))| {
                                if moved(j) {
                                    rho * z + s * x
                                } else {
                                    *z
                                }
                            });
                            z.collect()
                        }
                    };
                    self.point(index, c, parent, z.into())
                })
                .collect();
            self.pending = Some(points);
        }
        self.pending.as_deref()
    }

    /// Point `index` of chain (or slot) `c` in the batch being made.
    fn point(&self, index: u64, c: usize, parent: Option<u64>, z: Arc<[f64]>) -> Point {
        Point {
            index,
            level: self.level,
            chain: c as u32,
            step: self.batch as u32,
            parent,
            z,
        }
    }

    /// (ρ, σ = √(1 − ρ²)) of the next move.
    fn step_coefficients(&self) -> (f64, f64) {
        let s = self.sigma;
        ((1.0 - s * s).sqrt(), s)
    }

    /// The `g` of the last batch's points, in its order. A NaN `g` (a run that could not be
    /// scored) counts as a failure, like `margin_m`'s −∞.
    pub fn observe(&mut self, g: &[f64]) -> Result<(), SubsetError> {
        let points = self.pending.take().ok_or(SubsetError::NoBatch)?;
        if g.len() != points.len() {
            let expected = points.len();
            self.pending = Some(points);
            return Err(SubsetError::BatchSize {
                given: g.len(),
                expected,
            });
        }
        let moved = !self.chains.is_empty();
        let k = self.settings.moves_per_sample as usize;
        let recorded = !moved || (self.batch + 1).is_multiple_of(k);
        let accepted_before = self.accepted;
        if moved {
            self.rho_sum += self.step_coefficients().0;
        }
        for (c, (p, &g)) in points.into_iter().zip(g).enumerate() {
            let g = if g.is_nan() { f64::NEG_INFINITY } else { g };
            let root = self.chains.get(c).map_or(p.index, |s| s.root);
            let candidate = Sample {
                g,
                index: p.index,
                root,
                z: p.z,
            };
            let state = match self.chains.get_mut(c) {
                None => candidate,
                Some(state) => {
                    if candidate.g <= self.threshold {
                        *state = candidate;
                        self.accepted += 1;
                    }
                    state.clone()
                }
            };
            if recorded {
                self.level_g.push(state.g);
                self.level_root.push(state.root);
                self.keep_best(state);
            }
        }
        self.batch += 1;
        let target = self.settings.target_acceptance;
        if moved && target > 0.0 {
            let a = (self.accepted - accepted_before) as f64 / self.settings.chains() as f64;
            let k = self.batch as f64;
            self.sigma = (self.sigma * ((a - target) / k.sqrt()).exp()).clamp(1e-3, 1.0);
        }
        let n = self.settings.samples_per_level as usize;
        if self.level_g.len() == n {
            self.finish_level();
        }
        Ok(())
    }

    /// Keep `s` if it is among the level's N_c smallest (g, index) so far.
    fn keep_best(&mut self, s: Sample) {
        let nc = self.settings.chains();
        let key = |x: &Sample| (x.g, x.index);
        if self.best.len() == nc
            && key(&s).partial_cmp(&key(&self.best[nc - 1])) != Some(std::cmp::Ordering::Less)
        {
            return;
        }
        let at = self
            .best
            .partition_point(|b| key(b).partial_cmp(&key(&s)) == Some(std::cmp::Ordering::Less));
        self.best.insert(at, s);
        self.best.truncate(nc);
    }

    /// Close the level: record it, and either stop or seed the next.
    fn finish_level(&mut self) {
        let nc = self.settings.chains();
        let n = self.level_g.len();
        let mut sorted = self.level_g.clone();
        sorted.sort_by(f64::total_cmp);
        let failures = sorted.iter().filter(|g| **g <= 0.0).count();
        let last_level = self.level + 1 == self.settings.max_levels;
        let candidate = 0.5 * (sorted[nc - 1] + sorted[nc]);
        let (next_threshold, stop) = if failures >= nc {
            (0.0, Some(StopReason::Reached))
        } else if last_level {
            (0.0, Some(StopReason::MaxLevels))
        } else if !(candidate < self.threshold) {
            (0.0, Some(StopReason::Stalled))
        } else {
            (candidate, None)
        };
        let indicators: Vec<bool> = self.level_g.iter().map(|g| *g <= next_threshold).collect();
        let chains = if self.level == 0 { n } else { nc };
        let est = level_cov(&indicators, chains);
        let genealogy = genealogy_cov(&indicators, &self.level_root, n);
        let q = |p: f64| crate::stats::quantile_sorted(&sorted, p);
        let runs = self.settings.level_runs(self.level);
        let moves = if self.level == 0 { 0.0 } else { runs as f64 };
        self.levels.push(SubsetLevel {
            level: self.level,
            threshold: self.threshold,
            next_threshold,
            conditional_probability: est.probability,
            gamma: est.gamma,
            cov: est.cov,
            acceptance: self.accepted as f64 / moves,
            correlation: self.rho_sum / (moves / nc as f64),
            failures: failures as u64,
            runs,
            g_quantiles: [q(0.05), q(0.25), q(0.5), q(0.75), q(0.95)],
            genealogy: Some(genealogy),
        });
        self.level_g.clear();
        self.level_root.clear();
        self.accepted = 0;
        self.rho_sum = 0.0;
        self.batch = 0;
        if let Some(s) = stop {
            self.stopped = Some(s);
            self.chains.clear();
            self.best.clear();
            return;
        }
        self.chains = std::mem::take(&mut self.best);
        self.threshold = next_threshold;
        self.level += 1;
    }

    /// The estimate from the levels closed so far.
    pub fn estimate(&self) -> SubsetEstimate {
        let probability: f64 = self
            .levels
            .iter()
            .map(|l| l.conditional_probability)
            .product();
        let cov = self
            .levels
            .iter()
            .map(|l| l.cov * l.cov)
            .sum::<f64>()
            .sqrt();
        let (reached, stopped) = (self.stopped == Some(StopReason::Reached), self.stopped);
        let runs = self.levels.iter().map(|l| l.runs).sum();
        let last = self.levels.last();
        SubsetEstimate {
            probability,
            cov,
            genealogy: last.and_then(|l| l.genealogy),
            reached,
            stopped,
            levels: self.levels.clone(),
            runs,
            monte_carlo_runs: (1.0 - probability) / (probability * cov * cov),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Run subset simulation on `g` to the end.
    fn run(
        settings: &SubsetSettings,
        dims: usize,
        seed: u64,
        g: impl Fn(&[f64]) -> f64,
    ) -> SubsetEstimate {
        let mut s = Subset::new(settings.clone(), dims, seed).unwrap();
        while let Some(batch) = s.next_batch() {
            let values: Vec<f64> = batch.iter().map(|p| g(&p.z)).collect();
            s.observe(&values).unwrap();
        }
        s.estimate()
    }

    /// Φ(−β) from libm's erfc (relative error ~1e-15 in the tail).
    fn tail(beta: f64) -> f64 {
        0.5 * libm::erfc(beta / std::f64::consts::SQRT_2)
    }

    /// `reps` runs on the linear limit state g = β − Σz/√d in `d` dimensions (p = Φ(−β)), the
    /// r-th seeded `first_seed + r`.
    fn linear_runs(
        settings: &SubsetSettings,
        (d, beta): (usize, f64),
        first_seed: u64,
        reps: u64,
    ) -> Vec<SubsetEstimate> {
        (0..reps)
            .map(|r| {
                run(settings, d, first_seed + r, |z| {
                    beta - z.iter().sum::<f64>() / (d as f64).sqrt()
                })
            })
            .collect()
    }

    /// The mean of the estimates' p̂ and their standard deviation (n − 1).
    fn mean_sd(estimates: &[SubsetEstimate]) -> (f64, f64) {
        let n = estimates.len() as f64;
        let mean = estimates.iter().map(|e| e.probability).sum::<f64>() / n;
        let ss: f64 = estimates
            .iter()
            .map(|e| (e.probability - mean).powi(2))
            .sum();
        (mean, (ss / (n - 1.0)).sqrt())
    }

    /// P(χ²_d > c) for even d: e^{−c/2} Σ_{k<d/2} (c/2)^k / k!.
    fn chi2_sf_even(c: f64, d: usize) -> f64 {
        let x = c / 2.0;
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..d / 2 {
            term *= x / k as f64;
            sum += term;
        }
        (-x).exp() * sum
    }

    /// The repeated-run validation: over `reps` independent runs, the mean estimate lies within
    /// 4 standard errors of the truth (a 6·10⁻⁵ false alarm rate per check), and the empirical
    /// δ within ±30 % of the mean estimated δ (the issue's criterion; the estimate of δ itself
    /// has a sampling error of about 1/√(2·reps) = 5 %).
    fn validate(name: &str, truth: f64, estimates: &[SubsetEstimate]) {
        validate_with(name, truth, estimates, true);
    }

    /// [`validate`], with Au & Beck's δ held to the criterion only if `au_beck` (where the
    /// chains mix slowly it treats correlated levels as independent and falls short by design).
    fn validate_with(name: &str, truth: f64, estimates: &[SubsetEstimate], au_beck: bool) {
        let reps = estimates.len() as f64;
        let (mean, sd) = mean_sd(estimates);
        let empirical_cov = sd / truth;
        let estimated_cov = estimates.iter().map(|e| e.cov).sum::<f64>() / reps;
        let genealogy = estimates
            .iter()
            .map(|e| e.genealogy.unwrap().cov)
            .sum::<f64>()
            / reps;
        let bias_se = (mean - truth) / (sd / reps.sqrt());
        let runs = estimates.iter().map(|e| e.runs).sum::<u64>() as f64 / reps;
        println!(
            "{name}: truth {truth:.4e}, mean {mean:.4e} ({bias_se:+.2} se), δ empirical {empirical_cov:.3} vs estimated {estimated_cov:.3} (genealogy {genealogy:.3}), {runs:.0} runs (plain MC for that δ: {:.2e})",
            (1.0 - truth) / (truth * empirical_cov * empirical_cov)
        );
        assert!(
            estimates.iter().all(|e| e.reached),
            "{name}: every run reaches g ≤ 0"
        );
        assert!(
            bias_se.abs() < 4.0,
            "{name}: mean {mean:e} is {bias_se:.2} se from {truth:e}"
        );
        let ratio = empirical_cov / estimated_cov;
        assert!(
            !au_beck || (0.7..=1.3).contains(&ratio),
            "{name}: δ empirical/estimated = {ratio:.3}"
        );
        let ratio = empirical_cov / genealogy;
        assert!(
            (0.7..=1.3).contains(&ratio),
            "{name}: δ empirical/genealogy = {ratio:.3}"
        );
    }

    /// A linear limit state in 100 dimensions, g = β − Σz/√d (so p = Φ(−β)), for β = 3, 4, 5:
    /// 200 independent runs each (N = 1000, p₀ = 0.1).
    #[test]
    fn linear_limit_state_matches_phi_of_minus_beta() {
        let settings = SubsetSettings::default();
        let d = 100;
        for beta in [3.0, 4.0, 5.0] {
            let estimates = linear_runs(&settings, (d, beta), 1000, 200);
            validate(&format!("linear β = {beta}"), tail(beta), &estimates);
        }
    }

    /// The block move (a window of a fifth of the coordinates per step) keeps the estimator
    /// unbiased and the genealogy's δ honest on the linear limit state in 100 dimensions,
    /// β = 4, 200 runs: each block move leaves the restricted N(0, I) invariant, so only the
    /// mixing changes. Here, where every coordinate matters alike, it mixes worse than the
    /// whole-vector move (δ 0.40 against 0.31 at the same runs: +2.7 se of O(1/N) bias, and Au &
    /// Beck's δ 0.30 falls short while the genealogy's 0.35 holds): it is for inputs ordered
    /// in time, not for these.
    #[test]
    fn block_moves_keep_the_linear_estimate_unbiased() {
        let settings = SubsetSettings {
            block_fraction: 0.2,
            ..Default::default()
        };
        let (d, beta) = (100, 4.0);
        let estimates = linear_runs(&settings, (d, beta), 3000, 200);
        validate_with("linear β = 4, block 0.2", tail(beta), &estimates, false);
    }

    /// A block move changes the always-moved prefix and one window of `ceil(f·n)` contiguous
    /// coordinates of the rest, at a start that varies from step to step, and nothing else.
    #[test]
    fn a_block_move_changes_its_window_and_the_prefix_only() {
        let settings = SubsetSettings {
            samples_per_level: 100,
            block_fraction: 0.1,
            ..Default::default()
        };
        let (d, fixed) = (53, 3);
        let mut s = Subset::new(settings, d, 9).unwrap().always_moving(fixed);
        let g = |z: &[f64]| 2.0 - z.iter().sum::<f64>() / (d as f64).sqrt();
        while s.level() == 0 {
            let values: Vec<f64> = s.next_batch().unwrap().iter().map(|p| g(&p.z)).collect();
            s.observe(&values).unwrap();
        }
        let parents: Vec<Arc<[f64]>> = s.chains.iter().map(|c| c.z.clone()).collect();
        let batch = s.next_batch().unwrap().to_vec();
        let mut starts = std::collections::BTreeSet::new();
        for (p, parent) in batch.iter().zip(&parents) {
            let changed: Vec<usize> = (0..d).filter(|&j| p.z[j] != parent[j]).collect();
            assert!((0..fixed).all(|j| changed.contains(&j)), "{changed:?}");
            let window: Vec<usize> = changed.iter().copied().filter(|&j| j >= fixed).collect();
            assert_eq!(window.len(), 5, "ceil(0.1 · 50) coordinates: {window:?}");
            assert_eq!(window[4] - window[0], 4, "contiguous: {window:?}");
            starts.insert(window[0]);
        }
        assert!(starts.len() > 3, "the window moves: {starts:?}");
    }

    /// A non-linear one: outside a hypersphere, g = c − Σz² in 10 dimensions, p = P(χ²₁₀ > c),
    /// at c = 40 (p ≈ 1.7·10⁻⁵).
    #[test]
    fn hypersphere_limit_state_matches_chi_square_tail() {
        let settings = SubsetSettings::default();
        let (d, c) = (10, 40.0);
        let estimates: Vec<SubsetEstimate> = (0..200)
            .map(|r| {
                run(&settings, d, 5000 + r, |z| {
                    c - z.iter().map(|v| v * v).sum::<f64>()
                })
            })
            .collect();
        validate("χ²₁₀ > 40", chi2_sf_even(c, d), &estimates);
    }

    /// Chains made to mix slowly (ρ fixed at 0.97, no adaptation) on β = 4 in 100 dimensions,
    /// 400 runs: the lines of descent merge fast. The genealogy's variance, (δ̂ p̂)², averaged
    /// over the runs, is the real variance of p̂ within ±30 % (it is unbiased there, as the
    /// SMC theory it comes from says: 0.830 against 0.766); Au & Beck's falls more than 30 %
    /// short (0.478). Its 95 % interval (t with the effective lines) holds the truth in 88 % of
    /// the runs, Au & Beck's z interval in 75 %. (The mean of δ̂ itself reads lower than the
    /// spread for such skewed estimates: a low p̂ comes with a low δ̂ p̂.)
    #[test]
    fn slow_chains_genealogy_variance_follows_the_spread() {
        let settings = SubsetSettings {
            correlation: 0.97,
            target_acceptance: 0.0,
            ..Default::default()
        };
        let (d, beta, reps) = (100, 4.0, 400);
        let estimates = linear_runs(&settings, (d, beta), 7000, reps);
        let k = reps as f64;
        let truth = tail(beta);
        let (mean, sd) = mean_sd(&estimates);
        let rms = |f: fn(&SubsetEstimate) -> f64| {
            (estimates
                .iter()
                .map(|e| (f(e) * e.probability).powi(2))
                .sum::<f64>()
                / k)
                .sqrt()
                / mean
        };
        let genealogy = rms(|e| e.genealogy.unwrap().cov);
        let au_beck = rms(|e| e.cov);
        let covered = |f: &dyn Fn(&SubsetEstimate) -> Option<(f64, f64)>| {
            estimates
                .iter()
                .filter(|e| f(e).is_some_and(|(lo, hi)| (lo..=hi).contains(&truth)))
                .count() as f64
                / k
        };
        let g_cover =
            covered(&|e| genealogy_interval(e.probability, e.genealogy.unwrap().cov, 1000, 0.95));
        let z = 1.959_963_984_540_054;
        let ab_cover = covered(&|e| {
            Some((
                e.probability * (-z * e.cov).exp(),
                e.probability * (z * e.cov).exp(),
            ))
        });
        println!("slow chains: mean {mean:.3e} (truth {truth:.3e}), δ empirical {:.3}, rms genealogy {genealogy:.3}, rms Au & Beck {au_beck:.3}; truth covered: genealogy {g_cover:.3}, Au & Beck {ab_cover:.3}", sd / mean);
        assert!((mean - truth).abs() < 4.0 * sd / k.sqrt(), "{mean:e}");
        let empirical = sd / mean;
        assert!(
            (0.7..=1.3).contains(&(genealogy / empirical)),
            "genealogy {genealogy}"
        );
        assert!(au_beck / empirical < 0.7, "Au & Beck {au_beck}");
        assert!(
            g_cover >= 0.85 && g_cover >= ab_cover + 0.1,
            "{g_cover} vs {ab_cover}"
        );
    }

    /// Thinning on the slow chains of the test above (ρ fixed at 0.97, β = 4, 100 dimensions),
    /// 200 runs each: recording every fourth move keeps the estimate unbiased, narrows its
    /// spread, and brings the mean printed δ itself (not only its variance) within ±30 % of the
    /// spread, which every-move recording misses there.
    #[test]
    fn thinning_narrows_slow_chains_and_their_printed_spread_follows() {
        let (d, beta, reps) = (100, 4.0, 200);
        let spread = |k: u32| {
            let settings = SubsetSettings {
                correlation: 0.97,
                target_acceptance: 0.0,
                moves_per_sample: k,
                ..Default::default()
            };
            let estimates = linear_runs(&settings, (d, beta), 11_000, reps);
            let n = reps as f64;
            let (mean, sd) = mean_sd(&estimates);
            let printed = estimates
                .iter()
                .map(|e| e.genealogy.unwrap().cov)
                .sum::<f64>()
                / n;
            println!(
                "K = {k}: mean {mean:.3e}, δ empirical {:.3}, mean printed {printed:.3}",
                sd / mean
            );
            assert!(
                (mean - tail(beta)).abs() < 4.0 * sd / n.sqrt(),
                "K = {k}: {mean:e}"
            );
            (sd / mean, printed)
        };
        let (every, every_printed) = spread(1);
        let (thinned, thinned_printed) = spread(4);
        assert!(thinned < 0.8 * every, "{thinned} vs {every}");
        assert!(
            (0.7..=1.3).contains(&(thinned / thinned_printed)),
            "{thinned} vs {thinned_printed}"
        );
        println!("ratio every move {:.3}", every / every_printed);
    }

    /// With K moves per sample, levels ≥ 1 spend N·K runs in N_s·K steps, the indices run
    /// without gaps from 0 to the runs spent (below `max_runs`), and K = 1 is the index layout
    /// `level · N + k`.
    #[test]
    fn thinned_levels_count_every_move() {
        let s = SubsetSettings {
            samples_per_level: 100,
            moves_per_sample: 3,
            ..Default::default()
        };
        assert_eq!(s.max_runs(), 100 + 11 * 300);
        assert_eq!(SubsetSettings::default().level_start(5), 5000);
        let mut m = Subset::new(s.clone(), 4, 2).unwrap();
        let mut indices = vec![];
        while let Some(batch) = m.next_batch() {
            indices.extend(batch.iter().map(|p| (p.index, p.level, p.step)));
            let g: Vec<f64> = batch.iter().map(|p| 3.0 - p.z[0]).collect();
            m.observe(&g).unwrap();
        }
        let e = m.estimate();
        assert!(e.reached && e.levels.len() >= 2, "{e:?}");
        assert_eq!(e.levels[0].runs, 100);
        assert!(e.levels[1..].iter().all(|l| l.runs == 300));
        assert_eq!(e.runs, indices.len() as u64);
        assert!(indices.iter().enumerate().all(|(i, p)| p.0 == i as u64));
        let steps = indices.iter().filter(|p| p.1 == 1).map(|p| p.2).max();
        assert_eq!(steps, Some(3 * 10 - 1), "N_s·K steps per chain");
        assert!(e.levels[1..]
            .iter()
            .all(|l| l.acceptance > 0.0 && l.acceptance < 1.0));
    }

    /// A replay without vectors, fed the `g` values a run with them saw, makes the same points
    /// (indices, chains, steps, parents) and the same estimate to the bit, thinned or not.
    #[test]
    fn a_replay_without_vectors_is_the_same_algorithm() {
        for k in [1, 2] {
            let settings = SubsetSettings {
                samples_per_level: 100,
                moves_per_sample: k,
                ..Default::default()
            };
            let mut full = Subset::new(settings.clone(), 6, 4).unwrap();
            let mut bare = Subset::new(settings, 6, 4).unwrap().without_vectors();
            let key = |p: &Point| (p.index, p.level, p.chain, p.step, p.parent);
            while let Some(batch) = full.next_batch() {
                let want: Vec<_> = batch.iter().map(key).collect();
                let g: Vec<f64> = batch.iter().map(|p| 3.0 - p.z[0] - p.z[5]).collect();
                let got = bare.next_batch().expect("the replay is not done early");
                assert!(got.iter().all(|p| p.z.is_empty()));
                assert_eq!(got.iter().map(key).collect::<Vec<_>>(), want);
                full.observe(&g).unwrap();
                bare.observe(&g).unwrap();
            }
            assert!(bare.next_batch().is_none());
            let (a, b) = (full.estimate(), bare.estimate());
            assert!(a.reached && a.levels.len() >= 2, "{a:?}");
            assert_eq!(
                serde_json::to_string(&a).unwrap(),
                serde_json::to_string(&b).unwrap()
            );
        }
    }

    /// The checks can fail: a probability off by 30 % is rejected.
    #[test]
    fn validation_rejects_a_biased_estimate() {
        let settings = SubsetSettings::default();
        let estimates: Vec<SubsetEstimate> = (0..50)
            .map(|r| {
                run(&settings, 20, r, |z| {
                    3.0 - z.iter().sum::<f64>() / 20f64.sqrt()
                })
            })
            .collect();
        let r = std::panic::catch_unwind(|| validate("biased", tail(3.0) * 1.3, &estimates));
        assert!(r.is_err());
    }

    /// A pure function of (seed, g values): the same run twice gives the same bits, another
    /// seed other numbers; points are drawn in the documented index layout.
    #[test]
    fn the_estimate_is_a_pure_function_of_the_seed() {
        let s = SubsetSettings {
            samples_per_level: 200,
            ..Default::default()
        };
        let g = |z: &[f64]| 3.5 - z[0] - 0.5 * z[1];
        let a = run(&s, 3, 9, g);
        let b = run(&s, 3, 9, g);
        assert_eq!(a.probability.to_bits(), b.probability.to_bits());
        assert_eq!(a.cov.to_bits(), b.cov.to_bits());
        assert_ne!(a.probability, run(&s, 3, 10, g).probability);
        let mut m = Subset::new(s.clone(), 3, 9).unwrap();
        let first = m.next_batch().unwrap()[0].clone();
        assert_eq!(first.index, 0);
        assert_eq!(&first.z[..], &stream_normals(run_seed(9, 0), 3)[..]);
    }

    /// The level structure: N runs per level, conditional probabilities p₀ before the last (a
    /// little more when the N_c-th smallest `g` is a state a rejected move repeated: the tie
    /// sits on the threshold), thresholds falling to 0.
    #[test]
    fn levels_are_nested_and_counted() {
        let s = SubsetSettings::default();
        let e = run(&s, 5, 3, |z| 4.0 - z[0]);
        assert!(e.reached);
        assert!(e.levels.len() >= 4, "{e:?}");
        for w in e.levels.windows(2) {
            assert!(w[1].threshold < w[0].threshold);
            assert_eq!(w[0].next_threshold, w[1].threshold);
            let p = w[0].conditional_probability;
            assert!((0.1..0.12).contains(&p), "{p}");
        }
        assert_eq!(e.levels.last().unwrap().next_threshold, 0.0);
        assert_eq!(e.runs, 1000 * e.levels.len() as u64);
        assert!(e.levels[1..]
            .iter()
            .all(|l| l.acceptance > 0.05 && l.acceptance < 0.95));
    }

    /// An unreachable target stops at max_levels with the bound it gives, and a `g` that does
    /// not vary stops as stalled; neither panics.
    #[test]
    fn unreached_targets_are_reported() {
        let s = SubsetSettings {
            max_levels: 2,
            ..Default::default()
        };
        let e = run(&s, 2, 1, |z| 10.0 - z[0]);
        assert!(!e.reached && e.stopped == Some(StopReason::MaxLevels));
        assert_eq!(e.probability, 0.0);
        let e = run(&SubsetSettings::default(), 2, 1, |z| {
            if z[0] > 1.0 {
                1.0
            } else {
                2.0
            }
        });
        assert!(!e.reached, "{e:?}");
        assert_eq!(e.stopped, Some(StopReason::Stalled));
    }

    /// Bad settings and misuse are errors naming the parameter.
    #[test]
    fn bad_settings_are_errors() {
        let bad = |f: fn(&mut SubsetSettings)| {
            let mut s = SubsetSettings::default();
            f(&mut s);
            match Subset::new(s, 3, 1).unwrap_err() {
                SubsetError::Param(p) => p.param,
                e => panic!("{e}"),
            }
        };
        assert_eq!(bad(|s| s.level_probability = 0.7), "level_probability");
        assert_eq!(bad(|s| s.samples_per_level = 15), "samples_per_level");
        assert_eq!(bad(|s| s.samples_per_level = 10), "samples_per_level");
        assert_eq!(bad(|s| s.correlation = 1.0), "correlation");
        assert_eq!(bad(|s| s.max_levels = 0), "max_levels");
        assert_eq!(bad(|s| s.moves_per_sample = 0), "moves_per_sample");
        assert_eq!(bad(|s| s.moves_per_sample = 101), "moves_per_sample");
        assert_eq!(
            bad(|s| s.samples_per_level = 2_000_000_000_000_000_000),
            "samples_per_level"
        );
        let mut m = Subset::new(SubsetSettings::default(), 1, 1).unwrap();
        assert_eq!(m.observe(&[1.0]), Err(SubsetError::NoBatch));
        m.next_batch();
        assert!(matches!(
            m.observe(&[1.0]),
            Err(SubsetError::BatchSize { .. })
        ));
    }
}
