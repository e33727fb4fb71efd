use skidlab::control::{ControllerKind, ControllerSpec};
use skidlab::reference::BuiltinReference;
use skidlab::sim::*;
fn main() {
    for plant in [PlantModel::Reduced, PlantModel::Full] {
        for r in ["circle", "lissajous"] {
            for k in [ControllerKind::Lyapunov, ControllerKind::Dfl] {
                for (noise, hold, delay) in [(0.0, 0.01, 0.01), (0.0, 0.01, 0.0),(0.0,0.005,0.01)] {
                    let mut c = RunConfig::paper(ControllerSpec::paper(k), BuiltinReference::parse(r).unwrap());
                    c.plant_model = plant;
                    c.metrics.stop_on_failure = false;
                    c.sampling.noise_sigma = PAPER_SIGMA.map(|s| s * noise);
                    c.sampling.hold_s = hold; c.sampling.delay_s = delay;
                    let p = c.prepare().unwrap();
                    let t0 = std::time::Instant::now();
                    let m = run(&p, 1);
                    // max error after 20 s
                    let (_, tr) = run_traced(&p, 1);
                    let late = tr.samples.iter().filter(|s| s.t >= 20.0).map(|s| s.error[0].hypot(s.error[1])).fold(0.0f64, f64::max);
                    println!("{plant:?} {r} {k:?} noise={noise} hold={hold} delay={delay}: rms={:.4} max={:.4} late_max={:.2e} failed={} {:?} sat={:.3} peak={:.1} icr={:.3} guard={} {:?}", m.rms_error, m.max_error, late, m.failed, m.failure_reason, m.saturated_fraction, m.peak_torque_nm, m.icr_outside_fraction, m.dfl_guard_hits, t0.elapsed());
                }
            }
        }
    }
}
