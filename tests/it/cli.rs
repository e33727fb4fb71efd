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
    assert_usage_error(&["simulate", "--controller", "pid"], "lyapunov, dfl");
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
    // Named as the run rows name them.
    for k in [
        "rms_error_m",
        "max_error_m",
        "final_error_m",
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
        skidlab::store::trace_file::column_names(skidlab::sim::PlantModel::Full)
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
        "dfl       8 lanes",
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

#[test]
fn version_names_revision_compiler_and_instruction_set() {
    let out = skidlab(&["--version"]);
    assert!(out.status.success());
    let v = String::from_utf8_lossy(&out.stdout);
    for field in [
        "skidlab 0.4.0",
        "revision: ",
        "rustc: rustc 1.",
        "target: ",
        "SIMD: ",
    ] {
        assert!(v.contains(field), "--version lacks {field}: {v}");
    }
    // The manifest records the same provenance.
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("v.toml");
    std::fs::write(
        &f,
        "name='v'\nseed=1\nhorizon_s=1.0\n[metrics]\nt_skip_s=0.5\n",
    )
    .unwrap();
    let d = t.path().join("o");
    assert!(skidlab(&[
        "run",
        f.to_str().unwrap(),
        "-q",
        "-j",
        "1",
        "-o",
        d.to_str().unwrap()
    ])
    .status
    .success());
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("_manifest-s0001of0001.json")).unwrap(),
    )
    .unwrap();
    let simd = v.lines().find_map(|l| l.strip_prefix("SIMD: ")).unwrap();
    assert_eq!(m["simd"], simd);
    assert!(m["rustc_version"].as_str().unwrap().starts_with("rustc 1."));
    let rev = v
        .lines()
        .find_map(|l| l.strip_prefix("revision: "))
        .unwrap();
    if !rev.starts_with("unknown") {
        assert_eq!(m["git_revision"], rev);
    }
}

#[test]
fn short_flags_completions_and_colour() {
    // -o, -j, -q where the long forms exist.
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("s.toml");
    std::fs::write(
        &f,
        "name='s'\nseed=1\nhorizon_s=1.0\n[metrics]\nt_skip_s=0.5\n",
    )
    .unwrap();
    let d = t.path().join("o");
    let out = skidlab(&[
        "run",
        f.to_str().unwrap(),
        "-q",
        "-j",
        "1",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(d.join("runs").is_dir());
    assert!(skidlab(&["plan", f.to_str().unwrap(), "-j", "1"])
        .status
        .success());
    let table = t.path().join("t.csv");
    assert!(skidlab(&[
        "summarize",
        d.to_str().unwrap(),
        "--format",
        "csv",
        "-o",
        table.to_str().unwrap()
    ])
    .status
    .success());
    assert!(std::fs::read_to_string(&table)
        .unwrap()
        .contains("controller"));
    // Completion scripts for four shells, naming the subcommands.
    for shell in ["bash", "zsh", "fish", "powershell"] {
        let out = skidlab(&["completions", shell]);
        assert!(out.status.success(), "{shell}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains("summarize") && text.contains("replay"),
            "{shell}: {text}"
        );
    }
    // `simulate --controller` completes the registered laws, not file names.
    let bash = String::from_utf8_lossy(&skidlab(&["completions", "bash"]).stdout).to_string();
    let at = bash.find("--controller)").expect("a --controller case");
    let case = &bash[at..at + bash[at..].find(";;").unwrap()];
    assert!(
        case.contains("lyapunov dfl") && !case.contains("compgen -f"),
        "{case}"
    );
    let at = bash.find("--reference)").expect("a --reference case");
    let case = &bash[at..at + bash[at..].find(";;").unwrap()];
    assert!(case.contains("circle lissajous fourier"), "{case}");
    // --color: always colours skidlab's own error line, never and NO_COLOR do not.
    let bad = ["run", "--threads", "0"];
    let colored = |args: &[&str], env: Option<(&str, &str)>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_skidlab"));
        c.args(args);
        if let Some((k, v)) = env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        String::from_utf8_lossy(&o.stderr).contains("\x1b[")
    };
    assert!(colored(&[&["--color", "always"][..], &bad].concat(), None));
    assert!(!colored(&[&["--color", "never"][..], &bad].concat(), None));
    assert!(!colored(
        &[&["--color=auto"][..], &bad].concat(),
        Some(("NO_COLOR", "1"))
    ));
    assert!(!colored(&bad, None), "not a terminal: no colour by default");
}

/// `simulate --json` carries the run's effective parameters and seed: one object is enough to
/// rerun it, and the rerun gives the same object.
#[test]
fn simulate_json_is_enough_to_rerun_the_run() {
    let out = skidlab(&[
        "simulate",
        "--controller",
        "dfl",
        "--noise",
        "paper",
        "--hold",
        "0.01",
        "--seed",
        "4",
        "--horizon",
        "10",
        "--t-skip",
        "2",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &v["parameters"];
    assert_eq!(p["sampling"]["hold_s"], 0.01);
    assert_eq!(p["metrics"]["horizon_s"], 10.0);
    // Seeds are strings in JSON (exact above 2⁵³); --from-json reads a string or a number.
    assert_eq!(v["seed"], "4");
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("run.json");
    std::fs::write(&f, &out.stdout).unwrap();
    // Other run flags are ignored in favour of the file's.
    let again = skidlab(&[
        "simulate",
        "--from-json",
        f.to_str().unwrap(),
        "--controller",
        "lyapunov",
        "--json",
    ]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let w: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(v, w);
    // An older file with the seed as a number reads the same.
    let mut old = v.clone();
    old["seed"] = 4.into();
    std::fs::write(&f, serde_json::to_vec(&old).unwrap()).unwrap();
    let o = skidlab(&["simulate", "--from-json", f.to_str().unwrap(), "--json"]);
    assert_eq!(
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap(),
        v
    );
    std::fs::write(&f, "{\"seed\": 1}").unwrap();
    assert_usage_error(
        &["simulate", "--from-json", f.to_str().unwrap()],
        "parameters",
    );
    // A file's parameter that does not hold is named as the file's key, not as a flag the
    // user never passed.
    let mut bad = v.clone();
    bad["parameters"]["metrics"]["t_skip_s"] = 100.0.into();
    std::fs::write(&f, serde_json::to_vec(&bad).unwrap()).unwrap();
    let args = ["simulate", "--from-json", f.to_str().unwrap()];
    assert_usage_error(&args, "key `parameters.metrics.t_skip_s`");
    let err = String::from_utf8_lossy(&skidlab(&args).stderr).to_string();
    assert!(!err.contains("--t-skip"), "{err}");
}

/// Output into a pipe whose reader has gone (`skidlab … | head -1`) ends the process quietly:
/// no panic message, and (on Unix) death by SIGPIPE, as `cat` would.
#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["completions", "bash"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end before the child writes its (long) completion script.
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(!err.contains("panicked"), "stderr: {err}");
    // Killed by SIGPIPE (13 on Linux and the BSDs), or done before the pipe closed; never the
    // panic's exit code 101.
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert!(
            status.signal() == Some(13) || status.success(),
            "{status:?}, stderr: {err}"
        );
    }
    assert_ne!(status.code(), Some(101), "stderr: {err}");
}

/// A grid of 10⁶ values is planned from the plan's Assumption-1 cache (not by re-sampling the
/// reference per value: that took 40 s), and listed in a line, not a 16 MB one.
#[test]
fn a_million_value_axis_is_listed_briefly() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("big.toml");
    std::fs::write(
        &f,
        "name = 'big'\nseed = 1\n[axes]\nnoise_scale = { linspace = [0.0, 1.0, 1000000] }\n",
    )
    .unwrap();
    let out = skidlab(&["plan", f.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("noise_scale")).unwrap();
    assert!(
        line.contains("grid of 1000000: 0, 1.000001e-6") && line.contains(", …, "),
        "{line}"
    );
    assert!(line.ends_with(", 1") && line.len() < 300, "{line}");
}
