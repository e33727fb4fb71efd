//! The rare-event table: each cell's subset-simulation estimate, what it cost, and what plain
//! Monte Carlo would have needed for the same coefficient of variation.

use super::render::{Align, Table};
use crate::store::search_state::RareEventState;

/// One row per cell: controller, grid values (and repetition, with repetitions), p̂ with the
/// genealogy's δ, Au & Beck's δ beside it, the lines of descent it rests on and its interval
/// ([`crate::rare::genealogy_interval`]) — or, for a cell that did not reach
/// `g ≤ 0`, the bound "≤ P(g ≤ b)" — levels, runs spent, the Monte Carlo equivalent, and the
/// state. The numbers are the typed summary's ([`super::search_summary::rare_event`]),
/// rounded.
pub fn table(summary: &super::search_summary::RareEventSummary) -> Table {
    let reps = summary.repetitions > 1;
    let mut head = vec!["controller", "grid"];
    if reps {
        head.push("rep.");
    }
    head.extend([
        "p̂",
        "δ (CoV)",
        "Au & Beck δ",
        "lines",
        "≈95% interval",
        "levels",
        "runs",
        "plain MC runs for δ",
        "state",
    ]);
    let mut align = vec![Align::Left; 2 + reps as usize];
    align.extend(std::iter::repeat_n(
        Align::Right,
        head.len() - align.len() - 1,
    ));
    align.push(Align::Left);
    let mut t = Table::new(&head, &align);
    for c in &summary.cells {
        let mut r = row(c);
        if reps {
            r.insert(2, (c.repetition + 1).to_string());
        }
        t.push(r);
    }
    t
}

/// With repetitions: one row per grid point × controller, the K estimates pooled: their mean
/// with its t interval, the empirical δ of one estimate with its interval beside the mean δ
/// the estimates printed (the genealogy's and Au & Beck's), how many printed intervals hold
/// the pooled mean, the runs, and the plain Monte Carlo runs for the empirical δ. Where a
/// repetition did not reach `g ≤ 0`: the deepest threshold reached and the spread of the
/// bounds.
pub fn pooled_table(summary: &super::search_summary::RareEventSummary) -> Table {
    let head = [
        "controller",
        "grid",
        "K",
        "mean p̂",
        "95% interval of the mean",
        "δ empirical [95%]",
        "mean δ printed",
        "mean Au & Beck δ",
        "intervals holding the mean",
        "runs per estimate",
        "plain MC runs for δ empirical",
    ];
    let mut align = vec![Align::Left, Align::Left];
    align.extend(std::iter::repeat_n(Align::Right, head.len() - 2));
    let mut t = Table::new(&head, &align);
    let dash = || "-".to_string();
    let fixed = |x: Option<f64>| x.map_or_else(dash, |d| format!("{d:.3}"));
    for p in &summary.pooled {
        let (mean, interval, spread, covered) = match (p.probability, p.empirical_cov) {
            (Some(m), Some(d)) => (
                format!("{m:.3e}"),
                format!(
                    "[{:.2e}, {:.2e}]",
                    p.probability_lo.unwrap_or(f64::NAN),
                    p.probability_hi.unwrap_or(f64::NAN)
                ),
                format!(
                    "{d:.3} [{:.2}, {:.2}]",
                    p.empirical_cov_lo.unwrap_or(f64::NAN),
                    p.empirical_cov_hi.unwrap_or(f64::NAN)
                ),
                p.covered
                    .map_or_else(dash, |k| format!("{k} of {}", p.repetitions)),
            ),
            _ => (
                match p.stalled {
                    0 => format!("{} of {} reached", p.reached, p.repetitions),
                    k => format!("{} of {} reached, {k} stalled", p.reached, p.repetitions),
                },
                match (p.upper_bound_mean, p.deepest_threshold_m) {
                    (Some(b), Some(th)) => format!(
                        "bounds: mean ≤ {b:.1e}, spread {} (deepest b = {th:.3} m)",
                        fixed(p.upper_bound_cov)
                    ),
                    _ => dash(),
                },
                dash(),
                dash(),
            ),
        };
        t.push(vec![
            p.controller.clone(),
            point_label(&p.grid),
            p.repetitions.to_string(),
            mean,
            interval,
            spread,
            fixed(p.mean_cov),
            fixed(p.mean_cov_au_beck),
            covered,
            format!("{:.0}", p.runs_per_estimate),
            p.monte_carlo_runs.map_or_else(dash, |n| format!("{n:.2e}")),
        ]);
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
        r.extend(std::iter::repeat_n(dash(), 8));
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
    let mut state = if c.reached {
        "reached g ≤ 0".to_string()
    } else {
        let at = c
            .upper_bound_threshold_m
            .map_or(String::new(), |b| format!("; the bound is P(g ≤ {b:.3} m)"));
        format!("not reached: {}{at}", stopped.describe())
    };
    if c.stalled && stopped != crate::rare::StopReason::Stalled {
        state += &format!(
            "; stalled: the chains stopped moving ({} line(s) of descent), so this number is good to an order of magnitude at best",
            c.ancestors.unwrap_or(0)
        );
    }
    vec![
        c.controller.clone(),
        grid,
        p,
        c.cov.map_or_else(dash, |d| format!("{d:.3}")),
        c.cov_au_beck.map_or_else(dash, |d| format!("{d:.3}")),
        c.ancestors.map_or_else(dash, |n| n.to_string()),
        interval,
        c.levels.map_or_else(dash, |n| n.to_string()),
        c.runs.map_or_else(dash, |n| n.to_string()),
        c.monte_carlo_runs.map_or_else(dash, |n| format!("{n:.2e}")),
        state,
    ]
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

/// "controller at key=value, …", and ", repetition r" with repetitions.
fn cell_label(
    state: &RareEventState,
    c: &crate::store::search_state::RareEventCellState,
) -> String {
    let mut label = if c.grid.is_empty() {
        c.controller.clone()
    } else {
        format!("{} at {}", c.controller, c.grid.join(", "))
    };
    if state.cells.iter().any(|x| x.repetition > 0) {
        label += &format!(", repetition {}", c.repetition + 1);
    }
    label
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
        "replicate",
    ];
    // A repetition's block of replicates (see `crate::experiment::rare_event`).
    let block = state.method.settings.max_runs();
    let Some(k) = cols.iter().map(|c| col(c)).collect::<Option<Vec<usize>>>() else {
        return vec![];
    };
    let mut out = vec![];
    for c in &state.cells {
        let Some(e) = &c.result else { continue };
        let mine: Vec<&Vec<Cell>> = rows
            .iter()
            .filter(|r| {
                r[k[0]] == Cell::U64(c.grid_index)
                    && r[k[1]] == Cell::Str(c.controller.clone())
                    && matches!(r[k[6]], Cell::U64(rep) if rep / block == c.repetition)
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
        let label = cell_label(state, c);
        let stem = format!("levels_cell{:03}_{}", c.cell, c.controller);
        out.push((
            stem,
            super::plot::search::Levels {
                cell: label,
                levels,
                estimate: e
                    .reached
                    .then(|| e.genealogy.map(|g| (e.probability, g.cov)))
                    .flatten(),
            },
        ));
    }
    out
}
