//! `skidlab check`: is a sweep complete and intact?

use super::super::prelude::*;
use crate::store::integrity::Verify;
use crate::store::search_state::BadFile;

pub(crate) fn check(mut a: CheckArgs, reg: &Registry) -> Result<()> {
    a.dirs = super::search::dedupe_searches(&a.dirs, a.dedupe)?;
    for kind in &crate::store::layout::SEARCH_FILES {
        if let Some(mut r) = crate::store::search_dir::check_set(&a.dirs, kind)? {
            // The parts' hashes first; with all of them intact, the results they give.
            if r.bad_parts.is_empty() {
                match super::search::verify_dirs(&a.dirs, reg) {
                    Ok(strays) => r.bad_parts.extend(
                        strays
                            .into_iter()
                            .map(|s| BadFile::new(s, super::search::STRAY)),
                    ),
                    Err(e) => r
                        .bad_parts
                        .push(BadFile::new(kind.state_file, format!("{e:#}"))),
                }
                r.complete &= r.bad_parts.is_empty();
                r.corrupt = !r.bad_parts.is_empty();
            }
            return search(&a, &r);
        }
    }
    let mode = if a.fast { Verify::Fast } else { Verify::Full };
    let r = crate::ops::check::check(&a.dirs, mode, a.dedupe, reg)?;
    emit(&r, a.format, None, "check")?;
    if r.complete {
        Ok(())
    } else if r.over_complete {
        Err(UsageError("over-complete: some runs are held twice (see above); name each shard's directory once, or pass --dedupe".into()).into())
    } else if r.corrupt {
        Err(CorruptParts(r.bad_parts.len() + r.bad_traces.len()).into())
    } else if !r.stray_files.is_empty() {
        Err(anyhow::anyhow!(
            "{} file(s) in runs/ that are not parts of this sweep (see above): move them out, since readers of DIR/runs take every file",
            r.stray_files.len()
        ))
    } else {
        Err(Incomplete.into())
    }
}

/// A `[rare_event]` or `[worst_case]` directory (or its shards): every part against its
/// recorded hash, and the cells' state.
fn search(a: &CheckArgs, r: &crate::store::search_state::SearchCheck) -> Result<()> {
    emit(r, a.format, None, "check")?;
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
