//! The look every figure shares: the Okabe–Ito palette with one colour and one marker per
//! controller, the viridis map for rates, and sizes in points that scale with the dpi.
//!
//! Okabe & Ito, "Color Universal Design" (2008): eight colours that stay distinct under the
//! common colour-vision deficiencies. Viridis (van der Walt & Smith, matplotlib 2015) is
//! perceptually uniform and stays ordered in grey scale.

use plotters::style::RGBColor;

/// The Okabe–Ito colours, in the order series take them.
pub const OKABE_ITO: [RGBColor; 8] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(230, 159, 0),   // orange
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(240, 228, 66),  // yellow
    RGBColor(0, 0, 0),       // black
];

/// Marker shapes, one per controller beside its colour (so print in grey still tells them
/// apart).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

/// The built-in laws keep fixed slots; other laws take the next free slots in name order.
const FIXED: [&str; 2] = ["lyapunov", "dfl"];

/// The colour and marker of controller `name` among `all` (every controller a figure shows):
/// the same law gets the same style in every figure of a sweep.
pub fn controller_style(name: &str, all: &[String]) -> (RGBColor, Marker) {
    let slot = match FIXED.iter().position(|f| *f == name) {
        Some(i) => i,
        None => {
            let mut others: Vec<&String> = all
                .iter()
                .filter(|n| !FIXED.contains(&n.as_str()))
                .collect();
            others.sort();
            others.dedup();
            FIXED.len() + others.iter().position(|n| n.as_str() == name).unwrap_or(0)
        }
    };
    let markers = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Cross,
    ];
    (OKABE_ITO[slot % 7], markers[slot % 4])
}

/// A rate in [0, 1] on the viridis map: 0 is its dark bottom (never white, so a 0 % cell is
/// visibly a value), 1 its yellow top.
pub fn viridis(t: f64) -> RGBColor {
    let c = colorous::VIRIDIS.eval_continuous(t.clamp(0.0, 1.0));
    RGBColor(c.r, c.g, c.b)
}

/// Black or white, whichever reads on `bg`.
pub fn text_on(bg: RGBColor) -> RGBColor {
    let l = 0.2126 * bg.0 as f64 + 0.7152 * bg.1 as f64 + 0.0722 * bg.2 as f64;
    if l > 140.0 {
        RGBColor(0, 0, 0)
    } else {
        RGBColor(255, 255, 255)
    }
}

/// Sizes for one output: a figure is laid out in points (1/72 in) and drawn at `dpi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    pub dpi: f64,
}

impl Scale {
    /// Default 150 dpi (screen and report); 300 for print.
    pub const DEFAULT_DPI: f64 = 150.0;

    /// Pixels for `pt` points.
    pub fn px(&self, pt: f64) -> u32 {
        (pt * self.dpi / 72.0).round().max(1.0) as u32
    }

    /// Pixels of a figure `w_in × h_in` inches.
    pub fn size(&self, w_in: f64, h_in: f64) -> (u32, u32) {
        (
            (w_in * self.dpi).round() as u32,
            (h_in * self.dpi).round() as u32,
        )
    }

    /// Body text (tick labels, legends): 10 pt, the smallest the figures use.
    pub fn text(&self) -> u32 {
        self.px(10.0)
    }

    /// Titles: 12 pt.
    pub fn title(&self) -> u32 {
        self.px(12.0)
    }

    /// Data lines: 1.5 pt.
    pub fn line(&self) -> u32 {
        self.px(1.5)
    }

    /// Marker radius: 3 pt.
    pub fn marker(&self) -> u32 {
        self.px(3.0)
    }
}

impl Default for Scale {
    fn default() -> Self {
        Scale {
            dpi: Scale::DEFAULT_DPI,
        }
    }
}
