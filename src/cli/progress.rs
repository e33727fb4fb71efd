//! Progress of a sweep, for the two places it is watched:
//!
//! - on a terminal, one indicatif bar on stderr;
//! - off a terminal (nohup, Slurm, `2> log`), plain lines on stderr a log can hold: one at the
//!   start, one every `--log-every` seconds, and one at each completed part when parts are
//!   rarer than that, each with an RFC 3339 timestamp, done/total, %, runs/s, ETA, failures so
//!   far per controller and the elapsed time.
//!
//! With `--log-format json` the lines are JSON objects instead, one per line, on a terminal
//! too (for schedulers and dashboards): `{"event": "start" | "progress" | "part" |
//! "finished" | "interrupted", "time": …, …}` with the same numbers as the text lines, null
//! for what is not known yet (see [`Event`]).
//!
//! The rate and the ETA count only the runs simulated by this process (a resumed sweep's runs
//! already on disk would otherwise read as millions of runs per second), and no ETA is shown
//! before the first batch has finished. Failure counts cover the whole shard, resumed runs
//! included. `--quiet` silences both.

use super::common::human_duration;
use super::output::errln;
use crate::exec::{StartInfo, SweepObserver};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How the sweep's progress is shown.
#[derive(Clone, Debug)]
pub struct ProgressOptions {
    /// Nothing at all.
    pub quiet: bool,
    /// JSON lines instead of text (and no bar).
    pub json: bool,
    /// Seconds between log lines off a terminal (`None`: no periodic lines).
    pub log_every: Option<Duration>,
    /// What the start line says about the sweep (name, shard, threads).
    pub headline: String,
    /// Measured seconds per run on one thread ([`crate::exec::estimate::calibrate`]) and the
    /// threads: the start line estimates the runs still to do (all, or what a resume left).
    pub rate: Option<(f64, usize)>,
}

/// Counters shared by the bar, the log lines and the ticker thread.
#[derive(Debug)]
struct Counters {
    t0: Instant,
    /// When the runs started (after start-up and the verification of a resumed shard): the
    /// rate's clock.
    runs_t0: Mutex<Instant>,
    shard_runs: AtomicU64,
    already_done: AtomicU64,
    done_now: AtomicU64,
    /// Failures per controller, on disk and now.
    failed: Mutex<Vec<(String, u64)>>,
    last_part: Mutex<Instant>,
}

impl Counters {
    /// "1,234/8,000 runs (15.4%), 987 runs/s, ETA 7 s, failed: lyapunov 0, dfl 12, elapsed 1.3 s"
    fn line(&self) -> String {
        let total = self.shard_runs.load(Ordering::Relaxed);
        let before = self.already_done.load(Ordering::Relaxed);
        let now = self.done_now.load(Ordering::Relaxed);
        let done = before + now;
        let elapsed = self.t0.elapsed().as_secs_f64();
        let running = self
            .runs_t0
            .lock()
            .expect("not poisoned")
            .elapsed()
            .as_secs_f64();
        let pct = if total == 0 {
            100.0
        } else {
            100.0 * done as f64 / total as f64
        };
        let (rate, eta) = if now == 0 || running <= 0.0 {
            ("-".to_string(), "-".to_string())
        } else {
            let r = now as f64 / running;
            (
                format!("{r:.0}"),
                human_duration(total.saturating_sub(done) as f64 / r),
            )
        };
        let failed: Vec<String> = self
            .failed
            .lock()
            .expect("not poisoned")
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        format!(
            "{done}/{total} runs ({pct:.1}%), {rate} runs/s, ETA {eta}, failed: {}, elapsed {}",
            if failed.is_empty() {
                "-".to_string()
            } else {
                failed.join(", ")
            },
            human_duration(elapsed)
        )
    }
}

/// One progress event as a JSON line: what the text lines say, as numbers.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Event {
    pub event: &'static str,
    pub time: String,
    /// Runs done (on disk before and now), and in all.
    pub done: u64,
    pub total: u64,
    /// This process's rate, runs/s, and the time left at it, s (null before the first run).
    pub runs_per_s: Option<f64>,
    pub eta_s: Option<f64>,
    /// Failures so far, per controller (sweeps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<std::collections::BTreeMap<String, u64>>,
    pub elapsed_s: f64,
    /// The start line's description of the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub headline: Option<String>,
    /// A part written: its chunk and rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chunk: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<u64>,
    /// A search: cells in all and still running, and the furthest level or batch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cells: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_cells: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub batch: Option<u64>,
}

impl Event {
    /// Print as one JSON line on stderr.
    pub fn emit(&self) {
        errln!(
            "{}",
            serde_json::to_string(self).expect("an event serialises")
        );
    }
}

impl Counters {
    fn event(&self, event: &'static str) -> Event {
        let total = self.shard_runs.load(Ordering::Relaxed);
        let before = self.already_done.load(Ordering::Relaxed);
        let now = self.done_now.load(Ordering::Relaxed);
        let running = self
            .runs_t0
            .lock()
            .expect("not poisoned")
            .elapsed()
            .as_secs_f64();
        let rate = (now > 0 && running > 0.0).then(|| now as f64 / running);
        Event {
            event,
            time: timestamp(),
            done: before + now,
            total,
            runs_per_s: rate,
            eta_s: rate.map(|r| total.saturating_sub(before + now) as f64 / r),
            failed: Some(
                self.failed
                    .lock()
                    .expect("not poisoned")
                    .iter()
                    .cloned()
                    .collect(),
            ),
            elapsed_s: self.t0.elapsed().as_secs_f64(),
            ..Event::default()
        }
    }
}

/// RFC 3339 time, UTC, to the second.
pub(crate) fn timestamp() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

/// The one progress factory: a bar on a terminal, log lines elsewhere, nothing with `--quiet`.
pub struct SweepProgress {
    /// On a terminal, without `--quiet`: made at each `on_start` (an adaptive sweep's rounds
    /// each get one), removed by `finish`.
    bar: Mutex<Option<ProgressBar>>,
    tty_bar: bool,
    /// `on_start` came and `finish` has not yet: so each round (or sweep) is finished once,
    /// and a search decided before any round runs prints no empty "finished: 0/0" line.
    started: std::sync::atomic::AtomicBool,
    log: Option<ProgressOptions>,
    /// What the start and end lines add about the current round of an adaptive sweep.
    note: Mutex<String>,
    counters: Arc<Counters>,
    ticker: Mutex<Option<(std::sync::mpsc::Sender<()>, std::thread::JoinHandle<()>)>>,
}

impl SweepProgress {
    pub fn new(opts: ProgressOptions) -> Self {
        let tty = std::io::stderr().is_terminal() && !opts.json;
        let tty_bar = !opts.quiet && tty;
        let log = (!opts.quiet && !tty).then_some(opts);
        SweepProgress {
            bar: Mutex::new(None),
            tty_bar,
            started: std::sync::atomic::AtomicBool::new(false),
            log,
            note: Mutex::new(String::new()),
            counters: Arc::new(Counters {
                t0: Instant::now(),
                runs_t0: Mutex::new(Instant::now()),
                shard_runs: AtomicU64::new(0),
                already_done: AtomicU64::new(0),
                done_now: AtomicU64::new(0),
                failed: Mutex::new(vec![]),
                last_part: Mutex::new(Instant::now()),
            }),
            ticker: Mutex::new(None),
        }
    }

    /// Name the round the next start line (and its end line) belong to: "round 3: 12 cells,
    /// …" (empty: none).
    pub fn set_note(&self, note: String) {
        *self.note.lock().expect("not poisoned") = note;
    }

    /// Remove the bar, stop the log lines (printing a last one).
    pub fn finish(&self) {
        self.finish_as(false)
    }

    /// [`Self::finish`], the last line saying whether the run was interrupted.
    pub fn finish_as(&self, interrupted: bool) {
        if !self.started.swap(false, Ordering::SeqCst) {
            return;
        }
        if let Some(b) = self.bar.lock().expect("not poisoned").take() {
            b.finish_and_clear();
        }
        if let Some((stop, handle)) = self.ticker.lock().expect("not poisoned").take() {
            drop(stop);
            let _ = handle.join();
        }
        if self.log.as_ref().is_some_and(|o| o.json) {
            let kind = if interrupted {
                "interrupted"
            } else {
                "finished"
            };
            self.counters.event(kind).emit();
        } else if self.log.is_some() {
            let note = self.note.lock().expect("not poisoned").clone();
            let of = note.split(':').next().filter(|r| !r.is_empty());
            let of = of.map(|r| format!(" ({r})")).unwrap_or_default();
            errln!("{} finished{of}: {}", timestamp(), self.counters.line());
        }
    }
}

impl SweepObserver for SweepProgress {
    fn on_start(&self, info: &StartInfo) {
        self.started.store(true, Ordering::SeqCst);
        let c = &self.counters;
        *c.runs_t0.lock().expect("not poisoned") = Instant::now();
        c.shard_runs.store(info.shard_runs, Ordering::Relaxed);
        c.already_done.store(info.already_done, Ordering::Relaxed);
        c.done_now.store(0, Ordering::Relaxed);
        *c.failed.lock().expect("not poisoned") = info.failed_on_disk.clone();
        if self.tty_bar {
            // The bar counts this process's runs only, so its rate and ETA are this process's.
            let b = ProgressBar::with_draw_target(
                Some(info.shard_runs - info.already_done),
                ProgressDrawTarget::stderr(),
            );
            b.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b.set_message(c.line());
            *self.bar.lock().expect("not poisoned") = Some(b);
        }
        let Some(opts) = &self.log else { return };
        if opts.json {
            let mut e = self.counters.event("start");
            e.headline = Some(opts.headline.clone());
            e.emit();
        }
        let remaining = info.shard_runs.saturating_sub(info.already_done);
        let estimate = opts.rate.map_or(String::new(), |(per_run_s, threads)| {
            format!(
                ", estimate {} for the {remaining} to do (release build)",
                super::common::human_duration(remaining as f64 * per_run_s / threads.max(1) as f64)
            )
        });
        let note = self.note.lock().expect("not poisoned").clone();
        let note = if note.is_empty() {
            note
        } else {
            format!("; {note}")
        };
        if !opts.json {
            errln!(
                "{} start: {}{note}; {} runs in this shard, {} already done{estimate}",
                timestamp(),
                opts.headline,
                info.shard_runs,
                info.already_done
            );
        }
        let Some(every) = opts.log_every else { return };
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let counters = self.counters.clone();
        let json = opts.json;
        let handle = std::thread::spawn(move || {
            // Until `finish` drops the sender.
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(every) {
                if json {
                    counters.event("progress").emit();
                } else {
                    errln!("{} progress: {}", timestamp(), counters.line());
                }
            }
        });
        *self.ticker.lock().expect("not poisoned") = Some((tx, handle));
    }

    fn on_run(&self, controller: &str, failed: bool) {
        let c = &self.counters;
        c.done_now.fetch_add(1, Ordering::Relaxed);
        if failed {
            let mut f = c.failed.lock().expect("not poisoned");
            match f.iter_mut().find(|(n, _)| n == controller) {
                Some(t) => t.1 += 1,
                None => f.push((controller.to_string(), 1)),
            }
        }
        if let Some(b) = self.bar.lock().expect("not poisoned").as_ref() {
            b.inc(1);
            b.set_message(c.line());
        }
    }

    fn on_part(&self, chunk: u64, rows: u64) {
        let Some(opts) = &self.log else { return };
        let mut last = self.counters.last_part.lock().expect("not poisoned");
        // A line per part only when parts are rarer than the periodic lines.
        let rare = opts.log_every.is_none_or(|every| last.elapsed() >= every);
        *last = Instant::now();
        if rare && opts.json {
            let mut e = self.counters.event("part");
            (e.chunk, e.rows) = (Some(chunk), Some(rows));
            e.emit();
        } else if rare {
            errln!(
                "{} part {chunk} written ({rows} runs): {}",
                timestamp(),
                self.counters.line()
            );
        }
    }
}

/// A search's progress (`[rare_event]`, `[worst_case]`): on a terminal a bar over the cells'
/// budget (runs done of the most they can use, so its ETA is an upper bound) with the level or
/// batch and the cells still running; off one, at most one line per `--log-every` period (a
/// step is often a fraction of a second); JSON lines with `--log-format json`; nothing with
/// `--quiet`.
pub struct SearchLog {
    quiet: bool,
    json: bool,
    every: Option<Duration>,
    bar: Option<ProgressBar>,
    start: Instant,
    last: Mutex<Instant>,
}

impl SearchLog {
    /// Print the start line (`headline` says what runs where).
    pub fn start(quiet: bool, json: bool, every: Option<Duration>, headline: String) -> SearchLog {
        let tty = std::io::stderr().is_terminal() && !json;
        let bar = (!quiet && tty).then(|| {
            let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs of the budget, ETA ≤ {eta} {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        if !quiet && json {
            Event {
                event: "start",
                time: timestamp(),
                headline: Some(headline),
                ..Event::default()
            }
            .emit();
        } else if !quiet {
            errln!("{} start: {headline}", timestamp());
        }
        let now = Instant::now();
        SearchLog {
            quiet,
            json,
            every,
            bar,
            start: now,
            last: Mutex::new(now),
        }
    }

    fn event(&self, event: &'static str, p: &crate::exec::search::SearchProgress) -> Event {
        let rate = (p.runs_now > 0 && p.elapsed_s > 0.0).then(|| p.runs_now as f64 / p.elapsed_s);
        let stage = Some(p.stage);
        let (level, batch) = if p.stage_name == "level" {
            (stage, None)
        } else {
            (None, stage)
        };
        Event {
            event,
            time: timestamp(),
            done: p.runs,
            total: p.max_runs,
            runs_per_s: rate,
            eta_s: rate.map(|r| p.max_runs.saturating_sub(p.runs) as f64 / r),
            elapsed_s: self.start.elapsed().as_secs_f64(),
            cells: Some(p.cells as u64),
            open_cells: Some(p.open_cells as u64),
            level,
            batch,
            ..Event::default()
        }
    }

    /// The end line: `finished`, or `interrupted` (the step in flight was not written).
    pub fn finish(&self, last: Option<&crate::exec::search::SearchProgress>, interrupted: bool) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.quiet || !self.json {
            return;
        }
        let kind = if interrupted {
            "interrupted"
        } else {
            "finished"
        };
        match last {
            Some(p) => self.event(kind, p).emit(),
            None => Event {
                event: kind,
                time: timestamp(),
                elapsed_s: self.start.elapsed().as_secs_f64(),
                ..Event::default()
            }
            .emit(),
        }
    }
}

impl crate::exec::search::SearchObserver for SearchLog {
    fn on_step(&self, p: &crate::exec::search::SearchProgress) {
        if let Some(b) = &self.bar {
            b.set_length(p.max_runs);
            b.set_position(p.runs);
            b.set_message(format!(
                "{} {}, {} of {} cell(s) running",
                p.stage_name, p.stage, p.open_cells, p.cells
            ));
            return;
        }
        let Some(every) = self.every.filter(|_| !self.quiet) else {
            return;
        };
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if last.elapsed() < every {
            return;
        }
        *last = Instant::now();
        if self.json {
            self.event("progress", p).emit();
        } else {
            errln!(
                "{} search: {}/{} runs of the budget, {} {}, {} of {} cell(s) running, elapsed {:.1} s",
                timestamp(),
                p.runs,
                p.max_runs,
                p.stage_name,
                p.stage,
                p.open_cells,
                p.cells,
                self.start.elapsed().as_secs_f64()
            );
        }
    }
}
