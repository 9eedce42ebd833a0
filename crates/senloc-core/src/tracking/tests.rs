//! The tracker on a curved path heard by a small field, against reports made with the
//! project's emission solver on an independent trajectory (a circle arc).

use super::*;
use crate::propagation::emission_time_newton;
use crate::track::Trajectory;

/// A vehicle on a circle of radius 600 m about (0, 0) at 15 m/s, counterclockwise from
/// due south.
struct Arc;
impl Trajectory for Arc {
    fn position(&self, t: f64) -> [f64; 3] {
        let a = -std::f64::consts::FRAC_PI_2 + 15.0 * t / 600.0;
        [600.0 * a.cos(), 600.0 * a.sin(), 0.0]
    }
    fn velocity(&self, t: f64) -> [f64; 3] {
        let a = -std::f64::consts::FRAC_PI_2 + 15.0 * t / 600.0;
        [-15.0 * a.sin(), 15.0 * a.cos(), 0.0]
    }
    fn span(&self) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_speed(&self) -> f64 {
        15.0
    }
}

fn field() -> Vec<TrackSensor> {
    [
        (-900.0, 0.0),
        (900.0, 200.0),
        (0.0, -1100.0),
        (100.0, 1000.0),
        (-300.0, -300.0),
    ]
    .iter()
    .map(|&(x, y)| TrackSensor {
        x,
        y,
        bias: 2f64.to_radians(),
        sigma: 0.5f64.to_radians(),
        cov: [[0.0; 3]; 3],
        clock: 0.0,
    })
    .collect()
}

/// Reports every second from 5 s to 115 s, with a deterministic +-1 sd wobble, and the
/// sensors listed in `deaf` silent after 60 s.
fn reports(sensors: &[TrackSensor], deaf: &[usize], wild: bool) -> Vec<TrackReport> {
    let mut out = Vec::new();
    for (k, s) in sensors.iter().enumerate() {
        for i in 0..=110 {
            let t = 5.0 + i as f64 + 0.1 * k as f64;
            if t > 60.0 && deaf.contains(&k) {
                continue;
            }
            let tau = emission_time_newton(&Arc, [s.x, s.y, 0.0], t, 340.0).unwrap();
            let p = Arc.position(tau);
            let wobble = if (i + k) % 2 == 0 { 1.0 } else { -1.0 } * s.sigma;
            let extra = if wild && i % 17 == 3 { 0.5 } else { 0.0 };
            out.push(TrackReport {
                sensor: k,
                t,
                bearing: (p[0] - s.x).atan2(p[1] - s.y) + s.bias + wobble + extra,
                weight: 1.0,
            });
        }
    }
    out
}

#[test]
fn follows_a_curve_with_the_delay_and_through_wild_bearings() {
    let sensors = field();
    let opts = TrackOptions::new(crate::ml::Medium::still(340.0));
    for wild in [false, true] {
        let sol = track(&sensors, &reports(&sensors, &[], wild), &opts).unwrap();
        assert!(sol.converged);
        let mut worst = 0.0f64;
        for p in sol.points.iter().filter(|p| p.t > 10.0 && p.t < 105.0) {
            let truth = Arc.position(p.t);
            let e = (p.pos[0] - truth[0]).hypot(p.pos[1] - truth[1]);
            let sd = (p.cov[0][0] + p.cov[1][1]).sqrt();
            worst = worst.max(e / sd);
            assert_eq!(p.status, PointStatus::Tracked, "{}", p.t);
            let v = Arc.velocity(p.t);
            let sdv = (p.cov[2][2] + p.cov[3][3]).sqrt();
            let ev = (p.vel[0] - v[0]).hypot(p.vel[1] - v[1]);
            assert!(ev < 4.0 * sdv, "{:?} {v:?} sd {sdv}", p.vel);
        }
        // Within a few sd everywhere (the wobble is not Gaussian, so no exact level).
        assert!(worst < 4.0, "wild {wild}: {worst}");
        if wild {
            assert!(sol.outliers >= 20, "{}", sol.outliers);
        }
    }
}

#[test]
fn a_span_one_sensor_hears_is_a_gap() {
    let sensors = field();
    let opts = TrackOptions::new(crate::ml::Medium::still(340.0));
    let sol = track(&sensors, &reports(&sensors, &[1, 2, 3, 4], false), &opts).unwrap();
    let late = sol.points.iter().filter(|p| p.t > 75.0 && p.t < 100.0);
    for p in late {
        assert_eq!(p.status, PointStatus::Gap(GapReason::OneSensor), "{}", p.t);
    }
    assert!(
        sol.gaps
            .iter()
            .any(|g| g.reason == GapReason::OneSensor && g.from < 75.0)
    );
    // Before it: tracked.
    assert!(
        sol.points
            .iter()
            .filter(|p| p.t > 15.0 && p.t < 50.0)
            .all(|p| p.status == PointStatus::Tracked)
    );
}

#[test]
fn the_field_uncertainty_only_widens_and_the_bound_is_met() {
    let mut sensors = field();
    for s in &mut sensors {
        s.cov = [
            [25.0, 0.0, 0.0],
            [0.0, 25.0, 0.0],
            [0.0, 0.0, 0.3f64.to_radians().powi(2)],
        ];
    }
    let opts = TrackOptions {
        loss: Loss::L2,
        ..TrackOptions::new(crate::ml::Medium::still(340.0))
    };
    let reps = reports(&sensors, &[], false);
    let sol = track(&sensors, &reps, &opts).unwrap();
    for p in &sol.points {
        for k in 0..4 {
            assert!(p.cov[k][k] >= p.cov_exact[k][k] * (1.0 - 1e-12));
        }
    }
    // The bound at the truth (a spline fitted to the arc on the tracker's knots) is close to
    // the estimate's own covariance (least squares: the inverse information either way).
    let sp = &sol.spline;
    let pts: Vec<(f64, [f64; 2])> = (0..=((sp.t_end() - sp.t0) * 4.0) as usize)
        .map(|k| {
            let t = sp.t0 + k as f64 * 0.25;
            let p = Arc.position(t);
            (t, [p[0], p[1]])
        })
        .collect();
    let truth = solve::fit_points(&pts, sp.t0, sp.h, sp.spans(), 0.01, 10.0).unwrap();
    let times: Vec<f64> = sol.points.iter().map(|p| p.t).collect();
    let b = track_bound(&sensors, &reps, &opts, &truth, &times).unwrap();
    for (p, bb) in sol
        .points
        .iter()
        .zip(&b)
        .filter(|(p, _)| p.t > 10.0 && p.t < 105.0)
    {
        let r = (p.cov[0][0] / bb.cov[0][0]).sqrt();
        assert!((r - 1.0).abs() < 0.05, "{} {r}", p.t);
    }
}
