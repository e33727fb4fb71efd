//! Statistics for summary tables: Wilson score intervals, quantiles, and a t interval for the
//! mean. All intervals are two-sided 95 %.

/// z for a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval for `k` successes in `n` trials at normal quantile `z`.
/// Returns `(NaN, NaN)` for `n = 0`.
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (lo, hi) = wilson_at(k as f64 / n as f64, n, z);
    // Clamp rounding at the ends (k = 0 gives exactly 0, k = n exactly 1).
    let lo = if k == 0 { 0.0 } else { lo.max(0.0) };
    let hi = if k == n { 1.0 } else { hi.min(1.0) };
    (lo, hi)
}

/// The Wilson score interval around an observed rate `p` after `n` trials (unclamped).
pub fn wilson_at(p: f64, n: u64, z: f64) -> (f64, f64) {
    let n_f = n as f64;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    (centre - half, centre + half)
}

/// The standard normal quantile Φ⁻¹(q), 0 < q < 1 (P. J. Acklam's rational approximation,
/// relative error below 1.2·10⁻⁹: ample for interval widths).
pub fn normal_quantile(q: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        let t = (-2.0 * q.ln()).sqrt();
        (((((C[0] * t + C[1]) * t + C[2]) * t + C[3]) * t + C[4]) * t + C[5])
            / ((((D[0] * t + D[1]) * t + D[2]) * t + D[3]) * t + 1.0)
    };
    if q < 0.02425 {
        tail(q)
    } else if q > 1.0 - 0.02425 {
        -tail(1.0 - q)
    } else {
        let u = q - 0.5;
        let r = u * u;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * u
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Quantile `q ∈ [0, 1]` of sorted data by linear interpolation between order statistics
/// (Hyndman–Fan type 7: numpy's and pandas' default). NaN for empty data.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * q;
            let i = h.floor() as usize;
            let j = (i + 1).min(n - 1);
            sorted[i] + (h - i as f64) * (sorted[j] - sorted[i])
        }
    }
}

/// Two-sided 97.5 % quantile of Student's t with `dof` degrees of freedom: exact table to 30,
/// Cornish–Fisher expansion beyond (error < 1e-4 there).
pub fn t975(dof: u64) -> f64 {
    const TABLE: [f64; 30] = [
        12.706_204_736,
        4.302_652_730,
        3.182_446_305,
        2.776_445_105,
        2.570_581_836,
        2.446_911_851,
        2.364_624_252,
        2.306_004_135,
        2.262_157_163,
        2.228_138_852,
        2.200_985_160,
        2.178_812_830,
        2.160_368_656,
        2.144_786_688,
        2.131_449_546,
        2.119_905_299,
        2.109_815_578,
        2.100_922_040,
        2.093_024_054,
        2.085_963_447,
        2.079_613_845,
        2.073_873_068,
        2.068_657_610,
        2.063_898_562,
        2.059_538_553,
        2.055_529_439,
        2.051_830_516,
        2.048_407_142,
        2.045_229_642,
        2.042_272_456,
    ];
    match dof {
        0 => f64::NAN,
        1..=30 => TABLE[dof as usize - 1],
        _ => {
            let z = Z95;
            let v = dof as f64;
            let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
            z + (z3 + z) / (4.0 * v)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
        }
    }
}

/// Mean and its 95 % t interval `(mean, lo, hi)`; the interval is NaN for fewer than 2 values.
pub fn mean_interval(values: &[f64]) -> (f64, f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = t975(n as u64 - 1) * (var / n as f64).sqrt();
    (mean, mean - half, mean + half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_values() {
        // 5/50: (0.0434758, 0.2136023). The endpoints are the roots π of the score equation
        // (p̂ − π)² = z² π (1 − π) / n, checked directly as well.
        let (lo, hi) = wilson(5, 50, Z95);
        assert!(
            (lo - 0.043_475_8).abs() < 1e-6 && (hi - 0.213_602_3).abs() < 1e-6,
            "{lo} {hi}"
        );
        for pi in [lo, hi] {
            let lhs = (0.1 - pi).powi(2);
            let rhs = Z95 * Z95 * pi * (1.0 - pi) / 50.0;
            assert!((lhs - rhs).abs() < 1e-14, "{lhs} vs {rhs}");
        }
        // k = 0: the upper end is z²/(n + z²) in closed form.
        let (lo, hi) = wilson(0, 20, Z95);
        assert_eq!(lo, 0.0);
        assert!((hi - Z95 * Z95 / (20.0 + Z95 * Z95)).abs() < 1e-15, "{hi}");
        let (lo, hi) = wilson(20, 20, Z95);
        assert!((lo - 0.838_874_9).abs() < 1e-6 && hi == 1.0, "{lo}");
        assert!(wilson(0, 0, Z95).0.is_nan());
    }

    #[test]
    fn normal_quantile_matches_known_values() {
        // Φ⁻¹ at 0.975, 0.995, 0.5 and a far tail (tables; R's qnorm).
        assert!((normal_quantile(0.975) - Z95).abs() < 1e-8);
        assert!((normal_quantile(0.995) - 2.575_829_303_548_901).abs() < 1e-8);
        assert_eq!(normal_quantile(0.5), 0.0);
        assert!((normal_quantile(1e-6) + 4.753_424_308_822_899).abs() < 1e-7);
    }

    #[test]
    fn wilson_is_symmetric() {
        for (k, n) in [(3u64, 17u64), (40, 100), (1, 1000)] {
            let (a, b) = wilson(k, n, Z95);
            let (c, d) = wilson(n - k, n, Z95);
            assert!((a - (1.0 - d)).abs() < 1e-12 && (b - (1.0 - c)).abs() < 1e-12);
        }
    }

    #[test]
    fn quantiles_match_numpy() {
        // numpy.quantile([1, 2, 3, 4, 10], q) with the default linear method.
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(quantile_sorted(&v, 0.5), 3.0);
        assert!((quantile_sorted(&v, 0.95) - 8.8).abs() < 1e-12);
        assert!((quantile_sorted(&v, 0.1) - 1.4).abs() < 1e-12);
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
        assert_eq!(quantile_sorted(&v, 1.0), 10.0);
        assert!(quantile_sorted(&[], 0.5).is_nan());
    }

    #[test]
    fn t_quantiles() {
        assert!((t975(1) - 12.706).abs() < 1e-3);
        assert!((t975(30) - 2.0423).abs() < 1e-4);
        // scipy.stats.t.ppf(0.975, [31, 60, 120, 1000])
        for (dof, want) in [
            (31u64, 2.039_513_4),
            (60, 2.000_297_8),
            (120, 1.979_930_4),
            (1000, 1.962_339_1),
        ] {
            assert!(
                (t975(dof) - want).abs() < 1e-4,
                "{dof}: {} vs {want}",
                t975(dof)
            );
        }
    }

    #[test]
    fn mean_interval_known() {
        // mean 3, sd sqrt(2.5), n 5 → half width t975(4) * sqrt(2.5/5).
        let (m, lo, hi) = mean_interval(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(m, 3.0);
        let half = 2.776_445_105 * (0.5f64).sqrt();
        assert!((lo - (3.0 - half)).abs() < 1e-9 && (hi - (3.0 + half)).abs() < 1e-9);
    }
}
