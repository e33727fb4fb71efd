//! Whether a sweep's trace files can be trusted: each against the SHA-256 its shard's trace
//! ledger (`_trace-checksums-sKKKKofNNNN.jsonl`) recorded before the file took its name, and
//! each listed trace of a run on disk present. The one account that `check`, the readers that
//! draw traces (`summarize --plots`, `report`) and `--resume` make.
//!
//! A shard's manifest lists the runs it traces ([`Manifest::traces`]). A trace is trusted
//! only when its name is `run-IIIIIIII.parquet`, some shard's manifest lists that run, and the
//! file's bytes hash to what that shard's trace ledger recorded. A listed trace whose run is on
//! disk but whose file is gone is missing (`--resume` rewrites it, as it redoes a chunk). A
//! manifest written before trace checksums lists none (`traces` absent): its directory's
//! traces are counted as unverified, never as corrupt.

use super::ledger::{read_trace_ledger, TraceEntry};
use super::manifest::Manifest;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a trace file cannot be trusted, in the words `check` and the readers print.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TraceProblem {
    #[error("its name is not run-IIIIIIII.parquet: not a skidlab trace (move it out of the traces directory)")]
    BadName,
    #[error("no shard's manifest lists a trace of run {run_id}: not one this sweep's writer wrote (`skidlab run … --resume` moves it aside if the sweep has that run; otherwise move it out)")]
    NotListed { run_id: u64 },
    #[error("no checksum is recorded for it in {ledger} (a trace without a recorded checksum cannot be told from a corrupt one)")]
    NoChecksum { ledger: String },
    #[error(transparent)]
    ContentMismatch(super::ledger::HashMismatch),
    #[error("cannot read it: {0}")]
    Unreadable(String),
}

/// What the traces of a set of directories are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceAccount {
    /// Trace files that passed, sorted.
    pub verified: Vec<PathBuf>,
    /// Trace files that failed, and why.
    pub bad: Vec<(PathBuf, String)>,
    /// Listed traces of runs on disk whose file is not there: (run id, where it belongs).
    pub missing: Vec<(u64, PathBuf)>,
    /// Trace files of directories whose manifests predate trace checksums: read as they are.
    pub unverified: Vec<PathBuf>,
}

impl TraceAccount {
    /// No trace is bad or missing.
    pub fn is_intact(&self) -> bool {
        self.bad.is_empty() && self.missing.is_empty()
    }

    /// The trace files a reader may draw: verified, then unverified (old directories).
    pub fn readable(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self
            .verified
            .iter()
            .chain(&self.unverified)
            .cloned()
            .collect();
        v.sort();
        v
    }

    /// What is wrong, one sentence each.
    pub fn problems(&self) -> Vec<String> {
        let mut p: Vec<String> = self
            .bad
            .iter()
            .map(|(f, why)| format!("trace {}: {why}", f.display()))
            .collect();
        p.extend(self.missing.iter().map(|(id, f)| {
            format!(
                "trace of run {id} missing: {} is gone, though its shard's manifest lists it and the run is on disk; `skidlab run … --resume` rewrites it",
                f.display()
            )
        }));
        p
    }

    /// What a reader should know of traces that are not wrong but not checked either.
    pub fn notes(&self) -> Vec<String> {
        if self.unverified.is_empty() {
            return vec![];
        }
        vec![format!(
            "{} trace file(s) were written before trace checksums, so their bytes are not verified (`skidlab run … --resume` rewrites them with checksums)",
            self.unverified.len()
        )]
    }
}

/// The run id a trace file's name claims: `run-IIIIIIII.parquet`.
pub fn parse_trace_name(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("run-")?.strip_suffix(".parquet")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Verify the trace file `path` against the ledger entry recorded for it (`None`: none is, in
/// `ledger_file`).
pub fn verify_trace(
    path: &Path,
    entry: Option<&TraceEntry>,
    ledger_file: &str,
) -> Result<(), TraceProblem> {
    let Some(entry) = entry else {
        return Err(TraceProblem::NoChecksum {
            ledger: ledger_file.to_string(),
        });
    };
    let m = super::ledger::recorded_mismatch(path, &entry.sha256, entry.bytes)
        .map_err(|e| TraceProblem::Unreadable(e.to_string()))?;
    match m {
        None => Ok(()),
        Some(m) => Err(TraceProblem::ContentMismatch(m)),
    }
}

/// A listed trace: its shard's manifest, ledger entry and ledger file.
struct Listed<'m> {
    manifest: &'m Manifest,
    entry: Option<TraceEntry>,
    ledger_file: String,
}

/// Account for the traces of `dir` against the manifests there. `on_disk(m, j)` says whether
/// the shard-local run `j` of `m`'s shard is held by a verified part (only then is a listed
/// trace missing when its file is gone).
pub fn account_dir(
    dir: &Path,
    manifests: &[&Manifest],
    on_disk: impl Fn(&Manifest, u64) -> bool,
    out: &mut TraceAccount,
) -> std::io::Result<()> {
    let mut listed: BTreeMap<u64, Listed> = BTreeMap::new();
    let legacy = manifests.iter().any(|m| m.traces.is_none());
    for m in manifests {
        let Some(ids) = &m.traces else { continue };
        let ledger = read_trace_ledger(dir, &m.shard_name())?;
        for &id in ids {
            listed.insert(
                id,
                Listed {
                    manifest: m,
                    entry: ledger.get(&id).cloned(),
                    ledger_file: m.shard_name().trace_ledger_file(),
                },
            );
        }
    }
    let files = super::dataset::trace_files(dir);
    for f in &files {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let in_current_dir = f.parent() == Some(dir.join(super::layout::TRACES_DIR).as_path());
        let verdict = match parse_trace_name(name) {
            // Older layouts' traces (schemas 2 and 3 kept them in traces/) were never listed.
            _ if legacy || !in_current_dir => {
                out.unverified.push(f.clone());
                continue;
            }
            None => Err(TraceProblem::BadName),
            Some(id) => match listed.get(&id) {
                None => Err(TraceProblem::NotListed { run_id: id }),
                Some(l) => verify_trace(f, l.entry.as_ref(), &l.ledger_file),
            },
        };
        match verdict {
            Ok(()) => out.verified.push(f.clone()),
            Err(why) => out.bad.push((f.clone(), why.to_string())),
        }
    }
    for (id, l) in &listed {
        let path = super::layout::trace_path(dir, *id);
        let on = l
            .manifest
            .local_index(*id)
            .is_some_and(|j| on_disk(l.manifest, j));
        if on && !files.contains(&path) {
            out.missing.push((*id, path));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_names_parse_and_reject_lookalikes() {
        assert_eq!(parse_trace_name("run-00000042.parquet"), Some(42));
        assert_eq!(parse_trace_name("run-123456789.parquet"), Some(123_456_789));
        for bad in [
            "run-.parquet",
            "run-00000042.csv",
            "run-0x2a.parquet",
            "copy.parquet",
            "run--1.parquet",
        ] {
            assert_eq!(parse_trace_name(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_trace_verifies_against_its_entry_and_nothing_else() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("run-00000001.parquet");
        std::fs::write(&p, b"trace bytes").unwrap();
        let (sha256, bytes) = super::super::ledger::sha256_file(&p).unwrap();
        let entry = TraceEntry {
            run_id: 1,
            file: "run-00000001.parquet".into(),
            sha256,
            bytes,
            rows: 1,
        };
        assert_eq!(verify_trace(&p, Some(&entry), "L"), Ok(()));
        assert!(matches!(
            verify_trace(&p, None, "L"),
            Err(TraceProblem::NoChecksum { .. })
        ));
        std::fs::write(&p, b"trace bytez").unwrap();
        assert!(matches!(
            verify_trace(&p, Some(&entry), "L"),
            Err(TraceProblem::ContentMismatch(_))
        ));
    }
}
