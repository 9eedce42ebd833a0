//! The report's Figure 4 and Runs #1 and #2 beside what senloc computes: eq. 13 against the
//! printed figure, and the straight tracks recovered from the runs' printed reports.

use senloc_core::angle::{bearing, wrap_pi};
use senloc_core::propagation::emission_time_leg;
use senloc_core::{Leg, Observation, Trajectory};
use senloc_sim::paper::{
    TrackUnknowns, fig4, findings, locate_run, locate_run_on, paper_sound_speed, recover_track,
    rounding_rms_deg, run1, run2,
};

#[test]
fn fig4_disagrees_in_exactly_two_cells() {
    let rows = fig4();
    assert_eq!(rows.len(), 10);
    let mut bad = Vec::new();
    for r in &rows {
        assert_eq!(r.cells.len(), 13);
        for c in &r.cells {
            if c.disagrees {
                eprintln!(
                    "beta {} V/C {}: printed {} eq. 13 {:.3}",
                    r.beta_deg, c.v_over_c, c.printed_deg, c.computed_deg
                );
                bad.push((r.beta_deg, c.v_over_c));
            } else {
                // Agreeing cells agree within rounding.
                assert!((c.computed_deg - c.printed_deg).abs() <= 0.5);
            }
        }
    }
    assert_eq!(bad, vec![(120.0, 0.9), (45.0, 0.5)]);
}

#[test]
fn fig4_hand_value() {
    // The text's example: beta 60, V/C 0.4, 23 degrees.
    let c = fig4()[5].cells[5];
    assert_eq!(c.v_over_c, 0.4);
    assert_eq!(c.printed_deg, 23.0);
    assert!((c.computed_deg - 23.413).abs() < 1e-3);
}

#[test]
fn runs_parse_and_locate() {
    for (run, n, cases) in [(run1(), 25, 3), (run2(), 7, 2)] {
        assert_eq!(run.reports.len(), n);
        assert_eq!(run.cases.len(), cases);
        assert!(run.reports.windows(2).all(|w| w[0].time < w[1].time));
        assert_eq!(run.track, run.fit.leg);
        for o in locate_run(&run).unwrap() {
            let p = &o.printed;
            assert!(o.x.is_finite() && o.y.is_finite() && o.bias_deg.is_finite());
            // The printed radial errors are distances from the truth, except in Run #2's
            // "bias set 0" table, whose Y0 and DIFFERENCE rows disagree by 2 m (see run2).
            let printed = (p.printed_x - run.truth.x).hypot(p.printed_y - run.truth.y);
            if run.name == "Run #2" && p.label == "bias set = 0 degrees" {
                let dy = run.truth.y - p.printed_y;
                assert!((dy - -13.37539).abs() < 1e-9);
                let from_difference_row = p.printed_x.hypot(-11.37539);
                assert!((from_difference_row - p.printed_radial_error).abs() < 1e-4);
            } else {
                assert!((printed - p.printed_radial_error).abs() < 1e-4, "{printed}");
            }
        }
        assert!(!findings(&run).unwrap().is_empty());
    }
}

/// Reports of a known straight track, with the exact delay, rounded to whole degrees.
fn rounded_reports(
    leg: &Leg,
    sensor: (f64, f64),
    bias_deg: f64,
    times: &[f64],
) -> Vec<Observation> {
    let c = paper_sound_speed();
    times
        .iter()
        .map(|&t| {
            let tau = emission_time_leg(leg, [sensor.0, sensor.1, 0.0], t, c).unwrap();
            let [x, y, _] = leg.position(tau);
            let b = bearing(sensor.0, sensor.1, x, y).to_degrees() + bias_deg;
            Observation::new(t, b.round().to_radians())
        })
        .collect()
}

#[test]
fn recover_track_finds_a_known_track_from_whole_degree_bearings() {
    // A truck at 9 m/s on course 284 degrees passing 80 m from the sensor at t = 50 s (the
    // sensor to the right of its course), the sensor's bias -25 degrees, 25 reports rounded
    // to whole degrees: the fit recovers the course, the distance and the time within the
    // rounding's reach, and its rms is about the rounding's 1/sqrt(12) degree.
    let sensor = (0.0, 100.0);
    let course = 284f64.to_radians();
    let (d, t_cpa) = (80.0, 50.0);
    // The point of closest approach, left of the course.
    let truth = Leg {
        course,
        speed: 9.0,
        x_ref: sensor.0 - d * course.cos(),
        y_ref: sensor.1 + d * course.sin(),
        t_ref: t_cpa,
        z: 0.0,
    };
    let times: Vec<f64> = (0..25).map(|k| 34.0 + 1.5 * k as f64).collect();
    let reports = rounded_reports(&truth, sensor, -25.0, &times);
    let start = Leg {
        course: 270f64.to_radians(),
        x_ref: 0.0,
        y_ref: 0.0,
        t_ref: 45.0,
        ..truth
    };
    for unknowns in [
        TrackUnknowns::SpeedHeld(9.0),
        TrackUnknowns::DistanceHeld(80.0),
    ] {
        let f = recover_track(
            &reports,
            sensor,
            (-25f64).to_radians(),
            unknowns,
            paper_sound_speed(),
            &start,
        )
        .unwrap();
        assert!((f.course_deg - 284.0).abs() < 0.5, "{f:?}");
        assert!((f.distance_m - d).abs() < 2.0, "{f:?}");
        assert!((f.speed - 9.0).abs() < 0.25, "{f:?}");
        assert!((f.t_cpa - t_cpa).abs() < 0.3, "{f:?}");
        assert!(f.rms_deg < 0.35 && f.max_abs_deg < 0.6, "{f:?}");
        // Turned due west it implies the bias less the course's 14 degrees from west.
        assert!(
            (f.bias_if_due_west_deg - (-25.0 + 14.0)).abs() < 0.5,
            "{f:?}"
        );
        let w = f.due_west(sensor);
        assert!((w.course - 270f64.to_radians()).abs() < 1e-12);
        let seen = |l: &Leg| bearing(sensor.0, sensor.1, l.x_ref, l.y_ref);
        assert!((wrap_pi(seen(&w) - seen(&f.leg)) - wrap_pi(w.course - f.leg.course)).abs() < 1e-9);
    }
}

#[test]
fn the_recovered_tracks_are_the_best_straight_ones() {
    // No start on a grid of courses, offsets and times finds a smaller misfit.
    for run in [run1(), run2()] {
        let sensor = (run.truth.x, run.truth.y);
        let bias = run.truth.bias_deg.to_radians();
        let v = run.fit.speed;
        for c in (0..360).step_by(30) {
            for off in [-200.0, -50.0, 50.0, 200.0] {
                for dt in [-10.0, 0.0, 10.0] {
                    let course = f64::from(c).to_radians();
                    let start = Leg {
                        course,
                        speed: v,
                        x_ref: sensor.0 + off * course.cos(),
                        y_ref: sensor.1 - off * course.sin(),
                        t_ref: run.fit.t_cpa + dt,
                        z: 0.0,
                    };
                    if let Ok(f) = recover_track(
                        &run.reports,
                        sensor,
                        bias,
                        TrackUnknowns::SpeedHeld(v),
                        paper_sound_speed(),
                        &start,
                    ) {
                        assert!(f.rms_deg >= run.fit.rms_deg - 1e-6, "{}: {f:?}", run.name);
                    }
                }
            }
        }
    }
}

#[test]
fn what_the_printed_reports_imply() {
    // Run #1: no straight track at 20 mph explains the 25 reports to the rounding (0.29
    // degrees rms): 3.3 degrees, as far as 9.9. It passes 87 m from the sensor.
    let r1 = run1();
    assert!((r1.fit.rms_deg - 3.27).abs() < 0.01, "{:?}", r1.fit);
    assert!((r1.fit.distance_m - 87.5).abs() < 0.5);
    assert!((r1.fit.course_deg - 289.2).abs() < 0.1);
    // Turned due west, as the printed frame has it, the same fit implies the bias that
    // SPL printed with the bias calculated (-5.30 degrees): within 0.6 degree.
    let printed = r1.cases[0].printed_alrot_deg;
    assert!((r1.fit.bias_if_due_west_deg - printed).abs() < 0.6);
    let west = locate_run_on(&r1, &r1.fit.due_west((0.0, 100.0))).unwrap();
    assert!((west[0].bias_deg - printed).abs() < 0.7, "{:?}", west[0]);
    // With the prose's -25 degrees the bias set -25 case lands 0.35 m from the truth,
    // 5.2 m from the printed point (4.9 m from the truth): the best of the three, as
    // printed. The bias calculated and set 0 printed points are reproduced on neither
    // track (over 40 m away).
    let on = locate_run(&r1).unwrap();
    assert!(on[2].radial_error < 1.0 && (on[2].from_printed - 5.2).abs() < 0.1);
    for o in on.iter().take(2).chain(west.iter().take(2)) {
        assert!(o.from_printed > 40.0, "{o:?}");
    }
    // Run #2: seven reports fit a straight track at 9 m/s to 1.5 degrees rms, but it passes
    // 39 ± 18 m from the sensor (the prose: 100 m); held at 100 m, it needs 23 ± 10 m/s.
    // Due west, they imply a bias of -21.5 ± 7.7 degrees: the printed estimate is -24.0.
    let r2 = run2();
    assert!((r2.fit.rms_deg - 1.46).abs() < 0.01, "{:?}", r2.fit);
    assert!((r2.fit.distance_m - 38.7).abs() < 0.5 && r2.fit.distance_sd_m > 10.0);
    let g = r2.fit_speed_free.unwrap();
    assert!((g.speed - 22.7).abs() < 0.5 && g.speed_sd > 5.0);
    let printed = r2.cases[0].printed_alrot_deg;
    assert!((r2.fit.bias_if_due_west_deg - printed).abs() < r2.fit.course_sd_deg);
}

#[test]
fn run_truths() {
    let (r1, r2) = (run1(), run2());
    assert_eq!(
        (r1.truth.x, r1.truth.y, r1.truth.bias_deg),
        (0.0, 100.0, -25.0)
    );
    assert_eq!(
        (r2.truth.x, r2.truth.y, r2.truth.bias_deg),
        (0.0, -100.0, 9.0)
    );
    assert_eq!(r1.truth.printed_real_alrot_deg, 0.0);
    assert!((r1.track.speed - 8.9408).abs() < 1e-12);
    assert_eq!(r2.track.speed, 9.0);
    assert!((rounding_rms_deg() - 0.288_675).abs() < 1e-6);
}
