//! The paper's trace figures: XY tracking and the error against time.

use super::figure::DrawResult;
use super::figure::*;
use super::labels::show;
use super::style::{Marker, Scale, OKABE_ITO};
use crate::sim::TraceSample;
use plotters::coord::types::RangedCoordf64;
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
    /// The failure threshold on |e| (`[metrics] e_fail_m`), drawn on the error plot.
    pub e_fail_m: Option<f64>,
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
            e_fail_m: Some(cfg.metrics.e_fail_m),
        }
    }
}

impl TraceContext {
    /// The title with the run's other axis values (a worst point's mass error, d0, friction,
    /// …) after the noise, hold and delay it already names, to 4 significant digits: a figure
    /// of a searched run says where in the box it is.
    pub fn with_axis_values(
        mut self,
        values: &[(crate::experiment::AxisName, crate::experiment::AxisValue)],
    ) -> TraceContext {
        let named = ["noise_scale", "hold_s", "delay_s"];
        let more: Vec<String> = values
            .iter()
            .map(|(a, v)| (crate::columns::of_axis(*a), v))
            .filter(|(c, _)| !named.contains(c))
            .map(|(c, v)| match v {
                crate::experiment::AxisValue::Num(x) if x.is_finite() => {
                    let x: f64 = format!("{x:.3e}").parse().unwrap_or(*x);
                    format!("{c} = {}", crate::text::shortest(x))
                }
                v => format!("{c} = {v}"),
            })
            .collect();
        if !more.is_empty() {
            self.title.push_str(&format!("; {}", more.join(", ")));
        }
        self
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
    draw_paths(&mut chart, &plot, s, samples, blue, black)?;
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

/// The robot's path (solid, under), the reference (dashed, over it, so both stay visible where
/// they meet) and the start marker.
fn draw_paths<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    plot: &DrawingArea<DB, Shift>,
    s: &Scale,
    samples: &[TraceSample],
    blue: RGBColor,
    black: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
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
            plot,
            chart.backend_coord(&(p0.control_point[0], p0.control_point[1])),
        );
        marker(
            plot,
            at,
            Marker::Circle,
            s.marker() as i32 + 1,
            OKABE_ITO[1],
            true,
        )?;
    }
    Ok(())
}

/// The tracking error against time: its norm |e| (what fails the run: |e| > e_fail at any
/// t ≥ t_skip, MODEL.md §8) and its X and Y components, with t_skip, e_fail and the failure
/// marked. Colours are neither law's (a trace shows one law; its colour would read as the law):
/// |e| black, X sky blue, Y reddish purple; t_skip a grey dashed vertical, e_fail a grey dotted
/// horizontal from t_skip on, the failure a black vertical with a cross where |e| ended, so a failure at
/// t_skip still shows both. e_fail is drawn to scale when the run failed or came within a
/// factor 4 of it, and otherwise named in the legend as above the plot (so that a run that
/// stays at centimetres is not flattened against a 1 m line).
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
    let t_end = samples.last().map(|p| p.t).unwrap_or(1.0).max(1e-3);
    // A failed run's trace ends where it failed: a little room beyond, so that the failure
    // mark (and t_skip, where they coincide) is not hidden in the frame.
    let t1 = if ctx.failure_time_s.is_some() {
        t_end * 1.04
    } else {
        t_end
    };
    let norm = |p: &TraceSample| p.error[0].hypot(p.error[1]);
    let peak = samples
        .iter()
        .map(norm)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let e_fail = ctx.e_fail_m.filter(|e| e.is_finite() && *e > 0.0);
    let e_fail_on_scale = e_fail.filter(|e| ctx.failure_time_s.is_some() || peak >= e / 4.0);
    let (e0, e1) = bounds(
        samples
            .iter()
            .flat_map(|p| [p.error[0], p.error[1], norm(p)])
            .chain(e_fail_on_scale),
    );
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
    let (x_c, y_c, norm_c) = (OKABE_ITO[5], OKABE_ITO[4], BLACK);
    type Of<'f> = &'f dyn Fn(&TraceSample) -> f64;
    let series: [(&str, RGBColor, u32, Of); 3] = [
        ("X error", x_c, s.px(1.5), &|p| p.error[0]),
        ("Y error", y_c, s.px(1.5), &|p| p.error[1]),
        ("|e|", norm_c, s.line(), &norm),
    ];
    let mut entries = vec![];
    for (label, c, width, f) in series {
        let pts: Vec<(f64, f64)> = samples
            .iter()
            .map(|p| (p.t, f(p)))
            .filter(|(_, v)| v.is_finite())
            .collect();
        chart.draw_series(std::iter::once(PathElement::new(
            thin(pts, MAX_POINTS),
            c.stroke_width(width),
        )))?;
        entries.push((label.to_string(), Swatch::Line(c, false)));
    }
    entries.rotate_right(1); // |e| first: it decides.
    let window = Window {
        t_end,
        t1,
        e0,
        e1,
        e_fail,
        e_fail_on_scale,
    };
    error_marks(&mut chart, &plot, s, ctx, samples, &window, &mut entries)?;
    legend(&side, s, &entries)?;
    Ok(())
}

/// The plotted ranges of an error figure and where e_fail goes.
struct Window {
    /// The trace's last time, and the axis's end (a little beyond it after a failure).
    t_end: f64,
    t1: f64,
    e0: f64,
    e1: f64,
    e_fail: Option<f64>,
    /// e_fail when it is drawn to scale.
    e_fail_on_scale: Option<f64>,
}

/// t_skip (grey dashes), e_fail (grey dots from t_skip on) and the failure (a black vertical
/// under the dashes, and a cross where |e| ended), each with its legend entry.
fn error_marks<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    plot: &DrawingArea<DB, Shift>,
    s: &Scale,
    ctx: &TraceContext,
    samples: &[TraceSample],
    w: &Window,
    entries: &mut Vec<(String, Swatch)>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (t_end, t1, e0, e1) = (w.t_end, w.t1, w.e0, w.e1);
    let (e_fail, e_fail_on_scale) = (w.e_fail, w.e_fail_on_scale);
    let norm = |p: &TraceSample| p.error[0].hypot(p.error[1]);
    let grey = RGBColor(110, 110, 110);
    // The failure's vertical under t_skip's dashes: where they coincide, both show.
    if let Some(tf) = ctx.failure_time_s {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(tf, e0), (tf, e1)],
            BLACK.stroke_width(s.px(1.0)),
        )))?;
    }
    // A line drawn as `n` short pieces with gaps: dashed (n small) or dotted (n large).
    let mut broken = |from: (f64, f64), to: (f64, f64), n: usize| -> DrawResult {
        for k in (0..n).step_by(2) {
            let at = |j: usize| {
                let u = j as f64 / n as f64;
                (from.0 + (to.0 - from.0) * u, from.1 + (to.1 - from.1) * u)
            };
            chart.draw_series(std::iter::once(PathElement::new(
                vec![at(k), at(k + 1)],
                grey.stroke_width(s.px(1.5)),
            )))?;
        }
        Ok(())
    };
    let t_skip = ctx.t_skip_s.filter(|t| *t > 0.0 && *t <= t_end);
    if let Some(ts) = t_skip {
        broken((ts, e0), (ts, e1), 24)?;
        entries.push((
            format!("t_skip = {} s", crate::text::tidy(ts)),
            Swatch::Line(grey, true),
        ));
    }
    if let Some(e) = e_fail_on_scale {
        // From t_skip on: before it, no error fails the run.
        let from = t_skip.unwrap_or(0.0);
        broken(
            (from, e),
            (t1, e),
            (160.0 * (t1 - from) / t1).ceil() as usize,
        )?;
        entries.push((
            format!("e_fail = {} m", crate::text::tidy(e)),
            Swatch::Dotted(grey),
        ));
    } else if let Some(e) = e_fail {
        entries.push((
            format!("e_fail = {} m (above)", crate::text::tidy(e)),
            Swatch::Dotted(grey),
        ));
    }
    if let Some(tf) = ctx.failure_time_s {
        // The cross where |e| was when the run failed (at the plot's top if it left it).
        let at = samples
            .iter()
            .rev()
            .find(|p| p.t <= tf && norm(p).is_finite())
            .map_or(e1, |p| norm(p).min(e1));
        let px = in_area(plot, chart.backend_coord(&(tf, at)));
        marker(plot, px, Marker::Cross, s.marker() as i32 + 1, BLACK, true)?;
        entries.push((
            format!("failed at {tf:.2} s"),
            Swatch::Marker(BLACK, Marker::Cross, true),
        ));
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::{AxisName, AxisValue};

    /// A searched run's figure names where in the box it is, and not twice what the title
    /// already says.
    #[test]
    fn the_title_names_the_other_axis_values() {
        let ctx = TraceContext {
            title: "lyapunov, lissajous, noise 1 × σ, hold 10 ms, delay 0 ms — run 738".into(),
            ..Default::default()
        }
        .with_axis_values(&[
            (AxisName::DelayS, AxisValue::Num(0.0)),
            (AxisName::MassError, AxisValue::Num(0.19283746)),
            (AxisName::from_key("d0_m").unwrap(), AxisValue::Num(0.3)),
        ]);
        assert_eq!(
            ctx.title,
            "lyapunov, lissajous, noise 1 × σ, hold 10 ms, delay 0 ms — run 738; mass_error = 0.1928, d0_m = 0.3"
        );
    }
}
