//! Which excursions of the control-point error e(t) count as a failure, and the failure
//! margin `g` of each rule: a signal-temporal-logic (STL) formula over e(t) and its
//! quantitative robustness (Donzé & Maler 2010, as S-TaLiRo, Breach and RTAMT compute it),
//! sampled at every integration step. `g ≤ 0` exactly when the rule fails (`g < 0` but for a
//! sample exactly at `e_fail`), so subset simulation and CMA-ES search any rule unchanged.
//!
//! | rule | fails when | STL | margin `g` |
//! |---|---|---|---|
//! | `exceed` (default, the paper's) | e > e_fail at some t ∈ [t_skip, T] | □\[t_skip, T\] (e < e_fail) | e_fail − max_{t ∈ [t_skip, T]} e(t) |
//! | `persist` | e > e_fail throughout some [t, t + P] ⊂ [t_skip, T] | □\[t_skip, T − P\] ◇\[0, P\] (e < e_fail) | e_fail − max_t min_{s ∈ [t, t + P]} e(s) |
//! | `window` | e > e_fail at some t ∈ [t_from, t_to] | □\[t_from, t_to\] (e < e_fail) | e_fail − max_{t ∈ [t_from, t_to]} e(t) |
//!
//! `persist` ignores a start-up transient shorter than P and an excursion cut off by the
//! horizon: the windows [t, t + P] lie inside [t_skip, T] (the bounded-horizon convention
//! for a finite trace), so P is at most T − t_skip. P is a whole number of steps, k = P/h
//! rounded: a window holds k + 1 samples. A window's instants are whole steps (the first at or
//! after t_from, the last at or before t_to). A NaN error counts as +∞ (a state that is no
//! longer finite fails anyway, with g = −∞).

use crate::param::ParamError;
use crate::text::Num;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The failure rule of `[metrics]` (`failure = "exceed" | "persist" | "window"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum FailureRule {
    /// e > e_fail at any scored instant (MODEL.md §8; the paper's).
    #[default]
    Exceed,
    /// e > e_fail continuously for `persist_s` seconds within the scoring window.
    Persist {
        /// How long an excursion must last to count, s (> 0, a whole number of steps after
        /// rounding, at most `horizon_s − t_skip_s`).
        persist_s: f64,
    },
    /// e > e_fail at any instant of `[t_from_s, t_to_s]` (0 ≤ t_from ≤ t_to ≤ T).
    Window { t_from_s: f64, t_to_s: f64 },
}

impl FailureRule {
    /// The name an experiment file uses.
    pub fn name(&self) -> &'static str {
        match self {
            FailureRule::Exceed => "exceed",
            FailureRule::Persist { .. } => "persist",
            FailureRule::Window { .. } => "window",
        }
    }

    pub fn is_exceed(&self) -> bool {
        matches!(self, FailureRule::Exceed)
    }

    /// The rule's samples for a run of `steps` steps of `step_s` scored from step `skip`,
    /// checked; errors name `metrics.<key>`.
    pub fn steps(
        &self,
        step_s: f64,
        steps: u64,
        skip: u64,
        horizon_s: f64,
        t_skip_s: f64,
    ) -> Result<RuleSteps, ParamError> {
        match *self {
            FailureRule::Exceed => Ok(RuleSteps {
                from: skip,
                to: steps,
                k: 0,
            }),
            FailureRule::Persist { persist_s } => {
                let room = horizon_s - t_skip_s;
                if !(persist_s.is_finite() && persist_s > 0.0) {
                    return Err(ParamError::new(
                        "metrics.persist_s",
                        format!(
                            "must be a positive number of seconds, got {}",
                            Num(persist_s)
                        ),
                    ));
                }
                let k = (persist_s / step_s).round();
                if k < 1.0 || skip + k as u64 > steps {
                    return Err(ParamError::new(
                        "metrics.persist_s",
                        format!(
                            "{} s must span at least one step ({} s) and fit in the scoring window (horizon_s − t_skip_s = {} s)",
                            Num(persist_s),
                            Num(step_s),
                            Num(room)
                        ),
                    ));
                }
                Ok(RuleSteps {
                    from: skip,
                    to: steps,
                    k: k as u64,
                })
            }
            FailureRule::Window { t_from_s, t_to_s } => {
                if !(t_from_s.is_finite()
                    && t_from_s >= 0.0
                    && t_from_s <= t_to_s
                    && t_to_s <= horizon_s)
                {
                    return Err(ParamError::new(
                        "metrics.t_from_s",
                        format!(
                            "the window [t_from_s, t_to_s] = [{}, {}] must satisfy 0 ≤ t_from_s ≤ t_to_s ≤ horizon_s = {}",
                            Num(t_from_s),
                            Num(t_to_s),
                            Num(horizon_s)
                        ),
                    ));
                }
                let from = ((t_from_s / step_s) - 1e-9).ceil().max(0.0) as u64;
                let to = (((t_to_s / step_s) + 1e-9).floor() as u64).min(steps);
                if from > to {
                    return Err(ParamError::new(
                        "metrics.t_to_s",
                        format!(
                            "the window [{}, {}] s holds no step of {} s; widen it",
                            Num(t_from_s),
                            Num(t_to_s),
                            Num(step_s)
                        ),
                    ));
                }
                Ok(RuleSteps { from, to, k: 0 })
            }
        }
    }
}

/// A rule in steps: windows of `k + 1` consecutive samples, each inside steps `[from, to]`;
/// the rule fails when every sample of some window exceeds e_fail.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RuleSteps {
    pub from: u64,
    pub to: u64,
    pub k: u64,
}

/// One run's rule evaluated on the fly: the sliding minimum of e over the last `k + 1` samples
/// (a monotone deque, O(1) amortised per step) and the largest such minimum so far.
#[derive(Clone, Debug)]
pub struct RuleMonitor {
    steps: RuleSteps,
    e_fail: f64,
    /// (step, e) with e increasing from front to back: the front is the window's minimum.
    window: VecDeque<(u64, f64)>,
    /// max over complete windows of their minimum; NaN before the first.
    worst: f64,
}

impl RuleMonitor {
    pub fn new(steps: RuleSteps, e_fail: f64) -> RuleMonitor {
        RuleMonitor {
            steps,
            e_fail,
            window: VecDeque::with_capacity(steps.k as usize + 1),
            worst: f64::NAN,
        }
    }

    /// The error `e` at step `i` (steps come in order). `Some(at_start)` when a window ending
    /// here fails (every sample above e_fail), `at_start` when that window begins at the rule's
    /// first sample (a start-up transient?); `None` otherwise.
    #[inline]
    pub fn step(&mut self, i: u64, e: f64) -> Option<bool> {
        let RuleSteps { from, to, k } = self.steps;
        if i < from || i > to {
            return None;
        }
        let v = if e.is_nan() { f64::INFINITY } else { e };
        while self.window.back().is_some_and(|b| b.1 >= v) {
            self.window.pop_back();
        }
        self.window.push_back((i, v));
        while self.window.front().is_some_and(|f| f.0 + k < i) {
            self.window.pop_front();
        }
        if i < from + k {
            return None;
        }
        let min = self.window.front().map_or(v, |f| f.1);
        if !(min <= self.worst) {
            self.worst = min;
        }
        (!(min <= self.e_fail)).then_some(i - k == from)
    }

    /// The margin `g = e_fail − max over windows of their minimum` (NaN before any window).
    pub fn margin(&self) -> f64 {
        self.e_fail - self.worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The robustness by its definition, window by window (O(n·k)): the independent reference.
    fn brute(e: &[f64], s: RuleSteps, e_fail: f64) -> (bool, f64) {
        let mut worst = f64::NEG_INFINITY;
        let mut any = false;
        let mut start = s.from;
        while start + s.k <= s.to.min(e.len() as u64 - 1) {
            let w = &e[start as usize..=(start + s.k) as usize];
            let min = w.iter().copied().fold(f64::INFINITY, f64::min);
            worst = worst.max(min);
            any = true;
            start += 1;
        }
        let failed = worst > e_fail;
        (failed, if any { e_fail - worst } else { f64::NAN })
    }

    fn monitor(e: &[f64], s: RuleSteps, e_fail: f64) -> (bool, f64, Option<bool>) {
        let mut m = RuleMonitor::new(s, e_fail);
        let mut first = None;
        for (i, &x) in e.iter().enumerate() {
            if let Some(at) = m.step(i as u64, x) {
                first.get_or_insert(at);
            }
        }
        (first.is_some(), m.margin(), first)
    }

    proptest! {
        /// On random traces: the monitor's margin equals the window-by-window robustness bit
        /// for bit, it fails exactly when some window's every sample exceeds e_fail, and then
        /// its margin is negative (positive or zero when it holds).
        #[test]
        fn the_monitor_is_the_stl_robustness(
            e in proptest::collection::vec(0.0f64..2.0, 2..200),
            from in 0u64..50,
            k in 0u64..30,
        ) {
            let to = e.len() as u64 - 1;
            prop_assume!(from + k <= to);
            let s = RuleSteps { from, to, k };
            let (failed, margin, _) = monitor(&e, s, 1.0);
            let (bf, bm) = brute(&e, s, 1.0);
            prop_assert_eq!(failed, bf);
            prop_assert_eq!(margin.to_bits(), bm.to_bits());
            let consistent = if failed { margin < 0.0 } else { margin >= 0.0 };
            prop_assert!(consistent, "failed {} with margin {}", failed, margin);
        }
    }

    /// A start-up transient: e is 3 at the first scored sample and then small. `exceed` fails
    /// there (flagged at the start), `persist` over 3 steps does not, and its margin is the
    /// distance of the worst 4-sample window's minimum from e_fail.
    #[test]
    fn persist_ignores_a_short_transient_and_exceed_flags_it() {
        let e = [5.0, 3.0, 0.2, 0.1, 0.1, 0.3, 0.1];
        let exceed = RuleSteps {
            from: 1,
            to: 6,
            k: 0,
        };
        assert_eq!(monitor(&e, exceed, 1.0), (true, 1.0 - 3.0, Some(true)));
        let persist = RuleSteps {
            from: 1,
            to: 6,
            k: 3,
        };
        let (failed, g, _) = monitor(&e, persist, 1.0);
        assert!(!failed);
        assert_eq!(g, 1.0 - 0.1); // windows' minima: 0.1, 0.1, 0.1
                                  // A long excursion later fails persist, not at the start.
        let late = [0.1, 0.1, 1.5, 1.6, 1.7, 1.8, 0.1];
        assert_eq!(monitor(&late, persist, 1.0).2, Some(false));
    }

    #[test]
    fn bad_rules_name_their_key() {
        let p = |persist_s| FailureRule::Persist { persist_s }.steps(0.005, 8000, 1000, 40.0, 5.0);
        assert_eq!(
            p(2.0).unwrap(),
            RuleSteps {
                from: 1000,
                to: 8000,
                k: 400
            }
        );
        assert_eq!(p(0.0).unwrap_err().param, "metrics.persist_s");
        assert_eq!(p(36.0).unwrap_err().param, "metrics.persist_s");
        assert_eq!(p(35.0).unwrap().k, 7000);
        let w = |a, b| {
            FailureRule::Window {
                t_from_s: a,
                t_to_s: b,
            }
            .steps(0.005, 8000, 1000, 40.0, 5.0)
        };
        assert_eq!(
            w(10.0, 20.0).unwrap(),
            RuleSteps {
                from: 2000,
                to: 4000,
                k: 0
            }
        );
        assert_eq!(w(20.0, 10.0).unwrap_err().param, "metrics.t_from_s");
        assert_eq!(w(10.0, 41.0).unwrap_err().param, "metrics.t_from_s");
    }
}
