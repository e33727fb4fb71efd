//! The one progress-bar factory: an indicatif bar on stderr with rate, ETA and failures so far,
//! hidden when stderr is not a terminal or with `--quiet`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use skidlab::runner::SweepObserver;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};

/// A sweep's progress bar.
pub struct SweepProgress {
    bar: ProgressBar,
    failures: AtomicU64,
}

impl SweepProgress {
    /// A bar that draws only on an interactive stderr and when not `quiet`.
    pub fn new(quiet: bool) -> Self {
        let bar = ProgressBar::hidden();
        if !quiet && std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        let style = ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs  {per_sec}  ETA {eta}  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        SweepProgress {
            bar,
            failures: AtomicU64::new(0),
        }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl SweepObserver for SweepProgress {
    fn on_start(&self, shard_runs: u64, already_done: u64) {
        self.bar.set_length(shard_runs);
        self.bar.set_position(already_done);
        self.bar.reset_eta();
        self.bar.set_message("0 failed");
    }

    fn on_run(&self, failed: bool) {
        if failed {
            let n = self.failures.fetch_add(1, Ordering::Relaxed) + 1;
            self.bar.set_message(format!("{n} failed"));
        }
        self.bar.inc(1);
    }
}
