//! Figures of the searches: subset simulation's levels (the tail of `g`'s distribution that
//! each level estimates) and a worst-case search's best margin against runs spent.

use super::figure::DrawResult;
use super::figure::*;
use super::style::{controller_style, viridis, Scale};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One cell's subset-simulation levels: `P(g ≤ x)` estimated level by level. Level ℓ's
/// samples are drawn from the event `g ≤ b_ℓ`, so their empirical CDF times
/// `P̂_0 ⋯ P̂_{ℓ−1}` estimates the unconditional tail on `x ≤ b_ℓ`; the curves of successive
/// levels continue each other down to `g = 0`, where the last gives `p̂`.
#[derive(Debug)]
pub struct Levels {
    /// "dfl at noise_scale=2".
    pub cell: String,
    /// Per level: its threshold `b_ℓ` (+∞ at level 0), its factor `P̂_0 ⋯ P̂_{ℓ−1}`, and its
    /// samples' `g`.
    pub levels: Vec<(f64, f64, Vec<f64>)>,
    /// p̂ and δ, if the failure event was reached.
    pub estimate: Option<(f64, f64)>,
}

impl Figure for Levels {
    fn size_in(&self) -> (f64, f64) {
        (7.0, 4.2)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sub = match self.estimate {
            Some((p, d)) => format!("{}: estimate P(g ≤ 0) = {p:.3e}, δ = {d:.2}", self.cell),
            None => format!("{}: g ≤ 0 not reached", self.cell),
        };
        let area = titled(
            root,
            s,
            "Subset simulation: P(g ≤ x), each level's samples × the levels' P before it",
            Some(&sub),
        )?;
        let (w, _) = area.dim_in_pixel();
        let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN, 0.0).0);
        let all = self.levels.iter().flat_map(|l| l.2.iter().copied());
        let (mut x0, x1) = bounds(all.chain([0.0]));
        x0 = x0.min(-0.05 * (x1 - x0));
        let y_min = self
            .levels
            .iter()
            .map(|(_, f, g)| f / g.len().max(1) as f64)
            .fold(1.0, f64::min)
            .max(1e-300)
            * 0.5;
        let mut chart = ChartBuilder::on(&plot)
            .margin(s.px(8.0))
            .x_label_area_size(s.px(28.0))
            .y_label_area_size(s.px(52.0))
            .build_cartesian_2d(x0..x1, (y_min..1.0).log_scale())?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", s.text()))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_desc("margin g = e_fail − max error [m] (failure: g ≤ 0)")
            .y_desc("P(g ≤ x)")
            .draw()?;
        let n = self.levels.len().max(2) as f64;
        let mut entries = vec![];
        for (k, (threshold, factor, g)) in self.levels.iter().enumerate() {
            let col = viridis(k as f64 / (n - 1.0) * 0.85);
            let mut sorted: Vec<f64> = g.iter().map(|v| v.max(x0)).collect();
            sorted.sort_by(f64::total_cmp);
            let m = sorted.len().max(1) as f64;
            let stride = (sorted.len() / 1500).max(1);
            let pts: Vec<(f64, f64)> = sorted
                .iter()
                .enumerate()
                .step_by(stride)
                .map(|(i, x)| (*x, factor * (i + 1) as f64 / m))
                .filter(|(_, y)| *y >= y_min)
                .collect();
            chart.draw_series(std::iter::once(PathElement::new(
                pts,
                col.stroke_width(s.line()),
            )))?;
            if threshold.is_finite() {
                chart.draw_series(DashedLineSeries::new(
                    [(*threshold, y_min), (*threshold, 1.0)],
                    s.px(3.0),
                    s.px(3.0),
                    col.stroke_width(1),
                ))?;
            }
            entries.push((format!("level {k}"), Swatch::Line(col, false)));
        }
        let red = RGBColor(213, 94, 0);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, y_min), (0.0, 1.0)],
            red.stroke_width(s.line()),
        )))?;
        entries.push(("g = 0 (failure)".into(), Swatch::Line(red, false)));
        entries.push(("b_ℓ (dashed)".into(), Swatch::Line(viridis(0.0), true)));
        legend(&side, s, &entries)?;
        Ok(())
    }
}

/// Worst-case searches: the smallest `g` found against runs spent, one line per cell.
#[derive(Debug)]
pub struct BestSoFar {
    /// "worst-case-model, cmaes".
    pub title: String,
    /// One line per cell.
    pub series: Vec<BestSeries>,
}

/// A cell's line: (controller, cell label, (runs, best g) after each batch).
pub type BestSeries = (String, String, Vec<(f64, f64)>);

impl Figure for BestSoFar {
    fn size_in(&self) -> (f64, f64) {
        (7.0, 4.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: &Scale) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(
            root,
            s,
            "Worst-case search: smallest margin g found against runs spent",
            Some(&format!(
                "{} (−∞: a state became non-finite, drawn at the bottom edge)",
                self.title
            )),
        )?;
        let (w, _) = area.dim_in_pixel();
        let (plot, side) = area.split_horizontally(w - s.size(LEGEND_IN + 0.6, 0.0).0);
        let (_, runs) = bounds(self.series.iter().flat_map(|x| x.2.iter().map(|p| p.0)));
        let (y0, y1) = bounds(
            self.series
                .iter()
                .flat_map(|x| x.2.iter().map(|p| p.1))
                .chain([0.0]),
        );
        let mut chart = ChartBuilder::on(&plot)
            .margin(s.px(8.0))
            .x_label_area_size(s.px(28.0))
            .y_label_area_size(s.px(44.0))
            .build_cartesian_2d(0.0..runs, y0..y1)?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", s.text()))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .x_desc("runs spent")
            .y_desc("smallest g so far [m]")
            .draw()?;
        let names: Vec<String> = self.series.iter().map(|x| x.0.clone()).collect();
        let grey = RGBColor(120, 120, 120);
        chart.draw_series(DashedLineSeries::new(
            [(0.0, 0.0), (runs, 0.0)],
            s.px(4.0),
            s.px(3.0),
            grey.stroke_width(s.line()),
        ))?;
        let mut entries = vec![];
        for (k, (law, label, pts)) in self.series.iter().enumerate() {
            // A law's colour when it has one cell; one colour per cell otherwise.
            let col = if names.iter().filter(|n| *n == law).count() == 1 {
                controller_style(law, &names).0
            } else {
                super::style::OKABE_ITO[k % 8]
            };
            // A step function: the best so far holds between batches.
            let mut steps: Vec<(f64, f64)> = vec![];
            for &(r, g) in pts {
                let g = if g.is_finite() { g } else { y0 };
                if let Some(&(_, prev)) = steps.last() {
                    steps.push((r, prev));
                }
                steps.push((r, g));
            }
            chart.draw_series(std::iter::once(PathElement::new(
                steps,
                col.stroke_width(s.line()),
            )))?;
            entries.push((label.clone(), Swatch::Line(col, false)));
        }
        entries.push(("g = 0 (failure)".into(), Swatch::Line(grey, true)));
        legend(&side, s, &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The levels' curves continue each other: level 1's curve, scaled by P̂₀ = 0.1, starts
    /// where level 0's reaches its threshold; the legend names each level and the failure
    /// line; the subtitle gives p̂.
    #[test]
    fn levels_figure_names_levels_and_the_estimate() {
        let l0: Vec<f64> = (0..100).map(|i| i as f64 / 10.0).collect();
        let l1: Vec<f64> = (0..100).map(|i| -0.5 + i as f64 / 100.0).collect();
        let fig = Levels {
            cell: "dfl".into(),
            levels: vec![(f64::INFINITY, 1.0, l0), (0.95, 0.1, l1)],
            estimate: Some((0.05, 0.3)),
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        let text = |t: &str| svg.lines().any(|l| l.trim() == t);
        assert!(text("level 0") && text("level 1") && text("g = 0 (failure)"));
        assert!(svg.contains("estimate P(g ≤ 0) = 5.000e-2"), "subtitle");
    }

    #[test]
    fn best_so_far_draws_a_line_per_cell_and_survives_minus_infinity() {
        let fig = BestSoFar {
            title: "t".into(),
            series: vec![
                (
                    "lyapunov".into(),
                    "lyapunov".into(),
                    vec![(8.0, 0.9), (16.0, 0.8)],
                ),
                (
                    "dfl".into(),
                    "dfl".into(),
                    vec![(8.0, 0.3), (16.0, f64::NEG_INFINITY)],
                ),
            ],
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        assert!(svg.lines().any(|l| l.trim() == "dfl"));
        assert!(
            !svg.contains("NaN") && !svg.contains("inf"),
            "no non-finite coordinate"
        );
    }
}
