//! Helpers shared by the tests that drive the `skidlab` binary.
#![allow(dead_code)] // each test file uses its own subset

use skidlab::store::dataset::{read_rows, Cell};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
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
