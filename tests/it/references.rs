//! References from the experiment file: a `fourier` path defined in `[references.<name>]`, and
//! the `reference` axis sweeping over named paths with no code.

use skidlab::exec::simulate_runs;
use skidlab::experiment::Plan;

/// The paper's two references and the same two written as Fourier series, side by side.
fn plan() -> Plan {
    let w = 0.4f64.sqrt();
    let text = format!(
        r#"
name = "paths"
seed = 3
horizon_s = 10.0
replicates = 2
[loop]
noise_scale = 0.0
[metrics]
t_skip_s = 2.0
[references.eight]
kind = "fourier"
base_freq_radps = {half:?}
center_m = [5.0, 5.0]
x = {{ sin = [0.0, 5.0] }}
y = {{ sin = [5.0] }}
[references.round]
kind = "fourier"
base_freq_radps = 0.2
x = {{ cos = [5.0] }}
y = {{ sin = [5.0] }}
[references.wobble]
kind = "fourier"
base_freq_radps = 0.2
x = {{ cos = [5.0, 0.0, 0.3] }}
y = {{ sin = [5.0, 0.4] }}
[axes]
reference = {{ values = ["lissajous", "eight", "circle", "round", "wobble"] }}
"#,
        half = w / 2.0
    );
    Plan::from_toml(&text, "paths.toml").unwrap()
}

#[test]
fn fourier_paths_reproduce_circle_and_lissajous_bit_for_bit() {
    let p = plan();
    assert_eq!(p.grid_points(), 5);
    let per_point = p.replicates * p.controllers.len() as u64;
    let ids: Vec<u64> = (0..p.total_runs()).collect();
    let recs: Vec<_> = simulate_runs(&p, &ids, &Default::default())
        .into_iter()
        .map(|(r, _)| r)
        .collect();
    let point = |g: u64| &recs[(g * per_point) as usize..((g + 1) * per_point) as usize];
    let bits = |r: &skidlab::exec::record::RunRecord| {
        let m = &r.metrics;
        (
            m.rms_error.to_bits(),
            m.max_error.to_bits(),
            m.final_error.to_bits(),
            m.peak_torque_nm.to_bits(),
            m.failed,
            m.counters,
        )
    };
    // Without noise the seed does not matter (grid points have seeds of their own).
    for (a, b) in [(0, 1), (2, 3)] {
        for (ra, rb) in point(a).iter().zip(point(b)) {
            assert_eq!(
                bits(ra),
                bits(rb),
                "{} vs {}",
                ra.spec.run_id,
                rb.spec.run_id
            );
            assert_ne!(
                ra.spec.config.reference.name(),
                rb.spec.config.reference.name()
            );
        }
    }
    // A real third path differs.
    assert_ne!(bits(&point(4)[0]), bits(&point(2)[0]));
    assert_eq!(point(4)[0].spec.config.reference.name(), "wobble");
    assert_eq!(point(4)[0].spec.config.reference.kind(), "fourier");
}

#[test]
fn the_reference_column_holds_the_paths_names() {
    let p = plan();
    let t = tempfile::tempdir().unwrap();
    let opts = skidlab::exec::SweepOptions::new(t.path());
    let stop = std::sync::atomic::AtomicBool::new(false);
    skidlab::exec::run_sweep(&p, &opts, &skidlab::exec::Quiet, &stop).unwrap();
    let (names, rows) = skidlab::store::dataset::read_rows(&[t.path().to_path_buf()]).unwrap();
    let col = names.iter().position(|n| n == "reference").unwrap();
    let mut seen: Vec<String> = rows
        .iter()
        .map(|r| match &r[col] {
            skidlab::store::dataset::Cell::Str(s) => s.clone(),
            c => panic!("{c:?}"),
        })
        .collect();
    seen.dedup();
    assert_eq!(seen, ["lissajous", "eight", "circle", "round", "wobble"]);
}

/// A user's own reference kind, registered: a straight line at constant speed.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Line {
    start_m: [f64; 2],
    velocity_mps: [f64; 2],
}

impl Default for Line {
    fn default() -> Self {
        Line {
            start_m: [8.0, 5.0],
            velocity_mps: [0.0, 0.5],
        }
    }
}

impl skidlab::reference::Reference for Line {
    fn sample(&self, t: f64) -> skidlab::reference::RefSample {
        let p = [0, 1].map(|i| self.start_m[i] + self.velocity_mps[i] * t);
        skidlab::reference::RefSample {
            p,
            v: self.velocity_mps,
            a: [0.0; 2],
            j: [0.0; 2],
        }
    }
}

impl skidlab::reference::ReferenceKind for Line {
    const KIND: &'static str = "line";
}

#[test]
fn a_registered_reference_kind_is_named_in_files_and_tracked() {
    let registry = skidlab::Registry::builtin().with_reference::<Line>();
    let text = "name = 'l'\nseed = 1\nhorizon_s = 10.0\nreference = 'diagonal'\n[references.diagonal]\nkind = 'line'\nvelocity_mps = [0.3, 0.4]\n[axes]\nreference = { values = ['diagonal', 'line'] }\n";
    let p = Plan::from_toml_with(text, "l.toml", &registry).unwrap();
    let ids: Vec<u64> = (0..p.total_runs()).collect();
    for (r, _) in simulate_runs(&p, &ids, &Default::default()) {
        assert!(!r.metrics.failed, "{:?}", r.metrics);
        assert!(r.metrics.final_error < 0.05, "{:?}", r.metrics);
    }
    assert_eq!(p.run_spec(0).config.reference.name(), "diagonal");
    assert_eq!(p.run_spec(2).config.reference.name(), "line");
    // The plain registry does not know the kind, and says which it has.
    let e = Plan::from_toml(text, "l.toml").unwrap_err().to_string();
    assert!(
        e.contains("references.diagonal.kind") && e.contains("circle, lissajous, fourier"),
        "{e}"
    );
}
