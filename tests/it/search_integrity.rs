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
