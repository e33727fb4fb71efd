//! A deterministic, branch-free `sin`/`cos` pair, so that a run's numbers do not depend on the
//! platform's libm and so that the same code vectorises across the lanes of a batch.
//!
//! Method (fdlibm, as in FreeBSD's `k_sin.c`/`k_cos.c`): `x = k·π/2 + r` with `k` the nearest
//! integer to `x·2/π` (rounded by adding and subtracting `1.5·2⁵²`, ties to even), `r` by a
//! two-part Cody–Waite reduction (`π/2 ≈ P1 + P1T`, `P1` of 33 bits, so `k·P1` is exact for
//! `|k| < 2²⁰`; the representation error, ~2⁻⁸⁶·k, stays far below an ulp of the result), then
//! the minimax polynomials on `[−π/4, π/4]`
//!
//! ```text
//! sin r ≈ r + r³ (S1 + r² S2 + … + r¹⁰ S6),   cos r ≈ 1 − r²/2 + r⁴ (C1 + r² C2 + … + r¹⁰ C6)
//! ```
//!
//! evaluated in FreeBSD's split form (two half-length Horner chains per polynomial), whose
//! shorter dependency chains matter in the scalar path, where each Runge–Kutta stage waits for
//! the previous stage's `sin`/`cos`.
//!
//! and the quadrant `k mod 4` (the low bits of the rounded sum) swaps and negates them. For
//! `|x| > KERNEL_LIMIT` (or non-finite `x`) it defers to the standard library: no simulated angle
//! gets there in practice (10⁵ rad is ~16 000 turns), and a lane that does still gets the same
//! answer in a batch as in a single run.
//!
//! Accuracy: within 2⁻⁵² (absolute) of the correctly rounded value on `|x| ≤ KERNEL_LIMIT`; the
//! tests compare against the standard library and check the symmetries exactly.

use super::Real;

/// Beyond this |x| (rad) the reduction falls back to the standard library.
pub const KERNEL_LIMIT: f64 = 1.0e5;

/// The kernel's constants.
mod consts {
    pub const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    pub const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    // fdlibm's constants, by their bit patterns (decimal in the comments).
    pub const P1: f64 = f64::from_bits(0x3FF921FB_54400000); // 1.57079632673412561417e+00
    pub const P1T: f64 = f64::from_bits(0x3DD0B461_1A626331); // 6.07710050650619224932e-11

    pub const S1: f64 = f64::from_bits(0xBFC55555_55555549); // -1.66666666666666324348e-01
    pub const S2: f64 = f64::from_bits(0x3F811111_1110F8A6); // 8.33333333332248946124e-03
    pub const S3: f64 = f64::from_bits(0xBF2A01A0_19C161D5); // -1.98412698298579493134e-04
    pub const S4: f64 = f64::from_bits(0x3EC71DE3_57B1FE7D); // 2.75573137070700676789e-06
    pub const S5: f64 = f64::from_bits(0xBE5AE5E6_8A2B9CEB); // -2.50507602534068634195e-08
    pub const S6: f64 = f64::from_bits(0x3DE5D93A_5ACFD57C); // 1.58969099521155010221e-10

    pub const C1: f64 = f64::from_bits(0x3FA55555_5555554C); // 4.16666666666666019037e-02
    pub const C2: f64 = f64::from_bits(0xBF56C16C_16C15177); // -1.38888888888741095749e-03
    pub const C3: f64 = f64::from_bits(0x3EFA01A0_19CB1590); // 2.48015872894767294178e-05
    pub const C4: f64 = f64::from_bits(0xBE927E4F_809C52AD); // -2.75573143513906633035e-07
    pub const C5: f64 = f64::from_bits(0x3E21EE9E_BDB4B1C4); // 2.08757232129817482790e-09
    pub const C6: f64 = f64::from_bits(0xBDA8FAE9_BE8838D4); // -1.13596475577881948265e-11
}
use consts::*;

/// The reduction and both polynomials, for any lane type: `(t, sin r, cos r)` with
/// `x = k·π/2 + r`, the quadrant `k mod 4` being the low bits of `t`. The one copy of the
/// kernel's arithmetic: the scalar path ([`sin_cos_kernel`]) and the AVX2 lanes
/// ([`super::avx2::F64x4`]) differ only in how they apply the quadrant.
#[inline(always)]
pub(crate) fn reduce_and_evaluate<T: Real>(x: T) -> (T, T, T) {
    let c = T::splat;
    let t = x * FRAC_2_PI + MAGIC;
    let k = t - MAGIC;
    let r = (x - k * P1) - k * P1T;
    let z = r * r;
    let w = z * z;
    // k_sin.c: sin r = r + r z (S1 + z (S2 + z (S3 + z S4) + z w (S5 + z S6))).
    let ps = c(S2) + z * (c(S3) + z * S4) + z * w * (c(S5) + z * S6);
    let s = r + r * z * (c(S1) + z * ps);
    // k_cos.c: cos r = 1 − z/2 + z (C1 + z (C2 + z C3)) z + w² (C4 + z (C5 + z C6)), with the
    // 1 − z/2 rounding error carried.
    let pc = z * (c(C1) + z * (c(C2) + z * C3)) + w * w * (c(C4) + z * (c(C5) + z * C6));
    let hz = z * 0.5;
    let v = c(1.0) - hz;
    (t, s, v + (((c(1.0) - v) - hz) + z * pc))
}

/// `(sin x, cos x)` by the reduction and polynomials alone, valid for `|x| ≤ KERNEL_LIMIT`
/// (garbage beyond: callers check).
#[inline(always)]
pub fn sin_cos_kernel(x: f64) -> (f64, f64) {
    let (t, s, c) = reduce_and_evaluate(x);
    let q = t.to_bits();
    // Quadrant k mod 4 = the low bits of t: 0 → (s, c), 1 → (c, −s), 2 → (−s, −c), 3 → (−c, s).
    let (s1, c1) = if q & 1 != 0 { (c, -s) } else { (s, c) };
    if q & 2 != 0 {
        (-s1, -c1)
    } else {
        (s1, c1)
    }
}

/// Whether `x` is outside the kernel's range (large or non-finite).
#[inline(always)]
pub fn needs_fallback(x: f64) -> bool {
    !(x.abs() <= KERNEL_LIMIT)
}

/// `(sin x, cos x)` for any `x`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if needs_fallback(x) {
        x.sin_cos()
    } else {
        sin_cos_kernel(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// 2⁻⁵², the bound of the docs: one ulp at 1, two at 0.5.
    const TOL: f64 = f64::EPSILON;

    fn check(x: f64) {
        let (s, c) = sin_cos(x);
        let (sr, cr) = x.sin_cos();
        assert!(
            (s - sr).abs() <= TOL && (c - cr).abs() <= TOL,
            "x = {x:e}: ({s:e}, {c:e}) vs std ({sr:e}, {cr:e})"
        );
    }

    #[test]
    fn agrees_with_std_over_the_kernel_range() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200_000 {
            check(rng.random_range(-10.0..10.0));
        }
        for _ in 0..100_000 {
            check(rng.random_range(-KERNEL_LIMIT..KERNEL_LIMIT));
        }
        // Near multiples of π/4 (quadrant and polynomial-range edges) and tiny arguments.
        for k in -400..=400 {
            let m = k as f64 * std::f64::consts::FRAC_PI_4;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(m + d);
            }
        }
        for x in [
            0.0,
            1e-300,
            5e-324,
            1e-8,
            0.5,
            1.0,
            KERNEL_LIMIT,
            -KERNEL_LIMIT,
        ] {
            check(x);
            check(-x);
        }
    }

    #[test]
    fn exact_symmetries_and_special_values() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(12);
        for _ in 0..100_000 {
            let x: f64 = rng.random_range(0.0..1000.0);
            let (s, c) = sin_cos(x);
            let (sm, cm) = sin_cos(-x);
            assert_eq!(sm.to_bits(), (-s).to_bits(), "sin(-x) at {x}");
            assert_eq!(cm.to_bits(), c.to_bits(), "cos(-x) at {x}");
            assert!((s * s + c * c - 1.0).abs() <= 2.0 * f64::EPSILON);
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        // sin(−0) is +0 here (libm keeps the sign); nothing in the model depends on it.
        assert_eq!(sin_cos(-0.0), (0.0, 1.0));
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        // Beyond the kernel range, the standard library's answer exactly.
        assert_eq!(sin_cos(1e6), 1e6f64.sin_cos());
    }
}
