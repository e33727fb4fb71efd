//! A command's typed result and what every format needs of it (hyperfine's exporters are the
//! model): people read it as an aligned or Markdown table, machines as JSON, CSV or Parquet.
//! The CLI's exporter (`cli/export.rs`) renders any [`Output`] in any of the five formats, so
//! a command writes its numbers once, in the type.
//!
//! Every JSON output is an object whose key `schema` names its JSON Schema and the
//! schema's version (`"skidlab.compare/1"`). The schemas are derived from the types
//! ([`super::schemas::schemas`]) and kept in the repository's `schemas/` (a test keeps the files equal to the
//! types, and CI validates every command's output against them), so a renamed or retyped key
//! fails before it reaches a user. A version is bumped when a key is removed, renamed or
//! retyped; added keys keep it.

use crate::analysis::records::Records;
use schemars::JsonSchema;
use serde::Serialize;

/// A command's result, renderable in every format.
pub trait Output: Serialize + JsonSchema {
    /// The JSON Schema's name and version, `skidlab.<command>[.<kind>]/<version>`.
    const SCHEMA: &'static str;

    /// The result for people: padded columns for a terminal, or Markdown tables.
    fn to_text(&self, markdown: bool) -> String;

    /// The result for machines as one table (CSV and Parquet): one row per record, one column
    /// per quantity, full precision, nulls for what is missing. `None`: this result has no
    /// table beyond its JSON, and CSV and Parquet are refused by name.
    fn records(&self) -> Option<Records> {
        None
    }
}

/// A result as its JSON value: `{"schema": …, …its fields}`.
pub fn to_json<T: Output>(r: &T) -> serde_json::Value {
    let mut v = serde_json::to_value(r).expect("a typed result serialises");
    let fields = std::mem::take(v.as_object_mut().expect("a result is a JSON object"));
    let mut o = serde_json::Map::new();
    o.insert("schema".into(), T::SCHEMA.into());
    o.extend(fields);
    serde_json::Value::Object(o)
}

/// A result as pretty JSON text, one value and a newline.
pub fn to_json_text<T: Output>(r: &T) -> String {
    serde_json::to_string_pretty(&to_json(r)).expect("JSON serialises") + "\n"
}
