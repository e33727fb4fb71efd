//! A run table's Arrow schema and batches, built from the column catalogue
//! ([`crate::columns`]) and the plan's law counters.

use crate::columns::{Get, RUN_COLUMNS};
pub use crate::columns::{RunRecord, SCHEMA_VERSION};
pub use crate::experiment::plan::PlanColumn;
use crate::experiment::{AxisName, Plan};
use arrow_array::builder::{
    BooleanBuilder, Float64Builder, StringBuilder, StringDictionaryBuilder, UInt64Builder,
};
use arrow_array::types::Int32Type;
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{ArrowError, DataType, Field, Schema, SchemaRef};
use std::sync::Arc;

/// Where a column's values come from: the catalogue, or a column of the plan's.
enum Source {
    Fixed(Get),
    Plan(PlanColumn),
}

/// The Arrow type of category columns: dictionary-encoded strings with 32-bit keys (what
/// pandas, polars and DuckDB read as categorical).
pub fn category_type() -> DataType {
    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
}

/// (column name, source), in order: the catalogue's columns with the plan's (the laws'
/// counters, `dfl_guard_hits`, …, then the gain axes') before `simulated_s` and
/// `wall_time_s`.
fn columns(extra: &[PlanColumn]) -> Vec<(String, Source)> {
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
        extra
            .iter()
            .map(|c| (c.name().to_string(), Source::Plan(c.clone()))),
    );
    cols.extend(tail);
    cols
}

/// The Arrow schema of the run table of `plan`.
pub fn schema_of(plan: &Plan) -> SchemaRef {
    schema(&plan.plan_columns())
}

/// The Arrow schema of the run table, with the given plan columns.
pub fn schema(extra: &[PlanColumn]) -> SchemaRef {
    let fields: Vec<Field> = columns(extra)
        .into_iter()
        .map(|(name, g)| match g {
            Source::Plan(PlanColumn::Counter { .. }) => Field::new(name, DataType::UInt64, false),
            Source::Plan(PlanColumn::Gain(_)) => Field::new(name, DataType::Float64, false),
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

/// Records as one Arrow batch, with the given plan columns.
pub fn to_batch(extra: &[PlanColumn], records: &[RunRecord]) -> Result<RecordBatch, ArrowError> {
    let n = records.len();
    let arrays: Vec<ArrayRef> = columns(extra)
        .into_iter()
        .map(|(_, g)| -> ArrayRef {
            match g {
                Source::Plan(PlanColumn::Counter { law, index, .. }) => {
                    let mut b = UInt64Builder::with_capacity(n);
                    records.iter().for_each(|r| {
                        let own = r.spec.config.controller.name() == law;
                        b.append_value(if own { r.metrics.counters[index] } else { 0 })
                    });
                    Arc::new(b.finish())
                }
                Source::Plan(PlanColumn::Gain(g)) => {
                    let mut b = Float64Builder::with_capacity(n);
                    records.iter().for_each(|r| {
                        let v = r.spec.axis_number(AxisName::Gain(g));
                        b.append_value(v.expect("every run of the plan has its gain axes"))
                    });
                    Arc::new(b.finish())
                }
                Source::Fixed(g) => fixed_array(g, records),
            }
        })
        .collect();
    RecordBatch::try_new(schema(extra), arrays)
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
