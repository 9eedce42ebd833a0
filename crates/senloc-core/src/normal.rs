//! The standard normal distribution in log space, for likelihoods of binned bearings and
//! for the tests of the error analysis.
//!
//! The tail comes from W. J. Cody's rational Chebyshev form of erfc as in Numerical
//! Recipes' `erfcc` (relative error below 1.2e-7 everywhere). That form is
//! `erfc(z) = t exp(-z^2 + poly(t))`, so its logarithm is exact arithmetic on the
//! approximation and never underflows: a bin's probability 40 standard deviations away
//! still has a finite log, which a likelihood needs.

/// `ln erfc(z)` for `z >= 0`.
fn ln_erfc_pos(z: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886807
                            + t * (-1.13520398
                                + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    t.ln() - z * z + poly
}

/// `ln P(Z > x)` for a standard normal Z.
pub fn ln_upper_tail(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let ln_half_erfc = ln_erfc_pos(z) - std::f64::consts::LN_2;
    if x >= 0.0 {
        ln_half_erfc
    } else {
        (-ln_half_erfc.exp()).ln_1p()
    }
}

/// The distribution function `P(Z <= x)`.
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

pub fn cdf(x: f64) -> f64 {
    ln_upper_tail(-x).exp()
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

    #[test]
    fn quantiles_match_tabulated_values() {
        // Abramowitz & Stegun 26.2: z(0.025) = 1.959964, z(0.001) = 3.090232,
        // z(1e-6) = 4.753424.
        assert!((upper_quantile(0.025) - 1.959_964).abs() < 1e-6);
        assert!((upper_quantile(1e-3) - 3.090_232).abs() < 1e-6);
        assert!((upper_quantile(1e-6) - 4.753_424).abs() < 1e-6);
    }

    #[test]
    fn matches_tabulated_values() {
        // Abramowitz & Stegun table 26.1.
        assert!((cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((cdf(1.959964) - 0.975).abs() < 1e-6);
        assert!((cdf(-3.0) - 0.001_349_898).abs() < 1e-9);
        assert!((cdf(1.0) - 0.841_344_746).abs() < 1e-7);
        // Far tail: Q(10) = 7.619853e-24, Q(30) = 4.906714e-198 (Mills ratio series).
        assert!((ln_upper_tail(10.0) - 7.619_853e-24_f64.ln()).abs() < 1e-6);
        assert!((ln_upper_tail(30.0) - 4.906_714e-198_f64.ln()).abs() < 1e-5);
        assert!(ln_upper_tail(60.0).is_finite());
    }

    #[test]
    fn interval_is_symmetric_and_sums() {
        for &(lo, hi) in &[(-1.0, 1.0), (0.5, 2.0), (-3.0, -0.2), (20.0, 21.0)] {
            let p = ln_interval(lo, hi);
            let mirrored = ln_interval(-hi, -lo);
            assert!((p - mirrored).abs() < 1e-9, "{lo} {hi}");
            if hi < 8.0 {
                assert!((p.exp() - (cdf(hi) - cdf(lo))).abs() < 1e-7);
            }
        }
        // A bin of width 1 at 20 sd: Q(20) (1 - e^-20.5) within the tail's accuracy.
        let expect = ln_upper_tail(20.0) + (-(-20.5f64).exp()).ln_1p();
        assert!((ln_interval(20.0, 21.0) - expect).abs() < 1e-3);
    }
}
