//! The number type of the simulation core: one `f64`, or several runs' `f64`s advanced in
//! lock-step ([`Lanes`]).
//!
//! The model, controllers, integrators and loop are written once, generic over [`Real`]. Every
//! operation on [`Lanes`] is the same IEEE-754 operation applied lane by lane (no fused
//! multiply-add, no reassociation, the same [`sincos`] kernel), so lane `i` of a batch is
//! bit-identical to the same run simulated alone with `f64` — a contract the tests pin.

// `F64x4` executes AVX2 instructions in safe functions, so it may be public only where the
// build itself already assumes AVX2 (`-C target-feature=+avx2`, as the stage bench is built);
// otherwise it is the crate's own, used only behind the loop's runtime AVX2 check.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
pub mod avx2;
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
pub(crate) mod avx2;
pub mod lanes;
pub mod ln;
pub mod pair;
pub mod sincos;

pub use lanes::{Lanes, LanesMask};

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A lane-wise real number: `f64` (one lane) or [`Lanes`].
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
    /// `(sin, cos)` by [`sincos::sin_cos`].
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

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn set_lane(&mut self, _i: usize, v: f64) {
        *self = v;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        sincos::sin_cos(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    #[inline(always)]
    fn sign(self) -> Self {
        sign(self)
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn mask_lane(m: bool, _i: usize) -> bool {
        m
    }
}

/// `(x > 0) − (x < 0)`: 1, −1, or +0 for ±0 and NaN (the scalar operation of [`Real::sign`]).
#[inline(always)]
pub fn sign(x: f64) -> f64 {
    f64::from(u8::from(x > 0.0)) - f64::from(u8::from(x < 0.0))
}

/// Lane `i` is `f(&items[i])`: builds a batch's parameter from its runs' scalar ones.
#[inline]
pub fn gather<T: Real, S>(items: &[S], f: impl Fn(&S) -> f64) -> T {
    debug_assert_eq!(items.len(), T::LANES);
    T::from_fn(|i| f(&items[i]))
}

/// Generates `gather(lanes: &[S<f64>]) -> S<T>` for a struct `S<T>` of the core: one run per
/// lane. Fields are listed by kind: `lanes` (`T`), `pairs` (`[T; 2]`), `nested` (`name: Type`,
/// a struct with its own `gather`) and `shared` (`Copy` values every lane must agree on, such
/// as a friction law: the batch key guarantees it; checked in debug builds).
macro_rules! gather_lanes {
    ($ty:ident {
        lanes: [$($f:ident),* $(,)?]
        $(, pairs: [$($p:ident),* $(,)?])?
        $(, nested: [$($n:ident: $nty:ident),* $(,)?])?
        $(, shared: [$($c:ident),* $(,)?])?
        $(,)?
    }) => {
        impl<T: $crate::numeric::Real> $ty<T> {
            /// One lane per run (the runs of one batch).
            pub fn gather(lanes: &[$ty]) -> Self {
                let lane = |f: &dyn Fn(&$ty) -> f64| $crate::numeric::gather::<T, _>(lanes, f);
                $($(debug_assert!(
                    lanes.iter().all(|s| s.$c == lanes[0].$c),
                    concat!("a batch shares ", stringify!($c))
                );)*)?
                $ty {
                    $($f: lane(&|s| s.$f),)*
                    $($($p: [lane(&|s| s.$p[0]), lane(&|s| s.$p[1])],)*)?
                    $($($n: $nty::gather(&lanes.iter().map(|s| s.$n).collect::<Vec<_>>()),)*)?
                    $($($c: lanes[0].$c,)*)?
                }
            }
        }
    };
}
pub(crate) use gather_lanes;
