//! `skidlab summarize`: tables, boundaries and figures of one or more sweep directories.

use super::super::args::*;
use super::super::common::*;
use crate::experiment::Plan;
use crate::plot::figures;
use crate::registry::Registry;
use crate::runner::integrity::Verify;
use crate::summary::report;
use crate::summary::sweep_set::SweepSet;
use anyhow::{Context, Result};

/// The columns `summarize --boundary` accepts: grid axes with at least two values, read from
/// the experiment text the manifest carries (falling back to the manifest's grid columns).
pub(crate) fn boundary_axes(m: &crate::runner::manifest::Manifest, reg: &Registry) -> Vec<String> {
    match Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg) {
        Ok(plan) => plan
            .grid
            .iter()
            .filter(|g| g.values.len() >= 2)
            .map(|g| crate::runner::record::column_of_axis(g.axis).to_string())
            .collect(),
        Err(_) => m.grid_columns.clone(),
    }
}

/// What the flags resolve to, all checked before anything is read or written.
struct Resolved {
    /// Grouping columns.
    by: Vec<String>,
    /// Heatmap axes (x, y), if one is drawn.
    heat: Option<(String, String)>,
    /// The axis of the RMS figure, if one is drawn.
    rms_axis: Option<String>,
}

pub(crate) fn summarize(a: SummarizeArgs, reg: &Registry) -> Result<()> {
    let mut set = open_set(&a.dirs)?;
    let m = set.manifest().clone();
    let r = resolve(&a, &set, &m, reg)?;
    // Only parts that pass verification are summarised; a corrupt one is an error.
    let c = set.verify(Verify::Full)?;
    if c.is_corrupt() {
        for (f, why) in &c.bad_parts {
            eprintln!("error: {}: {why}", f.display());
        }
        return Err(CorruptParts(c.bad_parts.len()).into());
    }
    for p in c.problems() {
        eprintln!("warning: {p}");
    }
    let summary = crate::summary::group::summarize(&set, &r.by)?;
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
        (Some(out), _) => std::fs::write(out, &text)
            .with_context(|| format!("writing --out {}", out.display()))?,
        (None, _) => print!("{text}"),
    }
    if let Some(dir) = &a.plots {
        write_figures(dir, &set, &r)?;
    }
    Ok(())
}

/// Check every flag against the sweep's columns and grid, and fill in the defaults.
fn resolve(
    a: &SummarizeArgs,
    set: &SweepSet,
    m: &crate::runner::manifest::Manifest,
    reg: &Registry,
) -> Result<Resolved> {
    let names = column_names(set)?;
    let check_col = |name: &str, flag: &str| -> Result<()> {
        if !names.iter().any(|n| n == name) {
            return Err(UsageError(format!(
                "{flag}: no column `{name}`; columns are: {}",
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
    for b in &by {
        check_col(b, "--by")?;
    }
    check_threshold_and_boundary(a, m, reg)?;
    if a.format == FormatArg::Parquet && a.out.is_none() {
        return Err(UsageError("--format parquet needs --out FILE".into()).into());
    }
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
            Some((x.to_string(), y.to_string()))
        }
        None if varied.len() >= 2 => Some((varied[0].clone(), varied[1].clone())),
        None => None,
    };
    let rms_axis = match &a.rms_vs {
        Some(x) => {
            check_col(x, "--rms-vs")?;
            Some(x.clone())
        }
        None => varied.iter().find(|c| *c != "reference").cloned(),
    };
    Ok(Resolved { by, heat, rms_axis })
}

/// `--threshold` is a rate in (0, 1); `--boundary` names a grid axis with two or more values.
fn check_threshold_and_boundary(
    a: &SummarizeArgs,
    m: &crate::runner::manifest::Manifest,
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
fn render(a: &SummarizeArgs, summary: &crate::summary::group::Summary) -> Result<String> {
    Ok(match a.format {
        FormatArg::Table => report::readable_table(summary).to_aligned(),
        FormatArg::Markdown => report::readable_table(summary).to_markdown(),
        FormatArg::Csv => report::long_table(summary).to_csv(),
        FormatArg::Json => String::new(),
        FormatArg::Parquet => {
            let out = a.out.as_ref().expect("checked in resolve");
            let batch = report::to_batch(summary)?;
            let f = std::fs::File::create(out)
                .with_context(|| format!("creating --out {}", out.display()))?;
            crate::runner::sink::write_single_batch(f, &batch)
                .with_context(|| format!("writing {}", out.display()))?;
            String::new()
        }
    })
}

/// The `--boundary` table: appended to `text` in text formats, returned as JSON.
fn boundary(a: &SummarizeArgs, set: &SweepSet, text: &mut String) -> Result<serde_json::Value> {
    let Some(axis) = &a.boundary else {
        return Ok(serde_json::Value::Null);
    };
    let s = crate::summary::group::summarize(set, &["controller".to_string(), axis.clone()])?;
    let bs = crate::summary::group::boundaries(&s, a.threshold, a.descending);
    let t = report::boundary_table(&bs);
    if a.format != FormatArg::Json {
        text.push_str(&format!(
            "\nRobustness boundary along {axis} (failure rate < {}%):\n",
            100.0 * a.threshold
        ));
        text.push_str(&match a.format {
            FormatArg::Markdown => t.to_markdown(),
            FormatArg::Csv => t.to_csv(),
            _ => t.to_aligned(),
        });
    }
    Ok(serde_json::json!({
        "axis": axis,
        "threshold": a.threshold,
        "descending": a.descending,
        "rows": t.to_json(),
    }))
}

/// An adaptive sweep's cells with their decisions and, for a boundary search, its brackets:
/// appended to `text` in text formats, returned as JSON (null for a plain sweep).
fn adaptive_tables(
    a: &SummarizeArgs,
    set: &SweepSet,
    reg: &Registry,
    text: &mut String,
) -> Result<serde_json::Value> {
    use crate::runner::adaptive;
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
    let done = state.as_ref().is_some_and(|s| s.status == "complete");
    if !done {
        eprintln!(
            "warning: {}: the adaptive sweep is not finished; cells marked open will get more runs (finish with skidlab run … --resume)",
            dir.display()
        );
    }
    let cells = crate::summary::adaptive::cell_table(&plan, &tallies);
    let found = d.boundaries(&tallies);
    let bounds = d
        .refine
        .as_ref()
        .map(|_| crate::summary::adaptive::boundary_table(&plan, &found));
    let (search, grid) = crate::summary::adaptive::search_vs_grid(&plan, &found);
    let render = |t: &crate::summary::render::Table| match a.format {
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
                    100.0 * crate::summary::adaptive::GRID_POWER
                ));
            }
        }
    }
    Ok(serde_json::json!({
        "status": if done { "complete" } else { "running" },
        "settings": d.settings,
        "rounds": state.map(|s| s.rounds),
        "cells": cells.to_json(),
        "boundaries": bounds.map(|b| b.to_json()),
        "search_runs": search,
        "uniform_grid_runs": grid,
    }))
}

/// `--plots DIR`: the failure heatmap, RMS against an axis, and the paper figures of every
/// stored trace.
fn write_figures(dir: &std::path::Path, set: &SweepSet, r: &Resolved) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating --plots directory {}", dir.display()))?;
    let mut written = vec![];
    if let Some((x, y)) = &r.heat {
        let s =
            crate::summary::group::summarize(set, &["controller".into(), x.clone(), y.clone()])?;
        written.extend(figures::save_png_and_svg(
            &dir.join(format!("failure_heatmap_{x}_{y}")),
            (1000, 480),
            &figures::FailureHeatmap { summary: &s },
        )?);
    }
    if let Some(x) = &r.rms_axis {
        let s = crate::summary::group::summarize(set, &["controller".into(), x.clone()])?;
        written.extend(figures::save_png_and_svg(
            &dir.join(format!("rms_vs_{x}")),
            (800, 480),
            &figures::RmsVsAxis { summary: &s },
        )?);
    }
    for d in &set.dirs {
        for f in crate::dataset::trace_files(d) {
            let samples = crate::output::trace_file::read_trace(&f)?;
            let stem = f
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("trace")
                .to_string();
            written.extend(figures::paper_figures(dir, &stem, &stem, &samples)?);
        }
    }
    eprintln!(
        "{} figure files written to {}",
        written.len(),
        dir.display()
    );
    Ok(())
}

/// The run table's columns: today's fixed ones, and those of the first part on disk (which add
/// the laws' counters, whatever binary wrote them).
fn column_names(set: &SweepSet) -> Result<Vec<String>> {
    let mut names: Vec<String> = crate::runner::record::schema(&[])
        .fields()
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    if let Some(first) = set.part_files()?.first() {
        for n in crate::dataset::column_names(first)? {
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    Ok(names)
}
