//! The RMS error's empirical CDF per controller, unconditional: a failed run counts as an RMS
//! error of +∞, so each curve ends at its law's survival fraction (labelled), not at 1.

use super::figure::DrawResult;
use super::figure::*;
use super::style::{controller_style, Scale};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The empirical CDF of the RMS error over all runs of each controller (failed runs at +∞).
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
            "Empirical CDF of the RMS error (a failed run counts as +∞)",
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
            .y_desc("fraction of all runs with RMS ≤ x")
            .draw()?;
        let names: Vec<String> = self.series.iter().map(|x| x.0.clone()).collect();
        let mut entries = vec![];
        for (c, v, failed) in &self.series {
            let (col, _) = controller_style(c, &names);
            // Over all runs: the curve ends at the survival fraction.
            let n = (v.len() as u64 + failed).max(1) as f64;
            // At most ~2 000 steps, so a 10⁶-run sweep stays a small SVG.
            let stride = (v.len() / 2000).max(1);
            let mut pts = vec![(x0.max(0.0), 0.0)];
            for (i, x) in v.iter().enumerate().step_by(stride) {
                pts.push((*x, i as f64 / n));
                pts.push((*x, ((i + stride).min(v.len())) as f64 / n));
            }
            pts.push((x1, v.len() as f64 / n));
            chart.draw_series(std::iter::once(PathElement::new(
                pts,
                col.stroke_width(s.line()),
            )))?;
            let survive = v.len() as f64 / n;
            entries.push((
                format!("{c} (→ {:.0} %)", 100.0 * survive),
                Swatch::Line(col, false),
            ));
        }
        legend(&side, s, &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unconditional: a law with 2 survivors of 4 runs ends at 50 %, and says so.
    #[test]
    fn the_cdf_ends_at_the_survival_fraction() {
        let fig = RmsCdf {
            series: vec![
                ("dfl".into(), vec![0.1, 0.2], 2),
                ("lyapunov".into(), vec![0.05, 0.06, 0.07], 0),
            ],
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        let text = |t: &str| svg.lines().any(|l| l.trim() == t);
        assert!(text("dfl (→ 50 %)") && text("lyapunov (→ 100 %)"), "legend");
        assert!(text("fraction of all runs with RMS ≤ x"));
        assert!(svg.contains("a failed run counts as +∞"));
    }
}
