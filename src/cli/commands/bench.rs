//! `skidlab bench`: throughput of the paper's hardest scenario, alone, batched and end to end
//! (see [`crate::ops::bench`]).

use super::super::args::*;
use super::super::common::*;
use super::super::export::emit;
use crate::registry::Registry;
use anyhow::Result;

pub(crate) fn bench(a: BenchArgs, _reg: &Registry) -> Result<()> {
    let threads = resolve_threads(a.threads)?.unwrap_or_else(logical_cpus);
    if cfg!(debug_assertions) {
        errln!("warning: this is a debug build; measure with `cargo run --release -- bench`");
    }
    let r = crate::ops::bench::bench(a.runs, a.sweep_runs, a.repeat, threads)?;
    emit(&r, a.format, None, "bench")
}
