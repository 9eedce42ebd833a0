//! Table 1 of the 1975 report against our simulation: the printed values, the honest score
//! (to the printed digit, held as a floor: a cell brought to the print passes, a cell lost
//! fails), eq. 38, the iteration that does not settle, the doubted prints, the single runs
//! of the bins rows, ml's overruled bias and `--trust-bias`, the paired comparison of ml
//! with classic, and thread-count independence.

use senloc_sim::table1::{
    BiasCondition, CONDITIONS, Cell, Class, Construction, ErrorType, NPASS_SHOWN, Note, RowResult,
    TABLE1, TOLERANCES, Table1Error, Table1Result, Verdict, normal_cdf, paired_test, run_table1,
    run_table1_runs, score, to_csv, to_markdown, total_trials,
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

fn cell(run: u32, i: usize) -> &'static Cell {
    &row(run).cells[i]
}

/// Our single deterministic run of a cell (the value the score holds to the print).
fn single(run: u32, i: usize) -> f64 {
    cell(run, i).scored_value().expect("a single run")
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
    // Independent of the copy in printed.rs: summed from the scanned report's Table 1 (648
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
    // Every group of repeated runs: the first half +, the second - (examples/table1.toml).
    for (first, last) in [
        (2, 9),
        (14, 21),
        (22, 25),
        (26, 29),
        (30, 35),
        (36, 41),
        (42, 47),
    ] {
        let half = (last - first + 1) / 2;
        for run in first..=last {
            let a = TABLE1[run as usize - 1].amount;
            assert_eq!(a > 0.0, run < first + half, "run {run}");
        }
    }
}

#[test]
fn the_scenario_is_the_listings_and_the_appendixs() {
    // A report every 2.0 s reaches the listing's cap of 50 per sensor and target, so INC =
    // 1 + 50/4 = 13 ("IF NREP(NS,1)=50 THEN INC(1) WOULD BE 13"); the air at 0 C
    // ("temp = 0 degrees"), sound at 331.36 m/s; SPL updates per chain.
    use senloc_core::classic::{Update, locate_classic};
    use senloc_sim::simulate;
    use senloc_sim::table1::scenario;
    for cond in CONDITIONS {
        let sc = scenario(&TABLE1[0], cond).unwrap();
        assert_eq!(sc.field.freq_change_s, 2.0);
        assert_eq!(sc.field.temperature_c, 0.0);
        assert_eq!(sc.field.max_reports, 50);
        assert_eq!((sc.locate.passes, sc.locate.increment), (5, 4));
        let sim = simulate(&sc, 1).unwrap();
        assert!((sim.locator.sound_speed - 331.36).abs() < 1e-12);
        let tracks = sim.locator_tracks();
        for t in &sim.truth {
            let data = sim.sensor_data(&t.sensor, &tracks);
            let opts = sim.locator.options_for(0.0);
            assert_eq!(opts.update, Update::PerChain);
            let s = locate_classic(&data, &opts).unwrap();
            // T1 always gives 50 reports; the guessed T2 gives DR500 49 (INC 13 as well).
            assert_eq!(data.passes[0].reports.len(), 50, "{}", t.sensor);
            assert_eq!(s.increments, vec![13; cond.targets], "{}", t.sensor);
        }
    }
}

/// The one-target informative cells that agree with the print at each of [`TOLERANCES`]
/// (to the printed digit, 2%, 5%, 15%) today: a floor, not a pin. A change that brings
/// more cells to the print passes; raise the floor to the new counts and update [`MISSES`]
/// with it (`senloc paper table1`'s summary gives both: the headline's counts and the
/// cells off the printed digit).
const WITHIN_FLOOR: [usize; 4] = [162, 175, 175, 176];

#[test]
fn at_least_155_of_the_180_one_target_informative_cells_agree_to_the_printed_digit() {
    // The target, counted by the stated rule: within half a unit of the printed
    // value's last digit (no tolerance), the single deterministic run of SPL as the listing
    // runs it (per-chain update, triplets weighted by W2, 2.0 s, 50 reports, INC 13, 0 C,
    // first halves +).
    let s = score(table());
    assert_eq!(s.one_target.n, 180);
    assert_eq!(s.two_targets.n, 180);
    assert!(s.one_target.within[0] >= 155, "{:?}", s.one_target);
    for (k, (&got, &floor)) in s.one_target.within.iter().zip(&WITHIN_FLOOR).enumerate() {
        assert!(
            got >= floor,
            "within {}% of the print: {got} cells, fewer than today's {floor}: {:?}",
            TOLERANCES[k] * 100.0,
            s.one_target
        );
    }
    // Cells that hold by construction are apart: 12 of run 1, 96 of eq. 38, 48 "-".
    let cons: Vec<(usize, usize)> = s.construction.iter().map(|c| (c.n, c.holds)).collect();
    assert_eq!(cons, vec![(12, 12), (96, 96), (48, 48)]);
    assert_eq!(s.draws, 8 * 12);
    assert_eq!((s.bins_one_target.n, s.bins_two_targets.n), (42, 42));
}

/// The one-target informative cells that miss the printed digit today, with the tolerance
/// each meets (index into [`TOLERANCES`]: 1 = 2%, 2 = 5%, 3 = 15%; None beyond): the
/// floor each cell is held to, every other informative cell being held to the printed
/// digit. The four beyond 15% or near it are the 20-degree DR100 cells whose iteration
/// does not settle (runs 2, 9, 14, 21) and run 42's doubted 2.3; twelve more agree if the
/// printed value was cut rather than rounded (`Note::Cut`). A cell brought nearer the print
/// passes: take it off the list (or lower its tolerance) to hold it there.
const MISSES: [(u32, usize, Option<usize>); 18] = [
    (2, 3, None),
    (2, 4, Some(1)),
    (8, 3, Some(1)),
    (9, 3, None),
    (14, 3, None),
    (15, 4, Some(1)),
    (16, 3, Some(1)),
    (17, 0, Some(1)),
    (18, 0, Some(1)),
    (21, 3, Some(3)),
    (21, 4, Some(1)),
    (37, 1, Some(1)),
    (37, 4, Some(1)),
    (38, 5, Some(1)),
    (39, 1, Some(1)),
    (41, 1, Some(1)),
    (42, 4, None),
    (46, 0, Some(1)),
];

/// A tolerance index as a rank: 0 to the printed digit, up to one past the widest for a
/// cell that agrees at none.
fn rank(within: Option<usize>) -> usize {
    within.unwrap_or(TOLERANCES.len())
}

#[test]
fn no_one_target_cell_is_further_from_the_print_than_today() {
    // Every cell in MISSES may come nearer the print (or reach it); no cell outside MISSES
    // may miss the printed digit, and none in it may miss by more than it does today.
    for &(run, i, _) in &MISSES {
        assert_eq!(cell(run, i).class, Class::Informative, "run {run} cell {i}");
    }
    for r in &table().rows {
        for (i, c) in r.cells.iter().enumerate().take(6) {
            if c.class != Class::Informative {
                continue;
            }
            let run = r.row.run;
            let today = MISSES
                .iter()
                .find(|m| (m.0, m.1) == (run, i))
                .map_or(Some(0), |m| m.2);
            assert!(
                rank(c.within) <= rank(today),
                "run {run} cell {i}: within {:?} of the print, today {today:?} (index into \
                 TOLERANCES, None beyond)",
                c.within
            );
        }
    }
    // So every ΔV and ΔALA cell, and every ΔZ and ΔTEMP cell but the doubted one, is
    // within 2% of the print where SPL settles, and every bias-calculated ΔZ and ΔTEMP cell
    // but run 46 DR100 (0.652 printed 0.6: cut) to the printed digit.
}

#[test]
fn a_course_error_with_the_bias_calculated_rotates_the_answer_about_the_reference_point() {
    // 2 R sin(dA/2), R = |sensor - reference point|, the reference 2500 m before the
    // sensors: 43.7, 44.5, 47.0 m per degree (printed 43, 44, 47).
    for (k, &y) in [100.0f64, 500.0, 1000.0].iter().enumerate() {
        let r = 2500f64.hypot(y);
        for run in [14, 17, 18, 21] {
            let da = TABLE1[run as usize - 1].amount.abs().to_radians();
            let want = 2.0 * r * (da / 2.0).sin();
            let got = single(run, k);
            assert!(
                (got - want).abs() < 0.05,
                "run {run} DR{y}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn x_and_y_errors_move_the_answer_by_eq_38_and_are_not_scored() {
    // A translation of the whole track moves every bearing line with it: both locators
    // answer the true position shifted by (dX, dY). 0.1 m holds the base error of the
    // 100,000-bin bearings (under 3 cm in run 1).
    for e in [ErrorType::X, ErrorType::Y] {
        for (run, i, c) in cells_of(e) {
            let want = TABLE1[run as usize - 1].amount.abs();
            assert!((c.classic.mean - want).abs() <= 0.1, "run {run} cell {i}");
            assert!((c.ml.mean - want).abs() <= 0.1, "run {run} cell {i} ml");
            assert_eq!(c.class, Class::Construction(Construction::Eq38(want)));
            assert_eq!((c.agrees, c.within), (Some(true), None));
        }
    }
    for c in &row(1).cells {
        assert!(c.classic.mean < 0.03 && c.ml.mean < 0.03);
        assert_eq!(c.class, Class::Construction(Construction::NoError));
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
                assert_eq!(c.class, Class::Construction(Construction::NotPrinted));
            }
        }
    }
}

#[test]
fn the_20_degree_dr100_cells_do_not_settle_and_the_print_lies_on_the_cycle() {
    // Runs 2, 9, 14 and 21 at DR100 with the bias set, one target: the answer jumps with
    // NPASS (a cycle of about three passes), so the note says so with the numbers.
    for run in [2, 9, 14, 21] {
        let c = cell(run, 3);
        let seq = c.unsettled.as_ref().expect("not settled");
        assert_eq!(seq.len(), NPASS_SHOWN);
        assert!(c.notes.contains(&Note::NotSettled));
        let tail: Vec<f64> = seq[5..].iter().map(|v| v.unwrap()).collect();
        let (lo, hi) = tail
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi > 2.0 * lo, "run {run}: {seq:?}");
        // NPASS = 5 is the value the scenario runs.
        assert_eq!(seq[4], c.scored_value());
        // The same sensors at 500 and 1000 m settle.
        assert!(cell(run, 4).unsettled.is_none() && cell(run, 5).unsettled.is_none());
    }
    // The printed 96 (run 2) and 960 (run 14) are what SPL gives at NPASS = 4 and 10, the
    // phase of the cycle they print: within 2%.
    for (run, printed) in [(2, 96.0), (14, 960.0)] {
        let seq = cell(run, 3).unsettled.as_ref().unwrap();
        for npass in [4, 10] {
            let v = seq[npass - 1].unwrap();
            assert!(
                (v - printed).abs() <= 0.02 * printed,
                "run {run} NPASS {npass}: {v}"
            );
        }
    }
    // Every other one-target informative cell has settled.
    for r in &table().rows {
        for (i, c) in r.cells.iter().enumerate().take(6) {
            if c.unsettled.is_some() {
                assert!(
                    [2, 9, 14, 21].contains(&r.row.run) && i == 3,
                    "run {} cell {i}",
                    r.row.run
                );
            }
        }
    }
    let md = to_markdown(table());
    assert!(md.contains("SPL's iteration does not settle: the answer jumps with NPASS"));
}

#[test]
fn doubted_prints_are_marked_and_scored_as_printed() {
    // Runs 57-58 DR100 print 239 and 37 where 23.9 and 3.7 fit; run 42 DR500 prints 2.3.
    for (run, i, reading) in [(57, 3, Some(23.9)), (58, 3, Some(3.7)), (42, 4, None)] {
        let c = cell(run, i);
        let d = c.doubt.expect("doubted");
        assert!(c.notes.contains(&Note::Doubt));
        // Scored as printed: a miss at every tolerance.
        assert_eq!(c.within, None, "run {run}");
        assert_eq!(c.printed, TABLE1[run as usize - 1].printed_value(i));
        if let Some(v) = reading {
            assert_eq!(d.reading, format!("{v}?"));
            // Our single run meets the suspected reading within 2%.
            let ours = single(run, i);
            assert!((ours - v).abs() <= 0.02 * v, "run {run}: {ours}");
        }
    }
    let md = to_markdown(table());
    assert!(
        md.contains("239 (doubt: 23.9?)"),
        "doubt not beside the print"
    );
    assert!(md.contains("37 (doubt: 3.7?)"));
}

#[test]
fn runs_without_noise_are_single_deterministic_runs() {
    for r in &table().rows {
        let det = r.row.error != ErrorType::Noise;
        for c in &r.cells {
            assert_eq!(c.single.is_some(), det, "run {}", r.row.run);
        }
        // The bins runs have their Monte Carlo spread beside the single run.
        let bins = r.row.bins < 100_000 && det;
        assert_eq!(r.trials, if bins || !det { TRIALS } else { 1 });
    }
    // The single run has the clock at t = 0 and no noise: the seed does not move it.
    let other = run_table1_runs(&[48, 52, 57], 3, 99, &|| {}).unwrap();
    for r in &other.rows {
        for (i, c) in r.cells.iter().enumerate() {
            assert_eq!(c.single, cell(r.row.run, i).single, "run {} {i}", r.row.run);
        }
    }
}

#[test]
fn ml_marks_an_overruled_bias_and_trust_bias_gives_the_bias_set_comparison() {
    for run in 2..=9 {
        for i in [3, 4, 5, 9, 10, 11] {
            let c = cell(run, i);
            let s = c.single.unwrap();
            // The bearings overrule the wrong bias: ml's answer is no bias-set result.
            assert!(s.ml_overruled, "run {run} cell {i}");
            assert!(s.ml.unwrap() < 0.05, "run {run} cell {i}");
            // Taking the wrong bias as exact, ml is metres to hundreds of metres off, as
            // SPL is.
            let t = s.ml_trust.unwrap();
            assert!(
                t > 2.5 && c.ratio_trust.is_some(),
                "run {run} cell {i}: {t}"
            );
        }
    }
    // The true bias given, no error: nothing to overrule; trusting it changes nothing.
    for i in [3, 4, 5, 9, 10, 11] {
        let s = cell(1, i).single.unwrap();
        assert!(!s.ml_overruled);
        assert_eq!(s.ml_trust, s.ml);
    }
    // With the bias calculated there is no given bias and no --trust-bias column.
    for c in &row(4).cells[..3] {
        assert!(c.ml_trust.is_none() && c.single.unwrap().ml_trust.is_none());
    }
    let md = to_markdown(table());
    assert!(md.contains("| bias overruled |"));
    assert!(md.contains("## Bias set 1 target: ml with --trust-bias"));
}

#[test]
fn the_signs_and_sides_order_every_settled_pair_as_printed() {
    // The choices of examples/table1.toml: the first half of every group +, DR100 and
    // DR1000 south of the track, DR500 north. Each pair of the one-target bias-set column
    // is ordered as printed wherever SPL settles.
    for (a, b) in [
        (2, 9),
        (3, 8),
        (4, 7),
        (14, 21),
        (15, 20),
        (16, 19),
        (17, 18),
    ] {
        for i in 3..6 {
            if cell(a, i).unsettled.is_some() || cell(b, i).unsettled.is_some() {
                continue;
            }
            let (pa, pb) = (cell(a, i).printed.unwrap(), cell(b, i).printed.unwrap());
            let (ca, cb) = (single(a, i), single(b, i));
            assert_eq!(
                pa < pb,
                ca < cb,
                "runs {a}/{b} cell {i}: printed {pa}/{pb}, ours {ca}/{cb}"
            );
        }
    }
    // dZ: the + half is the larger at DR500 and DR1000, printed and ours.
    for (a, b) in [(30, 35), (31, 34)] {
        for i in [1, 2, 4, 5] {
            assert!(single(a, i) > single(b, i));
            assert!(cell(a, i).printed > cell(b, i).printed);
        }
    }
}

#[test]
fn notes_are_where_they_belong() {
    for r in &table().rows {
        for (i, c) in r.cells.iter().enumerate() {
            if c.notes.contains(&Note::TwoTargets) {
                assert!(i >= 6 && c.agrees == Some(false));
            }
            assert_eq!(c.notes.contains(&Note::NotSettled), c.unsettled.is_some());
            assert_eq!(c.notes.contains(&Note::Doubt), c.doubt.is_some());
            assert_eq!(
                c.notes.contains(&Note::HugeNoise),
                matches!(r.row.run, 13 | 56)
            );
            if c.notes.contains(&Note::Cut) {
                assert!(i < 6 && c.class == Class::Informative && c.agrees == Some(false));
            }
            // Every one-target miss is explained by a note, with its numbers.
            if i < 6 && c.class == Class::Informative && c.agrees == Some(false) {
                assert!(!c.notes.is_empty(), "run {} cell {i}", r.row.run);
            }
            assert_eq!(c.notes.contains(&Note::Unexplained), c.npass.is_some());
        }
    }
}

#[test]
fn the_table_is_rounded_not_cut_and_the_cells_that_agree_only_if_cut_are_noted() {
    // Rounding and cutting give the same digit for about half the cells; of the rest, a
    // table written by rounding agrees far more often rounded than cut.
    let s = score(table());
    let rc = s.round_or_cut;
    assert_eq!(rc.both + rc.rounded_only + rc.cut_only + rc.neither, 180);
    assert_eq!(rc.both + rc.rounded_only, s.one_target.within[0]);
    assert!(rc.rounded_only > 4 * rc.cut_only, "{rc:?}");
    let noted = table()
        .rows
        .iter()
        .flat_map(|r| r.cells.iter().take(6))
        .filter(|c| c.notes.contains(&Note::Cut))
        .count();
    assert_eq!(noted, rc.cut_only);
    // Run 17's DR100 with the bias calculated: 43.67 m, printed 43 (a cut 43.67).
    let c = cell(17, 0);
    assert!((c.scored_value().unwrap() - 43.67).abs() < 0.01);
    assert!(c.notes.contains(&Note::Cut));
}

#[test]
fn huge_noise_runs_are_pinned_statistically() {
    // OUR OWN reference means of classic and ml (told the sqrt(D + 1) noise model), from
    // 2000 trials with another seed (7), regenerated when issue 11 changed the scenario
    // (2.0 s, 0 C, mirrored field) and SPL's update, and when issue 26 weighted SPL's
    // triplets by W2 (the bias-calculated cells 0-2 and 6-8; the others are unchanged): a
    // check against drift, not against the print. The test's 100 trials have a standard error of sd / 10; 4 of them (plus the
    // reference's own, a fifth of that) bound a correct run with probability about 0.99994
    // per value, and catch a change of the noise model or of either locator by a fraction.
    // A regression pin: where a locator changes on purpose (its bias-calculated branch, as
    // issue 26 may), regenerate the table from `run_table1_runs(&[13, 56], 2000, 7, ..)`
    // (each cell's classic.mean, ml.mean and classic.sd) and say why in the commit.
    const REF: [(u32, usize, f64, f64, f64); 24] = [
        // (run, cell, classic mean, ml mean, classic sd)
        (13, 0, 2189.8, 18.8, 8444.3),
        (13, 1, 1569.1, 87.1, 4308.2),
        (13, 2, 2273.4, 211.7, 6881.9),
        (13, 3, 2225.9, 18.3, 12551.8),
        (13, 4, 1319.6, 69.0, 3241.9),
        (13, 5, 1765.3, 146.9, 4907.4),
        (13, 6, 1216.4, 17.8, 3733.0),
        (13, 7, 455.7, 70.9, 1143.9),
        (13, 8, 598.2, 120.1, 1612.5),
        (13, 9, 2078.0, 17.2, 21954.4),
        (13, 10, 645.6, 62.0, 7518.2),
        (13, 11, 673.8, 93.4, 4394.2),
        (56, 0, 2449.5, 19.1, 6584.8),
        (56, 1, 1958.7, 85.9, 14374.8),
        (56, 2, 2046.4, 207.1, 3688.2),
        (56, 3, 2020.3, 19.4, 5404.9),
        (56, 4, 1269.5, 69.8, 1962.4),
        (56, 5, 1737.5, 144.5, 3316.0),
        (56, 6, 1518.8, 17.7, 5252.2),
        (56, 7, 477.7, 71.4, 1626.2),
        (56, 8, 604.9, 113.4, 1465.9),
        (56, 9, 1493.1, 17.4, 5230.6),
        (56, 10, 997.2, 58.1, 17388.4),
        (56, 11, 565.6, 94.7, 1961.8),
    ];
    let n = 100;
    let t = run_table1_runs(&[13, 56], n, 1, &|| {}).unwrap();
    for (run, i, cl, ml, sd) in REF {
        let r = t.rows.iter().find(|r| r.row.run == run).unwrap();
        let c = &r.cells[i];
        assert!(c.notes.contains(&Note::HugeNoise));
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
    // Over the Monte Carlo rows the Holm-corrected paired test finds ml (as `senloc locate`
    // runs it) significantly worse in no cell.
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
            assert_eq!(
                c.test_trust.is_some(),
                CONDITIONS[i / 3].bias == BiasCondition::Set
            );
        }
    }
    // With the bias calculated in runs 2-9 both are at the 100,000 bins' floor: a bin is
    // 6.3 cm wide at 1000 m, and where one of them lands nearer by luck the other is within
    // a third of that.
    for run in 2..=9 {
        for c in &row(run).cells[..3] {
            assert!(
                c.ml.mean <= 0.05 && c.classic.mean <= 0.05,
                "run {run}: {c:?}"
            );
            assert!(c.ml.mean <= c.classic.mean + 0.02, "run {run}: {c:?}");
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
    // ml is significantly better in (nearly) every cell.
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
    // 50 runs without noise once (the 7 bins runs among them also twice as Monte Carlo),
    // and the 8 XK runs twice, under 4 conditions.
    assert_eq!(total_trials(2), 4 * (50 + 15 * 2));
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
