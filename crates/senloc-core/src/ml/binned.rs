//! The exact likelihood of a binned bearing: the sensor reports the centre of the bin its
//! noisy bearing fell in, so a report says "the bearing plus Gaussian noise lay within
//! half a bin of this", not "this, plus noise of variance width^2 / 12".
//!
//! For a residual `r` (reported minus model bearing), half-width `h` and noise `s`, the
//! report's probability is `P(r) = Phi((r + h) / s) - Phi((r - h) / s)`; its negative log
//! `f(r)` is convex (the interval probability of a log-concave density is log-concave)
//! and nearly flat within the bin when `s << h`. Least squares treats the quantisation as
//! independent noise; when the bearing sweeps slowly, runs of reports share one bin and
//! their errors are one error, so least squares counts it many times over. The interval
//! likelihood instead keeps the position where every report's bearing falls in its bin,
//! whose size shrinks like 1/n instead of 1/sqrt(n).

use crate::normal::{ln_interval, ln_pdf};

/// `f(r) = -ln P(r)`, `f'(r)` and `f''(r)` of one binned report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinTerm {
    pub cost: f64,
    pub grad: f64,
    pub curv: f64,
}

/// The negative log-likelihood terms of a report with residual `r` (radians), bin
/// half-width `h` and noise `s` (both radians, positive).
pub fn bin_term(r: f64, h: f64, s: f64) -> BinTerm {
    let sign = if r < 0.0 { -1.0 } else { 1.0 };
    let ra = r.abs();
    let (a, b) = ((ra + h) / s, (ra - h) / s);
    let ln_p = ln_interval(b, a);
    // phi(x) / P in log space: far outside the bin both phi and P underflow.
    let rho_a = (ln_pdf(a) - ln_p).exp();
    let rho_b = (ln_pdf(b) - ln_p).exp();
    // dP/dr = (phi(a) - phi(b)) / s; phi' = -x phi.
    let grad = -(rho_a - rho_b) / s;
    let curv = ((a * rho_a - b * rho_b) / (s * s) + grad * grad).max(0.0);
    BinTerm {
        cost: -ln_p,
        grad: sign * grad,
        curv,
    }
}

/// `-ln P(r)` of one binned report without the derivatives, for the noise's estimate.
pub fn bin_nll(r: f64, h: f64, s: f64) -> f64 {
    let ra = r.abs();
    -ln_interval((ra - h) / s, (ra + h) / s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(r, h, s, f, f', f'')` from the closed form
    /// `f = -ln(Phi((r + h) / s) - Phi((r - h) / s))` and its derivatives, evaluated with
    /// mpmath at 50 digits and rounded to the nearest double: inside, at the edge of, and
    /// 10 to 40 sd outside bins (their far edges up to 210 sd), wide and narrow against the
    /// noise.
    const CLOSED: [(f64, f64, f64, f64, f64, f64); 11] = [
        (
            0.0105,
            0.01,
            0.001,
            1.1759117615936192,
            1141.0777703680649,
            731519.592844121,
        ),
        (
            0.03,
            0.01,
            0.001,
            203.91715537109724,
            20049.753068527847,
            997536.7383849478,
        ),
        (
            0.05,
            0.01,
            0.001,
            804.6084420137538,
            40024.96884720727,
            999377.3316214086,
        ),
        (
            -0.011,
            0.01,
            0.001,
            1.8410216450092622,
            -1525.1352761609805,
            800902.334429651,
        ),
        (
            0.002,
            0.01,
            0.02,
            0.9645134194557299,
            4.597117288485498,
            2298.621691533018,
        ),
        (
            -0.03,
            0.01,
            0.02,
            1.9957982691807552,
            -69.15845233157764,
            2318.1427847484965,
        ),
        (
            0.02,
            0.0123,
            0.0005,
            122.23747905452801,
            30928.797316095694,
            3983546.0843807836,
        ),
        (
            0.0,
            0.01,
            0.001,
            1.523970604832105e-23,
            0.0,
            1.5389197253412837e-15,
        ),
        (
            0.03,
            1e-6,
            0.01,
            13.936131711287576,
            299.999999,
            9999.999966666666,
        ),
        (0.0, 1e-6, 0.01, 9.436131726287577, 0.0, 9999.999966666666),
        (
            0.011,
            0.01,
            1e-4,
            53.23128515051238,
            100980.93233962503,
            99055462.21743436,
        ),
    ];

    #[test]
    fn terms_match_the_closed_form() {
        for (r, h, s, f, g, c) in CLOSED {
            let t = bin_term(r, h, s);
            // Relative, or against the term's own scale (1, 1/s, 1/s^2) where it is near 0.
            // The cost's worst is the narrowest bin (its probability a difference of two
            // tails 1500 times larger); the curvature's, 60 sd out, where it is the
            // difference of terms x^2 larger.
            let off = |a: f64, b: f64, scale: f64| (a - b).abs() / b.abs().max(scale);
            let (ef, eg, ec) = (
                off(t.cost, f, 1.0),
                off(t.grad, g, 1.0 / s),
                off(t.curv, c, 1.0 / (s * s)),
            );
            assert!(
                ef <= 1e-12,
                "cost r {r} h {h} s {s}: {} vs {f} ({ef:e})",
                t.cost
            );
            assert!(
                eg <= 1e-11,
                "grad r {r} h {h} s {s}: {} vs {g} ({eg:e})",
                t.grad
            );
            assert!(
                ec <= 1e-10,
                "curv r {r} h {h} s {s}: {} vs {c} ({ec:e})",
                t.curv
            );
            assert_eq!(bin_nll(r, h, s), t.cost);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for &(h, s) in &[(0.01, 0.001), (0.01, 0.02), (0.0123, 0.0005)] {
            for &r in &[
                -0.03, -0.011, -0.004, 0.0, 0.002, 0.0099, 0.0105, 0.02, 0.05,
            ] {
                let t = bin_term(r, h, s);
                let d = 1e-6 * s;
                let (p, m) = (bin_term(r + d, h, s), bin_term(r - d, h, s));
                let fd = (p.cost - m.cost) / (2.0 * d);
                let fd2 = (p.grad - m.grad) / (2.0 * d);
                // The quotients' own rounding and truncation, not the tail's accuracy, set
                // these: 3e-9 and 7e-7 at worst, 60 sd out. (The rational tail used before
                // libm's erfc, good to 1.2e-7, needed 1e-3.)
                assert!(
                    (t.grad - fd).abs() <= 1e-8 * (t.grad.abs() + 1.0 / s),
                    "grad h {h} s {s} r {r}: {} vs {fd}",
                    t.grad
                );
                assert!(
                    (t.curv - fd2).abs() <= 2e-6 * (t.curv.abs() + 1.0 / (s * s)),
                    "curv h {h} s {s} r {r}: {} vs {fd2}",
                    t.curv
                );
            }
        }
    }

    #[test]
    fn reduces_to_least_squares_for_narrow_bins_and_a_wall_for_wide_ones() {
        // h << s: P ~ 2h phi(r/s)/s, so f ~ r^2 / (2 s^2): a rise of 4.5 from 0 to 3 sd,
        // slope 300 and curvature 1e4. The closed form's exact values (mpmath) differ
        // from those by (h/s)^2 = 1e-8 relative, which the test must see.
        let t = bin_term(0.03, 1e-6, 0.01);
        let rise = t.cost - bin_term(0.0, 1e-6, 0.01).cost;
        assert!((rise - 4.499999985).abs() < 1e-11, "{rise}");
        assert!((t.grad - 299.999999).abs() < 1e-9, "{}", t.grad);
        assert!((t.curv - 9999.999966666666).abs() < 3e-7, "{}", t.curv);
        // h >> s: flat inside the bin, steep outside.
        let inside = bin_term(0.5 * 0.01, 0.01, 1e-4);
        let outside = bin_term(0.011, 0.01, 1e-4);
        assert!(inside.cost < 1e-12 && inside.grad.abs() < 1e-6);
        assert_eq!(bin_nll(0.011, 0.01, 1e-4), outside.cost);
        assert!(outside.cost > 40.0 && outside.grad > 1e5);
        // Convex and symmetric.
        let (l, r) = (bin_term(-0.012, 0.01, 0.002), bin_term(0.012, 0.01, 0.002));
        assert!((l.cost - r.cost).abs() < 1e-12 && (l.grad + r.grad).abs() < 1e-9);
        assert!(l.curv > 0.0);
    }
}
