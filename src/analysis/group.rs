//! Grouping a sweep's rows and computing each group's statistics, streaming over the part files
//! (memory: the group keys plus one f64 per non-failed run for the quantiles).

use crate::columns::col;
use crate::stats::{positive_mean_interval_at, quantile_sorted, wilson, z_of};
use crate::store::dataset::{self, Cell};
use crate::store::sweep_set::{SweepSet, SweepSetError};
use std::collections::BTreeMap;

/// A group-key value with a total order (numbers numerically, NaN last).
#[derive(Clone, Debug, PartialEq)]
pub enum Key {
    Null,
    Bool(bool),
    U64(u64),
    F64(f64),
    Str(String),
}

impl Key {
    pub(crate) fn from_cell(c: Cell) -> Key {
        match c {
            Cell::Null => Key::Null,
            Cell::Bool(b) => Key::Bool(b),
            Cell::U64(v) => Key::U64(v),
            Cell::F64(v) => Key::F64(v),
            Cell::Str(s) => Key::Str(s),
        }
    }

    fn rank(&self) -> u8 {
        match self {
            Key::Null => 0,
            Key::Bool(_) => 1,
            Key::U64(_) => 2,
            Key::F64(_) => 3,
            Key::Str(_) => 4,
        }
    }

    /// A value printed as a label (`0.05`, `inf`, `circle`): a number if it reads as one
    /// (labels print the shortest round-trip form, so it is the same number), else a name.
    pub fn from_label(s: &str) -> Key {
        match s.parse::<f64>() {
            Ok(v) => Key::F64(v),
            Err(_) => Key::Str(s.to_string()),
        }
    }

    /// The value as a number, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Key::U64(v) => Some(*v as f64),
            Key::F64(v) => Some(*v),
            _ => None,
        }
    }
}

impl From<&crate::experiment::AxisValue> for Key {
    /// An axis value as a key: a number, or a name.
    fn from(v: &crate::experiment::AxisValue) -> Key {
        match v {
            crate::experiment::AxisValue::Num(x) => Key::F64(*x),
            crate::experiment::AxisValue::Str(s) => Key::Str(s.clone()),
        }
    }
}

impl Eq for Key {}

impl Ord for Key {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        match (self, other) {
            (Key::Bool(a), Key::Bool(b)) => a.cmp(b),
            (Key::U64(a), Key::U64(b)) => a.cmp(b),
            (Key::F64(a), Key::F64(b)) => a.total_cmp(b),
            (Key::Str(a), Key::Str(b)) => a.cmp(b),
            _ => self.rank().cmp(&other.rank()),
        }
    }
}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl std::fmt::Display for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Key::Null => write!(f, "none"),
            Key::Bool(b) => write!(f, "{b}"),
            Key::U64(v) => write!(f, "{v}"),
            Key::F64(v) if v.is_infinite() && *v > 0.0 => write!(f, "inf"),
            Key::F64(v) => write!(f, "{}", crate::text::shortest(*v)),
            Key::Str(s) => write!(f, "{s}"),
        }
    }
}

#[derive(Debug, Default)]
struct Acc {
    runs: u64,
    failures: u64,
    /// Failures whose first exceedance is at the first scored instant.
    failed_at_start: u64,
    rms: Vec<f64>,
    max_error_max: f64,
    // Kept (not summed on the fly) so that sums are taken in sorted order: the summary of a
    // sweep is then bit-identical however its rows are split across files and shards.
    peak_torque: Vec<f64>,
    mean_abs_torque: Vec<f64>,
    saturated: Vec<f64>,
    effort_n: u64,
}

/// Mean of the values summed in ascending order (independent of the input order).
fn ordered_mean(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v.iter().sum::<f64>() / v.len() as f64
}

/// One group's statistics. Error and effort statistics are over the runs that did not fail.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupRow {
    pub key: Vec<Key>,
    pub runs: u64,
    pub failures: u64,
    /// Failures whose first exceedance is at the first scored instant (a start-up
    /// transient?); `None` when a part predates the column (schema < 6).
    pub failed_at_start: Option<u64>,
    pub failure_rate: f64,
    /// Wilson interval of the failure rate at the summary's confidence.
    pub failure_rate_lo: f64,
    pub failure_rate_hi: f64,
    pub rms_mean: f64,
    /// t interval of the mean RMS error at the summary's confidence, intersected with [0, ∞);
    /// NaN for fewer than 3
    /// surviving runs ([`crate::stats::positive_mean_interval_at`]).
    pub rms_mean_lo: f64,
    pub rms_mean_hi: f64,
    pub rms_median: f64,
    pub rms_p25: f64,
    pub rms_p75: f64,
    pub rms_p95: f64,
    pub max_error_max: f64,
    pub peak_torque_mean_nm: f64,
    pub mean_abs_torque_mean_nm: f64,
    pub saturated_fraction_mean: f64,
}

impl GroupRow {
    /// A group of `runs` runs of which `failures` failed, whose survivors' RMS error is `rms`
    /// (interval ±10 %, every other statistic `rms` or 0): for tests that draw summaries.
    #[cfg(test)]
    pub(crate) fn for_test(key: Vec<Key>, runs: u64, failures: u64, rms: f64) -> GroupRow {
        GroupRow {
            key,
            runs,
            failures,
            failed_at_start: Some(0),
            failure_rate: failures as f64 / runs as f64,
            failure_rate_lo: 0.0,
            failure_rate_hi: 1.0,
            rms_mean: rms,
            rms_mean_lo: rms * 0.9,
            rms_mean_hi: rms * 1.1,
            rms_median: rms,
            rms_p25: rms,
            rms_p75: rms,
            rms_p95: rms,
            max_error_max: rms,
            peak_torque_mean_nm: 0.0,
            mean_abs_torque_mean_nm: 0.0,
            saturated_fraction_mean: 0.0,
        }
    }
}

/// A grouped summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub by: Vec<String>,
    pub rows: Vec<GroupRow>,
    /// `Some(level)` when the rows' failure-rate intervals are an adaptive sweep's
    /// anytime-valid ones (the intervals its decisions used) rather than fixed-n Wilson ones.
    pub anytime: Option<f64>,
    /// The level of the rows' intervals (Wilson and t).
    pub confidence: f64,
}

/// The column that says a failure is at the scoring start (schema 6 on).
const AT_START: &str = col::FAILED_AT_START;

/// Columns read besides the group columns.
const METRIC_COLUMNS: [&str; 6] = [
    col::FAILED,
    col::RMS_ERROR_M,
    col::MAX_ERROR_M,
    col::PEAK_TORQUE_NM,
    col::MEAN_ABS_TORQUE_NM,
    col::SATURATED_FRACTION,
];

impl Acc {
    /// One run: failed (`None`), or its `[rms, max error, peak torque, mean |torque|,
    /// saturated]`.
    fn add(&mut self, metrics: Option<[f64; 5]>) {
        self.runs += 1;
        let Some([rms, mx, peak, mean, sat]) = metrics else {
            self.failures += 1;
            return;
        };
        if rms.is_finite() {
            self.rms.push(rms);
        }
        self.max_error_max = if self.effort_n == 0 {
            mx
        } else {
            self.max_error_max.max(mx)
        };
        self.peak_torque.push(peak);
        self.mean_abs_torque.push(mean);
        self.saturated.push(sat);
        self.effort_n += 1;
    }

    /// The group's row of the summary.
    fn row(mut self, key: Vec<Key>, confidence: f64, at_start_known: bool) -> GroupRow {
        let z = z_of(confidence);
        let (lo, hi) = wilson(self.failures, self.runs, z);
        self.rms.sort_by(f64::total_cmp);
        let (mean, mlo, mhi) = positive_mean_interval_at(&self.rms, confidence);
        GroupRow {
            key,
            runs: self.runs,
            failures: self.failures,
            failed_at_start: at_start_known.then_some(self.failed_at_start),
            failure_rate: self.failures as f64 / self.runs as f64,
            failure_rate_lo: lo,
            failure_rate_hi: hi,
            rms_mean: mean,
            rms_mean_lo: mlo,
            rms_mean_hi: mhi,
            rms_median: quantile_sorted(&self.rms, 0.5),
            rms_p25: quantile_sorted(&self.rms, 0.25),
            rms_p75: quantile_sorted(&self.rms, 0.75),
            rms_p95: quantile_sorted(&self.rms, 0.95),
            max_error_max: if self.effort_n == 0 {
                f64::NAN
            } else {
                self.max_error_max
            },
            peak_torque_mean_nm: ordered_mean(&mut self.peak_torque),
            mean_abs_torque_mean_nm: ordered_mean(&mut self.mean_abs_torque),
            saturated_fraction_mean: ordered_mean(&mut self.saturated),
        }
    }
}

/// Group every row of `set` by the columns `by` and summarise each group, its intervals at
/// level `confidence`.
pub fn summarize(set: &SweepSet, by: &[String], confidence: f64) -> Result<Summary, SweepSetError> {
    let mut cols: Vec<&str> = by.iter().map(|s| s.as_str()).collect();
    for m in METRIC_COLUMNS {
        if !cols.contains(&m) {
            cols.push(m);
        }
    }
    let pos = |name: &str| {
        cols.iter()
            .position(|c| *c == name)
            .expect("requested column")
    };
    let (i_failed, i_rms, i_max, i_peak, i_mean, i_sat) = (
        pos(col::FAILED),
        pos(col::RMS_ERROR_M),
        pos(col::MAX_ERROR_M),
        pos(col::PEAK_TORQUE_NM),
        pos(col::MEAN_ABS_TORQUE_NM),
        pos(col::SATURATED_FRACTION),
    );
    let mut groups: BTreeMap<Vec<Key>, Acc> = BTreeMap::new();
    // `failed_at_start` (schema 6 on): counted where every part has it.
    let mut at_start_known = true;
    for f in set.part_files()? {
        let has_at_start = dataset::column_names(&f)?.iter().any(|c| c == AT_START);
        at_start_known &= has_at_start;
        let mut cols = cols.clone();
        if has_at_start {
            cols.push(AT_START);
        }
        dataset::for_each_batch(&f, Some(&cols), |b| {
            // The projection keeps file order; find each requested column by name.
            let arrays: Vec<_> = cols
                .iter()
                .map(|c| b.column_by_name(c).expect("projected").clone())
                .collect();
            // The last column requested, where the part has it.
            let at_start = has_at_start.then(|| arrays.last().expect("a column"));
            let num = |i: usize, r: usize| match dataset::cell(arrays[i].as_ref(), r) {
                Cell::F64(v) => v,
                Cell::U64(v) => v as f64,
                _ => f64::NAN,
            };
            for r in 0..b.num_rows() {
                let key: Vec<Key> = (0..by.len())
                    .map(|i| Key::from_cell(dataset::cell(arrays[i].as_ref(), r)))
                    .collect();
                let failed = matches!(
                    dataset::cell(arrays[i_failed].as_ref(), r),
                    Cell::Bool(true)
                );
                // A failed run's metrics are not read: they count only towards the rate.
                let metrics =
                    (!failed).then(|| [i_rms, i_max, i_peak, i_mean, i_sat].map(|i| num(i, r)));
                let acc = groups.entry(key).or_default();
                acc.add(metrics);
                if let Some(at) = at_start.filter(|_| failed) {
                    acc.failed_at_start +=
                        matches!(dataset::cell(at.as_ref(), r), Cell::Bool(true)) as u64;
                }
            }
            Ok(())
        })?;
    }
    let rows = groups
        .into_iter()
        .map(|(key, a)| a.row(key, confidence, at_start_known))
        .collect();
    Ok(Summary {
        by: by.to_vec(),
        rows,
        anytime: None,
        confidence,
    })
}

/// The robustness boundary of one controller along one axis, at one condition (one value of
/// each other axis the boundary is computed per).
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    pub controller: String,
    /// The other axes' values this boundary holds at (empty when they are pooled).
    pub condition: Vec<(String, Key)>,
    pub axis: String,
    /// Largest axis value such that it and every smaller value have failure rate < threshold
    /// (scanning up from the smallest value; the smallest such value when `descending`);
    /// `None` if even the easiest value fails.
    pub last_ok: Option<Key>,
    /// The next axis value (where the rate first reaches the threshold); `None` if none does.
    pub first_failing: Option<Key>,
    /// Like `last_ok` but requiring the Wilson upper bound below the threshold: the value up to
    /// which the failure rate is known, at `confidence`, to be below it.
    pub last_confident: Option<Key>,
    /// The level of that upper bound (the summary's).
    pub confidence: f64,
    /// Every run of consecutive tested values with failure rate < threshold, as (first, last)
    /// in ascending order of the axis: one interval from the easy end for a monotone response,
    /// several where the rate crosses the threshold more than once.
    pub safe: Vec<(Key, Key)>,
    /// Times the rate crosses the threshold between neighbouring tested values.
    pub crossings: usize,
    pub threshold: f64,
    /// Scanned from the largest value down.
    pub descending: bool,
}

impl Boundary {
    /// Whether the response is monotone in the sense a single boundary needs: safe up to a
    /// value and failing beyond it (one crossing, the easy end safe), or one of the two
    /// throughout. A rate that falls as the axis gets harder, or crosses more than once, is not.
    pub fn monotone(&self) -> bool {
        self.crossings == 0 || (self.crossings == 1 && self.last_ok.is_some())
    }
}

/// Robustness boundaries along the summary's last grouping column per controller and per
/// value of the columns between (the conditions), from a summary grouped by
/// `[controller, conditions…, axis]`. The scan starts at the easiest end: the smallest value
/// (delay, noise, model error), or with `descending` the largest (torque limit, where `inf` =
/// unlimited); the boundary is then the last value, going towards the hard end, whose failure
/// rate stays below the threshold with every easier value also below it. Every crossing of the
/// threshold is kept too ([`Boundary::safe`]), so a response that is not monotone shows.
pub fn boundaries(summary: &Summary, threshold: f64, descending: bool) -> Vec<Boundary> {
    let n = summary.by.len();
    assert!(n >= 2, "boundaries need a summary by [controller, …, axis]");
    let mut groups: BTreeMap<Vec<Key>, Vec<&GroupRow>> = BTreeMap::new();
    for r in &summary.rows {
        groups.entry(r.key[..n - 1].to_vec()).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(key, mut rows)| {
            rows.sort_by(|a, b| a.key[n - 1].cmp(&b.key[n - 1]));
            let safe = safe_runs(&rows, n - 1, threshold);
            let crossings = rows
                .windows(2)
                .filter(|w| (w[0].failure_rate < threshold) != (w[1].failure_rate < threshold))
                .count();
            if descending {
                rows.reverse();
            }
            let mut last_ok = None;
            let mut first_failing = None;
            for r in &rows {
                if r.failure_rate < threshold {
                    last_ok = Some(r.key[n - 1].clone());
                } else {
                    first_failing = Some(r.key[n - 1].clone());
                    break;
                }
            }
            let mut last_confident = None;
            for r in &rows {
                if r.failure_rate_hi < threshold {
                    last_confident = Some(r.key[n - 1].clone());
                } else {
                    break;
                }
            }
            Boundary {
                controller: key[0].to_string(),
                condition: summary.by[1..n - 1]
                    .iter()
                    .cloned()
                    .zip(key[1..].iter().cloned())
                    .collect(),
                axis: summary.by[n - 1].clone(),
                last_ok,
                first_failing,
                last_confident,
                safe,
                crossings,
                threshold,
                descending,
                confidence: summary.confidence,
            }
        })
        .collect()
}

/// The maximal runs of consecutive rows (sorted by column `k`) whose rate is below the
/// threshold, as (first, last) values.
fn safe_runs(rows: &[&GroupRow], k: usize, threshold: f64) -> Vec<(Key, Key)> {
    let mut out: Vec<(Key, Key)> = vec![];
    let mut open = false;
    for r in rows {
        if r.failure_rate < threshold {
            match out.last_mut() {
                Some(last) if open => last.1 = r.key[k].clone(),
                _ => out.push((r.key[k].clone(), r.key[k].clone())),
            }
            open = true;
        } else {
            open = false;
        }
    }
    out
}

/// The distinct values of `column` over the verified parts of `set`, counted up to `cap + 1`
/// (a figure's axis with more values than it can show is refused before it is drawn).
pub fn count_distinct(set: &SweepSet, column: &str, cap: usize) -> Result<usize, SweepSetError> {
    let mut seen: std::collections::BTreeSet<Key> = std::collections::BTreeSet::new();
    for f in set.part_files()? {
        dataset::for_each_batch(&f, Some(&[column]), |b| {
            let a = b.column_by_name(column).expect("projected").clone();
            for r in 0..b.num_rows() {
                if seen.len() > cap {
                    break;
                }
                seen.insert(Key::from_cell(dataset::cell(a.as_ref(), r)));
            }
            Ok(())
        })?;
        if seen.len() > cap {
            break;
        }
    }
    Ok(seen.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A summary by [controller, noise_scale, delay_s] of the given failure counts (of 20 runs).
    fn summary(rows: &[(&str, f64, f64, u64)]) -> Summary {
        Summary {
            by: vec!["controller".into(), "noise_scale".into(), "delay_s".into()],
            rows: rows
                .iter()
                .map(|&(c, n, d, f)| {
                    GroupRow::for_test(
                        vec![Key::Str(c.into()), Key::F64(n), Key::F64(d)],
                        20,
                        f,
                        0.1,
                    )
                })
                .collect(),
            anytime: None,
            confidence: 0.95,
        }
    }

    /// One boundary per condition: at noise 0 the law is safe up to 10 ms, at noise 1 nowhere;
    /// pooling them would say "nowhere".
    #[test]
    fn boundaries_are_per_condition() {
        let s = summary(&[
            ("dfl", 0.0, 0.0, 0),
            ("dfl", 0.0, 0.01, 0),
            ("dfl", 0.0, 0.02, 10),
            ("dfl", 1.0, 0.0, 8),
            ("dfl", 1.0, 0.01, 20),
            ("dfl", 1.0, 0.02, 20),
        ]);
        let b = boundaries(&s, 0.05, false);
        assert_eq!(b.len(), 2);
        assert_eq!(
            b[0].condition,
            vec![("noise_scale".to_string(), Key::F64(0.0))]
        );
        assert_eq!(b[0].last_ok, Some(Key::F64(0.01)));
        assert_eq!(b[0].first_failing, Some(Key::F64(0.02)));
        assert_eq!(b[1].last_ok, None);
        assert!(b[0].monotone() && b[1].monotone());
        // Failing at no delay and safe at more: one crossing, the wrong way round.
        let s = summary(&[("dfl", 0.0, 0.0, 9), ("dfl", 0.0, 0.01, 0)]);
        let b = &boundaries(&s, 0.05, false)[0];
        assert_eq!((b.crossings, b.monotone()), (1, false));
        // Said as what it is, not as "not monotone (1 crossing)".
        let t =
            crate::analysis::report::boundary_table(std::slice::from_ref(b), false).to_aligned();
        assert!(
            t.contains("reversed (fails at the easy end, safe beyond)"),
            "{t}"
        );
        assert!(!t.contains("1 crossing"), "{t}");
    }

    /// A rate that crosses the threshold three times (fails at 10–30 ms, safe at 40–60 ms, fails
    /// at 70 ms, as DFL's against delay does) keeps every safe interval and says it is not
    /// monotone; the scan from the easy end alone would report only [0, 10).
    #[test]
    fn every_crossing_is_reported() {
        let f = [0, 12, 15, 11, 0, 0, 0, 14];
        let rows: Vec<(&str, f64, f64, u64)> = f
            .iter()
            .enumerate()
            .map(|(k, &n)| ("dfl", 0.0, k as f64 * 0.01, n))
            .collect();
        let b = &boundaries(&summary(&rows), 0.05, false)[0];
        assert_eq!(b.crossings, 3);
        assert!(!b.monotone());
        assert_eq!(
            b.safe,
            vec![
                (Key::F64(0.0), Key::F64(0.0)),
                (Key::F64(0.04), Key::F64(0.06))
            ]
        );
        assert_eq!(b.last_ok, Some(Key::F64(0.0)));
        // Descending scans from the other end; the safe intervals are the same.
        let d = &boundaries(&summary(&rows), 0.05, true)[0];
        assert_eq!((d.safe.clone(), d.crossings), (b.safe.clone(), 3));
        assert_eq!(d.first_failing, Some(Key::F64(0.07)));
    }
}
