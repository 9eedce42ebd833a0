//! The standard normal distribution with its tails in log space, for likelihoods of binned
//! bearings and for the tests of the error analysis.
//!
//! Up to [`FAR`] standard deviations the tail is `erfc` from libm (a port of musl's, within
//! about an ulp), so `P(Z > x)` is exact to some 1e-15 relative at moderate `x` and to
//! about `x^2` ulps further out, where the rounding of `x / sqrt 2` costs that much (5e-14
//! near 20 sd; the rational form used before was good to 1.2e-7). Beyond it `erfc` heads
//! for underflow (below 1e-308 from 37.5 sd), so the logarithm of the tail comes from the
//! asymptotic series of erfc (A&S 7.1.23, with `x = z sqrt 2`)
//! `ln Q(x) = ln phi(x) - ln x + ln(1 - 1/x^2 + 1*3/x^4 - 1*3*5/x^6 + ...)`, whose first
//! thirteen terms leave about 1e-21 relative past 20 sd: a bin's probability 40 or 1000
//! standard deviations away still has a finite, accurate log, which a likelihood needs.

use std::f64::consts::FRAC_1_SQRT_2;

/// From here on (standard deviations) the upper tail's log comes from the asymptotic
/// series; below, from `erfc`. Both agree to some `x^2` ulps (1e-13 near it).
pub const FAR: f64 = 20.0;

/// Terms of the asymptotic series after the leading 1; at `x = FAR` the first one left
/// out is 25!! / 20^26, about 1e-21.
const FAR_TERMS: u32 = 12;

/// `ln P(Z > x)` for `x >= FAR`, from the asymptotic series in log space.
fn ln_far_tail(x: f64) -> f64 {
    let inv2 = 1.0 / (x * x);
    // Summed from the smallest term up, so that the rounding stays near an ulp of the sum.
    let mut terms = [0.0; FAR_TERMS as usize];
    let mut t = 1.0;
    for (k, slot) in terms.iter_mut().enumerate() {
        t *= -f64::from(2 * k as u32 + 1) * inv2;
        *slot = t;
    }
    let rest: f64 = terms.iter().rev().sum();
    ln_pdf(x) - x.ln() + rest.ln_1p()
}

/// `ln P(Z > x)` for a standard normal Z: `erfc` below [`FAR`], the asymptotic series
/// beyond, and for `x < 0` the log of `1 - P(Z > -x)` without cancelling.
pub fn ln_upper_tail(x: f64) -> f64 {
    if x >= FAR {
        ln_far_tail(x)
    } else if x >= 0.0 {
        (0.5 * libm::erfc(x * FRAC_1_SQRT_2)).ln()
    } else if x > -FAR {
        (-0.5 * libm::erfc(-x * FRAC_1_SQRT_2)).ln_1p()
    } else {
        // -P(Z > -x), which is below 3e-89 here (and underflows to -0 past 38 sd).
        -ln_far_tail(-x).exp()
    }
}

/// `P(Z > x)`, the upper tail; it underflows to 0 past 38.5 sd, where [`ln_upper_tail`]
/// does not.
pub fn upper_tail(x: f64) -> f64 {
    0.5 * libm::erfc(x * FRAC_1_SQRT_2)
}

/// The `x` whose upper tail `P(Z > x)` is `p` (0 < p <= 1/2), by bisection on the
/// log-space tail: 60 halvings of [0, 40] leave it exact to the last bit that matters.
pub fn upper_quantile(p: f64) -> f64 {
    let target = p.clamp(f64::MIN_POSITIVE, 0.5).ln();
    let (mut lo, mut hi) = (0.0, 40.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if ln_upper_tail(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The distribution function `P(Z <= x)`.
pub fn cdf(x: f64) -> f64 {
    upper_tail(-x)
}

/// `ln phi(x)`, the log density.
pub fn ln_pdf(x: f64) -> f64 {
    // ln sqrt(2 pi)
    const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;
    -0.5 * x * x - LN_SQRT_2PI
}

/// `ln P(lo < Z < hi)` for `lo < hi`, accurate where both lie far in one tail.
pub fn ln_interval(lo: f64, hi: f64) -> f64 {
    // Work in the upper tail: P = Q(lo) - Q(hi) with Q(lo) the larger.
    if lo + hi < 0.0 {
        return ln_interval(-hi, -lo);
    }
    let (a, b) = (ln_upper_tail(lo), ln_upper_tail(hi));
    a + (-(b - a).exp()).ln_1p()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(x, Q(x))`: the upper tail `erfc(x / sqrt 2) / 2`, evaluated with mpmath at 40
    /// digits and rounded to the nearest double (to x = 5, Abramowitz & Stegun 26.2
    /// tabulate the same to 15 decimals as P = 1 - Q).
    const TAIL: [(f64, f64); 12] = [
        (0.5, 0.3085375387259869),
        (1.0, 0.15865525393145705),
        (2.0, 0.02275013194817921),
        (3.0, 0.0013498980316300946),
        (4.0, 3.1671241833119924e-05),
        (5.0, 2.866515718791939e-07),
        (6.0, 9.86587645037698e-10),
        (8.0, 6.220960574271784e-16),
        (10.0, 7.619853024160525e-24),
        (15.0, 3.670966199312751e-51),
        (19.5, 5.48911547566041e-85),
        (30.0, 4.906713927148187e-198),
    ];

    /// `(x, ln Q(x))` where Q is below the smallest double or near it (mpmath, 40 digits,
    /// to the nearest double).
    const FAR_LOG: [(f64, f64); 9] = [
        (20.0, -203.91715537109727),
        (20.5, -214.0667289632638),
        (25.0, -316.63940800802027),
        (37.0, -689.0305855768906),
        (38.0, -726.5572160188201),
        (40.0, -804.6084420137538),
        (50.0, -1254.8313611394199),
        (100.0, -5005.524208694205),
        (1000.0, -500007.82669481216),
    ];

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// What `erfc` gives at `x` sd: a few ulps, plus the `x^2` ulps that rounding
    /// `x / sqrt 2` costs (the tail's slope in log space is about `-x`).
    fn erfc_tol(x: f64) -> f64 {
        4e-15 + 1.5e-16 * x * x
    }

    #[test]
    fn tail_matches_tabulated_values() {
        for (x, q) in TAIL {
            let tol = erfc_tol(x);
            let by_log = rel(ln_upper_tail(x).exp(), q);
            assert!(by_log <= tol, "Q({x}) from the log: {by_log:e} relative");
            let plain = rel(upper_tail(x), q);
            assert!(plain <= tol, "Q({x}): {plain:e} relative");
            let lower = rel(cdf(-x), q);
            assert!(lower <= tol, "Phi(-{x}): {lower:e} relative");
        }
        assert_eq!(cdf(0.0), 0.5);
        assert_eq!(
            upper_tail(40.0),
            0.0,
            "Q(40) = 3.7e-350 is below every double"
        );
    }

    #[test]
    fn far_tail_matches_its_closed_form_in_log_space() {
        for (x, l) in FAR_LOG {
            // A couple of ulps of the log; its absolute error is Q's relative one.
            let e = ((ln_upper_tail(x) - l) / l).abs();
            assert!(e <= 4.0 * f64::EPSILON, "ln Q({x}): {e:e} relative");
        }
        assert_eq!(ln_upper_tail(f64::INFINITY), f64::NEG_INFINITY);
        assert!(ln_upper_tail(f64::NAN).is_nan());
    }

    #[test]
    fn the_two_tails_agree_where_they_meet() {
        // From 15 sd, where the series' 13 terms leave 2e-18, to 37 sd, where erfc
        // nears underflow. Each side rounds by about x^2 ulps: erfc's argument, and the
        // series' log, which is -x^2 / 2 and more.
        let mut x: f64 = 15.0;
        while x < 37.0 {
            let by_erfc = (0.5 * libm::erfc(x * FRAC_1_SQRT_2)).ln();
            let e = (ln_far_tail(x) - by_erfc).abs();
            assert!(e <= 4e-16 * x * x, "at {x} sd the tails differ by {e:e}");
            x += 1.0 / 16.0;
        }
    }

    #[test]
    fn lower_side_keeps_its_digits() {
        // ln(1 - Q(x)) at -x (mpmath, 40 digits): about -Q(x), which ln(1 - Q) in plain
        // arithmetic would lose below 1e-16.
        for (x, l) in [
            (1.0, -0.17275377902344988),
            (5.0, -2.866516129637636e-07),
            (10.0, -7.619853024160525e-24),
            (30.0, -4.906713927148187e-198),
        ] {
            let e = rel(ln_upper_tail(-x), l);
            assert!(e <= erfc_tol(x), "ln P(Z > -{x}): {e:e} relative");
        }
        assert_eq!(ln_upper_tail(-40.0), 0.0);
        assert_eq!(ln_upper_tail(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn quantiles_match_tabulated_values() {
        // A&S 26.2 to its digits, and further: z(0.025) = 1.959964, z(0.001) = 3.090232,
        // z(1e-6) = 4.753424; here from mpmath (40 digits) to the nearest double.
        for (p, z) in [
            (0.025, 1.9599639845400543),
            (1e-3, 3.0902323061678136),
            (1e-6, 4.753424308822899),
            (1e-20, 9.262340089798407),
            (1e-300, 37.0470962993612),
        ] {
            let e = (upper_quantile(p) - z).abs();
            assert!(e <= 2e-15, "z({p}): off by {e:e}");
        }
    }

    #[test]
    fn intervals_match_their_closed_form() {
        // ln(Q(lo) - Q(hi)) (mpmath, 40 digits). The difference cancels by Q(lo) / P,
        // 1500 for the narrow bin at 3 sd, which multiplies Q's own 1e-15.
        for (lo, hi, l, tol) in [
            (-1.0, 1.0, -0.38171514630212605, 1e-15),
            (0.5, 2.0, -1.2525070775159306, 1e-15),
            (-0.001, 0.001, -7.13354679829352, 1e-13),
            (2.9999, 3.0001, -13.936131711285467, 3e-12),
            (20.0, 21.0, -203.91715537228816, 1e-13),
            (40.0, 40.5, -804.6084420155503, 1e-13),
        ] {
            for (a, b) in [(lo, hi), (-hi, -lo)] {
                let e = (ln_interval(a, b) - l).abs();
                assert!(e <= tol, "ln P({a} < Z < {b}): off by {e:e}");
            }
        }
    }
}
