//! One `--format` on every command that prints a result, with JSON outputs parsed as a
//! notebook or a script would, and the old `--json`/`--markdown` flags kept as aliases.

use crate::common;

use common::{skidlab, text};

fn json(args: &[&str]) -> serde_json::Value {
    let o = skidlab().args(args).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: not JSON ({e}): {}", text(&o)))
}

#[test]
fn every_command_prints_json_with_stable_keys() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("f.toml");
    std::fs::write(&f, "name = 'f'\nseed = 2\nhorizon_s = 3.0\nreplicates = 3\n[metrics]\nt_skip_s = 1.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n").unwrap();
    let (fs, d) = (f.to_str().unwrap(), t.path().join("o"));
    let ds = d.to_str().unwrap();

    let p = json(&["plan", fs, "--format", "json", "--list", "3"]);
    assert_eq!(p["total_runs"], 12);
    assert_eq!(p["grid_points"], 2);
    assert_eq!(p["controllers"], serde_json::json!(["lyapunov", "dfl"]));
    assert_eq!(p["runs"].as_array().unwrap().len(), 3);
    assert_eq!(p["runs"][1]["controller"], "dfl");

    assert!(skidlab()
        .args(["run", fs, "-q", "-o", ds])
        .status()
        .unwrap()
        .success());
    let c = json(&["check", ds, "--format", "json"]);
    assert_eq!(
        (c["complete"].clone(), c["verified_runs"].clone()),
        (true.into(), 12.into())
    );

    let s = json(&["summarize", ds, "--format", "json", "--boundary", "delay_s"]);
    assert_eq!(s["by"], serde_json::json!(["controller", "delay_s"]));
    let groups = s["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 4);
    assert!(groups
        .iter()
        .all(|g| g["runs"] == 3 && g["failure_rate"].is_number()));
    assert_eq!(s["boundary"]["axis"], "delay_s");
    let rows = s["boundary"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    // Fixed keys with numbers, whatever the threshold; the kind of bracket as an enum.
    for r in rows {
        let kind = r["bracket"].as_str().unwrap();
        assert!(
            ["between", "none_fails", "all_fail", "empty"].contains(&kind),
            "{r}"
        );
        for k in ["last_ok", "first_failing", "last_confident"] {
            assert!(r[k].is_number() || r[k].is_null(), "{k}: {r}");
        }
        assert_eq!(
            kind == "between",
            r["last_ok"].is_number() && r["first_failing"].is_number()
        );
        assert!(r["controller"].is_string() && r["threshold"].is_number());
    }

    let pa = json(&["paper", "--format", "json"]);
    let rows = pa["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    assert!(rows
        .iter()
        .all(|r| r["rms_error_m"].is_number() && r["failed"].is_boolean()));

    let b = json(&[
        "bench",
        "--runs",
        "2",
        "--sweep-runs",
        "0",
        "--format",
        "json",
    ]);
    assert_eq!(b["single_thread"].as_array().unwrap().len(), 4);
    assert!(b["single_thread"][0]["runs_per_s"].as_f64().unwrap() > 0.0);

    // Aliases, and formats a command does not print.
    let a = json(&["simulate", "--json", "--horizon", "2", "--t-skip", "1"]);
    let b = json(&[
        "simulate",
        "--format",
        "json",
        "--horizon",
        "2",
        "--t-skip",
        "1",
    ]);
    assert_eq!(a, b);
    let md = skidlab().args(["paper", "--markdown"]).output().unwrap();
    assert!(
        String::from_utf8_lossy(&md.stdout).contains("| :---"),
        "{}",
        text(&md)
    );
    let csv = skidlab()
        .args(["paper", "--format", "csv"])
        .output()
        .unwrap();
    // Data, not the display table: full precision, booleans, no percent signs.
    let csv = String::from_utf8_lossy(&csv.stdout).to_string();
    assert!(
        csv.starts_with("scenario,title,controller,rms_error_m,max_error_m,failed,failure_time_s,saturated_fraction\n"),
        "{csv}"
    );
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first.len(), 8, "{csv}");
    let rms: f64 = first[3].parse().unwrap();
    assert_eq!(
        rms,
        pa["rows"][0]["rms_error_m"].as_f64().unwrap(),
        "the JSON's bits"
    );
    assert!(first[5] == "true" || first[5] == "false");
    assert!(!csv.contains('%') && !csv.contains(",no,"));
    // A format a command does not print is refused by the parser, which lists those it does,
    // as --help does.
    for (args, name) in [
        (vec!["replay", ds, "0", "--format", "parquet"], "replay"),
        (vec!["simulate", "--format", "csv"], "simulate"),
        (vec!["check", ds, "--format", "markdown"], "check"),
    ] {
        let o = skidlab().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            text(&o).contains("[possible values: table, json]"),
            "{}",
            text(&o)
        );
        let help = skidlab().args([name, "--help"]).output().unwrap();
        assert!(
            text(&help).contains("[possible values: table, json]"),
            "{name} --help: {}",
            text(&help)
        );
    }
    // Parquet is binary: refused without --out, by name, before any work.
    let o = skidlab()
        .args(["plan", fs, "--format", "parquet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("--format parquet needs --out FILE"),
        "{}",
        text(&o)
    );
}
