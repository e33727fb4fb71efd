//! Cases the last hostile pass (`tests/hostile/verdicts.md`) found handled, kept as tests so
//! that they stay handled: each asserts the exit code and the words of what the pass saw.

use crate::common::{ok, skidlab, text};
use std::path::{Path, PathBuf};
use std::process::Output;

fn sk(dir: &Path, args: &[&str]) -> Output {
    skidlab().current_dir(dir).args(args).output().unwrap()
}

/// `args` exits `code` and says `words` (on either stream).
fn refused(dir: &Path, args: &[&str], code: i32, words: &str) {
    let o = sk(dir, args);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {}", text(&o));
    assert!(text(&o).contains(words), "{args:?}: {}", text(&o));
}

/// `name.toml` with `body`, run into `name/`.
fn run(dir: &Path, name: &str, body: &str) -> PathBuf {
    std::fs::write(dir.join(format!("{name}.toml")), body).unwrap();
    ok(sk(
        dir,
        &["run", &format!("{name}.toml"), "-q", "--out", name],
    ));
    dir.join(name)
}

const TINY: &str = "name='t'\nseed=3\nhorizon_s=2.0\nreplicates=2\n[metrics]\nt_skip_s=1.0\n[axes]\ndelay_s={values=[0.0,0.01]}\n";

/// D1, D2: `design` refuses sizes outside 1..2^24 points and 1..64 dimensions for both kinds,
/// prints one point or an odd count of Latin-hypercube points, takes the largest seed, and a
/// negative seed is clap's refusal.
#[test]
fn design_bounds_its_sizes_and_takes_any_seed() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    for n in ["0", "4294967296", "100000000", "18446744073709551615"] {
        refused(d, &["design", "--points", n], 2, "needs 1 to 2^24 points");
    }
    for kind in ["sobol", "lhs"] {
        for dims in ["0", "65", "1000"] {
            refused(
                d,
                &["design", "--kind", kind, "--dims", dims],
                2,
                "needs 1 to 64 dimensions",
            );
        }
    }
    let one = ok(sk(d, &["design", "--points", "1"]));
    assert_eq!(
        String::from_utf8_lossy(&one.stdout).lines().count(),
        2,
        "header and one point"
    );
    let lhs = ok(sk(
        d,
        &[
            "design",
            "--kind",
            "lhs",
            "--points",
            "3",
            "--seed",
            "18446744073709551615",
        ],
    ));
    assert_eq!(
        String::from_utf8_lossy(&lhs.stdout).lines().count(),
        4,
        "header and three points"
    );
    refused(
        d,
        &["design", "--seed", "-1"],
        2,
        "unexpected argument '-1'",
    );
}

/// C7: `compare` refuses a path that does not exist, a file, and a sweep's `runs/` (not its
/// directory), each with exit 2 and what to give instead.
#[test]
fn compare_refuses_what_is_not_a_sweep_directory() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    run(d, "d", TINY);
    refused(d, &["compare", "nope", "d"], 2, "nope does not exist");
    refused(
        d,
        &["compare", "d.toml", "d"],
        2,
        "d.toml is not a directory",
    );
    refused(d, &["compare", "d/runs", "d"], 2, "no skidlab manifest");
}

/// X40, X41: `replay` refuses run ids the sweep does not hold (2 for one out of range, clap's
/// 2 for what is not a number) and replays its last one; `plan --list` with the largest count
/// lists every run, and `-j` is bounded on both sides.
#[test]
fn replay_and_plan_bound_their_numbers() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    run(d, "d", TINY);
    for id in ["300", "18446744073709551615"] {
        refused(
            d,
            &["replay", "d", id],
            2,
            "out of range: the sweep has 8 runs",
        );
    }
    refused(d, &["replay", "d", "-1"], 2, "unexpected argument '-1'");
    for id in ["abc", "1e3"] {
        refused(d, &["replay", "d", id], 2, "invalid digit");
    }
    ok(sk(d, &["replay", "d", "7"]));
    let list = ok(sk(d, &["plan", "d.toml", "--list", "18446744073709551615"]));
    // One line per run, each ending in its `valid` column.
    let listed = String::from_utf8_lossy(&list.stdout)
        .lines()
        .filter(|l| l.trim_end().ends_with(" true"))
        .count();
    assert_eq!(listed, 8, "{}", text(&list));
    refused(d, &["plan", "d.toml", "-j", "0"], 2, "needs at least 1");
    refused(d, &["plan", "d.toml", "-j", "100000"], 2, "the bound");
}

/// W4: a uniform mass error whose draws make the mass negative is refused before any run,
/// naming the axis, the value and the plant's parameter.
#[test]
fn a_mass_error_range_that_reaches_a_negative_mass_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = TINY.replace("delay_s={values=[0.0,0.01]}", "mass_error={uniform=[-5,5]}");
    std::fs::write(d.join("w.toml"), body).unwrap();
    refused(
        d,
        &["run", "w.toml", "-q", "--out", "w"],
        2,
        "axes.mass_error",
    );
    assert!(!d.join("w").join("runs").exists(), "nothing written");
}

/// Z5: a `NO_COLOR` that is not UTF-8 is ignored, not an error.
#[test]
fn a_non_utf8_no_color_is_ignored() {
    use std::os::unix::ffi::OsStrExt;
    let t = tempfile::tempdir().unwrap();
    std::fs::write(t.path().join("t.toml"), TINY).unwrap();
    let o = skidlab()
        .current_dir(t.path())
        .env("NO_COLOR", std::ffi::OsStr::from_bytes(b"\xff\xfe"))
        .args(["run", "t.toml", "-q", "--out", "z"])
        .output()
        .unwrap();
    ok(o);
}

const RARE: &str = r#"
name = "rare-t"
seed = 4
horizon_s = 4.0
controllers = ["lyapunov"]
[loop]
hold_s = 0.01
delay_s = 0.03
[metrics]
t_skip_s = 1.0
e_fail_m = 1.0
[axes]
noise_scale = { values = [2.0] }
[rare_event]
samples_per_level = 100
max_levels = 3
"#;

/// E15, E16: an empty or truncated `_rare_event.json` is an error naming the file (exit 1),
/// never a search read as empty; a status edited from complete to running makes `check` say
/// incomplete (exit 3), and `--resume` restores the state file as it was.
#[test]
fn a_damaged_or_edited_rare_event_state_is_noticed() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let dir = run(d, "r", RARE);
    let state = dir.join("_rare_event.json");
    let good = std::fs::read(&state).unwrap();
    std::fs::write(&state, b"").unwrap();
    refused(d, &["check", "r"], 1, "not a rare-event state file");
    std::fs::write(&state, &good[..100]).unwrap();
    refused(d, &["summarize", "r"], 1, "not a rare-event state file");
    let text_good = String::from_utf8(good.clone()).unwrap();
    assert!(text_good.contains("\"status\": \"complete\""));
    std::fs::write(
        &state,
        text_good.replace("\"status\": \"complete\"", "\"status\": \"running\""),
    )
    .unwrap();
    refused(d, &["check", "r"], 3, "the sweep is incomplete");
    ok(sk(d, &["run", "r.toml", "-q", "--out", "r", "--resume"]));
    assert_eq!(
        std::fs::read(&state).unwrap(),
        good,
        "the state file as it was"
    );
    ok(sk(d, &["check", "r"]));
}

/// X24: an adaptive sweep whose `_adaptive.json` was deleted is still complete to `check`
/// (its state is derived from the verified rows), and `--resume` writes the file back, byte
/// for byte.
#[test]
fn a_deleted_adaptive_state_is_derived_again() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = r#"
name = "adapt"
seed = 7
horizon_s = 4.0
controllers = ["lyapunov"]
[metrics]
t_skip_s = 1.0
[loop]
noise_scale = 1.0
hold_s = 0.01
[axes]
delay_s = { values = [0.0, 0.04, 0.08] }
[adaptive]
round_replicates = 8
max_replicates = 32
decide = { threshold = 0.2, confidence = 0.9 }
refine = { axis = "delay_s", tolerance = 0.02 }
"#;
    let dir = run(d, "a", body);
    let state = dir.join("_adaptive.json");
    let good = std::fs::read(&state).unwrap();
    std::fs::remove_file(&state).unwrap();
    let c = ok(sk(d, &["check", "a"]));
    assert!(
        text(&c).contains("40 verified rows for 40 runs"),
        "{}",
        text(&c)
    );
    ok(sk(d, &["run", "a.toml", "-q", "--out", "a", "--resume"]));
    assert_eq!(std::fs::read(&state).unwrap(), good);
}

/// S4: `sensitivity --resamples 0` gives the indices without intervals ("[-, -]"), a count
/// past 100 000 is refused naming the bound, and a negative one is clap's refusal.
#[test]
fn sensitivity_resamples_are_bounded() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = "name='sens'\nseed=1\nhorizon_s=2.0\n[metrics]\nt_skip_s=1.0\n[axes]\nmass_error={uniform=[-0.1,0.1]}\nd0_m={uniform=[0.14,0.16]}\n[sensitivity]\nbase_samples=4\n";
    run(d, "sens", body);
    let none = ok(sk(d, &["sensitivity", "sens", "--resamples", "0"]));
    assert!(text(&none).contains("[-, -]"), "{}", text(&none));
    refused(
        d,
        &["sensitivity", "sens", "--resamples", "100000000"],
        2,
        "at most 100000",
    );
    refused(
        d,
        &["sensitivity", "sens", "--resamples", "-1"],
        2,
        "unexpected argument '-1'",
    );
}

/// C6: `compare` of a sweep with a corrupt part against a good one fails (exit 1) naming the
/// part and its hash, instead of comparing what is left.
#[test]
fn compare_names_a_corrupt_part() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let good = run(d, "d", TINY);
    let bad = d.join("dc");
    std::fs::create_dir_all(bad.join("runs")).unwrap();
    for e in std::fs::read_dir(&good).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, bad.join(p.file_name().unwrap())).unwrap();
        }
    }
    let part = "part-s0001of0001-c000000.parquet";
    let mut bytes = std::fs::read(good.join("runs").join(part)).unwrap();
    bytes[100] ^= 0xff;
    std::fs::write(bad.join("runs").join(part), bytes).unwrap();
    refused(d, &["compare", "dc", "d"], 1, part);
    refused(d, &["compare", "dc", "d"], 1, "SHA-256");
}

/// G6: a gain axis whose draws go negative runs; those runs are rows that failed for
/// `invalid_parameters`, the others simulated.
#[test]
fn negative_gain_draws_are_invalid_rows_not_errors() {
    use skidlab::store::dataset::{read_rows, Cell};
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let body = "name='g'\nseed=3\nhorizon_s=2.0\nreplicates=4\ncontrollers=['lyapunov']\n[metrics]\nt_skip_s=1.0\n[axes]\n\"gains.lyapunov.k1\"={normal=[1.0,3.0]}\n";
    let dir = run(d, "g", body);
    let (cols, rows) = read_rows(&[dir]).unwrap();
    let at = |name: &str| cols.iter().position(|c| c == name).unwrap();
    let (k1, reason) = (at("gains_lyapunov_k1"), at("failure_reason"));
    let mut negative = 0;
    for r in &rows {
        let Cell::F64(k) = r[k1] else {
            panic!("{:?}", r[k1])
        };
        let invalid = r[reason] == Cell::Str("invalid_parameters".into());
        assert_eq!(k < 0.0, invalid, "k1 {k}: {:?}", r[reason]);
        negative += (k < 0.0) as usize;
    }
    assert!(
        negative > 0 && negative < rows.len(),
        "{negative} of {}",
        rows.len()
    );
}
