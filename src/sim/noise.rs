//! Measurement noise: standard normals drawn ahead in blocks, for all of a batch's lanes at once.
//!
//! Each run owns one ChaCha8 stream ([`crate::seeds::Purpose::MeasurementNoise`]) and reads its
//! normals in order, six per controller update. Its normals are Box–Muller over the stream's
//! 64-bit words, three words for four normals:
//!
//! ```text
//! words (w₀, w₁, w₂) → u₁ₐ = 1 − m(w₀),  u₁ᵦ = 1 − m(w₁)     (52 random bits each: [2⁻⁵², 1])
//!                      vₐ = low 32 bits of w₂ / 2³²,  vᵦ = high 32 bits / 2³²           ([0, 1))
//! rₐ = √(−2 ln u₁ₐ),  (z₀, z₁) = (rₐ cos 2πvₐ, rₐ sin 2πvₐ),  and (z₂, z₃) likewise from (u₁ᵦ, vᵦ)
//! ```
//!
//! where `m(w)` puts the top 52 bits of `w` in a mantissa (`[0, 1 − 2⁻⁵²]`), with skidlab's own
//! `ln` ([`crate::numeric::ln`]) and sin/cos kernels, so the numbers do not depend on the
//! platform's libm. The radius takes 52 bits because it sets the tails; the angle needs no
//! more than 32 (a 2⁻³² turn is 1.5·10⁻⁹ rad). The largest |z| is √(−2 ln 2⁻⁵²) ≈ 8.49: the
//! tails beyond it (probability 2·10⁻¹⁷) are cut, far below anything a sweep can resolve.
//!
//! A block holds [`BLOCK`] normals of every lane, computed by straight loops over its groups and
//! lanes that the compiler vectorises across the lanes (the scalar ziggurat this replaces
//! branched per draw, took a 64-bit word per normal, and cost about a fifth of a run). A lane's
//! `k`-th normal depends only on its own stream and `k` — not on the block size, the batch or
//! the other lanes — and every lane reads six per update whether or not it still runs or is
//! noisy, so a run alone and the same run in a batch read the same numbers.
//!
//! A lane may instead read explicit normals ([`Noise::Normals`]): subset simulation moves a
//! run's noise as a vector in standard normal space, so the vector, not a seed, is the input.
//! The loop reads them exactly as it reads a stream's: in order, six per update, so a buffer
//! filled with a stream's normals gives the seeded run's bits.

use crate::numeric::{ln::ln, sincos, Real};
use rand::rngs::ChaCha8Rng;
use rand::RngExt;

/// Normals per component draw (one per measured component: X, Y, θ, Ẋ, Ẏ, θ̇).
pub const PER_UPDATE: usize = 6;

/// Normals per lane per refill: 16 updates' worth (a multiple of [`PER_UPDATE`], so an update
/// never straddles two blocks, and of 4, the normals of three words).
pub const BLOCK: usize = 96;

/// Words of each lane's stream per block.
const WORDS: usize = BLOCK / 4 * 3;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Where a run's measurement noise comes from.
#[derive(Clone, Copy, Debug)]
pub enum Noise<'a> {
    /// The run's seeded stream ([`crate::seeds::Purpose::MeasurementNoise`] under this seed):
    /// every sweep's runs.
    Seed(u64),
    /// Standard normals read in order, six per update; at least
    /// [`crate::sim::PreparedRun::noise_normals`] of them (see [`crate::sim::run_with_normals`]).
    Normals(&'a [f64]),
}

/// One lane's source of normals.
// One per lane in a Vec, as the streams were before: boxing the stream would only add an
// indirection to every refill.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum Source<'a> {
    Stream(ChaCha8Rng),
    /// Explicit normals and how many have been read.
    Buffer(&'a [f64], usize),
}

impl<'a> Source<'a> {
    /// The source a [`Noise`] names.
    pub(crate) fn of(noise: Noise<'a>) -> Self {
        match noise {
            Noise::Seed(s) => Source::Stream(crate::seeds::stream(
                s,
                crate::seeds::Purpose::MeasurementNoise,
            )),
            Noise::Normals(z) => Source::Buffer(z, 0),
        }
    }
}

/// The normals of a batch's lanes (one lane for a run alone).
#[derive(Debug)]
pub struct LaneNormals<'a, T> {
    sources: Vec<Source<'a>>,
    /// One lane's next words.
    lane_words: [u64; WORDS],
    /// Word `w` of lane `l` at `w · lanes + l`.
    words: Vec<u64>,
    /// Normal `k` of lane `l` at `k · lanes + l`.
    scratch: Vec<f64>,
    /// Normal `k` of every lane.
    block: Vec<T>,
    next: usize,
}

impl<T: Real> LaneNormals<'static, T> {
    /// Normals from one stream per lane (nothing is drawn until the first [`Self::update`]).
    pub fn new(rngs: Vec<ChaCha8Rng>) -> Self {
        LaneNormals::from_sources(rngs.into_iter().map(Source::Stream).collect())
    }
}

impl<'a, T: Real> LaneNormals<'a, T> {
    /// Normals from one source per lane.
    pub(crate) fn from_sources(sources: Vec<Source<'a>>) -> Self {
        assert_eq!(sources.len(), T::LANES, "one noise source per lane");
        LaneNormals {
            lane_words: [0; WORDS],
            words: vec![0; WORDS * T::LANES],
            scratch: vec![0.0; BLOCK * T::LANES],
            block: vec![T::splat(0.0); BLOCK],
            sources,
            next: BLOCK,
        }
    }

    /// The next update's six standard normals of every lane.
    #[inline(always)]
    pub fn update(&mut self) -> [T; PER_UPDATE] {
        if self.next == BLOCK {
            self.refill();
        }
        let mut z = [T::splat(0.0); PER_UPDATE];
        z.copy_from_slice(&self.block[self.next..self.next + PER_UPDATE]);
        self.next += PER_UPDATE;
        z
    }

    #[inline(always)]
    fn refill(&mut self) {
        let lanes = T::LANES;
        // Each lane's words in one call (the stream's next WORDS 64-bit words, as `next_u64`
        // would return them), then side by side.
        let mut buffers = false;
        for (l, source) in self.sources.iter_mut().enumerate() {
            let Source::Stream(rng) = source else {
                buffers = true;
                continue;
            };
            rng.fill(&mut self.lane_words[..]);
            for (w, word) in self.lane_words.iter().enumerate() {
                self.words[w * lanes + l] = *word;
            }
        }
        // A buffer lane's words are left as they were (finite normals, overwritten below).
        box_muller(lanes, &self.words, &mut self.scratch);
        if buffers {
            self.copy_buffers();
        }
        for (k, z) in self.block.iter_mut().enumerate() {
            *z = T::from_fn(|l| self.scratch[k * lanes + l]);
        }
        self.next = 0;
    }
}

impl<T> LaneNormals<'_, T> {
    /// Each buffer lane's next block (zeros past its end, which a validated run never reads).
    #[inline(never)]
    fn copy_buffers(&mut self) {
        let lanes = self.sources.len();
        for (l, source) in self.sources.iter_mut().enumerate() {
            if let Source::Buffer(z, at) = source {
                for k in 0..BLOCK {
                    self.scratch[k * lanes + l] = z.get(*at + k).copied().unwrap_or(0.0);
                }
                *at += BLOCK;
            }
        }
    }
}

/// The first `n` normals of seed `seed`'s noise stream, in the order a run reads them: the
/// buffer with which [`Noise::Normals`] gives [`Noise::Seed`]'s bits, and skidlab's one
/// generator of standard normals (platform-independent: its own `ln` and sin/cos).
pub fn stream_normals(seed: u64, n: usize) -> Vec<f64> {
    let rng = crate::seeds::stream(seed, crate::seeds::Purpose::MeasurementNoise);
    let mut s = LaneNormals::<f64>::new(vec![rng]);
    let mut z = Vec::with_capacity(n.next_multiple_of(PER_UPDATE));
    while z.len() < n {
        z.extend(s.update());
    }
    z.truncate(n);
    z
}

/// Normals from words (both laid out `[index · lanes + lane]`), four per three words of a lane
/// (see the module doc). Batches and runs alone take a loop over a fixed number of lanes, which
/// the compiler vectorises (with AVX2 where the CPU has it); any other lane count the same
/// arithmetic lane by lane.
fn box_muller(lanes: usize, words: &[u64], out: &mut [f64]) {
    debug_assert_eq!(words.len() * 4, out.len() * 3);
    match lanes {
        1 => box_muller_baseline::<1>(words, out),
        4 => box_muller_best::<4>(words, out),
        8 => box_muller_best::<8>(words, out),
        _ => {
            for (w, o) in words
                .chunks_exact(3 * lanes)
                .zip(out.chunks_exact_mut(4 * lanes))
            {
                for l in 0..lanes {
                    let z = four_normals(w[l], w[lanes + l], w[2 * lanes + l]);
                    for (k, z) in z.into_iter().enumerate() {
                        o[k * lanes + l] = z;
                    }
                }
            }
        }
    }
}

/// With AVX2 where the CPU has it.
#[inline(always)]
fn box_muller_best<const L: usize>(words: &[u64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { box_muller_avx2::<L>(words, out) };
    }
    box_muller_baseline::<L>(words, out)
}

// Out of line: inlined into the loop's big function, the compiler turns the quadrant selects
// into branches and leaves the lanes one at a time.
#[inline(never)]
fn box_muller_baseline<const L: usize>(words: &[u64], out: &mut [f64]) {
    box_muller_lanes::<L>(words, out)
}

/// [`box_muller_lanes`] compiled with AVX2 (the same IEEE operations, so the same bits).
///
/// # Safety
/// The CPU must support AVX2 (`is_x86_feature_detected!("avx2")`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn box_muller_avx2<const L: usize>(words: &[u64], out: &mut [f64]) {
    box_muller_lanes::<L>(words, out)
}

#[inline(always)]
fn box_muller_lanes<const L: usize>(words: &[u64], out: &mut [f64]) {
    let (words, _) = words.as_chunks::<L>();
    let (out, _) = out.as_chunks_mut::<L>();
    for (w, o) in words.chunks_exact(3).zip(out.chunks_exact_mut(4)) {
        for l in 0..L {
            let z = four_normals(w[0][l], w[1][l], w[2][l]);
            for k in 0..4 {
                o[k][l] = z[k];
            }
        }
    }
}

/// Four normals from three words (see the module doc).
#[inline(always)]
fn four_normals(w0: u64, w1: u64, w2: u64) -> [f64; 4] {
    // Random bits as the mantissa of a number in [1, 2), minus 1: no integer-to-float
    // conversion, which x86-64 has no vector instruction for before AVX-512.
    let unit52 = |w: u64| f64::from_bits(0x3FF0_0000_0000_0000 | (w >> 12)) - 1.0;
    let unit32 = |w: u64| f64::from_bits(0x3FF0_0000_0000_0000 | ((w & 0xFFFF_FFFF) << 20)) - 1.0;
    let ra = (-2.0 * ln(1.0 - unit52(w0))).sqrt();
    let rb = (-2.0 * ln(1.0 - unit52(w1))).sqrt();
    // 2πv < 2π, well inside the sin/cos kernel's range: no fallback needed.
    let (sa, ca) = sincos::sin_cos_kernel(TWO_PI * unit32(w2));
    let (sb, cb) = sincos::sin_cos_kernel(TWO_PI * unit32(w2 >> 32));
    [ra * ca, ra * sa, rb * cb, rb * sb]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::Lanes;
    use crate::seeds::{run_seed, stream, Purpose};
    use rand::Rng;

    /// Φ(x) from the complementary error function (Numerical Recipes' erfcc, |error| < 1.2e-7):
    /// accurate enough for a KS test on 10⁷ draws, whose critical distance is about 6e-4.
    fn phi(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.5 * z);
        let poly = -z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
        let erfc = t * poly.exp();
        if x >= 0.0 {
            1.0 - 0.5 * erfc
        } else {
            0.5 * erfc
        }
    }

    /// The first `n` normals of run seed `seed`'s noise stream, read as a run alone reads them.
    fn draws(seed: u64, n: usize) -> Vec<f64> {
        stream_normals(seed, n)
    }

    /// Where `z` departs from N(0, 1), if it does: mean, variance, skewness and excess kurtosis
    /// beyond 5 standard errors of N(0, 1)'s; a Kolmogorov–Smirnov distance above its 0.1 %
    /// critical value (1.95/√n); frequencies beyond 3σ and 4σ beyond 5 standard errors of
    /// 2.700e-3 and 6.334e-5.
    fn departure_from_normal(mut z: Vec<f64>) -> Option<String> {
        let nf = z.len() as f64;
        let mean = z.iter().sum::<f64>() / nf;
        let m = |p: i32| z.iter().map(|v| (v - mean).powi(p)).sum::<f64>() / nf;
        let (var, m3, m4) = (m(2), m(3), m(4));
        let skew = m3 / var.powf(1.5);
        let kurt = m4 / (var * var) - 3.0;
        let mut checks = vec![
            ("mean", mean.abs() / (1.0 / nf).sqrt()),
            ("variance", (var - 1.0).abs() / (2.0 / nf).sqrt()),
            ("skewness", skew.abs() / (6.0 / nf).sqrt()),
            ("excess kurtosis", kurt.abs() / (24.0 / nf).sqrt()),
        ];
        for (name, k, p) in [
            ("beyond 3σ", 3.0, 2.699_796_063_260_2e-3),
            ("beyond 4σ", 4.0, 6.334_248_366_623_9e-5),
        ] {
            let f = z.iter().filter(|v| v.abs() > k).count() as f64 / nf;
            checks.push((name, (f - p).abs() / (p / nf).sqrt()));
        }
        if let Some((name, se)) = checks.iter().find(|(_, se)| *se >= 5.0) {
            return Some(format!("{name} is {se:.1} standard errors off"));
        }
        z.sort_by(f64::total_cmp);
        let d = z
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let c = phi(x);
                (c - i as f64 / nf)
                    .abs()
                    .max(((i + 1) as f64 / nf - c).abs())
            })
            .fold(0.0, f64::max);
        (d >= 1.95 / nf.sqrt()).then(|| format!("KS distance {d:.2e}"))
    }

    /// 10⁷ draws pass every check, and never exceed the documented bound.
    #[test]
    fn ten_million_draws_are_standard_normal() {
        let z = draws(2026, 10_000_000);
        assert!(z.iter().all(|v| v.abs() < 8.5), "|z| ≤ √(−2 ln 2⁻⁵²)");
        assert_eq!(departure_from_normal(z), None);
    }

    /// The checks can fail: they reject draws 2 % too wide, shifted by 0.01, or with a tail
    /// cut at 3.5σ, on 10⁶ draws.
    #[test]
    fn the_checks_reject_slightly_wrong_normals() {
        let z = draws(7, 1_000_000);
        assert_eq!(departure_from_normal(z.clone()), None);
        let wide = z.iter().map(|v| v * 1.02).collect();
        assert!(departure_from_normal(wide).unwrap().starts_with("variance"));
        let shifted = z.iter().map(|v| v + 0.01).collect();
        assert!(departure_from_normal(shifted).unwrap().starts_with("mean"));
        let cut = z.iter().map(|v| v.clamp(-3.5, 3.5)).collect();
        assert!(departure_from_normal(cut).is_some());
    }

    fn corr(a: &[f64], b: &[f64]) -> f64 {
        let m = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / m, b.iter().sum::<f64>() / m);
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    }

    /// Neighbouring draws of one stream (lags 1–7, so the Box–Muller partners and the normals
    /// that share a word), their squares (partners share a radius) and the same draw of
    /// neighbouring runs' streams (as a batch's lanes see them) are uncorrelated: |r| within
    /// 5/√n.
    #[test]
    fn draws_are_uncorrelated_across_lags_lanes_and_streams() {
        let n = 1_000_000;
        let bound = 5.0 / (n as f64).sqrt();
        let z = draws(1, n + 8);
        let sq: Vec<f64> = z.iter().map(|v| v * v).collect();
        for lag in 1..8 {
            let r = corr(&z[..n], &z[lag..n + lag]);
            assert!(r.abs() < bound, "lag {lag}: r = {r}");
            let r = corr(&sq[..n], &sq[lag..n + lag]);
            assert!(r.abs() < bound, "squares, lag {lag}: r = {r}");
        }
        // Four neighbouring runs of one sweep, drawn as the lanes of one batch.
        let seeds: Vec<u64> = (0..4).map(|k| run_seed(9, k)).collect();
        let mut batch = LaneNormals::<Lanes<4>>::new(
            seeds
                .iter()
                .map(|s| stream(*s, Purpose::MeasurementNoise))
                .collect(),
        );
        let mut lanes: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
        while lanes[0].len() < n {
            for z in batch.update() {
                for (l, v) in lanes.iter_mut().enumerate() {
                    v.push(z.lane(l));
                }
            }
        }
        for a in 0..4 {
            for b in a + 1..4 {
                let r = corr(&lanes[a][..n], &lanes[b][..n]);
                assert!(r.abs() < bound, "lanes {a}, {b}: r = {r}");
            }
        }
        // A lane in a batch reads what the same run alone reads.
        for (l, s) in seeds.iter().enumerate() {
            assert_eq!(lanes[l][..1000], draws(*s, 1000)[..]);
        }
    }

    /// Normals continue the ChaCha8 stream across blocks, four per three words as documented.
    #[test]
    fn blocks_continue_the_stream_as_documented() {
        let z = draws(3, 3 * BLOCK + 12);
        let mut rng = stream(3, Purpose::MeasurementNoise);
        let mut expected = vec![];
        while expected.len() < z.len() {
            let w: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
            let m = |w: u64| (w >> 12) as f64 / 2f64.powi(52);
            let ra = (-2.0 * (1.0 - m(w[0])).ln()).sqrt();
            let rb = (-2.0 * (1.0 - m(w[1])).ln()).sqrt();
            let va = (w[2] & 0xFFFF_FFFF) as f64 / 2f64.powi(32) * TWO_PI;
            let vb = (w[2] >> 32) as f64 / 2f64.powi(32) * TWO_PI;
            expected.extend([ra * va.cos(), ra * va.sin(), rb * vb.cos(), rb * vb.sin()]);
        }
        // The reference uses the platform's ln/sin/cos: equal to within a few ulps of 8.5.
        for (k, (a, b)) in z.iter().zip(&expected).enumerate() {
            assert!((a - b).abs() < 1e-14, "normal {k}: {a} vs {b}");
        }
    }
}
