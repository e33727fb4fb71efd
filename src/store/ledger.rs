//! A shard's checksum ledger (`_checksums-sKKKKofNNNN.jsonl`): one line per part written, with
//! the SHA-256 of its bytes, appended and synced before the part takes its name; and the
//! hashing the writer and the verifier share.

use super::manifest::ShardName;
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

pub(super) fn hex(bytes: &[u8]) -> String {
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
