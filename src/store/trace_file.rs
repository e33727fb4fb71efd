//! A run's trace as a table: Parquet (zstd) or CSV, chosen by the file's extension.
//!
//! Columns (SI units in every name): `run_id` (for a sweep's traces), `t_s`, the true state
//! `x_m, y_m, theta_rad, xdot_mps, ydot_mps, thetadot_radps`, the reference `ref_x_m, ref_y_m`,
//! the control point `xi_x_m, xi_y_m`, the measurement `meas_*` (same six), the applied input
//! (`tau_1_nm, tau_2_nm` on the full plant — τ1 yaws positively — or `u_1_mps2, u_2_mps2` on
//! the reduced one), and the error `err_x_m, err_y_m, err_m`. Traces written before schema 2
//! (`input_1, input_2`, no `run_id`) still read.

use crate::sim::TraceSample;
use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use std::path::Path;
use std::sync::Arc;

/// Errors writing a trace.
#[derive(Debug, thiserror::Error)]
pub enum TraceFileError {
    #[error("{path}: unknown trace format; use a .parquet or .csv extension")]
    UnknownFormat { path: String },
    #[error(transparent)]
    Sink(crate::store::sink::SinkError),
    #[error("trace file {path} (Parquet)")]
    Parquet {
        path: String,
        source: parquet::errors::ParquetError,
    },
    #[error("building the trace table")]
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

/// What a trace file says about its run besides the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceInfo {
    /// The run's id in its sweep (none for `simulate`).
    pub run_id: Option<u64>,
    /// The plant model, which decides what the input columns hold.
    pub plant: crate::sim::PlantModel,
}

/// Names of the float columns in order.
pub fn column_names(plant: crate::sim::PlantModel) -> Vec<String> {
    let input = match plant {
        crate::sim::PlantModel::Full => ["tau_1_nm", "tau_2_nm"],
        crate::sim::PlantModel::Reduced => ["u_1_mps2", "u_2_mps2"],
    };
    let mut c = vec!["t_s".to_string()];
    c.extend(STATE.iter().map(|s| s.to_string()));
    c.extend(["ref_x_m", "ref_y_m", "xi_x_m", "xi_y_m"].map(String::from));
    c.extend(STATE.iter().map(|s| format!("meas_{s}")));
    c.extend(input.map(String::from));
    c.extend(["err_x_m", "err_y_m", "err_m"].map(String::from));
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

/// The trace as an Arrow record batch: `run_id` (UInt64) where known, then Float64 columns.
pub fn to_record_batch(
    samples: &[TraceSample],
    info: TraceInfo,
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let names = column_names(info.plant);
    let rows: Vec<Vec<f64>> = samples.iter().map(row).collect();
    let mut fields: Vec<Field> = vec![];
    let mut cols: Vec<ArrayRef> = vec![];
    if let Some(id) = info.run_id {
        fields.push(Field::new("run_id", DataType::UInt64, false));
        cols.push(Arc::new(arrow_array::UInt64Array::from(vec![
            id;
            samples.len()
        ])));
    }
    fields.extend(
        names
            .iter()
            .map(|n| Field::new(n, DataType::Float64, false)),
    );
    cols.extend((0..names.len()).map(|j| {
        Arc::new(Float64Array::from(
            rows.iter().map(|r| r[j]).collect::<Vec<_>>(),
        )) as ArrayRef
    }));
    RecordBatch::try_new(Arc::new(Schema::new(fields)), cols)
}

/// Write `samples` to `path` (`.parquet` or `.csv`), atomically.
pub fn write_trace(
    path: &Path,
    samples: &[TraceSample],
    info: TraceInfo,
) -> Result<(), TraceFileError> {
    let bytes = encode_trace(path, samples, info)?;
    crate::store::sink::write_bytes_atomic(path, &bytes).map_err(TraceFileError::Sink)
}

/// `samples` in the format `path`'s extension names (`.parquet` or `.csv`). CSV numbers are
/// the shortest decimals that read back to the same `f64` (`text::shortest`).
pub fn encode_trace(
    path: &Path,
    samples: &[TraceSample],
    info: TraceInfo,
) -> Result<Vec<u8>, TraceFileError> {
    let p = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("parquet") => {
            let batch = to_record_batch(samples, info)?;
            let mut bytes = vec![];
            crate::store::sink::write_single_batch(&mut bytes, &batch).map_err(|source| {
                TraceFileError::Parquet {
                    path: p.clone(),
                    source,
                }
            })?;
            Ok(bytes)
        }
        Some("csv") => {
            let mut w = String::new();
            let id_col = info.run_id.map(|_| "run_id,").unwrap_or("");
            w.push_str(&format!("{id_col}{}\n", column_names(info.plant).join(",")));
            let id = info.run_id.map(|i| format!("{i},")).unwrap_or_default();
            for s in samples {
                let r: Vec<String> = row(s).iter().map(|v| crate::text::shortest(*v)).collect();
                w.push_str(&format!("{id}{}\n", r.join(",")));
            }
            Ok(w.into_bytes())
        }
        _ => Err(TraceFileError::UnknownFormat { path: p }),
    }
}

/// Read a trace written by [`write_trace`] as Parquet.
pub fn read_trace(path: &Path) -> Result<Vec<TraceSample>, crate::store::dataset::DatasetError> {
    let mut out = vec![];
    crate::store::dataset::for_each_batch(path, None, |b| {
        let cols: Vec<&Float64Array> = (0..b.num_columns())
            .filter(|&j| b.schema().field(j).name() != "run_id")
            .map(|j| b.column(j).as_any().downcast_ref::<Float64Array>())
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| crate::store::dataset::DatasetError::Invalid {
                path: path.to_path_buf(),
                message: "not a skidlab trace (non-float columns)".into(),
            })?;
        if cols.len() != column_names(crate::sim::PlantModel::Full).len() {
            return Err(crate::store::dataset::DatasetError::Invalid {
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
