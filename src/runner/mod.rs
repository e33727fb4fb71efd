//! Running many runs: rayon fan-out, shards, the Parquet sink, manifests and resume.

pub mod sink;
