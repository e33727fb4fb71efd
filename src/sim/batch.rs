//! Runs advanced in lock-step, [`BATCH_LANES`] at a time, one run per SIMD lane.
//!
//! Runs can share a batch when they share everything that decides the loop's control flow or is
//! evaluated once for all lanes: the [`BatchKey`]. Everything else (plant and nominal parameters,
//! gains, d0, noise σ and seed, torque limit, initial state, failure threshold) is per lane. The
//! lane arithmetic is the scalar arithmetic lane by lane ([`crate::numeric`]), so a run's metrics
//! do not depend on whether, or with which other runs, it was batched.

use super::config::PreparedRun;
use super::config::Simd;
use super::lanes::BatchKey;
pub use super::lanes::BATCH_LANES;
use super::metrics::RunMetrics;
use super::noise::Noise;
use crate::param::ParamError;
use std::time::Instant;

/// Simulate every `(run, noise seed)` of `jobs`, batching runs that share a [`BatchKey`] (in
/// order of appearance, [`BATCH_LANES`] at a time; a remainder of two or three fills a padded
/// batch, a remainder of one runs alone). The result
/// is in `jobs`' order and equals `jobs.iter().map(|(r, s)| run(r, *s))` bit for bit.
pub fn run_batch(jobs: &[(&PreparedRun, u64)]) -> Vec<RunMetrics> {
    run_batch_with(jobs, Simd::Best)
}

/// [`run_batch`] with each run's wall time, s: a batched run's is its batch's divided by the
/// runs in it (the lanes run together, so nothing finer exists).
pub fn run_batch_timed(jobs: &[(&PreparedRun, u64)]) -> Vec<(RunMetrics, f64)> {
    batch_jobs(jobs, Simd::Best)
}

/// [`run_batch`] with a chosen instruction set; the results are the same bits for either.
pub fn run_batch_with(jobs: &[(&PreparedRun, u64)], simd: Simd) -> Vec<RunMetrics> {
    batch_jobs(jobs, simd).into_iter().map(|(m, _)| m).collect()
}

/// [`run_batch`] with explicit measurement noise per run ([`super::run_with_normals`] for
/// each, bit for bit). Errors, naming the job, if a buffer is shorter than its run reads.
pub fn run_batch_normals(jobs: &[(&PreparedRun, &[f64])]) -> Result<Vec<RunMetrics>, ParamError> {
    for (k, (r, z)) in jobs.iter().enumerate() {
        super::run::check_normals(r, z).map_err(|e| e.prefixed(&format!("jobs[{k}]")))?;
    }
    let jobs: Vec<(&PreparedRun, Noise<'_>)> =
        jobs.iter().map(|(r, z)| (*r, Noise::Normals(z))).collect();
    Ok(batch_noise(&jobs, Simd::Best)
        .into_iter()
        .map(|m| m.0)
        .collect())
}

fn batch_jobs(jobs: &[(&PreparedRun, u64)], simd: Simd) -> Vec<(RunMetrics, f64)> {
    let jobs: Vec<(&PreparedRun, Noise<'_>)> =
        jobs.iter().map(|(r, s)| (*r, Noise::Seed(*s))).collect();
    batch_noise(&jobs, simd)
}

fn batch_noise(jobs: &[(&PreparedRun, Noise<'_>)], simd: Simd) -> Vec<(RunMetrics, f64)> {
    let mut groups: Vec<(BatchKey, Vec<usize>)> = Vec::new();
    for (i, (r, _)) in jobs.iter().enumerate() {
        let k = BatchKey::of(r);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => g.1.push(i),
            None => groups.push((k, vec![i])),
        }
    }
    let mut out: Vec<Option<(RunMetrics, f64)>> = vec![None; jobs.len()];
    for (_, members) in &groups {
        for lanes in members.chunks(BATCH_LANES) {
            let t0 = Instant::now();
            if lanes.len() == 1 {
                let i = lanes[0];
                let (r, noise) = jobs[i];
                let m = r.config.controller.erased().simulate_one(r, noise, None);
                out[i] = Some((m, t0.elapsed().as_secs_f64()));
                continue;
            }
            // Two or three runs: a batch padded with copies of the last (whose results are
            // dropped) still costs less than running them one by one.
            let padded = |k: usize| lanes[k.min(lanes.len() - 1)];
            let runs: Vec<&PreparedRun> = (0..BATCH_LANES).map(|k| jobs[padded(k)].0).collect();
            let noise: Vec<Noise<'_>> = (0..BATCH_LANES).map(|k| jobs[padded(k)].1).collect();
            // One virtual call per batch: the law's loop is monomorphic.
            let law = runs[0].config.controller.erased();
            let metrics = law.simulate_batch(&runs, &noise, simd);
            let wall = t0.elapsed().as_secs_f64() / lanes.len() as f64;
            for (&i, m) in lanes.iter().zip(metrics) {
                out[i] = Some((m, wall));
            }
        }
    }
    out.into_iter()
        .map(|m| m.expect("every job is simulated"))
        .collect()
}
