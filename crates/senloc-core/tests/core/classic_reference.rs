//! Reference suite for the 1975 SPL: noise-free fields, the report's eq. 38, invariances.

use approx::assert_abs_diff_eq;
use senloc_core::angle::{bearing, wrap_pi};
use senloc_core::classic::{BiasMode, ClassicOptions, TripletWeight, Update, locate_classic};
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

/// Exact reports, one every `dt` seconds of reception time, while within `range` (3-D);
/// made by the test kit's bisection, not the library's closed form.
fn exact_reports(l: &Leg, s: (f64, f64), bias: f64, t_end: f64, dt: f64) -> Vec<Observation> {
    let mut out = Vec::new();
    let mut t = 0.0;
    while t <= t_end {
        let (d, p) = senloc_testkit::emission(l, [s.0, s.1, 0.0], t, C, [0.0, 0.0]);
        let r = ((p[0] - s.0).powi(2) + (p[1] - s.1).powi(2) + p[2].powi(2)).sqrt();
        if t - d >= 0.0 && r < 3000.0 {
            out.push(Observation::new(t, bearing(s.0, s.1, p[0], p[1]) + bias));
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
            reports: reports.into(),
        }],
    };
    let opts = ClassicOptions {
        bias,
        passes: 8,
        increment: 4,
        sound_speed: C,
        ..ClassicOptions::default()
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

/// Deterministic "noise" so the invariance tests exercise a real least-squares fit, not
/// just lines that all meet at one point.
fn perturbed(mut r: Vec<Observation>) -> Vec<Observation> {
    for (i, o) in r.iter_mut().enumerate() {
        o.bearing += (0.7 * i as f64).sin() * 0.8f64.to_radians();
    }
    r
}

fn rotate(x: f64, y: f64, phi: f64) -> (f64, f64) {
    // A clockwise (compass) rotation by phi: bearings increase by phi.
    (
        x * phi.cos() + y * phi.sin(),
        -x * phi.sin() + y * phi.cos(),
    )
}

#[test]
fn eq38_track_offset_moves_answer_exactly() {
    let l = leg(90.0, 0.0, 0.0, 200.0);
    for &off in &[100.0, 500.0, 1000.0] {
        let reps = perturbed(exact_reports(&l, (2500.0, off), 0.1, 120.0, 2.5));
        for bias in [BiasMode::Estimate, BiasMode::Given(0.1)] {
            let (x0, y0, b0) = solve(&Track::Leg(l), reps.clone(), bias);
            for &(dx, dy) in &[(10.0, 0.0), (0.0, 10.0), (-5.0, 7.5)] {
                let moved = Track::Leg(l).translated(dx, dy);
                let (x1, y1, b1) = solve(&moved, reps.clone(), bias);
                assert_abs_diff_eq!(x1 - x0, dx, epsilon = 1e-3);
                assert_abs_diff_eq!(y1 - y0, dy, epsilon = 1e-3);
                assert_abs_diff_eq!(b1, b0, epsilon = 1e-9);
            }
        }
    }
}

#[test]
fn rotating_the_scene_rotates_the_answer() {
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let reps = perturbed(exact_reports(&l, (2500.0, 500.0), -0.2, 120.0, 2.5));
    for bias in [BiasMode::Estimate, BiasMode::Given(-0.2)] {
        let (x0, y0, b0) = solve(&Track::Leg(l), reps.clone(), bias);
        for &phi_deg in &[30.0, 90.0, -135.0, 180.0] {
            let phi = f64::to_radians(phi_deg);
            let (xr, yr) = rotate(l.x_ref, l.y_ref, phi);
            let lr = Leg {
                course: l.course + phi,
                x_ref: xr,
                y_ref: yr,
                ..l
            };
            let rr: Vec<Observation> = reps
                .iter()
                .map(|o| o.with_bearing(o.bearing + phi))
                .collect();
            let (x1, y1, b1) = solve(&Track::Leg(lr), rr, bias);
            let (ex, ey) = rotate(x0, y0, phi);
            assert_abs_diff_eq!(x1, ex, epsilon = 1e-3);
            assert_abs_diff_eq!(y1, ey, epsilon = 1e-3);
            assert_abs_diff_eq!(wrap_pi(b1 - b0), 0.0, epsilon = 1e-9);
        }
    }
}

mod degenerate {
    use super::*;
    use senloc_core::{CoreError, Degeneracy, SampledTrack, TrackSample};

    fn run(track: &Track, reports: Vec<Observation>, bias: BiasMode) -> Result<(), CoreError> {
        let data = SensorData {
            sensor: "s",
            passes: vec![TargetPass {
                target: "t",
                track,
                reports: reports.into(),
            }],
        };
        let opts = ClassicOptions {
            bias,
            ..ClassicOptions::default()
        };
        locate_classic(&data, &opts).map(|_| ())
    }

    fn obs(t: f64, b_deg: f64) -> Observation {
        Observation::new(t, b_deg.to_radians())
    }

    #[test]
    fn too_few_reports() {
        let tr = Track::Leg(leg(90.0, 0.0, 0.0, 0.0));
        let e = run(
            &tr,
            vec![obs(1.0, 10.0), obs(2.0, 20.0)],
            BiasMode::Estimate,
        );
        assert!(matches!(
            e,
            Err(CoreError::Degenerate(Degeneracy::TooFewReports {
                have: 2,
                need: 3,
                ..
            }))
        ));
        let e = run(&tr, vec![obs(1.0, 10.0)], BiasMode::Given(0.0));
        assert!(matches!(
            e,
            Err(CoreError::Degenerate(Degeneracy::TooFewReports {
                have: 1,
                need: 2,
                ..
            }))
        ));
    }

    #[test]
    fn bearings_that_do_not_move() {
        let tr = Track::Leg(leg(90.0, 0.0, 0.0, 0.0));
        let r = (0..10).map(|i| obs(i as f64, 42.0)).collect();
        let e = run(&tr, r, BiasMode::Given(0.0));
        assert!(matches!(
            e,
            Err(CoreError::Degenerate(Degeneracy::BearingsDoNotMove {
                n: 10,
                ..
            }))
        ));
    }

    #[test]
    fn target_never_moving() {
        let still = SampledTrack::new(vec![
            TrackSample {
                t: 0.0,
                x: 5.0,
                y: 5.0,
                z: 0.0,
            },
            TrackSample {
                t: 100.0,
                x: 5.0,
                y: 5.0,
                z: 0.0,
            },
        ])
        .unwrap();
        let r = (0..10).map(|i| obs(i as f64, 10.0 + i as f64)).collect();
        let e = run(&Track::Sampled(still), r, BiasMode::Given(0.0));
        let Err(CoreError::Degenerate(d @ Degeneracy::TargetNeverMoves { .. })) = e else {
            panic!("expected TargetNeverMoves, got {e:?}");
        };
        assert!(d.to_string().contains("drive the target past"));
    }

    #[test]
    fn bias_triplets_that_never_turn_one_way() {
        // Bearings zig-zag: every triplet's angle differences have opposite signs.
        let tr = Track::Leg(leg(90.0, 0.0, 0.0, 0.0));
        let r = (0..9)
            .map(|i| obs(i as f64 * 10.0, if i % 2 == 0 { 10.0 } else { 20.0 }))
            .collect();
        let data_opts = ClassicOptions {
            increment: 100,
            ..ClassicOptions::default()
        };
        let data = SensorData {
            sensor: "s",
            passes: vec![TargetPass {
                target: "t",
                track: &tr,
                reports: r,
            }],
        };
        let e = locate_classic(&data, &data_opts);
        assert!(matches!(
            e,
            Err(CoreError::Degenerate(Degeneracy::NoBiasTriplet { .. }))
        ));
    }

    #[test]
    fn bad_options() {
        let tr = Track::Leg(leg(90.0, 0.0, 0.0, 0.0));
        let r: Vec<Observation> = (0..5).map(|i| obs(i as f64, 10.0 * i as f64)).collect();
        for opts in [
            ClassicOptions {
                increment: 0,
                ..ClassicOptions::default()
            },
            ClassicOptions {
                passes: 1,
                ..ClassicOptions::default()
            },
            ClassicOptions {
                sound_speed: -1.0,
                ..ClassicOptions::default()
            },
        ] {
            let data = SensorData {
                sensor: "s",
                passes: vec![TargetPass {
                    target: "t",
                    track: &tr,
                    reports: r.clone().into(),
                }],
            };
            assert!(matches!(
                locate_classic(&data, &opts),
                Err(CoreError::InvalidOption(_))
            ));
        }
    }
}

#[test]
fn increments_follow_the_listing() {
    // NREP = 44 reports and M = 4: INC = 1 + 44 / 4 = 12 (the listing's own example is
    // NREP = 50 -> 13).
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let reps = exact_reports(&l, (2500.0, 500.0), 0.0, 200.0, 2.5);
    let n = reps.len();
    let tr = Track::Leg(l);
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "t",
            track: &tr,
            reports: reps.into(),
        }],
    };
    let s = locate_classic(&data, &ClassicOptions::default()).unwrap();
    assert_eq!(s.increments, vec![1 + n / 4]);
    // The listing's own example: NREP = 50 gives INC = 13 (a report every 2 s, kept to
    // the listing's 50).
    let mut every_2s = exact_reports(&l, (2500.0, 500.0), 0.0, 200.0, 2.0);
    assert!(every_2s.len() > 50);
    every_2s.truncate(50);
    let fifty = TargetPass {
        reports: every_2s.into(),
        ..data.passes[0].clone()
    };
    let s50 = locate_classic(
        &SensorData {
            sensor: "s",
            passes: vec![fifty],
        },
        &ClassicOptions::default(),
    )
    .unwrap();
    assert_eq!(s50.increments, vec![13]);
    assert_eq!(s.restarts, 0);
    assert!(s.n_triplets > 0);
    assert!(s.bias_spread.unwrap() < 1e-6);
}

#[test]
fn zero_angle_difference_raises_the_increment() {
    // Coarse bins: neighbouring reports share a bin, so a chain that starts in one bin
    // forces INC up (the listing's GO TO 401).
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let bin = std::f64::consts::TAU / 64.0;
    let reps: Vec<Observation> = exact_reports(&l, (2500.0, 1000.0), 0.0, 200.0, 1.0)
        .into_iter()
        .map(|o| o.with_bearing((o.bearing / bin).round() * bin))
        .collect();
    let n = reps.len();
    let tr = Track::Leg(l);
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "t",
            track: &tr,
            reports: reps.into(),
        }],
    };
    let opts = ClassicOptions {
        increment: 50,
        ..ClassicOptions::default()
    };
    let s = locate_classic(&data, &opts).unwrap();
    assert!(s.restarts > 0, "expected restarts");
    assert_eq!(s.increments[0], 1 + n / 50 + s.restarts);
}

/// The least-squares point of lines `a x + b y + c = 0` with weights `w` (eq. 30-31).
fn weighted_point(lines: &[(f64, f64, f64, f64)]) -> (f64, f64) {
    let (mut aa, mut bb, mut ab, mut ac, mut bc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(w, a, b, c) in lines {
        aa += w * a * a;
        bb += w * b * b;
        ab += w * a * b;
        ac += w * a * c;
        bc += w * b * c;
    }
    let d = aa * bb - ab * ab;
    ((bc * ab - ac * bb) / d, (ac * ab - bc * aa) / d)
}

#[test]
fn the_update_runs_at_the_end_of_every_chain_as_the_listing_does() {
    // Four reports, M = 4: INC = 1 + 4/4 = 2, chains (1, 3) and (2, 4). The bias is given,
    // there is no delay (c infinite) and the target is on the ground, so ENTER's lines are
    // the reported bearings (less the bias) through the target's positions, and only the
    // weights change. Per the listing (lines 00068-00077 before 470 CONTINUE), after the
    // first chain the position is the crossing of lines 1 and 3 (r = 10000 for both, JFLAG
    // = 0); the second chain then enters lines 2 and 4 with ENTER's range weights from that
    // position, 1000 exp(-(r/1000)^2) / r^2, r = distance to the track / |sin beta|.
    let l = leg(90.0, 0.0, 0.0, 0.0);
    let (sx, sy) = (600.0, 300.0);
    let bias = 0.05;
    let times = [2.0, 8.0, 14.0, 20.0];
    let wiggle = [0.6f64, -0.9, 0.4, -0.7];
    let reports: Vec<Observation> = times
        .iter()
        .zip(wiggle)
        .map(|(&t, w)| {
            let [px, py, _] = senloc_core::Trajectory::position(&l, t);
            Observation::new(t, bearing(sx, sy, px, py) + bias + w.to_radians())
        })
        .collect();
    let line = |k: usize| {
        let [px, py, _] = senloc_core::Trajectory::position(&l, reports[k].time);
        let al = reports[k].bearing - bias;
        let (a, b) = (al.cos(), -al.sin());
        (a, b, -(a * px + b * py), al)
    };
    let unit = 1.0 / 1e8;
    let first: Vec<(f64, f64, f64, f64)> = [0, 2]
        .iter()
        .map(|&k| {
            let (a, b, c, _) = line(k);
            (unit, a, b, c)
        })
        .collect();
    let p1 = weighted_point(&first);
    let mut all = first.clone();
    for k in [1, 3] {
        let (a, b, c, al) = line(k);
        // The track is y = 0 (east): the distance from p1 to it is |y|.
        let beta = std::f64::consts::PI + l.course - al;
        let r = (p1.1.abs() / beta.sin().abs()).min(5000.0);
        all.push((1000.0 * (-(r / 1000.0).powi(2)).exp() / (r * r), a, b, c));
    }
    let want_chain = weighted_point(&all);
    let equal: Vec<(f64, f64, f64, f64)> = (0..4)
        .map(|k| {
            let (a, b, c, _) = line(k);
            (unit, a, b, c)
        })
        .collect();
    let want_pass = weighted_point(&equal);
    // The two readings differ here by far more than the tolerance.
    assert!((want_chain.0 - want_pass.0).hypot(want_chain.1 - want_pass.1) > 1.0);

    let tr = Track::Leg(l);
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "t",
            track: &tr,
            reports: reports.into(),
        }],
    };
    let opts = ClassicOptions {
        bias: BiasMode::Given(bias),
        passes: 1,
        increment: 4,
        sound_speed: f64::INFINITY,
        ..ClassicOptions::default()
    };
    assert_eq!(opts.update, Update::PerChain, "per chain is the default");
    let s = locate_classic(&data, &opts).unwrap();
    assert_eq!(s.increments, vec![2]);
    assert_abs_diff_eq!(s.x, want_chain.0, epsilon = 1e-6);
    assert_abs_diff_eq!(s.y, want_chain.1, epsilon = 1e-6);
    // The other reading, kept as an option: one update after all the chains of the pass.
    let per_pass = ClassicOptions {
        update: Update::PerPass,
        ..opts
    };
    let s = locate_classic(&data, &per_pass).unwrap();
    assert_abs_diff_eq!(s.x, want_pass.0, epsilon = 1e-6);
    assert_abs_diff_eq!(s.y, want_pass.1, epsilon = 1e-6);
}

#[test]
fn with_the_bias_estimated_the_first_pass_already_places_the_sensor() {
    // Per chain, the first chain of the first pass only estimates the bias (ENTER returns
    // before the sums while IFLAG = 0); the second chain already enters its lines, so the
    // first pass ends with a position. Updating once per pass, the first pass has none.
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let tr = Track::Leg(l);
    let reps = exact_reports(&l, (2500.0, 500.0), 0.1, 120.0, 2.5);
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "t",
            track: &tr,
            reports: reps.into(),
        }],
    };
    let opts = ClassicOptions {
        sound_speed: C,
        ..ClassicOptions::default()
    };
    let chain = locate_classic(&data, &opts).unwrap();
    assert!(chain.pass_positions[0].0.is_finite());
    assert_eq!(chain.pass_positions.len(), 5);
    assert_eq!(chain.pass_positions[4], (chain.x, chain.y));
    let pass = locate_classic(
        &data,
        &ClassicOptions {
            update: Update::PerPass,
            ..opts
        },
    )
    .unwrap();
    assert!(pass.pass_positions[0].0.is_nan());
    // Noise-free, both end on the sensor.
    for s in [&chain, &pass] {
        assert!((s.x - 2500.0).hypot(s.y - 500.0) < 1.0, "{s:?}");
    }
}

#[test]
fn triplets_are_weighted_by_their_middle_report_and_the_earlier_reading_is_an_option() {
    // Noise-free, every triplet gives the same bias, so either weighting recovers it; with
    // perturbed bearings the triplets disagree and the two weightings give two means.
    let l = leg(90.0, 0.0, 0.0, 200.0);
    let tr = Track::Leg(l);
    let bias = 9f64.to_radians();
    let exact = exact_reports(&l, (2500.0, 1000.0), bias, 120.0, 2.5);
    let run = |reports: Vec<Observation>, triplet_weight| {
        let data = SensorData {
            sensor: "s",
            passes: vec![TargetPass {
                target: "t",
                track: &tr,
                reports: reports.into(),
            }],
        };
        let opts = ClassicOptions {
            sound_speed: C,
            triplet_weight,
            ..ClassicOptions::default()
        };
        locate_classic(&data, &opts).unwrap()
    };
    assert_eq!(
        ClassicOptions::default().triplet_weight,
        TripletWeight::Middle,
        "W2 is the default"
    );
    for w in [TripletWeight::Middle, TripletWeight::LastTwo] {
        let s = run(exact.clone(), w);
        assert!(
            wrap_pi(s.bias - bias).abs() < 0.5f64.to_radians(),
            "{w:?}: {s:?}"
        );
    }
    let (m, t) = (
        run(perturbed(exact.clone()), TripletWeight::Middle),
        run(perturbed(exact), TripletWeight::LastTwo),
    );
    assert_eq!(m.n_triplets, t.n_triplets);
    assert!((m.bias - t.bias).abs() > 1e-6, "{m:?} {t:?}");
}
