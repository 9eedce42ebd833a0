//! Reference suite for emitter fixes: Lenth's (1981) published Table 2, exact bearings,
//! invariances (translation, rotation), a likelihood peaking on a station against the
//! closed-form information of the other bearings, and Monte Carlo coverage of the 95%
//! ellipse with the bearing error given and estimated.

use approx::assert_abs_diff_eq;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use senloc_core::angle::bearing;
use senloc_core::fix::{
    CHI2_2_95, FixError, FixEstimator, FixOptions, FixWarning, StationBearing, Termination,
    Unreliable, fix,
};

fn sb(x: f64, y: f64, deg: f64) -> StationBearing {
    StationBearing {
        x,
        y,
        bearing: deg.to_radians(),
    }
}

fn toward(stations: &[(f64, f64)], src: (f64, f64)) -> Vec<StationBearing> {
    stations
        .iter()
        .map(|&(x, y)| StationBearing {
            x,
            y,
            bearing: bearing(x, y, src.0, src.1),
        })
        .collect()
}

fn opts(est: FixEstimator, sigma_deg: Option<f64>) -> FixOptions {
    FixOptions {
        estimator: est,
        sigma: sigma_deg.map(f64::to_radians),
        ..FixOptions::default()
    }
}

/// Lenth (1981), Table 1: eight bearings on a transmitter; the sixth is the wild one his
/// robust estimators are shown to reject (as typed into the R package telemetr,
/// inst/samples/lenth.dat).
const LENTH: [(f64, f64, f64); 8] = [
    (9.0, 3.2, 234.0),
    (9.4, 5.5, 215.0),
    (9.95, 9.05, 196.0),
    (8.7, 8.7, 193.0),
    (8.07, 9.7, 188.0),
    (5.6, 9.0, 250.0),
    (4.4, 8.9, 160.0),
    (1.85, 5.25, 118.0),
];

/// A row of Lenth's Table 2: the bearings, the estimator, x, y, and the sds of x and y.
type Row<'a> = (
    &'a [StationBearing],
    FixEstimator,
    f64,
    f64,
    Option<(f64, f64)>,
);

#[test]
fn lenth_1981_table_2() {
    let all: Vec<StationBearing> = LENTH.iter().map(|&(x, y, b)| sb(x, y, b)).collect();
    let seven: Vec<StationBearing> = all
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 5)
        .map(|(_, b)| *b)
        .collect();
    // (bearings, estimator, x, y, sd x, sd y) as printed; the sds for the 7-bearing rows.
    let table: [Row<'_>; 6] = [
        (&seven, FixEstimator::Mle, 7.23, 1.98, Some((0.156, 0.156))),
        (
            &seven,
            FixEstimator::Huber(1.5),
            7.21,
            1.98,
            Some((0.152, 0.152)),
        ),
        (
            &seven,
            FixEstimator::Andrews(1.5),
            7.21,
            1.97,
            Some((0.156, 0.155)),
        ),
        (&all, FixEstimator::Mle, 5.87, 1.13, None),
        (&all, FixEstimator::Huber(1.5), 6.78, 1.66, None),
        // Andrews rejects the wild bearing: the same fix as without it.
        (&all, FixEstimator::Andrews(1.5), 7.21, 1.97, None),
    ];
    for (obs, est, x, y, sd) in table {
        let f = fix(obs, &opts(est, None)).unwrap();
        assert!(f.converged, "{est:?}: {}", f.termination);
        // Printed to two decimals.
        assert!(
            (f.x - x).abs() <= 0.0051,
            "{est:?} n={}: x {} vs {x}",
            obs.len(),
            f.x
        );
        assert!(
            (f.y - y).abs() <= 0.0051,
            "{est:?} n={}: y {} vs {y}",
            obs.len(),
            f.y
        );
        if let Some((sx, sy)) = sd {
            // Lenth's kappa ignores the two coordinates fitted; ours corrects for them, so
            // our standard errors are larger by about sqrt(n / (n - 2)) = 1.18 for 7.
            let c = f.cov.unwrap();
            for (ours, his) in [(c[0][0].sqrt(), sx), (c[1][1].sqrt(), sy)] {
                let r = ours / his;
                assert!(
                    (1.10..1.25).contains(&r),
                    "{est:?}: sd {ours} vs {his}: {r}"
                );
            }
        }
    }
    // Andrews' fix of all eight gives the wild bearing no weight.
    let f = fix(&all, &opts(FixEstimator::Andrews(1.5), None)).unwrap();
    assert_eq!(f.weights[5], 0.0);
    assert_eq!(f.n_used, 7);
}

#[test]
fn exact_bearings_give_the_emitter_wherever_it_is() {
    let stations = [
        (0.0, 0.0),
        (1200.0, 150.0),
        (900.0, 1100.0),
        (-300.0, 800.0),
    ];
    for src in [
        (400.0, 500.0),
        (2500.0, 2500.0),
        (-1500.0, 300.0),
        (600.0, -900.0),
        (1199.0, 151.0),
    ] {
        for n in 2..=4 {
            let obs = toward(&stations[..n], src);
            for est in [
                FixEstimator::Mle,
                FixEstimator::Huber(1.5),
                FixEstimator::Andrews(1.5),
                FixEstimator::Lsq,
            ] {
                let f = fix(&obs, &opts(est, Some(2.0))).unwrap();
                let tol = 1e-6 * (1.0 + src.0.hypot(src.1));
                assert!(
                    (f.x - src.0).abs() < tol && (f.y - src.1).abs() < tol,
                    "{src:?} n={n} {est:?}: {} {} ({})",
                    f.x,
                    f.y,
                    f.termination
                );
                assert!(f.converged);
                assert!(f.cov.is_some(), "the bearing error is given");
                assert_eq!(f.quantile95(), Some(CHI2_2_95));
            }
        }
    }
}

/// Bearings with a fixed pseudo-noise of a few degrees.
fn noisy(stations: &[(f64, f64)], src: (f64, f64)) -> Vec<StationBearing> {
    let noise: [f64; 6] = [1.7, -2.9, 0.8, 3.3, -1.1, 2.2];
    let mut obs = toward(stations, src);
    for (o, e) in obs.iter_mut().zip(noise) {
        o.bearing += e.to_radians();
    }
    obs
}

#[test]
fn translating_every_station_moves_the_fix_by_as_much() {
    let stations = [
        (0.0, 0.0),
        (1200.0, 150.0),
        (900.0, 1100.0),
        (-300.0, 800.0),
        (500.0, -400.0),
    ];
    let obs = noisy(&stations, (450.0, 420.0));
    for est in [
        FixEstimator::Mle,
        FixEstimator::Huber(1.5),
        FixEstimator::Andrews(1.5),
        FixEstimator::Lsq,
    ] {
        let base = fix(&obs, &opts(est, None)).unwrap();
        // 10 m, and to UTM-sized coordinates (where no precision may be lost).
        for (dx, dy) in [(10.0, 10.0), (-10.0, 0.0), (751_000.0, 4_394_000.0)] {
            let moved: Vec<StationBearing> = obs
                .iter()
                .map(|o| StationBearing {
                    x: o.x + dx,
                    y: o.y + dy,
                    ..*o
                })
                .collect();
            let f = fix(&moved, &opts(est, None)).unwrap();
            assert_abs_diff_eq!(f.x - dx, base.x, epsilon = 1e-6);
            assert_abs_diff_eq!(f.y - dy, base.y, epsilon = 1e-6);
            let (c, b) = (f.cov.unwrap(), base.cov.unwrap());
            for (u, v) in c.iter().flatten().zip(b.iter().flatten()) {
                assert!((u - v).abs() < 1e-6 * b[0][0].abs(), "{est:?}: {c:?} {b:?}");
            }
            assert_eq!(f.termination, base.termination);
        }
    }
}

#[test]
fn rotating_the_field_rotates_the_fix_and_its_ellipse() {
    let stations = [
        (0.0, 0.0),
        (1200.0, 150.0),
        (900.0, 1100.0),
        (-300.0, 800.0),
    ];
    let obs = noisy(&stations, (450.0, 420.0));
    let base = fix(&obs, &FixOptions::default()).unwrap();
    let e0 = base.ellipse95().unwrap();
    for deg in [30.0f64, 90.0, 200.0] {
        let a = deg.to_radians();
        // A compass rotation by a: x' = x cos a + y sin a, y' = -x sin a + y cos a.
        let rot = |x: f64, y: f64| (x * a.cos() + y * a.sin(), -x * a.sin() + y * a.cos());
        let turned: Vec<StationBearing> = obs
            .iter()
            .map(|o| {
                let (x, y) = rot(o.x, o.y);
                StationBearing {
                    x,
                    y,
                    bearing: o.bearing + a,
                }
            })
            .collect();
        let f = fix(&turned, &FixOptions::default()).unwrap();
        // A rotated field rounds differently, and the solver stops once a step can gain
        // no more than 1e-10 of the objective: the fixes agree to well under a millimetre
        // (the ellipse here is some 100 m).
        let (x, y) = rot(base.x, base.y);
        assert_abs_diff_eq!(f.x, x, epsilon = 1e-4);
        assert_abs_diff_eq!(f.y, y, epsilon = 1e-4);
        let e = f.ellipse95().unwrap();
        assert_abs_diff_eq!(e.semi_major, e0.semi_major, epsilon = 1e-4);
        assert_abs_diff_eq!(e.semi_minor, e0.semi_minor, epsilon = 1e-4);
        let turn = (e.orientation - e0.orientation - a).rem_euclid(std::f64::consts::PI);
        assert!(
            turn < 1e-6 || std::f64::consts::PI - turn < 1e-6,
            "{deg}: {turn}"
        );
    }
}

#[test]
fn a_likelihood_that_peaks_on_a_station_gives_the_station_with_a_warning() {
    // B, C and D point at station A; A's own bearing (it hears the transmitter beside it
    // from everywhere) points away from all of them. Approaching A along its bearing the
    // likelihood rises to its supremum at A: no interior peak beats it.
    let stations = [(0.0, 0.0), (1000.0, 0.0), (0.0, 1000.0), (1000.0, 1000.0)];
    let mut obs = toward(&stations, (0.0, 0.0));
    obs[0].bearing = 225f64.to_radians();
    obs[1].bearing += 0.6f64.to_radians();
    obs[2].bearing -= 0.4f64.to_radians();
    for sigma in [Some(1.0), None] {
        let f = fix(&obs, &opts(FixEstimator::Mle, sigma)).unwrap();
        assert_eq!((f.x, f.y), (0.0, 0.0), "the fix is station A");
        assert_eq!(f.termination, Termination::OnStation);
        assert_eq!(f.on_station, Some(0));
        assert_eq!(f.n_used, 3);
        assert_eq!(
            f.warnings[0],
            FixWarning::PeaksOnStation {
                index: 0,
                colocated: 1
            }
        );
        let msg = f.warnings[0].message(&|i| format!("station '{}'", ["A", "B", "C", "D"][i]));
        assert!(
            msg.starts_with("the likelihood peaks on station 'A'"),
            "{msg}"
        );
        if sigma.is_some() {
            // The covariance is the other three bearings' information at A, in closed
            // form: g = (n, -e) / r^2 for the offset (e, n) of A from each station.
            let mut info = [[0.0; 2]; 2];
            for &(x, y) in &stations[1..] {
                let (e, n) = (-x, -y);
                let r2: f64 = e * e + n * n;
                let g = [n / r2, -e / r2];
                for a in 0..2 {
                    for b in 0..2 {
                        info[a][b] += g[a] * g[b];
                    }
                }
            }
            let det = info[0][0] * info[1][1] - info[0][1] * info[1][0];
            let s2 = 1f64.to_radians().powi(2);
            let c = f.cov.unwrap();
            assert_abs_diff_eq!(c[0][0], s2 * info[1][1] / det, epsilon = 1e-9);
            assert_abs_diff_eq!(c[1][1], s2 * info[0][0] / det, epsilon = 1e-9);
            assert_abs_diff_eq!(c[0][1], -s2 * info[0][1] / det, epsilon = 1e-9);
            assert!(f.is_reliable(), "{:?}", f.unreliable);
        } else {
            // Three bearings left: one degree of freedom for the error.
            assert!(matches!(
                f.unreliable[0],
                Unreliable::FewDegreesOfFreedom { n_used: 3, .. }
            ));
        }
    }
}

#[test]
fn a_source_beside_a_station_is_found_without_running_away() {
    // The emitter 3 m from station A with bearings of a few degrees' error: the steps stay
    // bounded near the station, where the bearing from it turns fastest, and the answer is
    // a peak near A (or A itself), never a wild point.
    let stations = [(0.0, 0.0), (800.0, 100.0), (200.0, 900.0), (900.0, 900.0)];
    for (k, a_bearing) in [10.0, 100.0, 190.0, 280.0].into_iter().enumerate() {
        let mut obs = noisy(&stations, (2.0, 2.2));
        obs[0].bearing = f64::to_radians(a_bearing);
        let f = fix(&obs, &FixOptions::default()).unwrap();
        assert!(f.converged, "{k}: {}", f.termination);
        assert!(f.x.hypot(f.y) < 100.0, "{k}: {} {}", f.x, f.y);
    }
}

#[test]
fn a_wild_bearing_that_sends_the_likelihood_away_fails_mle_and_andrews_rejects_it() {
    // Four bearings crossing near (351010, 462363) and a fifth 51 degrees off: the von
    // Mises likelihood rises without bound toward 242 degrees, where all five would be
    // parallel.
    let obs = [
        sb(351200.0, 462400.0, 256.0),
        sb(351950.0, 462900.0, 240.0),
        sb(352800.0, 463050.0, 252.0),
        sb(352800.0, 463050.0, 247.0),
        sb(353500.0, 462600.0, 213.0),
    ];
    let e = fix(&obs, &FixOptions::default()).unwrap_err();
    let FixError::NoCrossing { toward_deg } = e else {
        panic!("{e:?}")
    };
    assert!((toward_deg - 242.0).abs() < 2.0, "{toward_deg}");
    assert!(e.to_string().contains("Andrews"), "{e}");
    let f = fix(&obs, &opts(FixEstimator::Andrews(1.5), None)).unwrap();
    assert!(
        (f.x - 351_010.0).hypot(f.y - 462_363.0) < 60.0,
        "{} {}",
        f.x,
        f.y
    );
    assert_eq!(f.weights[4], 0.0, "the wild bearing is rejected");
}

/// The objective `sum (2 sin(r/2))^2` at (x, y), written out again for the test.
fn objective(obs: &[StationBearing], x: f64, y: f64) -> f64 {
    obs.iter()
        .map(|o| {
            let r = o.bearing - (x - o.x).atan2(y - o.y);
            (2.0 * (0.5 * r).sin()).powi(2)
        })
        .sum()
}

#[test]
fn a_likelihood_higher_far_away_is_said_and_the_peak_near_the_stations_kept() {
    // Four bearings with a peak near (405, 1410), and a likelihood higher still toward 67
    // degrees, where they would all be parallel (found by a seeded search of random
    // fields).
    let obs = [
        sb(326.0, 138.0, 135.0),
        sb(646.0, 546.0, 165.0),
        sb(562.0, 890.0, 338.0),
        sb(272.0, 782.0, 356.0),
    ];
    let f = fix(&obs, &FixOptions::default()).unwrap();
    assert!(f.converged && f.on_station.is_none(), "{}", f.termination);
    // A peak: the objective is higher a metre away in every direction.
    let here = objective(&obs, f.x, f.y);
    for k in 0..8 {
        let t = std::f64::consts::TAU * k as f64 / 8.0;
        assert!(objective(&obs, f.x + t.sin(), f.y + t.cos()) > here, "{k}");
    }
    assert!((f.x - 405.0).hypot(f.y - 1410.0) < 10.0, "{} {}", f.x, f.y);
    let Some(&FixWarning::HigherAway { toward_deg }) = f
        .warnings
        .iter()
        .find(|w| matches!(w, FixWarning::HigherAway { .. }))
    else {
        panic!("{:?}", f.warnings)
    };
    // Far along that direction the objective is indeed lower than at the fix.
    let (s, c) = toward_deg.to_radians().sin_cos();
    let far = objective(&obs, 459.0 + 1e7 * s, 514.0 + 1e7 * c);
    assert!(far < objective(&obs, f.x, f.y), "{far}");
}

#[test]
fn nearly_parallel_bearings_are_never_a_confident_fix() {
    // Four stations on a line, the emitter 20 km along it with a degree of noise.
    let stations = [(0.0, 0.0), (500.0, 20.0), (1000.0, -10.0), (1500.0, 30.0)];
    let obs = noisy(&stations, (-20_000.0, 150.0));
    for sigma in [None, Some(3.0)] {
        match fix(&obs, &opts(FixEstimator::Mle, sigma)) {
            Ok(f) => assert!(
                f.unreliable
                    .iter()
                    .any(|u| matches!(u, Unreliable::EllipseTooLarge { .. })),
                "{sigma:?}: {:?}",
                f.unreliable
            ),
            Err(e) => assert!(matches!(e, FixError::NoCrossing { .. }), "{e}"),
        }
    }
}

#[test]
fn the_termination_says_why_the_solver_stopped() {
    let stations = [
        (0.0, 0.0),
        (1200.0, 150.0),
        (900.0, 1100.0),
        (-300.0, 800.0),
    ];
    let obs = noisy(&stations, (450.0, 420.0));
    let f = fix(&obs, &FixOptions::default()).unwrap();
    assert_eq!(f.termination, Termination::Converged);
    assert_eq!(f.termination.name(), "converged");
    let one = FixOptions {
        max_iterations: 1,
        ..FixOptions::default()
    };
    let f = fix(&obs, &one).unwrap();
    assert_eq!(f.termination, Termination::MaxIterations);
    assert!(!f.converged);
    assert!(
        f.unreliable
            .contains(&Unreliable::NotConverged(Termination::MaxIterations))
    );
    let f = fix(&obs, &opts(FixEstimator::Lsq, None)).unwrap();
    assert_eq!(f.termination, Termination::ClosedForm);
}

#[test]
fn starts_stay_bounded_in_a_big_group() {
    // 200,000 bearings from stations on a circle: the solver's starts are bounded (2
    // pairs and the least-squares intersection), so the cost is linear in the bearings.
    let n = 200_000;
    let src = (130.0, -70.0);
    let obs: Vec<StationBearing> = (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let (x, y) = (2000.0 * t.sin(), 2000.0 * t.cos());
            let e = 0.02 * ((k as f64 * 0.7).sin());
            StationBearing {
                x,
                y,
                bearing: bearing(x, y, src.0, src.1) + e,
            }
        })
        .collect();
    let f = fix(&obs, &FixOptions::default()).unwrap();
    assert!(f.starts <= 2, "{}", f.starts);
    assert!((f.x - src.0).hypot(f.y - src.1) < 1.0);
    assert!(f.is_reliable());
}

#[test]
fn the_poisson_point_of_the_wild_bearing_count_matches_the_tables() {
    use senloc_core::fix::poisson_upper_point;
    // P(X <= 5 | 1) = 0.99941 and P(X <= 4 | 1) = 0.99634; P(X <= 21 | 10) = 0.99919 and
    // P(X <= 20 | 10) = 0.99841 (any Poisson table).
    assert_eq!(poisson_upper_point(1.0, 1e-3), 5);
    assert_eq!(poisson_upper_point(10.0, 1e-3), 21);
    // Few bearings: chance puts none beyond 4 sd, so one is already too many.
    assert_eq!(poisson_upper_point(8.0 * 6.334e-5, 1e-3), 0);
    assert_eq!(poisson_upper_point(0.0, 1e-3), 0);
    // A million bearings: 63 expected, the 99.9% point about 3.09 sd above (88).
    let k = poisson_upper_point(63.34, 1e-3);
    assert!((85..=90).contains(&k), "{k}");
}

#[test]
fn gaussian_bearings_beyond_4_sd_by_chance_raise_no_warning_and_more_than_chance_do() {
    // 200,000 Gaussian bearings (sigma given): about 12.7 lie beyond 4 sd by chance, which
    // is no sign of a wild bearing; 60 more wild ones are.
    let n = 200_000;
    let sigma = 1f64.to_radians();
    let src = (130.0, -70.0);
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let mut obs: Vec<StationBearing> = (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let (x, y) = (2000.0 * t.sin(), 2000.0 * t.cos());
            let e: f64 = StandardNormal.sample(&mut rng);
            StationBearing {
                x,
                y,
                bearing: bearing(x, y, src.0, src.1) + sigma * e,
            }
        })
        .collect();
    let o = opts(FixEstimator::Mle, Some(1.0));
    let wild = |f: &senloc_core::fix::Fix| {
        f.warnings
            .iter()
            .find(|w| matches!(w, FixWarning::Outliers { .. }))
            .cloned()
    };
    let f = fix(&obs, &o).unwrap();
    let beyond = f.residuals.iter().filter(|r| r.abs() > 4.0 * sigma).count();
    assert!(beyond > 0 && beyond < 30, "{beyond} beyond 4 sd");
    assert_eq!(wild(&f), None, "{beyond} beyond 4 sd is chance");
    for k in 0..60 {
        obs[k * 3000].bearing += 10.0 * sigma;
    }
    let f = fix(&obs, &o).unwrap();
    match wild(&f) {
        Some(FixWarning::Outliers {
            count, expected, ..
        }) => {
            assert!(count >= 60, "{count}");
            // 2 P(Z > 4) of the bearings used.
            assert_abs_diff_eq!(expected, n as f64 * 6.334e-5, epsilon = 0.01);
            let m = wild(&f).unwrap().message(&|i| format!("#{i}"));
            assert!(m.contains("where chance puts 12.7 of them"), "{m}");
        }
        other => panic!("no wild-bearing warning: {other:?}"),
    }
}

/// The share of seeded trials whose 95% ellipse holds the emitter.
fn coverage(stations: &[(f64, f64)], src: (f64, f64), sigma_deg: f64, given: bool) -> f64 {
    let trials = 4000;
    let mut rng = ChaCha8Rng::seed_from_u64(1981);
    let (mut inside, mut total) = (0usize, 0usize);
    let o = opts(FixEstimator::Mle, given.then_some(sigma_deg));
    for _ in 0..trials {
        let mut obs = toward(stations, src);
        for b in &mut obs {
            let z: f64 = StandardNormal.sample(&mut rng);
            b.bearing += z * sigma_deg.to_radians();
        }
        let Ok(f) = fix(&obs, &o) else { continue };
        let (Some(c), Some(k2)) = (f.cov, f.quantile95()) else {
            continue;
        };
        total += 1;
        let d = [src.0 - f.x, src.1 - f.y];
        let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
        let q = (d[0] * d[0] * c[1][1] - 2.0 * d[0] * d[1] * c[0][1] + d[1] * d[1] * c[0][0]) / det;
        if q <= k2 {
            inside += 1;
        }
    }
    assert!(
        total > trials * 99 / 100,
        "{total} of {trials} trials gave an ellipse"
    );
    inside as f64 / total as f64
}

#[test]
fn the_95_ellipse_holds_the_emitter_95_times_in_100_with_sigma_given() {
    let square = [(0.0, 0.0), (2000.0, 0.0), (2000.0, 2000.0), (0.0, 2000.0)];
    for (src, sigma) in [((700.0, 1200.0), 3.0), ((2600.0, 900.0), 2.0)] {
        let c = coverage(&square, src, sigma, true);
        eprintln!("coverage, sigma {sigma} given, emitter at {src:?}: {c}");
        assert!((0.93..=0.97).contains(&c), "{src:?}: {c}");
    }
}

#[test]
fn the_95_ellipse_holds_the_emitter_95_times_in_100_with_sigma_estimated() {
    // With 4 bearings sigma has 2 degrees of freedom: the F quantile (2 F(2, 2) = 38
    // against 5.99) keeps the coverage; with the uncorrected estimate and the chi-square
    // quantile 4 bearings miss far more often.
    let square = [(0.0, 0.0), (2000.0, 0.0), (2000.0, 2000.0), (0.0, 2000.0)];
    let c = coverage(&square, (700.0, 1200.0), 3.0, false);
    eprintln!("coverage, 4 bearings, sigma estimated: {c}");
    assert!((0.93..=0.97).contains(&c), "{c}");
    let six = [
        (0.0, 0.0),
        (2000.0, 0.0),
        (2000.0, 2000.0),
        (0.0, 2000.0),
        (1000.0, -500.0),
        (-500.0, 1000.0),
    ];
    let c = coverage(&six, (700.0, 1200.0), 3.0, false);
    eprintln!("coverage, 6 bearings, sigma estimated: {c}");
    assert!((0.93..=0.97).contains(&c), "{c}");
}
