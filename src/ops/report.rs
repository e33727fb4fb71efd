//! `report`: one self-contained HTML file of a sweep. Provenance, the summary tables (the
//! very tables `summarize` prints, and its CSV numbers), boundaries, the sweep figures and the
//! paper figures of every stored trace as inline SVG, and how to reproduce it. No network, no
//! scripts; byte-identical for the same directories but for one timestamp line.

use super::figures::{sweep_figures, trace_figures};
use super::view::{boundary_axes, Resolved};
use super::{plan_of, OpError};
use crate::analysis::html::{escape, table, CSS};
use crate::analysis::plot::style::Scale;
use crate::analysis::report as tables;
use crate::registry::Registry;
use crate::store::manifest::Manifest;
use crate::store::sweep_set::{Completeness, SweepSet};
use std::fmt::Write as _;
use std::path::PathBuf;

/// What the report needs besides the sweep and the view.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// The generation time to print (`None` leaves the line out, for byte-identical reports).
    pub generated: Option<String>,
    /// The directories as the user named them (the reproduce block cites the first).
    pub dirs: Vec<PathBuf>,
}

/// The report of `set` (verified, with completeness `c`) under the resolved view `r`, as one
/// HTML page.
pub fn report(
    set: &SweepSet,
    c: &Completeness,
    r: &Resolved,
    reg: &Registry,
    opts: &ReportOptions,
) -> Result<String, OpError> {
    let m = set.manifest();
    let summary = crate::analysis::group::summarize(set, &r.by, r.confidence)?;
    let mut html = String::new();
    let title = format!("skidlab report — {}", m.experiment_name);
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&title),
        escape(&title)
    );
    if let Some(now) = &opts.generated {
        let _ = writeln!(html, "<p class=\"note\">generated {}</p>", escape(now));
    }
    html.push_str(&provenance(set, c));
    let progress = crate::ops::check::adaptive_progress(set, reg)?;
    let unfinished = progress.as_ref().filter(|p| !p.done);
    // Every table and figure of an unfinished adaptive search is marked.
    let mark = if unfinished.is_some() {
        " <span class=\"provisional\">(provisional: the adaptive search is not finished)</span>"
    } else {
        ""
    };
    let warnings: Vec<String> = c
        .problems()
        .into_iter()
        .chain(unfinished.map(|p| {
            format!("{}. Every table and figure below is provisional: cells still open will get more runs.", p.describe())
        }))
        .chain(c.notes())
        .collect();
    if !warnings.is_empty() {
        html.push_str("<h2>Warnings</h2>\n<ul>\n");
        for p in warnings {
            let _ = writeln!(html, "<li>{}</li>", escape(&p));
        }
        html.push_str("</ul>\n");
    }
    let _ = writeln!(html, "<h2>Summary{mark}</h2>");
    let _ = writeln!(
        html,
        "<p class=\"note\">Grouped by {}; failure rates with 95 % Wilson intervals, RMS errors over the runs that did not fail with 95 % t intervals of the mean, bounded below by 0 (an RMS error is positive) and shown from 3 surviving runs — the table <code>skidlab summarize</code> prints.</p>",
        escape(&r.by.join(", "))
    );
    html.push_str(&table(&tables::readable_table(&summary), "summary"));
    html.push_str("<details><summary>Every statistic (the numbers of <code>summarize --format csv</code>)</summary>\n");
    html.push_str(&table(&tables::long_table(&summary), "summary-csv"));
    html.push_str("</details>\n");
    html.push_str(&boundaries(set, r, reg)?.replacen("</h2>", &format!("{mark}</h2>"), 1));
    html.push_str(&figures(set, r, reg, mark)?);
    html.push_str(&sensitivity_section(set, reg)?);
    html.push_str(&reproduce(opts, m));
    html.push_str("</body>\n</html>\n");
    Ok(html)
}

/// What produced the rows: the experiment, the builds, the counts, the shards, the time.
/// The shards' busy time, summed: each from its start to its last write.
fn wall_time(ms: &[(std::path::PathBuf, Manifest)]) -> String {
    let busy: u64 = ms
        .iter()
        .map(|(_, m)| m.updated_unix_s.saturating_sub(m.started_unix_s))
        .sum();
    // The manifests keep whole seconds: a quick sweep's span reads as 0.
    let busy = if busy == 0 {
        "under 1 s".to_string()
    } else {
        format!("{busy} s")
    };
    format!("{busy} summed over shards (from first start to last write of each, to the second)")
}

fn provenance(set: &SweepSet, c: &Completeness) -> String {
    let m = set.manifest();
    let ms = &set.manifests;
    let set_of = |f: &dyn Fn(&Manifest) -> Option<String>| {
        let mut v: Vec<String> = ms.iter().filter_map(|(_, m)| f(m)).collect();
        v.sort();
        v.dedup();
        if v.is_empty() {
            "unknown".to_string()
        } else {
            v.join(", ")
        }
    };
    let started = ms.iter().map(|(_, m)| m.started_unix_s).min().unwrap_or(0);
    let updated = ms.iter().map(|(_, m)| m.updated_unix_s).max().unwrap_or(0);
    let time = |s: u64| {
        chrono::DateTime::from_timestamp(s as i64, 0)
            .map(|t| t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true))
            .unwrap_or_default()
    };
    let rounds: std::collections::BTreeSet<u64> = ms
        .iter()
        .filter_map(|(_, m)| m.shard_name().round)
        .collect();
    let shards = if rounds.is_empty() {
        format!("{} of {}", ms.len(), m.shard_count)
    } else {
        format!("{} shard manifests over {} rounds", ms.len(), rounds.len())
    };
    let rows: Vec<(&str, String)> = vec![
        (
            "experiment",
            format!("{} ({})", m.experiment_name, m.experiment_source),
        ),
        ("experiment hash", m.experiment_hash.clone()),
        ("master seed", m.master_seed.to_string()),
        ("skidlab", set_of(&|m| Some(m.skidlab_version.clone()))),
        ("revision", set_of(&|m| m.git_revision.clone())),
        ("rustc", set_of(&|m| m.rustc_version.clone())),
        (
            "target, SIMD",
            set_of(&|m| Some(format!("{}, {}", m.target.clone()?, m.simd.clone()?))),
        ),
        ("schema", set_of(&|m| Some(m.schema_version.to_string()))),
        (
            "runs",
            format!("{} verified of {} planned", c.rows, c.total_runs),
        ),
        ("shards", shards),
        ("threads", set_of(&|m| m.threads.map(|t| t.to_string()))),
        (
            "started, last write",
            format!("{}, {}", time(started), time(updated)),
        ),
        ("wall time", wall_time(ms)),
    ];
    let mut out = String::from("<h2>Provenance</h2>\n<table class=\"meta\">\n");
    for (k, v) in rows {
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td></tr>",
            escape(k),
            escape(&v)
        );
    }
    out.push_str("</table>\n<details open><summary>Experiment file</summary>\n<pre>");
    out.push_str(&escape(&m.experiment_toml));
    out.push_str("</pre></details>\n");
    out
}

/// The boundary tables: `--boundary AXIS` or every grid axis with two or more values, and an
/// adaptive sweep's cells and brackets.
fn boundaries(set: &SweepSet, r: &Resolved, reg: &Registry) -> Result<String, OpError> {
    let m = set.manifest();
    let axes = match &r.boundary {
        Some(x) => vec![x.clone()],
        None => boundary_axes(m, reg),
    };
    let mut out = String::from("<h2>Robustness boundaries</h2>\n");
    if m.round.is_none() {
        for axis in axes.iter().filter(|x| *x != "reference") {
            let varied = crate::ops::view::varied_axes(m);
            let (by, pooled) =
                crate::ops::view::boundary_conditions(axis, &varied, &r.by_given, r.pool);
            let b = super::summarize::boundary(
                set,
                axis,
                (r.threshold, r.descending, r.confidence),
                &by,
                &pooled,
            )?;
            let _ = writeln!(
                out,
                "<p>Along {} (failure rate &lt; {} %{}):</p>",
                escape(&crate::analysis::plot::labels::axis_label(axis)),
                100.0 * r.threshold,
                escape(&b.scope())
            );
            out.push_str(&table(
                &tables::boundary_table(&b.boundaries, true),
                "boundary",
            ));
        }
    }
    // An adaptive sweep's rounds: its brackets and every cell's decision.
    if m.round.is_some() {
        let plan = plan_of(m, reg)?;
        if let Some(d) = plan.layout.adaptive() {
            let t = crate::exec::adaptive::tallies(&plan, &set.dirs[0], u64::MAX)?;
            let found = d.boundaries(&t);
            if d.refine.is_some() {
                out.push_str("<p>Found by the adaptive search (anytime-valid decisions):</p>\n");
                out.push_str(&table(
                    &crate::analysis::adaptive::boundary_table(&plan, &found),
                    "adaptive-boundary",
                ));
                if let Some(n) = crate::analysis::adaptive::monotone_note(&found) {
                    let _ = writeln!(out, "<p class=\"note\">{}</p>", escape(&n));
                }
                let (search, grid) = crate::analysis::adaptive::search_vs_grid(&plan, &found);
                if grid > 0 {
                    let _ = writeln!(
                        out,
                        "<p class=\"note\">The search spent {search} runs; a uniform grid at the same resolution needs {grid} ({:.1}×).</p>",
                        grid as f64 / search as f64
                    );
                }
            }
            out.push_str("<details><summary>Every adaptive cell and its decision</summary>\n");
            out.push_str(&table(
                &crate::analysis::adaptive::cell_table(&plan, &t),
                "adaptive-cells",
            ));
            out.push_str("</details>\n");
        }
    }
    Ok(out)
}

/// A `[sensitivity]` sweep's Sobol' indices: the table `skidlab sensitivity` prints and its
/// bar figures (nothing for other sweeps).
fn sensitivity_section(set: &SweepSet, reg: &Registry) -> Result<String, OpError> {
    let opts = crate::analysis::sensitivity::Options::default();
    let r = match crate::ops::sensitivity::sensitivity(set, reg, opts) {
        Err(crate::ops::sensitivity::SensitivityOpError::Estimate(
            crate::analysis::sensitivity::SensitivityError::NotADesign,
        )) => return given_data_section(set, reg),
        other => other?,
    };
    let mut out = String::from("<h2>Sensitivity: Sobol' indices</h2>\n");
    let _ = writeln!(
        out,
        "<p class=\"note\">Saltelli design with {} base rows × ({} factors + 2) runs per law and grid point; first-order indices S1 (Saltelli 2010), total-order ST (Jansen 1999), {} % bootstrap intervals over {} resamples of the base rows — the table <code>skidlab sensitivity</code> prints.</p>",
        r.base_samples,
        r.factors.len(),
        crate::text::level_percent(r.confidence),
        r.resamples
    );
    out.push_str(&table(
        &crate::analysis::sensitivity::table(&r.cells, r.confidence),
        "sensitivity",
    ));
    let sc = Scale::default();
    for (stem, fig) in crate::analysis::plot::sobol::SobolBars::all(
        &r.cells,
        r.confidence,
        crate::analysis::plot::sobol::MAX_FIGURES,
    ) {
        let caption = format!(
            "Sobol' indices of {}: first order S1 filled, total order ST outlined, with bootstrap intervals.",
            fig.metric
        );
        let _ = writeln!(
            out,
            "<figure id=\"{}\">\n{}\n<figcaption>{}</figcaption></figure>",
            escape(&stem),
            crate::analysis::html::titled_svg(
                &crate::analysis::plot::figure::render_svg(&fig, &sc).map_err(|e| {
                    crate::analysis::plot::figure::PlotError {
                        path: stem.clone(),
                        message: e.to_string(),
                    }
                })?,
                &caption
            ),
            escape(&caption)
        );
    }
    Ok(out)
}

/// The fewest runs per cell for which the report shows given-data indices (below, the bins are
/// few and the estimates' noise as large as most effects).
const GIVEN_DATA_MIN_ROWS: u64 = 100;

/// A sweep with random axes but no `[sensitivity]` design: the first-order indices of
/// `sensitivity --given-data` (nothing for a sweep without random axes).
fn given_data_section(set: &SweepSet, reg: &Registry) -> Result<String, OpError> {
    use crate::analysis::sensitivity::SensitivityError as E;
    use crate::ops::sensitivity::SensitivityOpError as O;
    // 200 resamples: half-widths to about 5 % of themselves, at a fifth of the CLI default's
    // cost, so that a report of a large sweep stays quick.
    let opts = crate::analysis::sensitivity::Options {
        resamples: 200,
        ..Default::default()
    };
    let r = match crate::ops::sensitivity::given_data(set, reg, opts) {
        Err(O::Estimate(E::NoRandomAxes | E::NotDrawn(_) | E::IsADesign)) => {
            return Ok(String::new())
        }
        other => other?,
    };
    let mut out = String::from("<h2>Sensitivity from the rows: first-order indices</h2>\n");
    let fewest = r.cells.iter().map(|c| c.rows).min().unwrap_or(0);
    if fewest < GIVEN_DATA_MIN_ROWS {
        let _ = writeln!(
            out,
            "<p class=\"note\">Not shown: the random axes ({}) have {fewest} runs in the smallest cell, fewer than the {GIVEN_DATA_MIN_ROWS} that binned first-order indices need; run more replicates, or a <code>[sensitivity]</code> design for first- and total-order indices.</p>",
            escape(&r.factors.join(", "))
        );
        return Ok(out);
    }
    let _ = writeln!(
        out,
        "<p class=\"note\">From the rows as they are ({} design, no Saltelli matrices): equal-frequency bins of each random axis (SALib delta's S1), {} % bootstrap intervals (± z·sd over {} resamples of the rows). An axis without effect reads about the no-effect level (bins − 1)/(rows − 1); no total-order indices — the table <code>skidlab sensitivity --given-data</code> prints.</p>",
        escape(&r.design),
        crate::text::level_percent(r.confidence),
        r.resamples
    );
    out.push_str(&table(
        &crate::analysis::sensitivity::given_data_table(&r.cells, r.confidence),
        "sensitivity-given",
    ));
    Ok(out)
}

/// The sweep figures and the paper figures of every stored trace, inline.
fn figures(set: &SweepSet, r: &Resolved, reg: &Registry, mark: &str) -> Result<String, OpError> {
    let sc = Scale::default();
    let mut out = format!("<h2>Figures{mark}</h2>\n");
    let sweep = sweep_figures(set, r)?;
    if sweep.is_empty() {
        out.push_str("<p class=\"note\">No figures: the sweep has no rows yet.</p>\n");
    }
    for (stem, fig) in sweep {
        let caption = fig.caption();
        let _ = writeln!(
            out,
            "<figure id=\"{}\">\n{}\n<figcaption>{}{mark}</figcaption></figure>",
            escape(&stem),
            crate::analysis::html::titled_svg(&fig.svg(&stem, &sc)?, &caption),
            escape(&caption)
        );
    }
    let traces = trace_figures(set, reg)?;
    if !traces.is_empty() {
        out.push_str("<h2>Stored traces</h2>\n");
    }
    for t in traces {
        let (stem, ctx, samples) = (&t.stem, &t.context, &t.samples);
        for kind in [
            crate::analysis::plot::figures::TraceFigureKind::Tracking,
            crate::analysis::plot::figures::TraceFigureKind::Error,
        ] {
            let fig = crate::analysis::plot::figures::TraceFigure {
                kind,
                context: ctx,
                samples,
            };
            let svg = crate::analysis::plot::figures::render_svg(&fig, &sc).map_err(|e| {
                crate::analysis::plot::figure::PlotError {
                    path: stem.clone(),
                    message: e.to_string(),
                }
            })?;
            let _ = writeln!(
                out,
                "<figure id=\"{}-{:?}\">\n{}\n<figcaption>{}</figcaption></figure>",
                escape(stem),
                kind,
                crate::analysis::html::titled_svg(&svg, &ctx.title),
                escape(&ctx.title)
            );
        }
    }
    Ok(out)
}

/// The commands that rebuild the directory and this report.
fn reproduce(opts: &ReportOptions, m: &Manifest) -> String {
    let dir = opts
        .dirs
        .first()
        .map_or_else(|| ".".to_string(), |d| crate::text::shell_path(d));
    let rev = m
        .git_revision
        .clone()
        .unwrap_or_else(|| "the same version".into());
    let file = crate::text::shell_quote(&format!("{}.toml", m.experiment_name));
    let run = if m.shard_count > 1 {
        format!(
            "experiments/slurm/submit.sh {file} {dir} {}   # or: skidlab run {file} --out {dir} --shard K/{} for K = 1..{}",
            m.shard_count, m.shard_count, m.shard_count
        )
    } else {
        format!("skidlab run {file} --out {dir}")
    };
    let commands = format!(
        "{run}\nskidlab check {dir}\nskidlab summarize {dir}\nskidlab report {dir} --out report.html"
    );
    format!(
        "<h2>How to reproduce</h2>\n<p>Same experiment file and seed, same rows, bit for bit, on any thread count or split. With skidlab at revision {} (<code>git checkout {}</code>, <code>cargo build --release</code>), save the experiment file above as <code>{}</code>, then:</p>\n<pre>{}</pre>\n",
        escape(&rev),
        escape(rev.trim_end_matches("-dirty")),
        escape(&file),
        escape(&commands),
    )
}
