//! The one catalogue of a run row's columns: name (with its unit), how its value is read off a
//! [`RunRecord`] (and so its Arrow type), how figures and tables label it, the name schema-1
//! parts used for it, and the schema version that introduced it. The record writer
//! ([`crate::exec::record`]), the readers' legacy-name mapping ([`crate::store::dataset`]) and
//! the figures' labels all read this table, so adding a metric is one row here plus its
//! accumulator in [`crate::sim`]. The schema test pins the table; change it only on purpose and
//! bump [`SCHEMA_VERSION`].

use crate::experiment::{AxisName, Plan, RunSpec};
use crate::sim::RunMetrics;

/// Version of the output format, recorded in manifests and in every part's metadata. What
/// each version changed, columns and files alike, is the schema history in
/// [`crate::store::layout`]; a column's own version is its catalogue row's `since`.
pub const SCHEMA_VERSION: u32 = 6;
// torque_limit_nm: +inf when unlimited (sorts above every finite limit; no nulls).

/// The outcome of one run with everything needed to write its row.
#[derive(Clone, Debug)]
pub struct RunRecord {
    pub spec: RunSpec,
    pub metrics: RunMetrics,
    /// `failure_reason` as stored: the simulation's, or `invalid_parameters`.
    pub failure_reason: Option<&'static str>,
    /// Offsets of the initial pose (X, Y, θ) from the plan's base.
    pub initial_offset: [f64; 3],
    /// Wall time of the run, s (the only column that differs between identical runs); for a
    /// run simulated in a SIMD batch, the batch's wall time divided by the runs in it.
    pub wall_time_s: f64,
    /// The adaptive round that ran it (0 in a plain sweep).
    pub round: u64,
}

impl RunRecord {
    /// Record a simulated run.
    pub fn new(plan: &Plan, spec: RunSpec, metrics: RunMetrics, wall_time_s: f64) -> Self {
        let b = plan.base.initial_state;
        let x = spec.config.initial_state;
        let failure_reason = if spec.invalid.is_some() {
            Some("invalid_parameters")
        } else {
            metrics.failure_reason.map(|r| r.as_str())
        };
        RunRecord {
            initial_offset: [x[0] - b[0], x[1] - b[1], x[2] - b[2]],
            failure_reason,
            spec,
            metrics,
            wall_time_s,
            round: 0,
        }
    }
}

/// The failure margin g of the run's failure rule ([`crate::sim::failure`]), positive when
/// safe: the failure event is g ≤ 0 (g < 0 exactly when the run failed, but for an error
/// exactly at e_fail). For the default rule, `exceed`, g = e_fail − max_{t ≥ t_skip} e(t).
/// A run that stops on failure records the margin at the step it stopped (its first
/// failure, not how far it would have gone); a non-finite state gives −∞; a run never
/// simulated (invalid parameters) NaN.
pub fn margin(r: &RunRecord) -> f64 {
    if r.spec.invalid.is_some() {
        return f64::NAN;
    }
    r.metrics.margin_m
}

/// A relative axis (mass error, offsets) as the value written in the experiment, so that
/// `mass_error = 0.1` reads back as 0.1 and not as 127.6/116 − 1; else the effective value.
fn axis_or(r: &RunRecord, axis: AxisName, effective: f64) -> f64 {
    r.spec.axis_number(axis).unwrap_or(effective)
}

/// How a column's value is read off a record; the variant fixes its Arrow type.
#[derive(Clone, Copy, Debug)]
pub enum Get {
    U64(fn(&RunRecord) -> u64),
    F64(fn(&RunRecord) -> f64),
    OptF64(fn(&RunRecord) -> Option<f64>),
    OptU64(fn(&RunRecord) -> Option<u64>),
    /// Free text.
    OptStr(fn(&RunRecord) -> Option<String>),
    /// A category (few distinct values): an Arrow dictionary column, `category` in pandas.
    Cat(fn(&RunRecord) -> String),
    OptCat(fn(&RunRecord) -> Option<String>),
    Bool(fn(&RunRecord) -> bool),
}

/// How a column is shown on an axis or in a heading: `delay [ms]` for `delay_s`, its values
/// multiplied by `factor` into `unit`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Label {
    /// The words, e.g. "delay".
    pub text: &'static str,
    /// The unit shown ("" for none; "× …" for a multiple).
    pub unit: &'static str,
    /// Stored value × factor = shown value.
    pub factor: f64,
}

/// One column of the run table.
#[derive(Clone, Copy, Debug)]
pub struct Column {
    /// The name, with its unit as a suffix (`_s`, `_m`, `_nm`, …).
    pub name: &'static str,
    /// Its value for a record.
    pub get: Get,
    /// How figures and tables label it (`None`: by its name).
    pub label: Option<Label>,
    /// Its name in schema-1 parts, where it was renamed.
    pub legacy: Option<&'static str>,
    /// The schema version that introduced it under this name.
    pub since: u32,
}

/// Handles of the columns readers project (tables, figures, `compare`, `sensitivity`, resume's
/// tallies, a search's margins): the catalogue's names as constants that [`RUN_COLUMNS`] itself
/// is written with, so that a column renamed or removed fails to compile where it is read
/// instead of at run time.
pub mod col {
    pub const RUN_ID: &str = "run_id";
    pub const GRID_INDEX: &str = "grid_index";
    pub const REPLICATE: &str = "replicate";
    pub const ROUND: &str = "round";
    pub const SA_MATRIX: &str = "sa_matrix";
    pub const SA_BASE: &str = "sa_base";
    pub const SEED: &str = "seed";
    pub const CONTROLLER: &str = "controller";
    pub const RMS_ERROR_M: &str = "rms_error_m";
    pub const MAX_ERROR_M: &str = "max_error_m";
    pub const MARGIN_M: &str = "margin_m";
    pub const FAILED: &str = "failed";
    pub const FAILED_AT_START: &str = "failed_at_start";
    pub const PEAK_TORQUE_NM: &str = "peak_torque_nm";
    pub const MEAN_ABS_TORQUE_NM: &str = "mean_abs_torque_nm";
    pub const SATURATED_FRACTION: &str = "saturated_fraction";

    /// Every handle (each must name a column of the catalogue; a test checks).
    pub const ALL: &[&str] = &[
        RUN_ID,
        GRID_INDEX,
        REPLICATE,
        ROUND,
        SA_MATRIX,
        SA_BASE,
        SEED,
        CONTROLLER,
        RMS_ERROR_M,
        MAX_ERROR_M,
        MARGIN_M,
        FAILED,
        FAILED_AT_START,
        PEAK_TORQUE_NM,
        MEAN_ABS_TORQUE_NM,
        SATURATED_FRACTION,
    ];
}

/// The run table's fixed columns, in order. The laws' counters (`dfl_guard_hits`, …) are
/// inserted before `simulated_s` (see [`crate::exec::record`]).
pub static RUN_COLUMNS: &[Column] = &[
    Column {
        name: col::RUN_ID,
        get: Get::U64(|r| r.spec.run_id),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "sample_id",
        get: Get::U64(|r| r.spec.sample_id),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::GRID_INDEX,
        get: Get::U64(|r| r.spec.grid_index),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::REPLICATE,
        get: Get::U64(|r| r.spec.replicate),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::ROUND,
        get: Get::U64(|r| r.round),
        label: None,
        legacy: None,
        since: 3,
    },
    Column {
        name: col::SA_MATRIX,
        get: Get::OptCat(|r| r.spec.saltelli.as_ref().map(|s| s.0.clone())),
        label: None,
        legacy: None,
        since: 4,
    },
    Column {
        name: col::SA_BASE,
        get: Get::OptU64(|r| r.spec.saltelli.as_ref().map(|s| s.1)),
        label: None,
        legacy: None,
        since: 4,
    },
    Column {
        name: "ss_level",
        get: Get::OptU64(|r| r.spec.subset.map(|t| t.level)),
        label: None,
        legacy: None,
        since: 5,
    },
    Column {
        name: "ss_chain",
        get: Get::OptU64(|r| r.spec.subset.map(|t| t.chain)),
        label: None,
        legacy: None,
        since: 5,
    },
    Column {
        name: "ss_step",
        get: Get::OptU64(|r| r.spec.subset.map(|t| t.step)),
        label: None,
        legacy: None,
        since: 5,
    },
    Column {
        name: "ss_parent",
        get: Get::OptU64(|r| r.spec.subset.and_then(|t| t.parent_run)),
        label: None,
        legacy: None,
        since: 5,
    },
    Column {
        name: col::SEED,
        get: Get::U64(|r| r.spec.seed),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::CONTROLLER,
        get: Get::Cat(|r| r.spec.config.controller.name().into()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "reference",
        get: Get::Cat(|r| r.spec.config.reference.name().into()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "plant_model",
        get: Get::Cat(|r| format!("{:?}", r.spec.config.plant_model).to_lowercase()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "integrator",
        get: Get::Cat(|r| format!("{:?}", r.spec.config.sampling.integrator).to_lowercase()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "friction_law",
        get: Get::Cat(|r| r.spec.config.plant.friction_law.label()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "noise_scale",
        get: Get::F64(|r| r.spec.noise_scale),
        label: Some(Label {
            text: "noise scale",
            unit: "× paper σ",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "sigma_x_m",
        get: Get::F64(|r| r.spec.config.sampling.noise_sigma[0]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "sigma_y_m",
        get: Get::F64(|r| r.spec.config.sampling.noise_sigma[1]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "sigma_theta_rad",
        get: Get::F64(|r| r.spec.config.sampling.noise_sigma[2]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "sigma_xdot_mps",
        get: Get::F64(|r| r.spec.config.sampling.noise_sigma[3]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "sigma_ydot_mps",
        get: Get::F64(|r| r.spec.config.sampling.noise_sigma[4]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "sigma_thetadot_radps",
        get: Get::F64(|r| r.spec.config.sampling.noise_sigma[5]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "step_s",
        get: Get::F64(|r| r.spec.config.sampling.step_s),
        label: Some(Label {
            text: "integration step",
            unit: "ms",
            factor: 1000.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "hold_s",
        get: Get::F64(|r| r.spec.config.sampling.hold_s),
        label: Some(Label {
            text: "hold",
            unit: "ms",
            factor: 1000.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "delay_s",
        get: Get::F64(|r| r.spec.config.sampling.delay_s),
        label: Some(Label {
            text: "delay",
            unit: "ms",
            factor: 1000.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "horizon_s",
        get: Get::F64(|r| r.spec.config.metrics.horizon_s),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "t_skip_s",
        get: Get::F64(|r| r.spec.config.metrics.t_skip_s),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "e_fail_m",
        get: Get::F64(|r| r.spec.config.metrics.e_fail_m),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "torque_limit_nm",
        get: Get::F64(|r| r.spec.config.plant.torque_limit_nm.unwrap_or(f64::INFINITY)),
        label: Some(Label {
            text: "torque limit",
            unit: "N·m",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "plant_mass_kg",
        get: Get::F64(|r| r.spec.config.plant.mass_kg),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "nominal_mass_kg",
        get: Get::F64(|r| r.spec.config.nominal.mass_kg),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "mass_error",
        get: Get::F64(|r| {
            axis_or(
                r,
                AxisName::MassError,
                r.spec.config.plant.mass_kg / r.spec.config.nominal.mass_kg - 1.0,
            )
        }),
        label: Some(Label {
            text: "mass error",
            unit: "%",
            factor: 100.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "mass_error_kg",
        get: Get::F64(|r| {
            axis_or(
                r,
                AxisName::MassErrorKg,
                r.spec.config.plant.mass_kg - r.spec.config.nominal.mass_kg,
            )
        }),
        label: Some(Label {
            text: "mass error",
            unit: "kg",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "plant_inertia_kgm2",
        get: Get::F64(|r| r.spec.config.plant.inertia_kgm2),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "nominal_inertia_kgm2",
        get: Get::F64(|r| r.spec.config.nominal.inertia_kgm2),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "inertia_error",
        get: Get::F64(|r| {
            axis_or(
                r,
                AxisName::InertiaError,
                r.spec.config.plant.inertia_kgm2 / r.spec.config.nominal.inertia_kgm2 - 1.0,
            )
        }),
        label: Some(Label {
            text: "inertia error",
            unit: "%",
            factor: 100.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "plant_d0_m",
        get: Get::F64(|r| r.spec.config.plant.d0_m),
        label: Some(Label {
            text: "plant d0",
            unit: "m",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "d0_m",
        get: Get::F64(|r| r.spec.config.nominal.d0_m),
        label: Some(Label {
            text: "controller d0",
            unit: "m",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "rolling_friction",
        get: Get::F64(|r| r.spec.config.plant.rolling_friction),
        label: Some(Label {
            text: "rolling friction",
            unit: "",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "lateral_friction",
        get: Get::F64(|r| r.spec.config.plant.lateral_friction),
        label: Some(Label {
            text: "lateral friction",
            unit: "",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "plant_rolling_friction",
        get: Get::F64(|r| r.spec.config.plant.rolling_friction),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "plant_lateral_friction",
        get: Get::F64(|r| r.spec.config.plant.lateral_friction),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "nominal_rolling_friction",
        get: Get::F64(|r| r.spec.config.nominal.rolling_friction),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "nominal_lateral_friction",
        get: Get::F64(|r| r.spec.config.nominal.lateral_friction),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "x0_offset_m",
        get: Get::F64(|r| axis_or(r, AxisName::X0Offset, r.initial_offset[0])),
        label: Some(Label {
            text: "initial X offset",
            unit: "m",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "y0_offset_m",
        get: Get::F64(|r| axis_or(r, AxisName::Y0Offset, r.initial_offset[1])),
        label: Some(Label {
            text: "initial Y offset",
            unit: "m",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "theta0_offset_rad",
        get: Get::F64(|r| axis_or(r, AxisName::Theta0Offset, r.initial_offset[2])),
        label: Some(Label {
            text: "initial heading offset",
            unit: "rad",
            factor: 1.0,
        }),
        legacy: None,
        since: 1,
    },
    Column {
        name: "x0_m",
        get: Get::F64(|r| r.spec.config.initial_state[0]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "y0_m",
        get: Get::F64(|r| r.spec.config.initial_state[1]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "theta0_rad",
        get: Get::F64(|r| r.spec.config.initial_state[2]),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::RMS_ERROR_M,
        get: Get::F64(|r| r.metrics.rms_error),
        label: Some(Label {
            text: "RMS error",
            unit: "m",
            factor: 1.0,
        }),
        legacy: Some("rms_error"),
        since: 2,
    },
    Column {
        name: col::MAX_ERROR_M,
        get: Get::F64(|r| r.metrics.max_error),
        label: Some(Label {
            text: "max error",
            unit: "m",
            factor: 1.0,
        }),
        legacy: Some("max_error"),
        since: 2,
    },
    Column {
        name: "final_error_m",
        get: Get::F64(|r| r.metrics.final_error),
        label: None,
        legacy: Some("final_error"),
        since: 2,
    },
    Column {
        name: col::MARGIN_M,
        get: Get::F64(margin),
        label: Some(Label {
            text: "failure margin",
            unit: "m",
            factor: 1.0,
        }),
        legacy: None,
        since: 4,
    },
    Column {
        name: col::FAILED,
        get: Get::Bool(|r| r.metrics.failed || r.spec.invalid.is_some()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "failure_reason",
        get: Get::OptCat(|r| r.failure_reason.map(String::from)),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "failure_rule",
        get: Get::OptCat(|r| Some(r.spec.config.metrics.failure.name().to_string())),
        label: None,
        legacy: None,
        since: 6,
    },
    Column {
        name: col::FAILED_AT_START,
        get: Get::Bool(|r| r.metrics.failed_at_start),
        label: None,
        legacy: None,
        since: 6,
    },
    Column {
        name: "failure_detail",
        get: Get::OptStr(|r| r.spec.invalid.clone()),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "failure_time_s",
        get: Get::OptF64(|r| r.metrics.failure_time_s),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::PEAK_TORQUE_NM,
        get: Get::F64(|r| r.metrics.peak_torque_nm),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::MEAN_ABS_TORQUE_NM,
        get: Get::F64(|r| r.metrics.mean_abs_torque_nm),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: col::SATURATED_FRACTION,
        get: Get::F64(|r| r.metrics.saturated_fraction),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "icr_outside_fraction",
        get: Get::F64(|r| r.metrics.icr_outside_fraction),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "simulated_s",
        get: Get::F64(|r| r.metrics.simulated_s),
        label: None,
        legacy: None,
        since: 1,
    },
    Column {
        name: "wall_time_s",
        get: Get::F64(|r| r.wall_time_s),
        label: None,
        legacy: None,
        since: 1,
    },
];

/// The column named `name`.
pub fn find(name: &str) -> Option<&'static Column> {
    RUN_COLUMNS.iter().find(|c| c.name == name)
}

/// Columns renamed in schema 2: (name, schema-1 name). Readers of schema-1 parts ask for the
/// name and get the old column under it.
pub fn legacy_names() -> impl Iterator<Item = (&'static str, &'static str)> {
    RUN_COLUMNS
        .iter()
        .filter_map(|c| c.legacy.map(|old| (c.name, old)))
}

/// The schema-1 name of `name`, if it was renamed.
pub fn legacy_name_of(name: &str) -> Option<&'static str> {
    legacy_names().find(|(n, _)| *n == name).map(|(_, old)| old)
}

/// The column an axis's values appear in (every axis has one): its key, or for a gain axis
/// `gains_<law>_<key>` ([`crate::experiment::GainAxis::column`]).
pub fn of_axis(axis: AxisName) -> &'static str {
    match axis {
        AxisName::Gain(g) => g.column(),
        a => a.key(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_handle_names_a_column() {
        for h in col::ALL {
            assert!(find(h).is_some(), "col handle {h} names no column");
        }
    }

    #[test]
    fn every_axis_has_a_column() {
        for a in AxisName::ALL {
            assert!(
                find(of_axis(*a)).is_some(),
                "no column for axis {}",
                a.key()
            );
        }
    }

    #[test]
    fn names_are_unique_and_versions_known() {
        let mut seen = std::collections::BTreeSet::new();
        for c in RUN_COLUMNS {
            assert!(seen.insert(c.name), "{} twice", c.name);
            assert!(
                (1..=SCHEMA_VERSION).contains(&c.since),
                "{}: since {}",
                c.name,
                c.since
            );
            if let Some(old) = c.legacy {
                assert!(
                    find(old).is_none(),
                    "{}'s legacy name {old} is a column too",
                    c.name
                );
            }
        }
        assert_eq!(
            legacy_names().collect::<Vec<_>>(),
            [
                ("rms_error_m", "rms_error"),
                ("max_error_m", "max_error"),
                ("final_error_m", "final_error")
            ]
        );
    }
}
