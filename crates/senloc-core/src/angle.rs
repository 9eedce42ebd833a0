//! Angle helpers: wrapping, compass bearings and circular means.

use std::f64::consts::{PI, TAU};

/// Wraps an angle into (-pi, pi].
///
/// Every angle *difference* in senloc goes through this, so that a sensor due north of a
/// target (on atan2's branch cut) gets the same treatment as any other.
pub fn wrap_pi(a: f64) -> f64 {
    // Residuals are nearly always in range already; skip the division for them.
    if a > -PI && a <= PI {
        return a;
    }
    // One turn out (a difference of two wrapped angles and a bias): one subtraction, exact
    // since |a| and TAU are within a factor of two (Sterbenz), without fmod's division.
    if a > PI && a <= 3.0 * PI {
        return a - TAU;
    }
    if a > -3.0 * PI && a <= -PI {
        return a + TAU;
    }
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

/// Wraps an angle into [0, 2 pi), the range of a compass bearing.
pub fn wrap_2pi(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    // rem_euclid can return TAU itself for tiny negative inputs.
    if r >= TAU { 0.0 } else { r }
}

/// Wraps an angle into (centre - pi, centre + pi], the 1975 listing's SHIFT.
pub fn wrap_around(a: f64, centre: f64) -> f64 {
    centre + wrap_pi(a - centre)
}

/// Compass bearing (radians, clockwise from north) from `(fx, fy)` to `(tx, ty)`.
pub fn bearing(fx: f64, fy: f64, tx: f64, ty: f64) -> f64 {
    (tx - fx).atan2(ty - fy)
}

/// Weighted circular mean of angles; `None` when the weights are all zero or the angles
/// cancel (mean resultant length below 1e-12), where no mean direction exists.
pub fn circular_mean(angles: &[f64], weights: Option<&[f64]>) -> Option<f64> {
    let (mut s, mut c) = (0.0, 0.0);
    for (i, a) in angles.iter().enumerate() {
        let w = weights.map_or(1.0, |w| w[i]);
        s += w * a.sin();
        c += w * a.cos();
    }
    let r = s.hypot(c);
    let wsum: f64 = weights.map_or(angles.len() as f64, |w| w.iter().sum());
    if wsum <= 0.0 || r <= 1e-12 * wsum {
        None
    } else {
        Some(s.atan2(c))
    }
}

/// The smallest arc (radians, in [0, 2 pi)) that contains all the angles.
///
/// Used to tell a user how much bearing motion a sensor saw.
pub fn span(angles: &[f64]) -> f64 {
    if angles.len() < 2 {
        return 0.0;
    }
    let mut v: Vec<f64> = angles.iter().map(|&a| wrap_2pi(a)).collect();
    v.sort_by(f64::total_cmp);
    // The span is the circle less its largest gap between neighbours.
    let mut max_gap = v[0] + TAU - v[v.len() - 1];
    for w in v.windows(2) {
        max_gap = max_gap.max(w[1] - w[0]);
    }
    TAU - max_gap
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn wrap_pi_range_and_branch() {
        assert_abs_diff_eq!(wrap_pi(3.0 * PI), PI, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_pi(-PI), PI, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_pi(-3.0 * PI / 2.0), PI / 2.0, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_pi(0.1 - TAU * 7.0), 0.1, epsilon = 1e-9);
        assert!(wrap_2pi(-1e-300) < TAU);
        assert_abs_diff_eq!(wrap_2pi(-PI / 2.0), 1.5 * PI, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_around(0.0, 2.0 * TAU), 2.0 * TAU, epsilon = 1e-12);
    }

    #[test]
    fn one_turn_out_wraps_as_the_remainder_does() {
        // The subtraction of one turn against rem_euclid's remainder: the same angle in
        // (-pi, pi], to the last bit or one (the remainder's own rounding).
        for k in 0..20_001 {
            let a = -3.0 * PI + 6.0 * PI * k as f64 / 20_000.0;
            let w = wrap_pi(a);
            let r = a.rem_euclid(TAU);
            let want = if r > PI { r - TAU } else { r };
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!((w - want).abs() <= 4.0 * f64::EPSILON, "{a}: {w} vs {want}");
        }
        assert_eq!(wrap_pi(3.0 * PI), 3.0 * PI - TAU);
        assert_eq!(wrap_pi(-PI), PI);
    }

    #[test]
    fn bearing_is_compass() {
        // Due east is 90 degrees, due south 180, due west -90 (= 270).
        assert_abs_diff_eq!(bearing(0.0, 0.0, 1.0, 0.0), PI / 2.0, epsilon = 1e-12);
        assert_abs_diff_eq!(bearing(0.0, 0.0, 0.0, -1.0).abs(), PI, epsilon = 1e-12);
        assert_abs_diff_eq!(bearing(0.0, 0.0, -1.0, 0.0), -PI / 2.0, epsilon = 1e-12);
        assert_abs_diff_eq!(bearing(5.0, 5.0, 6.0, 6.0), PI / 4.0, epsilon = 1e-12);
    }

    #[test]
    fn circular_mean_across_north() {
        let d = |x: f64| x.to_radians();
        let m = circular_mean(&[d(350.0), d(10.0)], None).unwrap();
        assert_abs_diff_eq!(wrap_pi(m), 0.0, epsilon = 1e-12);
        let m = circular_mean(&[d(350.0), d(20.0)], Some(&[1.0, 2.0])).unwrap();
        // Closed form: atan2(sin350 + 2 sin20, cos350 + 2 cos20).
        let e = (d(350.0).sin() + 2.0 * d(20.0).sin()).atan2(d(350.0).cos() + 2.0 * d(20.0).cos());
        assert_abs_diff_eq!(m, e, epsilon = 1e-12);
        assert!(circular_mean(&[0.0, PI], None).is_none());
    }

    #[test]
    fn span_across_north() {
        let d = |x: f64| x.to_radians();
        assert_abs_diff_eq!(span(&[d(350.0), d(10.0), d(0.0)]), d(20.0), epsilon = 1e-12);
        assert_abs_diff_eq!(span(&[d(90.0), d(180.0)]), d(90.0), epsilon = 1e-12);
        assert_eq!(span(&[1.0]), 0.0);
    }
}
