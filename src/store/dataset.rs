//! Reading a sweep's output back: its part files, batch by batch (bounded memory), or as cells.

use arrow_array::cast::AsArray;
use arrow_array::{Array, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use std::path::{Path, PathBuf};

/// Errors reading a dataset, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file (or directory) could not be read: I/O, or not readable Parquet.
    #[error("reading {path}")]
    Read {
        path: PathBuf,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The file reads, but does not hold what a skidlab file holds.
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("{path}: column `{column}` is missing")]
    MissingColumn { path: PathBuf, column: String },
}

pub use super::layout::{RUNS_DIR, TRACES_DIR};

/// The run part files of the sweep directory `dir` (`runs/part-*.parquet`, and
/// `part-*.parquet` directly in `dir` as schema 1 wrote them), sorted by name.
pub fn part_files(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    let mut v = parts_in(dir)?;
    let runs = dir.join(RUNS_DIR);
    if runs.is_dir() {
        v.extend(parts_in(&runs)?);
    }
    v.sort();
    Ok(v)
}

/// The error for a failed read of `path`, with its cause as the source.
fn read_error<E: std::error::Error + Send + Sync + 'static>(
    path: &Path,
) -> impl FnOnce(E) -> DatasetError + '_ {
    move |e| DatasetError::Read {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

/// `part-*.parquet` files directly in `dir`.
fn parts_in(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    let rd = std::fs::read_dir(dir).map_err(read_error(dir))?;
    Ok(rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(super::layout::is_part_file_name)
        })
        .collect())
}

/// The trace files of the sweep directory `dir` (`traces/` and schema 1's `_traces/`).
pub fn trace_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = [TRACES_DIR, super::layout::SCHEMA2_TRACES_DIR]
        .iter()
        .filter_map(|d| std::fs::read_dir(dir.join(d)).ok())
        .flatten()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    v.sort();
    v
}

/// The column names of a part file, as readers see them (schema-1 names mapped to today's).
pub fn column_names(file: &Path) -> Result<Vec<String>, DatasetError> {
    let fh = super::layout::open_regular(file).map_err(read_error(file))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(fh).map_err(read_error(file))?;
    Ok(builder
        .schema()
        .fields()
        .iter()
        .map(|f| {
            let n = f.name().as_str();
            crate::columns::legacy_names()
                .find(|(_, old)| *old == n)
                .map_or(n, |(new, _)| new)
                .to_string()
        })
        .collect())
}

/// Call `f` with every record batch of `file`, reading only `columns` (all if `None`).
pub fn for_each_batch(
    file: &Path,
    columns: Option<&[&str]>,
    mut f: impl FnMut(&RecordBatch) -> Result<(), DatasetError>,
) -> Result<(), DatasetError> {
    let fh = super::layout::open_regular(file).map_err(read_error(file))?;
    let mut builder = ParquetRecordBatchReaderBuilder::try_new(fh).map_err(read_error(file))?;
    // Schema-1 parts hold some columns under their old names: read those under the new ones.
    let mut renames: Vec<(&str, &str)> = vec![];
    if let Some(cols) = columns {
        let schema = builder.parquet_schema();
        let find =
            |name: &str| (0..schema.num_columns()).find(|&i| schema.column(i).name() == name);
        let mut idx = vec![];
        for c in cols {
            let i = match find(c) {
                Some(i) => i,
                None => {
                    let legacy = crate::columns::legacy_name_of(c);
                    let i = legacy
                        .and_then(find)
                        .ok_or_else(|| DatasetError::MissingColumn {
                            path: file.to_path_buf(),
                            column: c.to_string(),
                        })?;
                    renames.push((legacy.expect("found"), c));
                    i
                }
            };
            idx.push(i);
        }
        let mask = ProjectionMask::leaves(schema, idx);
        builder = builder.with_projection(mask);
    }
    let reader = builder
        .with_batch_size(8192)
        .build()
        .map_err(read_error(file))?;
    for b in reader {
        let b = b.map_err(read_error(file))?;
        if renames.is_empty() {
            f(&b)?;
        } else {
            let fields: Vec<arrow_schema::Field> = b
                .schema()
                .fields()
                .iter()
                .map(
                    |fl| match renames.iter().find(|(old, _)| old == fl.name()) {
                        Some((_, new)) => fl.as_ref().clone().with_name(*new),
                        None => fl.as_ref().clone(),
                    },
                )
                .collect();
            let renamed = RecordBatch::try_new(
                std::sync::Arc::new(arrow_schema::Schema::new(fields)),
                b.columns().to_vec(),
            )
            .map_err(read_error(file))?;
            f(&renamed)?;
        }
    }
    Ok(())
}

/// One value of a run table.
#[derive(Clone, Debug)]
pub enum Cell {
    Null,
    U64(u64),
    F64(f64),
    Str(String),
    Bool(bool),
}

impl PartialEq for Cell {
    /// Floats compare by bits (NaN equals NaN): "bit-identical" is the contract.
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Cell::F64(a), Cell::F64(b)) => a.to_bits() == b.to_bits(),
            (Cell::Null, Cell::Null) => true,
            (Cell::U64(a), Cell::U64(b)) => a == b,
            (Cell::Str(a), Cell::Str(b)) => a == b,
            (Cell::Bool(a), Cell::Bool(b)) => a == b,
            _ => false,
        }
    }
}

/// Each row of `file`'s `columns`, in that order, as cells: `f(&row)`. The projection and the
/// column lookups that every reader of a few columns needs, written once (renamed schema-1
/// columns are read under their new names, as [`for_each_batch`] reads them).
pub fn for_each_row(
    file: &Path,
    columns: &[&str],
    mut f: impl FnMut(&[Cell]) -> Result<(), DatasetError>,
) -> Result<(), DatasetError> {
    let mut row = Vec::with_capacity(columns.len());
    for_each_batch(file, Some(columns), |b| {
        let arrays: Vec<&dyn Array> = columns
            .iter()
            .map(|c| b.column_by_name(c).expect("projected").as_ref())
            .collect();
        for r in 0..b.num_rows() {
            row.clear();
            row.extend(arrays.iter().map(|a| cell(*a, r)));
            f(&row)?;
        }
        Ok(())
    })
}

/// Cell `row` of `col`.
pub fn cell(col: &dyn Array, row: usize) -> Cell {
    if col.is_null(row) {
        return Cell::Null;
    }
    match col.data_type() {
        DataType::UInt64 => Cell::U64(
            col.as_any()
                .downcast_ref::<UInt64Array>()
                .expect("u64")
                .value(row),
        ),
        DataType::Float64 => Cell::F64(
            col.as_any()
                .downcast_ref::<Float64Array>()
                .expect("f64")
                .value(row),
        ),
        DataType::Utf8 => Cell::Str(
            col.as_any()
                .downcast_ref::<StringArray>()
                .expect("utf8")
                .value(row)
                .to_string(),
        ),
        DataType::Dictionary(k, _) if **k == DataType::Int32 => {
            let d = col.as_dictionary::<arrow_array::types::Int32Type>();
            cell(d.values().as_ref(), d.keys().value(row) as usize)
        }
        DataType::Boolean => Cell::Bool(
            col.as_any()
                .downcast_ref::<BooleanArray>()
                .expect("bool")
                .value(row),
        ),
        other => Cell::Str(format!("<{other}>")),
    }
}

/// Every row of every part in `dirs` as (column names, rows), sorted by `run_id`. For tests and
/// small sweeps; summaries stream with [`for_each_batch`] instead.
pub fn read_rows(dirs: &[PathBuf]) -> Result<(Vec<String>, Vec<Vec<Cell>>), DatasetError> {
    let mut names: Vec<String> = vec![];
    let mut rows = vec![];
    for d in dirs {
        for f in part_files(d)? {
            for_each_batch(&f, None, |b| {
                if names.is_empty() {
                    names = b
                        .schema()
                        .fields()
                        .iter()
                        .map(|f| f.name().clone())
                        .collect();
                }
                for r in 0..b.num_rows() {
                    rows.push(
                        b.columns()
                            .iter()
                            .map(|c| cell(c.as_ref(), r))
                            .collect::<Vec<_>>(),
                    );
                }
                Ok(())
            })?;
        }
    }
    let id = names.iter().position(|n| n == "run_id");
    if let Some(i) = id {
        rows.sort_by_key(|r| match r[i] {
            Cell::U64(v) => v,
            _ => u64::MAX,
        });
    }
    Ok((names, rows))
}
