//! `cargo bench --bench stages`: the cost of each stage of a batched paper-length run, in ns per
//! call on one core, and what it adds up to per run (the profile behind the README's
//! performance notes). A run of the paper's hardest scenario is 8 000 DP5 steps (6 plant
//! evaluations each, so 48 000), 4 000 controller updates and torque maps (10 ms hold), and
//! 24 000 normals (6 per update); a batch advances `BATCH_LANES` (8) runs.
//!
//! Sweeps run batches with AVX2 (chosen at run time); to time the stages as sweeps run them,
//! build the bench for it: `RUSTFLAGS="-C target-feature=+avx2" cargo bench --bench stages`
//! (no FMA: the results stay the scalar IEEE operations).

use skidlab::control::{Controller, ControllerLanes, Dfl, LaneSetup, Lyapunov, TorqueMap};
use skidlab::integrate::{DormandPrince5, FixedStep};
use skidlab::model::{Plant, RobotParams, SkidSteerPlant};
use skidlab::numeric::{Lanes, Real};
use skidlab::reference::{Reference, ReferenceSpec};
use std::hint::black_box;
use std::time::Instant;

/// The batch type sweeps use: two AVX2 registers where compiled for AVX2, else the baseline's
/// eight lanes.
#[cfg(target_feature = "avx2")]
type B = skidlab::numeric::pair::Pair<skidlab::numeric::avx2::F64x4>;
#[cfg(not(target_feature = "avx2"))]
type B = Lanes<8>;
const LANES: usize = skidlab::sim::BATCH_LANES;
const LF: f64 = LANES as f64;

/// ns per call of `f`, over `n` calls (after a warm-up of n/10).
fn ns(n: u64, mut f: impl FnMut(u64)) -> f64 {
    for i in 0..n / 10 {
        f(i);
    }
    let t0 = Instant::now();
    for i in 0..n {
        f(i);
    }
    t0.elapsed().as_secs_f64() / n as f64 * 1e9
}

#[inline(never)]
fn rhs_batched(p: &SkidSteerPlant<B>, x: &[B; 6], tau: &[B; 2]) -> [B; 6] {
    p.rhs(x, tau)
}

#[inline(never)]
fn dp5_batched(p: &SkidSteerPlant<B>, x: &[B; 6], tau: &[B; 2]) -> [B; 6] {
    DormandPrince5::step(&|s: &[B; 6]| p.rhs(s, tau), x, 0.005)
}

fn main() {
    let n: u64 = if std::env::args().any(|a| a == "--bench") {
        2_000_000
    } else {
        1_000
    };
    let params = RobotParams::default();
    let plant = SkidSteerPlant::<B>::gather(&[SkidSteerPlant::new(&params); LANES]);
    // States precomputed, so that the timings hold only the stage itself.
    let table: Vec<[B; 6]> = (0..1024)
        .map(|i| {
            let t = i as f64 * 0.01;
            [
                B::splat(t.sin()),
                B::splat(t.cos()),
                B::from_fn(|l| t + l as f64),
                B::splat(0.5),
                B::splat(0.3),
                B::splat(0.1),
            ]
        })
        .collect();
    let state = |i: u64| table[(i % 1024) as usize];
    let tau = [B::splat(10.0), B::splat(-5.0)];
    let rhs = ns(n, |i| {
        black_box(rhs_batched(&plant, black_box(&state(i)), &tau));
    });
    let dp5 = ns(n, |i| {
        black_box(dp5_batched(&plant, black_box(&state(i)), &tau));
    });
    let r = ReferenceSpec::lissajous();
    let refs = ns(n, |i| {
        black_box(r.sample(black_box(i as f64 * 1e-3)));
    });
    let (lg, dp) = (
        skidlab::control::LyapunovGains::default(),
        skidlab::control::DflParams::default(),
    );
    let setup_l = [LaneSetup {
        params: &lg,
        nominal: &params,
    }; LANES];
    let mut lyap = <Lyapunov as Controller>::build::<B>(&setup_l);
    let rs = r.sample(3.0).splat::<B>();
    let lyap_ns = ns(n, |i| {
        black_box(ControllerLanes::update(
            &mut lyap,
            black_box(&state(i)),
            &rs,
            0.01,
        ));
    });
    let setup_d = [LaneSetup {
        params: &dp,
        nominal: &params,
    }; LANES];
    let mut dfl = <Dfl as Controller>::build::<B>(&setup_d);
    let dfl_ns = ns(n, |i| {
        black_box(ControllerLanes::update(
            &mut dfl,
            black_box(&state(i)),
            &rs,
            0.01,
        ));
    });
    let map = TorqueMap::<B>::gather(&[TorqueMap::new(&params); LANES]);
    let map_ns = ns(n, |i| {
        black_box(map.torque([B::splat(0.2), B::splat(-0.1)], black_box(&state(i))));
    });
    let streams = (0..LANES as u64)
        .map(|s| skidlab::seeds::stream(s, skidlab::seeds::Purpose::MeasurementNoise))
        .collect();
    let mut normals = skidlab::sim::noise::LaneNormals::<B>::new(streams);
    // One update's six normals of every lane, per normal.
    let normal_ns = ns(n, |_| {
        black_box(normals.update());
    }) / (6.0 * LF);
    println!("per call, one core (a batch of {LANES} runs where batched):");
    println!("  plant RHS (batch)            {rhs:>7.1} ns");
    println!(
        "  DP5 step (batch)             {dp5:>7.1} ns  (6 RHS = {:.1} ns; bookkeeping {:.1} ns)",
        6.0 * rhs,
        dp5 - 6.0 * rhs
    );
    println!("  reference sample             {refs:>7.1} ns");
    println!("  Lyapunov update (batch)      {lyap_ns:>7.1} ns");
    println!("  DFL update (batch)           {dfl_ns:>7.1} ns");
    println!("  torque map (batch)           {map_ns:>7.1} ns");
    println!("  one normal (Box–Muller, lanes) {normal_ns:>6.1} ns");
    // Per run: a batch's costs over its runs.
    let per_run = [
        ("plant RHS (48 000 per run)", 48_000.0 * rhs / LF),
        (
            "DP5 bookkeeping (8 000 steps)",
            8_000.0 * (dp5 - 6.0 * rhs) / LF,
        ),
        (
            "controller, Lyapunov (4 000 updates)",
            4_000.0 * lyap_ns / LF,
        ),
        ("torque map (4 000)", 4_000.0 * map_ns / LF),
        ("reference (4 000 samples)", 4_000.0 * refs / LF),
        ("noise (24 000 normals)", 24_000.0 * normal_ns),
    ];
    let sum: f64 = per_run.iter().map(|(_, v)| v).sum();
    println!("per run (batched), paper's hardest scenario, Lyapunov:");
    for (name, v) in per_run {
        println!(
            "  {name:<38} {:>8.1} µs  {:>5.1} %",
            v / 1e3,
            100.0 * v / sum
        );
    }
    println!(
        "  {:<38} {:>8.1} µs  (the loop's scoring and queue are the rest of a measured run)",
        "sum of the stages",
        sum / 1e3
    );
    println!(
        "floor from the plant alone: {:.1} µs per run = {:.0} runs/s per core",
        48_000.0 * rhs / LF / 1e3,
        1e9 / (48_000.0 * rhs / LF)
    );
}
