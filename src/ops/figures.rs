//! Which figures a sweep gets: the sweep figures the resolved view asks for (failure heatmap,
//! failure rate and RMS error against an axis, the RMS error's CDF) and the paper figures of
//! every stored trace, built once for `summarize --plots` and `report` alike.

use super::view::Resolved;
use super::OpError;
use crate::analysis::group::Summary;
use crate::analysis::plot::figure::PlotError;
use crate::analysis::plot::figures;
use crate::analysis::plot::style::Scale;
use crate::registry::Registry;
use crate::store::sweep_set::SweepSet;
use std::path::{Path, PathBuf};

/// One sweep figure, whichever kind.
#[derive(Debug)]
pub enum SweepFigure {
    Heatmap(Summary, Vec<String>),
    Rms(Summary, Vec<String>),
    Failure(
        Summary,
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
    /// Write the figure as `stem.png` and `stem.svg`.
    pub fn save(&self, stem: &Path, sc: &Scale) -> Result<Vec<PathBuf>, PlotError> {
        with_figure!(self, |f| figures::save_png_and_svg(stem, f, sc))
    }

    /// A sentence saying what the figure shows (the report's caption and the SVG's title).
    pub fn caption(&self) -> String {
        use crate::analysis::plot::figure::pooled_note;
        use crate::analysis::plot::labels::axis_label;
        let axis = |s: &Summary, k: usize| s.by.get(k).map_or_else(String::new, |c| axis_label(c));
        // A figure against an axis: the axis is the last grouping column, a hue the middle one.
        let along = |s: &Summary| {
            let x = axis(s, s.by.len() - 1);
            match s.by.len() {
                3 => format!("{x}, one line per {}", axis(s, 1)),
                _ => x,
            }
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
                    "Failure rate against {} with {i} intervals, the {} % threshold and each line's boundary",
                    along(s),
                    crate::text::shortest(100.0 * t)
                ),
                p,
            ),
            SweepFigure::Rms(s, p) => (
                format!(
                    "RMS error of the surviving runs against {}, with {} % intervals",
                    along(s),
                    crate::text::tidy(100.0 * s.confidence)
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

    /// The figure as inline SVG (`stem` names it in an error).
    pub fn svg(&self, stem: &str, sc: &Scale) -> Result<String, PlotError> {
        with_figure!(self, |f| figures::render_svg(f, sc)).map_err(|e| PlotError {
            path: stem.to_string(),
            message: e.to_string(),
        })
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

/// The sweep figures the resolved view asks for, with their file stems (none for a sweep
/// with no rows yet).
pub fn sweep_figures(set: &SweepSet, r: &Resolved) -> Result<Vec<(String, SweepFigure)>, OpError> {
    use crate::analysis::group::summarize;
    let mut out = vec![];
    if set.part_files()?.is_empty() {
        // No rows yet (a shard that has just started): nothing to draw a sweep figure of.
        return Ok(out);
    }
    if let Some((x, y)) = &r.heat {
        let by = vec!["controller".to_string(), x.clone(), y.clone()];
        let s = summarize(set, &by, r.confidence)?;
        out.push((
            format!("failure_heatmap_{x}_{y}"),
            SweepFigure::Heatmap(s, pooled(set, &by)),
        ));
    }
    if let Some(x) = &r.rms_axis {
        let by: Vec<String> = std::iter::once("controller")
            .chain(r.hue.as_deref())
            .chain([x.as_str()])
            .map(String::from)
            .collect();
        let s = summarize(set, &by, r.confidence)?;
        out.push((format!("failure_vs_{x}"), failure_vs(set, r, &s, &by)));
        out.push((format!("rms_vs_{x}"), SweepFigure::Rms(s, pooled(set, &by))));
    }
    out.push(("rms_cdf".into(), SweepFigure::Cdf(rms_cdf(set)?)));
    Ok(out)
}

/// The failure rate against the figure's axis: with the table's boundary brackets at
/// `--threshold` and 95 % Wilson intervals, or, for an adaptive sweep's cells, with what the
/// search decided with.
fn failure_vs(set: &SweepSet, r: &Resolved, s: &Summary, by: &[String]) -> SweepFigure {
    use crate::analysis::plot::vs_axis::series_label;
    // The bracket the table prints, per line (controller, and hue value); only where the axis
    // has a failing value beyond it (a boundary, not the range's end).
    let bs: Vec<(String, f64, f64)> =
        crate::analysis::group::boundaries(s, r.threshold, r.descending)
            .into_iter()
            .filter_map(|b| {
                let lo = b.last_ok.as_ref()?.as_f64()?;
                let hi = b.first_failing.as_ref()?.as_f64()?;
                let hue = b.condition.first().map(|(c, k)| (c.as_str(), k));
                Some((series_label(&b.controller, hue), lo, hi))
            })
            .collect();
    let mut rates = s.clone();
    let (mut threshold, mut bs, mut interval) = (
        r.threshold,
        bs,
        format!("{} % interval", crate::text::tidy(100.0 * r.confidence)),
    );
    if let Some(d) = &r.decided {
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
    SweepFigure::Failure(rates, pooled(set, by), threshold, bs, interval)
}

/// Every non-failed run's RMS error, per controller, sorted; and each one's failed runs.
fn rms_cdf(set: &SweepSet) -> Result<figures::RmsCdf, OpError> {
    use crate::columns::col;
    use crate::store::dataset::{for_each_row, Cell};
    let mut by: std::collections::BTreeMap<String, (Vec<f64>, u64)> = Default::default();
    for part in set.part_files()? {
        for_each_row(
            &part,
            &[col::CONTROLLER, col::RMS_ERROR_M, col::FAILED],
            |row| {
                if let [Cell::Str(name), rms, failed] = row {
                    let e = by.entry(name.clone()).or_default();
                    match (failed, rms) {
                        (Cell::Bool(false), Cell::F64(v)) if v.is_finite() => e.0.push(*v),
                        _ => e.1 += 1,
                    }
                }
                Ok(())
            },
        )?;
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

/// A stored trace with its run's context, ready to draw.
#[derive(Debug)]
pub struct TraceFigures {
    /// The file stem (`run-00000042`).
    pub stem: String,
    pub context: figures::TraceContext,
    pub samples: Vec<crate::sim::TraceSample>,
}

/// Every stored trace with its run's context (title from the run's parameters, t_skip, and
/// the failure time when the trace stops before the horizon).
pub fn trace_figures(set: &SweepSet, reg: &Registry) -> Result<Vec<TraceFigures>, OpError> {
    let plan = super::plan_of(set.manifest(), reg).ok();
    let mut out = vec![];
    for f in set.trace_files() {
        let samples = crate::store::trace_file::read_trace(&f)?;
        let stem = f
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("trace")
            .to_string();
        let id = stem
            .strip_prefix("run-")
            .and_then(|n| n.parse::<u64>().ok());
        let context = match (&plan, id) {
            (Some(p), Some(id)) => {
                let spec = p.run_spec(id);
                let horizon = spec.config.metrics.horizon_s;
                let end = samples.last().map_or(horizon, |s| s.t);
                let failed = (end < horizon - spec.config.sampling.step_s).then_some(end);
                figures::TraceContext::of(&spec.config, Some(id), failed)
                    .with_axis_values(&spec.axis_values)
            }
            _ => figures::TraceContext {
                title: stem.clone(),
                ..Default::default()
            },
        };
        out.push(TraceFigures {
            stem,
            context,
            samples,
        });
    }
    Ok(out)
}

/// Write every figure of `set` into `dir` as PNG and SVG: the sweep figures of `r` and the
/// paper figures of each stored trace. Returns the files written.
pub fn write_figures(
    dir: &Path,
    set: &SweepSet,
    r: &Resolved,
    reg: &Registry,
    sc: &Scale,
) -> Result<Vec<PathBuf>, OpError> {
    let mut written = vec![];
    for (stem, fig) in sweep_figures(set, r)? {
        written.extend(fig.save(&dir.join(stem), sc)?);
    }
    for t in trace_figures(set, reg)? {
        written.extend(figures::paper_figures(
            dir, &t.stem, &t.context, &t.samples, sc,
        )?);
    }
    Ok(written)
}
