//! A search directory on disk: its state file (settings, every part with its SHA-256, each
//! cell's result once final) and its parts of ordinary run rows, one per batch step.

use super::algorithm::{grid_labels, Algorithm, Cell, Kind, SearchError, SearchOptions};
use crate::exec::error::RunnerError;
use crate::exec::record::{self, RunRecord};
use crate::experiment::Plan;
use crate::store::search_dir::{read_state, SearchDirError};
use crate::store::search_state::{CellState, PartEntry, SearchState};
use crate::store::sink;
use crate::store::Status;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The part file of batch step `step`.
pub(super) fn part_path(dir: &Path, kind: &Kind, step: u64) -> PathBuf {
    crate::store::layout::search_part_path(dir, kind.files.part_tag, step)
}

pub(super) fn write_state<M: Serialize, E: Serialize>(
    dir: &Path,
    kind: &Kind,
    state: &SearchState<M, E>,
) -> Result<(), SearchError> {
    sink::write_bytes_atomic(
        &dir.join(kind.files.state_file),
        &serde_json::to_vec_pretty(state).expect("the state serialises"),
    )
    .map_err(|e| SearchError::Runner(e.into()))
}

/// The state in `opts.out_dir`: this experiment's (with `--resume`), or a fresh one.
pub(super) fn open_state<A: Algorithm, M, E>(
    plan: &Plan,
    kind: &Kind,
    method: M,
    opts: &SearchOptions,
    cells: &[Cell<A>],
) -> Result<SearchState<M, E>, SearchError>
where
    M: DeserializeOwned,
    E: DeserializeOwned,
{
    let dir = &opts.out_dir;
    match read_state::<M, E>(dir, &kind.files)? {
        Some(s) if s.skidlab_version != env!("CARGO_PKG_VERSION") => Err(SearchError::Version {
            dir: dir.clone(),
            found: s.skidlab_version,
            ours: env!("CARGO_PKG_VERSION"),
        }),
        Some(s) if s.experiment_hash != plan.hash => Err(SearchDirError::Mismatch {
            dir: dir.clone(),
            differences: crate::experiment::identity::describe_differences(
                s.experiment_identity.as_ref(),
                Some(&plan.identity()),
            ),
            found: s.experiment_hash,
            ours: plan.hash.clone(),
        }
        .into()),
        Some(s) if s.shard != opts.shard.describe() => Err(SearchError::OtherShard {
            dir: dir.clone(),
            found: s.shard,
            ours: opts.shard.describe(),
        }),
        Some(s) if !opts.resume => Err(SearchError::Exists {
            kind: kind.files.name,
            dir: dir.clone(),
            name: s.experiment_name,
            status: s.status,
        }),
        Some(s) => Ok(s),
        None => {
            check_unclaimed(plan, kind, dir)?;
            Ok(fresh_state(plan, kind, method, opts, cells))
        }
    }
}

/// A directory with no state file of `kind` may still hold another run: a sweep's manifests,
/// another search's state, or parts in `runs/` (of another experiment, or of this one from a
/// run stopped before its first state write). Refuse all of them but the last, whose parts the
/// run rewrites bit for bit.
fn check_unclaimed(plan: &Plan, kind: &Kind, dir: &Path) -> Result<(), SearchError> {
    let h = crate::store::layout::holdings(dir).map_err(|source| RunnerError::Io {
        what: "cannot read the output directory",
        path: dir.to_path_buf(),
        source,
    })?;
    let step_key = format!("{}_step", kind.files.section);
    let prefix = format!("part-{}-b", kind.files.part_tag);
    let foreign: Vec<&PathBuf> = h
        .run_files
        .iter()
        .filter(|p| {
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            let ours = name.starts_with(&prefix)
                && name.ends_with(".parquet")
                && p.is_file()
                && crate::store::integrity::footer_value(p, "experiment_hash").as_deref()
                    == Some(plan.hash.as_str())
                && crate::store::integrity::footer_value(p, &step_key).is_some();
            !ours
        })
        .collect();
    let kinds = h.kinds();
    if kinds.is_empty() && foreign.is_empty() {
        return Ok(());
    }
    let what = if kinds.is_empty() {
        format!(
            "{} file(s) in {} that are not this experiment's [{}] parts (e.g. {}), and no {} says whose they are",
            foreign.len(),
            dir.join(crate::store::layout::RUNS_DIR).display(),
            kind.files.section,
            foreign[0].file_name().unwrap_or_default().to_string_lossy(),
            kind.files.state_file
        )
    } else {
        kinds.join(" and ")
    };
    Err(RunnerError::Claimed {
        dir: dir.to_path_buf(),
        what,
    }
    .into())
}

/// A new state for `cells`, nothing run yet.
fn fresh_state<A: Algorithm, M, E>(
    plan: &Plan,
    kind: &Kind,
    method: M,
    opts: &SearchOptions,
    cells: &[Cell<A>],
) -> SearchState<M, E> {
    {
        SearchState {
            format: kind.files.format.into(),
            experiment_name: plan.name.clone(),
            experiment_hash: plan.hash.clone(),
            experiment_identity: crate::experiment::identity::for_storage(plan),
            experiment_toml: plan.source.clone(),
            master_seed: plan.seed.to_string(),
            skidlab_version: env!("CARGO_PKG_VERSION").into(),
            schema_version: record::SCHEMA_VERSION,
            status: Status::Running,
            missing_shards: vec![],
            shard: opts.shard.describe(),
            method,
            parts: vec![],
            cells: cells
                .iter()
                .map(|c| CellState {
                    cell: c.place.index(plan),
                    grid_index: c.place.grid_index,
                    controller: plan.controllers[c.place.controller].name().into(),
                    grid: grid_labels(plan, c.place.grid_index),
                    repetition: c.place.repetition,
                    dims: c.algo.dims() as u64,
                    seed: c.algo.seed().to_string(),
                    result: None,
                    dir: None,
                })
                .collect(),
            runs: 0,
            wall_s: 0.0,
        }
    }
}

/// Write one step's rows as a part (temporary, synced, renamed) and return its entry.
pub(super) fn write_part(
    plan: &Plan,
    kind: &Kind,
    dir: &Path,
    step: u64,
    counters: &[record::PlanColumn],
    records: &[RunRecord],
) -> Result<PartEntry, SearchError> {
    let batch = record::to_batch(counters, records).map_err(|source| RunnerError::Batch {
        path: dir.to_path_buf(),
        source,
    })?;
    let path = part_path(dir, kind, step);
    let kv =
        |k: &str, v: &str| parquet::file::metadata::KeyValue::new(k.to_string(), v.to_string());
    let mut meta = vec![
        kv("skidlab.experiment_hash", &plan.hash),
        kv("skidlab.experiment_name", &plan.name),
        kv("skidlab.master_seed", &plan.seed.to_string()),
        kv(
            &format!("skidlab.{}_step", kind.files.section),
            &step.to_string(),
        ),
        kv(
            "skidlab.schema_version",
            &record::SCHEMA_VERSION.to_string(),
        ),
        kv("skidlab.version", env!("CARGO_PKG_VERSION")),
    ];
    for (k, v) in crate::store::identity::experiment_text(&plan.source) {
        meta.push(kv(
            &format!("{}{k}", crate::store::identity::KEY_PREFIX),
            &v,
        ));
    }
    let tmp = sink::TempPart::write(&path, dir, &batch, meta).map_err(RunnerError::from)?;
    let entry = PartEntry {
        step,
        file: path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned(),
        rows: records.len() as u64,
        sha256: tmp.sha256.clone(),
        bytes: tmp.bytes,
    };
    tmp.commit(&path).map_err(RunnerError::from)?;
    Ok(entry)
}

/// (run_id, margin_m) of a part, sorted by run id.
pub(super) fn read_margins(
    path: &Path,
) -> Result<Vec<(u64, f64)>, crate::store::dataset::DatasetError> {
    use crate::columns::col;
    use crate::store::dataset::{for_each_row, Cell};
    let mut out = vec![];
    for_each_row(path, &[col::RUN_ID, col::MARGIN_M], |row| {
        if let [Cell::U64(i), Cell::F64(g)] = row {
            out.push((*i, *g));
        }
        Ok(())
    })?;
    out.sort_by_key(|r| r.0);
    Ok(out)
}
