//! The von Mises concentration: the Bessel ratio `A(kappa) = I1(kappa) / I0(kappa)` and
//! its inverse, which turn the residuals' mean resultant length into kappa.

/// Modified Bessel function ratio `A(k) = I1(k) / I0(k)`, by the power series (k < 50)
/// and the asymptotic expansion beyond (whose first omitted term is below 1e-8 there).
pub fn bessel_ratio(k: f64) -> f64 {
    if k < 50.0 {
        let (mut i0, mut i1) = (0.0, 0.0);
        let mut term0: f64 = 1.0; // (k/2)^(2m) / (m!)^2
        let q = 0.25 * k * k;
        for m in 0..400 {
            let mf = m as f64;
            if m > 0 {
                term0 *= q / (mf * mf);
            }
            i0 += term0;
            i1 += term0 * (0.5 * k) / (mf + 1.0);
            if term0 < 1e-17 * i0 {
                break;
            }
        }
        i1 / i0
    } else {
        // A(k) ~ 1 - 1/(2k) - 1/(8k^2) - 1/(8k^3) - 25/(128 k^4)
        1.0 - 0.5 / k - 0.125 / (k * k) - 0.125 / k.powi(3) - 25.0 / (128.0 * k.powi(4))
    }
}

/// Kappa with `A(kappa) = c`, by bisection on the monotone ratio.
pub fn kappa_from_resultant(c: f64) -> f64 {
    if c.is_nan() || c <= 0.0 {
        return 0.0;
    }
    if c >= 1.0 - 1e-12 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while bessel_ratio(hi) < c {
        hi *= 2.0;
        if hi > 1e12 {
            return hi;
        }
    }
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if bessel_ratio(m) < c {
            lo = m;
        } else {
            hi = m;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn bessel_ratio_known_values() {
        // I1(1)/I0(1) = 0.565159104 / 1.266065878.
        assert_abs_diff_eq!(bessel_ratio(1.0), 0.565159104 / 1.266065878, epsilon = 1e-8);
        // I1(5)/I0(5) = 24.33564214 / 27.23987182.
        assert_abs_diff_eq!(bessel_ratio(5.0), 24.33564214 / 27.23987182, epsilon = 1e-8);
        // Both branches agree near the switch.
        let a = bessel_ratio(49.999_999);
        let b = bessel_ratio(50.0);
        assert_abs_diff_eq!(a, b, epsilon = 1e-8);
        assert_abs_diff_eq!(kappa_from_resultant(bessel_ratio(3.7)), 3.7, epsilon = 1e-8);
    }
}
