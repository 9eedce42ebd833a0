//! Error ellipses from a position covariance.

/// An error ellipse: semi-axes in metres and the compass orientation of the major axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    pub semi_major: f64,
    pub semi_minor: f64,
    /// Compass direction (radians, clockwise from north, in [0, pi)) of the major axis.
    pub orientation: f64,
}

impl Ellipse {
    /// The ellipse `d^T C^-1 d <= k2` of the 2x2 covariance `c` (x east, y north).
    pub fn from_cov(c: [[f64; 2]; 2], k2: f64) -> Ellipse {
        let (a, b, d) = (c[0][0], 0.5 * (c[0][1] + c[1][0]), c[1][1]);
        let m = 0.5 * (a + d);
        let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
        let (l1, l2) = (m + r, (m - r).max(0.0));
        // Major-axis direction (ex, ny); its compass angle is atan2(ex, ny).
        let (ex, ny) = if b.abs() > 1e-300 {
            (l1 - d, b)
        } else if a >= d {
            (1.0, 0.0)
        } else {
            (0.0, 1.0)
        };
        let mut orientation = ex.atan2(ny).rem_euclid(std::f64::consts::PI);
        if orientation >= std::f64::consts::PI {
            orientation = 0.0;
        }
        Ellipse {
            semi_major: (k2 * l1).sqrt(),
            semi_minor: (k2 * l2).sqrt(),
            orientation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn axis_aligned_and_rotated() {
        // 4 m^2 east, 1 m^2 north: major axis east (90 degrees).
        let e = Ellipse::from_cov([[4.0, 0.0], [0.0, 1.0]], 1.0);
        assert_abs_diff_eq!(e.semi_major, 2.0, epsilon = 1e-12);
        assert_abs_diff_eq!(e.semi_minor, 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(e.orientation.to_degrees(), 90.0, epsilon = 1e-9);
        // Rotate the same ellipse so the major axis points north-east (45 deg):
        // C = R diag(4, 1) R^T with the major axis along (1, 1)/sqrt 2.
        let e = Ellipse::from_cov([[2.5, 1.5], [1.5, 2.5]], 5.991);
        assert_abs_diff_eq!(e.semi_major, (5.991f64 * 4.0).sqrt(), epsilon = 1e-9);
        assert_abs_diff_eq!(e.semi_minor, 5.991f64.sqrt(), epsilon = 1e-9);
        assert_abs_diff_eq!(e.orientation.to_degrees(), 45.0, epsilon = 1e-9);
        let e = Ellipse::from_cov([[2.5, -1.5], [-1.5, 2.5]], 1.0);
        assert_abs_diff_eq!(e.orientation.to_degrees(), 135.0, epsilon = 1e-9);
    }
}
