//! The tracker's Monte Carlo (issue 24, req. 3): 12 sensors located by one GPS pass with
//! senloc's locator, then a vehicle at 15 m/s on a curved road through the field, bearings
//! of sd 2 degrees, every report made by senloc-sim's target simulator (the closed-form
//! delay, forward in time), not by the tracker. The path's RMSE against its bound with the
//! field's uncertainty carried, the 95% ellipses' coverage, and the coverage the sensors
//! taken as exact would give.

use crate::util::sensors;
use senloc_core::bound::{BoundModel, information};
use senloc_core::ml::{Medium, MlOptions, locate_ml};
use senloc_core::tracking::{
    PointStatus, TrackOptions, TrackReport, TrackSensor, solve::fit_points, track, track_bound,
};
use senloc_core::{Observation, SensorData, TargetPass, Track, Trajectory};
use senloc_sim::SensorSpec;
use senloc_sim::targets::{Hearing, Target, curved_route, simulate_targets};

const C: f64 = 340.0;
const SIGMA_DEG: f64 = 2.0;
const CHI2_2_95: f64 = senloc_core::dist::CHI2_2_95;

fn hearing() -> Hearing {
    Hearing {
        sigma_deg: SIGMA_DEG,
        interval_s: 1.0,
        range_m: 3000.0,
        c: C,
        wind: [0.0, 0.0],
        labelled: true,
        clutter_per_s: 0.0,
    }
}

fn gps_pass() -> Target {
    let wp = [
        [-2500.0, 0.0],
        [-1000.0, 150.0],
        [0.0, 0.0],
        [1000.0, 150.0],
        [2500.0, 0.0],
    ];
    Target {
        id: "GPS".into(),
        track: curved_route(&wp, 15.0, 0.0, 0.5).unwrap(),
    }
}

fn vehicle() -> Target {
    let wp = [
        [-2000.0, -1500.0],
        [-800.0, -200.0],
        [0.0, 300.0],
        [700.0, 0.0],
        [1500.0, 1500.0],
    ];
    Target {
        id: "V".into(),
        track: curved_route(&wp, 15.0, 1000.0, 0.5).unwrap(),
    }
}

/// One trial: the field located from the GPS pass, the vehicle tracked; the squared
/// errors and whether each point lies in its 95% ellipse (field carried, sensors exact).
struct Trial {
    sq: Vec<f64>,
    inside: Vec<bool>,
    inside_exact: Vec<bool>,
    times: Vec<f64>,
}

fn located(seed: u64, specs: &[SensorSpec], gps: &Target) -> Vec<TrackSensor> {
    let reps = simulate_targets(std::slice::from_ref(gps), specs, &hearing(), seed).unwrap();
    let track = Track::Sampled(gps.track.clone());
    specs
        .iter()
        .map(|s| {
            let obs: Vec<Observation> = reps
                .iter()
                .filter(|r| r.sensor == s.id)
                .map(|r| Observation::new(r.time, r.bearing_deg.to_radians()))
                .collect();
            let data = SensorData {
                sensor: &s.id,
                passes: vec![TargetPass {
                    target: "GPS",
                    track: &track,
                    reports: obs.into(),
                }],
            };
            let sol = locate_ml(
                &data,
                &MlOptions {
                    sound_speed: C,
                    ..MlOptions::default()
                },
            )
            .unwrap();
            TrackSensor {
                x: sol.x,
                y: sol.y,
                bias: sol.bias,
                sigma: sol.sigma,
                cov: sol.cov,
                clock: 0.0,
            }
        })
        .collect()
}

fn reports_of(seed: u64, specs: &[SensorSpec], v: &Target) -> Vec<TrackReport> {
    simulate_targets(std::slice::from_ref(v), specs, &hearing(), seed)
        .unwrap()
        .iter()
        .map(|r| TrackReport {
            sensor: specs.iter().position(|s| s.id == r.sensor).unwrap(),
            t: r.time,
            bearing: r.bearing_deg.to_radians(),
            weight: 1.0,
        })
        .collect()
}

/// Points scored: tracked, and a knot span inside either end.
fn scored(t: f64, v: &Target) -> bool {
    let (a, b) = v.track.span();
    t > a + 10.0 && t < b - 10.0
}

fn trial(seed: u64, specs: &[SensorSpec], gps: &Target, v: &Target) -> Trial {
    let field = located(2 * seed, specs, gps);
    let reps = reports_of(2 * seed + 1, specs, v);
    let opts = TrackOptions::new(Medium::still(C));
    let sol = track(&field, &reps, &opts).unwrap();
    let mut out = Trial {
        sq: vec![],
        inside: vec![],
        inside_exact: vec![],
        times: vec![],
    };
    for p in sol.points.iter().filter(|p| scored(p.t, v)) {
        assert_eq!(p.status, PointStatus::Tracked, "t = {}", p.t);
        let q = v.track.position(p.t);
        let e = [p.pos[0] - q[0], p.pos[1] - q[1]];
        let m2 = |c: &[[f64; 4]; 4]| {
            let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
            (c[1][1] * e[0] * e[0] - 2.0 * c[0][1] * e[0] * e[1] + c[0][0] * e[1] * e[1]) / det
        };
        out.sq.push(e[0] * e[0] + e[1] * e[1]);
        out.inside.push(m2(&p.cov) <= CHI2_2_95);
        out.inside_exact.push(m2(&p.cov_exact) <= CHI2_2_95);
        out.times.push(p.t);
    }
    out
}

/// The bound: at the true sensors, each with its own Cramér–Rao covariance from the GPS
/// pass, and the true path (a spline on the tracker's knots fitted to it), at the report
/// times of one draw (they do not depend on the noise).
fn bound(specs: &[SensorSpec], gps: &Target, v: &Target, times: &[f64]) -> (f64, f64) {
    let sigma = SIGMA_DEG.to_radians();
    let reps_gps = simulate_targets(std::slice::from_ref(gps), specs, &hearing(), 0).unwrap();
    let track = Track::Sampled(gps.track.clone());
    let truth_field: Vec<TrackSensor> = specs
        .iter()
        .map(|s| {
            let obs: Vec<Observation> = reps_gps
                .iter()
                .filter(|r| r.sensor == s.id)
                .map(|r| Observation::new(r.time, 0.0))
                .collect();
            let data = SensorData {
                sensor: &s.id,
                passes: vec![TargetPass {
                    target: "GPS",
                    track: &track,
                    reports: obs.into(),
                }],
            };
            let info = information(&data, s.x, s.y, sigma, &BoundModel::still(C, false)).unwrap();
            let c4 = info.covariance().unwrap();
            TrackSensor {
                x: s.x,
                y: s.y,
                bias: s.bias_deg.to_radians(),
                sigma,
                cov: std::array::from_fn(|i| std::array::from_fn(|j| c4[i][j])),
                clock: 0.0,
            }
        })
        .collect();
    let reps = reports_of(1, specs, v);
    let opts = TrackOptions::new(Medium::still(C));
    let (a, b) = v.track.span();
    let h = senloc_core::tracking::KNOT_SPACING_S;
    let t0 = a - 12.0;
    let spans = ((b - t0) / h).ceil() as usize;
    let pts: Vec<(f64, [f64; 2])> = v
        .track
        .samples()
        .iter()
        .map(|s| (s.t, [s.x, s.y]))
        .collect();
    let truth = fit_points(&pts, t0, h, spans, 0.01, opts.accel_sd).unwrap();
    let bd = track_bound(&truth_field, &reps, &opts, &truth, times).unwrap();
    let n = bd.len() as f64;
    let with: f64 = bd.iter().map(|b| b.cov[0][0] + b.cov[1][1]).sum::<f64>() / n;
    let without: f64 = bd
        .iter()
        .map(|b| b.cov_exact[0][0] + b.cov_exact[1][1])
        .sum::<f64>()
        / n;
    (with.sqrt(), without.sqrt())
}

fn run(trials: u64) {
    use rayon::prelude::*;
    let (specs, gps, v) = (sensors(), gps_pass(), vehicle());
    let results: Vec<Trial> = (0..trials)
        .into_par_iter()
        .map(|k| trial(1000 + k, &specs, &gps, &v))
        .collect();
    let sq: Vec<f64> = results.iter().flat_map(|r| r.sq.iter().copied()).collect();
    let rmse = (sq.iter().sum::<f64>() / sq.len() as f64).sqrt();
    let frac = |f: &dyn Fn(&Trial) -> &Vec<bool>| {
        let all: Vec<bool> = results.iter().flat_map(|r| f(r).iter().copied()).collect();
        all.iter().filter(|&&b| b).count() as f64 / all.len() as f64
    };
    let cover = frac(&|r| &r.inside);
    let cover_exact = frac(&|r| &r.inside_exact);
    // The bound at the scored times (the first trial's; every trial scores the same).
    let (b_with, b_without) = bound(&specs, &gps, &v, &results[0].times);
    eprintln!(
        "tracking Monte Carlo, {trials} trials, {} points: RMSE {rmse:.2} m, bound {b_with:.2} m \
         with the field's uncertainty ({b_without:.2} m with the sensors exact), ratio {:.3}; \
         95% coverage {:.1}% (sensors exact: {:.1}%)",
        sq.len(),
        rmse / b_with,
        100.0 * cover,
        100.0 * cover_exact
    );
    assert!(
        rmse <= 1.1 * b_with,
        "RMSE {rmse} against the bound {b_with}"
    );
    assert!((0.93..=0.97).contains(&cover), "coverage {cover}");
    assert!(
        cover_exact < cover - 0.05,
        "exact sensors {cover_exact} vs {cover}"
    );
}

/// 100 trials (about 10 s of CPU): the coverage's standard error is about 0.5% (the
/// points of one trial share the field's errors, so fewer than 33,000 independent ones).
#[test]
fn tracking_monte_carlo_meets_the_bound_with_the_field_carried() {
    run(100);
}

/// The same at 400 trials: `cargo test -p senloc-sim --test sim -- --ignored tracking`.
#[test]
#[ignore = "400 trials: about 40 s of CPU"]
fn tracking_monte_carlo_400_trials() {
    run(400);
}
