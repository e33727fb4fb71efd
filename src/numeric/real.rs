//! The [`Real`] trait the simulation core is written against, and the scalar sign it defines
//! lane by lane. Its implementations live beside the types: `f64` in `scalar.rs`, [`Lanes`](super::Lanes)
//! in `lanes.rs`, the AVX2 type in `avx2.rs`.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A lane-wise real number: `f64` (one lane) or [`Lanes`](super::Lanes).
///
/// Arithmetic with a plain `f64` on the right (`x * 2.0`) applies the constant to every lane.
/// Comparisons return a [`Real::Mask`], and [`Real::select`] replaces branches, so the same code
/// serves one run and a batch. A `Real` is also a scalar of nalgebra's fixed-size matrices
/// (`nalgebra::Matrix2<T>`), whose products are the same lane-wise IEEE operations.
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + 'static
    + num_traits::Zero
    + num_traits::One
    + AddAssign
    + SubAssign
    + MulAssign
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// One boolean per lane.
    type Mask: Copy
        + Debug
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// Number of lanes.
    const LANES: usize;

    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane `i` is `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Set lane `i`.
    fn set_lane(&mut self, i: usize, v: f64);
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn tanh(self) -> Self;
    /// `(sin, cos)` by [`super::sincos::sin_cos`].
    fn sin_cos(self) -> (Self, Self);
    /// Lane-wise `self > o` (false where either is NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// Lane-wise `self < o` (false where either is NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// Lane-wise `self >= o` (false where either is NaN).
    fn ge(self, o: Self) -> Self::Mask;
    /// Lane-wise `self <= o` (false where either is NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// Lane-wise `is_nan`.
    fn is_nan(self) -> Self::Mask;
    /// Lane-wise sign with `sgn(±0) = 0` (and 0 for NaN): `(x > 0) − (x < 0)`, two compares
    /// and a subtraction rather than two selects.
    fn sign(self) -> Self;
    /// Lane-wise `is_finite`.
    fn finite(self) -> Self::Mask;
    /// Lane-wise `if m { a } else { b }`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Lane `i` of a mask.
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
}

/// `(x > 0) − (x < 0)`: 1, −1, or +0 for ±0 and NaN (the scalar operation of [`Real::sign`]).
#[inline(always)]
pub fn sign(x: f64) -> f64 {
    f64::from(u8::from(x > 0.0)) - f64::from(u8::from(x < 0.0))
}
