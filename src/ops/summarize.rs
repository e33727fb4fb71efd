//! `summarize`: the summary table of a sweep set grouped as the view asks, its `--boundary`
//! table, and an adaptive sweep's cells and brackets; one typed result that renders as text
//! (aligned, Markdown, CSV), JSON (its fields, keys sorted) or Parquet (the long table).

use super::output::Output;
use super::view::Resolved;
use super::{plan_of, OpError};
use crate::analysis::group::{Boundary, Summary};
use crate::analysis::records::Records;
use crate::analysis::render::{Table, TextFormat};
use crate::analysis::report;
use crate::analysis::search_summary::{RareEventSummary, WorstCaseSummary};
use crate::registry::Registry;
use crate::store::sweep_set::SweepSet;
use crate::store::Status;
use schemars::JsonSchema;
use serde::Serialize;

/// What `summarize` found.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SummarizeReport {
    pub experiment: ExperimentId,
    pub by: Vec<String>,
    /// The level of the groups' intervals (`failure_rate_lo`/`_hi` when Wilson, `rms_mean_lo_m`
    /// /`_hi_m`) and of the boundaries' `last_confident`.
    pub confidence: f64,
    /// One object per group: the `by` columns' values, then its statistics.
    pub groups: Vec<report::SummaryGroup>,
    /// `--boundary`'s table (null without one).
    pub boundary: Option<BoundaryReport>,
    /// Which interval `failure_rate_lo`/`_hi` are: "wilson" (95 %, fixed n) or, for an
    /// adaptive sweep grouped by its cells, "anytime" (the confidence sequence its decisions
    /// used, at its level).
    pub failure_rate_interval: &'static str,
    /// An adaptive sweep's search (null for a plain sweep).
    pub adaptive: Option<AdaptiveSummary>,
    #[serde(skip)]
    pub summary: Summary,
}

/// The experiment a result belongs to.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct ExperimentId {
    pub name: String,
    pub hash: String,
}

/// Each controller's boundary along one axis, per condition.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct BoundaryReport {
    pub axis: String,
    pub threshold: f64,
    pub descending: bool,
    /// The columns a boundary is computed per (each row's `condition` has their values).
    pub conditions: Vec<String>,
    /// The grid axes pooled over: a boundary holds averaged over their tested values.
    pub pooled_over: Vec<String>,
    pub rows: Vec<report::BoundaryRow>,
    #[serde(skip)]
    pub boundaries: Vec<Boundary>,
}

/// An adaptive sweep's state, cells and (for a boundary search) brackets.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct AdaptiveSummary {
    /// "complete" or "running".
    pub status: Status,
    pub progress: crate::exec::adaptive::Progress,
    pub settings: crate::adaptive::AdaptiveSettings,
    pub rounds: Option<Vec<crate::store::adaptive_state::RoundSummary>>,
    pub cells: Vec<crate::analysis::adaptive::AdaptiveCell>,
    pub boundaries: Option<Vec<crate::analysis::adaptive::AdaptiveBoundary>>,
    pub search_runs: u64,
    pub uniform_grid_runs: u64,
    /// Every cell and its decision, as printed.
    #[serde(skip)]
    pub cell_table: Table,
    /// The brackets, as printed (a boundary search only).
    #[serde(skip)]
    pub boundary_table: Option<Table>,
    /// The note when some line is not monotone (crosses the threshold more than once).
    #[serde(skip)]
    pub monotone_note: Option<String>,
}

/// The summary of `set`'s verified rows under the resolved view `r`.
pub fn summarize(set: &SweepSet, r: &Resolved, reg: &Registry) -> Result<SummarizeReport, OpError> {
    let m = set.manifest();
    let mut summary = crate::analysis::group::summarize(set, &r.by, r.confidence)?;
    let adaptive = adaptive(set, reg)?;
    // Grouped by the cells (the default), an adaptive sweep's rates carry the anytime-valid
    // intervals that decided them: a cell that stopped early has too few runs for a fixed-n
    // interval to mean what it says.
    if let (Some(a), true) = (&adaptive, r.by_given.is_empty()) {
        let cs = a.settings.sequence();
        for row in &mut summary.rows {
            (row.failure_rate_lo, row.failure_rate_hi) = cs.interval(row.failures, row.runs);
        }
        summary.anytime = Some(a.settings.rule.confidence());
    }
    let boundary = match &r.boundary {
        Some(axis) => Some(boundary(
            set,
            axis,
            (r.threshold, r.descending, r.confidence),
            &r.boundary_by,
            &r.boundary_pooled,
        )?),
        None => None,
    };
    Ok(SummarizeReport {
        experiment: ExperimentId {
            name: m.experiment_name.clone(),
            hash: m.experiment_hash.clone(),
        },
        by: r.by.clone(),
        confidence: r.confidence,
        groups: report::groups(&summary),
        boundary,
        failure_rate_interval: if summary.anytime.is_some() {
            "anytime"
        } else {
            "wilson"
        },
        adaptive,
        summary,
    })
}

/// Each controller's boundary along `axis` at every combination of the `conditions`' values
/// (the axes `pooled` are averaged over), at (threshold, descending, the confidence of the
/// upper bounds `last_confident` uses).
pub fn boundary(
    set: &SweepSet,
    axis: &str,
    (threshold, descending, confidence): (f64, bool, f64),
    conditions: &[String],
    pooled: &[String],
) -> Result<BoundaryReport, OpError> {
    let by: Vec<String> = std::iter::once("controller".to_string())
        .chain(conditions.iter().cloned())
        .chain(std::iter::once(axis.to_string()))
        .collect();
    let s = crate::analysis::group::summarize(set, &by, confidence)?;
    let bs = crate::analysis::group::boundaries(&s, threshold, descending);
    Ok(BoundaryReport {
        axis: axis.to_string(),
        threshold,
        descending,
        conditions: conditions.to_vec(),
        pooled_over: pooled.to_vec(),
        rows: report::boundary_rows(&bs),
        boundaries: bs,
    })
}

/// An adaptive sweep's cells with their decisions and, for a boundary search, its brackets
/// (`None` for a plain sweep).
pub fn adaptive(set: &SweepSet, reg: &Registry) -> Result<Option<AdaptiveSummary>, OpError> {
    use crate::analysis::adaptive as tables;
    use crate::exec::adaptive;
    let m = set.manifest();
    if m.round.is_none() {
        return Ok(None);
    }
    let plan = plan_of(m, reg)?;
    let Some(d) = plan.layout.adaptive() else {
        return Ok(None);
    };
    let dir = &set.dirs[0];
    let tallies = adaptive::tallies(&plan, dir, u64::MAX)?;
    let state = adaptive::read_state(dir)?;
    let progress = adaptive::progress(&plan, dir)?;
    let found = d.boundaries(&tallies);
    let (search_runs, uniform_grid_runs) = tables::search_vs_grid(&plan, &found);
    Ok(Some(AdaptiveSummary {
        status: if progress.done {
            Status::Complete
        } else {
            Status::Running
        },
        progress,
        settings: d.settings.clone(),
        rounds: state.map(|s| s.rounds),
        cells: tables::cells(&plan, &tallies),
        boundaries: d.refine.as_ref().map(|_| tables::boundaries(&plan, &found)),
        search_runs,
        uniform_grid_runs,
        cell_table: tables::cell_table(&plan, &tallies),
        boundary_table: d
            .refine
            .as_ref()
            .map(|_| tables::boundary_table(&plan, &found)),
        monotone_note: tables::monotone_note(&found),
    }))
}

impl BoundaryReport {
    /// ", per noise_scale", ", pooled over mass_error", or nothing: what the boundaries hold
    /// at, said wherever they are printed.
    pub fn scope(&self) -> String {
        let mut parts = vec![];
        if !self.conditions.is_empty() {
            parts.push(format!("per {}", self.conditions.join(" × ")));
        }
        if !self.pooled_over.is_empty() {
            parts.push(format!("pooled over {}", self.pooled_over.join(", ")));
        }
        if parts.is_empty() {
            String::new()
        } else {
            format!(", {}", parts.join(", "))
        }
    }
}

impl SummarizeReport {
    /// The report as text in format `f`: the summary table (controllers side by side when
    /// aligned or Markdown, the long table as CSV), then the boundary and adaptive tables.
    pub fn to_text(&self, f: TextFormat) -> String {
        let mut text = match f {
            TextFormat::Csv => report::long_table(&self.summary).to_csv(),
            _ => {
                let mut t = report::readable_table(&self.summary).to_text(f);
                t.extend(report::at_start_note(&self.summary));
                t
            }
        };
        if let Some(b) = &self.boundary {
            text.push_str(&format!(
                "\nRobustness boundary along {} (failure rate < {}%){}:\n",
                b.axis,
                100.0 * b.threshold,
                b.scope()
            ));
            text.push_str(&report::boundary_table(&b.boundaries, false).to_text(f));
        }
        if let Some(a) = self.adaptive.as_ref() {
            text.push_str(&a.to_text(f));
        }
        text
    }
}

impl AdaptiveSummary {
    /// The cells and brackets as text in format `f`.
    pub fn to_text(&self, f: TextFormat) -> String {
        let mut text = format!(
            "\nAdaptive cells ({} rounds, {}):\n",
            self.rounds.as_ref().map_or(0, Vec::len),
            self.status
        );
        text.push_str(&self.cell_table.to_text(f));
        if let Some(b) = &self.boundary_table {
            text.push_str("\nBoundaries found by the search:\n");
            text.push_str(&b.to_text(f));
            if let Some(n) = &self.monotone_note {
                text.push_str(&format!("\n{n}\n"));
            }
            let (search, grid) = (self.search_runs, self.uniform_grid_runs);
            if grid > 0 {
                text.push_str(&format!(
                    "\nThe search spent {search} runs; a uniform grid at the tolerance's resolution needs {grid} ({:.1}× as many) to decide the same bracket ends with {:.0} % probability each.\n",
                    grid as f64 / search as f64,
                    100.0 * crate::analysis::adaptive::GRID_POWER
                ));
            }
        }
        text
    }
}

impl Output for SummarizeReport {
    const SCHEMA: &'static str = "skidlab.summarize/2";

    fn to_text(&self, markdown: bool) -> String {
        SummarizeReport::to_text(
            self,
            if markdown {
                TextFormat::Markdown
            } else {
                TextFormat::Aligned
            },
        )
    }

    /// The long table: one row per group, full precision (the boundary and adaptive tables
    /// are in the JSON).
    fn records(&self) -> Option<Records> {
        let rows = self
            .groups
            .iter()
            .map(|g| (g.key.clone(), report::stat_cells(g)));
        Some(Records::of_points(&report::STAT_COLUMNS, rows.collect()))
    }
}

impl Output for RareEventSummary {
    const SCHEMA: &'static str = "skidlab.summarize.rare_event/2";

    fn to_text(&self, markdown: bool) -> String {
        use crate::analysis::rare_event::{levels_table, pooled_table, table};
        let (t, l) = (table(self), levels_table(&self.levels));
        let pooled = (!self.pooled.is_empty()).then(|| pooled_table(self));
        if markdown {
            let p = pooled.map_or(String::new(), |p| format!("{}\n", p.to_markdown()));
            return format!("{p}{}\n{}", t.to_markdown(), l.to_markdown());
        }
        let s = &self.settings;
        let p = pooled.map_or(String::new(), |p| {
            format!(
                "{} independent estimates per cell, pooled (δ empirical: their spread, the δ of one estimate):\n{}\n",
                self.repetitions,
                p.to_aligned()
            )
        });
        format!(
            "subset simulation of \"{}\": N = {} per level, p0 = {}, ρ = {}, {} runs in {:.1} s ({})\n{p}δ: from the estimate's genealogy (the concentration of its failures over their level-0 ancestors, which counts the correlation between levels); Au & Beck's, which leaves that out, beside it; lines: the distinct ancestors it rests on; interval p̂·exp(±t δ), t with the effective lines − 1 degrees of freedom\n{}\nlevels:\n{}",
            self.experiment.name,
            s.samples_per_level,
            s.level_probability,
            s.correlation,
            self.runs,
            self.wall_s,
            crate::store::search_state::status_text(self.status, &self.missing_shards),
            t.to_aligned(),
            l.to_aligned()
        )
    }

    /// One row per cell.
    fn records(&self) -> Option<Records> {
        Some(self.cell_records())
    }
}

impl Output for WorstCaseSummary {
    const SCHEMA: &'static str = "skidlab.summarize.worst_case/1";

    fn to_text(&self, markdown: bool) -> String {
        let t = crate::analysis::worst_case::table(self);
        if markdown {
            return t.to_markdown();
        }
        let replays: Vec<String> = self
            .cells
            .iter()
            .filter_map(|c| {
                let grid = crate::analysis::rare_event::point_label(&c.grid);
                let at = if c.grid.is_empty() {
                    String::new()
                } else {
                    format!(" at {grid}")
                };
                Some(format!("{}   # {}{at}", c.replay.as_ref()?, c.controller))
            })
            .collect();
        format!(
            "worst-case search of \"{}\" by {}: {} runs per cell over {}; noise seed {}; {} runs in {:.1} s ({})\ng: the margin e_fail − max error after t_skip, m (≤ 0: the run fails)\n{}\nreplay the worst runs:\n{}\n",
            self.experiment.name,
            self.settings.method.name(),
            self.settings.budget_runs,
            self.bounds
                .iter()
                .map(|b| format!("{} {}", b.axis, b.bounds))
                .collect::<Vec<_>>()
                .join(", "),
            self.noise_seed,
            self.runs,
            self.wall_s,
            crate::store::search_state::status_text(self.status, &self.missing_shards),
            t.to_aligned(),
            replays.join("\n")
        )
    }

    /// One row per cell.
    fn records(&self) -> Option<Records> {
        Some(self.cell_records())
    }
}
