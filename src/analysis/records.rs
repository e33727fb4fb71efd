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

use super::group::Key;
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

/// A point of a grid (a cell's coordinates, a worst point): column → value, in the order the
/// columns were given. JSON renders it as one object with typed values (`{"delay_s": 0.05,
/// "controller": "dfl"}`; a non-finite number is null), CSV and Parquet as one column per
/// axis ([`Records::of_points`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Point(pub Vec<(String, Key)>);

impl From<Vec<(String, Key)>> for Point {
    fn from(v: Vec<(String, Key)>) -> Point {
        Point(v)
    }
}

impl Point {
    /// The value of `column`, if the point has it.
    pub fn get(&self, column: &str) -> Option<&Key> {
        self.0.iter().find(|(c, _)| c == column).map(|(_, k)| k)
    }

    /// `column=value, …` for people.
    pub fn label(&self) -> String {
        self.0
            .iter()
            .map(|(c, k)| format!("{c}={k}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A key as a cell of a machine table (a non-finite number null).
pub fn key_cell(k: &Key) -> Cell {
    match k {
        Key::Null => Cell::Null,
        Key::Bool(b) => Cell::Bool(*b),
        Key::U64(v) => Cell::U64(*v),
        Key::F64(v) => f64_cell(*v),
        Key::Str(s) => Cell::Str(s.clone()),
    }
}

/// A key as a JSON value (a non-finite number null).
pub fn key_json(k: &Key) -> serde_json::Value {
    use serde_json::Value;
    match k {
        Key::Null => Value::Null,
        Key::Bool(b) => Value::Bool(*b),
        Key::U64(v) => Value::from(*v),
        Key::F64(v) => serde_json::Number::from_f64(*v).map_or(Value::Null, Value::Number),
        Key::Str(s) => Value::String(s.clone()),
    }
}

impl serde::Serialize for Point {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (c, k) in &self.0 {
            m.serialize_entry(c, &key_json(k))?;
        }
        m.end()
    }
}

impl schemars::JsonSchema for Point {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Point".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "Column → value: a number, a name, a boolean, or null (a non-finite number).",
            "type": "object",
            "additionalProperties": {"type": ["number", "string", "boolean", "null"]}
        })
    }
}

/// The kind of a column that holds `keys` (numbers of both kinds are floats, anything mixed
/// is text).
fn kind_of<'a>(keys: impl Iterator<Item = &'a Key>) -> Kind {
    let mut kind: Option<Kind> = None;
    for k in keys {
        let this = match k {
            Key::Null => continue,
            Key::Bool(_) => Kind::Bool,
            Key::U64(_) => Kind::U64,
            Key::F64(_) => Kind::F64,
            Key::Str(_) => Kind::Str,
        };
        kind = Some(match (kind, this) {
            (None, t) => t,
            (Some(a), b) if a == b => a,
            (Some(Kind::U64), Kind::F64) | (Some(Kind::F64), Kind::U64) => Kind::F64,
            _ => Kind::Str,
        });
    }
    kind.unwrap_or(Kind::Str)
}

/// A key as a cell of a column of `kind` (an integer in a float column widened, anything in
/// a text column as its text).
fn key_cell_as(k: &Key, kind: Kind) -> Cell {
    match (k, kind) {
        (Key::Null, _) => Cell::Null,
        (Key::U64(v), Kind::F64) => Cell::F64(*v as f64),
        (k, Kind::Str) if !matches!(k, Key::Str(_)) => Cell::Str(k.to_string()),
        (k, _) => key_cell(k),
    }
}

impl Records {
    /// An empty table whose first columns are the axes of `points` (one column per axis, in
    /// first-seen order, typed by their values), then `rest`; filled by
    /// [`Records::push_point`].
    fn with_point_columns<'a>(
        points: impl Iterator<Item = &'a Point> + Clone,
        rest: &[(&str, Kind)],
    ) -> Records {
        let mut names: Vec<String> = vec![];
        for p in points.clone() {
            for (c, _) in &p.0 {
                if !names.contains(c) {
                    names.push(c.clone());
                }
            }
        }
        let mut columns: Vec<(String, Kind)> = names
            .into_iter()
            .map(|n| {
                let kind = kind_of(points.clone().filter_map(|p| p.get(&n)));
                (n, kind)
            })
            .collect();
        columns.extend(rest.iter().map(|(n, k)| (n.to_string(), *k)));
        Records {
            columns,
            rows: vec![],
        }
    }

    /// A table of `rows`, each a point and its other cells: one column per axis of the points
    /// (typed by their values, null where a point has none), then the columns `rest`.
    pub fn of_points(rest: &[(&str, Kind)], rows: Vec<(Point, Vec<Cell>)>) -> Records {
        let mut r = Records::with_point_columns(rows.iter().map(|(p, _)| p), rest);
        let axes = r.columns.len() - rest.len();
        for (p, cells) in rows {
            r.push_point(axes, &p, cells);
        }
        r
    }

    /// Append a row: the point's value of each axis column (null where it has none), then
    /// `rest`. `axes` is how many of the first columns are axes.
    fn push_point(&mut self, axes: usize, p: &Point, rest: Vec<Cell>) {
        let mut row: Vec<Cell> = self.columns[..axes]
            .iter()
            .map(|(c, kind)| p.get(c).map_or(Cell::Null, |k| key_cell_as(k, *kind)))
            .collect();
        row.extend(rest);
        self.push(row);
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
