//! The failure-rate heatmap over two axes, with its colour bar and the paired-difference panel.

use super::figure::DrawResult;
use super::figure::*;
use super::labels::axis_label;
use super::style::{text_on, viridis, Scale};
use crate::analysis::group::{GroupRow, Key, Summary};
use plotters::coord::Shift;
use plotters::prelude::*;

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
