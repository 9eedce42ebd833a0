//! What the 1975 model takes as known, estimated or carried: a clock offset between the
//! reports and the track, the track's GPS error, the sensor's height and the elevation
//! noise model. Each by Monte Carlo against the Cramér–Rao bound of [`crlb_with`].
//!
//! The reports are made here, not by the library: the emission time by the test kit's
//! bisection on `|s - p(t - d) - w d| = c d` (no closed form of the library's), the bearing
//! toward the wind-carried wavefront centre, so the locator's model is checked as well as
//! its statistics. Seeded; tolerances from the Monte Carlo error of the trials themselves.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use senloc_core::bound::{BoundModel, crlb_with};
use senloc_core::ml::{Medium, MlOptions, NoiseModel, locate_ml};
use senloc_core::warning::Warning;
use senloc_core::{Observation, SampledTrack, SensorData, TargetPass, Track, TrackSample};
use senloc_testkit::{leg, mean_se, share};

const C: f64 = 340.0;

/// The truth of one sensor and how its reports are made.
#[derive(Debug, Clone, Copy)]
struct Truth {
    x: f64,
    y: f64,
    /// Height above the ground plane the track's z is measured from (m).
    z: f64,
    bias: f64,
    /// The reports' clock minus the track's (s).
    clock: f64,
    wind: [f64; 2],
    sigma: f64,
    /// Noise grows as 1 / cos(elevation) (capped at 80 degrees), else constant.
    elevation_noise: bool,
}

/// Emission time by bisection (the test kit's, not the library's closed form).
fn emission(track: &Track, s: [f64; 3], t: f64, w: [f64; 2]) -> (f64, [f64; 3]) {
    senloc_testkit::emission(track, s, t, C, w)
}

/// Reports every `dt` s of track time in [t0, t1]: stamped on the sensor's clock, the
/// bearing (compass, radians) toward the wavefront's centre, rotated by the bias, with
/// Gaussian noise.
fn reports(
    track: &Track,
    tr: &Truth,
    t0: f64,
    t1: f64,
    dt: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Observation> {
    let n = ((t1 - t0) / dt).round() as usize;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            let (_, a) = emission(track, [tr.x, tr.y, tr.z], t, tr.wind);
            let (dx, dy, dz) = (a[0] - tr.x, a[1] - tr.y, a[2] - tr.z);
            let theta = dx.atan2(dy);
            let scale = if tr.elevation_noise {
                let cos = dx.hypot(dy) / (dx.hypot(dy).hypot(dz));
                1.0 / cos.max(10f64.to_radians().sin())
            } else {
                1.0
            };
            let e: f64 = StandardNormal.sample(rng);
            Observation::new(t + tr.clock, theta + tr.bias + tr.sigma * scale * e)
        })
        .collect()
}

/// Two legs at right angles and at different speeds: the clock offset moves the source
/// along each leg by its own speed, so only together do they tell it from the position.
fn crossing_legs() -> [Track; 2] {
    [
        leg(90.0, 30.0, [0.0, 0.0], 0.0),
        leg(0.0, 15.0, [-300.0, 0.0], 0.0),
    ]
}

/// `e' C^-1 e` by Gaussian elimination with partial pivoting (the test's own, not the
/// library's linear algebra).
fn mahalanobis2(e: &[f64], c: &[Vec<f64>]) -> f64 {
    let n = e.len();
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut r = c[i].clone();
            r.push(e[i]);
            r
        })
        .collect();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap();
        a.swap(k, p);
        let pivot = a[k].clone();
        for row in a.iter_mut().skip(k + 1) {
            let f = row[k] / pivot[k];
            for (v, q) in row.iter_mut().zip(&pivot).skip(k) {
                *v -= f * q;
            }
        }
    }
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k][j] * x[j]).sum();
        x[k] = (a[k][n] - s) / a[k][k];
    }
    e.iter().zip(&x).map(|(a, b)| a * b).sum()
}

/// The full covariance of (x, y, bias, clock) against the trials' errors: symmetric, its
/// diagonal the reported standard deviations, `e' C^-1 e` distributed as chi-square with
/// 4 degrees of freedom (mean 4, 95% under 9.488) — which only holds if the cross terms
/// are right too — and each correlation the sample's within its Monte Carlo error.
fn full_covariance_is_calibrated(full: &[([f64; 4], Vec<Vec<f64>>)]) {
    let n = full.len() as f64;
    for (_, c) in full {
        assert_eq!(c.len(), 4);
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(c[i][j], c[j][i], "not symmetric: {c:?}");
            }
        }
    }
    let m2: Vec<f64> = full.iter().map(|(e, c)| mahalanobis2(e, c)).collect();
    let (m, se) = mean_se(&m2);
    let (cover, sec) = share(m2.iter().filter(|&&d| d < 9.488).count(), m2.len());
    let mut sample = [[0.0; 4]; 4];
    let mut reported = [[0.0; 4]; 4];
    for (e, c) in full {
        for i in 0..4 {
            for j in 0..4 {
                sample[i][j] += e[i] * e[j] / n;
                reported[i][j] += c[i][j] / n;
            }
        }
    }
    let corr = |c: &[[f64; 4]; 4], i: usize, j: usize| c[i][j] / (c[i][i] * c[j][j]).sqrt();
    eprintln!(
        "full covariance: mean e'C^-1 e {m:.3} +- {se:.3} (4), inside 95% {cover:.3} +- {sec:.3}"
    );
    assert!(
        (m - 4.0).abs() < 3.0 * se + 0.2,
        "e'C^-1 e mean {m} +- {se}"
    );
    assert!(
        (0.93..=0.97).contains(&cover),
        "full-covariance coverage {cover}"
    );
    for i in 0..4 {
        for j in i + 1..4 {
            let (r, s) = (corr(&reported, i, j), corr(&sample, i, j));
            eprintln!("  corr({i},{j}): reported {r:.3}, sample {s:.3}");
            // The sample correlation's standard error is about (1 - r^2) / sqrt(n).
            let tol = 4.0 * (1.0 - r * r) / n.sqrt() + 0.02;
            assert!((r - s).abs() < tol, "corr({i},{j}) reported {r} sample {s}");
        }
    }
}

#[test]
fn a_clock_offset_is_recovered_at_its_bound() {
    const TRIALS: u64 = 600;
    let legs = crossing_legs();
    let tr = Truth {
        x: 400.0,
        y: 600.0,
        z: 0.0,
        bias: 3f64.to_radians(),
        clock: 0.8,
        wind: [0.0, 0.0],
        sigma: 0.5f64.to_radians(),
        elevation_noise: false,
    };
    let opts = MlOptions {
        sound_speed: C,
        estimate_clock: true,
        diagnostics: false,
        ..MlOptions::default()
    };
    let make = |rng: &mut ChaCha8Rng| -> Vec<Vec<Observation>> {
        vec![
            reports(&legs[0], &tr, -60.0, 60.0, 1.0, rng),
            reports(&legs[1], &tr, -60.0, 60.0, 1.0, rng),
        ]
    };
    let data_of = |reps: &[Vec<Observation>]| SensorData {
        sensor: "s",
        passes: vec![
            TargetPass {
                target: "A",
                track: &legs[0],
                reports: reps[0].clone().into(),
            },
            TargetPass {
                target: "B",
                track: &legs[1],
                reports: reps[1].clone().into(),
            },
        ],
    };
    // The bound at the truth, on the reports' times (the noise does not move them).
    let reps0 = make(&mut ChaCha8Rng::seed_from_u64(0));
    let model = BoundModel {
        clock_unknown: true,
        clock_offset: tr.clock,
        ..BoundModel::still(C, false)
    };
    let bound = crlb_with(&data_of(&reps0), tr.x, tr.y, tr.sigma, &model).unwrap();
    let sd_clock = bound.sd_clock.unwrap();
    let full: Vec<([f64; 4], Vec<Vec<f64>>)> = (0..TRIALS)
        .into_par_iter()
        .map(|k| {
            let reps = make(&mut ChaCha8Rng::seed_from_u64(1000 + k));
            let sol = locate_ml(&data_of(&reps), &opts).unwrap();
            let e = [
                sol.x - tr.x,
                sol.y - tr.y,
                senloc_core::angle::wrap_pi(sol.bias - tr.bias),
                sol.clock_offset.unwrap() - tr.clock,
            ];
            (e, sol.covariance())
        })
        .collect();
    let out: Vec<(f64, f64, f64, bool)> = full
        .iter()
        .map(|(e, c)| {
            let sd = c[3][3].sqrt();
            (
                e[3],
                e[0].powi(2) + e[1].powi(2),
                sd,
                (e[3] / sd).abs() < 1.96,
            )
        })
        .collect();
    full_covariance_is_calibrated(&full);
    let dcs: Vec<f64> = out.iter().map(|o| o.0).collect();
    let z2: Vec<f64> = out.iter().map(|o| (o.0 / sd_clock).powi(2)).collect();
    let pos: Vec<f64> = out.iter().map(|o| o.1 / bound.rmse.powi(2)).collect();
    let (m, se) = mean_se(&dcs);
    let (r2, se2) = mean_se(&z2);
    let (p2, sep) = mean_se(&pos);
    let (cover, sec) = share(out.iter().filter(|o| o.3).count(), out.len());
    let sd_reported = out.iter().map(|o| o.2).sum::<f64>() / out.len() as f64;
    eprintln!(
        "clock: bound {sd_clock:.4} s, mean error {m:.4} +- {se:.4} s, RMSE/bound {:.3} \
         (+- {:.3}), reported sd {sd_reported:.4} s, 95% interval covers {cover:.3} +- \
         {sec:.3}; position RMSE/bound {:.3}",
        r2.sqrt(),
        se2 / (2.0 * r2.sqrt()),
        p2.sqrt()
    );
    let _ = sep;
    // Unbiased: the mean error within 3 standard errors, and at the bound within 10%.
    assert!(m.abs() < 3.0 * se, "clock bias {m} +- {se}");
    assert!(
        (0.9..1.1).contains(&r2.sqrt()),
        "clock RMSE/bound {}",
        r2.sqrt()
    );
    assert!(
        (0.9..1.1).contains(&p2.sqrt()),
        "position RMSE/bound {}",
        p2.sqrt()
    );
    // The reported sd is the bound, and its interval holds the truth 95% of the time.
    assert!(
        (sd_reported / sd_clock - 1.0).abs() < 0.05,
        "{sd_reported} vs {sd_clock}"
    );
    assert!((0.93..=0.97).contains(&cover), "coverage {cover}");
}

#[test]
fn a_clock_offset_on_one_straight_leg_is_called_confounded() {
    // One straight leg at constant speed: a clock offset slides the source along the
    // track, which the position can nearly mimic.
    let track = leg(90.0, 30.0, [0.0, 0.0], 0.0);
    let tr = Truth {
        x: 400.0,
        y: 600.0,
        z: 0.0,
        bias: 0.0,
        clock: 0.5,
        wind: [0.0, 0.0],
        sigma: 0.5f64.to_radians(),
        elevation_noise: false,
    };
    let reps = reports(
        &track,
        &tr,
        -60.0,
        60.0,
        1.0,
        &mut ChaCha8Rng::seed_from_u64(7),
    );
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "A",
            track: &track,
            reports: reps.into(),
        }],
    };
    let opts = MlOptions {
        sound_speed: C,
        estimate_clock: true,
        ..MlOptions::default()
    };
    // Exactly one straight leg: not identifiable at all; solved with the offset given.
    let sol = locate_ml(&data, &opts).unwrap();
    assert!(sol.clock_offset.is_none());
    let w = sol
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::ClockNotIdentifiable { .. }))
        .unwrap_or_else(|| panic!("no clock warning: {:?}", sol.warnings));
    assert!(w.to_string().contains("cannot be told"), "{w}");
    // A real track is never exactly straight at one speed: a truck gaining 2 m/s over
    // the pass. The offset is then estimated, but barely told from the position.
    let samples: Vec<TrackSample> = (-70..=70)
        .map(|k| {
            let t = f64::from(k);
            TrackSample {
                t,
                x: 30.0 * t + 0.008 * t * t,
                y: 0.0,
                z: 0.0,
            }
        })
        .collect();
    let truck = Track::Sampled(SampledTrack::new(samples).unwrap());
    let reps = reports(
        &truck,
        &tr,
        -60.0,
        60.0,
        1.0,
        &mut ChaCha8Rng::seed_from_u64(7),
    );
    let data = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "A",
            track: &truck,
            reports: reps.into(),
        }],
    };
    let sol = locate_ml(&data, &opts).unwrap();
    let w = sol
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::ClockConfounded { .. }))
        .unwrap_or_else(|| panic!("no clock warning: {:?}", sol.warnings));
    assert!(w.to_string().contains("barely told"), "{w}");
    assert!(sol.sd_clock.unwrap() > 0.5, "{:?}", sol.sd_clock);
    // The same sensor with both legs is not warned about.
    let legs = crossing_legs();
    let reps: Vec<_> = legs
        .iter()
        .map(|l| reports(l, &tr, -60.0, 60.0, 1.0, &mut ChaCha8Rng::seed_from_u64(8)))
        .collect();
    let data = SensorData {
        sensor: "s",
        passes: vec![
            TargetPass {
                target: "A",
                track: &legs[0],
                reports: reps[0].clone().into(),
            },
            TargetPass {
                target: "B",
                track: &legs[1],
                reports: reps[1].clone().into(),
            },
        ],
    };
    let sol = locate_ml(&data, &opts).unwrap();
    assert!(
        !sol.warnings
            .iter()
            .any(|w| matches!(w, Warning::ClockConfounded { .. })),
        "{:?}",
        sol.warnings
    );
    assert!((sol.clock_offset.unwrap() - tr.clock).abs() < 4.0 * sol.sd_clock.unwrap());
}

/// One sensor's coverage trials with the track shifted by a GPS error common to the pass.
fn track_error_coverage(range: f64, track_sigma: Option<f64>, trials: u64) -> (f64, f64) {
    let truth_track = leg(90.0, 50.0, [0.0, 0.0], 200.0);
    let tr = Truth {
        x: 0.0,
        y: range,
        z: 0.0,
        bias: 2f64.to_radians(),
        clock: 0.0,
        wind: [0.0, 0.0],
        sigma: 0.2f64.to_radians(),
        elevation_noise: false,
    };
    let opts = MlOptions {
        sound_speed: C,
        track_sigma,
        diagnostics: false,
        ..MlOptions::default()
    };
    let hits = (0..trials)
        .into_par_iter()
        .filter(|&k| {
            let mut rng = ChaCha8Rng::seed_from_u64(50_000 + k);
            let reps = reports(&truth_track, &tr, -60.0, 60.0, 0.5, &mut rng);
            // The GPS logged the track 3 m off, the same through the pass.
            let ex: f64 = StandardNormal.sample(&mut rng);
            let ey: f64 = StandardNormal.sample(&mut rng);
            let logged = leg(90.0, 50.0, [3.0 * ex, 3.0 * ey], 200.0);
            let data = SensorData {
                sensor: "s",
                passes: vec![TargetPass {
                    target: "A",
                    track: &logged,
                    reports: reps.into(),
                }],
            };
            let sol = locate_ml(&data, &opts).unwrap();
            let d = [sol.x - tr.x, sol.y - tr.y];
            let c = [
                [sol.cov[0][0], sol.cov[0][1]],
                [sol.cov[1][0], sol.cov[1][1]],
            ];
            let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
            let q =
                (c[1][1] * d[0] * d[0] - 2.0 * c[0][1] * d[0] * d[1] + c[0][0] * d[1] * d[1]) / det;
            q <= sol.ellipse_k2()
        })
        .count();
    share(hits, trials as usize)
}

#[test]
fn the_track_error_is_carried_into_the_ellipse() {
    // The measurement: a 3 m GPS offset per axis on the track, sensors 100, 500
    // and 1000 m from it. Without the track's error the ellipse knows only the bearing
    // noise and misses; with it, it holds the truth 95% of the time.
    const TRIALS: u64 = 1500;
    for range in [100.0, 500.0, 1000.0] {
        let (without, _) = track_error_coverage(range, None, 300);
        let (with, se) = track_error_coverage(range, Some(3.0), TRIALS);
        eprintln!(
            "{range} m: coverage without the track error {without:.3}, with {with:.3} +- {se:.3}"
        );
        assert!((0.93..=0.97).contains(&with), "{range} m: coverage {with}");
        assert!(
            without < 0.85,
            "{range} m: the bearing noise alone covers {without}"
        );
    }
}

#[test]
fn a_sensor_above_the_ground_is_located_where_it_is() {
    // A sensor on a 40 m mast under a low pass (60 m up): the delay is the slant range from
    // the mast's top. Told its height, ml is at the bound; told nothing, it is off by
    // more than its own ellipse.
    const TRIALS: u64 = 400;
    let track = leg(90.0, 60.0, [0.0, 0.0], 60.0);
    let tr = Truth {
        x: 100.0,
        y: 150.0,
        z: 40.0,
        bias: -4f64.to_radians(),
        clock: 0.0,
        wind: [0.0, 0.0],
        sigma: 0.3f64.to_radians(),
        elevation_noise: false,
    };
    let run = |height: f64, k: u64| {
        let reps = reports(
            &track,
            &tr,
            -40.0,
            40.0,
            0.5,
            &mut ChaCha8Rng::seed_from_u64(k),
        );
        let data = SensorData {
            sensor: "s",
            passes: vec![TargetPass {
                target: "A",
                track: &track,
                reports: reps.into(),
            }],
        };
        let opts = MlOptions {
            sound_speed: C,
            sensor_height: height,
            diagnostics: false,
            ..MlOptions::default()
        };
        locate_ml(&data, &opts).unwrap()
    };
    let reps0 = reports(
        &track,
        &tr,
        -40.0,
        40.0,
        0.5,
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    let data0 = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "A",
            track: &track,
            reports: reps0.into(),
        }],
    };
    let model = BoundModel {
        medium: Medium {
            sensor_z: tr.z,
            ..Medium::still(C)
        },
        ..BoundModel::still(C, false)
    };
    let bound = crlb_with(&data0, tr.x, tr.y, tr.sigma, &model).unwrap();
    // Each trial solved both ways on the same reports.
    let out: Vec<([f64; 2], [f64; 2])> = (0..TRIALS)
        .into_par_iter()
        .map(|k| {
            let told = run(tr.z, 100 + k);
            let ignored = run(0.0, 100 + k);
            (
                [told.x - tr.x, told.y - tr.y],
                [ignored.x - tr.x, ignored.y - tr.y],
            )
        })
        .collect();
    let z: Vec<f64> = out
        .iter()
        .map(|o| (o.0[0].powi(2) + o.0[1].powi(2)) / bound.rmse.powi(2))
        .collect();
    let (m, se) = mean_se(&z);
    // The mean error of each way, per axis, with its standard error.
    let mean_of =
        |f: fn(&([f64; 2], [f64; 2])) -> f64| mean_se(&out.iter().map(f).collect::<Vec<_>>());
    let told = [mean_of(|o| o.0[0]), mean_of(|o| o.0[1])];
    let ignored = [mean_of(|o| o.1[0]), mean_of(|o| o.1[1])];
    let shift = ignored[0].0.hypot(ignored[1].0);
    eprintln!(
        "mast: bound {:.3} m, RMSE/bound {:.3} +- {:.3}; mean error told the height ({:.3}, \
         {:.3}) m, ignoring it ({:.3}, {:.3}) m",
        bound.rmse,
        m.sqrt(),
        se / (2.0 * m.sqrt()),
        told[0].0,
        told[1].0,
        ignored[0].0,
        ignored[1].0
    );
    assert!((0.9..1.1).contains(&m.sqrt()), "RMSE/bound {}", m.sqrt());
    // Told the height: no systematic error (each axis within 3.5 standard errors).
    for (mean, se) in told {
        assert!(
            mean.abs() < 3.5 * se,
            "a systematic error of {mean} +- {se} m"
        );
    }
    // Ignoring it: a systematic error of more than twice the bound, far beyond the noise.
    assert!(
        shift > 2.0 * bound.rmse,
        "ignoring a 40 m mast moves it only {shift} m"
    );
    assert!(shift > 10.0 * ignored[0].1.hypot(ignored[1].1));
}

#[test]
fn the_elevation_noise_model_reaches_its_bound() {
    // An azimuth-only sensor under an overflight: the bearings from high above are
    // noisier. Weighing them by 1 / cos(elevation) is at the bound for that noise; the
    // constant model, which weighs them alike, is worse.
    const TRIALS: u64 = 600;
    let track = leg(90.0, 40.0, [0.0, 0.0], 300.0);
    let tr = Truth {
        x: 200.0,
        y: 80.0,
        z: 0.0,
        bias: 1f64.to_radians(),
        clock: 0.0,
        wind: [0.0, 0.0],
        sigma: 0.3f64.to_radians(),
        elevation_noise: true,
    };
    let reps0 = reports(
        &track,
        &tr,
        -50.0,
        50.0,
        0.5,
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    let data0 = SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "A",
            track: &track,
            reports: reps0.into(),
        }],
    };
    let model = BoundModel {
        noise: NoiseModel::Elevation,
        ..BoundModel::still(C, false)
    };
    let bound = crlb_with(&data0, tr.x, tr.y, tr.sigma, &model).unwrap();
    let out: Vec<(f64, f64)> = (0..TRIALS)
        .into_par_iter()
        .map(|k| {
            let reps = reports(
                &track,
                &tr,
                -50.0,
                50.0,
                0.5,
                &mut ChaCha8Rng::seed_from_u64(200 + k),
            );
            let data = SensorData {
                sensor: "s",
                passes: vec![TargetPass {
                    target: "A",
                    track: &track,
                    reports: reps.into(),
                }],
            };
            let e2 = |noise| {
                let opts = MlOptions {
                    sound_speed: C,
                    noise,
                    diagnostics: false,
                    ..MlOptions::default()
                };
                let s = locate_ml(&data, &opts).unwrap();
                ((s.x - tr.x).powi(2) + (s.y - tr.y).powi(2)) / bound.rmse.powi(2)
            };
            (e2(NoiseModel::Elevation), e2(NoiseModel::Constant))
        })
        .collect();
    let (me, see) = mean_se(&out.iter().map(|o| o.0).collect::<Vec<_>>());
    let (mc, _) = mean_se(&out.iter().map(|o| o.1).collect::<Vec<_>>());
    eprintln!(
        "elevation: bound {:.3} m; RMSE/bound with the model {:.3} +- {:.3}, constant {:.3}",
        bound.rmse,
        me.sqrt(),
        see / (2.0 * me.sqrt()),
        mc.sqrt()
    );
    assert!((0.9..1.1).contains(&me.sqrt()), "RMSE/bound {}", me.sqrt());
    assert!(mc > me, "the constant model {mc} is not worse than {me}");
}

/// A field of sensors under two crossing legs, each sensor with the reports of both.
struct Field {
    legs: Vec<Track>,
    truths: Vec<Truth>,
}

fn windy_field(n_sensors: usize, wind: [f64; 2]) -> Field {
    let spots = [
        (500.0, 400.0),
        (-450.0, 550.0),
        (600.0, -500.0),
        (-550.0, -450.0),
        (150.0, 700.0),
        (-700.0, 100.0),
    ];
    Field {
        legs: vec![
            leg(90.0, 30.0, [0.0, 0.0], 100.0),
            leg(0.0, 25.0, [0.0, 0.0], 100.0),
        ],
        truths: spots[..n_sensors]
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| Truth {
                x,
                y,
                z: 0.0,
                bias: (2.0 + i as f64).to_radians(),
                clock: 0.0,
                wind,
                sigma: 0.25f64.to_radians(),
                elevation_noise: false,
            })
            .collect(),
    }
}

/// One trial's data set: every sensor's reports on both legs, as the loader gives them.
fn field_data(f: &Field, seed: u64) -> senloc_io::Loaded {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sensors = f
        .truths
        .iter()
        .enumerate()
        .map(|(i, tr)| senloc_io::SensorReports {
            id: format!("s{i}"),
            passes: f
                .legs
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    let reports = reports(l, tr, -50.0, 50.0, 0.5, &mut rng);
                    senloc_io::SensorPass {
                        track_index: k,
                        lines: vec![0; reports.len()],
                        reports,
                    }
                })
                .collect(),
            skipped: Vec::new(),
        })
        .collect();
    senloc_io::Loaded {
        dataset: senloc_io::Dataset {
            tracks: vec![
                ("A".into(), f.legs[0].clone()),
                ("B".into(), f.legs[1].clone()),
            ],
            sensors,
        },
        frame: None,
        epoch: None,
        epoch_source: None,
        origin_source: None,
        geodetic: false,
        origin_given: false,
        notes: Vec::new(),
        bad_rows: Vec::new(),
    }
}

fn wind_settings() -> senloc_app::LocateSettings {
    senloc_app::LocateSettings {
        method: senloc_app::Method::Ml,
        classic: senloc_core::classic::ClassicOptions::default(),
        ml: MlOptions {
            sound_speed: C,
            estimate_wind: true,
            diagnostics: false,
            ..MlOptions::default()
        },
        temperature_c: None,
    }
}

#[test]
fn the_fields_wind_is_recovered_at_its_bound() {
    const TRIALS: u64 = 200;
    let wind = [5.0, -3.0];
    let f = windy_field(6, wind);
    // The field's bound at the truth: the sensors' Schur complements summed.
    let l0 = field_data(&f, 0);
    let model = BoundModel {
        medium: Medium {
            wind,
            ..Medium::still(C)
        },
        ..BoundModel::still(C, false)
    };
    let infos: Vec<_> = (0..f.truths.len())
        .map(|i| {
            let tr = &f.truths[i];
            senloc_core::bound::information(
                &l0.dataset.sensor_data(i),
                tr.x,
                tr.y,
                tr.sigma,
                &model,
            )
            .unwrap()
        })
        .collect();
    let fb = senloc_core::bound::field_bound(&infos).unwrap();
    let bound_sd = [fb.wind_cov[0][0].sqrt(), fb.wind_cov[1][1].sqrt()];
    let out: Vec<([f64; 2], [f64; 2], f64)> = (0..TRIALS)
        .into_par_iter()
        .map(|k| {
            let l = field_data(&f, 10_000 + k);
            let done = senloc_app::locate(&l, &wind_settings(), false);
            let w = done.wind.unwrap();
            assert!(w.estimated, "{:?}", w.note);
            // Each sensor's position error over its field bound (the wind's part in it).
            let z: f64 = done
                .ok
                .iter()
                .zip(&f.truths)
                .zip(&fb.sensors)
                .map(|((r, tr), b)| {
                    ((r.x - tr.x).powi(2) + (r.y - tr.y).powi(2)) / b.unwrap().rmse.powi(2)
                })
                .sum::<f64>()
                / f.truths.len() as f64;
            (
                [w.east_m_s - wind[0], w.north_m_s - wind[1]],
                [w.sd_east_m_s.unwrap(), w.sd_north_m_s.unwrap()],
                z,
            )
        })
        .collect();
    for (axis, bound_sd) in bound_sd.iter().enumerate() {
        let e: Vec<f64> = out.iter().map(|o| o.0[axis]).collect();
        let (m, se) = mean_se(&e);
        let (r2, se2) = mean_se(&e.iter().map(|v| (v / bound_sd).powi(2)).collect::<Vec<_>>());
        let reported = out.iter().map(|o| o.1[axis]).sum::<f64>() / out.len() as f64;
        eprintln!(
            "wind axis {axis}: bound {:.3} m/s, mean error {m:.4} +- {se:.4}, RMSE/bound {:.3} \
             +- {:.3}, reported sd {reported:.3}",
            bound_sd,
            r2.sqrt(),
            se2 / (2.0 * r2.sqrt())
        );
        assert!(m.abs() < 3.5 * se, "wind bias {m} +- {se}");
        assert!(
            (0.85..1.15).contains(&r2.sqrt()),
            "wind RMSE/bound {}",
            r2.sqrt()
        );
        assert!((reported / bound_sd - 1.0).abs() < 0.1, "{reported}");
    }
    let (zp, _) = mean_se(&out.iter().map(|o| o.2).collect::<Vec<_>>());
    eprintln!("positions: RMSE/field bound {:.3}", zp.sqrt());
    assert!(
        (0.9..1.1).contains(&zp.sqrt()),
        "position RMSE/bound {}",
        zp.sqrt()
    );
}

#[test]
fn one_sensor_does_not_fix_the_wind_and_is_located_anyway() {
    let f = windy_field(1, [4.0, 0.0]);
    let l = field_data(&f, 3);
    let done = senloc_app::locate(&l, &wind_settings(), false);
    let w = done.wind.unwrap();
    assert!(!w.estimated);
    assert_eq!((w.east_m_s, w.north_m_s), (0.0, 0.0));
    assert!(
        w.note.as_deref().unwrap().contains("do not fix the wind"),
        "{:?}",
        w.note
    );
    assert_eq!(done.ok.len(), 1, "{:?}", done.failed);
}
