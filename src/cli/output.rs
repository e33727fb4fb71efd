//! Writing results: to standard output (flushed, a full device an error, a closed pipe a quiet
//! end by SIGPIPE) or to a file the user named, and the `out!`/`outln!`/`errln!` macros every
//! command prints with.

use super::error::UsageError;
use anyhow::Result;
use std::path::Path;

/// Write `text` to standard output, flushed: a full device or a closed descriptor is an
/// error naming standard output (exit code 1), never a panic.
pub(crate) fn write_stdout(text: &str) -> Result<()> {
    write_stdout_bytes(text.as_bytes())
}

/// [`write_stdout`] for bytes (a Parquet table sent to `--out -`).
fn write_stdout_bytes(bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    match o.write_all(bytes).and_then(|()| o.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => die_of_sigpipe(),
        r => r.map_err(|e| anyhow::Error::new(e).context("writing to standard output")),
    }
}

/// Standard output's reader has gone (`skidlab summarize … | head`): end quietly, by SIGPIPE,
/// as Unix tools do. Only here: SIGPIPE stays ignored otherwise, so that a sweep whose stderr
/// pipe closes keeps running ([`errln`]). Nothing is lost: a command prints after its files
/// are written.
fn die_of_sigpipe() -> ! {
    #[cfg(unix)]
    // SAFETY: restoring SIGPIPE's default disposition and raising it ends the process at once;
    // no other thread's state is read or written.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        libc::raise(libc::SIGPIPE);
    }
    std::process::exit(141)
}

/// Write a file the user named with `flag` (`--out`, `--trace`): `-` is standard output; a
/// regular or new file is replaced atomically, a device or FIFO written through, and a path
/// inside a sweep's own files refused (a usage error). See [`crate::store::sink::write_user_file`].
pub(crate) fn write_out(path: &Path, bytes: &[u8], flag: &str) -> Result<()> {
    use crate::store::sink::{write_user_file, SinkError};
    if path.as_os_str() == "-" {
        return write_stdout_bytes(bytes);
    }
    write_user_file(path, bytes).map_err(|e| match e {
        SinkError::Refused { .. } => UsageError(format!("{flag}: {e}")).into(),
        other => anyhow::Error::new(other).context(format!("writing {flag} {}", path.display())),
    })
}

/// `print!` that returns an error instead of panicking (see [`write_stdout`]).
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::output::write_stdout(&format!($($t)*)) };
}

/// `println!` that returns an error instead of panicking (see [`write_stdout`]).
macro_rules! outln {
    () => { $crate::cli::output::write_stdout("\n") };
    ($($t:tt)*) => { $crate::cli::output::write_stdout(&format!("{}\n", format_args!($($t)*))) };
}
/// `eprintln!` that never panics nor stops the work: a closed or full standard error drops the
/// line (a sweep whose log pipe has gone keeps running; its rows are what matters).
macro_rules! errln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}
pub(crate) use {errln, out, outln};
