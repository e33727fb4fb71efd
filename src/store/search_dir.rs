//! A search directory read from disk (`_rare_event.json`, `_worst_case.json` and the parts
//! they list): one directory's state file, the shards of one search read as one (their cells
//! merged in plan order), `check` (every part against its recorded SHA-256) and `--dedupe`.
//! Everything here reads; the executor that writes these files is `crate::exec::search`.

use super::layout::{distinct_dirs, read_state_json, SearchFiles, StateFileRead, RUNS_DIR};
use super::search_state::{BadFile, SearchCheck, SearchShard, SearchState};
use super::{Shard, Status};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Errors reading a search directory or a set of them.
#[derive(Debug, thiserror::Error)]
pub enum SearchDirError {
    #[error("cannot read the search's state {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("{dir} holds a run of another experiment (hash {found}, this file's is {ours}){differences}; choose another --out")]
    Mismatch {
        dir: PathBuf,
        found: String,
        ours: String,
        /// ": they differ in …" (empty when the state does not say).
        differences: String,
    },
    #[error(
        "{dir} holds no {kind} run, unlike the first directory named; name the shards of one run"
    )]
    NotInSet { dir: PathBuf, kind: &'static str },
    #[error("{message}")]
    SetShards { message: String },
}

impl SearchDirError {
    /// Whether the error is the user's input (directories that do not belong together), not
    /// damage on disk.
    pub fn is_usage(&self) -> bool {
        match self {
            SearchDirError::Mismatch { .. }
            | SearchDirError::NotInSet { .. }
            | SearchDirError::SetShards { .. } => true,
            SearchDirError::Io { .. } | SearchDirError::Corrupt { .. } => false,
        }
    }
}

/// Read `kind`'s state file, if `dir` has one.
pub fn read_state<M: DeserializeOwned, E: DeserializeOwned>(
    dir: &Path,
    kind: &SearchFiles,
) -> Result<Option<SearchState<M, E>>, SearchDirError> {
    let path = dir.join(kind.state_file);
    read_state_json(&path).map_err(|e| match e {
        StateFileRead::Io(source) => SearchDirError::Io { path, source },
        StateFileRead::Json(e) => SearchDirError::Corrupt {
            path,
            message: format!("not a {} state file: {e}", kind.name),
        },
    })
}

/// The shard `K/N` a state file records.
fn shard_of(dir: &Path, kind: &SearchFiles, shard: &str) -> Result<Shard, SearchDirError> {
    Shard::parse(shard).map_err(|e| SearchDirError::Corrupt {
        path: dir.join(kind.state_file),
        message: format!("its shard: {e}"),
    })
}

/// Verify every part of the search in `dir` against its recorded SHA-256. `None` if `dir`
/// holds no search of `kind`.
pub fn check(dir: &Path, kind: &SearchFiles) -> Result<Option<SearchCheck>, SearchDirError> {
    let Some(state) = read_state::<serde::de::IgnoredAny, serde::de::IgnoredAny>(dir, kind)? else {
        return Ok(None);
    };
    let mut bad = vec![];
    for e in &state.parts {
        let path = dir.join(RUNS_DIR).join(&e.file);
        match super::ledger::sha256_file(&path) {
            Err(err) => bad.push(BadFile::new(&e.file, format!("cannot read it: {err}"))),
            Ok((sha, _)) if sha != e.sha256 => bad.push(BadFile::new(
                &e.file,
                format!("SHA-256 {sha}, recorded {}", e.sha256),
            )),
            Ok(_) => {}
        }
    }
    let cells_done = state.cells.iter().filter(|c| c.result.is_some()).count() as u64;
    let cells = state.cells.len() as u64;
    let shard = shard_of(dir, kind, &state.shard)?;
    let complete = cells_done == cells && state.status == Status::Complete;
    Ok(Some(SearchCheck {
        kind: kind.name.into(),
        experiment_name: state.experiment_name.clone(),
        complete: bad.is_empty() && complete,
        corrupt: !bad.is_empty(),
        status: state.status,
        missing_shards: vec![],
        shards_to_resubmit: if complete { vec![] } else { vec![shard.index] },
        shards: vec![SearchShard {
            index: shard.index,
            count: shard.count,
            directory: dir.display().to_string(),
            status: state.status,
            cells,
            cells_done,
        }],
        parts: state.parts.len() as u64,
        bad_parts: bad,
        runs: state.runs,
        cells,
        cells_done,
    }))
}

/// `--dedupe` for searches: `dirs` without each later directory that holds a shard of a search
/// of one of `kinds` an earlier one holds too (a copy, or the shard run twice: the same rows,
/// by determinism), and a note naming each left out (the first directory named wins).
/// Directories that hold no such search are kept as they are.
pub fn dedupe_dirs(
    dirs: &[PathBuf],
    kinds: &[SearchFiles],
) -> Result<(Vec<PathBuf>, Vec<String>), SearchDirError> {
    let mut kept = vec![];
    let mut seen: Vec<((String, String), PathBuf)> = vec![];
    let mut notes = vec![];
    for d in distinct_dirs(dirs) {
        let mut key = None;
        for kind in kinds {
            if let Some(st) = read_state::<serde::de::IgnoredAny, serde::de::IgnoredAny>(&d, kind)?
            {
                key = Some((st.experiment_hash, st.shard));
                break;
            }
        }
        let first = key
            .as_ref()
            .and_then(|k| seen.iter().find(|(s, _)| s == k))
            .map(|(k, p)| (k.1.clone(), p.clone()));
        match (first, key) {
            (Some((shard, first)), _) => notes.push(format!(
                "--dedupe: left out {}, which holds shard {shard} as {} does (first directory named wins)",
                d.display(),
                first.display()
            )),
            (None, key) => {
                if let Some(k) = key {
                    seen.push((k, d.clone()));
                }
                kept.push(d);
            }
        }
    }
    Ok((kept, notes))
}

/// The search directories `dirs` (one per shard, or one for all) read as one: their cells in
/// plan order, runs and wall time summed. `Ok(None)` if the first holds no search of `kind`.
/// All must be shards of one experiment, each shard once; the merged status is "complete"
/// only when every shard is there and complete, and names the missing shards otherwise.
pub fn read_set<M, E>(
    dirs: &[PathBuf],
    kind: &SearchFiles,
) -> Result<Option<SearchState<M, E>>, SearchDirError>
where
    M: DeserializeOwned,
    E: DeserializeOwned,
{
    let dirs = &distinct_dirs(dirs);
    let mut states = vec![];
    for (k, dir) in dirs.iter().enumerate() {
        match read_state::<M, E>(dir, kind)? {
            Some(mut s) => {
                for c in &mut s.cells {
                    c.dir = Some(dir.clone());
                }
                states.push((dir, s))
            }
            None if k == 0 => return Ok(None),
            None => {
                return Err(SearchDirError::NotInSet {
                    dir: dir.clone(),
                    kind: kind.name,
                })
            }
        }
    }
    let (first_dir, mut merged) = states.remove(0);
    if states.is_empty() && merged.shard == "1/1" {
        return Ok(Some(merged));
    }
    let several = !states.is_empty();
    let count = shard_of(first_dir, kind, &merged.shard)?.count;
    let mut seen = vec![None::<&Path>; count as usize];
    seen[shard_of(first_dir, kind, &merged.shard)?.index as usize - 1] = Some(first_dir);
    let mut complete = merged.status == Status::Complete;
    for (dir, s) in states {
        let sh = shard_of(dir, kind, &s.shard)?;
        check_member(first_dir, &merged, dir, &s, sh, &mut seen)?;
        complete &= s.status == Status::Complete;
        merged.runs += s.runs;
        merged.wall_s += s.wall_s;
        merged.cells.extend(s.cells);
    }
    merged.cells.sort_by_key(|c| c.cell);
    let missing: Vec<String> = (0..count)
        .filter(|k| seen[*k as usize].is_none())
        .map(|k| format!("{}/{count}", k + 1))
        .collect();
    if several {
        // The merged state stands for no one directory's parts.
        merged.parts.clear();
    }
    if missing.is_empty() {
        merged.shard = "1/1".into();
    }
    merged.status = if missing.is_empty() && complete {
        Status::Complete
    } else {
        Status::Running
    };
    merged.missing_shards = missing;
    Ok(Some(merged))
}

/// Whether state `s` (shard `sh`, from `dir`) belongs in the set that `first` (from
/// `first_dir`) opened: the same experiment and N, a shard not yet seen (marked in `seen`).
fn check_member<'a, M, E>(
    first_dir: &Path,
    first: &SearchState<M, E>,
    dir: &'a Path,
    s: &SearchState<M, E>,
    sh: Shard,
    seen: &mut [Option<&'a Path>],
) -> Result<(), SearchDirError> {
    if s.experiment_hash != first.experiment_hash {
        return Err(SearchDirError::Mismatch {
            dir: dir.to_path_buf(),
            found: s.experiment_hash.clone(),
            ours: first.experiment_hash.clone(),
            differences: crate::experiment::identity::describe_differences(
                s.experiment_identity.as_ref(),
                first.experiment_identity.as_ref(),
            ),
        });
    }
    if sh.count != seen.len() as u64 {
        return Err(SearchDirError::SetShards {
            message: format!(
                "{} holds shard {} but {} holds shard {}: the shards of one run share their N",
                dir.display(),
                s.shard,
                first_dir.display(),
                first.shard
            ),
        });
    }
    if let Some(other) = seen[sh.index as usize - 1] {
        return Err(SearchDirError::SetShards {
            message: format!(
                "{} and {} both hold shard {}: name each shard's directory once",
                other.display(),
                dir.display(),
                s.shard
            ),
        });
    }
    seen[sh.index as usize - 1] = Some(dir);
    Ok(())
}

/// [`check`] over the shards `dirs` of one search: every part of each, and whether the set
/// holds every shard once. `None` if the first holds no search of `kind`.
pub fn check_set(
    dirs: &[PathBuf],
    kind: &SearchFiles,
) -> Result<Option<SearchCheck>, SearchDirError> {
    let dirs = &distinct_dirs(dirs);
    let Some(merged) = read_set::<serde::de::IgnoredAny, serde::de::IgnoredAny>(dirs, kind)? else {
        return Ok(None);
    };
    let mut all: Option<SearchCheck> = None;
    for dir in dirs {
        let mut c = check(dir, kind)?.expect("read_set read it");
        if dirs.len() > 1 {
            for BadFile { file: f, .. } in &mut c.bad_parts {
                *f = dir.join(RUNS_DIR).join(&*f).display().to_string();
            }
        }
        all = Some(match all {
            None => c,
            Some(mut a) => {
                a.parts += c.parts;
                a.runs += c.runs;
                a.cells += c.cells;
                a.cells_done += c.cells_done;
                a.bad_parts.extend(c.bad_parts);
                a.complete &= c.complete;
                a.corrupt |= c.corrupt;
                a.shards_to_resubmit.extend(c.shards_to_resubmit);
                a.shards.extend(c.shards);
                a
            }
        });
    }
    let mut all = all.expect("at least one directory");
    all.status = merged.status;
    // "K/N" of the shards missing, as indices to resubmit.
    all.shards_to_resubmit.extend(
        merged
            .missing_shards
            .iter()
            .filter_map(|k| Shard::parse(k).ok())
            .map(|s| s.index),
    );
    all.shards_to_resubmit.sort_unstable();
    all.shards_to_resubmit.dedup();
    all.missing_shards = merged.missing_shards;
    all.complete &= all.status == Status::Complete;
    Ok(Some(all))
}
