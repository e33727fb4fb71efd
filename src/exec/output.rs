//! A shard's output directory: a fresh manifest, opening or resuming (locks, the manifest
//! checks, which parts on disk can be kept), and the writer that puts each finished chunk on
//! disk (traces, the part, its ledger line, then the manifest that counts it).

use super::error::RunnerError;
use super::record::{self, RunRecord};
use super::sweep_options::{ControllerTally, DoneChunk, SweepObserver, SweepOptions};
use crate::experiment::Plan;
use crate::sim;
use crate::store::identity::PartIdentity;
use crate::store::integrity::{self, Verify};
use crate::store::layout::{part_path, shard_lock_path};
use crate::store::ledger::LedgerEntry;
use crate::store::lock::{FileLock, LockAttempt};
use crate::store::manifest::{self, now_unix_s, Manifest, ShardName};
use crate::store::sink;
use crate::store::Shard;
use crate::store::Status;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// A fresh manifest for `plan`'s shard (of `round`, in an adaptive sweep).
pub fn new_manifest(
    plan: &Plan,
    shard: Shard,
    chunk_runs: u64,
    round: Option<&crate::adaptive::RoundPlan>,
) -> Manifest {
    let total = round.map_or_else(|| plan.total_runs(), |r| r.runs());
    let mut varied: Vec<String> = plan
        .grid
        .iter()
        .map(|g| g.axis)
        .chain(plan.random.iter().map(|r| r.axis))
        .map(|a| crate::columns::of_axis(a).to_string())
        .collect();
    varied.sort();
    varied.dedup();
    let grid: Vec<String> = plan
        .grid
        .iter()
        .map(|g| crate::columns::of_axis(g.axis).to_string())
        .collect();
    let now = now_unix_s();
    let mut m = Manifest {
        format: manifest::FORMAT.into(),
        skidlab_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: crate::build_info::GIT_REVISION.map(String::from),
        rustc_version: crate::build_info::RUSTC_VERSION.map(String::from),
        target: crate::build_info::TARGET.map(String::from),
        simd: Some(crate::build_info::simd()),
        schema_version: record::SCHEMA_VERSION,
        experiment_name: plan.name.clone(),
        experiment_source: plan.source_name.clone(),
        experiment_hash: plan.hash.clone(),
        experiment_text_hash: Some(plan.text_hash.clone()),
        experiment_identity: crate::experiment::identity::for_storage(plan),
        experiment_toml: plan.source.clone(),
        master_seed: plan.seed,
        total_runs: total,
        shard_index: shard.index,
        shard_count: shard.count,
        shard_runs: shard.runs(total),
        chunk_runs,
        chunk_runs_in_file: None,
        varied_columns: varied,
        grid_columns: grid,
        controllers: plan
            .controllers
            .iter()
            .map(|c| c.name().to_string())
            .collect(),
        status: Status::Running,
        completed_runs: 0,
        started_unix_s: now,
        updated_unix_s: now,
        round: round.cloned(),
        adaptive: round
            .and(plan.layout.adaptive())
            .map(|d| d.settings.clone()),
        threads: None,
        traces: None,
    };
    m.traces = Some(shard_traces(&m, &plan.traces, &[]));
    m
}

/// The runs of `m`'s shard among `listed` and `extra` (ascending, once each): the traces it
/// writes.
fn shard_traces(m: &Manifest, listed: &[u64], extra: &[u64]) -> Vec<u64> {
    let ids: std::collections::BTreeSet<u64> = listed
        .iter()
        .chain(extra)
        .copied()
        .filter(|&id| m.local_index(id).is_some())
        .collect();
    ids.into_iter().collect()
}

/// Take the lock at `path`, or say who holds it.
pub(super) fn lock(path: PathBuf) -> Result<FileLock, RunnerError> {
    FileLock::try_acquire(&path).map_err(|e| match e {
        LockAttempt::Held(h) => RunnerError::Locked { path, holder: h.0 },
        LockAttempt::Io(source) => RunnerError::Io {
            what: "cannot take the lock",
            path,
            source,
        },
    })
}

/// One sweep's rows come from one skidlab and one schema: refuse a manifest of another.
fn check_version(m: &Manifest, path: &Path) -> Result<(), RunnerError> {
    if m.schema_version == record::SCHEMA_VERSION && m.skidlab_version == env!("CARGO_PKG_VERSION")
    {
        return Ok(());
    }
    Err(RunnerError::Version {
        path: path.to_path_buf(),
        found: m.skidlab_version.clone(),
        schema: m.schema_version,
        ours: env!("CARGO_PKG_VERSION").into(),
        ours_schema: record::SCHEMA_VERSION,
    })
}

/// Check that manifest `m` describes `plan`'s shard `shard`, field by field (its version is
/// checked with every manifest's in [`open_output`]). A disagreement is an error naming the
/// field, never a reason to touch data.
fn check_manifest(
    m: &Manifest,
    path: &Path,
    plan: &Plan,
    opts: &SweepOptions,
) -> Result<(), RunnerError> {
    let (shard, total) = (opts.shard, opts.total_runs(plan));
    let checks: [(&'static str, u64, u64); 5] = [
        ("master_seed", m.master_seed, plan.seed),
        ("total_runs", m.total_runs, total),
        ("shard_index", m.shard_index, shard.index),
        ("shard_count", m.shard_count, shard.count),
        ("shard_runs", m.shard_runs, shard.runs(total)),
    ];
    for (field, found, expected) in checks {
        if found != expected {
            return Err(RunnerError::ManifestDisagrees {
                path: path.to_path_buf(),
                field,
                found: found.to_string(),
                expected: expected.to_string(),
            });
        }
    }
    // Every part carries the name too: an edited one would have them all taken for foreign.
    if m.experiment_name != plan.name {
        return Err(RunnerError::ManifestDisagrees {
            path: path.to_path_buf(),
            field: "experiment_name",
            found: format!("\"{}\"", m.experiment_name),
            expected: format!("\"{}\"", plan.name),
        });
    }
    if m.round != opts.round {
        return Err(RunnerError::ManifestDisagrees {
            path: path.to_path_buf(),
            field: "round",
            found: m.round.as_ref().map_or("none".into(), |r| {
                format!("round {} of {} runs", r.round, r.runs())
            }),
            expected: opts.round.as_ref().map_or("none".into(), |r| {
                format!("round {} of {} runs", r.round, r.runs())
            }),
        });
    }
    if m.chunk_runs == 0 {
        return Err(RunnerError::ManifestDisagrees {
            path: path.to_path_buf(),
            field: "chunk_runs",
            found: "0".into(),
            expected: "at least 1".into(),
        });
    }
    Ok(())
}

/// Check `dir` against `plan`, lock this shard, and return the manifest to continue with.
/// A directory holds one experiment at one shard count; part files no manifest accounts for
/// are refused, never adopted or overwritten.
pub(super) fn open_output(
    plan: &Plan,
    opts: &SweepOptions,
) -> Result<(Manifest, FileLock), RunnerError> {
    let dir = &opts.out_dir;
    refuse_searches(dir)?;
    std::fs::create_dir_all(dir).map_err(|source| RunnerError::Io {
        what: "cannot create the output directory",
        path: dir.clone(),
        source,
    })?;
    let me = opts.shard_name();
    let shard_lock = lock(shard_lock_path(dir, &me))?;
    // Shards of one sweep may start together in one directory (a job array): deciding what
    // the directory holds and registering this shard's manifest happen under a directory lock,
    // so two different experiments cannot both find it empty.
    let dir_lock = lock_dir(dir)?;
    let mine = dir.join(me.manifest_file());
    let manifests = Manifest::read_all(dir)?;
    let registered = check_directory(plan, opts, &manifests)?;
    let mine_registered = registered.contains(&me);
    let runs = dir.join(crate::store::dataset::RUNS_DIR);
    std::fs::create_dir_all(&runs).map_err(|source| RunnerError::Io {
        what: "cannot create the runs directory",
        path: runs.clone(),
        source,
    })?;
    let m = if mine_registered {
        // As read with the directory's parts (an edited chunk size is the parts').
        let m = match manifests.iter().find(|(p, _)| *p == mine) {
            Some((_, m)) => m.clone(),
            None => Manifest::read(&mine)?,
        };
        if !opts.resume {
            return Err(RunnerError::Exists {
                dir: dir.clone(),
                shard: format!("{}/{}", m.shard_index, m.shard_count),
                name: m.experiment_name,
                status: m.status,
            });
        }
        check_manifest(&m, &mine, plan, opts)?;
        let mut m = m;
        if m.status != Status::Complete {
            // Resumed: running again (an `interrupted` shard's writer is back).
            m.status = Status::Running;
        }
        list_traces(&mut m, plan, opts, &mine)?;
        m
    } else {
        let mut m = new_manifest(
            plan,
            opts.shard,
            opts.chunk_runs.max(1),
            opts.round.as_ref(),
        );
        m.traces = Some(shard_traces(&m, &plan.traces, &opts.traces));
        sink::write_bytes_atomic(
            &mine,
            &serde_json::to_vec_pretty(&m).expect("manifest serialises"),
        )?;
        m
    };
    drop(dir_lock);
    Ok((m, shard_lock))
}

/// On resume: the traces asked for now join those `m` lists, and the manifest at `path` is
/// rewritten if that changes the list. A manifest older than trace checksums lists none: the
/// experiment's and those on disk then join (and are rewritten with checksums).
fn list_traces(
    m: &mut Manifest,
    plan: &Plan,
    opts: &SweepOptions,
    path: &Path,
) -> Result<(), RunnerError> {
    let listed = m.traces.clone().unwrap_or_else(|| {
        let on_disk = crate::store::dataset::trace_files(&opts.out_dir)
            .into_iter()
            .filter_map(|f| crate::store::trace_check::parse_trace_name(f.file_name()?.to_str()?));
        plan.traces.iter().copied().chain(on_disk).collect()
    });
    let traces = Some(shard_traces(m, &listed, &opts.traces));
    if traces != m.traces {
        m.traces = traces;
        m.updated_unix_s = now_unix_s();
        sink::write_bytes_atomic(
            path,
            &serde_json::to_vec_pretty(m).expect("manifest serialises"),
        )?;
    }
    Ok(())
}

/// The directory lock of `dir` (blocking until it is free).
fn lock_dir(dir: &Path) -> Result<std::fs::File, RunnerError> {
    let path = crate::store::layout::dir_lock_path(dir);
    crate::store::lock::open_lock_file(&path)
        .and_then(|f| f.lock().map(|()| f))
        .map_err(|source| RunnerError::Io {
            what: "cannot take the directory lock",
            path,
            source,
        })
}

/// A search's directory is never a sweep's: refused before a lock or folder is made in it.
fn refuse_searches(dir: &Path) -> Result<(), RunnerError> {
    let h = crate::store::layout::holdings(dir).map_err(|source| RunnerError::Io {
        what: "cannot read the output directory",
        path: dir.to_path_buf(),
        source,
    })?;
    let searches = h.search_kinds();
    if searches.is_empty() {
        return Ok(());
    }
    Err(RunnerError::Claimed {
        dir: dir.to_path_buf(),
        what: searches.join(" and "),
    })
}

/// What `opts.out_dir` already holds must be this sweep's, from this version, with this
/// shard count, and every part there must belong to a registered shard. Returns the shards
/// registered.
fn check_directory(
    plan: &Plan,
    opts: &SweepOptions,
    manifests: &[(PathBuf, Manifest)],
) -> Result<std::collections::BTreeSet<ShardName>, RunnerError> {
    let dir = &opts.out_dir;
    let me = opts.shard_name();
    for (p, m) in manifests {
        check_version(m, p)?;
        if m.experiment_hash != plan.hash {
            return Err(RunnerError::Mismatch {
                dir: dir.clone(),
                name: m.experiment_name.clone(),
                found: m.experiment_hash.clone(),
                expected: plan.hash.clone(),
                differences: crate::experiment::identity::describe_differences(
                    m.experiment_identity.as_ref(),
                    Some(&plan.identity()),
                ),
            });
        }
    }
    // One shard count per round (rounds of an adaptive sweep may differ).
    if let Some((p, m)) = manifests
        .iter()
        .find(|(_, m)| m.shard_name().round == me.round && m.shard_count != opts.shard.count)
    {
        return Err(RunnerError::ShardCount {
            dir: dir.clone(),
            found: m.shard_count,
            example: p
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
        });
    }
    let registered: std::collections::BTreeSet<ShardName> =
        manifests.iter().map(|(_, m)| m.shard_name()).collect();
    for f in crate::store::dataset::part_files(dir)? {
        let name = f
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        // This version writes parts only into runs/: one directly in DIR is not its own.
        let in_runs = f.parent() == Some(dir.join(crate::store::dataset::RUNS_DIR).as_path());
        let known = in_runs
            && integrity::parse_part_name(&name)
                .is_some_and(|(name, _)| registered.contains(&name));
        if !known {
            return Err(RunnerError::Orphans {
                dir: dir.clone(),
                example: name,
            });
        }
    }
    Ok(registered)
}

/// Runs, failures and the RMS sum of the runs that did not fail, per controller, of a part
/// (so that progress and the closing summary cover the whole shard on resume).
fn tallies_of_part(
    path: &Path,
) -> Result<Vec<ControllerTally>, crate::store::dataset::DatasetError> {
    use crate::columns::col;
    use crate::store::dataset::{for_each_row, Cell};
    let mut out: Vec<ControllerTally> = vec![];
    let columns = [
        col::CONTROLLER,
        col::FAILED,
        col::RMS_ERROR_M,
        col::FAILED_AT_START,
    ];
    for_each_row(path, &columns, |row| {
        let [Cell::Str(name), failed, rms, at_start] = row else {
            return Ok(());
        };
        let failed = matches!(failed, Cell::Bool(true));
        let t = match out.iter().position(|t| t.controller == *name) {
            Some(i) => &mut out[i],
            None => {
                out.push(ControllerTally {
                    controller: name.clone(),
                    ..Default::default()
                });
                out.last_mut().expect("just pushed")
            }
        };
        t.runs += 1;
        t.failures += failed as u64;
        t.failed_at_start += matches!(at_start, Cell::Bool(true)) as u64;
        if let (false, Cell::F64(v)) = (failed, rms) {
            t.rms_sum += v;
        }
        Ok(())
    })?;
    Ok(out)
}

/// The chunks of this shard already on disk and verified, with their rows. Start-up work is
/// proportional to the files present, not to the chunks planned: the directory is listed once.
/// Stale temporaries of this shard (from a killed writer; this process holds the shard's lock,
/// so no live writer owns them) are removed; parts that fail verification are moved aside into
/// `_corrupt/` and redone. Returns `None` if interrupted.
pub(super) fn verified_chunks(
    dir: &Path,
    m: &Manifest,
    interrupt: &AtomicBool,
    moved: &mut Vec<(PathBuf, PathBuf, String)>,
) -> Result<Option<std::collections::BTreeMap<u64, DoneChunk>>, RunnerError> {
    let io = |source: std::io::Error| RunnerError::Io {
        what: "reading the shard's parts in",
        path: dir.to_path_buf(),
        source,
    };
    let me = m.shard_name();
    let (part_prefix, manifest_name) = (me.part_prefix(), me.manifest_file());
    let mut candidates = vec![];
    // Temporaries live in DIR (never in runs/, which readers open as a directory); parts in
    // DIR/runs.
    let runs = dir.join(crate::store::dataset::RUNS_DIR);
    for scan in [dir, runs.as_path()] {
        for (i, e) in std::fs::read_dir(scan).map_err(io)?.enumerate() {
            if i % 4096 == 0 && interrupt.load(Ordering::SeqCst) {
                return Ok(None);
            }
            let e = e.map_err(io)?;
            let name = e.file_name().to_string_lossy().into_owned();
            if sink::is_temp_for(&name, &part_prefix) || sink::is_temp_for(&name, &manifest_name) {
                let _ = std::fs::remove_file(e.path());
            } else if let Some((name, c)) = integrity::parse_part_name(&name) {
                if name == me && scan == runs {
                    candidates.push((c, e.path()));
                }
            }
        }
    }
    candidates.sort();
    let ledger = crate::store::ledger::read_ledger(dir, &me).map_err(io)?;
    let mut done = std::collections::BTreeMap::new();
    let mut relisted = vec![];
    for (c, path) in candidates {
        if interrupt.load(Ordering::SeqCst) {
            return Ok(None);
        }
        match integrity::verify_part(&path, m, c, &ledger, Verify::Full) {
            Ok(rows) => {
                if m.schema_version >= 2 && !ledger.contains_key(&c) {
                    // Verified by its own row checksum (the ledger was gone): recorded again
                    // below, so that the shard's ledger covers every part it keeps.
                    relisted.push((c, path.clone(), rows));
                }
                let tallies = tallies_of_part(&path)?;
                done.insert(c, DoneChunk { rows, tallies });
            }
            Err(why) => {
                let to = integrity::move_aside(&path, dir).map_err(io)?;
                moved.push((path, to, why.to_string()));
            }
        }
    }
    // After the walk: a ledger that exists again would make the walk's next part look
    // unlisted.
    for (c, path, rows) in relisted {
        relist(dir, &me, c, &path, rows).map_err(io)?;
    }
    Ok(Some(done))
}

/// Append part `path` (chunk `chunk`, `rows` rows, already verified) to shard `shard`'s
/// ledger in `dir`.
fn relist(
    dir: &Path,
    shard: &crate::store::manifest::ShardName,
    chunk: u64,
    path: &Path,
    rows: u64,
) -> std::io::Result<()> {
    let (sha256, bytes) = crate::store::ledger::sha256_file(path)?;
    let file = path
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned();
    let entry = LedgerEntry {
        chunk,
        file,
        sha256,
        bytes,
        rows,
    };
    crate::store::ledger::append_ledger(dir, shard, &entry)
}

/// A simulated chunk on its way to disk.
pub(super) struct Pending {
    pub(super) chunk: u64,
    pub(super) records: Vec<RunRecord>,
    pub(super) traces: Vec<(u64, sim::PlantModel, sim::Trace)>,
}

/// The writer side of [`run_sweep`]: for each chunk, its traces, its part file, then the
/// manifest counting it. Returns the manifest and the runs completed (including `skipped`).
pub(super) fn write_chunks(
    rx: std::sync::mpsc::Receiver<Pending>,
    counters: &[record::PlanColumn],
    mut manifest: Manifest,
    skipped: u64,
    dir: &Path,
    obs: &dyn SweepObserver,
) -> Result<(Manifest, u64), RunnerError> {
    let shard = manifest.shard_name();
    let manifest_path = dir.join(shard.manifest_file());
    let mut completed = skipped;
    for p in rx {
        for (id, plant, t) in &p.traces {
            super::traces::write_trace(dir, &shard, *id, *plant, t)?;
        }
        let batch =
            record::to_batch(counters, &p.records).map_err(|source| RunnerError::Batch {
                path: dir.to_path_buf(),
                source,
            })?;
        // Identity in the file; its hash in the ledger, synced before the file takes its name,
        // so that every part on disk has been recorded.
        let path = part_path(dir, &shard, p.chunk);
        let id = PartIdentity::expected(&manifest, p.chunk)
            .expect("the runner writes only its own chunks");
        debug_assert_eq!(id.rows, p.records.len() as u64);
        let mut kv = id.to_key_values(&manifest.experiment_toml, manifest.git_revision.as_deref());
        kv.push(crate::store::row_checksum::RowHasher::key_value(
            &batch, &kv,
        ));
        let tmp = sink::TempPart::write(&path, dir, &batch, kv)?;
        let entry = LedgerEntry {
            chunk: p.chunk,
            file: path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            sha256: tmp.sha256.clone(),
            bytes: tmp.bytes,
            rows: id.rows,
        };
        crate::store::ledger::append_ledger(dir, &shard, &entry).map_err(|source| {
            RunnerError::Io {
                what: "appending to the ledger",
                path: dir.join(shard.ledger_file()),
                source,
            }
        })?;
        tmp.commit(&path)?;
        obs.on_part(p.chunk, id.rows);
        completed += p.records.len() as u64;
        manifest.completed_runs = completed;
        manifest.updated_unix_s = now_unix_s();
        sink::write_bytes_atomic(
            &manifest_path,
            &serde_json::to_vec_pretty(&manifest).expect("manifest serialises"),
        )?;
    }
    Ok((manifest, completed))
}
