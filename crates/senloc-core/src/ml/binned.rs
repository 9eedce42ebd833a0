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

    #[test]
    fn derivatives_match_finite_differences() {
        for &(h, s) in &[(0.01, 0.001), (0.01, 0.02), (0.0123, 0.0005)] {
            for &r in &[
                -0.03, -0.011, -0.004, 0.0, 0.002, 0.0099, 0.0105, 0.02, 0.05,
            ] {
                let t = bin_term(r, h, s);
                let d = 1e-7 * s;
                let (p, m) = (bin_term(r + d, h, s), bin_term(r - d, h, s));
                let fd = (p.cost - m.cost) / (2.0 * d);
                let fd2 = (p.grad - m.grad) / (2.0 * d);
                // The tail's 1.2e-7 relative error limits the cost's difference quotient, and its
                // slope's error (1e-4 relative 40 sd out) the gradient's.
                assert!(
                    (t.grad - fd).abs() <= 1e-3 * t.grad.abs() + 2e-6 / s,
                    "grad h {h} s {s} r {r}: {} vs {fd}",
                    t.grad
                );
                assert!(
                    (t.curv - fd2).abs() <= 1e-3 * t.curv.abs() + 1e-6 / (s * s),
                    "curv h {h} s {s} r {r}: {} vs {fd2}",
                    t.curv
                );
            }
        }
    }

    #[test]
    fn reduces_to_least_squares_for_narrow_bins_and_a_wall_for_wide_ones() {
        // h << s: P ~ 2h phi(r/s)/s, so f ~ r^2 / (2 s^2).
        let t = bin_term(0.03, 1e-6, 0.01);
        let rise = t.cost - bin_term(0.0, 1e-6, 0.01).cost;
        assert!((rise - 4.5).abs() < 1e-3, "{rise}");
        assert!((t.grad - 300.0).abs() < 0.1);
        assert!((t.curv - 1e4).abs() < 10.0);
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
