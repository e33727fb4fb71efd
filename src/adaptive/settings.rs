//! The `[adaptive]` section of an experiment file, raw and validated.
//!
//! ```toml
//! [adaptive]
//! round_replicates = 32        # runs a cell gets per round (default 32)
//! max_replicates = 2048        # a cell stops undecided here (default 1024)
//! decide = { threshold = 0.05, confidence = 0.95 }   # stop when shown below / above
//! # halfwidth = 0.02           # … or: stop when the interval is at most ±0.02
//! # confidence = 0.95          # level of the halfwidth rule (default 0.95)
//! refine = { axis = "delay_s", tolerance = 0.001 }   # boundary search (needs `decide`)
//! # prior = [0.5, 9.5]         # Beta prior of the confidence sequence (see `prior`)
//! ```

use crate::text::Num;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `[adaptive]` exactly as written.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveFile {
    pub round_replicates: Option<u64>,
    pub max_replicates: Option<u64>,
    pub decide: Option<DecideFile>,
    pub halfwidth: Option<f64>,
    pub confidence: Option<f64>,
    pub refine: Option<RefineFile>,
    /// `prior = [a, b]`: the Beta prior of the confidence sequence's mixture.
    pub prior: Option<[f64; 2]>,
}

/// `decide = { threshold, confidence }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecideFile {
    pub threshold: f64,
    pub confidence: Option<f64>,
}

/// `refine = { axis, tolerance }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefineFile {
    pub axis: String,
    pub tolerance: f64,
}

/// When a cell (grid point × controller) stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StopRule {
    /// Stop when the anytime-valid interval on the failure rate lies wholly below or above
    /// `threshold`, at level `confidence`.
    Decide { threshold: f64, confidence: f64 },
    /// Stop when the interval reaches at most `halfwidth` on each side of the estimate.
    Halfwidth { halfwidth: f64, confidence: f64 },
}

impl StopRule {
    /// The rule's confidence level.
    pub fn confidence(&self) -> f64 {
        match *self {
            StopRule::Decide { confidence, .. } | StopRule::Halfwidth { confidence, .. } => {
                confidence
            }
        }
    }
}

/// The boundary search: refine the grid axis `axis` (its `[axes]` key) until every bracket is
/// at most `tolerance` wide, in the axis's unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Refine {
    pub axis: String,
    pub tolerance: f64,
}

/// Validated adaptive settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AdaptiveSettings {
    /// Runs an undecided cell gets in each round.
    pub round_replicates: u64,
    /// Runs after which a cell stops, undecided.
    pub max_replicates: u64,
    pub rule: StopRule,
    pub refine: Option<Refine>,
    /// Beta(a, b) prior of the mixture: any prior keeps the guarantee; one with its mass near
    /// the rates that matter decides sooner. Default: with `decide`, mean at the threshold and
    /// a prior sample size of 10 (`a = 10·threshold`, `b = 10·(1 − threshold)`; at 5 % a cell
    /// with no failure is decided below after 81 runs, against 158 with the uniform prior);
    /// with `halfwidth`, the uniform Beta(1, 1).
    pub prior: [f64; 2],
}

/// Default runs per cell and round.
pub const DEFAULT_ROUND_REPLICATES: u64 = 32;
/// Default cap on a cell's runs.
pub const DEFAULT_MAX_REPLICATES: u64 = 1024;

impl AdaptiveSettings {
    /// Validate `[adaptive]`; an error is `(key under adaptive., message)`.
    pub fn resolve(raw: &AdaptiveFile) -> Result<AdaptiveSettings, crate::param::ParamError> {
        let rr = raw.round_replicates.unwrap_or(DEFAULT_ROUND_REPLICATES);
        let max = raw.max_replicates.unwrap_or(DEFAULT_MAX_REPLICATES.max(rr));
        if rr == 0 {
            return err("round_replicates", "must be at least 1 (e.g. 32)".into());
        }
        if max < rr {
            return err(
                "max_replicates",
                format!("is {max}, below round_replicates = {rr}; make it at least {rr}"),
            );
        }
        if max > 1 << 32 {
            return err("max_replicates", format!("{max} exceeds 2^32"));
        }
        let rule = stop_rule(raw)?;
        let refine = refine(raw, rule)?;
        let prior = prior(raw, rule, max)?;
        Ok(AdaptiveSettings {
            round_replicates: rr,
            max_replicates: max,
            rule,
            refine,
            prior,
        })
    }

    /// The confidence sequence cells are decided with.
    pub fn sequence(&self) -> crate::stats::sequential::ConfidenceSequence {
        crate::stats::sequential::ConfidenceSequence::with_prior(
            self.rule.confidence(),
            self.prior[0],
            self.prior[1],
        )
        .expect("validated settings")
    }
}

/// An error at `adaptive.<k>`.
fn err<T>(k: &str, m: String) -> Result<T, crate::param::ParamError> {
    Err(crate::param::ParamError::new(format!("adaptive.{k}"), m))
}

/// The stopping rule: `decide` or `halfwidth`, exactly one.
fn stop_rule(raw: &AdaptiveFile) -> Result<StopRule, crate::param::ParamError> {
    let level = |k: &str, c: Option<f64>| -> Result<f64, crate::param::ParamError> {
        let c = c.unwrap_or(0.95);
        if c > 0.0 && c < 1.0 {
            Ok(c)
        } else {
            Err(crate::param::ParamError::new(
                format!("adaptive.{k}"),
                format!(
                    "must lie strictly between 0 and 1 (e.g. 0.95), got {}",
                    Num(c)
                ),
            ))
        }
    };
    Ok(match (&raw.decide, raw.halfwidth) {
        (Some(_), Some(_)) => {
            return err(
                "halfwidth",
                "give one stopping rule: `decide` or `halfwidth`, not both".into(),
            )
        }
        (None, None) => {
            return err(
                "decide",
                "an [adaptive] sweep needs a stopping rule: decide = { threshold = 0.05, confidence = 0.95 } or halfwidth = 0.02".into(),
            )
        }
        (Some(d), None) => {
            if raw.confidence.is_some() {
                return err(
                    "confidence",
                    "belongs to the halfwidth rule; with `decide`, write decide = { threshold = …, confidence = … }".into(),
                );
            }
            if !(d.threshold > 0.0 && d.threshold < 1.0) {
                return err(
                    "decide.threshold",
                    format!(
                        "a failure-rate threshold must lie strictly between 0 and 1 (e.g. 0.05), got {}",
                        Num(d.threshold)
                    ),
                );
            }
            StopRule::Decide {
                threshold: d.threshold,
                confidence: level("decide.confidence", d.confidence)?,
            }
        }
        (None, Some(h)) => {
            if !(h > 0.0 && h < 0.5) {
                return err(
                    "halfwidth",
                    format!("must lie strictly between 0 and 0.5 (e.g. 0.02), got {}", Num(h)),
                );
            }
            StopRule::Halfwidth {
                halfwidth: h,
                confidence: level("confidence", raw.confidence)?,
            }
        }
    })
}

/// A boundary search's refinement, checked against the rule.
fn refine(raw: &AdaptiveFile, rule: StopRule) -> Result<Option<Refine>, crate::param::ParamError> {
    Ok(match &raw.refine {
        None => None,
        Some(r) => {
            if !matches!(rule, StopRule::Decide { .. }) {
                return err(
                    "refine",
                    "a boundary search needs cells decided below or above a threshold: use decide = { threshold = … } with it".into(),
                );
            }
            if !(r.tolerance > 0.0 && r.tolerance.is_finite()) {
                return err(
                    "refine.tolerance",
                    format!(
                        "must be a positive width in the axis's unit, got {}",
                        Num(r.tolerance)
                    ),
                );
            }
            Some(Refine {
                axis: r.axis.clone(),
                tolerance: r.tolerance,
            })
        }
    })
}

/// The Beta prior: given, or by default one worth ten runs centred on the threshold (a
/// uniform one for the halfwidth rule). A given prior is worth a + b runs; one worth more
/// than a cell can ever get (`max_replicates`) swamps the data (its intervals shrink by
/// the prior alone, and at 10¹⁷ the mixture's log-Beta difference loses every digit, so a
/// cell was decided after one round with a zero-width interval): refused.
fn prior(
    raw: &AdaptiveFile,
    rule: StopRule,
    max: u64,
) -> Result<[f64; 2], crate::param::ParamError> {
    Ok(match (raw.prior, rule) {
        (Some(p), _) => {
            if !p.iter().all(|v| *v > 0.0 && v.is_finite()) {
                return err(
                    "prior",
                    format!("a Beta prior needs two positive numbers [a, b], got {p:?}"),
                );
            }
            if p[0] + p[1] > max as f64 {
                return err(
                    "prior",
                    format!(
                        "[{}, {}] is worth a + b = {} runs, more than a cell can get (max_replicates = {max}): it would decide cells by the prior, not the runs; keep a + b at most {max} (the default prior is worth 10)",
                        crate::text::Num(p[0]),
                        crate::text::Num(p[1]),
                        crate::text::Num(p[0] + p[1])
                    ),
                );
            }
            p
        }
        (None, StopRule::Decide { threshold, .. }) => [10.0 * threshold, 10.0 * (1.0 - threshold)],
        (None, StopRule::Halfwidth { .. }) => [1.0, 1.0],
    })
}
