//! One or more output directories of the same sweep (for example its shards): their manifests,
//! checked to belong together, and the completeness check behind `skidlab check` and the
//! warnings of `summarize`.

use crate::store::dataset::{self, DatasetError};
use crate::store::integrity::{self, Verify};
use crate::store::manifest::{Manifest, ManifestError};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

pub use super::completeness::{Completeness, Overlap};

/// Errors opening a set of sweep outputs.
#[derive(Debug, thiserror::Error)]
pub enum SweepSetError {
    /// The directory, and what it holds instead ([`crate::store::layout::describe_without_manifest`]).
    #[error("{0}: no skidlab manifest (_manifest-*.json) here; {1}")]
    NotASweep(PathBuf, String),
    #[error("these outputs are of different experiments and cannot be merged: {0}")]
    Different(String),
    /// The same experiment split two ways: its shards cannot be put together.
    #[error("these outputs are of one experiment split into different shard counts, so their shards do not fit together: {0}; summarize the directories of one split (or rerun the missing shards with the same --shard K/N)")]
    ShardCounts(String),
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
}

/// The directories and manifests of one sweep.
#[derive(Debug, Clone)]
pub struct SweepSet {
    pub dirs: Vec<PathBuf>,
    /// Every manifest found, with its path.
    pub manifests: Vec<(PathBuf, Manifest)>,
    /// The parts that passed [`SweepSet::verify`], once it has run.
    verified: Option<Vec<PathBuf>>,
    /// The trace files a reader may draw, once [`SweepSet::verify`] has run.
    readable_traces: Option<Vec<PathBuf>>,
    /// Keep one copy of runs held twice (see [`SweepSet::dedupe`]).
    dedupe: bool,
}

impl SweepSet {
    /// Open `dirs`, refusing outputs of different experiments (manifest hashes differ).
    /// A directory named twice (`A` and `./A`, or through a symlink) is read once.
    pub fn open(dirs: &[PathBuf]) -> Result<SweepSet, SweepSetError> {
        let mut manifests = vec![];
        let dirs = super::layout::distinct_dirs(dirs);
        for d in &dirs {
            let m = Manifest::read_all(d)?;
            if m.is_empty() {
                return Err(SweepSetError::NotASweep(
                    d.clone(),
                    super::layout::describe_without_manifest(d),
                ));
            }
            manifests.extend(m);
        }
        // One experiment: one identity. A manifest from before 0.3.0 names its text's hash
        // instead; it belongs with a newer one whose text hash that is.
        let text_hashes: BTreeSet<&str> = manifests
            .iter()
            .filter_map(|(_, m)| m.experiment_text_hash.as_deref())
            .collect();
        let mut identities: Vec<&Manifest> = vec![];
        for (_, m) in &manifests {
            let legacy_match = m.experiment_text_hash.is_none()
                && text_hashes.contains(m.experiment_hash.as_str());
            if !legacy_match
                && !identities
                    .iter()
                    .any(|i| i.experiment_hash == m.experiment_hash)
            {
                identities.push(m);
            }
        }
        if identities.len() > 1 {
            let list: Vec<String> = identities
                .iter()
                .map(|m| format!("\"{}\" (hash {})", m.experiment_name, m.experiment_hash))
                .collect();
            let why = crate::experiment::identity::describe_differences(
                identities[0].experiment_identity.as_ref(),
                identities[1].experiment_identity.as_ref(),
            );
            return Err(SweepSetError::Different(format!(
                "{}{why}",
                list.join(" vs ")
            )));
        }
        Ok(SweepSet {
            dirs,
            manifests,
            verified: None,
            readable_traces: None,
            dedupe: false,
        })
    }

    /// Where the directories hold some run more than once (the same shard written twice, at
    /// one or at two chunk sizes), keep one copy instead of refusing the set: directories in
    /// the order given, parts in name order within each, a part is kept unless one of its runs
    /// is held by a part kept before it. The dropped parts are listed in
    /// [`Completeness::overlapping_parts`].
    pub fn dedupe(mut self, yes: bool) -> SweepSet {
        self.dedupe = yes;
        self
    }

    /// The first manifest (all describe the same experiment).
    pub fn manifest(&self) -> &Manifest {
        &self.manifests[0].1
    }

    /// All part files of the directories (verified or not; see [`SweepSet::verify`]).
    pub fn part_files(&self) -> Result<Vec<PathBuf>, SweepSetError> {
        if let Some(v) = &self.verified {
            return Ok(v.clone());
        }
        let mut v = vec![];
        for d in &self.dirs {
            v.extend(dataset::part_files(d)?);
        }
        v.sort();
        v.dedup();
        Ok(v)
    }

    /// Verify every part file against its shard's manifest and ledger (identity, and with
    /// [`Verify::Full`] the SHA-256 of every byte), and work out which runs are missing. From
    /// then on [`SweepSet::part_files`] returns only the parts that passed, once each.
    /// Memory is proportional to the parts present, not to the runs planned.
    pub fn verify(&mut self, mode: Verify) -> Result<Completeness, SweepSetError> {
        self.verify_except(&BTreeSet::new(), mode)
    }

    /// [`SweepSet::verify`], leaving out the rounds of an adaptive sweep in `known` (ones the
    /// caller verified complete before): their parts are neither checked nor returned by
    /// [`SweepSet::part_files`], and the counts are the other rounds'.
    pub fn verify_except(
        &mut self,
        known: &BTreeSet<u64>,
        mode: Verify,
    ) -> Result<Completeness, SweepSetError> {
        let rounds: BTreeSet<Option<u64>> = self
            .manifests
            .iter()
            .map(|(_, m)| m.shard_name().round)
            .collect();
        let mut verified = vec![];
        let mut parts: Vec<(Option<u64>, Completeness)> = vec![];
        let todo: Vec<Option<u64>> = rounds
            .iter()
            .copied()
            .filter(|r| !r.is_some_and(|r| known.contains(&r)))
            .collect();
        for (i, &round) in todo.iter().enumerate() {
            let c = self.verify_round(round, &rounds, i == 0, mode, &mut verified)?;
            parts.push((round, c));
        }
        verified.sort();
        let traces = self.account_traces(&verified)?;
        let stray_files = self.stray_files()?;
        self.readable_traces = Some(traces.readable());
        self.verified = Some(verified);
        let manifest_notes: Vec<String> = self
            .manifests
            .iter()
            .filter_map(|(p, m)| m.chunk_runs_note(p))
            .collect();
        if parts.len() == 1 && parts[0].0.is_none() {
            let mut c = parts.pop().expect("one").1;
            c.manifest_notes = manifest_notes;
            c.traces = traces;
            c.stray_files = stray_files;
            return Ok(c);
        }
        // An adaptive sweep: the rounds' counts add up; problems are listed per round.
        let mut all = Completeness {
            total_runs: 0,
            rows: 0,
            missing_runs: 0,
            missing_examples: vec![],
            overlapping_parts: vec![],
            deduplicated: self.dedupe,
            bad_parts: vec![],
            unhashed_parts: 0,
            shard_count: 0,
            shard_rows: vec![],
            missing_shards: vec![],
            incomplete_shards: vec![],
            shards_with_missing: vec![],
            by_round: vec![],
            manifest_notes: vec![],
            traces: Default::default(),
            stray_files: vec![],
        };
        for (round, c) in parts {
            all.total_runs += c.total_runs;
            all.rows += c.rows;
            all.missing_runs += c.missing_runs;
            all.missing_examples.extend(&c.missing_examples);
            all.overlapping_parts
                .extend(c.overlapping_parts.iter().cloned());
            all.bad_parts.extend(c.bad_parts.iter().cloned());
            all.unhashed_parts += c.unhashed_parts;
            all.shard_count = all.shard_count.max(c.shard_count);
            all.by_round.push((round.unwrap_or(0), c));
        }
        all.missing_examples.sort();
        all.missing_examples.truncate(10);
        all.manifest_notes = manifest_notes;
        all.traces = traces;
        all.stray_files = stray_files;
        Ok(all)
    }

    /// Files in the directories' `runs/` not named as parts (`part-*.parquet`, which the walk
    /// verifies); temporaries (hidden, `.…tmp`) are never there.
    fn stray_files(&self) -> Result<Vec<PathBuf>, SweepSetError> {
        let mut v = vec![];
        for dir in &self.dirs {
            let h = super::layout::holdings(dir).map_err(|e| DatasetError::Read {
                path: dir.clone(),
                source: Box::new(e),
            })?;
            v.extend(h.run_files.into_iter().filter(|p| {
                !p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(super::layout::is_part_file_name)
            }));
        }
        Ok(v)
    }

    /// The trace files of every directory: verified, bad, missing (a listed trace of a run held
    /// by one of the `verified` parts) or, in directories older than trace checksums,
    /// unverified.
    fn account_traces(
        &self,
        verified: &[PathBuf],
    ) -> Result<crate::store::trace_check::TraceAccount, SweepSetError> {
        let mut out = crate::store::trace_check::TraceAccount::default();
        for dir in &self.dirs {
            let here: Vec<&Manifest> = self
                .manifests
                .iter()
                .filter(|(p, _)| p.parent() == Some(dir.as_path()))
                .map(|(_, m)| m)
                .collect();
            let on_disk = |m: &Manifest, j: u64| {
                let part = super::layout::part_path(dir, &m.shard_name(), j / m.chunk_runs.max(1));
                verified.binary_search(&part).is_ok()
            };
            crate::store::trace_check::account_dir(dir, &here, on_disk, &mut out).map_err(|e| {
                DatasetError::Read {
                    path: dir.clone(),
                    source: Box::new(e),
                }
            })?;
        }
        Ok(out)
    }

    /// The trace files a reader may draw: after [`SweepSet::verify`], those that passed (and
    /// those of directories older than trace checksums); before it, every trace file.
    pub fn trace_files(&self) -> Vec<PathBuf> {
        match &self.readable_traces {
            Some(v) => v.clone(),
            None => self
                .dirs
                .iter()
                .flat_map(|d| dataset::trace_files(d))
                .collect(),
        }
    }

    /// [`SweepSet::verify`] for the shards of one round (`None`: a plain sweep). Parts of an
    /// unknown round are refused with the first group.
    fn verify_round(
        &self,
        round: Option<u64>,
        rounds: &BTreeSet<Option<u64>>,
        first: bool,
        mode: Verify,
        verified: &mut Vec<PathBuf>,
    ) -> Result<Completeness, SweepSetError> {
        let ours: Vec<&(PathBuf, Manifest)> = self
            .manifests
            .iter()
            .filter(|(_, m)| m.shard_name().round == round)
            .collect();
        let total = ours[0].1.total_runs;
        let shard_count = one_shard_count(&ours)?;
        let mut walk = Walk::default();
        let mut seen_dirs = BTreeSet::new();
        for dir in &self.dirs {
            if seen_dirs.insert(dir.clone()) {
                walk.dir(dir, &ours, round, rounds, first, mode)?;
            }
        }
        verified.extend(std::mem::take(&mut walk.verified));
        verified.sort();
        let mut c = walk.completeness(shard_count, total, self.dedupe);
        c.missing_shards = (1..=shard_count)
            .filter(|k| !ours.iter().any(|(_, m)| m.shard_index == *k))
            .collect();
        let incomplete: BTreeSet<u64> = ours
            .iter()
            .filter(|(_, m)| m.status != super::status::Status::Complete)
            .map(|(_, m)| m.shard_index)
            .collect();
        c.incomplete_shards = incomplete.into_iter().collect();
        Ok(c)
    }
}

/// The one shard count of a round's manifests (they must agree).
fn one_shard_count(ours: &[&(PathBuf, Manifest)]) -> Result<u64, SweepSetError> {
    let counts: BTreeSet<u64> = ours.iter().map(|(_, m)| m.shard_count).collect();
    if counts.len() > 1 {
        let list: Vec<String> = ours
            .iter()
            .map(|(p, m)| format!("{} ({} shards)", p.display(), m.shard_count))
            .collect();
        return Err(SweepSetError::ShardCounts(list.join(", ")));
    }
    Ok(*counts.iter().next().unwrap_or(&1))
}

/// What the verification of one round's directories found so far.
#[derive(Default)]
struct Walk {
    /// (shard index) → its first manifest and the runs held by verified parts.
    shards: BTreeMap<u64, (Manifest, Spans)>,
    bad_parts: Vec<(PathBuf, String)>,
    overlapping_parts: Vec<Overlap>,
    unhashed_parts: u64,
    verified: Vec<PathBuf>,
}

/// The runs of one shard held by verified parts: shard-local run indices `lo..hi` → (hi, the
/// part). Disjoint, so a run is counted once whatever chunk sizes the parts were written at.
type Spans = BTreeMap<u64, (u64, PathBuf)>;

/// The kept part whose runs overlap `lo..hi`, if any.
fn overlapping(spans: &Spans, lo: u64, hi: u64) -> Option<&PathBuf> {
    spans
        .range(..hi)
        .next_back()
        .filter(|(_, (end, _))| *end > lo)
        .map(|(_, (_, part))| part)
}

impl Walk {
    /// Verify the parts of round `round` in `dir` against the manifests there.
    fn dir(
        &mut self,
        dir: &Path,
        ours: &[&(PathBuf, Manifest)],
        round: Option<u64>,
        rounds: &BTreeSet<Option<u64>>,
        first: bool,
        mode: Verify,
    ) -> Result<(), SweepSetError> {
        let here: Vec<&Manifest> = ours
            .iter()
            .filter(|(p, _)| p.parent() == Some(dir))
            .map(|(_, m)| m)
            .collect();
        let mut ledgers = BTreeMap::new();
        for m in &here {
            let l = crate::store::ledger::read_ledger(dir, &m.shard_name()).map_err(|e| {
                DatasetError::Read {
                    path: dir.join(m.shard_name().ledger_file()),
                    source: Box::new(e),
                }
            })?;
            ledgers.insert(m.shard_index, l);
        }
        for f in dataset::part_files(dir)? {
            let name = f
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            let parsed = integrity::parse_part_name(&name);
            // Another round's part is that round's to verify (an unknown round's, the first
            // group's to refuse).
            let theirs = match parsed {
                Some((sn, _)) => sn.round != round && (rounds.contains(&sn.round) || !first),
                None => !first,
            };
            if theirs {
                continue;
            }
            match self.claim(&f, parsed, &here, dir) {
                Err(why) => self.bad_parts.push((f, why)),
                Ok(Claim::Overlaps(kept)) => self.overlapping_parts.push(Overlap { part: f, kept }),
                Ok(Claim::Verify(pm, c, span)) => {
                    match integrity::verify_part(&f, pm, c, &ledgers[&pm.shard_index], mode) {
                        Ok(_rows) => {
                            let entry = self.shards.get_mut(&pm.shard_index).expect("claimed");
                            if let Some((lo, hi)) = span {
                                entry.1.insert(lo, (hi, f.clone()));
                            }
                            self.unhashed_parts += (pm.schema_version < 2) as u64;
                            self.verified.push(f);
                        }
                        Err(why) => self.bad_parts.push((f, why.to_string())),
                    }
                }
            }
        }
        for m in &here {
            self.shards
                .entry(m.shard_index)
                .or_insert_with(|| ((*m).clone(), BTreeMap::new()));
        }
        Ok(())
    }

    /// Which manifest and chunk the part `f` belongs to, with its shard-local runs (or the kept
    /// part that holds some of them already), or why it belongs to none.
    fn claim<'m>(
        &mut self,
        f: &Path,
        parsed: Option<(crate::store::manifest::ShardName, u64)>,
        here: &[&'m Manifest],
        dir: &Path,
    ) -> Result<Claim<'m>, String> {
        let Some((sn, c)) = parsed else {
            return Err(
                "its name is not part-sKKKKofNNNN-cCCCCCC.parquet: not a skidlab part".into(),
            );
        };
        let Some(pm) = here.iter().find(|m| m.shard_name() == sn) else {
            return Err(format!(
                "no manifest in its directory accounts for shard {}: it may be another sweep's",
                sn.describe()
            ));
        };
        if pm.schema_version >= 2 && f.parent() != Some(dir.join(dataset::RUNS_DIR).as_path()) {
            return Err(format!(
                "it lies outside {}/, where schema {} keeps its parts: not this sweep's",
                dataset::RUNS_DIR,
                pm.schema_version
            ));
        }
        let entry = self
            .shards
            .entry(sn.index)
            .or_insert_with(|| ((*pm).clone(), BTreeMap::new()));
        // The runs it must hold by its own manifest's chunk size (`None`: no such chunk, which
        // verification reports).
        let span = crate::store::identity::PartIdentity::expected(pm, c).map(|id| {
            let lo = c * id.chunk_runs;
            (lo, lo + id.rows)
        });
        if let Some(kept) = span.and_then(|(lo, hi)| overlapping(&entry.1, lo, hi)) {
            return Ok(Claim::Overlaps(kept.clone()));
        }
        Ok(Claim::Verify(pm, c, span))
    }

    /// Rows and missing runs per shard of `shard_count` (of a `total`-run sweep).
    fn completeness(self, shard_count: u64, total: u64, deduplicated: bool) -> Completeness {
        let mut rows = 0u64;
        let mut missing_runs = 0u64;
        let mut missing_examples = vec![];
        let mut shards_with_missing = BTreeSet::new();
        let mut shard_rows = vec![];
        for k in 1..=shard_count {
            let shard = crate::store::Shard::new(k, shard_count).expect("1 ≤ k ≤ count");
            let Some((sm, spans)) = self.shards.get(&k) else {
                missing_runs += shard.runs(total);
                shards_with_missing.insert(k);
                if missing_examples.len() < 10 {
                    missing_examples
                        .extend((0..shard.runs(total).min(10)).map(|j| shard.run_id(j)));
                }
                continue;
            };
            let present: u64 = spans.iter().map(|(lo, (hi, _))| hi - lo).sum();
            rows += present;
            shard_rows.push((k, present));
            if present < sm.shard_runs {
                missing_runs += sm.shard_runs - present;
                shards_with_missing.insert(k);
                // The first gap's first run ids, as examples.
                let mut lo = 0;
                for (a, (b, _)) in spans {
                    if *a > lo {
                        break;
                    }
                    lo = *b;
                }
                let hi = spans.range(lo..).next().map_or(sm.shard_runs, |(a, _)| *a);
                missing_examples.extend((lo..hi).take(10).map(|j| shard.run_id(j)));
            }
        }
        missing_examples.sort();
        missing_examples.truncate(10);
        Completeness {
            total_runs: total,
            rows,
            missing_runs,
            missing_examples,
            overlapping_parts: self.overlapping_parts,
            deduplicated,
            bad_parts: self.bad_parts,
            unhashed_parts: self.unhashed_parts,
            shard_count,
            shard_rows,
            missing_shards: vec![],
            incomplete_shards: vec![],
            shards_with_missing: shards_with_missing.into_iter().collect(),
            by_round: vec![],
            manifest_notes: vec![],
            traces: Default::default(),
            stray_files: vec![],
        }
    }
}

/// What [`Walk::claim`] decided for a part.
enum Claim<'m> {
    /// Verify it as chunk `.1` of `.0`'s shard, holding shard-local runs `.2`.
    Verify(&'m Manifest, u64, Option<(u64, u64)>),
    /// Some of its runs are held by this kept part already.
    Overlaps(PathBuf),
}
