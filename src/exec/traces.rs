//! A sweep's trace files: writing one (its SHA-256 in the shard's trace ledger first, then the
//! file under its name), and, on `--resume`, rewriting the listed traces of runs already on
//! disk that are missing or fail verification ([`crate::store::trace_check`]), as a chunk is
//! redone. A trace depends only on the plan and its run id, so a rewritten trace is bit for bit
//! the one first written.

use super::error::RunnerError;
use super::sweep_options::DoneChunk;
use crate::experiment::Plan;
use crate::sim;
use crate::store::layout::{trace_path, TRACES_DIR};
use crate::store::ledger::{append_ledger, read_trace_ledger, sha256_bytes, TraceEntry};
use crate::store::manifest::{Manifest, ShardName};
use crate::store::trace_check::verify_trace;
use crate::store::trace_file::{encode_trace, TraceInfo};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Write run `run_id`'s trace into `dir`'s traces, recorded in `shard`'s trace ledger before the
/// file takes its name (so every trace on disk has been recorded).
pub(super) fn write_trace(
    dir: &Path,
    shard: &ShardName,
    run_id: u64,
    plant: sim::PlantModel,
    trace: &sim::Trace,
) -> Result<(), RunnerError> {
    let path = trace_path(dir, run_id);
    let info = TraceInfo {
        run_id: Some(run_id),
        plant,
    };
    let bytes = encode_trace(&path, &trace.samples, info)?;
    let entry = TraceEntry {
        run_id,
        file: crate::store::layout::trace_file_stem(run_id) + ".parquet",
        sha256: sha256_bytes(&bytes),
        bytes: bytes.len() as u64,
        rows: trace.samples.len() as u64,
    };
    append_ledger(dir, shard, &entry).map_err(|source| RunnerError::Io {
        what: "appending to the trace ledger",
        path: dir.join(shard.trace_ledger_file()),
        source,
    })?;
    crate::store::sink::write_bytes_atomic(&path, &bytes)?;
    Ok(())
}

/// The traces directory of `dir`, made if `ids` is not empty.
pub(super) fn make_traces_dir(dir: &Path, ids: &BTreeSet<u64>) -> Result<(), RunnerError> {
    if ids.is_empty() {
        return Ok(());
    }
    let trace_dir = dir.join(TRACES_DIR);
    std::fs::create_dir_all(&trace_dir).map_err(|source| RunnerError::Io {
        what: "cannot create the traces directory",
        path: trace_dir,
        source,
    })
}

/// On resume: every trace `m` lists whose run is in a chunk already on disk (`done`), kept if
/// it verifies, else moved aside into `_corrupt/` (recorded in `moved`) and simulated and
/// written again; the temporaries of the shard's traces a killed writer left are removed.
/// Returns the run ids whose traces were written.
pub(super) fn repair_traces(
    plan: &Plan,
    dir: &Path,
    m: &Manifest,
    done: &BTreeMap<u64, DoneChunk>,
    moved: &mut Vec<(PathBuf, PathBuf, String)>,
) -> Result<Vec<u64>, RunnerError> {
    let io = |path: PathBuf| {
        move |source| RunnerError::Io {
            what: "repairing the traces in",
            path,
            source,
        }
    };
    let listed: BTreeSet<u64> = m.traces.iter().flatten().copied().collect();
    make_traces_dir(dir, &listed)?;
    remove_temporaries(&dir.join(TRACES_DIR), m).map_err(io(dir.join(TRACES_DIR)))?;
    let shard = m.shard_name();
    let ledger = read_trace_ledger(dir, &shard).map_err(io(dir.join(shard.trace_ledger_file())))?;
    let mut todo = BTreeSet::new();
    for &id in &listed {
        let on_disk = m
            .local_index(id)
            .is_some_and(|j| done.contains_key(&(j / m.chunk_runs.max(1))));
        if !on_disk {
            continue; // its chunk is simulated now, trace and all
        }
        let path = trace_path(dir, id);
        if std::fs::symlink_metadata(&path).is_ok() {
            match verify_trace(&path, ledger.get(&id), &shard.trace_ledger_file()) {
                Ok(()) => continue,
                Err(why) => {
                    let to = crate::store::integrity::move_aside(&path, dir)
                        .map_err(io(path.clone()))?;
                    moved.push((path, to, why.to_string()));
                }
            }
        }
        todo.insert(id);
    }
    move_strays(dir, m, &listed, moved)?;
    let ids: Vec<u64> = todo.iter().copied().collect();
    for (rec, trace) in super::simulate::simulate_runs(plan, &ids, &todo) {
        if let Some(t) = trace {
            write_trace(
                dir,
                &shard,
                rec.spec.run_id,
                rec.spec.config.plant_model,
                &t,
            )?;
        }
    }
    Ok(ids)
}

/// Move aside the trace files of runs `m`'s shard owns but does not list (`listed`): no writer
/// of this sweep wrote them.
fn move_strays(
    dir: &Path,
    m: &Manifest,
    listed: &BTreeSet<u64>,
    moved: &mut Vec<(PathBuf, PathBuf, String)>,
) -> Result<(), RunnerError> {
    let traces_dir = dir.join(TRACES_DIR);
    for f in crate::store::dataset::trace_files(dir) {
        let id = f
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(crate::store::trace_check::parse_trace_name);
        let Some(id) = id.filter(|&id| !listed.contains(&id) && m.local_index(id).is_some()) else {
            continue;
        };
        if f.parent() != Some(traces_dir.as_path()) {
            continue;
        }
        let to =
            crate::store::integrity::move_aside(&f, dir).map_err(|source| RunnerError::Io {
                what: "moving a stray trace aside from",
                path: f.clone(),
                source,
            })?;
        let why = crate::store::trace_check::TraceProblem::NotListed { run_id: id };
        moved.push((f, to, why.to_string()));
    }
    Ok(())
}

/// Remove the temporaries of `m`'s shard's traces (`.run-IIIIIIII.parquet.<pid>-<n>.tmp`, left
/// by a writer killed mid-trace) from the traces directory `dir`. Another shard's, which a live
/// writer may be filling, are left alone.
fn remove_temporaries(dir: &Path, m: &Manifest) -> std::io::Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        let run_id = name
            .strip_prefix('.')
            .filter(|n| n.ends_with(".tmp"))
            .and_then(|n| n.find(".parquet.").map(|i| &n[..i + ".parquet".len()]))
            .and_then(crate::store::trace_check::parse_trace_name);
        if run_id.is_some_and(|id| m.local_index(id).is_some()) {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}
