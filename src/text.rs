//! How numbers are rounded for people: a leaf module that the experiment layer (generated grid
//! values) and the figures (labels) share.

/// Round a generated grid value to 12 significant digits, so that `linspace = [-0.3, 0.3, 7]`
/// gives 0.1 rather than 0.09999999999999998 and notebooks can select values by their decimals.
pub fn tidy(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}
