//! The WGS84 geodesy of senloc-io against GeographicLib: reference values from its
//! CartConvert (LocalCartesian), and at run time its geodesic solution (geographiclib-rs)
//! for distances and azimuths between the origin and points up to 20 km away.

// The reference values are GeographicLib's output verbatim, digits beyond f64 included.
#![allow(clippy::excessive_precision)]

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use senloc_io::geo::{LocalFrame, WGS84_A, WGS84_F};

/// (origin lat, lon, h, point lat, lon, h, east, north, up), made with GeographicLib 2.1
/// (Debian's geographiclib-tools): each point is GeodSolve's direct solution from the
/// origin (distances 5 to 20 km, azimuths 37, 200, 290, 90 degrees, heights -50 to
/// +1000 m about the origin's), and its ENU is
/// `echo LAT LON H | CartConvert -l LAT0 LON0 H0 -p 9` (LocalCartesian, to the nanometre).
/// The origins include the southern hemisphere, the equator, 78 degrees north and a field
/// across the antimeridian.
const CARTCONVERT: [[f64; 9]; 20] = [
    [
        45.07,
        7.68,
        250.0,
        45.213621463156613,
        7.833224565543315,
        450.0,
        12037.128531469,
        15973.812771412,
        168.626490346,
    ],
    [
        45.07,
        7.68,
        250.0,
        44.968520549881994,
        7.627975155464834,
        250.0,
        -4104.399901733,
        -11276.747512820,
        -11.303567221,
    ],
    [
        45.07,
        7.68,
        250.0,
        45.085372244680954,
        7.620321555924018,
        200.0,
        -4698.609706859,
        1710.154254891,
        -51.957357989,
    ],
    [
        45.07,
        7.68,
        250.0,
        45.069717655683647,
        7.933952239528341,
        1250.0,
        20002.880195694,
        -0.000020552,
        968.692564170,
    ],
    [
        -33.9,
        151.2,
        0.0,
        -33.755928463019913,
        151.329913961873558,
        200.0,
        12036.657753495,
        15973.186545801,
        168.581578630,
    ],
    [
        -33.9,
        151.2,
        0.0,
        -34.001652279972888,
        151.155573646420180,
        0.0,
        -4104.239293728,
        -11276.304752615,
        -11.322969975,
    ],
    [
        -33.9,
        151.2,
        0.0,
        -33.884572167201824,
        151.149211050607278,
        -50.0,
        -4698.425829214,
        1710.087086703,
        -51.958827724,
    ],
    [
        -33.9,
        151.2,
        0.0,
        -33.899810251510516,
        151.416221676368650,
        1000.0,
        20002.099580982,
        0.000015226,
        968.673800727,
    ],
    [
        0.0,
        0.0,
        0.0,
        0.144452226326063,
        0.108124154257883,
        200.0,
        12036.658076471,
        15973.187968347,
        168.507124768,
    ],
    [
        0.0,
        0.0,
        0.0,
        -0.101979510719134,
        -0.036869069339846,
        0.0,
        -4104.239284155,
        -11276.304712152,
        -11.355738991,
    ],
    [
        0.0,
        0.0,
        0.0,
        0.015465627496057,
        -0.042207013199523,
        -50.0,
        -4698.425789753,
        1710.087043848,
        -51.961349505,
    ],
    [
        0.0,
        0.0,
        0.0,
        0.000000000000000,
        0.179654073671063,
        1000.0,
        20002.102779264,
        0.000000000,
        968.641126616,
    ],
    [
        78.2,
        15.6,
        100.0,
        78.342572664488159,
        16.133395048091693,
        300.0,
        12036.845175431,
        15973.433260487,
        168.736657597,
    ],
    [
        78.2,
        15.6,
        100.0,
        78.098943800605483,
        15.421790695450413,
        100.0,
        -4104.303455487,
        -11276.481114577,
        -11.255299492,
    ],
    [
        78.2,
        15.6,
        100.0,
        78.215243001247188,
        15.394005093545170,
        50.0,
        -4698.499339996,
        1710.113909176,
        -51.953603122,
    ],
    [
        78.2,
        15.6,
        100.0,
        78.198660127515168,
        16.475633524115715,
        1100.0,
        20002.405464791,
        -0.000007213,
        968.741389720,
    ],
    [
        60.0,
        -179.95,
        30.0,
        60.143187258587631,
        -179.733358684900224,
        230.0,
        12036.713758844,
        15973.259583877,
        168.687211887,
    ],
    [
        60.0,
        -179.95,
        30.0,
        59.898766351762099,
        179.976671220150337,
        30.0,
        -4104.258563256,
        -11276.357804265,
        -11.277048844,
    ],
    [
        60.0,
        -179.95,
        30.0,
        60.015322432835788,
        179.965759175363246,
        -20.0,
        -4698.447929035,
        1710.095184131,
        -51.955271375,
    ],
    [
        60.0,
        -179.95,
        30.0,
        59.999513790167285,
        -179.591598498150717,
        1030.0,
        20002.188892596,
        -0.000014629,
        968.719813832,
    ],
];

/// The requirement is 1 mm within 20 km; the conversion is exact up to rounding
/// (~1e-9 m at the earth's radius), so 1 micrometre is asserted, and the worst error is
/// printed.
const TOL_M: f64 = 1e-6;

#[test]
fn enu_matches_geographiclib_local_cartesian() {
    let g = Geodesic::wgs84();
    let (mut worst_fwd, mut worst_inv) = (0.0f64, 0.0f64);
    for r in CARTCONVERT {
        let f = LocalFrame::new(r[0], r[1], r[2]).unwrap();
        let enu = f.to_enu(r[3], r[4], r[5]);
        let err =
            ((enu[0] - r[6]).powi(2) + (enu[1] - r[7]).powi(2) + (enu[2] - r[8]).powi(2)).sqrt();
        worst_fwd = worst_fwd.max(err);
        assert!(err < TOL_M, "{r:?}: {enu:?} is {err} m off");

        let (lat, lon, h) = f.to_geodetic([r[6], r[7], r[8]]);
        let s: f64 = g.inverse(lat, lon, r[3], r[4]);
        let err = s.hypot(h - r[5]);
        worst_inv = worst_inv.max(err);
        assert!(
            err < TOL_M,
            "{r:?}: back to ({lat}, {lon}, {h}) is {err} m off"
        );
        assert!((-180.0..=180.0).contains(&lon));
    }
    println!("worst ENU error {worst_fwd:e} m, worst geodetic error {worst_inv:e} m");
}

/// Euler's radius of curvature of the ellipsoid along azimuth `az` at latitude `lat`.
fn euler_radius(lat: f64, az: f64) -> f64 {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let w2 = 1.0 - e2 * lat.sin().powi(2);
    let m = WGS84_A * (1.0 - e2) / w2.powf(1.5);
    let n = WGS84_A / w2.sqrt();
    1.0 / (az.cos().powi(2) / m + az.sin().powi(2) / n)
}

/// Points on the ellipsoid at geodesic distance s and azimuth a from the origin: the ENU
/// vector's direction is the normal section's azimuth, which differs from the geodesic's
/// by e'^2 (s/N)^2 cos^2(lat) sin(2a) / 12 (5.4e-9 rad, 0.11 mm sideways, at 20 km; the
/// test allows 10% more), and its length is the chord, s - s^3 / (24 R^2) with R the Euler
/// radius along a, to about s^5 / R^4 and the change of curvature along the arc: below
/// 0.1 mm at 20 km.
#[test]
fn enu_agrees_with_geodesic_distances_and_azimuths() {
    let g = Geodesic::wgs84();
    let (mut worst_len, mut worst_side) = (0.0f64, 0.0f64);
    for lat0 in [-80.0, -45.0, -10.0, 0.0, 30.0, 52.5, 71.0, 89.0] {
        let f = LocalFrame::new(lat0, 12.3, 0.0).unwrap();
        for s in [100.0, 1_000.0, 5_000.0, 12_345.0, 20_000.0] {
            for k in 0..24 {
                let az = 15.0 * k as f64 + 1.0;
                let (lat, lon): (f64, f64) = g.direct(lat0, 12.3, az, s);
                let enu = f.to_enu(lat, lon, 0.0);
                let chord = (enu[0].powi(2) + enu[1].powi(2) + enu[2].powi(2)).sqrt();
                let r = euler_radius(f64::to_radians(lat0), az.to_radians());
                let expected = s - s.powi(3) / (24.0 * r * r);
                let len_err = (chord - expected).abs();
                // The horizontal direction against the geodesic azimuth, as metres sideways
                // at the point.
                let dir = enu[0].atan2(enu[1]);
                let mut d = dir - az.to_radians();
                d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                let side = (d * s).abs();
                let e2 = WGS84_F * (2.0 - WGS84_F);
                let ep2 = e2 / (1.0 - e2);
                let phi = f64::to_radians(lat0);
                let n = WGS84_A / (1.0 - e2 * phi.sin().powi(2)).sqrt();
                let side_bound =
                    1.1 * ep2 * s.powi(3) * phi.cos().powi(2) * (2.0 * az.to_radians()).sin().abs()
                        / (12.0 * n * n)
                        + 1e-7;
                worst_len = worst_len.max(len_err);
                worst_side = worst_side.max(side);
                assert!(
                    len_err < 1e-4,
                    "lat0 {lat0} s {s} az {az}: chord off by {len_err} m"
                );
                assert!(
                    side < side_bound,
                    "lat0 {lat0} s {s} az {az}: {side} m sideways (bound {side_bound})"
                );
            }
        }
    }
    println!("worst chord error {worst_len:e} m, worst sideways error {worst_side:e} m");
}

/// The ground frame: a sensor's true azimuths (GeographicLib's geodesic azimuth at the
/// sensor) are the frame azimuths less the convergence, to within the frame's angular
/// distortion. The frame sees the sensor's horizontal plane tilted by t = d / R, squeezed
/// by cos t along the tilt: a direction turns by at most t^2 / 4, and one direction against
/// north (which the convergence absorbs) by at most t^2 / 2, 4.9e-6 rad at 20 km (the test
/// allows 10% more); at 45 degrees latitude the convergence itself is 2.9e-3 rad there.
#[test]
fn convergence_turns_frame_azimuths_into_true_ones() {
    let g = Geodesic::wgs84();
    let f = LocalFrame::new(45.0, 7.0, 300.0).unwrap();
    let mut worst = 0.0f64;
    for (x, y) in [
        (0.0, 0.0),
        (20_000.0, 0.0),
        (-14_000.0, 14_000.0),
        (3_000.0, -19_000.0),
    ] {
        let (lat, lon) = f.ground_to_geodetic(x, y);
        let gamma = f.convergence(lat, lon);
        for k in 0..12 {
            let a = (30.0 * k as f64 + 7.0f64).to_radians();
            let (qx, qy) = (x + 200.0 * a.sin(), y + 200.0 * a.cos());
            let (qlat, qlon) = f.ground_to_geodetic(qx, qy);
            let (_s, azi1, _azi2, _a12): (f64, f64, f64, f64) = g.inverse(lat, lon, qlat, qlon);
            let mut d = a - gamma - azi1.to_radians();
            d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            let bound = 1e-7 + 1.1 * (x.hypot(y) / WGS84_A).powi(2) / 2.0;
            worst = worst.max(d.abs());
            assert!(
                d.abs() < bound,
                "({x}, {y}) az {a}: {d} rad off (bound {bound})"
            );
        }
        if x.abs() > 10_000.0 {
            assert!(gamma.abs() > 1e-3, "{gamma}");
        }
    }
    println!("worst true-azimuth error {worst:e} rad");
}

/// Heights: the ground frame puts a point of altitude h0 + 200 m at z = 200 m above the
/// ground anywhere; its true ENU up 20 km out is about 31 m lower (s^2 / 2R).
#[test]
fn ground_frame_heights_are_altitude_differences() {
    let f = LocalFrame::new(45.0, 7.0, 300.0).unwrap();
    let (lat, lon) = f.ground_to_geodetic(20_000.0, 0.0);
    let up = f.to_enu(lat, lon, 500.0)[2];
    let drop = 20_000f64.powi(2) / (2.0 * euler_radius(45f64.to_radians(), 90f64.to_radians()));
    assert!(
        (up - (200.0 - drop)).abs() < 0.05,
        "{up} vs {}",
        200.0 - drop
    );
    assert!((drop - 31.3).abs() < 0.2, "{drop}");
}
