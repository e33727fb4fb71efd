//! What a sweep and its output writer share: the options, the observer that hears of its
//! progress, the report it ends with, and the per-controller tallies of both. Apart from the
//! sweep ([`super::sweep`]) so that the writer ([`super::output`]) uses these without it.

use crate::experiment::Plan;
use crate::store::layout::ShardName;
use crate::store::Shard;
use std::path::PathBuf;

/// Runs per part file unless told otherwise (`--chunk-runs`).
pub const DEFAULT_CHUNK_RUNS: u64 = 2048;

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    pub out_dir: PathBuf,
    pub shard: Shard,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// Finish an interrupted sweep in `out_dir` (or start it if there is none).
    pub resume: bool,
    /// Runs per part file (ignored on resume: the manifest's value is kept).
    pub chunk_runs: u64,
    /// Extra run ids to trace (besides the plan's `traces`).
    pub traces: Vec<u64>,
    /// In an adaptive sweep: the round to run, whose planned runs replace the plan's ids.
    pub round: Option<crate::adaptive::RoundPlan>,
}

impl SweepOptions {
    /// Defaults: whole sweep, all cores, 2048 runs per part.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        SweepOptions {
            out_dir: out_dir.into(),
            shard: Shard::ALL,
            threads: None,
            resume: false,
            chunk_runs: DEFAULT_CHUNK_RUNS,
            traces: vec![],
            round: None,
        }
    }

    /// The name of the shard these options run.
    pub fn shard_name(&self) -> ShardName {
        ShardName {
            round: self.round.as_ref().map(|r| r.round),
            index: self.shard.index,
            count: self.shard.count,
        }
    }

    /// Runs of the sweep (or of the round) these options run, before sharding.
    pub fn total_runs(&self, plan: &Plan) -> u64 {
        self.round
            .as_ref()
            .map_or_else(|| plan.total_runs(), |r| r.runs())
    }
}

/// What a shard holds when its runs start.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StartInfo {
    /// Runs in this shard.
    pub shard_runs: u64,
    /// Runs already on disk (resume), verified.
    pub already_done: u64,
    /// Failed runs among those, per controller (every controller of the plan, in its order).
    pub failed_on_disk: Vec<(String, u64)>,
}

impl StartInfo {
    pub(super) fn of(shard_runs: u64, already_done: u64, on_disk: &[ControllerTally]) -> StartInfo {
        StartInfo {
            shard_runs,
            already_done,
            failed_on_disk: on_disk
                .iter()
                .map(|t| (t.controller.clone(), t.failures))
                .collect(),
        }
    }
}

/// Where an adaptive search stands as a round starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RoundOutlook {
    /// Cells given runs in some round so far, this one included.
    pub cells_seen: u64,
    /// Of those, the cells this round gives no runs: decided.
    pub decided_cells: u64,
    /// Runs of every round so far, this one included.
    pub planned_runs: u64,
    /// The most runs the rest of the search can still take after this round (its worst case,
    /// [`crate::adaptive::Design::estimate_runs`], less what is planned).
    pub worst_case_remaining: u64,
}

/// Progress callbacks, all optional with no-op defaults (argmin's observers are the model).
/// `on_run` is called from worker threads, `on_part` from the writer thread.
pub trait SweepObserver: Sync {
    /// Before the first run.
    fn on_start(&self, _info: &StartInfo) {}
    /// After each run simulated now.
    fn on_run(&self, _controller: &str, _failed: bool) {}
    /// After part `chunk` (of `rows` runs) is on disk.
    fn on_part(&self, _chunk: u64, _rows: u64) {}
    /// After a round of an adaptive sweep ran (or was stopped), with its report: once per round
    /// of [`run_adaptive`](super::adaptive::run_adaptive), after that round's `on_start`, `on_run`s and `on_part`s.
    fn on_round(&self, _round: &crate::adaptive::RoundPlan, _report: &SweepReport) {}
    /// Before a round of an adaptive sweep starts (before its `on_start`): its plan and where
    /// the search stands.
    fn on_round_start(&self, _round: &crate::adaptive::RoundPlan, _outlook: &RoundOutlook) {}
}

/// The no-op observer.
#[derive(Debug)]
pub struct Quiet;
impl SweepObserver for Quiet {}

/// What a sweep did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepReport {
    pub shard_runs: u64,
    /// Runs per part file of the shard (a resume keeps the one it began with).
    pub chunk_runs: u64,
    /// Runs found already on disk (resume).
    pub skipped: u64,
    /// Runs simulated now.
    pub simulated: u64,
    /// Failed runs among those simulated now.
    pub failed: u64,
    /// Whether the shard is complete.
    pub complete: bool,
    /// Stopped early by the interrupt flag.
    pub interrupted: bool,
    pub wall_s: f64,
    /// Per controller, over the runs simulated now: (name, runs, failures, mean RMS error of
    /// the runs that did not fail).
    pub by_controller: Vec<ControllerTally>,
    /// Per controller, over the runs already on disk when it started (resume).
    pub on_disk: Vec<ControllerTally>,
    /// Parts that failed verification on resume and were moved aside (then redone): (from,
    /// to, why).
    pub moved_aside: Vec<(PathBuf, PathBuf, String)>,
    /// Traces of runs already on disk that were missing or failed verification on resume (or
    /// newly asked for with `--trace`), simulated and written again, by run id.
    pub traces_rewritten: Vec<u64>,
    /// Trace files that failed verification on resume and were moved aside (then rewritten):
    /// (from, to, why).
    pub traces_moved_aside: Vec<(PathBuf, PathBuf, String)>,
    /// What was repaired in the shard's manifest on resume (see
    /// [`Manifest::chunk_runs_note`](crate::store::manifest::Manifest::chunk_runs_note)).
    pub manifest_notes: Vec<String>,
}

/// Running totals for one controller.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControllerTally {
    pub controller: String,
    pub runs: u64,
    pub failures: u64,
    /// Failures whose failing window began at the rule's first scored instant (start-up
    /// transients, perhaps: `failed_at_start` in the rows).
    pub failed_at_start: u64,
    pub rms_sum: f64,
}

impl ControllerTally {
    /// The tallies of `a` and `b` together, by controller (in `a`'s order, then `b`'s others).
    pub fn sum(a: &[ControllerTally], b: &[ControllerTally]) -> Vec<ControllerTally> {
        let mut out = a.to_vec();
        for t in b {
            match out.iter_mut().find(|o| o.controller == t.controller) {
                Some(o) => {
                    o.runs += t.runs;
                    o.failures += t.failures;
                    o.failed_at_start += t.failed_at_start;
                    o.rms_sum += t.rms_sum;
                }
                None => out.push(t.clone()),
            }
        }
        out
    }

    /// An empty tally per controller of `plan`.
    pub fn for_plan(plan: &Plan) -> Vec<ControllerTally> {
        plan.controllers
            .iter()
            .map(|c| ControllerTally {
                controller: c.name().into(),
                ..Default::default()
            })
            .collect()
    }

    /// Mean RMS error of the runs that did not fail (NaN if none).
    pub fn mean_rms(&self) -> f64 {
        let ok = self.runs - self.failures;
        if ok == 0 {
            f64::NAN
        } else {
            self.rms_sum / ok as f64
        }
    }
}

/// A chunk already on disk.
pub(super) struct DoneChunk {
    pub(super) rows: u64,
    /// Its runs, failures and RMS sums, per controller.
    pub(super) tallies: Vec<ControllerTally>,
}
