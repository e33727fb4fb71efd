//! Sobol' points in base 2 (Joe–Kuo direction numbers) with optional scrambling, computed
//! point by point: point `n` is a pure function of the direction numbers, the scramble and `n`,
//! so sharded, threaded and resumed sweeps see the same points.
//!
//! Unscrambled, point `n` of dimension `k` is
//!
//! x_{n,k} = 2⁻ᴮ · ⊕_{i : bit i of g(n) is set} v_{k,i},  g(n) = n ⊕ ⌊n/2⌋ (the Gray code),
//!
//! with B = 30 bits and v_{k,i} = m_{k,i+1} · 2^{B−1−i}: exactly the points, in the order, of
//! `scipy.stats.qmc.Sobol(d, scramble=False)` (scipy draws them by the Gray-code recurrence).
//! Scrambled, as scipy does it: a random linear matrix scramble (a lower-triangular binary
//! matrix with unit diagonal per dimension, applied to the direction numbers) and a random
//! digital shift (XOR), both drawn from a seeded stream (Owen 2003; Matoušek 1998). scipy's
//! own random draws cannot be reproduced, so scrambled points match scipy in law, not in value.

use super::joe_kuo::{DIMS, POLY, VINIT};
use rand::RngExt;

/// Bits per coordinate: points are multiples of 2⁻³⁰, and at most 2³⁰ of them are distinct.
pub const BITS: u32 = 30;

/// The largest number of points a sequence gives (2³⁰).
pub const MAX_POINTS: u64 = 1 << BITS;

/// Why a Sobol' sequence cannot be made.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SobolError {
    #[error("a Sobol' design has at most {DIMS} dimensions (random axes), got {0}")]
    TooManyDims(usize),
    #[error("a Sobol' design needs at least one dimension")]
    NoDims,
}

/// A (scrambled) Sobol' sequence of `dims` dimensions.
#[derive(Clone, Debug, PartialEq)]
pub struct Sobol {
    /// Direction numbers (scrambled, if so), `dims` × [`BITS`].
    v: Vec<[u32; BITS as usize]>,
    /// Digital shift per dimension (0 unscrambled).
    shift: Vec<u32>,
}

/// The unscrambled direction numbers v_{k,0…B−1} of dimension `k` (Bratley and Fox 1988,
/// the recurrence scipy's `_initialize_v` uses).
fn direction_numbers(k: usize) -> [u32; BITS as usize] {
    let b = BITS as usize;
    let mut m = [0u32; BITS as usize];
    if k == 0 {
        m = [1; BITS as usize];
    } else {
        let p = POLY[k];
        let s = (31 - p.leading_zeros()) as usize; // degree
        m[..s].copy_from_slice(&VINIT[k][..s]);
        for j in s..b {
            let mut new = m[j - s];
            let mut pow2 = 1u32;
            for t in 0..s {
                pow2 <<= 1;
                if (p >> (s - 1 - t)) & 1 == 1 {
                    new ^= pow2 * m[j - t - 1];
                }
            }
            m[j] = new;
        }
    }
    let mut v = [0u32; BITS as usize];
    for i in 0..b {
        v[i] = m[i] << (b - 1 - i);
    }
    v
}

impl Sobol {
    /// The first `dims` dimensions, scrambled with a stream seeded by `scramble` (or not).
    pub fn new(dims: usize, scramble: Option<u64>) -> Result<Sobol, SobolError> {
        if dims == 0 {
            return Err(SobolError::NoDims);
        }
        if dims > DIMS {
            return Err(SobolError::TooManyDims(dims));
        }
        let mut v: Vec<[u32; BITS as usize]> = (0..dims).map(direction_numbers).collect();
        let mut shift = vec![0u32; dims];
        if let Some(seed) = scramble {
            let mut rng = crate::seeds::stream(seed, crate::seeds::Purpose::Design);
            for (vk, sk) in v.iter_mut().zip(&mut shift) {
                *vk = linear_matrix_scramble(vk, &mut rng);
                *sk = rng.random::<u32>() >> (32 - BITS);
            }
        }
        Ok(Sobol { v, shift })
    }

    /// Dimensions.
    pub fn dims(&self) -> usize {
        self.v.len()
    }

    /// Coordinate `k` of point `n` as an integer multiple of 2⁻³⁰ (`n` < 2³⁰).
    pub fn point_bits(&self, n: u64, k: usize) -> u32 {
        let mut g = (n ^ (n >> 1)) & (MAX_POINTS - 1);
        let mut x = self.shift[k];
        let v = &self.v[k];
        while g != 0 {
            x ^= v[g.trailing_zeros() as usize];
            g &= g - 1;
        }
        x
    }

    /// Coordinate `k` of point `n`, in [0, 1).
    pub fn point(&self, n: u64, k: usize) -> f64 {
        self.point_bits(n, k) as f64 / MAX_POINTS as f64
    }

    /// Coordinate `k` of point `n` at the centre of its 2⁻³⁰ cell, in (0, 1): what a quantile
    /// function is given, so that the point 0 maps to a finite normal value.
    pub fn point_open(&self, n: u64, k: usize) -> f64 {
        (self.point_bits(n, k) as f64 + 0.5) / MAX_POINTS as f64
    }
}

/// Matoušek's linear matrix scramble of one dimension's direction numbers: digit t (most
/// significant first) of each becomes the GF(2) dot product of row t of a random
/// lower-triangular matrix with unit diagonal and the digits 1…t.
fn linear_matrix_scramble(
    v: &[u32; BITS as usize],
    rng: &mut rand::rngs::ChaCha8Rng,
) -> [u32; BITS as usize] {
    let b = BITS as usize;
    // Row t as a mask over digit positions (digit t sits at bit b−1−t): unit diagonal, random
    // entries left of it (more significant digits), none right of it.
    let rows: Vec<u32> = (0..b)
        .map(|t| {
            let diag = 1u32 << (b - 1 - t);
            let above = !((diag << 1).wrapping_sub(1)) & ((1u32 << b) - 1);
            diag | (rng.random::<u32>() & above)
        })
        .collect();
    let mut out = [0u32; BITS as usize];
    for (o, &x) in out.iter_mut().zip(v) {
        for (t, row) in rows.iter().enumerate() {
            if (row & x).count_ones() % 2 == 1 {
                *o |= 1 << (b - 1 - t);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first points of five dimensions, as the definition gives them (and as scipy prints
    /// them: CI compares 2¹⁰ points of 64 dimensions with scipy itself).
    #[test]
    fn the_first_points_are_the_definitions() {
        let s = Sobol::new(5, None).unwrap();
        let p = |n| (0..5).map(|k| s.point(n, k)).collect::<Vec<_>>();
        assert_eq!(p(0), [0.0; 5]);
        assert_eq!(p(1), [0.5; 5]);
        assert_eq!(p(2), [0.75, 0.25, 0.25, 0.25, 0.75]);
        assert_eq!(p(4), [0.375, 0.375, 0.625, 0.875, 0.375]);
    }

    /// A (t, m, s)-net property: every dimension's first 2^m points hit each of the 2^m
    /// intervals [i/2^m, (i+1)/2^m) exactly once, scrambled or not (both operations are
    /// bijections of the digits that keep the first m digits' dependence triangular).
    #[test]
    fn each_dimension_is_stratified_at_every_power_of_two() {
        for scramble in [None, Some(7)] {
            let s = Sobol::new(super::DIMS, scramble).unwrap();
            for m in [1u32, 4, 10] {
                for k in 0..s.dims() {
                    let mut hit = vec![false; 1 << m];
                    for n in 0..(1u64 << m) {
                        let cell = (s.point_bits(n, k) >> (BITS - m)) as usize;
                        assert!(!hit[cell], "dim {k}, 2^{m} points: cell {cell} twice");
                        hit[cell] = true;
                    }
                }
            }
        }
    }

    #[test]
    fn scrambles_differ_by_seed_and_repeat() {
        let a = Sobol::new(3, Some(1)).unwrap();
        let b = Sobol::new(3, Some(2)).unwrap();
        assert_eq!(a, Sobol::new(3, Some(1)).unwrap());
        assert_ne!(a.point_bits(5, 1), b.point_bits(5, 1));
        assert_eq!(
            Sobol::new(65, None).unwrap_err(),
            SobolError::TooManyDims(65)
        );
    }

    /// Scrambled points are uniform: the mean of x and of x² over 2¹² points of every
    /// dimension is within 1e-3 of 1/2 and 1/3 (QMC error ~ 1/N here).
    #[test]
    fn scrambled_moments_are_uniforms() {
        let s = Sobol::new(16, Some(11)).unwrap();
        let n = 1u64 << 12;
        for k in 0..16 {
            let (m1, m2) = (0..n).fold((0.0, 0.0), |(a, b), i| {
                let x = s.point_open(i, k);
                (a + x, b + x * x)
            });
            assert!((m1 / n as f64 - 0.5).abs() < 1e-3, "dim {k}");
            assert!((m2 / n as f64 - 1.0 / 3.0).abs() < 1e-3, "dim {k}");
        }
    }
}
