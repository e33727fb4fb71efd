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
    /// The directory could not be synced after a rename into it: the new file is in place but
    /// may not survive a crash or power loss.
    #[error("syncing directory {dir} after renaming {file} into it (the write may not survive a crash; rerun the command, or `--resume` a sweep)")]
    SyncDir {
        dir: PathBuf,
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Refused { path: PathBuf, why: String },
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
        let written = Self::fill(file, &tmp, batch, metadata);
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        let (sha256, bytes) = written?;
        Ok(TempPart { tmp, sha256, bytes })
    }

    /// Write the part into the temporary `file` and sync it: its SHA-256 and size.
    fn fill(
        file: File,
        tmp: &Path,
        batch: &RecordBatch,
        metadata: Vec<parquet::file::metadata::KeyValue>,
    ) -> Result<(String, u64), SinkError> {
        let hw = encode_part(
            crate::store::ledger::HashingWriter::new(file),
            std::slice::from_ref(batch),
            metadata,
        )
        .map_err(|source| SinkError::Parquet {
            path: tmp.to_path_buf(),
            source,
        })?;
        let (file, sha256, bytes) = hw.finish();
        file.sync_all().map_err(|source| SinkError::Io {
            path: tmp.to_path_buf(),
            source,
        })?;
        Ok((sha256, bytes))
    }

    /// Rename the temporary over `path` and sync the directory.
    pub fn commit(self, path: &Path) -> Result<(), SinkError> {
        std::fs::rename(&self.tmp, path).map_err(|source| SinkError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        sync_dir(path)
    }
}

/// A part's bytes: `batch` with key-value `metadata`, sorted by its first column (`run_id`),
/// in skidlab's writer properties. Deterministic: the same rows and metadata encode to the
/// same bytes, which is how a part is checked without its ledger
/// ([`super::row_checksum`]).
pub fn encode_part<W: std::io::Write + Send>(
    out: W,
    batches: &[RecordBatch],
    metadata: Vec<parquet::file::metadata::KeyValue>,
) -> Result<W, parquet::errors::ParquetError> {
    let Some(first) = batches.first() else {
        return Err(parquet::errors::ParquetError::General(
            "a part holds at least one batch".into(),
        ));
    };
    let props = properties_builder()
        .set_key_value_metadata(Some(metadata))
        .set_sorting_columns(Some(vec![parquet::file::metadata::SortingColumn {
            column_idx: 0,
            descending: false,
            nulls_first: false,
        }]))
        .build();
    let mut w = ArrowWriter::try_new(out, first.schema(), Some(props))?;
    for b in batches {
        w.write(b)?;
    }
    w.into_inner()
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
/// and fsync the directory: readers see the old file or the whole new one, never a part. The
/// temporary is removed on every error.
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
    let filled = write(&file, &tmp)
        .and_then(|()| file.sync_all().map_err(io(&tmp)))
        .and_then(|()| {
            drop(file);
            std::fs::rename(&tmp, path).map_err(io(path))
        });
    if let Err(e) = filled {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    sync_dir(path)
}

/// Fsync the directory of `file` after a rename into it, so the rename survives power loss.
/// A file system that cannot sync directories (`EINVAL`, as some network and FUSE file
/// systems answer) is accepted; any other failure (`EIO`) is an error naming the directory.
pub fn sync_dir(file: &Path) -> Result<(), SinkError> {
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let err = |source| SinkError::SyncDir {
        dir: dir.to_path_buf(),
        file: file.to_path_buf(),
        source,
    };
    let d = File::open(dir).map_err(err)?;
    match d.sync_all() {
        Err(e) if e.raw_os_error() == Some(libc::EINVAL) => Ok(()),
        r => r.map_err(err),
    }
}

/// Write `bytes` to a file the user named (`--out`, `--trace`). A regular file or a new one
/// is replaced atomically (through a symbolic link: the link stays and its target is
/// replaced); a device, FIFO or other special file is written through, never replaced (so
/// `/dev/stdout` or a named pipe works, and `/dev/full` gives an error); a directory, a
/// dangling link, or a path inside a sweep directory's own `runs/`, `traces/` or `_corrupt/`
/// (or a file name a sweep directory reserves) is refused.
pub fn write_user_file(path: &Path, bytes: &[u8]) -> Result<(), SinkError> {
    use std::io::Write;
    refuse_inside_sweep(path)?;
    let refused = |why: &str| SinkError::Refused {
        path: path.to_path_buf(),
        why: why.to_string(),
    };
    let io = |source| SinkError::Io {
        path: path.to_path_buf(),
        source,
    };
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(refused("is a directory; name a file")),
        Ok(m) if m.is_file() => {
            let target = std::fs::canonicalize(path).map_err(io)?;
            refuse_inside_sweep(&target)?;
            write_bytes_atomic(&target, bytes)
        }
        Ok(_) => {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(io)?;
            f.write_all(bytes).and_then(|()| f.flush()).map_err(io)
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if std::fs::symlink_metadata(path).is_ok() {
                return Err(refused(
                    "is a symbolic link to a file that does not exist; name the file itself",
                ));
            }
            write_bytes_atomic(path, bytes)
        }
        Err(e) => Err(io(e)),
    }
}

/// Whether `d` holds a run of any kind: a sweep's manifests or a search's state file.
fn is_run_dir(d: &Path) -> bool {
    super::layout::holdings(d).is_ok_and(|h| h.manifests > 0 || !h.search_kinds().is_empty())
}

/// Refuse a directory to write into (a run's `--out`, a `--plots` folder) that lies, at any
/// depth, inside a run directory's own `runs/`, `_traces/`, `traces/` or `_corrupt/`: readers
/// of those folders would take its files for the run's.
pub fn refuse_dir_inside_sweep(dir: &Path) -> Result<(), SinkError> {
    use super::layout;
    let own = [
        layout::RUNS_DIR,
        layout::TRACES_DIR,
        layout::SCHEMA2_TRACES_DIR,
        layout::CORRUPT_DIR,
    ];
    // The nearest part of the path that exists, made absolute; the rest is appended as given.
    let mut existing = dir.to_path_buf();
    let mut rest = vec![];
    while !existing.exists() {
        match (
            existing.file_name().map(|n| n.to_owned()),
            existing.parent(),
        ) {
            (Some(n), Some(p)) => {
                rest.push(n);
                existing = if p.as_os_str().is_empty() {
                    Path::new(".").to_path_buf()
                } else {
                    p.to_path_buf()
                };
            }
            _ => return Ok(()),
        }
    }
    let mut full = std::fs::canonicalize(&existing).unwrap_or(existing);
    full.extend(rest.iter().rev());
    for a in full.ancestors() {
        let named_own = a
            .file_name()
            .is_some_and(|n| own.contains(&n.to_string_lossy().as_ref()));
        if named_own && a.parent().is_some_and(is_run_dir) {
            return Err(SinkError::Refused {
                path: dir.to_path_buf(),
                why: format!(
                    "lies inside {}, a run directory's own folder, which holds only its files; choose a directory outside it",
                    a.display()
                ),
            });
        }
    }
    Ok(())
}

/// Refuse an output path that lies in a sweep directory's own subdirectories, or that takes
/// a name a sweep directory reserves (a manifest, ledger, part, lock or state file): writing
/// there would make `check` fail or be taken for the sweep's own files.
pub fn refuse_inside_sweep(path: &Path) -> Result<(), SinkError> {
    use super::layout;
    let Some(parent) = path.parent() else {
        return Ok(());
    };
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    let parent = std::fs::canonicalize(parent).unwrap_or_else(|_| parent.to_path_buf());
    let is_sweep = is_run_dir;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let sub = parent
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let own = [
        layout::RUNS_DIR,
        layout::TRACES_DIR,
        layout::SCHEMA2_TRACES_DIR,
        layout::CORRUPT_DIR,
    ];
    if own.contains(&sub.as_str()) && parent.parent().is_some_and(is_sweep) {
        return Err(SinkError::Refused {
            path: path.to_path_buf(),
            why: format!("lies inside the sweep directory's own {sub}/, which holds only the sweep's files; write it outside the sweep directory"),
        });
    }
    let reserved =
        name.starts_with('_') || name == layout::DIR_LOCK_FILE || layout::is_part_file_name(&name);
    if reserved && is_sweep(&parent) {
        return Err(SinkError::Refused {
            path: path.to_path_buf(),
            why: "is a name the sweep directory it lies in reserves for its own files; choose another name".into(),
        });
    }
    Ok(())
}

/// Rows in a Parquet file according to its footer, or an error if the footer is unreadable.
pub fn parquet_rows(path: &Path) -> Result<u64, SinkError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let f = super::layout::open_regular(path).map_err(|source| SinkError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let r = SerializedFileReader::new(f).map_err(|source| SinkError::Parquet {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(r.metadata().file_metadata().num_rows() as u64)
}
