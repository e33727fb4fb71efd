//! The integrity of an output directory: what each part file says it is (its identity, in its
//! Parquet key-value metadata), what its shard's checksum ledger says its bytes hash to, the
//! checks that `check`, `summarize` and `--resume` make before they trust a part, and the locks
//! that keep two writers out of one shard.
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

use super::manifest::{Manifest, ShardName};
use parquet::file::metadata::KeyValue;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};

/// Prefix of every key skidlab writes into a part's key-value metadata.
pub const KEY_PREFIX: &str = "skidlab.";

/// The longest experiment text a part carries in its metadata, bytes. A longer one (a file
/// with a long comment) would be copied into every part; the shard's manifest keeps it once.
pub const MAX_TEXT_IN_PART: usize = 64 * 1024;

/// The part metadata that carries the experiment's text (keys without the `skidlab.` prefix):
/// `experiment_toml` when it is at most [`MAX_TEXT_IN_PART`] bytes, otherwise
/// `experiment_toml_omitted` saying where it is.
pub fn experiment_text(text: &str) -> Vec<(&'static str, String)> {
    if text.len() <= MAX_TEXT_IN_PART {
        vec![("experiment_toml", text.to_string())]
    } else {
        vec![(
            "experiment_toml_omitted",
            format!(
                "{} bytes, more than {MAX_TEXT_IN_PART}: in the directory's manifest or state file (experiment_toml)",
                text.len()
            ),
        )]
    }
}

/// What a part file says it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartIdentity {
    pub schema_version: u32,
    pub skidlab_version: String,
    pub experiment_name: String,
    pub experiment_hash: String,
    pub master_seed: u64,
    pub total_runs: u64,
    pub shard_index: u64,
    pub shard_count: u64,
    /// The round of an adaptive sweep (`skidlab.round`; absent in a plain sweep).
    pub round: Option<u64>,
    pub chunk_index: u64,
    pub chunk_runs: u64,
    pub run_id_first: u64,
    pub run_id_last: u64,
    pub rows: u64,
}

impl PartIdentity {
    /// The identity chunk `chunk` of `m`'s shard must have, or `None` if the shard has no such
    /// chunk.
    pub fn expected(m: &Manifest, chunk: u64) -> Option<PartIdentity> {
        Self::expected_at(m, chunk, m.chunk_runs)
    }

    /// [`PartIdentity::expected`] had the shard been written in chunks of `chunk_runs`.
    pub fn expected_at(m: &Manifest, chunk: u64, chunk_runs: u64) -> Option<PartIdentity> {
        let chunk_runs = chunk_runs.max(1);
        let lo = chunk.checked_mul(chunk_runs)?;
        if lo >= m.shard_runs {
            return None;
        }
        let hi = (lo + chunk_runs).min(m.shard_runs);
        Some(PartIdentity {
            schema_version: m.schema_version,
            skidlab_version: m.skidlab_version.clone(),
            experiment_name: m.experiment_name.clone(),
            experiment_hash: m.experiment_hash.clone(),
            master_seed: m.master_seed,
            total_runs: m.total_runs,
            shard_index: m.shard_index,
            shard_count: m.shard_count,
            round: m.round.as_ref().map(|r| r.round),
            chunk_index: chunk,
            chunk_runs,
            run_id_first: m.run_id(lo)?,
            run_id_last: m.run_id(hi - 1)?,
            rows: hi - lo,
        })
    }

    /// The key-value metadata of a part: this identity, plus the provenance a notebook holding
    /// only the file needs (`skidlab.experiment_toml`, `skidlab.git_revision`).
    pub fn to_key_values(
        &self,
        experiment_toml: &str,
        git_revision: Option<&str>,
    ) -> Vec<KeyValue> {
        let kv = |k: &str, v: String| KeyValue::new(format!("{KEY_PREFIX}{k}"), v);
        let mut out = vec![
            kv("schema_version", self.schema_version.to_string()),
            kv("skidlab_version", self.skidlab_version.clone()),
            kv("experiment_name", self.experiment_name.clone()),
            kv("experiment_hash", self.experiment_hash.clone()),
            kv("master_seed", self.master_seed.to_string()),
            kv("total_runs", self.total_runs.to_string()),
            kv("shard_index", self.shard_index.to_string()),
            kv("shard_count", self.shard_count.to_string()),
            kv("chunk_index", self.chunk_index.to_string()),
            kv("chunk_runs", self.chunk_runs.to_string()),
            kv("run_id_first", self.run_id_first.to_string()),
            kv("run_id_last", self.run_id_last.to_string()),
            kv("rows", self.rows.to_string()),
        ];
        out.extend(
            experiment_text(experiment_toml)
                .into_iter()
                .map(|(k, v)| kv(k, v)),
        );
        if let Some(r) = self.round {
            out.push(kv("round", r.to_string()));
        }
        if let Some(r) = git_revision {
            out.push(kv("git_revision", r.to_string()));
        }
        out
    }

    /// Read an identity back from key-value metadata: `Ok(None)` when the file carries no
    /// skidlab keys at all (not a skidlab part, or one from before identities existed).
    pub fn from_key_values(
        kvs: Option<&Vec<KeyValue>>,
    ) -> Result<Option<PartIdentity>, PartProblem> {
        let map: BTreeMap<&str, &str> = kvs
            .into_iter()
            .flatten()
            .filter_map(|kv| {
                let k = kv.key.strip_prefix(KEY_PREFIX)?;
                Some((k, kv.value.as_deref().unwrap_or("")))
            })
            .collect();
        if map.is_empty() {
            return Ok(None);
        }
        let text = |k: &str| -> Result<String, PartProblem> {
            map.get(k)
                .map(|v| v.to_string())
                .ok_or_else(|| PartProblem::IdentityKeyMissing { key: k.to_string() })
        };
        let num = |k: &str| -> Result<u64, PartProblem> {
            text(k)?
                .parse()
                .map_err(|_| PartProblem::IdentityKeyNotANumber { key: k.to_string() })
        };
        Ok(Some(PartIdentity {
            schema_version: num("schema_version")? as u32,
            skidlab_version: text("skidlab_version")?,
            experiment_name: text("experiment_name")?,
            experiment_hash: text("experiment_hash")?,
            master_seed: num("master_seed")?,
            total_runs: num("total_runs")?,
            shard_index: num("shard_index")?,
            shard_count: num("shard_count")?,
            round: match map.get("round") {
                None => None,
                Some(_) => Some(num("round")?),
            },
            chunk_index: num("chunk_index")?,
            chunk_runs: num("chunk_runs")?,
            run_id_first: num("run_id_first")?,
            run_id_last: num("run_id_last")?,
            rows: num("rows")?,
        }))
    }

    /// The fields where `self` (found) differs from `want`, as "field: found X, expected Y".
    pub fn differences(&self, want: &PartIdentity) -> Vec<String> {
        let mut d = vec![];
        macro_rules! cmp {
            ($($f:ident),*) => {$(
                if self.$f != want.$f {
                    d.push(format!("{}: the part has {}, expected {}", stringify!($f), self.$f, want.$f));
                }
            )*};
        }
        cmp!(
            experiment_hash,
            experiment_name,
            master_seed,
            total_runs,
            shard_index,
            shard_count,
            chunk_index,
            chunk_runs,
            run_id_first,
            run_id_last,
            rows,
            schema_version,
            skidlab_version
        );
        if self.round != want.round {
            let show = |r: Option<u64>| r.map_or("none".to_string(), |r| r.to_string());
            d.push(format!(
                "round: the part has {}, expected {}",
                show(self.round),
                show(want.round)
            ));
        }
        d
    }
}

pub use super::layout::parse_part_name;

/// One line of a shard's checksum ledger.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LedgerEntry {
    pub chunk: u64,
    pub file: String,
    /// SHA-256 of the whole file, lowercase hex.
    pub sha256: String,
    pub bytes: u64,
    pub rows: u64,
}

/// The ledger of a shard, by chunk (a later line for the same chunk replaces an earlier one: a
/// redone chunk). A missing ledger is empty; a torn last line (a crash mid-append) is ignored.
pub fn read_ledger(dir: &Path, shard: &ShardName) -> std::io::Result<BTreeMap<u64, LedgerEntry>> {
    let path = dir.join(shard.ledger_file());
    let f = match super::layout::open_regular(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(e),
    };
    let mut out = BTreeMap::new();
    for line in std::io::BufReader::new(f).lines() {
        let line = line?;
        if let Ok(e) = serde_json::from_str::<LedgerEntry>(&line) {
            out.insert(e.chunk, e);
        }
    }
    Ok(out)
}

/// Append `entry` to the shard's ledger and sync it to disk.
pub fn append_ledger(dir: &Path, shard: &ShardName, entry: &LedgerEntry) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join(shard.ledger_file()))?;
    let mut line = serde_json::to_string(entry).expect("ledger entries serialise");
    line.push('\n');
    f.write_all(line.as_bytes())?;
    f.sync_all()
}

/// A writer that hashes what passes through it (so a part is hashed as it is written, not
/// read back).
#[derive(Debug)]
pub struct HashingWriter<W> {
    inner: W,
    hasher: Sha256,
    bytes: u64,
}

impl<W> HashingWriter<W> {
    pub fn new(inner: W) -> Self {
        HashingWriter {
            inner,
            hasher: Sha256::new(),
            bytes: 0,
        }
    }

    /// The SHA-256 (hex) and length of everything written.
    pub fn finish(self) -> (W, String, u64) {
        (self.inner, hex(&self.hasher.finalize()), self.bytes)
    }
}

impl<W: Write> Write for HashingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 (hex) and length of a file.
pub fn sha256_file(path: &Path) -> std::io::Result<(String, u64)> {
    let mut f = super::layout::open_regular(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut n_total = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        n_total += n as u64;
    }
    Ok((hex(&h.finalize()), n_total))
}

/// The metadata key (after [`KEY_PREFIX`]) of a part's own row checksum ([`RowHasher`]).
pub const ROWS_SHA256_KEY: &str = "rows_sha256";

/// SHA-256 of a part's rows as values: the column names, then row by row each value with a
/// type tag (floats by their bits), so it does not depend on how a reader splits the rows into
/// batches or encodes them; then the footer's key-value metadata and writer name. A part
/// records it (`skidlab.rows_sha256`) so that it can still be checked on its own when its
/// shard's ledger is gone: a flipped byte in its data changes a value (or stops the decoding),
/// one in its metadata a text, and so the checksum. (Weaker than the ledger's SHA-256 of every
/// byte in one way: bytes that change neither a value nor the metadata, such as a column's
/// min/max statistics, are not covered; the ledger remains what `--resume` checks first.)
#[derive(Debug, Default)]
pub struct RowHasher {
    h: Sha256,
    named: bool,
}

impl RowHasher {
    /// Add `b`'s rows (the names too, with the first batch).
    pub fn update(&mut self, b: &arrow_array::RecordBatch) {
        use crate::store::dataset::{cell, Cell};
        if !self.named {
            for f in b.schema().fields() {
                self.h.update((f.name().len() as u64).to_le_bytes());
                self.h.update(f.name().as_bytes());
            }
            self.named = true;
        }
        for row in 0..b.num_rows() {
            for col in b.columns() {
                match cell(col.as_ref(), row) {
                    Cell::Null => self.h.update([0u8]),
                    Cell::U64(v) => {
                        self.h.update([1u8]);
                        self.h.update(v.to_le_bytes());
                    }
                    Cell::F64(v) => {
                        self.h.update([2u8]);
                        self.h.update(v.to_bits().to_le_bytes());
                    }
                    Cell::Bool(v) => self.h.update([3u8, v as u8]),
                    Cell::Str(v) => {
                        self.h.update([4u8]);
                        self.h.update((v.len() as u64).to_le_bytes());
                        self.h.update(v.as_bytes());
                    }
                }
            }
        }
    }

    /// Add, after the rows, the part's `skidlab.*` metadata (sorted by key; all but the
    /// checksum itself) and its writer's name: what the footer says besides the layout.
    pub fn metadata(&mut self, kvs: &[KeyValue], created_by: &str) {
        let own = format!("{KEY_PREFIX}{ROWS_SHA256_KEY}");
        // skidlab's own keys only: the Parquet writer adds its own (`ARROW:schema`).
        let mut kvs: Vec<&KeyValue> = kvs
            .iter()
            .filter(|kv| kv.key.starts_with(KEY_PREFIX) && kv.key != own)
            .collect();
        kvs.sort_by(|a, b| a.key.cmp(&b.key));
        for text in kvs
            .iter()
            .flat_map(|kv| [kv.key.as_str(), kv.value.as_deref().unwrap_or("")])
            .chain([created_by])
        {
            self.h.update((text.len() as u64).to_le_bytes());
            self.h.update(text.as_bytes());
        }
    }

    /// The checksum, hex.
    pub fn finish(self) -> String {
        hex(&self.h.finalize())
    }

    /// The checksum of a part that will hold `b` with metadata `kvs`, as its key-value entry.
    pub fn key_value(b: &arrow_array::RecordBatch, kvs: &[KeyValue]) -> KeyValue {
        let mut h = RowHasher::default();
        h.update(b);
        h.metadata(kvs, parquet::file::properties::DEFAULT_CREATED_BY);
        KeyValue::new(format!("{KEY_PREFIX}{ROWS_SHA256_KEY}"), h.finish())
    }
}

/// A part whose shard ledger is gone, checked by the row checksum it records: `Ok` when its
/// rows still hash to it, [`PartProblem::NoLedger`] when it records none (older parts).
fn check_own_rows(
    path: &Path,
    (kvs, created_by): (Option<&Vec<KeyValue>>, &str),
    ledger: String,
) -> Result<(), PartProblem> {
    let key = format!("{KEY_PREFIX}{ROWS_SHA256_KEY}");
    let Some(recorded) = kvs
        .into_iter()
        .flatten()
        .find(|kv| kv.key == key)
        .and_then(|kv| kv.value.clone())
    else {
        return Err(PartProblem::NoLedger { ledger });
    };
    let mut h = RowHasher::default();
    crate::store::dataset::for_each_batch(path, None, |b| {
        h.update(b);
        Ok(())
    })
    .map_err(|e| PartProblem::NotParquet {
        detail: e.to_string(),
    })?;
    h.metadata(kvs.map_or(&[][..], |v| &v[..]), created_by);
    let found = h.finish();
    if found != recorded {
        return Err(PartProblem::RowsMismatch {
            ledger,
            found_prefix: found[..12].to_string(),
            recorded_prefix: recorded.chars().take(12).collect(),
        });
    }
    Ok(())
}

/// Why a part file cannot be trusted: the verdict of [`verify_part`], one sentence each, in
/// the words `check`, `summarize` and `--resume` print.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PartProblem {
    #[error("chunk {chunk} does not exist in shard {shard} ({shard_runs} runs in chunks of {chunk_runs})")]
    NoSuchChunk {
        chunk: u64,
        shard: String,
        shard_runs: u64,
        chunk_runs: u64,
    },
    #[error("no checksum is recorded for it in {ledger}: this sweep's writer did not write it")]
    NoChecksum { ledger: String },
    #[error("the shard's checksum ledger {ledger} is missing, so its bytes cannot be checked (a part without a recorded checksum cannot be told from a corrupt one)")]
    NoLedger { ledger: String },
    #[error("the shard's checksum ledger {ledger} is missing, and its rows do not match the checksum it recorded when it was written (corrupt: they hash to {found_prefix}…, it recorded {recorded_prefix}…)")]
    RowsMismatch {
        ledger: String,
        found_prefix: String,
        recorded_prefix: String,
    },
    #[error("its content does not match the SHA-256 recorded when it was written (corrupt or replaced: {bytes} bytes hash to {sha_prefix}…, the ledger has {ledger_bytes} bytes, {ledger_sha_prefix}…)")]
    ContentMismatch {
        bytes: u64,
        sha_prefix: String,
        ledger_bytes: u64,
        ledger_sha_prefix: String,
    },
    /// It cannot be opened or read (the OS's or the reader's words).
    #[error("cannot {what} it: {detail}")]
    Unreadable { what: &'static str, detail: String },
    #[error("not a readable Parquet file (torn, corrupt or not Parquet): {detail}")]
    NotParquet { detail: String },
    #[error("not a skidlab part file: it uses a Parquet feature skidlab never writes ({feature} compression)")]
    ForeignFeature { feature: String },
    #[error("not a skidlab part file: it carries no skidlab identity (written by {created_by})")]
    NoIdentity { created_by: String },
    #[error("its metadata lacks `{KEY_PREFIX}{key}`")]
    IdentityKeyMissing { key: String },
    #[error("its metadata `{KEY_PREFIX}{key}` is not a whole number")]
    IdentityKeyNotANumber { key: String },
    #[error("its identity differs from the manifest's: {}", .differences.join("; "))]
    IdentityDiffers { differences: Vec<String> },
    #[error("it holds {rows} rows; chunk {chunk} has {want}")]
    WrongRows { rows: u64, chunk: u64, want: u64 },
    #[error("row {row} has run id {got}; expected {want}")]
    WrongRunId { row: usize, got: String, want: u64 },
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
                check_own_rows(path, (kvs.as_ref(), &created_by), file)?;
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

/// The chunk size `m`'s shard was written with, by its parts (among `parts`, any shard's),
/// where that is not `m.chunk_runs`: an edited manifest would otherwise make every valid part
/// look foreign. `Some` only when no part of the shard carries the manifest's value, at least
/// one carries an identity, and every identity there is exactly the one the manifest implies
/// at one other chunk size (the verifier still checks each part's bytes). Reads footers only,
/// and in a consistent shard only the first.
pub fn chunk_runs_of_parts(m: &Manifest, parts: &[PathBuf]) -> Option<u64> {
    if m.schema_version < 2 {
        return None;
    }
    let me = m.shard_name();
    let mut found = None;
    for path in parts {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let Some((_, chunk)) = parse_part_name(name).filter(|(sn, _)| *sn == me) else {
            continue;
        };
        let Ok((kvs, _, _)) = read_footer(path) else {
            continue;
        };
        let Ok(Some(id)) = PartIdentity::from_key_values(kvs.as_ref()) else {
            continue;
        };
        let fits = PartIdentity::expected_at(m, chunk, id.chunk_runs)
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
    let (sha, bytes) = sha256_file(path).map_err(|e| PartProblem::Unreadable {
        what: "read",
        detail: e.to_string(),
    })?;
    if sha != entry.sha256 || bytes != entry.bytes {
        return Err(PartProblem::ContentMismatch {
            bytes,
            sha_prefix: sha[..12].to_string(),
            ledger_bytes: entry.bytes,
            ledger_sha_prefix: entry.sha256[..entry.sha256.len().min(12)].to_string(),
        });
    }
    Ok(())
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
    crate::store::dataset::for_each_batch(path, Some(&["run_id"]), |b| {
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

/// An exclusive advisory lock (`flock`) on a file, held while the value lives; the file names
/// its holder (PID, host, start time) for whoever finds it taken. The OS releases it when the
/// process ends, however it ends.
#[derive(Debug)]
pub struct FileLock {
    _file: File,
    pub path: PathBuf,
}

impl Drop for FileLock {
    /// Forget the holder before the lock goes (the OS releases it as the file closes), so a
    /// finished sweep's lock file names no one.
    fn drop(&mut self) {
        let _ = self._file.set_len(0);
    }
}

/// Who holds a lock, as its file says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LockHolder(pub String);

impl FileLock {
    /// Take the lock at `path` without waiting, or say who holds it.
    pub fn try_acquire(path: &Path) -> Result<FileLock, LockAttempt> {
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(path)
            .map_err(LockAttempt::Io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut s = String::new();
                let _ = file.read_to_string(&mut s);
                let s = s.trim();
                return Err(LockAttempt::Held(LockHolder(if s.is_empty() {
                    "another process (it has not written its PID yet)".into()
                } else {
                    s.to_string()
                })));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(LockAttempt::Io(e)),
        }
        let now = super::manifest::now_unix_s();
        let since = chrono::DateTime::from_timestamp(now as i64, 0)
            .map_or(format!("unix time {now}"), |t| {
                t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
            });
        let holder = format!(
            "PID {} on host {} since {since}",
            std::process::id(),
            hostname(),
        );
        file.set_len(0).map_err(LockAttempt::Io)?;
        file.write_all(holder.as_bytes()).map_err(LockAttempt::Io)?;
        Ok(FileLock {
            _file: file,
            path: path.to_path_buf(),
        })
    }
}

/// Who holds the lock at `path` now, if anyone. Probes with a shared lock, released at once,
/// and never writes the file.
pub fn lock_holder(path: &Path) -> Option<LockHolder> {
    let mut f = super::layout::open_regular(path).ok()?;
    match f.try_lock_shared() {
        Ok(()) => {
            let _ = f.unlock();
            None
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut s = String::new();
            let _ = f.read_to_string(&mut s);
            Some(LockHolder(if s.trim().is_empty() {
                "another process".into()
            } else {
                s.trim().to_string()
            }))
        }
        Err(std::fs::TryLockError::Error(_)) => None,
    }
}

/// Why a lock was not taken.
#[derive(Debug)]
pub enum LockAttempt {
    Held(LockHolder),
    Io(std::io::Error),
}

/// This machine's host name (for lock holders), or "unknown".
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_names_parse_and_reject_lookalikes() {
        assert_eq!(
            parse_part_name("part-s0002of0016-c000031.parquet"),
            Some((ShardName::plain(2, 16), 31))
        );
        assert_eq!(
            parse_part_name("part-s12345of20000-c1234567.parquet"),
            Some((ShardName::plain(12345, 20000), 1234567))
        );
        let in_round = ShardName {
            round: Some(7),
            index: 1,
            count: 3,
        };
        assert_eq!(
            parse_part_name("part-r0007-s0001of0003-c000002.parquet"),
            Some((in_round, 2))
        );
        assert_eq!(
            parse_part_name(&format!("{}000002.parquet", in_round.part_prefix())),
            Some((in_round, 2))
        );
        for bad in [
            "part-s1of2-c3.parq",
            "part-sXof0002-c000001.parquet",
            "part-s0001of0002.parquet",
            "part-r-s0001of0002-c000001.parquet",
            "part-rx1-s0001of0002-c000001.parquet",
            "part-r0001s0001of0002-c000001.parquet",
            "x.parquet",
        ] {
            assert_eq!(parse_part_name(bad), None, "{bad}");
        }
    }

    #[test]
    fn identity_round_trips_through_key_values_and_names_differences() {
        let id = PartIdentity {
            schema_version: 2,
            skidlab_version: "0.1.0".into(),
            experiment_name: "x".into(),
            experiment_hash: "00ff".into(),
            master_seed: 7,
            total_runs: 100,
            shard_index: 1,
            shard_count: 2,
            round: Some(4),
            chunk_index: 3,
            chunk_runs: 10,
            run_id_first: 60,
            run_id_last: 79,
            rows: 10,
        };
        let kv = id.to_key_values("name = 'x'", Some("abc"));
        let back = PartIdentity::from_key_values(Some(&kv)).unwrap().unwrap();
        assert_eq!(back, id);
        assert_eq!(PartIdentity::from_key_values(None).unwrap(), None);
        let mut other = id.clone();
        other.master_seed = 8;
        other.chunk_index = 4;
        let d = other.differences(&id);
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(
            d[0].contains("master_seed: the part has 8, expected 7"),
            "{d:?}"
        );
        other.round = None;
        let d = other.differences(&id);
        assert!(
            d[2].contains("round: the part has none, expected 4"),
            "{d:?}"
        );
    }

    #[test]
    fn hashing_writer_equals_the_file_hash() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("f");
        let mut w = HashingWriter::new(File::create(&p).unwrap());
        w.write_all(b"abc").unwrap();
        let (_, sha, n) = w.finish();
        assert_eq!(n, 3);
        // SHA-256("abc"), FIPS 180-2 appendix B.1.
        assert_eq!(
            sha,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(sha256_file(&p).unwrap(), (sha, 3));
    }

    #[test]
    fn ledger_keeps_the_last_line_per_chunk_and_ignores_a_torn_tail() {
        let t = tempfile::tempdir().unwrap();
        let e = |chunk, sha: &str| LedgerEntry {
            chunk,
            file: format!("c{chunk}"),
            sha256: sha.into(),
            bytes: 1,
            rows: 1,
        };
        let one = ShardName::plain(1, 1);
        append_ledger(t.path(), &one, &e(0, "aa")).unwrap();
        append_ledger(t.path(), &one, &e(1, "bb")).unwrap();
        append_ledger(t.path(), &one, &e(0, "cc")).unwrap();
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(t.path().join(one.ledger_file()))
            .unwrap();
        f.write_all(b"{\"chunk\":2,\"fi").unwrap();
        let l = read_ledger(t.path(), &one).unwrap();
        assert_eq!(l.len(), 2);
        assert_eq!(l[&0].sha256, "cc");
        assert_eq!(
            read_ledger(t.path(), &ShardName::plain(2, 2))
                .unwrap()
                .len(),
            0
        );
        // A round's shard keeps its own ledger.
        let in_round = ShardName {
            round: Some(0),
            ..one
        };
        assert_eq!(read_ledger(t.path(), &in_round).unwrap().len(), 0);
    }

    #[test]
    fn a_second_lock_names_the_holder() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join(".lock");
        let held = FileLock::try_acquire(&p).unwrap();
        match FileLock::try_acquire(&p) {
            Err(LockAttempt::Held(LockHolder(h))) => {
                assert!(h.contains(&format!("PID {}", std::process::id())), "{h}");
                // The start as RFC 3339 (UTC), not a raw epoch.
                assert!(h.contains(" since 20") && h.ends_with('Z'), "{h}")
            }
            other => panic!("second lock: {other:?}"),
        }
        assert!(lock_holder(&p).is_some_and(|h| h.0.contains("PID")));
        drop(held);
        assert_eq!(lock_holder(&p), None);
        assert!(FileLock::try_acquire(&p).is_ok());
    }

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
