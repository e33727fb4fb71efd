//! A part's own checksum (`skidlab.rows_sha256`): the SHA-256 of its rows as values and of its
//! metadata, so that it can be verified when its shard's ledger is gone.

use super::layout::KEY_PREFIX;
use super::ledger::hex;
use super::part_problem::PartProblem;
use parquet::file::metadata::KeyValue;
use sha2::{Digest, Sha256};
use std::path::Path;

/// The metadata key (after [`KEY_PREFIX`]) of a part's own row checksum ([`RowHasher`]).
pub const ROWS_SHA256_KEY: &str = "rows_sha256";

/// SHA-256 of a part's rows as values: the column names, then row by row each value with a
/// type tag (floats by their bits), so it does not depend on how a reader splits the rows into
/// batches or encodes them; then the footer's key-value metadata and writer name. A part
/// records it (`skidlab.rows_sha256`) so that it can still be checked on its own when its
/// shard's ledger is gone: a flipped byte in its data changes a value (or stops the decoding),
/// one in its metadata a text, and so the checksum. Bytes that change neither (a column's
/// min/max statistics, the page layout) are checked apart: a part written by this Parquet
/// writer must be byte for byte what its rows and metadata encode to (see `check_own_rows`).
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
/// rows still hash to it and (written by this Parquet writer) its bytes are those its rows and
/// metadata encode to; [`PartProblem::NoLedger`] when it records none (older parts).
pub(super) fn check_own_rows(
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
    let mut batches = vec![];
    crate::store::dataset::for_each_batch(path, None, |b| {
        h.update(b);
        batches.push(b.clone());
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
    if created_by == parquet::file::properties::DEFAULT_CREATED_BY {
        same_bytes_as_encoded(path, &batches, kvs, ledger)?;
    }
    Ok(())
}

/// The rest of the file, which values and metadata do not show (a column's min/max
/// statistics, page layout): this writer encodes the same rows and metadata to the same
/// bytes, so a part it wrote must be exactly that encoding.
fn same_bytes_as_encoded(
    path: &Path,
    batches: &[arrow_array::RecordBatch],
    kvs: Option<&Vec<KeyValue>>,
    ledger: String,
) -> Result<(), PartProblem> {
    // The writer adds the Arrow schema itself.
    let metadata: Vec<KeyValue> = kvs
        .into_iter()
        .flatten()
        .filter(|kv| kv.key != "ARROW:schema")
        .cloned()
        .collect();
    let encoded = super::sink::encode_part(Vec::new(), batches, metadata).map_err(|e| {
        PartProblem::NotParquet {
            detail: e.to_string(),
        }
    })?;
    let mut bytes = vec![];
    super::layout::open_regular(path)
        .and_then(|mut f| std::io::Read::read_to_end(&mut f, &mut bytes))
        .map_err(|e| PartProblem::Unreadable {
            what: "read",
            detail: e.to_string(),
        })?;
    if bytes != encoded {
        let at = bytes
            .iter()
            .zip(&encoded)
            .position(|(a, b)| a != b)
            .unwrap_or(bytes.len().min(encoded.len()));
        return Err(PartProblem::EncodingMismatch {
            ledger,
            offset: at as u64,
        });
    }
    Ok(())
}
