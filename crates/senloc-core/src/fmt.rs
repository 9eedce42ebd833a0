//! Numbers in messages, rounded to their meaning: a time to the millisecond, a distance to
//! the centimetre, an angle to the thousandth of a degree, and anything absurd in
//! scientific notation (1e308, not 309 digits).

/// `v` with at most `decimals` decimals, trailing zeros dropped; scientific notation for
/// magnitudes from 1e9 up (or below the last decimal, but not zero), and the words for
/// what is not finite.
pub fn rounded(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return if v.is_nan() {
            "NaN".into()
        } else if v > 0.0 {
            "infinity".into()
        } else {
            "-infinity".into()
        };
    }
    let a = v.abs();
    if a >= 1e9 || (a > 0.0 && a < 0.5 * 10f64.powi(-(decimals as i32))) {
        let s = format!("{v:.3e}");
        // 1.000e308 -> 1e308, 2.500e-7 -> 2.5e-7.
        return match s.split_once('e') {
            Some((m, e)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{e}")
            }
            None => s,
        };
    }
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// A time in seconds, to the millisecond: `12.5`, `0.744`.
pub fn seconds(t: f64) -> String {
    rounded(t, 3)
}

/// A duration with its unit: `35 s`, `0.744 s`.
pub fn duration(d: f64) -> String {
    format!("{} s", rounded(d, 3))
}

/// A distance in metres with its unit, to the centimetre: `12.35 m`.
pub fn metres(d: f64) -> String {
    format!("{} m", rounded(d, 2))
}

/// An angle in degrees, to the thousandth: `3.142`.
pub fn degrees(a: f64) -> String {
    rounded(a, 3)
}

/// Any other number, to six significant figures.
pub fn number(v: f64) -> String {
    figures(v, 6)
}

/// The decimals that show `v` (finite, not zero) to `digits` significant figures (1 to 17).
fn figure_decimals(v: f64, digits: usize) -> usize {
    (digits.clamp(1, 17) as i32 - 1 - v.abs().log10().floor() as i32).max(0) as usize
}

/// `v` to `digits` significant figures for a message, trailing zeros dropped (`12.5`,
/// `0.0156`): [`rounded`]'s scientific notation below 1e-4 (where the figures would need
/// more than some nine decimals) and from 1e9 up, and its words for what is not finite.
pub fn figures(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() || v.abs() < 1e-4 {
        return rounded(v, 0);
    }
    rounded(v, figure_decimals(v, digits))
}

/// `v` to `digits` significant figures for a column, with the trailing zeros that say so
/// (`1.50`, `0.0300`): scientific with `digits` figures below 1e-4 and from 1e9 up (as
/// [`rounded`] switches), the words for what is not finite, never `-0`.
pub fn significant(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return rounded(v, 0);
    }
    if !(1e-4..1e9).contains(&v.abs()) {
        return format!("{:.*e}", digits.clamp(1, 17) - 1, v);
    }
    let d = figure_decimals(v, digits);
    let s = format!("{v:.d$}");
    match s.strip_prefix('-') {
        Some(m) if m.bytes().all(|c| c == b'0' || c == b'.') => m.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_meaning() {
        assert_eq!(seconds(0.744_209_355_000_000_1), "0.744");
        assert_eq!(seconds(100.0), "100");
        assert_eq!(seconds(-0.0001), "-1e-4");
        assert_eq!(seconds(12.5), "12.5");
        assert_eq!(duration(35.0), "35 s");
        assert_eq!(metres(1234.5678), "1234.57 m");
        assert_eq!(degrees(3.0), "3");
        assert_eq!(number(1e308), "1e308");
        assert_eq!(number(-2.5e-7), "-2.5e-7");
        assert_eq!(number(123_456.789), "123457");
        assert_eq!(number(0.001_234_567), "0.00123457");
        assert_eq!(number(f64::NAN), "NaN");
        assert_eq!(number(f64::NEG_INFINITY), "-infinity");
    }

    #[test]
    fn figures_drop_zeros_and_significant_keeps_them() {
        assert_eq!(figures(0.7442093550000001, 3), "0.744");
        assert_eq!(figures(1234.567, 3), "1235");
        assert_eq!(figures(-3.0, 3), "-3");
        assert_eq!(figures(12_345.0, 3), "12345");
        assert_eq!(figures(2.5e-7, 3), "2.5e-7");
        assert_eq!(figures(f64::INFINITY, 3), "infinity");
        assert_eq!(significant(0.7442093550000001, 3), "0.744");
        assert_eq!(significant(1234.567, 3), "1235");
        assert_eq!(significant(12.3456, 3), "12.3");
        assert_eq!(significant(-3.0, 3), "-3.00");
        assert_eq!(significant(0.03, 3), "0.0300");
        assert_eq!(significant(1e-7, 2), "1.0e-7");
        assert_eq!(significant(2.5e9, 3), "2.50e9");
        assert_eq!(significant(-0.0, 3), "0");
        assert_eq!(significant(f64::NAN, 3), "NaN");
        // Every value in the fixed range reads back within half its last figure.
        for k in -40..90 {
            let v = -1.2345678 * 10f64.powf(f64::from(k) / 10.0);
            let back: f64 = significant(v, 4).parse().unwrap();
            let half = 0.5 * 10f64.powi(v.abs().log10().floor() as i32 - 3);
            assert!((back - v).abs() <= half * (1.0 + 1e-9), "{v}: {back}");
        }
        assert_eq!(rounded(-0.0004, 3), "-4e-4");
        assert_eq!(rounded(-0.0, 3), "0");
    }
}
