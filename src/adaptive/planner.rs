//! The planner: which runs round `k` adds, from the tallies of rounds `0..k` alone.
//!
//! A *cell* is a grid point × controller. Every cell of the coarse grid starts with
//! `round_replicates` runs; after each round an undecided cell that has not reached
//! `max_replicates` gets `round_replicates` more (capped there). With a boundary search, the
//! refined axis lives on a dyadic lattice (each coarse interval split into `2^depth` steps, see
//! [`Design`]): along each *line* (a controller and one combination of the other grid axes),
//! wherever two neighbouring points are decided on opposite sides of the threshold and lie more
//! than the tolerance apart, their midpoint joins the line with `round_replicates` runs.
//! A midpoint that ends undecided (at `max_replicates`) stays so: it is reported, never
//! guessed, and the search goes on between it and its decided neighbours, so the table gives
//! the last value decided below and the first decided above as close to the boundary as
//! `max_replicates` can decide, with the undecided values between them.
//!
//! Run ids and seeds are those of [`crate::experiment::Plan::run_spec`] with the lattice as the
//! axis's values and `max_replicates` replicates per point, so they are a pure function of a
//! point's coordinates, its controller and the replicate index — not of the round that
//! scheduled the run. Replicate `r` of a point has one seed for every controller (paired).

use super::settings::{AdaptiveSettings, StopRule};
use crate::stats::sequential::Decision;
use crate::text::Num;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The shape an adaptive plan works on.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    pub settings: AdaptiveSettings,
    /// Controllers of the plan (cells per grid point).
    pub controllers: u64,
    /// Values per grid axis, in grid order (the refined axis counted on its lattice).
    pub axis_lengths: Vec<u64>,
    pub refine: Option<RefinedAxis>,
}

/// The refined axis: its position in the grid, and its lattice.
#[derive(Clone, Debug, PartialEq)]
pub struct RefinedAxis {
    /// Index into the plan's grid axes.
    pub index: usize,
    /// Each coarse interval is split into `2^depth` lattice steps: the smallest depth at which
    /// the widest coarse interval's step is within the tolerance.
    pub depth: u32,
    /// The lattice's values, ascending; coarse value `i` is at position `i · 2^depth`.
    pub values: Vec<f64>,
    /// The coarse values as written.
    pub coarse: Vec<f64>,
}

impl RefinedAxis {
    /// The lattice over ascending `coarse` values for bracket `tolerance`: the depth and the
    /// values `v_i + (v_{i+1} − v_i) · m / 2^depth`, rounded by `tidy`. `Err` names the
    /// problem.
    pub fn new(
        index: usize,
        coarse: Vec<f64>,
        tolerance: f64,
        tidy: impl Fn(f64) -> f64,
    ) -> Result<RefinedAxis, String> {
        if coarse.len() < 2 {
            return Err("needs at least two values to search between".into());
        }
        if coarse.windows(2).any(|w| !(w[1] > w[0])) {
            return Err("its values must be strictly increasing to search between them".into());
        }
        let widest = coarse.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let mut depth = 0u32;
        while widest / f64::from(1u32 << depth) > tolerance * (1.0 + 1e-9) {
            depth += 1;
            if depth > 20 {
                return Err(format!(
                    "a tolerance of {} splits the widest interval ({}) more than 2^20 times; use a coarser tolerance or a finer grid",
                    Num(tolerance),
                    Num(widest)
                ));
            }
        }
        let steps = 1u64 << depth;
        let mut values = Vec::with_capacity((coarse.len() - 1) * steps as usize + 1);
        for w in coarse.windows(2) {
            for m in 0..steps {
                values.push(if m == 0 {
                    w[0]
                } else {
                    tidy(w[0] + (w[1] - w[0]) * (m as f64 / steps as f64))
                });
            }
        }
        values.push(*coarse.last().expect("two values"));
        Ok(RefinedAxis {
            index,
            depth,
            values,
            coarse,
        })
    }

    fn steps(&self) -> u64 {
        1 << self.depth
    }
}

/// Runs and failures of one cell so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tally {
    pub runs: u64,
    pub failures: u64,
}

/// Tallies by `(grid_index, controller index)`.
pub type Tallies = BTreeMap<(u64, u64), Tally>;

/// Where a cell stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellState {
    /// Shown below the threshold.
    Below,
    /// Shown above the threshold.
    Above,
    /// The interval is within the half-width asked for.
    Narrow,
    /// Not yet decided; more runs to come.
    Open,
    /// Reached `max_replicates` undecided.
    Undecided,
}

impl CellState {
    /// Whether the cell takes no more runs.
    pub fn is_final(self) -> bool {
        self != CellState::Open
    }

    /// How tables print it.
    pub fn label(self) -> &'static str {
        match self {
            CellState::Below => "below",
            CellState::Above => "above",
            CellState::Narrow => "narrow",
            CellState::Open => "open",
            CellState::Undecided => "undecided",
        }
    }
}

/// The runs one round adds: cell by cell, replicates `from..to`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RoundPlan {
    pub round: u64,
    /// Replicates per grid point in the run-id layout (`max_replicates`).
    pub replicates_per_point: u64,
    pub controllers: u64,
    /// Sorted by grid index, then controller.
    pub cells: Vec<RoundCell>,
}

/// Replicates `from..to` of one cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RoundCell {
    pub grid_index: u64,
    pub controller: u64,
    pub from: u64,
    pub to: u64,
}

impl RoundPlan {
    /// Runs in the round.
    pub fn runs(&self) -> u64 {
        self.cells.iter().map(|c| c.to - c.from).sum()
    }

    /// The round's run ids, ascending (the order its shards and chunks take them, as a plain
    /// sweep's: a part's rows stay sorted by run id, and a sample's controllers stay adjacent).
    pub fn run_ids(&self) -> Vec<u64> {
        let (r, nc) = (self.replicates_per_point, self.controllers);
        let mut ids: Vec<u64> = self
            .cells
            .iter()
            .flat_map(|c| (c.from..c.to).map(move |k| (c.grid_index * r + k) * nc + c.controller))
            .collect();
        ids.sort_unstable();
        ids
    }

    /// The `j`-th of [`RoundPlan::run_ids`] (builds the list: for occasional look-ups).
    pub fn run_id(&self, j: u64) -> Option<u64> {
        self.run_ids().get(j as usize).copied()
    }
}

impl Design {
    /// The state of a cell with `t`.
    pub fn state(&self, t: Tally) -> CellState {
        let s = &self.settings;
        let cs = s.sequence();
        let decided = match s.rule {
            StopRule::Decide { threshold, .. } => match cs.decide(t.failures, t.runs, threshold) {
                Decision::Below => Some(CellState::Below),
                Decision::Above => Some(CellState::Above),
                Decision::Undecided => None,
            },
            StopRule::Halfwidth { halfwidth, .. } => {
                let (lo, hi) = cs.interval(t.failures, t.runs);
                let p = if t.runs == 0 {
                    0.5
                } else {
                    t.failures as f64 / t.runs as f64
                };
                (t.runs > 0 && (p - lo).max(hi - p) <= halfwidth).then_some(CellState::Narrow)
            }
        };
        match decided {
            Some(d) => d,
            None if t.runs >= s.max_replicates => CellState::Undecided,
            None => CellState::Open,
        }
    }

    /// Runs a cell without failures takes to become final (whole rounds, at most
    /// `max_replicates`): what a cell far below the threshold costs.
    pub fn clear_runs(&self) -> u64 {
        let s = &self.settings;
        let mut n = s.round_replicates;
        while n < s.max_replicates
            && !self
                .state(Tally {
                    runs: n,
                    failures: 0,
                })
                .is_final()
        {
            n += s.round_replicates;
        }
        n.min(s.max_replicates)
    }

    /// What a sweep may cost, in runs: `(worst, typical)`. Worst: every coarse cell and, on
    /// each line, one boundary's `depth` midpoints and `depth` more on either side of an
    /// undecided one, all reaching `max_replicates`. Typical: each
    /// coarse cell costs what a failure-free one does ([`Design::clear_runs`]), each midpoint
    /// halfway between that and `max_replicates` (the last ones sit near the threshold).
    pub fn estimate_runs(&self) -> (u64, u64) {
        let max = self.settings.max_replicates;
        let clear = self.clear_runs();
        let (coarse, depth) = match &self.refine {
            None => (self.points(), 0),
            Some(r) => (
                self.points() / self.axis_lengths[r.index] * r.coarse.len() as u64,
                r.depth as u64,
            ),
        };
        let lines = match &self.refine {
            None => 0,
            Some(r) => coarse / r.coarse.len() as u64,
        };
        let nc = self.controllers;
        let worst = nc * (coarse + 3 * lines * depth) * max;
        let typical = nc * (coarse * clear + lines * depth * (clear + max) / 2);
        (worst, typical)
    }

    /// Grid points of the design (on the lattice).
    pub fn points(&self) -> u64 {
        self.axis_lengths.iter().product()
    }

    /// Stride of grid axis `a` in the grid index (first axis slowest).
    fn stride(&self, a: usize) -> u64 {
        self.axis_lengths[a + 1..].iter().product()
    }

    /// `(line base, lattice position)` of a grid index: the base is the index with the refined
    /// coordinate set to 0. Without a refined axis every point is its own line.
    fn line_of(&self, grid_index: u64) -> (u64, u64) {
        match &self.refine {
            None => (grid_index, 0),
            Some(r) => {
                let stride = self.stride(r.index);
                let pos = grid_index / stride % self.axis_lengths[r.index];
                (grid_index - pos * stride, pos)
            }
        }
    }

    fn point_at(&self, base: u64, pos: u64) -> u64 {
        match &self.refine {
            None => base,
            Some(r) => base + pos * self.stride(r.index),
        }
    }

    /// Every line base, ascending.
    fn line_bases(&self) -> Vec<u64> {
        (0..self.points())
            .filter(|&g| self.line_of(g).1 == 0)
            .collect()
    }

    /// The points of every line for every controller: coarse positions, and every position
    /// that has runs. `(controller, base) → positions`, ascending.
    fn lines(&self, tallies: &Tallies) -> BTreeMap<(u64, u64), BTreeSet<u64>> {
        let coarse: Vec<u64> = match &self.refine {
            None => vec![0],
            Some(r) => (0..r.coarse.len() as u64).map(|i| i * r.steps()).collect(),
        };
        let mut lines = BTreeMap::new();
        for c in 0..self.controllers {
            for b in self.line_bases() {
                lines.insert((c, b), coarse.iter().copied().collect::<BTreeSet<u64>>());
            }
        }
        for &(g, c) in tallies.keys() {
            let (b, pos) = self.line_of(g);
            lines.entry((c, b)).or_default().insert(pos);
        }
        lines
    }

    /// The runs of round `round`, given the tallies of every earlier round. Empty when every
    /// cell is final and no bracket needs a midpoint: the sweep is done.
    pub fn plan_round(&self, round: u64, tallies: &Tallies) -> RoundPlan {
        let s = &self.settings;
        let mut cells = vec![];
        let tally = |g: u64, c: u64| tallies.get(&(g, c)).copied().unwrap_or_default();
        for ((c, base), positions) in self.lines(tallies) {
            let positions: Vec<u64> = positions.into_iter().collect();
            for &pos in &positions {
                let g = self.point_at(base, pos);
                let t = tally(g, c);
                if self.state(t) == CellState::Open {
                    cells.push(RoundCell {
                        grid_index: g,
                        controller: c,
                        from: t.runs,
                        to: (t.runs + s.round_replicates).min(s.max_replicates),
                    });
                }
            }
            let (Some(r), Some(tol)) = (&self.refine, s.refine.as_ref().map(|r| r.tolerance))
            else {
                continue;
            };
            for w in positions.windows(2) {
                let (a, b) = (w[0], w[1]);
                let (sa, sb) = (
                    self.state(tally(self.point_at(base, a), c)),
                    self.state(tally(self.point_at(base, b), c)),
                );
                let wide = r.values[b as usize] - r.values[a as usize] > tol * (1.0 + 1e-9);
                if brackets(sa, sb) && wide && b - a >= 2 {
                    cells.push(RoundCell {
                        grid_index: self.point_at(base, (a + b) / 2),
                        controller: c,
                        from: 0,
                        to: s.round_replicates.min(s.max_replicates),
                    });
                }
            }
        }
        cells.sort_by_key(|c| (c.grid_index, c.controller));
        RoundPlan {
            round,
            replicates_per_point: s.max_replicates,
            controllers: self.controllers,
            cells,
        }
    }

    /// The boundaries along the refined axis, per line: see [`Boundary`]. Empty without a
    /// boundary search.
    pub fn boundaries(&self, tallies: &Tallies) -> Vec<Boundary> {
        let Some(r) = &self.refine else {
            return vec![];
        };
        let mut out = vec![];
        for ((c, base), positions) in self.lines(tallies) {
            let cells: Vec<(u64, CellState, Tally)> = positions
                .iter()
                .map(|&p| {
                    let t = tallies
                        .get(&(self.point_at(base, p), c))
                        .copied()
                        .unwrap_or_default();
                    (p, self.state(t), t)
                })
                .collect();
            let runs: u64 = cells.iter().map(|x| x.2.runs).sum();
            let value = |p: u64| r.values[p as usize];
            let decided: Vec<&(u64, CellState, Tally)> = cells
                .iter()
                .filter(|x| matches!(x.1, CellState::Below | CellState::Above))
                .collect();
            let mut found = false;
            for w in decided.windows(2) {
                if w[0].1 != w[1].1 {
                    found = true;
                    out.push(Boundary {
                        controller: c,
                        line_base: base,
                        kind: BoundaryKind::Bracket,
                        from_state: w[0].1,
                        lo: Some(value(w[0].0)),
                        hi: Some(value(w[1].0)),
                        undecided_between: cells
                            .iter()
                            .filter(|x| x.0 > w[0].0 && x.0 < w[1].0)
                            .map(|x| value(x.0))
                            .collect(),
                        lo_tally: w[0].2,
                        hi_tally: w[1].2,
                        line_runs: runs,
                    });
                }
            }
            if found {
                continue;
            }
            let all_undecided_or =
                |s: CellState| !decided.is_empty() && decided.iter().all(|x| x.1 == s);
            let kind = if cells.iter().any(|x| x.1 == CellState::Open) {
                BoundaryKind::Running
            } else if all_undecided_or(CellState::Below) {
                BoundaryKind::AllBelow
            } else if all_undecided_or(CellState::Above) {
                BoundaryKind::AllAbove
            } else {
                BoundaryKind::NoDecision
            };
            out.push(Boundary {
                controller: c,
                line_base: base,
                kind,
                from_state: decided.first().map_or(CellState::Undecided, |x| x.1),
                lo: decided.first().map(|x| value(x.0)),
                hi: decided.last().map(|x| value(x.0)),
                undecided_between: cells
                    .iter()
                    .filter(|x| x.1 == CellState::Undecided)
                    .map(|x| value(x.0))
                    .collect(),
                lo_tally: decided.first().map_or_else(Tally::default, |x| x.2),
                hi_tally: decided.last().map_or_else(Tally::default, |x| x.2),
                line_runs: runs,
            });
        }
        out
    }

    /// The grid coordinates of a line's base, for naming the other axes' values.
    pub fn coords(&self, grid_index: u64) -> Vec<usize> {
        let mut coords = vec![0usize; self.axis_lengths.len()];
        let mut rest = grid_index;
        for (k, n) in self.axis_lengths.iter().enumerate().rev() {
            coords[k] = (rest % n) as usize;
            rest /= n;
        }
        coords
    }
}

/// Whether neighbours in states `a`, `b` leave a bracket worth a midpoint: decided on opposite
/// sides, or a decided cell beside one that ended undecided (the midpoint then narrows the
/// last value decided on that side towards the boundary; two undecided neighbours say
/// nothing a midpoint could decide).
fn brackets(a: CellState, b: CellState) -> bool {
    use CellState::*;
    matches!(
        (a, b),
        (Below, Above) | (Above, Below) | (Below | Above, Undecided) | (Undecided, Below | Above)
    )
}

/// What a line's search found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Neighbouring decided points on opposite sides: `lo` and `hi` bracket the boundary.
    Bracket,
    /// Every decided point is below the threshold: the boundary lies beyond the range (`hi` is
    /// the last value shown safe).
    AllBelow,
    /// Every decided point is above: no value in the range is safe (`lo` is the first shown
    /// unsafe).
    AllAbove,
    /// No point was decided.
    NoDecision,
    /// Cells are still open (the sweep is not finished).
    Running,
}

/// One boundary of one line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Controller index.
    pub controller: u64,
    /// Grid index of the line with the refined coordinate 0 (names the other axes' values).
    pub line_base: u64,
    pub kind: BoundaryKind,
    /// For a bracket: the state at `lo` (below for a rising failure rate, above for falling).
    pub from_state: CellState,
    /// For a bracket: the last decided value on `from_state`'s side; otherwise the first
    /// decided value.
    pub lo: Option<f64>,
    /// For a bracket: the first decided value on the other side; otherwise the last decided.
    pub hi: Option<f64>,
    /// Points left undecided between `lo` and `hi` (all undecided points, if no bracket).
    pub undecided_between: Vec<f64>,
    pub lo_tally: Tally,
    pub hi_tally: Tally,
    /// Runs spent on the whole line.
    pub line_runs: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adaptive::settings::Refine;

    /// A design along one axis 0.0, 0.1, …, 0.8 (refined to `tol`), one or two controllers.
    fn design(tol: f64, max: u64, controllers: u64) -> Design {
        let coarse: Vec<f64> = (0..9).map(|i| i as f64 / 10.0).collect();
        let r = RefinedAxis::new(0, coarse, tol, crate::text::tidy).unwrap();
        Design {
            settings: AdaptiveSettings {
                round_replicates: 32,
                max_replicates: max,
                rule: StopRule::Decide {
                    threshold: 0.05,
                    confidence: 0.95,
                },
                refine: Some(Refine {
                    axis: "delay_s".into(),
                    tolerance: tol,
                }),
                prior: [0.5, 9.5],
            },
            controllers,
            axis_lengths: vec![r.values.len() as u64],
            refine: Some(r),
        }
    }

    /// Run the planner to the end with every run's outcome given by `fails(x, controller,
    /// replicate)`; returns the tallies and the rounds' plans.
    fn drive(d: &Design, fails: impl Fn(f64, u64, u64) -> bool) -> (Tallies, Vec<RoundPlan>) {
        let mut t = Tallies::new();
        let mut plans = vec![];
        for k in 0..1000 {
            let p = d.plan_round(k, &t);
            if p.cells.is_empty() {
                return (t, plans);
            }
            for c in &p.cells {
                let x = d.refine.as_ref().unwrap().values[c.grid_index as usize];
                let e = t.entry((c.grid_index, c.controller)).or_default();
                assert_eq!(e.runs, c.from, "a cell's runs continue where they stopped");
                for r in c.from..c.to {
                    e.runs += 1;
                    e.failures += fails(x, c.controller, r) as u64;
                }
            }
            plans.push(p);
        }
        panic!("the search did not end");
    }

    #[test]
    fn estimates_bound_what_a_search_spends() {
        let d = design(0.01, 1024, 2);
        // 9 coarse points, depth 4 (0.1 / 16 < 0.01), one line per law; a failure-free cell
        // at 5 % clears in 96 runs (three rounds of 32).
        assert_eq!(d.clear_runs(), 96);
        let (worst, typical) = d.estimate_runs();
        assert_eq!(worst, 2 * (9 + 3 * 4) * 1024);
        assert_eq!(typical, 2 * (9 * 96 + 4 * (96 + 1024) / 2));
        let (_, plans) = drive(&d, |x, c, _| x >= [0.3371, 0.61][c as usize]);
        let spent: u64 = plans.iter().map(|p| p.runs()).sum();
        assert!(spent <= worst, "{spent} > {worst}");
    }

    #[test]
    fn the_lattice_holds_the_coarse_values_and_reaches_the_tolerance() {
        let r = RefinedAxis::new(0, vec![0.0, 0.01, 0.05], 0.001, crate::text::tidy).unwrap();
        // The widest interval, 0.04, needs 2^6 = 64 steps to get within 0.001 (2^5 gives 0.00125).
        assert_eq!(r.depth, 6);
        assert_eq!(r.values.len(), 2 * 64 + 1);
        assert_eq!(
            (r.values[0], r.values[64], r.values[128]),
            (0.0, 0.01, 0.05)
        );
        assert_eq!(r.values[96], 0.03);
        assert!(r.values.windows(2).all(|w| w[1] > w[0]));
        for bad in [vec![0.0], vec![0.0, 0.0], vec![0.2, 0.1]] {
            assert!(RefinedAxis::new(0, bad, 0.01, |v| v).is_err());
        }
        assert!(RefinedAxis::new(0, vec![0.0, 1.0], 1e-9, |v| v).is_err());
    }

    #[test]
    fn a_sharp_boundary_is_bracketed_within_the_tolerance() {
        // Every run fails at x ≥ 0.3371 for controller 0, at x ≥ 0.61 for controller 1.
        let d = design(0.01, 1024, 2);
        let edge = [0.3371, 0.61];
        let (t, plans) = drive(&d, |x, c, _| x >= edge[c as usize]);
        let b = d.boundaries(&t);
        assert_eq!(b.len(), 2, "{b:?}");
        for bd in &b {
            assert_eq!(bd.kind, BoundaryKind::Bracket);
            assert_eq!(bd.from_state, CellState::Below);
            let (lo, hi) = (bd.lo.unwrap(), bd.hi.unwrap());
            let e = edge[bd.controller as usize];
            assert!(lo < e && e <= hi, "[{lo}, {hi}] misses {e}");
            assert!(
                hi - lo <= 0.01 + 1e-12,
                "[{lo}, {hi}] wider than the tolerance"
            );
            assert!(bd.undecided_between.is_empty());
        }
        // A cell that always fails decides in one round of 32, one that never fails in three
        // (81 runs at this prior): at most (9 coarse + 5 midpoints) × 96 runs per law.
        let runs: u64 = plans.iter().map(|p| p.runs()).sum();
        assert!(runs <= 2 * 14 * 96, "{runs} runs");
        // No run is planned twice.
        let ids: Vec<u64> = plans.iter().flat_map(|p| p.run_ids()).collect();
        let unique: BTreeSet<u64> = ids.iter().copied().collect();
        assert_eq!(unique.len(), ids.len());
    }

    /// A response that is not monotone (DFL against delay: fails, is safe, fails again) is
    /// refined at every crossing the coarse values see, each bracket within the tolerance,
    /// in order along the line, alternating in direction.
    #[test]
    fn every_crossing_of_a_response_that_is_not_monotone_is_refined() {
        let d = design(0.01, 1024, 1);
        let fails = |x: f64| (0.1234..0.3456).contains(&x) || x >= 0.6789;
        let (t, _) = drive(&d, |x, _, _| fails(x));
        let b = d.boundaries(&t);
        let edges = [0.1234, 0.3456, 0.6789];
        assert_eq!(b.len(), edges.len(), "{b:?}");
        for (bd, e) in b.iter().zip(edges) {
            assert_eq!(bd.kind, BoundaryKind::Bracket);
            let (lo, hi) = (bd.lo.unwrap(), bd.hi.unwrap());
            let (a, z) = (lo.min(hi), lo.max(hi));
            assert!(a < e && e <= z, "[{a}, {z}] misses {e}");
            assert!(z - a <= 0.01 + 1e-12, "[{a}, {z}] wider than the tolerance");
            // The side at `lo` is the one the boundary leaves.
            let want = if fails(lo) {
                CellState::Above
            } else {
                CellState::Below
            };
            assert_eq!(bd.from_state, want, "{bd:?}");
        }
        assert_eq!(
            b.iter().map(|x| x.from_state).collect::<Vec<_>>(),
            vec![CellState::Below, CellState::Above, CellState::Below]
        );
    }

    #[test]
    fn a_rate_at_the_threshold_stays_undecided_and_is_never_guessed() {
        // Failure rate exactly 5 % (every 20th replicate) on [0.3, 0.5), 0 below, 100 % above.
        let d = design(0.01, 256, 1);
        let (t, _) = drive(&d, |x, _, r| {
            if x < 0.3 {
                false
            } else if x < 0.5 {
                r % 20 == 19
            } else {
                true
            }
        });
        let b = d.boundaries(&t);
        assert_eq!(b.len(), 1, "{b:?}");
        let b = &b[0];
        // The cells at 0.3 and 0.4 end undecided at max_replicates; the search closes in on
        // the plateau from both sides (to within a lattice step of 0.00625) and reports every
        // value on it as undecided.
        assert_eq!(b.kind, BoundaryKind::Bracket);
        let (lo, hi) = (b.lo.unwrap(), b.hi.unwrap());
        assert!(lo < 0.3 && 0.3 - lo <= 0.01, "last below {lo}");
        assert_eq!(hi, 0.5);
        assert!(b.undecided_between.contains(&0.3) && b.undecided_between.contains(&0.4));
        let values = &d.refine.as_ref().unwrap().values;
        for &x in &b.undecided_between {
            assert!((0.3..0.5).contains(&x), "{x} is off the plateau");
            let g = values.iter().position(|v| *v == x).unwrap();
            let tl = t[&(g as u64, 0)];
            assert_eq!(tl.runs, 256);
            assert_eq!(d.state(tl), CellState::Undecided);
        }
        assert!(0.5 - b.undecided_between.last().unwrap() <= 0.01);
    }

    #[test]
    fn plans_are_a_pure_function_of_the_tallies() {
        let d = design(0.01, 512, 2);
        let fails = |x: f64, c: u64, r: u64| (x * 1000.0) as u64 % 7 + c + r % 3 > 6;
        let (t, plans) = drive(&d, fails);
        assert_eq!(drive(&d, fails), (t, plans.clone()));
        // Re-planning round k from the tallies of rounds before k alone gives the same plan,
        // whatever order those rounds' runs are tallied in.
        let mut before = Tallies::new();
        for p in &plans {
            assert_eq!(&d.plan_round(p.round, &before), p);
            for c in p.cells.iter().rev() {
                let x = d.refine.as_ref().unwrap().values[c.grid_index as usize];
                let e = before.entry((c.grid_index, c.controller)).or_default();
                for r in (c.from..c.to).rev() {
                    e.runs += 1;
                    e.failures += fails(x, c.controller, r) as u64;
                }
            }
        }
    }

    #[test]
    fn the_halfwidth_rule_stops_at_the_width_asked_for() {
        let mut d = design(0.1, 4096, 1);
        d.settings.rule = StopRule::Halfwidth {
            halfwidth: 0.05,
            confidence: 0.95,
        };
        d.settings.refine = None;
        d.refine = None;
        d.settings.prior = [1.0, 1.0];
        d.axis_lengths = vec![3];
        let mut t = Tallies::new();
        for k in 0..200 {
            let p = d.plan_round(k, &t);
            if p.cells.is_empty() {
                break;
            }
            for c in &p.cells {
                let e = t.entry((c.grid_index, c.controller)).or_default();
                for r in c.from..c.to {
                    e.runs += 1;
                    // Rates 0 %, 10 % and 50 % at the three points.
                    e.failures += match c.grid_index {
                        0 => false,
                        1 => r % 10 == 0,
                        _ => r % 2 == 0,
                    } as u64;
                }
            }
        }
        let cs = d.settings.sequence();
        let mut runs = vec![];
        for g in 0..3 {
            let tl = t[&(g, 0)];
            assert_eq!(d.state(tl), CellState::Narrow);
            let (lo, hi) = cs.interval(tl.failures, tl.runs);
            let p = tl.failures as f64 / tl.runs as f64;
            assert!((p - lo).max(hi - p) <= 0.05);
            runs.push(tl.runs);
        }
        // A rate near 1/2 needs the most runs, 0 % the fewest.
        assert!(runs[0] < runs[1] && runs[1] < runs[2], "{runs:?}");
    }
}
