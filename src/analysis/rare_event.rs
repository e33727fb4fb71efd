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
    let state = match (&e.stopped, e.reached) {
        (_, true) => "reached g ≤ 0".to_string(),
        (Some(why), false) => format!("not reached: {why}"),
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
