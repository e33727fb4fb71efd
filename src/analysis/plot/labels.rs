//! How a column is named on an axis: one table, so every figure (and the report) says "delay
//! \[ms\]" for `delay_s`, with the value scaled to the unit shown.

/// `(column, label, unit, factor)`: a value `v` of the column is shown as `v × factor` in
/// `unit`. Columns not listed are shown by name.
const LABELS: &[(&str, &str, &str, f64)] = &[
    ("delay_s", "delay", "ms", 1000.0),
    ("hold_s", "hold", "ms", 1000.0),
    ("step_s", "integration step", "ms", 1000.0),
    ("noise_scale", "noise scale", "× paper σ", 1.0),
    ("mass_error", "mass error", "%", 100.0),
    ("mass_error_kg", "mass error", "kg", 1.0),
    ("inertia_error", "inertia error", "%", 100.0),
    ("d0_m", "controller d0", "m", 1.0),
    ("plant_d0_m", "plant d0", "m", 1.0),
    ("torque_limit_nm", "torque limit", "N·m", 1.0),
    ("rolling_friction", "rolling friction", "", 1.0),
    ("lateral_friction", "lateral friction", "", 1.0),
    ("x0_offset_m", "initial X offset", "m", 1.0),
    ("y0_offset_m", "initial Y offset", "m", 1.0),
    ("theta0_offset_rad", "initial heading offset", "rad", 1.0),
    ("rms_error_m", "RMS error", "m", 1.0),
    ("max_error_m", "max error", "m", 1.0),
    ("failure_rate", "failure rate", "%", 100.0),
    ("t_s", "t", "s", 1.0),
    ("x_m", "X", "m", 1.0),
    ("y_m", "Y", "m", 1.0),
];

fn find(column: &str) -> Option<&'static (&'static str, &'static str, &'static str, f64)> {
    LABELS.iter().find(|l| l.0 == column)
}

/// The axis label of `column`: `delay [ms]`, `noise scale (× paper σ)`.
pub fn axis_label(column: &str) -> String {
    match find(column) {
        None => column.to_string(),
        Some((_, label, "", _)) => label.to_string(),
        Some((_, label, unit, _)) if unit.starts_with('×') => format!("{label} ({unit})"),
        Some((_, label, unit, _)) => format!("{label} [{unit}]"),
    }
}

/// The factor that turns a value of `column` into the unit of its label.
pub fn factor(column: &str) -> f64 {
    find(column).map_or(1.0, |l| l.3)
}

/// A value of `column` as its label's unit shows it, tidied (`0.005` s → "5").
pub fn show(column: &str, v: f64) -> String {
    let x = crate::text::tidy(v * factor(column));
    if v.is_infinite() {
        "none".into()
    } else {
        format!("{x}")
    }
}

/// The short name of `column` for titles: "delay", or the column itself.
pub fn name(column: &str) -> &str {
    find(column).map_or(column, |l| l.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_carry_the_unit_and_scale_the_value() {
        assert_eq!(axis_label("delay_s"), "delay [ms]");
        assert_eq!(axis_label("noise_scale"), "noise scale (× paper σ)");
        assert_eq!(axis_label("rms_error_m"), "RMS error [m]");
        assert_eq!(axis_label("lateral_friction"), "lateral friction");
        assert_eq!(axis_label("something_new"), "something_new");
        assert_eq!(show("delay_s", 0.005), "5");
        assert_eq!(show("hold_s", 0.0125), "12.5");
        assert_eq!(show("failure_rate", 0.07), "7");
        assert_eq!(show("torque_limit_nm", f64::INFINITY), "none");
    }
}
