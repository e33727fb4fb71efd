//! Two of a lane type side by side: twice the lanes, and two independent dependency chains.
//!
//! The loop's arithmetic is one long chain per step (six Runge–Kutta stages in sequence), so a
//! single AVX2 register of four runs leaves most of the core's floating-point pipes idle while
//! each stage waits for the previous one. `Pair<F64x4>` advances eight runs as two interleaved
//! chains of four; every operation is still the scalar IEEE operation per lane.

use super::Real;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// Lanes `0..T::LANES` in `.0`, the rest in `.1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair<T>(pub T, pub T);

/// A [`Pair`]'s lane booleans.
#[derive(Clone, Copy, Debug)]
pub struct PairMask<M>(M, M);

macro_rules! binop {
    ($tr:ident, $m:ident) => {
        impl<T: Real> $tr for Pair<T> {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: Self) -> Self {
                Pair(self.0.$m(o.0), self.1.$m(o.1))
            }
        }
        impl<T: Real> $tr<f64> for Pair<T> {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: f64) -> Self {
                Pair(self.0.$m(o), self.1.$m(o))
            }
        }
    };
}
binop!(Add, add);
binop!(Sub, sub);
binop!(Mul, mul);
binop!(Div, div);

macro_rules! assignop {
    ($tr:ident, $m:ident, $op:tt) => {
        impl<T: Real> $tr for Pair<T> {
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

impl<T: Real> Neg for Pair<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pair(-self.0, -self.1)
    }
}

impl<T: Real> num_traits::Zero for Pair<T> {
    #[inline(always)]
    fn zero() -> Self {
        Pair(T::zero(), T::zero())
    }
    fn is_zero(&self) -> bool {
        self.0.is_zero() && self.1.is_zero()
    }
}

impl<T: Real> num_traits::One for Pair<T> {
    #[inline(always)]
    fn one() -> Self {
        Pair(T::one(), T::one())
    }
}

impl<M: BitAnd<Output = M>> BitAnd for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        PairMask(self.0 & o.0, self.1 & o.1)
    }
}

impl<M: BitOr<Output = M>> BitOr for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        PairMask(self.0 | o.0, self.1 | o.1)
    }
}

impl<M: Not<Output = M>> Not for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        PairMask(!self.0, !self.1)
    }
}

impl<T: Real> Real for Pair<T> {
    type Mask = PairMask<T::Mask>;
    const LANES: usize = 2 * T::LANES;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        Pair(T::splat(v), T::splat(v))
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let a = T::from_fn(&mut f);
        Pair(a, T::from_fn(|i| f(T::LANES + i)))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        if i < T::LANES {
            self.0.lane(i)
        } else {
            self.1.lane(i - T::LANES)
        }
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        if i < T::LANES {
            self.0.set_lane(i, v)
        } else {
            self.1.set_lane(i - T::LANES, v)
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pair(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        Pair(self.0.tanh(), self.1.tanh())
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let ((s0, c0), (s1, c1)) = (self.0.sin_cos(), self.1.sin_cos());
        (Pair(s0, s1), Pair(c0, c1))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        PairMask(self.0.gt(o.0), self.1.gt(o.1))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        PairMask(self.0.lt(o.0), self.1.lt(o.1))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        PairMask(self.0.ge(o.0), self.1.ge(o.1))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self::Mask {
        PairMask(self.0.le(o.0), self.1.le(o.1))
    }
    #[inline(always)]
    fn is_nan(self) -> Self::Mask {
        PairMask(self.0.is_nan(), self.1.is_nan())
    }
    #[inline(always)]
    fn sign(self) -> Self {
        Pair(self.0.sign(), self.1.sign())
    }
    #[inline(always)]
    fn finite(self) -> Self::Mask {
        PairMask(self.0.finite(), self.1.finite())
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Pair(T::select(m.0, a.0, b.0), T::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn mask_lane(m: Self::Mask, i: usize) -> bool {
        if i < T::LANES {
            T::mask_lane(m.0, i)
        } else {
            T::mask_lane(m.1, i - T::LANES)
        }
    }
}
