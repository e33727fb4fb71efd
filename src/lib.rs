//! # skidlab
//!
//! Seeded, parallel robustness studies of trajectory-tracking controllers for a four-wheel
//! skid-steering robot: the paper's full dynamic model (Jun, Hua, Benamar) in closed loop with
//! its Lyapunov/backstepping controller, Caracciolo et al.'s dynamic feedback linearization, or
//! a law of your own, under measurement noise, zero-order hold, control delay, actuator limits
//! and model errors.
//!
//! Data flows one way:
//! ```text
//! experiment file (TOML) ─parse─▶ ExperimentFile ─validate─▶ Plan (expands lazily to runs by id)
//!   ─exec (rayon)─▶ RunRecord per run [core: no I/O] ─store─▶ Parquet parts + manifest
//!   ─analysis─▶ tables and figures
//! ```
//! The simulation core — [`numeric`], [`model`], [`reference`](mod@reference), [`control`],
//! [`integrate`], [`sim`] — does no I/O: it takes parameters and returns data. See
//! `docs/MODEL.md` (in the repository) for the equations and conventions.
//! [`cli`] is the command line, as a library so that a downstream binary can add its own laws.
//!
//! ## Simulate one run
//!
//! A run is a [`sim::RunConfig`]: the paper's setting by default, with a law
//! ([`sim::ControllerSpec`]) and a reference ([`reference::ReferenceSpec`]). Preparing it
//! validates every parameter (the error names it); simulating it returns the metrics of
//! MODEL.md §8. The same configuration and seed give the same bits, alone or in a batch.
//!
//! ```
//! use skidlab::{sim, ControllerSpec, ReferenceSpec, RunConfig, PAPER_SIGMA};
//!
//! let mut cfg = RunConfig::paper(ControllerSpec::lyapunov(), ReferenceSpec::lissajous());
//! cfg.sampling.noise_sigma = PAPER_SIGMA; // the paper's measurement noise
//! cfg.metrics.horizon_s = 10.0;
//! let run = cfg.prepare()?;
//! let m = sim::run(&run, 42);
//! assert!(!m.failed && m.rms_error < 0.2, "{m:?}");
//! assert_eq!(sim::run(&run, 42).rms_error.to_bits(), m.rms_error.to_bits());
//! # Ok::<(), skidlab::ParamError>(())
//! ```
//!
//! ## Run a small sweep from Rust and read its rows
//!
//! An experiment file becomes a [`experiment::Plan`]; [`exec::run_sweep`] simulates it on all
//! cores into Parquet parts (one row per run) that [`store::dataset`], pandas, polars and DuckDB read.
//!
//! ```
//! use skidlab::store::dataset::{read_rows, Cell};
//! use skidlab::{run_sweep, Plan, Quiet, SweepOptions};
//!
//! let plan = Plan::from_toml(
//!     r#"
//!     name = "tiny"
//!     seed = 7
//!     horizon_s = 6.0
//!     replicates = 2
//!     [metrics]
//!     t_skip_s = 1.0
//!     [axes]
//!     delay_s = { values = [0.0, 0.01] }
//!     "#,
//!     "tiny.toml",
//! )?;
//! assert_eq!(plan.total_runs(), 8); // 2 delays × 2 replicates × 2 laws
//! let dir = tempfile::tempdir()?;
//! let stop = std::sync::atomic::AtomicBool::new(false);
//! let report = run_sweep(&plan, &SweepOptions::new(dir.path()), &Quiet, &stop)?;
//! assert!(report.complete);
//! let (columns, rows) = read_rows(&[dir.path().to_path_buf()])?;
//! let law = columns.iter().position(|c| c == "controller").unwrap();
//! assert_eq!(rows.len(), 8);
//! assert_eq!(rows[0][law], Cell::Str("lyapunov".into()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Add a controller
//!
//! Implement [`control::Controller`] (a name, a serde parameter struct read from
//! `[gains.<name>]`, a constructor from the nominal model) and [`control::ControllerLanes`] (the
//! update, written once over the lane type so that it runs batched, bit-identical to a run
//! alone), register it, and every part of skidlab uses it: plans, sweeps, records (its counters
//! become columns), summaries, replay, and the whole command line through
//! [`cli::main_with`]. `examples/custom_controller.rs` is a complete law from the literature.
//!
//! ```
//! use skidlab::{Controller, ControllerLanes, Kinematics, LaneSetup, Plan, Real, RefSample};
//!
//! /// A PD law on the control point's error, in the inertial frame, rotated into the body.
//! #[derive(Clone, Copy, Debug)]
//! struct Pd<T = f64> { kp: T, kd: T, d0: T }
//!
//! #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
//! #[serde(deny_unknown_fields, default)]
//! struct PdParams { kp: f64, kd: f64 }
//! impl Default for PdParams {
//!     fn default() -> Self { PdParams { kp: 4.0, kd: 4.0 } }
//! }
//!
//! impl Controller for Pd {
//!     const NAME: &'static str = "pd";
//!     type Params = PdParams;
//!     type Lanes<T: Real> = Pd<T>;
//!     fn build<T: Real>(lanes: &[LaneSetup<'_, PdParams>]) -> Pd<T> {
//!         Pd {
//!             kp: T::from_fn(|l| lanes[l].params.kp),
//!             kd: T::from_fn(|l| lanes[l].params.kd),
//!             d0: T::from_fn(|l| lanes[l].nominal.d0_m),
//!         }
//!     }
//! }
//!
//! impl<T: Real> ControllerLanes<T> for Pd<T> {
//!     fn update(&mut self, k: &Kinematics<T>, r: &RefSample<T>, _hold_s: f64) -> [T; 2] {
//!         let (s, c) = k[2].sin_cos();
//!         let e = [r.p[0] - (k[0] + self.d0 * c), r.p[1] - (k[1] + self.d0 * s)];
//!         let a = [0, 1].map(|i| r.a[i] + self.kp * e[i] + self.kd * (r.v[i] - k[3 + i]));
//!         // Body-frame components: longitudinal, and lateral as −d0·θ̈'s share.
//!         [c * a[0] + s * a[1], -s * a[0] + c * a[1]]
//!     }
//! }
//!
//! let registry = skidlab::Registry::builtin().with_controller::<Pd>();
//! let text = "name = 'pd'\nseed = 1\ncontrollers = ['pd', 'lyapunov']\n[gains.pd]\nkp = 9.0\n";
//! let plan = Plan::from_toml_with(text, "pd.toml", &registry)?;
//! assert_eq!(plan.controllers[0].name(), "pd");
//! // The plain registry names the laws it has instead.
//! let e = Plan::from_toml(text, "pd.toml").unwrap_err().to_string();
//! assert!(e.contains("gains.pd"), "{e}");
//! # Ok::<(), skidlab::ExperimentError>(())
//! ```

//!
//! ## What is public
//!
//! Three tiers, so that a downstream crate knows what it may lean on:
//!
//! - **The root's re-exports** are the supported surface: [`Plan`] and [`ExperimentError`],
//!   [`run_sweep`] with [`SweepOptions`], [`SweepObserver`], [`Quiet`], [`SweepReport`] and
//!   [`Shard`]; one run ([`RunConfig`], [`ControllerSpec`], [`PreparedRun`], [`RunMetrics`],
//!   [`PAPER_SIGMA`], [`ReferenceSpec`], [`RobotParams`]); a law of one's own ([`Controller`],
//!   [`ControllerLanes`], [`LaneSetup`], [`Real`], [`Kinematics`], [`RefSample`], registered in
//!   a [`Registry`]); [`ParamError`], which every constructor returns; and [`main_with`], the
//!   whole command line over a registry. Their paths do not move when a module is split.
//! - **The `pub` modules** are the layers themselves (`tests/it/architecture.rs` lists them
//!   bottom to top). They are public because the integration tests, the benchmarks and the
//!   Python package (separate crates) read a sweep's files and a search's state through them,
//!   and because the types of a plan and of a result (a subset estimate, a boundary, a
//!   confidence sequence) must be nameable by whoever holds one. Before 1.0 a path inside them
//!   may move in a minor release; the root's re-exports will not.
//! - **Crate-private**: `text` (how numbers are written for people), `paper` (the paper's
//!   scenarios, reached through `skidlab paper`), and `param` and `registry`, whose one type
//!   each is re-exported above.

#![warn(missing_debug_implementations)]
#![deny(clippy::undocumented_unsafe_blocks)]
// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::nonminimal_bool)]

pub mod adaptive;
pub mod analysis;
pub mod build_info;
pub mod cli;
pub mod columns;
pub mod control;
pub mod design;
pub mod exec;
pub mod experiment;
pub mod integrate;
pub mod model;
pub mod numeric;
pub mod ops;
pub(crate) mod paper;
pub(crate) mod param;
pub mod perf;
pub mod rare;
pub mod reference;
pub(crate) mod registry;
pub mod seeds;
pub mod sim;
pub mod stats;
pub mod store;
pub(crate) mod text;

// The supported surface (see "What is public" above): what a law of one's own, a sweep run from
// Rust and the Python package build on. Its paths stay put when a module is split or moved.
pub use cli::main_with;
pub use control::{Controller, ControllerLanes, LaneSetup};
pub use exec::{run_sweep, Quiet, SweepObserver, SweepOptions, SweepReport};
pub use experiment::{ExperimentError, Plan};
pub use model::{Kinematics, RobotParams};
pub use numeric::Real;
pub use param::ParamError;
pub use reference::{RefSample, ReferenceSpec};
pub use registry::Registry;
pub use sim::{ControllerSpec, PreparedRun, RunConfig, RunMetrics, PAPER_SIGMA};
pub use store::Shard;
