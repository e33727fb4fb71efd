//! Every figure skidlab draws: the paper's trace figures (XY tracking, error against time) and
//! the sweep figures (failure heatmaps, failure rate and RMS error against an axis, the RMS
//! error's empirical CDF). Each is drawn once, generically over the plotters backend, laid out
//! in points at a [`Scale`] (dpi), and written as a PNG that records its dpi (pHYs), drawn at
//! twice the size and averaged down so lines are anti-aliased, and as an SVG with real text.
//! Colours and markers come from [`super::style`], axis labels from [`super::labels`].

use super::labels::{axis_label, factor, show};
use super::style::{controller_style, text_on, viridis, Marker, Scale, OKABE_ITO};
use crate::analysis::group::{GroupRow, Key, Summary};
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
    /// Its size in inches (width, height).
    fn size_in(&self) -> (f64, f64);
    /// Draw the whole figure on `root` at scale `s`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Supersampling factor of PNGs: drawn this many times larger, then averaged down.
const SUPERSAMPLE: u32 = 2;

/// The figure as SVG text.
pub fn render_svg<F: Figure>(fig: &F, s: &Scale) -> Result<String, Box<dyn std::error::Error>> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, s.size(fig.size_in().0, fig.size_in().1))
            .into_drawing_area();
        fig.draw(&root, s)?;
        root.present()?;
    }
    Ok(out)
}

/// The figure as PNG bytes: RGB, its dpi in the pHYs chunk, anti-aliased by supersampling.
pub fn render_png<F: Figure>(fig: &F, s: &Scale) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let (w, h) = s.size(fig.size_in().0, fig.size_in().1);
    let big = Scale {
        dpi: s.dpi * SUPERSAMPLE as f64,
    };
    let (bw, bh) = (w * SUPERSAMPLE, h * SUPERSAMPLE);
    let mut buf = vec![255u8; (bw * bh * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (bw, bh)).into_drawing_area();
        fig.draw(&root, &big)?;
        root.present()?;
    }
    let k = SUPERSAMPLE as usize;
    let mut small = vec![0u8; (w * h * 3) as usize];
    for y in 0..h as usize {
        for x in 0..w as usize {
            for c in 0..3 {
                let mut sum = 0u32;
                for dy in 0..k {
                    for dx in 0..k {
                        sum += buf[((y * k + dy) * bw as usize + x * k + dx) * 3 + c] as u32;
                    }
                }
                small[(y * w as usize + x) * 3 + c] = (sum / (k * k) as u32) as u8;
            }
        }
    }
    let mut out = vec![];
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let ppm = (s.dpi / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: ppm,
            yppu: ppm,
            unit: png::Unit::Meter,
        }));
        let mut wr = enc.write_header()?;
        wr.write_image_data(&small)?;
    }
    Ok(out)
}

/// Write `fig` as `stem.png` and `stem.svg`; returns both paths.
pub fn save_png_and_svg<F: Figure>(
    stem: &Path,
    fig: &F,
    s: &Scale,
) -> Result<Vec<PathBuf>, PlotError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let err = |p: &Path, e: &dyn std::fmt::Display| PlotError {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    let bytes = render_png(fig, s).map_err(|e| err(&png, &e))?;
    std::fs::write(&png, bytes).map_err(|e| err(&png, &e))?;
    let text = render_svg(fig, s).map_err(|e| err(&svg, &e))?;
    std::fs::write(&svg, text).map_err(|e| err(&svg, &e))?;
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

/// At most `max` points of a polyline, evenly strided, first and last kept: a 40 s trace has
/// 8 000 samples, and a thick line drawn through thousands of sub-pixel segments shows their
/// outlines (the "doubled" look) instead of one stroke.
fn thin(points: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max {
        return points;
    }
    let stride = points.len().div_ceil(max);
    let last = *points.last().expect("non-empty");
    let mut out: Vec<(f64, f64)> = points.into_iter().step_by(stride).collect();
    if out.last() != Some(&last) {
        out.push(last);
    }
    out
}

/// Points per drawn polyline.
const MAX_POINTS: usize = 1200;

/// Ranges holding `x` and `y` with one data unit the same number of pixels on both axes of a
/// `w × h` pixel plotting area: the tighter range is widened about its centre.
pub fn equal_aspect(x: (f64, f64), y: (f64, f64), (w, h): (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (dx, dy) = (x.1 - x.0, y.1 - y.0);
    let per_px = (dx / w as f64).max(dy / h as f64);
    let widen = |r: (f64, f64), px: u32| {
        let c = 0.5 * (r.0 + r.1);
        let half = 0.5 * per_px * px as f64;
        (c - half, c + half)
    };
    (widen(x, w), widen(y, h))
}

/// Title and subtitle on `root`; returns the area below them.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Scale,
    title: &str,
    subtitle: Option<&str>,
) -> Result<DrawingArea<DB, Shift>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let mut top = s.px(6.0) as i32;
    root.draw(&Text::new(
        title.to_string(),
        ((w / 2) as i32, top),
        ("sans-serif", s.title()).into_font().color(&BLACK).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Top,
            ),
        ),
    ))?;
    top += s.title() as i32 + s.px(3.0) as i32;
    if let Some(sub) = subtitle {
        root.draw(&Text::new(
            sub.to_string(),
            ((w / 2) as i32, top),
            ("sans-serif", s.text())
                .into_font()
                .color(&RGBColor(60, 60, 60))
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Top,
                )),
        ))?;
        top += s.text() as i32 + s.px(3.0) as i32;
    }
    Ok(root.split_vertically(top as u32).1)
}

/// A marker of `kind` at pixel `(x, y)`, radius `r`.
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    kind: Marker,
    r: i32,
    color: RGBColor,
    filled: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style = if filled {
        color.filled()
    } else {
        color.stroke_width((r / 3).max(1) as u32)
    };
    match kind {
        Marker::Circle => area.draw(&Circle::new((x, y), r, style))?,
        Marker::Square => area.draw(&Rectangle::new([(x - r, y - r), (x + r, y + r)], style))?,
        Marker::Triangle => area.draw(&Polygon::new(
            vec![(x, y - r), (x - r, y + r), (x + r, y + r)],
            style,
        ))?,
        Marker::Cross => {
            let st = color.stroke_width((r / 2).max(1) as u32);
            area.draw(&PathElement::new(vec![(x - r, y - r), (x + r, y + r)], st))?;
            area.draw(&PathElement::new(vec![(x - r, y + r), (x + r, y - r)], st))?;
        }
    }
    Ok(())
}

/// A chart's backend coordinate (absolute) as a pixel of `area` (relative to its corner).
fn in_area<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, (x, y): (i32, i32)) -> (i32, i32) {
    let (bx, by) = area.get_base_pixel();
    (x - bx, y - by)
}

/// How a legend entry looks.
#[derive(Clone, Copy, Debug)]
enum Swatch {
    Line(RGBColor, bool),
    Marker(RGBColor, Marker, bool),
    Band(RGBColor),
}

/// A legend in its own strip beside the data (never over it).
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Scale,
    entries: &[(String, Swatch)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (lh, x0) = ((s.text() as f64 * 1.6) as i32, s.px(6.0) as i32);
    let sw = s.px(18.0) as i32;
    let mut y = s.px(30.0) as i32;
    for (label, sw_kind) in entries {
        match *sw_kind {
            Swatch::Line(c, dashed) => {
                if dashed {
                    for k in 0..3 {
                        let a = x0 + k * sw / 3;
                        area.draw(&PathElement::new(
                            vec![(a, y), (a + sw / 5, y)],
                            c.stroke_width(s.line()),
                        ))?;
                    }
                } else {
                    area.draw(&PathElement::new(
                        vec![(x0, y), (x0 + sw, y)],
                        c.stroke_width(s.line()),
                    ))?;
                }
            }
            Swatch::Marker(c, m, filled) => {
                marker(area, (x0 + sw / 2, y), m, s.marker() as i32, c, filled)?
            }
            Swatch::Band(c) => area.draw(&Rectangle::new(
                [(x0, y - lh / 4), (x0 + sw, y + lh / 4)],
                c.mix(0.25).filled(),
            ))?,
        }
        area.draw(&Text::new(
            label.clone(),
            (x0 + sw + s.px(4.0) as i32, y - s.text() as i32 / 2),
            ("sans-serif", s.text()).into_font(),
        ))?;
        y += lh;
    }
    Ok(())
}

/// Width of the legend strip, inches.
const LEGEND_IN: f64 = 1.7;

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

/// The distinct values of key `i`, sorted.
fn uniq(s: &Summary, i: usize) -> Vec<Key> {
    let mut v: Vec<Key> = s.rows.iter().map(|r| r.key[i].clone()).collect();
    v.sort();
    v.dedup();
    v
}

/// A key as its axis shows it (numbers in the label's unit).
fn show_key(column: &str, k: &Key) -> String {
    match k.as_f64() {
        Some(v) => show(column, v),
        None => k.to_string(),
    }
}

/// "pooled over …" for a subtitle: what a grouped figure averages over.
pub fn pooled_note(pooled: &[String]) -> Option<String> {
    (!pooled.is_empty()).then(|| {
        format!(
            "pooled over {}",
            pooled
                .iter()
                .map(|c| super::labels::name(c).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })
}

/// Failure-rate heatmaps over two axes, one panel per controller (and, with two controllers,
/// a third with their paired difference), from a summary grouped by `[controller, x, y]`.
/// Rates on viridis with a colour bar: 0 % is the map's dark bottom, not white.
#[derive(Debug)]
pub struct FailureHeatmap<'a> {
    pub summary: &'a Summary,
    /// Grid axes the summary averages over.
    pub pooled: Vec<String>,
}

impl Figure for FailureHeatmap<'_> {
    fn size_in(&self) -> (f64, f64) {
        let panels =
            uniq(self.summary, 0).len().max(1) + (uniq(self.summary, 0).len() == 2) as usize;
        (3.4 * panels as f64 + 1.0, 3.6)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sm = self.summary;
        let (xc, yc) = (sm.by[1].as_str(), sm.by[2].as_str());
        let area = titled(
            root,
            s,
            &format!(
                "Failure rate over {} and {}",
                super::labels::name(xc),
                super::labels::name(yc)
            ),
            pooled_note(&self.pooled).as_deref(),
        )?;
        let (w, _) = area.dim_in_pixel();
        let (panels_area, bar) = area.split_horizontally(w - s.size(1.0, 0.0).0);
        let (ctrls, xs, ys) = (uniq(sm, 0), uniq(sm, 1), uniq(sm, 2));
        let diff = ctrls.len() == 2;
        let panels = panels_area.split_evenly((1, ctrls.len().max(1) + diff as usize));
        let rate = |c: &Key, x: &Key, y: &Key| -> Option<&GroupRow> {
            sm.rows
                .iter()
                .find(|r| &r.key[0] == c && &r.key[1] == x && &r.key[2] == y)
        };
        for (pi, panel) in panels.iter().enumerate() {
            let is_diff = pi == ctrls.len();
            let title = if is_diff {
                format!("{} − {} [points] (paired seeds)", ctrls[0], ctrls[1])
            } else {
                ctrls[pi].to_string()
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", s.text()))
                .margin(s.px(4.0))
                .x_label_area_size(s.px(28.0))
                .y_label_area_size(s.px(36.0))
                .build_cartesian_2d(0f64..xs.len() as f64, 0f64..ys.len() as f64)?;
            let at = |v: &f64, keys: &[Key], col: &str| {
                if (v.fract() - 0.5).abs() < 1e-6 {
                    keys.get(v.floor() as usize)
                        .map(|k| show_key(col, k))
                        .unwrap_or_default()
                } else {
                    String::new()
                }
            };
            chart
                .configure_mesh()
                .disable_mesh()
                .label_style(("sans-serif", s.text()))
                .x_desc(axis_label(xc))
                .y_desc(axis_label(yc))
                .x_labels(xs.len() * 2 + 1)
                .y_labels(ys.len() * 2 + 1)
                .x_label_formatter(&|v| at(v, &xs, xc))
                .y_label_formatter(&|v| at(v, &ys, yc))
                .draw()?;
            for (i, x) in xs.iter().enumerate() {
                for (j, y) in ys.iter().enumerate() {
                    let (value, label) = if is_diff {
                        match (rate(&ctrls[0], x, y), rate(&ctrls[1], x, y)) {
                            (Some(a), Some(b)) => {
                                let d = a.failure_rate - b.failure_rate;
                                (0.5 + 0.5 * d, format!("{:+.0}", 100.0 * d))
                            }
                            _ => continue,
                        }
                    } else {
                        match rate(&ctrls[pi], x, y) {
                            Some(r) => (r.failure_rate, format!("{:.0}%", 100.0 * r.failure_rate)),
                            None => continue,
                        }
                    };
                    let bg = if is_diff {
                        let c = colorous::RED_BLUE.eval_continuous(1.0 - value.clamp(0.0, 1.0));
                        RGBColor(c.r, c.g, c.b)
                    } else {
                        viridis(value)
                    };
                    let (i, j) = (i as f64, j as f64);
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(i, j), (i + 1.0, j + 1.0)],
                        bg.filled(),
                    )))?;
                    chart.draw_series(std::iter::once(Text::new(
                        label,
                        (i + 0.5, j + 0.5),
                        ("sans-serif", s.text())
                            .into_font()
                            .color(&text_on(bg))
                            .pos(plotters::style::text_anchor::Pos::new(
                                plotters::style::text_anchor::HPos::Center,
                                plotters::style::text_anchor::VPos::Center,
                            )),
                    )))?;
                }
            }
        }
        colour_bar(&bar, s)?;
        Ok(())
    }
}

/// The viridis colour bar, 0–100 %.
fn colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (_, h) = area.dim_in_pixel();
    let (top, bottom) = (s.px(24.0) as i32, h as i32 - s.px(34.0) as i32);
    let (x0, x1) = (s.px(8.0) as i32, s.px(22.0) as i32);
    let n = 64;
    for k in 0..n {
        let (a, b) = (
            bottom - (bottom - top) * k / n,
            bottom - (bottom - top) * (k + 1) / n,
        );
        area.draw(&Rectangle::new(
            [(x0, b), (x1, a)],
            viridis((k as f64 + 0.5) / n as f64).filled(),
        ))?;
    }
    area.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))?;
    for pct in [0, 25, 50, 75, 100] {
        let y = bottom - (bottom - top) * pct / 100;
        area.draw(&Text::new(
            format!("{pct}%"),
            (x1 + s.px(3.0) as i32, y - s.text() as i32 / 2),
            ("sans-serif", s.text()).into_font(),
        ))?;
    }
    area.draw(&Text::new(
        "failure rate".to_string(),
        (x0, bottom + s.px(6.0) as i32),
        ("sans-serif", s.text()).into_font(),
    ))?;
    Ok(())
}

/// One statistic of a controller's groups along an axis, with its interval.
struct Series {
    controller: String,
    /// (x, value, lo, hi) per group that has the statistic.
    points: Vec<(f64, f64, f64, f64)>,
    /// x of groups where every run failed (no RMS to show).
    all_failed: Vec<f64>,
}

fn series(sm: &Summary, stat: impl Fn(&GroupRow) -> (f64, f64, f64)) -> Vec<Series> {
    let ctrls: Vec<String> = uniq(sm, 0).iter().map(|k| k.to_string()).collect();
    ctrls
        .iter()
        .map(|c| {
            let mut rows: Vec<&GroupRow> = sm
                .rows
                .iter()
                .filter(|r| &r.key[0].to_string() == c && r.key[1].as_f64().is_some())
                .collect();
            rows.sort_by(|a, b| {
                a.key[1]
                    .as_f64()
                    .unwrap()
                    .total_cmp(&b.key[1].as_f64().unwrap())
            });
            let f = factor(&sm.by[1]);
            let mut points = vec![];
            let mut all_failed = vec![];
            for r in rows {
                let x = r.key[1].as_f64().expect("filtered") * f;
                let (v, lo, hi) = stat(r);
                if v.is_finite() {
                    points.push((x, v, lo, hi));
                } else if r.runs > 0 && r.failures == r.runs {
                    all_failed.push(x);
                }
            }
            Series {
                controller: c.clone(),
                points,
                all_failed,
            }
        })
        .collect()
}

/// A statistic against an axis, per controller: line and markers, its interval as a band,
/// groups where every run failed marked at the top, and optional horizontal and vertical
/// reference lines.
#[allow(clippy::too_many_arguments)]
fn statistic_vs_axis<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Scale,
    sm: &Summary,
    title: &str,
    subtitle: Option<&str>,
    y_label: &str,
    y_scale: f64,
    stat: impl Fn(&GroupRow) -> (f64, f64, f64),
    threshold: Option<f64>,
    marks: &[(String, f64)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = titled(root, s, title, subtitle)?;
    let (w, _) = area.dim_in_pixel();
    let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
    let all = series(sm, |r| {
        let (v, lo, hi) = stat(r);
        (v * y_scale, lo * y_scale, hi * y_scale)
    });
    let (x0, x1) = bounds(all.iter().flat_map(|l| {
        l.points
            .iter()
            .map(|p| p.0)
            .chain(l.all_failed.iter().copied())
    }));
    let (_, y1) = bounds(
        all.iter()
            .flat_map(|l| l.points.iter().map(|p| p.3))
            .chain(threshold.map(|t| t * y_scale)),
    );
    let y1 = y1.max(1e-9) * 1.08;
    let mut chart = ChartBuilder::on(&plot)
        .margin(s.px(8.0))
        .x_label_area_size(s.px(28.0))
        .y_label_area_size(s.px(44.0))
        .build_cartesian_2d(x0..x1, 0.0..y1)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", s.text()))
        .x_desc(axis_label(&sm.by[1]))
        .y_desc(y_label)
        .draw()?;
    let names: Vec<String> = all.iter().map(|l| l.controller.clone()).collect();
    let mut entries = vec![];
    let mut any_failed = false;
    for l in &all {
        let (c, m) = controller_style(&l.controller, &names);
        if l.points.len() > 1 {
            let band: Vec<(f64, f64)> = l
                .points
                .iter()
                .map(|p| (p.0, p.3.min(y1)))
                .chain(l.points.iter().rev().map(|p| (p.0, p.2.max(0.0))))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.18).filled())))?;
            chart.draw_series(std::iter::once(PathElement::new(
                l.points.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(),
                c.stroke_width(s.line()),
            )))?;
        }
        for p in &l.points {
            let at = in_area(&plot, chart.backend_coord(&(p.0, p.1)));
            marker(&plot, at, m, s.marker() as i32, c, true)?;
            // Error bar (also where a single group has no band).
            let (a, b) = (
                in_area(&plot, chart.backend_coord(&(p.0, p.2.max(0.0)))),
                in_area(&plot, chart.backend_coord(&(p.0, p.3.min(y1)))),
            );
            plot.draw(&PathElement::new(vec![a, b], c.stroke_width(s.px(0.8))))?;
        }
        for &x in &l.all_failed {
            any_failed = true;
            let at = in_area(&plot, chart.backend_coord(&(x, y1 * 0.97)));
            marker(&plot, at, m, s.marker() as i32, c, false)?;
        }
        entries.push((l.controller.clone(), Swatch::Marker(c, m, true)));
    }
    entries.push(("95 % interval".into(), Swatch::Band(RGBColor(90, 90, 90))));
    if any_failed {
        entries.push((
            "every run failed".into(),
            Swatch::Marker(RGBColor(90, 90, 90), Marker::Circle, false),
        ));
    }
    if let Some(t) = threshold {
        let t = t * y_scale;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x0, t), (x1, t)],
            BLACK.stroke_width(s.px(1.0)),
        )))?;
        entries.push((
            format!("threshold {} %", crate::text::tidy(t)),
            Swatch::Line(BLACK, false),
        ));
    }
    for (label, x) in marks {
        let (c, _) = controller_style(label, &names);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(*x, 0.0), (*x, y1)],
            c.stroke_width(s.px(1.0)),
        )))?;
    }
    if !marks.is_empty() {
        entries.push(("boundary".into(), Swatch::Line(RGBColor(90, 90, 90), false)));
    }
    legend(&side, s, &entries)?;
    Ok(())
}

/// Mean RMS error against one axis, per controller, with its 95 % t interval (the table's),
/// from a summary grouped by `[controller, axis]`; groups where every run failed are marked.
#[derive(Debug)]
pub struct RmsVsAxis<'a> {
    pub summary: &'a Summary,
    pub pooled: Vec<String>,
}

impl Figure for RmsVsAxis<'_> {
    fn size_in(&self) -> (f64, f64) {
        (7.0, 4.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let axis = super::labels::name(&self.summary.by[1]).to_string();
        let sub = match pooled_note(&self.pooled) {
            Some(p) => format!("runs that did not fail; {p}"),
            None => "runs that did not fail".to_string(),
        };
        statistic_vs_axis(
            root,
            s,
            self.summary,
            &format!("Mean RMS error against {axis}"),
            Some(&sub),
            "RMS error [m]",
            1.0,
            |r| (r.rms_mean, r.rms_mean_lo, r.rms_mean_hi),
            None,
            &[],
        )
    }
}

/// Failure rate against one axis, per controller, with its 95 % Wilson band (the table's),
/// the threshold, and each controller's boundary (its last value below the threshold).
#[derive(Debug)]
pub struct FailureVsAxis<'a> {
    pub summary: &'a Summary,
    pub pooled: Vec<String>,
    pub threshold: f64,
    /// (controller, boundary value in the axis's column unit).
    pub boundaries: Vec<(String, f64)>,
}

impl Figure for FailureVsAxis<'_> {
    fn size_in(&self) -> (f64, f64) {
        (7.0, 4.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let col = &self.summary.by[1];
        let marks: Vec<(String, f64)> = self
            .boundaries
            .iter()
            .map(|(c, v)| (c.clone(), v * factor(col)))
            .collect();
        statistic_vs_axis(
            root,
            s,
            self.summary,
            &format!("Failure rate against {}", super::labels::name(col)),
            pooled_note(&self.pooled).as_deref(),
            "failure rate [%]",
            100.0,
            |r| (r.failure_rate, r.failure_rate_lo, r.failure_rate_hi),
            Some(self.threshold),
            &marks,
        )
    }
}

/// The empirical CDF of the RMS error of the runs that did not fail, per controller.
#[derive(Debug)]
pub struct RmsCdf {
    /// (controller, sorted RMS errors, runs that failed).
    pub series: Vec<(String, Vec<f64>, u64)>,
}

impl Figure for RmsCdf {
    fn size_in(&self) -> (f64, f64) {
        (7.0, 4.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let failed: Vec<String> = self
            .series
            .iter()
            .map(|(c, v, f)| format!("{c}: {} runs, {f} failed", v.len() as u64 + f))
            .collect();
        let area = titled(
            root,
            s,
            "Empirical CDF of the RMS error (runs that did not fail)",
            Some(&failed.join("; ")),
        )?;
        let (w, _) = area.dim_in_pixel();
        let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
        let (x0, x1) = bounds(self.series.iter().flat_map(|(_, v, _)| v.iter().copied()));
        let mut chart = ChartBuilder::on(&plot)
            .margin(s.px(8.0))
            .x_label_area_size(s.px(28.0))
            .y_label_area_size(s.px(44.0))
            .build_cartesian_2d(x0.max(0.0)..x1, 0.0..1.0)?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", s.text()))
            .x_desc("RMS error [m]")
            .y_desc("fraction of runs ≤ x")
            .draw()?;
        let names: Vec<String> = self.series.iter().map(|x| x.0.clone()).collect();
        let mut entries = vec![];
        for (c, v, _) in &self.series {
            let (col, m) = controller_style(c, &names);
            let n = v.len().max(1) as f64;
            // At most ~2 000 steps, so a 10⁶-run sweep stays a small SVG.
            let stride = (v.len() / 2000).max(1);
            let mut pts = vec![(x0.max(0.0), 0.0)];
            for (i, x) in v.iter().enumerate().step_by(stride) {
                pts.push((*x, i as f64 / n));
                pts.push((*x, ((i + stride).min(v.len())) as f64 / n));
            }
            chart.draw_series(std::iter::once(PathElement::new(
                pts,
                col.stroke_width(s.line()),
            )))?;
            entries.push((c.clone(), Swatch::Marker(col, m, true)));
        }
        legend(&side, s, &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle() -> Vec<TraceSample> {
        (0..400)
            .map(|i| {
                let t = i as f64 * 0.05;
                let (sn, cs) = (t * 0.3).sin_cos();
                TraceSample {
                    t,
                    state: [0.0; 6],
                    reference: [8.0 + 3.0 * cs, 5.0 + 3.0 * sn],
                    control_point: [8.0 + 2.9 * cs, 5.0 + 2.9 * sn],
                    measurement: [0.0; 6],
                    input: [0.0; 2],
                    error: [0.1 * cs, 0.1 * sn],
                }
            })
            .collect()
    }

    #[test]
    fn equal_aspect_gives_both_axes_one_scale() {
        let ((x0, x1), (y0, y1)) = equal_aspect((0.0, 10.0), (0.0, 2.0), (500, 400));
        assert!(((x1 - x0) / 500.0 - (y1 - y0) / 400.0).abs() < 1e-12);
        assert!(x0 <= 0.0 && x1 >= 10.0 && y0 <= 0.0 && y1 >= 2.0);
        // As drawn: the data-to-pixel ratio of the two axes is 1 within 1 %.
        let ctx = TraceContext {
            title: "test".into(),
            ..Default::default()
        };
        for dpi in [150.0, 300.0] {
            let mut svg = String::new();
            let s = Scale { dpi };
            let root = SVGBackend::with_string(&mut svg, s.size(6.5, 4.8)).into_drawing_area();
            let r = tracking_xy(&root, &s, &ctx, &circle()).unwrap();
            assert!((r - 1.0).abs() < 0.01, "dpi {dpi}: aspect ratio {r}");
        }
    }

    #[test]
    fn pngs_carry_their_dpi_and_are_anti_aliased() {
        let ctx = TraceContext {
            title: "t".into(),
            t_skip_s: Some(2.0),
            failure_time_s: Some(15.0),
        };
        let samples = circle();
        let fig = TraceFigure {
            kind: TraceFigureKind::Tracking,
            context: &ctx,
            samples: &samples,
        };
        for dpi in [150.0, 300.0] {
            let bytes = render_png(&fig, &Scale { dpi }).unwrap();
            let dec = png::Decoder::new(std::io::Cursor::new(bytes));
            let mut r = dec.read_info().unwrap();
            let info = r.info();
            let d = info.pixel_dims.unwrap();
            assert_eq!(d.unit, png::Unit::Meter);
            assert_eq!(d.xppu, (dpi / 0.0254).round() as u32);
            assert_eq!((info.width, info.height), Scale { dpi }.size(6.5, 4.8));
            let mut buf = vec![0; r.output_buffer_size()];
            r.next_frame(&mut buf).unwrap();
            // Anti-aliasing leaves intermediate greys, not just the palette's colours.
            let levels: std::collections::BTreeSet<[u8; 3]> =
                buf.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            assert!(levels.len() > 50, "{} colours", levels.len());
        }
    }

    #[test]
    fn the_error_figure_marks_t_skip_and_the_failure() {
        let ctx = TraceContext {
            title: "lyapunov, circle — run 3".into(),
            t_skip_s: Some(2.0),
            failure_time_s: Some(15.0),
        };
        let samples = circle();
        let fig = TraceFigure {
            kind: TraceFigureKind::Error,
            context: &ctx,
            samples: &samples,
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        for text in [
            "t_skip = 2 s",
            "failed at 15.00 s",
            "Error — lyapunov, circle — run 3",
            "t [s]",
            "error [m]",
        ] {
            assert!(svg.contains(text), "no {text:?} in the SVG");
        }
        // Real text, not outlines.
        assert!(svg.matches("<text").count() > 10);
    }
}
