//! Speed of sound and the 1975 report's 2-D speed-of-sound bearing correction (eq. 13).

/// Speed of sound in air (m/s) at temperature `t_c` (degrees Celsius): the report's
/// `c = 331.36 + 0.6096 T` (listing, SIMULATE line 30).
pub fn speed_of_sound(t_c: f64) -> f64 {
    331.36 + 0.6096 * t_c
}

/// The report's eq. 13 (and eq. 18 with the 3-D `ratio`): the angle (radians) by which the
/// target at reception time is ahead of the bearing the sound arrived from.
///
/// `beta` is the angle at the emission point between the target's course and the line back
/// to the sensor (eq. 14: `pi + course - true bearing`), `ratio` is C/V (or the 3-D ratio of
/// eq. 17 as the listing computes it). The listing uses `atan`, not `atan2`: for `ratio > 1`
/// (subsonic) the two agree, and we keep `atan` to stay faithful where the 3-D ratio drops
/// below one.
pub fn sound_lag_angle(beta: f64, ratio: f64) -> f64 {
    if !ratio.is_finite() {
        return 0.0;
    }
    (beta.sin() / (ratio - beta.cos())).atan()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn speed_of_sound_closed_form() {
        assert_abs_diff_eq!(speed_of_sound(0.0), 331.36, epsilon = 1e-12);
        assert_abs_diff_eq!(speed_of_sound(20.0), 343.552, epsilon = 1e-9);
        assert_abs_diff_eq!(speed_of_sound(-10.0), 325.264, epsilon = 1e-9);
    }

    #[test]
    fn lag_angle_hand_values() {
        // The report's own example: beta = 60 deg, V/C = 0.4 -> 23 degrees ahead.
        let th = sound_lag_angle(60f64.to_radians(), 1.0 / 0.4).to_degrees();
        assert_abs_diff_eq!(th, 23.0, epsilon = 0.5);
        // beta = 90: tan theta = V/C exactly.
        let th = sound_lag_angle(std::f64::consts::FRAC_PI_2, 2.0);
        assert_abs_diff_eq!(th, 0.5f64.atan(), epsilon = 1e-12);
        // Head-on and tail-on: no lag.
        assert_abs_diff_eq!(sound_lag_angle(0.0, 3.0), 0.0, epsilon = 1e-12);
        assert_abs_diff_eq!(
            sound_lag_angle(std::f64::consts::PI, 3.0),
            0.0,
            epsilon = 1e-12
        );
        // No delay (radio): no lag.
        assert_eq!(sound_lag_angle(1.0, f64::INFINITY), 0.0);
    }
}
