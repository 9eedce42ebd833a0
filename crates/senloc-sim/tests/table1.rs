//! Table 1 of the 1975 report against our simulation: the printed values, eq. 38, the rules
//! of agreement, the paired comparison of ml with classic, and thread-count independence.

use senloc_sim::table1::{
    BiasCondition, CONDITIONS, Cell, ErrorType, NOTE_HUGE_NOISE, NOTE_MISPRINT, NOTE_T2, RowResult,
    TABLE1, Table1Error, Table1Result, Verdict, normal_cdf, paired_test, run_table1,
    run_table1_runs, to_csv, total_trials,
};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// Trials per Monte Carlo cell in the shared table: enough for the paired tests to tell the
/// locators apart where they differ by 20% or more, few enough that the whole table takes
/// about a second.
const TRIALS: usize = 40;

fn table() -> &'static Table1Result {
    static T: OnceLock<Table1Result> = OnceLock::new();
    T.get_or_init(|| run_table1(TRIALS, 1, &|| {}).expect("Table 1 runs"))
}

fn row(run: u32) -> &'static RowResult {
    &table().rows[run as usize - 1]
}

fn cells_of(error: ErrorType) -> impl Iterator<Item = (u32, usize, &'static Cell)> {
    table()
        .rows
        .iter()
        .filter(move |r| r.row.error == error)
        .flat_map(|r| {
            r.cells
                .iter()
                .enumerate()
                .map(move |(i, c)| (r.row.run, i, c))
        })
}

#[test]
fn the_printed_table_is_the_reports() {
    // Independent of the copy in table1.rs: summed from the scanned report's Table 1 (648
    // numbers and 48 dashes in 58 rows of 12 cells).
    let mut sum = 0.0;
    let (mut numbers, mut dashes) = (0, 0);
    for (k, r) in TABLE1.iter().enumerate() {
        assert_eq!(r.run as usize, k + 1);
        for (i, p) in r.printed.iter().enumerate() {
            match r.printed_value(i) {
                Some(v) => {
                    sum += v;
                    numbers += 1;
                }
                None => {
                    assert_eq!(*p, "-");
                    dashes += 1;
                    // Only the bias-calculated cells of runs 2-9 are left blank.
                    assert!((2..=9).contains(&r.run), "run {}", r.run);
                    assert_eq!(CONDITIONS[i / 3].bias, BiasCondition::Calculated);
                }
            }
        }
    }
    assert_eq!((numbers, dashes), (648, 48));
    assert!((sum - 148_468.9).abs() < 1e-6, "sum {sum}");
    // A few cells by hand.
    assert_eq!(TABLE1[13].printed[9], "2961");
    assert_eq!(TABLE1[16].printed[11], "8.8");
    assert_eq!(TABLE1[55].printed[2], "5284");
    assert_eq!(TABLE1[56].printed[3], "239");
    // The inputs of appendix A: 100,000 bins in runs 1-47, 256 in 53-58.
    for r in &TABLE1 {
        let bins = match r.run {
            1..=47 => 100_000,
            48..=52 => r.amount as u64,
            _ => 256,
        };
        assert_eq!(r.bins, bins, "run {}", r.run);
    }
}

#[test]
fn x_and_y_errors_move_the_answer_by_eq_38() {
    // A translation of the whole track moves every bearing line with it: both locators
    // answer the true position shifted by (dX, dY). 0.1 m holds the base error of the
    // 100,000-bin bearings (under 3 cm in run 1).
    for e in [ErrorType::X, ErrorType::Y] {
        for (run, i, c) in cells_of(e) {
            let want = TABLE1[run as usize - 1].amount.abs();
            assert!((c.classic.mean - want).abs() <= 0.1, "run {run} cell {i}");
            assert!((c.ml.mean - want).abs() <= 0.1, "run {run} cell {i} ml");
            assert_eq!(c.agrees, Some(true));
            assert_eq!(c.printed, Some(want));
        }
    }
    for c in &row(1).cells {
        assert!(c.classic.mean < 0.03 && c.ml.mean < 0.03);
    }
}

#[test]
fn a_calculated_bias_absorbs_the_noise_mean() {
    // "In the cases where the bias was calculated, it was calculated correctly": XMEAN =
    // BIAS leaves the answer at the bins' floor for both locators.
    for run in 2..=9 {
        for (i, c) in row(run).cells.iter().enumerate() {
            if CONDITIONS[i / 3].bias == BiasCondition::Calculated {
                assert!(
                    c.classic.mean < 0.1 && c.ml.mean < 0.1,
                    "run {run} cell {i}"
                );
            }
        }
    }
}

#[test]
fn course_and_speed_with_one_target_agree_within_15_percent() {
    for e in [ErrorType::Course, ErrorType::Speed] {
        for (run, i, c) in cells_of(e) {
            let one_target = i < 6;
            if one_target && !(run == 14 && i == 3) {
                // 15%: the requirement; all but one cell are within 5%.
                assert_eq!(c.agrees, Some(true), "run {run} cell {i}: {c:?}");
            }
            if c.agrees == Some(false) {
                assert!(
                    c.note.is_some(),
                    "run {run} cell {i} misses without a reason"
                );
            }
        }
    }
    // With the bias calculated a course error rotates the track about the reference point,
    // 2500 m before the sensors: 2 R sin(dA/2), R = |sensor - reference|.
    for (k, &y) in [100.0f64, 500.0, 1000.0].iter().enumerate() {
        let r = 2500f64.hypot(y);
        for run in [14, 17] {
            let da = TABLE1[run as usize - 1].amount.abs().to_radians();
            let want = 2.0 * r * (da / 2.0).sin();
            let got = row(run).cells[k].classic.mean;
            assert!(
                (got - want).abs() < 0.05,
                "run {run} DR{y}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn altitude_and_temperature_agree_within_a_factor_of_2() {
    for e in [ErrorType::Z, ErrorType::Temperature] {
        for (run, i, c) in cells_of(e) {
            assert_eq!(c.agrees, Some(true), "run {run} cell {i}: {c:?}");
            // The one-target cells are much closer than the rule: within 20%, but for run
            // 42 DR500 with the bias set (3.15 against 2.3, where runs 43-47 agree).
            if i < 6 {
                let p = c.printed.unwrap();
                let tol = if (run, i) == (42, 4) { 0.4 } else { 0.2 };
                assert!((c.classic.mean - p).abs() <= tol * p, "run {run} cell {i}");
            }
        }
    }
}

#[test]
fn bias_set_agrees_within_25_percent_away_from_the_track() {
    for run in (2..=9).chain([57, 58]) {
        for (i, c) in row(run).cells.iter().enumerate() {
            if CONDITIONS[i / 3].bias != BiasCondition::Set {
                continue;
            }
            if i == 4 || i == 5 {
                // DR500 and DR1000, one target: within 5% of the printed values (runs 57-58,
                // Monte Carlo means against a single printed draw, within 7%).
                let p = c.printed.unwrap();
                let tol = if run >= 57 { 0.07 } else { 0.05 };
                assert!((c.classic.mean - p).abs() <= tol * p, "run {run} cell {i}");
            }
            if c.agrees == Some(false) {
                assert!(
                    c.note.is_some(),
                    "run {run} cell {i} misses without a reason"
                );
            }
        }
    }
    // Runs 57-58 print 239 and 37 at DR100: read as 23.9 and 3.7 (see NOTE_MISPRINT).
    for (run, read) in [(57, 23.9), (58, 3.7)] {
        let c = &row(run).cells[3];
        assert_eq!(c.note, Some(NOTE_MISPRINT));
        assert!((c.classic.mean - read).abs() <= 0.25 * read, "run {run}");
    }
}

/// Whether the pairs of runs `(a, b)` are ordered, at each one-target bias-set sensor, as
/// the printed pair is.
fn ordered_as_printed(a: u32, b: u32) {
    for i in 3..6 {
        let (pa, pb) = (
            TABLE1[a as usize - 1].printed_value(i).unwrap(),
            TABLE1[b as usize - 1].printed_value(i).unwrap(),
        );
        let (ca, cb) = (row(a).cells[i].classic.mean, row(b).cells[i].classic.mean);
        assert_eq!(
            pa < pb,
            ca < cb,
            "runs {a}/{b} cell {i}: printed {pa}/{pb}, ours {ca}/{cb}"
        );
    }
}

#[test]
fn the_signs_and_sides_order_every_pair_as_printed() {
    // The choices of examples/table1.toml: runs 2-5 +BIAS, 14-17 -dALA, DR500 south.
    for (a, b) in [
        (2, 9),
        (3, 8),
        (4, 7),
        (14, 21),
        (15, 20),
        (16, 19),
        (17, 18),
    ] {
        ordered_as_printed(a, b);
    }
    // dZ: the + half is the larger at DR500 and DR1000, printed and ours.
    for (a, b) in [(30, 35), (31, 34)] {
        for i in [1, 2, 4, 5] {
            assert!(row(a).cells[i].classic.mean > row(b).cells[i].classic.mean);
            assert!(
                TABLE1[a as usize - 1].printed_value(i) > TABLE1[b as usize - 1].printed_value(i)
            );
        }
    }
}

#[test]
fn every_miss_has_a_reason() {
    for r in &table().rows {
        for (i, c) in r.cells.iter().enumerate() {
            if c.agrees == Some(false) {
                assert!(c.note.is_some(), "run {} cell {i}", r.row.run);
            }
            if c.note == Some(NOTE_T2) {
                assert!(i >= 6);
            }
        }
    }
    for run in [13, 56] {
        assert!(
            row(run)
                .cells
                .iter()
                .all(|c| c.note == Some(NOTE_HUGE_NOISE))
        );
    }
}

/// Our classic value of each deterministic cell that misses its rule, pinned to 1%: the
/// runs are deterministic, so only a change of the simulator or of SPL moves them, and 1%
/// lets through numerical changes (an emission-time tolerance, summation order) but not a
/// changed algorithm.
const PINNED: [(u32, usize, f64); 52] = [
    (2, 3, 203.32),
    (3, 3, 103.19),
    (3, 9, 115.46),
    (4, 3, 33.10),
    (4, 9, 35.94),
    (5, 9, 3.53),
    (7, 3, 34.21),
    (7, 9, 29.58),
    (7, 10, 81.23),
    (8, 3, 115.43),
    (8, 9, 73.11),
    (8, 10, 194.49),
    (9, 9, 203.19),
    (9, 10, 458.97),
    (14, 3, 1172.32),
    (14, 8, 914.52),
    (14, 9, 1167.99),
    (14, 10, 507.92),
    (14, 11, 1264.62),
    (15, 8, 394.94),
    (15, 10, 275.76),
    (16, 9, 245.67),
    (16, 10, 139.15),
    (17, 6, 42.93),
    (17, 7, 35.10),
    (17, 9, 43.15),
    (17, 10, 28.44),
    (17, 11, 6.76),
    (18, 10, 29.28),
    (18, 11, 12.26),
    (19, 9, 142.80),
    (19, 10, 151.03),
    (19, 11, 197.18),
    (20, 6, 302.17),
    (20, 7, 322.70),
    (20, 9, 321.84),
    (20, 10, 333.67),
    (21, 6, 545.97),
    (21, 9, 1332.07),
    (21, 10, 928.79),
    (36, 7, 985.99),
    (36, 10, 975.58),
    (37, 7, 494.08),
    (37, 10, 489.21),
    (38, 7, 246.90),
    (38, 10, 244.49),
    (39, 10, 252.70),
    (40, 7, 485.55),
    (40, 10, 473.64),
    (41, 7, 886.86),
    (41, 10, 871.37),
    (41, 11, 1190.38),
];

#[test]
fn deterministic_misses_are_pinned() {
    let mut misses = Vec::new();
    for r in table().rows.iter().filter(|r| r.trials == 1) {
        for (i, c) in r.cells.iter().enumerate() {
            if c.agrees == Some(false) {
                misses.push((r.row.run, i));
            }
        }
    }
    let pinned: Vec<(u32, usize)> = PINNED.iter().map(|p| (p.0, p.1)).collect();
    assert_eq!(misses, pinned, "the cells that miss their rule changed");
    for &(run, i, v) in &PINNED {
        let got = row(run).cells[i].classic.mean;
        assert!(
            (got - v).abs() <= 0.01 * v,
            "run {run} cell {i}: {got} vs {v}"
        );
    }
}

#[test]
fn huge_noise_runs_are_pinned_statistically() {
    // Reference means of classic and ml (told the sqrt(D + 1) noise model) from 2000
    // trials with another seed (7). The test's
    // 100 trials have a standard error of sd / 10; 4 of them (plus the reference's own, a
    // fifth of that) bound a correct run with probability about 0.99994 per value, and
    // catch a change of the noise model or of either locator by a fraction of it.
    const REF: [(u32, usize, f64, f64, f64); 24] = [
        // (run, cell, classic mean, ml mean, classic sd)
        (13, 0, 750.2, 30.6, 638.8),
        (13, 1, 727.1, 95.5, 474.3),
        (13, 2, 1219.7, 229.7, 751.1),
        (13, 3, 843.7, 39.4, 1081.3),
        (13, 4, 847.6, 76.4, 634.0),
        (13, 5, 1078.2, 159.9, 715.3),
        (13, 6, 584.6, 20.1, 357.0),
        (13, 7, 433.1, 78.5, 245.2),
        (13, 8, 454.1, 127.1, 272.9),
        (13, 9, 515.6, 19.2, 347.2),
        (13, 10, 278.7, 68.0, 164.5),
        (13, 11, 258.8, 103.4, 160.8),
        (56, 0, 757.5, 28.3, 708.0),
        (56, 1, 738.0, 93.8, 493.1),
        (56, 2, 1184.0, 228.2, 719.7),
        (56, 3, 833.5, 44.5, 926.2),
        (56, 4, 853.0, 77.9, 601.3),
        (56, 5, 1089.1, 163.6, 739.7),
        (56, 6, 590.4, 20.8, 354.1),
        (56, 7, 424.7, 77.5, 238.3),
        (56, 8, 446.2, 122.3, 266.7),
        (56, 9, 515.8, 19.2, 364.6),
        (56, 10, 280.8, 65.0, 172.4),
        (56, 11, 263.2, 103.0, 161.5),
    ];
    let n = 100;
    let t = run_table1_runs(&[13, 56], n, 1, &|| {}).unwrap();
    for (run, i, cl, ml, sd) in REF {
        let r = t.rows.iter().find(|r| r.row.run == run).unwrap();
        let c = &r.cells[i];
        assert_eq!(c.note, Some(NOTE_HUGE_NOISE));
        let se = (c.classic.sd / (n as f64).sqrt()).hypot(sd / 2000f64.sqrt());
        assert!(
            (c.classic.mean - cl).abs() <= 4.0 * se,
            "run {run} cell {i}: {c:?}"
        );
        let se_ml = c.ml.sd / (n as f64).sqrt() * 1.05;
        assert!(
            (c.ml.mean - ml).abs() <= 4.0 * se_ml,
            "run {run} cell {i} ml: {c:?}"
        );
        // ml is far better under huge noise: its mean error is under half classic's.
        assert!(
            c.ml.mean < c.classic.mean / 2.0,
            "run {run} cell {i}: {c:?}"
        );
    }
}

#[test]
fn ml_is_no_worse_than_classic_in_any_row_with_noise_bins_or_bias() {
    // Requirement 3 over the Monte Carlo rows: the Holm-corrected paired test finds ml
    // significantly worse in no cell.
    for r in table().rows.iter().filter(|r| r.row.is_monte_carlo()) {
        for (i, c) in r.cells.iter().enumerate() {
            let t = c.test.expect("a Monte Carlo cell has a paired test");
            assert_ne!(
                t.verdict,
                Verdict::Worse,
                "run {} cell {i}: ml worse, ratio {:?}",
                r.row.run,
                c.ratio
            );
        }
    }
    // The deterministic bias rows (2-9) run once, so ml's error is compared outright. With
    // the bias calculated both are at the 100,000 bins' floor (a few cm at most); with it
    // set wrong, ml tests the bias against the bearings, overrules it, and is within 5 cm
    // of the truth where SPL, which takes it as exact, is metres to hundreds of metres off.
    for run in 2..=9 {
        for (i, c) in row(run).cells.iter().enumerate() {
            match CONDITIONS[i / 3].bias {
                BiasCondition::Calculated => {
                    assert!(
                        c.ml.mean <= c.classic.mean + 0.01,
                        "run {run} cell {i}: {c:?}"
                    )
                }
                BiasCondition::Set => {
                    assert!(
                        c.classic.mean > 2.5 && c.ml.mean < 0.05,
                        "run {run} cell {i}: {c:?}"
                    )
                }
            }
        }
    }
    // The coarse bins (runs 48-52: 1024 down to 64 bins per circle) are where least squares
    // counts one quantisation error many times; the binned likelihood makes ml
    // significantly better in most of their cells, with the bias set or not.
    let (mut better, mut n) = (0, 0);
    for run in 48..=52 {
        for c in &row(run).cells {
            n += 1;
            better += usize::from(c.test.unwrap().verdict == Verdict::Better);
        }
    }
    assert!(better * 4 >= n * 3, "{better} of {n}");
    // Where the noise is large enough to matter (XK >= 0.001) and the bias is estimated,
    // ml is significantly better in (nearly) every cell; at 40 trials 33 of the 36.
    let (mut better, mut n) = (0, 0);
    for run in [11, 12, 13, 54, 55, 56] {
        for (i, c) in row(run).cells.iter().enumerate() {
            if CONDITIONS[i / 3].bias == BiasCondition::Calculated {
                n += 1;
                if c.test.unwrap().verdict == Verdict::Better {
                    better += 1;
                }
            }
        }
    }
    assert!(better >= 30, "{better} of {n}");
}

#[test]
fn the_paired_test_by_hand() {
    // Ten pairs, ml smaller in all: W+ = 0, mean 27.5, variance 10 * 11 * 21 / 24 = 96.25,
    // z = (0 - 27.5 + 0.5) / 9.811 = -2.752, P = 0.00296.
    let classic: Vec<Option<f64>> = (1..=10).map(|k| Some(10.0 + k as f64)).collect();
    let ml: Vec<Option<f64>> = (1..=10).map(|k| Some(10.0 - 0.1 * k as f64)).collect();
    let t = paired_test(&classic, &ml);
    assert_eq!((t.n, t.ml_smaller), (10, 10));
    assert!((t.p_ml_better - 0.00296).abs() < 2e-5, "{t:?}");
    assert!(t.p_ml_worse > 0.99);
    assert_eq!(t.verdict, Verdict::Better);
    // A failed ml fit is the largest difference in classic's favour; ties drop out.
    let mut ml2 = ml.clone();
    ml2[0] = None;
    let t2 = paired_test(&classic, &ml2);
    assert_eq!((t2.n, t2.ml_smaller), (10, 9));
    let t3 = paired_test(&classic, &classic);
    assert_eq!((t3.n, t3.verdict), (0, Verdict::TooFew));
    // The normal distribution function at known points.
    assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
    assert!((normal_cdf(1.959964) - 0.975).abs() < 1e-6);
    assert!((normal_cdf(-3.0) - 0.001349898).abs() < 1e-7);
}

#[test]
fn the_numbers_do_not_depend_on_the_thread_count() {
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_table1(3, 9, &|| {}).unwrap())
    };
    let (a, b) = (on(1), on(2));
    // The CSV prints every number in full (shortest round-trip form).
    assert_eq!(to_csv(&a), to_csv(&b));
}

#[test]
fn ticks_once_per_trial_and_bad_counts_are_errors() {
    let n = AtomicU64::new(0);
    let tick = || {
        n.fetch_add(1, Ordering::Relaxed);
    };
    run_table1(2, 1, &tick).unwrap();
    assert_eq!(n.load(Ordering::Relaxed), total_trials(2));
    // 43 deterministic runs once and 15 Monte Carlo runs twice, under 4 conditions.
    assert_eq!(total_trials(2), 4 * (43 + 15 * 2));
    assert!(matches!(
        run_table1(0, 1, &|| {}),
        Err(Table1Error::NoTrials(0))
    ));
    assert!(matches!(
        run_table1_runs(&[59], 1, 1, &|| {}),
        Err(Table1Error::UnknownRun(59))
    ));
}

#[test]
fn figure_data() {
    use senloc_sim::table1::{FIGURES, figure_csv};
    let t = table();
    // Rows per figure: its runs x 12 cells.
    for (fig, runs) in [
        (16, 10),
        (17, 8),
        (18, 8),
        (19, 6),
        (20, 6),
        (21, 6),
        (22, 5),
    ] {
        let text = figure_csv(t, fig).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("figure,error_type,amount,condition,distance,printed,classic,ml,classic_sd,ml_sd")
        );
        assert_eq!(lines.count(), runs * 12, "figure {fig}");
        assert!(FIGURES.iter().any(|f| f.0 == fig));
    }
    assert!(figure_csv(t, 15).is_none());
    let f19 = figure_csv(t, 19).unwrap();
    assert!(
        f19.contains("\n19,ΔZ,100,bias calculated 1 target,100,13.4,"),
        "{f19}"
    );
}
