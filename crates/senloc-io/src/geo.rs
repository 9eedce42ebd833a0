//! WGS84 geodesy: geodetic coordinates to Earth-centred (ECEF) and local east-north-up (ENU)
//! coordinates and back, exactly (no flat-earth approximation), and the ground frame that
//! puts GPS tracks into senloc's local x, y, z.
//!
//! The ground frame. The acoustic model has the sensors on a plane at z = 0 and the target
//! at height z above them. A GPS sample (lat, lon, alt) becomes
//! - x, y: the east and north ENU coordinates, about the origin, of the point at the
//!   sample's lat, lon on the sensors' ground surface (ellipsoidal height `ground_alt`), that
//!   is, of the sample's foot along its own vertical;
//! - z = alt - ground_alt: the height above the sensors, which is what the model means by z.
//!
//! The true ENU up of a sample is not used: 20 km from the origin the ground has dropped
//! 31 m below the origin's tangent plane, and a target 200 m above a sensor there would be
//! put 169 m above it. Taking x, y from the foot (not from the sample itself) keeps the
//! horizontal offset between a sensor and a target overhead at 0 however far from the
//! origin they are (the sample's own ENU e, n is off by alt * distance / R: 0.6 m at 200 m
//! and 20 km). What remains is the mapping of the ground surface onto the plane, an
//! orthographic projection: scale errors of 1 - cos(d / R) (5 ppm at 20 km) and angle errors
//! of the same order (0.0003 degree), and the rotation of true north against the frame's
//! y axis, [`LocalFrame::convergence`] (0.18 degree 20 km east of an origin at 45 degrees
//! latitude), which the locator adds back to the bias.

use thiserror::Error;

/// WGS84 semi-major axis (m).
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

const E2: f64 = WGS84_F * (2.0 - WGS84_F);
const B: f64 = WGS84_A * (1.0 - WGS84_F);
/// Second eccentricity squared, (a^2 - b^2) / b^2.
const EP2: f64 = E2 / ((1.0 - WGS84_F) * (1.0 - WGS84_F));

/// A coordinate that is not on the earth.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeoError {
    #[error("latitude {0} is outside [-90, 90] degrees")]
    Latitude(f64),
    #[error("longitude {0} is outside [-180, 180] degrees")]
    Longitude(f64),
    #[error("height {0} m is not a finite number")]
    Height(f64),
}

/// The one reader of a `LAT,LON` pair in degrees on a command line (an origin, a
/// geodetic anchor): two numbers about one comma, checked by [`check_geodetic`]. The error
/// says what is wrong and what is wanted; the caller names the flag and the value.
pub fn parse_lat_lon(s: &str) -> Result<(f64, f64), String> {
    let bad = |why: &str| format!("{why}; expected LAT,LON in degrees, e.g. 45.07,7.68");
    let (a, b) = s.split_once(',').ok_or_else(|| bad("no comma"))?;
    let lat: f64 = a
        .trim()
        .parse()
        .map_err(|_| bad("the latitude is not a number"))?;
    let lon: f64 = b
        .trim()
        .parse()
        .map_err(|_| bad("the longitude is not a number"))?;
    check_geodetic(lat, lon, 0.0).map_err(|e| bad(&e.to_string()))?;
    Ok((lat, lon))
}

/// Checks a latitude, longitude (degrees) and height (m).
pub fn check_geodetic(lat_deg: f64, lon_deg: f64, h: f64) -> Result<(), GeoError> {
    if !(lat_deg.is_finite() && (-90.0..=90.0).contains(&lat_deg)) {
        return Err(GeoError::Latitude(lat_deg));
    }
    if !(lon_deg.is_finite() && (-180.0..=180.0).contains(&lon_deg)) {
        return Err(GeoError::Longitude(lon_deg));
    }
    if !h.is_finite() {
        return Err(GeoError::Height(h));
    }
    Ok(())
}

/// Geodetic latitude, longitude (degrees) and ellipsoidal height (m) to ECEF (m).
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    let n = WGS84_A / (1.0 - E2 * sp * sp).sqrt();
    [
        (n + h) * cp * cl,
        (n + h) * cp * sl,
        (n * (1.0 - E2) + h) * sp,
    ]
}

/// ECEF (m) to geodetic latitude, longitude (degrees) and ellipsoidal height (m).
///
/// Bowring's iteration on the parametric latitude: near the earth's surface one step is
/// good to micrometres and the second to rounding; it stops when the latitude stops
/// changing. The height uses the form that is well conditioned at every latitude.
pub fn ecef_to_geodetic(p: [f64; 3]) -> (f64, f64, f64) {
    let [x, y, z] = p;
    let lon = y.atan2(x);
    let r = x.hypot(y);
    let mut beta = z.atan2((1.0 - WGS84_F) * r);
    let mut phi = 0.0;
    for _ in 0..10 {
        let (sb, cb) = beta.sin_cos();
        phi = (z + EP2 * B * sb * sb * sb).atan2(r - E2 * WGS84_A * cb * cb * cb);
        let next = ((1.0 - WGS84_F) * phi.sin()).atan2(phi.cos());
        let done = (next - beta).abs() < 1e-15;
        beta = next;
        if done {
            break;
        }
    }
    let (sp, cp) = phi.sin_cos();
    let h = r * cp + z * sp - WGS84_A * (1.0 - E2 * sp * sp).sqrt();
    (phi.to_degrees(), lon.to_degrees(), h)
}

/// A local east-north-up frame about an origin, and the ground frame built on it (see the
/// module notes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub origin_lat: f64,
    pub origin_lon: f64,
    /// Ellipsoidal height of the origin (m): the sensors' ground altitude.
    pub origin_h: f64,
    ecef0: [f64; 3],
    /// Rows: the east, north and up unit vectors in ECEF.
    rot: [[f64; 3]; 3],
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// East, north and up unit vectors at a latitude and longitude, in ECEF.
fn enu_axes(lat_deg: f64, lon_deg: f64) -> [[f64; 3]; 3] {
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    [
        [-sl, cl, 0.0],
        [-sp * cl, -sp * sl, cp],
        [cp * cl, cp * sl, sp],
    ]
}

impl LocalFrame {
    pub fn new(lat_deg: f64, lon_deg: f64, h: f64) -> Result<Self, GeoError> {
        check_geodetic(lat_deg, lon_deg, h)?;
        Ok(LocalFrame {
            origin_lat: lat_deg,
            origin_lon: lon_deg,
            origin_h: h,
            ecef0: geodetic_to_ecef(lat_deg, lon_deg, h),
            rot: enu_axes(lat_deg, lon_deg),
        })
    }

    /// The same origin at another height.
    pub fn at_height(&self, h: f64) -> Result<Self, GeoError> {
        LocalFrame::new(self.origin_lat, self.origin_lon, h)
    }

    /// ENU (m) of a geodetic point.
    pub fn to_enu(&self, lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
        let p = geodetic_to_ecef(lat_deg, lon_deg, h);
        let d = [
            p[0] - self.ecef0[0],
            p[1] - self.ecef0[1],
            p[2] - self.ecef0[2],
        ];
        [
            dot(self.rot[0], d),
            dot(self.rot[1], d),
            dot(self.rot[2], d),
        ]
    }

    /// Geodetic latitude, longitude (degrees) and height (m) of an ENU point.
    pub fn to_geodetic(&self, enu: [f64; 3]) -> (f64, f64, f64) {
        let mut p = self.ecef0;
        for (row, &c) in self.rot.iter().zip(&enu) {
            for k in 0..3 {
                p[k] += row[k] * c;
            }
        }
        ecef_to_geodetic(p)
    }

    /// Ground-frame x, y (m) of a latitude and longitude: the ENU east and north of that
    /// point at the origin's height.
    pub fn ground_xy(&self, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
        let [e, n, _] = self.to_enu(lat_deg, lon_deg, self.origin_h);
        [e, n]
    }

    /// The latitude and longitude (degrees) whose ground-frame coordinates are x, y: the
    /// inverse of [`LocalFrame::ground_xy`], by Newton's method on the up coordinate that
    /// puts the point at the origin's height (the derivative is the cosine of the angle
    /// between the two verticals, so three steps reach rounding within 100 km).
    pub fn ground_to_geodetic(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let mut u = -r2 / (2.0 * WGS84_A);
        let (mut lat, mut lon, mut h) = self.to_geodetic([x, y, u]);
        for _ in 0..8 {
            let slope = dot(enu_axes(lat, lon)[2], self.rot[2]).max(0.1);
            let step = (h - self.origin_h) / slope;
            u -= step;
            (lat, lon, h) = self.to_geodetic([x, y, u]);
            if step.abs() < 1e-10 {
                break;
            }
        }
        (lat, lon)
    }

    /// The grid azimuth of true north at a point (radians, clockwise from the frame's y
    /// axis): a direction of true azimuth A has frame azimuth A + convergence.
    pub fn convergence(&self, lat_deg: f64, lon_deg: f64) -> f64 {
        let north = enu_axes(lat_deg, lon_deg)[1];
        dot(self.rot[0], north).atan2(dot(self.rot[1], north))
    }
}

/// The centroid of points on the earth: the latitude and longitude under the mean of their
/// ECEF positions on the ellipsoid, which is right across the antimeridian too. `None`
/// for no points (or points that average to the earth's centre).
pub fn centroid(points: impl IntoIterator<Item = (f64, f64)>) -> Option<(f64, f64)> {
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for (lat, lon) in points {
        let p = geodetic_to_ecef(lat, lon, 0.0);
        for k in 0..3 {
            sum[k] += p[k];
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let mean = sum.map(|s| s / n as f64);
    if mean.iter().map(|v| v * v).sum::<f64>().sqrt() < 1.0 {
        return None;
    }
    let (lat, lon, _) = ecef_to_geodetic(mean);
    Some((lat, lon))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lat_lon_pairs_are_read_and_checked() {
        assert_eq!(parse_lat_lon(" 45.07, 7.68 "), Ok((45.07, 7.68)));
        assert_eq!(parse_lat_lon("-33.9,-180"), Ok((-33.9, -180.0)));
        for (s, why) in [
            ("45.07 7.68", "no comma"),
            ("north,7.68", "the latitude is not a number"),
            ("45.07,", "the longitude is not a number"),
            ("45,7,1", "the longitude is not a number"),
            ("91,7", "latitude 91 is outside [-90, 90] degrees"),
            ("45,180.5", "longitude 180.5 is outside [-180, 180] degrees"),
            ("NaN,7", "latitude NaN is outside"),
        ] {
            let e = parse_lat_lon(s).unwrap_err();
            assert!(e.starts_with(why), "{s}: {e}");
            assert!(
                e.ends_with("expected LAT,LON in degrees, e.g. 45.07,7.68"),
                "{e}"
            );
        }
    }

    #[test]
    fn round_trips_at_every_latitude() {
        for &lat in &[-90.0, -89.999, -45.0, 0.0, 0.001, 30.0, 60.0, 89.9999, 90.0] {
            for &h in &[-400.0, 0.0, 250.0, 9000.0] {
                let (la, lo, hh) = ecef_to_geodetic(geodetic_to_ecef(lat, 17.0, h));
                assert!((la - lat).abs() < 1e-12, "{lat} {h}: {la}");
                if lat.abs() < 90.0 {
                    assert!((lo - 17.0).abs() < 1e-9, "{lat} {h}: {lo}");
                }
                assert!((hh - h).abs() < 1e-8, "{lat} {h}: {hh}");
            }
        }
    }

    #[test]
    fn pole_and_equator_in_closed_form() {
        let [x, y, z] = geodetic_to_ecef(90.0, 0.0, 0.0);
        assert!(x.abs() < 1e-9 && y.abs() < 1e-9);
        assert!((z - B).abs() < 1e-9);
        assert_eq!(geodetic_to_ecef(0.0, 0.0, 10.0), [WGS84_A + 10.0, 0.0, 0.0]);
    }

    #[test]
    fn ground_map_inverts() {
        let f = LocalFrame::new(45.0, 7.0, 300.0).unwrap();
        for &(x, y) in &[(0.0, 0.0), (20_000.0, -5_000.0), (-15_000.0, 15_000.0)] {
            let (lat, lon) = f.ground_to_geodetic(x, y);
            let [gx, gy] = f.ground_xy(lat, lon);
            assert!((gx - x).abs() < 1e-8 && (gy - y).abs() < 1e-8, "{gx} {gy}");
        }
    }

    #[test]
    fn convergence_is_zero_on_the_meridian_and_grows_east() {
        let f = LocalFrame::new(45.0, 7.0, 0.0).unwrap();
        assert!(f.convergence(45.1, 7.0).abs() < 1e-15);
        let (lat, lon) = f.ground_to_geodetic(20_000.0, 0.0);
        // Meridians converge toward the pole: east of the origin true north leans west
        // of the grid's, by about delta_lon * sin(lat).
        let g = f.convergence(lat, lon);
        let approx = (lon - 7.0).to_radians() * 45f64.to_radians().sin();
        assert!(
            g < 0.0 && (g + approx).abs() < 1e-3 * approx,
            "{g} {approx}"
        );
    }

    #[test]
    fn centroid_across_the_antimeridian() {
        let (lat, lon) = centroid([(10.0, 179.0), (10.0, -179.0)]).unwrap();
        assert!((lon.abs() - 180.0).abs() < 1e-9, "{lon}");
        assert!((lat - 10.0).abs() < 0.01, "{lat}");
        assert!(centroid(std::iter::empty()).is_none());
    }

    #[test]
    fn bad_coordinates() {
        assert_eq!(
            LocalFrame::new(91.0, 0.0, 0.0).unwrap_err().to_string(),
            "latitude 91 is outside [-90, 90] degrees"
        );
        assert!(LocalFrame::new(0.0, 181.0, 0.0).is_err());
        assert!(LocalFrame::new(0.0, 0.0, f64::NAN).is_err());
    }
}
