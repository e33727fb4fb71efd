//! Advisory file locks that keep two writers out of one shard, and the holder each names.

use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// An exclusive advisory lock (`flock`) on a file, held while the value lives; the file names
/// its holder (PID, host, start time) for whoever finds it taken. The OS releases it when the
/// process ends, however it ends.
#[derive(Debug)]
pub struct FileLock {
    _file: File,
    pub path: PathBuf,
}

impl Drop for FileLock {
    /// Forget the holder before the lock goes (the OS releases it as the file closes), so a
    /// finished sweep's lock file names no one.
    fn drop(&mut self) {
        let _ = self._file.set_len(0);
    }
}

/// Who holds a lock, as its file says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LockHolder(pub String);

impl FileLock {
    /// Take the lock at `path` without waiting, or say who holds it.
    pub fn try_acquire(path: &Path) -> Result<FileLock, LockAttempt> {
        let mut file = open_lock_file(path).map_err(LockAttempt::Io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut s = String::new();
                let _ = file.read_to_string(&mut s);
                let s = s.trim();
                return Err(LockAttempt::Held(LockHolder(if s.is_empty() {
                    "another process (it has not written its PID yet)".into()
                } else {
                    s.to_string()
                })));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(LockAttempt::Io(e)),
        }
        let now = super::manifest::now_unix_s();
        let since = chrono::DateTime::from_timestamp(now as i64, 0)
            .map_or(format!("unix time {now}"), |t| {
                t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
            });
        let holder = format!(
            "PID {} on host {} since {since}",
            std::process::id(),
            hostname(),
        );
        file.set_len(0).map_err(LockAttempt::Io)?;
        file.write_all(holder.as_bytes()).map_err(LockAttempt::Io)?;
        Ok(FileLock {
            _file: file,
            path: path.to_path_buf(),
        })
    }
}

/// Who holds the lock at `path` now, if anyone. Probes with a shared lock, released at once,
/// and never writes the file.
pub fn lock_holder(path: &Path) -> Option<LockHolder> {
    let mut f = super::layout::open_regular(path).ok()?;
    match f.try_lock_shared() {
        Ok(()) => {
            let _ = f.unlock();
            None
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut s = String::new();
            let _ = f.read_to_string(&mut s);
            Some(LockHolder(if s.trim().is_empty() {
                "another process".into()
            } else {
                s.trim().to_string()
            }))
        }
        Err(std::fs::TryLockError::Error(_)) => None,
    }
}

/// Why a lock was not taken.
#[derive(Debug)]
pub enum LockAttempt {
    Held(LockHolder),
    Io(std::io::Error),
}

/// This machine's host name (for lock holders), or "unknown".
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// Open (or create) a lock file for reading and writing, refusing anything but a regular file:
/// opened without `O_NONBLOCK`, a FIFO put in its place would block the run before it could
/// take a signal, and a device would be written to.
pub fn open_lock_file(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    if f.metadata()?.file_type().is_file() {
        return Ok(f);
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        "not a regular file (a lock must be one: move it away)",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_names_the_holder() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join(".lock");
        let held = FileLock::try_acquire(&p).unwrap();
        match FileLock::try_acquire(&p) {
            Err(LockAttempt::Held(LockHolder(h))) => {
                assert!(h.contains(&format!("PID {}", std::process::id())), "{h}");
                // The start as RFC 3339 (UTC), not a raw epoch.
                assert!(h.contains(" since 20") && h.ends_with('Z'), "{h}")
            }
            other => panic!("second lock: {other:?}"),
        }
        assert!(lock_holder(&p).is_some_and(|h| h.0.contains("PID")));
        drop(held);
        assert_eq!(lock_holder(&p), None);
        assert!(FileLock::try_acquire(&p).is_ok());
    }
}
