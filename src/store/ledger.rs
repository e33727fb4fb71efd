//! A shard's checksum ledgers: `_checksums-sKKKKofNNNN.jsonl`, one line per part written, and
//! `_trace-checksums-sKKKKofNNNN.jsonl`, one line per trace written, each with the SHA-256 of
//! the file's bytes, appended and synced before the file takes its name; and the hashing the
//! writer and the verifier share.

use super::layout::ShardName;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::{BufRead, Read, Write};
use std::path::Path;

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

/// One line of a shard's trace ledger: the trace of run `run_id`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TraceEntry {
    pub run_id: u64,
    pub file: String,
    /// SHA-256 of the whole file, lowercase hex.
    pub sha256: String,
    pub bytes: u64,
    /// Time samples in the trace.
    pub rows: u64,
}

/// A line of a ledger: what it is keyed by, and which file of the shard holds the ledger.
pub trait LedgerLine: serde::Serialize + serde::de::DeserializeOwned {
    /// The chunk (parts) or run id (traces) the line is about.
    fn key(&self) -> u64;
    /// The ledger's file name for `shard`.
    fn ledger_file(shard: &ShardName) -> String;
}

impl LedgerLine for LedgerEntry {
    fn key(&self) -> u64 {
        self.chunk
    }
    fn ledger_file(shard: &ShardName) -> String {
        shard.ledger_file()
    }
}

impl LedgerLine for TraceEntry {
    fn key(&self) -> u64 {
        self.run_id
    }
    fn ledger_file(shard: &ShardName) -> String {
        shard.trace_ledger_file()
    }
}

/// The part ledger of a shard, by chunk (see [`read`]).
pub fn read_ledger(dir: &Path, shard: &ShardName) -> std::io::Result<BTreeMap<u64, LedgerEntry>> {
    read(dir, shard)
}

/// The trace ledger of a shard, by run id (see [`read`]).
pub fn read_trace_ledger(
    dir: &Path,
    shard: &ShardName,
) -> std::io::Result<BTreeMap<u64, TraceEntry>> {
    read(dir, shard)
}

/// A ledger of a shard, by key (a later line for the same key replaces an earlier one: a
/// redone chunk or trace). A missing ledger is empty; a torn last line (a crash mid-append) is
/// ignored.
pub fn read<L: LedgerLine>(dir: &Path, shard: &ShardName) -> std::io::Result<BTreeMap<u64, L>> {
    let path = dir.join(L::ledger_file(shard));
    let f = match super::layout::open_regular(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(e),
    };
    let mut out = BTreeMap::new();
    for line in std::io::BufReader::new(f).lines() {
        let line = line?;
        if let Ok(e) = serde_json::from_str::<L>(&line) {
            out.insert(e.key(), e);
        }
    }
    Ok(out)
}

/// Append `entry` to the shard's ledger of its kind and sync it to disk.
pub fn append_ledger<L: LedgerLine>(
    dir: &Path,
    shard: &ShardName,
    entry: &L,
) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join(L::ledger_file(shard)))?;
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

pub(super) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A file whose bytes are not what its ledger line recorded (the hashes' first 12 digits).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("its content does not match the SHA-256 recorded when it was written (corrupt or replaced: {bytes} bytes hash to {sha_prefix}…, the ledger has {ledger_bytes} bytes, {ledger_sha_prefix}…)")]
pub struct HashMismatch {
    pub bytes: u64,
    pub sha_prefix: String,
    pub ledger_bytes: u64,
    pub ledger_sha_prefix: String,
}

/// Hash `path` and compare it with the `sha256` and length `bytes` a ledger recorded: `None`
/// when they match.
pub fn recorded_mismatch(
    path: &Path,
    sha256: &str,
    bytes: u64,
) -> std::io::Result<Option<HashMismatch>> {
    let (sha, n) = sha256_file(path)?;
    Ok((sha != sha256 || n != bytes).then(|| HashMismatch {
        bytes: n,
        sha_prefix: sha[..12].to_string(),
        ledger_bytes: bytes,
        ledger_sha_prefix: sha256[..sha256.len().min(12)].to_string(),
    }))
}

/// SHA-256 (hex) of `bytes`.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::File;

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
}
