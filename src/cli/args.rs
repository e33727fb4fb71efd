//! Command-line arguments (clap derive only; resolution and validation live in `app`).

use crate::text::Num;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// skidlab: seeded robustness studies of skid-steer trajectory-tracking controllers.
///
/// Exit codes: 0 success; 1 a run-time failure (I/O, corrupt output); 2 invalid input (a flag,
/// an experiment file, a directory to read that does not exist, an output directory that
/// would be overwritten or is in use); 3 `check` found the sweep incomplete; 128 + the signal
/// when stopped by one (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP; finish with `run --resume`).
#[derive(Debug, Parser)]
#[command(name = "skidlab", version, about, long_about = None)]
pub struct Cli {
    /// Colour in messages: auto (a terminal, unless NO_COLOR is set), always or never.
    #[arg(
        long,
        global = true,
        value_enum,
        default_value = "auto",
        value_name = "WHEN"
    )]
    pub color: ColorArg,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorArg {
    Auto,
    Always,
    Never,
}

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one closed-loop run and print its metrics.
    ///
    /// --plots DIR: the tracking and error figures.
    Simulate(SimulateArgs),
    /// Reproduce the paper's comparison: four scenarios × both controllers.
    ///
    /// --plots DIR: the paper's figures.
    Paper(PaperArgs),
    /// Run an experiment: thousands of seeded runs across all cores, one Parquet row per run.
    Run(RunArgs),
    /// Show what an experiment would run (counts, axes, time and size estimates) without running.
    Plan(PlanArgs),
    /// Tables (and figures) of failure rates and RMS errors from one or more sweep outputs.
    ///
    /// --plots DIR: the failure heatmap, RMS against an axis, and the paper's figures of every
    /// trace the outputs hold.
    Summarize(SummarizeArgs),
    /// Check that a set of output directories (e.g. a sweep's shards) is one complete sweep.
    Check(CheckArgs),
    /// One self-contained HTML file of a sweep (provenance, tables, boundaries, figures, traces,
    /// how to reproduce) that opens offline.
    Report(ReportArgs),
    /// Re-simulate one row of a sweep from its manifest alone and check it bit for bit.
    ///
    /// --plots DIR: the run's tracking and error figures.
    Replay(ReplayArgs),
    /// Measure simulation throughput (use a --release build).
    Bench(BenchArgs),
    /// Sobol' sensitivity indices (first and total order, with bootstrap intervals) of a sweep
    /// whose experiment has a `[sensitivity]` section.
    ///
    /// --plots DIR: bar figures of the indices, one per output and grid point.
    Sensitivity(SensitivityArgs),
    /// Two sweeps side by side, cell by cell: failure rates and RMS errors with their
    /// differences (paired by seed where both hold the same runs, else independent).
    ///
    /// --plots DIR: the differences (compare.png, compare.svg): per cell, B − A of the failure
    /// rate and of the mean RMS error with their intervals.
    Compare(CompareArgs),
    /// Print the points of a sampling design in the unit hypercube as CSV (one row per point),
    /// e.g. to compare with scipy.stats.qmc or to look at a design before a sweep uses it.
    Design(DesignArgs),
    /// Print a shell completion script (e.g. `skidlab completions bash > ~/.local/share/bash-completion/completions/skidlab`).
    Completions(CompletionsArgs),
}

/// `--format` and `--out` of a command whose result is a table: every format, one flag group.
#[derive(Debug, Args)]
pub struct TableOutputArgs {
    /// Output format: table, markdown, csv, json or parquet (needs --out).
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// Write the result to FILE instead of standard output (`-`: standard output).
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// `--plots` and `--dpi`: a command's figures (its `--help` says which it draws).
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Write the command's figures (PNG and SVG) into DIR (see the command's --help for which).
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Resolution of the PNG figures, dots per inch (recorded in the file; sizes and line
    /// widths scale with it): 150 for screens, 300 for print. SVGs stay vector.
    #[arg(long, default_value_t = 150.0, value_name = "DPI")]
    pub dpi: f64,
}

#[derive(Debug, Args)]
pub struct SensitivityArgs {
    /// Output directories of `skidlab run` (all shards of one sweep may be given together).
    #[arg(required = true, value_parser = existing_dir)]
    pub dirs: Vec<PathBuf>,
    /// Keep one copy of runs held twice (see `summarize --dedupe`).
    #[arg(long)]
    pub dedupe: bool,
    /// First-order indices of the random axes from the rows as they are, for a sweep that is
    /// not a `[sensitivity]` design (an i.i.d., LHS or Sobol' sweep): equal-frequency binned
    /// estimates (SALib delta's S1), biased up by about the printed no-effect level; no
    /// total-order indices.
    #[arg(long)]
    pub given_data: bool,
    /// Bootstrap resamples of the base rows (with --given-data: of the rows) for the
    /// intervals (0: none).
    #[arg(long, default_value_t = 1000)]
    pub resamples: usize,
    /// Confidence of the bootstrap intervals.
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
    #[command(flatten)]
    pub output: TableOutputArgs,
    #[command(flatten)]
    pub figures: FigureArgs,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The first sweep's output directory (A).
    #[arg(value_parser = existing_dir)]
    pub a: PathBuf,
    /// The second sweep's output directory (B): differences are B − A.
    #[arg(value_parser = existing_dir)]
    pub b: PathBuf,
    /// The cell columns (comma-separated). Default: controller and every grid axis the two
    /// sweeps share.
    #[arg(long, value_delimiter = ',')]
    pub by: Vec<String>,
    /// Level of every interval (Newcombe's, t and Welch's).
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
    #[command(flatten)]
    pub output: TableOutputArgs,
    #[command(flatten)]
    pub figures: FigureArgs,
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// The design: sobol or lhs.
    #[arg(long, value_enum, default_value = "sobol")]
    pub kind: DesignKindArg,
    /// Dimensions (random axes).
    #[arg(long, default_value_t = 2)]
    pub dims: usize,
    /// Points.
    #[arg(long, default_value_t = 16)]
    pub points: u64,
    /// Scramble (Sobol') or permute (Latin hypercube) with this seed, as an experiment with
    /// `seed = SEED` does. Without it a Sobol' sequence is printed unscrambled, as
    /// `scipy.stats.qmc.Sobol(d, scramble=False)` gives it.
    #[arg(long)]
    pub seed: Option<u64>,
}

/// A design `skidlab design` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DesignKindArg {
    Sobol,
    Lhs,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Output directory of `skidlab run` holding the run's shard.
    #[arg(value_parser = existing_dir)]
    pub dir: PathBuf,
    /// The run id (the row's `run_id`).
    pub run_id: u64,
    /// Also write the replayed run's time series to FILE (.parquet or .csv).
    /// Trace and draw the run simulated past its failure, to the horizon (the columns are still
    /// compared with the stored run, which stopped there).
    #[arg(long)]
    pub no_stop: bool,
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    #[command(flatten)]
    pub figures: FigureArgs,
    /// Output format: table or json.
    #[arg(long, value_parser = formats(&["table", "json"]), default_value = "table")]
    pub format: FormatArg,
    /// The same as --format json.
    #[arg(long)]
    pub json: bool,
}

/// How progress lines are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

/// The output format of every command that prints a result (each accepts those that make
/// sense for it and names them otherwise).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Aligned text for people (controllers side by side in summaries).
    Table,
    /// Markdown tables.
    Markdown,
    /// One row per record, full precision.
    Csv,
    /// One JSON value, stable keys (documented in the README).
    Json,
    /// Typed columns (summarize, needs --out).
    Parquet,
}

/// A `--format` parser that accepts (and lists in `--help`) only `names`, the formats a
/// command prints.
fn formats(
    names: &'static [&'static str],
) -> impl clap::builder::TypedValueParser<Value = FormatArg> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(names)
        .map(|s| FormatArg::from_str(&s, true).expect("every listed name is a format"))
}

impl FormatArg {
    pub fn name(self) -> &'static str {
        match self {
            FormatArg::Table => "table",
            FormatArg::Markdown => "markdown",
            FormatArg::Csv => "csv",
            FormatArg::Json => "json",
            FormatArg::Parquet => "parquet",
        }
    }
}

#[derive(Debug, Args)]
pub struct SummarizeArgs {
    /// Output directories of `skidlab run` (all shards of one sweep may be given together).
    #[arg(required = true, value_parser = existing_dir)]
    pub dirs: Vec<PathBuf>,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub output: TableOutputArgs,
    #[command(flatten)]
    pub figures: FigureArgs,
}

/// How `summarize` and `report` look at a sweep: grouping, boundaries and the figures' axes
/// (one flag group, so that both commands read the same flags the same way).
#[derive(Clone, Debug, Args)]
pub struct ViewArgs {
    /// Where directories hold some run twice (a shard written twice, at one chunk size or at
    /// two), keep the copy of the directory named first instead of refusing the set; what
    /// was left out is reported.
    #[arg(long)]
    pub dedupe: bool,
    /// Group by these columns (comma-separated). Default: controller and every grid axis.
    #[arg(long, value_delimiter = ',')]
    pub by: Vec<String>,
    /// Report each controller's robustness boundary along this axis (`report`'s default:
    /// every grid axis with two or more values; `summarize`'s: none).
    #[arg(long, value_name = "AXIS")]
    pub boundary: Option<String>,
    /// Failure-rate threshold of the boundaries and figures.
    #[arg(long, default_value_t = 0.05)]
    pub threshold: f64,
    /// The boundary axis gets harder as it decreases (e.g. torque_limit_nm): scan from the
    /// largest value down and report the smallest value that stays under the threshold.
    #[arg(long)]
    pub descending: bool,
    /// Pool the boundary over the other grid axes (one boundary per controller) instead of one
    /// per value of each of them (or of the `--by` columns); the output says what it pooled.
    #[arg(long)]
    pub pool: bool,
    /// Axes of the heatmap, X,Y (default: the first two grid axes).
    #[arg(long, value_name = "X,Y")]
    pub heatmap: Option<String>,
    /// Axis of the failure-rate and RMS figures (default: the first numeric grid axis).
    #[arg(long, value_name = "AXIS")]
    pub rms_vs: Option<String>,
    /// Draw the failure-rate and RMS figures with one line per controller and value of this
    /// column (a second grid axis, at most 7 values) instead of pooling over it.
    #[arg(long, value_name = "AXIS")]
    pub hue: Option<String>,
    /// Level of every interval: the failure rates' Wilson intervals, the RMS means' t
    /// intervals, and the upper bound a boundary's `last_confident` uses.
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
}

impl ViewArgs {
    /// The view as the operations take it.
    pub fn view(&self) -> crate::ops::view::View {
        crate::ops::view::View {
            by: self.by.clone(),
            boundary: self.boundary.clone(),
            threshold: self.threshold,
            descending: self.descending,
            pool: self.pool,
            heatmap: self.heatmap.clone(),
            rms_vs: self.rms_vs.clone(),
            hue: self.hue.clone(),
            confidence: self.confidence,
        }
    }
}

impl FormatArg {
    /// The text rendering of a table format (`None` for JSON and Parquet).
    pub fn text(self) -> Option<crate::analysis::render::TextFormat> {
        use crate::analysis::render::TextFormat;
        match self {
            FormatArg::Table => Some(TextFormat::Aligned),
            FormatArg::Markdown => Some(TextFormat::Markdown),
            FormatArg::Csv => Some(TextFormat::Csv),
            FormatArg::Json | FormatArg::Parquet => None,
        }
    }
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Output directories of one sweep (e.g. its shards).
    #[arg(required = true, value_parser = existing_dir)]
    pub dirs: Vec<PathBuf>,
    /// The HTML file to write.
    #[arg(short, long, value_name = "FILE", default_value = "report.html")]
    pub out: PathBuf,
    /// Leave out the generation time, the one line that differs between two reports of the
    /// same directories (for tests and diffs).
    #[arg(long)]
    pub no_timestamp: bool,
    #[command(flatten)]
    pub view: ViewArgs,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Output directories of `skidlab run` (typically one per shard, or one shared).
    #[arg(required = true, value_parser = existing_dir)]
    pub dirs: Vec<PathBuf>,
    /// Skip hashing every part (footers and identities are still checked).
    #[arg(long)]
    pub fast: bool,
    /// Where directories hold some run twice (a shard written twice), keep the copy of the
    /// directory named first instead of refusing the set; what was left out is reported.
    #[arg(long)]
    pub dedupe: bool,
    /// Output format: table or json.
    #[arg(long, value_parser = formats(&["table", "json"]), default_value = "table")]
    pub format: FormatArg,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Experiment file (TOML). Without one, the built-in default experiment runs.
    pub file: Option<PathBuf>,
    /// Output directory. Default: `out/<experiment name>`.
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(short = 'j', long, value_name = "N")]
    pub threads: Option<usize>,
    /// Run only shard K of N (1 ≤ K ≤ N), or `slurm` to take K and N from
    /// SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_MIN / SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Finish an interrupted sweep in --out without redoing finished runs (starts it if absent).
    #[arg(long)]
    pub resume: bool,
    /// No progress bar and no log lines.
    #[arg(short, long)]
    pub quiet: bool,
    /// Off a terminal (nohup, Slurm, `2> log`), print a progress line every SECONDS; 0 turns
    /// the periodic lines off (the start line, a line per part when parts are rarer, and the
    /// last line stay).
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    pub log_every: f64,
    /// The closing report: table, or json (one object, schema skidlab.run/1; not for an
    /// adaptive run, whose result is `summarize`'s).
    #[arg(long, value_parser = formats(&["table", "json"]), default_value = "table")]
    pub format: FormatArg,
    /// Progress lines as text, or as JSON objects one per line (start, progress, part,
    /// finished, interrupted; on a terminal too) for schedulers and dashboards.
    #[arg(long, value_enum, default_value = "text")]
    pub log_format: LogFormat,
    /// Runs per Parquet part file [default: 2048] (a new sweep only; resume keeps the
    /// manifest's, and says so if N differs).
    #[arg(long, value_name = "N")]
    pub chunk_runs: Option<u64>,
    /// Also write the time series of these run ids (comma-separated) to DIR/traces/.
    #[arg(long, value_delimiter = ',', value_name = "IDS")]
    pub traces: Vec<u64>,
    /// Adaptive sweeps: run only round R (with --shard, one task of that round's job array);
    /// rounds before R must be complete in --out.
    #[arg(long, value_name = "R")]
    pub round: Option<u64>,
    /// Adaptive sweeps: plan the next round from the rows in --out, record it in
    /// _adaptive.json, print `round=R runs=M` (or `done`) and run nothing (a scheduler's
    /// planning job).
    #[arg(long, conflicts_with_all = ["round", "shard"])]
    pub plan_next: bool,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Experiment file (TOML). Without one, the built-in default.
    pub file: Option<PathBuf>,
    /// Threads to assume in the time estimate (default: all cores).
    #[arg(short = 'j', long, value_name = "N")]
    pub threads: Option<usize>,
    /// Also list the first N runs.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub list: u64,
    /// Output format: table, json, or csv or parquet (needs --out) for the --list runs.
    #[arg(long, value_parser = formats(&["table", "json", "csv", "parquet"]), default_value = "table")]
    pub format: FormatArg,
    /// Write the result to FILE instead of standard output (`-`: standard output).
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlantArg {
    /// The paper's full dynamic model.
    Full,
    /// The reduced model η̇ = u the controllers are designed on.
    Reduced,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    Dp5,
    Rk4,
}

/// Friction/torque-limit set of MODEL.md §1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RobotArg {
    /// fr = 0.05, μ = 0.5, τmax = 150 N·m.
    Default,
    /// fr = 0.12, μ = 0.88, τmax = 250 N·m.
    Alternative,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Control law: a registered controller's name, with its default parameters (the
    /// possible values are the registry's, so a downstream binary lists its own laws too).
    #[arg(long, default_value = "lyapunov", value_name = "NAME")]
    pub controller: String,
    /// Reference trajectory: a registered reference kind with its defaults (fourier = the
    /// Lissajous as a Fourier series).
    #[arg(long, default_value = "lissajous", value_name = "KIND")]
    pub reference: String,
    /// Measurement noise: none, paper (the paper's σ), or a scale multiplying the paper's σ.
    #[arg(long, default_value = "none", value_parser = parse_noise, allow_negative_numbers = true)]
    pub noise: f64,
    /// Control delay, s (a multiple of --step).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub delay: f64,
    /// Zero-order-hold period, s (a multiple of --step).
    #[arg(long, default_value_t = 0.005, allow_negative_numbers = true)]
    pub hold: f64,
    /// Per-side torque limit in N·m, or none. Default: that of --robot.
    #[arg(long, value_parser = parse_torque_limit, allow_negative_numbers = true)]
    pub torque_limit: Option<TorqueLimit>,
    /// Friction law for plant and controller: coulomb or smooth:<epsilon m/s>.
    #[arg(long, default_value = "coulomb", value_parser = parse_friction)]
    pub friction: crate::model::FrictionLaw,
    /// Friction coefficients and torque limit set.
    #[arg(long, value_enum, default_value = "default")]
    pub robot: RobotArg,
    /// Which model is the plant.
    #[arg(long, value_enum, default_value = "full")]
    pub plant: PlantArg,
    /// Integrator.
    #[arg(long, value_enum, default_value = "dp5")]
    pub integrator: IntegratorArg,
    /// Seed of the measurement-noise stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulated horizon, s.
    #[arg(long, default_value_t = 40.0, allow_negative_numbers = true)]
    pub horizon: f64,
    /// Integration step, s.
    #[arg(long, default_value_t = 0.005, allow_negative_numbers = true)]
    pub step: f64,
    /// Start of the scoring window, s (must lie in [0, --horizon]; as `t_skip_s` in files).
    /// Default 5 (the paper's), which needs --horizon of at least 5.
    #[arg(long, allow_negative_numbers = true)]
    pub t_skip: Option<f64>,
    /// Output format: table or json (one object: the metrics, the run's effective `parameters`
    /// and `seed`).
    #[arg(long, value_parser = formats(&["table", "json"]), default_value = "table")]
    pub format: FormatArg,
    /// The same as --format json.
    #[arg(long)]
    pub json: bool,
    /// Rerun the run a `simulate --json` object describes (its `parameters` and `seed`; the
    /// other run flags are ignored).
    #[arg(long, value_name = "FILE")]
    pub from_json: Option<std::path::PathBuf>,
    /// Simulate to the horizon past a failure (the metrics, margin and trace then cover the
    /// whole run; by default a run stops at its first failure).
    #[arg(long)]
    pub no_stop: bool,
    /// The failure rule: exceed (e > e_fail at any t ≥ t_skip; the default), persist:SECONDS
    /// (e > e_fail for that long without a break) or window:FROM:TO (e > e_fail within
    /// [FROM, TO] s).
    #[arg(long, value_parser = parse_failure, value_name = "RULE")]
    pub failure: Option<crate::sim::FailureRule>,
    /// Write the per-step trace to FILE (.parquet or .csv).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    #[command(flatten)]
    pub figures: FigureArgs,
}

#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Friction coefficients and torque limit set.
    #[arg(long, value_enum, default_value = "default")]
    pub robot: RobotArg,
    /// Seed of the measurement-noise streams (the same seed for every scenario).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub output: TableOutputArgs,
    /// The same as --format markdown.
    #[arg(long)]
    pub markdown: bool,
    #[command(flatten)]
    pub figures: FigureArgs,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Runs per controller for the single-thread figure.
    #[arg(long, default_value_t = 400)]
    pub runs: u64,
    /// Runs of the end-to-end sweep figure (all threads, Parquet written to a temporary
    /// directory); 0 skips it.
    #[arg(long, default_value_t = 8000)]
    pub sweep_runs: u64,
    /// Threads of the end-to-end figure (default: all cores).
    #[arg(short = 'j', long)]
    pub threads: Option<usize>,
    /// Repetitions of the end-to-end figure, alternating one thread and all threads so that a
    /// machine's drifting speed hits both alike; the medians are reported.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    pub repeat: u64,
    /// Output format: table or json.
    #[arg(long, value_parser = formats(&["table", "json"]), default_value = "table")]
    pub format: FormatArg,
}

/// A per-side torque limit or none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueLimit(pub Option<f64>);

fn parse_noise(s: &str) -> Result<f64, String> {
    crate::ops::simulate::parse_noise(s)
}

fn parse_failure(s: &str) -> Result<crate::sim::FailureRule, String> {
    crate::ops::simulate::parse_failure(s)
}

fn parse_torque_limit(s: &str) -> Result<TorqueLimit, String> {
    if s.trim().eq_ignore_ascii_case("none") {
        return Ok(TorqueLimit(None));
    }
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number of N·m or none"))?;
    if !(x.is_finite() && x > 0.0) {
        return Err(format!(
            "the torque limit must be a positive number of N·m or none, got {}",
            Num(x)
        ));
    }
    Ok(TorqueLimit(Some(x)))
}

fn parse_friction(s: &str) -> Result<crate::model::FrictionLaw, String> {
    crate::model::FrictionLaw::parse(s)
}

/// A directory argument that must exist: refused while the arguments are parsed (exit 2,
/// naming the path), before any command reads it.
fn existing_dir(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    if p.is_dir() {
        Ok(p)
    } else if p.exists() {
        Err(format!(
            "{s} is not a directory (give the output directory of `skidlab run`)"
        ))
    } else {
        Err(format!(
            "{s} does not exist (give the output directory of `skidlab run`)"
        ))
    }
}
