//! A deterministic, branch-free natural logarithm for positive normal numbers, so that the
//! measurement noise (Box–Muller, `sim::noise`) does not depend on the platform's libm
//! and vectorises over a block of draws.
//!
//! Method (fdlibm's `e_log.c`): `x = 2ᵏ (1 + f)` with `√2/2 ≤ 1 + f < √2` (from the bits), then
//! with `s = f/(2 + f)`, `z = s²`,
//!
//! ```text
//! ln(1 + f) = f − f²/2 + s (f²/2 + R(z)),   R(z) = z (Lg1 + z (Lg2 + … + z Lg7))   (split in two chains)
//! ln x = k ln2_hi − ((f²/2 − (s (f²/2 + R) + k ln2_lo)) − f)
//! ```
//!
//! fdlibm takes a cheaper formula when `f` is small; this kernel always takes the general one
//! (accurate everywhere, and the same instructions for every input). Accuracy: within 1 ulp of
//! the correctly rounded value (tested against the standard library). Zero, negative,
//! subnormal, infinite and NaN inputs are outside its domain (callers never pass them: the
//! noise draws uniforms in `[2⁻⁵², 1]`).

const TWO_52: f64 = 4_503_599_627_370_496.0;
const LN2_HI: f64 = f64::from_bits(0x3FE62E42_FEE00000); // 6.93147180369123816490e-01
const LN2_LO: f64 = f64::from_bits(0x3DEA39EF_35793C76); // 1.90821492927058770002e-10
const LG1: f64 = f64::from_bits(0x3FE55555_55555593); // 6.666666666666735130e-01
const LG2: f64 = f64::from_bits(0x3FD99999_9997FA04); // 3.999999999940941908e-01
const LG3: f64 = f64::from_bits(0x3FD24924_94229359); // 2.857142874366239149e-01
const LG4: f64 = f64::from_bits(0x3FCC71C5_1D8E78AF); // 2.222219843214978396e-01
const LG5: f64 = f64::from_bits(0x3FC74664_96CB03DE); // 1.818357216161805012e-01
const LG6: f64 = f64::from_bits(0x3FC39A09_D078C69F); // 1.531383769920937332e-01
const LG7: f64 = f64::from_bits(0x3FC2F112_DF3E5244); // 1.479819860511658591e-01

/// `ln x` for a positive normal `x` (see the module doc for the domain).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let hx = bits >> 32;
    let hm = hx & 0x000F_FFFF;
    // Normalise the mantissa into [√2/2, √2): halve it (and bump the exponent) when it is above
    // √2.
    let i = (hm + 0x95F64) & 0x10_0000;
    let m = f64::from_bits(((hm | (i ^ 0x3FF0_0000)) << 32) | (bits & 0xFFFF_FFFF));
    // k = biased exponent − 1023 as an f64, through the bits of 2⁵² + e (exact): x86-64 has no
    // vector integer-to-float conversion of 64-bit integers before AVX-512, so `k as f64` would
    // leave the lanes one at a time.
    let e = (hx >> 20) + (i >> 20);
    let dk = f64::from_bits(0x4330_0000_0000_0000 | e) - (TWO_52 + 1023.0);
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    dk * LN2_HI - ((hfsq - (s * (hfsq + r) + dk * LN2_LO)) - f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_one_ulp_of_std_over_the_unit_interval_and_beyond() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        let mut worst = 0;
        for _ in 0..1_000_000 {
            // Uniforms on (0, 1] in steps of 2⁻⁵³ (finer than the noise's 2⁻⁵²).
            let u = ((rng.random::<u64>() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
            worst = worst.max(ulps(ln(u), u.ln()));
            let x: f64 = rng.random_range(-300.0f64..300.0).exp2();
            worst = worst.max(ulps(ln(x), x.ln()));
        }
        assert!(worst <= 1, "worst error {worst} ulp");
        for x in [1.0, 2.0, 0.5, f64::MIN_POSITIVE, 2f64.powi(-53), f64::MAX] {
            assert!(ulps(ln(x), x.ln()) <= 1, "{x}");
        }
        assert_eq!(ln(1.0), 0.0);
    }
}
