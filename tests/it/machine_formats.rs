//! Results in the machine formats: JSON with numbers or null (never a string in a numeric
//! field), CSV that a standard reader parses to the same numbers, and Parquet that is Parquet,
//! equal value for value — for `summarize` of a sweep, of a rare-event run with a cell that did
//! not reach `g ≤ 0` and of a worst-case search, for `compare` and for both `sensitivity`s.

use crate::common::{skidlab, text};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::Value;
use skidlab::store::dataset::{cell, Cell};
use std::path::Path;

/// Two cells at N = 100 with at most two levels: noise ×2 needs three (p ≈ 4·10⁻³), so it stops
/// at `max_levels` unreached; noise ×2.5 reaches `g ≤ 0` in two (p ≈ 4·10⁻²).
const RARE: &str = r#"
name = "rare-f"
seed = 4
horizon_s = 8.0
controllers = ["lyapunov"]
[loop]
hold_s = 0.01
delay_s = 0.03
[metrics]
t_skip_s = 2.0
[axes]
noise_scale = { values = [2.0, 2.5] }
mass_error = { uniform = [-0.2, 0.2] }
[rare_event]
samples_per_level = 100
max_levels = 2
"#;

const WORST: &str = r#"
name = "wc-f"
seed = 3
horizon_s = 6.0
controllers = ["lyapunov", "dfl"]
[loop]
hold_s = 0.01
[metrics]
t_skip_s = 2.0
[axes]
delay_s = { values = [0.02, 0.04] }
mass_error = { uniform = [-0.3, 0.3] }
[worst_case]
budget_runs = 20
"#;

fn run(dir: &Path, name: &str, toml: &str) -> String {
    let f = dir.join(format!("{name}.toml"));
    std::fs::write(&f, toml).unwrap();
    let out = dir.join(name);
    let o = skidlab()
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    out.to_str().unwrap().to_string()
}

fn summarize(args: &[&str]) -> std::process::Output {
    let o = skidlab().arg("summarize").args(args).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    o
}

/// The Parquet file's rows as cells, and its column names.
fn parquet_rows(path: &Path) -> (Vec<String>, Vec<Vec<Cell>>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..4], b"PAR1", "{} is not Parquet", path.display());
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap())
        .unwrap()
        .build()
        .unwrap();
    let (mut names, mut rows) = (vec![], vec![]);
    for batch in reader {
        let batch = batch.unwrap();
        names = batch
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        for r in 0..batch.num_rows() {
            rows.push(
                (0..batch.num_columns())
                    .map(|c| cell(batch.column(c), r))
                    .collect(),
            );
        }
    }
    (names, rows)
}

/// Every cell of the CSV and Parquet tables equals the JSON cell's value under the same key
/// (grid axes flattened into their own columns, worst-point axes as `worst_<axis>`).
fn assert_tables_equal_json(csv: &str, parquet: &Path, cells: &[Value]) {
    let mut r = csv::Reader::from_reader(csv.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let records: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let (names, rows) = parquet_rows(parquet);
    assert_eq!(header, names);
    assert_eq!(records.len(), cells.len());
    assert_eq!(rows.len(), cells.len());
    for ((rec, row), c) in records.iter().zip(&rows).zip(cells) {
        for (j, name) in header.iter().enumerate() {
            let v = c
                .get(name)
                .or_else(|| c["grid"].get(name))
                .or_else(|| c["cell"].get(name))
                .or_else(|| {
                    name.strip_prefix("worst_")
                        .and_then(|a| c["worst_point"].get(a))
                })
                .unwrap_or_else(|| panic!("column {name} is no key of {c}"));
            let field = &rec[j];
            match (v, &row[j]) {
                (Value::Null, Cell::Null) => assert_eq!(field, "", "{name}"),
                (Value::Number(n), Cell::F64(x)) => {
                    assert_eq!(n.as_f64().unwrap().to_bits(), x.to_bits(), "{name}");
                    assert_eq!(
                        field.parse::<f64>().unwrap().to_bits(),
                        x.to_bits(),
                        "{name}"
                    );
                }
                (Value::Number(n), Cell::U64(x)) => {
                    assert_eq!(n.as_u64(), Some(*x), "{name}");
                    assert_eq!(field.parse::<u64>().unwrap(), *x, "{name}");
                }
                (Value::String(s), Cell::Str(x)) => assert!(s == x && field == s, "{name}"),
                (Value::Bool(b), Cell::Bool(x)) => {
                    assert!(b == x && field == b.to_string(), "{name}")
                }
                (v, c) => panic!("{name}: JSON {v} against Parquet {c:?}"),
            }
        }
    }
}

/// No key named like a quantity holds a string anywhere in `v`.
fn assert_no_string_numbers(v: &Value, path: &str) {
    const TEXT: &[&str] = &[
        "schema",
        "name",
        "hash",
        "status",
        "controller",
        "stopped",
        "method",
        "noise_seed",
        "axis",
        "bounds",
        "missing_shards",
        "grid_axes",
        "reference",
        "replay",
        "dir",
        "experiment",
        "metric",
        "factor",
        "design",
        "first_order",
        "total_order",
        "failure_rate_interval",
        "problem",
        "file",
        "event",
        "time",
        "headline",
    ];
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if let Value::String(s) = x {
                    assert!(TEXT.contains(&k.as_str()), "{path}.{k} is the string {s:?}");
                }
                assert_no_string_numbers(x, &format!("{path}.{k}"));
            }
        }
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| assert_no_string_numbers(x, &format!("{path}[{i}]"))),
        _ => {}
    }
}

#[test]
fn rare_event_summaries_are_data_with_an_unreached_cell() {
    let t = tempfile::tempdir().unwrap();
    let d = run(t.path(), "re", RARE);
    let v: Value = serde_json::from_slice(&summarize(&[&d, "--format", "json"]).stdout).unwrap();
    assert_no_string_numbers(&v, "");
    let cells = v["cells"].as_array().unwrap();
    let (low, high) = (&cells[0], &cells[1]);
    // The unreached cell: no probability, a bound on the deepest event reached, and why.
    assert_eq!(low["grid"]["noise_scale"], 2.0);
    assert_eq!(low["reached"], false);
    assert_eq!(low["stopped"], "max_levels");
    assert!(
        low["probability"].is_null() && low["probability_lo"].is_null(),
        "{low}"
    );
    let bound = low["upper_bound"].as_f64().unwrap();
    let b = low["upper_bound_threshold_m"].as_f64().unwrap();
    assert!(bound > 0.0 && bound < 1.0 && b > 0.0, "{low}");
    // It is the first level's P̂: P(g ≤ b) with b the second level's threshold.
    let levels: Vec<&Value> = v["levels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["cell"] == low["cell"])
        .collect();
    assert_eq!(levels.len(), 2);
    assert_eq!(levels[0]["conditional_probability"].as_f64(), Some(bound));
    assert_eq!(levels[1]["threshold_m"].as_f64(), Some(b));
    // The reached cell: p̂ inside its interval, no bound.
    assert_eq!(high["stopped"], "reached");
    let p = high["probability"].as_f64().unwrap();
    assert!(
        high["probability_lo"].as_f64().unwrap() < p
            && p < high["probability_hi"].as_f64().unwrap()
    );
    assert!(high["upper_bound"].is_null());
    // The table says the same in words.
    let table = text(&summarize(&[&d]));
    assert!(
        table.contains(&format!("≤ {bound:.1e}")) && table.contains("not reached: max_levels"),
        "{table}"
    );
    let csv = String::from_utf8(summarize(&[&d, "--format", "csv"]).stdout).unwrap();
    let pq = t.path().join("re.parquet");
    summarize(&[&d, "--format", "parquet", "--out", pq.to_str().unwrap()]);
    assert_tables_equal_json(&csv, &pq, cells);
    // Parquet without --out is refused before anything is written.
    let o = skidlab()
        .args(["summarize", &d, "--format", "parquet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn worst_case_summaries_are_data() {
    let t = tempfile::tempdir().unwrap();
    let d = run(t.path(), "wc", WORST);
    let v: Value = serde_json::from_slice(&summarize(&[&d, "--format", "json"]).stdout).unwrap();
    assert_no_string_numbers(&v, "");
    assert_eq!(v["schema"], "skidlab.summarize.worst_case/1");
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    for c in cells {
        assert!(
            c["grid"]["delay_s"].is_f64() && c["worst_point"]["mass_error"].is_f64(),
            "{c}"
        );
        assert_eq!(c["stopped"], "budget");
        assert_eq!(
            c["fails"],
            Value::Bool(c["best_g_m"].as_f64().unwrap() <= 0.0)
        );
        let h = c["history"].as_array().unwrap();
        assert_eq!(h.last().unwrap()["best_g_m"], c["best_g_m"]);
    }
    let csv = String::from_utf8(summarize(&[&d, "--format", "csv"]).stdout).unwrap();
    assert!(
        csv.starts_with("cell,controller,grid_index,delay_s,stopped,method,best_g_m"),
        "{csv}"
    );
    let pq = t.path().join("wc.parquet");
    summarize(&[&d, "--format", "parquet", "--out", pq.to_str().unwrap()]);
    assert_tables_equal_json(&csv, &pq, cells);
    // A sweep's flags are refused by name, not ignored.
    for flag in [
        &["--by", "controller"][..],
        &["--boundary", "delay_s"],
        &["--pool"],
    ] {
        let o = skidlab()
            .arg("summarize")
            .arg(&d)
            .args(flag)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag:?}: {}", text(&o));
        assert!(text(&o).contains(flag[0]), "{}", text(&o));
    }
}

/// A search honours `--log-every` as a sweep does (it printed a line per step, 61 for a 3 s
/// run), and `-q` silences its start line too.
#[test]
fn searches_log_once_per_period_and_quiet_means_quiet() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("re.toml");
    std::fs::write(&f, RARE.replace("max_levels = 2", "max_levels = 4")).unwrap();
    let go = |out: &str, extra: &[&str]| {
        let o = skidlab()
            .args(["run", f.to_str().unwrap(), "--out"])
            .arg(t.path().join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        String::from_utf8(o.stderr).unwrap()
    };
    let err = go("a", &["--log-every", "600"]);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains(" start: skidlab run rare-f"), "{err}");
    let err = go("b", &["--log-every", "0.01"]);
    assert!(
        err.lines().filter(|l| l.contains(" search: ")).count() >= 3,
        "{err}"
    );
    assert_eq!(go("c", &["-q"]), "");
}

/// A plain sweep with an unlimited torque (`inf`: null in every machine format) and a random
/// axis, a second seed of it, and a `[sensitivity]` design.
const PLAIN: &str = r#"
name = "mf"
seed = 1
horizon_s = 4.0
controllers = ["lyapunov", "dfl"]
replicates = 4
[metrics]
t_skip_s = 1.0
[axes]
torque_limit_nm = [50.0, inf]
mass_error = { uniform = [-0.2, 0.2] }
"#;

const SENS: &str = r#"
name = "mf-sa"
seed = 3
horizon_s = 4.0
controllers = ["lyapunov"]
[metrics]
t_skip_s = 1.0
[axes]
mass_error = { uniform = [-0.2, 0.2] }
d0_m = { uniform = [0.05, 0.25] }
[sensitivity]
base_samples = 16
"#;

/// `command args…` in JSON, CSV and Parquet: the JSON carries its schema name and no string
/// numbers, and the tables equal `records(json)` value for value.
fn machine_formats(
    t: &Path,
    args: &[&str],
    schema: &str,
    records: impl Fn(&Value) -> Vec<Value>,
) -> Value {
    let out = |extra: &[&str]| {
        let o = skidlab().args(args).args(extra).output().unwrap();
        assert!(o.status.success(), "{args:?} {extra:?}: {}", text(&o));
        o.stdout
    };
    let v: Value = serde_json::from_slice(&out(&["--format", "json"])).unwrap();
    assert_eq!(v["schema"], schema, "{args:?}");
    assert_no_string_numbers(&v, "");
    let csv = String::from_utf8(out(&["--format", "csv"])).unwrap();
    let pq = t.join(format!("{}.parquet", args[0]));
    out(&["--format", "parquet", "--out", pq.to_str().unwrap()]);
    assert_tables_equal_json(&csv, &pq, &records(&v));
    v
}

#[test]
fn sweep_results_are_data() {
    let t = tempfile::tempdir().unwrap();
    let a = run(t.path(), "a", PLAIN);
    let b = run(t.path(), "b", &PLAIN.replace("seed = 1", "seed = 2"));
    let sa = run(t.path(), "sa", SENS);
    let list = |key: &'static str| move |v: &Value| v[key].as_array().unwrap().clone();
    let s = machine_formats(
        t.path(),
        &["summarize", &a],
        "skidlab.summarize/2",
        list("groups"),
    );
    let g = s["groups"].as_array().unwrap();
    assert_eq!(g.len(), 4);
    // The unlimited torque is null, not the string "inf"; its groups still count their runs.
    assert!(g
        .iter()
        .any(|g| g["torque_limit_nm"].is_null() && g["runs"] == 4));
    let c = machine_formats(
        t.path(),
        &["compare", &a, &b],
        "skidlab.compare/1",
        list("cells"),
    );
    assert_eq!(
        c["by"],
        serde_json::json!(["controller", "torque_limit_nm"])
    );
    assert!(c["cells"][0]["cell"]["torque_limit_nm"].is_f64());
    // One record per cell and factor: the cell's keys and the factor's.
    let per_factor = |v: &Value| {
        let mut out = vec![];
        for c in v["cells"].as_array().unwrap() {
            for f in c["factors"].as_array().unwrap() {
                let mut o = c.as_object().unwrap().clone();
                o.remove("factors");
                o.extend(f.as_object().unwrap().clone());
                out.push(Value::Object(o));
            }
        }
        out
    };
    let si = machine_formats(
        t.path(),
        &["sensitivity", &sa, "--resamples", "100"],
        "skidlab.sensitivity/1",
        per_factor,
    );
    assert_eq!(
        si["factors"],
        serde_json::json!(["d0_m", "mass_error", "noise"])
    );
    machine_formats(
        t.path(),
        &["sensitivity", &a, "--given-data", "--resamples", "100"],
        "skidlab.sensitivity.given_data/1",
        per_factor,
    );
}

/// `--log-format json`: every progress line on stderr is one JSON object, the first a
/// `start`, the last `finished`, with numbers where the text lines have them; for a sweep
/// (with its failures per controller) and a search (with its cells and level).
#[test]
fn log_format_json_is_one_event_per_line() {
    let t = tempfile::tempdir().unwrap();
    for (name, toml, extra) in [("lj", PLAIN, "failed"), ("rj", RARE, "level")] {
        let f = t.path().join(format!("{name}.toml"));
        std::fs::write(&f, toml).unwrap();
        let o = skidlab()
            .args([
                "run",
                f.to_str().unwrap(),
                "--log-format",
                "json",
                "--log-every",
                "0.01",
            ])
            .arg("--out")
            .arg(t.path().join(name))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let events: Vec<Value> = String::from_utf8(o.stderr)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
            .collect();
        assert_eq!(events.first().unwrap()["event"], "start", "{events:?}");
        let last = events.last().unwrap();
        assert_eq!(last["event"], "finished", "{events:?}");
        assert!(last["done"].as_u64().unwrap() > 0 && last["runs_per_s"].is_f64());
        assert!(!last[extra].is_null(), "{extra}: {last}");
        for e in &events {
            assert_no_string_numbers(e, "");
        }
    }
}

/// `summarize --confidence 0.9`: every group's Wilson interval is the one at z = Φ⁻¹(0.95)
/// (computed here from the counts), the RMS t interval narrower than at 95 %, the table's
/// headers say 90 %, and a level outside (0, 1) is refused by name.
#[test]
fn summarize_honours_the_confidence() {
    let t = tempfile::tempdir().unwrap();
    let a = run(t.path(), "c", PLAIN);
    let at = |level: &str| -> Value {
        let o = skidlab()
            .args(["summarize", &a, "--format", "json", "--confidence", level])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (s90, s95) = (at("0.9"), at("0.95"));
    assert_eq!(s90["confidence"], 0.9);
    let z: f64 = 1.6448536269514722;
    for (g, g95) in s90["groups"]
        .as_array()
        .unwrap()
        .iter()
        .zip(s95["groups"].as_array().unwrap())
    {
        let (k, n) = (g["failures"].as_f64().unwrap(), g["runs"].as_f64().unwrap());
        let centre = (k + z * z / 2.0) / (n + z * z);
        let half = z / (n + z * z) * (k * (n - k) / n + z * z / 4.0).sqrt();
        for (key, want) in [
            ("failure_rate_lo", centre - half),
            ("failure_rate_hi", centre + half),
        ] {
            let got = g[key].as_f64().unwrap();
            assert!(
                (got - want.clamp(0.0, 1.0)).abs() < 1e-12,
                "{key}: {got} vs {want}"
            );
        }
        if let (Some(lo), Some(lo95)) = (g["rms_mean_lo_m"].as_f64(), g95["rms_mean_lo_m"].as_f64())
        {
            assert!(lo > lo95, "the 90 % t interval is inside the 95 % one");
        }
    }
    let o = skidlab()
        .args(["summarize", &a, "--confidence", "0.9"])
        .output()
        .unwrap();
    assert!(text(&o).contains("90% CI"), "{}", text(&o));
    let o = skidlab()
        .args(["summarize", &a, "--confidence", "1.5"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--confidence"), "{}", text(&o));
}
