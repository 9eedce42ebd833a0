//! The report's Figure 4 and Runs #1 and #2 beside what senloc computes.

use senloc_sim::paper::{fig4, locate_run, run1, run2};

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
        eprintln!(
            "{}: assumed track course {:.0} speed {:.4} CPA at t = {:.3} s",
            run.name,
            run.track.course.to_degrees(),
            run.track.speed,
            run.track.t_ref
        );
        for o in locate_run(&run).unwrap() {
            let p = &o.printed;
            eprintln!(
                "{} / {}: ours ({:.2}, {:.2}) bias {:.2} deg, {:.2} m off; printed ({:.2}, \
                 {:.2}) ALROT {:.2}, {:.2} m",
                run.name,
                p.label,
                o.x,
                o.y,
                o.bias_deg,
                o.radial_error,
                p.printed_x,
                p.printed_y,
                p.printed_alrot_deg,
                p.printed_radial_error
            );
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
    }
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
}
