//! Helpers shared by the tests that drive the `skidlab` binary.
#![allow(dead_code)] // each test file uses its own subset

use skidlab::dataset::{read_rows, Cell};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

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
