//! The notes of Table 1: what a cell's numbers cannot show by themselves, said with the
//! numbers behind it.

use super::printed::{CONDITIONS, DISTANCES, Table1Row};
use super::score::{Class, cut_agrees, within};
use super::{Cell, NPASS_SHOWN};
use std::fmt::Write;

/// Why a cell carries a note.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Note {
    /// SPL's iteration does not settle in this deterministic cell: its answer jumps with
    /// NPASS, which the text does not give (the numbers are in [`Cell::unsettled`]).
    NotSettled,
    /// We doubt the printed value ([`Cell::doubt`]); the score takes it as printed.
    Doubt,
    /// A two-target cell that misses the printed digit: the second track is our guess.
    TwoTargets,
    /// Runs 13 and 56: the noise is so large that one printed draw says little.
    HugeNoise,
    /// A one-target cell off the printed digit that agrees if the printed value was cut
    /// rather than rounded (the table is rounded: see [`super::score::RoundOrCut`]).
    Cut,
    /// A one-target cell off the printed digit that no other note explains: how far, and
    /// what other NPASS give ([`Cell::npass`]).
    Unexplained,
}

/// Two-target cells.
pub const NOTE_T2: &str = "two targets: the report does not say where its second vehicle \
went. Ours (table1-two-targets.toml: a crossing track at right angles, 1000 m before the \
sensors) was read from the two-target cells under the earlier reconstruction (a report every \
2.5 s, 15 C, SPL updating once per pass) and is kept as it was, mirrored with the field, not \
re-fitted to the numbers since; these cells are counted apart and not in the headline. The \
printed two-target values are also erratic where the one-target ones are smooth: run 14 DR100 \
bias set 2961 m (one target 960), run 41 DR1000 bias set 2635 m (run 36: 1378), run 40 DR500 \
856 m (run 37: 602).";

/// Runs 13 and 56.
pub const NOTE_HUGE_NOISE: &str = "XK = 0.01 gives sigma = 0.5 rad (29 degrees) at 2500 m: \
one run's radial error spreads over hundreds of metres to kilometres (see our sd), so a \
single printed draw is no value to agree with; p% says where it falls among ours.";

/// The notes of cell `i` of `row`, in the order they are shown.
pub fn notes(row: &Table1Row, i: usize, cell: &Cell) -> Vec<Note> {
    let mut out = Vec::new();
    if cell.doubt.is_some() {
        out.push(Note::Doubt);
    }
    if cell.unsettled.is_some() {
        out.push(Note::NotSettled);
    }
    if matches!(row.run, 13 | 56) {
        out.push(Note::HugeNoise);
    }
    let scored = matches!(cell.class, Class::Informative | Class::BinsClock0);
    if CONDITIONS[i / 3].targets == 2 && scored && cell.agrees == Some(false) {
        out.push(Note::TwoTargets);
    }
    let cut = cell
        .scored_value()
        .and_then(|v| cut_agrees(v, cell.printed_text));
    if CONDITIONS[i / 3].targets == 1
        && cell.class == Class::Informative
        && cell.agrees == Some(false)
        && cut == Some(true)
    {
        out.push(Note::Cut);
    }
    out
}

fn where_(row: &Table1Row, i: usize) -> String {
    format!(
        "run {} ({} {}) DR{}, {}",
        row.run,
        row.error.label(),
        row.printed_amount,
        DISTANCES[i % 3],
        CONDITIONS[i / 3].label()
    )
}

fn metres(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| {
        if v >= 100.0 {
            format!("{v:.0}")
        } else {
            format!("{v:.1}")
        }
    })
}

/// Radial errors after NPASS = 1, 2, ... as a list ("-" where SPL gave none).
fn metres_list(seq: &[Option<f64>]) -> String {
    seq.iter()
        .map(|&v| metres(v))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The text of `note` on cell `i` of `row`.
pub fn text(note: Note, row: &Table1Row, i: usize, cell: &Cell) -> String {
    match note {
        Note::NotSettled => not_settled(row, i, cell),
        Note::Doubt => cell.doubt.map_or(String::new(), |d| {
            let reading = if d.reading == "?" {
                String::new()
            } else {
                format!(" (reading {})", d.reading)
            };
            format!(
                "{}: printed {}, doubted{reading}: {}. Scored as printed.",
                where_(row, i),
                cell.printed_text,
                d.why
            )
        }),
        Note::TwoTargets => NOTE_T2.into(),
        Note::HugeNoise => NOTE_HUGE_NOISE.into(),
        Note::Unexplained => unexplained(row, i, cell),
        Note::Cut => format!(
            "{}: printed {}, ours {:.3}, which gives the print if cut to its last digit rather              than rounded. The listing prints each radial error to five decimals (FORMAT              F12.5), so the table's digits were written by hand; most cells are plainly              rounded (see the score), so this one is scored as a miss.",
            where_(row, i),
            cell.printed_text,
            cell.scored_value().unwrap_or(f64::NAN)
        ),
    }
}

fn not_settled(row: &Table1Row, i: usize, cell: &Cell) -> String {
    let seq = cell.unsettled.as_deref().unwrap_or(&[]);
    let step = cell.single.map_or(0.0, |s| s.classic_last_step);
    // The last half of the sequence tells a slow approach from a jumping one.
    let tail: Vec<f64> = seq[seq.len() / 2..].iter().flatten().copied().collect();
    let lo = tail.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = tail.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let jumps = tail.len() >= 2 && hi - lo > 0.1 * hi;
    let mut s = format!(
        "{}: SPL's iteration {}. Its position still moves {} m in its last pass, and the \
         radial error after NPASS = 1..{NPASS_SHOWN} passes is {} m{}",
        where_(row, i),
        if jumps {
            "does not settle: the answer jumps with NPASS"
        } else {
            "settles only slowly"
        },
        metres(Some(step)),
        metres_list(seq),
        if seq.first().is_some_and(Option::is_none) {
            " (\"-\": with the bias estimated, SPL here runs at least 2 passes)"
        } else {
            ""
        }
    );
    s.push_str(". ");
    s.push_str(&npass_text(seq, cell.printed_text));
    s
}

/// A miss no other note explains: the numbers, settled, and what NPASS would give.
fn unexplained(row: &Table1Row, i: usize, cell: &Cell) -> String {
    let seq = cell.npass.as_deref().unwrap_or(&[]);
    let v = cell.scored_value().unwrap_or(f64::NAN);
    let step = cell.single.map_or(0.0, |s| s.classic_last_step);
    let off = cell.printed.map_or(String::new(), |p| {
        format!(" ({:+.1}% of the print)", 100.0 * (v - p) / p)
    });
    let mut s = format!(
        "{}: printed {}, ours {v:.2}{off}, and settled (its last pass moves {} m). No reading \
         tried explains it (nor does cutting the print); the radial error after NPASS = \
         1..{NPASS_SHOWN} passes is {} m. ",
        where_(row, i),
        cell.printed_text,
        metres(Some(step)),
        metres_list(seq)
    );
    s.push_str(&npass_text(seq, cell.printed_text));
    s
}

/// Which NPASS give the printed value to its digit, or within 10% of it (the text gives
/// no NPASS).
fn npass_text(seq: &[Option<f64>], printed_text: &str) -> String {
    let mut s = String::from("The text does not give NPASS (the scenario says 5); ");
    let Ok(p) = printed_text.parse::<f64>() else {
        s.push_str("nothing is printed here.");
        return s;
    };
    let passes = |keep: &dyn Fn(f64) -> bool| -> Vec<String> {
        seq.iter()
            .enumerate()
            .filter(|(_, v)| v.is_some_and(keep))
            .map(|(k, _)| (k + 1).to_string())
            .collect()
    };
    let digit = passes(&|v| within(v, printed_text) == Some(0));
    let near = passes(&|v| (v - p).abs() <= 0.1 * p);
    if !digit.is_empty() {
        let _ = write!(
            s,
            "the printed {printed_text} to its digit at NPASS = {}.",
            digit.join(", ")
        );
    } else if near.is_empty() {
        let _ = write!(
            s,
            "no NPASS up to {NPASS_SHOWN} comes within 10% of the printed {p}."
        );
    } else {
        let _ = write!(
            s,
            "none to the printed digit; within 10% of the printed {p} at NPASS = {}.",
            near.join(", ")
        );
    }
    s
}
