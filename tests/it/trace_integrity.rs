//! Traces as trustworthy as parts : each trace's SHA-256 is in its shard's
//! trace ledger, `check` verifies every trace and names the bad, the missing and the stray,
//! `summarize --plots` draws only traces that verify, and `--resume` rewrites a damaged or
//! deleted trace bit for bit, and writes traces newly asked for with `--traces`.

use crate::common::{ok, skidlab, text};
use std::path::{Path, PathBuf};
use std::process::Output;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 16-run sweep in 4 chunks of 4 that traces runs 1 and 6 (chunks 0 and 1).
fn experiment(dir: &Path) -> PathBuf {
    let p = dir.join("tr.toml");
    std::fs::write(
        &p,
        "name = 'tr'\nseed = 5\nhorizon_s = 2.0\nreplicates = 4\ntraces = [1, 6]\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 0.5\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n",
    )
    .unwrap();
    p
}

fn run(file: &Path, out: &Path, extra: &[&str]) -> Output {
    skidlab()
        .args([
            "run",
            s(file),
            "--quiet",
            "--chunk-runs",
            "4",
            "--out",
            s(out),
        ])
        .args(extra)
        .output()
        .unwrap()
}

fn check(dir: &Path) -> Output {
    skidlab().args(["check", s(dir)]).output().unwrap()
}

fn trace(dir: &Path, id: u64) -> PathBuf {
    dir.join(format!("_traces/run-{id:08}.parquet"))
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A fresh, complete sweep of [`experiment`] in `root/name`, and its traces' bytes.
fn fresh(root: &Path, name: &str) -> (PathBuf, PathBuf, Vec<u8>, Vec<u8>) {
    let exp = experiment(root);
    let dir = root.join(name);
    ok(run(&exp, &dir, &[]));
    let (one, six) = (bytes(&trace(&dir, 1)), bytes(&trace(&dir, 6)));
    (exp, dir, one, six)
}

#[test]
fn check_verifies_every_trace_against_its_recorded_checksum() {
    let t = tempfile::tempdir().unwrap();
    let (_, dir, _, _) = fresh(t.path(), "d");
    let c = ok(check(&dir));
    assert!(
        text(&c).contains("2 trace file(s) match their recorded SHA-256"),
        "{}",
        text(&c)
    );
    let ledger = std::fs::read_to_string(dir.join("_trace-checksums-s0001of0001.jsonl")).unwrap();
    assert_eq!(ledger.lines().count(), 2, "{ledger}");
    let j = skidlab()
        .args(["check", s(&dir), "--format", "json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["verified_traces"], 2, "{v}");
    assert_eq!(v["bad_traces"].as_array().unwrap().len(), 0);
}

#[test]
fn a_flipped_byte_in_a_trace_is_found_not_drawn_and_rewritten_on_resume() {
    let t = tempfile::tempdir().unwrap();
    let (exp, dir, one, six) = fresh(t.path(), "d");
    // The byte that turned x_m 8.28 into 4.29·10²⁹⁹ in the hostile pass: one in the data.
    let mut b = one.clone();
    b[200] ^= 0x40;
    std::fs::write(trace(&dir, 1), &b).unwrap();
    let c = check(&dir);
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    assert!(
        text(&c).contains("run-00000001.parquet") && text(&c).contains("SHA-256"),
        "{}",
        text(&c)
    );
    // The rows are intact, so summarize works; it warns, and draws only the trace that verifies.
    let plots = t.path().join("plots");
    let sm = ok(skidlab()
        .args(["summarize", s(&dir), "--plots", s(&plots)])
        .output()
        .unwrap());
    assert!(
        text(&sm).contains("warning: trace") && text(&sm).contains("run-00000001.parquet"),
        "{}",
        text(&sm)
    );
    let drawn: Vec<String> = std::fs::read_dir(&plots)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        drawn.iter().any(|n| n.starts_with("run-00000006")),
        "{drawn:?}"
    );
    assert!(
        !drawn.iter().any(|n| n.starts_with("run-00000001")),
        "{drawn:?}"
    );
    // --resume moves it aside and writes it again, bit for bit.
    let r = ok(run(&exp, &dir, &["--resume"]));
    assert!(text(&r).contains("moved to"), "{}", text(&r));
    assert!(dir.join("_corrupt/run-00000001.parquet.corrupt").exists());
    assert_eq!(bytes(&trace(&dir, 1)), one);
    assert_eq!(bytes(&trace(&dir, 6)), six);
    ok(check(&dir));
}

#[test]
fn a_deleted_trace_is_missing_and_resume_writes_it_again() {
    let t = tempfile::tempdir().unwrap();
    let (exp, dir, _, six) = fresh(t.path(), "d");
    std::fs::remove_file(trace(&dir, 6)).unwrap();
    let c = check(&dir);
    assert_eq!(c.status.code(), Some(3), "incomplete: {}", text(&c));
    assert!(text(&c).contains("trace of run 6 missing"), "{}", text(&c));
    let r = ok(run(&exp, &dir, &["--resume"]));
    assert!(
        text(&r).contains("wrote the traces of run(s) 6"),
        "{}",
        text(&r)
    );
    assert_eq!(bytes(&trace(&dir, 6)), six);
    ok(check(&dir));
}

#[test]
fn resume_with_more_traces_writes_them_as_a_fresh_run_would() {
    let t = tempfile::tempdir().unwrap();
    let (exp, dir, one, _) = fresh(t.path(), "d");
    let r = ok(run(&exp, &dir, &["--resume", "--traces", "1,6,11"]));
    assert!(
        text(&r).contains("wrote the traces of run(s) 11"),
        "{}",
        text(&r)
    );
    assert_eq!(bytes(&trace(&dir, 1)), one, "kept as it was");
    // The same trace as a sweep that traced run 11 from the start.
    let other = t.path().join("e");
    ok(run(&exp, &other, &["--traces", "11"]));
    assert_eq!(bytes(&trace(&dir, 11)), bytes(&trace(&other, 11)));
    let m: serde_json::Value =
        serde_json::from_slice(&bytes(&dir.join("_manifest-s0001of0001.json"))).unwrap();
    assert_eq!(m["traces"], serde_json::json!([1, 6, 11]), "{m}");
    // A later resume without --traces keeps all three listed and verified.
    ok(run(&exp, &dir, &["--resume"]));
    std::fs::remove_file(trace(&dir, 11)).unwrap();
    assert_eq!(check(&dir).status.code(), Some(3));
    ok(run(&exp, &dir, &["--resume"]));
    assert!(text(&ok(check(&dir))).contains("3 trace file(s) match"));
}

#[test]
fn stray_and_swapped_traces_are_named_and_resume_sets_them_right() {
    let t = tempfile::tempdir().unwrap();
    let (exp, dir, one, six) = fresh(t.path(), "d");
    // Run 1's trace under run 6's name, and a copy as a run no manifest lists.
    std::fs::copy(trace(&dir, 1), trace(&dir, 6)).unwrap();
    std::fs::copy(trace(&dir, 1), trace(&dir, 9)).unwrap();
    std::fs::write(dir.join("_traces/notes.parquet"), b"not a trace").unwrap();
    let c = check(&dir);
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    let out = text(&c);
    for (file, why) in [
        ("run-00000006.parquet", "does not match the SHA-256"),
        (
            "run-00000009.parquet",
            "no shard's manifest lists a trace of run 9",
        ),
        ("notes.parquet", "not a skidlab trace"),
    ] {
        assert!(
            out.lines().any(|l| l.contains(file) && l.contains(why)),
            "{file}: {why}: {out}"
        );
    }
    ok(run(&exp, &dir, &["--resume"]));
    assert_eq!(bytes(&trace(&dir, 6)), six);
    assert_eq!(bytes(&trace(&dir, 1)), one);
    assert!(!trace(&dir, 9).exists(), "the stray is moved aside");
    assert!(dir.join("_corrupt/run-00000009.parquet.corrupt").exists());
    // What no writer of the sweep could have made is left for the user, and still named.
    let c = check(&dir);
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    assert!(text(&c).contains("notes.parquet"), "{}", text(&c));
    std::fs::remove_file(dir.join("_traces/notes.parquet")).unwrap();
    ok(check(&dir));
}

#[test]
fn shards_trace_their_own_runs_with_the_whole_sweeps_bytes() {
    let t = tempfile::tempdir().unwrap();
    let (exp, whole, one, six) = fresh(t.path(), "whole");
    let split = t.path().join("split");
    for k in ["1/3", "2/3", "3/3"] {
        ok(run(&exp, &split, &["--shard", k]));
    }
    assert_eq!(bytes(&trace(&split, 1)), one);
    assert_eq!(bytes(&trace(&split, 6)), six);
    assert!(text(&ok(check(&split))).contains("2 trace file(s) match"));
    // Each trace is in the ledger of the shard that owns its run, and only there.
    let ledgers: usize = (1..=3)
        .map(|k| {
            std::fs::read_to_string(split.join(format!("_trace-checksums-s{k:04}of0003.jsonl")))
                .map_or(0, |l| l.lines().count())
        })
        .sum();
    assert_eq!(ledgers, 2);
    ok(check(&whole));
}

#[test]
fn traces_written_before_checksums_read_unverified_and_resume_adds_them() {
    let t = tempfile::tempdir().unwrap();
    let (exp, dir, one, _) = fresh(t.path(), "d");
    // The directory as this version wrote it before trace checksums: no `traces` in the
    // manifest, no trace ledger.
    let mp = dir.join("_manifest-s0001of0001.json");
    let mut m: serde_json::Value = serde_json::from_slice(&bytes(&mp)).unwrap();
    m.as_object_mut().unwrap().remove("traces");
    std::fs::write(&mp, serde_json::to_vec_pretty(&m).unwrap()).unwrap();
    std::fs::remove_file(dir.join("_trace-checksums-s0001of0001.jsonl")).unwrap();
    let c = ok(check(&dir));
    assert!(
        text(&c).contains("2 trace file(s) were written before trace checksums"),
        "{}",
        text(&c)
    );
    ok(run(&exp, &dir, &["--resume"]));
    assert_eq!(bytes(&trace(&dir, 1)), one);
    let c = ok(check(&dir));
    assert!(text(&c).contains("2 trace file(s) match"), "{}", text(&c));
}

#[test]
fn a_killed_trace_writers_temporary_is_removed_on_resume() {
    let t = tempfile::tempdir().unwrap();
    let (exp, dir, _, _) = fresh(t.path(), "d");
    let ours = dir.join("_traces/.run-00000006.parquet.4242-0.tmp");
    std::fs::write(&ours, b"half a trace").unwrap();
    ok(run(&exp, &dir, &["--resume"]));
    assert!(!ours.exists());
    ok(check(&dir));
}

#[test]
fn a_manifests_local_index_inverts_its_run_ids_and_one_shard_owns_each_run() {
    use skidlab::exec::Shard;
    let plan = skidlab::experiment::Plan::from_toml(
        "name='ix'\nseed=1\nreplicates=23\ntraces=[0, 5, 44]\n",
        "ix.toml",
    )
    .unwrap();
    let total = plan.total_runs();
    for n in [1u64, 2, 3, 7, 50] {
        let mut owners = vec![0u32; total as usize];
        for k in 1..=n {
            let m = skidlab::exec::new_manifest(&plan, Shard::new(k, n).unwrap(), 4, None);
            for j in 0..m.shard_runs {
                let id = m.run_id(j).unwrap();
                assert_eq!(m.local_index(id), Some(j), "{k}/{n}: run {id}");
            }
            for id in 0..total + n {
                if m.local_index(id).is_some() {
                    owners[id as usize] += 1;
                }
            }
            // The manifest lists the experiment's traces that fall in its shard.
            let listed = m.traces.clone().unwrap();
            assert!(listed.iter().all(|&id| m.local_index(id).is_some()));
        }
        assert!(owners.iter().all(|&c| c == 1), "{n} shards: {owners:?}");
    }
}
