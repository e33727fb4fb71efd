//! Tables of an adaptive sweep: each cell's tally and decision, and the boundary search's
//! brackets with the runs they cost against a uniform grid of the same resolution.

use super::render::{Align, Table};
use crate::adaptive::{fixed_n_to_decide, Boundary, BoundaryKind, CellState, StopRule, Tallies};
use crate::columns::of_axis as column_of_axis;
use crate::experiment::Plan;

/// Rates as percentages, with significant figures for small ones ([`crate::text::percent`]).
fn pct(x: f64) -> String {
    crate::text::percent(x)
}

/// The value of grid axis `k` at coordinate `c`, as written.
fn grid_value(plan: &Plan, k: usize, c: usize) -> String {
    plan.grid[k].values[c].to_string()
}

/// One cell with runs: its controller, grid values, tally, the anytime-valid interval of its
/// failure rate (the one the stopping rule used) and its state.
struct CellRow {
    controller: String,
    coords: Vec<usize>,
    runs: u64,
    failures: u64,
    lo: f64,
    hi: f64,
    decision: &'static str,
}

/// Every cell with runs, by controller then grid index.
fn cell_rows(plan: &Plan, tallies: &Tallies) -> Vec<CellRow> {
    let d = plan.layout.adaptive().expect("an adaptive plan");
    let cs = d.settings.sequence();
    let mut keys: Vec<&(u64, u64)> = tallies.keys().collect();
    keys.sort_by_key(|(g, c)| (*c, *g));
    keys.into_iter()
        .map(|&(g, c)| {
            let tl = tallies[&(g, c)];
            let (lo, hi) = cs.interval(tl.failures, tl.runs);
            CellRow {
                controller: plan.controllers[c as usize].name().to_string(),
                coords: d.coords(g),
                runs: tl.runs,
                failures: tl.failures,
                lo,
                hi,
                decision: d.state(tl).label(),
            }
        })
        .collect()
}

/// One row per cell with runs: its grid values, runs, failures, the failure rate with its
/// anytime-valid interval (the one the stopping rule used) and its state.
pub fn cell_table(plan: &Plan, tallies: &Tallies) -> Table {
    let d = plan.layout.adaptive().expect("an adaptive plan");
    let conf = pct(d.settings.rule.confidence());
    let mut headers: Vec<String> = vec!["controller".into()];
    headers.extend(plan.grid.iter().map(|g| column_of_axis(g.axis).to_string()));
    let lo_h = format!("{conf}% anytime lo [%]");
    let hi_h = format!("{conf}% anytime hi [%]");
    for h in [
        "runs",
        "failures",
        "failure rate [%]",
        &lo_h,
        &hi_h,
        "decision",
    ] {
        headers.push(h.to_string());
    }
    let mut align = vec![Align::Left];
    align.extend(plan.grid.iter().map(|_| Align::Right));
    align.extend([Align::Right; 5]);
    align.push(Align::Left);
    let h: Vec<&str> = headers.iter().map(|s| s.as_str()).collect();
    let mut t = Table::new(&h, &align);
    for c in cell_rows(plan, tallies) {
        let mut row = vec![c.controller];
        row.extend(
            c.coords
                .iter()
                .enumerate()
                .map(|(k, &i)| grid_value(plan, k, i)),
        );
        row.extend([
            c.runs.to_string(),
            c.failures.to_string(),
            pct(c.failures as f64 / c.runs.max(1) as f64),
            pct(c.lo),
            pct(c.hi),
            c.decision.to_string(),
        ]);
        t.push(row);
    }
    t
}

/// One adaptive cell as machines read it (the table's headers name the confidence).
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct AdaptiveCell {
    pub controller: String,
    /// Each grid axis's value under its column name.
    #[serde(flatten)]
    pub point: super::records::Point,
    pub runs: u64,
    pub failures: u64,
    pub failure_rate: f64,
    /// The anytime-valid interval of the failure rate, at `confidence`.
    pub anytime_lo: f64,
    pub anytime_hi: f64,
    pub confidence: f64,
    /// The cell's state (`below`, `above`, `open`, …).
    pub decision: &'static str,
}

/// The cells, typed.
pub fn cells(plan: &Plan, tallies: &Tallies) -> Vec<AdaptiveCell> {
    let d = plan.layout.adaptive().expect("an adaptive plan");
    let confidence = d.settings.rule.confidence();
    cell_rows(plan, tallies)
        .into_iter()
        .map(|c| AdaptiveCell {
            controller: c.controller,
            point: super::records::Point(
                c.coords
                    .iter()
                    .enumerate()
                    .map(|(k, &i)| {
                        (
                            column_of_axis(plan.grid[k].axis).to_string(),
                            super::group::Key::from(&plan.grid[k].values[i]),
                        )
                    })
                    .collect(),
            ),
            runs: c.runs,
            failures: c.failures,
            failure_rate: c.failures as f64 / c.runs.max(1) as f64,
            anytime_lo: c.lo,
            anytime_hi: c.hi,
            confidence,
            decision: c.decision,
        })
        .collect()
}

/// What a boundary search found on one line of cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AdaptiveBoundaryKind {
    Bracket,
    AllBelow,
    AllAbove,
    NoDecision,
    Running,
}

/// One boundary of a search (the table's headers name the threshold, its cells are prose).
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct AdaptiveBoundary {
    pub controller: String,
    /// The other grid axes' values under their column names.
    #[serde(flatten)]
    pub point: super::records::Point,
    /// The refined column.
    pub axis: String,
    pub threshold: Option<f64>,
    pub kind: AdaptiveBoundaryKind,
    /// For a bracket: below, then above, going up the axis (`false` for a falling one).
    pub rising: Option<bool>,
    /// The decided ends, in the axis's column unit (for `all_below` the last value decided
    /// below, for `all_above` the first decided above).
    pub below: Option<f64>,
    pub above: Option<f64>,
    /// Axis values between the ends still undecided.
    pub undecided_between: Vec<f64>,
    /// Brackets on this boundary's line (controller and other axes' values): more than one
    /// where the failure rate crosses the threshold more than once.
    pub crossings: usize,
    /// At most one crossing on the line. A line that is not monotone is refined at every
    /// crossing its coarse values show; a window narrower than their spacing can be missed.
    pub monotone: bool,
    pub runs: u64,
    /// Runs a uniform grid needs for the same bracket.
    pub uniform_grid_runs: Option<u64>,
}

/// The search's boundaries, typed.
pub fn boundaries(plan: &Plan, boundaries: &[Boundary]) -> Vec<AdaptiveBoundary> {
    let d = plan.layout.adaptive().expect("an adaptive plan");
    let r = d.refine.as_ref().expect("a refined plan");
    let threshold = match d.settings.rule {
        StopRule::Decide { threshold, .. } => Some(threshold),
        StopRule::Halfwidth { .. } => None,
    };
    let crossings = line_crossings(boundaries);
    boundaries
        .iter()
        .map(|b| {
            let coords = d.coords(b.line_base);
            let rising = b.from_state == CellState::Below;
            let n = crossings
                .get(&(b.controller, b.line_base))
                .copied()
                .unwrap_or(0);
            use AdaptiveBoundaryKind as K;
            let (kind, below, above) = match b.kind {
                BoundaryKind::Bracket if rising => (K::Bracket, b.lo, b.hi),
                BoundaryKind::Bracket => (K::Bracket, b.hi, b.lo),
                BoundaryKind::AllBelow => (K::AllBelow, b.hi, None),
                BoundaryKind::AllAbove => (K::AllAbove, None, b.lo),
                BoundaryKind::NoDecision => (K::NoDecision, None, None),
                BoundaryKind::Running => (K::Running, None, None),
            };
            AdaptiveBoundary {
                controller: plan.controllers[b.controller as usize].name().to_string(),
                point: super::records::Point(
                    (0..plan.grid.len())
                        .filter(|&k| k != r.index)
                        .map(|k| {
                            (
                                column_of_axis(plan.grid[k].axis).to_string(),
                                super::group::Key::from(&plan.grid[k].values[coords[k]]),
                            )
                        })
                        .collect(),
                ),
                axis: column_of_axis(plan.grid[r.index].axis).to_string(),
                threshold,
                kind,
                rising: (b.kind == BoundaryKind::Bracket).then_some(rising),
                below,
                above,
                undecided_between: b.undecided_between.clone(),
                crossings: n,
                monotone: n <= 1,
                runs: b.line_runs,
                uniform_grid_runs: uniform_grid_runs(plan, b),
            }
        })
        .collect()
}

/// The brackets on each line, `(controller, line base) → count`.
fn line_crossings(boundaries: &[Boundary]) -> std::collections::BTreeMap<(u64, u64), usize> {
    let mut n = std::collections::BTreeMap::new();
    for b in boundaries
        .iter()
        .filter(|b| b.kind == BoundaryKind::Bracket)
    {
        *n.entry((b.controller, b.line_base)).or_insert(0) += 1;
    }
    n
}

/// The note under a boundary search's table when some line crosses the threshold more than
/// once (`None` when every line is monotone): the search refined every crossing, and what it
/// cannot see.
pub fn monotone_note(boundaries: &[Boundary]) -> Option<String> {
    let lines = line_crossings(boundaries)
        .into_values()
        .filter(|&n| n > 1)
        .count();
    (lines > 0).then(|| {
        format!(
            "note: {lines} line(s) are not monotone (the failure rate crosses the threshold more than once): the search refined every crossing its coarse values show, each as its own bracket; a safe or failing window narrower than the coarse spacing would be missed, so add coarse values where one may hide"
        )
    })
}

/// The probability with which the uniform grid of [`uniform_grid_runs`] decides each
/// bracket end (a design's power).
pub const GRID_POWER: f64 = 0.9;

/// The runs a uniform grid needs to give boundary `b` the same bracket: the grid's points at
/// the tolerance's resolution over the axis's range, each with the replicates a fixed-n
/// Wilson interval needs to decide the harder of the bracket's two ends at the same
/// confidence with probability [`GRID_POWER`], at the rates the search estimated there (the
/// grid holds both ends as neighbours). `None` for a line without a decided cell.
pub fn uniform_grid_runs(plan: &Plan, b: &Boundary) -> Option<u64> {
    let d = plan.layout.adaptive()?;
    let r = d.refine.as_ref()?;
    let tol = d.settings.refine.as_ref()?.tolerance;
    let StopRule::Decide {
        threshold,
        confidence,
    } = d.settings.rule
    else {
        return None;
    };
    let range = r.coarse.last()? - r.coarse.first()?;
    let points = (range / tol - 1e-9).ceil() as u64 + 1;
    let n = [b.lo_tally, b.hi_tally]
        .iter()
        .filter(|t| t.runs > 0)
        .filter_map(|t| {
            let p = t.failures as f64 / t.runs as f64;
            fixed_n_to_decide(p, threshold, confidence, GRID_POWER, 1 << 20)
        })
        .max()?;
    Some(points * n)
}

/// The boundary search's result: per controller and combination of the other grid axes, the
/// bracket on the refined axis and the runs spent, beside a uniform grid's cost.
pub fn boundary_table(plan: &Plan, boundaries: &[Boundary]) -> Table {
    let d = plan.layout.adaptive().expect("an adaptive plan");
    let r = d.refine.as_ref().expect("a refined plan");
    let axis = column_of_axis(plan.grid[r.index].axis);
    let threshold = match d.settings.rule {
        StopRule::Decide { threshold, .. } => threshold,
        StopRule::Halfwidth { .. } => f64::NAN,
    };
    let others: Vec<usize> = (0..plan.grid.len()).filter(|&k| k != r.index).collect();
    let mut headers: Vec<String> = vec!["controller".into()];
    headers.extend(
        others
            .iter()
            .map(|&k| column_of_axis(plan.grid[k].axis).to_string()),
    );
    let t_pct = pct(threshold);
    for h in [
        format!("last {axis} below {t_pct}%"),
        format!("first {axis} above {t_pct}%"),
        "bracket".to_string(),
        "undecided between".to_string(),
        "runs".to_string(),
        "uniform grid runs".to_string(),
    ] {
        headers.push(h);
    }
    let mut align = vec![Align::Left];
    align.extend(others.iter().map(|_| Align::Right));
    align.extend([Align::Right, Align::Right, Align::Left, Align::Left]);
    align.extend([Align::Right, Align::Right]);
    let h: Vec<&str> = headers.iter().map(|s| s.as_str()).collect();
    let mut t = Table::new(&h, &align);
    let crossings = line_crossings(boundaries);
    let mut seen: std::collections::BTreeMap<(u64, u64), usize> = Default::default();
    for b in boundaries {
        let coords = d.coords(b.line_base);
        let mut row = vec![plan.controllers[b.controller as usize].name().to_string()];
        row.extend(others.iter().map(|&k| grid_value(plan, k, coords[k])));
        let (below, above, bracket) = bracket_cells(b);
        let line = (b.controller, b.line_base);
        let bracket = match crossings.get(&line) {
            Some(&n) if n > 1 && b.kind == BoundaryKind::Bracket => {
                let k = seen.entry(line).or_insert(0);
                *k += 1;
                format!("{bracket}; crossing {k} of {n}, not monotone")
            }
            _ => bracket,
        };
        row.extend([below, above, bracket]);
        row.push(if b.undecided_between.is_empty() {
            "-".to_string()
        } else {
            b.undecided_between
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        });
        row.push(b.line_runs.to_string());
        row.push(uniform_grid_runs(plan, b).map_or("-".to_string(), |n| n.to_string()));
        t.push(row);
    }
    t
}

/// The "last below", "first above" and "bracket" cells of boundary `b`'s row.
fn bracket_cells(b: &Boundary) -> (String, String, String) {
    let num = |v: Option<f64>| v.map_or("-".to_string(), crate::text::shortest);
    match b.kind {
        BoundaryKind::Bracket if b.from_state == CellState::Below => (
            num(b.lo),
            num(b.hi),
            format!(
                "width {}",
                num(b.hi.zip(b.lo).map(|(h, l)| crate::text::tidy(h - l)))
            ),
        ),
        BoundaryKind::Bracket => (
            num(b.hi),
            num(b.lo),
            "falling: above, then below".to_string(),
        ),
        BoundaryKind::AllBelow => (
            num(b.hi),
            "-".into(),
            "none found: every decided value is below".to_string(),
        ),
        BoundaryKind::AllAbove => (
            "-".into(),
            num(b.lo),
            "none found: every decided value is above (none safe)".to_string(),
        ),
        BoundaryKind::NoDecision => ("-".into(), "-".into(), "no cell decided".to_string()),
        BoundaryKind::Running => ("-".into(), "-".into(), "still running".to_string()),
    }
}

/// The search's runs against the uniform grid's, over every line with a decided cell: each
/// line's runs once, and its grid once (the largest of its boundaries' grids, since one grid
/// serves all of a line's brackets). `(search, grid)`.
pub fn search_vs_grid(plan: &Plan, boundaries: &[Boundary]) -> (u64, u64) {
    let mut lines: std::collections::BTreeMap<(u64, u64), (u64, u64)> = Default::default();
    for b in boundaries {
        if let Some(g) = uniform_grid_runs(plan, b) {
            let e = lines
                .entry((b.controller, b.line_base))
                .or_insert((b.line_runs, 0));
            e.1 = e.1.max(g);
        }
    }
    lines
        .values()
        .fold((0, 0), |(s, g), (ls, lg)| (s + ls, g + lg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adaptive::Tallies;

    /// A boundary search whose DFL line crosses the threshold three times (fails, is safe,
    /// fails again) and whose Lyapunov line once: every DFL bracket says it is one crossing
    /// of three on a line that is not monotone, the note says so once, and Lyapunov's bracket
    /// is monotone.
    #[test]
    fn a_line_that_crosses_more_than_once_is_named_not_monotone() {
        let toml = "name = 'nm'\nseed = 1\ncontrollers = ['lyapunov', 'dfl']\nstep_s = 0.001\n[axes]\ndelay_s = { values = [0.0, 0.032, 0.064, 0.096, 0.128] }\n[adaptive]\nround_replicates = 32\nmax_replicates = 256\ndecide = { threshold = 0.05, confidence = 0.95 }\nrefine = { axis = \"delay_s\", tolerance = 0.004 }\n";
        let plan = Plan::from_toml(toml, "nm.toml").unwrap();
        let d = plan.layout.adaptive().unwrap();
        let r = d.refine.as_ref().unwrap();
        let fails = |x: f64, c: u64| match c {
            0 => x >= 0.1,
            _ => (0.01..0.05).contains(&x) || x >= 0.07,
        };
        let mut t = Tallies::new();
        for k in 0.. {
            let p = d.plan_round(k, &t);
            if p.cells.is_empty() {
                break;
            }
            for c in &p.cells {
                let x = r.values[d.coords(c.grid_index)[r.index]];
                let e = t.entry((c.grid_index, c.controller)).or_default();
                e.runs = c.to;
                e.failures = if fails(x, c.controller) { c.to } else { 0 };
            }
        }
        let found = d.boundaries(&t);
        let typed = boundaries(&plan, &found);
        let dfl: Vec<&AdaptiveBoundary> = typed.iter().filter(|b| b.controller == "dfl").collect();
        assert_eq!(dfl.len(), 3, "{typed:?}");
        assert!(dfl.iter().all(|b| b.crossings == 3 && !b.monotone));
        let lyap: Vec<&AdaptiveBoundary> = typed
            .iter()
            .filter(|b| b.controller == "lyapunov")
            .collect();
        assert_eq!(lyap.len(), 1);
        assert!(lyap[0].crossings == 1 && lyap[0].monotone);
        let text = boundary_table(&plan, &found).to_aligned();
        for k in 1..=3 {
            assert!(
                text.contains(&format!("crossing {k} of 3, not monotone")),
                "{text}"
            );
        }
        assert_eq!(text.matches("not monotone").count(), 3, "{text}");
        let note = monotone_note(&found).unwrap();
        assert!(
            note.starts_with("note: 1 line(s) are not monotone"),
            "{note}"
        );
        // Each crossing is bracketed within the tolerance.
        for b in &dfl {
            let (lo, hi) = (b.below.unwrap(), b.above.unwrap());
            assert!((hi - lo).abs() <= 0.004 + 1e-12, "{b:?}");
        }
        let monotone: Vec<Boundary> = found.into_iter().filter(|b| b.controller == 0).collect();
        assert_eq!(monotone_note(&monotone), None);
    }
}
