//! The worst-case table: each cell's smallest margin found, where, after how many runs, and
//! the command that re-simulates it.

use super::render::{Align, Table};
use crate::store::search_state::WorstCaseState;

/// One row per cell: controller, grid values, method, the worst `g` with its verdict, the runs
/// to the first failure, runs and restarts spent, the worst point's box values, and its run id.
pub fn table(summary: &super::search_summary::WorstCaseSummary) -> Table {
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
    let label = super::rare_event::point_label;
    for c in &summary.cells {
        let grid = label(&c.grid);
        let (Some(method), Some(fails)) = (&c.method, c.fails) else {
            let mut row = vec![c.controller.clone(), grid];
            row.extend(std::iter::repeat_n("-".to_string(), 7));
            row.push("running".into());
            t.push(row);
            continue;
        };
        let dash = || "-".to_string();
        t.push(vec![
            c.controller.clone(),
            grid,
            method.clone(),
            c.best_g_m
                .map_or("-inf (diverged)".into(), |g| format!("{g:.4}")),
            if fails { "fails" } else { "no failure found" }.into(),
            c.runs_to_failure.map_or_else(dash, |n| n.to_string()),
            c.runs.map_or_else(dash, |n| n.to_string()),
            c.restarts.map_or_else(dash, |n| n.to_string()),
            label(&c.worst_point),
            c.best_run_id.map_or_else(dash, |n| n.to_string()),
        ]);
    }
    t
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
