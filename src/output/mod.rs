//! Files skidlab writes outside the runner: per-step traces (Parquet or CSV).

pub mod trace_file;
