//! Two sweeps' differences cell by cell, as a forest plot: per cell (a row), the failure-rate
//! difference B − A in percentage points and the mean RMS error's difference in metres, each
//! with its interval (95 % by default) as a whisker, beside a line at zero. Filled markers are paired cells
//! (Newcombe's paired score interval, a paired t interval), hollow ones independent (Newcombe's, Welch's).

use super::figure::DrawResult;
use super::figure::*;
use super::style::{controller_style, Scale};
use crate::analysis::compare::CompareRow;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The most cells one figure shows (a row each).
pub const MAX_ROWS: usize = 60;

/// The comparison of sweep B with sweep A.
#[derive(Debug)]
pub struct CompareForest {
    pub rows: Vec<CompareRow>,
    /// How A and B are named in the subtitle (their directories).
    pub a: String,
    pub b: String,
    /// The intervals' level.
    pub confidence: f64,
}

/// One panel: a difference and its interval per row, in display units.
struct Panel {
    title: &'static str,
    values: Vec<(f64, f64, f64)>,
}

impl CompareForest {
    fn subtitle(&self) -> String {
        format!(
            "B = {}, A = {}; whiskers: {} % intervals; filled: paired runs (Newcombe paired, paired t), hollow: independent (Newcombe, Welch)",
            self.b,
            self.a,
            crate::text::level_percent(self.confidence)
        )
    }

    /// A row's label: its cell's values (`lyapunov, delay_s = 0.01`).
    fn label(r: &CompareRow) -> String {
        r.cell
            .0
            .iter()
            .map(|(k, v)| {
                if k == "controller" {
                    v.to_string()
                } else {
                    format!("{k} = {v}")
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn panels(&self) -> [Panel; 2] {
        [
            Panel {
                title: "failure rate B − A, percentage points",
                values: self
                    .rows
                    .iter()
                    .map(|r| {
                        (
                            100.0 * r.failure_rate_diff,
                            100.0 * r.failure_rate_diff_lo,
                            100.0 * r.failure_rate_diff_hi,
                        )
                    })
                    .collect(),
            },
            Panel {
                title: "mean RMS error B − A, m",
                values: self
                    .rows
                    .iter()
                    .map(|r| (r.rms_diff_m, r.rms_diff_lo_m, r.rms_diff_hi_m))
                    .collect(),
            },
        ]
    }

    /// The controller of each row (the `controller` column's value, if grouped by it).
    fn laws(&self) -> Vec<String> {
        self.rows
            .iter()
            .map(|r| {
                r.cell
                    .get("controller")
                    .map_or_else(String::new, |v| v.to_string())
            })
            .collect()
    }
}

/// The x range of a panel: its finite values and bounds, and zero, padded by 5 %.
fn x_range(p: &Panel) -> (f64, f64) {
    let (lo, hi) = bounds(
        p.values
            .iter()
            .flat_map(|&(v, l, h)| [v, l, h])
            .chain([0.0]),
    );
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

impl Figure for CompareForest {
    fn size_in(&self) -> (f64, f64) {
        (11.0, (1.6 + 0.3 * self.rows.len() as f64).max(3.5))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(
            root,
            s,
            "Differences B − A, cell by cell",
            Some(&self.subtitle()),
        )?;
        let (w, _) = area.dim_in_pixel();
        let (plots, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
        let (pw, _) = plots.dim_in_pixel();
        let label_px = s.size(3.0, 0.0).0;
        let (left, right) = plots.split_horizontally(label_px + (pw - label_px) / 2);
        let n = self.rows.len();
        let labels: Vec<String> = self.rows.iter().map(Self::label).collect();
        let laws = self.laws();
        let mut distinct = laws.clone();
        distinct.sort();
        distinct.dedup();
        for (k, (panel, on)) in self.panels().iter().zip([&left, &right]).enumerate() {
            let (lo, hi) = x_range(panel);
            let mut chart = ChartBuilder::on(on)
                .margin(s.px(8.0))
                .caption(panel.title, ("sans-serif", s.text()))
                .x_label_area_size(s.px(30.0))
                .y_label_area_size(if k == 0 { label_px } else { s.px(8.0) })
                .build_cartesian_2d(lo..hi, -0.5..(n as f64 - 0.5))?;
            let names = labels.clone();
            chart
                .configure_mesh()
                .disable_y_mesh()
                .light_line_style(RGBColor(235, 235, 235))
                .label_style(("sans-serif", s.text()))
                .y_labels(n.max(1))
                .y_label_formatter(&|y| {
                    let i = y.round();
                    if k == 0 && (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                        names[n - 1 - i as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .draw()?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, -0.5), (0.0, n as f64 - 0.5)],
                RGBColor(90, 90, 90).stroke_width(1),
            )))?;
            for (i, &(v, l, h)) in panel.values.iter().enumerate() {
                let y = (n - 1 - i) as f64;
                let (col, mk) = controller_style(&laws[i], &distinct);
                if l.is_finite() && h.is_finite() {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(l, y), (h, y)],
                        col.stroke_width(s.line()),
                    )))?;
                }
                if v.is_finite() {
                    let p = in_area(on, chart.backend_coord(&(v, y)));
                    let paired = self.rows[i].method == "paired";
                    marker(on, p, mk, s.marker() as i32, col, paired)?;
                }
            }
        }
        let mut entries: Vec<(String, Swatch)> = distinct
            .iter()
            .filter(|l| !l.is_empty())
            .map(|l| {
                let (c, m) = controller_style(l, &distinct);
                (l.clone(), Swatch::Marker(c, m, true))
            })
            .collect();
        let grey = RGBColor(90, 90, 90);
        let m = super::style::Marker::Circle;
        entries.push(("paired".into(), Swatch::Marker(grey, m, true)));
        entries.push(("independent".into(), Swatch::Marker(grey, m, false)));
        legend(&side, s, &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::group::Key;
    use crate::analysis::records::Point;

    fn row(law: &str, delay: &str, method: &'static str, d: f64) -> CompareRow {
        CompareRow {
            cell: Point(vec![
                ("controller".into(), Key::Str(law.into())),
                ("delay_s".into(), Key::Str(delay.into())),
            ]),
            method,
            runs_a: 20,
            runs_b: 20,
            pairs: if method == "paired" { 20 } else { 0 },
            failure_rate_a: 0.1,
            failure_rate_b: 0.1 + d,
            failure_rate_diff: d,
            failure_rate_diff_lo: d - 0.1,
            failure_rate_diff_hi: d + 0.1,
            failed_a_only: 0,
            failed_b_only: 0,
            rms_mean_a_m: 0.2,
            rms_mean_b_m: 0.25,
            rms_diff_m: 0.05,
            rms_diff_lo_m: 0.01,
            rms_diff_hi_m: 0.09,
        }
    }

    /// A whisker per row and panel in the row's law's colour, a filled marker for a paired
    /// cell and a hollow one for an independent cell, every cell named, and no whisker where
    /// a difference has no interval.
    #[test]
    fn the_svg_has_a_whisker_and_a_marker_per_cell_and_panel() {
        let mut no_rms = row("dfl", "0.02", "independent", -0.2);
        (
            no_rms.rms_diff_m,
            no_rms.rms_diff_lo_m,
            no_rms.rms_diff_hi_m,
        ) = (f64::NAN, f64::NAN, f64::NAN);
        let fig = CompareForest {
            rows: vec![
                row("lyapunov", "0", "paired", 0.0),
                row("lyapunov", "0.02", "paired", 0.3),
                no_rms,
            ],
            a: "A".into(),
            b: "B".into(),
            confidence: 0.9,
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        // The subtitle names the level the intervals are at.
        assert!(svg.contains("whiskers: 90 % intervals"));
        for label in [
            "lyapunov, delay_s = 0",
            "lyapunov, delay_s = 0.02",
            "dfl, delay_s = 0.02",
        ] {
            assert!(svg.contains(label), "{label}");
        }
        let lines = svg_attrs(&svg, "polyline", "points");
        let colour = |c: RGBColor| {
            let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
            lines
                .iter()
                .filter(|(e, p)| e.contains(&hex) && p.len() == 4 && p[1] == p[3])
                .count()
        };
        let all = vec!["dfl".to_string(), "lyapunov".to_string()];
        // Lyapunov: two rows × two panels; DFL: one row, its RMS panel without an interval.
        assert_eq!(colour(controller_style("lyapunov", &all).0), 4);
        assert_eq!(colour(controller_style("dfl", &all).0), 1);
        // Markers: Lyapunov's circles filled (paired) in both panels; DFL's hollow (and one).
        let circles = svg_attrs(&svg, "circle", "r");
        let filled = circles
            .iter()
            .filter(|(e, _)| !e.contains("fill=\"none\""))
            .count();
        assert!(
            filled >= 5,
            "{filled} filled circles (4 markers and the legend's)"
        );
    }
}
