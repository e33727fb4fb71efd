//! `skidlab compare A B`: two sweeps cell by cell (see [`crate::analysis::compare`]).

use super::super::args::*;
use super::super::common::*;
use anyhow::Result;

pub(crate) fn compare(a: CompareArgs) -> Result<()> {
    check_format(
        a.format,
        &[
            FormatArg::Table,
            FormatArg::Markdown,
            FormatArg::Csv,
            FormatArg::Json,
        ],
        "compare",
    )?;
    let mut sa = open_set(std::slice::from_ref(&a.a), false)?;
    let mut sb = open_set(std::slice::from_ref(&a.b), false)?;
    for set in [&mut sa, &mut sb] {
        let c = verified(set)?;
        for p in c.problems() {
            errln!("warning: {p}");
        }
    }
    let by: Vec<String> = if a.by.is_empty() {
        let gb = &sb.manifest().grid_columns;
        std::iter::once("controller".to_string())
            .chain(
                sa.manifest()
                    .grid_columns
                    .iter()
                    .filter(|c| *c != "controller" && gb.contains(c))
                    .cloned(),
            )
            .collect()
    } else {
        a.by.clone()
    };
    for (set, which) in [(&sa, &a.a), (&sb, &a.b)] {
        let names = crate::ops::view::column_names(set)?;
        if let Some(c) = by.iter().find(|c| !names.contains(c)) {
            let hint = crate::text::did_you_mean(c, names.iter().map(String::as_str))
                .map(|s| format!("did you mean `{s}`? "))
                .unwrap_or_default();
            return Err(UsageError(format!(
                "--by: {} has no column `{c}`; {hint}its columns are: {}",
                which.display(),
                names.join(", ")
            ))
            .into());
        }
    }
    let rows = crate::analysis::compare::compare(&sa, &sb, &by)?;
    let t = crate::analysis::compare::table(&rows);
    let text = match a.format {
        FormatArg::Json => {
            let v = serde_json::json!({
                "a": {"dir": a.a, "experiment": sa.manifest().experiment_name, "hash": sa.manifest().experiment_hash},
                "b": {"dir": a.b, "experiment": sb.manifest().experiment_name, "hash": sb.manifest().experiment_hash},
                "by": by,
                "cells": rows,
            });
            serde_json::to_string_pretty(&v).expect("JSON serialises") + "\n"
        }
        FormatArg::Csv => t.to_csv(),
        FormatArg::Markdown => t.to_markdown(),
        _ => format!(
            "B = {} vs A = {}; differences B − A with 95 % intervals: paired runs (same cell, replicate and seed in both) by Newcombe's paired score interval and a paired t interval, independent ones by Newcombe's and Welch's\n{}",
            a.b.display(),
            a.a.display(),
            t.to_aligned()
        ),
    };
    match &a.out {
        Some(out) => write_out(out, text.as_bytes(), "--out")?,
        None => write_stdout(&text)?,
    }
    if let Some(dir) = &a.plots {
        plot(dir, rows, &a)?;
    }
    Ok(())
}

/// `--plots DIR`: the differences as a forest plot.
fn plot(
    dir: &std::path::Path,
    rows: Vec<crate::analysis::compare::CompareRow>,
    a: &CompareArgs,
) -> Result<()> {
    use crate::analysis::plot::compare::{CompareForest, MAX_ROWS};
    let sc = scale(a.dpi)?;
    if rows.len() > MAX_ROWS {
        return Err(UsageError(format!(
            "--plots: {} cells, more than the {MAX_ROWS} one figure shows (a row each); group by fewer columns with --by",
            rows.len()
        ))
        .into());
    }
    crate::store::sink::refuse_inside_sweep(&dir.join("x"))
        .map_err(|e| UsageError(format!("--plots: {e}")))?;
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("creating --plots directory {}: {e}", dir.display()))?;
    let fig = CompareForest {
        rows,
        a: a.a.display().to_string(),
        b: a.b.display().to_string(),
    };
    let written = crate::analysis::plot::figure::save_png_and_svg(&dir.join("compare"), &fig, &sc)?;
    errln!(
        "{} figure files written to {}",
        written.len(),
        dir.display()
    );
    Ok(())
}
