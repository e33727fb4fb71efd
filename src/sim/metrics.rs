//! Per-run metrics, accumulated on the fly (MODEL.md §8): nothing of the trajectory is kept.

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
    /// When the failure was detected, s.
    pub failure_time_s: Option<f64>,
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

/// The on-the-fly accumulator behind [`RunMetrics`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct MetricsAccumulator {
    sum_sq: f64,
    n_window: u64,
    max_e: f64,
    last_e: f64,
    icr_out: u64,
    peak_tau: f64,
    sum_abs_tau: f64,
    n_tau: u64,
    updates: u64,
    saturated: u64,
    icr_a: f64,
    icr_b: f64,
    icr_min_rate: f64,
}

impl MetricsAccumulator {
    pub(crate) fn new(a_m: f64, b_m: f64, icr_min_rate: f64) -> Self {
        MetricsAccumulator {
            sum_sq: 0.0,
            n_window: 0,
            max_e: f64::NAN,
            last_e: f64::NAN,
            icr_out: 0,
            peak_tau: 0.0,
            sum_abs_tau: 0.0,
            n_tau: 0,
            updates: 0,
            saturated: 0,
            icr_a: a_m,
            icr_b: b_m,
            icr_min_rate,
        }
    }

    /// Error at a step; `in_window` when t ≥ t_skip. `vy_body` and `omega` feed the ICR metric.
    #[inline(always)]
    pub(crate) fn error(&mut self, e: f64, in_window: bool, vy_body: f64, omega: f64) {
        self.last_e = e;
        if in_window {
            self.sum_sq += e * e;
            self.n_window += 1;
            // `max` ignores NaN on one side; an unset max starts as NaN.
            self.max_e = if self.max_e.is_nan() {
                e
            } else {
                self.max_e.max(e)
            };
            if omega.abs() > self.icr_min_rate {
                let x_icr = -vy_body / omega;
                if !(x_icr >= -self.icr_b && x_icr <= self.icr_a) {
                    self.icr_out += 1;
                }
            }
        }
    }

    #[inline(always)]
    pub(crate) fn torque(&mut self, tau: &[f64; 2]) {
        let (a, b) = (tau[0].abs(), tau[1].abs());
        self.peak_tau = self.peak_tau.max(a).max(b);
        self.sum_abs_tau += 0.5 * (a + b);
        self.n_tau += 1;
    }

    #[inline(always)]
    pub(crate) fn update(&mut self, saturated: bool) {
        self.updates += 1;
        self.saturated += saturated as u64;
    }

    pub(crate) fn finish(
        &self,
        torque_applies: bool,
        failure: Option<(FailureReason, f64)>,
        counters: [u64; crate::control::MAX_COUNTERS],
        simulated_s: f64,
    ) -> RunMetrics {
        let frac = |a: u64, b: u64| {
            if b == 0 {
                f64::NAN
            } else {
                a as f64 / b as f64
            }
        };
        RunMetrics {
            rms_error: if self.n_window == 0 {
                f64::NAN
            } else {
                (self.sum_sq / self.n_window as f64).sqrt()
            },
            max_error: self.max_e,
            final_error: self.last_e,
            failed: failure.is_some(),
            failure_reason: failure.map(|f| f.0),
            failure_time_s: failure.map(|f| f.1),
            peak_torque_nm: if torque_applies {
                self.peak_tau
            } else {
                f64::NAN
            },
            mean_abs_torque_nm: if torque_applies {
                frac_f(self.sum_abs_tau, self.n_tau)
            } else {
                f64::NAN
            },
            saturated_fraction: frac(self.saturated, self.updates),
            icr_outside_fraction: frac(self.icr_out, self.n_window),
            counters,
            simulated_s,
        }
    }
}

fn frac_f(a: f64, n: u64) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        a / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_and_max_use_only_the_window() {
        let mut m = MetricsAccumulator::new(0.37, 0.55, 1e-3);
        m.error(10.0, false, 0.0, 0.0);
        m.error(3.0, true, 0.0, 0.0);
        m.error(4.0, true, 0.0, 0.0);
        let r = m.finish(true, None, [0; 4], 1.0);
        assert!((r.rms_error - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(r.max_error, 4.0);
        assert_eq!(r.final_error, 4.0);
        assert!(!r.failed);
    }

    #[test]
    fn icr_outside_counts_only_turning_steps_out_of_range() {
        let mut m = MetricsAccumulator::new(0.37, 0.55, 1e-3);
        m.error(0.0, true, -0.18 * 1.0, 1.0); // x_ICR = 0.18: inside
        m.error(0.0, true, -0.5, 1.0); // x_ICR = 0.5 > a: outside
        m.error(0.0, true, 1.0, 1e-6); // not turning
        m.error(0.0, true, 0.6, 1.0); // x_ICR = -0.6 < -b: outside
        let r = m.finish(true, None, [0; 4], 1.0);
        assert_eq!(r.icr_outside_fraction, 0.5);
    }

    #[test]
    fn torque_statistics() {
        let mut m = MetricsAccumulator::new(0.37, 0.55, 1e-3);
        m.torque(&[10.0, -30.0]);
        m.torque(&[0.0, 0.0]);
        m.update(true);
        m.update(false);
        let r = m.finish(
            true,
            Some((FailureReason::ErrorExceeded, 7.0)),
            [3, 0, 0, 0],
            7.0,
        );
        assert_eq!(r.peak_torque_nm, 30.0);
        assert_eq!(r.mean_abs_torque_nm, 10.0);
        assert_eq!(r.saturated_fraction, 0.5);
        assert!(r.failed && r.failure_reason == Some(FailureReason::ErrorExceeded));
        assert!(m.finish(false, None, [0; 4], 1.0).peak_torque_nm.is_nan());
    }
}
