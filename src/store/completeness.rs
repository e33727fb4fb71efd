//! Whether a set of sweep outputs is one complete, intact sweep: what [`super::sweep_set`]'s
//! verification walk found (runs missing, parts bad or overlapping, shards unfinished, an
//! adaptive search's rounds), and the sentences `check`, `summarize` and `report` print of it.

use crate::store::dataset;
use std::path::{Path, PathBuf};

/// A part holding runs that another, kept, part holds too.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlap {
    /// The part left out.
    pub part: PathBuf,
    /// The kept part it overlaps (the first such).
    pub kept: PathBuf,
}

/// Whether a set of outputs is one complete, intact sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Completeness {
    pub total_runs: u64,
    /// Rows in the parts that passed verification.
    pub rows: u64,
    /// Runs with no verified row.
    pub missing_runs: u64,
    /// Up to ten of the missing run ids, ascending.
    pub missing_examples: Vec<u64>,
    /// Part files holding runs that a part verified before them holds too (a shard written
    /// twice, at one chunk size or at two): left out of the rows.
    pub overlapping_parts: Vec<Overlap>,
    /// The set was opened with [`SweepSet::dedupe`](super::sweep_set::SweepSet::dedupe): overlapping parts were left out on
    /// purpose and do not make it incomplete.
    pub deduplicated: bool,
    /// Part files that failed verification, and why: corrupt, foreign, or not skidlab's.
    pub bad_parts: Vec<(PathBuf, String)>,
    /// Verified parts without a checksum (written by schema 1, before ledgers existed).
    pub unhashed_parts: u64,
    /// Shard count of the manifests.
    pub shard_count: u64,
    /// (shard index, verified rows) for every shard with a manifest.
    pub shard_rows: Vec<(u64, u64)>,
    /// Shards (1-based) with no manifest.
    pub missing_shards: Vec<u64>,
    /// Shards whose manifest is not "complete".
    pub incomplete_shards: Vec<u64>,
    /// Shards (1-based) owning at least one missing run id: the ones to resubmit.
    pub shards_with_missing: Vec<u64>,
    /// In an adaptive sweep, each round's own account (the shard fields above are then empty
    /// and the counts the rounds' sums).
    pub by_round: Vec<(u64, Completeness)>,
    /// Manifests whose chunk size was taken from their parts (edited), one sentence each
    /// ([`Manifest::chunk_runs_note`](crate::store::manifest::Manifest::chunk_runs_note)).
    pub manifest_notes: Vec<String>,
    /// The traces of every directory (of the whole set, not per round).
    pub traces: crate::store::trace_check::TraceAccount,
    /// Files in a directory's `runs/` that are not named as parts (a copy, notes, a folder):
    /// skidlab's readers skip them, but `DIR/runs` readers (pandas, DuckDB) take them too.
    pub stray_files: Vec<PathBuf>,
}

impl Completeness {
    /// Every run exactly once, in parts that passed verification, and nothing else (or, with
    /// [`SweepSet::dedupe`](super::sweep_set::SweepSet::dedupe), one chosen copy of each).
    pub fn is_complete(&self) -> bool {
        self.missing_runs == 0
            && !self.is_over_complete()
            && self.bad_parts.is_empty()
            && self.traces.is_intact()
            && self.stray_files.is_empty()
    }

    /// Some run is held more than once and no copy was chosen ([`SweepSet::dedupe`](super::sweep_set::SweepSet::dedupe)): the
    /// set cannot be summarised as it is.
    pub fn is_over_complete(&self) -> bool {
        !self.deduplicated && !self.overlapping_parts.is_empty()
    }

    /// Which directories hold runs another holds too: (left-out part's directory, kept part's
    /// directory, parts), in order of first appearance.
    pub fn overlapping_dirs(&self) -> Vec<(PathBuf, PathBuf, usize)> {
        let sweep_dir = |p: &Path| {
            let d = p.parent().unwrap_or(Path::new("."));
            if d.file_name().is_some_and(|n| n == dataset::RUNS_DIR) {
                d.parent().unwrap_or(d).to_path_buf()
            } else {
                d.to_path_buf()
            }
        };
        let mut v: Vec<(PathBuf, PathBuf, usize)> = vec![];
        for o in &self.overlapping_parts {
            let key = (sweep_dir(&o.part), sweep_dir(&o.kept));
            match v.iter_mut().find(|(a, b, _)| (a, b) == (&key.0, &key.1)) {
                Some(e) => e.2 += 1,
                None => v.push((key.0, key.1, 1)),
            }
        }
        v
    }

    /// What the reader should know of a set that verified: manifests repaired from their
    /// parts, and what `--dedupe` left out (one line per pair of directories).
    pub fn notes(&self) -> Vec<String> {
        let mut notes = self.manifest_notes.clone();
        notes.extend(self.traces.notes());
        if self.deduplicated {
            notes.extend(self.dedupe_notes());
        }
        notes
    }

    /// What `--dedupe` left out, one line per pair of directories.
    fn dedupe_notes(&self) -> Vec<String> {
        self.overlapping_dirs()
            .into_iter()
            .map(|(a, b, n)| {
                format!(
                    "--dedupe: left out {n} part file(s) of {} whose runs {} holds (first directory named wins)",
                    a.display(),
                    b.display()
                )
            })
            .collect()
    }

    /// Whether some part failed verification (corrupt, foreign, not skidlab's).
    pub fn is_corrupt(&self) -> bool {
        !self.bad_parts.is_empty()
    }

    /// Human-readable problems, one per line (empty when complete): the runs', then the
    /// traces'.
    pub fn problems(&self) -> Vec<String> {
        let mut p = self.run_problems();
        p.extend(self.traces.problems());
        p.extend(self.stray_files.iter().map(|f| {
            format!(
                "{}: not a part of this sweep (pandas, polars or DuckDB reading DIR/runs would take it as rows): move it out of runs/",
                f.display()
            )
        }));
        p
    }

    /// What is wrong with the runs (per round in an adaptive sweep).
    fn run_problems(&self) -> Vec<String> {
        let ids = |v: &[u64]| {
            let head: Vec<String> = v.iter().take(10).map(|i| i.to_string()).collect();
            if v.len() > 10 {
                format!("{}, … ({} in all)", head.join(", "), v.len())
            } else {
                head.join(", ")
            }
        };
        let mut p = vec![];
        if !self.by_round.is_empty() {
            for (r, c) in &self.by_round {
                p.extend(
                    c.run_problems()
                        .into_iter()
                        .map(|x| format!("round {r}: {x}")),
                );
            }
            return p;
        }
        if self.is_over_complete() {
            let pairs: Vec<String> = self
                .overlapping_dirs()
                .into_iter()
                .map(|(a, b, n)| {
                    format!(
                        "{} repeats runs of {} ({n} part files)",
                        a.display(),
                        b.display()
                    )
                })
                .collect();
            p.push(format!(
                "over-complete: {} part files hold runs already present in another part, so those runs would be counted twice: {}; name each shard's directory once, or pass --dedupe to keep the copy of the directory named first",
                self.overlapping_parts.len(),
                pairs.join("; ")
            ));
        }
        for (f, why) in &self.bad_parts {
            p.push(format!("{}: {why}", f.display()));
        }
        if !self.missing_shards.is_empty() {
            p.push(format!(
                "missing shards (of {}): {}",
                self.shard_count,
                ids(&self.missing_shards)
            ));
        }
        if !self.incomplete_shards.is_empty() {
            p.push(format!(
                "unfinished shards (of {}): {}",
                self.shard_count,
                ids(&self.incomplete_shards)
            ));
        }
        if self.missing_runs > 0 {
            let more = if self.missing_runs > self.missing_examples.len() as u64 {
                ", …"
            } else {
                ""
            };
            p.push(format!(
                "{} of {} runs missing: run ids {}{more}",
                self.missing_runs,
                self.total_runs,
                ids(&self.missing_examples)
            ));
            p.push(format!(
                "resubmit shards (of {}): {}",
                self.shard_count,
                ids(&self.shards_with_missing)
            ));
        }
        p
    }
}
