//! `skidlab summarize`: tables, boundaries and figures of one or more sweep directories (see
//! [`crate::ops::summarize`]).

use super::super::args::*;
use super::super::common::*;
use crate::ops::{figures, summarize as op, view};
use crate::registry::Registry;
use anyhow::{Context, Result};

pub(crate) fn summarize(a: SummarizeArgs, reg: &Registry) -> Result<()> {
    if super::search::summarize(&a, reg)? {
        return Ok(());
    }
    // Flags checked before anything is written (a bad --dpi used to fail after --out).
    if let Some(dir) = &a.plots {
        scale(a.dpi)?;
        crate::store::sink::refuse_dir_inside_sweep(dir)
            .map_err(|e| UsageError(format!("--plots: {e}")))?;
    }
    let mut set = open_set(&a.dirs, a.view.dedupe)?;
    let r = view::resolve(&a.view.view(), &set, reg)?;
    if a.format == FormatArg::Parquet && a.out.is_none() {
        return Err(UsageError("--format parquet needs --out FILE".into()).into());
    }
    let c = verified(&mut set)?;
    for p in c.problems() {
        errln!("warning: {p}");
    }
    let s = op::summarize(&set, &r, reg)?;
    if let Some(p) = s.adaptive.as_ref().map(|a| &a.progress).filter(|p| !p.done) {
        errln!(
            "warning: {}: {}; every table is provisional: cells marked open will get more runs",
            set.dirs[0].display(),
            p.describe()
        );
    }
    match (a.format.text(), a.format, &a.out) {
        (_, FormatArg::Parquet, Some(out)) => {
            let batch = crate::analysis::report::to_batch(&s.summary)?;
            let mut bytes = vec![];
            crate::store::sink::write_single_batch(&mut bytes, &batch)
                .with_context(|| format!("encoding --out {} as Parquet", out.display()))?;
            write_out(out, &bytes, "--out")?;
        }
        (text, _, out) => {
            let text = match text {
                Some(f) => s.to_text(f),
                None => serde_json::to_string_pretty(&s.to_json()).expect("JSON serialises") + "\n",
            };
            match out {
                Some(out) => write_out(out, text.as_bytes(), "--out")?,
                None => out!("{text}")?,
            }
        }
    }
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
        if set.part_files()?.is_empty() {
            errln!("note: no sweep figures: the sweep has no rows yet");
        }
        let written = figures::write_figures(dir, &set, &r, reg, &scale(a.dpi)?)?;
        errln!(
            "{} figure files written to {}",
            written.len(),
            dir.display()
        );
    }
    Ok(())
}
