//! Figures with plotters, each written as PNG (with its dpi) and SVG (vector, real text).

pub mod figures;
pub mod labels;
pub mod style;
