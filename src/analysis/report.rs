//! A [`Summary`] as tables: long (one row per group; CSV and Parquet keep the group columns'
//! names and name the statistics `runs`, `failures`, `failure_rate`, …), or wide with the
//! controllers side by side (terminal and Markdown).

use super::group::{Boundary, GroupRow, Key, Summary};
use super::records::{f64_cell, Kind};
use super::render::{Align, Table};
use crate::store::dataset::Cell;

/// The statistics columns, in order, with their kinds; error statistics end in their unit
/// (`_m`), as the rows' `rms_error_m` and `max_error_m` do. CSV, Parquet and the report's
/// table of every statistic all take their columns from here, and their cells from
/// [`stat_cells`].
pub const STAT_COLUMNS: [(&str, Kind); 18] = [
    ("runs", Kind::U64),
    ("failures", Kind::U64),
    ("failed_at_start", Kind::U64),
    ("failure_rate", Kind::F64),
    ("failure_rate_lo", Kind::F64),
    ("failure_rate_hi", Kind::F64),
    ("rms_mean_m", Kind::F64),
    ("rms_mean_lo_m", Kind::F64),
    ("rms_mean_hi_m", Kind::F64),
    ("rms_median_m", Kind::F64),
    ("rms_p25_m", Kind::F64),
    ("rms_p75_m", Kind::F64),
    ("rms_p95_m", Kind::F64),
    ("max_error_max_m", Kind::F64),
    ("peak_torque_mean_nm", Kind::F64),
    ("mean_abs_torque_mean_nm", Kind::F64),
    ("saturated_fraction_mean", Kind::F64),
    ("successes", Kind::U64),
];

/// A group's statistics as cells, in the order of [`STAT_COLUMNS`]: null where a statistic is
/// undefined (no surviving run, too few for an interval, a column older than the sweep).
pub fn stat_cells(g: &SummaryGroup) -> Vec<Cell> {
    let f = f64_cell;
    vec![
        Cell::U64(g.runs),
        Cell::U64(g.failures),
        g.failed_at_start.map_or(Cell::Null, Cell::U64),
        f(g.failure_rate),
        f(g.failure_rate_lo),
        f(g.failure_rate_hi),
        f(g.rms_mean_m),
        f(g.rms_mean_lo_m),
        f(g.rms_mean_hi_m),
        f(g.rms_median_m),
        f(g.rms_p25_m),
        f(g.rms_p75_m),
        f(g.rms_p95_m),
        f(g.max_error_max_m),
        f(g.peak_torque_mean_nm),
        f(g.mean_abs_torque_mean_nm),
        f(g.saturated_fraction_mean),
        Cell::U64(g.successes),
    ]
}

/// One group of a summary as machines read it: the `by` columns' values (typed; a
/// non-finite number null), then every statistic of [`STAT_COLUMNS`] under its column name
/// (null where it is undefined: no surviving run, too few for an interval).
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct SummaryGroup {
    /// The group: each `by` column's value.
    #[serde(flatten)]
    pub key: super::records::Point,
    pub runs: u64,
    pub failures: u64,
    /// Failures whose first exceedance is at the first scored instant (`t_skip_s`): a
    /// start-up transient rather than a loss of tracking? (`failure = "persist"` tells them
    /// apart). Null for a sweep written before the column (schema < 6).
    pub failed_at_start: Option<u64>,
    /// Runs that did not fail (runs − failures).
    pub successes: u64,
    pub failure_rate: f64,
    /// The failure rate's interval (see `failure_rate_interval`).
    pub failure_rate_lo: f64,
    pub failure_rate_hi: f64,
    /// Mean RMS error of the runs that did not fail, with its 95 % t interval, m.
    #[schemars(with = "Option<f64>")]
    pub rms_mean_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_mean_lo_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_mean_hi_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_median_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_p25_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_p75_m: f64,
    #[schemars(with = "Option<f64>")]
    pub rms_p95_m: f64,
    #[schemars(with = "Option<f64>")]
    pub max_error_max_m: f64,
    #[schemars(with = "Option<f64>")]
    pub peak_torque_mean_nm: f64,
    #[schemars(with = "Option<f64>")]
    pub mean_abs_torque_mean_nm: f64,
    #[schemars(with = "Option<f64>")]
    pub saturated_fraction_mean: f64,
}

/// The summary's groups as typed values.
pub fn groups(s: &Summary) -> Vec<SummaryGroup> {
    s.rows
        .iter()
        .map(|r| SummaryGroup {
            key: super::records::Point(s.by.iter().cloned().zip(r.key.iter().cloned()).collect()),
            runs: r.runs,
            failures: r.failures,
            failed_at_start: r.failed_at_start,
            successes: r.runs - r.failures,
            failure_rate: r.failure_rate,
            failure_rate_lo: r.failure_rate_lo,
            failure_rate_hi: r.failure_rate_hi,
            rms_mean_m: r.rms_mean,
            rms_mean_lo_m: r.rms_mean_lo,
            rms_mean_hi_m: r.rms_mean_hi,
            rms_median_m: r.rms_median,
            rms_p25_m: r.rms_p25,
            rms_p75_m: r.rms_p75,
            rms_p95_m: r.rms_p95,
            max_error_max_m: r.max_error_max,
            peak_torque_mean_nm: r.peak_torque_mean_nm,
            mean_abs_torque_mean_nm: r.mean_abs_torque_mean_nm,
            saturated_fraction_mean: r.saturated_fraction_mean,
        })
        .collect()
}

/// The note under a summary for people: how many failures are at the scoring start, per
/// group key, where any are (`None` if none is, or the sweep predates the column).
pub fn at_start_note(s: &Summary) -> Option<String> {
    let (at, all): (u64, u64) = s
        .rows
        .iter()
        .map(|r| (r.failed_at_start.unwrap_or(0), r.failures))
        .fold((0, 0), |(a, b), (x, y)| (a + x, b + y));
    (at > 0).then(|| {
        format!(
            "\nnote: {at} of the {all} failures are at the scoring start (t = t_skip_s): start-up transients? `failure = \"persist\"` in [metrics] counts only a sustained loss of tracking\n"
        )
    })
}

/// Full precision, empty for NaN (what CSV readers take as missing).
/// A statistic for CSV: full precision, always with a decimal point or exponent (`0.0`, not `0`,
/// so that readers infer a float column); a missing value (NaN inside skidlab) is empty, as it
/// is null in Parquet.
fn precise(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{v:?}")
    }
}

/// A group key for CSV: float axes keep their decimal point (`0.0`), like [`precise`].
fn csv_key(k: &Key) -> String {
    match k {
        Key::F64(v) => precise(*v),
        Key::Null => String::new(),
        other => other.to_string(),
    }
}

/// One row per group, every statistic at full precision (for CSV).
pub fn long_table(s: &Summary) -> Table {
    let headers: Vec<&str> =
        s.by.iter()
            .map(|b| b.as_str())
            .chain(STAT_COLUMNS.iter().map(|c| c.0))
            .collect();
    let align: Vec<Align> =
        s.by.iter()
            .map(|_| Align::Left)
            .chain(STAT_COLUMNS.iter().map(|_| Align::Right))
            .collect();
    let mut t = Table::new(&headers, &align);
    for (r, g) in s.rows.iter().zip(groups(s)) {
        let mut row: Vec<String> = r.key.iter().map(csv_key).collect();
        row.extend(stat_cells(&g).into_iter().map(|c| match c {
            Cell::U64(v) => v.to_string(),
            Cell::F64(v) => precise(v),
            _ => String::new(),
        }));
        t.push(row);
    }
    t
}

/// A rate in percent, with significant figures for small ones ([`crate::text::percent`]).
fn pct(v: f64) -> String {
    crate::text::percent(v)
}

fn m4(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{v:.4}")
    }
}

/// For people: controllers side by side when the summary is by controller and has several;
/// otherwise one row per group. Failure rates in % with their 95 % Wilson interval; RMS error
/// (m) of the runs that did not fail: median, and mean with its 95 % interval.
pub fn readable_table(s: &Summary) -> Table {
    let ci = s.by.iter().position(|b| b == "controller");
    let controllers: Vec<String> = {
        let mut v: Vec<String> = ci
            .map(|i| s.rows.iter().map(|r| r.key[i].to_string()).collect())
            .unwrap_or_default();
        v.sort();
        v.dedup();
        v
    };
    match ci {
        Some(ci) if controllers.len() > 1 => side_by_side(s, ci, &controllers),
        _ => one_row_per_group(s),
    }
}

/// "k/n = p% [lo, hi]".
fn failed_cell(r: &GroupRow) -> String {
    format!(
        "{}/{} = {}% [{}, {}]",
        r.failures,
        r.runs,
        pct(r.failure_rate),
        pct(r.failure_rate_lo),
        pct(r.failure_rate_hi)
    )
}

/// "mean [lo, hi]" of the RMS error.
fn rms_cell(r: &GroupRow) -> String {
    format!(
        "{} [{}, {}]",
        m4(r.rms_mean),
        m4(r.rms_mean_lo),
        m4(r.rms_mean_hi)
    )
}

/// The readable table with the controllers (key column `ci`) side by side.
fn side_by_side(s: &Summary, ci: usize, controllers: &[String]) -> Table {
    let others: Vec<&String> =
        s.by.iter()
            .enumerate()
            .filter(|(i, _)| *i != ci)
            .map(|(_, b)| b)
            .collect();
    let mut headers: Vec<String> = others.iter().map(|s| s.to_string()).collect();
    let mut align: Vec<Align> = others.iter().map(|_| Align::Left).collect();
    let ci_label = failed_label(s);
    for c in controllers {
        headers.extend([
            format!("{c} {ci_label}"),
            format!("{c} RMS median [m]"),
            format!(
                "{c} RMS mean [{}% CI]",
                crate::text::level_percent(s.confidence)
            ),
        ]);
        align.extend([Align::Right, Align::Right, Align::Right]);
    }
    let hdr: Vec<&str> = headers.iter().map(|h| h.as_str()).collect();
    let mut t = Table::new(&hdr, &align);
    let mut rows: std::collections::BTreeMap<Vec<Key>, Vec<Option<&GroupRow>>> = Default::default();
    for r in &s.rows {
        let k: Vec<Key> = r
            .key
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != ci)
            .map(|(_, k)| k.clone())
            .collect();
        let slot = controllers
            .iter()
            .position(|c| *c == r.key[ci].to_string())
            .expect("listed");
        rows.entry(k)
            .or_insert_with(|| vec![None; controllers.len()])[slot] = Some(r);
    }
    for (k, per) in rows {
        let mut row: Vec<String> = k.iter().map(|x| x.to_string()).collect();
        for p in per {
            match p {
                Some(r) => row.extend([failed_cell(r), m4(r.rms_median), rms_cell(r)]),
                None => row.extend(["-".into(), "-".into(), "-".into()]),
            }
        }
        t.push(row);
    }
    t
}

/// The failure column's header: which interval it shows.
fn failed_label(s: &Summary) -> String {
    match s.anytime {
        Some(c) => format!(
            "failed (%, {}% anytime-valid CI)",
            crate::text::level_percent(c)
        ),
        None => format!(
            "failed (%, {}% CI)",
            crate::text::level_percent(s.confidence)
        ),
    }
}

/// The readable table with one row per group.
fn one_row_per_group(s: &Summary) -> Table {
    let label = failed_label(s);
    let rms = format!(
        "RMS mean [{}% CI]",
        crate::text::level_percent(s.confidence)
    );
    let mut headers: Vec<&str> = s.by.iter().map(|b| b.as_str()).collect();
    headers.extend([
        label.as_str(),
        "RMS median [m]",
        &rms,
        "RMS p95 [m]",
        "max error [m]",
    ]);
    let align: Vec<Align> =
        s.by.iter()
            .map(|_| Align::Left)
            .chain([Align::Right; 5])
            .collect();
    let mut t = Table::new(&headers, &align);
    for r in &s.rows {
        let mut row: Vec<String> = r.key.iter().map(|k| k.to_string()).collect();
        row.extend([
            failed_cell(r),
            m4(r.rms_median),
            rms_cell(r),
            m4(r.rms_p95),
            m4(r.max_error_max),
        ]);
        t.push(row);
    }
    t
}

/// Robustness boundaries as a table: values as stored, under the column's name (`delay_s`,
/// seconds), or with `in_label_units` in the unit of the axis's label (`delay [ms]`, ms), as
/// the report shows them beside its figures.
pub fn boundary_table(bs: &[Boundary], in_label_units: bool) -> Table {
    let thr = bs.first().map(|b| b.threshold).unwrap_or(0.05);
    let column = bs.first().map(|b| b.axis.clone()).unwrap_or_default();
    let conditions: Vec<String> = bs
        .first()
        .map(|b| b.condition.iter().map(|c| c.0.clone()).collect())
        .unwrap_or_default();
    let axis = if in_label_units {
        crate::analysis::plot::labels::axis_label(&column)
    } else {
        column.clone()
    };
    let word = if bs.first().is_some_and(|b| b.descending) {
        "smallest"
    } else {
        "largest"
    };
    let pct = 100.0 * thr;
    let h1 = format!("{word} {axis} with failure rate < {pct}%");
    let h3 = "boundary lies in".to_string();
    let level = bs
        .first()
        .map_or("95".into(), |b| crate::text::level_percent(b.confidence));
    let h4 = format!("{word} {axis} with {level}% upper bound < {pct}%");
    let h5 = format!("safe (rate < {pct}%) at");
    let mut headers: Vec<&str> = vec!["controller"];
    headers.extend(conditions.iter().map(String::as_str));
    headers.extend([h1.as_str(), &h3, &h4, &h5]);
    let mut align = vec![Align::Left; 1 + conditions.len()];
    align.extend([Align::Right, Align::Left, Align::Right, Align::Left]);
    let mut t = Table::new(&headers, &align);
    let value = |k: &Key| match k {
        Key::F64(v) if in_label_units => crate::analysis::plot::labels::show(&column, *v),
        k => k.to_string(),
    };
    let show = |k: &Option<Key>| k.as_ref().map(value).unwrap_or_else(|| "-".into());
    for b in bs {
        let (a, c) = (
            b.last_ok.as_ref().map(value),
            b.first_failing.as_ref().map(value),
        );
        let interval = match (a, c, b.descending) {
            // One crossing, from failing to safe: the rate falls along the axis.
            _ if !b.monotone() && b.crossings == 1 => {
                "reversed (fails at the easy end, safe beyond): see where it is safe".to_string()
            }
            _ if !b.monotone() => format!(
                "not monotone ({} crossing{}): see where it is safe",
                b.crossings,
                if b.crossings == 1 { "" } else { "s" }
            ),
            (Some(a), Some(c), false) => format!("[{a}, {c})"),
            (Some(a), Some(c), true) => format!("({c}, {a}]"),
            (Some(a), None, false) => format!("≥ {a} (no tested value fails)"),
            (Some(a), None, true) => format!("≤ {a} (no tested value fails)"),
            (None, Some(c), false) => format!("< {c} (the smallest tested value fails)"),
            (None, Some(c), true) => format!("> {c} (the largest tested value fails)"),
            (None, None, _) => "-".into(),
        };
        let safe = safe_text(b, &value);
        let mut row = vec![b.controller.clone()];
        row.extend(b.condition.iter().map(|(_, k)| k.to_string()));
        row.extend([show(&b.last_ok), interval, show(&b.last_confident), safe]);
        t.push(row);
    }
    t
}

/// Where boundary `b` is safe, as its table cell: "nowhere", or its intervals of tested
/// values (`value` shows one), a single value alone.
fn safe_text(b: &Boundary, value: &dyn Fn(&Key) -> String) -> String {
    if b.safe.is_empty() {
        return "nowhere".to_string();
    }
    b.safe
        .iter()
        .map(|(lo, hi)| {
            if lo == hi {
                value(lo)
            } else {
                format!("[{}, {}]", value(lo), value(hi))
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where a boundary lies among the tested values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Bracket {
    /// Between `last_ok` and `first_failing`.
    Between,
    /// No tested value fails.
    NoneFails,
    /// Even the easiest value fails.
    AllFail,
    /// The rate crosses the threshold more than once: read `safe`.
    NotMonotone,
    /// No tested value.
    Empty,
}

/// One robustness boundary with fixed keys (the table's headers change with the threshold and
/// its cells are prose). Axis values are numbers, or names for a text axis; null when absent
/// or not finite.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct BoundaryRow {
    pub controller: String,
    /// The other axes' values this boundary holds at (empty when they are pooled).
    pub condition: super::records::Point,
    /// Every run of tested values below the threshold, as `[first, last]` pairs.
    #[schemars(with = "Vec<[serde_json::Value; 2]>")]
    pub safe: Vec<[serde_json::Value; 2]>,
    /// At most one crossing, the easy end safe.
    pub monotone: bool,
    /// Times the rate crosses the threshold between neighbouring tested values.
    pub crossings: u64,
    pub axis: String,
    pub threshold: f64,
    pub descending: bool,
    /// The last value (from the easy end) with every value up to it below the threshold.
    #[schemars(with = "serde_json::Value")]
    pub last_ok: serde_json::Value,
    /// The next value, where the rate first reaches the threshold.
    #[schemars(with = "serde_json::Value")]
    pub first_failing: serde_json::Value,
    /// Like `last_ok`, with the Wilson upper bound below the threshold (95 %).
    #[schemars(with = "serde_json::Value")]
    pub last_confident: serde_json::Value,
    pub bracket: Bracket,
}

/// The boundaries as typed rows.
pub fn boundary_rows(bs: &[Boundary]) -> Vec<BoundaryRow> {
    use super::records::key_json;
    let value = |k: &Option<Key>| k.as_ref().map_or(serde_json::Value::Null, key_json);
    bs.iter()
        .map(|b| BoundaryRow {
            controller: b.controller.clone(),
            condition: super::records::Point(b.condition.clone()),
            safe: b
                .safe
                .iter()
                .map(|(lo, hi)| [key_json(lo), key_json(hi)])
                .collect(),
            monotone: b.monotone(),
            crossings: b.crossings as u64,
            axis: b.axis.clone(),
            threshold: b.threshold,
            descending: b.descending,
            last_ok: value(&b.last_ok),
            first_failing: value(&b.first_failing),
            last_confident: value(&b.last_confident),
            bracket: match (&b.last_ok, &b.first_failing) {
                _ if !b.monotone() => Bracket::NotMonotone,
                (Some(_), Some(_)) => Bracket::Between,
                (Some(_), None) => Bracket::NoneFails,
                (None, Some(_)) => Bracket::AllFail,
                (None, None) => Bracket::Empty,
            },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_values_are_in_the_unit_their_heading_names() {
        let b = Boundary {
            controller: "dfl".into(),
            axis: "delay_s".into(),
            last_ok: Some(Key::F64(0.04)),
            first_failing: Some(Key::F64(0.05)),
            last_confident: Some(Key::F64(0.02)),
            safe: vec![(Key::F64(0.0), Key::F64(0.04))],
            crossings: 1,
            condition: vec![],
            threshold: 0.05,
            descending: false,
            confidence: 0.95,
        };
        let raw = boundary_table(std::slice::from_ref(&b), false).to_aligned();
        assert!(
            raw.contains("largest delay_s with failure rate < 5%"),
            "{raw}"
        );
        assert!(
            raw.contains("[0.04, 0.05)") && raw.contains("0.02"),
            "{raw}"
        );
        let shown = boundary_table(&[b], true).to_aligned();
        assert!(
            shown.contains("largest delay [ms] with failure rate < 5%"),
            "{shown}"
        );
        assert!(
            shown.contains("[40, 50)") && shown.contains(" 20"),
            "{shown}"
        );
        assert!(!shown.contains("0.04"), "{shown}");
    }
}
