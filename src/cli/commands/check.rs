//! `skidlab check`: is a sweep complete and intact?

use super::super::args::*;
use super::super::common::*;
use crate::registry::Registry;
use crate::store::integrity::Verify;
use anyhow::Result;

pub(crate) fn check(a: CheckArgs, reg: &Registry) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "check")?;
    if let [dir] = &a.dirs[..] {
        if let Some(r) = crate::exec::rare_event::check(dir)? {
            return rare_event(&a, &r);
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

/// A `[rare_event]` directory: every part against its recorded hash, and the cells' state.
fn rare_event(a: &CheckArgs, r: &crate::exec::rare_event::RareEventCheck) -> Result<()> {
    if a.format == FormatArg::Json {
        outln!(
            "{}",
            serde_json::to_string_pretty(r).expect("JSON serialises")
        )?;
    } else {
        outln!(
            "rare-event run of \"{}\" ({}): {} parts, {} runs; {} of {} cells final",
            r.experiment_name,
            r.status,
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
                "complete: every part matches its recorded SHA-256 and every cell has its estimate"
            )?;
        }
    }
    if r.complete {
        Ok(())
    } else if !r.bad_parts.is_empty() {
        Err(CorruptParts(r.bad_parts.len()).into())
    } else {
        Err(Incomplete.into())
    }
}
