//! A table for machines: named, typed columns, rendered to CSV and Arrow (hence Parquet) at
//! full precision. [`super::render::Table`] is for people (formatted text); this is its
//! counterpart for notebooks and scripts, built from a command's typed result.
//!
//! The conventions every machine format of skidlab follows:
//! - numbers at full precision (the shortest text that reads back to the same bits);
//! - one column per quantity, named as the rows name it, unit suffix included (`best_g_m`);
//! - intervals as `_lo`/`_hi` pairs;
//! - missing, undefined or non-finite values as null (an empty CSV field, a Parquet null),
//!   never a string in a numeric column.

use crate::store::dataset::Cell;
use arrow_array::builder::{BooleanBuilder, Float64Builder, StringBuilder, UInt64Builder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{ArrowError, DataType, Field, Schema};
use std::sync::Arc;

/// A column's type, fixed when the table is made (an all-null column keeps its type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    U64,
    F64,
    Str,
    Bool,
}

/// Named, typed columns and rows of [`Cell`]s.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Records {
    pub columns: Vec<(String, Kind)>,
    pub rows: Vec<Vec<Cell>>,
}

/// A float as a cell: null unless finite.
pub fn f64_cell(v: f64) -> Cell {
    if v.is_finite() {
        Cell::F64(v)
    } else {
        Cell::Null
    }
}

/// An optional float as a cell: null unless present and finite.
pub fn opt_f64(v: Option<f64>) -> Cell {
    v.map_or(Cell::Null, f64_cell)
}

/// A float as a JSON value: null unless finite (JSON has no ∞ or NaN).
pub fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Records {
    /// An empty table with these columns.
    pub fn new(columns: &[(&str, Kind)]) -> Records {
        Records {
            columns: columns.iter().map(|(n, k)| (n.to_string(), *k)).collect(),
            rows: vec![],
        }
    }

    /// Append a row; it must have one cell per column, each null or of the column's kind.
    pub fn push(&mut self, row: Vec<Cell>) {
        debug_assert_eq!(row.len(), self.columns.len(), "one cell per column");
        debug_assert!(
            row.iter().zip(&self.columns).all(|(c, (_, k))| matches!(
                (c, k),
                (Cell::Null, _)
                    | (Cell::U64(_), Kind::U64)
                    | (Cell::F64(_), Kind::F64)
                    | (Cell::Str(_), Kind::Str)
                    | (Cell::Bool(_), Kind::Bool)
            )),
            "a cell of another kind than its column"
        );
        self.rows.push(row);
    }

    /// CSV with a header line: numbers in their shortest round-trip form, null as an empty
    /// field, text quoted where it must be (RFC 4180, by the `csv` crate).
    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(vec![]);
        let header: Vec<&str> = self.columns.iter().map(|(n, _)| n.as_str()).collect();
        // Writing into a Vec cannot fail.
        w.write_record(&header).expect("CSV into memory");
        for r in &self.rows {
            let fields: Vec<String> = r
                .iter()
                .map(|c| match c {
                    Cell::Null => String::new(),
                    Cell::U64(v) => v.to_string(),
                    Cell::F64(v) => format!("{v:?}"),
                    Cell::Str(s) => s.clone(),
                    Cell::Bool(b) => b.to_string(),
                })
                .collect();
            w.write_record(&fields).expect("CSV into memory");
        }
        String::from_utf8(w.into_inner().expect("CSV into memory")).expect("UTF-8 in, UTF-8 out")
    }

    /// The table as one Arrow batch, every column nullable and of its kind.
    pub fn to_batch(&self) -> Result<RecordBatch, ArrowError> {
        let mut fields = vec![];
        let mut arrays: Vec<ArrayRef> = vec![];
        for (j, (name, kind)) in self.columns.iter().enumerate() {
            let cells = self.rows.iter().map(|r| &r[j]);
            let (dt, array): (DataType, ArrayRef) = match kind {
                Kind::U64 => {
                    let mut b = UInt64Builder::new();
                    cells.for_each(|c| {
                        b.append_option(if let Cell::U64(v) = c { Some(*v) } else { None })
                    });
                    (DataType::UInt64, Arc::new(b.finish()))
                }
                Kind::F64 => {
                    let mut b = Float64Builder::new();
                    cells.for_each(|c| {
                        b.append_option(if let Cell::F64(v) = c { Some(*v) } else { None })
                    });
                    (DataType::Float64, Arc::new(b.finish()))
                }
                Kind::Str => {
                    let mut b = StringBuilder::new();
                    cells.for_each(|c| {
                        b.append_option(if let Cell::Str(v) = c { Some(v) } else { None })
                    });
                    (DataType::Utf8, Arc::new(b.finish()))
                }
                Kind::Bool => {
                    let mut b = BooleanBuilder::new();
                    cells.for_each(|c| {
                        b.append_option(if let Cell::Bool(v) = c {
                            Some(*v)
                        } else {
                            None
                        })
                    });
                    (DataType::Boolean, Arc::new(b.finish()))
                }
            };
            fields.push(Field::new(name, dt, true));
            arrays.push(array);
        }
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
    }

    /// The table as Parquet bytes (skidlab's writer settings).
    pub fn to_parquet(&self) -> Result<Vec<u8>, RecordsError> {
        let batch = self.to_batch()?;
        let mut bytes = vec![];
        crate::store::sink::write_single_batch(&mut bytes, &batch)?;
        Ok(bytes)
    }
}

/// Why a table could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum RecordsError {
    #[error("building the Arrow batch")]
    Arrow(#[from] ArrowError),
    #[error("encoding Parquet")]
    Parquet(#[from] parquet::errors::ParquetError),
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::Array;

    fn sample() -> Records {
        let mut r = Records::new(&[
            ("controller", Kind::Str),
            ("p", Kind::F64),
            ("runs", Kind::U64),
            ("reached", Kind::Bool),
        ]);
        r.push(vec![
            Cell::Str("a,\"b\"".into()),
            f64_cell(0.1 + 0.2),
            Cell::U64(u64::MAX),
            Cell::Bool(true),
        ]);
        r.push(vec![
            Cell::Str("dfl".into()),
            f64_cell(f64::INFINITY),
            Cell::Null,
            Cell::Null,
        ]);
        r
    }

    /// Full precision (0.1 + 0.2 reads back to its own bits), null as an empty field, quoting
    /// of commas and quotes.
    #[test]
    fn csv_is_full_precision_with_empty_nulls() {
        let csv = sample().to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "controller,p,runs,reached");
        assert_eq!(
            lines[1],
            "\"a,\"\"b\"\"\",0.30000000000000004,18446744073709551615,true"
        );
        assert_eq!(lines[2], "dfl,,,");
        let p: f64 = lines[1].split(',').nth(2).unwrap().parse().unwrap();
        assert_eq!(p.to_bits(), (0.1f64 + 0.2).to_bits());
    }

    /// Columns keep their type with nulls in them, and a non-finite float is a null.
    #[test]
    fn batches_are_typed_with_nulls() {
        let b = sample().to_batch().unwrap();
        assert_eq!(b.schema().field(1).data_type(), &DataType::Float64);
        assert_eq!(b.schema().field(2).data_type(), &DataType::UInt64);
        assert!(b.column(1).is_null(1) && b.column(2).is_null(1) && b.column(3).is_null(1));
        assert!(!b.column(1).is_null(0));
        let bytes = sample().to_parquet().unwrap();
        assert_eq!(&bytes[..4], b"PAR1");
    }
}
