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

/// A proportion in [0, 1] as a percentage for people, without the `%` sign: one decimal from
/// 1 % to 99 % (`12.5`), and two significant figures of the rate below 1 % (`0.013` for
/// 1/8000, which one decimal would print as `0.0`) or of its complement above 99 % (`99.987`
/// for 7999/8000, not `100.0`). 0 and 1 print `0.0` and `100.0`; a non-finite value `-`.
pub fn percent(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let p = 100.0 * x;
    // Decimals for two significant figures of a small magnitude m (< 1).
    let decimals = |m: f64| (1 - m.log10().floor() as i64).clamp(1, 17) as usize;
    let d = if p == 0.0 || p == 100.0 || (1.0..=99.0).contains(&p.abs()) {
        1
    } else if p.abs() < 1.0 {
        decimals(p.abs())
    } else if p < 100.0 {
        decimals(100.0 - p)
    } else {
        1
    };
    format!("{p:.d$}")
}

/// A confidence level as a percentage for a label: `95`, `99.9`, `99.9999999` (never `100`
/// for a level below 1), at 12 significant digits.
pub fn level_percent(confidence: f64) -> String {
    shortest(tidy(100.0 * confidence))
}

/// A difference of proportions in percentage points, signed, with [`percent`]'s precision
/// for its magnitude (`-0.013`, `+4.2` is printed `4.2`).
pub fn percent_points(d: f64) -> String {
    if !d.is_finite() {
        return "-".into();
    }
    let m = percent(d.abs().min(1.0));
    if d < 0.0
        && m.chars()
            .any(|c| c.is_ascii_digit() && c != '0' && c != '.')
    {
        format!("-{m}")
    } else {
        m
    }
}

/// A word for a POSIX shell: as it is when it holds only characters no shell treats
/// specially (letters, digits, `_ - . / , : = + @ %`), else in single quotes (a `'` inside
/// as `'\''`). Every path in a command skidlab prints goes through it, so that pasting the
/// command runs what it says and nothing else (`r/wc;touch PWNED` stays one argument).
pub fn shell_quote(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./,:=+@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// [`shell_quote`] of a path (lossy for a name that is not UTF-8).
pub fn shell_path(p: &std::path::Path) -> String {
    shell_quote(&p.to_string_lossy())
}

/// A number in a message as [`shortest`] writes it (`got 1e300`, not 301 digits): wrap an
/// `f64` in it inside `format!`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&shortest(self.0))
    }
}

/// The candidate closest to `word`, if it is close enough to be what was meant (Jaro–Winkler
/// similarity ≥ 0.8, the threshold clap uses for its own suggestions; ties: the first).
pub fn did_you_mean<'a, I>(word: &str, candidates: I) -> Option<&'a str>
where
    I: IntoIterator<Item = &'a str>,
{
    let mut best: Option<(f64, &str)> = None;
    for c in candidates {
        let s = strsim::jaro_winkler(word, c);
        if s >= 0.8 && best.is_none_or(|(b, _)| s > b) {
            best = Some((s, c));
        }
    }
    best.map(|(_, c)| c)
}

/// A serde "unknown field `x`, expected one of `a`, `b`" (or "unknown variant") message with
/// "; did you mean `a`?" appended when one of the expected names is close to `x`.
pub fn with_suggestion(message: &str) -> String {
    let suggestion = (|| {
        let rest = message
            .split_once("unknown field `")
            .or_else(|| message.split_once("unknown variant `"))?
            .1;
        let (word, rest) = rest.split_once('`')?;
        let expected = rest.split_once("expected")?.1;
        let names: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
        did_you_mean(word, names)
    })();
    match suggestion {
        Some(s) => format!("{message}; did you mean `{s}`?"),
        None => message.to_string(),
    }
}

/// "a", "a and b", "a, b and c".
pub fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// "4.2 s", "12.5 min", "3.1 h" ("-" when unknown).
pub fn human_duration(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// "12 kB", "3.4 MB", "1.25 GB" (decimal units).
pub fn human_bytes(b: f64) -> String {
    if b < 1e6 {
        format!("{:.0} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.2} GB", b / 1e9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rates keep two significant figures where one decimal would print 0.0 or 100.0; the
    /// usual range keeps one decimal; the printed text reads back within half its last digit.
    /// Quoted words read back, through a real shell, as the one argument they were.
    #[test]
    fn shell_quoting_keeps_each_word_one_argument() {
        assert_eq!(shell_quote("out/delay_hold"), "out/delay_hold");
        assert_eq!(shell_quote("r/wc;touch PWNED"), "'r/wc;touch PWNED'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
        for w in [
            "r/wc;touch PWNED",
            "a b",
            "$(id)",
            "it's",
            "`x`",
            "\\n",
            "*",
            "~",
        ] {
            let out = std::process::Command::new("sh")
                .arg("-c")
                .arg(format!("printf %s {}", shell_quote(w)))
                .output()
                .unwrap();
            assert_eq!(String::from_utf8(out.stdout).unwrap(), w);
        }
    }

    #[test]
    fn percentages_keep_their_significant_figures() {
        assert_eq!(percent(1.0 / 8000.0), "0.013");
        assert_eq!(percent(7999.0 / 8000.0), "99.987");
        assert_eq!(percent(0.0), "0.0");
        assert_eq!(percent(1.0), "100.0");
        assert_eq!(percent(31.0 / 32.0), "96.9");
        assert_eq!(percent(0.125), "12.5");
        assert_eq!(percent(0.005), "0.50");
        assert_eq!(percent(1e-9), "0.00000010");
        assert_eq!(percent(f64::NAN), "-");
        for x in [1.0 / 8000.0, 3e-5, 0.0042, 0.3, 0.9991, 0.999_999] {
            let t = percent(x);
            let decimals = t.split('.').nth(1).unwrap().len() as i32;
            let back: f64 = t.parse().unwrap();
            assert!(
                (back - 100.0 * x).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-12,
                "{x}: {t}"
            );
            assert!(back != 0.0 && back != 100.0, "{x}: {t}");
        }
        assert_eq!(percent_points(-1.0 / 8000.0), "-0.013");
        assert_eq!(percent_points(0.042), "4.2");
        assert_eq!(percent_points(-0.0), "0.0");
    }

    #[test]
    fn numbers_in_messages_are_short_and_read_back() {
        for v in [
            5e-324,
            -1e308,
            1e300,
            0.1,
            8.0,
            -0.0,
            std::f64::consts::FRAC_PI_2,
            1e16,
            1e-5,
        ] {
            let shown = Num(v).to_string();
            assert!(shown.len() <= 24, "{shown}");
            assert_eq!(
                shown.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{shown}"
            );
        }
        assert_eq!(Num(1e300).to_string(), "1e300");
        assert_eq!(Num(8.0).to_string(), "8");
    }

    #[test]
    fn and_list_reads_as_english() {
        let s = |v: &[&str]| and_list(&v.iter().map(|x| x.to_string()).collect::<Vec<_>>());
        assert_eq!(s(&[]), "");
        assert_eq!(s(&["a"]), "a");
        assert_eq!(s(&["a", "b"]), "a and b");
        assert_eq!(s(&["a", "b", "c"]), "a, b and c");
    }

    #[test]
    fn suggests_the_close_name_and_only_a_close_one() {
        assert_eq!(
            did_you_mean("horizn_s", ["step_s", "horizon_s"]),
            Some("horizon_s")
        );
        assert_eq!(
            did_you_mean("delay", ["controller", "delay_s", "seed"]),
            Some("delay_s")
        );
        assert_eq!(did_you_mean("zzz", ["controller", "delay_s"]), None);
        let m = "unknown field `valus`, expected one of `values`, `linspace`, `logspace`";
        assert_eq!(with_suggestion(m), format!("{m}; did you mean `values`?"));
        let far = "unknown field `qqq`, expected one of `values`, `linspace`";
        assert_eq!(with_suggestion(far), far);
        let single = "unknown field `kpp`, expected `kp`";
        assert!(with_suggestion(single).ends_with("did you mean `kp`?"));
    }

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
