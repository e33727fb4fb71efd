//! Whether a part file can be trusted: the one verification that `check`, `summarize`,
//! `replay` and `--resume` make before they read a part, against its shard's manifest
//! ([`super::identity`]) and checksum ledger ([`super::ledger`]), or, with the ledger gone, its
//! own checksum ([`super::row_checksum`]); and moving a part that fails out of the way.
//!
//! A part is trusted only when all of these hold:
//! - its name parses as `part-sKKKKofNNNN-cCCCCCC.parquet` with a chunk inside its shard;
//! - (schema ≥ 2) the shard's ledger `_checksums-sKKKKofNNNN.jsonl` records a SHA-256 for it and
//!   the file's bytes hash to exactly that (skipped by `check --fast`);
//! - its footer reads, and its `skidlab.*` metadata (experiment hash, master seed, shard,
//!   chunk, run-id range, rows, skidlab and schema versions) equals what the manifest implies;
//! - (schema 1, written before identities existed) its `run_id` column is exactly the chunk's
//!   run ids.
//!
//! The ledger line is appended and synced *before* the part's atomic rename, so every part file
//! that exists was recorded first; a crash between the two leaves a ledger line with no file,
//! which only means the chunk is redone. The Parquet writer (parquet-rs 60) does not write page
//! CRCs, so the file hash is the only checksum.

use super::identity::PartIdentity;
use super::ledger::LedgerEntry;
use super::manifest::{Manifest, ManifestError};
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use super::layout::parse_part_name;
pub use super::part_problem::PartProblem;

/// Reading a directory's manifests is the verifier's: a manifest's chunk size is checked
/// against the identities its parts carry ([`chunk_runs_of_parts`]).
impl Manifest {
    /// Every manifest in `dir`, sorted by file name, each with its chunk size checked against
    /// its parts ([`Manifest::chunk_runs_in_file`]).
    pub fn read_all(dir: &Path) -> Result<Vec<(PathBuf, Manifest)>, ManifestError> {
        let mut out = vec![];
        let entries = std::fs::read_dir(dir).map_err(|source| ManifestError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        for e in entries {
            let e = e.map_err(|source| ManifestError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("_manifest-") && name.ends_with(".json") {
                let p = e.path();
                out.push((p.clone(), Manifest::read(&p)?));
            }
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        if !out.is_empty() {
            // Unlistable parts are the verifier's to report; the manifests read as written.
            let mut by_shard: std::collections::BTreeMap<
                super::layout::ShardName,
                Vec<(u64, PathBuf)>,
            > = Default::default();
            for p in super::dataset::part_files(dir).unwrap_or_default() {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if let Some((sn, chunk)) = super::layout::parse_part_name(name) {
                    by_shard.entry(sn).or_default().push((chunk, p));
                }
            }
            for (_, m) in &mut out {
                let parts = by_shard.get(&m.shard_name()).map_or(&[][..], |v| &v[..]);
                if let Some(c) = chunk_runs_of_parts(m, parts) {
                    m.chunk_runs_in_file = Some(m.chunk_runs);
                    m.chunk_runs = c;
                }
            }
        }
        Ok(out)
    }
}

/// How thoroughly to verify parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verify {
    /// Hash every byte and compare the identity (the default of `check`, `summarize`, resume).
    Full,
    /// Footer and identity only (`check --fast`).
    Fast,
}

/// Verify the part file `path`, claimed to be chunk `chunk` of `m`'s shard, against the
/// manifest and (schema ≥ 2) the ledger. Returns its rows, or what is wrong with it.
pub fn verify_part(
    path: &Path,
    m: &Manifest,
    chunk: u64,
    ledger: &BTreeMap<u64, LedgerEntry>,
    mode: Verify,
) -> Result<u64, PartProblem> {
    let Some(want) = PartIdentity::expected(m, chunk) else {
        return Err(PartProblem::NoSuchChunk {
            chunk,
            shard: m.shard_name().describe(),
            shard_runs: m.shard_runs,
            chunk_runs: m.chunk_runs,
        });
    };
    let (kvs, rows, created_by) = read_footer(path)?;
    if m.schema_version >= 2 && mode == Verify::Full {
        match ledger.get(&chunk) {
            Some(entry) => check_sha(path, entry)?,
            None => {
                let file = m.shard_name().ledger_file();
                // The part sits in DIR/runs/, the ledger in DIR.
                let missing = ledger.is_empty()
                    && path
                        .parent()
                        .and_then(Path::parent)
                        .is_some_and(|dir| !dir.join(&file).exists());
                if !missing {
                    return Err(PartProblem::NoChecksum { ledger: file });
                }
                // The whole ledger is gone: a part that records its rows' checksum is checked
                // by it.
                super::row_checksum::check_own_rows(path, (kvs.as_ref(), &created_by), file)?;
            }
        }
    }
    match PartIdentity::from_key_values(kvs.as_ref())? {
        Some(found) => {
            let differences = found.differences(&want);
            if !differences.is_empty() {
                return Err(PartProblem::IdentityDiffers { differences });
            }
        }
        None if m.schema_version >= 2 => return Err(PartProblem::NoIdentity { created_by }),
        None => {}
    }
    if rows != want.rows {
        return Err(PartProblem::WrongRows {
            rows,
            chunk,
            want: want.rows,
        });
    }
    if m.schema_version < 2 && mode == Verify::Full {
        check_run_ids(path, m, chunk)?;
    }
    Ok(rows)
}

/// The chunk size `m`'s shard was written with, by its `parts` ((chunk, path) of the files
/// named as this shard's), where that is not `m.chunk_runs`: an edited manifest would otherwise
/// make every valid part look foreign. `Some` only when no part carries the manifest's value,
/// at least one carries an identity, and every identity there is exactly the one the manifest
/// implies at one other chunk size (the verifier still checks each part's bytes). Reads footers
/// only, and in a consistent shard only the first.
pub fn chunk_runs_of_parts(m: &Manifest, parts: &[(u64, PathBuf)]) -> Option<u64> {
    if m.schema_version < 2 {
        return None;
    }
    let mut found = None;
    for (chunk, path) in parts {
        let Ok((kvs, _, _)) = read_footer(path) else {
            continue;
        };
        let Ok(Some(id)) = PartIdentity::from_key_values(kvs.as_ref()) else {
            continue;
        };
        let fits = PartIdentity::expected_at(m, *chunk, id.chunk_runs)
            .is_some_and(|w| id.differences(&w).is_empty());
        if id.chunk_runs == m.chunk_runs || !fits || found.is_some_and(|c| c != id.chunk_runs) {
            return None;
        }
        found = Some(id.chunk_runs);
    }
    found
}

/// The part's bytes against its ledger entry.
fn check_sha(path: &Path, entry: &LedgerEntry) -> Result<(), PartProblem> {
    let m = super::ledger::recorded_mismatch(path, &entry.sha256, entry.bytes).map_err(|e| {
        PartProblem::Unreadable {
            what: "read",
            detail: e.to_string(),
        }
    })?;
    match m {
        None => Ok(()),
        Some(m) => Err(PartProblem::ContentMismatch(m)),
    }
}

/// The value of `skidlab.<key>` in a Parquet file's footer; `None` if the file is no
/// readable Parquet file or does not carry the key.
pub fn footer_value(path: &Path, key: &str) -> Option<String> {
    let (kv, _, _) = read_footer(path).ok()?;
    let full = format!("{}{key}", super::identity::KEY_PREFIX);
    kv?.into_iter().find(|e| e.key == full)?.value
}

/// Key-value metadata, row count and `created_by` of a Parquet file's footer.
fn read_footer(path: &Path) -> Result<(Option<Vec<KeyValue>>, u64, String), PartProblem> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let f = super::layout::open_regular(path).map_err(|e| PartProblem::Unreadable {
        what: "open",
        detail: e.to_string(),
    })?;
    let r = SerializedFileReader::new(f).map_err(|e| PartProblem::NotParquet {
        detail: e.to_string(),
    })?;
    let fm = r.metadata().file_metadata();
    Ok((
        fm.key_value_metadata().cloned(),
        fm.num_rows().max(0) as u64,
        fm.created_by().unwrap_or("an unknown writer").to_string(),
    ))
}

/// Schema-1 parts carry no identity: their `run_id` column must be exactly the chunk's ids.
fn check_run_ids(path: &Path, m: &Manifest, chunk: u64) -> Result<(), PartProblem> {
    let mut j = chunk * m.chunk_runs.max(1);
    let mut bad = None;
    crate::store::dataset::for_each_batch(path, Some(&[crate::columns::col::RUN_ID]), |b| {
        for r in 0..b.num_rows() {
            let got = crate::store::dataset::cell(b.column(0).as_ref(), r);
            let want = m.run_id(j).unwrap_or(u64::MAX);
            if bad.is_none() && got != crate::store::dataset::Cell::U64(want) {
                bad = Some(PartProblem::WrongRunId {
                    row: r,
                    got: format!("{got:?}"),
                    want,
                });
            }
            j += 1;
        }
        Ok(())
    })
    .map_err(|e| not_a_part(&e))?;
    bad.map_or(Ok(()), Err)
}

/// Reading a file that is not a skidlab part fails in ways that name Parquet internals
/// ("Disabled feature at compile time: snap"); say what it means.
fn not_a_part(e: &crate::store::dataset::DatasetError) -> PartProblem {
    const DISABLED: &str = "Disabled feature at compile time: ";
    // The whole cause chain: the reader's words are in the error's source.
    let mut text = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        text = format!("{text}: {c}");
        cause = c.source();
    }
    match text.find(DISABLED) {
        Some(i) => PartProblem::ForeignFeature {
            feature: text[i + DISABLED.len()..]
                .split_whitespace()
                .next()
                .unwrap_or("?")
                .to_string(),
        },
        None => PartProblem::Unreadable {
            what: "read",
            detail: text,
        },
    }
}

/// Move a part that failed verification out of the readers' way, into the sweep directory's
/// `_corrupt/` as `<name>.corrupt` (`<name>.2.corrupt`, … if taken). Never deletes anything.
/// Returns the new path.
pub fn move_aside(path: &Path, sweep_dir: &Path) -> std::io::Result<PathBuf> {
    let dir = super::layout::corrupt_dir(sweep_dir);
    if std::fs::symlink_metadata(&dir).is_ok_and(|m| !m.is_dir()) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            format!(
                "{} exists but is not a directory, so bad parts cannot be moved into it: rename or remove it, then rerun",
                dir.display()
            ),
        ));
    }
    std::fs::create_dir_all(&dir)?;
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("part")
        .to_string();
    let mut target = dir.join(format!("{name}.corrupt"));
    let mut k = 2;
    while target.exists() {
        target = dir.join(format!("{name}.{k}.corrupt"));
        k += 1;
    }
    std::fs::rename(path, &target)?;
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_aside_never_overwrites() {
        let t = tempfile::tempdir().unwrap();
        for k in 0..3 {
            let p = t.path().join("part-s0001of0001-c000000.parquet");
            std::fs::write(&p, format!("{k}")).unwrap();
            move_aside(&p, t.path()).unwrap();
        }
        let mut names: Vec<String> = std::fs::read_dir(t.path().join("_corrupt"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names.len(), 3, "{names:?}");
    }
}
