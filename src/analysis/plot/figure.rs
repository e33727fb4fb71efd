//! What every figure shares: the `Figure` trait, PNG (with its dpi, supersampled) and SVG
//! rendering, bounds, thinning, titles, markers and legends, and the sweep figures' keys and
//! "pooled over" notes.

use super::labels::show;
use super::style::{Marker, Scale};
use crate::analysis::group::{Key, Summary};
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

pub(super) type DrawResult = Result<(), Box<dyn std::error::Error>>;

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
pub(super) const SUPERSAMPLE: u32 = 2;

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

pub(super) fn bounds(it: impl Iterator<Item = f64>) -> (f64, f64) {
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
pub(super) fn thin(points: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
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
pub(super) const MAX_POINTS: usize = 1200;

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
pub(super) fn titled<DB: DrawingBackend>(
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
pub(super) fn marker<DB: DrawingBackend>(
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
        // plotters fills every `Polygon`: a hollow triangle is its closed outline.
        Marker::Triangle if !filled => area.draw(&PathElement::new(
            vec![(x, y - r), (x - r, y + r), (x + r, y + r), (x, y - r)],
            style,
        ))?,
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
pub(super) fn in_area<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
) -> (i32, i32) {
    let (bx, by) = area.get_base_pixel();
    (x - bx, y - by)
}

/// How a legend entry looks.
#[derive(Clone, Copy, Debug)]
pub(super) enum Swatch {
    Line(RGBColor, bool),
    /// A dotted line (a threshold, beside dashed markers of time).
    Dotted(RGBColor),
    Marker(RGBColor, Marker, bool),
    Band(RGBColor),
    /// A bar: filled, or its outline.
    Bar(RGBColor, bool),
    /// No mark: a note (its text says what it explains).
    Blank,
}

/// A legend in its own strip beside the data (never over it).
pub(super) fn legend<DB: DrawingBackend>(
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
            Swatch::Dotted(c) => {
                for k in 0..6 {
                    let a = x0 + k * sw / 6;
                    area.draw(&PathElement::new(
                        vec![(a, y), (a + sw / 12, y)],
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
            Swatch::Bar(c, filled) => area.draw(&Rectangle::new(
                [(x0 + sw / 4, y - lh / 3), (x0 + 3 * sw / 4, y + lh / 3)],
                if filled {
                    c.filled()
                } else {
                    c.stroke_width(s.line())
                },
            ))?,
            Swatch::Blank => {}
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
pub(super) const LEGEND_IN: f64 = 1.7;

/// The distinct values of key `i`, sorted.
pub(super) fn uniq(s: &Summary, i: usize) -> Vec<Key> {
    let mut v: Vec<Key> = s.rows.iter().map(|r| r.key[i].clone()).collect();
    v.sort();
    v.dedup();
    v
}

/// A key as its axis shows it (numbers in the label's unit).
pub(super) fn show_key(column: &str, k: &Key) -> String {
    match k.as_f64() {
        Some(v) => show(column, v),
        None => k.to_string(),
    }
}

/// "pooled over …" for a subtitle: what a grouped figure averages over. Runs at different
/// values of a gain axis (a `gains_*` column) share their seeds, so pooling over one pools
/// paired, not independent, runs: the note says so.
pub fn pooled_note(pooled: &[String]) -> Option<String> {
    let paired = pooled.iter().any(|c| c.starts_with("gains_"));
    (!pooled.is_empty()).then(|| {
        format!(
            "pooled over {}{}",
            pooled
                .iter()
                .map(|c| super::labels::name(c).to_string())
                .collect::<Vec<_>>()
                .join(", "),
            if paired {
                " (gain values share seeds: intervals treat paired runs as independent, too narrow)"
            } else {
                ""
            }
        )
    })
}

/// Numbers of an SVG attribute (`name="…"`) in every element that starts with `<tag`, beside
/// the element's text up to its `>`: for tests that check a figure's structure.
#[cfg(test)]
pub(super) fn svg_attrs<'a>(svg: &'a str, tag: &str, name: &str) -> Vec<(&'a str, Vec<f64>)> {
    svg.split(&format!("<{tag}"))
        .skip(1)
        .map(|e| {
            let e = e.split('>').next().unwrap_or("");
            let v = e
                .split(&format!(" {name}=\""))
                .nth(1)
                .and_then(|r| r.split('"').next())
                .unwrap_or("");
            let nums = v.split([' ', ',']).filter_map(|t| t.parse().ok()).collect();
            (e, nums)
        })
        .collect()
}
