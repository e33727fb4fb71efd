//! Search directories (`[rare_event]`, `[worst_case]`) share the sweeps' ownership model: a run
//! never writes into a directory that holds another run's state or parts, whatever kind either
//! is, and a directory whose state file is gone is not taken for empty.

use crate::common::{skidlab, text};
use skidlab::store::dataset::{read_rows, Cell};
use std::path::{Path, PathBuf};

const RARE_A: &str = "name = 'ra'\nseed = 4\nhorizon_s = 4.0\ncontrollers = ['lyapunov']\n[loop]\nhold_s = 0.01\ndelay_s = 0.03\n[metrics]\nt_skip_s = 1.0\n[axes]\nnoise_scale = [2.5]\nmass_error = { uniform = [-0.2, 0.2] }\n[rare_event]\nsamples_per_level = 40\nmax_levels = 2\n";
const WORST_A: &str = "name = 'wa'\nseed = 3\nhorizon_s = 4.0\ncontrollers = ['lyapunov']\n[metrics]\nt_skip_s = 1.0\n[axes]\nmass_error = { uniform = [-0.3, 0.3] }\n[worst_case]\nbudget_runs = 12\n";
const PLAIN: &str =
    "name = 'pa'\nseed = 1\nhorizon_s = 3.0\nreplicates = 4\n[metrics]\nt_skip_s = 1.0\n";

fn file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(f: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    skidlab()
        .arg("run")
        .arg(f)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .args(extra)
        .output()
        .unwrap()
}

/// Every file under `dir` (locks aside) with a hash of its bytes, sorted.
fn snapshot(dir: &Path) -> Vec<(PathBuf, u64)> {
    use std::hash::{Hash, Hasher};
    let digest = |b: Vec<u8>| {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        b.hash(&mut h);
        h.finish()
    };
    let mut v = vec![];
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else if !p.file_name().unwrap().to_string_lossy().contains(".lock") {
                v.push((p.clone(), digest(std::fs::read(&p).unwrap())));
            }
        }
    }
    v.sort();
    v
}

fn refused(o: &std::process::Output, expect: &[&str]) {
    let err = text(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in: {err}");
    }
}

/// A search's directory without its state file holds another experiment's parts: a second
/// search is refused and the parts stay byte for byte (they were overwritten in place).
#[test]
fn a_search_never_overwrites_parts_it_cannot_account_for() {
    let t = tempfile::tempdir().unwrap();
    for (name, a, state) in [
        ("r", RARE_A, "_rare_event.json"),
        ("w", WORST_A, "_worst_case.json"),
    ] {
        let fa = file(t.path(), &format!("{name}a.toml"), a);
        let fb = file(
            t.path(),
            &format!("{name}b.toml"),
            &a.replacen("seed = ", "seed = 1", 1),
        );
        let d = t.path().join(name);
        assert!(run(&fa, &d, &[]).status.success());
        std::fs::remove_file(d.join(state)).unwrap();
        let before = snapshot(&d);
        for extra in [&[][..], &["--resume"][..]] {
            refused(
                &run(&fb, &d, extra),
                &[
                    "are not this experiment's",
                    "runs",
                    state,
                    "choose another --out",
                ],
            );
            assert_eq!(snapshot(&d), before, "{name} {extra:?}: files changed");
        }
        // The same experiment again (a run stopped before its first state write) takes its
        // own parts back: it rewrites them bit for bit.
        let fresh = t.path().join(format!("{name}-fresh"));
        assert!(run(&fa, &fresh, &[]).status.success());
        assert!(
            run(&fa, &d, &[]).status.success(),
            "{}",
            text(&run(&fa, &d, &[]))
        );
        // Rows as written, bit for bit but for the wall time.
        let rows = |dir: &Path| {
            let (names, mut rows) = read_rows(&[dir.to_path_buf()]).unwrap();
            let w = names.iter().position(|n| n == "wall_time_s").unwrap();
            rows.iter_mut().for_each(|r| r[w] = Cell::Null);
            rows
        };
        assert!(rows(&d) == rows(&fresh), "{name}: the rerun's rows differ");
    }
}

/// No kind of run writes into a directory another kind owns: search into a sweep, a sweep into
/// a search, a search into the other kind of search.
#[test]
fn no_run_writes_into_another_kinds_directory() {
    let t = tempfile::tempdir().unwrap();
    let (r, w, p) = (
        file(t.path(), "r.toml", RARE_A),
        file(t.path(), "w.toml", WORST_A),
        file(t.path(), "p.toml", PLAIN),
    );
    let (dr, dw, dp) = (
        t.path().join("dr"),
        t.path().join("dw"),
        t.path().join("dp"),
    );
    for (f, d) in [(&r, &dr), (&w, &dw), (&p, &dp)] {
        let o = run(f, d, &[]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let cases: [(&PathBuf, &PathBuf, &str); 6] = [
        (&r, &dp, "a sweep (_manifest-*.json)"),
        (&w, &dp, "a sweep (_manifest-*.json)"),
        (&p, &dr, "a [rare_event] run (_rare_event.json)"),
        (&p, &dw, "a [worst_case] run (_worst_case.json)"),
        (&w, &dr, "a [rare_event] run (_rare_event.json)"),
        (&r, &dw, "a [worst_case] run (_worst_case.json)"),
    ];
    for (f, d, what) in cases {
        let before = snapshot(d);
        refused(&run(f, d, &[]), &[what, "choose another --out"]);
        assert_eq!(
            snapshot(d),
            before,
            "{} into {}: files changed",
            f.display(),
            d.display()
        );
    }
    // The owners still read as complete.
    for d in [&dr, &dw, &dp] {
        let o = skidlab().arg("check").arg(d).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
}

/// Numbers printed of a search come from verified files: an edited result, a flipped byte, a
/// missing part are refused by `summarize`, `report` and `check` (they used to print the edited
/// p̂, or "no failure found", and say "complete"); a stray copy of a part or a note in `runs/`
/// is named by `check` (a reader of `runs/` would read it).
#[test]
fn search_results_are_printed_only_from_verified_files() {
    let t = tempfile::tempdir().unwrap();
    let (r, w) = (
        file(t.path(), "r.toml", RARE_A),
        file(t.path(), "w.toml", WORST_A),
    );
    let (dr, dw) = (t.path().join("dr"), t.path().join("dw"));
    for (f, d) in [(&r, &dr), (&w, &dw)] {
        assert!(run(f, d, &[]).status.success());
    }
    let copy = |d: &Path, name: &str| {
        let to = t.path().join(name);
        let _ = std::fs::remove_dir_all(&to);
        std::fs::create_dir_all(to.join("runs")).unwrap();
        for e in std::fs::read_dir(d)
            .unwrap()
            .chain(std::fs::read_dir(d.join("runs")).unwrap())
        {
            let p = e.unwrap().path();
            if p.is_file() {
                let rel = p.strip_prefix(d).unwrap();
                std::fs::copy(&p, to.join(rel)).unwrap();
            }
        }
        to
    };
    let refused_everywhere = |d: &Path, why: &str| {
        for args in [
            vec!["summarize"],
            vec!["summarize", "--format", "json"],
            vec!["check"],
        ] {
            let o = skidlab().args(&args).arg(d).output().unwrap();
            assert!(!o.status.success(), "{args:?} {why}: {}", text(&o));
            assert_ne!(o.status.code(), Some(3), "{args:?} {why}: {}", text(&o));
        }
        let o = skidlab()
            .arg("report")
            .arg(d)
            .arg("--out")
            .arg(t.path().join("r.html"))
            .output()
            .unwrap();
        assert!(!o.status.success(), "report {why}: {}", text(&o));
    };
    // An edited estimate, an edited worst margin.
    let edit = |d: &Path, state: &str, from: &str, to: &str| {
        let p = d.join(state);
        let s = std::fs::read_to_string(&p).unwrap();
        assert!(s.contains(from), "{from} in {state}");
        std::fs::write(&p, s.replacen(from, to, 1)).unwrap();
    };
    let e = copy(&dr, "edited-p");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e.join("_rare_event.json")).unwrap())
            .unwrap();
    let p = v["cells"][0]["result"]["probability"].to_string();
    edit(
        &e,
        "_rare_event.json",
        &format!("\"probability\": {p}"),
        "\"probability\": 0.9",
    );
    refused_everywhere(&e, "edited probability");
    let o = skidlab().arg("summarize").arg(&e).output().unwrap();
    assert!(
        text(&o).contains("_rare_event.json") && text(&o).contains("recorded result is not what"),
        "{}",
        text(&o)
    );
    let e = copy(&dw, "edited-g");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e.join("_worst_case.json")).unwrap())
            .unwrap();
    let g = v["cells"][0]["result"]["best_g"].to_string();
    edit(
        &e,
        "_worst_case.json",
        &format!("\"best_g\": {g}"),
        "\"best_g\": 0.5",
    );
    refused_everywhere(&e, "edited best_g");
    // A flipped byte in a part, and a deleted part.
    let e = copy(&dr, "flipped");
    let part = e.join("runs/part-ss-b000001.parquet");
    let mut b = std::fs::read(&part).unwrap();
    let k = b.len() / 2;
    b[k] ^= 0x40;
    std::fs::write(&part, b).unwrap();
    refused_everywhere(&e, "flipped byte");
    let e = copy(&dr, "deleted");
    std::fs::remove_file(e.join("runs/part-ss-b000001.parquet")).unwrap();
    refused_everywhere(&e, "deleted part");
    // Strays: named by check (exit 1), warned of by summarize.
    for (name, stray) in [
        ("copied", "part-ss-b000070.parquet"),
        ("notes", "notes.txt"),
    ] {
        let e = copy(&dr, name);
        std::fs::copy(
            e.join("runs/part-ss-b000001.parquet"),
            e.join("runs").join(stray),
        )
        .unwrap();
        let o = skidlab().arg("check").arg(&e).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        assert!(
            text(&o).contains(stray) && text(&o).contains("not a part the state file lists"),
            "{}",
            text(&o)
        );
        let o = skidlab().arg("summarize").arg(&e).output().unwrap();
        assert!(
            o.status.success()
                && text(&o).contains(&format!(
                    "warning: {}",
                    e.join("runs").join(stray).display()
                )),
            "{}",
            text(&o)
        );
    }
    // The originals still pass.
    for d in [&dr, &dw] {
        let o = skidlab().arg("check").arg(d).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
}

/// `--resume` repairs what verification finds: a damaged part is moved into `_corrupt/` with
/// every later one and their steps redone, an edited result is rewritten from the parts, and
/// the directory then equals an untouched run row for row.
#[test]
fn resume_redoes_damaged_steps_and_rewrites_edited_results() {
    let t = tempfile::tempdir().unwrap();
    let r = file(t.path(), "r.toml", RARE_A);
    let pristine = t.path().join("pristine");
    assert!(run(&r, &pristine, &[]).status.success());
    let rows = |dir: &Path| {
        let (names, mut rows) = read_rows(&[dir.join("runs")]).unwrap();
        let w = names.iter().position(|n| n == "wall_time_s").unwrap();
        rows.iter_mut().for_each(|r| r[w] = Cell::Null);
        rows
    };
    // A flipped byte in step 2's part.
    let d = t.path().join("flipped");
    assert!(run(&r, &d, &[]).status.success());
    let part = d.join("runs/part-ss-b000002.parquet");
    let mut b = std::fs::read(&part).unwrap();
    let k = b.len() / 3;
    b[k] ^= 0x10;
    std::fs::write(&part, b).unwrap();
    let o = run(&r, &d, &["--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("part-ss-b000002.parquet failed verification"),
        "{}",
        text(&o)
    );
    assert!(d.join("_corrupt").read_dir().unwrap().count() >= 1);
    assert!(rows(&d) == rows(&pristine), "redone rows differ");
    let o = skidlab().arg("check").arg(&d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // An edited result.
    let d = t.path().join("edited");
    assert!(run(&r, &d, &[]).status.success());
    let p = d.join("_rare_event.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    v["cells"][0]["result"]["probability"] = serde_json::json!(0.9);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let o = skidlab().arg("summarize").arg(&d).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("rewrites the results from them"),
        "{}",
        text(&o)
    );
    assert!(run(&r, &d, &["--resume"]).status.success());
    let a = skidlab()
        .args(["summarize", "--format", "json"])
        .arg(&d)
        .output()
        .unwrap();
    let b = skidlab()
        .args(["summarize", "--format", "json"])
        .arg(&pristine)
        .output()
        .unwrap();
    let cells = |o: &std::process::Output| {
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["cells"].clone()
    };
    assert_eq!(cells(&a), cells(&b));
}

/// Search shards named twice (`S1 S1 S2`, or `S1 ./S1`) are read once, as a sweep's are; the
/// set used to be refused as holding shard 1 twice.
#[test]
fn a_search_shard_named_twice_is_read_once() {
    let t = tempfile::tempdir().unwrap();
    let f = file(
        t.path(),
        "w.toml",
        &WORST_A.replace(
            "controllers = ['lyapunov']",
            "controllers = ['lyapunov', 'dfl']",
        ),
    );
    let (s1, s2) = (t.path().join("s1"), t.path().join("s2"));
    assert!(run(&f, &s1, &["--shard", "1/2"]).status.success());
    assert!(run(&f, &s2, &["--shard", "2/2"]).status.success());
    let dotted = t.path().join(".").join("s1");
    let summary = |dirs: &[&Path]| {
        let o = skidlab()
            .arg("summarize")
            .args(dirs)
            .args(["--format", "json"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["cells"].clone()
    };
    assert_eq!(summary(&[&s1, &s1, &s2]), summary(&[&s1, &s2]));
    assert_eq!(summary(&[&s1, &dotted, &s2]), summary(&[&s1, &s2]));
    // A copy of a shard is refused, and with --dedupe the first named is kept, said (E26: it
    // was refused even with --dedupe).
    let copy = t.path().join("s1copy");
    assert!(std::process::Command::new("cp")
        .arg("-a")
        .arg(&s1)
        .arg(&copy)
        .status()
        .unwrap()
        .success());
    let o = skidlab()
        .arg("summarize")
        .args([&s1, &copy, &s2])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = skidlab()
        .arg("summarize")
        .args([&s1, &copy, &s2])
        .args(["--dedupe", "--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("--dedupe: left out") && text(&o).contains("s1copy"),
        "{}",
        text(&o)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["cells"], summary(&[&s1, &s2]));
    for cmd in ["check", "report"] {
        let mut c = skidlab();
        c.arg(cmd).args([&s1, &copy, &s2]).arg("--dedupe");
        if cmd == "report" {
            c.arg("--out").arg(t.path().join("r.html"));
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{cmd}: {}", text(&o));
    }
    let o = skidlab()
        .arg("check")
        .args([&s1, &s1, &s2])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // One shard missing: check's JSON names the shard to resubmit as a sweep's does, with
    // `corrupt` and each shard's state (it had only a status string, Y3).
    let o = skidlab()
        .arg("check")
        .arg(&s2)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["complete"], false);
    assert_eq!(v["corrupt"], false);
    assert_eq!(v["shards_to_resubmit"], serde_json::json!([1]), "{v}");
    assert_eq!(v["shards"][0]["index"], 2, "{v}");
    assert_eq!(v["shards"][0]["status"], "complete", "{v}");
    let o = skidlab().arg("check").arg(&s2).output().unwrap();
    assert!(
        text(&o).contains("resubmit shards (of 2): 1"),
        "{}",
        text(&o)
    );
}

/// A directory the sweep commands cannot read says what it holds instead: a search (and who
/// reads it), or parts whose state file is gone; it said only "no skidlab manifest here".
#[test]
fn a_directory_without_a_manifest_says_what_it_holds() {
    let t = tempfile::tempdir().unwrap();
    let w = file(t.path(), "w.toml", WORST_A);
    let d = t.path().join("w");
    assert!(run(&w, &d, &[]).status.success());
    let o = skidlab().arg("compare").arg(&d).arg(&d).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("it holds a [worst_case] run (_worst_case.json), which `summarize`"),
        "{}",
        text(&o)
    );
    std::fs::rename(d.join("_worst_case.json"), t.path().join("moved.json")).unwrap();
    for cmd in ["check", "summarize", "replay"] {
        let mut c = skidlab();
        c.arg(cmd).arg(&d);
        if cmd == "replay" {
            c.arg("0");
        }
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", text(&o));
        assert!(
            text(&o).contains("file(s) in runs/ but no manifest and no search state file"),
            "{cmd}: {}",
            text(&o)
        );
    }
}

/// No run writes its directory, and no command its figures, inside a run directory's own
/// folders, at any depth (`-o D/runs/sub` was accepted, and `--plots D/runs` wrote there).
#[test]
fn nothing_is_written_inside_a_run_directorys_own_folders() {
    let t = tempfile::tempdir().unwrap();
    let (w, p) = (
        file(t.path(), "w.toml", WORST_A),
        file(t.path(), "p.toml", PLAIN),
    );
    let (dw, dp) = (t.path().join("dw"), t.path().join("dp"));
    assert!(run(&w, &dw, &[]).status.success());
    assert!(run(&p, &dp, &[]).status.success());
    let before = (snapshot(&dw), snapshot(&dp));
    for out in [
        dp.join("runs"),
        dp.join("runs/sub"),
        dp.join("_corrupt/x"),
        dw.join("runs"),
        dw.join("runs/a/b"),
    ] {
        refused(
            &run(&p, &out, &[]),
            &["--out", "a run directory's own folder"],
        );
    }
    for (d, plots) in [(&dp, dp.join("runs")), (&dw, dw.join("runs/figs"))] {
        let o = skidlab()
            .arg("summarize")
            .arg(d)
            .arg("--plots")
            .arg(&plots)
            .output()
            .unwrap();
        refused(&o, &["--plots", "a run directory's own folder"]);
        let o = skidlab()
            .arg("replay")
            .arg(d)
            .arg("0")
            .arg("--plots")
            .arg(&plots)
            .output()
            .unwrap();
        refused(&o, &["--plots", "a run directory's own folder"]);
    }
    assert_eq!((snapshot(&dw), snapshot(&dp)), before, "files changed");
}

/// A writer killed mid-step leaves its part's temporary in the directory; the next run of the
/// search (which holds its lock) removes it, and only its own kind's (X15: it stayed forever).
#[test]
fn a_killed_search_writers_temporary_is_removed_on_resume() {
    let t = tempfile::tempdir().unwrap();
    let r = file(t.path(), "r.toml", RARE_A);
    let d = t.path().join("r");
    assert!(run(&r, &d, &[]).status.success());
    let ours = d.join(".part-ss-b000001.parquet.4242-0.tmp");
    let other = d.join(".part-wc-b000001.parquet.4242-0.tmp");
    std::fs::write(&ours, b"half a part").unwrap();
    std::fs::write(&other, b"not ours").unwrap();
    let o = run(&r, &d, &["--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!ours.exists(), "the rare-event temporary is removed");
    assert!(other.exists(), "another kind's is left alone");
    std::fs::remove_file(&other).unwrap();
    let o = skidlab().arg("check").arg(&d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
}
