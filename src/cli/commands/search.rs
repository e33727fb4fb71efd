//! Search directories (`[rare_event]`, `[worst_case]`, or their shards) for `summarize` and
//! `report`: their tables, figures and HTML report.

use super::super::export::{check_parquet_out, emit};
use super::super::prelude::*;
use crate::analysis::plot::figure::{render_svg, Figure};
use crate::analysis::search_report::SearchReport;
use crate::store::search_dir::read_set;
use crate::store::search_state::{RareEventState, SearchState, WorstCaseState};
use crate::store::Status;
use anyhow::{Context, Result};

/// `dirs`, and with `dedupe` without the later copies of a search's shard (each left out
/// named on stderr); plain sweeps' directories are left to their own `--dedupe`.
pub(crate) fn dedupe_searches(
    dirs: &[std::path::PathBuf],
    dedupe: bool,
) -> Result<Vec<std::path::PathBuf>> {
    if !dedupe {
        return Ok(dirs.to_vec());
    }
    let (kept, notes) =
        crate::store::search_dir::dedupe_dirs(dirs, &crate::store::layout::SEARCH_FILES)?;
    for n in notes {
        errln!("note: {n}");
    }
    Ok(kept)
}

/// `summarize` of a search directory set; `false` if `a.dirs` holds none.
pub(crate) fn summarize(a: &SummarizeArgs, reg: &Registry) -> Result<bool> {
    let rare = read_set(&a.dirs, &crate::store::layout::RARE_EVENT_FILES)?;
    let worst = match rare {
        Some(_) => None,
        None => read_set(&a.dirs, &crate::store::layout::WORST_CASE_FILES)?,
    };
    if rare.is_none() && worst.is_none() {
        return Ok(false);
    }
    refuse_sweep_flags(&a.view)?;
    if let Some(dir) = &a.figures.plots {
        scale(a.figures.dpi)?;
        crate::store::sink::refuse_dir_inside_sweep(dir)
            .map_err(|e| UsageError(format!("--plots: {e}")))?;
    }
    if let Some(state) = rare {
        warn_strays(&verify_dirs(&a.dirs, reg)?);
        rare_event(a, &state)?;
        return Ok(true);
    }
    if let Some(state) = worst {
        warn_strays(&verify_dirs(&a.dirs, reg)?);
        worst_case(a, &state)?;
    }
    Ok(true)
}

/// The flags that shape a sweep's tables and figures mean nothing for a search's: refused by
/// name rather than ignored.
fn refuse_sweep_flags(v: &ViewArgs) -> Result<()> {
    let given = [
        ("--by", !v.by.is_empty()),
        ("--boundary", v.boundary.is_some()),
        ("--heatmap", v.heatmap.is_some()),
        ("--rms-vs", v.rms_vs.is_some()),
        ("--hue", v.hue.is_some()),
        ("--pool", v.pool),
        ("--descending", v.descending),
    ];
    match given.iter().find(|g| g.1) {
        Some((flag, _)) => Err(UsageError(format!(
            "{flag}: shapes a sweep's tables and figures; a [rare_event] or [worst_case] directory has its own (drop {flag})"
        ))
        .into()),
        None => Ok(()),
    }
}

/// Every search directory of `dirs` verified against its parts (see
/// [`crate::ops::search::verify_dirs`]).
pub(crate) fn verify_dirs(dirs: &[std::path::PathBuf], reg: &Registry) -> Result<Vec<String>> {
    Ok(crate::ops::search::verify_dirs(dirs, reg)?)
}

fn warn_strays(strays: &[String]) {
    for s in strays {
        errln!("warning: {s}: {STRAY}");
    }
}

/// What a stray file in a search's `runs/` is.
pub(crate) const STRAY: &str = crate::ops::search::STRAY;

/// A `[rare_event]` directory: its estimates and levels, in any format.
pub(super) fn rare_event(a: &SummarizeArgs, state: &RareEventState) -> Result<()> {
    check_parquet_out(a.output.format, a.output.out.as_deref())?;
    let summary = crate::analysis::search_summary::rare_event(state);
    if let Some(dir) = &a.figures.plots {
        let (names, rows) = crate::store::dataset::read_rows(&a.dirs)?;
        let figs = crate::analysis::rare_event::levels_figures(state, &names, &rows);
        search_figures(dir, a.figures.dpi, figs)?;
    }
    if state.status != Status::Complete {
        errln!(
            "warning: the rare-event run is {}: cells without an estimate are still running; finish with `skidlab run … --resume`",
            state.status_text()
        );
    }
    emit(
        &summary,
        a.output.format,
        a.output.out.as_deref(),
        "summarize",
    )
}

/// A `[worst_case]` directory (or its shards): each cell's worst point, in any format (the
/// JSON also holds the best `g` after every batch), with the commands that replay the worst
/// runs.
pub(super) fn worst_case(a: &SummarizeArgs, state: &WorstCaseState) -> Result<()> {
    check_parquet_out(a.output.format, a.output.out.as_deref())?;
    let summary = crate::analysis::search_summary::worst_case(state, &a.dirs[0]);
    if let Some(dir) = &a.figures.plots {
        let fig = crate::analysis::worst_case::best_so_far_figure(state);
        search_figures(dir, a.figures.dpi, vec![("best_so_far".to_string(), fig)])?;
    }
    if state.status != Status::Complete {
        errln!(
            "warning: the worst-case search is {}: cells without a result are still running; finish with `skidlab run … --resume`",
            state.status_text()
        );
    }
    emit(
        &summary,
        a.output.format,
        a.output.out.as_deref(),
        "summarize",
    )
}

/// Write a search's figures (PNG and SVG) into `dir`.
fn search_figures<F: crate::analysis::plot::figure::Figure>(
    dir: &std::path::Path,
    dpi: f64,
    figs: Vec<(String, F)>,
) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating --plots directory {}", dir.display()))?;
    let sc = scale(dpi)?;
    let mut written = 0;
    for (stem, fig) in &figs {
        written +=
            crate::analysis::plot::figure::save_png_and_svg(&dir.join(stem), fig, &sc)?.len();
    }
    errln!("{written} figure files written to {}", dir.display());
    Ok(())
}

/// `report` of a search directory set; `false` if `a.dirs` holds none.
pub(crate) fn report(a: &ReportArgs, reg: &Registry) -> Result<bool> {
    let sc = crate::analysis::plot::style::Scale::default();
    let (mut r, strays) = if let Some(state) =
        read_set::<_, _>(&a.dirs, &crate::store::layout::RARE_EVENT_FILES)?
    {
        let strays = verify_dirs(&a.dirs, reg)?;
        (rare_event_report(a, &state, &sc)?, strays)
    } else if let Some(state) = read_set::<_, _>(&a.dirs, &crate::store::layout::WORST_CASE_FILES)?
    {
        let strays = verify_dirs(&a.dirs, reg)?;
        (worst_case_report(a, &state, &sc, reg)?, strays)
    } else {
        return Ok(false);
    };
    warn_strays(&strays);
    r.warnings
        .extend(strays.iter().map(|s| format!("{s}: {STRAY}")));
    let now = chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true);
    let html = crate::analysis::search_report::html(&r, (!a.no_timestamp).then_some(now.as_str()));
    write_out(&a.out, html.as_bytes(), "--out")?;
    if a.out.as_os_str() != "-" {
        errln!("report written to {}", a.out.display());
    }
    Ok(true)
}

/// The parts every search report shares: title, provenance, experiment, warning, commands.
fn report_frame<M, E>(a: &ReportArgs, state: &SearchState<M, E>, kind: &str) -> SearchReport {
    let dirs: Vec<String> = a.dirs.iter().map(|d| crate::text::shell_path(d)).collect();
    let file = crate::text::shell_quote(&format!("{}.toml", state.experiment_name));
    let run = if dirs.len() > 1 {
        format!(
            "skidlab run {file} --out DIR_K --shard K/{n}   # for K = 1..{n}",
            n = dirs.len()
        )
    } else {
        format!("skidlab run {file} --out {}", dirs[0])
    };
    SearchReport {
        title: format!("skidlab report — {}", state.experiment_name),
        provenance: vec![
            (
                "experiment".into(),
                format!("{} ({kind})", state.experiment_name),
            ),
            ("experiment hash".into(), state.experiment_hash.clone()),
            ("master seed".into(), state.master_seed.clone()),
            ("skidlab".into(), state.skidlab_version.clone()),
            ("schema".into(), state.schema_version.to_string()),
            ("status".into(), state.status_text()),
            ("directories".into(), dirs.join(", ")),
            ("runs".into(), state.runs.to_string()),
            (
                "wall time".into(),
                format!(
                    "{:.1} s of simulation, summed over sessions and shards",
                    state.wall_s
                ),
            ),
        ],
        experiment_toml: state.experiment_toml.clone(),
        warnings: if state.status == Status::Complete {
            vec![]
        } else {
            vec![format!("The {kind} run is {}: cells without a result are still running; every table below is partial.", state.status_text())]
        },
        reproduce: vec![
            format!("# save the experiment file above as {file}"),
            run,
            format!("skidlab check {}", dirs.join(" ")),
            format!("skidlab summarize {}", dirs.join(" ")),
            format!("skidlab report {} --out report.html", dirs.join(" ")),
        ],
        ..Default::default()
    }
}

fn svg_of<F: Figure>(fig: &F, sc: &crate::analysis::plot::style::Scale) -> Result<String> {
    render_svg(fig, sc).map_err(|e| anyhow::anyhow!("drawing a figure: {e}"))
}

fn rare_event_report(
    a: &ReportArgs,
    state: &RareEventState,
    sc: &crate::analysis::plot::style::Scale,
) -> Result<SearchReport> {
    use crate::analysis::rare_event::{levels_figures, levels_table, pooled_table, table};
    let mut r = report_frame(a, state, "subset simulation");
    let summary = crate::analysis::search_summary::rare_event(state);
    if !summary.pooled.is_empty() {
        r.tables.push((
            "Repetitions pooled".into(),
            format!("{} independent estimates per cell: their mean with its t interval, the spread of one estimate (δ empirical, with the χ² interval of the standard deviation) beside the mean δ the estimates printed, how many printed intervals hold the mean, and the plain Monte Carlo runs for the empirical δ.", summary.repetitions),
            pooled_table(&summary),
        ));
    }
    r.tables.push((
        "Failure probabilities".into(),
        "Subset simulation per cell: p̂ with the genealogy's coefficient of variation δ (which counts the correlation between levels), Au & Beck's beside it, the lines of descent it rests on, the interval p̂·exp(±t δ) (t with the effective lines − 1 degrees of freedom), and the plain Monte Carlo runs the same δ would need.".into(),
        table(&summary),
    ));
    r.tables.push((
        "Levels".into(),
        "Each level's threshold, conditional probability and margin quantiles.".into(),
        levels_table(&summary.levels),
    ));
    let (names, rows) = crate::store::dataset::read_rows(&a.dirs)?;
    for (_, fig) in levels_figures(state, &names, &rows) {
        r.figures.push((
            "Levels".into(),
            format!("{}: P(g ≤ x) level by level", fig.cell),
            svg_of(&fig, sc)?,
        ));
    }
    Ok(r)
}

fn worst_case_report(
    a: &ReportArgs,
    state: &WorstCaseState,
    sc: &crate::analysis::plot::style::Scale,
    reg: &Registry,
) -> Result<SearchReport> {
    use crate::analysis::plot::figures::{TraceContext, TraceFigure, TraceFigureKind};
    let mut r = report_frame(a, state, "worst-case search");
    r.tables.push((
        "Worst cases".into(),
        "The smallest margin g = e_fail − max error found per cell (g ≤ 0: the run fails), the runs to the first failure, and the worst point.".into(),
        crate::analysis::worst_case::table(&crate::analysis::search_summary::worst_case(
            state,
            &a.dirs[0],
        )),
    ));
    let fig = crate::analysis::worst_case::best_so_far_figure(state);
    r.figures.push((
        "Search progress".into(),
        "The smallest g found against runs spent".into(),
        svg_of(&fig, sc)?,
    ));
    for c in &state.cells {
        let Some(res) = &c.result else { continue };
        let dir = c.dir.clone().unwrap_or_else(|| a.dirs[0].clone());
        let id = res.best_run_id;
        let rep = crate::exec::replay::replay(&dir, id, true, reg)
            .with_context(|| format!("replaying the worst run {id} of {}", dir.display()))?;
        if !rep.mismatches().is_empty() {
            r.warnings.push(format!(
                "run {id} did not replay bit for bit (another skidlab version?)"
            ));
        }
        let trace = rep.trace.context("a replay with a trace")?;
        let failed = rep.record.metrics.failure_time_s;
        let ctx = TraceContext::of(&rep.record.spec.config, Some(id), failed)
            .with_axis_values(&rep.record.spec.axis_values);
        for kind in [TraceFigureKind::Tracking, TraceFigureKind::Error] {
            let fig = TraceFigure {
                kind,
                context: &ctx,
                samples: &trace.samples,
            };
            r.figures.push((
                "Worst runs, replayed".into(),
                format!(
                    "{}: run {id} at {} (g = {:.4} m)",
                    c.controller,
                    res.best_values.join(", "),
                    res.search.best_g
                ),
                svg_of(&fig, sc)?,
            ));
        }
    }
    Ok(r)
}
