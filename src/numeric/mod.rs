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
mod real;
mod scalar;
pub mod sincos;

pub use lanes::{Lanes, LanesMask};
pub use real::{sign, Real};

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
