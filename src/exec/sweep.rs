//! The sweep itself: options, the observer, the report, and [`run_sweep`], which overlaps
//! simulating chunk c + 1 with writing chunk c.

use super::error::RunnerError;
use super::output::{open_output, verified_chunks, write_chunks, Pending};
use super::record::RunRecord;
use super::simulate::{simulate_runs, RUNS_PER_TASK};
use super::sweep_options::{
    ControllerTally, DoneChunk, StartInfo, SweepObserver, SweepOptions, SweepReport,
};
use crate::experiment::Plan;
use crate::sim;
use crate::store::manifest::{now_unix_s, Manifest};
use crate::store::sink;
use crate::store::Status;
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Run (or resume) `plan`'s shard into `opts.out_dir`. Stops cleanly after the chunk in flight
/// when `interrupt` becomes true. Never fails because a run diverged: that is a row.
pub fn run_sweep(
    plan: &Plan,
    opts: &SweepOptions,
    obs: &dyn SweepObserver,
    interrupt: &AtomicBool,
) -> Result<SweepReport, RunnerError> {
    let t0 = Instant::now();
    let (mut manifest, _shard_lock) = open_output(plan, opts)?;
    let dir = &opts.out_dir;
    let shard_runs = manifest.shard_runs;
    let chunk = manifest.chunk_runs;
    let round_index = opts.round.as_ref().map_or(0, |r| r.round);
    let id_at = shard_run_ids(opts);

    let manifest_path = dir.join(opts.shard_name().manifest_file());
    let mut report = SweepReport {
        shard_runs,
        chunk_runs: chunk,
        manifest_notes: manifest
            .chunk_runs_note(&manifest_path)
            .into_iter()
            .collect(),
        by_controller: ControllerTally::for_plan(plan),
        ..Default::default()
    };
    let Some(done) = verified_chunks(dir, &manifest, interrupt, &mut report.moved_aside)? else {
        // Stopped while verifying the parts already there.
        report.interrupted = true;
        report.wall_s = t0.elapsed().as_secs_f64();
        return Ok(report);
    };
    report.traces_rewritten =
        super::traces::repair_traces(plan, dir, &manifest, &done, &mut report.traces_moved_aside)?;
    report.skipped = done.values().map(|d| d.rows).sum();
    report.on_disk = tallies_on_disk(plan, &done);
    let skipped = report.skipped;
    obs.on_start(&StartInfo::of(shard_runs, skipped, &report.on_disk));
    let trace_ids = trace_ids(&manifest, dir)?;
    let pool = thread_pool(opts)?;
    // Simulation and output overlap: a writer thread writes chunk c (traces, part file, then
    // the manifest that counts it) while the pool simulates chunk c + 1. At most one finished
    // chunk waits in the channel, so memory stays bounded by two chunks.
    let counters = plan.plan_columns();
    manifest.threads = Some(pool.current_num_threads() as u64);
    let (manifest_out, written) = std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Pending>(1);
        let writer = scope.spawn(|| write_chunks(rx, &counters, manifest, skipped, dir, obs));
        for c in 0..shard_runs.div_ceil(chunk) {
            if done.contains_key(&c) {
                continue;
            }
            if interrupt.load(Ordering::SeqCst) {
                report.interrupted = true;
                break;
            }
            let lo = c * chunk;
            let hi = (lo + chunk).min(shard_runs);
            let ids: Vec<u64> = (lo..hi).map(&id_at).collect();
            let results = pool.install(|| simulate_chunk(plan, &ids, &trace_ids, obs));
            let pending = tally_chunk(c, results, round_index, &mut report);
            if tx.send(pending).is_err() {
                break; // the writer stopped on an error, which join returns
            }
        }
        drop(tx);
        writer.join().expect("the writer thread does not panic")
    })?;
    report.simulated = written - skipped;
    report.complete = written == shard_runs;
    record_end(manifest_out, &manifest_path, &report)?;
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// The run id at position `j` of the shard: a plain shard's, or in a round, the round's ids at
/// the positions a plain shard would take.
fn shard_run_ids(opts: &SweepOptions) -> impl Fn(u64) -> u64 + '_ {
    let round_ids = opts.round.as_ref().map(|r| r.run_ids());
    let shard = opts.shard;
    move |j| match &round_ids {
        None => shard.run_id(j),
        Some(ids) => ids[shard.run_id(j) as usize],
    }
}

/// The runs to trace: those the shard's manifest lists (the plan's and every `--trace` it
/// was run with), with the traces directory made for them.
fn trace_ids(
    manifest: &Manifest,
    dir: &Path,
) -> Result<std::collections::BTreeSet<u64>, RunnerError> {
    let ids: std::collections::BTreeSet<u64> = manifest.traces.iter().flatten().copied().collect();
    super::traces::make_traces_dir(dir, &ids)?;
    Ok(ids)
}

/// Record how the shard ended: `complete`, or `interrupted` when a signal stopped it (no
/// writer will come back on its own; `--resume` finishes it); a failed write leaves it.
fn record_end(manifest: Manifest, path: &Path, report: &SweepReport) -> Result<(), RunnerError> {
    if report.complete {
        mark_status(manifest, path, Status::Complete)
    } else if report.interrupted {
        mark_status(manifest, path, Status::Interrupted)
    } else {
        Ok(())
    }
}

/// Record the shard's state in its manifest: `complete` (every run on disk) or `interrupted`
/// (stopped by a signal before its end).
fn mark_status(mut manifest: Manifest, path: &Path, status: Status) -> Result<(), RunnerError> {
    // A chunk size repaired from the parts is written back too.
    if manifest.status != status || manifest.chunk_runs_in_file.is_some() {
        manifest.status = status;
        manifest.updated_unix_s = now_unix_s();
        sink::write_bytes_atomic(
            path,
            &serde_json::to_vec_pretty(&manifest).expect("manifest serialises"),
        )?;
    }
    Ok(())
}

/// The failures per controller in the parts already on disk.
fn tallies_on_disk(
    plan: &Plan,
    done: &std::collections::BTreeMap<u64, DoneChunk>,
) -> Vec<ControllerTally> {
    let mut all = ControllerTally::for_plan(plan);
    for d in done.values() {
        for t in &d.tallies {
            if let Some(a) = all.iter_mut().find(|a| a.controller == t.controller) {
                a.runs += t.runs;
                a.failures += t.failures;
                a.failed_at_start += t.failed_at_start;
                a.rms_sum += t.rms_sum;
            }
        }
    }
    all
}

/// The sweep's worker pool (`opts.threads`, or rayon's default of one per logical CPU).
fn thread_pool(opts: &SweepOptions) -> Result<rayon::ThreadPool, RunnerError> {
    thread_pool_of(opts.threads)
}

/// A worker pool of `threads` (or rayon's default of one per logical CPU).
pub(super) fn thread_pool_of(threads: Option<usize>) -> Result<rayon::ThreadPool, RunnerError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    b.build().map_err(|e| RunnerError::Threads(e.to_string()))
}

/// Simulate the runs `ids` on the current pool, in tasks of [`RUNS_PER_TASK`], telling the
/// observer of each; the records come back in id order.
fn simulate_chunk(
    plan: &Plan,
    ids: &[u64],
    trace_ids: &std::collections::BTreeSet<u64>,
    obs: &dyn SweepObserver,
) -> Vec<(RunRecord, Option<sim::Trace>)> {
    ids.par_chunks(RUNS_PER_TASK)
        .flat_map_iter(|task| {
            let out = simulate_runs(plan, task, trace_ids);
            for (rec, _) in &out {
                obs.on_run(
                    rec.spec.config.controller.name(),
                    rec.metrics.failed || rec.spec.invalid.is_some(),
                );
            }
            out
        })
        .collect()
}

/// Chunk `chunk`'s simulated runs as the writer's next job (its records stamped with the
/// round), counted into the report.
fn tally_chunk(
    chunk: u64,
    results: Vec<(RunRecord, Option<sim::Trace>)>,
    round: u64,
    report: &mut SweepReport,
) -> Pending {
    let mut pending = Pending {
        chunk,
        records: Vec::with_capacity(results.len()),
        traces: Vec::new(),
    };
    for (mut rec, tr) in results {
        rec.round = round;
        if let Some(t) = tr {
            pending
                .traces
                .push((rec.spec.run_id, rec.spec.config.plant_model, t));
        }
        let failed = rec.metrics.failed || rec.spec.invalid.is_some();
        report.failed += failed as u64;
        if let Some(t) = report
            .by_controller
            .iter_mut()
            .find(|t| t.controller == rec.spec.config.controller.name())
        {
            t.runs += 1;
            t.failures += failed as u64;
            t.failed_at_start += rec.metrics.failed_at_start as u64;
            if !failed {
                t.rms_sum += rec.metrics.rms_error;
            }
        }
        pending.records.push(rec);
    }
    pending
}
