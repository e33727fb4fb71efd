//! Four runs' numbers in one AVX2 register: the batch type of the AVX2 code path.
//!
//! [`super::Lanes`] leaves vectorisation to the compiler, which in the loop's big function turns
//! its arrays back into scalars (measured: the plant's right-hand side and sin/cos compiled to
//! scalar `vmulsd`/`vaddsd`, four of each per operation). `F64x4` holds a `__m256d`, so every
//! operation is one AVX2 instruction, and each is the scalar IEEE operation per lane (`vaddpd`,
//! `vmulpd`, `vdivpd`, `vsqrtpd` round like their scalar forms; compares are the ordered, quiet
//! predicates of Rust's `<`, `>`, …; negation and `abs` are sign-bit operations, as in Rust; no
//! FMA): lane `i` stays bit-identical to the same run simulated alone, which the tests pin.
//!
//! # Safety
//! An `F64x4` exists only inside code running on a CPU with AVX2: the loop is instantiated with
//! it only in `sim::lanes::simulate_batch_avx2`, which is called after
//! `is_x86_feature_detected!("avx2")`; outside the crate the module is visible only in builds
//! compiled for AVX2 (`-C target-feature=+avx2`), whose every function may use AVX2 anyway, so
//! safe code elsewhere cannot run these instructions on a CPU without them. The methods are `#[inline(always)]`, so they compile into
//! that `#[target_feature(enable = "avx2")]` function (a method left out of line would still be
//! correct: its intrinsics are compiled for AVX2 and run on the same CPU).

// One SAFETY note (before the first `impl`) for every `unsafe` block of this file, rather than
// clippy's per-block comment repeated some thirty times, also inside macros.
#![allow(clippy::undocumented_unsafe_blocks)]

use super::{sincos, Real};
use std::arch::x86_64::*;
use std::fmt;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// Four `f64` lanes in an AVX2 register.
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct F64x4(__m256d);

/// Four lane booleans (all bits set or clear per lane).
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct M64x4(__m256d);

// SAFETY (every `unsafe` block below): AVX2 intrinsics on an AVX2 CPU (see the module doc), or
// unaligned loads and stores of four `f64`s from and to arrays of four.

impl F64x4 {
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 4] {
        let mut a = [0.0; 4];
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }

    /// Lanes from an array.
    #[inline(always)]
    pub fn from_array(a: [f64; 4]) -> Self {
        F64x4(unsafe { _mm256_loadu_pd(a.as_ptr()) })
    }

    #[inline(always)]
    fn bits(self) -> __m256i {
        unsafe { _mm256_castpd_si256(self.0) }
    }

    #[inline(always)]
    fn from_bits(b: __m256i) -> Self {
        F64x4(unsafe { _mm256_castsi256_pd(b) })
    }

    #[inline(always)]
    fn cmp<const P: i32>(self, o: Self) -> M64x4 {
        M64x4(unsafe { _mm256_cmp_pd::<P>(self.0, o.0) })
    }

    /// `(sin, cos)` by [`sincos::sin_cos_kernel`]'s operations, all lanes at once (valid for
    /// `|x| ≤ KERNEL_LIMIT`).
    #[inline(always)]
    fn sin_cos_kernel(self) -> (Self, Self) {
        let (t, s, c) = sincos::reduce_and_evaluate(self);
        // Quadrant n = the low bits of t: odd n swaps (s, c); sin is negated for n ∈ {2, 3},
        // cos for n ∈ {1, 2}: sign-bit flips, exactly IEEE negation.
        unsafe {
            let n = t.bits();
            let one = _mm256_set1_epi64x(1);
            let odd = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(n, one), one));
            let (s1, c1) = (
                F64x4(_mm256_blendv_pd(s.0, c.0, odd)),
                F64x4(_mm256_blendv_pd(c.0, s.0, odd)),
            );
            let two = _mm256_set1_epi64x(2);
            let sin_sign = _mm256_slli_epi64::<62>(_mm256_and_si256(n, two));
            let cos_sign = _mm256_slli_epi64::<62>(_mm256_and_si256(_mm256_add_epi64(n, one), two));
            (
                F64x4::from_bits(_mm256_xor_si256(s1.bits(), sin_sign)),
                F64x4::from_bits(_mm256_xor_si256(c1.bits(), cos_sign)),
            )
        }
    }
}

/// The scalar path's `sin_cos` of each lane (a batch with a lane beyond the kernel's range).
#[cold]
#[inline(never)]
fn sin_cos_lane_by_lane(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    let sc = x.map(sincos::sin_cos);
    (sc.map(|v| v.0), sc.map(|v| v.1))
}

impl fmt::Debug for F64x4 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("F64x4").field(&self.to_array()).finish()
    }
}

impl PartialEq for F64x4 {
    fn eq(&self, o: &Self) -> bool {
        self.to_array() == o.to_array()
    }
}

impl fmt::Debug for M64x4 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = unsafe { _mm256_movemask_pd(self.0) };
        f.debug_tuple("M64x4")
            .field(&std::array::from_fn::<bool, 4, _>(|i| m >> i & 1 != 0))
            .finish()
    }
}

macro_rules! binop {
    ($tr:ident, $m:ident, $intr:ident) => {
        impl $tr for F64x4 {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: Self) -> Self {
                F64x4(unsafe { $intr(self.0, o.0) })
            }
        }
        impl $tr<f64> for F64x4 {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: f64) -> Self {
                F64x4(unsafe { $intr(self.0, _mm256_set1_pd(o)) })
            }
        }
    };
}
binop!(Add, add, _mm256_add_pd);
binop!(Sub, sub, _mm256_sub_pd);
binop!(Mul, mul, _mm256_mul_pd);
binop!(Div, div, _mm256_div_pd);

macro_rules! assignop {
    ($tr:ident, $m:ident, $op:tt) => {
        impl $tr for F64x4 {
            #[inline(always)]
            fn $m(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
assignop!(AddAssign, add_assign, +);
assignop!(SubAssign, sub_assign, -);
assignop!(MulAssign, mul_assign, *);

impl Neg for F64x4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

impl num_traits::Zero for F64x4 {
    #[inline(always)]
    fn zero() -> Self {
        F64x4::splat(0.0)
    }
    fn is_zero(&self) -> bool {
        self.to_array().iter().all(|v| *v == 0.0)
    }
}

impl num_traits::One for F64x4 {
    #[inline(always)]
    fn one() -> Self {
        F64x4::splat(1.0)
    }
}

macro_rules! maskop {
    ($tr:ident, $m:ident, $intr:ident) => {
        impl $tr for M64x4 {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: Self) -> Self {
                M64x4(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
maskop!(BitAnd, bitand, _mm256_and_pd);
maskop!(BitOr, bitor, _mm256_or_pd);

impl Not for M64x4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M64x4(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
    }
}

impl Real for F64x4 {
    type Mask = M64x4;
    const LANES: usize = 4;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x4(unsafe { _mm256_set1_pd(v) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F64x4::from_array(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        let mut a = self.to_array();
        a[i] = v;
        *self = F64x4::from_array(a);
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x4(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        F64x4::from_array(self.to_array().map(f64::tanh))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        // The vector kernel, then the rare out-of-range lane through the scalar path's fallback.
        let out_of_range = !self.abs().le(F64x4::splat(sincos::KERNEL_LIMIT));
        if unsafe { _mm256_movemask_pd(out_of_range.0) } == 0 {
            return self.sin_cos_kernel();
        }
        let (s, c) = sin_cos_lane_by_lane(self.to_array());
        (F64x4::from_array(s), F64x4::from_array(c))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M64x4 {
        self.cmp::<_CMP_GT_OQ>(o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M64x4 {
        self.cmp::<_CMP_LT_OQ>(o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M64x4 {
        self.cmp::<_CMP_GE_OQ>(o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> M64x4 {
        self.cmp::<_CMP_LE_OQ>(o)
    }
    #[inline(always)]
    fn is_nan(self) -> M64x4 {
        self.cmp::<_CMP_UNORD_Q>(self)
    }
    #[inline(always)]
    fn sign(self) -> Self {
        // (x > 0) − (x < 0) as 1.0 & mask: +0 − +0 = +0 for ±0 and NaN, as the scalar form.
        let (zero, one) = (F64x4::splat(0.0), F64x4::splat(1.0));
        let pos = unsafe { _mm256_and_pd(self.gt(zero).0, one.0) };
        let neg = unsafe { _mm256_and_pd(self.lt(zero).0, one.0) };
        F64x4(pos) - F64x4(neg)
    }
    #[inline(always)]
    fn finite(self) -> M64x4 {
        self.abs().lt(F64x4::splat(f64::INFINITY))
    }
    #[inline(always)]
    fn select(m: M64x4, a: Self, b: Self) -> Self {
        F64x4(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
    }
    #[inline(always)]
    fn mask_lane(m: M64x4, i: usize) -> bool {
        (unsafe { _mm256_movemask_pd(m.0) } >> i) & 1 != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation is the scalar operation per lane, bit for bit, including NaN, ±0, ±∞,
    /// subnormals and sin/cos beyond the kernel's range.
    #[test]
    fn lanes_match_scalar_operations_bitwise() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: nothing to check");
            return;
        }
        let vals = [
            0.3,
            -1.7,
            1e5 + 3.0,
            f64::NAN,
            0.0,
            -0.0,
            f64::INFINITY,
            -f64::INFINITY,
            5e-324,
            -2.5e6,
            std::f64::consts::FRAC_PI_4,
            3.0 * std::f64::consts::FRAC_PI_2 + 1e-9,
        ];
        let bits = |v: f64| v.to_bits();
        for a4 in vals.windows(4) {
            for b4 in vals.windows(4).rev() {
                let (a, b): ([f64; 4], [f64; 4]) = (a4.try_into().unwrap(), b4.try_into().unwrap());
                let (x, y) = (F64x4::from_array(a), F64x4::from_array(b));
                let (s, c) = x.sin_cos();
                for i in 0..4 {
                    assert_eq!(bits((x + y).lane(i)), bits(a[i] + b[i]));
                    assert_eq!(bits((x - y).lane(i)), bits(a[i] - b[i]));
                    assert_eq!(bits((x * y).lane(i)), bits(a[i] * b[i]));
                    assert_eq!(bits((x / y).lane(i)), bits(a[i] / b[i]));
                    assert_eq!(bits((x * 3.0).lane(i)), bits(a[i] * 3.0));
                    assert_eq!(bits((-x).lane(i)), bits(-a[i]));
                    assert_eq!(bits(x.sqrt().lane(i)), bits(a[i].sqrt()));
                    assert_eq!(bits(x.abs().lane(i)), bits(a[i].abs()));
                    assert_eq!(bits(x.sign().lane(i)), bits(Real::sign(a[i])));
                    let (ss, cs) = Real::sin_cos(a[i]);
                    assert_eq!(
                        (bits(s.lane(i)), bits(c.lane(i))),
                        (bits(ss), bits(cs)),
                        "{}",
                        a[i]
                    );
                    assert_eq!(F64x4::mask_lane(x.gt(y), i), a[i] > b[i]);
                    assert_eq!(F64x4::mask_lane(x.lt(y), i), a[i] < b[i]);
                    assert_eq!(F64x4::mask_lane(x.ge(y), i), a[i] >= b[i]);
                    assert_eq!(F64x4::mask_lane(x.le(y), i), a[i] <= b[i]);
                    assert_eq!(F64x4::mask_lane(x.is_nan(), i), a[i].is_nan());
                    assert_eq!(F64x4::mask_lane(x.finite(), i), a[i].is_finite());
                    let m = x.gt(y) & !y.is_nan() | x.lt(y);
                    let e = a[i] > b[i] && !b[i].is_nan() || a[i] < b[i];
                    assert_eq!(F64x4::mask_lane(m, i), e);
                    let sel = F64x4::select(x.gt(y), x, y);
                    assert_eq!(
                        bits(sel.lane(i)),
                        bits(if a[i] > b[i] { a[i] } else { b[i] })
                    );
                }
            }
        }
        // The kernel over many angles, against the scalar kernel.
        for k in -4000..4000 {
            let a: [f64; 4] = std::array::from_fn(|l| k as f64 * 0.0123 + l as f64 * 0.77);
            let (s, c) = F64x4::from_array(a).sin_cos();
            for (i, x) in a.iter().enumerate() {
                let (ss, cs) = sincos::sin_cos(*x);
                assert_eq!(
                    (bits(s.lane(i)), bits(c.lane(i))),
                    (bits(ss), bits(cs)),
                    "{x}"
                );
            }
        }
    }
}
