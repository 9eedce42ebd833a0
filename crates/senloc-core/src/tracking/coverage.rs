//! Which knot spans the reports observe: a span is tracked only where two sensors or more
//! hear the target (by emission time, outliers left out) and the widest crossing angle of
//! their lines at the path reaches the least one; otherwise it is a gap, with the reason.

use super::Gap;
use super::model::Seen;
use super::solve::{Fit, OUTLIER_SD, Problem};
use super::spline::Spline;

/// Why a span is not tracked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GapReason {
    /// No sensor heard the target then.
    NotHeard,
    /// Only one sensor heard it: a bearing line fixes no point.
    OneSensor,
    /// Two or more heard it, but their lines cross at this angle (degrees) at most.
    NarrowAngle { angle_deg: f64 },
}

impl GapReason {
    /// The reason as the outputs name it.
    pub fn code(&self) -> &'static str {
        match self {
            GapReason::NotHeard => "not_heard",
            GapReason::OneSensor => "one_sensor",
            GapReason::NarrowAngle { .. } => "narrow_angle",
        }
    }
}

/// The widest angle (radians, in [0, pi/2]) between two lines of the angles `a`
/// (radians, any), in `O(n log n)`: the lines' angles folded into [0, pi) and sorted, each
/// paired with the one nearest it plus a right angle.
pub fn widest_crossing(a: &mut [f64]) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    for x in a.iter_mut() {
        *x = x.rem_euclid(PI);
    }
    a.sort_by(f64::total_cmp);
    let fold = |d: f64| {
        let d = d.rem_euclid(PI);
        d.min(PI - d)
    };
    let mut best = 0.0f64;
    for &x in a.iter() {
        let target = (x + FRAC_PI_2).rem_euclid(PI);
        let k = a.partition_point(|&y| y < target);
        for j in [k, k + a.len() - 1] {
            best = best.max(fold(a[j % a.len()] - x));
        }
    }
    best
}

/// Each span's gap reason (`None`: tracked) of a fitted path, its outliers left out.
pub fn spans(prob: &Problem<'_>, fit: &Fit) -> Vec<Option<GapReason>> {
    spans_of(prob, &fit.spline, &fit.eval.seen, &|i| {
        (fit.eval.r[i] / prob.sd(i)).abs() <= OUTLIER_SD
    })
}

/// Each span's gap reason on the path `sp`, from the reports (`seen` on it) that `used`
/// keeps.
pub fn spans_of(
    prob: &Problem<'_>,
    sp: &Spline,
    seen: &[Seen],
    used: &dyn Fn(usize) -> bool,
) -> Vec<Option<GapReason>> {
    let n = sp.spans();
    // (span, sensor) of each inlying report, sorted: distinct sensors per span in one pass.
    let mut hits: Vec<(usize, usize)> = (0..prob.reports.len())
        .filter(|&i| used(i))
        .map(|i| (sp.span_of(seen[i].tau), prob.reports[i].sensor))
        .collect();
    hits.sort_unstable();
    hits.dedup();
    let min = prob.opts.min_crossing_deg.to_radians();
    let mut out = vec![Some(GapReason::NotHeard); n];
    let mut angles = Vec::new();
    let mut k = 0;
    while k < hits.len() {
        let span = hits[k].0;
        let mut j = k;
        angles.clear();
        let (mid, _) = sp.eval(sp.t0 + (span as f64 + 0.5) * sp.h);
        while j < hits.len() && hits[j].0 == span {
            let s = &prob.sensors[hits[j].1];
            angles.push((mid[0] - s.x).atan2(mid[1] - s.y));
            j += 1;
        }
        out[span] = if angles.len() < 2 {
            Some(GapReason::OneSensor)
        } else {
            let w = widest_crossing(&mut angles);
            (w < min).then_some(GapReason::NarrowAngle {
                angle_deg: w.to_degrees(),
            })
        };
        k = j;
    }
    out
}

/// Consecutive untracked spans with one reason merged into gaps.
pub fn gaps(sp: &Spline, spans: &[Option<GapReason>]) -> Vec<Gap> {
    let mut out: Vec<Gap> = Vec::new();
    for (k, s) in spans.iter().enumerate() {
        let Some(r) = s else { continue };
        let (from, to) = (sp.t0 + k as f64 * sp.h, sp.t0 + (k + 1) as f64 * sp.h);
        match out.last_mut() {
            Some(g) if g.to == from && g.reason.code() == r.code() => {
                g.to = to;
                if let (
                    GapReason::NarrowAngle { angle_deg: a },
                    GapReason::NarrowAngle { angle_deg: b },
                ) = (&mut g.reason, r)
                {
                    *a = a.max(*b);
                }
            }
            _ => out.push(Gap {
                from,
                to,
                reason: *r,
            }),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widest_crossing_of_lines() {
        let d = |x: f64| x.to_radians();
        // Lines, not rays: 10 and 190 degrees are one line.
        assert!(widest_crossing(&mut [d(10.0), d(190.0)]) < 1e-12);
        assert!((widest_crossing(&mut [d(0.0), d(30.0)]) - d(30.0)).abs() < 1e-12);
        assert!((widest_crossing(&mut [d(0.0), d(120.0)]) - d(60.0)).abs() < 1e-12);
        assert!(
            (widest_crossing(&mut [d(5.0), d(40.0), d(95.0), d(170.0)]) - d(90.0)).abs() < 1e-12
        );
        assert!((widest_crossing(&mut [d(350.0), d(20.0)]) - d(30.0)).abs() < 1e-12);
    }
}
