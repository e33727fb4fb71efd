//! `L` runs' numbers side by side: a fixed array whose every operation is the scalar operation per
//! lane, written as plain loops over `[f64; L]`. The portable batch type (the baseline, and every
//! target without AVX2). The compiler may vectorise those loops in small functions, but in the
//! loop's big function it keeps them as scalars (measured: four `vmulsd` per multiplication);
//! the lanes then still overlap as independent instruction chains. With AVX2 the batches use
//! explicit registers instead (`numeric::avx2`, the crate's own).

use super::{sincos, Real};
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// `L` lanes of `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const L: usize>(pub [f64; L]);

/// `L` lane booleans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LanesMask<const L: usize>(pub [bool; L]);

#[inline(always)]
fn map<const L: usize>(a: [f64; L], f: impl Fn(f64) -> f64) -> Lanes<L> {
    let mut o = [0.0; L];
    for i in 0..L {
        o[i] = f(a[i]);
    }
    Lanes(o)
}

#[inline(always)]
fn zip<const L: usize>(a: [f64; L], b: [f64; L], f: impl Fn(f64, f64) -> f64) -> Lanes<L> {
    let mut o = [0.0; L];
    for i in 0..L {
        o[i] = f(a[i], b[i]);
    }
    Lanes(o)
}

macro_rules! binop {
    ($tr:ident, $m:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: Self) -> Self {
                zip(self.0, o.0, |a, b| a $op b)
            }
        }
        impl<const L: usize> $tr<f64> for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: f64) -> Self {
                map(self.0, |a| a $op o)
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

// What nalgebra's fixed-size matrices need of a scalar (`x += y` is `x = x + y`, lane by lane).
macro_rules! assignop {
    ($tr:ident, $m:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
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

impl<const L: usize> num_traits::Zero for Lanes<L> {
    #[inline(always)]
    fn zero() -> Self {
        Lanes([0.0; L])
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl<const L: usize> num_traits::One for Lanes<L> {
    #[inline(always)]
    fn one() -> Self {
        Lanes([1.0; L])
    }
}

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        map(self.0, |a| -a)
    }
}

macro_rules! maskop {
    ($tr:ident, $m:ident, $op:tt) => {
        impl<const L: usize> $tr for LanesMask<L> {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: Self) -> Self {
                let mut r = [false; L];
                for i in 0..L {
                    r[i] = self.0[i] $op o.0[i];
                }
                LanesMask(r)
            }
        }
    };
}
maskop!(BitAnd, bitand, &);
maskop!(BitOr, bitor, |);

impl<const L: usize> Not for LanesMask<L> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        LanesMask(self.0.map(|b| !b))
    }
}

#[inline(always)]
fn cmp<const L: usize>(a: [f64; L], b: [f64; L], f: impl Fn(f64, f64) -> bool) -> LanesMask<L> {
    let mut r = [false; L];
    for i in 0..L {
        r[i] = f(a[i], b[i]);
    }
    LanesMask(r)
}

impl<const L: usize> Real for Lanes<L> {
    type Mask = LanesMask<L>;
    const LANES: usize = L;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; L])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        self.0[i] = v;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        map(self.0, f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        map(self.0, f64::abs)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        map(self.0, f64::tanh)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        // All lanes through the branch-free kernel (vectorised), then the rare out-of-range lane
        // through the same fallback the scalar path takes.
        let mut s = [0.0; L];
        let mut c = [0.0; L];
        for i in 0..L {
            (s[i], c[i]) = sincos::sin_cos_kernel(self.0[i]);
        }
        let mut any = false;
        for i in 0..L {
            any |= sincos::needs_fallback(self.0[i]);
        }
        if any {
            for i in 0..L {
                (s[i], c[i]) = sincos::sin_cos(self.0[i]);
            }
        }
        (Lanes(s), Lanes(c))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> LanesMask<L> {
        cmp(self.0, o.0, |a, b| a > b)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> LanesMask<L> {
        cmp(self.0, o.0, |a, b| a < b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> LanesMask<L> {
        cmp(self.0, o.0, |a, b| a >= b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> LanesMask<L> {
        cmp(self.0, o.0, |a, b| a <= b)
    }
    #[inline(always)]
    fn is_nan(self) -> LanesMask<L> {
        LanesMask(self.0.map(f64::is_nan))
    }
    #[inline(always)]
    fn sign(self) -> Self {
        map(self.0, super::sign)
    }
    #[inline(always)]
    fn finite(self) -> LanesMask<L> {
        LanesMask(self.0.map(f64::is_finite))
    }
    #[inline(always)]
    fn select(m: LanesMask<L>, a: Self, b: Self) -> Self {
        Lanes(std::array::from_fn(
            |i| if m.0[i] { a.0[i] } else { b.0[i] },
        ))
    }
    #[inline(always)]
    fn mask_lane(m: LanesMask<L>, i: usize) -> bool {
        m.0[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of a batch is the scalar operation per lane, bit for bit.
    #[test]
    fn lanes_match_scalar_operations_bitwise() {
        let a = [0.3, -1.7, 1e5 + 3.0, f64::NAN];
        let b = [2.1, 0.0, -4.5, 1.0];
        let (x, y) = (Lanes(a), Lanes(b));
        let (s, c) = x.sin_cos();
        for i in 0..4 {
            let bits = |v: f64| v.to_bits();
            assert_eq!(bits((x + y).0[i]), bits(a[i] + b[i]));
            assert_eq!(bits((x - y).0[i]), bits(a[i] - b[i]));
            assert_eq!(bits((x * y).0[i]), bits(a[i] * b[i]));
            assert_eq!(bits((x / y).0[i]), bits(a[i] / b[i]));
            assert_eq!(bits((x * 3.0).0[i]), bits(a[i] * 3.0));
            assert_eq!(bits(x.sqrt().0[i]), bits(a[i].sqrt()));
            let (ss, cs) = Real::sin_cos(a[i]);
            assert_eq!((bits(s.0[i]), bits(c.0[i])), (bits(ss), bits(cs)));
            assert_eq!(Lanes::mask_lane(x.gt(y), i), a[i] > b[i]);
            assert_eq!(Lanes::mask_lane(x.lt(y), i), a[i] < b[i]);
            assert_eq!(Lanes::mask_lane(x.ge(y), i), a[i] >= b[i]);
            assert_eq!(Lanes::mask_lane(x.le(y), i), a[i] <= b[i]);
            assert_eq!(Lanes::mask_lane(x.is_nan(), i), a[i].is_nan());
            assert_eq!(bits(x.sign().0[i]), bits(Real::sign(a[i])));
            let sel = Lanes::select(x.gt(y), x, y);
            assert_eq!(bits(sel.0[i]), bits(if a[i] > b[i] { a[i] } else { b[i] }));
        }
    }
}
