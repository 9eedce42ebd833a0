//! Exact quantiles of chi-square, Student's t and the 95% error ellipse: the one home of
//! every significance point the estimators test against.
//!
//! senloc-core depends on libm only, so the distributions are computed here: chi-square's
//! tail is the regularized incomplete gamma function `Q(d/2, x/2)` and Student's two-sided
//! tail the regularized incomplete beta function `I_{v/(v+t^2)}(v/2, 1/2)`, each by its
//! power series or its continued fraction (A&S 6.5.29, 6.5.31 and 26.5.8, evaluated with
//! Lentz's method), with `lgamma` from libm for the normalising constants. Both tails are
//! monotone in the point, so the quantile is found by bisection down to the last bits of
//! a double: exact to some 1e-13 relative, where the series formulas used before
//! (Wilson-Hilferty's cube-root form, a Cornish-Fisher expansion) were off by up to 1%
//! (4.577 for t at 10 degrees of freedom against the exact 4.587).

/// Largest degrees of freedom the exact tails are computed for: the series and continued
/// fractions need some `sqrt(dof)` terms, bounded by [`max_terms`]. Beyond it (never
/// reached by a real pass) chi-square's quantile is Wilson-Hilferty's, whose error falls as
/// `dof^-1.5` (below 1e-9 relative there), and t's is the normal's (within 1e-8).
const EXACT_DOF_UP_TO: f64 = 1e8;

/// Relative precision at which a series or a continued fraction stops.
const EPS: f64 = 1e-16;

/// Keeps Lentz's denominators off zero.
const TINY: f64 = 1e-300;

/// The terms a series or continued fraction may take for shape `a`: they converge in
/// about `sqrt(a)` terms near the centre, so this leaves a wide margin and stays bounded.
fn max_terms(a: f64) -> usize {
    1000 + 50 * a.sqrt().ceil() as usize
}

/// `P(a, x)`, the regularized lower incomplete gamma function, by its power series (A&S
/// 6.5.29); used for `x < a + 1`, where it converges fast.
fn gamma_p_series(a: f64, x: f64) -> f64 {
    let (mut ap, mut del) = (a, 1.0 / a);
    let mut sum = del;
    for _ in 0..max_terms(a) {
        ap += 1.0;
        del *= x / ap;
        sum += del;
        if del.abs() < sum.abs() * EPS {
            break;
        }
    }
    sum * (-x + a * x.ln() - libm::lgamma(a)).exp()
}

/// `Q(a, x) = 1 - P(a, x)` by its continued fraction (A&S 6.5.31); used for `x >= a + 1`,
/// where the upper tail is the small side and keeps its relative precision.
fn gamma_q_fraction(a: f64, x: f64) -> f64 {
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..=max_terms(a) {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < EPS {
            break;
        }
    }
    (-x + a * x.ln() - libm::lgamma(a)).exp() * h
}

/// `Q(a, x)`, the regularized upper incomplete gamma function.
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        1.0
    } else if x < a + 1.0 {
        1.0 - gamma_p_series(a, x)
    } else {
        gamma_q_fraction(a, x)
    }
}

/// The continued fraction of the incomplete beta function (A&S 26.5.8), by Lentz's method.
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=max_terms(a.max(b)) {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < EPS {
            break;
        }
    }
    h
}

/// `I_x(a, b)`, the regularized incomplete beta function, given `x` and `y = 1 - x` apart
/// so that a point near 1 keeps its complement's precision.
fn beta_i(a: f64, b: f64, x: f64, y: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if y <= 0.0 {
        return 1.0;
    }
    let front =
        (libm::lgamma(a + b) - libm::lgamma(a) - libm::lgamma(b) + a * x.ln() + b * y.ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_fraction(b, a, y) / b
    }
}

/// `P(X > x)` for X chi-square with `dof` degrees of freedom.
pub fn chi2_upper_tail(x: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * x)
}

/// `P(|T| > t)` for T Student's t with `dof` degrees of freedom (`t >= 0`).
pub fn t_two_sided_tail(t: f64, dof: f64) -> f64 {
    let t2 = t * t;
    let den = dof + t2;
    beta_i(0.5 * dof, 0.5, dof / den, t2 / den)
}

/// The point where a decreasing `tail` falls to `p`: the bracket `[0, hi]` doubles until
/// it holds the point (at most 1100 doublings, past any double), then is halved until it
/// is one ulp wide (at most 2100 halvings, the bits between the smallest double and the
/// largest).
fn invert_decreasing(p: f64, start: f64, tail: impl Fn(f64) -> f64) -> f64 {
    let mut lo = 0.0;
    let mut hi = start.max(1.0);
    for _ in 0..1100 {
        if tail(hi) <= p || !hi.is_finite() {
            break;
        }
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..2100 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if tail(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The `x` with `P(X > x) = p` for X chi-square with `dof` degrees of freedom; NaN for a
/// `p` outside (0, 1) or a `dof` that is not positive.
pub fn chi2_upper_quantile(p: f64, dof: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && dof > 0.0) {
        return f64::NAN;
    }
    if dof > EXACT_DOF_UP_TO {
        let z = crate::normal::upper_quantile(p.min(0.5));
        let z = if p > 0.5 {
            -crate::normal::upper_quantile(1.0 - p)
        } else {
            z
        };
        let a = 2.0 / (9.0 * dof);
        return dof * (1.0 - a + z * a.sqrt()).powi(3);
    }
    invert_decreasing(p, 2.0 * dof, |x| chi2_upper_tail(x, dof))
}

/// The `t >= 0` with `P(|T| > t) = alpha` for T Student's t with `dof` degrees of freedom;
/// NaN for an `alpha` outside (0, 1) or a `dof` that is not positive.
pub fn t_two_sided_quantile(alpha: f64, dof: f64) -> f64 {
    if !(alpha > 0.0 && alpha < 1.0 && dof > 0.0) {
        return f64::NAN;
    }
    if dof > EXACT_DOF_UP_TO {
        return crate::normal::upper_quantile(0.5 * alpha);
    }
    invert_decreasing(alpha, 4.0, |t| t_two_sided_tail(t, dof))
}

/// The chance the 95% error ellipse leaves out.
const ELLIPSE_OUTSIDE: f64 = 0.05;

/// The 95% quantile of the chi-square distribution with 2 degrees of freedom, `-2 ln 0.05
/// = 2 ln 20`: the ellipse's factor when the bearing noise is given.
pub const CHI2_2_95: f64 = 5.991_464_547_107_982;

/// The factor `k^2` of the 95% error ellipse `d' C^-1 d <= k^2`, the one rule for both
/// locators: chi-square's 95% point on 2 degrees of freedom, `-2 ln 0.05`, with the noise
/// given (`estimated_dof` None); `2 F(2, m)`'s with the noise estimated from residuals on
/// `m` degrees of freedom, which keeps the coverage honest on short passes. F's quantile
/// has a closed form for 2 and m degrees of freedom, `m/2 ((1-p)^(-2/m) - 1)` with `1 - p`
/// the chance left out, so both are exact. None for an estimated noise without degrees of
/// freedom: the fit is exact and no ellipse exists.
pub fn ellipse95_k2(estimated_dof: Option<f64>) -> Option<f64> {
    match estimated_dof {
        None => Some(CHI2_2_95),
        Some(m) if m > 0.0 => Some(m * (ELLIPSE_OUTSIDE.powf(-2.0 / m) - 1.0)),
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Chi-square's upper tail in closed form: for even `dof = 2k`,
    /// `e^(-x/2) sum_{j<k} (x/2)^j / j!`; for odd `dof = 2k+1`,
    /// `erfc(sqrt(x/2)) + e^(-x/2) sum_{j<k} (x/2)^(j+1/2) / Gamma(j+3/2)` (A&S 26.4.4, 26.4.5).
    fn chi2_tail_closed(x: f64, dof: u32) -> f64 {
        let h = 0.5 * x;
        if dof % 2 == 0 {
            let (mut term, mut sum) = (1.0, 0.0);
            for j in 0..dof / 2 {
                if j > 0 {
                    term *= h / f64::from(j);
                }
                sum += term;
            }
            (-h).exp() * sum
        } else {
            let mut term = (h / PI).sqrt() * 2.0; // h^(1/2) / Gamma(3/2)
            let mut sum = 0.0;
            for j in 0..dof / 2 {
                if j > 0 {
                    term *= h / (f64::from(j) + 0.5);
                }
                sum += term;
            }
            libm::erfc(h.sqrt()) + (-h).exp() * sum
        }
    }

    #[test]
    fn chi2_tail_matches_closed_forms() {
        for dof in 1..=40u32 {
            for &x in &[
                0.01,
                0.5,
                1.0,
                3.0,
                f64::from(dof),
                2.5 * f64::from(dof),
                60.0,
            ] {
                let (got, want) = (chi2_upper_tail(x, f64::from(dof)), chi2_tail_closed(x, dof));
                assert!(
                    (got - want).abs() <= 1e-12 * want.max(1e-300) + 1e-15,
                    "dof {dof} x {x}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn chi2_quantiles_match_closed_forms() {
        for p in [0.5f64, 0.05, 1e-3, 1e-6] {
            // 2 degrees of freedom: -2 ln p.
            let want = -2.0 * p.ln();
            assert!(
                (chi2_upper_quantile(p, 2.0) / want - 1.0).abs() < 1e-13,
                "p {p}"
            );
            // 1 degree of freedom: the square of the normal's two-sided point.
            let z = crate::normal::upper_quantile(0.5 * p);
            assert!(
                (chi2_upper_quantile(p, 1.0) / (z * z) - 1.0).abs() < 1e-12,
                "p {p}"
            );
            // Every dof: the closed-form tail at the quantile is p.
            for dof in 1..=60u32 {
                let x = chi2_upper_quantile(p, f64::from(dof));
                assert!(
                    (chi2_tail_closed(x, dof) / p - 1.0).abs() < 1e-11,
                    "dof {dof} p {p}"
                );
            }
        }
    }

    /// NIST/SEMATECH e-Handbook of Statistical Methods, section 1.3.6.7.4, "Critical Values
    /// of the Chi-Square Distribution", upper-tail probability 0.001, given to 3 decimals.
    #[test]
    fn chi2_999_matches_nist_table() {
        let table = [
            (1, 10.828),
            (2, 13.816),
            (3, 16.266),
            (4, 18.467),
            (5, 20.515),
            (6, 22.458),
            (7, 24.322),
            (8, 26.124),
            (9, 27.877),
            (10, 29.588),
            (20, 45.315),
            (30, 59.703),
            (50, 86.661),
            (100, 149.449),
        ];
        for (dof, want) in table {
            let got = chi2_upper_quantile(1e-3, f64::from(dof));
            assert!((got - want).abs() <= 5e-4 + 1e-9, "dof {dof}: {got}");
        }
    }

    /// Student's two-sided point in closed form where one exists: 1 degree of freedom is
    /// Cauchy's, `cot(pi alpha / 2)`; 2 give `t^2 = 2 (1-alpha)^2 / (alpha (2-alpha))`; 4 give
    /// `2 sqrt(q - 1)` with `q = cos(acos(sqrt(s)) / 3) / sqrt(s)`, `s = 4 u (1 - u)` and
    /// `u = alpha / 2` the one-sided tail (Shaw 2006, the closed form of t_4's quantile).
    #[test]
    fn t_quantiles_match_closed_forms() {
        for alpha in [0.5f64, 0.1, 0.05, 1e-3, 1e-6] {
            let t1 = 1.0 / (PI * alpha / 2.0).tan();
            assert!((t_two_sided_quantile(alpha, 1.0) / t1 - 1.0).abs() < 1e-12);
            let c = 1.0 - alpha;
            let t2 = (2.0 * c * c / (alpha * (2.0 - alpha))).sqrt();
            let got = t_two_sided_quantile(alpha, 2.0);
            assert!(
                (got / t2 - 1.0).abs() < 1e-12,
                "alpha {alpha}: {got} vs {t2}"
            );
            let u = alpha / 2.0;
            let s = 4.0 * u * (1.0 - u);
            let q = (s.sqrt().acos() / 3.0).cos() / s.sqrt();
            let t4 = 2.0 * (q - 1.0).sqrt();
            assert!(
                (t_two_sided_quantile(alpha, 4.0) / t4 - 1.0).abs() < 1e-10,
                "alpha {alpha}: {} vs {t4}",
                t_two_sided_quantile(alpha, 4.0)
            );
        }
        // Many degrees of freedom: the normal's point, within t's 1/dof approach to it.
        let z = crate::normal::upper_quantile(5e-4);
        let t = t_two_sided_quantile(1e-3, 1e6);
        assert!(t > z && t - z < 1e-5, "{t} vs {z}");
    }

    /// NIST/SEMATECH e-Handbook of Statistical Methods, section 1.3.6.7.2, "Critical Values
    /// of the Student's t Distribution", upper-tail probability 0.0005 (two-sided 0.001),
    /// given to 3 decimals; 4.587 at 10 degrees of freedom is the value the Cornish-Fisher
    /// form used before missed (4.577).
    #[test]
    fn t_999_matches_nist_table() {
        let table = [
            (1, 636.619),
            (2, 31.599),
            (3, 12.924),
            (4, 8.610),
            (5, 6.869),
            (6, 5.959),
            (7, 5.408),
            (8, 5.041),
            (9, 4.781),
            (10, 4.587),
            (20, 3.850),
            (30, 3.646),
            (100, 3.390),
        ];
        for (dof, want) in table {
            let got = t_two_sided_quantile(1e-3, f64::from(dof));
            assert!((got - want).abs() <= 5e-4 + 1e-9, "dof {dof}: {got}");
        }
    }

    #[test]
    fn huge_dof_stay_bounded_and_continuous() {
        let (below, above) = (EXACT_DOF_UP_TO, EXACT_DOF_UP_TO * (1.0 + 1e-12));
        let (a, b) = (
            chi2_upper_quantile(1e-3, below),
            chi2_upper_quantile(1e-3, above),
        );
        assert!((a / b - 1.0).abs() < 1e-8, "{a} vs {b}");
        let (a, b) = (
            t_two_sided_quantile(1e-3, below),
            t_two_sided_quantile(1e-3, above),
        );
        assert!((a / b - 1.0).abs() < 1e-7, "{a} vs {b}");
    }

    #[test]
    fn bad_arguments_give_nan() {
        for (p, d) in [
            (0.0, 3.0),
            (1.0, 3.0),
            (f64::NAN, 3.0),
            (0.1, 0.0),
            (0.1, -1.0),
        ] {
            assert!(chi2_upper_quantile(p, d).is_nan());
            assert!(t_two_sided_quantile(p, d).is_nan());
        }
    }

    /// The ellipse's factor against chi-square's 2-dof point and, for an estimated noise,
    /// against the F tail in closed form: `P(F(2, m) > f) = (1 + 2 f / m)^(-m/2)`.
    #[test]
    fn ellipse_factor_is_the_95_point() {
        let k2 = ellipse95_k2(None).unwrap();
        assert!((k2 - 2.0 * 20f64.ln()).abs() < 1e-15);
        assert!((chi2_upper_tail(k2, 2.0) - 0.05).abs() < 1e-15);
        for m in [1.0, 2.0, 3.5, 10.0, 1000.0] {
            let f = ellipse95_k2(Some(m)).unwrap() / 2.0;
            assert!(
                ((1.0 + 2.0 * f / m).powf(-m / 2.0) - 0.05).abs() < 1e-14,
                "m {m}"
            );
        }
        assert_eq!(ellipse95_k2(Some(0.0)), None);
    }
}
