//! `skidlab bench`: throughput of the paper's hardest scenario, alone, batched and end to end
//! (see [`crate::ops::bench`]).

use super::super::prelude::*;

pub(crate) fn bench(a: BenchArgs, _reg: &Registry) -> Result<()> {
    // Ctrl-C stops the sweep in flight, whose temporary directory is then removed.
    let interrupt = super::super::interrupt::Interrupt::install();
    let threads = resolve_threads(a.threads)?.unwrap_or_else(logical_cpus);
    if cfg!(debug_assertions) {
        errln!("warning: this is a debug build; measure with `cargo run --release -- bench`");
    }
    let sweeps = (a.sweep_runs, a.repeat, threads);
    let Some(r) = crate::ops::bench::bench(a.runs, sweeps, &interrupt.flag)? else {
        return Err(Interrupted {
            hint: "bench stopped during an end-to-end sweep; its temporary directory was removed"
                .into(),
            code: interrupt.exit_code(),
        }
        .into());
    };
    emit(&r, a.format, None, "bench")
}
