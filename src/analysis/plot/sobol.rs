//! Sobol' indices as bars: per factor, each law's first-order index (filled) and total-order
//! index (outlined) with its bootstrap interval as a whisker.

use super::figure::DrawResult;
use super::figure::*;
use super::style::{controller_style, Scale};
use crate::analysis::sensitivity::CellIndices;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The most figures `sensitivity --plots` and the report draw (one per output and grid point).
pub const MAX_FIGURES: usize = 12;

/// The indices of one output at one grid point, for every law.
#[derive(Debug)]
pub struct SobolBars {
    /// The output (`rms_error_m`, `max_error_m`, `failed`).
    pub metric: String,
    /// The grid point, as `column = value` pairs (empty without grid axes).
    pub point: String,
    /// One cell per law, with the same factors.
    pub cells: Vec<CellIndices>,
    /// Confidence of the whiskers.
    pub confidence: f64,
}

impl SobolBars {
    /// The figures of a sensitivity report: one per output and grid point (at most `max`).
    pub fn all(cells: &[CellIndices], confidence: f64, max: usize) -> Vec<(String, SobolBars)> {
        let mut keys: Vec<(u64, &'static str)> =
            cells.iter().map(|c| (c.grid_index, c.metric)).collect();
        keys.sort();
        keys.dedup();
        let points = keys
            .iter()
            .map(|k| k.0)
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        keys.into_iter()
            .take(max)
            .map(|(g, metric)| {
                let these: Vec<CellIndices> = cells
                    .iter()
                    .filter(|c| c.grid_index == g && c.metric == metric)
                    .cloned()
                    .collect();
                let point = these[0]
                    .grid
                    .0
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let stem = if points > 1 {
                    format!("sobol_{metric}_g{g}")
                } else {
                    format!("sobol_{metric}")
                };
                (
                    stem,
                    SobolBars {
                        metric: metric.to_string(),
                        point,
                        cells: these,
                        confidence,
                    },
                )
            })
            .collect()
    }
}

impl SobolBars {
    /// The y range: [0, 1] widened to every estimate and bound, within [−0.5, 1.5].
    fn y_range(&self) -> (f64, f64) {
        let values = || {
            self.cells
                .iter()
                .flat_map(|c| c.factors.iter())
                .flat_map(|f| {
                    [
                        f.first, f.first_lo, f.first_hi, f.total, f.total_lo, f.total_hi,
                    ]
                })
                .filter(|v| v.is_finite())
        };
        (
            values().fold(0.0f64, f64::min).max(-0.5),
            values().fold(1.0f64, f64::max).min(1.5),
        )
    }
}

impl Figure for SobolBars {
    fn size_in(&self) -> (f64, f64) {
        // Room for each factor's name under its bars.
        let nf = self.cells.first().map_or(1, |c| c.factors.len()) as f64;
        ((2.2 + 1.6 * nf).max(8.0), 4.2)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let what = match self.metric.as_str() {
            "failed" => "the failure indicator".to_string(),
            m => crate::analysis::plot::labels::axis_label(m),
        };
        let sub = format!(
            "filled: first order S1 (Saltelli 2010); outlined: total order ST (Jansen 1999); whiskers: {} % bootstrap intervals{}",
            crate::text::level_percent(self.confidence),
            if self.point.is_empty() { String::new() } else { format!("; at {}", self.point) }
        );
        let area = titled(root, s, &format!("Sobol' indices of {what}"), Some(&sub))?;
        let (w, _) = area.dim_in_pixel();
        let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
        let factors: Vec<String> = self.cells[0]
            .factors
            .iter()
            .map(|f| f.factor.clone())
            .collect();
        let nf = factors.len();
        let (lo, hi) = self.y_range();
        let mut chart = ChartBuilder::on(&plot)
            .margin(s.px(8.0))
            .x_label_area_size(s.px(40.0))
            .y_label_area_size(s.px(44.0))
            .build_cartesian_2d(-0.5..(nf as f64 - 0.5), lo..hi)?;
        let names = factors.clone();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", s.text()))
            .x_labels(nf.max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                    names[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("index")
            .draw()?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(-0.5, 0.0), (nf as f64 - 0.5, 0.0)],
            BLACK.stroke_width(1),
        )))?;
        let laws: Vec<String> = self.cells.iter().map(|c| c.controller.clone()).collect();
        let group = 0.8 / laws.len().max(1) as f64;
        let mut entries = vec![];
        for (li, c) in self.cells.iter().enumerate() {
            let (col, _) = controller_style(&c.controller, &laws);
            for (i, f) in c.factors.iter().enumerate() {
                let x0 = i as f64 - 0.4 + li as f64 * group;
                let half = group / 2.0;
                for (x, v, l, h, filled) in [
                    (x0, f.first, f.first_lo, f.first_hi, true),
                    (x0 + half, f.total, f.total_lo, f.total_hi, false),
                ] {
                    let style = if filled {
                        col.filled()
                    } else {
                        col.stroke_width(s.line())
                    };
                    let whisker = BLACK.stroke_width(s.line().max(1));
                    let span = (x + 0.1 * half, x + 0.9 * half);
                    bar(&mut chart, span, v, (l.max(lo), h.min(hi)), style, whisker)?;
                }
            }
            entries.push((format!("{} S1", c.controller), Swatch::Bar(col, true)));
            entries.push((format!("{} ST", c.controller), Swatch::Bar(col, false)));
        }
        legend(&side, s, &entries)?;
        Ok(())
    }
}

/// One bar from 0 to `v` over x in `span`, with a whisker over `(lo, hi)` at its centre
/// (nothing for a NaN value, no whisker for a NaN bound).
fn bar<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    (a, b): (f64, f64),
    v: f64,
    (lo, hi): (f64, f64),
    style: ShapeStyle,
    whisker: ShapeStyle,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    if !v.is_finite() {
        return Ok(());
    }
    chart.draw_series(std::iter::once(Rectangle::new([(a, 0.0), (b, v)], style)))?;
    if lo.is_finite() && hi.is_finite() {
        let mid = (a + b) / 2.0;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(mid, lo), (mid, hi)],
            whisker,
        )))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::sensitivity::FactorIndices;

    fn cell(law: &str) -> CellIndices {
        let f = |name: &str, s1: f64, st: f64| FactorIndices {
            factor: name.into(),
            first: s1,
            first_lo: s1 - 0.05,
            first_hi: s1 + 0.05,
            total: st,
            total_lo: st - 0.05,
            total_hi: st + 0.05,
        };
        CellIndices {
            controller: law.into(),
            grid: crate::analysis::records::Point::default(),
            grid_index: 0,
            metric: "failed",
            base_rows: 64,
            mean: 0.5,
            variance: 0.25,
            factors: vec![f("mass_error", 0.5, 0.9), f("noise", 0.0, 0.3)],
        }
    }

    /// One filled and one outlined bar per law and factor, and the factors as the x labels.
    #[test]
    fn the_svg_has_a_bar_per_index_and_names_the_factors() {
        let cells = vec![cell("lyapunov"), cell("dfl")];
        let figs = SobolBars::all(&cells, 0.95, 10);
        assert_eq!(figs.len(), 1);
        assert_eq!(figs[0].0, "sobol_failed");
        let svg = render_svg(&figs[0].1, &Scale::default()).unwrap();
        let text = |t: &str| svg.lines().any(|l| l.trim() == t);
        assert!(text("mass_error") && text("noise"), "factor labels");
        assert!(text("dfl ST") && text("lyapunov S1"), "legend");
        assert!(
            svg.contains("Sobol&apos; indices of the failure indicator")
                || svg.contains("Sobol' indices of the failure indicator")
        );
        // 2 laws × 2 factors × (S1 + ST) bars, plus the legend's and the background's shapes.
        let rects = svg.matches("<rect").count();
        assert!(rects >= 8, "{rects} rectangles");
    }
}
