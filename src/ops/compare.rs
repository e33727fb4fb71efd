//! `compare`: two sweeps cell by cell (see [`crate::analysis::compare`]), with which sweeps
//! they are.

use super::output::Output;
use super::OpError;
use crate::analysis::compare::{self, CompareRow};
use crate::analysis::records::{f64_cell, Kind, Records};
use crate::store::dataset::Cell;
use crate::store::sweep_set::SweepSet;
use schemars::JsonSchema;
use serde::Serialize;
use std::path::Path;

/// One side of a comparison.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SweepRef {
    /// The directory as given.
    pub dir: String,
    pub experiment: String,
    /// The experiment's identity hash.
    pub hash: String,
}

/// What `compare` found: B − A per cell.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct CompareReport {
    pub a: SweepRef,
    pub b: SweepRef,
    /// The columns that make a cell.
    pub by: Vec<String>,
    /// The level of every `_lo`/`_hi` interval.
    pub confidence: f64,
    pub cells: Vec<CompareRow>,
}

impl SweepRef {
    fn of(dir: &Path, set: &SweepSet) -> SweepRef {
        SweepRef {
            dir: dir.display().to_string(),
            experiment: set.manifest().experiment_name.clone(),
            hash: set.manifest().experiment_hash.clone(),
        }
    }
}

/// Compare sweep `b` (at `dir_b`) with `a`, cell by cell over `by`; an empty `by` means the
/// controller and every grid column the two share.
pub fn compare(
    (dir_a, a): (&Path, &SweepSet),
    (dir_b, b): (&Path, &SweepSet),
    by: &[String],
    confidence: f64,
) -> Result<CompareReport, OpError> {
    let by: Vec<String> = if by.is_empty() {
        let gb = &b.manifest().grid_columns;
        std::iter::once("controller".to_string())
            .chain(
                a.manifest()
                    .grid_columns
                    .iter()
                    .filter(|c| *c != "controller" && gb.contains(c))
                    .cloned(),
            )
            .collect()
    } else {
        by.to_vec()
    };
    for (set, which) in [(a, dir_a), (b, dir_b)] {
        let names = super::view::column_names(set)?;
        if let Some(c) = by.iter().find(|c| !names.contains(c)) {
            let hint = crate::text::did_you_mean(c, names.iter().map(String::as_str))
                .map(|s| format!("did you mean `{s}`? "))
                .unwrap_or_default();
            return Err(OpError::option(
                "--by",
                format!(
                    "{} has no column `{c}`; {hint}its columns are: {}",
                    which.display(),
                    names.join(", ")
                ),
            ));
        }
    }
    Ok(CompareReport {
        a: SweepRef::of(dir_a, a),
        b: SweepRef::of(dir_b, b),
        cells: compare::compare(a, b, &by, confidence)?,
        by,
        confidence,
    })
}

impl Output for CompareReport {
    const SCHEMA: &'static str = "skidlab.compare/1";

    fn to_text(&self, markdown: bool) -> String {
        let t = compare::table(&self.cells, self.confidence);
        if markdown {
            return t.to_markdown();
        }
        format!(
            "B = {} vs A = {}; differences B − A with {} % intervals: paired runs (same cell, replicate and seed in both) by Newcombe's paired score interval and a paired t interval, independent ones by Newcombe's and Welch's\n{}",
            self.b.dir,
            self.a.dir,
            crate::text::level_percent(self.confidence),
            t.to_aligned()
        )
    }

    fn records(&self) -> Option<Records> {
        let rest = [
            ("method", Kind::Str),
            ("runs_a", Kind::U64),
            ("runs_b", Kind::U64),
            ("pairs", Kind::U64),
            ("failure_rate_a", Kind::F64),
            ("failure_rate_b", Kind::F64),
            ("failure_rate_diff", Kind::F64),
            ("failure_rate_diff_lo", Kind::F64),
            ("failure_rate_diff_hi", Kind::F64),
            ("failed_a_only", Kind::U64),
            ("failed_b_only", Kind::U64),
            ("rms_mean_a_m", Kind::F64),
            ("rms_mean_b_m", Kind::F64),
            ("rms_diff_m", Kind::F64),
            ("rms_diff_lo_m", Kind::F64),
            ("rms_diff_hi_m", Kind::F64),
        ];
        let rows = self.cells.iter().map(|c| {
            (
                c.cell.clone(),
                vec![
                    Cell::Str(c.method.into()),
                    Cell::U64(c.runs_a),
                    Cell::U64(c.runs_b),
                    Cell::U64(c.pairs),
                    f64_cell(c.failure_rate_a),
                    f64_cell(c.failure_rate_b),
                    f64_cell(c.failure_rate_diff),
                    f64_cell(c.failure_rate_diff_lo),
                    f64_cell(c.failure_rate_diff_hi),
                    Cell::U64(c.failed_a_only),
                    Cell::U64(c.failed_b_only),
                    f64_cell(c.rms_mean_a_m),
                    f64_cell(c.rms_mean_b_m),
                    f64_cell(c.rms_diff_m),
                    f64_cell(c.rms_diff_lo_m),
                    f64_cell(c.rms_diff_hi_m),
                ],
            )
        });
        Some(Records::of_points(&rest, rows.collect()))
    }
}
