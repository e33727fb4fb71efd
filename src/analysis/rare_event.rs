//! The rare-event table: each cell's subset-simulation estimate, what it cost, and what plain
//! Monte Carlo would have needed for the same coefficient of variation.

use super::render::{Align, Table};
use crate::exec::rare_event::RareEventState;

/// One row per cell: controller, grid values, p̂ with δ and an approximate 95 % interval
/// (p̂·exp(±z δ), the log-normal interval that stays positive) — or, for a cell that did not
/// reach `g ≤ 0`, the bound "≤ P(g ≤ b)" — levels, runs spent, the Monte Carlo equivalent, and
/// the state. The numbers are the typed summary's ([`super::search_summary::rare_event`]),
/// rounded.
pub fn table(summary: &super::search_summary::RareEventSummary) -> Table {
    let mut t = Table::new(
        &[
            "controller",
            "grid",
            "p̂",
            "δ (CoV)",
            "≈95% interval",
            "levels",
            "runs",
            "plain MC runs for δ",
            "state",
        ],
        &[
            Align::Left,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Left,
        ],
    );
    for c in &summary.cells {
        t.push(row(c));
    }
    t
}

/// A grid point (or worst point) for people: `key=value, …`, `-` when empty (a null number
/// is a non-finite one, an `inf` torque limit).
pub fn point_label(grid: &serde_json::Map<String, serde_json::Value>) -> String {
    if grid.is_empty() {
        return "-".to_string();
    }
    grid.iter()
        .map(|(k, v)| match v {
            serde_json::Value::String(s) => format!("{k}={s}"),
            v => format!(
                "{k}={}",
                crate::text::shortest(v.as_f64().unwrap_or(f64::INFINITY))
            ),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One cell's row of [`table`].
fn row(c: &super::search_summary::RareEventCell) -> Vec<String> {
    let grid = point_label(&c.grid);
    let dash = || "-".to_string();
    let Some(stopped) = c.stopped else {
        let mut r = vec![c.controller.clone(), grid];
        r.extend(std::iter::repeat_n(dash(), 6));
        r.push("running".into());
        return r;
    };
    let p = match (c.probability, c.upper_bound) {
        (Some(p), _) => format!("{p:.3e}"),
        (None, Some(b)) => format!("≤ {b:.1e}"),
        (None, None) => dash(),
    };
    let interval = match (c.probability_lo, c.probability_hi) {
        (Some(lo), Some(hi)) => format!("[{lo:.2e}, {hi:.2e}]"),
        _ => dash(),
    };
    let state = if c.reached {
        "reached g ≤ 0".to_string()
    } else {
        let at = c
            .upper_bound_threshold_m
            .map_or(String::new(), |b| format!("; the bound is P(g ≤ {b:.3} m)"));
        format!("not reached: {}{at}", stopped.describe())
    };
    vec![
        c.controller.clone(),
        grid,
        p,
        c.cov.map_or_else(dash, |d| format!("{d:.3}")),
        interval,
        c.levels.map_or_else(dash, |n| n.to_string()),
        c.runs.map_or_else(dash, |n| n.to_string()),
        c.monte_carlo_runs.map_or_else(dash, |n| format!("{n:.2e}")),
        state,
    ]
}

/// With no failure in the last level: the estimated probability of the last event reached,
/// P(g ≤ b) = Π of the levels' conditional probabilities before the last. The failure event
/// g ≤ 0 lies inside it, so p is at most that (an estimate of a bound, with the levels' δ; no
/// factor for the last level's zero count is claimed, because a search that stalled had chains
/// that stopped moving, whose zero is not N independent draws).
pub fn bound(e: &crate::rare::SubsetEstimate) -> f64 {
    let levels = &e.levels;
    levels[..levels.len().saturating_sub(1)]
        .iter()
        .map(|l| l.conditional_probability)
        .product()
}

/// Per level of each cell: threshold, P̂, δ, γ, acceptance and the median `g`.
pub fn levels_table(levels: &[super::search_summary::RareEventLevel]) -> Table {
    let mut t = Table::new(
        &[
            "controller",
            "grid",
            "level",
            "event g ≤",
            "next b",
            "P̂",
            "δ",
            "γ",
            "acceptance",
            "ρ",
            "g median [m]",
            "failures",
        ],
        &[
            Align::Left,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
        ],
    );
    let fixed = |v: Option<f64>, digits: usize| v.map_or("-".into(), |v| format!("{v:.digits$}"));
    for l in levels {
        t.push(vec![
            l.controller.clone(),
            point_label(&l.grid),
            l.level.to_string(),
            l.threshold_m.map_or("∞".into(), |b| format!("{b:.4}")),
            fixed(l.next_threshold_m, 4),
            format!("{:.4}", l.conditional_probability),
            fixed(l.cov, 3),
            fixed(l.gamma, 2),
            fixed(l.acceptance, 2),
            fixed(l.correlation, 3),
            fixed(l.g_p50_m, 4),
            l.failures.to_string(),
        ]);
    }
    t
}

/// The levels figure of each cell that has an estimate, from the rows of its directories
/// (`names`, `rows` as [`crate::store::dataset::read_rows`] gives them). A level's samples
/// are the chains' states, not the rows: a row of level ℓ ≥ 1 is a proposal, which became the
/// state if its `g ≤ b_ℓ` and otherwise left the chain at its parent, whose `g` the sample
/// repeats.
pub fn levels_figures(
    state: &RareEventState,
    names: &[String],
    rows: &[Vec<crate::store::dataset::Cell>],
) -> Vec<(String, super::plot::search::Levels)> {
    use crate::store::dataset::Cell;
    let col = |n: &str| names.iter().position(|x| x == n);
    let cols = [
        "grid_index",
        "controller",
        "ss_level",
        "margin_m",
        "run_id",
        "ss_parent",
    ];
    let Some(k) = cols.iter().map(|c| col(c)).collect::<Option<Vec<usize>>>() else {
        return vec![];
    };
    let mut out = vec![];
    for c in &state.cells {
        let Some(e) = &c.result else { continue };
        let mine: Vec<&Vec<Cell>> = rows
            .iter()
            .filter(|r| {
                r[k[0]] == Cell::U64(c.grid_index) && r[k[1]] == Cell::Str(c.controller.clone())
            })
            .collect();
        let g_of: std::collections::HashMap<u64, f64> = mine
            .iter()
            .filter_map(|r| match (&r[k[4]], &r[k[3]]) {
                (Cell::U64(id), Cell::F64(g)) => Some((*id, *g)),
                _ => None,
            })
            .collect();
        let mut levels: Vec<(f64, f64, Vec<f64>)> = vec![];
        let mut factor = 1.0;
        for l in &e.levels {
            levels.push((l.threshold, factor, vec![]));
            factor *= l.conditional_probability;
        }
        for r in &mine {
            let (Cell::U64(l), Cell::F64(g)) = (&r[k[2]], &r[k[3]]) else {
                continue;
            };
            let Some(level) = levels.get_mut(*l as usize) else {
                continue;
            };
            let sample = match &r[k[5]] {
                Cell::U64(parent) if !(*g <= level.0) => g_of.get(parent).copied(),
                _ => Some(*g),
            };
            level.2.extend(sample);
        }
        let label = if c.grid.is_empty() {
            c.controller.clone()
        } else {
            format!("{} at {}", c.controller, c.grid.join(", "))
        };
        let stem = format!("levels_cell{:03}_{}", c.cell, c.controller);
        out.push((
            stem,
            super::plot::search::Levels {
                cell: label,
                levels,
                estimate: e.reached.then_some((e.probability, e.cov)),
            },
        ));
    }
    out
}
