//! The honest score of Table 1: which cells can say anything about the reconstruction,
//! the rule they are held to, and the counts.
//!
//! The rule: a scored cell agrees at tolerance `t` when our classic value lies within half
//! a unit of the printed value's last digit plus `t` times the printed value, for `t` in
//! [`TOLERANCES`] (0 is "to the printed digit"). Only informative cells are scored: the
//! runs whose outcome depends on the 1975 program's details (BIAS with the bias set, dALA,
//! dV, dZ, dTEMP), run deterministically as in 1975, against printed numbers. Cells that
//! hold by construction (no error, dX/dY by eq. 38, the "-" of a calculated bias) are
//! listed apart and never counted as agreement; the noise runs' cells are single printed
//! draws and are placed among our trials instead (p%). One and two targets are counted
//! apart: the second track is our guess, so the two-target count says little about SPL.

use super::Table1Result;
use super::printed::{BiasCondition, CONDITIONS, ErrorType, Table1Row};

/// The tolerances, as fractions of the printed value, at which agreement is counted.
pub const TOLERANCES: [f64; 4] = [0.0, 0.02, 0.05, 0.15];

/// What holds by construction in a cell, whatever the locator's details.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Construction {
    /// Run 1: no error, so the answer is the truth (within the 100,000 bins' floor).
    NoError,
    /// dX, dY: the answer moves with the track by the displacement (eq. 38), here in m.
    Eq38(f64),
    /// Printed "-": with the bias calculated, a BIAS error is the noise mean, which the
    /// estimated bias absorbs ("it was calculated correctly").
    NotPrinted,
}

impl Construction {
    /// The value the construction gives (m).
    pub fn expected(self) -> f64 {
        match self {
            Construction::Eq38(d) => d,
            Construction::NoError | Construction::NotPrinted => 0.0,
        }
    }

    /// How far from [`Construction::expected`] the construction check allows (m): the
    /// 100,000 bins' floor (under 3 cm in run 1).
    pub const TOLERANCE_M: f64 = 0.1;

    pub fn label(self) -> &'static str {
        match self {
            Construction::NoError => "run 1 (no error)",
            Construction::Eq38(_) => "dX, dY (eq. 38)",
            Construction::NotPrinted => "\"-\" (bias calculated absorbs BIAS)",
        }
    }
}

/// How a cell is counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Class {
    /// Scored, and in the headline where one target: runs 2-9 (bias set), 14-21, 30-47.
    Informative,
    /// Scored apart: the bins runs (48-52, 57-58), run once with the clock at t = 0. Where
    /// each report falls inside its bin depends on the clock's phase to a fraction of
    /// DELTA, which the text does not give, so a match to the digit would be luck.
    BinsClock0,
    /// Holds by construction: listed apart, never counted as agreement.
    Construction(Construction),
    /// A single printed draw of a noise run (10-13, 53-56): not scored.
    Draw,
}

impl Class {
    pub fn label(self) -> &'static str {
        match self {
            Class::Informative => "informative",
            Class::BinsClock0 => "bins clock 0",
            Class::Construction(_) => "by construction",
            Class::Draw => "single draw",
        }
    }

    /// The rule in words, for the CSV.
    pub fn describe(self) -> String {
        match self {
            Class::Informative | Class::BinsClock0 => {
                "half a unit of the printed digit + 0/2/5/15% of printed".into()
            }
            Class::Construction(c) => format!(
                "{} m by construction ({}), within {} m; not counted",
                c.expected(),
                c.label(),
                Construction::TOLERANCE_M
            ),
            Class::Draw => "single printed draw; not scored".into(),
        }
    }
}

/// The class of cell `cell` (0..12) of `row`.
pub fn class(row: &Table1Row, cell: usize) -> Class {
    let cond = CONDITIONS[cell / 3];
    match row.error {
        ErrorType::None => Class::Construction(Construction::NoError),
        ErrorType::X | ErrorType::Y => Class::Construction(Construction::Eq38(row.amount.abs())),
        ErrorType::Noise => Class::Draw,
        _ if row.bins < super::FINE_BINS => Class::BinsClock0,
        ErrorType::Bias if cond.bias == BiasCondition::Calculated => {
            Class::Construction(Construction::NotPrinted)
        }
        _ => Class::Informative,
    }
}

/// Half a unit of the last digit of a printed number: 0.5 for "63", 0.05 for "4.0".
pub fn half_unit(printed: &str) -> f64 {
    let decimals = printed.split_once('.').map_or(0, |(_, f)| f.len());
    0.5 * 10f64.powi(-(decimals as i32))
}

/// The index into [`TOLERANCES`] of the smallest tolerance at which `value` agrees with
/// the printed text, `None` when it agrees at none (or `printed` is no number).
pub fn within(value: f64, printed: &str) -> Option<usize> {
    let p: f64 = printed.parse().ok()?;
    let d = (value - p).abs();
    TOLERANCES
        .iter()
        .position(|&t| d <= half_unit(printed) + t * p.abs())
}

/// Whether `value`, cut (toward zero) at the printed value's last digit rather than
/// rounded, gives the printed value; `None` when `printed` is no number.
///
/// The listing prints each radial error with five decimals (OUTPUT, `625 FORMAT (1H,10X,
/// 12HRADIAL ERROR,8X,F12.5)`), so the table's two to four digits were written from those
/// by hand, and the FORMAT statements cannot say whether they were rounded or cut: the
/// cells do ([`RoundOrCut`]).
pub fn cut_agrees(value: f64, printed: &str) -> Option<bool> {
    let p: f64 = printed.parse().ok()?;
    let decimals = printed.split_once('.').map_or(0, |(_, f)| f.len());
    let scale = 10f64.powi(decimals as i32);
    // A value printed as 4.0 may be 3.9999999 in binary: a nanounit of slack.
    let cut = (value.abs() * scale + 1e-9).floor() / scale;
    Some((cut - p.abs()).abs() < 0.5 / scale)
}

/// The one-target informative cells by how their printed value is reached from ours:
/// rounded (the score's rule), cut, both or neither. Cells that agree only if rounded
/// outnumber those that agree only if cut where the table was rounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RoundOrCut {
    pub both: usize,
    pub rounded_only: usize,
    pub cut_only: usize,
    pub neither: usize,
}

/// Counts of agreement at each tolerance over a set of scored cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tally {
    /// Cells scored.
    pub n: usize,
    /// Cells agreeing at each of [`TOLERANCES`] (cumulative: within 5% includes 2%).
    pub within: [usize; 4],
}

impl Tally {
    pub(crate) fn add(&mut self, level: Option<usize>) {
        self.n += 1;
        if let Some(k) = level {
            for w in &mut self.within[k..] {
                *w += 1;
            }
        }
    }

    /// "162 of 180 to the printed digit, 175 within 2%, ..." .
    pub fn describe(&self) -> String {
        format!(
            "{} of {} to the printed digit, {} within 2%, {} within 5%, {} within 15%",
            self.within[0], self.n, self.within[1], self.within[2], self.within[3]
        )
    }
}

/// A class of cells that hold by construction: how many, and in how many ours does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstructionTally {
    pub what: Construction,
    pub n: usize,
    /// Cells where our classic value is within [`Construction::TOLERANCE_M`] of it.
    pub holds: usize,
}

/// The whole table's score.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// Informative cells, one target: the headline.
    pub one_target: Tally,
    /// Informative cells, two targets (the second track is our guess).
    pub two_targets: Tally,
    /// The bins runs at clock 0, one and two targets.
    pub bins_one_target: Tally,
    pub bins_two_targets: Tally,
    /// Cells that hold by construction, by kind.
    pub construction: Vec<ConstructionTally>,
    /// Single printed draws (noise runs), not scored.
    pub draws: usize,
    /// The one-target informative cells, rounded against cut.
    pub round_or_cut: RoundOrCut,
}

/// Counts every cell of `res` by its class.
pub fn score(res: &Table1Result) -> Score {
    let mut s = Score {
        one_target: Tally::default(),
        two_targets: Tally::default(),
        bins_one_target: Tally::default(),
        bins_two_targets: Tally::default(),
        construction: Vec::new(),
        draws: 0,
        round_or_cut: RoundOrCut::default(),
    };
    let kinds = [
        Construction::NoError,
        Construction::Eq38(0.0),
        Construction::NotPrinted,
    ];
    let mut cons: Vec<ConstructionTally> = kinds
        .iter()
        .map(|&what| ConstructionTally {
            what,
            n: 0,
            holds: 0,
        })
        .collect();
    for r in &res.rows {
        for (i, c) in r.cells.iter().enumerate() {
            let two = CONDITIONS[i / 3].targets == 2;
            match c.class {
                Class::Informative if two => s.two_targets.add(c.within),
                Class::Informative => {
                    s.one_target.add(c.within);
                    if let Some(v) = c.scored_value() {
                        let rounded = c.within == Some(0);
                        let rc = &mut s.round_or_cut;
                        match (rounded, cut_agrees(v, c.printed_text) == Some(true)) {
                            (true, true) => rc.both += 1,
                            (true, false) => rc.rounded_only += 1,
                            (false, true) => rc.cut_only += 1,
                            (false, false) => rc.neither += 1,
                        }
                    }
                }
                Class::BinsClock0 if two => s.bins_two_targets.add(c.within),
                Class::BinsClock0 => s.bins_one_target.add(c.within),
                Class::Construction(k) => {
                    let slot = kinds
                        .iter()
                        .position(|x| std::mem::discriminant(x) == std::mem::discriminant(&k))
                        .unwrap_or(0);
                    cons[slot].n += 1;
                    cons[slot].holds += usize::from(c.agrees == Some(true));
                }
                Class::Draw => s.draws += 1,
            }
        }
    }
    s.construction = cons.into_iter().filter(|c| c.n > 0).collect();
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cutting_against_rounding() {
        assert_eq!(cut_agrees(43.67, "43"), Some(true));
        assert_eq!(within(43.67, "43"), Some(1));
        assert_eq!(cut_agrees(46.99, "47"), Some(false));
        assert_eq!(cut_agrees(0.652, "0.6"), Some(true));
        assert_eq!(cut_agrees(0.599, "0.6"), Some(false));
        // 4.0 from a value a hair under it in binary, and a whole value cut to itself.
        assert_eq!(cut_agrees(3.99999999999, "4.0"), Some(true));
        assert_eq!(cut_agrees(1190.852, "1190"), Some(true));
        assert_eq!(cut_agrees(1.0, "-"), None);
    }

    #[test]
    fn half_units_and_tolerances() {
        assert_eq!(half_unit("63"), 0.5);
        assert!((half_unit("4.0") - 0.05).abs() < 1e-15);
        assert!((half_unit("107.5") - 0.05).abs() < 1e-15);
        assert_eq!(within(63.4, "63"), Some(0));
        assert_eq!(within(63.6, "63"), Some(1)); // 0.5 + 1.26
        assert_eq!(within(3.78, "4.0"), Some(2)); // 0.22 > 0.05 + 0.08, <= 0.05 + 0.2
        assert_eq!(within(2802.0, "96"), None);
        assert_eq!(within(1.0, "-"), None);
        let mut t = Tally::default();
        for l in [Some(0), Some(2), None] {
            t.add(l);
        }
        assert_eq!(
            t,
            Tally {
                n: 3,
                within: [1, 1, 2, 2]
            }
        );
    }
}
