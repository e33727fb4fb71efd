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
        let diff = uniq(self.summary, 0).len() == 2;
        let panels = uniq(self.summary, 0).len().max(1) + diff as usize;
        (
            3.4 * panels as f64 + BAR_IN * (1 + diff as usize) as f64,
            3.6,
        )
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
        let (ctrls, xs, ys) = (uniq(sm, 0), uniq(sm, 1), uniq(sm, 2));
        let diff = ctrls.len() == 2;
        let bars_w = s.size(BAR_IN * (1 + diff as usize) as f64, 0.0).0;
        let (panels_area, bars) = area.split_horizontally(w - bars_w);
        let (x_desc, y_desc) = (spaced_label(xc, &xs), spaced_label(yc, &ys));
        let panels = panels_area.split_evenly((1, ctrls.len().max(1) + diff as usize));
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
            chart
                .configure_mesh()
                .disable_mesh()
                .label_style(("sans-serif", s.text()))
                .x_desc(x_desc.as_str())
                .y_desc(y_desc.as_str())
                .x_labels(xs.len() * 2 + 1)
                .y_labels(ys.len() * 2 + 1)
                .x_label_formatter(&|v| tick_label(*v, &xs, xc))
                .y_label_formatter(&|v| tick_label(*v, &ys, yc))
                .draw()?;
            for (i, x) in xs.iter().enumerate() {
                for (j, y) in ys.iter().enumerate() {
                    let Some((label, bg)) = cell(sm, &ctrls, pi, x, y) else {
                        continue;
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
        colour_bars(&bars, s, diff)?;
        Ok(())
    }
}

/// One cell of panel `pi`: its label and colour, the failure rate of law `pi`, or past the
/// laws the paired difference of the two laws' rates (points); `None` where a law has no
/// group there.
fn cell(sm: &Summary, ctrls: &[Key], pi: usize, x: &Key, y: &Key) -> Option<(String, RGBColor)> {
    let rate = |c: &Key| {
        sm.rows
            .iter()
            .find(|r| &r.key[0] == c && &r.key[1] == x && &r.key[2] == y)
            .map(|r: &GroupRow| r.failure_rate)
    };
    if pi == ctrls.len() {
        let d = rate(&ctrls[0])? - rate(&ctrls[1])?;
        Some((format!("{:+.0}", 100.0 * d), diverging(0.5 + 0.5 * d)))
    } else {
        let r = rate(&ctrls[pi])?;
        // Whole percent where that is exact enough; a rare rate keeps its figures (a 1/8000
        // rate is "0.013%", not "0%").
        let label = if (0.01..=0.99).contains(&r) || r == 0.0 || r == 1.0 {
            format!("{:.0}%", 100.0 * r)
        } else {
            format!("{}%", crate::text::percent(r))
        };
        Some((label, viridis(r)))
    }
}

/// The failure rate's bar (viridis, 0–100 %) and, with a difference panel, the difference's
/// own bar beside it (−100 … +100 points, white at 0).
fn colour_bars<DB: DrawingBackend>(
    bars: &DrawingArea<DB, Shift>,
    s: &Scale,
    diff: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let rate_ticks: Vec<(f64, String)> = [0, 25, 50, 75, 100]
        .map(|p| (p as f64 / 100.0, format!("{p}%")))
        .into();
    if !diff {
        return colour_bar(bars, s, viridis, &rate_ticks, "failure rate");
    }
    let (rate_bar, diff_bar) = bars.split_horizontally(s.size(BAR_IN, 0.0).0);
    colour_bar(&rate_bar, s, viridis, &rate_ticks, "failure rate")?;
    let diff_ticks: Vec<(f64, String)> = [-100, -50, 0, 50, 100]
        .map(|p: i32| {
            let text = if p == 0 { "0".into() } else { format!("{p:+}") };
            (0.5 + p as f64 / 200.0, text)
        })
        .into();
    colour_bar(&diff_bar, s, diverging, &diff_ticks, "difference")
}

/// A cell axis's tick at `v`: the value of the cell whose middle `v` is, nothing between cells.
fn tick_label(v: f64, keys: &[Key], column: &str) -> String {
    if (v.fract() - 0.5).abs() < 1e-6 {
        keys.get(v.floor() as usize)
            .map(|k| show_key(column, k))
            .unwrap_or_default()
    } else {
        String::new()
    }
}

/// Width of one colour bar's strip [in].
const BAR_IN: f64 = 1.0;

/// The paired difference's colour at `value` = 0.5 + d/2 for a difference d in [−1, 1]: blue
/// below 0 (the second law fails more), white at 0, red above.
fn diverging(value: f64) -> RGBColor {
    let c = colorous::RED_BLUE.eval_continuous(1.0 - value.clamp(0.0, 1.0));
    RGBColor(c.r, c.g, c.b)
}

/// An axis's label, saying so when its values are drawn one cell each although they are not
/// evenly spaced (0, 10, 20, 50 ms): the cells are then not to scale.
fn spaced_label(column: &str, keys: &[Key]) -> String {
    let v: Vec<f64> = keys.iter().filter_map(|k| k.as_f64()).collect();
    let even = v.len() < 3 || v.len() != keys.len() || {
        let step = (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64;
        v.windows(2)
            .all(|w| ((w[1] - w[0]) - step).abs() <= 1e-9 * step.abs().max(1e-300))
    };
    if even {
        axis_label(column)
    } else {
        format!("{} (uneven steps, one cell each)", axis_label(column))
    }
}

/// A colour bar: `colour` over [0, 1] bottom to top, `ticks` at fractions of its height, and
/// its `label` below. Each band overlaps the next by a pixel, so that no anti-aliased seam
/// shows between them in an SVG.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Scale,
    colour: impl Fn(f64) -> RGBColor,
    ticks: &[(f64, String)],
    label: &str,
) -> DrawResult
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
        let b = if k + 1 < n { b - 1 } else { b };
        area.draw(&Rectangle::new(
            [(x0, b), (x1, a)],
            colour((k as f64 + 0.5) / n as f64).filled(),
        ))?;
    }
    area.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))?;
    for (at, text) in ticks {
        let y = bottom - ((bottom - top) as f64 * at).round() as i32;
        area.draw(&Text::new(
            text.clone(),
            (x1 + s.px(3.0) as i32, y - s.text() as i32 / 2),
            ("sans-serif", s.text()).into_font(),
        ))?;
    }
    area.draw(&Text::new(
        label.to_string(),
        (x0, bottom + s.px(6.0) as i32),
        ("sans-serif", s.text()).into_font(),
    ))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::plot::figure::{render_svg, svg_attrs};

    fn row(ctrl: &str, x: f64, y: f64, rate: f64) -> GroupRow {
        let key = vec![Key::Str(ctrl.into()), Key::F64(x), Key::F64(y)];
        GroupRow::for_test(key, 10, (rate * 10.0).round() as u64, 0.1)
    }

    #[test]
    fn the_difference_panel_has_its_own_bar_and_uneven_axes_say_so() {
        let mut rows = vec![];
        for (i, x) in [0.0, 0.01, 0.05].into_iter().enumerate() {
            for y in [0.005, 0.01] {
                rows.push(row("dfl", x, y, 0.3 * i as f64));
                rows.push(row("lyapunov", x, y, 0.0));
            }
        }
        let sm = Summary {
            by: vec!["controller".into(), "delay_s".into(), "hold_s".into()],
            rows,
            anytime: None,
            confidence: 0.95,
        };
        let fig = FailureHeatmap {
            summary: &sm,
            pooled: vec![],
        };
        let svg = render_svg(&fig, &Scale { dpi: 100.0 }).unwrap();
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| Some(t.split_once('>')?.1.split("</text>").next()?.trim()))
            .collect();
        let has = |t: &str| texts.contains(&t);
        // Two bars: the rate's (0–100 %) and the difference's (−100…+100 points).
        assert!(has("failure rate") && has("difference"), "{texts:?}");
        assert!(has("+100") && has("-100") && has("100%"), "{texts:?}");
        // delay (0, 10, 50 ms) is uneven and says so; hold (5, 10 ms) is not.
        assert!(has("delay [ms] (uneven steps, one cell each)"), "{texts:?}");
        assert!(has("hold [ms]"), "{texts:?}");
        // No seam: each band of a bar reaches the next one (64 bands per bar).
        let mut bands: Vec<(f64, f64, f64)> = svg_attrs(&svg, "rect", "x")
            .into_iter()
            .zip(svg_attrs(&svg, "rect", "y"))
            .zip(svg_attrs(&svg, "rect", "height"))
            .filter_map(|(((_, x), (_, y)), (_, h))| Some((*x.first()?, *y.first()?, *h.first()?)))
            .filter(|&(_, _, h)| h < 10.0)
            .collect();
        bands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        assert_eq!(bands.len(), 128, "two bars of 64 bands");
        for w in bands.windows(2).filter(|w| w[0].0 == w[1].0) {
            assert!(
                w[0].1 + w[0].2 > w[1].1,
                "a seam between bands at y {}",
                w[0].1
            );
        }
    }
}
