//! `skidlab report` as a user runs it: one self-contained, deterministic HTML file, also for a
//! sweep where every run failed, whose figures have the structure asked of them.

use crate::common;
use common::{ok, skidlab, text};
use std::path::Path;

fn sweep(dir: &Path, toml: &str) -> std::path::PathBuf {
    let f = dir.join("e.toml");
    std::fs::write(&f, toml).unwrap();
    let out = dir.join("out");
    let o = skidlab()
        .args([
            "run",
            f.to_str().unwrap(),
            "--quiet",
            "--traces",
            "0,3",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    out
}

fn report(dir: &Path, name: &str, extra: &[&str]) -> String {
    let out = dir.join(name);
    let o = skidlab()
        .arg("report")
        .arg(dir.join("out"))
        .args(["--no-timestamp", "--out"])
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read_to_string(out).unwrap()
}

const GRID: &str = "name = 'rep'\nseed = 3\nhorizon_s = 6.0\nreplicates = 6\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 2.0\n[axes]\ndelay_s = { values = [0.0, 0.02, 0.04] }\nhold_s = { values = [0.005, 0.01] }\n";

#[test]
fn the_report_is_self_contained_deterministic_and_complete() {
    let t = tempfile::tempdir().unwrap();
    sweep(t.path(), GRID);
    let a = report(t.path(), "a.html", &[]);
    let b = report(t.path(), "b.html", &[]);
    assert_eq!(a, b, "two reports of one directory differ");
    // Nothing to fetch: no scripts, no links to load, no remote references.
    for bad in [
        "<script",
        "<link",
        "src=\"http",
        "href=\"http",
        "@import",
        "url(",
    ] {
        assert!(!a.contains(bad), "the report holds {bad:?}");
    }
    for section in [
        "<h2>Provenance</h2>",
        "<h2>Summary</h2>",
        "<h2>Robustness boundaries</h2>",
        "<h2>Figures</h2>",
        "<h2>Stored traces</h2>",
        "<h2>How to reproduce</h2>",
        "master seed",
        "name = &#39;rep&#39;",
        "class=\"summary-csv\"",
    ] {
        assert!(a.contains(section), "no {section:?}");
    }
    // Manifests keep whole seconds: a sweep quicker than one is not "0 s".
    assert!(
        !a.contains("<td>0 s summed") && a.contains(" summed over shards"),
        "wall time"
    );
    // Heatmaps (with the colour bar), failure rate and RMS against an axis, the CDF, and two
    // figures per stored trace: 4 + 2 × 2 inline SVGs.
    assert_eq!(a.matches("<svg").count(), 8, "figures");
    // Every figure has a sentence for a caption (not its file stem) and an SVG <title>.
    assert_eq!(
        a.matches("<title>").count(),
        1 + 8,
        "the page's and each figure's title"
    );
    assert!(
        a.contains("<figcaption>Failure rate of each controller over hold [ms] × delay [ms], with the paired difference between the laws")
            && !a.contains("<figcaption>failure_heatmap"),
        "captions"
    );
    assert!(
        a.contains("failure rate") && a.contains("100%"),
        "no colour bar"
    );
    assert!(
        a.contains("delay [ms]") && a.contains("hold [ms]"),
        "axis labels"
    );
    // The timestamp is the one difference without --no-timestamp.
    let o = skidlab()
        .arg("report")
        .arg(t.path().join("out"))
        .arg("--out")
        .arg(t.path().join("c.html"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let c = std::fs::read_to_string(t.path().join("c.html")).unwrap();
    let extra: Vec<&str> = c.lines().filter(|l| !a.lines().any(|x| x == *l)).collect();
    assert_eq!(extra.len(), 1, "{extra:?}");
    assert!(extra[0].contains("generated 20"), "{extra:?}");
}

#[test]
fn a_sweep_where_every_run_failed_still_reports() {
    let t = tempfile::tempdir().unwrap();
    // A 1 mm failure threshold: every run fails.
    sweep(
        t.path(),
        "name = 'allfail'\nseed = 3\nhorizon_s = 4.0\nreplicates = 3\n[metrics]\nt_skip_s = 0.0\ne_fail_m = 0.001\n[axes]\ndelay_s = { values = [0.0, 0.01] }\n",
    );
    let a = report(t.path(), "a.html", &[]);
    assert!(
        a.contains("100.0%"),
        "the rates should show every run failed"
    );
    assert!(
        a.contains("all failed"),
        "all-failed groups must be shown, not dropped"
    );
    assert!(a.matches("<svg").count() >= 3);
}

/// Figures pinned by structure, not pixels (robust to fonts): the series a figure holds, its
/// axis labels, the heatmap's colour bar.
#[test]
fn figures_have_their_series_labels_and_colour_bar() {
    let t = tempfile::tempdir().unwrap();
    let out = sweep(t.path(), GRID);
    let plots = t.path().join("plots");
    let o = skidlab()
        .arg("summarize")
        .arg(&out)
        .args(["--rms-vs", "delay_s", "--plots"])
        .arg(&plots)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let svg = |n: &str| std::fs::read_to_string(plots.join(n)).unwrap();
    let f = svg("failure_vs_delay_s.svg");
    // Lyapunov: blue circles, one per delay (3) plus its legend swatch.
    let blue_circles = f
        .split("<circle")
        .skip(1)
        .filter(|c| c.split("/>").next().unwrap_or("").contains("#0072B2"))
        .count();
    assert_eq!(blue_circles, 3 + 1, "Lyapunov's markers");
    for label in [
        "delay [ms]",
        "failure rate [%]",
        "pooled over hold",
        "threshold 5 %",
        "dfl",
        "lyapunov",
    ] {
        assert!(f.contains(label), "failure_vs_delay_s.svg lacks {label:?}");
    }
    let h = svg("failure_heatmap_hold_s_delay_s.svg");
    for label in [
        "delay [ms]",
        "hold [ms]",
        "failure rate",
        "0%",
        "100%",
        "(paired seeds)",
    ] {
        assert!(h.contains(label), "the heatmap lacks {label:?}");
    }
    let r = svg("rms_vs_delay_s.svg");
    assert!(r.contains("RMS error [m]") && r.contains("runs that did not fail"));
    let tr = svg("run-00000000_tracking.svg");
    assert!(tr.contains("X [m]") && tr.contains("start") && tr.contains("run 0"));
}

/// `--hue hold_s`: one line per controller and hold time instead of one pooled over the
/// holds. Each hold gets its colour, each law keeps its marker, each line its boundary
/// bracket, and the figure no longer says it pooled. A hue that is the axis itself, no column,
/// or a column with more values than colours is refused by name.
#[test]
fn hue_draws_one_line_per_value_of_a_second_axis() {
    let t = tempfile::tempdir().unwrap();
    let out = sweep(t.path(), GRID);
    let plots = t.path().join("plots");
    let summarize = |extra: &[&str]| {
        skidlab()
            .arg("summarize")
            .arg(&out)
            .args(["--rms-vs", "delay_s", "--plots"])
            .arg(&plots)
            .args(extra)
            .output()
            .unwrap()
    };
    ok(summarize(&["--hue", "hold_s"]));
    let svg = |n: &str| std::fs::read_to_string(plots.join(n)).unwrap();
    let f = svg("failure_vs_delay_s.svg");
    for label in [
        "lyapunov, hold 5 ms",
        "lyapunov, hold 10 ms",
        "dfl, hold 5 ms",
        "dfl, hold 10 ms",
    ] {
        assert!(f.contains(label), "failure_vs_delay_s.svg lacks {label:?}");
        assert!(
            svg("rms_vs_delay_s.svg").contains(label),
            "rms figure lacks {label:?}"
        );
    }
    assert!(!f.contains("pooled over"), "nothing is pooled any more");
    // Lyapunov keeps its circle; the first hold is blue, the second vermillion: three delays
    // each, plus the legend's swatch.
    let circles = |colour: &str| {
        f.split("<circle")
            .skip(1)
            .filter(|c| {
                let c = c.split("/>").next().unwrap_or("");
                c.contains(colour) && !c.contains("fill=\"none\"")
            })
            .count()
    };
    assert_eq!(circles("#0072B2"), 3 + 1, "Lyapunov at a 5 ms hold");
    assert_eq!(circles("#D55E00"), 3 + 1, "Lyapunov at a 10 ms hold");
    // The line's rates are the per-hold table's: each group of 6 runs has its own point.
    let table = text(&ok(skidlab()
        .arg("summarize")
        .arg(&out)
        .args(["--format", "json", "--by", "controller,hold_s,delay_s"])
        .output()
        .unwrap()));
    let v: serde_json::Value = serde_json::from_str(&table).unwrap();
    assert_eq!(v["groups"].as_array().unwrap().len(), 2 * 2 * 3);
    for (hue, why) in [
        ("delay_s", "already drawn apart"),
        ("hodl_s", "did you mean `hold_s`"),
        ("seed", "more than 7 distinct values"),
    ] {
        let o = summarize(&["--hue", hue]);
        assert_eq!(o.status.code(), Some(2), "{hue}: {}", text(&o));
        assert!(
            text(&o).contains("--hue") && text(&o).contains(why),
            "{hue}: {}",
            text(&o)
        );
    }
}

/// `report` and `summarize` share one flag group (`--by`, `--boundary`, `--threshold`,
/// `--descending`, `--heatmap`, `--rms-vs`): `report` takes `--descending` too, so the flags
/// are accepted and the command gets as far as checking the (missing) directory.
#[test]
fn report_and_summarize_take_the_same_view_flags() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-sweep");
    let out = dir.path().join("r.html");
    for cmd in ["report", "summarize"] {
        let mut args = vec![cmd, missing.to_str().unwrap()];
        args.extend(["--descending", "--threshold", "0.1", "--by", "controller"]);
        if cmd == "report" {
            args.extend(["--out", out.to_str().unwrap()]);
        }
        let o = skidlab().args(&args).output().unwrap();
        let t = text(&o);
        assert!(!t.contains("unexpected argument"), "{cmd}: {t}");
        // A missing directory is the user's input: refused while parsing, exit 2.
        assert_eq!(o.status.code(), Some(2), "{cmd}: {t}");
        assert!(
            t.contains("no-sweep") && t.contains("does not exist"),
            "{cmd}: {t}"
        );
    }
}

/// A sweep with a manifest and no parts yet (a Slurm shard that has just started): `report`
/// and `summarize --plots` say there are no rows, they do not panic.
#[test]
fn a_sweep_without_rows_yet_has_no_figures_and_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let out = sweep(
        dir.path(),
        "name = 'norows'\nseed = 1\nhorizon_s = 2.0\nreplicates = 2\n[metrics]\nt_skip_s = 1.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\nhold_s = { values = [0.005, 0.01] }\n",
    );
    for f in std::fs::read_dir(out.join("runs")).unwrap() {
        std::fs::remove_file(f.unwrap().path()).unwrap();
    }
    let html = dir.path().join("r.html");
    let o = skidlab()
        .args([
            "report",
            out.to_str().unwrap(),
            "--out",
            html.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success() && !t.contains("panicked"), "{t}");
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains("no rows yet"),
        "the report says why it has no figures"
    );
    let figs = dir.path().join("figs");
    let o = skidlab()
        .args([
            "summarize",
            out.to_str().unwrap(),
            "--plots",
            figs.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success() && !t.contains("panicked"), "{t}");
    assert!(t.contains("no rows yet"), "{t}");
}
