//! The start of the path: the reports cut into windows of the knot spacing, each window's
//! bias-corrected bearing lines intersected by least squares (a fix where two sensors at
//! a useful angle cross), the delay estimated from the fixes and the windows cut again on
//! emission times, then a spline fitted through the fixes.

use super::MAX_TRACK_SPANS;
use super::solve::{Problem, fit_points};
use super::spline::Spline;
use crate::error::{CoreError, Degeneracy};

/// The least-squares crossing of the lines `(report index, time)` of one window; `None`
/// where they do not fix a point (parallel, or fewer than two sensors).
fn crossing(prob: &Problem<'_>, members: &[usize], min_sin2: f64) -> Option<[f64; 2]> {
    let mut m = [[0.0; 2]; 2];
    let mut b = [0.0; 2];
    let solve = |m: &[[f64; 2]; 2], b: &[f64; 2]| {
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let tr = m[0][0] + m[1][1];
        // det / (tr^2 / 4) is sin^2 of the crossing angle for two equal lines.
        (det > min_sin2 * tr * tr / 4.0 && det > 0.0).then(|| {
            [
                (m[1][1] * b[0] - m[0][1] * b[1]) / det,
                (m[0][0] * b[1] - m[1][0] * b[0]) / det,
            ]
        })
    };
    let add = |i: usize, m: &mut [[f64; 2]; 2], b: &mut [f64; 2]| {
        let rep = &prob.reports[i];
        let s = &prob.sensors[rep.sensor];
        let beta = rep.bearing - s.bias;
        // The line through the sensor along beta: normal n = (cos beta, -sin beta).
        let nrm = [beta.cos(), -beta.sin()];
        let w = 1.0 / (s.sigma * s.sigma);
        let k = nrm[0] * s.x + nrm[1] * s.y;
        for a in 0..2 {
            for c in 0..2 {
                m[a][c] += w * nrm[a] * nrm[c];
            }
            b[a] += w * nrm[a] * k;
        }
    };
    for &i in members {
        add(i, &mut m, &mut b);
    }
    let p = solve(&m, &b)?;
    // Once more without the lines the fix lies behind or far off (wild bearings).
    let (mut m2, mut b2) = ([[0.0; 2]; 2], [0.0; 2]);
    let mut kept = 0;
    for &i in members {
        let rep = &prob.reports[i];
        let s = &prob.sensors[rep.sensor];
        let th = (p[0] - s.x).atan2(p[1] - s.y);
        let r = crate::angle::wrap_pi(rep.bearing - s.bias - th);
        if r.abs() < (5.0 * s.sigma).max(2f64.to_radians()) {
            add(i, &mut m2, &mut b2);
            kept += 1;
        }
    }
    if kept >= 2 {
        solve(&m2, &b2).or(Some(p))
    } else {
        Some(p)
    }
}

/// Fixes of windows `2 h` wide, centred every `h`, by the times `time(i)`.
fn fixes(
    prob: &Problem<'_>,
    order: &[usize],
    time: &dyn Fn(usize) -> f64,
    h: f64,
    min_sin2: f64,
) -> Vec<(f64, [f64; 2])> {
    let mut out = Vec::new();
    let Some(&first) = order.first() else {
        return out;
    };
    let t_lo = time(first);
    let (mut lo, mut hi) = (0, 0);
    let mut k = 0usize;
    let mut members = Vec::new();
    loop {
        let centre = t_lo + k as f64 * h;
        if hi >= order.len() && lo >= order.len() {
            break;
        }
        while lo < order.len() && time(order[lo]) < centre - h {
            lo += 1;
        }
        hi = hi.max(lo);
        while hi < order.len() && time(order[hi]) <= centre + h {
            hi += 1;
        }
        if lo >= order.len() {
            break;
        }
        members.clear();
        members.extend_from_slice(&order[lo..hi]);
        if let Some(p) = crossing(prob, &members, min_sin2) {
            out.push((centre, p));
        }
        k += 1;
    }
    out
}

/// The starting path on knots `h` apart.
pub fn start(prob: &Problem<'_>, h: f64) -> Result<Spline, CoreError> {
    let min_sin2 = prob.opts.min_crossing_deg.to_radians().sin().powi(2);
    let mut order: Vec<usize> = (0..prob.reports.len()).collect();
    order.sort_by(|&a, &b| prob.reports[a].t.total_cmp(&prob.reports[b].t));
    let dur = prob.reports[order[order.len() - 1]].t - prob.reports[order[0]].t;
    if dur / h > MAX_TRACK_SPANS as f64 {
        return Err(CoreError::InvalidOption(format!(
            "the record needs over {MAX_TRACK_SPANS} knot spans: a wider knot spacing"
        )));
    }
    let rx = fixes(prob, &order, &|i| prob.reports[i].t, h, min_sin2);
    if rx.len() < 2 {
        return Err(Degeneracy::TooFewReports {
            have: rx.len(),
            need: 2,
            why: "windows of the reports where two sensors' lines cross at a useful angle".into(),
        }
        .into());
    }
    // The delay of each report from the fix nearest its reception time.
    let c = prob.opts.medium.c;
    let tau: Vec<f64> = prob
        .reports
        .iter()
        .map(|r| {
            let k = rx.partition_point(|f| f.0 < r.t).min(rx.len() - 1);
            let k = if k > 0 && (rx[k - 1].0 - r.t).abs() < (rx[k].0 - r.t).abs() {
                k - 1
            } else {
                k
            };
            let s = &prob.sensors[r.sensor];
            let d = (rx[k].1[0] - s.x).hypot(rx[k].1[1] - s.y);
            if c.is_finite() { r.t - d / c } else { r.t }
        })
        .collect();
    order.sort_by(|&a, &b| tau[a].total_cmp(&tau[b]));
    let em = fixes(prob, &order, &|i| tau[i], h, min_sin2);
    let pts = if em.len() >= 2 { em } else { rx };
    let t_first = tau[order[0]];
    let t_last = tau[order[order.len() - 1]];
    let t0 = t_first - 0.5 * h;
    // The last emission in the last span (times past it fall in it too): no span after
    // the record that no report could reach.
    let spans = ((t_last - t0) / h).ceil().max(1.0);
    if spans > MAX_TRACK_SPANS as f64 {
        return Err(CoreError::InvalidOption(format!(
            "the record needs over {MAX_TRACK_SPANS} knot spans: a wider knot spacing"
        )));
    }
    // The fixes' sd matters little: the prior only fills what they leave.
    fit_points(&pts, t0, h, spans as usize, 50.0, prob.opts.accel_sd)
}
