//! `bench`: throughput of the paper's hardest scenario, alone, batched and end to end, as one
//! typed result.

use super::output::Output;
use crate::perf::Mode;
use crate::sim::ControllerSpec;
use schemars::JsonSchema;
use serde::Serialize;
use std::fmt::Write as _;

/// One law on one path, single-threaded.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SingleThread {
    pub controller: String,
    /// `alone` or `<n> lanes` (the batched path).
    pub path: String,
    pub runs: u64,
    pub runs_per_s: f64,
    pub ms_per_run: f64,
}

/// Repeated measurements of one throughput.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct Samples {
    pub median_runs_per_s: f64,
    pub min: f64,
    pub max: f64,
    pub samples: Vec<f64>,
}

impl Samples {
    fn of(mut v: Vec<f64>) -> Samples {
        let samples = v.clone();
        v.sort_by(f64::total_cmp);
        Samples {
            median_runs_per_s: crate::stats::quantile_sorted(&v, 0.5),
            min: v[0],
            max: v[v.len() - 1],
            samples,
        }
    }

    fn spread(&self) -> String {
        format!(
            "median of {}; range {:.0}–{:.0}",
            self.samples.len(),
            self.min,
            self.max
        )
    }
}

/// `run` end to end: plan, simulate, write Parquet parts.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct EndToEnd {
    pub runs: u64,
    pub one_thread: Samples,
    pub threads: Option<u64>,
    pub all_threads: Option<Samples>,
    /// all_threads / (threads × one_thread), medians.
    pub parallel_efficiency: Option<f64>,
}

/// What `bench` measured.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct BenchReport {
    pub release_build: bool,
    /// The instruction set the build uses.
    pub simd: String,
    pub single_thread: Vec<SingleThread>,
    /// Null with `--sweep-runs 0`.
    pub end_to_end: Option<EndToEnd>,
}

/// `runs` single-threaded runs per law and path; then, unless `sweep_runs` is 0, `repeat`
/// alternations of a `sweep_runs`-run sweep on one thread and on `threads`. `None` when
/// `stop` interrupted a sweep (its temporary directory is removed).
pub fn bench(
    runs: u64,
    (sweep_runs, repeat, threads): (u64, u64, usize),
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Option<BenchReport>, crate::exec::RunnerError> {
    let mut single = vec![];
    for law in [ControllerSpec::lyapunov(), ControllerSpec::dfl()] {
        for (mode, path) in [
            (Mode::Alone, "alone".to_string()),
            (Mode::Batched, format!("{} lanes", crate::sim::BATCH_LANES)),
        ] {
            let (rps, ms) = crate::perf::single_thread_runs_per_sec(&law, runs, mode);
            single.push(SingleThread {
                controller: law.name().to_string(),
                path,
                runs,
                runs_per_s: rps,
                ms_per_run: ms,
            });
        }
    }
    let end_to_end = if sweep_runs > 0 {
        let (mut one, mut all) = (vec![], vec![]);
        for _ in 0..repeat.max(1) {
            let Some(r) = crate::perf::sweep_runs_per_sec(sweep_runs, Some(1), stop)? else {
                return Ok(None);
            };
            one.push(r);
            if threads > 1 {
                let Some(r) = crate::perf::sweep_runs_per_sec(sweep_runs, Some(threads), stop)?
                else {
                    return Ok(None);
                };
                all.push(r);
            }
        }
        let one = Samples::of(one);
        let all = (threads > 1).then(|| Samples::of(all));
        Some(EndToEnd {
            runs: sweep_runs,
            parallel_efficiency: all
                .as_ref()
                .map(|a| a.median_runs_per_s / (one.median_runs_per_s * threads as f64)),
            threads: (threads > 1).then_some(threads as u64),
            one_thread: one,
            all_threads: all,
        })
    } else {
        None
    };
    Ok(Some(BenchReport {
        release_build: !cfg!(debug_assertions),
        simd: crate::build_info::simd().to_string(),
        single_thread: single,
        end_to_end,
    }))
}

impl Output for BenchReport {
    const SCHEMA: &'static str = "skidlab.bench/1";

    fn to_text(&self, _markdown: bool) -> String {
        let mut s = String::from("single thread, paper scenario (Lissajous, paper noise, 10 ms hold, 10 ms delay, 40 s, 5 ms DP5 steps):\n");
        for r in &self.single_thread {
            let _ = writeln!(
                s,
                "  {:<9} {:<8} {:>8.1} runs/s  {:>6.3} ms/run  ({} runs)",
                r.controller, r.path, r.runs_per_s, r.ms_per_run, r.runs
            );
        }
        if let Some(e) = &self.end_to_end {
            let _ = writeln!(
                s,
                "end to end (`run`: plan, simulate, write Parquet parts; half each controller, every run to 40 s), {} runs:",
                e.runs
            );
            let _ = writeln!(
                s,
                "  1 thread   {:>8.1} runs/s  ({})",
                e.one_thread.median_runs_per_s,
                e.one_thread.spread()
            );
            if let (Some(n), Some(a), Some(eff)) =
                (e.threads, &e.all_threads, e.parallel_efficiency)
            {
                let _ = writeln!(
                    s,
                    "  {n} threads  {:>8.1} runs/s  ({}; parallel efficiency {:.0}%)",
                    a.median_runs_per_s,
                    a.spread(),
                    100.0 * eff
                );
            }
        }
        s
    }
}
