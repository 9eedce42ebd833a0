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
    if v == 0.0 || !v.is_finite() {
        return rounded(v, 0);
    }
    if v.abs() < 1e-4 {
        // Below this, six significant figures would need more than nine decimals.
        return rounded(v, 0);
    }
    let digits = (5 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    rounded(v, digits)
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
        assert_eq!(rounded(-0.0004, 3), "-4e-4");
        assert_eq!(rounded(-0.0, 3), "0");
    }
}
