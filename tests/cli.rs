//! The command line: invalid values exit non-zero naming the flag; outputs are well formed.

use std::process::Command;

fn skidlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(args)
        .output()
        .expect("run skidlab")
}

fn assert_usage_error(args: &[&str], flag: &str) {
    let out = skidlab(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: exit code; stderr: {err}"
    );
    assert!(
        err.contains(flag),
        "{args:?}: stderr should name {flag}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn invalid_values_name_the_flag() {
    assert_usage_error(&["simulate", "--noise", "-1"], "--noise");
    assert_usage_error(&["simulate", "--noise", "lots"], "--noise");
    assert_usage_error(&["simulate", "--hold", "0.007"], "--hold");
    assert_usage_error(&["simulate", "--delay", "-0.01"], "--delay");
    assert_usage_error(&["simulate", "--controller", "pid"], "--controller");
    assert_usage_error(&["simulate", "--torque-limit", "-5"], "--torque-limit");
    assert_usage_error(&["simulate", "--friction", "smooth:0"], "--friction");
    assert_usage_error(
        &[
            "simulate",
            "--horizon",
            "1",
            "--t-skip",
            "0.5",
            "--trace",
            "/tmp/x.txt",
        ],
        "--trace",
    );
}

#[test]
fn json_output_has_the_model_metric_names() {
    let out = skidlab(&[
        "simulate",
        "--controller",
        "dfl",
        "--reference",
        "lissajous",
        "--noise",
        "paper",
        "--delay",
        "0.01",
        "--hold",
        "0.01",
        "--json",
        "--seed",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for k in [
        "rms_error",
        "max_error",
        "final_error",
        "failed",
        "failure_reason",
        "peak_torque_nm",
        "saturated_fraction",
        "icr_outside_fraction",
        "dfl_guard_hits",
    ] {
        assert!(v.get(k).is_some(), "missing {k} in {v}");
    }
    assert_eq!(v["controller"], "dfl");
    assert_eq!(v["failed"], true);
    assert_eq!(v["failure_reason"], "error_exceeded");
}

#[test]
fn same_seed_same_output_through_the_cli() {
    let a = skidlab(&["simulate", "--noise", "2", "--seed", "9", "--json"]);
    let b = skidlab(&["simulate", "--noise", "2", "--seed", "9", "--json"]);
    let c = skidlab(&["simulate", "--noise", "2", "--seed", "10", "--json"]);
    assert_eq!(a.stdout, b.stdout);
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn trace_files_are_written_as_csv_and_parquet() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let pq = dir.path().join("t.parquet");
    for p in [&csv, &pq] {
        let out = skidlab(&[
            "simulate",
            "--horizon",
            "2",
            "--t-skip",
            "1",
            "--trace",
            p.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("t_s,x_m,y_m,theta_rad"));
    assert_eq!(
        lines.len(),
        1 + 401,
        "2 s of 5 ms steps plus the final sample"
    );
    let first: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(&first[..4], &[0.0, 8.0, 5.0, std::f64::consts::FRAC_PI_2]);
    let reader = SerializedFileReader::new(std::fs::File::open(&pq).unwrap()).unwrap();
    assert_eq!(reader.metadata().file_metadata().num_rows(), 401);
    let names: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    assert_eq!(
        names,
        skidlab::output::trace_file::column_names(skidlab::sim::PlantModel::Full)
    );
}

#[test]
fn paper_plots_are_written_and_decodable() {
    let dir = tempfile::tempdir().unwrap();
    let out = skidlab(&["paper", "--plots", dir.path().to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        table
            .lines()
            .filter(|l| l.contains("lyapunov") || l.contains("dfl"))
            .count(),
        8,
        "{table}"
    );
    let png = std::fs::read(dir.path().join("circle_lyapunov_tracking.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 5_000);
    let svg = std::fs::read_to_string(dir.path().join("lissajous_noise_delay_hold_dfl_error.svg"))
        .unwrap();
    assert!(svg.contains("<svg") && svg.contains("</svg>") && svg.contains("<polyline"));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        4 * 2 * 2 * 2
    );
}

/// `bench` measures both simulation paths and the end-to-end sweep, and rejects `--repeat 0`.
#[test]
fn bench_reports_alone_batched_and_end_to_end_figures() {
    let out = skidlab(&[
        "bench",
        "--runs",
        "4",
        "--sweep-runs",
        "8",
        "--repeat",
        "1",
        "--threads",
        "2",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for want in [
        "lyapunov  alone",
        "dfl       4 lanes",
        "1 thread",
        "2 threads",
    ] {
        assert!(text.contains(want), "missing {want:?} in:\n{text}");
    }
    let rates: Vec<f64> = text
        .split_whitespace()
        .zip(text.split_whitespace().skip(1))
        .filter(|(_, unit)| *unit == "runs/s")
        .map(|(v, _)| v.parse().expect("a rate"))
        .collect();
    assert_eq!(rates.len(), 6, "{text}");
    assert!(rates.iter().all(|r| r.is_finite() && *r > 0.0), "{rates:?}");
    assert_usage_error(&["bench", "--repeat", "0"], "--repeat");
}
