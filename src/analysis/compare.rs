//! Two sweeps side by side: per cell (the `by` columns' values), each sweep's failure rate and
//! mean RMS error and their difference B − A. Where every run of a cell in one sweep has a
//! partner in the other with the same cell, replicate and seed (two gain sets, two plant
//! models or two skidlab versions of one experiment), the runs are paired: Newcombe's hybrid
//! score interval for paired data (method 10; it keeps its width when no pair is discordant,
//! where McNemar's conditional interval collapsed to [0, 0]) for the failure-rate difference,
//! a t interval of the paired RMS
//! differences (over pairs where neither run failed). Otherwise they are independent:
//! Newcombe's hybrid score interval, and Welch's t interval for the RMS means.

use super::group::Key;
use super::records::Point;
use crate::columns::col;
use crate::stats::two_sample::{newcombe_difference, newcombe_paired_difference};
use crate::stats::{mean_interval_at, t_quantile, z_of};
use crate::store::dataset::{self, Cell};
use crate::store::sweep_set::{SweepSet, SweepSetError};
use schemars::JsonSchema;
use serde::Serialize;
use std::collections::BTreeMap;

/// One cell of the comparison.
///
/// Every fraction is in [0, 1]; an interval a cell's runs cannot give (fewer than two
/// surviving runs) is null in JSON.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CompareRow {
    /// The cell: each `by` column's value.
    pub cell: Point,
    /// "paired" (Newcombe's paired score interval, paired t) or "independent" (Newcombe, Welch).
    pub method: &'static str,
    pub runs_a: u64,
    pub runs_b: u64,
    /// Runs with a partner (same cell, replicate and seed) in the other sweep.
    pub pairs: u64,
    /// A's failure rate in the cell (null when A has no run there).
    #[schemars(with = "Option<f64>")]
    pub failure_rate_a: f64,
    /// B's failure rate in the cell (null when B has no run there).
    #[schemars(with = "Option<f64>")]
    pub failure_rate_b: f64,
    /// p_B − p_A and its 95 % interval.
    #[schemars(with = "Option<f64>")]
    pub failure_rate_diff: f64,
    #[schemars(with = "Option<f64>")]
    pub failure_rate_diff_lo: f64,
    #[schemars(with = "Option<f64>")]
    pub failure_rate_diff_hi: f64,
    /// Paired: pairs where only A's run failed, and only B's.
    pub failed_a_only: u64,
    pub failed_b_only: u64,
    /// Mean RMS error of the runs that did not fail.
    #[schemars(with = "Option<f64>")]
    pub rms_mean_a_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_mean_b_m: f64,
    /// Mean of B − A (paired: over pairs where neither failed) and its 95 % interval.
    #[schemars(with = "Option<f64>")]
    pub rms_diff_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_diff_lo_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_diff_hi_m: f64,
}

/// A run as the comparison needs it.
#[derive(Clone, Copy, Debug)]
struct Run {
    failed: bool,
    rms: f64,
}

/// A run's identity across two sweeps: its cell's values, its replicate and its seed. Cells
/// order as `summarize`'s groups do (numbers numerically).
type RunKey = (Vec<Key>, u64, u64);

/// One cell's runs in A, in B, and the pairs (A's run, B's run with the same key).
type CellRuns = (Vec<Run>, Vec<Run>, Vec<(Run, Run)>);

/// (cell values, replicate, seed) → run, for every verified part of `set`.
fn runs(set: &SweepSet, by: &[String]) -> Result<BTreeMap<RunKey, Run>, SweepSetError> {
    let mut cols: Vec<&str> = by.iter().map(|s| s.as_str()).collect();
    cols.extend([col::REPLICATE, col::SEED, col::FAILED, col::RMS_ERROR_M]);
    let mut out = BTreeMap::new();
    for f in set.part_files()? {
        dataset::for_each_batch(&f, Some(&cols), |b| {
            let arrays: Vec<_> = cols
                .iter()
                .map(|c| b.column_by_name(c).expect("projected").clone())
                .collect();
            let nb = by.len();
            for r in 0..b.num_rows() {
                let get = |i: usize| dataset::cell(arrays[i].as_ref(), r);
                let key: Vec<Key> = (0..nb).map(|i| Key::from_cell(get(i))).collect();
                let (Cell::U64(rep), Cell::U64(seed), Cell::Bool(failed)) =
                    (get(nb), get(nb + 1), get(nb + 2))
                else {
                    continue;
                };
                let rms = match get(nb + 3) {
                    Cell::F64(v) => v,
                    _ => f64::NAN,
                };
                out.insert((key, rep, seed), Run { failed, rms });
            }
            Ok(())
        })?;
    }
    Ok(out)
}

/// Compare sweep `b` with sweep `a`, cell by cell over the `by` columns (both must have them).
/// Intervals at level `confidence` (0.95: the 95 % ones).
pub fn compare(
    a: &SweepSet,
    b: &SweepSet,
    by: &[String],
    confidence: f64,
) -> Result<Vec<CompareRow>, SweepSetError> {
    let (ra, rb) = (runs(a, by)?, runs(b, by)?);
    let mut cells: BTreeMap<Vec<Key>, CellRuns> = BTreeMap::new();
    for (k, r) in &ra {
        let e = cells.entry(k.0.clone()).or_default();
        e.0.push(*r);
        if let Some(other) = rb.get(k) {
            e.2.push((*r, *other));
        }
    }
    for (k, r) in &rb {
        cells.entry(k.0.clone()).or_default().1.push(*r);
    }
    Ok(cells
        .into_iter()
        .map(|(key, (xa, xb, pairs))| row(by, key, (&xa, &xb, &pairs), confidence))
        .collect())
}

/// One cell's comparison.
fn row(
    by: &[String],
    key: Vec<Key>,
    (xa, xb, pairs): (&[Run], &[Run], &[(Run, Run)]),
    confidence: f64,
) -> CompareRow {
    let z = z_of(confidence);
    // A side with no runs in the cell has no rate (null, "-"), not 0 % (C2).
    let rate = |x: &[Run]| {
        if x.is_empty() {
            f64::NAN
        } else {
            x.iter().filter(|r| r.failed).count() as f64 / x.len() as f64
        }
    };
    let ok_rms = |x: &[Run]| -> Vec<f64> {
        x.iter()
            .filter(|r| !r.failed && r.rms.is_finite())
            .map(|r| r.rms)
            .collect()
    };
    let (rms_a, rms_b) = (ok_rms(xa), ok_rms(xb));
    let mean = |v: &[f64]| mean_interval_at(v, confidence).0;
    let paired = !pairs.is_empty() && pairs.len() == xa.len() && pairs.len() == xb.len();
    let fails = |x: &[Run]| x.iter().filter(|r| r.failed).count() as u64;
    let (a_only, b_only) = (
        pairs.iter().filter(|(p, q)| p.failed && !q.failed).count() as u64,
        pairs.iter().filter(|(p, q)| !p.failed && q.failed).count() as u64,
    );
    let ((d, lo, hi), (rd, rlo, rhi)) = if paired {
        let diffs: Vec<f64> = pairs
            .iter()
            .filter(|(p, q)| !p.failed && !q.failed && p.rms.is_finite() && q.rms.is_finite())
            .map(|(p, q)| q.rms - p.rms)
            .collect();
        let both = pairs.iter().filter(|(p, q)| p.failed && q.failed).count() as u64;
        let neither = pairs.len() as u64 - both - a_only - b_only;
        (
            newcombe_paired_difference(both, b_only, a_only, neither, z),
            mean_interval_at(&diffs, confidence),
        )
    } else {
        (
            newcombe_difference(fails(xa), xa.len() as u64, fails(xb), xb.len() as u64, z),
            welch(&rms_a, &rms_b, confidence),
        )
    };
    CompareRow {
        cell: Point(by.iter().cloned().zip(key).collect()),
        method: if paired { "paired" } else { "independent" },
        runs_a: xa.len() as u64,
        runs_b: xb.len() as u64,
        pairs: pairs.len() as u64,
        failure_rate_a: rate(xa),
        failure_rate_b: rate(xb),
        failure_rate_diff: d,
        failure_rate_diff_lo: lo,
        failure_rate_diff_hi: hi,
        failed_a_only: a_only,
        failed_b_only: b_only,
        rms_mean_a_m: mean(&rms_a),
        rms_mean_b_m: mean(&rms_b),
        rms_diff_m: rd,
        rms_diff_lo_m: rlo,
        rms_diff_hi_m: rhi,
    }
}

/// Welch's interval at level `confidence` for mean(b) − mean(a), with the
/// Welch–Satterthwaite degrees of freedom as they are (fractional, as scipy's
/// `ttest_ind(equal_var=False)` uses them).
fn welch(a: &[f64], b: &[f64], confidence: f64) -> (f64, f64, f64) {
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let s2 = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (n, m, s2)
    };
    if a.len() < 2 || b.len() < 2 {
        let d = mean_interval_at(b, confidence).0 - mean_interval_at(a, confidence).0;
        return (d, f64::NAN, f64::NAN);
    }
    let ((na, ma, va), (nb, mb, vb)) = (stats(a), stats(b));
    let se2 = va / na + vb / nb;
    let dof = se2 * se2 / ((va / na).powi(2) / (na - 1.0) + (vb / nb).powi(2) / (nb - 1.0));
    let half = t_quantile(0.5 + confidence / 2.0, dof) * se2.sqrt();
    let d = mb - ma;
    (d, d - half, d + half)
}

/// The comparison as a table, its intervals at level `confidence`.
pub fn table(rows: &[CompareRow], confidence: f64) -> super::render::Table {
    use super::render::{Align, Table};
    let by: Vec<String> = rows
        .first()
        .map(|r| r.cell.0.iter().map(|c| c.0.clone()).collect())
        .unwrap_or_default();
    let mut headers: Vec<String> = by.clone();
    let pct = crate::text::level_percent(confidence);
    for h in [
        "method".to_string(),
        "runs A".into(),
        "runs B".into(),
        "failed A [%]".into(),
        "failed B [%]".into(),
        format!("B − A [%, {pct}% CI]"),
        "RMS A [m]".into(),
        "RMS B [m]".into(),
        format!("RMS B − A [m, {pct}% CI]"),
    ] {
        headers.push(h);
    }
    let mut align: Vec<Align> = by.iter().map(|_| Align::Left).collect();
    align.push(Align::Left);
    align.extend(std::iter::repeat_n(Align::Right, 8));
    let h: Vec<&str> = headers.iter().map(|s| s.as_str()).collect();
    let mut t = Table::new(&h, &align);
    let pct = crate::text::percent;
    let pp = crate::text::percent_points;
    let m = |v: f64| {
        if v.is_finite() {
            format!("{v:.4}")
        } else {
            "-".into()
        }
    };
    for r in rows {
        let mut row: Vec<String> = r.cell.0.iter().map(|c| c.1.to_string()).collect();
        row.extend([
            r.method.to_string(),
            r.runs_a.to_string(),
            r.runs_b.to_string(),
            pct(r.failure_rate_a),
            pct(r.failure_rate_b),
            format!(
                "{} [{}, {}]",
                pp(r.failure_rate_diff),
                pp(r.failure_rate_diff_lo),
                pp(r.failure_rate_diff_hi)
            ),
            m(r.rms_mean_a_m),
            m(r.rms_mean_b_m),
            format!(
                "{} [{}, {}]",
                m(r.rms_diff_m),
                m(r.rms_diff_lo_m),
                m(r.rms_diff_hi_m)
            ),
        ]);
        t.push(row);
    }
    t
}
