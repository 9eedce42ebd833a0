//! Table 1 as Markdown and CSV, its summary in words, and the data of Figures 16-22.

use super::notes;
use super::printed::{BiasCondition, CONDITIONS, DISTANCES, ErrorType, FINE_BINS, Table1Row};
use super::score::{self, Class, Construction, TOLERANCES};
use super::stats::{Stat, TEST_LEVEL, Verdict};
use super::{Cell, RowResult, Table1Result};
use std::fmt::Write;

/// Figures 16-22: which runs each plots (the error against the radial error).
pub const FIGURES: [(u32, ErrorType, &str); 7] = [
    (16, ErrorType::Bias, "bias"),
    (17, ErrorType::Noise, "K (Gaussian noise)"),
    (18, ErrorType::Course, "course"),
    (19, ErrorType::Z, "altitude"),
    (20, ErrorType::Speed, "velocity"),
    (21, ErrorType::Temperature, "temperature"),
    (22, ErrorType::Bins, "number of bearing bins"),
];

/// The choices behind the numbers, for the table's header.
pub const CHOICES: &str = "\
Choices (each written, with the text behind it, in examples/table1.toml and
table1-two-targets.toml):
- SPL updates the bias mean and the position at the end of every chain, as the listing's
  lines 00068-00077 stand (senloc-core classic/spl.rs); NPASS 5, M 4 (the listing's example:
  NREP = 50 gives INC = 13); each triplet's bias enters the mean with W2, its middle
  report's ENTER-adjusted weight (the cross-reference's weight sum, line 00057, names W2
  alone).
- a report at most every 2.0 s (FREQ(1)), so each sensor reaches the listing's cap of 50
  reports per target and INC = 1 + 50/4 = 13, the listing's own example; DELTA 0.5 s,
  FREQ(2) 5 s, RANGE 3000 m; the air at 0 C (appendix A: \"temp = 0 degrees\").
- target east at 50 m/s, 200 m up, through the reference point (0, 0) at t = 0, 2500 m before
  the sensors' closest approach (runs 14-21 and 36-41 imply it);
- DR100 and DR1000 south of the track, DR500 north; in every group of repeated runs the
  first half is +, the second - (BIAS, dALA, dX, dY, dZ, dV, dTEMP alike);
- second target (a guess, kept from the earlier reconstruction, mirrored with the field):
  south along x = 1500 through (1500, 2500) at t = 0, crossing the first track 1000 m before
  the sensors;
- BIAS with the bias calculated is the noise mean XMEAN (listing line 37); with the bias set
  SPL is given the true bias + BIAS; XK rows: sigma = XK sqrt(D + 1) (SNCPA = 1);
- runs without noise were single deterministic runs in 1975 and are run once; the bins runs
  (48-52, 57-58) so with the clock at t = 0, as SIMULATE starts it, and beside that as Monte
  Carlo trials, like the XK runs: each trial its own random stream and a random clock phase,
  U(0, FREQ(1)) added to every target's t_ref.
- ml: senloc_core::ml::locate_ml on the same reports, sampled track and sound speed, told
  the sensors' bins (it then maximises the binned reports' exact likelihood) and, with the
  bias set, given classic's bias, which it tests against the bearings as `senloc locate`
  does: where the bearings put the bias elsewhere at the 0.1% level, ml estimates it, and the
  cell says \"bias overruled\" (no bias-set result). The --trust-bias tables give ml the
  bias as exact, as classic takes it: the bias-set comparison.";

fn num(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn opt_num(v: Option<f64>) -> String {
    v.map_or("failed".into(), num)
}

fn stat_text(s: &Stat, mc: bool) -> String {
    let mut t = if mc {
        format!("{} ± {}", num(s.mean), num(s.sd))
    } else {
        num(s.mean)
    };
    if s.failed > 0 {
        let _ = write!(t, " ({} failed)", s.failed);
    }
    t
}

/// A cell's notes as text, in order.
fn note_texts(r: &RowResult, i: usize) -> Vec<String> {
    let c = &r.cells[i];
    c.notes
        .iter()
        .map(|&n| notes::text(n, &r.row, i, c))
        .collect()
}

/// The notes of a result, numbered in order of first appearance.
fn numbered_notes(res: &Table1Result) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in &res.rows {
        for i in 0..r.cells.len() {
            for t in note_texts(r, i) {
                if !out.contains(&t) {
                    out.push(t);
                }
            }
        }
    }
    out
}

/// The agreement mark of a cell: `✓` to the printed digit, `~2%`/`~5%`/`~15%` within that
/// tolerance, `✗` beyond; `(c)` for a cell that holds by construction.
fn mark(c: &Cell) -> String {
    match c.class {
        Class::Informative | Class::BinsClock0 => match c.within {
            Some(0) => " ✓".into(),
            Some(k) => format!(" ~{:.0}%", 100.0 * TOLERANCES[k]),
            None => " ✗".into(),
        },
        Class::Construction(_) => {
            if c.agrees == Some(true) {
                " (c)".into()
            } else {
                " ✗ (c)".into()
            }
        }
        Class::Draw => String::new(),
    }
}

fn verdict_mark(v: Verdict) -> &'static str {
    match v {
        Verdict::Better => " +",
        Verdict::NoDifference => " =",
        Verdict::Worse => " −",
        Verdict::TooFew => " ?",
    }
}

fn printed_text(c: &Cell) -> String {
    let mut p = c.printed_text.to_string();
    if let Some(d) = c.doubt {
        let _ = write!(p, " (doubt: {})", d.reading);
    }
    if let Some(pc) = c.printed_percentile {
        let _ = write!(p, " ({:.0}p%)", 100.0 * pc);
    }
    p
}

/// Classic's text: the single run, the Monte Carlo statistics, or both (`single [MC ...]`).
fn classic_text(r: &RowResult, c: &Cell) -> String {
    let mc = r.row.is_monte_carlo();
    match (c.single, mc) {
        (Some(s), true) => format!(
            "{} [MC {}]",
            opt_num(s.classic),
            stat_text(&c.classic, true)
        ),
        (Some(s), false) => opt_num(s.classic),
        (None, _) => stat_text(&c.classic, mc),
    }
}

/// ml's text (a given bias tested): "bias overruled" where it overruled the given bias.
fn ml_text(r: &RowResult, c: &Cell, set: bool) -> String {
    let mc = r.row.is_monte_carlo();
    let n = c.classic.ok + c.classic.failed;
    let mc_text = || {
        if set && c.ml_overruled == n && n > 0 {
            "bias overruled".to_string()
        } else if set && c.ml_overruled > 0 {
            format!(
                "{} (overruled in {}/{n})",
                stat_text(&c.ml, true),
                c.ml_overruled
            )
        } else {
            stat_text(&c.ml, true)
        }
    };
    let single_text = |s: &super::Single| {
        if set && s.ml_overruled {
            "bias overruled".to_string()
        } else {
            opt_num(s.ml)
        }
    };
    match (c.single, mc) {
        (Some(s), true) => format!("{} [MC {}]", single_text(&s), mc_text()),
        (Some(s), false) => single_text(&s),
        (None, _) => mc_text(),
    }
}

fn trust_text(r: &RowResult, c: &Cell) -> String {
    let mc = r.row.is_monte_carlo();
    let stat = c.ml_trust.as_ref().map_or("-".into(), |s| stat_text(s, mc));
    match (c.single, mc) {
        (Some(s), true) => format!("{} [MC {stat}]", opt_num(s.ml_trust)),
        (Some(s), false) => opt_num(s.ml_trust),
        (None, _) => stat,
    }
}

fn amount_text(row: &Table1Row) -> String {
    if row.error == ErrorType::None {
        "-".to_string()
    } else if row.error == ErrorType::Noise || row.error == ErrorType::Bins {
        row.printed_amount.to_string()
    } else {
        format!("{:+} {}", row.amount, row.error.unit())
    }
}

/// Table 1 as Markdown: the score, one table per condition (and for the bias-set ones a
/// second with ml told to trust the bias), each cell's printed value, classic, ml and
/// ml/classic, agreement marks, and the notes.
pub fn to_markdown(res: &Table1Result) -> String {
    let notes = numbered_notes(res);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Table 1: error analysis of the Sensor Position Locator (NSWC/WOL/TR 76-8, appendix A)\n\n\
         Radial error (m) of each sensor's estimate: printed / classic (the 1975 SPL) / ml \
         (maximum likelihood) / ml ÷ classic. Runs without noise were single deterministic runs \
         in 1975 and are run once (the bins runs 48-52 and 57-58 with the clock at t = 0); \
         Monte Carlo runs (XK, and the bins runs) show mean ± sd over {} trials (seed {}), in \
         brackets beside the single run where there is one. The printed values of the XK runs \
         are single draws, and `p%` is where the printed value falls among our classic trials. \
         In the Monte Carlo cells ml is compared with classic by one-sided Wilcoxon \
         signed-rank tests on the paired per-trial radial errors, Holm-corrected over the \
         table's cells at family level {}: `+` ml significantly better, `=` no significant \
         difference, `−` ml significantly worse. Marks on classic: `✓` to the printed digit, \
         `~2%` `~5%` `~15%` within that tolerance, `✗` beyond (scored cells); `(c)` holds by \
         construction (not counted); `[n]` the notes.\n\n{CHOICES}\n",
        res.trials, res.seed, TEST_LEVEL
    );
    out.push_str("\n## Score\n\n");
    out.push_str(&score_text(res));
    out.push('\n');
    for (ci, cond) in CONDITIONS.iter().enumerate() {
        let set = cond.bias == BiasCondition::Set;
        let mut title = cond.label();
        title[..1].make_ascii_uppercase();
        table(&mut out, res, &notes, ci, &title, false);
        if set {
            table(
                &mut out,
                res,
                &notes,
                ci,
                &format!("{title}: ml with --trust-bias"),
                true,
            );
        }
    }
    out.push_str("\n## Notes\n\n");
    for (k, n) in notes.iter().enumerate() {
        let _ = writeln!(out, "{}. {n}", k + 1);
    }
    out.push_str("\n## Summary\n\n");
    let _ = writeln!(out, "{}", summary(res));
    out
}

fn table(
    out: &mut String,
    res: &Table1Result,
    notes: &[String],
    ci: usize,
    title: &str,
    trust: bool,
) {
    let set = CONDITIONS[ci].bias == BiasCondition::Set;
    let _ = writeln!(out, "\n## {title}\n");
    if trust {
        out.push_str(
            "ml given the bias as exact (`senloc locate --bias DEG --trust-bias`), as SPL \
             takes it.\n\n",
        );
    }
    out.push_str("| run | error | amount | trials |");
    let ml_head = if trust { "ml trust" } else { "ml" };
    for d in DISTANCES {
        let _ = write!(out, " DR{d} printed | classic | {ml_head} | ml/cl |");
    }
    out.push_str("\n|---|---|---|---|");
    out.push_str(&"---|---|---|---|".repeat(DISTANCES.len()));
    out.push('\n');
    for r in &res.rows {
        let _ = write!(
            out,
            "| {} | {} | {} | {} |",
            r.row.run,
            r.row.error.label(),
            amount_text(&r.row),
            r.trials
        );
        for d in 0..DISTANCES.len() {
            let i = ci * 3 + d;
            let c = &r.cells[i];
            let mut cl = classic_text(r, c);
            cl.push_str(&mark(c));
            for t in note_texts(r, i) {
                let k = notes.iter().position(|x| *x == t).unwrap_or(0) + 1;
                let _ = write!(cl, " [{k}]");
            }
            let (ml, ratio, test) = if trust {
                (trust_text(r, c), c.ratio_trust, c.test_trust)
            } else {
                (ml_text(r, c, set), c.ratio, c.test)
            };
            let mut ratio = ratio.map_or("-".to_string(), |x| format!("{x:.2}"));
            if let Some(t) = &test {
                ratio.push_str(verdict_mark(t.verdict));
            }
            let _ = write!(out, " {} | {cl} | {ml} | {ratio} |", printed_text(c));
        }
        out.push('\n');
    }
}

/// The score in words: the rule, the headline, the other counts.
fn score_text(res: &Table1Result) -> String {
    let s = score::score(res);
    let mut out = String::from(
        "Rule: a scored cell agrees at tolerance t when our classic value (the single \
         deterministic run) lies within half a unit of the printed value's last digit plus t \
         times the printed value; t = 0 is \"to the printed digit\". Scored: the informative \
         cells, those of runs whose outcome depends on the 1975 program's details (BIAS with \
         the bias set, runs 2-9; dALA 14-21; dZ 30-35; dV 36-41; dTEMP 42-47), deterministic, \
         printed numbers only, doubtful prints taken as printed.\n\n",
    );
    let _ = writeln!(
        out,
        "- **One target (the headline): {}.**",
        s.one_target.describe()
    );
    let rc = s.round_or_cut;
    let _ = writeln!(
        out,
        "- Rounded, not cut: the listing prints each radial error to five decimals (OUTPUT: \
         `FORMAT (1H,10X,12HRADIAL ERROR,8X,F12.5)`), so the table's digits were written by \
         hand and its FORMAT statements cannot say how. The cells do: of the {} one-target \
         cells, {} give the print only if ours is rounded, {} only if it is cut, {} either \
         way and {} neither; so the table is rounded and scored so, and the {} that agree only \
         if cut are marked in the notes.",
        s.one_target.n, rc.rounded_only, rc.cut_only, rc.both, rc.neither, rc.cut_only
    );
    let _ = writeln!(
        out,
        "- Two targets (the second track is our guess; not in the headline): {}.",
        s.two_targets.describe()
    );
    let _ = writeln!(
        out,
        "- Bins runs at clock t = 0 (48-52, 57-58; scored apart: where each report falls in \
         its bin depends on the clock's phase, which the text does not give): one target {}; \
         two targets {}.",
        s.bins_one_target.describe(),
        s.bins_two_targets.describe()
    );
    let cons: Vec<String> = s
        .construction
        .iter()
        .map(|c| {
            format!(
                "{}: {} cells, ours within {} m of the construction in {}",
                c.what.label(),
                c.n,
                Construction::TOLERANCE_M,
                c.holds
            )
        })
        .collect();
    let _ = writeln!(
        out,
        "- Hold by construction, listed apart and not counted as agreement: {}.",
        cons.join("; ")
    );
    let _ = writeln!(
        out,
        "- Single printed draws of the XK runs (10-13, 53-56), not scored: {} cells (see p%).",
        s.draws
    );
    out
}

/// The one-target informative cells that miss the printed digit, with the numbers.
fn one_target_misses(res: &Table1Result) -> Vec<String> {
    let mut out = Vec::new();
    for r in &res.rows {
        for (i, c) in r.cells.iter().enumerate().take(6) {
            if c.class == Class::Informative && c.within != Some(0) {
                let tol = c.within.map_or("beyond 15%".into(), |k| {
                    format!("within {:.0}%", 100.0 * TOLERANCES[k])
                });
                let mut t = format!(
                    "run {} {} DR{} printed {} ours {} ({tol})",
                    r.row.run,
                    if i < 3 { "calc" } else { "set" },
                    DISTANCES[i % 3],
                    c.printed_text,
                    opt_num(c.scored_value())
                );
                if c.unsettled.is_some() {
                    t.push_str(", not settled");
                }
                if c.doubt.is_some() {
                    t.push_str(", print doubted");
                }
                if c.notes.contains(&notes::Note::Cut) {
                    t.push_str(", agrees if cut");
                }
                out.push(t);
            }
        }
    }
    out
}

/// Counts of agreement and of the ml-classic comparison, in words.
pub fn summary(res: &Table1Result) -> String {
    let mut s = score_text(res);
    let misses = one_target_misses(res);
    if !misses.is_empty() {
        let _ = writeln!(
            s,
            "\nOne-target informative cells off the printed digit ({}): {}.",
            misses.len(),
            misses.join("; ")
        );
    }
    for (trust, label) in [(false, "ml"), (true, "ml --trust-bias (bias-set cells)")] {
        let (mut better, mut same, mut worse, mut few) = (0, 0, 0, 0);
        let mut worse_cells = Vec::new();
        for r in &res.rows {
            for (i, c) in r.cells.iter().enumerate() {
                let (t, ratio) = if trust {
                    (c.test_trust, c.ratio_trust)
                } else {
                    (c.test, c.ratio)
                };
                let Some(t) = t else { continue };
                match t.verdict {
                    Verdict::Better => better += 1,
                    Verdict::NoDifference => same += 1,
                    Verdict::Worse => {
                        worse += 1;
                        worse_cells.push(format!(
                            "run {} {} DR{} (ratio {}, p = {:.2e})",
                            r.row.run,
                            CONDITIONS[i / 3].label(),
                            DISTANCES[i % 3],
                            ratio.map_or("-".into(), |x| format!("{x:.2}")),
                            t.p_ml_worse
                        ));
                    }
                    Verdict::TooFew => few += 1,
                }
            }
        }
        let _ = write!(
            s,
            "\n{label} against classic in the Monte Carlo cells (one-sided signed-rank tests, \
             Holm-corrected at family level {TEST_LEVEL}): {better} better, {same} no \
             significant difference, {worse} worse, {few} with too few differing trials."
        );
        if !worse_cells.is_empty() {
            let _ = write!(s, " Worse in: {}.", worse_cells.join("; "));
        }
    }
    // Where ml overruled the given bias in the single runs, and what trusting it gives.
    let (mut overruled, mut set_cells) = (0, 0);
    let mut by_distance = Vec::new();
    for (d, dist) in DISTANCES.iter().enumerate() {
        let ratios: Vec<f64> = res
            .rows
            .iter()
            .filter(|r| r.row.error == ErrorType::Bias && r.row.bins == FINE_BINS)
            .flat_map(|r| [&r.cells[3 + d], &r.cells[9 + d]])
            .filter_map(|c| c.ratio_trust)
            .collect();
        if let (Some(lo), Some(hi)) = (
            ratios.iter().copied().reduce(f64::min),
            ratios.iter().copied().reduce(f64::max),
        ) {
            by_distance.push(format!("DR{dist} {lo:.2}-{hi:.2}"));
        }
    }
    for r in &res.rows {
        for (i, c) in r.cells.iter().enumerate() {
            if CONDITIONS[i / 3].bias == BiasCondition::Set {
                if let Some(sg) = c.single {
                    set_cells += 1;
                    overruled += usize::from(sg.ml_overruled);
                }
            }
        }
    }
    let _ = write!(
        s,
        "\nml overruled the given bias in {overruled} of the {set_cells} deterministic \
         bias-set cells (marked \"bias overruled\": no bias-set result)."
    );
    if !by_distance.is_empty() {
        let _ = write!(
            s,
            "\nml --trust-bias / classic with the bias set wrong (runs 2-9, one run each): {}.",
            by_distance.join(", ")
        );
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| format!("{x}"))
}

/// Table 1 as CSV, one line per cell. The columns up to `note` are those of earlier
/// versions; `agrees` is now "to the printed digit" for scored cells and "holds" for cells
/// that hold by construction, and `rule` describes the cell's class.
pub fn to_csv(res: &Table1Result) -> String {
    let mut out = String::from(
        "run,error_type,printed_amount,amount,bins,condition,bias,targets,distance,trials,\
         printed,classic,classic_sd,classic_failed,ml,ml_sd,ml_failed,ml_over_classic,\
         test_pairs,p_ml_worse,p_ml_better,verdict,printed_percentile,rule,agrees,note,\
         printed_text,printed_doubt,class,within_tolerance,classic_single,classic_last_step,\
         ml_single,ml_single_overruled,ml_overruled,ml_trust,ml_trust_sd,ml_trust_failed,\
         ml_trust_single,ml_trust_over_classic,trust_verdict,npass_errors\n",
    );
    for r in &res.rows {
        for (i, c) in r.cells.iter().enumerate() {
            let cond = CONDITIONS[i / 3];
            let t = c.test.as_ref();
            let sg = c.single;
            let tr = c.ml_trust.as_ref();
            let fields = [
                r.row.run.to_string(),
                r.row.error.label().to_string(),
                r.row.printed_amount.to_string(),
                r.row.amount.to_string(),
                r.row.bins.to_string(),
                cond.label(),
                match cond.bias {
                    BiasCondition::Calculated => "calculated".into(),
                    BiasCondition::Set => "set".into(),
                },
                cond.targets.to_string(),
                DISTANCES[i % 3].to_string(),
                r.trials.to_string(),
                csv_num(c.printed),
                csv_num(Some(c.classic.mean)),
                csv_num(Some(c.classic.sd)),
                c.classic.failed.to_string(),
                csv_num(Some(c.ml.mean)),
                csv_num(Some(c.ml.sd)),
                c.ml.failed.to_string(),
                csv_num(c.ratio),
                t.map_or(String::new(), |t| t.n.to_string()),
                csv_num(t.map(|t| t.p_ml_worse)),
                csv_num(t.map(|t| t.p_ml_better)),
                t.map_or(String::new(), |t| t.verdict.label().to_string()),
                csv_num(c.printed_percentile),
                c.class.describe(),
                c.agrees.map_or(String::new(), |a| a.to_string()),
                note_texts(r, i).join(" | "),
                c.printed_text.to_string(),
                c.doubt.map_or(String::new(), |d| d.reading.to_string()),
                c.class.label().to_string(),
                c.within
                    .map_or(String::new(), |k| TOLERANCES[k].to_string()),
                csv_num(sg.and_then(|s| s.classic)),
                csv_num(sg.map(|s| s.classic_last_step)),
                csv_num(sg.and_then(|s| s.ml)),
                sg.map_or(String::new(), |s| s.ml_overruled.to_string()),
                c.ml_overruled.to_string(),
                csv_num(tr.map(|s| s.mean)),
                csv_num(tr.map(|s| s.sd)),
                tr.map_or(String::new(), |s| s.failed.to_string()),
                csv_num(sg.and_then(|s| s.ml_trust)),
                csv_num(c.ratio_trust),
                c.test_trust
                    .map_or(String::new(), |t| t.verdict.label().to_string()),
                c.unsettled.as_ref().map_or(String::new(), |v| {
                    v.iter().map(|&e| csv_num(e)).collect::<Vec<_>>().join(";")
                }),
            ];
            let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
            let _ = writeln!(out, "{}", line.join(","));
        }
    }
    out
}

/// The data of Figure `figure` (16-22) as CSV: error amount against radial error, one line
/// per run, condition and distance; `None` for another number.
///
/// Figures 16 and 17 take the 100,000-bin runs (2-9, 10-13) and also the 256-bin runs of
/// the same error (57-58, 53-56), told apart by `error_type` ("BIAS 256 bins").
pub fn figure_csv(res: &Table1Result, figure: u32) -> Option<String> {
    let &(_, error, _) = FIGURES.iter().find(|f| f.0 == figure)?;
    let mut out = String::from(
        "figure,error_type,amount,condition,distance,printed,classic,ml,classic_sd,ml_sd\n",
    );
    for r in res.rows.iter().filter(|r| r.row.error == error) {
        let label = if error != ErrorType::Bins && r.row.bins != FINE_BINS {
            format!("{} {} bins", error.label(), r.row.bins)
        } else {
            error.label().to_string()
        };
        for (i, c) in r.cells.iter().enumerate() {
            let _ = writeln!(
                out,
                "{figure},{},{},{},{},{},{},{},{},{}",
                csv_field(&label),
                r.row.amount,
                CONDITIONS[i / 3].label(),
                DISTANCES[i % 3],
                csv_num(c.printed),
                csv_num(Some(c.classic.mean)),
                csv_num(Some(c.ml.mean)),
                csv_num(Some(c.classic.sd)),
                csv_num(Some(c.ml.sd)),
            );
        }
    }
    Some(out)
}
