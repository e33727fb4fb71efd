//! Sobol' indices of a `[sensitivity]` sweep: its rows regrouped into each cell's Saltelli
//! matrices (by `sa_matrix` and `sa_base`), and the estimators of [`super::sobol_indices`]
//! applied per controller and grid point to the RMS error, the max error and the failure
//! indicator.
//!
//! A failed run's error metrics cover what was simulated before it stopped; a base row whose
//! metric is NaN in any of its F + 2 runs (a run that failed before the scoring window) is
//! left out of that metric's indices, and the rows used are reported. The failure indicator
//! (0 or 1) uses every row.

use super::group::Key;
use super::records::Point;
use super::render::{Align, Table};
use super::sobol_indices::SaltelliOutputs;
use crate::columns::col;
use crate::experiment::Plan;
use crate::store::dataset::{self, Cell};
use crate::store::sweep_set::{SweepSet, SweepSetError};
use rayon::prelude::*;
use schemars::JsonSchema;
use serde::Serialize;
use std::collections::BTreeMap;

/// The outputs whose indices are estimated.
pub const METRICS: [&str; 3] = [col::RMS_ERROR_M, col::MAX_ERROR_M, col::FAILED];

/// One factor's indices in one cell.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct FactorIndices {
    pub factor: String,
    /// First-order index S_i (Saltelli 2010).
    #[schemars(with = "Option<f64>")]
    pub first: f64,
    #[schemars(with = "Option<f64>")]
    pub first_lo: f64,
    #[schemars(with = "Option<f64>")]
    pub first_hi: f64,
    /// Total-order index S_Ti (Jansen 1999).
    #[schemars(with = "Option<f64>")]
    pub total: f64,
    #[schemars(with = "Option<f64>")]
    pub total_lo: f64,
    #[schemars(with = "Option<f64>")]
    pub total_hi: f64,
}

/// The indices of one metric for one controller at one grid point.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CellIndices {
    pub controller: String,
    /// The grid point: each grid column's value.
    pub grid: Point,
    pub grid_index: u64,
    pub metric: &'static str,
    /// Base rows used (of `base_samples`).
    pub base_rows: u64,
    /// Mean and variance of the output over A and B.
    #[schemars(with = "Option<f64>")]
    pub mean: f64,
    #[schemars(with = "Option<f64>")]
    pub variance: f64,
    pub factors: Vec<FactorIndices>,
}

/// Options of the estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Bootstrap resamples (0: no intervals; NaN bounds).
    pub resamples: usize,
    /// Confidence of the intervals.
    pub confidence: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            resamples: 1000,
            confidence: 0.95,
        }
    }
}

/// Why the indices cannot be computed.
#[derive(Debug, thiserror::Error)]
pub enum SensitivityError {
    #[error("the experiment has no [sensitivity] section: its rows are not a Saltelli design (add [sensitivity] with base_samples = N and run it, or pass --given-data for first-order indices of its random axes from the rows as they are)")]
    NotADesign,
    #[error("given-data indices need random axes (e.g. mass_error = {{ uniform = [-0.2, 0.2] }}); this experiment has none")]
    NoRandomAxes,
    #[error("given-data indices need rows drawn from the random axes' distributions; a [{0}] sweep chooses its rows as it searches")]
    NotDrawn(&'static str),
    #[error("this is a [sensitivity] sweep: its rows are a Saltelli design, so run without --given-data for first- and total-order indices")]
    IsADesign,
    #[error(transparent)]
    Set(#[from] SweepSetError),
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
}

/// Per (controller, grid index): each matrix's outputs per base row, one slot per metric.
type Cells = BTreeMap<(String, u64), Vec<Vec<[f64; 3]>>>;

/// Every cell's rows, read from the verified parts of `set`.
fn read_cells(set: &SweepSet, plan: &Plan) -> Result<Cells, SensitivityError> {
    let s = plan
        .layout
        .sensitivity()
        .ok_or(SensitivityError::NotADesign)?;
    let names: Vec<String> = (0..s.matrices()).map(|m| s.matrix_name(m)).collect();
    let n = s.base_samples as usize;
    let mut cells: Cells = BTreeMap::new();
    let cols = [
        col::CONTROLLER,
        col::GRID_INDEX,
        col::SA_MATRIX,
        col::SA_BASE,
        METRICS[0],
        METRICS[1],
        METRICS[2],
    ];
    for f in set.part_files()? {
        dataset::for_each_batch(&f, Some(&cols), |b| {
            let col = |c: &str| b.column_by_name(c).expect("projected").clone();
            let arrays: Vec<_> = cols.iter().map(|c| col(c)).collect();
            for r in 0..b.num_rows() {
                let get = |i: usize| dataset::cell(arrays[i].as_ref(), r);
                let (Cell::Str(c), Cell::U64(g), Cell::Str(m), Cell::U64(j)) =
                    (get(0), get(1), get(2), get(3))
                else {
                    continue;
                };
                let Some(mi) = names.iter().position(|x| *x == m) else {
                    continue;
                };
                let num = |i: usize| match get(i) {
                    Cell::F64(v) => v,
                    Cell::Bool(v) => v as u8 as f64,
                    _ => f64::NAN,
                };
                let e = cells
                    .entry((c, g))
                    .or_insert_with(|| vec![vec![[f64::NAN; 3]; n]; names.len()]);
                if let Some(slot) = e[mi].get_mut(j as usize) {
                    *slot = [num(4), num(5), num(6)];
                }
            }
            Ok(())
        })?;
    }
    Ok(cells)
}

/// The indices of every cell and metric of a `[sensitivity]` sweep.
pub fn sensitivity(
    set: &SweepSet,
    plan: &Plan,
    opts: Options,
) -> Result<Vec<CellIndices>, SensitivityError> {
    let s = plan
        .layout
        .sensitivity()
        .ok_or(SensitivityError::NotADesign)?;
    let cells = read_cells(set, plan)?;
    let columns = factor_columns(plan);
    let mut out = vec![];
    for ((controller, g), m) in &cells {
        let grid = grid_labels(plan, *g);
        for (k, metric) in METRICS.iter().enumerate() {
            let rows: Vec<usize> = (0..s.base_samples as usize)
                .filter(|&j| m.iter().all(|mat| mat[j][k].is_finite()))
                .collect();
            let pick = |mat: &Vec<[f64; 3]>| rows.iter().map(|&j| mat[j][k]).collect::<Vec<_>>();
            let o = SaltelliOutputs {
                f_a: pick(&m[0]),
                f_b: pick(&m[1]),
                f_ab: m[2..].iter().map(pick).collect(),
            };
            out.push(cell_indices(
                &columns,
                controller,
                *g,
                grid.clone(),
                metric,
                &o,
                opts,
                plan.seed,
            ));
        }
    }
    sort_cells(plan, &mut out, |c| (c.controller.as_str(), c.grid_index));
    Ok(out)
}

/// The Saltelli factors of `plan` named as the rows name them: each random axis by its
/// column (`gains_dfl_kp_0`, where the design and `sa_matrix` say `gains.dfl.kp.0`), then
/// `noise`.
pub fn factor_columns(plan: &Plan) -> Vec<String> {
    let Some(s) = plan.layout.sensitivity() else {
        return vec![];
    };
    s.factors
        .iter()
        .enumerate()
        .map(|(i, f)| match plan.random.get(i) {
            Some(r) if i < s.axes => crate::columns::of_axis(r.axis).to_string(),
            _ => f.clone(),
        })
        .collect()
}

/// Grid point `g`'s axis values, by column.
fn grid_labels(plan: &Plan, g: u64) -> Point {
    let spec = plan.run_spec(g * plan.replicates * plan.controllers.len() as u64);
    plan.grid
        .iter()
        .filter_map(|ax| {
            spec.axis_values
                .iter()
                .find(|(a, _)| *a == ax.axis)
                .map(|(a, v)| {
                    let v = v.to_string();
                    (crate::columns::of_axis(*a).to_string(), Key::from_label(&v))
                })
        })
        .collect::<Vec<_>>()
        .into()
}

/// The plan's controller order, then grid points (the metrics stay in METRICS order).
fn sort_cells<T>(plan: &Plan, cells: &mut [T], key: impl Fn(&T) -> (&str, u64)) {
    cells.sort_by_key(|c| {
        let (law, g) = key(c);
        (plan.controllers.iter().position(|k| k.name() == law), g)
    });
}

/// One metric's given-data first-order indices (see [`super::binned_indices`]) for one
/// controller at one grid point.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct GivenDataCell {
    pub controller: String,
    /// The grid point: each grid column's value.
    pub grid: Point,
    pub grid_index: u64,
    pub metric: &'static str,
    /// Rows used (those whose metric is finite).
    pub rows: u64,
    /// Equal-frequency bins (SALib's rule for this many rows).
    pub bins: usize,
    /// What an input without effect reads on average, (bins − 1)/(rows − 1).
    #[schemars(with = "Option<f64>")]
    pub null_level: f64,
    /// Per random axis: (factor, Ŝ, interval low, interval high).
    pub factors: Vec<GivenDataFactor>,
}

/// One random axis's given-data first-order index.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct GivenDataFactor {
    pub factor: String,
    #[schemars(with = "Option<f64>")]
    pub first: f64,
    #[schemars(with = "Option<f64>")]
    pub first_lo: f64,
    #[schemars(with = "Option<f64>")]
    pub first_hi: f64,
}

/// First-order indices of every random axis, from a sweep's rows as they are (no design):
/// per controller, grid point and metric, with bootstrap intervals over the rows.
pub fn given_data(
    set: &SweepSet,
    plan: &Plan,
    opts: Options,
) -> Result<Vec<GivenDataCell>, SensitivityError> {
    use super::binned_indices::{null_level, salib_bins, with_interval};
    match &plan.layout {
        crate::experiment::Layout::Sensitivity(_) => return Err(SensitivityError::IsADesign),
        l if l.is_search() => return Err(SensitivityError::NotDrawn(l.section())),
        _ => {}
    }
    if plan.random.is_empty() {
        return Err(SensitivityError::NoRandomAxes);
    }
    let factors: Vec<&str> = plan
        .random
        .iter()
        .map(|r| crate::columns::of_axis(r.axis))
        .collect();
    let rows = read_rows(set, &factors)?;
    // Every (cell, metric) on its own (its bootstrap seeded by its name), on all cores.
    let jobs: Vec<_> = rows
        .iter()
        .flat_map(|(cell, data)| (0..METRICS.len()).map(move |k| (cell, data, k)))
        .collect();
    let mut out: Vec<GivenDataCell> = jobs
        .par_iter()
        .map(|&((controller, g), (xs, ys), k)| {
            let metric = METRICS[k];
            let keep: Vec<usize> = (0..ys.len()).filter(|&r| ys[r][k].is_finite()).collect();
            let y: Vec<f64> = keep.iter().map(|&r| ys[r][k]).collect();
            let bins = salib_bins(y.len());
            let factors = factors
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let x: Vec<f64> = keep.iter().map(|&r| xs[r][i]).collect();
                    let seed = crate::seeds::splitmix64(
                        plan.seed
                            ^ crate::seeds::splitmix64(*g)
                            ^ crate::experiment::fnv1a64(
                                format!("{controller}/{metric}/{f}").as_bytes(),
                            ),
                    );
                    let (first, first_lo, first_hi) =
                        with_interval(&x, &y, bins, opts.resamples, opts.confidence, seed);
                    GivenDataFactor {
                        factor: f.to_string(),
                        first,
                        first_lo,
                        first_hi,
                    }
                })
                .collect();
            GivenDataCell {
                controller: controller.clone(),
                grid: grid_labels(plan, *g),
                grid_index: *g,
                metric,
                rows: y.len() as u64,
                bins,
                null_level: null_level(y.len(), bins),
                factors,
            }
        })
        .collect();
    sort_cells(plan, &mut out, |c| (c.controller.as_str(), c.grid_index));
    Ok(out)
}

/// Per (controller, grid index): each row's factor values and metrics, in run-id order (so
/// that the bootstrap draws the same resamples however the sweep was split).
type Rows = BTreeMap<(String, u64), (Vec<Vec<f64>>, Vec<[f64; 3]>)>;

/// The factor columns and metrics of every verified row of `set`.
fn read_rows(set: &SweepSet, factors: &[&str]) -> Result<Rows, SensitivityError> {
    let mut cols = vec![col::CONTROLLER, col::GRID_INDEX, col::RUN_ID];
    cols.extend(METRICS);
    cols.extend(factors);
    /// (run id, factor values, metrics) of one row.
    type Row = (u64, Vec<f64>, [f64; 3]);
    let mut by_id: BTreeMap<(String, u64), Vec<Row>> = BTreeMap::new();
    for f in set.part_files()? {
        dataset::for_each_batch(&f, Some(&cols), |b| {
            let arrays: Vec<_> = cols
                .iter()
                .map(|c| b.column_by_name(c).expect("projected").clone())
                .collect();
            for r in 0..b.num_rows() {
                let get = |i: usize| dataset::cell(arrays[i].as_ref(), r);
                let (Cell::Str(c), Cell::U64(g), Cell::U64(id)) = (get(0), get(1), get(2)) else {
                    continue;
                };
                let num = |i: usize| match get(i) {
                    Cell::F64(v) => v,
                    Cell::Bool(v) => v as u8 as f64,
                    _ => f64::NAN,
                };
                by_id.entry((c, g)).or_default().push((
                    id,
                    (6..cols.len()).map(num).collect(),
                    [num(3), num(4), num(5)],
                ));
            }
            Ok(())
        })?;
    }
    Ok(by_id
        .into_iter()
        .map(|(k, mut v)| {
            v.sort_by_key(|r| r.0);
            (k, v.into_iter().map(|(_, x, y)| (x, y)).unzip())
        })
        .collect())
}

/// The given-data indices as one table: a row per cell, metric and factor.
pub fn given_data_table(cells: &[GivenDataCell], confidence: f64) -> Table {
    let grid_cols: Vec<String> = cells
        .first()
        .map(|c| c.grid.0.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let mut headers: Vec<String> = vec!["controller".into()];
    headers.extend(grid_cols.iter().cloned());
    let ci = format!("S1 {}% CI", crate::text::level_percent(confidence));
    headers.extend(["metric", "factor", "S1", &ci, "null level", "rows", "bins"].map(String::from));
    let mut align = vec![Align::Left];
    align.extend(grid_cols.iter().map(|_| Align::Right));
    align.extend([Align::Left, Align::Left]);
    align.extend(std::iter::repeat_n(Align::Right, 5));
    let h: Vec<&str> = headers.iter().map(|s| s.as_str()).collect();
    let mut t = Table::new(&h, &align);
    for c in cells {
        for x in &c.factors {
            let mut row = vec![c.controller.clone()];
            row.extend(c.grid.0.iter().map(|(_, v)| v.to_string()));
            row.extend([
                c.metric.to_string(),
                x.factor.clone(),
                if x.first.is_nan() && x.first_lo.is_nan() {
                    NO_VARIANCE.into()
                } else {
                    three(x.first)
                },
                format!("[{}, {}]", three(x.first_lo), three(x.first_hi)),
                three(c.null_level),
                c.rows.to_string(),
                c.bins.to_string(),
            ]);
            t.push(row);
        }
    }
    t
}

/// What the tables print for the indices of an output with no variance.
const NO_VARIANCE: &str = "undefined (no variance)";

/// A number to three decimals, `-` where there is none.
fn three(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        "-".into()
    }
}

/// The indices and intervals of one cell's outputs.
#[allow(clippy::too_many_arguments)]
fn cell_indices(
    factors: &[String],
    controller: &str,
    grid_index: u64,
    grid: Point,
    metric: &'static str,
    o: &SaltelliOutputs,
    opts: Options,
    master_seed: u64,
) -> CellIndices {
    let n = o.n();
    let all: Vec<f64> = o.f_a.iter().chain(&o.f_b).copied().collect();
    let mean = all.iter().sum::<f64>() / all.len().max(1) as f64;
    let variance = all.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / all.len().max(1) as f64;
    let (ix, ci) = if n >= 2 {
        let seed = crate::seeds::splitmix64(
            master_seed
                ^ crate::seeds::splitmix64(grid_index)
                ^ crate::experiment::fnv1a64(format!("{controller}/{metric}").as_bytes()),
        );
        let ix = o.indices();
        let ci = (opts.resamples > 0).then(|| o.bootstrap(opts.resamples, opts.confidence, seed));
        (Some(ix), ci)
    } else {
        (None, None)
    };
    let nan = f64::NAN;
    let factors = factors
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let (first, total) = ix
                .as_ref()
                .map_or((nan, nan), |ix| (ix.first[i], ix.total[i]));
            let ((first_lo, first_hi), (total_lo, total_hi)) = ci
                .as_ref()
                .map_or(((nan, nan), (nan, nan)), |c| (c.first[i], c.total[i]));
            FactorIndices {
                factor: f.clone(),
                first,
                first_lo,
                first_hi,
                total,
                total_lo,
                total_hi,
            }
        })
        .collect();
    CellIndices {
        controller: controller.to_string(),
        grid,
        grid_index,
        metric,
        base_rows: n as u64,
        mean,
        variance,
        factors,
    }
}

/// The indices as one table: a row per cell, metric and factor.
pub fn table(cells: &[CellIndices], confidence: f64) -> Table {
    let grid_cols: Vec<String> = cells
        .first()
        .map(|c| c.grid.0.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let pct = format!("{}%", crate::text::level_percent(confidence));
    let mut headers: Vec<String> = vec!["controller".into()];
    headers.extend(grid_cols.iter().cloned());
    for h in [
        "metric",
        "factor",
        "S1",
        &format!("S1 {pct} CI"),
        "ST",
        &format!("ST {pct} CI"),
        "base rows",
    ] {
        headers.push(h.to_string());
    }
    let mut align = vec![Align::Left];
    align.extend(grid_cols.iter().map(|_| Align::Right));
    align.extend([Align::Left, Align::Left]);
    align.extend(std::iter::repeat_n(Align::Right, 5));
    let h: Vec<&str> = headers.iter().map(|s| s.as_str()).collect();
    let mut t = Table::new(&h, &align);
    let f = three;
    for c in cells {
        let undefined = !(c.variance > 0.0);
        for x in &c.factors {
            let mut row = vec![c.controller.clone()];
            row.extend(c.grid.0.iter().map(|(_, v)| v.to_string()));
            let (s1, s1_ci, st, st_ci) = if undefined {
                (
                    NO_VARIANCE.into(),
                    "-".into(),
                    NO_VARIANCE.into(),
                    "-".into(),
                )
            } else {
                (
                    f(x.first),
                    format!("[{}, {}]", f(x.first_lo), f(x.first_hi)),
                    f(x.total),
                    format!("[{}, {}]", f(x.total_lo), f(x.total_hi)),
                )
            };
            row.extend([
                c.metric.to_string(),
                x.factor.clone(),
                s1,
                s1_ci,
                st,
                st_ci,
                c.base_rows.to_string(),
            ]);
            t.push(row);
        }
    }
    t
}
