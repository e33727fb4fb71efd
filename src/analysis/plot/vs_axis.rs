//! A statistic against one axis: failure rate (with Wilson bands, threshold, boundaries) and
//! RMS error (with its interval), one series per controller.

use super::figure::DrawResult;
use super::figure::*;
use super::labels::{axis_label, factor};
use super::style::{controller_style, Marker, Scale};
use crate::analysis::group::{GroupRow, Summary};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One statistic of a controller's groups along an axis, with its interval.
pub(super) struct Series {
    controller: String,
    /// (x, value, lo, hi) per group that has the statistic.
    points: Vec<(f64, f64, f64, f64)>,
    /// x of groups where every run failed (no RMS to show).
    all_failed: Vec<f64>,
}

pub(super) fn series(sm: &Summary, stat: impl Fn(&GroupRow) -> (f64, f64, f64)) -> Vec<Series> {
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
    // A failure rate (the plot with a threshold) runs over exactly 0–100 %, integer ticks.
    let rate = threshold.is_some();
    let y1 = if rate { y_scale } else { y1.max(1e-9) * 1.08 };
    let mut chart = ChartBuilder::on(&plot)
        .margin(s.px(8.0))
        .x_label_area_size(s.px(28.0))
        .y_label_area_size(s.px(44.0))
        .build_cartesian_2d(x0..x1, 0.0..y1)?;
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
    let t = threshold.map(|t| t * y_scale);
    threshold_and_boundaries(&mut chart, s, t, marks, &names, (x0, x1, y1), &mut entries)?;
    legend(&side, s, &entries)?;
    Ok(())
}

/// The threshold line (at `t`, in the plot's unit) and each law's boundary as a short mark on
/// it (not a full-height line, which reads as an error bar), in the law's colour, as its
/// legend entry shows.
fn threshold_and_boundaries<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Scale,
    t: Option<f64>,
    marks: &[(String, f64)],
    names: &[String],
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
    let on = t.unwrap_or(0.0);
    for (label, x) in marks {
        let (c, _) = controller_style(label, names);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![
                (*x, (on - 0.04 * y1).max(0.0)),
                (*x, (on + 0.04 * y1).min(y1)),
            ],
            c.stroke_width(s.px(3.0)),
        )))?;
        entries.push((format!("{label} boundary"), Swatch::Line(c, false)));
    }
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
