//! Association of unlabelled reports (issue 24, req. 4): two vehicles whose paths cross,
//! heard together by a field of 12 sensors with clutter, every report made by
//! senloc-sim's target simulator (forward, the closed-form delay), the labels kept only
//! for scoring. At least 95% of the vehicles' reports outside 10 s around the crossing go
//! to the right path, clutter is left as clutter, and each path's RMSE is within 1.2x of
//! tracking the same reports with their labels.

use crate::util::sensors;
use senloc_core::Trajectory;
use senloc_core::ml::Medium;
use senloc_core::tracking::associate::{AssociateOptions, Label, associate};
use senloc_core::tracking::{PointStatus, TrackOptions, TrackReport, TrackSensor, track};
use senloc_sim::SensorSpec;
use senloc_sim::targets::{Hearing, Target, TargetReport, curved_route, simulate_targets};

const C: f64 = 340.0;
const SIGMA_DEG: f64 = 2.0;

/// The sensors as a located field would give them; here exact (a small covariance), so
/// that the test measures the association, not the calibration.
fn field(specs: &[SensorSpec]) -> Vec<TrackSensor> {
    specs
        .iter()
        .map(|s| TrackSensor {
            x: s.x,
            y: s.y,
            bias: s.bias_deg.to_radians(),
            sigma: SIGMA_DEG.to_radians(),
            cov: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1e-6]],
            clock: 0.0,
        })
        .collect()
}

/// Two roads through the middle of the field at about 70 degrees, driven at 15 m/s so
/// that both vehicles pass near (0, 0) at about the same time.
fn vehicles() -> Vec<Target> {
    let a = [
        [-2000.0, -1200.0],
        [-500.0, -300.0],
        [500.0, 300.0],
        [2000.0, 1000.0],
    ];
    let b = [
        [-1500.0, 1200.0],
        [-300.0, 200.0],
        [400.0, -400.0],
        [1800.0, -1300.0],
    ];
    vec![
        Target {
            id: "A".into(),
            track: curved_route(&a, 15.0, 0.0, 0.5).unwrap(),
        },
        Target {
            id: "B".into(),
            track: curved_route(&b, 15.0, 27.0, 0.5).unwrap(),
        },
    ]
}

/// The time the two vehicles are closest.
fn crossing(v: &[Target]) -> f64 {
    let (a0, a1) = v[0].track.span();
    let (b0, b1) = v[1].track.span();
    let (lo, hi) = (a0.max(b0), a1.min(b1));
    let n = ((hi - lo) / 0.1) as usize;
    (0..=n)
        .map(|k| lo + k as f64 * 0.1)
        .min_by(|&s, &t| {
            let d = |t: f64| {
                let (p, q) = (v[0].track.position(t), v[1].track.position(t));
                (p[0] - q[0]).hypot(p[1] - q[1])
            };
            d(s).total_cmp(&d(t))
        })
        .unwrap()
}

fn hearing() -> Hearing {
    Hearing {
        sigma_deg: SIGMA_DEG,
        interval_s: 1.0,
        range_m: 3000.0,
        c: C,
        wind: [0.0, 0.0],
        labelled: false,
        clutter_per_s: 0.02,
    }
}

fn as_track_reports(specs: &[SensorSpec], reps: &[TargetReport]) -> Vec<TrackReport> {
    reps.iter()
        .map(|r| TrackReport {
            sensor: specs.iter().position(|s| s.id == r.sensor).unwrap(),
            t: r.time,
            bearing: r.bearing_deg.to_radians(),
            weight: 1.0,
        })
        .collect()
}

/// The squared position errors of a path's tracked points against a vehicle's truth,
/// 10 s inside either end of its route.
fn squared_errors(points: &[senloc_core::tracking::TrackPoint], v: &Target) -> Vec<f64> {
    let (a, b) = v.track.span();
    points
        .iter()
        .filter(|p| p.t > a + 10.0 && p.t < b - 10.0 && p.status == PointStatus::Tracked)
        .map(|p| {
            let q = v.track.position(p.t);
            (p.pos[0] - q[0]).powi(2) + (p.pos[1] - q[1]).powi(2)
        })
        .collect()
}

struct Score {
    right: usize,
    scored: usize,
    clutter_kept: usize,
    clutter: usize,
    sq: [Vec<f64>; 2],
    sq_labelled: [Vec<f64>; 2],
}

fn trial(seed: u64) -> Score {
    let specs = sensors();
    let field = field(&specs);
    let v = vehicles();
    let tc = crossing(&v);
    let reps = simulate_targets(&v, &specs, &hearing(), seed).unwrap();
    assert!(reps.iter().all(|r| r.target.is_none()), "unlabelled");
    let tr = as_track_reports(&specs, &reps);
    let opts = AssociateOptions::new(TrackOptions::new(Medium::still(C)));
    let out = associate(&field, &tr, &opts).unwrap();
    eprintln!(
        "seed {seed}: {} paths, {} reports assigned, {} shared, {} clutter, {} passes",
        out.tracks.len(),
        out.assigned,
        out.shared,
        out.clutter,
        out.passes
    );
    assert_eq!(
        out.tracks.len(),
        2,
        "seed {seed}: {} paths",
        out.tracks.len()
    );
    assert_eq!(out.assigned + out.shared + out.clutter, tr.len());
    // Each path is the vehicle most of its reports came from.
    let of_path: Vec<usize> = (0..out.tracks.len())
        .map(|k| {
            let n = |s: usize| {
                reps.iter()
                    .zip(&out.labels)
                    .filter(|(r, l)| **l == Label::Target(k) && r.source == Some(s))
                    .count()
            };
            if n(0) >= n(1) { 0 } else { 1 }
        })
        .collect();
    assert_ne!(
        of_path[0], of_path[1],
        "seed {seed}: both paths follow one vehicle"
    );
    let mut score = Score {
        right: 0,
        scored: 0,
        clutter_kept: 0,
        clutter: 0,
        sq: [vec![], vec![]],
        sq_labelled: [vec![], vec![]],
    };
    for (r, l) in reps.iter().zip(&out.labels) {
        match r.source {
            Some(s) if (r.time - tc).abs() > 10.0 => {
                score.scored += 1;
                if matches!(l, Label::Target(k) if of_path[*k] == s) {
                    score.right += 1;
                }
            }
            Some(_) => {}
            None => {
                score.clutter += 1;
                if matches!(l, Label::Clutter) {
                    score.clutter_kept += 1;
                }
            }
        }
    }
    for (k, sol) in out.tracks.iter().enumerate() {
        let s = of_path[k];
        score.sq[s] = squared_errors(&sol.points, &v[s]);
        let own: Vec<TrackReport> = tr
            .iter()
            .zip(&reps)
            .filter(|(_, r)| r.source == Some(s))
            .map(|(t, _)| *t)
            .collect();
        let labelled = track(&field, &own, &opts.track).unwrap();
        score.sq_labelled[s] = squared_errors(&labelled.points, &v[s]);
    }
    score
}

#[test]
fn two_crossing_vehicles_are_told_apart_and_tracked_nearly_as_well_as_labelled() {
    let scores: Vec<Score> = (0..4).map(|k| trial(500 + k)).collect();
    let right: usize = scores.iter().map(|s| s.right).sum();
    let scored: usize = scores.iter().map(|s| s.scored).sum();
    let kept: usize = scores.iter().map(|s| s.clutter_kept).sum();
    let clutter: usize = scores.iter().map(|s| s.clutter).sum();
    let rmse = |f: &dyn Fn(&Score) -> &Vec<f64>| {
        let all: Vec<f64> = scores.iter().flat_map(|s| f(s).iter().copied()).collect();
        (all.iter().sum::<f64>() / all.len() as f64).sqrt()
    };
    let share = right as f64 / scored as f64;
    eprintln!(
        "association: {right} of {scored} reports outside 10 s of the crossing to the right \
         path ({:.2}%), {kept} of {clutter} clutter reports left as clutter",
        100.0 * share
    );
    assert!(share >= 0.95, "{share}");
    assert!(kept as f64 >= 0.7 * clutter as f64, "{kept} of {clutter}");
    for s in 0..2 {
        let (a, l) = (rmse(&|x| &x.sq[s]), rmse(&|x| &x.sq_labelled[s]));
        eprintln!(
            "vehicle {s}: RMSE {a:.2} m associated, {l:.2} m labelled, ratio {:.3}",
            a / l
        );
        assert!(a <= 1.2 * l, "vehicle {s}: {a} vs {l}");
    }
}
