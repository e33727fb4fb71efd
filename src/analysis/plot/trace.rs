//! The paper's trace figures: XY tracking and the error against time.

use super::figure::DrawResult;
use super::figure::*;
use super::labels::show;
use super::style::{Marker, Scale, OKABE_ITO};
use crate::sim::TraceSample;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// What a trace figure says about its run: the title, and the marks on the error plot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceContext {
    /// "lyapunov, lissajous, noise 1 × σ, hold 10 ms, delay 10 ms — run 12".
    pub title: String,
    /// Metrics start here (the error before it is not scored).
    pub t_skip_s: Option<f64>,
    /// When the run failed, if it did.
    pub failure_time_s: Option<f64>,
}

impl TraceContext {
    /// The context of a run with `cfg` (run `run_id` of a sweep, if one).
    pub fn of(
        cfg: &crate::sim::RunConfig,
        run_id: Option<u64>,
        failure_time_s: Option<f64>,
    ) -> TraceContext {
        let noise = cfg.sampling.noise_sigma[0] / crate::sim::PAPER_SIGMA[0];
        let mut title = format!(
            "{}, {}, noise {} × σ, hold {} ms, delay {} ms",
            cfg.controller.name(),
            cfg.reference.name(),
            crate::text::tidy(noise),
            show("hold_s", cfg.sampling.hold_s),
            show("delay_s", cfg.sampling.delay_s)
        );
        if let Some(id) = run_id {
            title.push_str(&format!(" — run {id}"));
        }
        TraceContext {
            title,
            t_skip_s: Some(cfg.metrics.t_skip_s),
            failure_time_s,
        }
    }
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
    pub context: &'a TraceContext,
    pub samples: &'a [TraceSample],
}

impl Figure for TraceFigure<'_> {
    fn size_in(&self) -> (f64, f64) {
        match self.kind {
            TraceFigureKind::Tracking => (6.5, 4.8),
            TraceFigureKind::Error => (6.5, 3.6),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        match self.kind {
            TraceFigureKind::Tracking => {
                tracking_xy(root, s, self.context, self.samples).map(|_| ())
            }
            TraceFigureKind::Error => error_vs_time(root, s, self.context, self.samples),
        }
    }
}

/// XY tracking: the reference ξr (dashed) and the control point ξ on equal axes, with the
/// start marked. Returns the drawn data-per-pixel ratio of the two axes (1 = equal aspect).
pub fn tracking_xy<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Scale,
    ctx: &TraceContext,
    samples: &[TraceSample],
) -> Result<f64, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let area = titled(root, s, &format!("Tracking — {}", ctx.title), None)?;
    let (w, _) = area.dim_in_pixel();
    let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
    let x = bounds(
        samples
            .iter()
            .flat_map(|p| [p.reference[0], p.control_point[0]]),
    );
    let y = bounds(
        samples
            .iter()
            .flat_map(|p| [p.reference[1], p.control_point[1]]),
    );
    let (margin, xl, yl) = (s.px(8.0), s.px(28.0), s.px(40.0));
    let (pw, ph) = plot.dim_in_pixel();
    let inner = (pw - 2 * margin - yl, ph - 2 * margin - xl);
    let (x, y) = equal_aspect(x, y, inner);
    let mut chart = ChartBuilder::on(&plot)
        .margin(margin)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", s.text()))
        .x_desc("X [m]")
        .y_desc("Y [m]")
        .draw()?;
    let (blue, black) = (OKABE_ITO[0], BLACK);
    // The reference dashed: short segments every few samples.
    let refs: Vec<(f64, f64)> = samples
        .iter()
        .map(|p| (p.reference[0], p.reference[1]))
        .collect();
    // The robot under, the reference dashed over it (so both stay visible where they meet).
    chart.draw_series(std::iter::once(PathElement::new(
        thin(
            samples
                .iter()
                .filter(|p| p.control_point.iter().all(|v| v.is_finite()))
                .map(|p| (p.control_point[0], p.control_point[1]))
                .collect::<Vec<_>>(),
            MAX_POINTS,
        ),
        blue.stroke_width(s.line()),
    )))?;
    let refs = thin(refs, MAX_POINTS);
    for seg in refs.chunks(8).step_by(2) {
        chart.draw_series(std::iter::once(PathElement::new(
            seg.to_vec(),
            black.stroke_width(s.px(1.0)),
        )))?;
    }
    if let Some(p0) = samples.first() {
        let at = in_area(
            &plot,
            chart.backend_coord(&(p0.control_point[0], p0.control_point[1])),
        );
        marker(
            &plot,
            at,
            Marker::Circle,
            s.marker() as i32 + 1,
            OKABE_ITO[1],
            true,
        )?;
    }
    let (px, py) = chart.plotting_area().get_pixel_range();
    let ratio =
        ((x.1 - x.0) / (px.end - px.start) as f64) / ((y.1 - y.0) / (py.end - py.start) as f64);
    legend(
        &side,
        s,
        &[
            ("reference ξr".into(), Swatch::Line(black, true)),
            ("robot ξ".into(), Swatch::Line(blue, false)),
            (
                "start".into(),
                Swatch::Marker(OKABE_ITO[1], Marker::Circle, true),
            ),
        ],
    )?;
    Ok(ratio)
}

/// The error components ξ − ξr against time, with t_skip and the failure time marked.
pub fn error_vs_time<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Scale,
    ctx: &TraceContext,
    samples: &[TraceSample],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = titled(root, s, &format!("Error — {}", ctx.title), None)?;
    let (w, _) = area.dim_in_pixel();
    let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
    let t1 = samples.last().map(|p| p.t).unwrap_or(1.0).max(1e-3);
    let (e0, e1) = bounds(samples.iter().flat_map(|p| [p.error[0], p.error[1]]));
    let mut chart = ChartBuilder::on(&plot)
        .margin(s.px(8.0))
        .x_label_area_size(s.px(28.0))
        .y_label_area_size(s.px(44.0))
        .build_cartesian_2d(0.0..t1, e0..e1)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", s.text()))
        .x_desc("t [s]")
        .y_desc("error [m]")
        .draw()?;
    let colors = [OKABE_ITO[0], OKABE_ITO[3]];
    for (k, c) in colors.iter().enumerate() {
        chart.draw_series(std::iter::once(PathElement::new(
            thin(
                samples
                    .iter()
                    .filter(|p| p.error[k].is_finite())
                    .map(|p| (p.t, p.error[k]))
                    .collect::<Vec<_>>(),
                MAX_POINTS,
            ),
            c.stroke_width(s.line()),
        )))?;
    }
    let mut entries = vec![
        ("X error".to_string(), Swatch::Line(colors[0], false)),
        ("Y error".to_string(), Swatch::Line(colors[1], false)),
    ];
    let grey = RGBColor(110, 110, 110);
    if let Some(ts) = ctx.t_skip_s.filter(|t| *t > 0.0 && *t < t1) {
        // Dashed, so a failure at t_skip (where scoring starts) still shows both.
        let n = 24;
        for k in (0..n).step_by(2) {
            let (a, b) = (
                e0 + (e1 - e0) * k as f64 / n as f64,
                e0 + (e1 - e0) * (k + 1) as f64 / n as f64,
            );
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(ts, a), (ts, b)],
                grey.stroke_width(s.px(1.5)),
            )))?;
        }
        entries.push((
            format!("t_skip = {} s", crate::text::tidy(ts)),
            Swatch::Line(grey, true),
        ));
    }
    if let Some(tf) = ctx.failure_time_s {
        let red = OKABE_ITO[1];
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(tf, e0), (tf, e1)],
            red.stroke_width(s.px(1.0)),
        )))?;
        entries.push((format!("failed at {tf:.2} s"), Swatch::Line(red, false)));
    }
    legend(&side, s, &entries)?;
    Ok(())
}

/// Both paper figures for one trace into `dir`: `<stem>_tracking.{png,svg}`,
/// `<stem>_error.{png,svg}`.
pub fn paper_figures(
    dir: &Path,
    stem: &str,
    context: &TraceContext,
    samples: &[TraceSample],
    s: &Scale,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut out = vec![];
    for (kind, name) in [
        (TraceFigureKind::Tracking, "tracking"),
        (TraceFigureKind::Error, "error"),
    ] {
        let fig = TraceFigure {
            kind,
            context,
            samples,
        };
        out.extend(save_png_and_svg(
            &dir.join(format!("{stem}_{name}")),
            &fig,
            s,
        )?);
    }
    Ok(out)
}
