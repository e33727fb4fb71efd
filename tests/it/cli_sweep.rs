//! `skidlab run` as a process: killed with SIGKILL part-way and resumed, it ends with every run
//! exactly once and the same rows as an uninterrupted run.

use crate::common;

use common::{rows, skidlab};
use skidlab::store::dataset::Cell;
use std::path::{Path, PathBuf};
use std::process::Command;

const SWEEP: &str = "name = 'kill'\nseed = 5\nhorizon_s = 10.0\nreplicates = 200\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 2.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n";

/// `skidlab run FILE --quiet EXTRA… --out OUT`, waited for.
fn run_sweep(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    skidlab()
        .args(["run", file.to_str().unwrap(), "--quiet"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn kill_9_then_resume_equals_an_uninterrupted_run() {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("kill.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let full: PathBuf = t.path().join("full");
    assert!(run_sweep(&file, &full, &["--chunk-runs", "40"])
        .status
        .success());

    let part = t.path().join("part");
    // Wait for the first finished part, then kill without warning.
    let mut child = common::spawn_until_first_part(&file, &part);
    child.kill().unwrap();
    let status = child.wait().unwrap();
    let written = skidlab::store::dataset::part_files(&part).unwrap().len();
    if status.success() {
        // Finished before the kill (very fast machine): nothing to resume, still must match.
        assert_eq!(rows(&full), rows(&part));
        return;
    }
    assert!(
        (1..20).contains(&written),
        "{written} parts before the kill"
    );

    // Without --resume: refused, exit code 2, nothing touched.
    let out = run_sweep(&file, &part, &[]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));

    let out = run_sweep(&file, &part, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("already done"));
    let (a, b) = (rows(&full), rows(&part));
    assert_eq!(a.len(), 800);
    let ids: Vec<&Cell> = b.iter().map(|r| &r[0]).collect();
    let unique: std::collections::BTreeSet<u64> = ids
        .iter()
        .map(|c| if let Cell::U64(v) = c { *v } else { panic!() })
        .collect();
    assert_eq!(unique.len(), b.len(), "a run id appears twice");
    assert!(a == b, "resumed rows differ from the uninterrupted run");
}

#[test]
fn shard_from_the_slurm_environment() {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("s.toml");
    std::fs::write(
        &file,
        "name='s'\nseed=1\nhorizon_s=2.0\nreplicates=5\n[metrics]\nt_skip_s=1.0\n",
    )
    .unwrap();
    let out = t.path().join("o");
    let st = skidlab()
        .args([
            "run",
            file.to_str().unwrap(),
            "--quiet",
            "--shard",
            "slurm",
            "--out",
        ])
        .arg(&out)
        .env("SLURM_ARRAY_TASK_ID", "12")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let m =
        skidlab::store::manifest::Manifest::read(&out.join("_manifest-s0003of0004.json")).unwrap();
    assert_eq!(
        (m.shard_index, m.shard_count, m.shard_runs),
        (3, 4, skidlab::store::Shard::new(3, 4).unwrap().runs(10))
    );
    let st = skidlab()
        .args([
            "run",
            file.to_str().unwrap(),
            "--quiet",
            "--shard",
            "slurm",
            "--out",
        ])
        .arg(t.path().join("p"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("SLURM_ARRAY_TASK_ID"));
}

/// Stop a sweep with `signal` once its first part is written: it finishes the chunk in flight,
/// writes it, exits with 128 + the signal and says how to resume; resuming completes it with
/// the same rows as an uninterrupted run.
fn signal_stops_cleanly_and_resume_completes(signal: &str, code: i32) {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("kill.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let part = t.path().join("int");
    let child = common::spawn_until_first_part(&file, &part);
    let _ = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status();
    let out = child.wait_with_output().unwrap();
    if out.status.success() {
        return; // finished before the signal arrived
    }
    assert_eq!(
        out.status.code(),
        Some(code),
        "SIG{signal}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--resume"), "{err}");
    // Every part on disk is complete and readable.
    for p in skidlab::store::dataset::part_files(&part).unwrap() {
        assert_eq!(skidlab::store::sink::parquet_rows(&p).unwrap(), 40);
    }
    assert!(run_sweep(&file, &part, &["--resume"]).status.success());
    let full = t.path().join("full");
    assert!(run_sweep(&file, &full, &[]).status.success());
    assert!(rows(&full) == rows(&part));
}

/// Ctrl-C.
#[test]
fn sigint_stops_cleanly_and_resume_completes() {
    signal_stops_cleanly_and_resume_completes("INT", 130);
}

/// What Slurm sends on scancel, preemption and time limits.
#[test]
fn sigterm_stops_cleanly_and_resume_completes() {
    signal_stops_cleanly_and_resume_completes("TERM", 143);
}

/// A closed terminal (nohup-less ssh session).
#[test]
fn sighup_stops_cleanly_and_resume_completes() {
    signal_stops_cleanly_and_resume_completes("HUP", 129);
}

/// A sweep whose log pipe closes (`skidlab run … 2>&1 | head -1`, a scheduler's log reader
/// gone) keeps running and finishes: logging stops, the rows do not (it died of SIGPIPE
/// before writing a run).
#[test]
fn a_closed_stderr_pipe_does_not_stop_a_sweep() {
    use std::process::Stdio;
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("s.toml");
    std::fs::write(&f, SWEEP.replace("replicates = 200", "replicates = 20")).unwrap();
    let out = t.path().join("out");
    let mut child = skidlab()
        .args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--log-every", "0.01"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let o = skidlab()
        .args(["check", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::text(&o));
    assert_eq!(rows(&out).len(), 2 * 2 * 20);
}

/// A resume keeps the shard's chunk size; a different `--chunk-runs` is named as not used
/// (and an unchanged or absent one is not), and `--help` states the real default.
#[test]
fn a_resume_says_when_it_keeps_the_chunk_size_over_the_flag() {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("small.toml");
    std::fs::write(&file, SWEEP.replace("replicates = 200", "replicates = 10")).unwrap();
    let out = t.path().join("out");
    assert!(run_sweep(&file, &out, &["--chunk-runs", "16"])
        .status
        .success());
    let last = out.join("runs/part-s0001of0001-c000002.parquet");
    let o = |extra: &[&str]| {
        std::fs::remove_file(&last).unwrap();
        let o = run_sweep(&file, &out, &[&["--resume"], extra].concat());
        assert!(o.status.success(), "{}", common::text(&o));
        common::text(&o)
    };
    let note = "note: --chunk-runs 8 not used: this shard was begun in parts of 16 runs";
    assert!(o(&["--chunk-runs", "8"]).contains(note));
    assert!(!o(&["--chunk-runs", "16"]).contains("not used"));
    assert!(!o(&[]).contains("not used"));
    let help = skidlab().args(["run", "--help"]).output().unwrap();
    let default = format!("[default: {}]", skidlab::exec::DEFAULT_CHUNK_RUNS);
    assert!(
        common::text(&help).contains(&default),
        "{}",
        common::text(&help)
    );
}

/// Ctrl-C during `bench`'s end-to-end sweep stops it with the interrupt's exit code and removes
/// its temporary directory (it was left behind).
#[test]
fn an_interrupted_bench_leaves_no_temporary_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let child = crate::common::skidlab()
        .env("TMPDIR", tmp.path())
        .args([
            "bench",
            "--runs",
            "1",
            "--sweep-runs",
            "1000000",
            "--repeat",
            "1",
            "-j",
            "1",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let bench_dir = || {
        std::fs::read_dir(tmp.path())
            .unwrap()
            .filter_map(Result::ok)
            .any(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with("skidlab-bench-")
            })
    };
    let t0 = std::time::Instant::now();
    while !bench_dir() {
        assert!(
            t0.elapsed().as_secs() < 120,
            "bench never started its sweep"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        crate::common::text(&out)
    );
    assert!(
        !bench_dir(),
        "the bench's temporary directory is still there"
    );
}
