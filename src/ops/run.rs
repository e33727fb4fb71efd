//! `run`'s closing report, as a typed result: what this process simulated, what was on disk,
//! and each controller's tally over the whole shard.

use super::output::Output;
use crate::exec::{ControllerTally, SweepReport};
use schemars::JsonSchema;
use serde::Serialize;
use std::fmt::Write as _;

/// One controller over the whole shard (a resume's earlier runs too).
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct ControllerRuns {
    pub controller: String,
    pub runs: u64,
    /// Of them simulated by this process.
    pub runs_now: u64,
    pub failures: u64,
    pub failure_rate: f64,
    /// Failures whose first exceedance is at the first scored instant (a start-up transient?).
    pub failed_at_start: u64,
    /// Mean RMS error of the runs that did not fail, m (null if every run failed).
    pub rms_mean_m: Option<f64>,
}

/// What `run` did.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct RunResult {
    pub experiment: String,
    pub out: String,
    /// `grid`, `sensitivity`, `rare_event` or `worst_case`.
    pub layout: &'static str,
    /// `K/N`.
    pub shard: String,
    /// Runs of the shard (a search: runs on disk now).
    pub shard_runs: u64,
    pub simulated: u64,
    /// Runs already on disk when it started (resume).
    pub skipped: u64,
    /// Of the runs simulated now (sweeps).
    pub failed: Option<u64>,
    pub complete: bool,
    pub interrupted: bool,
    pub wall_s: f64,
    pub runs_per_s: Option<f64>,
    /// Sweeps: per controller over the whole shard.
    pub controllers: Vec<ControllerRuns>,
    /// Sweeps, on resume: runs already on disk whose traces were written now (missing, failed
    /// verification, or newly asked for with `--traces`).
    pub traces_written: Vec<u64>,
}

impl RunResult {
    /// A sweep's report.
    pub fn sweep(
        plan: &crate::experiment::Plan,
        r: &SweepReport,
        out: &std::path::Path,
        shard: crate::store::Shard,
    ) -> RunResult {
        let whole = ControllerTally::sum(&r.on_disk, &r.by_controller);
        RunResult {
            experiment: plan.name.clone(),
            out: out.display().to_string(),
            layout: plan.layout.section(),
            shard: format!("{}/{}", shard.index, shard.count),
            shard_runs: r.shard_runs,
            simulated: r.simulated,
            skipped: r.skipped,
            failed: Some(r.failed),
            complete: r.complete,
            interrupted: r.interrupted,
            wall_s: r.wall_s,
            runs_per_s: (r.simulated > 0).then(|| r.simulated as f64 / r.wall_s.max(1e-9)),
            controllers: whole
                .iter()
                .filter(|t| t.runs > 0)
                .map(|t| ControllerRuns {
                    controller: t.controller.clone(),
                    runs: t.runs,
                    runs_now: r
                        .by_controller
                        .iter()
                        .find(|n| n.controller == t.controller)
                        .map_or(0, |n| n.runs),
                    failures: t.failures,
                    failure_rate: t.failures as f64 / t.runs as f64,
                    failed_at_start: t.failed_at_start,
                    rms_mean_m: crate::analysis::records::finite(t.mean_rms()),
                })
                .collect(),
            traces_written: r.traces_rewritten.clone(),
        }
    }

    /// A search's report.
    pub fn search(
        plan: &crate::experiment::Plan,
        r: &crate::exec::search::SearchReport,
        out: &std::path::Path,
        shard: crate::store::Shard,
    ) -> RunResult {
        RunResult {
            experiment: plan.name.clone(),
            out: out.display().to_string(),
            layout: plan.layout.section(),
            shard: format!("{}/{}", shard.index, shard.count),
            shard_runs: r.skipped + r.simulated,
            simulated: r.simulated,
            skipped: r.skipped,
            failed: None,
            complete: r.complete,
            interrupted: r.interrupted,
            wall_s: r.wall_s,
            runs_per_s: (r.simulated > 0).then(|| r.simulated as f64 / r.wall_s.max(1e-9)),
            controllers: vec![],
            traces_written: vec![],
        }
    }
}

impl RunResult {
    /// One line per controller over the whole shard.
    fn controller_lines(&self, s: &mut String) {
        for t in &self.controllers {
            let share = if self.skipped > 0 {
                format!(" ({} this run)", t.runs_now)
            } else {
                String::new()
            };
            // Failures at the first scored instant are often a start-up transient, not a loss
            // of tracking: said, so that a rate is not read as more than it is.
            let at_start = if t.failed_at_start > 0 {
                format!(
                    " ({} of the failures at the scoring start: a start-up transient? see failure = \"persist\")",
                    t.failed_at_start
                )
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                "  {:<9} {:>7} runs  {:>6}% failed  mean RMS error of the rest {} m{share}{at_start}",
                t.controller,
                t.runs,
                crate::text::percent(t.failure_rate),
                t.rms_mean_m.map_or("-".into(), |v| format!("{v:.4}"))
            );
        }
    }

    /// `; wrote the traces of run(s) …` when a resume wrote traces, else empty.
    fn traces_note(&self) -> String {
        if self.traces_written.is_empty() {
            return String::new();
        }
        let ids: Vec<String> = self.traces_written.iter().map(u64::to_string).collect();
        format!("; wrote the traces of run(s) {}", ids.join(", "))
    }
}

impl Output for RunResult {
    const SCHEMA: &'static str = "skidlab.run/1";

    fn to_text(&self, _markdown: bool) -> String {
        let mut s = String::new();
        let shard = if self.shard == "1/1" {
            String::new()
        } else {
            format!(" (shard {})", self.shard)
        };
        if matches!(self.layout, "rare_event" | "worst_case") {
            let _ = writeln!(
                s,
                "{}: {} runs simulated now ({} on disk before) in {:.1} s; summarize with: skidlab summarize {}",
                self.experiment,
                self.simulated,
                self.skipped,
                self.wall_s,
                crate::text::shell_path(std::path::Path::new(&self.out))
            );
            return s;
        }
        let traces = self.traces_note();
        if self.simulated == 0 && self.complete {
            let what = if traces.is_empty() {
                "; nothing to do".to_string()
            } else {
                traces
            };
            let _ = writeln!(
                s,
                "{}: already complete{shard}, {} runs{what}",
                self.out, self.shard_runs
            );
            return s;
        }
        let _ = writeln!(
            s,
            "{}: {} runs simulated{shard} ({} failed) in {:.1} s, {:.0} runs/s{}{}",
            self.experiment,
            self.simulated,
            self.failed.unwrap_or(0),
            self.wall_s,
            self.runs_per_s.unwrap_or(0.0),
            if self.skipped > 0 {
                format!(", {} already done", self.skipped)
            } else {
                String::new()
            },
            if self.complete {
                format!(" → {}", self.out)
            } else {
                String::new()
            },
        );
        if !traces.is_empty() {
            let _ = writeln!(s, "  {}", traces.trim_start_matches("; "));
        }
        self.controller_lines(&mut s);
        s
    }
}
