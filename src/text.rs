//! How numbers are rounded for people: a leaf module that the experiment layer (generated grid
//! values) and the figures (labels) share.

/// Round a generated grid value to 12 significant digits, so that `linspace = [-0.3, 0.3, 7]`
/// gives 0.1 rather than 0.09999999999999998 and notebooks can select values by their decimals.
pub fn tidy(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// The shortest decimal that reads back to exactly `v`, in plain notation for magnitudes in
/// [1e-5, 1e16) and in exponent notation outside (so `5e-324` is not 324 digits long):
/// `0`, `8`, `1.5707963267948966`, `1e300`.
pub fn shortest(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shortest_round_trips_and_stays_short() {
        for v in [
            0.0,
            8.0,
            -std::f64::consts::FRAC_PI_2,
            0.1,
            1e-5,
            9.99e15,
            1e16,
            5e-324,
            1e308,
            -2.5e-7,
        ] {
            let s = shortest(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        assert_eq!(shortest(8.0), "8");
        assert_eq!(shortest(5e-324), "5e-324");
        assert_eq!(shortest(1e300), "1e300");
    }
}
