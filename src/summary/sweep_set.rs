//! One or more output directories of the same sweep (for example its shards): their manifests,
//! checked to belong together, and the completeness check behind `skidlab check` and the
//! warnings of `summarize`.

use crate::dataset::{self, Cell, DatasetError};
use crate::runner::manifest::{Manifest, ManifestError};
use std::collections::BTreeSet;
use std::path::PathBuf;

/// Errors opening a set of sweep outputs.
#[derive(Debug, thiserror::Error)]
pub enum SweepSetError {
    #[error("{0}: no skidlab manifest (_manifest-*.json) here; is this a `skidlab run` output directory?")]
    NotASweep(PathBuf),
    #[error("these outputs are of different experiments and cannot be merged: {0}")]
    Different(String),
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
}

impl SweepSet {
    /// Open `dirs`, refusing outputs of different experiments (manifest hashes differ).
    pub fn open(dirs: &[PathBuf]) -> Result<SweepSet, SweepSetError> {
        let mut manifests = vec![];
        for d in dirs {
            let m = Manifest::read_all(d)?;
            if m.is_empty() {
                return Err(SweepSetError::NotASweep(d.clone()));
            }
            manifests.extend(m);
        }
        let hashes: BTreeSet<(&str, &str)> = manifests
            .iter()
            .map(|(_, m)| (m.experiment_hash.as_str(), m.experiment_name.as_str()))
            .collect();
        if hashes.len() > 1 {
            let list: Vec<String> = hashes
                .iter()
                .map(|(h, n)| format!("\"{n}\" (hash {h})"))
                .collect();
            return Err(SweepSetError::Different(list.join(" vs ")));
        }
        Ok(SweepSet {
            dirs: dirs.to_vec(),
            manifests,
        })
    }

    /// The first manifest (all describe the same experiment).
    pub fn manifest(&self) -> &Manifest {
        &self.manifests[0].1
    }

    /// All part files.
    pub fn part_files(&self) -> Result<Vec<PathBuf>, SweepSetError> {
        let mut v = vec![];
        for d in &self.dirs {
            v.extend(dataset::part_files(d)?);
        }
        v.sort();
        v.dedup();
        Ok(v)
    }

    /// Read every run id and compare against the sweep's run count.
    pub fn completeness(&self) -> Result<Completeness, SweepSetError> {
        let m = self.manifest();
        let total = m.total_runs;
        let mut seen = vec![0u8; total as usize];
        let mut out_of_range = 0u64;
        let mut rows = 0u64;
        for f in self.part_files()? {
            dataset::for_each_batch(&f, Some(&["run_id"]), |b| {
                let col = b.column(0);
                for r in 0..b.num_rows() {
                    rows += 1;
                    if let Cell::U64(id) = dataset::cell(col.as_ref(), r) {
                        if id < total {
                            seen[id as usize] = seen[id as usize].saturating_add(1);
                        } else {
                            out_of_range += 1;
                        }
                    }
                }
                Ok(())
            })?;
        }
        let missing: Vec<u64> = (0..total).filter(|&i| seen[i as usize] == 0).collect();
        let duplicated: Vec<u64> = (0..total).filter(|&i| seen[i as usize] > 1).collect();
        // Shards: by the shard count most manifests use.
        let mut counts: Vec<u64> = self.manifests.iter().map(|(_, m)| m.shard_count).collect();
        counts.sort();
        let shard_count = counts
            .iter()
            .copied()
            .max_by_key(|c| counts.iter().filter(|x| *x == c).count())
            .unwrap_or(1);
        let present: BTreeSet<u64> = self
            .manifests
            .iter()
            .filter(|(_, m)| m.shard_count == shard_count)
            .map(|(_, m)| m.shard_index)
            .collect();
        let missing_shards: Vec<u64> = (1..=shard_count).filter(|k| !present.contains(k)).collect();
        let incomplete_shards: BTreeSet<u64> = self
            .manifests
            .iter()
            .filter(|(_, m)| m.shard_count == shard_count && m.status != "complete")
            .map(|(_, m)| m.shard_index)
            .collect();
        // Shards to resubmit: any that own a missing run id.
        let shards_with_missing: BTreeSet<u64> = missing
            .iter()
            .map(|&id| crate::runner::Shard::owner(id, shard_count))
            .collect();
        Ok(Completeness {
            total_runs: total,
            rows,
            missing,
            duplicated,
            out_of_range,
            shard_count,
            missing_shards,
            incomplete_shards: incomplete_shards.into_iter().collect(),
            shards_with_missing: shards_with_missing.into_iter().collect(),
        })
    }
}

/// Whether a set of outputs is one complete sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Completeness {
    pub total_runs: u64,
    /// Rows found.
    pub rows: u64,
    /// Run ids with no row.
    pub missing: Vec<u64>,
    /// Run ids with more than one row.
    pub duplicated: Vec<u64>,
    /// Rows whose run id is beyond the sweep's.
    pub out_of_range: u64,
    /// Shard count of the manifests (the most common one).
    pub shard_count: u64,
    /// Shards (1-based) with no manifest.
    pub missing_shards: Vec<u64>,
    /// Shards whose manifest is not "complete".
    pub incomplete_shards: Vec<u64>,
    /// Shards (1-based) owning at least one missing run id: the ones to resubmit.
    pub shards_with_missing: Vec<u64>,
}

impl Completeness {
    /// Every run exactly once.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty() && self.duplicated.is_empty() && self.out_of_range == 0
    }

    /// Human-readable problems, one per line (empty when complete).
    pub fn problems(&self) -> Vec<String> {
        let ids = |v: &[u64]| {
            let head: Vec<String> = v.iter().take(10).map(|i| i.to_string()).collect();
            if v.len() > 10 {
                format!("{}, … ({} in all)", head.join(", "), v.len())
            } else {
                head.join(", ")
            }
        };
        let mut p = vec![];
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
        if !self.missing.is_empty() {
            p.push(format!(
                "{} of {} runs missing: run ids {}",
                self.missing.len(),
                self.total_runs,
                ids(&self.missing)
            ));
            p.push(format!(
                "resubmit shards (of {}): {}",
                self.shard_count,
                ids(&self.shards_with_missing)
            ));
        }
        if !self.duplicated.is_empty() {
            p.push(format!(
                "{} run ids appear more than once: {}",
                self.duplicated.len(),
                ids(&self.duplicated)
            ));
        }
        if self.out_of_range > 0 {
            p.push(format!(
                "{} rows have run ids beyond the sweep's {} runs",
                self.out_of_range, self.total_runs
            ));
        }
        p
    }
}
