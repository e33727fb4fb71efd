//! The rare-event table: each cell's subset-simulation estimate, what it cost, and what plain
//! Monte Carlo would have needed for the same coefficient of variation.

use super::render::{Align, Table};
use crate::exec::rare_event::RareEventState;

/// One row per cell: controller, grid values, p̂ with δ and an approximate 95 % interval
/// (p̂·exp(±1.96 δ), the log-normal interval that stays positive), levels, runs spent, the
/// Monte Carlo equivalent, and the state.
pub fn table(state: &RareEventState) -> Table {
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
    for c in &state.cells {
        t.push(row(c));
    }
    t
}

/// One cell's row of [`table`].
fn row(c: &crate::exec::rare_event::CellState) -> Vec<String> {
    let grid = if c.grid.is_empty() {
        "-".to_string()
    } else {
        c.grid.join(", ")
    };
    let Some(e) = &c.result else {
        let mut r = vec![c.controller.clone(), grid];
        r.extend(std::iter::repeat_n("-".to_string(), 6));
        r.push("running".into());
        return r;
    };
    let (p, d) = (e.probability, e.cov);
    let finite = p > 0.0 && d.is_finite();
    let interval = if finite {
        format!(
            "[{:.2e}, {:.2e}]",
            p * (-1.96 * d).exp(),
            p * (1.96 * d).exp()
        )
    } else {
        "-".into()
    };
    let state = match (e.stopped, e.reached) {
        (_, true) => "reached g ≤ 0".to_string(),
        (Some(why), false) => format!("not reached: {}", why.describe()),
        (None, false) => "not reached".into(),
    };
    vec![
        c.controller.clone(),
        grid,
        if e.reached || p > 0.0 {
            format!("{p:.3e}")
        } else {
            format!("≤ {:.1e}", bound(e))
        },
        if finite {
            format!("{d:.3}")
        } else {
            "-".into()
        },
        interval,
        e.levels.len().to_string(),
        e.runs.to_string(),
        if finite && e.monte_carlo_runs.is_finite() {
            format!("{:.2e}", e.monte_carlo_runs)
        } else {
            "-".into()
        },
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

/// Per level of each cell: threshold, P̂, δ, γ, acceptance and the `g` quantiles.
pub fn levels_table(state: &RareEventState) -> Table {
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
    for c in &state.cells {
        let Some(e) = &c.result else { continue };
        for l in &e.levels {
            t.push(vec![
                c.controller.clone(),
                if c.grid.is_empty() {
                    "-".into()
                } else {
                    c.grid.join(", ")
                },
                l.level.to_string(),
                if l.threshold.is_finite() {
                    format!("{:.4}", l.threshold)
                } else {
                    "∞".into()
                },
                format!("{:.4}", l.next_threshold),
                format!("{:.4}", l.conditional_probability),
                format!("{:.3}", l.cov),
                format!("{:.2}", l.gamma),
                if l.acceptance.is_finite() {
                    format!("{:.2}", l.acceptance)
                } else {
                    "-".into()
                },
                if l.correlation.is_finite() {
                    format!("{:.3}", l.correlation)
                } else {
                    "-".into()
                },
                format!("{:.4}", l.g_quantiles[2]),
                l.failures.to_string(),
            ]);
        }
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
