//! Turning verified rows into tables and figures: grouping, boundaries, the adaptive search's
//! tables, rendering and the HTML report.

pub mod adaptive;
pub mod binned_indices;
pub mod compare;
pub mod group;
pub mod html;
pub mod plot;
pub mod rare_event;
pub mod records;
pub mod render;
pub mod report;
pub mod search_report;
pub mod search_summary;
pub mod sensitivity;
pub mod sobol_indices;
pub mod worst_case;
