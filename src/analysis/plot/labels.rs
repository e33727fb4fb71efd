//! How a column is named on an axis: one table, so every figure (and the report) says "delay
//! \[ms\]" for `delay_s`, with the value scaled to the unit shown.

use crate::columns::Label;

/// Labels of columns that are not run columns (summary rates, trace columns); a run column's
/// label is in the catalogue ([`crate::columns`]).
const DERIVED: &[(&str, Label)] = &[
    (
        "failure_rate",
        Label {
            text: "failure rate",
            unit: "%",
            factor: 100.0,
        },
    ),
    (
        "t_s",
        Label {
            text: "t",
            unit: "s",
            factor: 1.0,
        },
    ),
    (
        "x_m",
        Label {
            text: "X",
            unit: "m",
            factor: 1.0,
        },
    ),
    (
        "y_m",
        Label {
            text: "Y",
            unit: "m",
            factor: 1.0,
        },
    ),
];

fn find(column: &str) -> Option<Label> {
    crate::columns::find(column)
        .and_then(|c| c.label)
        .or_else(|| DERIVED.iter().find(|(n, _)| *n == column).map(|(_, l)| *l))
}

/// The axis label of `column`: `delay [ms]`, `noise scale (× paper σ)`.
pub fn axis_label(column: &str) -> String {
    match find(column) {
        None => column.to_string(),
        Some(Label { text, unit: "", .. }) => text.to_string(),
        Some(Label { text, unit, .. }) if unit.starts_with('×') => format!("{text} ({unit})"),
        Some(Label { text, unit, .. }) => format!("{text} [{unit}]"),
    }
}

/// A column with a value as shown in its label's unit (`v`, from [`show`]): "hold 5 ms",
/// "noise scale 2 (× paper σ)", "lateral friction 0.5".
pub fn with_value(column: &str, v: &str) -> String {
    match find(column) {
        None => format!("{column} = {v}"),
        Some(Label { text, unit: "", .. }) => format!("{text} {v}"),
        Some(Label { text, unit, .. }) if unit.starts_with('×') => format!("{text} {v} ({unit})"),
        Some(Label { text, unit, .. }) => format!("{text} {v} {unit}"),
    }
}

/// The factor that turns a value of `column` into the unit of its label.
pub fn factor(column: &str) -> f64 {
    find(column).map_or(1.0, |l| l.factor)
}

/// A value of `column` as its label's unit shows it, tidied (`0.005` s → "5").
pub fn show(column: &str, v: f64) -> String {
    let x = crate::text::tidy(v * factor(column));
    if v.is_infinite() {
        "none".into()
    } else {
        crate::text::shortest(x)
    }
}

/// The short name of `column` for titles: "delay", or the column itself.
pub fn name(column: &str) -> &str {
    find(column).map_or(column, |l| l.text)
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
        assert_eq!(with_value("hold_s", &show("hold_s", 0.005)), "hold 5 ms");
        assert_eq!(
            with_value("lateral_friction", "0.5"),
            "lateral friction 0.5"
        );
        assert_eq!(with_value("something_new", "3"), "something_new = 3");
    }
}
