//! A search directory set (`[rare_event]` or `[worst_case]`, or their shards) read for its
//! summary: the state verified against its parts before a number of it is given (the
//! command line's `summarize` and `check`, and the Python package, share this).

use crate::analysis::search_summary::{RareEventSummary, WorstCaseSummary};
use crate::exec::search::{read_set, SearchError};
use crate::registry::Registry;
use std::path::PathBuf;

/// What a stray file in a search's `runs/` is.
pub const STRAY: &str =
    "not a part the state file lists; a reader of runs/ would read it too: move it out of runs/";

/// Every search directory of `dirs` verified against its parts (`exec::search::verify`): an
/// error for a damaged part or an edited result; the stray files of their `runs/`.
pub fn verify_dirs(dirs: &[PathBuf], reg: &Registry) -> Result<Vec<String>, SearchError> {
    let mut strays = vec![];
    for d in dirs {
        if let Some(s) = crate::exec::rare_event::verify(d, reg)? {
            strays.extend(s);
        } else if let Some(s) = crate::exec::worst_case::verify(d, reg)? {
            strays.extend(s);
        }
    }
    Ok(strays)
}

/// A search's summary, of either kind.
#[derive(Debug)]
pub enum Summary {
    RareEvent(RareEventSummary),
    WorstCase(WorstCaseSummary),
}

/// The summary of the search in `dirs`, verified, with its stray files; `None` if `dirs`
/// hold no search.
pub fn summary(
    dirs: &[PathBuf],
    reg: &Registry,
) -> Result<Option<(Summary, Vec<String>)>, SearchError> {
    if let Some(state) = read_set(dirs, &crate::store::layout::RARE_EVENT_FILES)? {
        let strays = verify_dirs(dirs, reg)?;
        let s = crate::analysis::search_summary::rare_event(&state);
        return Ok(Some((Summary::RareEvent(s), strays)));
    }
    if let Some(state) = read_set(dirs, &crate::store::layout::WORST_CASE_FILES)? {
        let strays = verify_dirs(dirs, reg)?;
        let s = crate::analysis::search_summary::worst_case(&state, &dirs[0]);
        return Ok(Some((Summary::WorstCase(s), strays)));
    }
    Ok(None)
}

/// A search's part files to read, and the stray files of its `runs/` left out.
pub type VerifiedParts = (Vec<PathBuf>, Vec<String>);

/// The part files of the search in `dirs`, verified (the state against its parts, as
/// [`summary`] verifies it), without the stray files of `runs/`, which are returned beside
/// them; `None` if `dirs` hold no search.
pub fn verified_parts(
    dirs: &[PathBuf],
    reg: &Registry,
) -> Result<Option<VerifiedParts>, SearchError> {
    let rare = read_set::<serde_json::Value, serde_json::Value>(
        dirs,
        &crate::store::layout::RARE_EVENT_FILES,
    )?;
    let worst = match rare {
        Some(_) => None,
        None => read_set::<serde_json::Value, serde_json::Value>(
            dirs,
            &crate::store::layout::WORST_CASE_FILES,
        )?,
    };
    if rare.is_none() && worst.is_none() {
        return Ok(None);
    }
    let strays = verify_dirs(dirs, reg)?;
    let mut parts = vec![];
    for d in dirs {
        let files = crate::store::dataset::part_files(d).map_err(|e| SearchError::Corrupt {
            path: d.clone(),
            message: e.to_string(),
        })?;
        parts.extend(
            files
                .into_iter()
                .filter(|p| !strays.contains(&p.display().to_string())),
        );
    }
    Ok(Some((parts, strays)))
}
