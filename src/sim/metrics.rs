//! Per-run metrics, accumulated on the fly (MODEL.md §8): nothing of the trajectory is kept.

use crate::numeric::Real;
use serde::{Deserialize, Serialize};

/// Why a run failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureReason {
    /// A state component became NaN or infinite.
    NonFiniteState,
    /// The control-point error exceeded `e_fail` at some t ≥ t_skip.
    ErrorExceeded,
}

impl FailureReason {
    /// The label stored in outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            FailureReason::NonFiniteState => "non_finite_state",
            FailureReason::ErrorExceeded => "error_exceeded",
        }
    }
}

/// The metrics of one run. Error metrics are over the scoring window `[t_skip, T]` sampled at
/// every integration step, from the true state; a failed run's metrics cover what was simulated
/// (NaN where the window was never reached).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// RMS of `e(t) = |ξ(t) − ξr(t)|` over the window, m.
    pub rms_error: f64,
    /// Max of e over the window, m.
    pub max_error: f64,
    /// e at the last simulated time (T for a run that did not stop early), m.
    pub final_error: f64,
    /// Whether the run failed.
    pub failed: bool,
    /// Why, if it failed.
    pub failure_reason: Option<FailureReason>,
    /// When the failure was detected, s (for `persist`, the end of the first failing window).
    pub failure_time_s: Option<f64>,
    /// Whether the failure's first failing window began at the rule's first scored instant
    /// (t_skip for `exceed` and `persist`): a start-up transient rather than a loss of
    /// tracking, perhaps. False for a run that did not fail by its error.
    #[serde(default)]
    pub failed_at_start: bool,
    /// The failure margin `g` of the run's rule ([`super::failure`]), m: ≤ 0 when it fails;
    /// for a run stopped at its failure, the margin then; −∞ for a non-finite state; NaN when
    /// no scored instant was reached.
    #[serde(default = "nan")]
    pub margin_m: f64,
    /// Peak applied |τi| over the run (after saturation), N·m; NaN on the reduced plant.
    pub peak_torque_nm: f64,
    /// Time average of (|τ1| + |τ2|)/2 applied, over the simulated steps, N·m; NaN on the
    /// reduced plant.
    pub mean_abs_torque_nm: f64,
    /// Fraction of controller updates whose command was clipped on at least one side.
    pub saturated_fraction: f64,
    /// Fraction of window steps with `|θ̇| > icr_min_rate` and `x_ICR = −ẏ/θ̇` outside `[−b, a]`.
    pub icr_outside_fraction: f64,
    /// The law's counters, in [`crate::control::Controller::COUNTERS`]' order (DFL's: the
    /// updates that hit its |η1| ≥ η_min guard); unused entries 0.
    pub counters: [u64; crate::control::MAX_COUNTERS],
    /// Simulated time, s (T unless the run stopped early).
    pub simulated_s: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// How the loop judged a run: its failure (if any, with the time it was detected), whether the
/// failing window began at the rule's first instant, and the margin of the rule.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Verdict {
    pub failure: Option<(FailureReason, f64)>,
    pub at_start: bool,
    pub margin_m: f64,
}

/// The on-the-fly accumulator behind [`RunMetrics`], for one run (`T = f64`) or a batch's
/// lanes: per-lane sums, extremes and counts (counts as exact `f64`s, < 2⁵³), and the step
/// counts every lane shares (lanes step together; a finished lane's metrics are read off at its
/// end, so what accumulates in its lane afterwards is never read). Branch-free, so a batch
/// updates all its lanes with a few vector operations per step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MetricsAccumulator<T = f64> {
    sum_sq: T,
    max_e: T,
    last_e: T,
    icr_out: T,
    peak_tau: T,
    sum_abs_tau: T,
    saturated: T,
    n_window: u64,
    n_tau: u64,
    updates: u64,
    icr_a: T,
    icr_b: T,
    icr_min_rate: T,
}

impl<T: Real> MetricsAccumulator<T> {
    /// Per lane: the plant's `a`, `b` (m) and the ICR metric's minimum yaw rate (rad/s).
    pub(crate) fn new(a_m: T, b_m: T, icr_min_rate: T) -> Self {
        let zero = T::splat(0.0);
        MetricsAccumulator {
            sum_sq: zero,
            max_e: T::splat(f64::NAN),
            last_e: T::splat(f64::NAN),
            icr_out: zero,
            peak_tau: zero,
            sum_abs_tau: zero,
            saturated: zero,
            n_window: 0,
            n_tau: 0,
            updates: 0,
            icr_a: a_m,
            icr_b: b_m,
            icr_min_rate,
        }
    }

    /// Error at a step; `in_window` when t ≥ t_skip. `vy_body` and `omega` feed the ICR metric.
    #[inline(always)]
    pub(crate) fn error(&mut self, e: T, in_window: bool, vy_body: T, omega: T) {
        self.last_e = e;
        if in_window {
            self.sum_sq += e * e;
            self.n_window += 1;
            // An unset max starts as NaN; a NaN error never replaces a max (as `f64::max`).
            self.max_e = T::select(
                self.max_e.is_nan(),
                e,
                T::select(e.gt(self.max_e), e, self.max_e),
            );
            let x_icr = -vy_body / omega;
            let turning = omega.abs().gt(self.icr_min_rate);
            let inside = x_icr.ge(-self.icr_b) & x_icr.le(self.icr_a);
            self.icr_out += T::select(turning & !inside, T::splat(1.0), T::splat(0.0));
        }
    }

    /// The torque applied over a step.
    #[inline(always)]
    pub(crate) fn torque(&mut self, tau: &[T; 2]) {
        let (a, b) = (tau[0].abs(), tau[1].abs());
        // As `peak.max(a).max(b)` (the peak starts at 0 and is never NaN).
        let peak = T::select(a.gt(self.peak_tau), a, self.peak_tau);
        self.peak_tau = T::select(b.gt(peak), b, peak);
        self.sum_abs_tau += (a + b) * 0.5;
        self.n_tau += 1;
    }

    /// A controller update, saturated on at least one side in the lanes of `saturated`.
    #[inline(always)]
    pub(crate) fn update(&mut self, saturated: T::Mask) {
        self.updates += 1;
        self.saturated += T::select(saturated, T::splat(1.0), T::splat(0.0));
    }

    /// Lane `lane`'s largest scored error so far (NaN before the window).
    pub(crate) fn max_error(&self, lane: usize) -> f64 {
        self.max_e.lane(lane)
    }

    /// Lane `lane`'s metrics now.
    pub(crate) fn finish(
        &self,
        lane: usize,
        torque_applies: bool,
        verdict: Verdict,
        counters: [u64; crate::control::MAX_COUNTERS],
        simulated_s: f64,
    ) -> RunMetrics {
        let failure = verdict.failure;
        let frac = |a: f64, b: u64| {
            if b == 0 {
                f64::NAN
            } else {
                a / b as f64
            }
        };
        RunMetrics {
            rms_error: frac(self.sum_sq.lane(lane), self.n_window).sqrt(),
            max_error: self.max_e.lane(lane),
            final_error: self.last_e.lane(lane),
            failed: failure.is_some(),
            failure_reason: failure.map(|f| f.0),
            failure_time_s: failure.map(|f| f.1),
            failed_at_start: verdict.at_start && failure.is_some(),
            margin_m: verdict.margin_m,
            peak_torque_nm: if torque_applies {
                self.peak_tau.lane(lane)
            } else {
                f64::NAN
            },
            mean_abs_torque_nm: if torque_applies {
                frac(self.sum_abs_tau.lane(lane), self.n_tau)
            } else {
                f64::NAN
            },
            saturated_fraction: frac(self.saturated.lane(lane), self.updates),
            icr_outside_fraction: frac(self.icr_out.lane(lane), self.n_window),
            counters,
            simulated_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pass() -> Verdict {
        Verdict {
            failure: None,
            at_start: false,
            margin_m: 0.5,
        }
    }

    #[test]
    fn rms_and_max_use_only_the_window() {
        let mut m = MetricsAccumulator::<f64>::new(0.37, 0.55, 1e-3);
        m.error(10.0, false, 0.0, 0.0);
        m.error(3.0, true, 0.0, 0.0);
        m.error(4.0, true, 0.0, 0.0);
        let r = m.finish(0, true, pass(), [0; 4], 1.0);
        assert!((r.rms_error - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(r.max_error, 4.0);
        assert_eq!(r.final_error, 4.0);
        assert!(!r.failed);
    }

    #[test]
    fn icr_outside_counts_only_turning_steps_out_of_range() {
        let mut m = MetricsAccumulator::<f64>::new(0.37, 0.55, 1e-3);
        m.error(0.0, true, -0.18 * 1.0, 1.0); // x_ICR = 0.18: inside
        m.error(0.0, true, -0.5, 1.0); // x_ICR = 0.5 > a: outside
        m.error(0.0, true, 1.0, 1e-6); // not turning
        m.error(0.0, true, 0.6, 1.0); // x_ICR = -0.6 < -b: outside
        let r = m.finish(0, true, pass(), [0; 4], 1.0);
        assert_eq!(r.icr_outside_fraction, 0.5);
    }

    #[test]
    fn torque_statistics() {
        let mut m = MetricsAccumulator::<f64>::new(0.37, 0.55, 1e-3);
        m.torque(&[10.0, -30.0]);
        m.torque(&[0.0, 0.0]);
        m.update(true);
        m.update(false);
        let r = m.finish(
            0,
            true,
            Verdict {
                failure: Some((FailureReason::ErrorExceeded, 7.0)),
                at_start: false,
                margin_m: -1.0,
            },
            [3, 0, 0, 0],
            7.0,
        );
        assert_eq!(r.peak_torque_nm, 30.0);
        assert_eq!(r.mean_abs_torque_nm, 10.0);
        assert_eq!(r.saturated_fraction, 0.5);
        assert!(r.failed && r.failure_reason == Some(FailureReason::ErrorExceeded));
        assert!(m
            .finish(0, false, pass(), [0; 4], 1.0)
            .peak_torque_nm
            .is_nan());
    }
}
