//! Stopping a sweep cleanly on SIGINT (Ctrl-C), SIGTERM and SIGHUP. SIGTERM and SIGHUP are
//! what Slurm sends on `scancel`, preemption and time limits (SIGTERM, then SIGKILL after
//! KillWait, 30 s by default), so all three are handled alike: the first finishes and writes
//! the chunk in flight and the process exits with 128 + the signal; a second exits at once
//! (whatever is on disk stays valid, and `--resume` redoes the unfinished chunk), except that a
//! SIGTERM or SIGHUP repeated within 3 s counts as the first (schedulers deliver them twice).

use super::output::errln;
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;

/// A SIGTERM or SIGHUP repeated within this window is the same request (Ctrl-C twice is not).
const REPEAT_WINDOW: std::time::Duration = std::time::Duration::from_secs(3);

/// The flag the runner polls, and the signal that set it.
#[derive(Debug, Clone)]
pub struct Interrupt {
    pub flag: Arc<AtomicBool>,
    signal: Arc<AtomicI32>,
}

impl Interrupt {
    /// Start watching for the three signals (on a thread of its own, so the handler may print
    /// and exit; nothing runs in signal context but signal-hook's pipe write).
    pub fn install() -> Interrupt {
        let it = Interrupt {
            flag: Arc::new(AtomicBool::new(false)),
            signal: Arc::new(AtomicI32::new(0)),
        };
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return it; // no handlers: the default action (exit) stays, which loses nothing on disk
        };
        let (flag, signal) = (it.flag.clone(), it.signal.clone());
        std::thread::spawn(move || {
            let mut first: Option<(i32, std::time::Instant)> = None;
            for sig in signals.forever() {
                if let Some((s0, t0)) = first {
                    // A scheduler may deliver one SIGTERM twice (to the job's processes and,
                    // through the batch script, again): within a few seconds that is the same
                    // request, not a second one.
                    if sig == s0 && sig != SIGINT && t0.elapsed() < REPEAT_WINDOW {
                        continue;
                    }
                }
                if flag.swap(true, Ordering::SeqCst) {
                    errln!("\n{} again: exiting now", name(sig));
                    std::process::exit(128 + sig);
                }
                first = Some((sig, std::time::Instant::now()));
                signal.store(sig, Ordering::SeqCst);
                errln!(
                    "\n{}: finishing the runs in flight, then stopping (resume with --resume)",
                    name(sig)
                );
            }
        });
        it
    }

    /// 128 + the signal that stopped the run (130 for Ctrl-C).
    pub fn exit_code(&self) -> i32 {
        match self.signal.load(Ordering::SeqCst) {
            0 => 130,
            s => 128 + s,
        }
    }
}

fn name(sig: i32) -> &'static str {
    match sig {
        SIGINT => "interrupt (SIGINT)",
        SIGTERM => "terminate (SIGTERM)",
        SIGHUP => "hang-up (SIGHUP)",
        _ => "signal",
    }
}
