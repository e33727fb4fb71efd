//! The RMS error's empirical CDF per controller.

use super::figure::DrawResult;
use super::figure::*;
use super::style::{controller_style, Scale};
use plotters::coord::Shift;
use plotters::prelude::*;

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
