//! The report's bias from three bearings of a straight track (chapter 3, eq. 1-7).

use crate::angle::wrap_pi;
use std::f64::consts::PI;

/// Rotation bias (radians, `reported - true`) from three reports of a target on a straight
/// track, or `None` when the triplet cannot give one.
///
/// `alpha1..3` are the reported bearings (all carrying the same bias), `course` the track's
/// compass direction, `d12` and `d23` the distances travelled between the reports.
///
/// Eq. 6 gives the angle A at the first point between the track and the line to the
/// sensor. We evaluate it on the *magnitudes* of the angle differences with `atan2`, which
/// is what the listing's `atan` followed by "+ pi when negative" does for a positive
/// numerator, and so A lies in (0, pi). Which side of the track the sensor is on follows
/// from the sense in which the bearings turn: they increase (turn clockwise) when the
/// sensor is to the right of the track. Then the true bearing from the sensor to the first
/// point is `course + side * A + pi`, and the bias is the reported minus that.
///
/// Eq. 7 as printed (`pi + course - alpha1 - A`) has the opposite sign convention for the
/// bias and covers only one side; the sign here is pinned by `recovers_known_bias_*`
/// tests. Triplets whose two angle differences are zero or of opposite signs are
/// skipped, as the listing's comment at line 47 says (its test `THETA1+THETA2 .LE. 0` as
/// scanned would keep opposite-sign pairs; we follow the comment).
pub fn triplet_bias(
    alpha1: f64,
    alpha2: f64,
    alpha3: f64,
    course: f64,
    d12: f64,
    d23: f64,
) -> Option<f64> {
    let theta1 = wrap_pi(alpha1 - alpha2);
    let theta2 = wrap_pi(alpha2 - alpha3);
    if theta1 * theta2 <= 0.0 || !(d12 > 0.0 && d23 > 0.0) {
        return None;
    }
    let (t1, t2) = (theta1.abs(), theta2.abs());
    let t12 = t1 + t2;
    let a = t12
        .sin()
        .atan2((d12 / d23) * t2.sin() / t1.sin() - t12.cos());
    if !a.is_finite() {
        return None;
    }
    let side = if theta1 < 0.0 { 1.0 } else { -1.0 };
    let true1 = course + side * a + PI;
    Some(wrap_pi(alpha1 - true1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::bearing;
    use approx::assert_abs_diff_eq;

    fn check(sx: f64, sy: f64, course_deg: f64, bias_deg: f64) {
        let course = course_deg.to_radians();
        let bias = bias_deg.to_radians();
        let pts: Vec<(f64, f64)> = [-700.0, -200.0, 450.0]
            .iter()
            .map(|d| (d * course.sin(), d * course.cos()))
            .collect();
        let a: Vec<f64> = pts
            .iter()
            .map(|&(px, py)| bearing(sx, sy, px, py) + bias)
            .collect();
        let b = triplet_bias(a[0], a[1], a[2], course, 500.0, 650.0).unwrap();
        assert_abs_diff_eq!(wrap_pi(b - bias), 0.0, epsilon = 1e-10);
    }

    #[test]
    fn recovers_known_bias_right_side() {
        // Track north through the origin, sensor 100 m east (to the right).
        check(100.0, 0.0, 0.0, -25.0);
        check(100.0, 0.0, 0.0, 9.0);
    }

    #[test]
    fn recovers_known_bias_left_side_and_any_course() {
        check(-300.0, 50.0, 0.0, 12.0);
        check(40.0, 900.0, 90.0, -170.0);
        check(-40.0, -900.0, 90.0, 33.0);
        check(250.0, -10.0, 217.0, 179.0);
    }

    #[test]
    fn degenerate_triplets_are_skipped() {
        assert!(triplet_bias(0.1, 0.1, 0.2, 0.0, 1.0, 1.0).is_none());
        assert!(triplet_bias(0.1, 0.2, 0.1, 0.0, 1.0, 1.0).is_none());
        assert!(triplet_bias(0.1, 0.2, 0.3, 0.0, 0.0, 1.0).is_none());
    }
}
