//! Intervals for the difference of two failure rates from Wilson score intervals: Newcombe's
//! hybrid score intervals for paired runs (method 10 of Newcombe 1998b) and for independent
//! ones (method 10 of Newcombe 1998a).

/// The difference p_B − p_A of paired failure rates over `n` pairs, with Newcombe's hybrid
/// score interval for paired data (Newcombe 1998b, method 10; Altman et al., *Statistics with
/// Confidence*, 2000, p. 52): the two marginal rates' Wilson intervals at `z`, combined with
/// the correlation φ of the pairs' failures. With `both` pairs that fail under A and B,
/// `b_only`, `a_only` and `neither` the rest (n = the four):
///
/// φ = C / √((both + b_only)(a_only + neither)(both + a_only)(b_only + neither)), where
/// C = ad − bc − n/2 if ad − bc > n/2, ad − bc if it is negative, else 0 (a, d the concordant
/// counts), and 0 when a margin is empty;
/// L = D − √((p_B − l_B)² − 2φ(p_B − l_B)(u_A − p_A) + (u_A − p_A)²),
/// U = D + √((p_A − l_A)² − 2φ(p_A − l_A)(u_B − p_B) + (u_B − p_B)²).
///
/// Unlike McNemar's conditional interval it does not collapse to [0, 0] when no pair is
/// discordant: it still says how large a difference n pairs could hide.
pub fn newcombe_paired_difference(
    both: u64,
    b_only: u64,
    a_only: u64,
    neither: u64,
    z: f64,
) -> (f64, f64, f64) {
    let n = both + b_only + a_only + neither;
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let nf = n as f64;
    let (kb, ka) = (both + b_only, both + a_only);
    let (pb, pa) = (kb as f64 / nf, ka as f64 / nf);
    let (lb, ub) = super::wilson(kb, n, z);
    let (la, ua) = super::wilson(ka, n, z);
    let margins =
        (kb as f64) * ((a_only + neither) as f64) * (ka as f64) * ((b_only + neither) as f64);
    let cross = both as f64 * neither as f64 - b_only as f64 * a_only as f64;
    let c = if cross > nf / 2.0 {
        cross - nf / 2.0
    } else if cross < 0.0 {
        cross
    } else {
        0.0
    };
    let phi = if margins > 0.0 {
        c / margins.sqrt()
    } else {
        0.0
    };
    let d = pb - pa;
    let (db, ea) = (pb - lb, ua - pa);
    let (da, eb) = (pa - la, ub - pb);
    let lo = d - (db * db - 2.0 * phi * db * ea + ea * ea).max(0.0).sqrt();
    let hi = d + (da * da - 2.0 * phi * da * eb + eb * eb).max(0.0).sqrt();
    (d, lo.max(-1.0), hi.min(1.0))
}

/// The difference p_B − p_A of independent failure rates, with Newcombe's hybrid score
/// interval (Newcombe 1998, method 10) built from each rate's Wilson interval at `z`.
pub fn newcombe_difference(ka: u64, na: u64, kb: u64, nb: u64, z: f64) -> (f64, f64, f64) {
    if na == 0 || nb == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let (pa, pb) = (ka as f64 / na as f64, kb as f64 / nb as f64);
    let (la, ua) = super::wilson(ka, na, z);
    let (lb, ub) = super::wilson(kb, nb, z);
    let d = pb - pa;
    let lo = d - ((pb - lb).powi(2) + (ua - pa).powi(2)).sqrt();
    let hi = d + ((ub - pb).powi(2) + (pa - la).powi(2)).sqrt();
    (d, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Newcombe's paired interval: with no discordant pair it keeps a width (McNemar's
    /// collapsed to [0, 0]); it contains its estimate; swapping A and B mirrors it; and for
    /// uncorrelated pairs (φ = 0) it is the independent square-and-add of the two Wilson
    /// intervals.
    #[test]
    fn the_paired_newcombe_interval_does_not_collapse() {
        let z = 1.959_963_984_540_054;
        let (d, lo, hi) = newcombe_paired_difference(5, 0, 0, 95, z);
        assert_eq!(d, 0.0);
        assert!(lo < -0.005 && hi > 0.005, "[{lo}, {hi}]");
        let (d, lo, hi) = newcombe_paired_difference(3, 12, 4, 81, z);
        assert!(lo < d && d < hi);
        let (d2, lo2, hi2) = newcombe_paired_difference(3, 4, 12, 81, z);
        assert!((d2 + d).abs() < 1e-15 && (lo2 + hi).abs() < 1e-12 && (hi2 + lo).abs() < 1e-12);
        // ad − bc = 0 exactly: φ = 0.
        let (d, lo, hi) = newcombe_paired_difference(1, 4, 4, 16, z);
        let (la, ua) = crate::stats::wilson(5, 25, z);
        assert_eq!(d, 0.0);
        let half = ((0.2 - la).powi(2) + (ua - 0.2).powi(2)).sqrt();
        assert!((lo + half).abs() < 1e-15 && (hi - half).abs() < 1e-15);
    }

    /// Coverage measured, not assumed: pairs drawn with correlated failures (a shared cause
    /// fails both with probability `both`, each alone with `a`, `b`), 4 000 samples of n pairs
    /// per case. Newcombe (1998b) reports method 10's coverage close to nominal, a little
    /// conservative; every case here, the sparse ones where discordant pairs are rare
    /// included, covers the true difference at least 93 % of the time at 95 % (the standard
    /// error of each measured coverage is 0.35 points).
    #[test]
    fn the_paired_newcombe_interval_covers() {
        use rand::{RngExt, SeedableRng};
        let z = crate::stats::Z95;
        let cases = [
            (50, 0.05, 0.02, 0.02),
            (50, 0.20, 0.05, 0.15),
            (100, 0.01, 0.01, 0.03),
            (200, 0.30, 0.10, 0.10),
            (30, 0.40, 0.02, 0.10),
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (n, both, a, b) in cases {
            let truth = (both + b) - (both + a);
            let reps = 4000;
            let mut covered = 0;
            for _ in 0..reps {
                let mut k = [0u64; 4]; // both, b only, a only, neither
                for _ in 0..n {
                    let u: f64 = rng.random();
                    let i = if u < both {
                        0
                    } else if u < both + b {
                        1
                    } else if u < both + b + a {
                        2
                    } else {
                        3
                    };
                    k[i] += 1;
                }
                let (_, lo, hi) = newcombe_paired_difference(k[0], k[1], k[2], k[3], z);
                covered += (lo <= truth && truth <= hi) as u32;
            }
            let c = covered as f64 / reps as f64;
            eprintln!("paired Newcombe, n = {n}, (both, a, b) = ({both}, {a}, {b}): coverage {c}");
            assert!(c >= 0.93, "n = {n}, ({both}, {a}, {b}): coverage {c}");
        }
    }

    /// Newcombe's interval contains the difference and lies in [−1, 1]; it is the known value
    /// of Newcombe (1998), Table II, example (a): 56/70 vs 48/80 → [0.0524, 0.3339].
    #[test]
    fn newcombe_matches_the_paper() {
        let (d, lo, hi) = newcombe_difference(48, 80, 56, 70, crate::stats::Z95);
        assert!((d - 0.2).abs() < 1e-12);
        assert!(
            (lo - 0.0524).abs() < 5e-5 && (hi - 0.3339).abs() < 5e-5,
            "{lo} {hi}"
        );
    }
}
