//! Running an adaptive sweep: each round is an ordinary sweep of the runs the planner gives it
//! ([`crate::adaptive::Design::plan_round`]), written into the same directory under the round's
//! own shard names, so it is sharded, verified and resumed exactly as a plain sweep is.
//!
//! The plan of round `k` is computed from the rows of rounds `0..k` on disk (verified in full),
//! never from memory: a process killed at any point, a `--resume`, or a Slurm job that plans
//! the next round all derive the same plan, and the round's manifests record it (a resume
//! whose plan would differ is refused). `_adaptive.json` keeps the settings, each round's
//! size, and — once no round is needed — the boundary table.

use super::{run_sweep, RunnerError, SweepObserver, SweepOptions, SweepReport};
use crate::adaptive::{Design, RoundPlan, Tallies};
use crate::columns::col;
use crate::experiment::Plan;
use crate::store::adaptive_state::AdaptiveStateError;
use crate::store::dataset::{for_each_row, Cell};
use crate::store::integrity::Verify;
use crate::store::manifest::Manifest;
use crate::store::sweep_set::SweepSet;
use crate::store::Status;
use schemars::JsonSchema;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

pub use crate::store::adaptive_state::{AdaptiveState, RoundSummary};
/// The adaptive state file in a sweep directory.
pub use crate::store::layout::ADAPTIVE_STATE_FILE as STATE_FILE;
/// Format tag of [`STATE_FILE`].
pub use crate::store::layout::ADAPTIVE_STATE_FORMAT as STATE_FORMAT;

/// What comes next in a directory.
#[derive(Clone, Debug, PartialEq)]
pub enum Next {
    /// Round `plan.round` is to run (or to finish).
    Round(RoundPlan),
    /// Every cell is final and no bracket needs a midpoint.
    Done,
}

/// Errors of the adaptive driver.
#[derive(Debug, thiserror::Error)]
pub enum AdaptiveError {
    #[error("the experiment has no [adaptive] section; run it as a plain sweep (without --round)")]
    NotAdaptive,
    #[error("{dir}: round {round} cannot be planned yet: round {missing} is not complete ({why}); finish it first (skidlab run … --round {missing} --resume, every shard)")]
    EarlierRound {
        dir: PathBuf,
        round: u64,
        missing: u64,
        why: String,
    },
    /// `--round R` past the last round: the search ended at `rounds` rounds.
    #[error("{dir}: the adaptive search is done after {rounds} round(s): every cell is final and no bracket needs a midpoint, so there is no round {round} to run; summarize with: skidlab summarize {shown}", shown = crate::text::shell_path(dir))]
    SearchDone {
        dir: PathBuf,
        round: u64,
        rounds: u64,
    },
    #[error("{dir}: {message}")]
    Read { dir: PathBuf, message: String },
    #[error(transparent)]
    Runner(#[from] RunnerError),
}

impl AdaptiveError {
    /// Whether the user can fix it by changing the command.
    pub fn is_usage(&self) -> bool {
        match self {
            AdaptiveError::Runner(e) => e.is_usage(),
            AdaptiveError::NotAdaptive
            | AdaptiveError::EarlierRound { .. }
            | AdaptiveError::SearchDone { .. } => true,
            AdaptiveError::Read { .. } => false,
        }
    }
}

fn design(plan: &Plan) -> Result<&Design, AdaptiveError> {
    plan.layout.adaptive().ok_or(AdaptiveError::NotAdaptive)
}

/// What a directory holds of an adaptive sweep: each round with a manifest, whether it is
/// complete (every shard's manifest says so and every run is in a part verified in full),
/// and the tallies of its rows.
#[derive(Debug, Default)]
struct Scan {
    rounds: Vec<(u64, Result<(), String>)>,
    tallies: std::collections::BTreeMap<u64, Tallies>,
}

impl Scan {
    /// The tallies of rounds `0..before`, summed.
    fn before(&self, before: u64) -> Tallies {
        let mut out = Tallies::new();
        for (_, t) in self.tallies.range(..before) {
            for (k, v) in t {
                let e = out.entry(*k).or_default();
                e.runs += v.runs;
                e.failures += v.failures;
            }
        }
        out
    }
}

/// What one process already knows of a directory: the tallies of the rounds it verified
/// complete, so that a long adaptive run verifies (hashes) each round's parts once, not once
/// per later round. Start with `ScanCache::default()`; pass the same one to every step.
#[derive(Debug, Default)]
pub struct ScanCache {
    complete: std::collections::BTreeMap<u64, Tallies>,
}

fn scan(plan: &Plan, dir: &Path, cache: &mut ScanCache) -> Result<Scan, AdaptiveError> {
    let read = |e: &dyn std::fmt::Display| AdaptiveError::Read {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    };
    if !dir.is_dir() || Manifest::read_all(dir).map_err(|e| read(&e))?.is_empty() {
        return Ok(Scan::default());
    }
    let mut set = SweepSet::open(&[dir.to_path_buf()]).map_err(|e| read(&e))?;
    let known: BTreeSet<u64> = cache.complete.keys().copied().collect();
    let c = set
        .verify_except(&known, Verify::Full)
        .map_err(|e| read(&e))?;
    let rounds: BTreeSet<u64> = set
        .manifests
        .iter()
        .filter_map(|(_, m)| m.shard_name().round)
        .collect();
    let mut out = Scan::default();
    for r in rounds {
        if let Some(t) = cache.complete.get(&r) {
            out.rounds.push((r, Ok(())));
            out.tallies.insert(r, t.clone());
            continue;
        }
        let state = match c.by_round.iter().find(|(k, _)| *k == r) {
            Some((_, rc)) if rc.is_complete() && rc.incomplete_shards.is_empty() => Ok(()),
            Some((_, rc)) => Err(rc.problems().join("; ")),
            None => Err("no account of it".into()),
        };
        out.rounds.push((r, state));
    }
    let names: Vec<&str> = plan.controllers.iter().map(|c| c.name()).collect();
    for part in set.part_files().map_err(|e| read(&e))? {
        let name = part.file_name().unwrap_or_default().to_string_lossy();
        let Some(round) =
            crate::store::integrity::parse_part_name(&name).and_then(|(sn, _)| sn.round)
        else {
            continue;
        };
        let t = out.tallies.entry(round).or_default();
        let cols = [col::GRID_INDEX, col::CONTROLLER, col::FAILED];
        for_each_row(&part, &cols, |row| {
            let [Cell::U64(g), Cell::Str(c), Cell::Bool(f)] = row else {
                return Ok(());
            };
            let Some(ci) = names.iter().position(|n| n == c) else {
                return Ok(());
            };
            let e = t.entry((*g, ci as u64)).or_default();
            e.runs += 1;
            e.failures += *f as u64;
            Ok(())
        })
        .map_err(|e| read(&e))?;
    }
    for (r, state) in &out.rounds {
        if state.is_ok() && !cache.complete.contains_key(r) {
            let t = out.tallies.get(r).cloned().unwrap_or_default();
            cache.complete.insert(*r, t);
        }
    }
    Ok(out)
}

/// The tallies of rounds `0..before` from the verified parts in `dir`.
pub fn tallies(plan: &Plan, dir: &Path, before: u64) -> Result<Tallies, AdaptiveError> {
    Ok(scan(plan, dir, &mut ScanCache::default())?.before(before))
}

/// Round `round`'s plan from a scan; rounds `0..round` must be complete.
fn plan_from(plan: &Plan, dir: &Path, s: &Scan, round: u64) -> Result<Next, AdaptiveError> {
    let d = design(plan)?;
    for k in 0..round {
        let why = match s.rounds.iter().find(|(r, _)| *r == k) {
            // Rounds 0..k are complete: if round k needs no runs, the search ended there.
            None if d.plan_round(k, &s.before(k)).cells.is_empty() => {
                return Err(AdaptiveError::SearchDone {
                    dir: dir.to_path_buf(),
                    round,
                    rounds: k,
                });
            }
            None => "it has not started".to_string(),
            Some((_, Err(why))) => why.clone(),
            Some((_, Ok(()))) => continue,
        };
        return Err(AdaptiveError::EarlierRound {
            dir: dir.to_path_buf(),
            round,
            missing: k,
            why,
        });
    }
    let rp = d.plan_round(round, &s.before(round));
    Ok(if rp.cells.is_empty() {
        Next::Done
    } else {
        Next::Round(rp)
    })
}

/// The plan of round `round`, which needs rounds `0..round` complete in `dir`.
pub fn plan_round(plan: &Plan, dir: &Path, round: u64) -> Result<Next, AdaptiveError> {
    plan_from(
        plan,
        dir,
        &scan(plan, dir, &mut ScanCache::default())?,
        round,
    )
}

/// The round `dir` is at: the first unfinished round, else the one after the last complete
/// round (0 in a fresh directory).
fn current_round(s: &Scan) -> u64 {
    match s.rounds.iter().find(|(_, st)| st.is_err()) {
        Some((r, _)) => *r,
        None => s.rounds.last().map_or(0, |(r, _)| r + 1),
    }
}

/// Write `_adaptive.json`: every round planned up to the current one (each re-planned from
/// the rows on disk, so the file is a pure function of them), with the boundary table when no
/// round is needed. Returns the state and what comes next.
pub fn write_state(
    plan: &Plan,
    dir: &Path,
    cache: &mut ScanCache,
) -> Result<(AdaptiveState, Next), AdaptiveError> {
    let d = design(plan)?;
    let s = scan(plan, dir, cache)?;
    let current = current_round(&s);
    let next = plan_from(plan, dir, &s, current)?;
    let mut rounds = vec![];
    let mut seen: BTreeSet<(u64, u64)> = BTreeSet::new();
    let mut planned = 0;
    let upto = current + matches!(next, Next::Round(_)) as u64;
    for k in 0..upto {
        let rp = match &next {
            Next::Round(rp) if rp.round == k => rp.clone(),
            _ => d.plan_round(k, &s.before(k)),
        };
        let new_cells = rp
            .cells
            .iter()
            .filter(|c| seen.insert((c.grid_index, c.controller)))
            .count() as u64;
        planned += rp.runs();
        rounds.push(RoundSummary {
            round: k,
            cells: rp.cells.len() as u64,
            new_cells,
            runs: rp.runs(),
        });
    }
    let done = next == Next::Done;
    let state = AdaptiveState {
        format: STATE_FORMAT.into(),
        experiment_name: plan.name.clone(),
        experiment_hash: plan.hash.clone(),
        settings: d.settings.clone(),
        rounds,
        status: if done {
            Status::Complete
        } else {
            Status::Running
        },
        planned_runs: planned,
        boundaries: if done {
            d.boundaries(&s.before(current))
        } else {
            vec![]
        },
    };
    crate::store::adaptive_state::write(dir, &state).map_err(|e| match e {
        AdaptiveStateError::Write(w) => AdaptiveError::Runner(w.into()),
        e => AdaptiveError::Read {
            dir: dir.to_path_buf(),
            message: e.to_string(),
        },
    })?;
    Ok((state, next))
}

/// Where an adaptive sweep stands, worked out from the verified rows on disk (not from
/// `_adaptive.json`, which a kill between rounds leaves behind): what `check` reports and
/// what marks `summarize`'s and `report`'s tables provisional.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Progress {
    /// Rounds whose every run is present in verified parts.
    pub rounds_complete: u64,
    /// The round to run (or to finish) next, with its cells and runs; `None` once the search
    /// is done.
    pub next_round: Option<NextRound>,
    /// Cells with runs whose state is final (decided, narrow enough, or at `max_replicates`).
    pub final_cells: u64,
    /// Cells with runs that will get more.
    pub open_cells: u64,
    /// No round is needed: every cell is final and no bracket needs a midpoint.
    pub done: bool,
}

/// The round an unfinished adaptive sweep runs next.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct NextRound {
    pub round: u64,
    /// Cells given runs in it.
    pub cells: u64,
    /// Its runs (all of them, whether some are on disk already or not).
    pub runs: u64,
}

impl Progress {
    /// One line, as `check` and the warnings print it.
    pub fn describe(&self) -> String {
        let cells = format!("{} cells final, {} open", self.final_cells, self.open_cells);
        match &self.next_round {
            None => format!(
                "adaptive search done after {} rounds ({cells})",
                self.rounds_complete
            ),
            Some(n) => format!(
                "adaptive search not finished: {} rounds complete, round {} to run next ({} cells, {} runs); {cells}; finish with `skidlab run … --resume`",
                self.rounds_complete, n.round, n.cells, n.runs
            ),
        }
    }
}

/// Where the adaptive sweep in `dir` stands (see [`Progress`]).
pub fn progress(plan: &Plan, dir: &Path) -> Result<Progress, AdaptiveError> {
    let d = design(plan)?;
    let s = scan(plan, dir, &mut ScanCache::default())?;
    let current = current_round(&s);
    let next = plan_from(plan, dir, &s, current)?;
    let all = s.before(u64::MAX);
    let final_cells = all.values().filter(|t| d.state(**t).is_final()).count() as u64;
    Ok(Progress {
        rounds_complete: s.rounds.iter().filter(|(_, st)| st.is_ok()).count() as u64,
        next_round: match &next {
            Next::Done => None,
            Next::Round(rp) => Some(NextRound {
                round: rp.round,
                cells: rp.cells.len() as u64,
                runs: rp.runs(),
            }),
        },
        final_cells,
        open_cells: all.len() as u64 - final_cells,
        done: next == Next::Done,
    })
}

/// Read `_adaptive.json`, if the directory has one.
pub fn read_state(dir: &Path) -> Result<Option<AdaptiveState>, AdaptiveError> {
    crate::store::adaptive_state::read(dir).map_err(|e| AdaptiveError::Read {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    })
}

/// Refuse, unless `--resume`, a directory that holds a sweep already.
pub fn check_fresh(plan: &Plan, opts: &SweepOptions) -> Result<(), AdaptiveError> {
    let dir = &opts.out_dir;
    if opts.resume || !dir.is_dir() {
        return Ok(());
    }
    let manifests = Manifest::read_all(dir).map_err(RunnerError::from)?;
    if let Some((_, m)) = manifests.first() {
        return Err(RunnerError::Exists {
            dir: dir.clone(),
            shard: m.shard_name().describe(),
            name: plan.name.clone(),
            status: m.status,
        }
        .into());
    }
    Ok(())
}

/// One step of an adaptive sweep: plan the next round in `opts.out_dir` (or round `round`),
/// record it in `_adaptive.json`, and run `opts.shard` of it. `Ok(None)` when no round is
/// needed (the state file then holds the boundaries).
pub fn run_round(
    plan: &Plan,
    opts: &SweepOptions,
    round: Option<u64>,
    cache: &mut ScanCache,
    obs: &dyn SweepObserver,
    interrupt: &AtomicBool,
) -> Result<Option<(RoundPlan, SweepReport)>, AdaptiveError> {
    let (next, state) = match round {
        // A job array's task: the planner job keeps the state file.
        Some(r) => (plan_round(plan, &opts.out_dir, r)?, None),
        None => {
            let (state, next) = write_state(plan, &opts.out_dir, cache)?;
            (next, Some(state))
        }
    };
    let Next::Round(rp) = next else {
        return Ok(None);
    };
    if let Some(state) = state {
        let seen: u64 = state.rounds.iter().map(|r| r.new_cells).sum();
        let worst = design(plan)?.estimate_runs().0;
        obs.on_round_start(
            &rp,
            &super::RoundOutlook {
                cells_seen: seen,
                decided_cells: seen.saturating_sub(rp.cells.len() as u64),
                planned_runs: state.planned_runs,
                worst_case_remaining: worst.saturating_sub(state.planned_runs),
            },
        );
    }
    let o = SweepOptions {
        round: Some(rp.clone()),
        ..opts.clone()
    };
    // Rounds after the first always find earlier rounds on disk: resuming is the normal case.
    let report = run_sweep(plan, &SweepOptions { resume: true, ..o }, obs, interrupt)?;
    Ok(Some((rp, report)))
}

/// What [`run_adaptive`] did.
#[derive(Debug)]
pub struct AdaptiveRun {
    /// Each round run now, with its report (in order).
    pub rounds: Vec<(RoundPlan, SweepReport)>,
    /// No round is needed any more: the search is decided (the state file holds the
    /// boundaries). False when stopped, or after the one round asked for.
    pub decided: bool,
}

impl AdaptiveRun {
    /// Whether a signal stopped the last round.
    pub fn interrupted(&self) -> bool {
        self.rounds.last().is_some_and(|(_, r)| r.interrupted)
    }
}

/// The one round loop of an adaptive sweep: run (or resume) it into `opts.out_dir`, round after
/// round, until no round is needed or `interrupt` is set; or, with `only_round`, run
/// `opts.shard` of that round alone (a job array's task). After each round the observer's
/// [`SweepObserver::on_round`] sees its plan and report.
pub fn run_adaptive(
    plan: &Plan,
    opts: &SweepOptions,
    only_round: Option<u64>,
    obs: &dyn SweepObserver,
    interrupt: &AtomicBool,
) -> Result<AdaptiveRun, AdaptiveError> {
    design(plan)?;
    if only_round.is_none() {
        check_fresh(plan, opts)?;
    }
    let mut rounds = vec![];
    let mut cache = ScanCache::default();
    loop {
        let Some((rp, report)) = run_round(plan, opts, only_round, &mut cache, obs, interrupt)?
        else {
            return Ok(AdaptiveRun {
                rounds,
                decided: true,
            });
        };
        obs.on_round(&rp, &report);
        let stop = report.interrupted || !report.complete || only_round.is_some();
        rounds.push((rp, report));
        if stop {
            return Ok(AdaptiveRun {
                rounds,
                decided: false,
            });
        }
    }
}
