//! `skidlab summarize`: tables, boundaries and figures of one or more sweep directories.

use super::super::args::*;
use super::super::common::*;
use crate::analysis::plot::figures;
use crate::analysis::report;
use crate::experiment::Plan;
use crate::registry::Registry;
use crate::store::integrity::Verify;
use crate::store::sweep_set::SweepSet;
use anyhow::{Context, Result};

/// The columns `summarize --boundary` accepts: grid axes with at least two values, read from
/// the experiment text the manifest carries (falling back to the manifest's grid columns).
pub(crate) fn boundary_axes(m: &crate::store::manifest::Manifest, reg: &Registry) -> Vec<String> {
    match Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg) {
        Ok(plan) => plan
            .grid
            .iter()
            .filter(|g| g.values.len() >= 2)
            .map(|g| crate::columns::of_axis(g.axis).to_string())
            .collect(),
        Err(_) => m.grid_columns.clone(),
    }
}

/// What the flags resolve to, all checked before anything is read or written.
pub(crate) struct Resolved {
    /// Grouping columns.
    pub(crate) by: Vec<String>,
    /// Heatmap axes (x, y), if one is drawn.
    heat: Option<(String, String)>,
    /// The axis of the RMS figure, if one is drawn.
    rms_axis: Option<String>,
    /// Boundaries scan from the largest value down (`--descending`), in tables and figures.
    descending: bool,
    /// An adaptive sweep whose only varied grid axis is the figure's: each group is one cell
    /// the search decided, and the failure figure draws what it decided with.
    decided: Option<Decided>,
}

/// What an adaptive search decided its cells with, and the brackets it found: the failure
/// figure draws these (the intervals, threshold and boundaries its tables print), not a
/// fixed-n Wilson interval and a boundary scanned at `--threshold`.
pub(crate) struct Decided {
    sequence: crate::stats::sequential::ConfidenceSequence,
    confidence: f64,
    threshold: f64,
    /// (controller, one end, the other end) of every bracket, in the axis's column unit.
    brackets: Vec<(String, f64, f64)>,
}

pub(crate) fn summarize(a: SummarizeArgs, reg: &Registry) -> Result<()> {
    if super::search::summarize(&a)? {
        return Ok(());
    }
    let mut set = open_set(&a.dirs, a.view.dedupe)?;
    let m = set.manifest().clone();
    let r = resolve(&a.view, &set, &m, reg)?;
    if a.format == FormatArg::Parquet && a.out.is_none() {
        return Err(UsageError("--format parquet needs --out FILE".into()).into());
    }
    let c = verified(&mut set)?;
    for p in c.problems() {
        eprintln!("warning: {p}");
    }
    let summary = crate::analysis::group::summarize(&set, &r.by)?;
    let mut text = render(&a, &summary)?;
    let boundary_json = boundary(&a, &set, &mut text)?;
    let adaptive_json = adaptive_tables(&a, &set, reg, &mut text)?;
    if a.format == FormatArg::Json {
        let v = serde_json::json!({
            "experiment": {"name": m.experiment_name, "hash": m.experiment_hash},
            "by": r.by,
            "groups": report::long_table(&summary).to_json(),
            "boundary": boundary_json,
            "adaptive": adaptive_json,
        });
        text = serde_json::to_string_pretty(&v).expect("JSON serialises") + "\n";
    }
    match (&a.out, a.format) {
        (_, FormatArg::Parquet) => {}
        (Some(out), _) => write_out(out, text.as_bytes(), "--out")?,
        (None, _) => out!("{text}")?,
    }
    if let Some(dir) = &a.plots {
        write_figures(dir, &set, &r, &a, reg)?;
    }
    Ok(())
}

/// Verify every part in full: only parts that pass are summarised, and a corrupt one is an
/// error (each named once).
pub(crate) fn verified(set: &mut SweepSet) -> Result<crate::store::sweep_set::Completeness> {
    let c = set.verify(Verify::Full)?;
    if c.is_corrupt() {
        for (f, why) in &c.bad_parts {
            eprintln!("error: {}: {why}", f.display());
        }
        return Err(CorruptParts(c.bad_parts.len()).into());
    }
    if c.is_over_complete() {
        return Err(UsageError(c.problems().remove(0)).into());
    }
    for note in c.dedupe_notes() {
        eprintln!("note: {note}");
    }
    Ok(c)
}

/// Check every flag against the sweep's columns and grid, and fill in the defaults.
pub(crate) fn resolve(
    a: &ViewArgs,
    set: &SweepSet,
    m: &crate::store::manifest::Manifest,
    reg: &Registry,
) -> Result<Resolved> {
    let names = column_names(set)?;
    let check_col = |name: &str, flag: &str| -> Result<()> {
        if !names.iter().any(|n| n == name) {
            let hint = crate::text::did_you_mean(name, names.iter().map(String::as_str))
                .map(|s| format!("did you mean `{s}`? "))
                .unwrap_or_default();
            return Err(UsageError(format!(
                "{flag}: no column `{name}`; {hint}columns are: {}",
                names.join(", ")
            ))
            .into());
        }
        Ok(())
    };
    let varied: Vec<String> = m
        .grid_columns
        .iter()
        .filter(|c| *c != "controller")
        .cloned()
        .collect();
    let by: Vec<String> = if a.by.is_empty() {
        std::iter::once("controller".to_string())
            .chain(varied.iter().cloned())
            .collect()
    } else {
        a.by.clone()
    };
    for (i, b) in by.iter().enumerate() {
        check_col(b, "--by")?;
        if by[..i].contains(b) {
            return Err(
                UsageError(format!("--by: `{b}` is given twice; name each column once")).into(),
            );
        }
    }
    check_threshold_and_boundary(a, m, reg)?;
    let heat = match &a.heatmap {
        Some(s) => {
            let (x, y) = s
                .split_once(',')
                .ok_or_else(|| UsageError(format!("--heatmap: '{s}' is not X,Y")))?;
            check_col(x, "--heatmap")?;
            check_col(y, "--heatmap")?;
            if x == y {
                return Err(
                    UsageError(format!("--heatmap: needs two different columns, got {s}")).into(),
                );
            }
            for c in [x, y] {
                check_cardinality(set, c, "--heatmap", MAX_HEATMAP_VALUES)?;
            }
            Some((x.to_string(), y.to_string()))
        }
        None if varied.len() >= 2 => Some((varied[0].clone(), varied[1].clone())),
        None => None,
    };
    let rms_axis = match &a.rms_vs {
        Some(x) => {
            check_col(x, "--rms-vs")?;
            check_cardinality(set, x, "--rms-vs", MAX_AXIS_VALUES)?;
            Some(x.clone())
        }
        None => varied.iter().find(|c| *c != "reference").cloned(),
    };
    let decided = decided(set, m, reg, rms_axis.as_deref())?;
    Ok(Resolved {
        by,
        heat,
        rms_axis,
        descending: a.descending,
        decided,
    })
}

/// What an adaptive sweep (with a threshold rule) decided its cells with, when the figure's
/// axis `x` is its only grid axis with more than one value (so that each group of the figure
/// is one cell).
fn decided(
    set: &SweepSet,
    m: &crate::store::manifest::Manifest,
    reg: &Registry,
    x: Option<&str>,
) -> Result<Option<Decided>> {
    use crate::adaptive::{BoundaryKind, StopRule};
    let (Some(x), Some(_)) = (x, &m.round) else {
        return Ok(None);
    };
    let plan = Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg)?;
    let Some(d) = &plan.adaptive else {
        return Ok(None);
    };
    let StopRule::Decide {
        threshold,
        confidence,
    } = d.settings.rule
    else {
        return Ok(None);
    };
    let one_axis = plan
        .grid
        .iter()
        .all(|g| crate::columns::of_axis(g.axis) == x || g.values.len() <= 1);
    if !one_axis {
        return Ok(None);
    }
    let tallies = crate::exec::adaptive::tallies(&plan, &set.dirs[0], u64::MAX)?;
    let brackets = d
        .boundaries(&tallies)
        .into_iter()
        .filter(|b| b.kind == BoundaryKind::Bracket)
        .filter_map(|b| {
            let name = plan.controllers[b.controller as usize].name().to_string();
            Some((name, b.lo?, b.hi?))
        })
        .collect();
    Ok(Some(Decided {
        sequence: d.settings.sequence(),
        confidence,
        threshold,
        brackets,
    }))
}

/// The most distinct values a heatmap axis shows (a cell each).
const MAX_HEATMAP_VALUES: usize = 60;

/// The most distinct values the x axis of a figure against a column shows (a point each).
const MAX_AXIS_VALUES: usize = 200;

/// Refuse a figure axis `column` with more than `cap` distinct values (a seed, a run id, a
/// random axis's draws): it would not finish, or make a figure no one can read.
fn check_cardinality(set: &SweepSet, column: &str, flag: &str, cap: usize) -> Result<()> {
    let n = crate::analysis::group::count_distinct(set, column, cap)?;
    if n > cap {
        return Err(UsageError(format!(
            "{flag}: `{column}` has more than {cap} distinct values, more than the figure can show (one {} each); choose a grid axis, or bin the column in a notebook",
            if flag == "--heatmap" { "cell" } else { "point" }
        ))
        .into());
    }
    Ok(())
}

/// `--threshold` is a rate in (0, 1); `--boundary` names a grid axis with two or more values.
fn check_threshold_and_boundary(
    a: &ViewArgs,
    m: &crate::store::manifest::Manifest,
    reg: &Registry,
) -> Result<()> {
    if !(a.threshold > 0.0 && a.threshold < 1.0) {
        return Err(UsageError(format!(
            "--threshold: needs a failure rate in (0, 1), got {}",
            a.threshold
        ))
        .into());
    }
    let Some(axis) = &a.boundary else {
        return Ok(());
    };
    let allowed = boundary_axes(m, reg);
    if allowed.contains(axis) {
        return Ok(());
    }
    Err(UsageError(format!(
        "--boundary: `{axis}` is not a grid axis with two or more values; {}",
        if allowed.is_empty() {
            "this sweep has none, so it has no boundary to report".to_string()
        } else {
            format!("use one of: {}", allowed.join(", "))
        }
    ))
    .into())
}

/// The summary in the chosen text format (empty for JSON, built later with the boundary; and
/// for Parquet, written to `--out` here).
fn render(a: &SummarizeArgs, summary: &crate::analysis::group::Summary) -> Result<String> {
    Ok(match a.format {
        FormatArg::Table => report::readable_table(summary).to_aligned(),
        FormatArg::Markdown => report::readable_table(summary).to_markdown(),
        FormatArg::Csv => report::long_table(summary).to_csv(),
        FormatArg::Json => String::new(),
        FormatArg::Parquet => {
            let out = a.out.as_ref().expect("checked in resolve");
            let batch = report::to_batch(summary)?;
            let mut bytes = vec![];
            crate::store::sink::write_single_batch(&mut bytes, &batch)
                .with_context(|| format!("encoding --out {} as Parquet", out.display()))?;
            write_out(out, &bytes, "--out")?;
            String::new()
        }
    })
}

/// The `--boundary` table: appended to `text` in text formats, returned as JSON.
fn boundary(a: &SummarizeArgs, set: &SweepSet, text: &mut String) -> Result<serde_json::Value> {
    let Some(axis) = &a.view.boundary else {
        return Ok(serde_json::Value::Null);
    };
    let s = crate::analysis::group::summarize(set, &["controller".to_string(), axis.clone()])?;
    let bs = crate::analysis::group::boundaries(&s, a.view.threshold, a.view.descending);
    let t = report::boundary_table(&bs, false);
    if a.format != FormatArg::Json {
        text.push_str(&format!(
            "\nRobustness boundary along {axis} (failure rate < {}%):\n",
            100.0 * a.view.threshold
        ));
        text.push_str(&match a.format {
            FormatArg::Markdown => t.to_markdown(),
            FormatArg::Csv => t.to_csv(),
            _ => t.to_aligned(),
        });
    }
    Ok(serde_json::json!({
        "axis": axis,
        "threshold": a.view.threshold,
        "descending": a.view.descending,
        "rows": report::boundary_json(&bs),
    }))
}

/// An adaptive sweep's cells with their decisions and, for a boundary search, its brackets:
/// appended to `text` in text formats, returned as JSON (null for a plain sweep).
pub(crate) fn adaptive_tables(
    a: &SummarizeArgs,
    set: &SweepSet,
    reg: &Registry,
    text: &mut String,
) -> Result<serde_json::Value> {
    use crate::exec::adaptive;
    let m = set.manifest();
    if m.round.is_none() {
        return Ok(serde_json::Value::Null);
    }
    let plan = Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg)?;
    let Some(d) = &plan.adaptive else {
        return Ok(serde_json::Value::Null);
    };
    let dir = &set.dirs[0];
    let tallies = adaptive::tallies(&plan, dir, u64::MAX)?;
    let state = adaptive::read_state(dir)?;
    let progress = adaptive::progress(&plan, dir)?;
    let done = progress.done;
    if !done {
        eprintln!(
            "warning: {}: {}; every table is provisional: cells marked open will get more runs",
            dir.display(),
            progress.describe()
        );
    }
    let cells = crate::analysis::adaptive::cell_table(&plan, &tallies);
    let found = d.boundaries(&tallies);
    let bounds = d
        .refine
        .as_ref()
        .map(|_| crate::analysis::adaptive::boundary_table(&plan, &found));
    let (search, grid) = crate::analysis::adaptive::search_vs_grid(&plan, &found);
    let render = |t: &crate::analysis::render::Table| match a.format {
        FormatArg::Markdown => t.to_markdown(),
        FormatArg::Csv => t.to_csv(),
        _ => t.to_aligned(),
    };
    if a.format != FormatArg::Json && a.format != FormatArg::Parquet {
        text.push_str(&format!(
            "\nAdaptive cells ({} rounds, {}):\n",
            state.as_ref().map_or(0, |s| s.rounds.len()),
            if done { "complete" } else { "running" }
        ));
        text.push_str(&render(&cells));
        if let Some(b) = &bounds {
            text.push_str("\nBoundaries found by the search:\n");
            text.push_str(&render(b));
            if grid > 0 {
                text.push_str(&format!(
                    "\nThe search spent {search} runs; a uniform grid at the tolerance's resolution needs {grid} ({:.1}× as many) to decide the same bracket ends with {:.0} % probability each.\n",
                    grid as f64 / search as f64,
                    100.0 * crate::analysis::adaptive::GRID_POWER
                ));
            }
        }
    }
    Ok(serde_json::json!({
        "status": if done { "complete" } else { "running" },
        "progress": progress,
        "settings": d.settings,
        "rounds": state.map(|s| s.rounds),
        "cells": crate::analysis::adaptive::cell_json(&plan, &tallies),
        "boundaries": bounds.map(|_| crate::analysis::adaptive::boundary_json(&plan, &found)),
        "search_runs": search,
        "uniform_grid_runs": grid,
    }))
}

/// `--plots DIR`: the failure heatmaps, failure rate and RMS error against an axis, the RMS
/// error's CDF, and the paper figures of every stored trace.
fn write_figures(
    dir: &std::path::Path,
    set: &SweepSet,
    r: &Resolved,
    a: &SummarizeArgs,
    reg: &Registry,
) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating --plots directory {}", dir.display()))?;
    let sc = scale(a.dpi)?;
    let mut written = vec![];
    let sweep = sweep_figures(set, r, a.view.threshold)?;
    if sweep.is_empty() {
        eprintln!("note: no sweep figures: the sweep has no rows yet");
    }
    for (stem, fig) in sweep {
        written.extend(fig.save(&dir.join(stem), &sc)?);
    }
    for (stem, ctx, samples) in trace_figures(set, reg)? {
        written.extend(figures::paper_figures(dir, &stem, &ctx, &samples, &sc)?);
    }
    eprintln!(
        "{} figure files written to {}",
        written.len(),
        dir.display()
    );
    Ok(())
}

/// One sweep figure, whichever kind.
pub(crate) enum SweepFigure {
    Heatmap(crate::analysis::group::Summary, Vec<String>),
    Rms(crate::analysis::group::Summary, Vec<String>),
    Failure(
        crate::analysis::group::Summary,
        Vec<String>,
        f64,
        Vec<(String, f64, f64)>,
        /// The legend's name of the failure rate's interval.
        String,
    ),
    Cdf(figures::RmsCdf),
}

/// Build the concrete figure of a [`SweepFigure`] as `$f` and evaluate `$body` with it (the
/// figure trait's methods are generic, so one match serves every use).
macro_rules! with_figure {
    ($fig:expr, |$f:ident| $body:expr) => {
        match $fig {
            SweepFigure::Heatmap(s, p) => {
                let $f = &figures::FailureHeatmap {
                    summary: s,
                    pooled: p.clone(),
                };
                $body
            }
            SweepFigure::Rms(s, p) => {
                let $f = &figures::RmsVsAxis {
                    summary: s,
                    pooled: p.clone(),
                };
                $body
            }
            SweepFigure::Failure(s, p, t, b, i) => {
                let $f = &figures::FailureVsAxis {
                    summary: s,
                    pooled: p.clone(),
                    threshold: *t,
                    boundaries: b.clone(),
                    interval: i.clone(),
                };
                $body
            }
            SweepFigure::Cdf(c) => {
                let $f = c;
                $body
            }
        }
    };
}

impl SweepFigure {
    fn save(
        &self,
        stem: &std::path::Path,
        sc: &crate::analysis::plot::style::Scale,
    ) -> Result<Vec<std::path::PathBuf>> {
        Ok(with_figure!(self, |f| figures::save_png_and_svg(
            stem, f, sc
        )?))
    }

    /// A sentence saying what the figure shows (the report's caption and the SVG's title).
    pub(crate) fn caption(&self) -> String {
        use crate::analysis::plot::figure::pooled_note;
        use crate::analysis::plot::labels::axis_label;
        let axis = |s: &crate::analysis::group::Summary, k: usize| {
            s.by.get(k).map_or_else(String::new, |c| axis_label(c))
        };
        let (text, pooled) = match self {
            SweepFigure::Heatmap(s, p) => (
                format!(
                    "Failure rate of each controller over {} × {}, with the paired difference between the laws",
                    axis(s, 1),
                    axis(s, 2)
                ),
                p,
            ),
            SweepFigure::Failure(s, p, t, _, i) => (
                format!(
                    "Failure rate against {} with {i} intervals, the {} % threshold and each law's boundary",
                    axis(s, 1),
                    crate::text::shortest(100.0 * t)
                ),
                p,
            ),
            SweepFigure::Rms(s, p) => (
                format!(
                    "RMS error of the surviving runs against {}, with 95 % intervals",
                    axis(s, 1)
                ),
                p,
            ),
            SweepFigure::Cdf(_) => (
                "Empirical CDF of the RMS error over all runs, a failed run counting as +∞".to_string(),
                &vec![],
            ),
        };
        match pooled_note(pooled) {
            Some(n) => format!("{text} ({n})."),
            None => format!("{text}."),
        }
    }

    /// The figure as inline SVG.
    pub(crate) fn svg(&self, sc: &crate::analysis::plot::style::Scale) -> Result<String> {
        with_figure!(self, |f| figures::render_svg(f, sc))
            .map_err(|e| anyhow::anyhow!("drawing a figure: {e}"))
    }
}

/// The grid columns a figure grouped by `by` pools over.
fn pooled(set: &SweepSet, by: &[String]) -> Vec<String> {
    set.manifest()
        .grid_columns
        .iter()
        .filter(|c| !by.contains(c))
        .cloned()
        .collect()
}

/// The sweep figures the resolved flags ask for, with their file stems.
pub(crate) fn sweep_figures(
    set: &SweepSet,
    r: &Resolved,
    threshold: f64,
) -> Result<Vec<(String, SweepFigure)>> {
    use crate::analysis::group::summarize;
    let mut out = vec![];
    if set.part_files()?.is_empty() {
        // No rows yet (a shard that has just started): nothing to draw a sweep figure of.
        return Ok(out);
    }
    if let Some((x, y)) = &r.heat {
        let by = vec!["controller".to_string(), x.clone(), y.clone()];
        let s = summarize(set, &by)?;
        out.push((
            format!("failure_heatmap_{x}_{y}"),
            SweepFigure::Heatmap(s, pooled(set, &by)),
        ));
    }
    if let Some(x) = &r.rms_axis {
        let by = vec!["controller".to_string(), x.clone()];
        let s = summarize(set, &by)?;
        // The bracket the table prints; only where the axis has a failing value beyond it (a
        // boundary, not the range's end).
        let bs: Vec<(String, f64, f64)> =
            crate::analysis::group::boundaries(&s, threshold, r.descending)
                .into_iter()
                .filter_map(|b| {
                    let lo = b.last_ok.as_ref()?.as_f64()?;
                    let hi = b.first_failing.as_ref()?.as_f64()?;
                    Some((b.controller.clone(), lo, hi))
                })
                .collect();
        let mut rates = s.clone();
        let (mut threshold, mut bs, mut interval) = (threshold, bs, "95 % interval".to_string());
        if let Some(d) = &r.decided {
            // An adaptive sweep's cells: what its decisions were made with.
            for row in &mut rates.rows {
                (row.failure_rate_lo, row.failure_rate_hi) =
                    d.sequence.interval(row.failures, row.runs);
            }
            interval = format!(
                "{} % anytime-valid",
                crate::text::tidy(100.0 * d.confidence)
            );
            (threshold, bs) = (d.threshold, d.brackets.clone());
        }
        out.push((
            format!("failure_vs_{x}"),
            SweepFigure::Failure(rates, pooled(set, &by), threshold, bs, interval),
        ));
        out.push((format!("rms_vs_{x}"), SweepFigure::Rms(s, pooled(set, &by))));
    }
    out.push(("rms_cdf".into(), SweepFigure::Cdf(rms_cdf(set)?)));
    Ok(out)
}

/// Every non-failed run's RMS error, per controller, sorted; and each one's failed runs.
fn rms_cdf(set: &SweepSet) -> Result<figures::RmsCdf> {
    use crate::store::dataset::{cell, for_each_batch, Cell};
    let mut by: std::collections::BTreeMap<String, (Vec<f64>, u64)> = Default::default();
    for part in set.part_files()? {
        for_each_batch(&part, Some(&["controller", "rms_error_m", "failed"]), |b| {
            let (c, r, f) = (
                b.column_by_name("controller").expect("projected"),
                b.column_by_name("rms_error_m").expect("projected"),
                b.column_by_name("failed").expect("projected"),
            );
            for i in 0..b.num_rows() {
                if let Cell::Str(name) = cell(c.as_ref(), i) {
                    let e = by.entry(name).or_default();
                    match (cell(f.as_ref(), i), cell(r.as_ref(), i)) {
                        (Cell::Bool(false), Cell::F64(v)) if v.is_finite() => e.0.push(v),
                        _ => e.1 += 1,
                    }
                }
            }
            Ok(())
        })?;
    }
    Ok(figures::RmsCdf {
        series: by
            .into_iter()
            .map(|(c, (mut v, f))| {
                v.sort_by(f64::total_cmp);
                (c, v, f)
            })
            .collect(),
    })
}

/// Every stored trace with its run's context (title from the run's parameters, t_skip, and
/// the failure time when the trace stops before the horizon).
pub(crate) fn trace_figures(
    set: &SweepSet,
    reg: &Registry,
) -> Result<Vec<(String, figures::TraceContext, Vec<crate::sim::TraceSample>)>> {
    let m = set.manifest();
    let plan = Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg).ok();
    let mut out = vec![];
    for d in &set.dirs {
        for f in crate::store::dataset::trace_files(d) {
            let samples = crate::store::trace_file::read_trace(&f)?;
            let stem = f
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("trace")
                .to_string();
            let id = stem
                .strip_prefix("run-")
                .and_then(|n| n.parse::<u64>().ok());
            let ctx = match (&plan, id) {
                (Some(p), Some(id)) => {
                    let spec = p.run_spec(id);
                    let horizon = spec.config.metrics.horizon_s;
                    let end = samples.last().map_or(horizon, |s| s.t);
                    let failed = (end < horizon - spec.config.sampling.step_s).then_some(end);
                    figures::TraceContext::of(&spec.config, Some(id), failed)
                }
                _ => figures::TraceContext {
                    title: stem.clone(),
                    ..Default::default()
                },
            };
            out.push((stem, ctx, samples));
        }
    }
    Ok(out)
}

/// The run table's columns: today's fixed ones, and those of the first part on disk (which add
/// the laws' counters, whatever binary wrote them).
pub(crate) fn column_names(set: &SweepSet) -> Result<Vec<String>> {
    let mut names: Vec<String> = crate::exec::record::schema(&[])
        .fields()
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    if let Some(first) = set.part_files()?.first() {
        for n in crate::store::dataset::column_names(first)? {
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    Ok(names)
}
