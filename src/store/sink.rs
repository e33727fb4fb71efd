//! Parquet writing: every skidlab Parquet file uses the same properties, and part files appear
//! atomically (written to a hidden temporary, synced, renamed), so a crash or power loss never
//! leaves a half-written part where readers or `--resume` would take it for a finished one.

use arrow_array::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::errors::ParquetError;
use parquet::file::properties::WriterProperties;
use std::fs::File;
use std::path::{Path, PathBuf};

/// The writer properties every skidlab Parquet file uses: zstd level 3.
pub fn writer_properties() -> WriterProperties {
    properties_builder().build()
}

/// [`writer_properties`], still open for additions (a part's metadata and sort order).
fn properties_builder() -> parquet::file::properties::WriterPropertiesBuilder {
    WriterProperties::builder().set_compression(Compression::ZSTD(
        ZstdLevel::try_new(3).expect("3 is a valid zstd level"),
    ))
}

/// Write one batch as a whole Parquet file to `out`.
pub fn write_single_batch<W: std::io::Write + Send>(
    out: W,
    batch: &RecordBatch,
) -> Result<(), ParquetError> {
    let mut w = ArrowWriter::try_new(out, batch.schema(), Some(writer_properties()))?;
    w.write(batch)?;
    w.close()?;
    Ok(())
}

/// Errors of the sink, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    #[error("writing {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing {path} as Parquet")]
    Parquet { path: PathBuf, source: ParquetError },
}

pub use super::layout::{is_temp_for, temp_name};

/// A run part written to its temporary, synced and hashed, waiting for [`TempPart::commit`].
#[derive(Debug)]
pub struct TempPart {
    tmp: PathBuf,
    /// SHA-256 (hex) of the file's bytes.
    pub sha256: String,
    pub bytes: u64,
}

impl TempPart {
    /// Write `batch` with `metadata` (and `run_id` declared as the sort order) to a temporary
    /// in `tmp_dir` (on the same file system as `path`, but not in the directory readers open),
    /// hashing it as it is written, and sync it.
    pub fn write(
        path: &Path,
        tmp_dir: &Path,
        batch: &RecordBatch,
        metadata: Vec<parquet::file::metadata::KeyValue>,
    ) -> Result<TempPart, SinkError> {
        let tmp = temp_name(tmp_dir, path);
        let io = |p: &Path| {
            let p = p.to_path_buf();
            move |source| SinkError::Io { path: p, source }
        };
        let file = File::create(&tmp).map_err(io(&tmp))?;
        let props = properties_builder()
            .set_key_value_metadata(Some(metadata))
            .set_sorting_columns(Some(vec![parquet::file::metadata::SortingColumn {
                column_idx: 0,
                descending: false,
                nulls_first: false,
            }]))
            .build();
        let pq = |source| SinkError::Parquet {
            path: tmp.clone(),
            source,
        };
        let mut w = ArrowWriter::try_new(
            crate::store::integrity::HashingWriter::new(file),
            batch.schema(),
            Some(props),
        )
        .map_err(pq)?;
        w.write(batch).map_err(pq)?;
        let hw = w.into_inner().map_err(pq)?;
        let (file, sha256, bytes) = hw.finish();
        file.sync_all().map_err(io(&tmp))?;
        Ok(TempPart { tmp, sha256, bytes })
    }

    /// Rename the temporary over `path` and sync the directory.
    pub fn commit(self, path: &Path) -> Result<(), SinkError> {
        std::fs::rename(&self.tmp, path).map_err(|source| SinkError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        sync_dir(path.parent().unwrap_or(Path::new(".")));
        Ok(())
    }
}

/// Write `batch` to `path` atomically: temp file, fsync, rename, fsync of the directory.
pub fn write_atomic(path: &Path, batch: &RecordBatch) -> Result<(), SinkError> {
    atomically(path, |file, tmp| {
        write_single_batch(file, batch).map_err(|source| SinkError::Parquet {
            path: tmp.to_path_buf(),
            source,
        })
    })
}

/// Write bytes atomically (for manifests).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), SinkError> {
    atomically(path, |mut file, tmp| {
        use std::io::Write;
        file.write_all(bytes).map_err(|source| SinkError::Io {
            path: tmp.to_path_buf(),
            source,
        })
    })
}

/// Create the hidden temporary for `path`, let `write` fill it, fsync it, rename it over `path`
/// and fsync the directory: readers see the old file or the whole new one, never a part.
fn atomically(
    path: &Path,
    write: impl FnOnce(&File, &Path) -> Result<(), SinkError>,
) -> Result<(), SinkError> {
    let tmp = temp_name(path.parent().unwrap_or(Path::new(".")), path);
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| SinkError::Io { path: p, source }
    };
    let file = File::create(&tmp).map_err(io(&tmp))?;
    write(&file, &tmp)?;
    file.sync_all().map_err(io(&tmp))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io(path))?;
    sync_dir(path.parent().unwrap_or(Path::new(".")));
    Ok(())
}

/// Best-effort fsync of a directory so a rename survives power loss (not all filesystems allow it).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Rows in a Parquet file according to its footer, or an error if the footer is unreadable.
pub fn parquet_rows(path: &Path) -> Result<u64, SinkError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let f = File::open(path).map_err(|source| SinkError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let r = SerializedFileReader::new(f).map_err(|source| SinkError::Parquet {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(r.metadata().file_metadata().num_rows() as u64)
}
