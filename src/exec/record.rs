//! A run table's Arrow schema and batches, built from the column catalogue
//! ([`crate::columns`]) and the plan's law counters.

use crate::columns::{Get, RUN_COLUMNS};
pub use crate::columns::{RunRecord, SCHEMA_VERSION};
use crate::experiment::Plan;
use arrow_array::builder::{
    BooleanBuilder, Float64Builder, StringBuilder, StringDictionaryBuilder, UInt64Builder,
};
use arrow_array::types::Int32Type;
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{ArrowError, DataType, Field, Schema, SchemaRef};
use std::sync::Arc;

/// Where a column's values come from: the catalogue, or counter `index` of law `law` (0 in
/// rows of other laws).
enum Source {
    Fixed(Get),
    Counter { law: &'static str, index: usize },
}

/// A law's per-run counter column: `(column name, law, counter index)`, as
/// [`Plan::counter_columns`] lists them.
pub type CounterColumn = (String, &'static str, usize);

/// The Arrow type of category columns: dictionary-encoded strings with 32-bit keys (what
/// pandas, polars and DuckDB read as categorical).
pub fn category_type() -> DataType {
    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
}

/// (column name, source), in order: the catalogue's columns with the laws' counters
/// (`dfl_guard_hits`, …) before `simulated_s` and `wall_time_s`.
fn columns(counters: &[CounterColumn]) -> Vec<(String, Source)> {
    let mut cols: Vec<(String, Source)> = RUN_COLUMNS
        .iter()
        .map(|c| (c.name.to_string(), Source::Fixed(c.get)))
        .collect();
    let at = cols
        .iter()
        .position(|(n, _)| n == "simulated_s")
        .expect("simulated_s is a column");
    let tail = cols.split_off(at);
    cols.extend(
        counters
            .iter()
            .map(|(name, law, index)| (name.clone(), Source::Counter { law, index: *index })),
    );
    cols.extend(tail);
    cols
}

/// The Arrow schema of the run table of `plan`.
pub fn schema_of(plan: &Plan) -> SchemaRef {
    schema(&plan.counter_columns())
}

/// The Arrow schema of the run table, with the given laws' counter columns.
pub fn schema(counters: &[CounterColumn]) -> SchemaRef {
    let fields: Vec<Field> = columns(counters)
        .into_iter()
        .map(|(name, g)| match g {
            Source::Counter { .. } => Field::new(name, DataType::UInt64, false),
            Source::Fixed(g) => match g {
                Get::U64(_) => Field::new(name, DataType::UInt64, false),
                Get::F64(_) => Field::new(name, DataType::Float64, false),
                Get::OptF64(_) => Field::new(name, DataType::Float64, true),
                Get::OptU64(_) => Field::new(name, DataType::UInt64, true),
                Get::OptStr(_) => Field::new(name, DataType::Utf8, true),
                Get::Cat(_) => Field::new(name, category_type(), false),
                Get::OptCat(_) => Field::new(name, category_type(), true),
                Get::Bool(_) => Field::new(name, DataType::Boolean, false),
            },
        })
        .collect();
    Arc::new(Schema::new(fields))
}

/// Records as one Arrow batch, with the given laws' counter columns.
pub fn to_batch(
    counters: &[CounterColumn],
    records: &[RunRecord],
) -> Result<RecordBatch, ArrowError> {
    let n = records.len();
    let arrays: Vec<ArrayRef> = columns(counters)
        .into_iter()
        .map(|(_, g)| -> ArrayRef {
            match g {
                Source::Counter { law, index } => {
                    let mut b = UInt64Builder::with_capacity(n);
                    records.iter().for_each(|r| {
                        let own = r.spec.config.controller.name() == law;
                        b.append_value(if own { r.metrics.counters[index] } else { 0 })
                    });
                    Arc::new(b.finish())
                }
                Source::Fixed(g) => fixed_array(g, records),
            }
        })
        .collect();
    RecordBatch::try_new(schema(counters), arrays)
}

/// One catalogue column of `records` as an Arrow array.
fn fixed_array(g: Get, records: &[RunRecord]) -> ArrayRef {
    let n = records.len();
    match g {
        Get::U64(f) => {
            let mut b = UInt64Builder::with_capacity(n);
            records.iter().for_each(|r| b.append_value(f(r)));
            Arc::new(b.finish())
        }
        Get::F64(f) => {
            let mut b = Float64Builder::with_capacity(n);
            records.iter().for_each(|r| b.append_value(f(r)));
            Arc::new(b.finish())
        }
        Get::OptF64(f) => {
            let mut b = Float64Builder::with_capacity(n);
            records.iter().for_each(|r| b.append_option(f(r)));
            Arc::new(b.finish())
        }
        Get::OptU64(f) => {
            let mut b = UInt64Builder::with_capacity(n);
            records.iter().for_each(|r| b.append_option(f(r)));
            Arc::new(b.finish())
        }
        Get::Cat(f) => {
            let mut b = StringDictionaryBuilder::<Int32Type>::new();
            records.iter().for_each(|r| {
                b.append_value(f(r));
            });
            Arc::new(b.finish())
        }
        Get::OptCat(f) => {
            let mut b = StringDictionaryBuilder::<Int32Type>::new();
            records.iter().for_each(|r| b.append_option(f(r)));
            Arc::new(b.finish())
        }
        Get::OptStr(f) => {
            let mut b = StringBuilder::new();
            records.iter().for_each(|r| b.append_option(f(r)));
            Arc::new(b.finish())
        }
        Get::Bool(f) => {
            let mut b = BooleanBuilder::with_capacity(n);
            records.iter().for_each(|r| b.append_value(f(r)));
            Arc::new(b.finish())
        }
    }
}
