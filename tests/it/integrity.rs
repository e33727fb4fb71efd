//! Output directories that cannot be silently wrong: foreign parts are never adopted, flipped
//! bits are found, a manifest that disagrees deletes nothing, old directories stay readable,
//! and two writers never share a shard. Each test drives the binary as a user would.

use crate::common;

use common::{rows, skidlab, spawn, text};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 64-run sweep in 4 chunks of 16: experiments `a` and `b` differ only in name and seed, so
/// they have the same chunk layout.
fn experiment(dir: &Path, name: &str, seed: u64) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!("name = '{name}'\nseed = {seed}\nhorizon_s = 3.0\nreplicates = 16\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 1.0\n[axes]\ndelay_s = {{ values = [0.0, 0.01] }}\n"),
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
            "16",
            "--out",
            s(out),
        ])
        .args(extra)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> &Output {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Copy a directory tree (a sweep directory with its `runs/`).
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

fn part(dir: &Path, chunk: u64) -> PathBuf {
    dir.join(format!("runs/part-s0001of0001-c{chunk:06}.parquet"))
}

/// `check` fails naming `file`, `summarize` refuses it, and `--resume` moves it aside and
/// restores rows equal to `pristine`'s.
fn assert_detected_and_repaired(exp: &Path, dir: &Path, file: &Path, pristine: &Path, what: &str) {
    let c = skidlab().args(["check", s(dir)]).output().unwrap();
    assert_eq!(c.status.code(), Some(1), "{what}: check: {}", text(&c));
    let name = file.file_name().unwrap().to_str().unwrap();
    assert!(
        text(&c).contains(name),
        "{what}: check names the file: {}",
        text(&c)
    );
    let sm = skidlab().args(["summarize", s(dir)]).output().unwrap();
    assert_eq!(
        sm.status.code(),
        Some(1),
        "{what}: summarize: {}",
        text(&sm)
    );
    assert!(text(&sm).contains(name), "{what}: {}", text(&sm));
    let r = ok(&run(exp, dir, &["--resume"])).clone();
    assert!(text(&r).contains("moved to"), "{what}: {}", text(&r));
    assert!(
        dir.join("_corrupt")
            .join(format!("{name}.corrupt"))
            .exists(),
        "{what}: kept aside"
    );
    ok(&skidlab().args(["check", s(dir)]).output().unwrap());
    assert!(rows(dir) == rows(pristine), "{what}: resumed rows differ");
}

#[test]
fn foreign_parts_are_never_adopted() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (experiment(t.path(), "a", 1), experiment(t.path(), "b", 2));
    let (da, db) = (t.path().join("a"), t.path().join("b"));
    ok(&run(&a, &da, &[]));
    ok(&run(&b, &db, &[]));

    // A's manifest deleted: running B into it is refused; the parts are untouched.
    let orphaned = t.path().join("orphaned");
    copy_dir(&da, &orphaned);
    std::fs::remove_file(orphaned.join("_manifest-s0001of0001.json")).unwrap();
    let before = std::fs::read(part(&orphaned, 0)).unwrap();
    let o = run(&b, &orphaned, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("no manifest accounts for"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(part(&orphaned, 0)).unwrap(), before);

    // One part of B copied over a part of A.
    let swapped = t.path().join("swapped");
    copy_dir(&da, &swapped);
    std::fs::copy(part(&db, 1), part(&swapped, 1)).unwrap();
    assert_detected_and_repaired(&a, &swapped, &part(&swapped, 1), &da, "B's part over A's");

    // The same, with the ledger forged to B's hash: the identity still gives it away.
    let forged = t.path().join("forged");
    copy_dir(&da, &forged);
    std::fs::copy(part(&db, 2), part(&forged, 2)).unwrap();
    let lb = std::fs::read_to_string(db.join("_checksums-s0001of0001.jsonl")).unwrap();
    let line_b = lb.lines().find(|l| l.contains("\"chunk\":2,")).unwrap();
    let mut la = std::fs::OpenOptions::new()
        .append(true)
        .open(forged.join("_checksums-s0001of0001.jsonl"))
        .unwrap();
    use std::io::Write;
    writeln!(la, "{line_b}").unwrap();
    drop(la);
    let c = skidlab().args(["check", s(&forged)]).output().unwrap();
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    assert!(
        text(&c).contains("experiment_hash: the part has"),
        "{}",
        text(&c)
    );
    assert_detected_and_repaired(&a, &forged, &part(&forged, 2), &da, "forged ledger");
}

/// Byte offsets inside a part: (label, offset) for the first page header, the run_id data, a
/// float column's data, the `failed` column's data and the footer.
fn offsets(path: &Path) -> Vec<(&'static str, u64)> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let r = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let rg = r.metadata().row_group(0);
    let col = |name: &str| {
        (0..rg.num_columns())
            .find(|&i| rg.column(i).column_path().string() == name)
            .map(|i| rg.column(i))
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let middle = |name: &str| {
        let c = col(name);
        let start = c.dictionary_page_offset().unwrap_or(c.data_page_offset()) as u64;
        start + c.compressed_size() as u64 * 3 / 4
    };
    let len = std::fs::metadata(path).unwrap().len();
    vec![
        ("page header", col("run_id").data_page_offset() as u64 + 1),
        ("run_id data", middle("run_id")),
        ("rms_error_m data", middle("rms_error_m")),
        ("failed data", middle("failed")),
        ("footer", len - 40),
    ]
}

#[test]
fn flipped_bytes_are_found_and_resume_restores_the_rows() {
    let t = tempfile::tempdir().unwrap();
    let a = experiment(t.path(), "a", 1);
    let pristine = t.path().join("pristine");
    ok(&run(&a, &pristine, &[]));
    for (label, at) in offsets(&part(&pristine, 1)) {
        let dir = t.path().join(label.replace(' ', "_"));
        copy_dir(&pristine, &dir);
        let p = part(&dir, 1);
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[at as usize] ^= 0x5a;
        std::fs::write(&p, bytes).unwrap();
        assert_detected_and_repaired(&a, &dir, &p, &pristine, label);
    }
}

#[test]
fn a_manifest_that_disagrees_is_an_error_and_deletes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let a = experiment(t.path(), "a", 1);
    let dir = t.path().join("a");
    ok(&run(&a, &dir, &[]));
    // An interrupted shard: its last two chunks are not on disk yet.
    std::fs::remove_file(part(&dir, 3)).unwrap();
    std::fs::remove_file(part(&dir, 2)).unwrap();
    let listing = |d: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap())
            .filter(|e| e.file_type().unwrap().is_file())
            .map(|e| {
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
            .filter(|(n, _)| n.ends_with(".parquet"))
            .collect();
        v.sort();
        v
    };
    let before = listing(&dir);
    let m = dir.join("_manifest-s0001of0001.json");
    let text0 = std::fs::read_to_string(&m).unwrap();
    for (field, from, to) in [
        ("shard_runs", "\"shard_runs\": 64", "\"shard_runs\": 32"),
        ("total_runs", "\"total_runs\": 64", "\"total_runs\": 128"),
        (
            "master_seed",
            "\"master_seed\": \"1\",",
            "\"master_seed\": \"9\",",
        ),
        (
            "experiment_name",
            "\"experiment_name\": \"a\",",
            "\"experiment_name\": \"renamed\",",
        ),
    ] {
        assert!(text0.contains(from), "{from}");
        std::fs::write(&m, text0.replace(from, to)).unwrap();
        let o = run(&a, &dir, &["--resume"]);
        assert_eq!(o.status.code(), Some(2), "{field}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("`{field}`")),
            "{field}: {}",
            text(&o)
        );
        assert!(listing(&dir) == before, "{field}: part files changed");
    }
    // Restored, it resumes and completes.
    std::fs::write(&m, &text0).unwrap();
    ok(&run(&a, &dir, &["--resume"]));
    ok(&skidlab().args(["check", s(&dir)]).output().unwrap());
}

/// A copy of fixture directory `name` in `tmp`, with `check` and `summarize --format csv` of
/// it (both must succeed): (fixtures, the copy, check's output, summarize's output).
fn old_format(
    tmp: &Path,
    name: &str,
) -> (PathBuf, PathBuf, std::process::Output, std::process::Output) {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let dir = tmp.join(name);
    copy_dir(&fixtures.join(name), &dir);
    let c = ok(&skidlab().args(["check", s(&dir)]).output().unwrap()).clone();
    let sm = ok(&skidlab()
        .args(["summarize", s(&dir), "--format", "csv"])
        .output()
        .unwrap())
    .clone();
    (fixtures, dir, c, sm)
}

#[test]
fn schema_1_directories_stay_readable_and_are_not_resumed_by_a_newer_format() {
    let t = tempfile::tempdir().unwrap();
    let (fixtures, dir, c, sm) = old_format(t.path(), "schema1");
    assert!(text(&c).contains("schema 1"), "{}", text(&c));
    assert!(
        String::from_utf8_lossy(&sm.stdout).lines().count() >= 5,
        "{}",
        text(&sm)
    );
    // A schema-1 part whose run ids are not its chunk's is caught by content.
    let other = t.path().join("swapped1");
    copy_dir(&dir, &other);
    std::fs::copy(
        other.join("part-s0001of0001-c000000.parquet"),
        other.join("part-s0001of0001-c000001.parquet"),
    )
    .unwrap();
    let c = skidlab().args(["check", s(&other)]).output().unwrap();
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    assert!(text(&c).contains("c000001"), "{}", text(&c));
    // Resuming it with this version is refused with what to do.
    let o = resume_legacy(&fixtures, &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("schema 1") && text(&o).contains("another --out"),
        "{}",
        text(&o)
    );
}

/// A directory written by the previous format (schema 2, before rounds: made with skidlab at
/// 2fc3dc8 from `fixtures/legacy.toml`, one trace) is checked, summarised and replayed bit for
/// bit by this version (its rows are round 0), and never resumed by it.
#[test]
fn schema_2_directories_stay_readable_and_replayable() {
    let t = tempfile::tempdir().unwrap();
    let (fixtures, dir, c, sm) = old_format(t.path(), "schema2");
    assert!(text(&c).contains("complete"), "{}", text(&c));
    assert_eq!(
        String::from_utf8_lossy(&sm.stdout).lines().count(),
        5,
        "{}",
        text(&sm)
    );
    for id in 0..12 {
        let r = ok(&skidlab()
            .args(["replay", s(&dir), &id.to_string()])
            .output()
            .unwrap())
        .clone();
        assert!(
            text(&r).contains("all 59 columns equal the stored row"),
            "run {id}: {}",
            text(&r)
        );
    }
    let o = resume_legacy(&fixtures, &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("schema 2"), "{}", text(&o));
}

/// `run fixtures/legacy.toml --resume --out dir` (which this version must refuse).
fn resume_legacy(fixtures: &Path, dir: &Path) -> std::process::Output {
    skidlab()
        .args([
            "run",
            s(&fixtures.join("legacy.toml")),
            "--quiet",
            "--resume",
            "--out",
            s(dir),
        ])
        .output()
        .unwrap()
}

/// A slow one-thread sweep (for the concurrency tests).
fn slow(dir: &Path) -> PathBuf {
    let p = dir.join("slow.toml");
    std::fs::write(&p, "name = 'slow'\nseed = 5\nhorizon_s = 10.0\nreplicates = 200\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 2.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n").unwrap();
    p
}

/// `run --resume` of the slow sweep on one thread in 40-run chunks, started in the background.
fn spawn_slow(exp: &Path, dir: &Path, extra: &[&str]) -> std::process::Child {
    let mut args = vec![
        "run",
        s(exp),
        "--quiet",
        "--resume",
        "--threads",
        "1",
        "--chunk-runs",
        "40",
        "--out",
        s(dir),
    ];
    args.extend_from_slice(extra);
    spawn(&args)
}

fn wait_for(cond: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !cond() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_second_writer_of_a_shard_is_refused_naming_the_holder() {
    let t = tempfile::tempdir().unwrap();
    let exp = slow(t.path());
    let dir = t.path().join("out");
    let first = spawn_slow(&exp, &dir, &[]);
    wait_for(|| dir.join("_manifest-s0001of0001.json").exists());
    let second = skidlab()
        .args(["run", s(&exp), "--quiet", "--resume", "--out", s(&dir)])
        .output()
        .unwrap();
    let pid = first.id();
    let done = first.wait_with_output().unwrap();
    ok(&done);
    if text(&done).contains("already complete") {
        return; // a very fast machine finished before the second started
    }
    assert_eq!(second.status.code(), Some(2), "{}", text(&second));
    assert!(
        text(&second).contains(&format!("PID {pid} on host")),
        "{}",
        text(&second)
    );
    assert!(!text(&second).contains("No such file"), "{}", text(&second));
    let full = t.path().join("full");
    ok(&skidlab()
        .args([
            "run",
            s(&exp),
            "--quiet",
            "--chunk-runs",
            "40",
            "--out",
            s(&full),
        ])
        .output()
        .unwrap());
    assert!(rows(&dir) == rows(&full));
}

#[test]
fn two_shards_write_one_directory_at_once() {
    let t = tempfile::tempdir().unwrap();
    let exp = slow(t.path());
    let dir = t.path().join("shared");
    let spawn = |k: u64| spawn_slow(&exp, &dir, &["--shard", &format!("{k}/2")]);
    let (a, b) = (spawn(1), spawn(2));
    ok(&a.wait_with_output().unwrap());
    ok(&b.wait_with_output().unwrap());
    ok(&skidlab().args(["check", s(&dir)]).output().unwrap());
    let full = t.path().join("full");
    ok(&skidlab()
        .args(["run", s(&exp), "--quiet", "--out", s(&full)])
        .output()
        .unwrap());
    assert!(rows(&dir) == rows(&full));
}

/// A plan of 2^52 runs starts writing at once (start-up work follows the files present, not the
/// chunks planned), holds bounded memory, and stops on Ctrl-C with its first parts intact.
#[test]
fn a_huge_plan_starts_at_once_and_stops_on_ctrl_c() {
    let t = tempfile::tempdir().unwrap();
    let exp = t.path().join("huge.toml");
    std::fs::write(&exp, "name = 'huge'\nseed = 1\nhorizon_s = 0.05\nreplicates = 2251799813685248\n[metrics]\nt_skip_s = 0.0\n").unwrap();
    let dir = t.path().join("huge");
    let child = spawn(&[
        "run",
        s(&exp),
        "--quiet",
        "--threads",
        "1",
        "--chunk-runs",
        "64",
        "--out",
        s(&dir),
    ]);
    wait_for(|| {
        skidlab::store::dataset::part_files(&dir)
            .map(|v| !v.is_empty())
            .unwrap_or(false)
    });
    assert!(
        !skidlab::store::dataset::part_files(&dir)
            .unwrap()
            .is_empty(),
        "no part within 60 s"
    );
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    // check reports progress without allocating per planned run.
    let c = skidlab()
        .args(["check", "--fast", s(&dir)])
        .output()
        .unwrap();
    assert_eq!(c.status.code(), Some(3), "{}", text(&c));
    assert!(
        text(&c).contains("of 4503599627370496 runs missing"),
        "{}",
        text(&c)
    );
    // The manifest records the stop: not "running" with no writer.
    let m = std::fs::read_to_string(dir.join("_manifest-s0001of0001.json")).unwrap();
    assert!(m.contains(r#""status": "interrupted""#), "{m}");
    assert!(
        text(&c).contains("(interrupted)") && text(&c).contains("unfinished shards"),
        "{}",
        text(&c)
    );
}

/// A pandas-written (snappy) file posing as chunk 1 of a schema-1 directory: its run ids cannot
/// be read with the features skidlab builds, and `check` says it is not a skidlab part (the
/// reader's "Disabled feature" is in the error's cause chain, which the verdict must look
/// through; a regression the analysis check caught once).
#[test]
fn a_foreign_snappy_file_in_a_schema_1_directory_is_named_not_a_part() {
    let t = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let dir = t.path().join("schema1");
    copy_dir(&fixtures.join("schema1"), &dir);
    std::fs::copy(
        fixtures.join("foreign/pandas-snappy.parquet"),
        dir.join("part-s0001of0001-c000001.parquet"),
    )
    .unwrap();
    let o = skidlab().args(["check", s(&dir)]).output().unwrap();
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("c000001.parquet: not a skidlab part file: it uses a Parquet feature skidlab never writes (snap compression)"),
        "{out}"
    );
}

/// The same shard written at two chunk sizes holds its runs twice in parts
/// whose chunk indices differ. Duplicates are found by run, not chunk index: `summarize`,
/// `report` and `check` refuse the set (exit 2, naming the directories), and `--dedupe` keeps
/// the first directory's copy, with every cell's count as in the plain set.
#[test]
fn a_shard_written_at_two_chunk_sizes_is_not_counted_twice() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 5);
    let shard = |k: u64, chunk: &str, name: &str| {
        let out = t.path().join(name);
        let o = skidlab()
            .args([
                "run",
                s(&exp),
                "--quiet",
                "--chunk-runs",
                chunk,
                "--out",
                s(&out),
            ])
            .args(["--shard", &format!("{k}/3")])
            .output()
            .unwrap();
        ok(&o);
        out
    };
    let sh1 = shard(1, "7", "SH1");
    let sh1alt = shard(1, "5", "SH1alt");
    let sh2 = shard(2, "7", "SH2");
    let sh3 = shard(3, "7", "SH3");
    let set = [&sh1, &sh1alt, &sh2, &sh3].map(|p| s(p).to_string());
    for cmd in [
        vec!["summarize"],
        vec!["check"],
        vec!["report", "--out", s(&t.path().join("r.html"))],
    ] {
        let o = skidlab().args(&cmd).args(&set).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd:?}: {}", text(&o));
        let msg = text(&o);
        assert!(
            msg.contains("over-complete") && msg.contains("SH1alt") && msg.contains("--dedupe"),
            "{cmd:?}: {msg}"
        );
    }
    assert!(!t.path().join("r.html").exists());
    let plain = skidlab()
        .args(["summarize", "--format", "csv", s(&sh1), s(&sh2), s(&sh3)])
        .output()
        .unwrap();
    ok(&plain);
    let deduped = skidlab()
        .args(["summarize", "--format", "csv", "--dedupe"])
        .args(&set)
        .output()
        .unwrap();
    ok(&deduped);
    assert_eq!(
        plain.stdout, deduped.stdout,
        "one copy of each run, the same cells"
    );
    assert!(String::from_utf8_lossy(&deduped.stderr).contains("--dedupe: left out"));
    let o = skidlab()
        .args(["check", "--dedupe", "--format", "json"])
        .args(&set)
        .output()
        .unwrap();
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["complete"], true);
    assert_eq!(v["verified_runs"], 64);
    assert_eq!(v["deduplicated"], true);
    assert!(!v["overlapping_parts"].as_array().unwrap().is_empty());
    // Named the other way round, SH1alt's copy is kept: still every run once.
    let o = skidlab()
        .args([
            "check",
            "--dedupe",
            "--format",
            "json",
            s(&sh1alt),
            s(&sh1),
            s(&sh2),
            s(&sh3),
        ])
        .output()
        .unwrap();
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["verified_runs"], 64);
}

/// An EIO on the fsync of `runs/` after a part's rename, or of the sweep
/// directory after the manifest's, is an error naming the directory (it was ignored), and
/// `--resume` then finishes with the rows of an uninterrupted run.
#[test]
fn a_failed_directory_fsync_is_an_error_and_resumable() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 5);
    let clean = t.path().join("clean");
    ok(&run(&exp, &clean, &[]));
    for (name, pattern) in [("r", "/r/runs$"), ("m", "/m$")] {
        let out = t.path().join(name);
        let o = skidlab()
            .args([
                "run",
                s(&exp),
                "--quiet",
                "--chunk-runs",
                "16",
                "--out",
                s(&out),
            ])
            .env("LD_PRELOAD", common::fault_shim())
            .env("SKIDLAB_FAIL_FSYNC", pattern)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{pattern}: {}", text(&o));
        let dir = pattern.trim_end_matches('$').trim_start_matches('/');
        assert!(
            text(&o).contains("syncing directory") && text(&o).contains(dir),
            "{pattern}: {}",
            text(&o)
        );
        ok(&run(&exp, &out, &["--resume"]));
        assert!(rows(&out) == rows(&clean), "{pattern}: resumed rows differ");
    }
}

///, 5, 6 and 8: user-named outputs. A full disk while writing
/// `summarize --out` leaves the old summary whole and no temporary behind; `report --out`
/// through a symlink keeps the link, into a FIFO writes through it, `-` is stdout; a path in a
/// sweep's own `runs/` is refused (exit 2); a full stdout is an error (exit 1), not a panic.
#[test]
fn user_named_outputs_are_atomic_write_through_and_never_inside_a_sweep() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 5);
    let a = t.path().join("A");
    ok(&run(&exp, &a, &[]));
    let outs = t.path().join("outs");
    std::fs::create_dir(&outs).unwrap();
    let summary = outs.join("summary.txt");
    std::fs::write(&summary, "the old summary\n").unwrap();
    let o = skidlab()
        .args(["summarize", s(&a), "--out", s(&summary)])
        .env("LD_PRELOAD", common::fault_shim())
        .env("SKIDLAB_FAIL_WRITE", "summary.txt")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(&summary).unwrap(),
        "the old summary\n"
    );
    let left: Vec<_> = std::fs::read_dir(&outs)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "temporaries left: {left:?}");
    // Through a symlink: the link stays, its target gets the report.
    let target = outs.join("target.html");
    std::fs::write(&target, "old").unwrap();
    let link = outs.join("link.html");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    ok(&skidlab()
        .args(["report", s(&a), "--out", s(&link)])
        .output()
        .unwrap());
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(&target)
        .unwrap()
        .starts_with("<!DOCTYPE html>"));
    // Into a FIFO: written through, the FIFO stays a FIFO.
    let fifo = outs.join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    ok(&skidlab()
        .args(["report", s(&a), "--out", s(&fifo)])
        .output()
        .unwrap());
    assert!(reader.join().unwrap().starts_with("<!DOCTYPE html>"));
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    // `-` is standard output.
    let o = skidlab()
        .args(["report", s(&a), "--out", "-"])
        .output()
        .unwrap();
    ok(&o);
    assert!(o.stdout.starts_with(b"<!DOCTYPE html>"));
    // Inside the sweep's own files: refused, nothing written.
    let inside = a.join("runs").join("x.csv");
    for args in [
        vec!["summarize", s(&a), "--out", s(&inside)],
        vec!["report", s(&a), "--out", s(&inside)],
        vec!["simulate", "--trace", s(&inside)],
    ] {
        let o = skidlab().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("inside the sweep directory"),
            "{}",
            text(&o)
        );
        assert!(!inside.exists());
    }
    let o = skidlab()
        .args([
            "summarize",
            s(&a),
            "--out",
            s(&a.join("_manifest-s0001of0001.json")),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // A full standard output.
    for args in [
        vec!["summarize", s(&a)],
        vec!["check", s(&a)],
        vec!["plan"],
        vec!["completions", "bash"],
        // clap prints these itself, and its own exit ignored a failed write (R6).
        vec!["--help"],
        vec!["--version"],
        vec!["run", "--help"],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = skidlab().args(&args).stdout(full).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("writing to standard output"),
            "{args:?}: {}",
            text(&o)
        );
        assert!(!text(&o).contains("panicked"), "{args:?}: {}", text(&o));
    }
}

/// a FIFO named like a part, a ledger or a manifest never hangs `check`,
/// `summarize` or `--resume`: a FIFO part is a bad part (moved aside by `--resume`, its runs
/// redone), a FIFO ledger or manifest an error naming it.
#[test]
fn fifos_named_like_sweep_files_never_hang() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 5);
    let a = t.path().join("A");
    ok(&run(&exp, &a, &[]));
    let clean = rows(&a);
    let mkfifo = |p: &Path| assert!(Command::new("mkfifo").arg(p).status().unwrap().success());
    // Within 20 s, or it hangs.
    let within = |args: &[&str]| {
        let mut c = spawn(args);
        let t0 = Instant::now();
        while c.try_wait().unwrap().is_none() {
            if t0.elapsed() > Duration::from_secs(20) {
                let _ = c.kill();
                panic!("{args:?} hangs");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        c.wait_with_output().unwrap()
    };
    let part = part(&a, 1);
    std::fs::remove_file(&part).unwrap();
    mkfifo(&part);
    for cmd in [
        vec!["check", s(&a)],
        vec!["check", "--fast", s(&a)],
        vec!["summarize", s(&a)],
    ] {
        let o = within(&cmd);
        assert_eq!(o.status.code(), Some(1), "{cmd:?}: {}", text(&o));
        assert!(
            text(&o).contains("not a regular file (a FIFO)"),
            "{cmd:?}: {}",
            text(&o)
        );
    }
    let o = within(&[
        "run",
        s(&exp),
        "--quiet",
        "--chunk-runs",
        "16",
        "--out",
        s(&a),
        "--resume",
    ]);
    ok(&o);
    assert!(rows(&a) == clean, "resumed rows differ");
    // A FIFO ledger or manifest: an error that names it, at once.
    let ledger = a.join("_checksums-s0001of0001.jsonl");
    std::fs::rename(&ledger, t.path().join("ledger")).unwrap();
    mkfifo(&ledger);
    let o = within(&["check", s(&a)]);
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("_checksums-s0001of0001.jsonl"),
        "{}",
        text(&o)
    );
    std::fs::remove_file(&ledger).unwrap();
    mkfifo(&a.join("_manifest-s0002of0002.json"));
    let o = within(&["check", s(&a)]);
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("_manifest-s0002of0002.json"),
        "{}",
        text(&o)
    );
    // A FIFO in place of a lock (the directory's or the shard's): `run` used to block opening
    // it, deaf to SIGTERM; now it is refused at once, naming it.
    std::fs::remove_file(a.join("_manifest-s0002of0002.json")).unwrap();
    std::fs::rename(t.path().join("ledger"), &ledger).unwrap();
    for lock in [".lock", ".lock-s0001of0001"] {
        let p = a.join(lock);
        let _ = std::fs::remove_file(&p);
        mkfifo(&p);
        for extra in [&["--resume"][..], &[][..]] {
            let mut args = vec![
                "run",
                s(&exp),
                "--quiet",
                "--chunk-runs",
                "16",
                "--out",
                s(&a),
            ];
            args.extend(extra);
            let o = within(&args);
            assert_ne!(o.status.code(), Some(0), "{lock}: {}", text(&o));
            assert!(
                text(&o).contains(lock) && text(&o).contains("not a regular file"),
                "{}",
                text(&o)
            );
        }
        std::fs::remove_file(&p).unwrap();
    }
    assert!(rows(&a) == clean, "rows changed");
}

/// a figure axis with more distinct values than the figure can show (a run
/// id, a seed) is refused at once with the flag, the column and what to do, before anything is
/// drawn; a grid axis is accepted.
#[test]
fn high_cardinality_figure_axes_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 5);
    let a = t.path().join("A");
    ok(&run(&exp, &a, &[]));
    let plots = t.path().join("plots");
    for (flag, value) in [("--heatmap", "seed,run_id"), ("--rms-vs", "wall_time_s")] {
        let o = skidlab()
            .args(["summarize", s(&a), "--plots", s(&plots), flag, value])
            .output()
            .unwrap();
        if flag == "--rms-vs" {
            // 64 distinct wall times are fewer than the 200 a line shows: accepted.
            ok(&o);
            continue;
        }
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains("--heatmap: `run_id` has more than 60 distinct values"),
            "{}",
            text(&o)
        );
    }
    ok(&skidlab()
        .args([
            "summarize",
            s(&a),
            "--plots",
            s(&plots),
            "--heatmap",
            "delay_s,controller",
        ])
        .output()
        .unwrap());
}

/// (part): shards of one experiment split two ways are a usage error (exit
/// 2) that says so, not "different experiments".
#[test]
fn mixed_shard_counts_say_what_differs() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 5);
    let (x, y) = (t.path().join("x"), t.path().join("y"));
    ok(&run(&exp, &x, &["--shard", "1/2"]));
    ok(&run(&exp, &y, &["--shard", "2/3"]));
    for cmd in ["check", "summarize"] {
        let o = skidlab().args([cmd, s(&x), s(&y)]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", text(&o));
        let msg = text(&o);
        assert!(
            msg.contains("one experiment split into different shard counts")
                && msg.contains("(2 shards)")
                && msg.contains("(3 shards)"),
            "{msg}"
        );
        assert!(!msg.contains("different experiments"), "{msg}");
    }
}

/// A part's footer metadata.
fn footer(path: &Path) -> Vec<(String, Option<String>)> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let r = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    r.metadata()
        .file_metadata()
        .key_value_metadata()
        .cloned()
        .unwrap_or_default()
        .into_iter()
        .map(|kv| (kv.key, kv.value))
        .collect()
}

/// The experiment text is copied into a part only when short: a file with a long comment is
/// kept once, in the manifest, and the parts say so. Both sweeps check and
/// replay.
#[test]
fn a_long_experiment_text_is_kept_once_not_in_every_part() {
    let t = tempfile::tempdir().unwrap();
    let body = "name = 'long'\nseed = 3\nhorizon_s = 2.0\nreplicates = 2\n[metrics]\nt_skip_s = 1.0\n[axes]\nnoise_scale = [0.0, 1.0]\n";
    let comment: String = (0..3000)
        .map(|i| format!("# line {i} of a long note\n"))
        .collect();
    for (name, toml, inline) in [
        ("short", body.to_string(), true),
        ("long", format!("{comment}{body}"), false),
    ] {
        let f = t.path().join(format!("{name}.toml"));
        std::fs::write(&f, &toml).unwrap();
        let out = t.path().join(name);
        let o = sk(&[
            "run",
            f.to_str().unwrap(),
            "--quiet",
            "--chunk-runs",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let parts = skidlab::store::dataset::part_files(&out).unwrap();
        assert_eq!(parts.len(), 4);
        for p in &parts {
            let kv = footer(p);
            let get = |k: &str| {
                kv.iter()
                    .find(|(key, _)| key == k)
                    .and_then(|(_, v)| v.clone())
            };
            assert_eq!(get("skidlab.experiment_toml").is_some(), inline, "{name}");
            assert_eq!(
                get("skidlab.experiment_toml_omitted").is_some(),
                !inline,
                "{name}"
            );
            if !inline {
                assert!(get("skidlab.experiment_toml_omitted")
                    .unwrap()
                    .contains("manifest"));
            }
            // Never more than the cap plus the identity's few hundred bytes.
            assert!(std::fs::metadata(p).unwrap().len() < 80_000, "{name}");
        }
        let m = std::fs::read_to_string(out.join("_manifest-s0001of0001.json")).unwrap();
        assert!(m.contains("a long note") != inline);
        let o = sk(&["check", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        let o = sk(&["replay", out.to_str().unwrap(), "3"]);
        assert!(o.status.success(), "{}", text(&o));
    }
}

fn sk(args: &[&str]) -> Output {
    skidlab().args(args).output().unwrap()
}

/// The manifest writes the master seed as a string (a JSON reader outside Rust loses integers
/// above 2⁵³: 2⁶³ + 5 reads back as 2⁶³), and a manifest that wrote it as a number, as before
/// 0.3.0, still checks and resumes.
#[test]
fn the_master_seed_is_a_string_in_the_manifest_and_a_number_still_reads() {
    let t = tempfile::tempdir().unwrap();
    let seed = (1u64 << 63) + 5;
    let f = experiment(t.path(), "big", seed);
    let out = t.path().join("out");
    ok(&run(&f, &out, &[]));
    let m = out.join("_manifest-s0001of0001.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    assert_eq!(v["master_seed"], serde_json::json!(seed.to_string()));
    // An older manifest's number (serde_json keeps a u64 exact).
    v["master_seed"] = serde_json::json!(seed);
    std::fs::write(&m, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    ok(&skidlab().args(["check", s(&out)]).output().unwrap());
    ok(&run(&f, &out, &["--resume"]));
}

/// A deleted ledger: each part still records its own rows' checksum, so
/// `check` and `summarize` verify every part by it, and `--resume` keeps them all and writes
/// their checksums into a new ledger; a part whose bytes were flipped as well is still found
/// (in its data, its page headers or its footer) and redone. A part that records no checksum
/// of its own (older builds) is named, with the missing ledger as the reason.
#[test]
fn a_deleted_ledger_keeps_the_parts_that_verify_by_their_own_checksum() {
    let t = tempfile::tempdir().unwrap();
    let a = experiment(t.path(), "a", 1);
    let pristine = t.path().join("pristine");
    ok(&run(&a, &pristine, &[]));
    let ledger = "_checksums-s0001of0001.jsonl";
    let dir = t.path().join("no-ledger");
    copy_dir(&pristine, &dir);
    std::fs::remove_file(dir.join(ledger)).unwrap();
    ok(&skidlab().args(["check", s(&dir)]).output().unwrap());
    ok(&skidlab().args(["summarize", s(&dir)]).output().unwrap());
    let r = ok(&run(&a, &dir, &["--resume"])).clone();
    assert!(!text(&r).contains("moved to"), "{}", text(&r));
    assert!(!dir.join("_corrupt").exists());
    let relisted = std::fs::read_to_string(dir.join(ledger)).unwrap();
    assert_eq!(
        relisted,
        std::fs::read_to_string(pristine.join(ledger)).unwrap(),
        "the new ledger lists every part as the writer did"
    );
    assert!(rows(&dir) == rows(&pristine));

    // Ledger gone and a byte flipped: found wherever it is.
    for (label, at) in offsets(&part(&pristine, 1)) {
        let dir = t
            .path()
            .join(format!("no-ledger-{}", label.replace(' ', "_")));
        copy_dir(&pristine, &dir);
        std::fs::remove_file(dir.join(ledger)).unwrap();
        let p = part(&dir, 1);
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[at as usize] ^= 0x5a;
        std::fs::write(&p, bytes).unwrap();
        assert_detected_and_repaired(&a, &dir, &p, &pristine, &format!("no ledger, {label}"));
    }

    // Ledger gone and the statistics changed while every value and key stays (what a lying
    // min/max would do to a reader that prunes by them): found by re-encoding.
    let dir = t.path().join("no-ledger-statistics");
    copy_dir(&pristine, &dir);
    std::fs::remove_file(dir.join(ledger)).unwrap();
    let p = part(&dir, 2);
    let mut bytes = std::fs::read(&p).unwrap();
    let n = bytes.len();
    let footer_len = u32::from_le_bytes(bytes[n - 8..n - 4].try_into().unwrap()) as usize;
    let footer = n - 8 - footer_len..n - 8;
    // Chunk 2 holds delay 0.01 only: its statistics say min = max = 0.01; make them say 0.02.
    let (was, lie) = (0.01f64.to_le_bytes(), 0.02f64.to_le_bytes());
    let mut lies = 0;
    for i in footer.start..footer.end - 8 {
        if bytes[i..i + 8] == was {
            bytes[i..i + 8].copy_from_slice(&lie);
            lies += 1;
        }
    }
    assert!(lies >= 2, "{lies} statistics of delay_s found");
    std::fs::write(&p, bytes).unwrap();
    assert!(rows(&dir) == rows(&pristine), "the values are untouched");
    let c = skidlab().args(["check", s(&dir)]).output().unwrap();
    assert!(
        text(&c).contains("differ from what its own rows and metadata encode to"),
        "{}",
        text(&c)
    );
    assert_detected_and_repaired(&a, &dir, &p, &pristine, "no ledger, statistics");

    // A part without its own checksum (as older builds wrote them) cannot be checked.
    let dir = t.path().join("no-ledger-old-part");
    copy_dir(&pristine, &dir);
    std::fs::remove_file(dir.join(ledger)).unwrap();
    strip_own_checksum(&part(&dir, 0));
    let c = skidlab().args(["check", s(&dir)]).output().unwrap();
    assert!(
        text(&c).contains("checksum ledger _checksums-s0001of0001.jsonl is missing"),
        "{}",
        text(&c)
    );
    assert!(!text(&c).contains("did not write it"), "{}", text(&c));
    assert_detected_and_repaired(&a, &dir, &part(&dir, 0), &pristine, "old part, no ledger");
}

/// Rewrite part `p` with the same rows and metadata but without `skidlab.rows_sha256`.
fn strip_own_checksum(p: &Path) {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ArrowWriter;
    use parquet::file::properties::WriterProperties;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).unwrap()).unwrap();
    // The writer adds the Arrow schema again itself.
    let kvs: Vec<_> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .filter(|kv| kv.key != "skidlab.rows_sha256" && kv.key != "ARROW:schema")
        .cloned()
        .collect();
    let schema = builder.schema().clone();
    let batches: Vec<_> = builder.build().unwrap().map(|b| b.unwrap()).collect();
    let props = WriterProperties::builder()
        .set_key_value_metadata(Some(kvs))
        .build();
    let mut w =
        ArrowWriter::try_new(std::fs::File::create(p).unwrap(), schema, Some(props)).unwrap();
    for b in &batches {
        w.write(b).unwrap();
    }
    w.close().unwrap();
}

/// An edited `chunk_runs` in a manifest: the parts record the chunk size
/// they were written with and all agree, so they are verified by it, named in a note, kept by
/// `--resume` (which writes the parts' value back), never quarantined.
#[test]
fn an_edited_chunk_size_keeps_the_parts_written_at_the_real_one() {
    let t = tempfile::tempdir().unwrap();
    let a = experiment(t.path(), "a", 1);
    let pristine = t.path().join("pristine");
    ok(&run(&a, &pristine, &[]));
    let manifest = "_manifest-s0001of0001.json";
    let original = std::fs::read_to_string(pristine.join(manifest)).unwrap();
    assert!(original.contains("\"chunk_runs\": 16"), "{original}");
    for edited in ["10", "0", "64"] {
        let dir = t.path().join(format!("edited-{edited}"));
        copy_dir(&pristine, &dir);
        std::fs::write(
            dir.join(manifest),
            original.replace("\"chunk_runs\": 16", &format!("\"chunk_runs\": {edited}")),
        )
        .unwrap();
        let c = ok(&skidlab().args(["check", s(&dir)]).output().unwrap()).clone();
        assert!(text(&c).contains("complete: every run id"), "{}", text(&c));
        let note = format!("it says chunk_runs = {edited}, but every part of shard 1/1 was written with 16 runs per part");
        assert!(text(&c).contains(&note), "{edited}: {}", text(&c));
        let summary = ok(&skidlab().args(["summarize", s(&dir)]).output().unwrap()).clone();
        assert!(text(&summary).contains(&note), "{}", text(&summary));
        let r = ok(&run(&a, &dir, &["--resume"])).clone();
        assert!(text(&r).contains(&note), "{}", text(&r));
        assert!(!text(&r).contains("moved to"), "{}", text(&r));
        assert!(
            !dir.join("_corrupt").exists(),
            "{edited}: nothing quarantined"
        );
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(manifest)).unwrap()).unwrap();
        assert_eq!(
            written["chunk_runs"], 16,
            "{edited}: the parts' value written back"
        );
        assert!(rows(&dir) == rows(&pristine));
        for chunk in 0..2 {
            assert_eq!(
                std::fs::read(part(&dir, chunk)).unwrap(),
                std::fs::read(part(&pristine, chunk)).unwrap(),
                "{edited}: part {chunk} kept as it was"
            );
        }
        let again = ok(&skidlab().args(["check", s(&dir)]).output().unwrap()).clone();
        assert!(!text(&again).contains("was edited"), "{}", text(&again));
    }

    // Parts that disagree among themselves are not a repair: one written at 16, one at 8.
    let mixed = t.path().join("mixed");
    copy_dir(&pristine, &mixed);
    let eight = t.path().join("eight");
    ok(&skidlab()
        .args([
            "run",
            s(&a),
            "--quiet",
            "--chunk-runs",
            "8",
            "--out",
            s(&eight),
        ])
        .output()
        .unwrap());
    std::fs::copy(part(&eight, 3), part(&mixed, 3)).unwrap();
    std::fs::write(
        mixed.join(manifest),
        original.replace("\"chunk_runs\": 16", "\"chunk_runs\": 10"),
    )
    .unwrap();
    let c = skidlab().args(["check", s(&mixed)]).output().unwrap();
    assert_eq!(c.status.code(), Some(1), "{}", text(&c));
    assert!(!text(&c).contains("was edited"), "{}", text(&c));
    assert!(text(&c).contains("identity differs"), "{}", text(&c));
}

/// A manifest whose status was edited to a word skidlab never writes is refused, naming the
/// file and the allowed words, by `check` and by `--resume`; it used to be read as unfinished.
#[test]
fn a_manifest_status_skidlab_never_writes_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let exp = experiment(t.path(), "a", 1);
    let dir = t.path().join("d");
    ok(&run(&exp, &dir, &[]));
    let manifest = dir.join("_manifest-s0001of0001.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    assert!(text.contains("\"status\": \"complete\""));
    std::fs::write(
        &manifest,
        text.replace("\"status\": \"complete\"", "\"status\": \"bogus\""),
    )
    .unwrap();
    for o in [
        skidlab().args(["check", s(&dir)]).output().unwrap(),
        run(&exp, &dir, &["--resume"]),
    ] {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("_manifest-s0001of0001.json")
                && err.contains("unknown variant `bogus`")
                && err.contains("`running`, `interrupted`, `complete`"),
            "{err}"
        );
    }
}
