//! One function per subcommand: resolve the arguments into validated library types, run, print.
//! The only place that uses `anyhow`.

use crate::cli::*;
use crate::progress::SweepProgress;
use anyhow::{Context, Result};
use skidlab::control::{ControllerKind, ControllerSpec};
use skidlab::experiment::Plan;
use skidlab::integrate::Integrator;
use skidlab::model::RobotParams;
use skidlab::paper::SCENARIOS;
use skidlab::perf::Mode;
use skidlab::plot::figures;
use skidlab::reference::BuiltinReference;
use skidlab::runner::integrity::Verify;
use skidlab::runner::{RunnerError, Shard, SweepOptions};
use skidlab::sim::{self, PlantModel, RunConfig, RunMetrics, PAPER_SIGMA};
use skidlab::summary::render::{Align, Table};
use skidlab::summary::report;
use skidlab::summary::sweep_set::{SweepSet, SweepSetError};
use std::path::Path;

/// Invalid input from the user (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// The exit code for an error: 2 for invalid input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<Incomplete>()) {
        3
    } else if e.chain().any(|c| c.is::<UsageError>()) {
        2
    } else {
        1
    }
}

/// Dispatch a subcommand.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Paper(a) => paper(a),
        Command::Run(a) => run_experiment(a),
        Command::Plan(a) => plan(a),
        Command::Summarize(a) => summarize(a),
        Command::Check(a) => check(a),
        Command::Replay(a) => replay(a),
        Command::Bench(a) => bench(a),
        Command::Completions(a) => {
            use clap::CommandFactory;
            clap_complete::generate(
                a.shell,
                &mut Cli::command(),
                "skidlab",
                &mut std::io::stdout(),
            );
            Ok(())
        }
    }
}

/// `check` found the sweep incomplete (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("the sweep is incomplete")]
pub struct Incomplete;

fn open_set(dirs: &[std::path::PathBuf]) -> Result<SweepSet> {
    SweepSet::open(dirs).map_err(|e| match e {
        SweepSetError::Different(_) | SweepSetError::NotASweep(_) => {
            anyhow::Error::new(UsageError(e.to_string()))
        }
        other => anyhow::Error::new(other),
    })
}

/// Some part files failed verification (exit code 1: corrupt output).
#[derive(Debug, thiserror::Error)]
#[error("{0} part file(s) failed verification (corrupt, foreign or not skidlab's; see above): `skidlab run … --resume` moves them aside into _corrupt/ and redoes their runs")]
pub struct CorruptParts(usize);

/// One shard's state for `check`: what its manifest says and whether a writer holds it now.
fn shard_report(
    set: &SweepSet,
    c: &skidlab::summary::sweep_set::Completeness,
) -> Vec<serde_json::Value> {
    let mut out = vec![];
    for (path, m) in &set.manifests {
        let dir = path.parent().unwrap_or(Path::new("."));
        let shard = Shard {
            index: m.shard_index,
            count: m.shard_count,
        };
        let writer =
            skidlab::runner::integrity::lock_holder(&skidlab::runner::shard_lock_path(dir, shard));
        let verified = c
            .shard_rows
            .iter()
            .find(|(k, _)| *k == m.shard_index)
            .map(|(_, n)| *n)
            .unwrap_or(0);
        let last = chrono::DateTime::from_timestamp(m.updated_unix_s as i64, 0)
            .map(|t| t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true));
        out.push(serde_json::json!({
            "index": m.shard_index,
            "count": m.shard_count,
            "directory": dir.display().to_string(),
            "runs": m.shard_runs,
            "verified_runs": verified,
            "status": m.status,
            "last_write": last,
            "last_write_unix_s": m.updated_unix_s,
            "writer": writer.map(|h| h.0),
        }));
    }
    out
}

fn check(a: CheckArgs) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "check")?;
    let mut set = open_set(&a.dirs)?;
    let mode = if a.fast { Verify::Fast } else { Verify::Full };
    let c = set.verify(mode)?;
    let m = set.manifest().clone();
    let shards = shard_report(&set, &c);
    let problems = c.problems();
    if a.format == FormatArg::Json {
        let v = serde_json::json!({
            "experiment": {"name": m.experiment_name, "hash": m.experiment_hash, "source": m.experiment_source},
            "schema_version": m.schema_version,
            "total_runs": c.total_runs,
            "verified_runs": c.rows,
            "complete": problems.is_empty(),
            "corrupt": c.is_corrupt(),
            "hashed": mode == Verify::Full,
            "missing_runs": c.missing_runs,
            "missing_run_ids_first": c.missing_examples,
            "bad_parts": c.bad_parts.iter().map(|(f, why)| serde_json::json!({"file": f.display().to_string(), "problem": why})).collect::<Vec<_>>(),
            "duplicated_parts": c.duplicated_parts.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            "unhashed_parts": c.unhashed_parts,
            "shard_count": c.shard_count,
            "missing_shards": c.missing_shards,
            "shards_to_resubmit": c.shards_with_missing,
            "shards": shards,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).expect("JSON serialises")
        );
    } else {
        println!(
            "experiment \"{}\" (hash {}): {} verified rows for {} runs in {} shard manifest(s) of {}",
            m.experiment_name,
            m.experiment_hash,
            c.rows,
            c.total_runs,
            set.manifests.len(),
            c.shard_count
        );
        for s in &shards {
            println!(
                "  shard {}/{}: {}/{} runs verified ({}), last write {}, {}",
                s["index"],
                s["count"],
                s["verified_runs"],
                s["runs"],
                s["status"].as_str().unwrap_or("?"),
                s["last_write"].as_str().unwrap_or("?"),
                match s["writer"].as_str() {
                    Some(h) => format!("being written now by {h}"),
                    None => "no writer now".to_string(),
                }
            );
        }
        if c.unhashed_parts > 0 {
            println!("note: {} part(s) were written by schema 1, before checksums; their run ids were checked instead", c.unhashed_parts);
        }
        if a.fast {
            println!("note: --fast: footers and identities were checked, contents not hashed");
        }
        if problems.is_empty() {
            println!(
                "complete: every run id is present exactly once, in parts that passed verification"
            );
        }
        for p in &problems {
            println!("  {p}");
        }
    }
    if problems.is_empty() {
        Ok(())
    } else if c.is_corrupt() {
        Err(CorruptParts(c.bad_parts.len()).into())
    } else {
        Err(Incomplete.into())
    }
}

/// A replayed run differs from its stored row (exit code 1).
#[derive(Debug, thiserror::Error)]
#[error("run {run_id}: {n} column(s) differ from the stored row: {names} (another skidlab version or a changed model?)")]
pub struct ReplayMismatch {
    run_id: u64,
    n: usize,
    names: String,
}

/// A cell as JSON: non-finite floats as strings ("NaN", "inf"), since JSON has no such number.
fn cell_json(c: &skidlab::dataset::Cell) -> serde_json::Value {
    use skidlab::dataset::Cell;
    match c {
        Cell::Null => serde_json::Value::Null,
        Cell::U64(v) => (*v).into(),
        Cell::F64(v) if v.is_finite() => (*v).into(),
        Cell::F64(v) => v.to_string().into(),
        Cell::Str(s) => s.clone().into(),
        Cell::Bool(b) => (*b).into(),
    }
}

fn replay(a: ReplayArgs) -> Result<()> {
    use skidlab::runner::replay::{self, ReplayError};
    let format = if a.json { FormatArg::Json } else { a.format };
    check_format(format, &[FormatArg::Table, FormatArg::Json], "replay")?;
    let want_trace = a.trace.is_some() || a.plots.is_some();
    let r = replay::replay(&a.dir, a.run_id, want_trace).map_err(|e| match e {
        ReplayError::NotASweep(_) | ReplayError::OutOfRange { .. } => {
            anyhow::Error::new(UsageError(e.to_string()))
        }
        other => anyhow::Error::new(other),
    })?;
    let spec = &r.record.spec;
    if let (Some(path), Some(t)) = (&a.trace, &r.trace) {
        let info = skidlab::output::trace_file::TraceInfo {
            run_id: Some(r.run_id),
            plant: spec.config.plant_model,
        };
        skidlab::output::trace_file::write_trace(path, &t.samples, info).map_err(|e| match e {
            skidlab::output::trace_file::TraceFileError::UnknownFormat { .. } => {
                anyhow::Error::new(UsageError(format!("--trace: {e}")))
            }
            other => anyhow::Error::new(other).context("writing --trace"),
        })?;
    }
    if let (Some(dir), Some(t)) = (&a.plots, &r.trace) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        let k = spec.config.controller.kind.name();
        figures::paper_figures(
            dir,
            &format!("run-{:08}", r.run_id),
            &format!("{k}, {}, run {}", spec.config.reference.name(), r.run_id),
            &t.samples,
        )?;
    }
    let bad = r.mismatches();
    if format == FormatArg::Json {
        let cols: Vec<serde_json::Value> = r
            .columns
            .iter()
            .map(|c| {
                serde_json::json!({
                    "column": c.column,
                    "stored": cell_json(&c.stored),
                    "replayed": cell_json(&c.replayed),
                    "match": c.matches(),
                    "difference": c.difference().filter(|d| d.is_finite()),
                })
            })
            .collect();
        let v = serde_json::json!({
            "run_id": r.run_id,
            "part": r.part.display().to_string(),
            "matches": bad.is_empty(),
            "mismatched": bad.iter().map(|c| c.column.clone()).collect::<Vec<_>>(),
            "columns": cols,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).expect("JSON serialises")
        );
    } else {
        let mut t = Table::new(
            &["column", "stored", "replayed", ""],
            &[Align::Left, Align::Right, Align::Right, Align::Left],
        );
        let show = |c: &skidlab::dataset::Cell| match cell_json(c) {
            serde_json::Value::Null => "-".to_string(),
            serde_json::Value::String(s) => s,
            v => v.to_string(),
        };
        for c in &r.columns {
            let mark = match (c.matches(), c.difference()) {
                (true, _) => "=".to_string(),
                (false, Some(d)) => format!("differs by {d:e}"),
                (false, None) => "differs".to_string(),
            };
            t.push(vec![
                c.column.clone(),
                show(&c.stored),
                show(&c.replayed),
                mark,
            ]);
        }
        print!("{}", t.to_aligned());
        if bad.is_empty() {
            println!(
                "run {}: all {} columns equal the stored row in {} bit for bit (wall_time_s aside)",
                r.run_id,
                r.columns.len(),
                r.part.display()
            );
        }
    }
    if !bad.is_empty() {
        return Err(ReplayMismatch {
            run_id: r.run_id,
            n: bad.len(),
            names: bad
                .iter()
                .map(|c| c.column.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }
        .into());
    }
    Ok(())
}

/// The columns `summarize --boundary` accepts: grid axes with at least two values, read from
/// the experiment text the manifest carries (falling back to the manifest's grid columns).
fn boundary_axes(m: &skidlab::runner::manifest::Manifest) -> Vec<String> {
    match Plan::from_toml(&m.experiment_toml, &m.experiment_source) {
        Ok(plan) => plan
            .grid
            .iter()
            .filter(|g| g.values.len() >= 2)
            .map(|g| skidlab::runner::record::column_of_axis(g.axis).to_string())
            .collect(),
        Err(_) => m.grid_columns.clone(),
    }
}

fn summarize(a: SummarizeArgs) -> Result<()> {
    let mut set = open_set(&a.dirs)?;
    let m = set.manifest().clone();
    // Every flag is checked before anything is read or written.
    let schema = skidlab::runner::record::schema();
    let check_col = |name: &str, flag: &str| -> Result<()> {
        if schema.field_with_name(name).is_err() {
            let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
            return Err(UsageError(format!(
                "{flag}: no column `{name}`; columns are: {}",
                names.join(", ")
            ))
            .into());
        }
        Ok(())
    };
    let by: Vec<String> = if a.by.is_empty() {
        std::iter::once("controller".to_string())
            .chain(
                m.grid_columns
                    .iter()
                    .filter(|c| *c != "controller")
                    .cloned(),
            )
            .collect()
    } else {
        a.by.clone()
    };
    for b in &by {
        check_col(b, "--by")?;
    }
    if !(a.threshold > 0.0 && a.threshold < 1.0) {
        return Err(UsageError(format!(
            "--threshold: needs a failure rate in (0, 1), got {}",
            a.threshold
        ))
        .into());
    }
    if let Some(axis) = &a.boundary {
        let allowed = boundary_axes(&m);
        if !allowed.contains(axis) {
            return Err(UsageError(format!(
                "--boundary: `{axis}` is not a grid axis with two or more values; {}",
                if allowed.is_empty() {
                    "this sweep has none, so it has no boundary to report".to_string()
                } else {
                    format!("use one of: {}", allowed.join(", "))
                }
            ))
            .into());
        }
    }
    if a.format == FormatArg::Parquet && a.out.is_none() {
        return Err(UsageError("--format parquet needs --out FILE".into()).into());
    }
    let varied: Vec<String> = m
        .grid_columns
        .iter()
        .filter(|c| *c != "controller")
        .cloned()
        .collect();
    let heat: Option<(String, String)> = match &a.heatmap {
        Some(s) => {
            let (x, y) = s
                .split_once(',')
                .ok_or_else(|| UsageError(format!("--heatmap: '{s}' is not X,Y")))?;
            check_col(x, "--heatmap")?;
            check_col(y, "--heatmap")?;
            if x == y {
                return Err(
                    UsageError(format!("--heatmap: needs two different columns, got {s}")).into(),
                );
            }
            Some((x.to_string(), y.to_string()))
        }
        None if varied.len() >= 2 => Some((varied[0].clone(), varied[1].clone())),
        None => None,
    };
    let rms_axis = match &a.rms_vs {
        Some(x) => {
            check_col(x, "--rms-vs")?;
            Some(x.clone())
        }
        None => varied.iter().find(|c| *c != "reference").cloned(),
    };
    // Only parts that pass verification are summarised; a corrupt one is an error.
    let c = set.verify(Verify::Full)?;
    if c.is_corrupt() {
        for (f, why) in &c.bad_parts {
            eprintln!("error: {}: {why}", f.display());
        }
        return Err(CorruptParts(c.bad_parts.len()).into());
    }
    for p in c.problems() {
        eprintln!("warning: {p}");
    }
    let summary = skidlab::summary::group::summarize(&set, &by)?;
    let mut text = match a.format {
        FormatArg::Table => report::readable_table(&summary).to_aligned(),
        FormatArg::Markdown => report::readable_table(&summary).to_markdown(),
        FormatArg::Csv => report::long_table(&summary).to_csv(),
        FormatArg::Json => String::new(), // built below, with the boundary
        FormatArg::Parquet => {
            let out = a.out.as_ref().expect("checked above");
            let batch = report::to_batch(&summary)?;
            let f = std::fs::File::create(out)
                .with_context(|| format!("creating --out {}", out.display()))?;
            skidlab::runner::sink::write_single_batch(f, &batch)
                .with_context(|| format!("writing {}", out.display()))?;
            String::new()
        }
    };
    let mut boundary_json = serde_json::Value::Null;
    if let Some(axis) = &a.boundary {
        let s =
            skidlab::summary::group::summarize(&set, &["controller".to_string(), axis.clone()])?;
        let bs = skidlab::summary::group::boundaries(&s, a.threshold, a.descending);
        let t = report::boundary_table(&bs);
        boundary_json = serde_json::json!({
            "axis": axis,
            "threshold": a.threshold,
            "descending": a.descending,
            "rows": t.to_json(),
        });
        if a.format != FormatArg::Json {
            text.push_str(&format!(
                "\nRobustness boundary along {axis} (failure rate < {}%):\n",
                100.0 * a.threshold
            ));
            text.push_str(&match a.format {
                FormatArg::Markdown => t.to_markdown(),
                FormatArg::Csv => t.to_csv(),
                _ => t.to_aligned(),
            });
        }
    }
    if a.format == FormatArg::Json {
        let v = serde_json::json!({
            "experiment": {"name": m.experiment_name, "hash": m.experiment_hash},
            "by": by,
            "groups": report::long_table(&summary).to_json(),
            "boundary": boundary_json,
        });
        text = serde_json::to_string_pretty(&v).expect("JSON serialises") + "\n";
    }
    match (&a.out, a.format) {
        (_, FormatArg::Parquet) => {}
        (Some(out), _) => std::fs::write(out, &text)
            .with_context(|| format!("writing --out {}", out.display()))?,
        (None, _) => print!("{text}"),
    }
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        let mut written = vec![];
        if let Some((x, y)) = heat {
            let s = skidlab::summary::group::summarize(
                &set,
                &["controller".into(), x.clone(), y.clone()],
            )?;
            written.extend(figures::save_png_and_svg(
                &dir.join(format!("failure_heatmap_{x}_{y}")),
                (1000, 480),
                &figures::FailureHeatmap { summary: &s },
            )?);
        }
        if let Some(x) = rms_axis {
            let s = skidlab::summary::group::summarize(&set, &["controller".into(), x.clone()])?;
            written.extend(figures::save_png_and_svg(
                &dir.join(format!("rms_vs_{x}")),
                (800, 480),
                &figures::RmsVsAxis { summary: &s },
            )?);
        }
        for d in &set.dirs {
            let files = skidlab::dataset::trace_files(d);
            for f in files {
                let samples = skidlab::output::trace_file::read_trace(&f)?;
                let stem = f
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("trace")
                    .to_string();
                written.extend(figures::paper_figures(dir, &stem, &stem, &samples)?);
            }
        }
        eprintln!(
            "{} figure files written to {}",
            written.len(),
            dir.display()
        );
    }
    Ok(())
}

/// Read and validate an experiment file (or the built-in default).
fn load_plan(file: Option<&Path>) -> Result<Plan> {
    match file {
        None => Ok(Plan::builtin_default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| {
                UsageError(format!(
                    "{}: cannot read the experiment file: {e}",
                    p.display()
                ))
            })?;
            Plan::from_toml(&text, &p.display().to_string())
                .map_err(|e| UsageError(e.to_string()).into())
        }
    }
}

/// `--shard K/N`, or `--shard slurm` from the job-array environment.
fn resolve_shard(arg: Option<&str>) -> Result<Shard> {
    let Some(s) = arg else { return Ok(Shard::ALL) };
    if s != "slurm" {
        return Shard::parse(s).map_err(|e| UsageError(format!("--shard: {e}")).into());
    }
    let var = |k: &str| -> Result<u64> {
        let v = std::env::var(k).map_err(|_| {
            UsageError(format!(
                "--shard slurm: {k} is not set (is this a Slurm job array task?)"
            ))
        })?;
        v.trim().parse::<u64>().map_err(|_| {
            UsageError(format!("--shard slurm: {k} = '{v}' is not a whole number")).into()
        })
    };
    let id = var("SLURM_ARRAY_TASK_ID")?;
    let min = std::env::var("SLURM_ARRAY_TASK_MIN")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .unwrap_or(0);
    let count = var("SLURM_ARRAY_TASK_COUNT")?;
    if id < min {
        return Err(UsageError(format!(
            "--shard slurm: SLURM_ARRAY_TASK_ID = {id} is below SLURM_ARRAY_TASK_MIN = {min}"
        ))
        .into());
    }
    Shard::new(id - min + 1, count).map_err(|e| {
        UsageError(format!(
            "--shard slurm: {e} (use a contiguous array such as --array=0-{})",
            count.saturating_sub(1)
        ))
        .into()
    })
}

/// The most worker threads `--threads` may ask for, and where the bound comes from: 4 × the
/// logical CPUs, or `SKIDLAB_MAX_THREADS` where set (oversubscription past that only thrashes
/// the machine: `--threads 100000` once brought one to a load average of 3 000).
fn max_threads() -> (usize, String) {
    match std::env::var("SKIDLAB_MAX_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
    {
        Some(n) => (n, "set by SKIDLAB_MAX_THREADS".into()),
        None => (
            4 * logical_cpus(),
            format!(
                "4 × the {} logical CPUs here; set SKIDLAB_MAX_THREADS to raise it",
                logical_cpus()
            ),
        ),
    }
}

fn logical_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// `--threads N`, checked: at least 1, at most [`max_threads`].
fn resolve_threads(arg: Option<usize>) -> Result<Option<usize>> {
    let (max, why) = max_threads();
    match arg {
        Some(0) => Err(UsageError("--threads: needs at least 1".into()).into()),
        Some(n) if n > max => Err(UsageError(format!(
            "--threads: {n} is more than {max}, the bound ({why})"
        ))
        .into()),
        other => Ok(other),
    }
}

fn run_experiment(a: RunArgs) -> Result<()> {
    // Signals first, so that Ctrl-C or a scheduler's SIGTERM works at every stage.
    let interrupt = crate::interrupt::Interrupt::install();
    let plan = load_plan(a.file.as_deref())?;
    let shard = resolve_shard(a.shard.as_deref())?;
    let threads = resolve_threads(a.threads)?;
    if a.chunk_runs == 0 {
        return Err(UsageError("--chunk-runs: needs at least 1".into()).into());
    }
    if let Some(&bad) = a.traces.iter().find(|&&t| t >= plan.total_runs()) {
        return Err(UsageError(format!(
            "--traces: run id {bad} is out of range (the plan has {} runs)",
            plan.total_runs()
        ))
        .into());
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&plan.name));
    let mut opts = SweepOptions::new(&out);
    opts.shard = shard;
    opts.threads = threads;
    opts.resume = a.resume;
    opts.chunk_runs = a.chunk_runs;
    opts.traces = a.traces.clone();

    if !(a.log_every.is_finite() && a.log_every >= 0.0) {
        return Err(UsageError(format!(
            "--log-every: needs a number of seconds ≥ 0 (0 = no periodic lines), got {}",
            a.log_every
        ))
        .into());
    }
    let threads_used = threads.unwrap_or_else(logical_cpus);
    let progress = SweepProgress::new(crate::progress::ProgressOptions {
        quiet: a.quiet,
        log_every: (a.log_every > 0.0).then(|| std::time::Duration::from_secs_f64(a.log_every)),
        headline: format!(
            "skidlab run {} → {} (shard {}/{} of {} runs), {threads_used} thread(s), estimate {} (release build)",
            plan.name,
            out.display(),
            shard.index,
            shard.count,
            plan.total_runs(),
            human_duration(estimate_s(&plan, shard.runs(plan.total_runs()), threads_used)),
        ),
    });
    let report = skidlab::runner::run_sweep(&plan, &opts, &progress, &interrupt.flag).map_err(
        |e: RunnerError| {
            if e.is_usage() {
                anyhow::Error::new(UsageError(e.to_string()))
            } else {
                anyhow::Error::new(e)
            }
        },
    )?;
    progress.finish();
    for (from, to, why) in &report.moved_aside {
        eprintln!(
            "warning: {}: {why}; moved to {} and its runs redone",
            from.display(),
            to.display()
        );
    }
    let shard_txt = if shard == Shard::ALL {
        String::new()
    } else {
        format!(" (shard {}/{})", shard.index, shard.count)
    };
    if report.simulated == 0 && report.complete {
        println!(
            "{}: already complete{shard_txt}, {} runs; nothing to do",
            out.display(),
            report.shard_runs
        );
        return Ok(());
    }
    println!(
        "{}: {} runs simulated{shard_txt} ({} failed) in {:.1} s, {:.0} runs/s{}{}",
        plan.name,
        report.simulated,
        report.failed,
        report.wall_s,
        report.simulated as f64 / report.wall_s.max(1e-9),
        if report.skipped > 0 {
            format!(", {} already done", report.skipped)
        } else {
            String::new()
        },
        if report.complete {
            format!(" → {}", out.display())
        } else {
            String::new()
        },
    );
    for t in &report.by_controller {
        if t.runs > 0 {
            println!(
                "  {:<9} {:>7} runs  {:>6.1}% failed  mean RMS error of the rest {} m",
                t.controller,
                t.runs,
                100.0 * t.failures as f64 / t.runs as f64,
                fmt_m(t.mean_rms())
            );
        }
    }
    if report.interrupted {
        let on_disk = if report.skipped + report.simulated == 0 {
            // Stopped while checking the parts already there: they are untouched.
            "stopped during start-up, before any run; the parts already on disk are untouched"
                .to_string()
        } else {
            format!(
                "stopped before the end: {} of {} runs of this shard are on disk",
                report.skipped + report.simulated,
                report.shard_runs
            )
        };
        eprintln!(
            "{on_disk}; finish with: skidlab run {} --out {} --resume{}",
            a.file
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            out.display(),
            a.shard
                .as_ref()
                .map(|s| format!(" --shard {s}"))
                .unwrap_or_default()
        );
        std::process::exit(interrupt.exit_code());
    }
    Ok(())
}

/// `--format` for `command`, one of `allowed`, or a usage error listing them.
fn check_format(f: FormatArg, allowed: &[FormatArg], command: &str) -> Result<()> {
    if allowed.contains(&f) {
        return Ok(());
    }
    Err(UsageError(format!(
        "--format: `{command}` prints {}, not {}",
        allowed
            .iter()
            .map(|f| f.name())
            .collect::<Vec<_>>()
            .join(", "),
        f.name()
    ))
    .into())
}

/// Print `v` as pretty JSON.
fn print_json(v: &serde_json::Value) {
    println!(
        "{}",
        serde_json::to_string_pretty(v).expect("JSON serialises")
    );
}

fn plan(a: PlanArgs) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "plan")?;
    let plan = load_plan(a.file.as_deref())?;
    let threads = resolve_threads(a.threads)?.unwrap_or_else(logical_cpus);
    let total = plan.total_runs();
    let steps = (plan.base.metrics.horizon_s / plan.base.sampling.step_s).round();
    let est_s = estimate_s(&plan, total, threads);
    let controllers: Vec<&str> = plan.controllers.iter().map(|c| c.kind.name()).collect();
    let mut axes = Table::new(&["axis", "values"], &[Align::Left, Align::Left]);
    for (k, d) in plan.describe_axes() {
        axes.push(vec![k, d]);
    }
    let mut runs = Table::new(
        &[
            "run_id",
            "controller",
            "seed",
            "noise_scale",
            "hold_s",
            "delay_s",
            "mass_kg",
            "valid",
        ],
        &[
            Align::Right,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Left,
        ],
    );
    for id in 0..a.list.min(total) {
        let r = plan.run_spec(id);
        let c = &r.config;
        runs.push(vec![
            id.to_string(),
            c.controller.kind.name().into(),
            r.seed.to_string(),
            format!("{}", r.noise_scale),
            format!("{}", c.sampling.hold_s),
            format!("{}", c.sampling.delay_s),
            format!("{:.3}", c.plant.mass_kg),
            r.invalid.clone().unwrap_or_else(|| "yes".into()),
        ]);
    }
    if a.format == FormatArg::Json {
        print_json(&serde_json::json!({
            "experiment": plan.name,
            "source": plan.source_name,
            "hash": plan.hash,
            "seed": plan.seed,
            "controllers": controllers,
            "reference": plan.base.reference.name(),
            "horizon_s": plan.base.metrics.horizon_s,
            "step_s": plan.base.sampling.step_s,
            "steps_per_run": steps,
            "grid_points": plan.grid_points(),
            "replicates": plan.replicates,
            "total_runs": total,
            "axes": axes.to_json(),
            "threads": threads,
            "estimate_s": est_s,
            "estimate_bytes": total as f64 * 150.0,
            "runs": runs.to_json(),
        }));
        return Ok(());
    }
    println!("experiment  {} ({})", plan.name, plan.source_name);
    println!("hash        {}", plan.hash);
    println!("seed        {}", plan.seed);
    println!("controllers {}", controllers.join(", "));
    println!("reference   {}", plan.base.reference.name());
    println!(
        "horizon     {} s in steps of {} s ({} steps per run)",
        plan.base.metrics.horizon_s, plan.base.sampling.step_s, steps
    );
    println!(
        "grid points {}  × replicates {}  × controllers {}  = {} runs",
        plan.grid_points(),
        plan.replicates,
        plan.controllers.len(),
        total
    );
    if !axes.rows.is_empty() {
        print!("{}", axes.to_aligned());
    }
    println!("estimate    {} on {threads} thread(s) (release build, runs that do not stop early), about {} of Parquet",
        human_duration(est_s), human_bytes(total as f64 * 150.0));
    if !runs.rows.is_empty() {
        print!("{}", runs.to_aligned());
    }
    Ok(())
}

/// Wall time of `runs` runs of `plan` on `threads` threads. Measured on the reference 2-core
/// machine (release build, `skidlab bench`): about 1.0 ms per 8000-step DP5 run in SIMD
/// batches, 0.125 µs per step; an upper bound, since failing runs stop early.
fn estimate_s(plan: &Plan, runs: u64, threads: usize) -> f64 {
    let steps = (plan.base.metrics.horizon_s / plan.base.sampling.step_s).round();
    runs as f64 * steps * 0.125e-6 / threads.max(1) as f64
}

/// "4.2 s", "12.5 min", "3.1 h" ("-" when unknown).
pub(crate) fn human_duration(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

fn human_bytes(b: f64) -> String {
    if b < 1e6 {
        format!("{:.0} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.2} GB", b / 1e9)
    }
}

fn controller_kind(c: ControllerArg) -> ControllerKind {
    match c {
        ControllerArg::Lyapunov => ControllerKind::Lyapunov,
        ControllerArg::Dfl => ControllerKind::Dfl,
    }
}

fn robot(r: RobotArg) -> RobotParams {
    match r {
        RobotArg::Default => RobotParams::atrv2(),
        RobotArg::Alternative => RobotParams::atrv2_alternative(),
    }
}

/// The command-line flag that sets a run parameter, for error messages.
fn flag_for(param: &str) -> &'static str {
    match param {
        p if p.starts_with("sampling.hold_s") => "--hold",
        p if p.starts_with("sampling.delay_s") => "--delay",
        p if p.starts_with("sampling.step_s") => "--step",
        p if p.starts_with("sampling.noise_sigma") => "--noise",
        p if p.starts_with("metrics.horizon_s") => "--horizon",
        p if p.starts_with("metrics.t_skip_s") => "--t-skip",
        p if p.ends_with("torque_limit_nm") => "--torque-limit",
        p if p.contains("friction_law") => "--friction",
        p if p.starts_with("reference") => "--reference",
        _ => "a parameter",
    }
}

fn prepare_cli(cfg: &RunConfig) -> Result<sim::PreparedRun> {
    cfg.prepare().map_err(|e| {
        UsageError(format!(
            "invalid value for {}: {} ({})",
            flag_for(&e.param),
            e.message,
            e.param
        ))
        .into()
    })
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let format = if a.json { FormatArg::Json } else { a.format };
    check_format(format, &[FormatArg::Table, FormatArg::Json], "simulate")?;
    let reference = match a.reference {
        ReferenceArg::Circle => BuiltinReference::parse("circle"),
        ReferenceArg::Lissajous => BuiltinReference::parse("lissajous"),
    }
    .map_err(UsageError)?;
    let mut plant = robot(a.robot);
    plant.friction_law = a.friction;
    if let Some(TorqueLimit(l)) = a.torque_limit {
        plant.torque_limit_nm = l;
    }
    let mut cfg = RunConfig::paper(
        ControllerSpec::paper(controller_kind(a.controller)),
        reference,
    );
    cfg.plant = plant;
    cfg.nominal = plant;
    cfg.plant_model = match a.plant {
        PlantArg::Full => PlantModel::Full,
        PlantArg::Reduced => PlantModel::Reduced,
    };
    cfg.sampling.integrator = match a.integrator {
        IntegratorArg::Dp5 => Integrator::DormandPrince5,
        IntegratorArg::Rk4 => Integrator::Rk4,
    };
    cfg.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * a.noise);
    cfg.sampling.hold_s = a.hold;
    cfg.sampling.delay_s = a.delay;
    cfg.sampling.step_s = a.step;
    cfg.metrics.horizon_s = a.horizon;
    cfg.metrics.t_skip_s = a.t_skip;
    let mut seed = a.seed;
    if let Some(path) = &a.from_json {
        // Everything from a `simulate --json` object: the run's parameters and seed.
        let text = std::fs::read_to_string(path)
            .map_err(|e| UsageError(format!("--from-json {}: {e}", path.display())))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| UsageError(format!("--from-json {}: not JSON: {e}", path.display())))?;
        cfg = serde_json::from_value(v["parameters"].clone()).map_err(|e| {
            UsageError(format!(
                "--from-json {}: key `parameters`: {e} (expected the object `simulate --json` prints)",
                path.display()
            ))
        })?;
        seed = v["seed"].as_u64().ok_or_else(|| {
            UsageError(format!(
                "--from-json {}: key `seed`: needs a whole number",
                path.display()
            ))
        })?;
    }
    let reference = cfg.reference;
    let prepared = prepare_cli(&cfg)?;
    let want_trace = a.trace.is_some() || a.plots.is_some();
    let (m, trace) = if want_trace {
        let (m, t) = sim::run_traced(&prepared, seed);
        (m, Some(t))
    } else {
        (sim::run(&prepared, seed), None)
    };
    if let (Some(path), Some(t)) = (&a.trace, &trace) {
        let info = skidlab::output::trace_file::TraceInfo {
            run_id: None,
            plant: cfg.plant_model,
        };
        skidlab::output::trace_file::write_trace(path, &t.samples, info).map_err(|e| match e {
            skidlab::output::trace_file::TraceFileError::UnknownFormat { .. } => {
                anyhow::Error::new(UsageError(format!("--trace: {e}")))
            }
            other => anyhow::Error::new(other).context("writing --trace"),
        })?;
    }
    if let (Some(dir), Some(t)) = (&a.plots, &trace) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        let k = cfg.controller.kind.name();
        skidlab::plot::figures::paper_figures(
            dir,
            &format!("{}_{k}", reference.name()),
            &format!("{k}, {}", reference.name()),
            &t.samples,
        )?;
    }
    let header = [
        (
            "controller",
            serde_json::Value::from(cfg.controller.kind.name()),
        ),
        ("reference", reference.name().into()),
        ("seed", seed.into()),
    ];
    if format == FormatArg::Json {
        let mut obj = serde_json::Map::new();
        for (k, v) in header {
            obj.insert(k.into(), v);
        }
        // The effective parameters: with the seed, enough to rerun it
        // (`skidlab simulate --from-json FILE`).
        obj.insert(
            "parameters".into(),
            serde_json::to_value(cfg).expect("a run's parameters serialise"),
        );
        obj.extend(metrics_json(&m));
        println!("{}", serde_json::Value::Object(obj));
    } else {
        let mut t = Table::new(&["metric", "value"], &[Align::Left, Align::Right]);
        for (k, v) in header
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .chain(metrics_json(&m))
        {
            let s = match v {
                serde_json::Value::String(s) => s,
                serde_json::Value::Null => "-".into(),
                serde_json::Value::Number(n) if n.is_f64() => format!("{:.6}", n.as_f64().unwrap()),
                other => other.to_string(),
            };
            t.push(vec![k, s]);
        }
        print!("{}", t.to_aligned());
    }
    Ok(())
}

/// The metrics as (MODEL.md §8 name, value) pairs; NaN becomes null.
fn metrics_json(m: &RunMetrics) -> serde_json::Map<String, serde_json::Value> {
    let f = |v: f64| {
        if v.is_finite() {
            serde_json::Value::from(v)
        } else {
            serde_json::Value::Null
        }
    };
    let mut o = serde_json::Map::new();
    o.insert("rms_error".into(), f(m.rms_error));
    o.insert("max_error".into(), f(m.max_error));
    o.insert("final_error".into(), f(m.final_error));
    o.insert("failed".into(), m.failed.into());
    o.insert(
        "failure_reason".into(),
        m.failure_reason
            .map(|r| serde_json::Value::from(r.as_str()))
            .unwrap_or(serde_json::Value::Null),
    );
    o.insert(
        "failure_time_s".into(),
        m.failure_time_s.map(f).unwrap_or(serde_json::Value::Null),
    );
    o.insert("peak_torque_nm".into(), f(m.peak_torque_nm));
    o.insert("mean_abs_torque_nm".into(), f(m.mean_abs_torque_nm));
    o.insert("saturated_fraction".into(), f(m.saturated_fraction));
    o.insert("icr_outside_fraction".into(), f(m.icr_outside_fraction));
    o.insert("dfl_guard_hits".into(), m.dfl_guard_hits.into());
    o.insert("simulated_s".into(), f(m.simulated_s));
    o
}

fn fmt_m(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".into()
    }
}

fn paper(a: PaperArgs) -> Result<()> {
    let format = if a.markdown {
        FormatArg::Markdown
    } else {
        a.format
    };
    check_format(
        format,
        &[
            FormatArg::Table,
            FormatArg::Markdown,
            FormatArg::Csv,
            FormatArg::Json,
        ],
        "paper",
    )?;
    let params = robot(a.robot);
    let mut rows_json = vec![];
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
    }
    let mut table = Table::new(
        &[
            "scenario",
            "controller",
            "RMS error [m]",
            "max error [m]",
            "failed",
            "saturated",
        ],
        &[
            Align::Left,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Left,
            Align::Right,
        ],
    );
    for sc in &SCENARIOS {
        for kind in [ControllerKind::Lyapunov, ControllerKind::Dfl] {
            let mut cfg = sc.config(kind, params);
            // The paper's figures show the whole 40 s, so do not stop at the failure.
            cfg.metrics.stop_on_failure = false;
            let p = cfg
                .prepare()
                .with_context(|| format!("scenario {}", sc.id))?;
            let (m, trace) = sim::run_traced(&p, a.seed);
            if let Some(dir) = &a.plots {
                skidlab::plot::figures::paper_figures(
                    dir,
                    &format!("{}_{}", sc.id, kind.name()),
                    &format!("{}, {}", kind.name(), sc.title),
                    &trace.samples,
                )?;
            }
            let failed = match (m.failed, m.failure_time_s) {
                (true, Some(t)) => format!("yes (t = {t:.2} s)"),
                _ => "no".into(),
            };
            let num = |v: f64| v.is_finite().then_some(v);
            rows_json.push(serde_json::json!({
                "scenario": sc.id,
                "title": sc.title,
                "controller": kind.name(),
                "rms_error_m": num(m.rms_error),
                "max_error_m": num(m.max_error),
                "failed": m.failed,
                "failure_time_s": m.failure_time_s,
                "saturated_fraction": num(m.saturated_fraction),
            }));
            table.push(vec![
                sc.title.into(),
                kind.name().into(),
                fmt_m(m.rms_error),
                fmt_m(m.max_error),
                failed,
                format!("{:.1}%", 100.0 * m.saturated_fraction),
            ]);
        }
    }
    let title = match a.robot {
        RobotArg::Default => "fr = 0.05, μ = 0.5, τmax = 150 N·m",
        RobotArg::Alternative => "fr = 0.12, μ = 0.88, τmax = 250 N·m",
    };
    match format {
        FormatArg::Json => print_json(&serde_json::json!({
            "robot": title,
            "seed": a.seed,
            "t_skip_s": 5.0,
            "e_fail_m": 1.0,
            "rows": rows_json,
        })),
        FormatArg::Csv => print!("{}", table.to_csv()),
        _ => {
            println!("Paper comparison ({title}; seed {}; error metrics over t ∈ [5, 40] s; failure: e > 1 m after 5 s)", a.seed);
            print!(
                "{}",
                if format == FormatArg::Markdown {
                    table.to_markdown()
                } else {
                    table.to_aligned()
                }
            );
        }
    }
    if let Some(dir) = &a.plots {
        eprintln!("figures written to {}", dir.display());
    }
    Ok(())
}

fn bench(a: BenchArgs) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "bench")?;
    let threads = resolve_threads(a.threads)?;
    let json = a.format == FormatArg::Json;
    let say = |line: String| {
        if !json {
            println!("{line}");
        }
    };
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; measure with `cargo run --release -- bench`");
    }
    say("single thread, paper scenario (Lissajous, paper noise, 10 ms hold, 10 ms delay, 40 s, 5 ms DP5 steps):".into());
    let mut single = vec![];
    for kind in [ControllerKind::Lyapunov, ControllerKind::Dfl] {
        for (mode, label) in [
            (Mode::Alone, "alone".to_string()),
            (
                Mode::Batched,
                format!("{} lanes", skidlab::sim::BATCH_LANES),
            ),
        ] {
            let (rps, ms) = skidlab::perf::single_thread_runs_per_sec(kind, a.runs, mode);
            say(format!(
                "  {:<9} {label:<8} {rps:>8.1} runs/s  {ms:>6.3} ms/run  ({} runs)",
                kind.name(),
                a.runs
            ));
            single.push(serde_json::json!({
                "controller": kind.name(), "path": label, "runs": a.runs,
                "runs_per_s": rps, "ms_per_run": ms,
            }));
        }
    }
    let mut end_to_end = serde_json::Value::Null;
    if a.sweep_runs > 0 {
        let n = threads.unwrap_or_else(logical_cpus);
        say(format!(
            "end to end (`run`: plan, simulate, write Parquet parts; half each controller, every run to 40 s), {} runs:",
            a.sweep_runs
        ));
        let (mut one, mut all) = (Vec::new(), Vec::new());
        for _ in 0..a.repeat {
            one.push(skidlab::perf::sweep_runs_per_sec(a.sweep_runs, Some(1))?);
            if n > 1 {
                all.push(skidlab::perf::sweep_runs_per_sec(a.sweep_runs, Some(n))?);
            }
        }
        let lo_hi = |v: &[f64]| {
            (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(0.0, f64::max),
            )
        };
        let spread = |v: &[f64]| {
            let (lo, hi) = lo_hi(v);
            format!("median of {}; range {lo:.0}–{hi:.0}", v.len())
        };
        let one_m = median(&mut one);
        say(format!(
            "  1 thread   {one_m:>8.1} runs/s  ({})",
            spread(&one)
        ));
        let stats = |m: f64, v: &[f64]| {
            let (lo, hi) = lo_hi(v);
            serde_json::json!({"median_runs_per_s": m, "min": lo, "max": hi, "samples": v})
        };
        let mut e = serde_json::json!({"runs": a.sweep_runs, "one_thread": stats(one_m, &one)});
        if n > 1 {
            let all_m = median(&mut all);
            let eff = all_m / (one_m * n as f64);
            say(format!(
                "  {n} threads  {all_m:>8.1} runs/s  ({}; parallel efficiency {:.0}%)",
                spread(&all),
                100.0 * eff
            ));
            e["all_threads"] = stats(all_m, &all);
            e["threads"] = n.into();
            e["parallel_efficiency"] = eff.into();
        }
        end_to_end = e;
    }
    if json {
        print_json(&serde_json::json!({
            "release_build": !cfg!(debug_assertions),
            "simd": skidlab::build_info::simd(),
            "single_thread": single,
            "end_to_end": end_to_end,
        }));
    }
    Ok(())
}

/// Median of a non-empty sample (sorts it).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    skidlab::summary::stats::quantile_sorted(v, 0.5)
}
