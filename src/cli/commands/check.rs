//! `skidlab check`: is a sweep complete and intact?

use super::super::args::*;
use super::super::common::*;
use crate::registry::Registry;
use crate::store::integrity::Verify;
use anyhow::Result;

pub(crate) fn check(a: CheckArgs, reg: &Registry) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "check")?;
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
