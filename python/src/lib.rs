//! `skidlab._skidlab`: the Rust half of the Python package (polars and pydantic-core are the
//! model): thin functions over skidlab's library, each returning the same typed result the
//! command line prints (as its JSON text, which `skidlab/__init__.py` wraps) and Arrow tables
//! through the PyCapsule interface. The GIL is released while simulating; Ctrl-C stops a run
//! as SIGINT stops the command line.

use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_arrow::PyTable;
use skidlab::exec::{SweepObserver, SweepOptions};
use skidlab::experiment::{AxisName, AxisValue, Layout, Plan};
use skidlab::ops::output::{to_json_text, Output};
use skidlab::store::integrity::Verify;
use skidlab::store::sweep_set::SweepSet;
use skidlab::Registry;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

pyo3::create_exception!(
    skidlab,
    SkidlabError,
    PyException,
    "Base class of skidlab's errors."
);
pyo3::create_exception!(
    skidlab,
    ExperimentError,
    SkidlabError,
    "An experiment (a TOML file, text or dict) that does not read or validate; the message names the file, the key and the fix."
);
pyo3::create_exception!(
    skidlab,
    UsageError,
    SkidlabError,
    "An argument that does not fit: an option, a directory that is not a sweep, directories that do not belong together."
);
pyo3::create_exception!(
    skidlab,
    IntegrityError,
    SkidlabError,
    "Files on disk failed verification: a damaged or foreign part, an edited state file, runs held twice."
);

/// A skidlab error as the Python exception of its kind, with the command line's message (its
/// cause chain joined by ": ").
fn err(kind: Kind, e: &dyn std::error::Error) -> PyErr {
    let mut msg = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let t = s.to_string();
        if !msg.contains(&t) {
            msg.push_str(": ");
            msg.push_str(&t);
        }
        src = s.source();
    }
    match kind {
        Kind::Experiment => ExperimentError::new_err(msg),
        Kind::Usage => UsageError::new_err(msg),
        Kind::Integrity => IntegrityError::new_err(msg),
        Kind::Other => SkidlabError::new_err(msg),
    }
}

#[derive(Clone, Copy)]
enum Kind {
    Experiment,
    Usage,
    Integrity,
    Other,
}

fn op_err(e: skidlab::ops::OpError) -> PyErr {
    let kind = if e.is_usage() {
        Kind::Usage
    } else {
        Kind::Other
    };
    err(kind, &e)
}

fn registry() -> Registry {
    Registry::builtin()
}

/// One Arrow batch (or an Arrow error) as a pyarrow table, through the PyCapsule interface.
fn pyarrow_table(
    py: Python<'_>,
    batch: Result<arrow_array::RecordBatch, arrow_schema::ArrowError>,
) -> PyResult<Py<PyAny>> {
    let batch = batch.map_err(|e| SkidlabError::new_err(e.to_string()))?;
    let schema = batch.schema();
    Ok(PyTable::try_new(vec![batch], schema)?
        .into_pyarrow(py)?
        .unbind())
}

/// JSON text and the machine table of a typed result.
fn output<T: Output>(py: Python<'_>, r: &T) -> PyResult<(String, Option<Py<PyAny>>)> {
    let table = match r.records() {
        Some(rec) => Some(pyarrow_table(py, rec.to_batch())?),
        None => None,
    };
    Ok((to_json_text(r), table))
}

fn plan_of(text: &str, source: &str) -> PyResult<Plan> {
    Plan::from_toml_with(text, source, &registry()).map_err(|e| err(Kind::Experiment, &e))
}

/// The validated experiment's plan, as `skidlab plan --format json` prints it, with its runs'
/// table (the first `list` runs).
#[pyfunction]
#[pyo3(signature = (text, source, list, threads))]
fn plan(
    py: Python<'_>,
    text: &str,
    source: &str,
    list: u64,
    threads: usize,
) -> PyResult<(String, Option<Py<PyAny>>, String, u64)> {
    let p = plan_of(text, source)?;
    let r = skidlab::ops::plan::plan(&p, threads, list);
    let (json, table) = output(py, &r)?;
    Ok((json, table, p.hash.clone(), p.total_runs()))
}

/// The TOML text of a JSON object (an experiment given as a dict).
#[pyfunction]
fn toml_of_json(json: &str) -> PyResult<String> {
    let v: toml::Table = serde_json::from_str(json)
        .map_err(|e| ExperimentError::new_err(format!("<dict>: not an experiment: {e}")))?;
    toml::to_string(&v).map_err(|e| ExperimentError::new_err(format!("<dict>: {e}")))
}

/// One run, as `skidlab simulate --json` prints it, and its trace (a pyarrow table) if asked.
#[pyfunction]
#[pyo3(signature = (spec, seed, trace, parameters=None))]
fn simulate(
    py: Python<'_>,
    spec: &Bound<'_, PyDict>,
    seed: u64,
    trace: bool,
    parameters: Option<&str>,
) -> PyResult<(String, Option<Py<PyAny>>)> {
    let reg = registry();
    let cfg = match parameters {
        Some(json) => {
            let v: serde_json::Value = serde_json::from_str(json)
                .map_err(|e| PyValueError::new_err(format!("parameters: not JSON: {e}")))?;
            reg.run_config_from_json(&v).map_err(|e| {
                PyValueError::new_err(format!("parameters.{}: {}", e.param, e.message))
            })?
        }
        None => spec_of(spec)?
            .config(&reg, "t_skip_s")
            .map_err(|e| PyValueError::new_err(format!("{}: {}", e.param, e.message)))?,
    };
    let prepared = cfg
        .prepare()
        .map_err(|e| PyValueError::new_err(format!("{}: {}", e.param, e.message)))?;
    simulated(py, &cfg, &prepared, seed, trace)
}

/// Simulate one prepared run (the GIL released): `simulate --json`'s object, and the trace as a
/// pyarrow table if asked.
fn simulated(
    py: Python<'_>,
    cfg: &skidlab::sim::RunConfig,
    prepared: &skidlab::sim::PreparedRun,
    seed: u64,
    trace: bool,
) -> PyResult<(String, Option<Py<PyAny>>)> {
    let (m, t) = py.detach(|| {
        if trace {
            let (m, t) = skidlab::sim::run_traced(prepared, seed);
            (m, Some(t))
        } else {
            (skidlab::sim::run(prepared, seed), None)
        }
    });
    let info = skidlab::store::trace_file::TraceInfo {
        run_id: None,
        plant: cfg.plant_model,
    };
    let table = match t {
        Some(t) => Some(pyarrow_table(
            py,
            skidlab::store::trace_file::to_record_batch(&t.samples, info),
        )?),
        None => None,
    };
    let r = skidlab::ops::simulate::SimulateResult::new(cfg, seed, &m);
    Ok((to_json_text(&r), table))
}

/// The keyword arguments of `skidlab.simulate` as a [`SimulateSpec`]: every key optional,
/// each with the command line's default.
fn spec_of(d: &Bound<'_, PyDict>) -> PyResult<skidlab::ops::simulate::SimulateSpec> {
    use skidlab::ops::simulate as s;
    let mut spec = s::SimulateSpec::default();
    let bad = |k: &str, m: String| PyValueError::new_err(format!("{k}: {m}"));
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        match key.as_str() {
            "controller" => spec.controller = v.extract()?,
            "reference" => spec.reference = v.extract()?,
            "noise" => {
                spec.noise_scale = if v.is_none() {
                    0.0
                } else if let Ok(t) = v.extract::<String>() {
                    s::parse_noise(&t).map_err(|m| bad("noise", m))?
                } else {
                    v.extract()?
                }
            }
            "delay_s" => spec.delay_s = v.extract()?,
            "hold_s" => spec.hold_s = v.extract()?,
            "horizon_s" => spec.horizon_s = v.extract()?,
            "step_s" => spec.step_s = v.extract()?,
            "t_skip_s" => spec.t_skip_s = v.extract()?,
            "torque_limit_nm" => {
                let l: Option<f64> = v.extract()?;
                // None (or inf): no limit.
                spec.torque_limit_nm = Some(l.filter(|x| x.is_finite()));
            }
            "robot" => {
                spec.robot = match v.extract::<String>()?.as_str() {
                    "default" => skidlab::model::RobotParams::atrv2(),
                    "alternative" => skidlab::model::RobotParams::atrv2_alternative(),
                    o => return Err(bad("robot", format!("'{o}' is not default or alternative"))),
                }
            }
            "friction" => {
                spec.friction = skidlab::model::FrictionLaw::parse(&v.extract::<String>()?)
                    .map_err(|m| bad("friction", m))?
            }
            "plant" => {
                spec.plant = match v.extract::<String>()?.as_str() {
                    "full" => skidlab::sim::PlantModel::Full,
                    "reduced" => skidlab::sim::PlantModel::Reduced,
                    o => return Err(bad("plant", format!("'{o}' is not full or reduced"))),
                }
            }
            "integrator" => {
                spec.integrator = match v.extract::<String>()?.as_str() {
                    "dp5" => skidlab::integrate::Integrator::DormandPrince5,
                    "rk4" => skidlab::integrate::Integrator::Rk4,
                    o => return Err(bad("integrator", format!("'{o}' is not dp5 or rk4"))),
                }
            }
            "failure" => {
                spec.failure = match v.extract::<Option<String>>()? {
                    Some(t) => Some(s::parse_failure(&t).map_err(|m| bad("failure", m))?),
                    None => None,
                }
            }
            "stop_on_failure" => spec.stop_on_failure = v.extract()?,
            other => {
                return Err(PyValueError::new_err(format!(
                    "simulate() got an unexpected keyword argument '{other}'"
                )))
            }
        }
    }
    Ok(spec)
}

/// Counts runs for the progress callback (from worker threads).
struct Counter {
    done: AtomicU64,
    total: AtomicU64,
}

impl SweepObserver for Counter {
    fn on_start(&self, info: &skidlab::exec::StartInfo) {
        self.done.store(info.already_done, Ordering::Relaxed);
        self.total.store(info.shard_runs, Ordering::Relaxed);
    }
    fn on_run(&self, _controller: &str, _failed: bool) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
}

impl skidlab::exec::search::SearchObserver for Counter {
    fn on_step(&self, p: &skidlab::exec::search::SearchProgress) {
        self.done.store(p.runs, Ordering::Relaxed);
        self.total.store(p.max_runs, Ordering::Relaxed);
    }
}

/// Run `work` on another thread with the GIL released; every 0.1 s call `progress(done,
/// total)` and check for signals. A KeyboardInterrupt (or an exception in `progress`) sets the
/// stop flag, waits for `work` to stop cleanly (every finished part on disk), and is raised.
fn interruptible<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    counter: &Counter,
    work: impl FnOnce(&AtomicBool) -> T + Send,
) -> PyResult<T> {
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let handle = s.spawn(|| work(&stop));
        let mut raised: Option<PyErr> = None;
        loop {
            py.detach(|| {
                for _ in 0..10 {
                    if handle.is_finished() {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
            });
            let finished = handle.is_finished();
            if raised.is_none() {
                let tick = match progress {
                    Some(cb) => cb
                        .call1((
                            counter.done.load(Ordering::Relaxed),
                            counter.total.load(Ordering::Relaxed),
                        ))
                        .map(|_| ()),
                    None => Ok(()),
                };
                if let Err(e) = tick.and_then(|()| py.check_signals()) {
                    stop.store(true, Ordering::SeqCst);
                    raised = Some(e);
                }
            }
            if finished {
                break;
            }
        }
        let out = handle
            .join()
            .map_err(|_| SkidlabError::new_err("the run panicked (a bug: please report it)"))?;
        match raised {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

/// Run an experiment into `out` (a sweep, an adaptive sweep or a search), as `skidlab run`
/// does; returns `run --format json`'s result (for an adaptive sweep, its rounds as
/// `{"rounds": …, "decided": …}`).
#[pyfunction]
#[pyo3(signature = (text, source, out, threads=None, resume=false, chunk_runs=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    text: &str,
    source: &str,
    out: PathBuf,
    threads: Option<usize>,
    resume: bool,
    chunk_runs: Option<u64>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let plan = plan_of(text, source)?;
    if threads == Some(0) {
        return Err(UsageError::new_err(
            "threads: needs at least 1 (or None for all cores)",
        ));
    }
    if chunk_runs == Some(0) {
        return Err(UsageError::new_err("chunk_runs: needs at least 1"));
    }
    skidlab::store::sink::refuse_dir_inside_sweep(&out)
        .map_err(|e| UsageError::new_err(format!("out: {e}")))?;
    let mut opts = SweepOptions::new(&out);
    opts.threads = threads;
    opts.resume = resume;
    opts.chunk_runs = chunk_runs.unwrap_or(skidlab::exec::DEFAULT_CHUNK_RUNS);
    let (json, interrupted) = run_layout(py, &plan, &opts, progress.as_ref())?;
    if interrupted {
        // A stop flag set by something other than this thread's KeyboardInterrupt (never
        // today): say so as the command line would.
        return Err(PyKeyboardInterrupt::new_err(
            "stopped; every finished part is on disk: run again with resume=True",
        ));
    }
    Ok(json)
}

/// `plan` run as its layout asks, as the command line dispatches it: its result as JSON, and
/// whether it stopped early.
fn run_layout(
    py: Python<'_>,
    plan: &Plan,
    opts: &SweepOptions,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<(String, bool)> {
    let counter = &Counter {
        done: AtomicU64::new(0),
        total: AtomicU64::new(plan.total_runs()),
    };
    let (out, shard) = (&opts.out_dir, opts.shard);
    Ok(match &plan.layout {
        Layout::Grid | Layout::Sensitivity(_) => {
            let rep = interruptible(py, progress, counter, |stop| {
                skidlab::exec::run_sweep(plan, opts, counter, stop)
            })?
            .map_err(|e| err(Kind::Other, &e))?;
            let r = skidlab::ops::run::RunResult::sweep(plan, &rep, out, shard);
            (to_json_text(&r), rep.interrupted)
        }
        Layout::Adaptive(_) => {
            let done = interruptible(py, progress, counter, |stop| {
                skidlab::exec::adaptive::run_adaptive(plan, opts, None, counter, stop)
            })?
            .map_err(|e| {
                let kind = if e.is_usage() {
                    Kind::Usage
                } else {
                    Kind::Other
                };
                err(kind, &e)
            })?;
            // The command line prints a line per round here, not a typed result: no schema.
            let json = serde_json::json!({
                "experiment": plan.name,
                "out": out.display().to_string(),
                "rounds": done.rounds.len(),
                "decided": done.decided,
            });
            (json.to_string(), done.interrupted())
        }
        Layout::RareEvent(_) | Layout::WorstCase(_) => {
            let mut so = skidlab::exec::search::SearchOptions::new(out);
            (so.threads, so.resume) = (opts.threads, opts.resume);
            let rep = interruptible(py, progress, counter, |stop| match &plan.layout {
                Layout::RareEvent(_) => {
                    skidlab::exec::rare_event::run_rare_event(plan, &so, counter, stop)
                }
                _ => skidlab::exec::worst_case::run_worst_case(plan, &so, counter, stop),
            })?
            .map_err(|e| err(Kind::Other, &e))?;
            let r = skidlab::ops::run::RunResult::search(plan, &rep, out, shard);
            (to_json_text(&r), rep.interrupted)
        }
    })
}

fn dirs_of(dirs: Vec<PathBuf>) -> PyResult<Vec<PathBuf>> {
    if dirs.is_empty() {
        return Err(UsageError::new_err("no directory given"));
    }
    Ok(dirs)
}

/// Open and verify a sweep set (every part hashed, as `summarize` does): an error for a
/// damaged part or runs held twice; the verification's notes as warnings.
fn verified_set(dirs: &[PathBuf], dedupe: bool) -> PyResult<(SweepSet, Vec<String>)> {
    let mut set = SweepSet::open(dirs)
        .map_err(|e| err(Kind::Usage, &e))?
        .dedupe(dedupe);
    let c = set.verify(Verify::Full).map_err(|e| err(Kind::Other, &e))?;
    if c.is_corrupt() {
        let list: Vec<String> = c
            .bad_parts
            .iter()
            .map(|(f, why)| format!("{}: {why}", f.display()))
            .collect();
        return Err(IntegrityError::new_err(format!(
            "{} part file(s) failed verification (corrupt, foreign or not skidlab's): {}; `skidlab run … --resume` moves them aside into _corrupt/ and redoes their runs",
            list.len(),
            list.join("; ")
        )));
    }
    if c.is_over_complete() {
        return Err(IntegrityError::new_err(c.problems().remove(0)));
    }
    let mut notes = c.problems();
    notes.extend(c.notes());
    Ok((set, notes))
}

/// The verified rows of a sweep set, as a pyarrow table (the parts read on all cores).
#[pyfunction]
#[pyo3(signature = (dirs, dedupe=false))]
fn runs(py: Python<'_>, dirs: Vec<PathBuf>, dedupe: bool) -> PyResult<(Py<PyAny>, Vec<String>)> {
    let dirs = dirs_of(dirs)?;
    let reg = registry();
    let (batches, notes) = py.detach(|| -> PyResult<_> {
        // A search's parts are verified against its state file; a sweep's against its ledger.
        let (files, notes) = match skidlab::ops::search::verified_parts(&dirs, &reg)
            .map_err(|e| err(Kind::Integrity, &e))?
        {
            Some((files, strays)) => {
                let notes = strays
                    .into_iter()
                    .map(|s| format!("{s}: {}", skidlab::ops::search::STRAY))
                    .collect();
                (files, notes)
            }
            None => {
                let (set, notes) = verified_set(&dirs, dedupe)?;
                (set.part_files().map_err(|e| err(Kind::Other, &e))?, notes)
            }
        };
        use rayon::prelude::*;
        let per_file: Result<Vec<Vec<arrow_array::RecordBatch>>, _> = files
            .par_iter()
            .map(|f| {
                let mut v = vec![];
                skidlab::store::dataset::for_each_batch(f, None, |b| {
                    v.push(b.clone());
                    Ok(())
                })
                .map(|()| v)
            })
            .collect();
        let batches: Vec<_> = per_file
            .map_err(|e| err(Kind::Other, &e))?
            .into_iter()
            .flatten()
            .collect();
        Ok((batches, notes))
    })?;
    let schema = match batches.first() {
        Some(b) => b.schema(),
        None => std::sync::Arc::new(arrow_schema::Schema::empty()),
    };
    let table = PyTable::try_new(batches, schema)?
        .into_pyarrow(py)?
        .unbind();
    Ok((table, notes))
}

/// `skidlab summarize --format json` of a sweep set (a plain or adaptive sweep).
#[pyfunction]
#[pyo3(signature = (dirs, by, boundary, threshold, confidence, pool, descending, dedupe))]
#[allow(clippy::too_many_arguments)]
fn summarize(
    py: Python<'_>,
    dirs: Vec<PathBuf>,
    by: Vec<String>,
    boundary: Option<String>,
    threshold: f64,
    confidence: f64,
    pool: bool,
    descending: bool,
    dedupe: bool,
) -> PyResult<(String, Option<Py<PyAny>>, Vec<String>)> {
    let dirs = dirs_of(dirs)?;
    let reg = registry();
    skidlab::ops::view::check_threshold(threshold).map_err(op_err)?;
    check_confidence(confidence)?;
    let r = py.detach(|| -> PyResult<_> {
        let (set, notes) = verified_set(&dirs, dedupe)?;
        let view = skidlab::ops::view::View {
            by,
            boundary,
            threshold,
            descending,
            pool,
            heatmap: None,
            rms_vs: None,
            hue: None,
            confidence,
        };
        let resolved = skidlab::ops::view::resolve(&view, &set, &reg).map_err(op_err)?;
        let s = skidlab::ops::summarize::summarize(&set, &resolved, &reg).map_err(op_err)?;
        Ok((s, notes))
    })?;
    let (json, table) = output(py, &r.0)?;
    Ok((json, table, r.1))
}

fn check_confidence(c: f64) -> PyResult<()> {
    if c > 0.0 && c < 1.0 {
        Ok(())
    } else {
        Err(UsageError::new_err(format!(
            "confidence: a level in (0, 1), e.g. 0.95; got {c}"
        )))
    }
}

/// `skidlab check --format json` of a sweep set.
#[pyfunction]
#[pyo3(signature = (dirs, fast=false, dedupe=false))]
fn check(py: Python<'_>, dirs: Vec<PathBuf>, fast: bool, dedupe: bool) -> PyResult<String> {
    let dirs = dirs_of(dirs)?;
    let reg = registry();
    let mode = if fast { Verify::Fast } else { Verify::Full };
    py.detach(|| {
        if let Some(r) = search_check(&dirs, &reg)? {
            return Ok(r);
        }
        let r = skidlab::ops::check::check(&dirs, mode, dedupe, &reg)
            .map_err(|e| err(Kind::Usage, &e))?;
        Ok(to_json_text(&r))
    })
}

/// `check` of a search directory set, if it is one.
fn search_check(dirs: &[PathBuf], reg: &Registry) -> PyResult<Option<String>> {
    use skidlab::store::search_dir::check_set;
    use skidlab::store::search_state::BadFile;
    for kind in &skidlab::store::layout::SEARCH_FILES {
        let Some(mut r) = check_set(dirs, kind).map_err(|e| err(Kind::Usage, &e))? else {
            continue;
        };
        if r.bad_parts.is_empty() {
            match skidlab::ops::search::verify_dirs(dirs, reg) {
                Ok(strays) => r.bad_parts.extend(
                    strays
                        .into_iter()
                        .map(|s| BadFile::new(s, skidlab::ops::search::STRAY)),
                ),
                Err(e) => r
                    .bad_parts
                    .push(BadFile::new(kind.state_file, e.to_string())),
            }
            r.complete &= r.bad_parts.is_empty();
        }
        return Ok(Some(to_json_text(&r)));
    }
    Ok(None)
}

/// A search's summary: its JSON, its table, its kind (`rare_event`, `worst_case`) and the stray
/// files of its `runs/`.
type SearchSummary = (String, Option<Py<PyAny>>, String, Vec<String>);

/// `skidlab summarize --format json` of a search directory set (`[rare_event]` or
/// `[worst_case]`), verified against its parts; `None` if it is not one.
#[pyfunction]
fn search_summary(py: Python<'_>, dirs: Vec<PathBuf>) -> PyResult<Option<SearchSummary>> {
    let dirs = dirs_of(dirs)?;
    let reg = registry();
    let found = py.detach(|| {
        skidlab::ops::search::summary(&dirs, &reg).map_err(|e| err(Kind::Integrity, &e))
    })?;
    Ok(match found {
        None => None,
        Some((skidlab::ops::search::Summary::RareEvent(s), strays)) => {
            let (j, t) = output(py, &s)?;
            Some((j, t, "rare_event".into(), strays))
        }
        Some((skidlab::ops::search::Summary::WorstCase(s), strays)) => {
            let (j, t) = output(py, &s)?;
            Some((j, t, "worst_case".into(), strays))
        }
    })
}

/// `skidlab compare A B --format json`.
#[pyfunction]
fn compare(
    py: Python<'_>,
    a: PathBuf,
    b: PathBuf,
    by: Vec<String>,
    confidence: f64,
) -> PyResult<(String, Option<Py<PyAny>>)> {
    check_confidence(confidence)?;
    let r = py.detach(|| -> PyResult<_> {
        let (sa, _) = verified_set(std::slice::from_ref(&a), false)?;
        let (sb, _) = verified_set(std::slice::from_ref(&b), false)?;
        skidlab::ops::compare::compare((&a, &sa), (&b, &sb), &by, confidence).map_err(op_err)
    })?;
    output(py, &r)
}

/// `skidlab sensitivity --format json` (or `--given-data`).
#[pyfunction]
fn sensitivity(
    py: Python<'_>,
    dirs: Vec<PathBuf>,
    resamples: usize,
    confidence: f64,
    given_data: bool,
) -> PyResult<(String, Option<Py<PyAny>>)> {
    let dirs = dirs_of(dirs)?;
    check_confidence(confidence)?;
    if (1..100).contains(&resamples) || resamples > 100_000 {
        return Err(UsageError::new_err(format!(
            "resamples: 0 (no intervals) or 100 to 100000; got {resamples}"
        )));
    }
    let reg = registry();
    let opts = skidlab::analysis::sensitivity::Options {
        resamples,
        confidence,
    };
    let (set, _) = py.detach(|| verified_set(&dirs, false))?;
    let kind = |e: skidlab::ops::sensitivity::SensitivityOpError| err(Kind::Usage, &e);
    if given_data {
        let r =
            py.detach(|| skidlab::ops::sensitivity::given_data(&set, &reg, opts).map_err(kind))?;
        output(py, &r)
    } else {
        let r =
            py.detach(|| skidlab::ops::sensitivity::sensitivity(&set, &reg, opts).map_err(kind))?;
        output(py, &r)
    }
}

/// A vectorised model over an experiment: each row of `x` (one value per factor) is a run of
/// the experiment's `controller` at its first grid point with those axis values, simulated on
/// all cores in SIMD batches; returns the `outputs` columns of the runs' rows as an n×k
/// array (booleans as 0/1). `seeds`: each row's noise seed; `None` with `noise_free`: no
/// measurement noise at all.
#[pyfunction]
#[pyo3(signature = (text, source, controller, factors, outputs, x, seeds, noise_free, threads=None))]
#[allow(clippy::too_many_arguments)]
fn model<'py>(
    py: Python<'py>,
    text: &str,
    source: &str,
    controller: Option<String>,
    factors: Vec<String>,
    outputs: Vec<String>,
    x: PyReadonlyArray2<'py, f64>,
    seeds: Option<PyReadonlyArray1<'py, u64>>,
    noise_free: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let reg = registry();
    let x = x.as_array();
    let (n, d) = (x.nrows(), x.ncols());
    let (plan, axes) = model_plan(text, source, &factors, d, noise_free, &reg)?;
    let law = law_index(&plan, controller.as_deref())?;
    let seeds: Vec<u64> = match &seeds {
        Some(s) => {
            let s = s.as_array();
            if s.len() != n {
                return Err(PyValueError::new_err(format!(
                    "seeds: {} seeds for {n} points; give one per row of X",
                    s.len()
                )));
            }
            s.iter().copied().collect()
        }
        None => vec![plan.seed; n],
    };
    let cols = output_columns(&plan, &outputs)?;
    let rows: Vec<Vec<f64>> = (0..n).map(|i| x.row(i).to_vec()).collect();
    let counter = Counter {
        done: AtomicU64::new(0),
        total: AtomicU64::new(n as u64),
    };
    let plan = &plan;
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads: needs at least 1 (or None for all cores)",
        ));
    }
    let values = interruptible(py, None, &counter, |stop| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| e.to_string())?;
        pool.install(|| points(plan, law as u64, &axes, &rows, &seeds, &cols, stop))
    })?
    .map_err(PyValueError::new_err)?;
    let k = cols.len();
    let arr = numpy::ndarray::Array2::from_shape_vec((n, k), values)
        .map_err(|e| SkidlabError::new_err(e.to_string()))?;
    Ok(arr.into_pyarray(py))
}

/// A model's plan and factor axes: the experiment, without measurement noise if `noise_free`,
/// checked against `d` columns of X.
fn model_plan(
    text: &str,
    source: &str,
    factors: &[String],
    d: usize,
    noise_free: bool,
    reg: &Registry,
) -> PyResult<(Plan, Vec<AxisName>)> {
    let mut plan = plan_of(text, source)?;
    if d != factors.len() {
        return Err(PyValueError::new_err(format!(
            "X has {d} columns for {} factors ({}); give one column per factor, in that order",
            factors.len(),
            factors.join(", ")
        )));
    }
    let axes = factor_axes(factors, reg)?;
    if noise_free {
        if axes.contains(&AxisName::NoiseScale) {
            return Err(PyValueError::new_err(
                "factors: noise_scale with noise=None (no noise); give noise a seed or \"column\"",
            ));
        }
        plan.base_noise_scale = 0.0;
        plan.base.sampling.noise_sigma = [0.0; 6];
    }
    Ok((plan, axes))
}

/// One point of a model, alone: `simulate --json`'s object (its `parameters` and `seed` rerun
/// it with `skidlab simulate --from-json`), and its trace if asked. The same numbers as the
/// point's row of `model`.
#[pyfunction]
#[pyo3(signature = (text, source, controller, factors, x, seed, noise_free, trace))]
#[allow(clippy::too_many_arguments)]
fn model_point(
    py: Python<'_>,
    text: &str,
    source: &str,
    controller: Option<String>,
    factors: Vec<String>,
    x: Vec<f64>,
    seed: u64,
    noise_free: bool,
    trace: bool,
) -> PyResult<(String, Option<Py<PyAny>>)> {
    let reg = registry();
    let (plan, axes) = model_plan(text, source, &factors, x.len(), noise_free, &reg)?;
    let law = law_index(&plan, controller.as_deref())?;
    let values: Vec<(AxisName, AxisValue)> = axes
        .iter()
        .zip(&x)
        .map(|(a, v)| (*a, AxisValue::Num(*v)))
        .collect();
    let spec = plan.point_spec(law as u64, &values, seed);
    match (&spec.prepared, &spec.invalid) {
        (Some(prepared), None) => simulated(py, &spec.config, prepared, seed, trace),
        (_, why) => Err(PyValueError::new_err(format!(
            "x: {}",
            why.as_deref().unwrap_or("not a valid run")
        ))),
    }
}

/// The axes `factors` name: model axes by their `[axes]` key, gains as `gains.<law>.<key>`.
fn factor_axes(factors: &[String], reg: &Registry) -> PyResult<Vec<AxisName>> {
    factors
        .iter()
        .map(|f| {
            AxisName::from_key(f)
                .or_else(|| {
                    skidlab::experiment::GainAxis::parse(f, reg)
                        .ok()
                        .map(AxisName::Gain)
                })
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "factors: '{f}' is not an axis (an [axes] key such as mass_error, d0_m, noise_scale, or gains.<law>.<key>)"
                    ))
                })
        })
        .collect()
}

/// The index of law `controller` among the plan's (its first for `None`).
fn law_index(plan: &Plan, controller: Option<&str>) -> PyResult<usize> {
    let Some(c) = controller else { return Ok(0) };
    plan.controllers
        .iter()
        .position(|k| k.name() == c)
        .ok_or_else(|| {
            let laws: Vec<&str> = plan.controllers.iter().map(|k| k.name()).collect();
            PyValueError::new_err(format!(
                "controller: '{c}' is not one of the experiment's laws ({})",
                laws.join(", ")
            ))
        })
}

/// The indices of `outputs` among the plan's run columns.
fn output_columns(plan: &Plan, outputs: &[String]) -> PyResult<Vec<usize>> {
    let schema = skidlab::exec::record::schema_of(plan);
    outputs
        .iter()
        .map(|o| {
            schema.index_of(o).map_err(|_| {
                PyValueError::new_err(format!(
                    "outputs: '{o}' is not a column of the run rows (e.g. rms_error_m, max_error_m, margin_m, failed)"
                ))
            })
        })
        .collect()
}

/// The runs at `rows` (in lock-step batches, on the current rayon pool), as the `cols`
/// columns of their rows, row-major; tasks not begun when `stop` is set are skipped.
fn points(
    plan: &Plan,
    run_id: u64,
    axes: &[AxisName],
    rows: &[Vec<f64>],
    seeds: &[u64],
    cols: &[usize],
    stop: &AtomicBool,
) -> Result<Vec<f64>, String> {
    use rayon::prelude::*;
    let none = std::collections::BTreeSet::new();
    let plan_columns = plan.plan_columns();
    let per_task: Vec<Vec<f64>> = rows
        .par_chunks(CHUNK)
        .zip(seeds.par_chunks(CHUNK))
        .enumerate()
        .map(|(task, (rows, seeds))| -> Result<Vec<f64>, String> {
            // Ctrl-C: the remaining tasks return at once (the KeyboardInterrupt is raised).
            if stop.load(Ordering::Relaxed) {
                return Err("interrupted".into());
            }
            let mut specs = Vec::with_capacity(rows.len());
            for (j, (r, &seed)) in rows.iter().zip(seeds).enumerate() {
                let values: Vec<(AxisName, AxisValue)> = axes
                    .iter()
                    .zip(r)
                    .map(|(a, v)| (*a, AxisValue::Num(*v)))
                    .collect();
                let spec = plan.point_spec(run_id, &values, seed);
                // A value the run cannot take is the caller's mistake, not a failed run.
                if let Some(why) = &spec.invalid {
                    return Err(format!("X row {}: {why}", task * CHUNK + j));
                }
                specs.push(spec);
            }
            let records: Vec<_> = skidlab::exec::simulate_specs(plan, specs, &none)
                .into_iter()
                .map(|(r, _)| r)
                .collect();
            let batch = skidlab::exec::record::to_batch(&plan_columns, &records)
                .map_err(|e| e.to_string())?;
            let arrays: Vec<Vec<f64>> = cols
                .iter()
                .map(|&c| as_f64(batch.column(c).as_ref()))
                .collect::<Result<_, _>>()?;
            Ok((0..records.len())
                .flat_map(|i| arrays.iter().map(move |a| a[i]))
                .collect())
        })
        .collect::<Result<_, _>>()?;
    Ok(per_task.into_iter().flatten().collect())
}

/// Points per task: a few full SIMD batches, as a sweep's tasks are.
const CHUNK: usize = 32;

/// A numeric or boolean column as f64 (null as NaN).
fn as_f64(a: &dyn arrow_array::Array) -> Result<Vec<f64>, String> {
    use arrow_array::cast::AsArray;
    use arrow_array::types::{Float64Type, UInt64Type};
    use arrow_schema::DataType;
    let n = a.len();
    let get = |i: usize, v: f64| if a.is_null(i) { f64::NAN } else { v };
    Ok(match a.data_type() {
        DataType::Float64 => {
            let p = a.as_primitive::<Float64Type>();
            (0..n).map(|i| get(i, p.value(i))).collect()
        }
        DataType::UInt64 => {
            let p = a.as_primitive::<UInt64Type>();
            (0..n).map(|i| get(i, p.value(i) as f64)).collect()
        }
        DataType::Boolean => {
            let p = a.as_boolean();
            (0..n).map(|i| get(i, p.value(i) as u8 as f64)).collect()
        }
        t => return Err(format!("outputs: a column of type {t} is not a number")),
    })
}

/// The noise seeds of points `start … start + n − 1` of a model with noise seed `seed`: the
/// seed of a sweep's run stream (`seeds::run_seed`), keyed by the point's index.
#[pyfunction]
fn point_seeds(seed: u64, start: u64, n: u64) -> Vec<u64> {
    (start..start + n)
        .map(|i| skidlab::seeds::run_seed(seed, i))
        .collect()
}

/// The built-in default experiment's TOML text (`skidlab run` with no file).
#[pyfunction]
fn default_experiment() -> &'static str {
    skidlab::experiment::DEFAULT_EXPERIMENT
}

/// The package's version and the library's build (`skidlab --version`'s).
#[pyfunction]
fn version() -> String {
    skidlab::build_info::long_version()
}

#[pymodule]
fn _skidlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SkidlabError", py.get_type::<SkidlabError>())?;
    m.add("ExperimentError", py.get_type::<ExperimentError>())?;
    m.add("UsageError", py.get_type::<UsageError>())?;
    m.add("IntegrityError", py.get_type::<IntegrityError>())?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(toml_of_json, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(runs, m)?)?;
    m.add_function(wrap_pyfunction!(summarize, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(search_summary, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(model, m)?)?;
    m.add_function(wrap_pyfunction!(model_point, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(default_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(point_seeds, m)?)?;
    Ok(())
}
