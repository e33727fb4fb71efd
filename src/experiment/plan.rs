//! The validated plan: an experiment file resolved into a base run, controllers, axes and
//! replicates, expanding lazily — by run id — into fully specified runs.
//!
//! Run ids: `run_id = (grid_index × replicates + replicate) × n_controllers + controller_index`,
//! where `grid_index` enumerates grid points in mixed radix over the grid axes in
//! [`AxisName`] order (the first axis varies slowest). The pair (grid point, replicate) is a
//! *sample*, `sample_id = grid_index × replicates + replicate`; all controllers of a sample share
//! its seed, so they see the same noise and the same random-axis draws (common random numbers:
//! controller comparisons are paired). Seeds derive only from `(master seed, sample_id)`,
//! where a plan with gain axes counts its samples over the other grid axes
//! ([`Plan::seed_grid_index`]), so that runs at different gains are paired too.

use super::axes::{AxisName, AxisValue, Distribution};
use crate::param::ParamError;
use crate::reference::ReferenceSpec;
use crate::seeds;
use crate::sim::ControllerSpec;
use crate::sim::RunConfig;
use serde::Serialize;

/// A grid axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridAxis {
    pub axis: AxisName,
    pub values: Vec<AxisValue>,
}

/// A random axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RandomAxis {
    pub axis: AxisName,
    pub dist: Distribution,
}

/// A column a plan adds to the catalogue's, as [`Plan::plan_columns`] lists them.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanColumn {
    /// Counter `index` of law `law`, column `<law>_<counter>` (UInt64; 0 in rows of other
    /// laws).
    Counter {
        name: String,
        law: &'static str,
        index: usize,
    },
    /// A gain axis's value at the run's grid point or draw, column [`super::GainAxis::column`]
    /// (Float64, in every row: see [`crate::experiment::gain_axes`]).
    Gain(super::GainAxis),
}

impl PlanColumn {
    /// The column's name.
    pub fn name(&self) -> &str {
        match self {
            PlanColumn::Counter { name, .. } => name,
            PlanColumn::Gain(g) => g.column(),
        }
    }
}

/// The validated experiment.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Experiment name.
    pub name: String,
    /// Master seed.
    pub seed: u64,
    /// The file's text, kept for the manifest.
    pub source: String,
    /// Where the text came from (a path, or `<built-in default>`).
    pub source_name: String,
    /// The experiment's identity across shards, resumes and replays: the hash of what
    /// determines its rows ([`Plan::identity`]), not of its text, so that a comment or a
    /// reordered key changes nothing. 16 hex digits.
    pub hash: String,
    /// FNV-1a 64 of `source`, hex: which text this was (provenance; the identity of sweeps
    /// written before 0.x recorded only this, see [`crate::store::manifest::Manifest`]).
    pub text_hash: String,
    /// Every run starts from this (its controller is replaced per run).
    pub base: RunConfig,
    /// σ vector that `noise_scale` multiplies.
    pub unit_sigma: [f64; 6],
    /// `noise_scale` of the base run.
    pub base_noise_scale: f64,
    pub controllers: Vec<ControllerSpec>,
    /// Grid axes in application order.
    pub grid: Vec<GridAxis>,
    /// Random axes in application order.
    pub random: Vec<RandomAxis>,
    pub replicates: u64,
    /// Run ids to trace.
    pub traces: Vec<u64>,
    /// Every reference a run can name: each registered kind with its defaults (under the
    /// kind's name), then the file's `[references]`.
    pub references: Vec<ReferenceSpec>,
    /// How the runs are laid out over the replicates, and who decides which happen: a plain
    /// grid, or exactly one of `[adaptive]`, `[sensitivity]`, `[rare_event]`, `[worst_case]`.
    pub layout: super::Layout,
    /// How the random axes are sampled (`design` in the file; i.i.d. by default).
    pub sampling: crate::design::RandomDesign,
    /// The file's `[gains]`, from which a gain axis's law is rebuilt per run.
    pub gains: super::gain_axes::GainSet,
    /// Assumption 1 for every reference a run can have, checked once with the base horizon,
    /// step and δr.
    pub(super) reference_checks: Vec<(ReferenceSpec, Result<(), ParamError>)>,
}

/// One run of the plan, fully specified.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    pub run_id: u64,
    pub sample_id: u64,
    pub grid_index: u64,
    pub replicate: u64,
    /// Seed of this run's random streams (shared by the sample's controllers).
    pub seed: u64,
    /// Effective noise scale.
    pub noise_scale: f64,
    pub config: RunConfig,
    /// The validated run, unless the axis values made it invalid.
    pub prepared: Option<crate::sim::PreparedRun>,
    /// Why the axis values made an invalid run (possible only for unbounded random axes such
    /// as a normal mass error); the runner records it as a failed run.
    pub invalid: Option<String>,
    /// The axis values of this run, in application order (as written or drawn).
    pub axis_values: Vec<(AxisName, AxisValue)>,
    /// In a `[sensitivity]` sweep, the Saltelli matrix's name and the base row.
    pub saltelli: Option<(String, u64)>,
    /// In a `[rare_event]` sweep, where the run sits in subset simulation.
    pub subset: Option<SubsetTag>,
}

/// A subset-simulation run's place: its level, chain and step, and the run id of the state
/// its move started from (none at level 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubsetTag {
    pub level: u64,
    pub chain: u64,
    pub step: u64,
    pub parent_run: Option<u64>,
}

impl RunSpec {
    /// The value this run took on numeric `axis`, if the plan varies it.
    pub fn axis_number(&self, axis: AxisName) -> Option<f64> {
        self.axis_values
            .iter()
            .find(|(a, _)| *a == axis)
            .and_then(|(_, v)| match v {
                AxisValue::Num(x) => Some(*x),
                AxisValue::Str(_) => None,
            })
    }
}

impl Plan {
    /// The columns this plan adds to the catalogue's: its laws' counters (`<law>_<counter>`,
    /// in the order of `controllers`), then its gain axes' (grid, then random, each by key).
    pub fn plan_columns(&self) -> Vec<PlanColumn> {
        let counters = self.controllers.iter().flat_map(|c| {
            c.counters()
                .iter()
                .enumerate()
                .map(|(index, k)| PlanColumn::Counter {
                    name: format!("{}_{k}", c.name()),
                    law: c.name(),
                    index,
                })
        });
        let gains = self
            .grid
            .iter()
            .map(|g| g.axis)
            .chain(self.random.iter().map(|r| r.axis))
            .filter_map(|a| match a {
                AxisName::Gain(g) => Some(PlanColumn::Gain(g)),
                _ => None,
            });
        counters.chain(gains).collect()
    }

    /// Number of grid points (1 with no grid axes).
    pub fn grid_points(&self) -> u64 {
        self.grid.iter().map(|g| g.values.len() as u64).product()
    }

    /// Total runs.
    pub fn total_runs(&self) -> u64 {
        self.grid_points() * self.replicates * self.controllers.len() as u64
    }

    /// The run with id `run_id` (< `total_runs()`).
    pub fn run_spec(&self, run_id: u64) -> RunSpec {
        let (grid_index, replicate, _) = self.place(run_id);
        // Gain axes do not enter the seed: runs at different gains are paired.
        let seed_grid = self.seed_grid_index(grid_index);
        let saltelli = self.layout.sensitivity().map(|s| (s, s.cell(replicate)));
        let seed = match saltelli {
            // A and B rows draw their noise from two seeds per grid point and base row.
            Some((s, (m, j))) if s.noise => seeds::run_seed(
                self.seed,
                ((seed_grid * s.base_samples + j) << 1) | s.noise_from_b(m) as u64,
            ),
            _ => seeds::run_seed(self.seed, seed_grid * self.replicates + replicate),
        };
        let values = self.axis_values(grid_index, replicate, seed);
        let saltelli = saltelli.map(|(s, (m, j))| (s.matrix_name(m), j));
        self.spec_from(run_id, seed, values, saltelli, None)
    }

    /// A `[rare_event]` run: run `run_id`'s grid point and controller with its random axes
    /// at the standard normal coordinates `z_axes` (one per random axis, in `self.random`'s
    /// order; see [`Distribution::from_standard_normal`]). `seed` is recorded as the run's
    /// seed: the seed of the point's own normals (its noise is given explicitly).
    pub fn rare_event_spec(
        &self,
        run_id: u64,
        z_axes: &[f64],
        seed: u64,
        tag: SubsetTag,
    ) -> RunSpec {
        debug_assert_eq!(z_axes.len(), self.random.len());
        let (grid_index, _, _) = self.place(run_id);
        let mut values = self.grid_values(grid_index);
        for (r, z) in self.random.iter().zip(z_axes) {
            values.push((r.axis, r.dist.from_standard_normal(*z)));
        }
        values.sort_by_key(|(a, _)| *a);
        self.spec_from(run_id, seed, values, None, Some(tag))
    }

    /// A `[worst_case]` run: run `run_id`'s grid point and controller with its random axes at
    /// the quantiles `u` (a point of the unit cube), and the noise of `seed`.
    pub fn worst_case_spec(&self, run_id: u64, u: &[f64], seed: u64) -> RunSpec {
        debug_assert_eq!(u.len(), self.random.len());
        let (grid_index, _, _) = self.place(run_id);
        let mut values = self.grid_values(grid_index);
        for (r, u) in self.random.iter().zip(u) {
            values.push((r.axis, r.dist.quantile(*u)));
        }
        values.sort_by_key(|(a, _)| *a);
        self.spec_from(run_id, seed, values, None, None)
    }

    /// A run at a point of the caller's choosing (the Python package's `Model`): run
    /// `run_id`'s grid point and controller, with the axes of `values` set to theirs (replacing
    /// a grid axis's value or adding the axis) and the noise of `seed`. The same values and
    /// seed as a sweep's row give that row's run.
    pub fn point_spec(&self, run_id: u64, values: &[(AxisName, AxisValue)], seed: u64) -> RunSpec {
        let (grid_index, _, _) = self.place(run_id);
        let mut all: Vec<(AxisName, AxisValue)> = self
            .grid_values(grid_index)
            .into_iter()
            .filter(|(a, _)| !values.iter().any(|(b, _)| b == a))
            .collect();
        all.extend(values.iter().cloned());
        all.sort_by_key(|(a, _)| *a);
        self.spec_from(run_id, seed, all, None, None)
    }

    /// The grid index that keys a sample's seed: `grid_index` in mixed radix over the grid
    /// axes that are not gains (so equal to it in a plan without gain axes, and the same for
    /// every value of a gain axis).
    pub fn seed_grid_index(&self, grid_index: u64) -> u64 {
        if !self
            .grid
            .iter()
            .any(|g| matches!(g.axis, AxisName::Gain(_)))
        {
            return grid_index;
        }
        let (mut rest, mut index, mut radix) = (grid_index, 0, 1);
        for g in self.grid.iter().rev() {
            let n = g.values.len() as u64;
            if !matches!(g.axis, AxisName::Gain(_)) {
                index += (rest % n) * radix;
                radix *= n;
            }
            rest /= n;
        }
        index
    }

    /// The run of controller `controller` with axis `values` applied to the base (model axes
    /// in order, then the gains, rebuilding the law): the configuration and the effective
    /// noise scale, or the first axis whose value could not be applied, with why.
    pub fn configure(
        &self,
        controller: usize,
        values: &[(AxisName, AxisValue)],
    ) -> Result<(RunConfig, f64), (AxisName, String)> {
        let mut cfg = self.base.clone();
        cfg.controller = self.controllers[controller].clone();
        let mut noise_scale = self.base_noise_scale;
        let mut gains = Vec::new();
        for (axis, v) in values {
            match (axis, v) {
                (AxisName::Gain(g), AxisValue::Num(x)) => gains.push((*g, *x)),
                (AxisName::Gain(_), AxisValue::Str(_)) => {
                    return Err((*axis, format!("expects a number, got \"{v}\"")))
                }
                _ => axis
                    .apply(
                        v,
                        &mut cfg,
                        &self.unit_sigma,
                        &mut noise_scale,
                        &self.references,
                    )
                    .map_err(|e| (*axis, e))?,
            }
        }
        if !gains.is_empty() {
            cfg.controller = self
                .gains
                .controller(&cfg.controller, &gains)
                .map_err(|e| {
                    let first = gains.iter().find(|(g, _)| g.law() == cfg.controller.name());
                    (AxisName::Gain(first.expect("a gain of this law").0), e)
                })?;
        }
        Ok((cfg, noise_scale))
    }

    /// What a reader of this plan should know about its gain grid axes: each changes only its
    /// own law's runs, so the plan's other laws repeat their runs (same seeds, same rows) at
    /// each of its values.
    pub fn gain_notes(&self) -> Vec<String> {
        self.grid
            .iter()
            .filter(|g| g.values.len() > 1)
            .filter_map(|g| match g.axis {
                AxisName::Gain(a) => Some((g, a)),
                _ => None,
            })
            .filter_map(|(g, a)| {
                let others: Vec<&str> = self
                    .controllers
                    .iter()
                    .map(|c| c.name())
                    .filter(|n| *n != a.law())
                    .collect();
                let n = g.values.len();
                (!others.is_empty()).then(|| {
                    format!(
                        "{} changes only {}'s runs: the runs of {} repeat at each of its {n} values (same seeds, same rows)",
                        a.key(),
                        a.law(),
                        others.join(", "),
                    )
                })
            })
            .collect()
    }

    /// (grid index, replicate, controller index) of `run_id` (see the module doc).
    pub fn place(&self, run_id: u64) -> (u64, u64, usize) {
        let nc = self.controllers.len() as u64;
        let sample_id = run_id / nc;
        (
            sample_id / self.replicates,
            sample_id % self.replicates,
            (run_id % nc) as usize,
        )
    }

    /// The run `run_id` with axis values `values` applied to the base, validated.
    fn spec_from(
        &self,
        run_id: u64,
        seed: u64,
        values: Vec<(AxisName, AxisValue)>,
        saltelli: Option<(String, u64)>,
        subset: Option<SubsetTag>,
    ) -> RunSpec {
        let (grid_index, replicate, controller) = self.place(run_id);
        let (cfg, noise_scale, mut invalid) = match self.configure(controller, &values) {
            Ok((cfg, ns)) => (cfg, ns, None),
            Err((axis, e)) => {
                // The base run, recorded as invalid: which value, and why.
                let mut cfg = self.base.clone();
                cfg.controller = self.controllers[controller].clone();
                let why = format!("axes.{}: {e}", axis.key());
                (cfg, self.base_noise_scale, Some(why))
            }
        };
        let mut prepared = None;
        if invalid.is_none() {
            match cfg.prepare_with(&|c| self.check_reference(c)) {
                Ok(p) => prepared = Some(p),
                Err(e) => {
                    invalid = Some(format!(
                        "{} (from axis values {})",
                        e,
                        values
                            .iter()
                            .map(|(a, v)| format!("{}={v}", a.key()))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                }
            }
        }
        RunSpec {
            run_id,
            sample_id: run_id / self.controllers.len() as u64,
            grid_index,
            replicate,
            seed,
            noise_scale,
            config: cfg,
            prepared,
            invalid,
            axis_values: values,
            saltelli,
            subset,
        }
    }

    /// The grid and random axis values of replicate `replicate` at grid point `grid_index`
    /// (random draws keyed by the sample's `seed`), in `AxisName` order, the order they apply.
    fn axis_values(
        &self,
        grid_index: u64,
        replicate: u64,
        seed: u64,
    ) -> Vec<(AxisName, AxisValue)> {
        let mut values = self.grid_values(grid_index);
        let saltelli = self.layout.sensitivity().map(|s| (s, s.cell(replicate)));
        for (k, r) in self.random.iter().enumerate() {
            let mut rng = seeds::stream(
                seeds::run_seed(seed, seeds::splitmix64(r.axis.stream_id())),
                seeds::Purpose::AxisSampling,
            );
            let unit = match saltelli {
                Some((s, (m, j))) => Some(s.unit(m, j, k)),
                None => self
                    .sampling
                    .unit(replicate, k, r.axis.stream_id(), &mut rng),
            };
            let v = match unit {
                None => r.dist.sample(&mut rng),
                Some(u) => r.dist.quantile(u),
            };
            values.push((r.axis, v));
        }
        values.sort_by_key(|(a, _)| *a);
        values
    }

    /// The grid axis values of grid point `grid_index` (mixed radix, first axis slowest).
    pub fn grid_values(&self, grid_index: u64) -> Vec<(AxisName, AxisValue)> {
        let mut coords = vec![0usize; self.grid.len()];
        let mut rest = grid_index;
        for (k, g) in self.grid.iter().enumerate().rev() {
            let n = g.values.len() as u64;
            coords[k] = (rest % n) as usize;
            rest /= n;
        }
        self.grid
            .iter()
            .zip(&coords)
            .map(|(g, &c)| (g.axis, g.values[c].clone()))
            .collect()
    }

    /// `c.check_reference()`, from the plan's cache when it holds the answer.
    pub(super) fn check_reference(&self, c: &RunConfig) -> Result<(), ParamError> {
        let b = &self.base;
        let same_window = c.metrics.horizon_s == b.metrics.horizon_s
            && c.sampling.step_s == b.sampling.step_s
            && c.metrics.reference_min_speed_mps == b.metrics.reference_min_speed_mps;
        if c.controller.needs_moving_reference() && same_window {
            if let Some((_, r)) = self
                .reference_checks
                .iter()
                .find(|(r, _)| *r == c.reference)
            {
                return r.clone();
            }
        }
        c.check_reference()
    }

    /// The (axis, value) pairs of the grid, for listing.
    pub fn describe_axes(&self) -> Vec<(String, String)> {
        let refined = self
            .layout
            .adaptive()
            .and_then(|d| d.refine.as_ref())
            .map(|r| (r.index, r));
        let mut out: Vec<(AxisName, String)> = self
            .grid
            .iter()
            .enumerate()
            .map(|(k, g)| {
                // At most 12 values shown: the first 8, "…", the last 3.
                let list = |v: &mut dyn Iterator<Item = String>| {
                    let all: Vec<String> = v.collect();
                    if all.len() <= 12 {
                        return all.join(", ");
                    }
                    let tail = &all[all.len() - 3..];
                    format!("{}, …, {}", all[..8].join(", "), tail.join(", "))
                };
                let text = match refined {
                    Some((i, r)) if i == k => format!(
                        "search between {} values: {} (a lattice of {} for the midpoints)",
                        r.coarse.len(),
                        list(&mut r.coarse.iter().map(|v| v.to_string())),
                        g.values.len()
                    ),
                    _ => format!(
                        "grid of {}: {}",
                        g.values.len(),
                        list(&mut g.values.iter().map(|v| v.to_string()))
                    ),
                };
                (g.axis, text)
            })
            .chain(
                self.random
                    .iter()
                    .map(|r| (r.axis, format!("random, {}", r.dist.describe()))),
            )
            .collect();
        out.sort_by_key(|(a, _)| *a);
        out.into_iter()
            .map(|(a, d)| (a.key().to_string(), d))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::ExperimentError;

    const GRID: &str = "name = 'ids'\nseed = 3\nreplicates = 2\nhorizon_s = 2.0\n[metrics]\nt_skip_s = 1.0\n[axes]\ndelay_s = { values = [0.0, 0.01, 0.02] }\nhold_s = { values = [0.005, 0.01] }\nmass_error = { uniform = [-0.1, 0.1] }\n";

    /// `run_id = (grid_index × replicates + replicate) × n_controllers + controller`, grid
    /// points in mixed radix with the first axis (in `AxisName` order) slowest.
    #[test]
    fn run_ids_decompose_as_documented() {
        let plan = Plan::from_toml(GRID, "ids.toml").unwrap();
        assert_eq!(plan.total_runs(), 3 * 2 * 2 * 2);
        let (delays, holds) = ([0.0, 0.01, 0.02], [0.005, 0.01]);
        for id in 0..plan.total_runs() {
            let s = plan.run_spec(id);
            let controller = (id % 2) as usize;
            assert_eq!(s.run_id, id);
            assert_eq!(s.sample_id, id / 2);
            assert_eq!(s.replicate, s.sample_id % 2);
            assert_eq!(s.grid_index, s.sample_id / 2);
            assert_eq!(
                s.config.controller.name(),
                plan.controllers[controller].name()
            );
            // AxisName order puts hold before delay: hold is the slower grid axis.
            let (h, d) = (s.grid_index / 3, s.grid_index % 3);
            assert_eq!(s.axis_number(AxisName::HoldS), Some(holds[h as usize]));
            assert_eq!(s.axis_number(AxisName::DelayS), Some(delays[d as usize]));
        }
    }

    /// The controllers of a sample share its seed and its random-axis draws (paired
    /// comparisons); samples differ.
    #[test]
    fn controllers_of_a_sample_share_seed_and_draws() {
        let plan = Plan::from_toml(GRID, "ids.toml").unwrap();
        let draw = |id| plan.run_spec(id).axis_number(AxisName::MassError).unwrap();
        for sample in 0..plan.total_runs() / 2 {
            let (a, b) = (plan.run_spec(2 * sample), plan.run_spec(2 * sample + 1));
            assert_eq!(a.seed, b.seed);
            assert_eq!(draw(2 * sample).to_bits(), draw(2 * sample + 1).to_bits());
        }
        assert_ne!(plan.run_spec(0).seed, plan.run_spec(2).seed);
        assert_ne!(draw(0), draw(2));
    }

    /// A sweep too large to number is refused before its values are checked one by one (an
    /// invalid hold here would be reported otherwise), naming `replicates`.
    #[test]
    fn the_size_is_checked_before_the_values() {
        let text = "name = 'big'\nseed = 1\nreplicates = 4611686018427387904\n[axes]\nhold_s = { values = [0.0013] }\n";
        match Plan::from_toml(text, "big.toml").unwrap_err() {
            ExperimentError::Invalid { key, message, .. } => {
                assert_eq!(key, "replicates", "{message}");
                assert!(message.contains("2^53"), "{message}");
            }
            other => panic!("{other}"),
        }
    }
}
