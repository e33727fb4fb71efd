//! Turning results into tables (and, with `plot`, figures).

pub mod adaptive;
pub mod group;
pub mod html;
pub mod render;
pub mod report;
pub mod sequential;
pub mod stats;
pub mod sweep_set;
