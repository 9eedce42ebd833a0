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

/// The arc sampled every half second over `[from, to]`, as a GPS log or the simulator's
/// truth gives it, shifted by `d`.
fn arc_samples(from: f64, to: f64, d: [f64; 2]) -> Vec<(f64, [f64; 2])> {
    let n = ((to - from) * 2.0) as usize;
    (0..=n)
        .map(|k| {
            let t = from + k as f64 * 0.5;
            let p = Arc.position(t);
            (t, [p[0] + d[0], p[1] + d[1]])
        })
        .collect()
}

#[test]
fn the_bound_along_a_path_is_the_least_squares_trackers_covariance() {
    let mut sensors = field();
    for s in &mut sensors {
        s.cov = [
            [16.0, 2.0, 0.0],
            [2.0, 9.0, 0.0],
            [0.0, 0.0, 0.2f64.to_radians().powi(2)],
        ];
    }
    let opts = TrackOptions {
        loss: Loss::L2,
        ..TrackOptions::new(crate::ml::Medium::still(340.0))
    };
    let reps = reports(&sensors, &[], false);
    let sol = track(&sensors, &reps, &opts).unwrap();
    let pb = path_bound(&sensors, &reps, &opts, &arc_samples(-30.0, 150.0, [0.0; 2])).unwrap();
    assert_eq!(pb.outside, 0);
    let b = &pb.solution;
    // The tracker's knots: its start placed them from estimated emissions, these from
    // the true ones.
    assert_eq!(b.spline.h, sol.spline.h);
    assert_eq!(b.spline.ctrl.len(), sol.spline.ctrl.len());
    assert!((b.spline.t0 - sol.spline.t0).abs() < 0.05);
    assert_eq!(b.points.len(), sol.points.len());
    let mut n = 0;
    for (p, q) in b.points.iter().zip(&sol.points) {
        assert_eq!(p.t, q.t);
        assert_eq!(p.status, PointStatus::Tracked, "{}", p.t);
        // The true path, to the spline's fit of an arc.
        let truth = Arc.position(p.t);
        assert!((p.pos[0] - truth[0]).hypot(p.pos[1] - truth[1]) < 0.05);
        if p.t > 10.0 && p.t < 105.0 {
            n += 1;
            for k in 0..4 {
                let r = (q.cov[k][k] / p.cov[k][k]).sqrt();
                assert!((r - 1.0).abs() < 0.05, "t {} k {k}: {r}", p.t);
                let r = (q.cov_exact[k][k] / p.cov_exact[k][k]).sqrt();
                assert!((r - 1.0).abs() < 0.05, "t {} k {k} exact: {r}", p.t);
                assert!(p.cov[k][k] > p.cov_exact[k][k]);
            }
        }
    }
    assert!(n > 90, "{n}");
    // The residuals are the reports' wobble: +-1 sd about the true bearings.
    for (r, rep) in b.residuals.iter().zip(&reps) {
        let sd = sensors[rep.sensor].sigma;
        assert!((r.abs() / sd - 1.0).abs() < 0.02, "{r}");
    }
}

#[test]
fn the_bound_moves_with_the_field_and_counts_reports_the_path_does_not_reach() {
    let sensors = field();
    let opts = TrackOptions::new(crate::ml::Medium::still(340.0));
    let reps = reports(&sensors, &[], false);
    let here = path_bound(&sensors, &reps, &opts, &arc_samples(-30.0, 150.0, [0.0; 2])).unwrap();
    let d = [250.0, -130.0];
    let moved: Vec<TrackSensor> = sensors
        .iter()
        .map(|s| TrackSensor {
            x: s.x + d[0],
            y: s.y + d[1],
            ..*s
        })
        .collect();
    let there = path_bound(&moved, &reps, &opts, &arc_samples(-30.0, 150.0, d)).unwrap();
    assert_eq!(here.solution.points.len(), there.solution.points.len());
    for (p, q) in here.solution.points.iter().zip(&there.solution.points) {
        assert!((q.pos[0] - p.pos[0] - d[0]).abs() < 1e-6);
        assert!((q.pos[1] - p.pos[1] - d[1]).abs() < 1e-6);
        for k in 0..4 {
            for j in 0..4 {
                let scale = p.cov[k][k].max(p.cov[j][j]);
                assert!((q.cov[k][j] - p.cov[k][j]).abs() < 1e-6 * scale);
            }
        }
    }
    // A path logged only from 40 s: the reports whose sound left the target before are
    // left out and counted, and the bound starts where the path does.
    let late = path_bound(&sensors, &reps, &opts, &arc_samples(40.0, 150.0, [0.0; 2])).unwrap();
    let before = reps
        .iter()
        .filter(|r| {
            let s = &sensors[r.sensor];
            emission_time_newton(&Arc, [s.x, s.y, 0.0], r.t, 340.0).unwrap() < 40.0
        })
        .count();
    assert_eq!(late.outside, before);
    assert!(before > 100, "{before}");
    assert!(late.solution.points[0].t >= 40.0 - late.solution.spline.h);
    // A span one sensor hears is the tracker's gap here too.
    let deaf = reports(&sensors, &[1, 2, 3, 4], false);
    let gap = path_bound(&sensors, &deaf, &opts, &arc_samples(-30.0, 150.0, [0.0; 2])).unwrap();
    assert!(
        gap.solution
            .points
            .iter()
            .filter(|p| p.t > 75.0 && p.t < 100.0)
            .all(|p| p.status == PointStatus::Gap(GapReason::OneSensor))
    );
    assert!(
        path_bound(&sensors, &reps, &opts, &arc_samples(0.0, 0.0, [0.0; 2])).is_err(),
        "one sample is no path"
    );
}
