//! Turning results into tables (and, with `plot`, figures).

pub mod render;
