//! The one exporter: any typed result ([`Output`]) in any format the command accepts, to
//! standard output or `--out FILE` (hyperfine's exporters, one per format, are the model).

use super::args::FormatArg;
use super::error::UsageError;
use super::output::{write_out, write_stdout};
use crate::ops::output::{to_json_text, Output};
use anyhow::{Context, Result};
use std::path::Path;

/// Before any work: Parquet is binary, so it needs `--out FILE`.
pub(crate) fn check_parquet_out(format: FormatArg, out: Option<&Path>) -> Result<()> {
    if format == FormatArg::Parquet && out.is_none() {
        return Err(UsageError("--format parquet needs --out FILE".into()).into());
    }
    Ok(())
}

/// Render `r` as `format` into `out` (or standard output): table and Markdown for people,
/// JSON with its schema name, CSV and Parquet from the result's machine table. `command`
/// names the command where a result has no table for CSV or Parquet.
pub(crate) fn emit<T: Output>(
    r: &T,
    format: FormatArg,
    out: Option<&Path>,
    command: &str,
) -> Result<()> {
    check_parquet_out(format, out)?;
    let bytes = match format {
        FormatArg::Table => r.to_text(false).into_bytes(),
        FormatArg::Markdown => r.to_text(true).into_bytes(),
        FormatArg::Json => to_json_text(r).into_bytes(),
        FormatArg::Csv | FormatArg::Parquet => {
            let Some(records) = r.records() else {
                return Err(UsageError(format!(
                    "--format {}: `{command}` has no table for machines; use --format json",
                    format.name()
                ))
                .into());
            };
            if format == FormatArg::Csv {
                records.to_csv().into_bytes()
            } else {
                let what = out.map_or("standard output".into(), |p| p.display().to_string());
                records
                    .to_parquet()
                    .with_context(|| format!("encoding --out {what} as Parquet"))?
            }
        }
    };
    match out {
        Some(p) => write_out(p, &bytes, "--out"),
        None => write_stdout(std::str::from_utf8(&bytes).expect("text formats are UTF-8")),
    }
}
