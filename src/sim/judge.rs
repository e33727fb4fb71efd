//! The failure verdicts of a batch as its loop steps: the rule of each lane
//! ([`super::failure`]) applied to its error e(t), the first failure's time and reason, and
//! the margin. Apart from the rules because it reads a prepared run's rule and threshold.

use super::config::PreparedRun;
use super::failure::RuleMonitor;
use super::metrics::{FailureReason, Verdict};
use crate::numeric::Real;

/// The failure verdicts of a batch's lanes as the loop steps: the default rule is one vector
/// comparison `e > e_fail` per scored step; any other rule (in any lane) runs a
/// [`RuleMonitor`] per lane, stepped even after a failure so that the margin covers the whole
/// trace.
pub(crate) struct Judge<T: Real> {
    monitors: Option<Vec<RuleMonitor>>,
    e_fail: T,
    skip: u64,
    failure: Vec<Option<(FailureReason, f64)>>,
    at_start: Vec<bool>,
}

impl<T: Real> Judge<T> {
    pub(crate) fn new(runs: &[&PreparedRun], skip: u64) -> Judge<T> {
        let monitors = runs
            .iter()
            .any(|r| !r.config.metrics.failure.is_exceed())
            .then(|| {
                runs.iter()
                    .map(|r| RuleMonitor::new(r.rule, r.config.metrics.e_fail_m))
                    .collect()
            });
        Judge {
            monitors,
            e_fail: T::from_fn(|l| runs[l].config.metrics.e_fail_m),
            skip,
            failure: vec![None; runs.len()],
            at_start: vec![false; runs.len()],
        }
    }

    /// Every live lane's error `e` at step `i` (time `t`), `in_window` from t_skip on; `live`
    /// says which lanes still run.
    #[inline(always)]
    pub(crate) fn observe(
        &mut self,
        i: u64,
        in_window: bool,
        e: T,
        t: f64,
        live: impl Fn(usize) -> bool,
    ) {
        match self.monitors.as_mut() {
            None => {
                if !in_window {
                    return;
                }
                // `!(e <= e_fail)`: a NaN error exceeds.
                let within = e.le(self.e_fail);
                for l in 0..self.failure.len() {
                    if self.failure[l].is_none() && !T::mask_lane(within, l) && live(l) {
                        self.failure[l] = Some((FailureReason::ErrorExceeded, t));
                        self.at_start[l] = i == self.skip;
                    }
                }
            }
            Some(m) => {
                for (l, m) in m.iter_mut().enumerate() {
                    if !live(l) {
                        continue;
                    }
                    if let (Some(first), None) = (m.step(i, e.lane(l)), self.failure[l]) {
                        self.failure[l] = Some((FailureReason::ErrorExceeded, t));
                        self.at_start[l] = first;
                    }
                }
            }
        }
    }

    /// Lane `l`'s state stopped being finite at time `t` (a failure unless it had failed).
    pub(crate) fn non_finite(&mut self, l: usize, t: f64) {
        self.failure[l].get_or_insert((FailureReason::NonFiniteState, t));
    }

    #[inline(always)]
    pub(crate) fn failed(&self, l: usize) -> bool {
        self.failure[l].is_some()
    }

    /// Lane `l`'s verdict now, with its largest scored error `max_error`: the margin is −∞
    /// when the state itself failed, else the rule's (e_fail − max error for `exceed`).
    pub(crate) fn verdict(&self, l: usize, max_error: f64) -> Verdict {
        let margin_m = match (&self.monitors, self.failure[l]) {
            (_, Some((FailureReason::NonFiniteState, _))) => f64::NEG_INFINITY,
            (Some(m), _) => m[l].margin(),
            (None, _) => self.e_fail.lane(l) - max_error,
        };
        Verdict {
            failure: self.failure[l],
            at_start: self.at_start[l],
            margin_m,
        }
    }
}
