//! Figures with plotters, each written as PNG and SVG.

pub mod figures;
