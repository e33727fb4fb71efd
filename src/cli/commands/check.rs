//! `skidlab check`: is a sweep complete and intact?

use super::super::args::*;
use super::super::common::*;
use crate::registry::Registry;
use crate::store::integrity::Verify;
use anyhow::Result;

pub(crate) fn check(a: CheckArgs, reg: &Registry) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "check")?;
    for kind in [
        &crate::exec::rare_event::KIND,
        &crate::exec::worst_case::KIND,
    ] {
        if let Some(mut r) = crate::exec::search::check_set(&a.dirs, kind)? {
            // The parts' hashes first; with all of them intact, the results they give.
            if r.bad_parts.is_empty() {
                match super::search::verify_dirs(&a.dirs, reg) {
                    Ok(strays) => r.bad_parts.extend(
                        strays
                            .into_iter()
                            .map(|s| (s, super::search::STRAY.to_string())),
                    ),
                    Err(e) => r.bad_parts.push((kind.state_file.into(), format!("{e:#}"))),
                }
                r.complete &= r.bad_parts.is_empty();
            }
            return search(&a, &r);
        }
    }
    let mode = if a.fast { Verify::Fast } else { Verify::Full };
    let r = crate::ops::check::check(&a.dirs, mode, a.dedupe, reg)?;
    if a.format == FormatArg::Json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&r).expect("JSON serialises")
        )?;
    } else {
        out!("{}", r.to_text())?;
    }
    if r.complete {
        Ok(())
    } else if r.over_complete {
        Err(UsageError("over-complete: some runs are held twice (see above); name each shard's directory once, or pass --dedupe".into()).into())
    } else if r.corrupt {
        Err(CorruptParts(r.bad_parts.len()).into())
    } else {
        Err(Incomplete.into())
    }
}

/// A `[rare_event]` or `[worst_case]` directory (or its shards): every part against its
/// recorded hash, and the cells' state.
fn search(a: &CheckArgs, r: &crate::exec::search::SearchCheck) -> Result<()> {
    if a.format == FormatArg::Json {
        outln!(
            "{}",
            serde_json::to_string_pretty(r).expect("JSON serialises")
        )?;
    } else {
        outln!(
            "{} run of \"{}\" ({}): {} parts, {} runs; {} of {} cells final",
            r.kind,
            r.experiment_name,
            crate::exec::search::status_text(r.status, &r.missing_shards),
            r.parts,
            r.runs,
            r.cells_done,
            r.cells
        )?;
        for (f, why) in &r.bad_parts {
            outln!("corrupt: {f}: {why}")?;
        }
        if r.complete {
            outln!(
                "complete: every part matches its recorded SHA-256 and every cell has its result"
            )?;
        }
    }
    if r.complete {
        Ok(())
    } else if !r.bad_parts.is_empty() {
        Err(anyhow::anyhow!(
            "{} problem(s) found (see above): a damaged part, an edited state file or a stray file; `skidlab run … --resume` redoes damaged steps and rewrites edited results, a stray file must be moved out of runs/",
            r.bad_parts.len()
        ))
    } else {
        Err(Incomplete.into())
    }
}
