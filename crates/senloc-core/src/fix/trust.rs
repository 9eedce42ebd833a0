//! One solver run: Gauss-Newton steps inside a trust region (Moré's recipe), never longer
//! than half the distance to the nearest station, ending with a [`Termination`] that says
//! why it stopped.

use super::problem::Problem;
use super::weights::{Weighting, mad_kappa, robust_weights};
use super::{MAX_REACH, Termination};

/// One solver run's end.
#[derive(Debug, Clone)]
pub(super) struct Run {
    pub(super) s: [f64; 2],
    pub(super) f: f64,
    pub(super) weights: Vec<f64>,
    pub(super) iterations: usize,
    pub(super) termination: Termination,
    /// The station the run ended on, with `OnStation`.
    pub(super) station: Option<usize>,
}

/// The step minimising `2 g.d + d^T H d` within `|d| <= radius` (H symmetric positive
/// semidefinite), from H's eigen-decomposition; and whether the radius limited it.
fn trust_step(h: [[f64; 2]; 2], g: [f64; 2], radius: f64) -> ([f64; 2], bool) {
    let (a, b, d) = (h[0][0], 0.5 * (h[0][1] + h[1][0]), h[1][1]);
    let m = 0.5 * (a + d);
    let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let l = [m + r, (m - r).max(0.0)];
    let v1 = if b.abs() > 1e-300 {
        let (ex, ey) = (l[0] - d, b);
        let n = ex.hypot(ey);
        [ex / n, ey / n]
    } else if a >= d {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let v = [v1, [-v1[1], v1[0]]];
    let gp = [
        v[0][0] * g[0] + v[0][1] * g[1],
        v[1][0] * g[0] + v[1][1] * g[1],
    ];
    let coef = |mu: f64| -> [f64; 2] {
        let c = |k: usize| {
            if gp[k] == 0.0 {
                0.0
            } else {
                -gp[k] / (l[k] + mu)
            }
        };
        [c(0), c(1)]
    };
    let to_xy = |c: [f64; 2]| {
        [
            c[0] * v[0][0] + c[1] * v[1][0],
            c[0] * v[0][1] + c[1] * v[1][1],
        ]
    };
    let norm = |c: [f64; 2]| c[0].hypot(c[1]);
    if l[1] > 1e-12 * l[0] {
        let c = coef(0.0);
        if norm(c) <= radius {
            return (to_xy(c), false);
        }
    }
    // |d(mu)| falls from its value at 0 to at most radius at mu = |g| / radius.
    let (mut lo, mut hi) = (0.0, g[0].hypot(g[1]) / radius);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if norm(coef(mid)) > radius {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (to_xy(coef(hi)), true)
}

/// The decrease of the objective the Gauss-Newton model predicts for step `d`.
fn predicted(h: [[f64; 2]; 2], g: [f64; 2], d: [f64; 2]) -> f64 {
    -(2.0 * (g[0] * d[0] + g[1] * d[1])
        + d[0] * (h[0][0] * d[0] + h[0][1] * d[1])
        + d[1] * (h[1][0] * d[0] + h[1][1] * d[1]))
}

/// One trust-region run from `start`.
pub(super) fn descend(
    p: &Problem<'_>,
    start: [f64; 2],
    weighting: Weighting,
    max_it: usize,
) -> Run {
    let n = p.n();
    let mut w = vec![1.0; n];
    let mut s = start;
    let reach = MAX_REACH * p.spread;
    let mut radius = p.nearest(s).0.max(1e-3 * p.spread);
    let end = |s: [f64; 2], w: Vec<f64>, it: usize, t: Termination, station: Option<usize>| {
        let f = p.objective(&w, s);
        Run {
            s,
            f,
            weights: w,
            iterations: it,
            termination: t,
            station,
        }
    };
    for it in 1..=max_it {
        if let Weighting::Robust(loss, kappa, robust_start) = weighting {
            let kappa = match kappa {
                None if robust_start && it == 1 => Some(mad_kappa(p, s)),
                k => k,
            };
            robust_weights(p, s, loss, kappa, &mut w);
        }
        let (f, g, h) = p.linearise(&w, s);
        if !(f.is_finite() && g[0].is_finite() && g[1].is_finite()) {
            return end(s, w, it, Termination::NoDescent, None);
        }
        let (dn, k) = p.nearest(s);
        let tol = 1e-10 * dn + 1e-14 * p.spread;
        if dn <= 1e-9 * p.spread {
            return end(s, w, it, Termination::OnStation, Some(k));
        }
        if f == 0.0 || (g[0] == 0.0 && g[1] == 0.0) {
            return end(s, w, it, Termination::Converged, None);
        }
        // Never more than half way to the nearest station: the bearing from it turns as
        // 1/distance, and no linear model holds across it.
        let cap = 0.5 * dn;
        let (full, _) = trust_step(h, g, f64::INFINITY);
        // Converged when the full step is negligible, or when all it could gain is within
        // the objective's rounding (the step of a problem with residuals shrinks only
        // linearly, and a gain that rounding hides cannot be tested for: the residuals
        // carry the absolute rounding of the bearings, 1e-13 of f and more). A gain of
        // 1e-10 f is a move of about 1e-5 standard errors.
        if full[0].hypot(full[1]) <= tol || predicted(h, g, full) <= 1e-10 * f {
            let t = [s[0] + full[0], s[1] + full[1]];
            return end(t, w, it, Termination::Converged, None);
        }
        loop {
            let (d, limited) = trust_step(h, g, radius.min(cap));
            let len = d[0].hypot(d[1]);
            let pred = predicted(h, g, d);
            if pred.is_nan() || pred <= 0.0 || !len.is_finite() {
                return end(s, w, it, Termination::NoDescent, None);
            }
            let t = [s[0] + d[0], s[1] + d[1]];
            let ft = p.objective(&w, t);
            let rho = (f - ft) / pred;
            if rho > 1e-4 && ft.is_finite() {
                if rho > 0.75 && limited {
                    radius = (2.0 * len).max(radius);
                } else if rho < 0.25 {
                    radius = 0.25 * len;
                }
                s = t;
                if t[0].hypot(t[1]) > reach {
                    return end(s, w, it, Termination::Diverged, None);
                }
                if !limited && len <= tol {
                    return end(s, w, it, Termination::Converged, None);
                }
                break;
            }
            radius = 0.25 * len;
            if radius <= tol {
                return end(s, w, it, Termination::StepSmall, None);
            }
        }
    }
    end(s, w, max_it, Termination::MaxIterations, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn trust_step_is_newton_inside_and_on_the_boundary_outside() {
        let h = [[4.0, 1.0], [1.0, 2.0]];
        let g = [1.0, -2.0];
        let (d, lim) = trust_step(h, g, 10.0);
        assert!(!lim);
        // H d = -g.
        assert_abs_diff_eq!(4.0 * d[0] + d[1], -1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(d[0] + 2.0 * d[1], 2.0, epsilon = 1e-12);
        let (d, lim) = trust_step(h, g, 0.1);
        assert!(lim);
        assert_abs_diff_eq!(d[0].hypot(d[1]), 0.1, epsilon = 1e-9);
        // Singular H: the step stays inside the region along the gradient's descent.
        let (d, lim) = trust_step([[1.0, 0.0], [0.0, 0.0]], [0.0, 1.0], 2.0);
        assert!(lim);
        assert_abs_diff_eq!(d[1], -2.0, epsilon = 1e-9);
    }
}
