//! The paper's figures from a trace: XY tracking with the reference, and the error components
//! against time. Each figure is drawn once, generically over the backend, and saved as both
//! `NAME.png` and `NAME.svg`.

use crate::sim::TraceSample;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A plotting failure, with the file it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Something drawable on any plotters backend.
pub trait Figure {
    /// Draw the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draw `fig` into `stem.png` (width×height pixels) and `stem.svg`; returns both paths.
pub fn save_png_and_svg<F: Figure>(
    stem: &Path,
    size: (u32, u32),
    fig: &F,
) -> Result<Vec<PathBuf>, PlotError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let err = |p: &Path, e: Box<dyn std::error::Error>| PlotError {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        fig.draw(&root).map_err(|e| err(&png, e))?;
        root.present().map_err(|e| err(&png, Box::new(e)))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        fig.draw(&root).map_err(|e| err(&svg, e))?;
        root.present().map_err(|e| err(&svg, Box::new(e)))?;
    }
    Ok(vec![png, svg])
}

fn bounds(it: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = it
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad, hi + pad)
}

/// XY plot: reference ξr (dashed) and the control point ξ, equal-ish axes.
pub fn tracking_xy<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    samples: &[TraceSample],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (x0, x1) = bounds(
        samples
            .iter()
            .flat_map(|s| [s.reference[0], s.control_point[0]]),
    );
    let (y0, y1) = bounds(
        samples
            .iter()
            .flat_map(|s| [s.reference[1], s.control_point[1]]),
    );
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("X [m]")
        .y_desc("Y [m]")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            samples.iter().map(|s| (s.reference[0], s.reference[1])),
            BLACK.stroke_width(1),
        ))?
        .label("reference ξr")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(LineSeries::new(
            samples
                .iter()
                .filter(|s| s.control_point.iter().all(|v| v.is_finite()))
                .map(|s| (s.control_point[0], s.control_point[1])),
            RED.stroke_width(2),
        ))?
        .label("robot ξ")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Error components ξ − ξr against time.
pub fn error_vs_time<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    samples: &[TraceSample],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let t1 = samples.last().map(|s| s.t).unwrap_or(1.0).max(1e-3);
    let (e0, e1) = bounds(samples.iter().flat_map(|s| [s.error[0], s.error[1]]));
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t1, e0..e1)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("error [m]")
        .draw()?;
    for (k, (name, color)) in [("X error", BLUE), ("Y error", RED)]
        .into_iter()
        .enumerate()
    {
        chart
            .draw_series(LineSeries::new(
                samples
                    .iter()
                    .filter(|s| s.error[k].is_finite())
                    .map(|s| (s.t, s.error[k])),
                color,
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Both paper figures for one trace into `dir`: `<stem>_tracking.{png,svg}`, `<stem>_error.{png,svg}`.
pub fn paper_figures(
    dir: &Path,
    stem: &str,
    title: &str,
    samples: &[TraceSample],
) -> Result<Vec<PathBuf>, PlotError> {
    let tracking = TraceFigure {
        kind: TraceFigureKind::Tracking,
        title: format!("Tracking — {title}"),
        samples,
    };
    let error = TraceFigure {
        kind: TraceFigureKind::Error,
        title: format!("Error — {title}"),
        samples,
    };
    let mut out = save_png_and_svg(&dir.join(format!("{stem}_tracking")), (640, 560), &tracking)?;
    out.extend(save_png_and_svg(
        &dir.join(format!("{stem}_error")),
        (720, 400),
        &error,
    )?);
    Ok(out)
}

/// Which of the paper's trace figures.
#[derive(Clone, Copy, Debug)]
pub enum TraceFigureKind {
    Tracking,
    Error,
}

/// One of the paper's figures from a trace.
#[derive(Debug)]
pub struct TraceFigure<'a> {
    pub kind: TraceFigureKind,
    pub title: String,
    pub samples: &'a [TraceSample],
}

impl Figure for TraceFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        match self.kind {
            TraceFigureKind::Tracking => tracking_xy(root, &self.title, self.samples),
            TraceFigureKind::Error => error_vs_time(root, &self.title, self.samples),
        }
    }
}

/// Failure-rate heatmap over two axes, one panel per controller, from a summary grouped by
/// `[controller, x, y]`. Cells are coloured from white (0 %) to red (100 %) and labelled.
#[derive(Debug)]
pub struct FailureHeatmap<'a> {
    pub summary: &'a crate::summary::group::Summary,
}

impl Figure for FailureHeatmap<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        use crate::summary::group::Key;
        root.fill(&WHITE)?;
        let s = self.summary;
        let uniq = |i: usize| {
            let mut v: Vec<Key> = s.rows.iter().map(|r| r.key[i].clone()).collect();
            v.sort();
            v.dedup();
            v
        };
        let (ctrls, xs, ys) = (uniq(0), uniq(1), uniq(2));
        let panels = root.split_evenly((1, ctrls.len().max(1)));
        for (panel, c) in panels.iter().zip(&ctrls) {
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("failure rate — {c}"), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0f64..xs.len() as f64, 0f64..ys.len() as f64)?;
            let xl = |v: &f64| {
                xs.get(v.floor() as usize)
                    .map(|k| k.to_string())
                    .unwrap_or_default()
            };
            let yl = |v: &f64| {
                ys.get(v.floor() as usize)
                    .map(|k| k.to_string())
                    .unwrap_or_default()
            };
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(s.by[1].as_str())
                .y_desc(s.by[2].as_str())
                .x_labels(xs.len() * 2 + 1)
                .y_labels(ys.len() * 2 + 1)
                .x_label_formatter(&|v| {
                    if (v.fract() - 0.5).abs() < 1e-6 {
                        xl(v)
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&|v| {
                    if (v.fract() - 0.5).abs() < 1e-6 {
                        yl(v)
                    } else {
                        String::new()
                    }
                })
                .draw()?;
            for r in s.rows.iter().filter(|r| &r.key[0] == c) {
                let i = xs.iter().position(|k| *k == r.key[1]).unwrap_or(0) as f64;
                let j = ys.iter().position(|k| *k == r.key[2]).unwrap_or(0) as f64;
                let f = r.failure_rate.clamp(0.0, 1.0);
                let g = (255.0 * (1.0 - f)) as u8;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(i, j), (i + 1.0, j + 1.0)],
                    RGBColor(255, g, g).filled(),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    format!("{:.0}%", 100.0 * f),
                    (i + 0.35, j + 0.6),
                    ("sans-serif", 13).into_font(),
                )))?;
            }
        }
        Ok(())
    }
}

/// RMS error against one axis, both controllers on one chart: median line with the
/// interquartile band, from a summary grouped by `[controller, axis]` (non-failed runs).
#[derive(Debug)]
pub struct RmsVsAxis<'a> {
    pub summary: &'a crate::summary::group::Summary,
}

impl Figure for RmsVsAxis<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let s = self.summary;
        let pts: Vec<(String, f64, f64, f64, f64)> = s
            .rows
            .iter()
            .filter_map(|r| {
                Some((
                    r.key[0].to_string(),
                    r.key[1].as_f64()?,
                    r.rms_median,
                    r.rms_p25,
                    r.rms_p75,
                ))
            })
            .filter(|p| p.1.is_finite() && p.2.is_finite())
            .collect();
        let (x0, x1) = bounds(pts.iter().map(|p| p.1));
        let (_, y1) = bounds(pts.iter().map(|p| p.4));
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "RMS error vs {} (median, interquartile band; runs that did not fail)",
                    s.by[1]
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..y1)?;
        chart
            .configure_mesh()
            .x_desc(s.by[1].as_str())
            .y_desc("RMS error [m]")
            .draw()?;
        let mut ctrls: Vec<String> = pts.iter().map(|p| p.0.clone()).collect();
        ctrls.dedup();
        ctrls.sort();
        ctrls.dedup();
        for (k, c) in ctrls.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let mut line: Vec<&(String, f64, f64, f64, f64)> =
                pts.iter().filter(|p| &p.0 == c).collect();
            line.sort_by(|a, b| a.1.total_cmp(&b.1));
            let band: Vec<(f64, f64)> = line
                .iter()
                .map(|p| (p.1, p.4))
                .chain(line.iter().rev().map(|p| (p.1, p.3)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.2).filled())))?;
            chart
                .draw_series(LineSeries::new(
                    line.iter().map(|p| (p.1, p.2)),
                    color.stroke_width(2),
                ))?
                .label(c.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart.draw_series(
                line.iter()
                    .map(|p| Circle::new((p.1, p.2), 3, color.filled())),
            )?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}
