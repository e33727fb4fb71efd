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
