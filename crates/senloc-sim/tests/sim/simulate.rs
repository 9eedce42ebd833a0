//! The simulator against SIMULATE/SENCHK's rules, on the appendix A field.

use crate::util::example_path as example;
use senloc_core::Trajectory;
use senloc_core::angle::{bearing, wrap_pi};
use senloc_core::propagation::emission_time_leg;
use senloc_core::sound::speed_of_sound;
use senloc_sim::{Scenario, SimReport, Simulation, real_legs, simulate};

fn appendix_a() -> Scenario {
    Scenario::load(example("appendix-a.toml")).unwrap()
}

fn of<'a>(sim: &'a Simulation, sensor: &str, target: &str) -> Vec<&'a SimReport> {
    sim.reports
        .iter()
        .filter(|r| r.sensor == sensor && r.target == target)
        .collect()
}

/// Emission time and 3-D distance of a report, from the real leg.
fn emission(sc: &Scenario, r: &SimReport) -> (f64, f64, f64) {
    let legs = real_legs(sc);
    let leg = &legs.iter().find(|(id, _)| *id == r.target).unwrap().1;
    let s = sc.sensors.iter().find(|s| s.id == r.sensor).unwrap();
    let c = speed_of_sound(sc.field.temperature_c);
    let tau = emission_time_leg(leg, [s.x, s.y, 0.0], r.time, c).unwrap();
    let p = leg.position(tau);
    let d = ((p[0] - s.x).powi(2) + (p[1] - s.y).powi(2) + p[2].powi(2)).sqrt();
    let truth = bearing(s.x, s.y, p[0], p[1]) + s.bias_deg.to_radians();
    (tau, d, truth)
}

#[test]
fn appendix_a_report_counts_are_sane() {
    let sc = appendix_a();
    let sim = simulate(&sc, 1).unwrap();
    for s in &sc.sensors {
        let n = of(&sim, &s.id, "T1").len();
        eprintln!("{}: {n} reports", s.id);
        // ~110 s in range at one report per 2.5 s, under the 50-report cap.
        assert!((40..50).contains(&n), "{}: {n} reports", s.id);
    }
    // Sorted by sensor order, then target, then time.
    let order: Vec<usize> = sim
        .reports
        .iter()
        .map(|r| sc.sensors.iter().position(|s| s.id == r.sensor).unwrap())
        .collect();
    assert!(order.windows(2).all(|w| w[0] <= w[1]));
    for s in &sc.sensors {
        let r = of(&sim, &s.id, "T1");
        assert!(r.windows(2).all(|w| w[0].time < w[1].time));
    }
    assert_eq!(sim.truth.len(), 3);
    assert_eq!(sim.truth[2].sensor, "DR1000");
    assert_eq!(sim.truth[2].y, 1000.0);
}

#[test]
fn reports_obey_propagation_bearing_and_freq_rules() {
    let mut sc = appendix_a();
    sc.sensors[1].bias_deg = 7.5;
    let sim = simulate(&sc, 1).unwrap();
    let c = speed_of_sound(sc.field.temperature_c);
    let half_bin = std::f64::consts::PI / sc.field.bins as f64;
    for s in &sc.sensors {
        let reps = of(&sim, &s.id, "T1");
        let mut taus = Vec::new();
        for r in &reps {
            let (tau, d, truth) = emission(&sc, r);
            // Emissions happen on the simulation's time grid.
            let k = tau / sc.field.delta_s;
            assert!((k - k.round()).abs() < 1e-6, "emission {tau} off the grid");
            assert!(tau >= -1e-9 && d < sc.field.range_m, "{tau} {d}");
            assert!((r.time - tau - d / c).abs() < 1e-9);
            let err = wrap_pi(r.bearing_deg.to_radians() - truth);
            assert!(
                err.abs() <= half_bin * (1.0 + 1e-6),
                "bearing off by {err} rad"
            );
            assert!((0.0..360.0).contains(&r.bearing_deg));
            assert_eq!(r.weight, 1.0);
            taus.push(tau);
        }
        for w in taus.windows(2) {
            assert!(w[1] - w[0] >= sc.field.freq_change_s - 1e-9, "{w:?}");
        }
    }
}

#[test]
fn same_bin_waits_for_freq_same() {
    // With 8 bins the binned bearing rarely changes: then FREQ(2) governs.
    let mut sc = appendix_a();
    sc.field.bins = 8;
    let sim = simulate(&sc, 1).unwrap();
    for s in &sc.sensors {
        let reps = of(&sim, &s.id, "T1");
        assert!(reps.len() >= 2);
        for w in reps.windows(2) {
            let (t0, _, _) = emission(&sc, w[0]);
            let (t1, _, _) = emission(&sc, w[1]);
            assert!(t1 - t0 >= sc.field.freq_change_s - 1e-9);
            if w[0].bearing_deg == w[1].bearing_deg {
                assert!(t1 - t0 >= sc.field.freq_same_s - 1e-9, "{t0} {t1}");
            }
        }
        // Some consecutive reports do share a bin and are FREQ(2) apart.
        assert!(
            reps.windows(2)
                .any(|w| w[0].bearing_deg == w[1].bearing_deg)
        );
    }
}

#[test]
fn max_reports_caps_each_sensor_and_target() {
    let mut sc = appendix_a();
    sc.field.max_reports = 10;
    let sim = simulate(&sc, 1).unwrap();
    let full = simulate(&appendix_a(), 1).unwrap();
    for s in &sc.sensors {
        let capped = of(&sim, &s.id, "T1");
        assert_eq!(capped.len(), 10);
        // The cap keeps the first reports and stops there.
        let first: Vec<_> = of(&full, &s.id, "T1").into_iter().take(10).collect();
        assert_eq!(capped, first);
    }
}

#[test]
fn binning_gives_multiples_of_the_bin_width() {
    for bins in [100_000u64, 256, 360, 7] {
        let mut sc = appendix_a();
        sc.field.bins = bins;
        sc.noise.k = 0.001;
        sc.sensors[0].bias_deg = -30.0;
        let sim = simulate(&sc, 3).unwrap();
        let w = 360.0 / bins as f64;
        for r in &sim.reports {
            let k = r.bearing_deg / w;
            assert!(
                (k - k.round()).abs() < 1e-6,
                "{bins} bins: {} deg",
                r.bearing_deg
            );
        }
    }
}

#[test]
fn seeded_determinism() {
    let mut sc = appendix_a();
    sc.noise.k = 0.001;
    let a = simulate(&sc, 42).unwrap();
    let b = simulate(&sc, 42).unwrap();
    assert_eq!(a.reports, b.reports);
    let c = simulate(&sc, 43).unwrap();
    assert_ne!(a.reports, c.reports);
    // Noise-free, the seed does not matter.
    let sc0 = appendix_a();
    assert_eq!(
        simulate(&sc0, 1).unwrap().reports,
        simulate(&sc0, 2).unwrap().reports
    );
}

#[test]
fn same_result_on_one_and_two_threads() {
    let mut sc = Scenario::load(example("appendix-a-two-targets.toml")).unwrap();
    sc.noise.k = 0.001;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate(&sc, 7).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.reports, two.reports);
    assert_eq!(one.tracks, two.tracks);
}

#[test]
fn two_targets_each_sensor_hears_both() {
    let sc = Scenario::load(example("appendix-a-two-targets.toml")).unwrap();
    let sim = simulate(&sc, 1).unwrap();
    for s in &sc.sensors {
        let n1 = of(&sim, &s.id, "T1").len();
        let n2 = of(&sim, &s.id, "T2").len();
        eprintln!("{}: T1 {n1}, T2 {n2} reports", s.id);
        assert!(n1 >= 40 && n2 >= 30 && n1 < 50 && n2 < 50);
    }
    assert_eq!(sim.tracks.len(), 2);
    assert_eq!(sim.tracks[1].0, "T2");
}

#[test]
fn input_errors_change_tracks_not_reports() {
    let base = simulate(&appendix_a(), 1).unwrap();
    let mut sc = appendix_a();
    sc.input_error.course_deg = 1.0;
    sc.input_error.x = 10.0;
    sc.input_error.y = -5.0;
    sc.input_error.z = 50.0;
    sc.input_error.speed = 5.0;
    sc.input_error.temperature_c = 10.0;
    let err = simulate(&sc, 1).unwrap();
    assert_eq!(base.reports, err.reports);
    assert_ne!(base.tracks, err.tracks);
    assert_eq!(err.locator.temperature_c, 25.0);
    assert_eq!(err.locator.sound_speed, speed_of_sound(25.0));
    // The locator's track is the inputed leg, sampled on the DELTA grid.
    let tr = &err.tracks[0].1;
    let (c, v) = (91f64.to_radians(), 55.0);
    for s in tr.samples() {
        assert!((s.x - (10.0 + v * s.t * c.sin())).abs() < 1e-9);
        assert!((s.y - (-5.0 + v * s.t * c.cos())).abs() < 1e-9);
        assert_eq!(s.z, 250.0);
    }
    // Every report lies inside the track's span, with at least DELTA to spare at the end.
    let (start, end) = tr.span();
    let last = err.reports.iter().map(|r| r.time).fold(0.0, f64::max);
    assert!(start <= 0.0 && end >= last + sc.field.delta_s);
}

#[test]
fn bias_offset_is_added_to_the_truth() {
    use senloc_core::classic::BiasMode;
    use senloc_sim::LocatorBias;
    let mut sc = appendix_a();
    sc.locate.bias = senloc_sim::BiasSpec::OffsetDeg(2.0);
    let sim = simulate(&sc, 1).unwrap();
    assert_eq!(sim.locator.bias, LocatorBias::TruthPlus(2f64.to_radians()));
    assert_eq!(
        sim.locator.bias_for(0.5),
        BiasMode::Given(0.5 + 2f64.to_radians())
    );
    let est = simulate(&appendix_a(), 1).unwrap();
    assert_eq!(est.locator.bias_for(0.5), BiasMode::Estimate);
    assert_eq!(est.locator.options_for(0.0).passes, 5);
    assert_eq!(est.locator.options_for(0.0).increment, 4);
}

#[test]
fn a_target_that_never_leaves_is_an_error() {
    let mut sc = appendix_a();
    sc.targets[0].speed = 0.0;
    let e = simulate(&sc, 1).unwrap_err().to_string();
    assert!(
        e.contains("T1") && e.contains("target[0].speed") && e.contains("field.range_m"),
        "{e}"
    );
}

#[test]
fn snr_follows_eq_36_and_the_noise_eq_35() {
    let mut sc = appendix_a();
    sc.noise.k = 0.002;
    sc.noise.sn_cpa = 9.0;
    // Off by default: no S/N, and the draws are the same either way.
    let plain = simulate(&sc, 4).unwrap();
    assert!(plain.reports.iter().all(|r| r.snr.is_none()));
    sc.noise.write_snr = true;
    let k1 = sc.noise.k1();
    assert!((k1 - 0.002 * 3.0).abs() < 1e-15);
    let sim = simulate(&sc, 4).unwrap();
    assert_eq!(sim.reports.len(), plain.reports.len());
    for (a, b) in sim.reports.iter().zip(&plain.reports) {
        assert_eq!((a.time, a.bearing_deg), (b.time, b.bearing_deg));
        let (_, d, _) = emission(&sc, a);
        // Eq. 36 with K2 = 0, D the 3-D distance at emission.
        let want = 9.0 / (d + 1.0).sqrt();
        let snr = a.snr.unwrap();
        assert!((snr - want).abs() < 1e-9 * want, "{snr} vs {want}");
    }
    // The observations hand the S/N on to the locator.
    let tracks = sim.locator_tracks();
    let data = sim.sensor_data("DR500", &tracks);
    assert!(data.passes[0].reports.iter().all(|o| o.snr().is_some()));
    // The bearing errors over K1 / S/N are standard normal (eq. 35): over 10 seeds, some
    // 1300 reports, the mean square is 1 within four standard errors (sqrt(2 / 1300)).
    let mut z2 = Vec::new();
    for seed in 0..10 {
        let sim = simulate(&sc, seed).unwrap();
        for r in &sim.reports {
            let (_, _, truth) = emission(&sc, r);
            let e = wrap_pi(r.bearing_deg.to_radians() - truth);
            z2.push((e / (k1 / r.snr.unwrap())).powi(2));
        }
    }
    let m = z2.iter().sum::<f64>() / z2.len() as f64;
    let tol = 4.0 * (2.0 / z2.len() as f64).sqrt();
    assert!(
        (m - 1.0).abs() < tol,
        "mean square {m} over {} reports",
        z2.len()
    );
}

#[test]
fn snr_must_read_back() {
    let mut sc = appendix_a();
    sc.noise.write_snr = true;
    sc.noise.sn_cpa = 1e13;
    let e = simulate(&sc, 1).unwrap_err().to_string();
    assert!(e.contains("noise.sn_cpa") && e.contains("1e12"), "{e}");
    sc.noise.write_snr = false;
    simulate(&sc, 1).unwrap();
}
