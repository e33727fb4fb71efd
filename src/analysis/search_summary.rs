//! What `summarize` says of a search directory (`[rare_event]`, `[worst_case]`, or their
//! shards), as typed data: the JSON is this serialised, and CSV and Parquet are its cell table
//! ([`super::records`]). The text tables ([`super::rare_event::table`],
//! [`super::worst_case::table`]) are for people and print the same numbers.
//!
//! A rare-event cell says what its number is: `probability` (with `probability_lo`/`_hi`)
//! only when a level reached `g ≤ 0`; otherwise `probability` is null and `upper_bound` is the
//! estimated P(g ≤ b) of the deepest event reached, `g ≤ upper_bound_threshold_m`, which holds
//! the failure event. Every non-finite value is null, never a string.

use super::records::{f64_cell, finite, opt_f64, Kind, Records};
use crate::rare::{StopReason, SubsetSettings, WorstCaseSettings};
use crate::store::dataset::Cell;
use crate::store::search_state::RareEventState;
use crate::store::search_state::WorstCaseState;
use crate::store::Status;
use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

/// The level of the printed log-normal interval p̂·exp(±z δ).
pub const CONFIDENCE: f64 = 0.95;

/// A last level that accepted fewer of its moves than this has chains that stopped moving
/// ([`RareEventCell::stalled`]): on the Lyapunov law at the paper's noise the last levels
/// accept 0.2–2 % with ρ → 1, where a level that still moves accepts 20–40 %.
pub const STALLED_ACCEPTANCE: f64 = 0.01;

/// Which experiment a summary is of.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct ExperimentRef {
    pub name: String,
    pub hash: String,
}

/// A `[rare_event]` directory's summary.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct RareEventSummary {
    pub experiment: ExperimentRef,
    pub status: Status,
    /// Of a set of shards: the shards `K/N` not among them.
    pub missing_shards: Vec<String>,
    pub settings: SubsetSettings,
    pub runs: u64,
    pub wall_s: f64,
    /// The level of every `_lo`/`_hi` interval.
    pub confidence: f64,
    /// The grid axes, in the plan's order (each cell's `grid` has these keys).
    pub grid_axes: Vec<String>,
    pub cells: Vec<RareEventCell>,
    /// Every level of every cell with a result, cell by cell.
    pub levels: Vec<RareEventLevel>,
    /// `repetitions` of the experiment: independent estimates per grid point × controller.
    pub repetitions: u64,
    /// With repetitions (K > 1): one row per grid point × controller, the K estimates pooled.
    pub pooled: Vec<RareEventPooled>,
}

/// K independent estimates of one grid point × controller, pooled: what their spread says
/// beside what each one printed.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct RareEventPooled {
    pub controller: String,
    pub grid_index: u64,
    pub grid: Map<String, Value>,
    /// Repetitions with a result.
    pub repetitions: u64,
    /// Of them, those that reached `g ≤ 0` (the pooled estimate needs all of them).
    pub reached: u64,
    /// Of them, those whose chains stopped moving ([`RareEventCell::stalled`]).
    pub stalled: u64,
    /// The mean of the K estimates (all reached), with its t interval.
    pub probability: Option<f64>,
    pub probability_lo: Option<f64>,
    pub probability_hi: Option<f64>,
    /// The spread of one estimate: the K estimates' standard deviation over their mean, with
    /// the χ²_{K−1} interval of the standard deviation (exact for normal estimates; the right
    /// skew of subset estimates makes the true interval wider).
    pub empirical_cov: Option<f64>,
    pub empirical_cov_lo: Option<f64>,
    pub empirical_cov_hi: Option<f64>,
    /// The mean of the δ each estimate printed (its genealogy's), and of Au & Beck's.
    pub mean_cov: Option<f64>,
    pub mean_cov_au_beck: Option<f64>,
    /// Estimates whose printed interval holds the pooled mean.
    pub covered: Option<u64>,
    /// Runs of one estimate (the mean over the repetitions) and of all of them.
    pub runs_per_estimate: f64,
    pub runs: u64,
    /// Runs plain Monte Carlo needs for one estimate's empirical δ, (1 − p̄)/(p̄ δ²).
    pub monte_carlo_runs: Option<f64>,
    /// Some repetition did not reach `g ≤ 0`: the deepest threshold any reached, m, and the
    /// mean and spread (standard deviation over mean) of their bounds P(g ≤ b_last).
    pub deepest_threshold_m: Option<f64>,
    pub upper_bound_mean: Option<f64>,
    pub upper_bound_cov: Option<f64>,
}

/// One cell's estimate (every number null while the cell runs).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct RareEventCell {
    pub cell: u64,
    pub controller: String,
    pub grid_index: u64,
    /// The grid point, axis → value (a number, or a name such as a reference).
    pub grid: Map<String, Value>,
    /// Which repetition of the grid point × controller (0 without repetitions).
    pub repetition: u64,
    /// Why the search stopped; null while it runs.
    pub stopped: Option<StopReason>,
    pub reached: bool,
    /// p̂ = Π P̂_ℓ, when a level reached `g ≤ 0`.
    pub probability: Option<f64>,
    pub probability_lo: Option<f64>,
    pub probability_hi: Option<f64>,
    /// δ of p̂ (or of the bound) from the genealogy of the estimate, when finite: the δ the
    /// interval uses (null for a state written before 0.5, which recorded no genealogy).
    pub cov: Option<f64>,
    /// Au & Beck's δ, √(Σ δ_ℓ²), which treats the levels as uncorrelated: below `cov` where
    /// the chains mix slowly.
    pub cov_au_beck: Option<f64>,
    /// The chains stopped moving: the search stopped as `stalled`, or its last level accepted
    /// under [`STALLED_ACCEPTANCE`] of its moves, or every sample of its last level descends
    /// from one level-0 point. Its number (estimate or bound) then rests on a line of
    /// descent or two and is not to be read as more than an order of magnitude.
    pub stalled: bool,
    /// Distinct level-0 ancestors the estimate rests on: `cov` lies between about
    /// 1/√ancestors and 1, so an estimate resting on a handful has a spread that no δ read
    /// from it bounds (repetitions measure it).
    pub ancestors: Option<u64>,
    /// Unreached: the estimated P(g ≤ b) of the deepest event reached, which holds `g ≤ 0`.
    pub upper_bound: Option<f64>,
    /// Unreached: that event's threshold b, m (null at level 0, b = +∞).
    pub upper_bound_threshold_m: Option<f64>,
    pub levels: Option<u64>,
    pub runs: Option<u64>,
    /// Runs plain Monte Carlo needs for the same δ, (1 − p̂)/(p̂ δ²), when reached.
    pub monte_carlo_runs: Option<f64>,
}

/// One level of one cell.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct RareEventLevel {
    pub cell: u64,
    pub controller: String,
    pub grid: Map<String, Value>,
    pub level: u32,
    /// The event its samples were drawn in, `g ≤ threshold_m` (null at level 0: +∞).
    pub threshold_m: Option<f64>,
    /// The threshold its samples estimate the probability of (0 at the last level), m.
    pub next_threshold_m: Option<f64>,
    pub conditional_probability: f64,
    pub cov: Option<f64>,
    pub gamma: Option<f64>,
    /// Fraction of chain moves accepted (null at level 0, which has no moves).
    pub acceptance: Option<f64>,
    /// ρ of the move, averaged over the level (null at level 0).
    pub correlation: Option<f64>,
    pub failures: u64,
    pub runs: u64,
    pub g_p05_m: Option<f64>,
    pub g_p25_m: Option<f64>,
    pub g_p50_m: Option<f64>,
    pub g_p75_m: Option<f64>,
    pub g_p95_m: Option<f64>,
}

/// A `[worst_case]` directory's summary.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct WorstCaseSummary {
    pub experiment: ExperimentRef,
    pub status: Status,
    pub missing_shards: Vec<String>,
    pub settings: WorstCaseSettings,
    /// The seed of the noise realisation every run shares (a string: JSON readers outside
    /// Rust lose integers above 2⁵³).
    pub noise_seed: String,
    /// The searched box: axis and its distribution as the file gave it.
    #[serde(rename = "box")]
    pub bounds: Vec<crate::store::search_state::BoxAxis>,
    pub runs: u64,
    pub wall_s: f64,
    pub grid_axes: Vec<String>,
    pub cells: Vec<WorstCaseCell>,
}

/// One cell's worst point (every number null while the cell runs).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct WorstCaseCell {
    pub cell: u64,
    pub controller: String,
    pub grid_index: u64,
    pub grid: Map<String, Value>,
    pub stopped: Option<StopReason>,
    pub method: Option<String>,
    /// The smallest margin found, m (null: a state became non-finite, `g = −∞`, see
    /// `stopped`).
    pub best_g_m: Option<f64>,
    /// Whether the worst point fails (`g ≤ 0`).
    pub fails: Option<bool>,
    pub runs_to_failure: Option<u64>,
    pub runs: Option<u64>,
    pub restarts: Option<u32>,
    /// The worst point's run id (`skidlab replay DIR ID` re-simulates it).
    pub best_run_id: Option<u64>,
    /// The worst point in the searched box, axis → value.
    pub worst_point: Map<String, Value>,
    /// The command that re-simulates the worst run and draws it.
    pub replay: Option<String>,
    /// The best margin after each batch.
    pub history: Vec<BestSoFar>,
}

/// The best margin after some runs.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct BestSoFar {
    pub runs: u64,
    pub best_g_m: Option<f64>,
}

/// `key=value` labels as an object: a value that reads as a number is one (the labels print
/// the shortest round-trip form, so it is the same number), the rest stay names. A
/// non-finite number (a torque limit of `inf`) is null.
pub fn labels_to_object(labels: &[String]) -> Map<String, Value> {
    labels
        .iter()
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| {
            let value = match v.parse::<f64>() {
                Ok(x) => serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number),
                Err(_) => Value::String(v.to_string()),
            };
            (k.to_string(), value)
        })
        .collect()
}

fn axes_of(labels: Option<&Vec<String>>) -> Vec<String> {
    labels
        .map(|l| {
            l.iter()
                .filter_map(|x| x.split_once('=').map(|(k, _)| k.to_string()))
                .collect()
        })
        .unwrap_or_default()
}

/// The typed summary of a rare-event state (one directory, or shards read as one).
pub fn rare_event(state: &RareEventState) -> RareEventSummary {
    let mut cells = vec![];
    let mut levels = vec![];
    for c in &state.cells {
        let grid = labels_to_object(&c.grid);
        cells.push(rare_event_cell(
            c,
            &grid,
            state.method.settings.samples_per_level,
        ));
        if let Some(e) = &c.result {
            levels.extend(e.levels.iter().map(|l| level_row(c, &grid, l)));
        }
    }
    let repetitions = state
        .cells
        .iter()
        .map(|c| c.repetition + 1)
        .max()
        .unwrap_or(1);
    let pooled = if repetitions > 1 {
        pooled(&cells)
    } else {
        vec![]
    };
    RareEventSummary {
        experiment: ExperimentRef {
            name: state.experiment_name.clone(),
            hash: state.experiment_hash.clone(),
        },
        status: state.status,
        missing_shards: state.missing_shards.clone(),
        settings: state.method.settings.clone(),
        runs: state.runs,
        wall_s: state.wall_s,
        confidence: CONFIDENCE,
        grid_axes: axes_of(state.cells.first().map(|c| &c.grid)),
        cells,
        levels,
        repetitions,
        pooled,
    }
}

/// One cell's row: its estimate with the genealogy's δ and [`crate::rare::genealogy_interval`] (or the
/// bound it reached).
fn rare_event_cell(
    c: &crate::store::search_state::RareEventCellState,
    grid: &Map<String, Value>,
    samples_per_level: u64,
) -> RareEventCell {
    let mut cell = RareEventCell {
        cell: c.cell,
        controller: c.controller.clone(),
        grid_index: c.grid_index,
        grid: grid.clone(),
        repetition: c.repetition,
        stopped: None,
        reached: false,
        probability: None,
        probability_lo: None,
        probability_hi: None,
        cov: None,
        cov_au_beck: None,
        stalled: false,
        ancestors: None,
        upper_bound: None,
        upper_bound_threshold_m: None,
        levels: None,
        runs: None,
        monte_carlo_runs: None,
    };
    let Some(e) = &c.result else {
        return cell;
    };
    cell.stopped = e.stopped;
    cell.reached = e.reached;
    cell.levels = Some(e.levels.len() as u64);

    cell.runs = Some(e.runs);
    if e.reached {
        cell.probability = Some(e.probability);
        cell.cov_au_beck = finite(e.cov);
        cell.ancestors = e.genealogy.map(|g| g.ancestors);
        cell.cov = e.genealogy.and_then(|g| finite(g.cov));
        let interval = cell.cov.and_then(|d| {
            crate::rare::genealogy_interval(e.probability, d, samples_per_level, CONFIDENCE)
        });
        if let Some((lo, hi)) = interval {
            (cell.probability_lo, cell.probability_hi) = (Some(lo), Some(hi));
        }
        cell.monte_carlo_runs = cell
            .cov
            .map(|d| (1.0 - e.probability) / (e.probability * d * d));
    } else {
        cell.upper_bound = Some(e.last_event_probability());
        cell.upper_bound_threshold_m = e.levels.last().and_then(|l| finite(l.threshold));
        // The bound's δ: of the levels before the last, whose product it is.
        let n = e.levels.len().saturating_sub(1);
        let before = &e.levels[..n];
        cell.cov_au_beck = finite(before.iter().map(|l| l.cov * l.cov).sum::<f64>().sqrt());
        let g = before.last().and_then(|l| l.genealogy);
        cell.ancestors = g.map(|g| g.ancestors);
        cell.cov = g.and_then(|g| finite(g.cov));
    }
    let last = e.levels.last();
    cell.stalled = e.stopped == Some(StopReason::Stalled)
        || last.is_some_and(|l| l.level > 0 && l.acceptance < STALLED_ACCEPTANCE)
        || (e.levels.len() > 1 && cell.ancestors == Some(1));
    cell
}

/// The repetitions of each grid point × controller pooled ([`RareEventPooled`]), in the
/// cells' order.
fn pooled(cells: &[RareEventCell]) -> Vec<RareEventPooled> {
    let mut groups: Vec<Vec<&RareEventCell>> = vec![];
    for c in cells {
        match groups
            .iter_mut()
            .find(|g| g[0].grid_index == c.grid_index && g[0].controller == c.controller)
        {
            Some(g) => g.push(c),
            None => groups.push(vec![c]),
        }
    }
    groups.iter().map(|g| pool(g)).collect()
}

/// One group of repetitions pooled.
fn pool(reps: &[&RareEventCell]) -> RareEventPooled {
    let done: Vec<&&RareEventCell> = reps.iter().filter(|c| c.stopped.is_some()).collect();
    let estimates: Vec<f64> = done.iter().filter_map(|c| c.probability).collect();
    let all_reached = !done.is_empty() && estimates.len() == done.len();
    let spread = all_reached
        .then(|| crate::stats::spread::spread(&estimates, CONFIDENCE))
        .flatten();
    let mean_of = |f: fn(&RareEventCell) -> Option<f64>| {
        let v: Vec<f64> = done.iter().filter_map(|c| f(c)).collect();
        (v.len() == done.len() && !v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let runs: u64 = done.iter().filter_map(|c| c.runs).sum();
    let bounds: Vec<f64> = done.iter().filter_map(|c| c.upper_bound).collect();
    let bound_spread = crate::stats::spread::spread(&bounds, CONFIDENCE);
    let first = reps[0];
    RareEventPooled {
        controller: first.controller.clone(),
        grid_index: first.grid_index,
        grid: first.grid.clone(),
        repetitions: done.len() as u64,
        reached: estimates.len() as u64,
        stalled: done.iter().filter(|c| c.stalled).count() as u64,
        probability: spread.map(|s| s.mean),
        probability_lo: spread.map(|s| s.mean_lo),
        probability_hi: spread.map(|s| s.mean_hi),
        empirical_cov: spread.map(|s| s.cov),
        empirical_cov_lo: spread.map(|s| s.cov_lo),
        empirical_cov_hi: spread.map(|s| s.cov_hi),
        mean_cov: mean_of(|c| c.cov),
        mean_cov_au_beck: mean_of(|c| c.cov_au_beck),
        covered: spread.map(|s| {
            done.iter()
                .filter(|c| matches!((c.probability_lo, c.probability_hi), (Some(lo), Some(hi)) if (lo..=hi).contains(&s.mean)))
                .count() as u64
        }),
        runs_per_estimate: runs as f64 / done.len().max(1) as f64,
        runs,
        monte_carlo_runs: spread
            .map(|s| (1.0 - s.mean) / (s.mean * s.cov * s.cov))
            .and_then(finite),
        deepest_threshold_m: (!bounds.is_empty())
            .then(|| {
                done.iter()
                    .filter_map(|c| c.upper_bound_threshold_m)
                    .fold(f64::INFINITY, f64::min)
            })
            .and_then(finite),
        upper_bound_mean: (!bounds.is_empty())
            .then(|| bounds.iter().sum::<f64>() / bounds.len() as f64),
        upper_bound_cov: bound_spread.map(|s| s.cov),
    }
}

/// One level of cell `c` (whose grid point is `grid`).
fn level_row(
    c: &crate::store::search_state::RareEventCellState,
    grid: &Map<String, Value>,
    l: &crate::rare::SubsetLevel,
) -> RareEventLevel {
    let q = l.g_quantiles;
    RareEventLevel {
        cell: c.cell,
        controller: c.controller.clone(),
        grid: grid.clone(),
        level: l.level,
        threshold_m: finite(l.threshold),
        next_threshold_m: finite(l.next_threshold),
        conditional_probability: l.conditional_probability,
        cov: finite(l.cov),
        gamma: finite(l.gamma),
        acceptance: finite(l.acceptance),
        correlation: finite(l.correlation),
        failures: l.failures,
        runs: l.runs,
        g_p05_m: finite(q[0]),
        g_p25_m: finite(q[1]),
        g_p50_m: finite(q[2]),
        g_p75_m: finite(q[3]),
        g_p95_m: finite(q[4]),
    }
}

/// The typed summary of a worst-case state (one directory, or shards read as one, each cell
/// in its shard's directory; `dir` where a cell names none).
pub fn worst_case(state: &WorstCaseState, dir: &std::path::Path) -> WorstCaseSummary {
    let cells = state
        .cells
        .iter()
        .map(|c| {
            let r = c.result.as_ref();
            let s = r.map(|r| &r.search);
            let worst: Vec<String> = r
                .map(|r| {
                    r.box_values(&state.method)
                        .into_iter()
                        .map(String::from)
                        .collect()
                })
                .unwrap_or_default();
            WorstCaseCell {
                cell: c.cell,
                controller: c.controller.clone(),
                grid_index: c.grid_index,
                grid: labels_to_object(&c.grid),
                stopped: s.and_then(|s| s.stopped),
                method: s.map(|s| s.method.name().to_string()),
                best_g_m: s.and_then(|s| finite(s.best_g)),
                fails: s.map(|s| s.best_g <= 0.0),
                runs_to_failure: s.and_then(|s| s.runs_to_failure),
                runs: s.map(|s| s.runs),
                restarts: s.map(|s| s.restarts),
                best_run_id: r.map(|r| r.best_run_id),
                worst_point: labels_to_object(&worst),
                replay: r.map(|r| {
                    let id = r.best_run_id;
                    format!(
                        "skidlab replay {} {id} --plots worst-{id}",
                        crate::text::shell_path(c.dir.as_deref().unwrap_or(dir))
                    )
                }),
                history: s
                    .map(|s| {
                        s.history
                            .iter()
                            .map(|h| BestSoFar {
                                runs: h.runs,
                                best_g_m: finite(h.g),
                            })
                            .collect()
                    })
                    .unwrap_or_default(),
            }
        })
        .collect();
    WorstCaseSummary {
        experiment: ExperimentRef {
            name: state.experiment_name.clone(),
            hash: state.experiment_hash.clone(),
        },
        status: state.status,
        missing_shards: state.missing_shards.clone(),
        settings: state.method.settings.clone(),
        noise_seed: state.method.noise_seed.clone(),
        bounds: state.method.bounds.clone(),
        runs: state.runs,
        wall_s: state.wall_s,
        grid_axes: axes_of(state.cells.first().map(|c| &c.grid)),
        cells,
    }
}

/// A JSON value as a cell of a column of `kind`.
fn value_cell(v: Option<&Value>) -> Cell {
    match v {
        Some(Value::Number(n)) => n.as_f64().map_or(Cell::Null, f64_cell),
        Some(Value::String(s)) => Cell::Str(s.clone()),
        _ => Cell::Null,
    }
}

/// The kind of an axis's column: numbers unless some cell names a value.
fn axis_kind<'a>(values: impl Iterator<Item = Option<&'a Value>>) -> Kind {
    let mut kind = Kind::F64;
    for v in values {
        if matches!(v, Some(Value::String(_))) {
            kind = Kind::Str;
        }
    }
    kind
}

/// Axis columns, named `prefix + axis`, typed by their values.
fn axis_columns<'a>(
    axes: &[String],
    prefix: &str,
    objects: impl Iterator<Item = &'a Map<String, Value>> + Clone,
) -> Vec<(String, Kind)> {
    axes.iter()
        .map(|a| {
            let kind = axis_kind(objects.clone().map(|o| o.get(a)));
            (format!("{prefix}{a}"), kind)
        })
        .collect()
}

fn cells_of(axes: &[String], o: &Map<String, Value>, kinds: &[(String, Kind)]) -> Vec<Cell> {
    axes.iter()
        .zip(kinds)
        .map(|(a, (_, k))| match (value_cell(o.get(a)), k) {
            (Cell::F64(x), Kind::Str) => Cell::Str(crate::text::shortest(x)),
            (c, _) => c,
        })
        .collect()
}

fn stop_cell(s: Option<StopReason>) -> Cell {
    s.map_or(Cell::Null, |s| Cell::Str(s.name().into()))
}

impl RareEventSummary {
    /// One row per cell: its identity, one column per grid axis, the estimate or the bound.
    pub fn cell_records(&self) -> Records {
        let axes = axis_columns(&self.grid_axes, "", self.cells.iter().map(|c| &c.grid));
        let mut columns: Vec<(String, Kind)> = vec![
            ("cell".into(), Kind::U64),
            ("controller".into(), Kind::Str),
            ("grid_index".into(), Kind::U64),
        ];
        columns.extend(axes.iter().cloned());
        for (n, k) in [
            ("repetition", Kind::U64),
            ("stopped", Kind::Str),
            ("reached", Kind::Bool),
            ("probability", Kind::F64),
            ("probability_lo", Kind::F64),
            ("probability_hi", Kind::F64),
            ("cov", Kind::F64),
            ("cov_au_beck", Kind::F64),
            ("ancestors", Kind::U64),
            ("stalled", Kind::Bool),
            ("upper_bound", Kind::F64),
            ("upper_bound_threshold_m", Kind::F64),
            ("levels", Kind::U64),
            ("runs", Kind::U64),
            ("monte_carlo_runs", Kind::F64),
        ] {
            columns.push((n.into(), k));
        }
        let mut r = Records {
            columns,
            rows: vec![],
        };
        for c in &self.cells {
            let mut row = vec![
                Cell::U64(c.cell),
                Cell::Str(c.controller.clone()),
                Cell::U64(c.grid_index),
            ];
            row.extend(cells_of(&self.grid_axes, &c.grid, &axes));
            row.extend([
                Cell::U64(c.repetition),
                stop_cell(c.stopped),
                if c.stopped.is_some() {
                    Cell::Bool(c.reached)
                } else {
                    Cell::Null
                },
                opt_f64(c.probability),
                opt_f64(c.probability_lo),
                opt_f64(c.probability_hi),
                opt_f64(c.cov),
                opt_f64(c.cov_au_beck),
                c.ancestors.map_or(Cell::Null, Cell::U64),
                Cell::Bool(c.stalled),
                opt_f64(c.upper_bound),
                opt_f64(c.upper_bound_threshold_m),
                c.levels.map_or(Cell::Null, Cell::U64),
                c.runs.map_or(Cell::Null, Cell::U64),
                opt_f64(c.monte_carlo_runs),
            ]);
            r.push(row);
        }
        r
    }
}

impl WorstCaseSummary {
    /// One row per cell: its identity, one column per grid axis, the worst margin and one
    /// column per searched axis (`worst_<axis>`).
    pub fn cell_records(&self) -> Records {
        let axes = axis_columns(&self.grid_axes, "", self.cells.iter().map(|c| &c.grid));
        let boxed: Vec<String> = self.bounds.iter().map(|b| b.axis.clone()).collect();
        let worst = axis_columns(&boxed, "worst_", self.cells.iter().map(|c| &c.worst_point));
        let mut columns: Vec<(String, Kind)> = vec![
            ("cell".into(), Kind::U64),
            ("controller".into(), Kind::Str),
            ("grid_index".into(), Kind::U64),
        ];
        columns.extend(axes.iter().cloned());
        for (n, k) in [
            ("stopped", Kind::Str),
            ("method", Kind::Str),
            ("best_g_m", Kind::F64),
            ("fails", Kind::Bool),
            ("runs_to_failure", Kind::U64),
            ("runs", Kind::U64),
            ("restarts", Kind::U64),
            ("best_run_id", Kind::U64),
        ] {
            columns.push((n.into(), k));
        }
        columns.extend(worst.iter().cloned());
        let mut r = Records {
            columns,
            rows: vec![],
        };
        for c in &self.cells {
            let mut row = vec![
                Cell::U64(c.cell),
                Cell::Str(c.controller.clone()),
                Cell::U64(c.grid_index),
            ];
            row.extend(cells_of(&self.grid_axes, &c.grid, &axes));
            row.extend([
                stop_cell(c.stopped),
                c.method.clone().map_or(Cell::Null, Cell::Str),
                opt_f64(c.best_g_m),
                c.fails.map_or(Cell::Null, Cell::Bool),
                c.runs_to_failure.map_or(Cell::Null, Cell::U64),
                c.runs.map_or(Cell::Null, Cell::U64),
                c.restarts.map_or(Cell::Null, |n| Cell::U64(n as u64)),
                c.best_run_id.map_or(Cell::Null, Cell::U64),
            ]);
            row.extend(cells_of(&boxed, &c.worst_point, &worst));
            r.push(row);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Labels become typed values: numbers at their exact bits, names as text, ∞ as null.
    #[test]
    fn labels_become_typed_objects() {
        let x = 0.1 + 0.2;
        let o = labels_to_object(&[
            format!("mass_error={}", crate::text::shortest(x)),
            "reference=circle".into(),
            "torque_limit_nm=inf".into(),
        ]);
        assert_eq!(o["mass_error"].as_f64().unwrap().to_bits(), x.to_bits());
        assert_eq!(o["reference"], Value::String("circle".into()));
        assert_eq!(o["torque_limit_nm"], Value::Null);
    }

    /// With many lines of descent the interval is p̂·exp(±1.959964 δ) (at δ = 0.01 and
    /// N = 10⁸, k_eff ≈ 10⁴: t within 2·10⁻⁴ of z); at δ = 0.5, N = 1000, k_eff = 1/0.251 and t
    /// has 2.984 degrees of freedom (3.192, scipy's `t.ppf(0.975, 2.98406)`); below two lines,
    /// one (12.706).
    #[test]
    fn the_genealogy_interval_uses_t_with_the_effective_lines() {
        let (lo, hi) = crate::rare::genealogy_interval(1e-4, 0.01, 100_000_000, 0.95).unwrap();
        let f = (1.959_963_984_540_054_f64 * 0.01).exp();
        assert!((hi / 1e-4 - f).abs() < 1e-5 && (1e-4 / lo - f).abs() < 1e-5);
        let (_, hi) = crate::rare::genealogy_interval(1e-4, 0.5, 1000, 0.95).unwrap();
        let t = (hi / 1e-4).ln() / 0.5;
        assert!((t - 3.192_083).abs() < 1e-5, "{t}");
        assert!(crate::rare::genealogy_interval(0.0, 0.5, 1000, 0.95).is_none());
        assert!(crate::rare::genealogy_interval(1e-4, f64::INFINITY, 1000, 0.95).is_none());
        let (lo, _) = crate::rare::genealogy_interval(1e-4, 0.9, 1000, 0.95).unwrap();
        assert!(
            (1e-4 / lo).ln() / 0.9 > 12.7,
            "one degree of freedom at least"
        );
    }

    /// A cell whose last level accepted under 1 % of its moves, or whose samples all descend
    /// from one level-0 point, is flagged stalled; one that moves is not.
    #[test]
    fn chains_that_stopped_moving_are_flagged() {
        use crate::rare::{Subset, SubsetSettings};
        let mut algo = Subset::new(
            SubsetSettings {
                max_levels: 3,
                ..Default::default()
            },
            2,
            1,
        )
        .unwrap();
        while let Some(batch) = algo.next_batch() {
            let g: Vec<f64> = batch.iter().map(|p| 9.0 - p.z[0]).collect();
            algo.observe(&g).unwrap();
        }
        let moving = algo.estimate();
        assert!(
            !moving.reached && moving.levels[2].acceptance > 0.05,
            "{moving:?}"
        );
        let cell = |e: &crate::rare::SubsetEstimate| {
            let c = crate::store::search_state::RareEventCellState {
                cell: 0,
                grid_index: 0,
                controller: "lyapunov".into(),
                grid: vec![],
                repetition: 0,
                dims: 2,
                seed: "1".into(),
                result: Some(e.clone()),
                dir: None,
            };
            rare_event_cell(&c, &Map::new(), 1000)
        };
        assert!(!cell(&moving).stalled);
        let mut stuck = moving.clone();
        stuck.levels[2].acceptance = 0.005;
        assert!(cell(&stuck).stalled);
        let mut one_line = moving.clone();
        one_line.levels[1].genealogy.as_mut().unwrap().ancestors = 1;
        assert!(cell(&one_line).stalled);
    }
}
