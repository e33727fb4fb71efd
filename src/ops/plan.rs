//! `plan`: what an experiment file will run and what it will cost, as one typed result.

use super::output::Output;
use crate::analysis::render::{Align, Table};
use crate::experiment::Plan;
use schemars::JsonSchema;
use serde::Serialize;
use std::fmt::Write as _;

/// What `plan` found.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlanReport {
    pub experiment: String,
    /// The experiment file as given.
    pub source: String,
    /// Identity of the resolved plan (what a sweep directory records).
    pub hash: String,
    /// Hash of the file's text.
    pub text_hash: String,
    /// The master seed, as a string (JSON readers outside Rust lose integers above 2⁵³).
    pub seed: String,
    pub controllers: Vec<String>,
    pub reference: String,
    pub horizon_s: f64,
    pub step_s: f64,
    pub steps_per_run: u64,
    /// `grid`, `adaptive`, `sensitivity`, `rare_event` or `worst_case`.
    pub layout: &'static str,
    pub grid_points: u64,
    pub replicates: u64,
    /// Runs the sweep makes (an adaptive sweep's typical case; a search's bound).
    pub total_runs: u64,
    /// Every axis of the file, grid and random.
    pub axes: Vec<PlanAxis>,
    /// Notes on the gains (a gain axis that changes a law's design, …).
    pub notes: Vec<String>,
    /// The sampling design of the random axes (`iid`, `lhs`, `sobol`).
    pub design: String,
    pub threads: u64,
    /// Wall time on `threads` threads, from runs timed here (release build), s.
    pub estimate_s: f64,
    /// Bytes of Parquet (rows, parts' overhead, traces).
    pub estimate_bytes: f64,
    /// Runs timed for `estimate_s`.
    pub runs_timed: u64,
    /// The first runs (`--list N`).
    pub runs: Vec<PlannedRun>,
    pub adaptive: Option<PlanAdaptive>,
    pub sensitivity: Option<PlanSensitivity>,
    pub rare_event: Option<PlanRareEvent>,
    pub worst_case: Option<PlanWorstCase>,
}

/// One axis of the file.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlanAxis {
    /// The rows' column.
    pub column: String,
    /// `grid` or `random`.
    pub kind: &'static str,
    /// A grid axis's values (a number, or a name; a non-finite number null).
    #[schemars(with = "Vec<serde_json::Value>")]
    pub values: Vec<serde_json::Value>,
    /// A random axis's distribution, as the file gives it (`{"Uniform": [lo, hi]}`).
    #[schemars(with = "Option<serde_json::Value>")]
    pub distribution: Option<serde_json::Value>,
    /// For people: the values or the distribution, in words.
    pub description: String,
}

/// One planned run.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlannedRun {
    pub run_id: u64,
    pub controller: String,
    /// As a string (see `seed`).
    pub seed: String,
    pub noise_scale: f64,
    pub hold_s: f64,
    pub delay_s: f64,
    pub plant_mass_kg: f64,
    pub valid: bool,
    pub invalid_reason: Option<String>,
}

/// An adaptive plan's rounds and cost.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlanAdaptive {
    pub settings: crate::adaptive::AdaptiveSettings,
    pub worst_case_runs: u64,
    pub typical_runs: u64,
    /// Runs a cell far from the threshold takes.
    pub clear_cell_runs: u64,
    /// A boundary search: the coarse values it refines between and the levels of midpoints.
    pub refine_coarse_values: Option<Vec<f64>>,
    pub refine_depth: Option<u32>,
}

/// A Saltelli design.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlanSensitivity {
    pub base_samples: u64,
    pub factors: Vec<String>,
    /// Matrices per grid point and law (A, B, one AB per factor).
    pub matrices: u64,
}

/// A subset simulation per cell.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlanRareEvent {
    pub cells: u64,
    /// Independent estimates per cell (each its own search).
    pub repetitions: u64,
    pub settings: crate::rare::SubsetSettings,
    /// The most runs a cell can use.
    pub max_runs_per_cell: u64,
    /// The most memory the searches' samples take in one process running every cell, bytes
    /// (a shard of K: about 1/K of it).
    pub memory_bytes: u64,
}

impl PlanRareEvent {
    /// `plan`'s lines of a `[rare_event]`: the cells and levels, and the memory bound.
    fn lines(&self, total_runs: u64, s: &mut String) {
        let reps = if self.repetitions > 1 {
            format!(" × {} repetitions", self.repetitions)
        } else {
            String::new()
        };
        let k = self.settings.moves_per_sample;
        let (thinned, runs) = match k {
            1 => (String::new(), "N·(1 + log(p)/log(p0))".to_string()),
            _ => (
                format!(", {k} chain moves per sample"),
                format!("N·(1 + {k}·log(p)/log(p0))"),
            ),
        };
        let _ = writeln!(
            s,
            "rare event  subset simulation per cell ({} cells{reps}): N = {} samples per level, p0 = {}{thinned}, at most {} levels; a cell uses about {runs} runs, at most {} ({} in all, the bound the estimate below assumes)",
            self.cells,
            self.settings.samples_per_level,
            self.settings.level_probability,
            self.settings.max_levels,
            self.max_runs_per_cell,
            total_runs
        );
        let _ = writeln!(
            s,
            "memory      at most about {} for the searches' samples (3·N·p0 input vectors per cell, every cell of a shard at once; --shard K/N holds about 1/N of it)",
            crate::text::human_bytes(self.memory_bytes as f64)
        );
    }
}

/// A worst-case search per cell.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PlanWorstCase {
    pub cells: u64,
    pub settings: crate::rare::WorstCaseSettings,
    /// Runs per batch (the population).
    pub batch_runs: u64,
    /// Random axes searched.
    pub dimensions: u64,
    pub noise_seed: String,
}

/// The plan of `plan` on `threads` threads, with its first `list` runs.
pub fn plan(plan: &Plan, threads: usize, list: u64) -> PlanReport {
    use crate::exec::estimate;
    let adaptive_runs = plan.layout.adaptive().map(|d| d.estimate_runs());
    let total = adaptive_runs.map_or_else(|| plan.total_runs(), |e| e.1);
    let calibration = estimate::calibrate(plan);
    let traces = plan.traces.len() as u64;
    let cells = plan.grid_points() * plan.controllers.len() as u64;
    PlanReport {
        experiment: plan.name.clone(),
        source: plan.source_name.clone(),
        hash: plan.hash.clone(),
        text_hash: plan.text_hash.clone(),
        seed: plan.seed.to_string(),
        controllers: plan
            .controllers
            .iter()
            .map(|c| c.name().to_string())
            .collect(),
        reference: plan.base.reference.name().to_string(),
        horizon_s: plan.base.metrics.horizon_s,
        step_s: plan.base.sampling.step_s,
        steps_per_run: (plan.base.metrics.horizon_s / plan.base.sampling.step_s).round() as u64,
        layout: plan.layout.section(),
        grid_points: plan.grid_points(),
        replicates: plan.replicates,
        total_runs: total,
        axes: axes(plan),
        notes: plan.gain_notes(),
        design: plan.sampling.kind().name().to_string(),
        threads: threads as u64,
        estimate_s: calibration.map_or(0.0, |c| estimate::seconds(&c, total, threads)),
        estimate_bytes: estimate::bytes(plan, total, crate::exec::DEFAULT_CHUNK_RUNS, traces),
        runs_timed: calibration.map_or(0, |c| c.sampled),
        runs: (0..list.min(plan.total_runs()))
            .map(|id| planned_run(plan, id))
            .collect(),
        adaptive: plan
            .layout
            .adaptive()
            .zip(adaptive_runs)
            .map(|(d, (worst, typical))| PlanAdaptive {
                settings: d.settings.clone(),
                worst_case_runs: worst,
                typical_runs: typical,
                clear_cell_runs: d.clear_runs(),
                refine_coarse_values: d.refine.as_ref().map(|r| r.coarse.clone()),
                refine_depth: d.refine.as_ref().map(|r| r.depth),
            }),
        sensitivity: plan.layout.sensitivity().map(|s| PlanSensitivity {
            base_samples: s.base_samples,
            factors: s.factors.clone(),
            matrices: s.matrices(),
        }),
        rare_event: plan.layout.rare_event().map(|r| PlanRareEvent {
            cells,
            repetitions: r.repetitions,
            settings: r.settings.clone(),
            max_runs_per_cell: r.settings.max_runs(),
            memory_bytes: crate::exec::rare_event::memory_bound_bytes(
                plan,
                crate::store::Shard::ALL,
            )
            .unwrap_or(0),
        }),
        worst_case: plan.layout.worst_case().map(|w| PlanWorstCase {
            cells,
            settings: w.settings.clone(),
            batch_runs: w.settings.population_for(plan.random.len()),
            dimensions: plan.random.len() as u64,
            noise_seed: w.noise_seed.to_string(),
        }),
    }
}

/// Every axis of `plan`: grid axes with their values, random ones with their distribution.
fn axes(plan: &Plan) -> Vec<PlanAxis> {
    let describe: Vec<(String, String)> = plan.describe_axes();
    let description = |column: &str| {
        describe
            .iter()
            .find(|(k, _)| k == column)
            .map_or_else(String::new, |(_, d)| d.clone())
    };
    let mut axes: Vec<PlanAxis> = plan
        .grid
        .iter()
        .map(|g| {
            let column = crate::columns::of_axis(g.axis).to_string();
            PlanAxis {
                description: description(g.axis.key()),
                kind: "grid",
                values: g
                    .values
                    .iter()
                    .map(|v| crate::analysis::records::key_json(&v.into()))
                    .collect(),
                distribution: None,
                column,
            }
        })
        .collect();
    axes.extend(plan.random.iter().map(|r| PlanAxis {
        column: crate::columns::of_axis(r.axis).to_string(),
        kind: "random",
        values: vec![],
        distribution: serde_json::to_value(&r.dist).ok(),
        description: description(r.axis.key()),
    }));
    axes
}

fn planned_run(plan: &Plan, id: u64) -> PlannedRun {
    let r = plan.run_spec(id);
    let c = &r.config;
    PlannedRun {
        run_id: id,
        controller: c.controller.name().into(),
        seed: r.seed.to_string(),
        noise_scale: r.noise_scale,
        hold_s: c.sampling.hold_s,
        delay_s: c.sampling.delay_s,
        plant_mass_kg: c.plant.mass_kg,
        valid: r.invalid.is_none(),
        invalid_reason: r.invalid.clone(),
    }
}

impl PlanReport {
    /// The layout's line: the grid's product, or the adaptive, rare-event or worst-case plan.
    fn layout_lines(&self, s: &mut String) {
        if let Some(a) = &self.adaptive {
            let st = &a.settings;
            let rule = match st.rule {
                crate::adaptive::StopRule::Decide {
                    threshold,
                    confidence,
                } => format!(
                    "decide each cell below or above {}% failures at {}% confidence",
                    100.0 * threshold,
                    100.0 * confidence
                ),
                crate::adaptive::StopRule::Halfwidth {
                    halfwidth,
                    confidence,
                } => format!(
                    "stop each cell at ±{}% ({}% confidence)",
                    100.0 * halfwidth,
                    100.0 * confidence
                ),
            };
            let _ = writeln!(
                s,
                "adaptive    rounds of {} runs per undecided cell, at most {}; {rule} (anytime-valid, Beta({}, {}) mixture)",
                st.round_replicates, st.max_replicates, st.prior[0], st.prior[1]
            );
            if let (Some(coarse), Some(depth), Some(f)) =
                (&a.refine_coarse_values, a.refine_depth, &st.refine)
            {
                let _ = writeln!(
                    s,
                    "search      {} refined between its {} values to brackets ≤ {} ({depth} levels of midpoints)",
                    f.axis,
                    coarse.len(),
                    f.tolerance,
                );
            }
            let _ = writeln!(
                s,
                "runs        typical {} (a clear cell takes {}), worst case {}; {} controllers",
                a.typical_runs,
                a.clear_cell_runs,
                a.worst_case_runs,
                self.controllers.len()
            );
        } else if let Some(r) = &self.rare_event {
            r.lines(self.total_runs, s);
        } else if let Some(w) = &self.worst_case {
            let _ = writeln!(
                s,
                "worst case  {} per cell ({} cells) over the box of {} random axes: {} runs per cell in batches of {}, noise seed {} ({} runs in all at most)",
                w.settings.method.name(),
                w.cells,
                w.dimensions,
                w.settings.budget_runs,
                w.batch_runs,
                w.noise_seed,
                self.total_runs
            );
        } else {
            let _ = writeln!(
                s,
                "grid points {}  × replicates {}  × controllers {}  = {} runs",
                self.grid_points,
                self.replicates,
                self.controllers.len(),
                self.total_runs
            );
        }
    }
}

impl Output for PlanReport {
    const SCHEMA: &'static str = "skidlab.plan/1";

    fn to_text(&self, _markdown: bool) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "experiment  {} ({})", self.experiment, self.source);
        let _ = writeln!(
            s,
            "hash        {} (identity of the resolved plan; text {})",
            self.hash, self.text_hash
        );
        let _ = writeln!(s, "seed        {}", self.seed);
        let _ = writeln!(s, "controllers {}", self.controllers.join(", "));
        let _ = writeln!(s, "reference   {}", self.reference);
        let _ = writeln!(
            s,
            "horizon     {} s in steps of {} s ({} steps per run)",
            self.horizon_s, self.step_s, self.steps_per_run
        );
        self.layout_lines(&mut s);
        if !self.axes.is_empty() {
            let mut t = Table::new(&["axis", "values"], &[Align::Left, Align::Left]);
            for a in &self.axes {
                t.push(vec![a.column.clone(), a.description.clone()]);
            }
            s.push_str(&t.to_aligned());
        }
        for note in &self.notes {
            let _ = writeln!(s, "note        {note}");
        }
        if let Some(x) = &self.sensitivity {
            let _ = writeln!(
                s,
                "sensitivity Saltelli design: {} base rows × {} matrices (A, B, one AB per factor) per grid point and law; factors {}",
                x.base_samples,
                x.matrices,
                x.factors.join(", ")
            );
        } else if self.design != "iid" {
            let _ = writeln!(
                s,
                "design      {}: the replicates of each grid point are the design's points",
                self.design
            );
        }
        let _ = writeln!(
            s,
            "estimate    {} on {} thread(s) (measured on {} of its runs here, release build), about {} of Parquet",
            crate::text::human_duration(self.estimate_s),
            self.threads,
            self.runs_timed,
            crate::text::human_bytes(self.estimate_bytes)
        );
        if !self.runs.is_empty() {
            s.push_str(&runs_table(&self.runs).to_aligned());
        }
        s
    }

    /// One row per planned run (`--list N`).
    fn records(&self) -> Option<crate::analysis::records::Records> {
        use crate::analysis::records::{f64_cell, Kind, Records};
        use crate::store::dataset::Cell;
        let mut r = Records::new(&[
            ("run_id", Kind::U64),
            ("controller", Kind::Str),
            ("seed", Kind::Str),
            ("noise_scale", Kind::F64),
            ("hold_s", Kind::F64),
            ("delay_s", Kind::F64),
            ("plant_mass_kg", Kind::F64),
            ("valid", Kind::Bool),
            ("invalid_reason", Kind::Str),
        ]);
        for p in &self.runs {
            r.push(vec![
                Cell::U64(p.run_id),
                Cell::Str(p.controller.clone()),
                Cell::Str(p.seed.clone()),
                f64_cell(p.noise_scale),
                f64_cell(p.hold_s),
                f64_cell(p.delay_s),
                f64_cell(p.plant_mass_kg),
                Cell::Bool(p.valid),
                p.invalid_reason.clone().map_or(Cell::Null, Cell::Str),
            ]);
        }
        Some(r)
    }
}

/// The planned runs for people.
fn runs_table(runs: &[PlannedRun]) -> Table {
    let mut t = Table::new(
        &[
            "run_id",
            "controller",
            "seed",
            "noise_scale",
            "hold_s",
            "delay_s",
            "plant_mass_kg",
            "valid",
            "invalid_reason",
        ],
        &[
            Align::Right,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Left,
            Align::Left,
        ],
    );
    for r in runs {
        t.push(vec![
            r.run_id.to_string(),
            r.controller.clone(),
            r.seed.clone(),
            format!("{}", r.noise_scale),
            format!("{}", r.hold_s),
            format!("{}", r.delay_s),
            format!("{:.3}", r.plant_mass_kg),
            r.valid.to_string(),
            r.invalid_reason.clone().unwrap_or_default(),
        ]);
    }
    t
}
