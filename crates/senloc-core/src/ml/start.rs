//! The closed-form start: a linear solution for (x, y, bias) with no local-minimum trouble.
//!
//! With `u = cos b`, `w = sin b`, a report of bearing `a` from a target at (px, py) gives
//! `u (px cos a - py sin a) + w (px sin a + py cos a) - A cos a + B sin a = 0` with
//! `A = u x0 + w y0`, `B = u y0 - w x0`. Eliminating (A, B) by least squares leaves a 2x2
//! quadratic form in (u, w) whose smallest eigenvector is the bias direction; then
//! `x0 = u A - w B`, `y0 = w A + u B`. The sign ambiguity (b or b + pi) is settled by
//! asking the targets to lie ahead along the bias-corrected bearings. With three exact
//! reports this is the exact three-point resection.

use super::loss::Loss;
use super::options::MlOptions;
use super::problem::{Eval, Problem};
use crate::angle::wrap_pi;
use crate::bias::BiasMode;
use crate::error::{CoreError, Degeneracy};

/// One row of the start: a target position, the reported bearing (with its sine and
/// cosine, which the solver computes once for every round), and a row weight
/// (`1 / (sigma rho)` makes the algebraic residual approximate the angular one).
#[derive(Debug, Clone, Copy)]
pub struct StartRow {
    pub px: f64,
    pub py: f64,
    pub alpha: f64,
    /// `alpha`'s sine and cosine.
    pub sin_cos: (f64, f64),
    pub w: f64,
}

impl StartRow {
    /// The row of a target at (`px`, `py`) seen at bearing `alpha`, with weight `w`.
    pub fn new(px: f64, py: f64, alpha: f64, w: f64) -> Self {
        StartRow {
            px,
            py,
            alpha,
            sin_cos: libm::sincos(alpha),
            w,
        }
    }
}

/// (x0, y0, bias) from the rows; with `bias` given only the position is solved for.
/// `None` when the rows fix no solution (parallel bearings, too few rows).
pub fn closed_form_start(rows: &[StartRow], bias: Option<f64>) -> Option<(f64, f64, f64)> {
    if rows.len() < 2 || (bias.is_none() && rows.len() < 3) {
        return None;
    }
    // Centre the coordinates so the sums do not lose digits to large offsets.
    let n = rows.len() as f64;
    let cx = rows.iter().map(|r| r.px).sum::<f64>() / n;
    let cy = rows.iter().map(|r| r.py).sum::<f64>() / n;
    // Accumulate P^T P, P^T Q, Q^T Q with P = [p1 p2] (u, w part), Q = [-cos a, sin a].
    let (mut pp, mut pq, mut qq) = ([[0.0; 2]; 2], [[0.0; 2]; 2], [[0.0; 2]; 2]);
    for r in rows {
        let (sa, ca) = r.sin_cos;
        let (px, py) = (r.px - cx, r.py - cy);
        let p = [r.w * (px * ca - py * sa), r.w * (px * sa + py * ca)];
        let q = [-r.w * ca, r.w * sa];
        for i in 0..2 {
            for j in 0..2 {
                pp[i][j] += p[i] * p[j];
                pq[i][j] += p[i] * q[j];
                qq[i][j] += q[i] * q[j];
            }
        }
    }
    let det = qq[0][0] * qq[1][1] - qq[0][1] * qq[1][0];
    if det.is_nan() || det <= 1e-12 * (qq[0][0] + qq[1][1]).powi(2) {
        return None;
    }
    let qinv = [
        [qq[1][1] / det, -qq[0][1] / det],
        [-qq[1][0] / det, qq[0][0] / det],
    ];
    // (A, B) = -(Q^T Q)^-1 Q^T P (u, w) =: G (u, w).
    let mut g = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            g[i][j] = -(qinv[i][0] * pq[j][0] + qinv[i][1] * pq[j][1]);
        }
    }
    let (u, w) = match bias {
        Some(b) => (b.cos(), b.sin()),
        None => {
            // S = P^T P + P^T Q G, the reduced quadratic form.
            let mut s = pp;
            for i in 0..2 {
                for j in 0..2 {
                    s[i][j] += pq[i][0] * g[0][j] + pq[i][1] * g[1][j];
                }
            }
            let (a, b, d) = (s[0][0], 0.5 * (s[0][1] + s[1][0]), s[1][1]);
            let lmin = 0.5 * (a + d) - (0.25 * (a - d).powi(2) + b * b).sqrt();
            let (v1, v2) = ((b, lmin - a), (lmin - d, b));
            let v = if v1.0.hypot(v1.1) >= v2.0.hypot(v2.1) {
                v1
            } else {
                v2
            };
            let norm = v.0.hypot(v.1);
            if norm.is_nan() || norm <= 0.0 {
                // Already diagonal: the eigenvector is an axis.
                if a <= d { (1.0, 0.0) } else { (0.0, 1.0) }
            } else {
                (v.0 / norm, v.1 / norm)
            }
        }
    };
    let a_ = g[0][0] * u + g[0][1] * w;
    let b_ = g[1][0] * u + g[1][1] * w;
    let (x0, y0) = (u * a_ - w * b_, w * a_ + u * b_);
    let mut bias_est = w.atan2(u);
    if bias.is_none() {
        // b -> b + pi flips (u, w) and (A, B) but leaves the lines, hence (x0, y0), as
        // they are; keep the branch where the targets lie ahead along the bearings.
        // (sin, cos)(alpha - b) from alpha's and (w, u) = (sin, cos) b.
        let ahead: f64 = rows
            .iter()
            .map(|r| {
                let (sa, ca) = r.sin_cos;
                let (sin_th, cos_th) = (sa * u - ca * w, ca * u + sa * w);
                (r.px - cx - x0) * sin_th + (r.py - cy - y0) * cos_th
            })
            .sum();
        if ahead < 0.0 {
            bias_est += std::f64::consts::PI;
        }
    }
    let out = (x0 + cx, y0 + cy, crate::angle::wrap_pi(bias_est));
    (out.0.is_finite() && out.1.is_finite()).then_some(out)
}

/// Why the closed-form start found no point, by its true cause: weights (or sigmas) that
/// leave the floating range, or bearing lines that do not cross (with the conditioning of
/// their directions: 0 for exactly parallel).
fn start_failure(rows: &[StartRow]) -> CoreError {
    let (lo, hi) = rows
        .iter()
        .map(|r| r.w)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), w| {
            (lo.min(w), hi.max(w))
        });
    if !(lo > 0.0 && hi.is_finite()) || hi / lo > 1e15 {
        return Degeneracy::WeightsOutOfRange { ratio: hi / lo }.into();
    }
    let (mut cc, mut cs, mut ss) = (0.0, 0.0, 0.0);
    for r in rows {
        let (s, c) = r.sin_cos;
        let w = r.w / hi;
        cc += w * w * c * c;
        cs += w * w * c * s;
        ss += w * w * s * s;
    }
    let tr = cc + ss;
    let cond = if tr > 0.0 {
        (4.0 * (cc * ss - cs * cs) / (tr * tr)).max(0.0)
    } else {
        0.0
    };
    Degeneracy::ParallelLines { cond }.into()
}

/// The closed-form start, iterated twice on delay-corrected positions with weights
/// 1/(sigma rho); with a robust loss, the worst residuals are dropped before the last round.
/// Returns the start and its last evaluation, whose buffers the fit reuses.
pub(super) fn start(
    prob: &Problem<'_>,
    opts: &MlOptions,
    at_reception: &[[f64; 2]],
) -> Result<([f64; 4], Eval), CoreError> {
    let given = match opts.bias {
        BiasMode::Given(b) => Some(b),
        BiasMode::Estimate => None,
    };
    let mut rows: Vec<StartRow> = prob
        .reps
        .iter()
        .zip(at_reception)
        .map(|(r, p)| StartRow {
            px: p[0],
            py: p[1],
            alpha: r.alpha,
            sin_cos: r.sin_cos,
            w: 1.0 / r.noise(),
        })
        .collect();
    let (mut x, mut y, mut b) =
        closed_form_start(&rows, given).ok_or_else(|| start_failure(&rows))?;
    // One weighted round on delay-corrected positions brings the start close enough for
    // Levenberg-Marquardt; a robust loss gets a second that drops the worst residuals.
    let rounds = if opts.loss == Loss::L2 { 1 } else { 2 };
    let mut last = None;
    for round in 0..rounds {
        // Least squares' round needs only where the sound left the targets.
        let at = prob.point(x, y, b, 0.0);
        let e = if opts.loss == Loss::L2 {
            prob.emissions(&at)?
        } else {
            prob.eval(&at)?
        };
        prob.refresh_noise(&e);
        let cut = if round == 0 {
            f64::INFINITY
        } else {
            3.0 * prob.mad_sigma(&e)
        };
        rows.clear();
        for (i, r) in prob.reps.iter().enumerate() {
            if cut < f64::INFINITY && (e.r[i] / r.noise()).abs() > cut {
                continue;
            }
            rows.push(StartRow {
                px: e.p[i][0],
                py: e.p[i][1],
                alpha: r.alpha,
                sin_cos: r.sin_cos,
                w: 1.0 / (r.noise() * e.rho2[i].sqrt().max(1.0)),
            });
        }
        last = Some(e);
        match closed_form_start(&rows, given) {
            Some(s) => (x, y, b) = s,
            None => break,
        }
    }
    let spare = last.unwrap_or_else(|| Eval::with_capacity(prob.n()));
    if let Some((m, _)) = opts.bias_prior {
        if given.is_none() && wrap_pi(b - m).abs() > std::f64::consts::FRAC_PI_2 {
            // The data's branch contradicts the compass: trust the compass for the start.
            b = m;
        }
    }
    // A clock offset starts at none: the offsets it would show are seconds at most.
    Ok((prob.point(x, y, b, 0.0), spare))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::{bearing, wrap_pi};
    use approx::assert_abs_diff_eq;

    fn rows(s: (f64, f64), b: f64, pts: &[(f64, f64)]) -> Vec<StartRow> {
        pts.iter()
            .map(|&(px, py)| StartRow::new(px, py, bearing(s.0, s.1, px, py) + b, 1.0))
            .collect()
    }

    #[test]
    fn three_point_resection_is_exact() {
        for &(s, b) in &[
            ((120.0, -40.0), 0.3),
            ((-500.0, 900.0), -2.9),
            ((3.0, 4.0), 3.1),
            ((1e5, 2e5), 1.0),
        ] {
            let pts = [
                (1000.0 + s.0, 0.0 + s.1),
                (-300.0 + s.0, 700.0 + s.1),
                (50.0 + s.0, -900.0 + s.1),
            ];
            let (x, y, be) = closed_form_start(&rows(s, b, &pts), None).unwrap();
            assert_abs_diff_eq!(x, s.0, epsilon = 1e-6 * s.0.abs().max(1.0));
            assert_abs_diff_eq!(y, s.1, epsilon = 1e-6 * s.1.abs().max(1.0));
            assert_abs_diff_eq!(wrap_pi(be - b), 0.0, epsilon = 1e-9);
        }
    }

    #[test]
    fn bias_given_two_lines_intersect() {
        let s = (10.0, 20.0);
        let r = rows(s, 0.5, &[(100.0, 0.0), (0.0, 100.0)]);
        let (x, y, b) = closed_form_start(&r, Some(0.5)).unwrap();
        assert_abs_diff_eq!(x, s.0, epsilon = 1e-9);
        assert_abs_diff_eq!(y, s.1, epsilon = 1e-9);
        assert_abs_diff_eq!(b, 0.5, epsilon = 1e-12);
    }

    #[test]
    fn parallel_bearings_give_none() {
        let r: Vec<StartRow> = (0..5)
            .map(|i| StartRow::new(i as f64 * 10.0, 0.0, 0.7, 1.0))
            .collect();
        assert!(closed_form_start(&r, Some(0.0)).is_none());
    }
}
