//! `skidlab run`: a sweep (or one shard of it) to Parquet, resumable.

use super::super::prelude::*;
use super::super::progress::SweepProgress;
use crate::exec::SweepOptions;
use crate::experiment::Layout;
use crate::text::Num;
use std::path::Path;

pub(crate) fn run_experiment(a: RunArgs, reg: &Registry) -> Result<()> {
    // Signals first, so that Ctrl-C or a scheduler's SIGTERM works at every stage.
    let interrupt = super::super::interrupt::Interrupt::install();
    let plan = load_plan(a.file.as_deref(), reg)?;
    match &plan.layout {
        Layout::Adaptive(_) => return run_adaptive(a, &plan, &interrupt),
        Layout::RareEvent(_) | Layout::WorstCase(_) => return run_search(a, &plan, &interrupt),
        Layout::Grid | Layout::Sensitivity(_) => {}
    }
    if a.round.is_some() || a.plan_next {
        return Err(UsageError(format!(
            "--{}: only for an experiment with an [adaptive] section; {} has none",
            if a.plan_next { "plan-next" } else { "round" },
            plan.source_name
        ))
        .into());
    }
    let opts = options(&a, &plan)?;
    let threads_used = opts.threads.unwrap_or_else(logical_cpus);
    let (shard, out) = (opts.shard, opts.out_dir.clone());
    let progress = SweepProgress::new(super::super::progress::ProgressOptions {
        quiet: a.quiet,
        json: a.log_format == LogFormat::Json,
        log_every: log_every(&a)?,
        headline: format!(
            "skidlab run {} → {} (shard {}/{} of {} runs), {threads_used} thread(s)",
            plan.name,
            out.display(),
            shard.index,
            shard.count,
            plan.total_runs(),
        ),
        rate: crate::exec::estimate::calibrate(&plan).map(|c| (c.per_run_s, threads_used)),
    });
    let report = crate::exec::run_sweep(&plan, &opts, &progress, &interrupt.flag)?;
    progress.finish_as(report.interrupted);
    warn_repairs(&report, a.chunk_runs);
    let r = crate::ops::run::RunResult::sweep(&plan, &report, &out, shard);
    emit(&r, a.format, None, "run")?;
    if report.interrupted {
        return Err(Interrupted {
            hint: resume_hint(&a, &report, &out),
            code: interrupt.exit_code(),
        }
        .into());
    }
    Ok(())
}

/// A search's description for the headline (`None` for a layout that is not a search).
fn search_headline(layout: &Layout) -> Option<String> {
    match layout {
        Layout::RareEvent(re) => Some(format!(
            "subset simulation, N = {} per level, p0 = {}",
            re.settings.samples_per_level, re.settings.level_probability
        )),
        Layout::WorstCase(wc) => Some(format!(
            "worst-case search by {}, {} runs per cell",
            wc.settings.method.name(),
            wc.settings.budget_runs
        )),
        Layout::Grid | Layout::Adaptive(_) | Layout::Sensitivity(_) => None,
    }
}

/// A `[rare_event]` or `[worst_case]` experiment: a search in every cell, batch after batch
/// (or one shard of the cells, `--shard K/N`).
fn run_search(
    a: RunArgs,
    plan: &crate::experiment::Plan,
    interrupt: &super::super::interrupt::Interrupt,
) -> Result<()> {
    use crate::exec::search::SearchOptions;
    let section = plan.layout.section();
    let what = search_headline(&plan.layout).unwrap_or_default();
    if a.round.is_some() || a.plan_next {
        return Err(UsageError(format!(
            "--round/--plan-next: {} has a [{section}] section, not [adaptive]; shard its cells with --shard K/N",
            plan.source_name
        ))
        .into());
    }
    if !a.traces.is_empty() {
        return Err(UsageError(format!(
            "--traces: {} has a [{section}] section, whose runs are chosen as it goes; trace one afterwards with: skidlab replay DIR RUN_ID --trace FILE",
            plan.source_name
        ))
        .into());
    }
    let sweep = options(&a, plan)?;
    let out = sweep.out_dir.clone();
    let mut opts = SearchOptions::new(&out);
    (opts.threads, opts.resume, opts.shard) = (sweep.threads, a.resume, sweep.shard);
    let cells = plan.grid_points() * plan.controllers.len() as u64;
    warn_memory(plan, opts.shard);
    let log = super::super::progress::SearchLog::start(
        a.quiet,
        a.log_format == LogFormat::Json,
        log_every(&a)?,
        format!(
            "skidlab run {} → {} ({what}; shard {} of {cells} cells), {} thread(s)",
            plan.name,
            out.display(),
            opts.shard.describe(),
            opts.threads.unwrap_or_else(logical_cpus)
        ),
    );
    let report = match &plan.layout {
        Layout::RareEvent(_) => {
            crate::exec::rare_event::run_rare_event(plan, &opts, &log, &interrupt.flag)?
        }
        _ => crate::exec::worst_case::run_worst_case(plan, &opts, &log, &interrupt.flag)?,
    };
    log.finish(report.last.as_ref(), report.interrupted);
    if let Some((file, why)) = &report.redone_from {
        errln!("warning: {file} failed verification ({why}); it and every later part were moved into _corrupt/ and their steps redone");
    }
    let r = crate::ops::run::RunResult::search(plan, &report, &out, opts.shard);
    emit(&r, a.format, None, "run")?;
    if report.interrupted {
        return Err(Interrupted {
            hint: format!(
                "stopped between steps, every finished step is on disk; finish with: skidlab run {} --out {}{} --resume",
                a.file.as_ref().map(|p| crate::text::shell_path(p)).unwrap_or_default(),
                crate::text::shell_path(&out),
                a.shard.as_ref().map(|s| format!(" --shard {s}")).unwrap_or_default(),
            ),
            code: interrupt.exit_code(),
        }
        .into());
    }
    Ok(())
}

/// Warn when a rare-event shard's samples may need more memory than this process may have
/// (an allocation that fails aborts the process; `plan` prints the bound).
fn warn_memory(plan: &crate::experiment::Plan, shard: crate::store::Shard) {
    let Some(need) = crate::exec::rare_event::memory_bound_bytes(plan, shard) else {
        return;
    };
    if let Some((limit, what)) = memory_limit().filter(|(l, _)| need > *l) {
        errln!(
            "warning: this shard's searches may hold up to {} of samples, more than the {} of {what}; an allocation that fails stops the run (resume it with --resume). Split the cells with --shard K/N, or lower rare_event.samples_per_level",
            crate::text::human_bytes(need as f64),
            crate::text::human_bytes(limit as f64)
        );
    }
}

/// The memory this process may use: its address-space limit (`ulimit -v`) or the machine's
/// memory, whichever is smaller, and what it is.
fn memory_limit() -> Option<(u64, &'static str)> {
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        let kb = m.lines().find(|l| l.starts_with("MemTotal:"))?;
        kb.split_whitespace()
            .nth(1)?
            .parse::<u64>()
            .ok()
            .map(|k| k * 1024)
    });
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes one rlimit into the struct it is given.
    let address_space = (unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut lim) } == 0
        && lim.rlim_cur != libc::RLIM_INFINITY)
        .then_some(lim.rlim_cur);
    match (address_space, total) {
        (Some(a), Some(t)) if a < t => Some((a, "its address-space limit (ulimit -v)")),
        (_, Some(t)) => Some((t, "this machine's memory")),
        (Some(a), None) => Some((a, "its address-space limit (ulimit -v)")),
        (None, None) => None,
    }
}

/// An adaptive sweep: round after round until decided (or one round's shard, `--round`, or
/// only the next round's plan, `--plan-next`).
fn run_adaptive(
    a: RunArgs,
    plan: &crate::experiment::Plan,
    interrupt: &super::super::interrupt::Interrupt,
) -> Result<()> {
    use crate::exec::adaptive;
    if a.format != FormatArg::Table {
        return Err(UsageError(format!(
            "--format {}: an adaptive run prints a line per round; its result is `skidlab summarize DIR --format {}`",
            a.format.name(),
            a.format.name()
        ))
        .into());
    }
    let opts = options(&a, plan)?;
    let out = opts.out_dir.clone();
    if a.plan_next {
        let (state, next) = adaptive::write_state(plan, &out, &mut adaptive::ScanCache::default())?;
        match next {
            adaptive::Next::Done => outln!(
                "done rounds={} runs={}",
                state.rounds.len(),
                state.planned_runs
            )?,
            adaptive::Next::Round(rp) => outln!("round={} runs={}", rp.round, rp.runs())?,
        }
        return Ok(());
    }
    let threads_used = opts.threads.unwrap_or_else(logical_cpus);
    let progress = RoundProgress {
        progress: SweepProgress::new(super::super::progress::ProgressOptions {
            quiet: a.quiet,
            json: a.log_format == LogFormat::Json,
            log_every: log_every(&a)?,
            headline: format!(
                "skidlab run {} → {} (adaptive, shard {}/{}), {threads_used} thread(s)",
                plan.name,
                out.display(),
                opts.shard.index,
                opts.shard.count
            ),
            rate: None,
        }),
        quiet: a.quiet,
    };
    let done = adaptive::run_adaptive(plan, &opts, a.round, &progress, &interrupt.flag)?;
    progress.progress.finish_as(done.interrupted());
    if let Some((rp, last)) = done.rounds.last().filter(|_| done.interrupted()) {
        // The rounds finished before the one stopped, and how far that one got.
        let finished = done.rounds.len() - 1;
        let on_disk = last.skipped + last.simulated;
        let hint = if finished == 0 {
            resume_hint(&a, last, &out)
        } else {
            let this = if on_disk == 0 {
                format!("round {} had not started a run", rp.round)
            } else {
                format!(
                    "{on_disk} of round {}'s {} runs are on disk",
                    rp.round, last.shard_runs
                )
            };
            format!(
                "stopped after {finished} round(s) run now, all on disk; {this}; finish with: {}",
                resume_command(&a, &out)
            )
        };
        return Err(Interrupted {
            hint,
            code: interrupt.exit_code(),
        }
        .into());
    }
    if done.decided {
        print_adaptive_done(plan, &out, a.round)?;
    }
    Ok(())
}

/// An adaptive sweep's progress: a bar (or log lines) per round, then one result line per
/// round (a search may take a hundred; none with --quiet), and the warnings of each.
struct RoundProgress {
    progress: SweepProgress,
    quiet: bool,
}

impl crate::exec::SweepObserver for RoundProgress {
    fn on_start(&self, info: &crate::exec::StartInfo) {
        self.progress.on_start(info)
    }
    fn on_run(&self, controller: &str, failed: bool) {
        self.progress.on_run(controller, failed)
    }
    fn on_part(&self, chunk: u64, rows: u64) {
        self.progress.on_part(chunk, rows)
    }
    fn on_round_start(&self, rp: &crate::adaptive::RoundPlan, o: &crate::exec::RoundOutlook) {
        self.progress.set_note(format!(
            "round {}: {} cells, {} runs; {} of {} cells seen so far decided, {} runs planned, at most {} more after this round",
            rp.round,
            rp.cells.len(),
            rp.runs(),
            o.decided_cells,
            o.cells_seen,
            o.planned_runs,
            o.worst_case_remaining
        ));
    }
    fn on_round(&self, rp: &crate::adaptive::RoundPlan, report: &crate::exec::SweepReport) {
        self.progress.finish();
        warn_repairs(report, None);
        if !self.quiet {
            // A full or closed stdout must not stop the sweep: the rows are what matters.
            let _ = outln!(
                "round {}: {} cells, {} runs ({} simulated now, {} failed) in {:.1} s{}",
                rp.round,
                rp.cells.len(),
                rp.runs(),
                report.simulated,
                report.failed,
                report.wall_s,
                if report.skipped > 0 {
                    format!(", {} already done", report.skipped)
                } else {
                    String::new()
                }
            );
        }
    }
}

/// The end of an adaptive sweep: its rounds, runs and boundaries.
fn print_adaptive_done(
    plan: &crate::experiment::Plan,
    out: &Path,
    round: Option<u64>,
) -> Result<()> {
    if let Some(r) = round {
        outln!(
            "{}: round {r} is not needed: the sweep was decided before it",
            out.display()
        )?;
        return Ok(());
    }
    let Some(state) = crate::exec::adaptive::read_state(out)? else {
        return Ok(());
    };
    outln!(
        "{}: adaptive sweep complete: {} rounds, {} runs → {}",
        plan.name,
        state.rounds.len(),
        state.planned_runs,
        out.display()
    )?;
    if plan.layout.adaptive().is_some_and(|d| d.refine.is_some()) {
        out!(
            "{}",
            crate::analysis::adaptive::boundary_table(plan, &state.boundaries).to_aligned()
        )?;
        if let Some(n) = crate::analysis::adaptive::monotone_note(&state.boundaries) {
            out!("{n}")?;
        }
    }
    Ok(())
}

/// `--log-every` as a period (`None` for 0: no periodic lines), checked: finite, ≥ 0 and at
/// most a year (beyond that no line would ever be printed; a `Duration` cannot hold 1e300 s).
fn log_every(a: &RunArgs) -> Result<Option<std::time::Duration>> {
    const MAX_S: f64 = 366.0 * 86_400.0;
    // At most a hundred lines a second: 1e-9 wrote 20 MB of stderr in 2 s.
    const MIN_S: f64 = 0.01;
    let ok = a.log_every == 0.0 || (MIN_S..=MAX_S).contains(&a.log_every);
    if !(a.log_every.is_finite() && ok) {
        return Err(UsageError(format!(
            "--log-every: needs 0 (no periodic lines) or a number of seconds from {MIN_S} to {MAX_S} (a year), got {}",
            Num(a.log_every)
        ))
        .into());
    }
    Ok((a.log_every > 0.0).then(|| std::time::Duration::from_secs_f64(a.log_every)))
}

/// The flags as the runner's options, checked.
fn options(a: &RunArgs, plan: &crate::experiment::Plan) -> Result<SweepOptions> {
    let shard = resolve_shard(a.shard.as_deref())?;
    // A shard per run at most (per cell for a search, which shards its cells): a count beyond
    // that is a typo, and every reader's walk over the shards would grow with it.
    let (units, what) = if plan.layout.is_search() {
        (plan.grid_points() * plan.controllers.len() as u64, "cells")
    } else {
        (plan.total_runs(), "runs")
    };
    if shard.count > units {
        return Err(UsageError(format!(
            "--shard {}/{}: {} shards for {units} {what}; split into at most {units} (one shard per {})",
            shard.index,
            shard.count,
            shard.count,
            what.trim_end_matches('s')
        ))
        .into());
    }
    let threads = resolve_threads(a.threads)?;
    if a.chunk_runs == Some(0) {
        return Err(UsageError("--chunk-runs: needs at least 1".into()).into());
    }
    if let Some(&bad) = a.traces.iter().find(|&&t| t >= plan.total_runs()) {
        return Err(UsageError(format!(
            "--traces: run id {bad} is out of range (the plan has {} runs)",
            plan.total_runs()
        ))
        .into());
    }
    log_every(a)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&plan.name));
    crate::store::sink::refuse_dir_inside_sweep(&out)
        .map_err(|e| UsageError(format!("--out: {e}")))?;
    if out.exists() && !out.is_dir() {
        return Err(UsageError(format!(
            "--out {}: is a file, not a directory; give a directory (a new one is made)",
            out.display()
        ))
        .into());
    }
    let mut opts = SweepOptions::new(&out);
    opts.shard = shard;
    opts.threads = threads;
    opts.resume = a.resume;
    opts.chunk_runs = a.chunk_runs.unwrap_or(crate::exec::DEFAULT_CHUNK_RUNS);
    opts.traces = a.traces.clone();
    Ok(opts)
}

/// What resuming repaired (a manifest's edited chunk size, parts moved aside) or kept (the
/// shard's chunk size over `--chunk-runs`).
fn warn_repairs(report: &crate::exec::SweepReport, chunk_runs: Option<u64>) {
    if let Some(n) = chunk_runs.filter(|&n| report.skipped > 0 && n != report.chunk_runs) {
        errln!(
            "note: --chunk-runs {n} not used: this shard was begun in parts of {} runs, which a resume keeps",
            report.chunk_runs
        );
    }
    for note in &report.manifest_notes {
        errln!("warning: {note}");
    }
    for (from, to, why) in &report.moved_aside {
        errln!(
            "warning: {}: {why}; moved to {} and its runs redone",
            from.display(),
            to.display()
        );
    }
    for (from, to, why) in &report.traces_moved_aside {
        errln!(
            "warning: trace {}: {why}; moved to {} and written again",
            from.display(),
            to.display()
        );
    }
}

/// How far an interrupted sweep got, and the command that finishes it.
fn resume_hint(a: &RunArgs, report: &crate::exec::SweepReport, out: &Path) -> String {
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
    format!("{on_disk}; finish with: {}", resume_command(a, out))
}

/// The command that finishes the sweep `a` started in `out`.
fn resume_command(a: &RunArgs, out: &Path) -> String {
    format!(
        "skidlab run {} --out {} --resume{}",
        a.file
            .as_ref()
            .map(|p| crate::text::shell_path(p))
            .unwrap_or_default(),
        crate::text::shell_path(out),
        a.shard
            .as_ref()
            .map(|s| format!(" --shard {s}"))
            .unwrap_or_default()
    )
}
