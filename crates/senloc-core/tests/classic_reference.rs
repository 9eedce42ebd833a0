//! Reference suite for the 1975 SPL: noise-free fields, the report's eq. 38, invariances.

use approx::assert_abs_diff_eq;
use senloc_core::angle::{bearing, wrap_pi};
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::propagation::emission_time_leg;
use senloc_core::sound::speed_of_sound;
use senloc_core::{Leg, Observation, SensorData, TargetPass, Track};

const C: f64 = 340.504; // speed_of_sound(15 C)

fn leg(course_deg: f64, x: f64, y: f64, z: f64) -> Leg {
    Leg {
        course: course_deg.to_radians(),
        speed: 50.0,
        x_ref: x,
        y_ref: y,
        t_ref: 0.0,
        z,
    }
}

/// Exact reports, one every `dt` seconds of reception time, while within `range` (3-D).
fn exact_reports(l: &Leg, s: (f64, f64), bias: f64, t_end: f64, dt: f64) -> Vec<Observation> {
    let mut out = Vec::new();
    let mut t = 0.0;
    while t <= t_end {
        let tau = emission_time_leg(l, [s.0, s.1, 0.0], t, C).unwrap();
        let p = senloc_core::Trajectory::position(l, tau);
        let d = ((p[0] - s.0).powi(2) + (p[1] - s.1).powi(2) + p[2].powi(2)).sqrt();
        if tau >= 0.0 && d < 3000.0 {
            out.push(Observation {
                time: t,
                bearing: bearing(s.0, s.1, p[0], p[1]) + bias,
                weight: 1.0,
            });
        }
        t += dt;
    }
    out
}

fn solve(track: &Track, reports: Vec<Observation>, bias: BiasMode) -> (f64, f64, f64) {
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "t",
            track,
            reports,
        }],
    };
    let opts = ClassicOptions {
        bias,
        passes: 8,
        increment: 4,
        sound_speed: C,
    };
    let s = locate_classic(&data, &opts).unwrap();
    (s.x, s.y, s.bias)
}

#[test]
fn sound_speed_constant_matches() {
    assert_abs_diff_eq!(speed_of_sound(15.0), C, epsilon = 1e-9);
}

#[test]
fn noise_free_field_bias_given_within_1m() {
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let tr = Track::Leg(l);
    for &off in &[100.0, 500.0, 1000.0] {
        for &b in &[0.0, 7.0f64] {
            let bias = b.to_radians();
            let reps = exact_reports(&l, (2500.0, off), bias, 120.0, 2.5);
            let (x, y, _) = solve(&tr, reps, BiasMode::Given(bias));
            let err = (x - 2500.0).hypot(y - off);
            eprintln!("given off {off} bias {b}: ({x:.3}, {y:.3}) err {err:.4}");
            assert!(err < 1.0, "sensor {off} m off: error {err} m");
        }
    }
}

#[test]
fn noise_free_field_bias_estimated_within_half_degree() {
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let tr = Track::Leg(l);
    for &off in &[100.0, 500.0, 1000.0] {
        for &b in &[0.0, -25.0f64, 9.0] {
            let bias = b.to_radians();
            let reps = exact_reports(&l, (2500.0, off), bias, 120.0, 2.5);
            let (x, y, be) = solve(&tr, reps, BiasMode::Estimate);
            let db = wrap_pi(be - bias).to_degrees();
            eprintln!("est off {off} bias {b}: ({x:.3}, {y:.3}) bias err {db:.5} deg");
            assert!(db.abs() < 0.5, "sensor {off} m off: bias error {db} deg");
        }
    }
}
