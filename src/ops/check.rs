//! `check`: is a sweep complete and intact? Verifies every part (or, `Verify::Fast`, footers
//! and identities only) and reports each shard's state.

use crate::store::integrity::Verify;
use crate::store::sweep_set::{Completeness, SweepSet, SweepSetError};
use crate::store::Status;
use schemars::JsonSchema;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `check` found.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct CheckReport {
    pub experiment: Experiment,
    pub schema_version: u32,
    pub total_runs: u64,
    pub verified_runs: u64,
    /// Every run id is present exactly once, in parts that passed verification.
    pub complete: bool,
    /// Some part failed verification.
    pub corrupt: bool,
    /// Parts were hashed (not `--fast`).
    pub hashed: bool,
    pub missing_runs: u64,
    /// The first (up to ten) missing run ids.
    pub missing_run_ids_first: Vec<u64>,
    pub bad_parts: Vec<BadPart>,
    /// Some run is held by two parts (a shard written twice) and no copy was chosen.
    pub over_complete: bool,
    /// Parts left out because a part verified before them holds some of their runs.
    pub overlapping_parts: Vec<OverlappingPart>,
    /// `--dedupe`: one copy of each run was kept on purpose.
    pub deduplicated: bool,
    /// Schema-1 parts, written before checksums (their run ids were checked instead).
    pub unhashed_parts: u64,
    /// Trace files that matched their recorded SHA-256.
    pub verified_traces: u64,
    /// Trace files that failed verification (corrupt, replaced, or not this sweep's), and why.
    pub bad_traces: Vec<BadPart>,
    /// Run ids whose trace a manifest lists and whose run is on disk, but whose file is gone.
    pub missing_traces: Vec<u64>,
    /// Trace files of directories written before trace checksums (read unverified).
    pub unverified_traces: u64,
    /// Files in `runs/` not named as parts: `DIR/runs` readers would take them as rows.
    pub stray_files: Vec<String>,
    pub shard_count: u64,
    pub missing_shards: Vec<u64>,
    pub shards_to_resubmit: Vec<u64>,
    pub shards: Vec<ShardState>,
    /// An adaptive sweep's state: rounds done, the next round, final and open cells (`null`
    /// for a plain sweep). The sweep is complete only once the search is done.
    pub adaptive: Option<crate::exec::adaptive::Progress>,
    /// What is wrong, one sentence each (empty when complete).
    #[serde(skip)]
    pub problems: Vec<String>,
    /// Shard manifests found.
    #[serde(skip)]
    pub manifests: usize,
}

/// The experiment a sweep belongs to.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct Experiment {
    pub name: String,
    pub hash: String,
    pub source: String,
}

/// A part that failed verification, and why.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct BadPart {
    pub file: String,
    pub problem: String,
}

/// A part holding runs that a kept part holds too.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct OverlappingPart {
    pub file: String,
    /// The kept part it overlaps.
    pub overlaps: String,
}

/// One shard's state: what its manifest says and whether a writer holds it now.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct ShardState {
    pub index: u64,
    pub count: u64,
    pub round: Option<u64>,
    pub directory: String,
    pub runs: u64,
    pub verified_runs: u64,
    pub status: Status,
    /// RFC 3339, UTC.
    pub last_write: Option<String>,
    pub last_write_unix_s: u64,
    /// Who holds the shard's lock now (PID, host, start), if anyone.
    pub writer: Option<String>,
}

/// Check the sweep in `dirs` (one sweep's directories, e.g. its shards).
/// With `dedupe`, runs held twice are kept once ([`SweepSet::dedupe`]). An adaptive sweep's
/// experiment is read with `reg`'s laws.
pub fn check(
    dirs: &[PathBuf],
    mode: Verify,
    dedupe: bool,
    reg: &crate::registry::Registry,
) -> Result<CheckReport, CheckError> {
    let mut set = SweepSet::open(dirs)?.dedupe(dedupe);
    let c = set.verify(mode)?;
    let m = set.manifest().clone();
    let mut problems = c.problems();
    let adaptive = adaptive_progress(&set, reg)?;
    if let Some(p) = adaptive.as_ref().filter(|p| !p.done) {
        problems.push(p.describe());
    }
    Ok(CheckReport {
        experiment: Experiment {
            name: m.experiment_name,
            hash: m.experiment_hash,
            source: m.experiment_source,
        },
        schema_version: m.schema_version,
        total_runs: c.total_runs,
        verified_runs: c.rows,
        complete: c.is_complete() && problems.is_empty(),
        corrupt: c.is_corrupt() || !c.traces.bad.is_empty(),
        hashed: mode == Verify::Full,
        missing_runs: c.missing_runs,
        missing_run_ids_first: c.missing_examples.clone(),
        bad_parts: c
            .bad_parts
            .iter()
            .map(|(f, why)| BadPart {
                file: f.display().to_string(),
                problem: why.clone(),
            })
            .collect(),
        over_complete: c.is_over_complete(),
        overlapping_parts: c
            .overlapping_parts
            .iter()
            .map(|o| OverlappingPart {
                file: o.part.display().to_string(),
                overlaps: o.kept.display().to_string(),
            })
            .collect(),
        deduplicated: c.deduplicated,
        unhashed_parts: c.unhashed_parts,
        verified_traces: c.traces.verified.len() as u64,
        bad_traces: c
            .traces
            .bad
            .iter()
            .map(|(f, why)| BadPart {
                file: f.display().to_string(),
                problem: why.clone(),
            })
            .collect(),
        missing_traces: c.traces.missing.iter().map(|(id, _)| *id).collect(),
        unverified_traces: c.traces.unverified.len() as u64,
        stray_files: c
            .stray_files
            .iter()
            .map(|f| f.display().to_string())
            .collect(),
        shard_count: c.shard_count,
        missing_shards: c.missing_shards.clone(),
        shards_to_resubmit: c.shards_with_missing.clone(),
        shards: shard_states(&set, &c),
        adaptive,
        problems: problems.into_iter().chain(c.notes()).collect(),
        manifests: set.manifests.len(),
    })
}

/// Why `check` could not report.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    Set(#[from] SweepSetError),
    #[error(transparent)]
    Adaptive(#[from] crate::exec::adaptive::AdaptiveError),
    #[error("{source_name}: the experiment text in the manifest no longer reads")]
    Experiment {
        source_name: String,
        #[source]
        source: crate::experiment::ExperimentError,
    },
}

/// The adaptive state of `set`'s sweep (`None` for a plain sweep).
pub fn adaptive_progress(
    set: &SweepSet,
    reg: &crate::registry::Registry,
) -> Result<Option<crate::exec::adaptive::Progress>, CheckError> {
    let m = set.manifest();
    if m.round.is_none() {
        return Ok(None);
    }
    let plan =
        crate::experiment::Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg)
            .map_err(|source| CheckError::Experiment {
                source_name: m.experiment_source.clone(),
                source,
            })?;
    if plan.layout.adaptive().is_none() {
        return Ok(None);
    }
    Ok(Some(crate::exec::adaptive::progress(&plan, &set.dirs[0])?))
}

/// Each shard's state, in manifest order.
pub fn shard_states(set: &SweepSet, c: &Completeness) -> Vec<ShardState> {
    set.manifests
        .iter()
        .map(|(path, m)| {
            let dir = path.parent().unwrap_or(Path::new("."));
            let writer = crate::store::lock::lock_holder(&crate::store::layout::shard_lock_path(
                dir,
                &m.shard_name(),
            ));
            // An adaptive sweep accounts for each round's shards apart.
            let c = match m.shard_name().round {
                Some(r) => c
                    .by_round
                    .iter()
                    .find(|(k, _)| *k == r)
                    .map_or(c, |(_, c)| c),
                None => c,
            };
            let verified_runs = c
                .shard_rows
                .iter()
                .find(|(k, _)| *k == m.shard_index)
                .map_or(0, |(_, n)| *n);
            ShardState {
                index: m.shard_index,
                count: m.shard_count,
                round: m.shard_name().round,
                directory: dir.display().to_string(),
                runs: m.shard_runs,
                verified_runs,
                status: m.status,
                last_write: chrono::DateTime::from_timestamp(m.updated_unix_s as i64, 0)
                    .map(|t| t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true)),
                last_write_unix_s: m.updated_unix_s,
                writer: writer.map(|h| h.0),
            }
        })
        .collect()
}

impl CheckReport {
    /// The report as `check` prints it.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "experiment \"{}\" (hash {}): {} verified rows for {} runs in {} shard manifest(s) of {}",
            self.experiment.name,
            self.experiment.hash,
            self.verified_runs,
            self.total_runs,
            self.manifests,
            self.shard_count
        );
        for sh in &self.shards {
            let _ = writeln!(
                s,
                "  {}shard {}/{}: {}/{} runs verified ({}), last write {}, {}",
                sh.round.map_or(String::new(), |r| format!("round {r} ")),
                sh.index,
                sh.count,
                sh.verified_runs,
                sh.runs,
                sh.status,
                sh.last_write.as_deref().unwrap_or("?"),
                match &sh.writer {
                    Some(h) => format!("being written now by {h}"),
                    None => "no writer now".to_string(),
                }
            );
        }
        if self.unhashed_parts > 0 {
            let _ = writeln!(s, "note: {} part(s) were written by schema 1, before checksums; their run ids were checked instead", self.unhashed_parts);
        }
        if !self.hashed {
            s.push_str("note: --fast: footers and identities were checked, contents not hashed\n");
        }
        if self.verified_traces > 0 {
            let _ = writeln!(
                s,
                "{} trace file(s) match their recorded SHA-256",
                self.verified_traces
            );
        }
        if let Some(p) = self.adaptive.as_ref().filter(|p| p.done) {
            let _ = writeln!(s, "{}", p.describe());
        }
        if self.complete {
            s.push_str(
                "complete: every run id is present exactly once, in parts that passed verification\n",
            );
        }
        for p in &self.problems {
            let _ = writeln!(s, "  {p}");
        }
        s
    }
}

impl super::output::Output for CheckReport {
    const SCHEMA: &'static str = "skidlab.check/1";

    fn to_text(&self, _markdown: bool) -> String {
        CheckReport::to_text(self)
    }
}

impl super::output::Output for crate::store::search_state::SearchCheck {
    const SCHEMA: &'static str = "skidlab.check.search/1";

    fn to_text(&self, _markdown: bool) -> String {
        let mut s = format!(
            "{} run of \"{}\" ({}): {} parts, {} runs; {} of {} cells final\n",
            self.kind,
            self.experiment_name,
            crate::store::search_state::status_text(self.status, &self.missing_shards),
            self.parts,
            self.runs,
            self.cells_done,
            self.cells
        );
        for b in &self.bad_parts {
            let _ = writeln!(s, "corrupt: {}: {}", b.file, b.problem);
        }
        if !self.shards_to_resubmit.is_empty() {
            let ids: Vec<String> = self.shards_to_resubmit.iter().map(u64::to_string).collect();
            let count = self.shards.first().map_or(1, |sh| sh.count);
            let _ = writeln!(s, "resubmit shards (of {count}): {}", ids.join(", "));
        }
        if self.complete {
            s.push_str(
                "complete: every part matches its recorded SHA-256 and every cell has its result\n",
            );
        }
        s
    }
}
