//! A statistic against one axis: failure rate (with Wilson bands, threshold, boundaries) and
//! RMS error (with its interval), one series per controller.

use super::figure::DrawResult;
use super::figure::*;
use super::labels::{axis_label, factor};
use super::style::{controller_style, Marker, Scale};
use crate::analysis::group::{GroupRow, Key, Summary};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One statistic of a controller's groups along an axis (and, with a hue, at one value of the
/// hue column), with its interval.
pub(super) struct Series {
    /// The legend's name: the controller, and the hue's value when there is one.
    label: String,
    controller: String,
    colour: RGBColor,
    marker: Marker,
    /// (x, value, lo, hi) per group that has the statistic.
    points: Vec<(f64, f64, f64, f64)>,
    /// The runs that did not fail behind each point (parallel to `points`).
    survivors: Vec<u64>,
    /// x of groups where every run failed (no RMS to show).
    all_failed: Vec<f64>,
}

/// The legend's name of the line of `controller` at hue value `hue` (of column `hue_col`):
/// "lyapunov, hold 5 ms"; the controller alone without a hue.
pub fn series_label(controller: &str, hue: Option<(&str, &Key)>) -> String {
    let Some((col, k)) = hue else {
        return controller.to_string();
    };
    format!(
        "{controller}, {}",
        super::labels::with_value(col, &show_key(col, k))
    )
}

/// Extra width of a figure with a hue, for its longer legend names [in].
const HUE_LEGEND_IN: f64 = 0.9;

/// The figure's size: wider with a hue (longer legend names).
fn size_of(sm: &Summary) -> (f64, f64) {
    match sm.by.len() {
        3 => (7.0 + HUE_LEGEND_IN, 4.0),
        _ => (7.0, 4.0),
    }
}

/// The series of a summary grouped by `[controller, x]`, or by `[controller, hue, x]`: one
/// per controller (and hue value). The axis is the last key. Without a hue each controller
/// has its colour and marker; with one the hue's value picks the colour and the controller
/// keeps its marker (so print in grey still tells the laws apart).
pub(super) fn series(sm: &Summary, stat: impl Fn(&GroupRow) -> (f64, f64, f64)) -> Vec<Series> {
    let xi = sm.by.len() - 1;
    let hue_col = (xi == 2).then(|| sm.by[1].as_str());
    let ctrls: Vec<String> = uniq(sm, 0).iter().map(|k| k.to_string()).collect();
    let hues: Vec<Option<Key>> = match hue_col {
        Some(_) => uniq(sm, 1).into_iter().map(Some).collect(),
        None => vec![None],
    };
    let f = factor(&sm.by[xi]);
    let mut out = vec![];
    for c in &ctrls {
        for (hi, h) in hues.iter().enumerate() {
            let mut rows: Vec<&GroupRow> = sm
                .rows
                .iter()
                .filter(|r| &r.key[0].to_string() == c && r.key[xi].as_f64().is_some())
                .filter(|r| h.as_ref().is_none_or(|h| &r.key[1] == h))
                .collect();
            if rows.is_empty() {
                continue;
            }
            rows.sort_by(|a, b| {
                a.key[xi]
                    .as_f64()
                    .unwrap()
                    .total_cmp(&b.key[xi].as_f64().unwrap())
            });
            let mut points = vec![];
            let mut survivors = vec![];
            let mut all_failed = vec![];
            for r in rows {
                let x = r.key[xi].as_f64().expect("filtered") * f;
                let (v, lo, hi) = stat(r);
                if v.is_finite() {
                    points.push((x, v, lo, hi));
                    survivors.push(r.runs - r.failures);
                } else if r.runs > 0 && r.failures == r.runs {
                    all_failed.push(x);
                }
            }
            let (mut colour, marker) = controller_style(c, &ctrls);
            if hue_col.is_some() {
                colour = super::style::OKABE_ITO[hi % 7];
            }
            out.push(Series {
                label: series_label(c, hue_col.zip(h.as_ref())),
                controller: c.clone(),
                colour,
                marker,
                points,
                survivors,
                all_failed,
            });
        }
    }
    out
}

/// A statistic against an axis, per controller: line and markers, its interval as a band,
/// groups where every run failed marked in a strip above the data area (never at a data
/// height; the line and band break there), and optional horizontal and vertical reference
/// lines.
#[allow(clippy::too_many_arguments)]
pub(super) fn statistic_vs_axis<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Scale,
    sm: &Summary,
    title: &str,
    subtitle: Option<&str>,
    y_label: &str,
    y_scale: f64,
    stat: impl Fn(&GroupRow) -> (f64, f64, f64),
    threshold: Option<f64>,
    marks: &[(String, f64, f64)],
    interval: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = titled(root, s, title, subtitle)?;
    let (w, _) = area.dim_in_pixel();
    let legend_in = LEGEND_IN + if sm.by.len() == 3 { HUE_LEGEND_IN } else { 0.0 };
    let (plot, side) = area.split_horizontally(w - s.size(legend_in, 0.0).0);
    let all = series(sm, |r| {
        let (v, lo, hi) = stat(r);
        (v * y_scale, lo * y_scale, hi * y_scale)
    });
    // The strip of "every run failed" marks, above the chart (outside its value range): one
    // row per law that has such a group, so that marks at one value do not overlap.
    let failed_rows = all.iter().filter(|l| !l.all_failed.is_empty()).count();
    let any_failed = failed_rows > 0;
    let (strip, plot) = plot.split_vertically(s.px(STRIP_ROW_PT * failed_rows as f64));
    let (x0, x1) = bounds(all.iter().flat_map(|l| {
        l.points
            .iter()
            .map(|p| p.0)
            .chain(l.all_failed.iter().copied())
    }));
    let (_, y1) = bounds(
        all.iter()
            // A point without an interval (too few runs) still sets the range by its value.
            .flat_map(|l| l.points.iter().flat_map(|p| [p.1, p.3]))
            .chain(threshold.map(|t| t * y_scale)),
    );
    // A failure rate (the plot with a threshold) runs over exactly 0–100 %, integer ticks.
    let rate = threshold.is_some();
    let y1 = if rate { y_scale } else { y1.max(1e-9) * 1.08 };
    let mut chart = ChartBuilder::on(&plot)
        .margin(s.px(8.0))
        .x_label_area_size(s.px(28.0))
        .y_label_area_size(s.px(44.0))
        .build_cartesian_2d(x0..x1, 0.0..y1)?;
    mesh(
        &mut chart,
        s,
        rate,
        &axis_label(&sm.by[sm.by.len() - 1]),
        y_label,
    )?;
    let mut entries = vec![];
    let mut no_interval = false;
    for l in &all {
        no_interval |= draw_law(&mut chart, &plot, s, l, y1)?;
        entries.push((l.label.clone(), Swatch::Marker(l.colour, l.marker, true)));
    }
    entries.push((interval.to_string(), Swatch::Band(RGBColor(90, 90, 90))));
    if no_interval {
        entries.push((
            format!("n<{}: no interval", crate::stats::MIN_VALUES_FOR_INTERVAL),
            Swatch::Blank,
        ));
    }
    if any_failed {
        failed_strip(&strip, &chart, s, &all, &mut entries)?;
    }
    let t = threshold.map(|t| t * y_scale);
    threshold_and_boundaries(&mut chart, s, t, marks, &all, (x0, x1, y1), &mut entries)?;
    legend(&side, s, &entries)?;
    Ok(())
}

/// The grid, ticks and axis titles: a failure rate (`rate`) gets integer percent ticks over
/// 0–100, any other statistic its shortest tidy decimals.
fn mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Scale,
    rate: bool,
    x_label: &str,
    y_label: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let tick = |v: &f64| {
        if rate {
            format!("{v:.0}")
        } else {
            crate::text::shortest(crate::text::tidy(*v))
        }
    };
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", s.text()))
        .y_labels(if rate { 11 } else { 10 })
        .y_label_formatter(&tick)
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()?;
    Ok(())
}

/// One law's line, band and markers; a point without an interval (too few runs) is annotated
/// with the runs it stands on. Returns whether any point lacked an interval.
fn draw_law<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    plot: &DrawingArea<DB, Shift>,
    s: &Scale,
    l: &Series,
    y1: f64,
) -> Result<bool, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let (c, m) = (l.colour, l.marker);
    for seg in segments(&l.points, &l.all_failed) {
        draw_segment(chart, s, seg, c, y1)?;
    }
    let mut no_interval = false;
    for (p, &n) in l.points.iter().zip(&l.survivors) {
        let at = in_area(plot, chart.backend_coord(&(p.0, p.1)));
        marker(plot, at, m, s.marker() as i32, c, true)?;
        if !(p.2.is_finite() && p.3.is_finite()) {
            no_interval = true;
            plot.draw(&Text::new(
                format!("n={n}"),
                (
                    at.0 + s.marker() as i32 + s.px(2.0) as i32,
                    at.1 - s.text() as i32,
                ),
                ("sans-serif", s.text()).into_font().color(&c),
            ))?;
        }
    }
    Ok(no_interval)
}

/// Height of one law's row in the strip of "every run failed" marks [pt].
const STRIP_ROW_PT: f64 = 16.0;

/// The runs of consecutive points not separated by a group where every run failed: a line
/// or band drawn across such a group would show values where there are none.
fn segments<'a>(
    points: &'a [(f64, f64, f64, f64)],
    all_failed: &[f64],
) -> Vec<&'a [(f64, f64, f64, f64)]> {
    let mut out = vec![];
    let mut start = 0;
    for i in 1..=points.len() {
        let cut = i == points.len()
            || all_failed
                .iter()
                .any(|&x| x > points[i - 1].0 && x < points[i].0);
        if cut {
            out.push(&points[start..i]);
            start = i;
        }
    }
    out
}

/// One unbroken run of points: its band and line (two points or more), and an error bar at
/// each point (also where a lone point has no band).
fn draw_segment<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Scale,
    seg: &[(f64, f64, f64, f64)],
    c: RGBColor,
    y1: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    if seg.len() > 1 {
        // A point without an interval (too few runs) pinches the band to its value.
        let or_value = |b: f64, p: &(f64, f64, f64, f64)| if b.is_finite() { b } else { p.1 };
        let band: Vec<(f64, f64)> = seg
            .iter()
            .map(|p| (p.0, or_value(p.3, p).min(y1)))
            .chain(seg.iter().rev().map(|p| (p.0, or_value(p.2, p).max(0.0))))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.18).filled())))?;
        chart.draw_series(std::iter::once(PathElement::new(
            seg.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(),
            c.stroke_width(s.line()),
        )))?;
    }
    for p in seg.iter().filter(|p| p.2.is_finite() && p.3.is_finite()) {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(p.0, p.2.max(0.0)), (p.0, p.3.min(y1))],
            c.stroke_width(s.px(0.8)),
        )))?;
    }
    Ok(())
}

/// The strip above the chart: a hollow marker of the law's shape and colour at each axis
/// value where every run failed, under the label "all failed"; one legend entry per law
/// drawn as the strip draws it.
fn failed_strip<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Scale,
    all: &[Series],
    entries: &mut Vec<(String, Swatch)>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (_, h) = strip.dim_in_pixel();
    let grey = RGBColor(90, 90, 90);
    strip.draw(&Text::new(
        "all failed",
        (s.px(4.0) as i32, h as i32 / 2 - s.text() as i32 / 2),
        ("sans-serif", s.text()).into_font().color(&grey),
    ))?;
    let row = s.px(STRIP_ROW_PT) as f64;
    for (k, l) in all.iter().filter(|l| !l.all_failed.is_empty()).enumerate() {
        let (c, m) = (l.colour, l.marker);
        let y = strip.get_base_pixel().1 + ((k as f64 + 0.5) * row) as i32;
        for &x in &l.all_failed {
            let px = chart.backend_coord(&(x, 0.0)).0;
            marker(
                strip,
                in_area(strip, (px, y)),
                m,
                s.marker() as i32,
                c,
                false,
            )?;
        }
        entries.push((
            format!("{}: all failed", l.label),
            Swatch::Marker(c, m, false),
        ));
    }
    Ok(())
}

/// The threshold line (at `t`, in the plot's unit) and each line's boundary as the bracket
/// the table prints: a thick segment on the threshold line from the last value below the
/// threshold to the first at or above it, with end ticks, in the line's colour and in the
/// legend's style (not a full-height line, which reads as an error bar). A mark is named by
/// its series' label; brackets of several lines are stacked just below the threshold line, so
/// that one does not hide another.
#[allow(clippy::too_many_arguments)]
fn threshold_and_boundaries<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Scale,
    t: Option<f64>,
    marks: &[(String, f64, f64)],
    all: &[Series],
    (x0, x1, y1): (f64, f64, f64),
    entries: &mut Vec<(String, Swatch)>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    if let Some(t) = t {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x0, t), (x1, t)],
            BLACK.stroke_width(s.px(1.0)),
        )))?;
        entries.push((
            format!("threshold {} %", crate::text::tidy(t)),
            Swatch::Line(BLACK, false),
        ));
    }
    let t0 = t.unwrap_or(0.0);
    let lines: Vec<&str> = {
        let mut v: Vec<&str> = marks.iter().map(|m| m.0.as_str()).collect();
        v.dedup();
        v
    };
    let names: Vec<String> = all.iter().map(|l| l.controller.clone()).collect();
    for (label, lo, hi) in marks {
        let c = all
            .iter()
            .find(|l| l.label == *label)
            .map_or_else(|| controller_style(label, &names).0, |l| l.colour);
        let k = lines.iter().position(|l| l == label).unwrap_or(0);
        let on = if lines.len() > 1 {
            (t0 - 0.02 * y1 * k as f64).max(0.0)
        } else {
            t0
        };
        let tick = |x: f64| {
            PathElement::new(
                vec![
                    (x, (on - 0.03 * y1).max(0.0)),
                    (x, (on + 0.03 * y1).min(y1)),
                ],
                c.stroke_width(s.px(1.5)),
            )
        };
        chart.draw_series([
            PathElement::new(vec![(*lo, on), (*hi, on)], c.stroke_width(s.px(3.0))),
            tick(*lo),
            tick(*hi),
        ])?;
        // One entry per law; with a hue, one for all (the bracket has its line's colour).
        let (entry, swatch) = match all.iter().any(|l| l.label != l.controller) {
            true => (
                "boundary, in its line's colour".to_string(),
                RGBColor(90, 90, 90),
            ),
            false => (format!("{label} boundary"), c),
        };
        if !entries.iter().any(|(e, _)| *e == entry) {
            entries.push((entry, Swatch::Line(swatch, false)));
        }
    }
    Ok(())
}

/// The column a figure against an axis draws along: the summary's last grouping column.
fn axis_of(sm: &Summary) -> &str {
    &sm.by[sm.by.len() - 1]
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
        size_of(self.summary)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let axis = super::labels::name(axis_of(self.summary)).to_string();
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
            &format!(
                "{} % interval",
                crate::text::tidy(100.0 * self.summary.confidence)
            ),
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
    /// (controller, last value below the threshold, first value at or above it), in the
    /// axis's column unit: the bracket the boundary table prints.
    pub boundaries: Vec<(String, f64, f64)>,
    /// The legend's name of the interval in `summary`'s `failure_rate_lo`/`_hi`: "95 %
    /// interval" (Wilson), or for an adaptive sweep's cells the anytime-valid one its
    /// decisions were made with.
    pub interval: String,
}

impl Figure for FailureVsAxis<'_> {
    fn size_in(&self) -> (f64, f64) {
        size_of(self.summary)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let col = axis_of(self.summary);
        let marks: Vec<(String, f64, f64)> = self
            .boundaries
            .iter()
            .map(|(c, lo, hi)| (c.clone(), lo * factor(col), hi * factor(col)))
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
            &self.interval,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::group::Key;
    use crate::analysis::plot::figure::{render_svg, svg_attrs as attrs};

    fn group(ctrl: &str, delay_s: f64, runs: u64, failures: u64, rms: f64) -> GroupRow {
        GroupRow::for_test(
            vec![Key::Str(ctrl.into()), Key::F64(delay_s)],
            runs,
            failures,
            rms,
        )
    }

    #[test]
    fn groups_where_every_run_failed_sit_in_a_strip_and_break_the_line() {
        let mut rows = vec![];
        for (d, fails, rms) in [
            (0.0, 0, 0.1),
            (0.01, 1, 0.2),
            (0.02, 5, f64::NAN),
            (0.03, 0, 0.3),
        ] {
            rows.push(group("lyapunov", d, 5, fails, rms));
        }
        // Two survivors at 30 ms: a mean without an interval, which says how many runs it is.
        rows[3].failures = 3;
        (rows[3].rms_mean_lo, rows[3].rms_mean_hi) = (f64::NAN, f64::NAN);
        let sm = Summary {
            by: vec!["controller".into(), "delay_s".into()],
            rows,
            anytime: None,
            confidence: 0.95,
        };
        let fig = RmsVsAxis {
            summary: &sm,
            pooled: vec![],
        };
        let svg = render_svg(&fig, &Scale { dpi: 100.0 }).unwrap();
        let blue = "#0072B2";
        // The chart's top: the upper end of its vertical axis line (black).
        let top = attrs(&svg, "polyline", "points")
            .into_iter()
            .filter(|(e, p)| e.contains("#000000") && p.len() == 4 && p[0] == p[2])
            .map(|(_, p)| p[1].min(p[3]))
            .fold(f64::INFINITY, f64::min);
        assert!(top.is_finite(), "no axis line found");
        // The all-failed mark is hollow, in the law's colour, above the chart.
        let hollow: Vec<f64> = attrs(&svg, "circle", "cy")
            .into_iter()
            .filter(|(e, _)| {
                e.contains(&format!("stroke=\"{blue}\"")) && e.contains("fill=\"none\"")
            })
            .map(|(_, v)| v[0])
            .collect();
        assert!(!hollow.is_empty(), "no hollow marker");
        // (The legend's swatch sits beside the chart; the data's mark is the highest.)
        let mark = hollow.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            mark < top,
            "all-failed mark at y {mark}, inside the chart (top {top})"
        );
        assert!(svg.contains("all failed") && svg.contains("lyapunov: all failed"));
        assert!(
            svg.contains("n=2") && svg.contains("n&lt;3: no interval"),
            "{svg}"
        );
        assert_eq!(
            svg.matches("n=").count(),
            1,
            "only the point without an interval"
        );
        // The band spans only the first two delays (4 vertices), not across 20 ms.
        let bands: Vec<usize> = attrs(&svg, "polygon", "points")
            .into_iter()
            .filter(|(e, _)| e.contains(blue))
            .map(|(_, p)| p.len() / 2)
            .collect();
        assert_eq!(bands, vec![4], "bands {bands:?}");
    }
}
