//! `skidlab design`: the points of a sampling design, as CSV.

use super::super::prelude::*;
use crate::design::{sobol::Sobol, DesignKind, RandomDesign};

pub(crate) fn design(a: DesignArgs) -> Result<()> {
    if a.dims == 0 || a.dims > crate::design::joe_kuo::DIMS {
        return Err(UsageError(format!(
            "--dims: needs 1 to {} dimensions, got {}",
            crate::design::joe_kuo::DIMS,
            a.dims
        ))
        .into());
    }
    if a.points == 0 || a.points > 1 << 24 {
        return Err(UsageError(format!(
            "--points: needs 1 to 2^24 points, got {}",
            a.points
        ))
        .into());
    }
    // The point generator: unit coordinate of point j on dimension k.
    let point: Box<dyn Fn(u64, usize) -> f64> = match (a.kind, a.seed) {
        (DesignKindArg::Sobol, None) => {
            let s = Sobol::new(a.dims, None)?;
            Box::new(move |j, k| s.point(j, k))
        }
        (DesignKindArg::Lhs, None) => {
            return Err(
                UsageError("--seed: a Latin hypercube is random; give it a seed".into()).into(),
            )
        }
        (kind, Some(seed)) => {
            let kind = match kind {
                DesignKindArg::Sobol => DesignKind::Sobol,
                DesignKindArg::Lhs => DesignKind::Lhs,
            };
            let d = RandomDesign::new(kind, a.dims, a.points, seed)
                .map_err(|e| UsageError(format!("--points: {e}")))?;
            Box::new(move |j, k| {
                let mut rng = crate::seeds::stream(
                    crate::seeds::run_seed(seed, j ^ ((k as u64) << 40)),
                    crate::seeds::Purpose::AxisSampling,
                );
                d.unit(j, k, k as u64, &mut rng)
                    .expect("a design, not i.i.d.")
            })
        }
    };
    let mut text = String::new();
    let header: Vec<String> = (0..a.dims).map(|k| format!("x{k}")).collect();
    text.push_str(&header.join(","));
    text.push('\n');
    for j in 0..a.points {
        let row: Vec<String> = (0..a.dims)
            .map(|k| crate::text::shortest(point(j, k)))
            .collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    write_stdout(&text)
}
