//! Every figure skidlab draws: the paper's trace figures (XY tracking, error against time) and
//! the sweep figures (failure heatmaps, failure rate and RMS error against an axis, the RMS
//! error's empirical CDF). Each is drawn once, generically over the plotters backend, laid out
//! in points at a [`Scale`](super::style::Scale) (dpi), and written as a PNG that records its dpi (pHYs), drawn at
//! twice the size and averaged down so lines are anti-aliased, and as an SVG with real text.
//! Colours and markers come from [`super::style`], axis labels from [`super::labels`].
//!
//! One kind per file: [`figure`](super::figure) (what they share), [`trace`](super::trace),
//! [`heatmap`](super::heatmap), [`vs_axis`](super::vs_axis), [`cdf`](super::cdf); this module
//! gathers them under one path.

pub use super::cdf::*;
pub use super::figure::*;
pub use super::heatmap::*;
pub use super::trace::*;
pub use super::vs_axis::*;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::plot::style::Scale;
    use crate::sim::TraceSample;
    use plotters::prelude::*;

    fn circle() -> Vec<TraceSample> {
        (0..400)
            .map(|i| {
                let t = i as f64 * 0.05;
                let (sn, cs) = (t * 0.3).sin_cos();
                TraceSample {
                    t,
                    state: [0.0; 6],
                    reference: [8.0 + 3.0 * cs, 5.0 + 3.0 * sn],
                    control_point: [8.0 + 2.9 * cs, 5.0 + 2.9 * sn],
                    measurement: [0.0; 6],
                    input: [0.0; 2],
                    error: [0.1 * cs, 0.1 * sn],
                }
            })
            .collect()
    }

    #[test]
    fn equal_aspect_gives_both_axes_one_scale() {
        let ((x0, x1), (y0, y1)) = equal_aspect((0.0, 10.0), (0.0, 2.0), (500, 400));
        assert!(((x1 - x0) / 500.0 - (y1 - y0) / 400.0).abs() < 1e-12);
        assert!(x0 <= 0.0 && x1 >= 10.0 && y0 <= 0.0 && y1 >= 2.0);
        // As drawn: the data-to-pixel ratio of the two axes is 1 within 1 %.
        let ctx = TraceContext {
            title: "test".into(),
            ..Default::default()
        };
        for dpi in [150.0, 300.0] {
            let mut svg = String::new();
            let s = Scale { dpi };
            let root = SVGBackend::with_string(&mut svg, s.size(6.5, 4.8)).into_drawing_area();
            let r = tracking_xy(&root, &s, &ctx, &circle()).unwrap();
            assert!((r - 1.0).abs() < 0.01, "dpi {dpi}: aspect ratio {r}");
        }
    }

    #[test]
    fn pngs_carry_their_dpi_and_are_anti_aliased() {
        let ctx = TraceContext {
            title: "t".into(),
            t_skip_s: Some(2.0),
            failure_time_s: Some(15.0),
            e_fail_m: Some(1.0),
        };
        let samples = circle();
        let fig = TraceFigure {
            kind: TraceFigureKind::Tracking,
            context: &ctx,
            samples: &samples,
        };
        for dpi in [150.0, 300.0] {
            let bytes = render_png(&fig, &Scale { dpi }).unwrap();
            let dec = png::Decoder::new(std::io::Cursor::new(bytes));
            let mut r = dec.read_info().unwrap();
            let info = r.info();
            let d = info.pixel_dims.unwrap();
            assert_eq!(d.unit, png::Unit::Meter);
            assert_eq!(d.xppu, (dpi / 0.0254).round() as u32);
            assert_eq!((info.width, info.height), Scale { dpi }.size(6.5, 4.8));
            let mut buf = vec![0; r.output_buffer_size()];
            r.next_frame(&mut buf).unwrap();
            // Anti-aliasing leaves intermediate greys, not just the palette's colours.
            let levels: std::collections::BTreeSet<[u8; 3]> =
                buf.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            assert!(levels.len() > 50, "{} colours", levels.len());
        }
    }

    /// |e| (what fails a run) and e_fail are drawn, the failure mark differs
    /// from t_skip even where they coincide, and no component wears a law's colour.
    #[test]
    fn the_error_figure_marks_t_skip_e_fail_and_the_failure() {
        let ctx = TraceContext {
            title: "lyapunov, circle — run 3".into(),
            t_skip_s: Some(2.0),
            failure_time_s: Some(2.0),
            e_fail_m: Some(1.0),
        };
        let samples = circle();
        let fig = TraceFigure {
            kind: TraceFigureKind::Error,
            context: &ctx,
            samples: &samples,
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        for text in [
            "t_skip = 2 s",
            "failed at 2.00 s",
            "e_fail = 1 m",
            "|e|",
            "X error",
            "Y error",
            "Error — lyapunov, circle — run 3",
            "t [s]",
            "error [m]",
        ] {
            assert!(svg.contains(text), "no {text:?} in the SVG");
        }
        assert!(
            !svg.contains("(above)"),
            "a failed run draws e_fail to scale"
        );
        // Neither law's colour (Lyapunov blue, DFL vermillion) on any mark.
        for law in ["#0072B2", "#D55E00"] {
            assert!(
                !svg.to_uppercase().contains(law),
                "{law} in the error figure"
            );
        }
        // The failure's cross: two black strokes beside the grey t_skip dashes at the same t.
        assert!(svg.matches("stroke=\"#000000\"").count() >= 4);
        // Real text, not outlines.
        assert!(svg.matches("<text").count() > 10);

        // A run that stays at centimetres: e_fail is named, not drawn (the data keep the plot).
        let calm = TraceContext {
            failure_time_s: None,
            ..ctx
        };
        let fig = TraceFigure {
            kind: TraceFigureKind::Error,
            context: &calm,
            samples: &samples,
        };
        let svg = render_svg(&fig, &Scale::default()).unwrap();
        assert!(svg.contains("e_fail = 1 m (above)"), "{svg}");
        assert!(!svg.contains("failed at"));
    }
}
