//! A run's trace as a table: Parquet (zstd) or CSV, chosen by the file's extension.
//!
//! Columns (SI units in the names): `t_s`, the true state `x_m, y_m, theta_rad, xdot_mps,
//! ydot_mps, thetadot_radps`, the reference `ref_x_m, ref_y_m`, the control point
//! `xi_x_m, xi_y_m`, the measurement `meas_*` (same six), the applied input `input_1, input_2`
//! (τ1, τ2 in N·m on the full plant — τ1 yaws positively — or u on the reduced plant), and the
//! error `err_x_m, err_y_m, err_m`.

use crate::sim::TraceSample;
use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// Errors writing a trace.
#[derive(Debug, thiserror::Error)]
pub enum TraceFileError {
    #[error("{path}: unknown trace format; use a .parquet or .csv extension")]
    UnknownFormat { path: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Parquet {
        path: String,
        source: parquet::errors::ParquetError,
    },
    #[error("building the trace table: {0}")]
    Arrow(#[from] arrow_schema::ArrowError),
}

const STATE: [&str; 6] = [
    "x_m",
    "y_m",
    "theta_rad",
    "xdot_mps",
    "ydot_mps",
    "thetadot_radps",
];

/// Column names in order.
pub fn column_names() -> Vec<String> {
    let mut c = vec!["t_s".to_string()];
    c.extend(STATE.iter().map(|s| s.to_string()));
    c.extend(["ref_x_m", "ref_y_m", "xi_x_m", "xi_y_m"].map(String::from));
    c.extend(STATE.iter().map(|s| format!("meas_{s}")));
    c.extend(["input_1", "input_2", "err_x_m", "err_y_m", "err_m"].map(String::from));
    c
}

fn row(s: &TraceSample) -> Vec<f64> {
    let mut r = vec![s.t];
    r.extend_from_slice(&s.state);
    r.extend_from_slice(&s.reference);
    r.extend_from_slice(&s.control_point);
    r.extend_from_slice(&s.measurement);
    r.extend_from_slice(&s.input);
    r.extend_from_slice(&s.error);
    r.push(s.error[0].hypot(s.error[1]));
    r
}

/// The trace as an Arrow record batch (all columns Float64).
pub fn to_record_batch(samples: &[TraceSample]) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let names = column_names();
    let rows: Vec<Vec<f64>> = samples.iter().map(row).collect();
    let fields: Vec<Field> = names
        .iter()
        .map(|n| Field::new(n, DataType::Float64, false))
        .collect();
    let cols: Vec<ArrayRef> = (0..names.len())
        .map(|j| {
            Arc::new(Float64Array::from(
                rows.iter().map(|r| r[j]).collect::<Vec<_>>(),
            )) as ArrayRef
        })
        .collect();
    RecordBatch::try_new(Arc::new(Schema::new(fields)), cols)
}

/// Write `samples` to `path` (`.parquet` or `.csv`).
pub fn write_trace(path: &Path, samples: &[TraceSample]) -> Result<(), TraceFileError> {
    let p = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let io = |source| TraceFileError::Io {
        path: p.clone(),
        source,
    };
    match ext.as_deref() {
        Some("parquet") => {
            let batch = to_record_batch(samples)?;
            let file = std::fs::File::create(path).map_err(io)?;
            crate::runner::sink::write_single_batch(file, &batch).map_err(|source| {
                TraceFileError::Parquet {
                    path: p.clone(),
                    source,
                }
            })
        }
        Some("csv") => {
            let file = std::fs::File::create(path).map_err(io)?;
            let mut w = std::io::BufWriter::new(file);
            writeln!(w, "{}", column_names().join(",")).map_err(io)?;
            for s in samples {
                let r: Vec<String> = row(s).iter().map(|v| format!("{v:e}")).collect();
                writeln!(w, "{}", r.join(",")).map_err(io)?;
            }
            w.flush().map_err(io)
        }
        _ => Err(TraceFileError::UnknownFormat { path: p }),
    }
}

/// Read a trace written by [`write_trace`] as Parquet.
pub fn read_trace(path: &Path) -> Result<Vec<TraceSample>, crate::dataset::DatasetError> {
    let mut out = vec![];
    crate::dataset::for_each_batch(path, None, |b| {
        let cols: Vec<&Float64Array> = (0..b.num_columns())
            .map(|j| b.column(j).as_any().downcast_ref::<Float64Array>())
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| crate::dataset::DatasetError::Read {
                path: path.to_path_buf(),
                message: "not a skidlab trace (non-float columns)".into(),
            })?;
        if cols.len() != column_names().len() {
            return Err(crate::dataset::DatasetError::Read {
                path: path.to_path_buf(),
                message: format!("not a skidlab trace ({} columns)", cols.len()),
            });
        }
        for r in 0..b.num_rows() {
            let v = |j: usize| cols[j].value(r);
            out.push(TraceSample {
                t: v(0),
                state: [v(1), v(2), v(3), v(4), v(5), v(6)],
                reference: [v(7), v(8)],
                control_point: [v(9), v(10)],
                measurement: [v(11), v(12), v(13), v(14), v(15), v(16)],
                input: [v(17), v(18)],
                error: [v(19), v(20)],
            });
        }
        Ok(())
    })?;
    Ok(out)
}
