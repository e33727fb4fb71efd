//! Statistics for summary tables: Wilson score intervals, quantiles, and a t interval for the
//! mean. All intervals are two-sided 95 %.

/// z for a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The two-sided normal quantile of level `confidence`, z = Φ⁻¹(1/2 + confidence/2):
/// [`Z95`] itself at 0.95 (so 95 % intervals keep their bits), [`normal_quantile`] otherwise.
pub fn z_of(confidence: f64) -> f64 {
    if confidence == 0.95 {
        Z95
    } else {
        normal_quantile(0.5 + confidence / 2.0)
    }
}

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

/// The standard normal distribution function Φ(x) = erfc(−x/√2)/2, from musl's `erfc`
/// (the `libm` crate): relative error about 1e-16 in both tails, and the same bits on every
/// platform.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal quantile Φ⁻¹(q), 0 < q < 1: Wichura's algorithm AS 241 (PPND16,
/// Applied Statistics 37, 477–484, 1988), accurate to about 1 part in 10¹⁶, so that a design
/// point mapped to a normal axis is the normal value to the last bit that matters. ±∞ at 0
/// and 1, NaN outside [0, 1]. The coefficients are written as published (more digits than an
/// f64 holds), so a reader can check them against the paper.
#[allow(clippy::excessive_precision)]
pub fn normal_quantile(q: f64) -> f64 {
    const A: [f64; 8] = [
        3.387_132_872_796_366_608,
        1.331_416_678_917_843_774_5e2,
        1.971_590_950_306_551_442_7e3,
        1.373_169_376_550_946_112_5e4,
        4.592_195_393_154_987_145_7e4,
        6.726_577_092_700_870_085_3e4,
        3.343_057_558_358_812_810_5e4,
        2.509_080_928_730_122_672_7e3,
    ];
    const B: [f64; 8] = [
        1.0,
        4.231_333_070_160_091_125_2e1,
        6.871_870_074_920_579_083e2,
        5.394_196_021_424_751_107_7e3,
        2.121_379_430_158_659_586_7e4,
        3.930_789_580_009_271_061e4,
        2.872_908_573_572_194_267_4e4,
        5.226_495_278_852_854_561e3,
    ];
    const C: [f64; 8] = [
        1.423_437_110_749_683_577_34,
        4.630_337_846_156_545_295_9,
        5.769_497_221_460_691_405_5,
        3.647_848_324_763_204_605_04,
        1.270_458_252_452_368_382_58,
        2.417_807_251_774_506_117_7e-1,
        2.272_384_498_926_918_458_33e-2,
        7.745_450_142_783_414_076_4e-4,
    ];
    const D: [f64; 8] = [
        1.0,
        2.053_191_626_637_758_821_87,
        1.676_384_830_183_803_849_4,
        6.897_673_349_851_000_045_5e-1,
        1.481_039_764_274_800_745_9e-1,
        1.519_866_656_361_645_719_66e-2,
        5.475_938_084_995_344_946e-4,
        1.050_750_071_644_416_843_24e-9,
    ];
    const E: [f64; 8] = [
        6.657_904_643_501_103_777_2,
        5.463_784_911_164_114_369_9,
        1.784_826_539_917_291_335_8,
        2.965_605_718_285_048_912_3e-1,
        2.653_218_952_657_612_309_3e-2,
        1.242_660_947_388_078_438_6e-3,
        2.711_555_568_743_487_578_15e-5,
        2.010_334_399_292_288_132_65e-7,
    ];
    const F: [f64; 8] = [
        1.0,
        5.998_322_065_558_879_376_9e-1,
        1.369_298_809_227_358_053_1e-1,
        1.487_536_129_085_061_485_25e-2,
        7.868_691_311_456_132_591e-4,
        1.846_318_317_510_054_681_8e-5,
        1.421_511_758_316_445_888_7e-7,
        2.044_263_103_389_939_785_64e-15,
    ];
    let poly = |c: &[f64; 8], x: f64| c.iter().rev().fold(0.0, |acc, &k| acc * x + k);
    if q.is_nan() || !(0.0..=1.0).contains(&q) {
        return f64::NAN;
    }
    if q == 0.0 {
        return f64::NEG_INFINITY;
    }
    if q == 1.0 {
        return f64::INFINITY;
    }
    let d = q - 0.5;
    if d.abs() <= 0.425 {
        let r = 0.180_625 - d * d;
        return d * poly(&A, r) / poly(&B, r);
    }
    let r = (-(if d < 0.0 { q } else { 1.0 - q }).ln()).sqrt();
    let z = if r <= 5.0 {
        let r = r - 1.6;
        poly(&C, r) / poly(&D, r)
    } else {
        let r = r - 5.0;
        poly(&E, r) / poly(&F, r)
    };
    if d < 0.0 {
        -z
    } else {
        z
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

/// The `p` quantile of Student's t with `dof` degrees of freedom (> 0; fractional, as
/// Welch's are), by statrs' inverse of the regularised incomplete beta function; NaN for
/// `dof` ≤ 0 or not finite.
pub fn t_quantile(p: f64, dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    match StudentsT::new(0.0, 1.0, dof) {
        Ok(t) if dof.is_finite() => t.inverse_cdf(p),
        _ => f64::NAN,
    }
}

/// Two-sided 97.5 % quantile of Student's t with `dof` degrees of freedom.
#[cfg(test)]
pub fn t975(dof: u64) -> f64 {
    t_quantile(0.975, dof as f64)
}

/// Mean and its t interval at level `confidence`, `(mean, lo, hi)`; the interval is NaN for
/// fewer than 2 values.
pub fn mean_interval_at(values: &[f64], confidence: f64) -> (f64, f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = t_quantile(0.5 + confidence / 2.0, (n - 1) as f64) * (var / n as f64).sqrt();
    (mean, mean - half, mean + half)
}

/// Mean and its 95 % t interval `(mean, lo, hi)`; the interval is NaN for fewer than 2 values.
#[cfg(test)]
pub fn mean_interval(values: &[f64]) -> (f64, f64, f64) {
    mean_interval_at(values, 0.95)
}

/// The fewest values [`positive_mean_interval_at`] gives an interval for: with two, the t
/// interval's 12.7 standard errors span far beyond any plot and say nothing.
pub const MIN_VALUES_FOR_INTERVAL: usize = 3;

/// Mean of positive values (an RMS error) and its 95 % t interval intersected with [0, ∞),
/// where the mean must lie: the intersection keeps the interval's coverage and never shows a
/// negative error. The interval is NaN for fewer than [`MIN_VALUES_FOR_INTERVAL`] values.
#[cfg(test)]
pub fn positive_mean_interval(values: &[f64]) -> (f64, f64, f64) {
    positive_mean_interval_at(values, 0.95)
}

/// Mean of positive values (an RMS error) and its t interval at level `confidence`,
/// intersected with [0, ∞), where the mean must lie: the intersection keeps the interval's
/// coverage and never shows a negative error. NaN for fewer than [`MIN_VALUES_FOR_INTERVAL`]
/// values.
pub fn positive_mean_interval_at(values: &[f64], confidence: f64) -> (f64, f64, f64) {
    let (mean, lo, hi) = mean_interval_at(values, confidence);
    if values.len() < MIN_VALUES_FOR_INTERVAL {
        return (mean, f64::NAN, f64::NAN);
    }
    (mean, lo.max(0.0), hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 97.5 % quantiles to 30 degrees of freedom (scipy.stats.t.ppf, 10 digits), and three
    /// at other levels and fractional degrees of freedom (scipy, all digits): statrs' inverse
    /// agrees to 1e-9, relative.
    #[test]
    fn t_quantiles_are_scipys() {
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
        for (k, want) in TABLE.iter().enumerate() {
            let got = t975(k as u64 + 1);
            assert!(
                ((got - want) / want).abs() < 1e-9,
                "dof {}: {got} vs {want}",
                k + 1
            );
        }
        for (p, dof, want) in [
            (0.975, 7.5, 2.333039626864974),
            (0.95, 3.0, 2.3533634348018233),
            (0.995, 120.25, 2.617333373218468),
        ] {
            let got = t_quantile(p, dof);
            assert!(
                ((got - want) / want).abs() < 1e-9,
                "t({p}, {dof}) = {got}, scipy {want}"
            );
        }
        assert!(t_quantile(0.975, 0.0).is_nan() && t_quantile(0.975, f64::NAN).is_nan());
    }

    /// Two values give no interval; a skewed sample's lower bound stops at 0, the upper is the
    /// t interval's.
    #[test]
    fn positive_means_have_positive_intervals() {
        let (m, lo, hi) = positive_mean_interval(&[0.27, 0.2703]);
        assert!(m > 0.0 && lo.is_nan() && hi.is_nan());
        let v = [0.01, 0.01, 0.02, 2.0];
        let (_, tlo, thi) = mean_interval(&v);
        let (_, lo, hi) = positive_mean_interval(&v);
        assert!(tlo < 0.0 && lo == 0.0 && hi == thi);
        let (_, lo, _) = positive_mean_interval(&[1.0, 1.1, 1.2, 0.9]);
        assert!(lo > 0.0);
    }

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

    /// Φ at known values (glibc's erfc through Python's `math.erfc`, an implementation
    /// independent of musl's), and Φ⁻¹(Φ(x)) = x.
    #[test]
    fn normal_cdf_matches_known_values() {
        for (x, want) in [
            (0.0, 0.5),
            (1.959_963_984_540_054, 0.975),
            (-3.0, 1.349_898_031_630_095_7e-3),
            (-5.0, 2.866_515_718_791_946e-7),
            (-10.0, 7.619_853_024_160_593e-24),
        ] {
            let got = normal_cdf(x);
            assert!(
                (got - want).abs() <= 1e-14 * want,
                "Φ({x}) = {got:e}, want {want:e}"
            );
        }
        for x in [-6.0, -2.5, -0.3, 0.7, 3.1] {
            assert!((normal_quantile(normal_cdf(x)) - x).abs() < 1e-9, "x = {x}");
        }
    }

    #[test]
    fn normal_quantile_matches_known_values() {
        // Φ⁻¹ at 0.975, 0.995, 0.5 and a far tail (tables; R's qnorm).
        // Reference values: Φ⁻¹ to 16 digits (scipy.special.ndtri agrees to the last bit or
        // two), so AS 241's stated accuracy is what is tested.
        assert!((normal_quantile(0.975) - Z95).abs() < 1e-15);
        assert!((normal_quantile(0.995) - 2.575_829_303_548_901).abs() < 1e-15);
        assert_eq!(normal_quantile(0.5), 0.0);
        assert!((normal_quantile(1e-6) + 4.753_424_308_822_899).abs() < 1e-14);
        assert!((normal_quantile(1e-300) + 37.047_096_299_361_2).abs() < 1e-12);
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
        assert!(normal_quantile(-0.1).is_nan());
        // Symmetry: Φ⁻¹(1 − q) = −Φ⁻¹(q), with q the exact complement of the float 1 − q.
        for q in [1e-10, 0.01, 0.2, 0.4] {
            let upper = 1.0 - q;
            let z = normal_quantile(1.0 - upper);
            assert!(
                (normal_quantile(upper) + z).abs() < 1e-13 * z.abs().max(1.0),
                "{q}"
            );
        }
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
