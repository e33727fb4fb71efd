//! One row per run: the record, and the one table that defines its Parquet columns (name, type,
//! how to read it off a record). The schema test pins it; change it only on purpose and bump
//! [`SCHEMA_VERSION`].

use crate::experiment::{AxisName, Plan, RunSpec};
use crate::sim::RunMetrics;
use arrow_array::builder::{
    BooleanBuilder, Float64Builder, StringBuilder, StringDictionaryBuilder, UInt64Builder,
};
use arrow_array::types::Int32Type;
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{ArrowError, DataType, Field, Schema, SchemaRef};
use std::sync::Arc;

/// Version of the output format, recorded in manifests and in every part's metadata.
///
/// - 1: the columns below, manifests.
/// - 2: run parts in `DIR/runs/`, traces in `DIR/traces/` (so every reader opens `DIR/runs` as
///   a directory of run rows); the error metrics carry their unit (`rms_error_m`,
///   `max_error_m`, `final_error_m`); categorical strings (`controller`, `reference`,
///   `plant_model`, `integrator`, `friction_law`, `failure_reason`) are dictionary columns;
///   every part carries its identity and provenance in its key-value metadata (`skidlab.*`:
///   experiment hash, name and TOML text, master seed, shard, chunk, run-id range, rows,
///   skidlab version and revision, schema version) and declares `run_id` as its sort order;
///   each shard keeps a ledger of its parts' SHA-256 (`_checksums-sKKKKofNNNN.jsonl`).
///   `check` and `summarize` read both versions ([`LEGACY_COLUMNS`] maps the renamed ones).
/// - 3: a `round` column (the round of an adaptive sweep that ran the row; 0 in a plain
///   sweep); an adaptive sweep's shards are named per round (`_manifest-rRRRR-sKKKKofNNNN.json`,
///   `part-rRRRR-sKKKKofNNNN-cCCCCCC.parquet`), their manifests carry the round's plan and
///   their parts `skidlab.round`; `_adaptive.json` records the settings and every round.
///   Readers take schema 2 parts as round 0.
pub const SCHEMA_VERSION: u32 = 3;
// torque_limit_nm: +inf when unlimited (sorts above every finite limit; no nulls).

/// Columns renamed in schema 2: (new name, schema-1 name). Readers of schema-1 parts ask for
/// the new name and get the old column under it.
pub const LEGACY_COLUMNS: &[(&str, &str)] = &[
    ("rms_error_m", "rms_error"),
    ("max_error_m", "max_error"),
    ("final_error_m", "final_error"),
];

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

/// A relative axis (mass error, offsets) as the value written in the experiment, so that
/// `mass_error = 0.1` reads back as 0.1 and not as 127.6/116 − 1; else the effective value.
fn axis_or(r: &RunRecord, axis: AxisName, effective: f64) -> f64 {
    r.spec.axis_number(axis).unwrap_or(effective)
}

enum Get {
    U64(fn(&RunRecord) -> u64),
    F64(fn(&RunRecord) -> f64),
    OptF64(fn(&RunRecord) -> Option<f64>),
    /// Free text.
    OptStr(fn(&RunRecord) -> Option<String>),
    /// A category (few distinct values): an Arrow dictionary column, `category` in pandas.
    Cat(fn(&RunRecord) -> String),
    OptCat(fn(&RunRecord) -> Option<String>),
    Bool(fn(&RunRecord) -> bool),
    /// Counter `index` of law `law` (0 in rows of other laws).
    Counter {
        law: &'static str,
        index: usize,
    },
}

/// A law's per-run counter column: `(column name, law, counter index)`, as
/// [`Plan::counter_columns`] lists them.
pub type CounterColumn = (String, &'static str, usize);

/// The Arrow type of category columns: dictionary-encoded strings with 32-bit keys (what
/// pandas, polars and DuckDB read as categorical).
pub fn category_type() -> DataType {
    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
}

/// (column name, getter). Units are in the names; metric names follow MODEL.md §8 (errors in m).
/// The laws' counters (`dfl_guard_hits`, …) come before `simulated_s` and `wall_time_s`.
fn columns(counters: &[CounterColumn]) -> Vec<(String, Get)> {
    let mut cols: Vec<(String, Get)> = fixed_columns()
        .into_iter()
        .map(|(n, g)| (n.to_string(), g))
        .collect();
    let at = cols
        .iter()
        .position(|(n, _)| n == "simulated_s")
        .expect("simulated_s is a column");
    let tail = cols.split_off(at);
    cols.extend(
        counters
            .iter()
            .map(|(name, law, index)| (name.clone(), Get::Counter { law, index: *index })),
    );
    cols.extend(tail);
    cols
}

fn fixed_columns() -> Vec<(&'static str, Get)> {
    use Get::*;
    vec![
        ("run_id", U64(|r| r.spec.run_id)),
        ("sample_id", U64(|r| r.spec.sample_id)),
        ("grid_index", U64(|r| r.spec.grid_index)),
        ("replicate", U64(|r| r.spec.replicate)),
        ("round", U64(|r| r.round)),
        ("seed", U64(|r| r.spec.seed)),
        (
            "controller",
            Cat(|r| r.spec.config.controller.name().into()),
        ),
        ("reference", Cat(|r| r.spec.config.reference.name().into())),
        (
            "plant_model",
            Cat(|r| format!("{:?}", r.spec.config.plant_model).to_lowercase()),
        ),
        (
            "integrator",
            Cat(|r| format!("{:?}", r.spec.config.sampling.integrator).to_lowercase()),
        ),
        (
            "friction_law",
            Cat(|r| r.spec.config.plant.friction_law.label()),
        ),
        ("noise_scale", F64(|r| r.spec.noise_scale)),
        ("sigma_x_m", F64(|r| r.spec.config.sampling.noise_sigma[0])),
        ("sigma_y_m", F64(|r| r.spec.config.sampling.noise_sigma[1])),
        (
            "sigma_theta_rad",
            F64(|r| r.spec.config.sampling.noise_sigma[2]),
        ),
        (
            "sigma_xdot_mps",
            F64(|r| r.spec.config.sampling.noise_sigma[3]),
        ),
        (
            "sigma_ydot_mps",
            F64(|r| r.spec.config.sampling.noise_sigma[4]),
        ),
        (
            "sigma_thetadot_radps",
            F64(|r| r.spec.config.sampling.noise_sigma[5]),
        ),
        ("step_s", F64(|r| r.spec.config.sampling.step_s)),
        ("hold_s", F64(|r| r.spec.config.sampling.hold_s)),
        ("delay_s", F64(|r| r.spec.config.sampling.delay_s)),
        ("horizon_s", F64(|r| r.spec.config.metrics.horizon_s)),
        ("t_skip_s", F64(|r| r.spec.config.metrics.t_skip_s)),
        ("e_fail_m", F64(|r| r.spec.config.metrics.e_fail_m)),
        (
            "torque_limit_nm",
            F64(|r| r.spec.config.plant.torque_limit_nm.unwrap_or(f64::INFINITY)),
        ),
        ("plant_mass_kg", F64(|r| r.spec.config.plant.mass_kg)),
        ("nominal_mass_kg", F64(|r| r.spec.config.nominal.mass_kg)),
        (
            "mass_error",
            F64(|r| {
                axis_or(
                    r,
                    AxisName::MassError,
                    r.spec.config.plant.mass_kg / r.spec.config.nominal.mass_kg - 1.0,
                )
            }),
        ),
        (
            "mass_error_kg",
            F64(|r| {
                axis_or(
                    r,
                    AxisName::MassErrorKg,
                    r.spec.config.plant.mass_kg - r.spec.config.nominal.mass_kg,
                )
            }),
        ),
        (
            "plant_inertia_kgm2",
            F64(|r| r.spec.config.plant.inertia_kgm2),
        ),
        (
            "nominal_inertia_kgm2",
            F64(|r| r.spec.config.nominal.inertia_kgm2),
        ),
        (
            "inertia_error",
            F64(|r| {
                axis_or(
                    r,
                    AxisName::InertiaError,
                    r.spec.config.plant.inertia_kgm2 / r.spec.config.nominal.inertia_kgm2 - 1.0,
                )
            }),
        ),
        ("plant_d0_m", F64(|r| r.spec.config.plant.d0_m)),
        ("d0_m", F64(|r| r.spec.config.nominal.d0_m)),
        (
            "rolling_friction",
            F64(|r| r.spec.config.plant.rolling_friction),
        ),
        (
            "lateral_friction",
            F64(|r| r.spec.config.plant.lateral_friction),
        ),
        (
            "plant_rolling_friction",
            F64(|r| r.spec.config.plant.rolling_friction),
        ),
        (
            "plant_lateral_friction",
            F64(|r| r.spec.config.plant.lateral_friction),
        ),
        (
            "nominal_rolling_friction",
            F64(|r| r.spec.config.nominal.rolling_friction),
        ),
        (
            "nominal_lateral_friction",
            F64(|r| r.spec.config.nominal.lateral_friction),
        ),
        (
            "x0_offset_m",
            F64(|r| axis_or(r, AxisName::X0Offset, r.initial_offset[0])),
        ),
        (
            "y0_offset_m",
            F64(|r| axis_or(r, AxisName::Y0Offset, r.initial_offset[1])),
        ),
        (
            "theta0_offset_rad",
            F64(|r| axis_or(r, AxisName::Theta0Offset, r.initial_offset[2])),
        ),
        ("x0_m", F64(|r| r.spec.config.initial_state[0])),
        ("y0_m", F64(|r| r.spec.config.initial_state[1])),
        ("theta0_rad", F64(|r| r.spec.config.initial_state[2])),
        ("rms_error_m", F64(|r| r.metrics.rms_error)),
        ("max_error_m", F64(|r| r.metrics.max_error)),
        ("final_error_m", F64(|r| r.metrics.final_error)),
        (
            "failed",
            Bool(|r| r.metrics.failed || r.spec.invalid.is_some()),
        ),
        (
            "failure_reason",
            OptCat(|r| r.failure_reason.map(String::from)),
        ),
        ("failure_detail", OptStr(|r| r.spec.invalid.clone())),
        ("failure_time_s", OptF64(|r| r.metrics.failure_time_s)),
        ("peak_torque_nm", F64(|r| r.metrics.peak_torque_nm)),
        ("mean_abs_torque_nm", F64(|r| r.metrics.mean_abs_torque_nm)),
        ("saturated_fraction", F64(|r| r.metrics.saturated_fraction)),
        (
            "icr_outside_fraction",
            F64(|r| r.metrics.icr_outside_fraction),
        ),
        ("simulated_s", F64(|r| r.metrics.simulated_s)),
        ("wall_time_s", F64(|r| r.wall_time_s)),
    ]
}

/// The Arrow schema of the run table of `plan`.
pub fn schema_of(plan: &Plan) -> SchemaRef {
    schema(&plan.counter_columns())
}

/// The Arrow schema of the run table, with the given laws' counter columns.
pub fn schema(counters: &[CounterColumn]) -> SchemaRef {
    let fields: Vec<Field> = columns(counters)
        .into_iter()
        .map(|(name, g)| match g {
            Get::Counter { .. } => Field::new(name, DataType::UInt64, false),
            Get::U64(_) => Field::new(name, DataType::UInt64, false),
            Get::F64(_) => Field::new(name, DataType::Float64, false),
            Get::OptF64(_) => Field::new(name, DataType::Float64, true),
            Get::OptStr(_) => Field::new(name, DataType::Utf8, true),
            Get::Cat(_) => Field::new(name, category_type(), false),
            Get::OptCat(_) => Field::new(name, category_type(), true),
            Get::Bool(_) => Field::new(name, DataType::Boolean, false),
        })
        .collect();
    Arc::new(Schema::new(fields))
}

/// The column an axis's values appear in (every axis has one).
pub fn column_of_axis(axis: AxisName) -> &'static str {
    axis.key()
}

/// Records as one Arrow batch, with the given laws' counter columns.
pub fn to_batch(
    counters: &[CounterColumn],
    records: &[RunRecord],
) -> Result<RecordBatch, ArrowError> {
    let n = records.len();
    let arrays: Vec<ArrayRef> = columns(counters)
        .into_iter()
        .map(|(_, g)| -> ArrayRef {
            match g {
                Get::Counter { law, index } => {
                    let mut b = UInt64Builder::with_capacity(n);
                    records.iter().for_each(|r| {
                        let own = r.spec.config.controller.name() == law;
                        b.append_value(if own { r.metrics.counters[index] } else { 0 })
                    });
                    Arc::new(b.finish())
                }
                Get::U64(f) => {
                    let mut b = UInt64Builder::with_capacity(n);
                    records.iter().for_each(|r| b.append_value(f(r)));
                    Arc::new(b.finish())
                }
                Get::F64(f) => {
                    let mut b = Float64Builder::with_capacity(n);
                    records.iter().for_each(|r| b.append_value(f(r)));
                    Arc::new(b.finish())
                }
                Get::OptF64(f) => {
                    let mut b = Float64Builder::with_capacity(n);
                    records.iter().for_each(|r| b.append_option(f(r)));
                    Arc::new(b.finish())
                }
                Get::Cat(f) => {
                    let mut b = StringDictionaryBuilder::<Int32Type>::new();
                    records.iter().for_each(|r| {
                        b.append_value(f(r));
                    });
                    Arc::new(b.finish())
                }
                Get::OptCat(f) => {
                    let mut b = StringDictionaryBuilder::<Int32Type>::new();
                    records.iter().for_each(|r| b.append_option(f(r)));
                    Arc::new(b.finish())
                }
                Get::OptStr(f) => {
                    let mut b = StringBuilder::new();
                    records.iter().for_each(|r| b.append_option(f(r)));
                    Arc::new(b.finish())
                }
                Get::Bool(f) => {
                    let mut b = BooleanBuilder::with_capacity(n);
                    records.iter().for_each(|r| b.append_value(f(r)));
                    Arc::new(b.finish())
                }
            }
        })
        .collect();
    RecordBatch::try_new(schema(counters), arrays)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_axis_has_a_column() {
        let s = schema(&[]);
        for a in AxisName::ALL {
            assert!(
                s.field_with_name(column_of_axis(*a)).is_ok(),
                "no column for axis {}",
                a.key()
            );
        }
    }
}
