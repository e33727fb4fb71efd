//! How `summarize` and `report` look at a sweep: grouping, the boundary axis, the figures'
//! axes; each option checked against the sweep's columns and grid before anything is read in
//! full or written.

use super::{plan_of, OpError};
use crate::registry::Registry;
use crate::store::manifest::Manifest;
use crate::store::sweep_set::SweepSet;
use crate::text::Num;

/// The options as given (the command line's `ViewArgs`), not yet checked.
#[derive(Clone, Debug, Default)]
pub struct View {
    /// Grouping columns; empty for the default (controller and every varied grid axis).
    pub by: Vec<String>,
    /// The boundary axis, if one is asked for.
    pub boundary: Option<String>,
    /// Failure-rate threshold of boundaries and figures, in (0, 1).
    pub threshold: f64,
    /// Boundaries scan from the largest value down.
    pub descending: bool,
    /// One boundary per controller, pooled over the other axes, instead of one per condition.
    pub pool: bool,
    /// Heatmap axes as `X,Y`; `None` for the first two varied grid axes.
    pub heatmap: Option<String>,
    /// The axis of the failure-rate and RMS figures; `None` for the first numeric grid axis.
    pub rms_vs: Option<String>,
    /// A second column of those figures: one line per controller and value of it, instead of
    /// pooling over it; `None` pools (and the figure says over what).
    pub hue: Option<String>,
    /// Level of the intervals (Wilson, t), in (0, 1).
    pub confidence: f64,
}

/// What the options resolve to, all checked.
#[derive(Debug)]
pub struct Resolved {
    /// Grouping columns.
    pub by: Vec<String>,
    /// Heatmap axes (x, y), if one is drawn.
    pub heat: Option<(String, String)>,
    /// The axis of the RMS and failure figures, if they are drawn.
    pub rms_axis: Option<String>,
    /// The column those figures draw one line per value of (`--hue`), checked.
    pub hue: Option<String>,
    /// The boundary axis asked for, checked to be a grid axis with two or more values.
    pub boundary: Option<String>,
    /// Failure-rate threshold, in (0, 1).
    pub threshold: f64,
    /// Level of the intervals (Wilson, t) and of the boundaries' confident bound.
    pub confidence: f64,
    /// Boundaries scan from the largest value down (`--descending`), in tables and figures.
    pub descending: bool,
    /// The columns a boundary is computed per (one per combination of their values): the
    /// `--by` columns, or every other grid axis; none with `--pool`.
    pub boundary_by: Vec<String>,
    /// The grid axes a boundary pools over (said in every output).
    pub boundary_pooled: Vec<String>,
    /// `--by` as given (empty for the default) and `--pool`: what a boundary along another
    /// axis (the report's, one per grid axis) is computed per.
    pub by_given: Vec<String>,
    pub pool: bool,
    /// An adaptive sweep whose only varied grid axis is the figure's: each group is one cell
    /// the search decided, and the failure figure draws what it decided with.
    pub decided: Option<Decided>,
}

/// What an adaptive search decided its cells with, and the brackets it found: the failure
/// figure draws these (the intervals, threshold and boundaries its tables print), not a
/// fixed-n Wilson interval and a boundary scanned at `--threshold`.
#[derive(Debug)]
pub struct Decided {
    pub sequence: crate::stats::sequential::ConfidenceSequence,
    pub confidence: f64,
    pub threshold: f64,
    /// (controller, one end, the other end) of every bracket, in the axis's column unit.
    pub brackets: Vec<(String, f64, f64)>,
}

/// The most distinct values a heatmap axis shows (a cell each).
pub const MAX_HEATMAP_VALUES: usize = 60;

/// The most distinct values the x axis of a figure against a column shows (a point each).
pub const MAX_AXIS_VALUES: usize = 200;

/// The most distinct values `--hue` draws a line each for: the palette's distinct colours.
pub const MAX_HUE_VALUES: usize = 7;

/// The columns a boundary may run along: grid axes with at least two values, read from the
/// experiment text the manifest carries (falling back to the manifest's grid columns).
pub fn boundary_axes(m: &Manifest, reg: &Registry) -> Vec<String> {
    match plan_of(m, reg) {
        Ok(plan) => plan
            .grid
            .iter()
            .filter(|g| g.values.len() >= 2)
            .map(|g| crate::columns::of_axis(g.axis).to_string())
            .collect(),
        Err(_) => m.grid_columns.clone(),
    }
}

/// `--threshold` is a failure rate in (0, 1).
pub fn check_threshold(t: f64) -> Result<(), OpError> {
    if t > 0.0 && t < 1.0 {
        return Ok(());
    }
    Err(OpError::option(
        "--threshold",
        format!("needs a failure rate in (0, 1), got {}", Num(t)),
    ))
}

/// Check every option of `v` against `set`'s columns and grid, and fill in the defaults.
pub fn resolve(v: &View, set: &SweepSet, reg: &Registry) -> Result<Resolved, OpError> {
    if !(v.confidence > 0.0 && v.confidence < 1.0) {
        return Err(OpError::option(
            "--confidence",
            format!(
                "needs a level in (0, 1), e.g. 0.95; got {}",
                crate::text::Num(v.confidence)
            ),
        ));
    }
    let m = set.manifest();
    let names = column_names(set)?;
    let varied = varied_axes(m);
    let by: Vec<String> = if v.by.is_empty() {
        std::iter::once("controller".to_string())
            .chain(varied.iter().cloned())
            .collect()
    } else {
        v.by.clone()
    };
    for (i, b) in by.iter().enumerate() {
        check_column(&names, b, "--by")?;
        if by[..i].contains(b) {
            return Err(OpError::option(
                "--by",
                format!("`{b}` is given twice; name each column once"),
            ));
        }
    }
    check_threshold(v.threshold)?;
    check_boundary(v.boundary.as_deref(), m, reg)?;
    let heat = match &v.heatmap {
        Some(s) => Some(heatmap_axes(s, set, &names)?),
        None if varied.len() >= 2 => Some((varied[0].clone(), varied[1].clone())),
        None => None,
    };
    let rms_axis = match &v.rms_vs {
        Some(x) => {
            check_column(&names, x, "--rms-vs")?;
            check_cardinality(set, x, "--rms-vs", MAX_AXIS_VALUES)?;
            Some(x.clone())
        }
        // The first numeric grid axis that is not the hue.
        None => varied
            .iter()
            .find(|c| *c != "reference" && Some(*c) != v.hue.as_ref())
            .cloned(),
    };
    let hue = match &v.hue {
        Some(h) => Some(hue_column(h, rms_axis.as_deref(), set, &names)?),
        None => None,
    };
    // An adaptive search's decisions are per controller and cell; with a hue the figure's
    // lines are not its cells.
    let decided = match hue {
        Some(_) => None,
        None => decided(set, reg, rms_axis.as_deref())?,
    };
    let (boundary_by, boundary_pooled) = match &v.boundary {
        Some(axis) => boundary_conditions(axis, &varied, &v.by, v.pool),
        None => (vec![], vec![]),
    };
    Ok(Resolved {
        boundary_by,
        boundary_pooled,
        by_given: v.by.clone(),
        pool: v.pool,
        by,
        heat,
        rms_axis,
        hue,
        boundary: v.boundary.clone(),
        threshold: v.threshold,
        confidence: v.confidence,
        descending: v.descending,
        decided,
    })
}

/// The grid axes a sweep varies (its manifest's grid columns but the controller).
pub fn varied_axes(m: &Manifest) -> Vec<String> {
    m.grid_columns
        .iter()
        .filter(|c| *c != "controller")
        .cloned()
        .collect()
}

/// What a boundary along `axis` is computed per, and what it pools over: every other grid
/// axis of `varied` (or the `--by` columns `by`, when given) as conditions, or, with `pool`,
/// none; the grid axes that are not conditions are pooled.
pub fn boundary_conditions(
    axis: &str,
    varied: &[String],
    by: &[String],
    pool: bool,
) -> (Vec<String>, Vec<String>) {
    let conditions: Vec<String> = if pool {
        vec![]
    } else if by.is_empty() {
        varied.iter().filter(|c| *c != axis).cloned().collect()
    } else {
        by.iter()
            .filter(|c| *c != axis && *c != "controller")
            .cloned()
            .collect()
    };
    let pooled = varied
        .iter()
        .filter(|c| *c != axis && !conditions.contains(c))
        .cloned()
        .collect();
    (conditions, pooled)
}

/// `name` is one of the run table's columns `names`, or an error for `flag` with a hint.
fn check_column(names: &[String], name: &str, flag: &'static str) -> Result<(), OpError> {
    if names.iter().any(|n| n == name) {
        return Ok(());
    }
    let hint = crate::text::did_you_mean(name, names.iter().map(String::as_str))
        .map(|s| format!("did you mean `{s}`? "))
        .unwrap_or_default();
    Err(OpError::option(
        flag,
        format!(
            "no column `{name}`; {hint}columns are: {}",
            names.join(", ")
        ),
    ))
}

/// `--heatmap X,Y`: two different columns, each with few enough values to draw a cell each.
fn heatmap_axes(s: &str, set: &SweepSet, names: &[String]) -> Result<(String, String), OpError> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| OpError::option("--heatmap", format!("'{s}' is not X,Y")))?;
    check_column(names, x, "--heatmap")?;
    check_column(names, y, "--heatmap")?;
    if x == y {
        return Err(OpError::option(
            "--heatmap",
            format!("needs two different columns, got {s}"),
        ));
    }
    for c in [x, y] {
        check_cardinality(set, c, "--heatmap", MAX_HEATMAP_VALUES)?;
    }
    Ok((x.to_string(), y.to_string()))
}

/// `--hue COLUMN`: a column of the rows other than the figure's axis `x` and the controller
/// (which every figure already draws apart), with few enough values for a colour each.
fn hue_column(
    h: &str,
    x: Option<&str>,
    set: &SweepSet,
    names: &[String],
) -> Result<String, OpError> {
    check_column(names, h, "--hue")?;
    let Some(x) = x else {
        return Err(OpError::option(
            "--hue",
            "this sweep draws no figure against an axis (it has no numeric grid axis); name one with --rms-vs".to_string(),
        ));
    };
    if h == x || h == "controller" {
        return Err(OpError::option(
            "--hue",
            format!(
                "`{h}` is already drawn apart (the figure's axis is `{x}`, and each controller has its marker); name another column, e.g. a second grid axis"
            ),
        ));
    }
    check_cardinality(set, h, "--hue", MAX_HUE_VALUES)?;
    Ok(h.to_string())
}

/// What an adaptive sweep (with a threshold rule) decided its cells with, when the figure's
/// axis `x` is its only grid axis with more than one value (so that each group of the figure
/// is one cell).
fn decided(set: &SweepSet, reg: &Registry, x: Option<&str>) -> Result<Option<Decided>, OpError> {
    use crate::adaptive::{BoundaryKind, StopRule};
    let m = set.manifest();
    let (Some(x), Some(_)) = (x, &m.round) else {
        return Ok(None);
    };
    let plan = plan_of(m, reg)?;
    let Some(d) = plan.layout.adaptive() else {
        return Ok(None);
    };
    let StopRule::Decide {
        threshold,
        confidence,
    } = d.settings.rule
    else {
        return Ok(None);
    };
    let one_axis = plan
        .grid
        .iter()
        .all(|g| crate::columns::of_axis(g.axis) == x || g.values.len() <= 1);
    if !one_axis {
        return Ok(None);
    }
    let tallies = crate::exec::adaptive::tallies(&plan, &set.dirs[0], u64::MAX)?;
    let brackets = d
        .boundaries(&tallies)
        .into_iter()
        .filter(|b| b.kind == BoundaryKind::Bracket)
        .filter_map(|b| {
            let name = plan.controllers[b.controller as usize].name().to_string();
            Some((name, b.lo?, b.hi?))
        })
        .collect();
    Ok(Some(Decided {
        sequence: d.settings.sequence(),
        confidence,
        threshold,
        brackets,
    }))
}

/// Refuse a figure axis `column` with more than `cap` distinct values (a seed, a run id, a
/// random axis's draws): it would not finish, or make a figure no one can read.
fn check_cardinality(
    set: &SweepSet,
    column: &str,
    flag: &'static str,
    cap: usize,
) -> Result<(), OpError> {
    let n = crate::analysis::group::count_distinct(set, column, cap)?;
    if n > cap {
        return Err(OpError::option(
            flag,
            format!(
                "`{column}` has more than {cap} distinct values, more than the figure can show (one {} each); choose a grid axis, or bin the column in a notebook",
                match flag {
                    "--heatmap" => "cell",
                    "--hue" => "colour",
                    _ => "point",
                }
            ),
        ));
    }
    Ok(())
}

/// `--boundary` names a grid axis with two or more values.
fn check_boundary(axis: Option<&str>, m: &Manifest, reg: &Registry) -> Result<(), OpError> {
    let Some(axis) = axis else {
        return Ok(());
    };
    let allowed = boundary_axes(m, reg);
    if allowed.iter().any(|a| a == axis) {
        return Ok(());
    }
    Err(OpError::option(
        "--boundary",
        format!(
            "`{axis}` is not a grid axis with two or more values; {}",
            if allowed.is_empty() {
                "this sweep has none, so it has no boundary to report".to_string()
            } else {
                format!("use one of: {}", allowed.join(", "))
            }
        ),
    ))
}

/// The run table's columns: today's fixed ones, and those of the first part on disk (which add
/// the laws' counters, whatever binary wrote them).
pub fn column_names(set: &SweepSet) -> Result<Vec<String>, OpError> {
    let mut names: Vec<String> = crate::exec::record::schema(&[])
        .fields()
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    if let Some(first) = set.part_files()?.first() {
        for n in crate::store::dataset::column_names(first)? {
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    Ok(names)
}
