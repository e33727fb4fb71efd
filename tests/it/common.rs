//! Helpers shared by the tests that drive the `skidlab` binary.
#![allow(dead_code)] // each test file uses its own subset

use skidlab::exec::{run_sweep, Quiet, Shard, SweepObserver, SweepOptions};
use skidlab::experiment::Plan;
use skidlab::store::dataset::{read_rows, Cell};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The binary under test.
pub fn skidlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_skidlab"))
}

/// `skidlab ARGS…` started in the background, its output captured.
pub fn spawn(args: &[&str]) -> Child {
    skidlab()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start skidlab")
}

/// Every row of a sweep directory, by run id, with the wall time blanked (the one column that
/// differs between identical runs).
pub fn rows(dir: &Path) -> Vec<Vec<Cell>> {
    let (names, mut rows) = read_rows(&[dir.to_path_buf()]).unwrap();
    let w = names.iter().position(|n| n == "wall_time_s").unwrap();
    for r in &mut rows {
        r[w] = Cell::Null;
    }
    rows
}

/// `o`, after asserting that it exited 0 (its exit code and output otherwise).
pub fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        text(&o)
    );
    o
}

/// Standard output and error of a finished command, together.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Start a one-thread sweep of `file` into `out` in 40-run chunks and return once its first part
/// file exists (or after 60 s).
pub fn spawn_until_first_part(file: &Path, out: &Path) -> std::process::Child {
    let child = spawn(&[
        "run",
        file.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--chunk-runs",
        "40",
        "--out",
        out.to_str().unwrap(),
    ]);
    let t0 = Instant::now();
    while skidlab::store::dataset::part_files(out)
        .map(|v| v.len())
        .unwrap_or(0)
        < 1
        && t0.elapsed() < Duration::from_secs(60)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

/// A fault-injection library for `LD_PRELOAD`, built once with the C compiler: with
/// `SKIDLAB_FAIL_FSYNC=PATTERN` an `fsync` of a descriptor whose path matches fails with EIO;
/// with `SKIDLAB_FAIL_WRITE=PATTERN` a `write` fails with ENOSPC (a full disk). A pattern
/// matches a path that contains it, or with a trailing `$`, a path that ends with it.
pub fn fault_shim() -> &'static Path {
    static SHIM: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    SHIM.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("skidlab-shim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let src = dir.join("shim.c");
        std::fs::write(&src, FAULT_SHIM_C).unwrap();
        let lib = dir.join("libfault.so");
        let o = Command::new("gcc")
            .args(["-shared", "-fPIC", "-O1", "-o"])
            .arg(&lib)
            .arg(&src)
            .arg("-ldl")
            .output()
            .expect("gcc builds the fault shim");
        assert!(o.status.success(), "{}", text(&o));
        lib
    })
}

const FAULT_SHIM_C: &str = r#"
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
static int matches(int fd, const char *var) {
    const char *pat = getenv(var);
    if (!pat || !*pat) return 0;
    char link[64], path[4096];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    ssize_t n = readlink(link, path, sizeof path - 1);
    if (n < 0) return 0;
    path[n] = 0;
    size_t lp = strlen(pat);
    if (pat[lp - 1] == '$') {
        lp--;
        return (size_t)n >= lp && strncmp(path + n - lp, pat, lp) == 0;
    }
    return strstr(path, pat) != NULL;
}
int fsync(int fd) {
    static int (*real)(int);
    if (!real) real = dlsym(RTLD_NEXT, "fsync");
    if (matches(fd, "SKIDLAB_FAIL_FSYNC")) { errno = EIO; return -1; }
    return real(fd);
}
ssize_t write(int fd, const void *buf, size_t n) {
    static ssize_t (*real)(int, const void *, size_t);
    if (!real) real = dlsym(RTLD_NEXT, "write");
    if (matches(fd, "SKIDLAB_FAIL_WRITE")) { errno = ENOSPC; return -1; }
    return real(fd, buf, n);
}
"#;

/// Sweep `plan` into `dir` in-process (shard, threads, runs per part), to completion.
pub fn sweep(plan: &Plan, dir: &Path, shard: Shard, threads: usize, chunk: u64) {
    let mut o = SweepOptions::new(dir);
    o.shard = shard;
    o.threads = Some(threads);
    o.chunk_runs = chunk;
    let r = run_sweep(plan, &o, &Quiet, &AtomicBool::new(false)).unwrap();
    assert!(r.complete);
}

/// The column names and every row of `dirs`, by run id, with the wall time blanked.
pub fn rows_without_wall_time(dirs: &[PathBuf]) -> (Vec<String>, Vec<Vec<Cell>>) {
    let (names, mut rows) = read_rows(dirs).unwrap();
    let w = names.iter().position(|n| n == "wall_time_s").unwrap();
    for r in &mut rows {
        r[w] = Cell::Null;
    }
    (names, rows)
}

/// Stops a sweep (as Ctrl-C does) once `after` runs have finished.
pub struct StopAfter<'a> {
    pub after: u64,
    pub seen: AtomicU64,
    pub flag: &'a AtomicBool,
}

impl<'a> StopAfter<'a> {
    pub fn new(after: u64, flag: &'a AtomicBool) -> Self {
        StopAfter {
            after,
            seen: AtomicU64::new(0),
            flag,
        }
    }
}

impl SweepObserver for StopAfter<'_> {
    fn on_run(&self, _controller: &str, _failed: bool) {
        if self.seen.fetch_add(1, Ordering::SeqCst) + 1 >= self.after {
            self.flag.store(true, Ordering::SeqCst);
        }
    }
}
