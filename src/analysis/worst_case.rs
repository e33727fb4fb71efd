//! The worst-case table: each cell's smallest margin found, where, after how many runs, and
//! the command that re-simulates it.

use super::render::{Align, Table};
use crate::exec::worst_case::{CellState, WorstCaseState};

/// One row per cell: controller, grid values, method, the worst `g` with its verdict, the runs
/// to the first failure, runs and restarts spent, the worst point's box values, and its run id.
pub fn table(state: &WorstCaseState) -> Table {
    let headers = [
        "controller",
        "grid",
        "method",
        "worst g [m]",
        "verdict",
        "runs to failure",
        "runs",
        "restarts",
        "worst point",
        "run id",
    ];
    let mut align = vec![Align::Left; 3];
    align.extend([
        Align::Right,
        Align::Left,
        Align::Right,
        Align::Right,
        Align::Right,
    ]);
    align.extend([Align::Left, Align::Right]);
    let mut t = Table::new(&headers, &align);
    for c in &state.cells {
        t.push(row(c, &state.method));
    }
    t
}

fn row(c: &CellState, method: &crate::exec::worst_case::WorstCaseMethod) -> Vec<String> {
    let grid = if c.grid.is_empty() {
        "-".to_string()
    } else {
        c.grid.join(", ")
    };
    let Some(r) = &c.result else {
        let mut row = vec![c.controller.clone(), grid];
        row.extend(std::iter::repeat_n("-".to_string(), 7));
        row.push("running".into());
        return row;
    };
    let verdict = if r.search.best_g <= 0.0 {
        "fails"
    } else {
        "no failure found"
    };
    // Only the searched parameters: the grid's are in their own column.
    let point = r.box_values(method);
    vec![
        c.controller.clone(),
        grid,
        r.search.method.name().into(),
        metres(r.search.best_g),
        verdict.into(),
        r.search
            .runs_to_failure
            .map_or("-".into(), |n| n.to_string()),
        r.search.runs.to_string(),
        r.search.restarts.to_string(),
        point.join(", "),
        r.best_run_id.to_string(),
    ]
}

/// Per cell, the best `g` after each batch: (runs spent, best g) rows for a figure or a CSV.
pub fn history_table(state: &WorstCaseState) -> Table {
    let mut t = Table::new(
        &["controller", "grid", "runs", "best g [m]"],
        &[Align::Left, Align::Left, Align::Right, Align::Right],
    );
    for c in &state.cells {
        let Some(r) = &c.result else { continue };
        for h in &r.search.history {
            t.push(vec![
                c.controller.clone(),
                c.grid.join(", "),
                h.runs.to_string(),
                crate::text::shortest(h.g),
            ]);
        }
    }
    t
}

/// A margin for the table: four decimals (0.1 mm), `-inf` for a state that became non-finite.
fn metres(g: f64) -> String {
    if g == f64::NEG_INFINITY {
        "-inf (diverged)".into()
    } else {
        format!("{g:.4}")
    }
}

/// The best-so-far figure of all cells.
pub fn best_so_far_figure(state: &WorstCaseState) -> super::plot::search::BestSoFar {
    super::plot::search::BestSoFar {
        title: format!(
            "{}, {} per cell",
            state.experiment_name,
            state.method.settings.method.name()
        ),
        series: state
            .cells
            .iter()
            .filter_map(|c| {
                let r = c.result.as_ref()?;
                let label = if c.grid.is_empty() {
                    c.controller.clone()
                } else {
                    format!("{} at {}", c.controller, c.grid.join(", "))
                };
                let pts = r
                    .search
                    .history
                    .iter()
                    .map(|h| (h.runs as f64, h.g))
                    .collect();
                Some((c.controller.clone(), label, pts))
            })
            .collect(),
    }
}
