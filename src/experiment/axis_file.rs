//! One `[axes]` entry of an experiment file resolved into a grid axis (its values) or a random
//! axis (its distribution), with errors naming `axes.<name>`.

use super::axes::{AxisName, AxisValue, Distribution};
use super::file::{AxisFile, NumOrStr};
use super::limits::MAX_GRID_VALUES;
use crate::param::ParamError;
use crate::text::{tidy, Num};

fn to_values(v: &[NumOrStr]) -> Vec<AxisValue> {
    v.iter()
        .map(|x| match x {
            NumOrStr::Num(n) => AxisValue::Num(*n),
            NumOrStr::Str(s) => AxisValue::Str(s.clone()),
        })
        .collect()
}

pub(super) enum AxisKind {
    Grid(Vec<AxisValue>),
    Random(Distribution),
}

/// Where an axis's errors point: `axes.<name>`.
struct AxisSite<'a> {
    name: &'a str,
    axis: AxisName,
}

impl AxisSite<'_> {
    fn err(&self, message: impl Into<String>) -> ParamError {
        ParamError::new(format!("axes.{}", self.name), message)
    }

    fn finite(&self, v: f64, what: &str) -> Result<(), ParamError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(format!("{what} must be finite, got {}", Num(v))))
        }
    }

    fn bounded(&self, n: u64, what: &str) -> Result<(), ParamError> {
        if n > MAX_GRID_VALUES {
            Err(self.err(format!("{what} asks for {n} values; a grid axis takes at most {MAX_GRID_VALUES} (use a random axis, e.g. uniform = [a, b], for dense sampling)")))
        } else {
            Ok(())
        }
    }
}

pub(super) fn resolve_axis(
    (name, axis): (&str, AxisName),
    a: &AxisFile,
) -> Result<AxisKind, ParamError> {
    let site = AxisSite { name, axis };
    let set = [
        a.values.is_some(),
        a.linspace.is_some(),
        a.logspace.is_some(),
        a.uniform.is_some(),
        a.normal.is_some(),
        a.log_uniform.is_some(),
        a.choice.is_some(),
    ];
    let n_set = set.iter().filter(|b| **b).count();
    if n_set != 1 {
        return Err(site.err(format!("needs exactly one of values, linspace, logspace, uniform, normal, log_uniform, choice (found {n_set})")));
    }
    match grid_axis(&site, a)? {
        Some(values) => Ok(AxisKind::Grid(values)),
        None => random_axis(&site, a).map(AxisKind::Random),
    }
}

/// The values of a grid axis (`values`, `linspace`, `logspace`), or `None` for a random one.
fn grid_axis(site: &AxisSite, a: &AxisFile) -> Result<Option<Vec<AxisValue>>, ParamError> {
    if let Some(v) = &a.values {
        if v.is_empty() {
            return Err(site.err("empty grid: give at least one value"));
        }
        let values = to_values(v);
        check_distinct(site, &values, "is listed twice; list each value once")?;
        return Ok(Some(values));
    }
    if let Some((lo, hi, n)) = a.linspace {
        site.finite(lo, "linspace start")?;
        site.finite(hi, "linspace end")?;
        if n == 0 {
            return Err(site.err("linspace = [start, end, n] needs n ≥ 1"));
        }
        site.bounded(n, "linspace")?;
        let at = |i: u64| lo + (hi - lo) * i as f64 / (n - 1) as f64;
        let vals: Vec<AxisValue> = (0..n)
            .map(|i| if n == 1 { lo } else { at(i) })
            .map(|v| AxisValue::Num(tidy(v)))
            .collect();
        check_distinct(site, &vals, "comes out of linspace twice (to 12 significant digits); widen the range or take fewer points")?;
        return Ok(Some(vals));
    }
    if let Some((lo, hi, n)) = a.logspace {
        if !(lo > 0.0 && hi > 0.0 && lo.is_finite() && hi.is_finite()) || n == 0 {
            return Err(site.err("logspace = [first, last, n] needs positive finite first and last (the values themselves, as numpy.geomspace) and n ≥ 1"));
        }
        site.bounded(n, "logspace")?;
        let at = |i: u64| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1) as f64).exp();
        let vals: Vec<AxisValue> = (0..n)
            .map(|i| if n == 1 { lo } else { at(i) })
            .map(|v| AxisValue::Num(tidy(v)))
            .collect();
        check_distinct(site, &vals, "comes out of logspace twice (to 12 significant digits); widen the range or take fewer points")?;
        return Ok(Some(vals));
    }
    Ok(None)
}

/// A value twice would make two grid points of one setting, each with its own seeds: twice the
/// runs, and groups that pool them. Numbers are compared at the 12 significant digits that
/// generated grids round to (so `0.01` and `0.010000000000000002` are one value); one pass
/// over a hash set, so a list of 10⁶ values is checked at once (a pairwise scan took minutes).
fn check_distinct(site: &AxisSite, values: &[AxisValue], what: &str) -> Result<(), ParamError> {
    let mut seen: std::collections::HashMap<AxisKey, &AxisValue> =
        std::collections::HashMap::with_capacity(values.len());
    for v in values {
        let key = match v {
            // −0 is 0.
            AxisValue::Num(x) => AxisKey::Num(if *x == 0.0 { 0 } else { tidy(*x).to_bits() }),
            AxisValue::Str(s) => AxisKey::Str(s),
        };
        if let Some(first) = seen.insert(key, v) {
            let same = if first.to_string() == v.to_string() {
                format!("the value {v}")
            } else {
                format!("the value {v} (the same as {first})")
            };
            return Err(site.err(format!("{same} {what} (use more replicates for more runs)")));
        }
    }
    Ok(())
}

#[derive(Hash, PartialEq, Eq)]
enum AxisKey<'a> {
    Num(u64),
    Str(&'a str),
}

/// The distribution of a random axis (`choice`, `uniform`, `normal`, `log_uniform`).
fn random_axis(site: &AxisSite, a: &AxisFile) -> Result<Distribution, ParamError> {
    if let Some(c) = &a.choice {
        site.bounded(c.len() as u64, "the list")?;
        if c.is_empty() {
            return Err(site.err("empty choice: give at least one value"));
        }
        return Ok(Distribution::Choice(to_values(c)));
    }
    let (name, axis) = (site.name, site.axis);
    if !axis.allows_continuous() {
        return Err(site.err(format!("`{name}` takes only values, linspace, logspace or choice (hold and delay must be multiples of the step; references are names)")));
    }
    if let Some((lo, hi)) = a.uniform {
        site.finite(lo, "uniform low")?;
        site.finite(hi, "uniform high")?;
        if !(lo < hi) {
            return Err(site.err(format!(
                "uniform = [low, high] needs low < high, got [{}, {}]",
                Num(lo),
                Num(hi)
            )));
        }
        return Ok(Distribution::Uniform(lo, hi));
    }
    if let Some((m, s)) = a.normal {
        site.finite(m, "normal mean")?;
        if !(s > 0.0 && s.is_finite()) {
            return Err(site.err(format!("normal = [mean, sd] needs sd > 0, got {}", Num(s))));
        }
        return Ok(Distribution::Normal(m, s));
    }
    let (lo, hi) = a.log_uniform.expect("one key is set");
    if !(lo > 0.0 && lo < hi && hi.is_finite()) {
        return Err(site.err(format!(
            "log_uniform = [low, high] needs 0 < low < high, got [{}, {}]",
            Num(lo),
            Num(hi)
        )));
    }
    Ok(Distribution::LogUniform(lo, hi))
}
