//! Reference suite for the modern locator: exact recovery, the resection, invariances,
//! every warning, the bound's closed forms.

use approx::assert_abs_diff_eq;
use senloc_core::angle::wrap_pi;
use senloc_core::bound::crlb;
use senloc_core::classic::BiasMode;
use senloc_core::ml::{Loss, MlOptions, Warning, locate_ml};
use senloc_core::propagation::emission_time;
use senloc_core::{Leg, Observation, SampledTrack, Track, TrackSample, Trajectory};

const C: f64 = 340.504;

fn leg(course_deg: f64, x: f64, y: f64, z: f64, speed: f64) -> Track {
    senloc_testkit::leg(course_deg, speed, [x, y], z)
}

/// Exact reports at the given reception times (delay included; made by the test kit's
/// bisection, not the library's closed form).
fn exact(track: &Track, s: (f64, f64), bias: f64, times: &[f64], c: f64) -> Vec<Observation> {
    senloc_testkit::exact_reports(track, [s.0, s.1], bias, times, c)
}

use senloc_testkit::{one_pass as data, times};

#[test]
fn noise_free_recovery_on_legs_and_samples() {
    let l = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let samples: Vec<TrackSample> = times(-20.0, 130.0, 1.0)
        .iter()
        .map(|&t| {
            let p = l.position(t);
            TrackSample {
                t,
                x: p[0],
                y: p[1],
                z: p[2],
            }
        })
        .collect();
    let sampled = Track::Sampled(SampledTrack::new(samples).unwrap());
    for tr in [&l, &sampled] {
        for &(off, b) in &[(100.0, 0.0), (500.0, -25.0f64), (1000.0, 170.0)] {
            let s = (2500.0, off);
            let reps = exact(tr, s, b.to_radians(), &times(0.0, 110.0, 1.0), C);
            for bias in [BiasMode::Estimate, BiasMode::Given(b.to_radians())] {
                let opts = MlOptions {
                    bias,
                    sound_speed: C,
                    ..MlOptions::default()
                };
                let sol = locate_ml(&data(tr, reps.clone()), &opts).unwrap();
                assert!(sol.converged);
                assert_abs_diff_eq!(sol.x, s.0, epsilon = 1e-4);
                assert_abs_diff_eq!(sol.y, s.1, epsilon = 1e-4);
                assert_abs_diff_eq!(wrap_pi(sol.bias - b.to_radians()), 0.0, epsilon = 1e-8);
                assert!(sol.warnings.is_empty(), "{:?}", sol.warnings);
            }
        }
    }
}

#[test]
fn three_noise_free_reports_give_the_exact_resection() {
    // Three reports, bias unknown: three equations, three unknowns, an exact solution.
    let tr = leg(30.0, -1000.0, -800.0, 0.0, 15.0);
    let s = (300.0, 250.0);
    let reps = exact(&tr, s, 0.4, &[10.0, 70.0, 140.0], C);
    let sol = locate_ml(
        &data(&tr, reps),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    assert_abs_diff_eq!(sol.x, s.0, epsilon = 1e-6);
    assert_abs_diff_eq!(sol.y, s.1, epsilon = 1e-6);
    assert_abs_diff_eq!(sol.bias, 0.4, epsilon = 1e-9);
    assert_eq!(sol.dof, 0);
}

#[test]
fn no_delay_for_radio() {
    let tr = leg(0.0, 0.0, -3000.0, 0.0, 120.0);
    let s = (700.0, 100.0);
    let reps = exact(&tr, s, 0.0, &times(0.0, 50.0, 2.0), f64::INFINITY);
    let opts = MlOptions {
        sound_speed: f64::INFINITY,
        ..MlOptions::default()
    };
    let sol = locate_ml(&data(&tr, reps.clone()), &opts).unwrap();
    assert_abs_diff_eq!(sol.x, s.0, epsilon = 1e-5);
    // The same reports read as sound are wrong by tens of metres: the delay matters.
    let wrong = locate_ml(
        &data(&tr, reps),
        &MlOptions {
            sound_speed: C,
            ..opts
        },
    )
    .unwrap();
    assert!((wrong.x - s.0).hypot(wrong.y - s.1) > 10.0);
}

fn noisy(reps: &[Observation], sd_deg: f64) -> Vec<Observation> {
    // A fixed, deterministic pseudo-noise (no randomness in core tests).
    reps.iter()
        .enumerate()
        .map(|(i, o)| {
            o.with_bearing(o.bearing + sd_deg.to_radians() * (1.7 * (i as f64) + 0.3).sin() * 1.4)
        })
        .collect()
}

#[test]
fn translation_and_rotation_invariance() {
    let l = Leg {
        course: 1.2,
        speed: 50.0,
        x_ref: 0.0,
        y_ref: 0.0,
        t_ref: 0.0,
        z: 200.0,
    };
    let tr = Track::Leg(l);
    let reps = noisy(
        &exact(&tr, (2500.0, 700.0), 0.1, &times(0.0, 100.0, 1.0), C),
        1.0,
    );
    let base = locate_ml(
        &data(&tr, reps.clone()),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    let moved = tr.translated(10.0, -7.0);
    let m = locate_ml(
        &data(&moved, reps.clone()),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    assert_abs_diff_eq!(m.x - base.x, 10.0, epsilon = 1e-3);
    assert_abs_diff_eq!(m.y - base.y, -7.0, epsilon = 1e-3);
    let phi: f64 = 0.9;
    let rot = |x: f64, y: f64| {
        (
            x * phi.cos() + y * phi.sin(),
            -x * phi.sin() + y * phi.cos(),
        )
    };
    let (xr, yr) = rot(l.x_ref, l.y_ref);
    let lr = Track::Leg(Leg {
        course: l.course + phi,
        x_ref: xr,
        y_ref: yr,
        ..l
    });
    let rr: Vec<Observation> = reps
        .iter()
        .map(|o| o.with_bearing(o.bearing + phi))
        .collect();
    let r = locate_ml(
        &data(&lr, rr),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    let (ex, ey) = rot(base.x, base.y);
    assert_abs_diff_eq!(r.x, ex, epsilon = 1e-3);
    assert_abs_diff_eq!(r.y, ey, epsilon = 1e-3);
    // Each answer stands within a hundredth of its standard deviation of the same minimum
    // (the solver's convergence), so the two within two hundredths of each other.
    let sd_bias = base.cov[2][2].sqrt();
    assert!(sd_bias > 1e-4, "{sd_bias}");
    assert_abs_diff_eq!(wrap_pi(r.bias - base.bias), 0.0, epsilon = 0.02 * sd_bias);
    assert_abs_diff_eq!(r.sigma, base.sigma, epsilon = 1e-9);
}

#[test]
fn crlb_closed_form_broadside() {
    // No delay, bias known, two reports from points at (-d, 0) and (d, 0) seen from the
    // origin... use a sensor at (0, r) and targets at (+-a, 0): each gradient is
    // (-n, e)/rho^2 with (e, n) = (+-a, -r); F = sum h h^T / sigma^2.
    let tr = leg(90.0, -100.0, 0.0, 0.0, 10.0);
    let (a, r, sig) = (100.0, 100.0, 0.01);
    let reps = vec![Observation::new(0.0, 0.0), Observation::new(20.0, 0.0)];
    let b = crlb(&data(&tr, reps), 0.0, r, sig, f64::INFINITY, true).unwrap();
    let rho2 = a * a + r * r;
    // h = (r, +-a) / rho2  ->  F = diag(2 r^2, 2 a^2) / (rho2^2 sigma^2).
    let fxx = 2.0 * r * r / (rho2 * rho2 * sig * sig);
    let fyy = 2.0 * a * a / (rho2 * rho2 * sig * sig);
    assert_abs_diff_eq!(b.cov_xy[0][0], 1.0 / fxx, epsilon = 1e-9);
    assert_abs_diff_eq!(b.cov_xy[1][1], 1.0 / fyy, epsilon = 1e-9);
    assert_abs_diff_eq!(b.rmse, (1.0 / fxx + 1.0 / fyy).sqrt(), epsilon = 1e-9);
    assert!(b.sd_bias.is_none());
}

#[test]
fn unknown_bias_costs_more_and_bound_matches_fit_covariance() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let s = (2500.0, 500.0);
    let t = times(0.0, 110.0, 1.0);
    let reps = exact(&tr, s, 0.0, &t, C);
    let sig = 0.5f64.to_radians();
    let known = crlb(&data(&tr, reps.clone()), s.0, s.1, sig, C, true).unwrap();
    let unknown = crlb(&data(&tr, reps.clone()), s.0, s.1, sig, C, false).unwrap();
    assert!(unknown.rmse > known.rmse);
    // With each report's sigma given, the fit's covariance at the truth is the bound.
    let with_sigma: Vec<Observation> = reps.iter().map(|o| o.with_sigma(Some(sig))).collect();
    let sol = locate_ml(
        &data(&tr, with_sigma),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    assert!(!sol.sigma_estimated);
    assert_abs_diff_eq!(
        sol.cov[0][0],
        unknown.cov_xy[0][0],
        epsilon = 1e-6 * unknown.cov_xy[0][0]
    );
    assert_abs_diff_eq!(
        sol.cov[1][1],
        unknown.cov_xy[1][1],
        epsilon = 1e-6 * unknown.cov_xy[1][1]
    );
    assert_abs_diff_eq!(
        sol.cov[2][2].sqrt(),
        unknown.sd_bias.unwrap(),
        epsilon = 1e-9
    );
}

#[test]
fn bias_prior_pulls_the_bias() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let reps = noisy(
        &exact(&tr, (2500.0, 1000.0), 0.05, &times(30.0, 60.0, 1.0), C),
        2.0,
    );
    let free = locate_ml(
        &data(&tr, reps.clone()),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    let tight = MlOptions {
        sound_speed: C,
        bias_prior: Some((0.05, 1e-6)),
        ..MlOptions::default()
    };
    let p = locate_ml(&data(&tr, reps), &tight).unwrap();
    assert_abs_diff_eq!(p.bias, 0.05, epsilon = 1e-5);
    assert!(p.cov[2][2].sqrt() < 1.1e-6);
    assert!(free.cov[2][2] > p.cov[2][2]);
}

#[test]
fn warning_small_span() {
    // A short stretch of a far track: bearings span a few degrees.
    let tr = leg(90.0, 0.0, 0.0, 0.0, 10.0);
    let reps = noisy(
        &exact(&tr, (2500.0, 3000.0), 0.0, &times(200.0, 300.0, 2.0), C),
        0.3,
    );
    let sol = locate_ml(
        &data(&tr, reps),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    let w = sol
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::SmallBearingSpan { .. }));
    let w = w.unwrap_or_else(|| panic!("{:?}", sol.warnings));
    let text = w.to_string();
    assert!(text.contains("second leg on the other side"), "{text}");
    let Warning::SmallBearingSpan { span_deg, .. } = w else {
        unreachable!()
    };
    assert!(*span_deg > 1.0 && *span_deg < 30.0, "{span_deg}");
}

#[test]
fn warning_track_through_sensor() {
    // The track passes 2 m from the sensor.
    let tr = leg(90.0, 0.0, 0.0, 0.0, 10.0);
    let reps = noisy(
        &exact(&tr, (500.0, 2.0), 0.0, &times(0.0, 100.0, 1.0), C),
        0.2,
    );
    let sol = locate_ml(
        &data(&tr, reps),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    assert!(
        sol.warnings
            .iter()
            .any(|w| matches!(w, Warning::TrackNearSensor { .. })),
        "{:?}",
        sol.warnings
    );
}

#[test]
fn warning_mirrored_sensor() {
    // On one straight pass a mirrored sensor cannot be told from one mirrored across the
    // track (reflection keeps every distance), so the check needs a turn: east, then north.
    let tr = Track::Sampled(
        SampledTrack::new(vec![
            TrackSample {
                t: 0.0,
                x: 0.0,
                y: 0.0,
                z: 100.0,
            },
            TrackSample {
                t: 60.0,
                x: 3000.0,
                y: 0.0,
                z: 100.0,
            },
            TrackSample {
                t: 120.0,
                x: 3000.0,
                y: 3000.0,
                z: 100.0,
            },
        ])
        .unwrap(),
    );
    let reps: Vec<Observation> = exact(&tr, (2200.0, 700.0), 0.3, &times(12.0, 115.0, 1.0), C)
        .into_iter()
        .map(|o| o.with_bearing(-o.bearing))
        .collect();
    let opts = MlOptions {
        sound_speed: C,
        ..MlOptions::default()
    };
    let sol = locate_ml(&data(&tr, noisy(&reps, 0.5)), &opts).unwrap();
    let w = sol
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::Mirrored { .. }));
    assert!(
        w.is_some(),
        "{:?} sigma {}",
        sol.warnings,
        sol.sigma.to_degrees()
    );
    assert!(w.unwrap().to_string().contains("negate"));
    // The same sensor reporting the right way round raises no such warning.
    let fine = exact(&tr, (2200.0, 700.0), 0.3, &times(12.0, 115.0, 1.0), C);
    let sol = locate_ml(&data(&tr, noisy(&fine, 0.5)), &opts).unwrap();
    assert!(
        !sol.warnings
            .iter()
            .any(|w| matches!(w, Warning::Mirrored { .. }))
    );
}

#[test]
fn warning_not_converged() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let reps = noisy(
        &exact(&tr, (2500.0, 500.0), 0.3, &times(0.0, 110.0, 1.0), C),
        1.0,
    );
    let opts = MlOptions {
        sound_speed: C,
        max_iter: 1,
        ..MlOptions::default()
    };
    // The closed-form start ignores the noise weighting, so one step cannot settle.
    let sol = locate_ml(&data(&tr, reps), &opts).unwrap();
    assert!(!sol.converged);
    let w = sol
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::NotConverged { .. }));
    assert!(
        w.unwrap().to_string().contains("did not converge"),
        "{:?}",
        sol.warnings
    );
}

#[test]
fn robust_losses_resist_wild_bearings() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let s = (2500.0, 500.0);
    let mut reps = noisy(&exact(&tr, s, 0.0, &times(0.0, 110.0, 1.0), C), 0.5);
    for i in (0..reps.len()).step_by(12) {
        reps[i].bearing += 2.0 + 0.1 * i as f64; // wild: radians off
    }
    let l2 = locate_ml(
        &data(&tr, reps.clone()),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    for loss in [Loss::HUBER, Loss::ANDREWS, Loss::CAUCHY] {
        let sol = locate_ml(
            &data(&tr, reps.clone()),
            &MlOptions {
                sound_speed: C,
                loss,
                ..MlOptions::default()
            },
        )
        .unwrap();
        let err = (sol.x - s.0).hypot(sol.y - s.1);
        let err_l2 = (l2.x - s.0).hypot(l2.y - s.1);
        assert!(err < err_l2 / 3.0, "{loss:?}: {err} vs l2 {err_l2}");
        let flagged: Vec<usize> = sol
            .residuals
            .iter()
            .filter(|r| r.outlier)
            .map(|r| r.index)
            .collect();
        for i in (0..reps.len()).step_by(12) {
            assert!(
                flagged.contains(&i),
                "{loss:?}: report {i} not flagged: {flagged:?}"
            );
        }
        assert!(
            sol.warnings
                .iter()
                .any(|w| matches!(w, Warning::Outliers { .. }))
        );
    }
}

#[test]
fn bins_widen_the_noise_model() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let reps: Vec<Observation> = exact(&tr, (2500.0, 500.0), 0.0, &times(0.0, 110.0, 1.0), C)
        .into_iter()
        .map(|o| o.with_sigma(Some(0.5f64.to_radians())))
        .collect();
    let plain = locate_ml(
        &data(&tr, reps.clone()),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    let width = std::f64::consts::TAU / 256.0;
    let binned = locate_ml(
        &data(&tr, reps),
        &MlOptions {
            sound_speed: C,
            bin_width: Some(width),
            ..MlOptions::default()
        },
    )
    .unwrap();
    let s0 = 0.5f64.to_radians();
    let ratio = (s0 * s0 + width * width / 12.0) / (s0 * s0);
    assert_abs_diff_eq!(
        binned.cov[0][0] / plain.cov[0][0],
        ratio,
        epsilon = 1e-6 * ratio
    );
}

#[test]
fn degenerate_inputs_are_reported() {
    use senloc_core::{CoreError, Degeneracy};
    let tr = leg(90.0, 0.0, 0.0, 0.0, 10.0);
    let r2 = vec![Observation::new(0.0, 0.1), Observation::new(1.0, 0.2)];
    assert!(matches!(
        locate_ml(&data(&tr, r2), &MlOptions::default()),
        Err(CoreError::Degenerate(Degeneracy::TooFewReports {
            need: 3,
            ..
        }))
    ));
    let same: Vec<Observation> = (0..6).map(|i| Observation::new(i as f64, 0.7)).collect();
    assert!(matches!(
        locate_ml(&data(&tr, same), &MlOptions::default()),
        Err(CoreError::Degenerate(Degeneracy::BearingsDoNotMove { .. }))
    ));
    let mixed = vec![
        Observation::new(0.0, 0.1).with_sigma(Some(0.01)),
        Observation::new(1.0, 0.2),
        Observation::new(2.0, 0.3),
    ];
    assert!(matches!(
        locate_ml(&data(&tr, mixed), &MlOptions::default()),
        Err(CoreError::InvalidOption(_))
    ));
}

#[test]
fn warning_extrapolated_track() {
    // The track starts at t = 0 but the first reports were emitted before it.
    let l = leg(90.0, 0.0, 0.0, 100.0, 50.0);
    let samples: Vec<TrackSample> = times(0.0, 120.0, 1.0)
        .iter()
        .map(|&t| {
            let p = l.position(t);
            TrackSample {
                t,
                x: p[0],
                y: p[1],
                z: p[2],
            }
        })
        .collect();
    let sampled = Track::Sampled(SampledTrack::new(samples).unwrap());
    let reps = exact(&l, (2500.0, 800.0), 0.0, &times(0.0, 100.0, 1.0), C);
    let sol = locate_ml(
        &data(&sampled, reps),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    let w = sol
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::ExtrapolatedTrack { .. }));
    assert!(
        w.unwrap()
            .to_string()
            .contains("give the track the fixes before and after the pass"),
        "{:?}",
        sol.warnings
    );
    // Straight-line extrapolation of a straight leg is exact: the answer is still right.
    assert_abs_diff_eq!(sol.x, 2500.0, epsilon = 1e-3);
}

#[test]
fn weights_are_relative_when_sigma_is_estimated() {
    // Scaling every weight by the same factor changes nothing (the weights only rank the
    // reports); it used to push the sums under the floating range at 1e-50.
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let reps = noisy(
        &exact(&tr, (2500.0, 500.0), 0.1, &times(0.0, 110.0, 1.0), C),
        1.0,
    );
    let opts = MlOptions {
        sound_speed: C,
        ..MlOptions::default()
    };
    let base = locate_ml(&data(&tr, reps.clone()), &opts).unwrap();
    for scale in [1e-50, 1e-150, 1e150] {
        let scaled: Vec<Observation> = reps.iter().map(|o| o.with_weight(scale)).collect();
        let s = locate_ml(&data(&tr, scaled), &opts).unwrap();
        assert_abs_diff_eq!(s.x, base.x, epsilon = 1e-6);
        assert_abs_diff_eq!(s.cov[0][0], base.cov[0][0], epsilon = 1e-9 * base.cov[0][0]);
        assert_abs_diff_eq!(s.sigma, base.sigma, epsilon = 1e-12);
    }
}

#[test]
fn a_given_bias_the_bearings_contradict_is_estimated_with_a_warning() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let truth = (2500.0, 500.0);
    let b = 7f64.to_radians();
    let reps = noisy(&exact(&tr, truth, b, &times(0.0, 110.0, 1.0), C), 0.5);
    let run = |given: f64, check: bool| {
        locate_ml(
            &data(&tr, reps.clone()),
            &MlOptions {
                bias: BiasMode::Given(given),
                sound_speed: C,
                check_given_bias: check,
                ..MlOptions::default()
            },
        )
        .unwrap()
    };
    let free = locate_ml(
        &data(&tr, reps.clone()),
        &MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    // The true bias stands: 0.5 degree noise on 111 reports puts it well inside the test.
    let right = run(b, true);
    assert!(!right.bias_estimated && right.warnings.is_empty());
    assert_eq!(right.bias, b);
    // 3 degrees off is dozens of the estimate's standard deviations: overruled, and the
    // answer is exactly the fit with the bias estimated.
    let wrong = run(b + 3f64.to_radians(), true);
    assert!(wrong.bias_estimated);
    assert_eq!((wrong.x, wrong.y, wrong.bias), (free.x, free.y, free.bias));
    let Some(Warning::GivenBiasRejected {
        given_deg,
        estimated_deg,
        sd_deg,
        z,
    }) = wrong.warnings.last()
    else {
        panic!("{:?}", wrong.warnings)
    };
    assert_abs_diff_eq!(*given_deg, 10.0, epsilon = 1e-9);
    assert_abs_diff_eq!(*estimated_deg, free.bias.to_degrees(), epsilon = 1e-12);
    assert_abs_diff_eq!(*sd_deg, free.cov[2][2].sqrt().to_degrees(), epsilon = 1e-12);
    assert!(*z < -10.0, "{z}");
    // Trusted, the wrong bias is kept and pulls the position off by metres.
    let kept = run(b + 3f64.to_radians(), false);
    assert!(!kept.bias_estimated && kept.warnings.is_empty());
    assert!((kept.x - truth.0).hypot(kept.y - truth.1) > 20.0);
    // Too few reports to overrule anyone: the given bias stands.
    let few: Vec<Observation> = reps.iter().step_by(12).copied().collect();
    assert!(few.len() - 2 < senloc_core::ml::GIVEN_BIAS_MIN_DOF);
    let sol = locate_ml(
        &data(&tr, few),
        &MlOptions {
            bias: BiasMode::Given(b + 3f64.to_radians()),
            sound_speed: C,
            ..MlOptions::default()
        },
    )
    .unwrap();
    assert!(!sol.bias_estimated);
}

/// Noise-free reports of a sensor with `bins` bins per circle (rounded to the nearest bin
/// centre, as the simulator and the 1975 SENCHK do).
fn binned(reps: &[Observation], bins: f64) -> Vec<Observation> {
    let w = std::f64::consts::TAU / bins;
    reps.iter()
        .map(|o| o.with_bearing((o.bearing / w).round() * w))
        .collect()
}

#[test]
fn the_binned_likelihood_keeps_every_bearing_in_its_bin_and_beats_least_squares() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let bins = 128.0;
    let w = std::f64::consts::TAU / bins;
    let (mut err_ls, mut err_bin) = (0.0, 0.0);
    let offsets = [150.0, 320.0, 555.0, 810.0, 1000.0, 1370.0];
    for (k, &off) in offsets.iter().enumerate() {
        let truth = (2400.0 + 37.0 * k as f64, off);
        let b = (5.0 * k as f64).to_radians();
        let reps = binned(&exact(&tr, truth, b, &times(0.0, 110.0, 0.5), C), bins);
        for bias in [BiasMode::Estimate, BiasMode::Given(b)] {
            let opts = |bin_width| MlOptions {
                bias,
                sound_speed: C,
                bin_width,
                ..MlOptions::default()
            };
            let ls = locate_ml(&data(&tr, reps.clone()), &opts(None)).unwrap();
            let bn = locate_ml(&data(&tr, reps.clone()), &opts(Some(w))).unwrap();
            assert!(bn.converged && bn.warnings.is_empty(), "{:?}", bn.warnings);
            // The truth lies where every bearing is within half a bin of its report, and so
            // does the binned answer, to within the likelihood's soft walls (its noise floor
            // is w / 25).
            for r in &bn.residuals {
                assert!(r.residual.abs() <= 0.5 * w * 1.03, "{off}: {r:?}");
            }
            assert!(ls.residuals.iter().any(|r| r.residual.abs() > 0.5 * w));
            err_ls += (ls.x - truth.0).hypot(ls.y - truth.1);
            err_bin += (bn.x - truth.0).hypot(bn.y - truth.1);
        }
    }
    // Least squares counts runs of reports in one bin as independent errors; the binned
    // likelihood's feasible set shrinks like 1/n. Over these twelve fits its summed error
    // is 0.39 of least squares' (6.4 m against 16.5 m).
    assert!(
        err_bin < 0.5 * err_ls,
        "binned {err_bin} vs least squares {err_ls}"
    );
}

#[test]
fn binned_likelihood_estimates_the_noise_beside_the_bins() {
    // Bins narrow against the noise: the binned fit is least squares' to a fraction of
    // its standard deviation, as it must be when the bins carry no information.
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let truth = (2500.0, 500.0);
    let reps = binned(
        &noisy(&exact(&tr, truth, 0.0, &times(0.0, 110.0, 1.0), C), 2.0),
        4096.0,
    );
    let opts = |bin_width| MlOptions {
        sound_speed: C,
        bin_width,
        ..MlOptions::default()
    };
    let ls = locate_ml(&data(&tr, reps.clone()), &opts(None)).unwrap();
    let bn = locate_ml(
        &data(&tr, reps),
        &opts(Some(std::f64::consts::TAU / 4096.0)),
    )
    .unwrap();
    let sd = ls.cov[0][0].sqrt().max(ls.cov[1][1].sqrt());
    assert!((bn.x - ls.x).hypot(bn.y - ls.y) < 0.05 * sd);
    // Invalid widths are refused.
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            locate_ml(
                &data(
                    &tr,
                    noisy(&exact(&tr, truth, 0.0, &times(0.0, 20.0, 1.0), C), 1.0)
                ),
                &opts(Some(bad))
            )
            .is_err()
        );
    }
}

#[test]
fn extreme_weights_and_sigmas_name_their_true_cause() {
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let base = exact(&tr, (2500.0, 500.0), 0.0, &times(0.0, 110.0, 1.0), C);
    // One report weighs 1e300 times the others: no floating sum can weigh them together.
    let mut heavy = base.clone();
    heavy[10].weight = 1e300;
    let e = locate_ml(&data(&tr, heavy), &MlOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("weights (or their own sigmas) span a ratio"),
        "{e}"
    );
    // A sigma of 1e-300 radians beside ordinary ones: the same cause, not parallel lines.
    let tiny: Vec<Observation> = base
        .iter()
        .enumerate()
        .map(|(i, o)| o.with_sigma(Some(if i == 5 { 1e-300 } else { 0.01 })))
        .collect();
    let e = locate_ml(&data(&tr, tiny), &MlOptions::default()).unwrap_err();
    assert!(!e.to_string().contains("parallel"), "{e}");
}

#[test]
fn three_reports_with_the_bias_estimated_are_unreliable_with_no_uncertainty() {
    use senloc_core::reliability::Unreliable;
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let reps = exact(&tr, (2500.0, 500.0), 0.1, &[20.0, 50.0, 80.0], C);
    let sol = locate_ml(&data(&tr, reps), &MlOptions::default()).unwrap();
    assert_eq!(sol.dof, 0);
    assert!(!sol.uncertainty_known());
    assert_eq!(
        sol.unreliable,
        vec![Unreliable::NoNoiseDof { n: 3, unknowns: 3 }]
    );
    // Four reports leave 1 degree of freedom: too few for the noise to mean much (its
    // estimate off by more than a factor of 2 in 43% of cases).
    let noisy: Vec<Observation> = exact(&tr, (2500.0, 500.0), 0.1, &[10.0, 35.0, 60.0, 85.0], C)
        .into_iter()
        .enumerate()
        .map(|(i, o)| o.with_bearing(o.bearing + [1e-3, -2e-3, 1.5e-3, -0.5e-3][i]))
        .collect();
    let sol = locate_ml(&data(&tr, noisy.clone()), &MlOptions::default()).unwrap();
    assert!(sol.uncertainty_known());
    assert!(
        sol.unreliable.contains(&Unreliable::FewNoiseDof { dof: 1 }),
        "{:?}",
        sol.unreliable
    );
    // Five leave 2, the fewest an estimated noise needs (`fix`'s rule too): no longer that.
    let five: Vec<Observation> = exact(
        &tr,
        (2500.0, 500.0),
        0.1,
        &[10.0, 30.0, 50.0, 70.0, 90.0],
        C,
    )
    .into_iter()
    .enumerate()
    .map(|(i, o)| o.with_bearing(o.bearing + [1e-3, -2e-3, 1.5e-3, -0.5e-3, 1e-3][i]))
    .collect();
    let sol = locate_ml(&data(&tr, five), &MlOptions::default()).unwrap();
    assert_eq!(sol.dof, 2);
    assert!(
        !sol.unreliable
            .iter()
            .any(|u| matches!(u, Unreliable::FewNoiseDof { .. })),
        "{:?}",
        sol.unreliable
    );
    // Given the noise, the same reports are located with the chi-square ellipse.
    let known = MlOptions {
        sigma: Some(1e-3),
        ..MlOptions::default()
    };
    let sol = locate_ml(&data(&tr, noisy), &known).unwrap();
    assert!(!sol.sigma_estimated);
    assert!(
        !sol.unreliable
            .iter()
            .any(|u| matches!(u, Unreliable::FewNoiseDof { .. })),
        "{:?}",
        sol.unreliable
    );
}

#[test]
fn an_ellipse_larger_than_the_distance_to_the_track_is_unreliable() {
    use senloc_core::reliability::Unreliable;
    // A short stretch of track far from the sensor, with noise: the data cannot fix it.
    let tr = leg(90.0, 0.0, 0.0, 0.0, 20.0);
    let reps: Vec<Observation> = exact(
        &tr,
        (0.0, 3000.0),
        0.0,
        &times(0.0, 6.0, 1.0),
        f64::INFINITY,
    )
    .into_iter()
    .enumerate()
    .map(|(i, o)| o.with_bearing(o.bearing + 0.02 * [1.0, -1.0, 0.5, -0.5, 1.0, -1.0, 0.3][i]))
    .collect();
    let opts = MlOptions {
        sound_speed: f64::INFINITY,
        ..MlOptions::default()
    };
    let sol = locate_ml(&data(&tr, reps), &opts).unwrap();
    assert!(
        sol.unreliable.iter().any(|u| matches!(
            u,
            Unreliable::EllipseBeyondTrack { .. } | Unreliable::BiasSd { .. }
        )),
        "{:?} ellipse {:?} closest {}",
        sol.unreliable,
        sol.ellipse95(),
        sol.closest_range_m
    );
}

#[test]
fn reports_emitted_beyond_the_track_are_skipped_by_their_emission_time() {
    use senloc_core::screen::{SkipReason, locate_screened};
    // A GPS log of a straight pass that stops at t = 60 s; reports keep arriving until
    // 75 s. The sensor is 1500 m off: a report received at 62 s left the target at about
    // 57.6 s, inside the track, while one received at 75 s left it at about 70.5 s.
    let l = leg(90.0, 0.0, 0.0, 0.0, 30.0);
    let samples: Vec<TrackSample> = times(0.0, 60.0, 1.0)
        .iter()
        .map(|&t| {
            let p = l.position(t);
            TrackSample {
                t,
                x: p[0],
                y: p[1],
                z: p[2],
            }
        })
        .collect();
    let sampled = Track::Sampled(SampledTrack::new(samples).unwrap());
    let s = (900.0, 1500.0);
    let reps = exact(&l, s, 0.05, &times(6.0, 75.0, 1.0), C);
    let opts = MlOptions {
        sound_speed: C,
        ..MlOptions::default()
    };
    let d = data(&sampled, reps.clone());
    let sc = locate_screened(
        &d,
        C,
        |d| locate_ml(d, &opts),
        |m| ([m.x, m.y], Some(m.emission_times.clone())),
    );
    let sol = sc.result.as_ref().unwrap();
    assert_abs_diff_eq!(sol.x, s.0, epsilon = 1e-3);
    assert_abs_diff_eq!(sol.y, s.1, epsilon = 1e-3);
    // Exactly the reports whose emission falls more than 1 s after the last fix.
    let expected: Vec<f64> = reps
        .iter()
        .filter(|o| emission_time(&l, [s.0, s.1, 0.0], o.time, C).unwrap() > 61.0)
        .map(|o| o.time)
        .collect();
    let skipped: Vec<f64> = sc.skipped.iter().map(|k| k.time).collect();
    assert_eq!(skipped, expected);
    assert!(!expected.is_empty() && expected[0] > 60.0);
    // Received after the last fix, yet used: emitted within the track.
    assert!(
        reps.iter()
            .any(|o| o.time > 61.0 && !skipped.contains(&o.time))
    );
    for k in &sc.skipped {
        assert!(
            matches!(k.reason, SkipReason::EmittedAfterTrack { end: 60.0, .. }),
            "{k:?}"
        );
    }
    // A gap: the track is trusted across 10 s at most; reports emitted in a 20 s gap go.
    let samples: Vec<TrackSample> = times(0.0, 60.0, 1.0)
        .iter()
        .filter(|&&t| !(20.0..40.0).contains(&t) || t == 20.0)
        .map(|&t| {
            let p = l.position(t);
            TrackSample {
                t,
                x: p[0],
                y: p[1],
                z: p[2],
            }
        })
        .collect();
    let gapped = Track::Sampled(SampledTrack::new(samples).unwrap().with_max_gap(10.0));
    let d = data(&gapped, reps.clone());
    let sc = locate_screened(
        &d,
        C,
        |d| locate_ml(d, &opts),
        |m| ([m.x, m.y], Some(m.emission_times.clone())),
    );
    assert!(sc.result.is_ok());
    let in_gap: Vec<f64> = reps
        .iter()
        .filter(|o| {
            let tau = emission_time(&l, [s.0, s.1, 0.0], o.time, C).unwrap();
            tau > 20.0 && tau < 40.0
        })
        .map(|o| o.time)
        .collect();
    let gap_skips: Vec<f64> = sc
        .skipped
        .iter()
        .filter(|k| {
            matches!(
                k.reason,
                SkipReason::EmittedInGap {
                    from: 20.0,
                    to: 40.0,
                    ..
                }
            )
        })
        .map(|k| k.time)
        .collect();
    assert_eq!(gap_skips, in_gap);
    // Shifting the whole scene by 10 m shifts the answer by 10 m and skips the same.
    let shifted = gapped.translated(10.0, -10.0);
    let d2 = data(&shifted, reps);
    let sc2 = locate_screened(
        &d2,
        C,
        |d| locate_ml(d, &opts),
        |m| ([m.x, m.y], Some(m.emission_times.clone())),
    );
    let (a, b) = (sc.result.unwrap(), sc2.result.unwrap());
    assert_abs_diff_eq!(b.x - a.x, 10.0, epsilon = 1e-6);
    assert_abs_diff_eq!(b.y - a.y, -10.0, epsilon = 1e-6);
    assert_eq!(sc.skipped.len(), sc2.skipped.len());
}

#[test]
fn snr_weights_follow_eq_35() {
    // Each report's noise K1 / SNR: scaling every SNR leaves the estimate and its
    // covariance unchanged with K1 estimated, and with K1 given the covariance is the
    // bound of the reports' own sigmas K1 / SNR.
    let tr = leg(90.0, 0.0, 0.0, 200.0, 50.0);
    let s = (2500.0, 500.0);
    let ts = times(0.0, 110.0, 1.0);
    let reps = exact(&tr, s, 0.0, &ts, C);
    let with_snr = |k: f64| -> Vec<Observation> {
        reps.iter()
            .enumerate()
            .map(|(i, o)| {
                o.with_bearing(o.bearing + 1e-3 * ((i * 7919 % 13) as f64 - 6.0) / 6.0)
                    .with_snr(Some(k * (1.0 + (i % 5) as f64)))
            })
            .collect()
    };
    let a = locate_ml(&data(&tr, with_snr(1.0)), &MlOptions::default()).unwrap();
    let b = locate_ml(&data(&tr, with_snr(1000.0)), &MlOptions::default()).unwrap();
    assert_abs_diff_eq!(a.x, b.x, epsilon = 1e-6);
    assert_abs_diff_eq!(a.cov[0][0], b.cov[0][0], epsilon = 1e-9 * a.cov[0][0]);
    let k1 = 2e-3;
    let known = MlOptions {
        k1: Some(k1),
        ..MlOptions::default()
    };
    let c = locate_ml(&data(&tr, with_snr(1.0)), &known).unwrap();
    assert!(!c.sigma_estimated);
    let own: Vec<Observation> = with_snr(1.0)
        .iter()
        .map(|o| o.with_sigma(Some(k1 / o.snr().unwrap())).with_snr(None))
        .collect();
    let bound = crlb(&data(&tr, own), s.0, s.1, 1.0, C, false).unwrap();
    assert_abs_diff_eq!(
        c.cov[0][0],
        bound.cov_xy[0][0],
        epsilon = 1e-3 * bound.cov_xy[0][0]
    );
    // SNR on some reports only is refused, as a sigma on some is.
    let mut mixed = with_snr(1.0);
    mixed[3] = mixed[3].with_snr(None);
    assert!(locate_ml(&data(&tr, mixed), &MlOptions::default()).is_err());
}
