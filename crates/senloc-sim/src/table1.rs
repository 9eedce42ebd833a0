//! Table 1 of the 1975 report (appendix A, "Error analysis of sensor position locater"):
//! every run, under its four conditions, with the 1975 locator and the modern one beside
//! the printed values, and the data of Figures 16-22.
//!
//! The printed table is [`TABLE1`], copied from the report; [`run_table1`] simulates every
//! run and cell from `examples/table1.toml` (one target) and
//! `examples/table1-two-targets.toml` (two), whose comments give the choices the text
//! leaves open (timing, reference point, sensor sides, the second target) and the sign of
//! each repeated run. Runs without noise or coarse bins are deterministic and run once;
//! the others are Monte Carlo trials, each with its own ChaCha8 stream keyed by run,
//! condition and trial, so the numbers do not depend on the thread count.

use crate::error::SimError;
use crate::scenario::{BiasSpec, Scenario};
use crate::simulate::simulate;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rayon::prelude::*;
use senloc_core::classic::locate_classic;
use senloc_core::ml::{MlOptions, NoiseModel, locate_ml};
use std::fmt::Write;
use thiserror::Error;

/// The one-target field of Table 1 (`examples/table1.toml`).
pub const ONE_TARGET_TOML: &str = include_str!("../../../examples/table1.toml");
/// The two-target field of Table 1 (`examples/table1-two-targets.toml`).
pub const TWO_TARGETS_TOML: &str = include_str!("../../../examples/table1-two-targets.toml");

/// The bearing bins of runs 1-47 ("number of Bins = 100,000").
pub const FINE_BINS: u64 = 100_000;

/// The level of the one-sided paired tests of ml against classic.
pub const TEST_LEVEL: f64 = 0.05;

/// Most trials per Monte Carlo cell: 100,000 already means six million simulations (about
/// half an hour on two cores), and the trial number must fit the stream key's 32 bits.
pub const MAX_TRIALS: usize = 100_000;

/// Fewest non-tied pairs for which the signed-rank test's normal approximation is used;
/// below it a cell's comparison says "too few".
pub const MIN_PAIRS: usize = 10;

/// What a run of Table 1 gets wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorType {
    None,
    /// BIAS: with the bias set, SPL is told the true bias + the amount (degrees); with it
    /// calculated, the amount is the noise mean XMEAN (listing line 37).
    Bias,
    /// XK: Gaussian bearing noise, sigma = XK sqrt(D + 1) radians (eq. 37, SNCPA = 1).
    Noise,
    /// dALA: course error of the inputed track (degrees).
    Course,
    /// dX, dY, dZ: position errors of the inputed track (m).
    X,
    Y,
    Z,
    /// dV: speed error of the inputed track (m/s).
    Speed,
    /// dTEMP: temperature error told the locator (C).
    Temperature,
    /// # BINS: bearing bins per circle.
    Bins,
}

impl ErrorType {
    /// The label Table 1 prints.
    pub fn label(self) -> &'static str {
        match self {
            ErrorType::None => "NONE",
            ErrorType::Bias => "BIAS",
            ErrorType::Noise => "XK",
            ErrorType::Course => "ΔALA",
            ErrorType::X => "ΔX",
            ErrorType::Y => "ΔY",
            ErrorType::Z => "ΔZ",
            ErrorType::Speed => "ΔV",
            ErrorType::Temperature => "ΔTEMP",
            ErrorType::Bins => "# BINS",
        }
    }

    /// The unit of the amount as we apply it.
    pub fn unit(self) -> &'static str {
        match self {
            ErrorType::Bias | ErrorType::Course => "deg",
            ErrorType::X | ErrorType::Y | ErrorType::Z => "m",
            ErrorType::Speed => "m/s",
            ErrorType::Temperature => "C",
            ErrorType::None | ErrorType::Noise | ErrorType::Bins => "",
        }
    }
}

/// One run of Table 1 as printed, with the signed amount we apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table1Row {
    pub run: u32,
    pub error: ErrorType,
    /// The ERROR AMOUNT column as printed.
    pub printed_amount: &'static str,
    /// The amount as applied, with the sign we read from the numbers (see the module
    /// comment of `examples/table1.toml`): degrees, XK, metres, m/s, C or bins.
    pub amount: f64,
    /// Bearing bins of the run: 100,000 (runs 1-47), the amount (48-52), 256 (53-58).
    pub bins: u64,
    /// The twelve cells as printed, in [`CONDITIONS`] order, DR100, DR500, DR1000 within
    /// each; "-" where the report prints none.
    pub printed: [&'static str; 12],
}

impl Table1Row {
    /// The printed value of cell `i` (0..12), `None` for "-".
    pub fn printed_value(&self, i: usize) -> Option<f64> {
        self.printed[i].parse().ok()
    }

    /// Whether the run is random (noise, or bins coarse enough that the simulation
    /// clock's phase matters) and so a Monte Carlo over trials.
    pub fn is_monte_carlo(&self) -> bool {
        self.error == ErrorType::Noise || self.bins < FINE_BINS
    }
}

const fn row(
    run: u32,
    error: ErrorType,
    printed_amount: &'static str,
    amount: f64,
    bins: u64,
    printed: [&'static str; 12],
) -> Table1Row {
    Table1Row {
        run,
        error,
        printed_amount,
        amount,
        bins,
        printed,
    }
}

use ErrorType::{Bias, Bins, Course, Noise, Speed, Temperature, X, Y, Z};

/// Table 1 as printed (every cell copied from the report), with the amounts signed: runs
/// 2-5 +BIAS, 6-9 -BIAS; 14-17 -dALA, 18-21 +dALA; in 22-47 the first half of each
/// group + and the second - (the sign of dX and dY cannot show: eq. 38).
#[rustfmt::skip]
pub const TABLE1: [Table1Row; 58] = [
    row(1, ErrorType::None, "-", 0.0, 100_000, ["0", "0", "0", "0", "0", "0", "0", "0", "0", "0", "0", "0"]),
    row(2, Bias, "20°", 20.0, 100_000, ["-", "-", "-", "96", "385", "517", "-", "-", "-", "282", "347", "515"]),
    row(3, Bias, "10°", 10.0, 100_000, ["-", "-", "-", "79", "145", "229", "-", "-", "-", "68", "141", "258"]),
    row(4, Bias, "5°", 5.0, 100_000, ["-", "-", "-", "21", "63", "108", "-", "-", "-", "23", "64", "129"]),
    row(5, Bias, "1°", 1.0, 100_000, ["-", "-", "-", "3", "12", "21", "-", "-", "-", "2.6", "12", "26"]),
    row(6, Bias, "1°", -1.0, 100_000, ["-", "-", "-", "3", "12", "21", "-", "-", "-", "2.5", "12", "26"]),
    row(7, Bias, "5°", -5.0, 100_000, ["-", "-", "-", "26", "65", "107", "-", "-", "-", "17", "62", "126"]),
    row(8, Bias, "10°", -10.0, 100_000, ["-", "-", "-", "82", "149", "225", "-", "-", "-", "50", "128", "241"]),
    row(9, Bias, "20°", -20.0, 100_000, ["-", "-", "-", "299", "362", "519", "-", "-", "-", "463", "342", "487"]),
    row(10, Noise, "0.0001", 0.0001, 100_000, ["0.2", "0.8", "2.4", "0.1", "0.5", "1.5", "0.2", "0.7", "0.3", "0.1", "0.3", "1.1"]),
    row(11, Noise, "0.0010", 0.001, 100_000, ["12.1", "9.1", "28.9", "11.6", "6.5", "16.8", "7.6", "9.3", "35", "4.5", "9.0", "16.4"]),
    row(12, Noise, "0.0050", 0.005, 100_000, ["416", "216", "509", "265", "150", "363", "127", "32", "203", "337", "33", "85"]),
    row(13, Noise, "0.0100", 0.01, 100_000, ["892", "2074", "901", "120", "1904", "4023", "1395", "1244", "289", "476", "2154", "876"]),
    row(14, Course, "20°", -20.0, 100_000, ["869", "885", "935", "960", "546", "1263", "901", "1038", "1236", "2961", "1301", "1565"]),
    row(15, Course, "10°", -10.0, 100_000, ["436", "444", "469", "514", "349", "560", "444", "447", "491", "521", "505", "549"]),
    row(16, Course, "5°", -5.0, 100_000, ["218", "222", "235", "235", "199", "255", "209", "177", "188", "212", "175", "154"]),
    row(17, Course, "1°", -1.0, 100_000, ["43", "44", "47", "44", "44", "47", "34", "29", "32", "32", "18", "8.8"]),
    row(18, Course, "1°", 1.0, 100_000, ["43", "44", "47", "42", "46", "45", "38", "30", "33", "37", "18", "9.3"]),
    row(19, Course, "5°", 5.0, 100_000, ["218", "222", "235", "195", "248", "205", "210", "178", "189", "228", "181", "159"]),
    row(20, Course, "10°", 10.0, 100_000, ["436", "444", "469", "355", "538", "358", "403", "435", "445", "503", "636", "489"]),
    row(21, Course, "20°", 20.0, 100_000, ["869", "885", "935", "899", "1190", "546", "884", "1020", "1040", "504", "1171", "1332"]),
    row(22, X, "10 M", 10.0, 100_000, ["10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10"]),
    row(23, X, "5 M", 5.0, 100_000, ["5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5"]),
    row(24, X, "5 M", -5.0, 100_000, ["5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5"]),
    row(25, X, "10 M", -10.0, 100_000, ["10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10"]),
    row(26, Y, "10 M", 10.0, 100_000, ["10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10"]),
    row(27, Y, "5 M", 5.0, 100_000, ["5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5"]),
    row(28, Y, "5 M", -5.0, 100_000, ["5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5", "5"]),
    row(29, Y, "10 M", -10.0, 100_000, ["10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10", "10"]),
    row(30, Z, "100 M", 100.0, 100_000, ["13.4", "6.5", "4.0", "13.4", "6.0", "3.4", "15.0", "6.1", "3.9", "14.9", "5.9", "3.7"]),
    row(31, Z, "50 M", 50.0, 100_000, ["6.6", "3.0", "1.8", "6.6", "2.8", "1.5", "6.6", "2.8", "1.8", "6.6", "2.7", "1.7"]),
    row(32, Z, "10 M", 10.0, 100_000, ["1.3", "0.5", "0.3", "1.3", "0.5", "0.3", "1.2", "0.5", "0.3", "1.2", "0.5", "0.3"]),
    row(33, Z, "10 M", -10.0, 100_000, ["1.3", "0.5", "0.3", "1.3", "0.5", "0.3", "1.2", "0.5", "0.3", "1.2", "0.5", "0.3"]),
    row(34, Z, "50 M", -50.0, 100_000, ["6.2", "2.4", "1.4", "6.1", "2.2", "1.2", "5.3", "2.2", "1.4", "5.3", "2.2", "1.3"]),
    row(35, Z, "100 M", -100.0, 100_000, ["11.6", "4.1", "2.4", "11.5", "3.8", "2.1", "9.6", "3.7", "2.4", "9.5", "3.7", "2.2"]),
    row(36, Speed, "20 M/S", 20.0, 100_000, ["995", "987", "1027", "994", "975", "995", "1035", "1186", "1410", "1034", "1173", "1378"]),
    row(37, Speed, "10 M/S", 10.0, 100_000, ["498", "495", "517", "498", "490", "503", "516", "602", "741", "515", "597", "733"]),
    row(38, Speed, "5 M/S", 5.0, 100_000, ["249", "248", "259", "249", "246", "252", "252", "307", "390", "252", "305", "389"]),
    row(39, Speed, "5 M/S", -5.0, 100_000, ["249", "249", "261", "249", "248", "256", "260", "301", "385", "290", "301", "385"]),
    row(40, Speed, "10 M/S", -10.0, 100_000, ["499", "500", "523", "499", "497", "514", "516", "856", "749", "516", "612", "751"]),
    row(41, Speed, "20 M/S", -20.0, 100_000, ["999", "1005", "1054", "999", "1000", "1040", "1038", "1210", "1458", "1039", "1205", "2635"]),
    row(42, Temperature, "20°C", 20.0, 100_000, ["1.2", "2.6", "4.0", "1.3", "2.3", "6.0", "1.1", "3.0", "6.1", "1.1", "3.2", "6.4"]),
    row(43, Temperature, "10°C", 10.0, 100_000, ["0.6", "1.3", "2.0", "0.7", "1.7", "3.1", "0.6", "1.5", "3.1", "0.6", "1.6", "3.3"]),
    row(44, Temperature, "5°C", 5.0, 100_000, ["0.3", "0.7", "1.0", "0.3", "0.9", "1.5", "0.3", "0.8", "1.6", "0.3", "0.8", "1.7"]),
    row(45, Temperature, "5°C", -5.0, 100_000, ["0.3", "0.7", "1.0", "0.3", "0.9", "1.6", "0.3", "0.8", "1.6", "0.3", "0.8", "1.7"]),
    row(46, Temperature, "10°C", -10.0, 100_000, ["0.6", "1.4", "2.1", "0.7", "1.8", "3.2", "0.6", "1.6", "3.2", "0.6", "1.7", "3.4"]),
    row(47, Temperature, "20°C", -20.0, 100_000, ["1.3", "2.8", "4.3", "1.4", "3.6", "6.5", "1.2", "3.2", "6.5", "1.2", "3.4", "6.9"]),
    row(48, Bins, "1024", 1024.0, 1024, ["0.2", "0.2", "1.3", "0.1", "0.2", "1.3", "0.1", "0.1", "0.3", "0.0", "0.2", "0.2"]),
    row(49, Bins, "512", 512.0, 512, ["0.6", "1.9", "2.6", "0.4", "1.8", "2.0", "0.3", "1.0", "0.5", "0.3", "0.6", "0.3"]),
    row(50, Bins, "256", 256.0, 256, ["0.6", "3.7", "2.8", "0.4", "0.1", "2.5", "0.6", "2.3", "2.3", "0.2", "0.0", "0.5"]),
    row(51, Bins, "128", 128.0, 128, ["0.6", "5.7", "18.4", "0.1", "5.0", "11.6", "0.6", "3.2", "10.3", "0.1", "1.2", "2.1"]),
    row(52, Bins, "64", 64.0, 64, ["5.4", "23.4", "12.9", "3.1", "22.7", "26.0", "2.6", "6.3", "24.3", "1.8", "5.3", "23.1"]),
    row(53, Noise, "0.0001", 0.0001, 256, ["0.2", "6.0", "9.4", "0.3", "2.5", "5.2", "0.3", "1.3", "4.6", "0.2", "1.8", "0.9"]),
    row(54, Noise, "0.0010", 0.001, 256, ["7.5", "9.3", "32", "6.4", "5.7", "32", "4.4", "6.4", "16", "3.0", "5.9", "10.6"]),
    row(55, Noise, "0.0050", 0.005, 256, ["623", "275", "690", "146", "228", "636", "300", "148", "123", "413", "116", "114"]),
    row(56, Noise, "0.0100", 0.01, 256, ["1670", "505", "5284", "5687", "689", "2266", "4261", "2763", "203", "710", "352", "101"]),
    row(57, Bias, "5°", 5.0, 256, ["1.0", "5.2", "4.0", "239", "63.7", "107.5", "0.4", "2.1", "1.9", "22.5", "63.4", "128"]),
    row(58, Bias, "1°", 1.0, 256, ["0.4", "10.2", "5.0", "37", "12.7", "21.2", "0.6", "2.4", "4.6", "2.7", "12.3", "25.7"]),
];

/// How the locator treats the bias in a column group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BiasCondition {
    /// KFLAG = 0: the bias is estimated.
    Calculated,
    /// KFLAG = 1: the bias is given (the true one, + the BIAS error of runs 2-9, 57-58).
    Set,
}

/// One of Table 1's four column groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Condition {
    pub bias: BiasCondition,
    pub targets: usize,
}

impl Condition {
    /// As in the figure CSVs: "bias calculated 1 target", ...
    pub fn label(self) -> String {
        format!(
            "bias {} {} target{}",
            match self.bias {
                BiasCondition::Calculated => "calculated",
                BiasCondition::Set => "set",
            },
            self.targets,
            if self.targets == 1 { "" } else { "s" }
        )
    }
}

/// The column groups in the printed order.
pub const CONDITIONS: [Condition; 4] = [
    Condition {
        bias: BiasCondition::Calculated,
        targets: 1,
    },
    Condition {
        bias: BiasCondition::Set,
        targets: 1,
    },
    Condition {
        bias: BiasCondition::Calculated,
        targets: 2,
    },
    Condition {
        bias: BiasCondition::Set,
        targets: 2,
    },
];

/// The sensors' distances from the (first) track, the DR columns, in scenario order.
pub const DISTANCES: [u32; 3] = [100, 500, 1000];

/// Mean and spread of one locator's radial errors in a cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Mean radial error (m) over the trials that gave an answer; NaN if none did.
    pub mean: f64,
    /// Sample standard deviation of the radial errors (m); 0 for a single trial.
    pub sd: f64,
    pub ok: usize,
    /// Trials where the locator gave no answer (a degenerate fit); left out of the mean.
    pub failed: usize,
}

impl Stat {
    fn of(errors: &[Option<f64>]) -> Stat {
        let ok: Vec<f64> = errors.iter().flatten().copied().collect();
        let n = ok.len();
        let mean = if n == 0 {
            f64::NAN
        } else {
            ok.iter().sum::<f64>() / n as f64
        };
        let sd = if n < 2 {
            0.0
        } else {
            (ok.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        };
        Stat {
            mean,
            sd,
            ok: n,
            failed: errors.len() - n,
        }
    }
}

/// What the paired test says about ml against classic in one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// ml's radial errors are significantly smaller.
    Better,
    /// No significant difference either way.
    NoDifference,
    /// ml's radial errors are significantly larger.
    Worse,
    /// Fewer than [`MIN_PAIRS`] trials in which the two differ.
    TooFew,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Better => "better",
            Verdict::NoDifference => "no difference",
            Verdict::Worse => "WORSE",
            Verdict::TooFew => "too few",
        }
    }
}

/// Wilcoxon signed-rank test on the per-trial differences `ml - classic` of the radial
/// errors (a failed fit counts as an infinite error), one-sided both ways, by the normal
/// approximation with the tie and continuity corrections. In a [`Table1Result`] the
/// verdicts are Holm-corrected over all the table's tests at [`TEST_LEVEL`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedTest {
    /// Pairs that differ (ties dropped).
    pub n: usize,
    /// Pairs where ml's error is smaller.
    pub ml_smaller: usize,
    /// P(as large a signed-rank sum if ml were no worse): small means ml is worse.
    pub p_ml_worse: f64,
    /// P(as small a signed-rank sum if ml were no better): small means ml is better.
    pub p_ml_better: f64,
    pub verdict: Verdict,
}

/// The agreement rule a cell is held to (the requirement 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Runs 1 (no error) and 2-9 with the bias calculated ("it was calculated correctly"):
    /// within this many metres of zero.
    Zero(f64),
    /// dX, dY: the displacement sqrt(dX^2 + dY^2) of eq. 38, within this many metres.
    Displacement { expected: f64, tolerance: f64 },
    /// Within this fraction of the printed value (course and speed 0.15, bias set 0.25).
    Relative(f64),
    /// Within this factor of the printed value (dZ and temperature: 2).
    Factor(f64),
    /// Noise and bins runs: a single printed draw against our distribution; no rule.
    Draw,
}

impl Rule {
    /// Whether `value` (our classic mean) satisfies the rule against `printed`.
    pub fn holds(self, value: f64, printed: Option<f64>) -> Option<bool> {
        match self {
            Rule::Zero(tol) => Some(value.abs() <= tol),
            Rule::Displacement {
                expected,
                tolerance,
            } => Some((value - expected).abs() <= tolerance),
            Rule::Relative(f) => printed.map(|p| (value - p).abs() <= f * p),
            Rule::Factor(f) => printed.map(|p| value <= f * p && value * f >= p),
            Rule::Draw => None,
        }
    }

    pub fn describe(self) -> String {
        match self {
            Rule::Zero(t) => format!("within {t} m of 0"),
            Rule::Displacement {
                expected,
                tolerance,
            } => format!("{expected} m (eq. 38) within {tolerance} m"),
            Rule::Relative(f) => format!("within {:.0}% of printed", 100.0 * f),
            Rule::Factor(f) => format!("within a factor {f} of printed"),
            Rule::Draw => "single printed draw".into(),
        }
    }
}

/// The rule for cell `cell` (0..12) of `row`.
pub fn rule(row: &Table1Row, cell: usize) -> Rule {
    let cond = CONDITIONS[cell / 3];
    match row.error {
        ErrorType::None => Rule::Zero(0.1),
        ErrorType::Bias if cond.bias == BiasCondition::Set => Rule::Relative(0.25),
        ErrorType::Bias if row.bins == FINE_BINS => Rule::Zero(0.1),
        ErrorType::Bias => Rule::Draw,
        ErrorType::X | ErrorType::Y => Rule::Displacement {
            expected: row.amount.abs(),
            tolerance: 0.1,
        },
        ErrorType::Course | ErrorType::Speed => Rule::Relative(0.15),
        ErrorType::Z | ErrorType::Temperature => Rule::Factor(2.0),
        ErrorType::Noise | ErrorType::Bins => Rule::Draw,
    }
}

/// One cell: printed, classic, ml, and how they compare.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub printed: Option<f64>,
    pub classic: Stat,
    pub ml: Stat,
    /// `ml.mean / classic.mean`, where classic's mean error is at least 1 cm.
    pub ratio: Option<f64>,
    /// Monte Carlo runs only.
    pub test: Option<PairedTest>,
    /// Monte Carlo runs only: the fraction of classic trials whose error is below the
    /// printed single draw (ties count half), where one is printed.
    pub printed_percentile: Option<f64>,
    pub rule: Rule,
    /// Whether classic meets the rule; `None` for [`Rule::Draw`] or nothing printed.
    pub agrees: Option<bool>,
    /// Why the cell cannot agree with the printed value, where it does not.
    pub note: Option<&'static str>,
}

/// One run of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct RowResult {
    pub row: Table1Row,
    /// Trials behind each cell: 1 for deterministic runs.
    pub trials: usize,
    pub cells: Vec<Cell>,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1Result {
    /// Trials of each Monte Carlo cell.
    pub trials: usize,
    pub seed: u64,
    pub rows: Vec<RowResult>,
}

/// Why Table 1 cannot be run.
#[derive(Debug, Error)]
pub enum Table1Error {
    #[error("--trials {0}: the Monte Carlo runs need at least 1 trial")]
    NoTrials(usize),
    #[error("--trials {0}: at most {MAX_TRIALS} trials per cell")]
    TooManyTrials(usize),
    #[error("Table 1 has no run {0} (runs are 1-58)")]
    UnknownRun(u32),
    #[error("run {run} ({condition}): {error}")]
    Sim {
        run: u32,
        condition: String,
        error: SimError,
    },
}

/// How many trials [`run_table1`] simulates (each ticks once): the progress bar's length.
pub fn total_trials(trials: usize) -> u64 {
    TABLE1
        .iter()
        .map(|r| if r.is_monte_carlo() { trials as u64 } else { 1 })
        .sum::<u64>()
        * CONDITIONS.len() as u64
}

/// The scenario of `row` under `cond`, before any trial's clock phase.
pub fn scenario(row: &Table1Row, cond: Condition) -> Result<Scenario, SimError> {
    let text = if cond.targets == 1 {
        ONE_TARGET_TOML
    } else {
        TWO_TARGETS_TOML
    };
    let mut s = Scenario::from_toml_str(text)?;
    let a = row.amount;
    s.field.bins = row.bins;
    s.locate.bias = match cond.bias {
        BiasCondition::Calculated => BiasSpec::Estimate,
        BiasCondition::Set => BiasSpec::OffsetDeg(if row.error == Bias { a } else { 0.0 }),
    };
    match row.error {
        // Listing line 37: IF (KFLAG .EQ. 0) XMEAN = BIAS.
        Bias if cond.bias == BiasCondition::Calculated => s.noise.mean_deg = a,
        Noise => s.noise.k = a,
        Course => s.input_error.course_deg = a,
        X => s.input_error.x = a,
        Y => s.input_error.y = a,
        Z => s.input_error.z = a,
        Speed => s.input_error.speed = a,
        Temperature => s.input_error.temperature_c = a,
        _ => {}
    }
    s.validate()?;
    Ok(s)
}

/// The random stream of one trial: run, condition and trial each get their own bits.
fn stream(run: u32, cond: usize, trial: usize) -> u64 {
    (u64::from(run) << 40) | ((cond as u64) << 32) | trial as u64
}

/// Radial errors of (classic, ml) for each sensor in one trial; `None` where the
/// locator gave no answer.
type TrialErrors = [(Option<f64>, Option<f64>); 3];

/// One trial: the clock phase (Monte Carlo runs only: U(0, FREQ(1)) added to every
/// target's t_ref, so the reports fall at other points of the track) and the simulation
/// seed come from the trial's own stream; both locators get the same reports, sampled
/// track and sound speed.
fn one_trial(
    base: &Scenario,
    monte_carlo: bool,
    seed: u64,
    key: u64,
) -> Result<TrialErrors, SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(key);
    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let sim_seed = rng.next_u64();
    let shifted;
    let sc = if monte_carlo {
        let mut s = base.clone();
        let phase = u * s.field.freq_change_s;
        for t in &mut s.targets {
            t.t_ref += phase;
        }
        shifted = s;
        &shifted
    } else {
        base
    };
    let sim = simulate(sc, sim_seed)?;
    let tracks = sim.locator_tracks();
    let mut out = [(None, None); 3];
    for (o, t) in out.iter_mut().zip(&sim.truth) {
        let data = sim.sensor_data(&t.sensor, &tracks);
        let truth_bias = t.bias_deg.to_radians();
        let err = |x: f64, y: f64| Some((x - t.x).hypot(y - t.y));
        let classic = locate_classic(&data, &sim.locator.options_for(truth_bias))
            .ok()
            .and_then(|s| err(s.x, s.y));
        let opts = MlOptions {
            bias: sim.locator.bias_for(truth_bias),
            // The sensors' bins, as a user of such sensors tells the locator (`--bins`).
            bin_width: Some(std::f64::consts::TAU / sc.field.bins as f64),
            sound_speed: sim.locator.sound_speed,
            // The simulated noise is the listing's sigma = XK sqrt(D + 1) (SENCHK): ml is
            // told that model, as a user of such sensors would; bins alone are constant.
            noise: if sc.noise.k > 0.0 {
                NoiseModel::SqrtRange
            } else {
                NoiseModel::Constant
            },
            // The warnings are not used here, and the mirror check would double the cost.
            diagnostics: false,
            ..MlOptions::default()
        };
        let ml = locate_ml(&data, &opts).ok().and_then(|s| err(s.x, s.y));
        *o = (classic, ml);
    }
    Ok(out)
}

/// Runs every run of Table 1 under its four conditions; `trials` Monte Carlo trials per
/// random cell, seeded `seed`. `tick` is called once per simulated trial (from any
/// thread); [`total_trials`] says how many there are.
pub fn run_table1(
    trials: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<Table1Result, Table1Error> {
    let all: Vec<u32> = TABLE1.iter().map(|r| r.run).collect();
    run_table1_runs(&all, trials, seed, tick)
}

/// Runs the runs numbered `runs` (in table order, each once) as [`run_table1`] does; a
/// run's numbers do not depend on which others run with it, but the Holm correction of
/// the verdicts covers only the cells run.
pub fn run_table1_runs(
    runs: &[u32],
    trials: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<Table1Result, Table1Error> {
    if let Some(&bad) = runs
        .iter()
        .find(|&&r| !(1..=TABLE1.len() as u32).contains(&r))
    {
        return Err(Table1Error::UnknownRun(bad));
    }
    if trials == 0 {
        return Err(Table1Error::NoTrials(trials));
    }
    if trials > MAX_TRIALS {
        return Err(Table1Error::TooManyTrials(trials));
    }
    let sim_err = |row: &Table1Row, ci: usize| {
        let condition = CONDITIONS[ci].label();
        let run = row.run;
        move |error| Table1Error::Sim {
            run,
            condition,
            error,
        }
    };
    let mut groups = Vec::new();
    for row in TABLE1.iter().filter(|r| runs.contains(&r.run)) {
        for (ci, &cond) in CONDITIONS.iter().enumerate() {
            let sc = scenario(row, cond).map_err(sim_err(row, ci))?;
            let n = if row.is_monte_carlo() { trials } else { 1 };
            groups.push((row, ci, sc, n));
        }
    }
    let jobs: Vec<(usize, usize)> = groups
        .iter()
        .enumerate()
        .flat_map(|(g, &(_, _, _, n))| (0..n).map(move |k| (g, k)))
        .collect();
    // The order of `collect` is the order of `jobs`, whatever thread ran each.
    let results: Vec<TrialErrors> = jobs
        .par_iter()
        .map(|&(g, k)| {
            let (row, ci, sc, _) = &groups[g];
            let out = one_trial(sc, row.is_monte_carlo(), seed, stream(row.run, *ci, k))
                .map_err(sim_err(row, *ci));
            tick();
            out
        })
        .collect::<Result<_, _>>()?;

    let mut rows = Vec::with_capacity(TABLE1.len());
    let mut at = 0;
    for chunk in groups.chunks(CONDITIONS.len()) {
        let row = *chunk[0].0;
        let n = chunk[0].3;
        let mut cells = Vec::with_capacity(12);
        for ci in 0..CONDITIONS.len() {
            let trials_here = &results[at..at + n];
            at += n;
            for d in 0..DISTANCES.len() {
                let classic: Vec<Option<f64>> = trials_here.iter().map(|t| t[d].0).collect();
                let ml: Vec<Option<f64>> = trials_here.iter().map(|t| t[d].1).collect();
                cells.push(make_cell(&row, ci * 3 + d, &classic, &ml));
            }
        }
        rows.push(RowResult {
            row,
            trials: n,
            cells,
        });
    }
    holm(&mut rows);
    Ok(Table1Result { trials, seed, rows })
}

/// Settles the verdicts of all the table's paired tests together: each direction (ml
/// better, ml worse) is a family of one-sided tests, one per Monte Carlo cell, and Holm's
/// step-down procedure keeps the chance of any false verdict in a family below
/// [`TEST_LEVEL`]. Per-cell tests at that level would call about one cell in twenty
/// different where the two locators are alike.
fn holm(rows: &mut [RowResult]) {
    let tests: Vec<(usize, usize, f64, f64)> = rows
        .iter()
        .enumerate()
        .flat_map(|(r, row)| {
            row.cells.iter().enumerate().filter_map(move |(c, cell)| {
                cell.test
                    .filter(|t| t.verdict != Verdict::TooFew)
                    .map(|t| (r, c, t.p_ml_better, t.p_ml_worse))
            })
        })
        .collect();
    let better = holm_rejects(&tests.iter().map(|t| t.2).collect::<Vec<_>>());
    let worse = holm_rejects(&tests.iter().map(|t| t.3).collect::<Vec<_>>());
    for (i, &(r, c, _, _)) in tests.iter().enumerate() {
        if let Some(t) = rows[r].cells[c].test.as_mut() {
            t.verdict = if better[i] {
                Verdict::Better
            } else if worse[i] {
                Verdict::Worse
            } else {
                Verdict::NoDifference
            };
        }
    }
}

/// Which of the hypotheses with p-values `p` Holm's step-down procedure rejects at
/// [`TEST_LEVEL`]: the k-th smallest (from 0) while it is at most `level / (m - k)`.
fn holm_rejects(p: &[f64]) -> Vec<bool> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![false; m];
    for (k, &i) in order.iter().enumerate() {
        if p[i] > TEST_LEVEL / (m - k) as f64 {
            break;
        }
        out[i] = true;
    }
    out
}

fn make_cell(row: &Table1Row, i: usize, classic: &[Option<f64>], ml: &[Option<f64>]) -> Cell {
    let printed = row.printed_value(i);
    let c = Stat::of(classic);
    let m = Stat::of(ml);
    // Below a centimetre both locators are at the bins' floor and the ratio says nothing.
    let ratio = (c.mean >= 0.01 && m.mean.is_finite()).then(|| m.mean / c.mean);
    let mc = row.is_monte_carlo();
    let test = mc.then(|| paired_test(classic, ml));
    let printed_percentile = if mc {
        printed.map(|p| {
            let ok: Vec<f64> = classic.iter().flatten().copied().collect();
            let below = ok.iter().filter(|&&e| e < p).count() as f64;
            let tied = ok.iter().filter(|&&e| e == p).count() as f64;
            (below + 0.5 * tied) / ok.len().max(1) as f64
        })
    } else {
        None
    };
    let rule = rule(row, i);
    let agrees = if c.ok == 0 {
        Some(false)
    } else {
        rule.holds(c.mean, printed)
    };
    Cell {
        printed,
        classic: c,
        ml: m,
        ratio,
        test,
        printed_percentile,
        rule,
        agrees,
        note: note(row, i, agrees),
    }
}

/// The one-sided Wilcoxon signed-rank tests of [`PairedTest`].
pub fn paired_test(classic: &[Option<f64>], ml: &[Option<f64>]) -> PairedTest {
    let inf = f64::INFINITY;
    let mut d: Vec<f64> = classic
        .iter()
        .zip(ml)
        .filter_map(|(c, m)| {
            let (c, m) = (c.unwrap_or(inf), m.unwrap_or(inf));
            if c == m {
                return None;
            }
            // Both failed is a tie; one failed is the largest difference of its sign.
            Some(if c == inf {
                -inf
            } else if m == inf {
                inf
            } else {
                m - c
            })
        })
        .collect();
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let n = d.len();
    let ml_smaller = d.iter().filter(|&&x| x < 0.0).count();
    if n < MIN_PAIRS {
        return PairedTest {
            n,
            ml_smaller,
            p_ml_worse: f64::NAN,
            p_ml_better: f64::NAN,
            verdict: Verdict::TooFew,
        };
    }
    // Average ranks over ties of |d|.
    let (mut w_plus, mut tie_term) = (0.0, 0.0);
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && d[j].abs() == d[i].abs() {
            j += 1;
        }
        let rank = (i + 1 + j) as f64 / 2.0;
        let t = (j - i) as f64;
        tie_term += t * t * t - t;
        w_plus += rank * d[i..j].iter().filter(|&&x| x > 0.0).count() as f64;
        i = j;
    }
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term / 48.0;
    let sd = var.max(f64::MIN_POSITIVE).sqrt();
    let p_ml_worse = normal_cdf(-(w_plus - mean - 0.5) / sd);
    let p_ml_better = normal_cdf((w_plus - mean + 0.5) / sd);
    // A single test's verdict; `run_table1` settles the table's together (see `holm`).
    let verdict = if p_ml_better < TEST_LEVEL {
        Verdict::Better
    } else if p_ml_worse < TEST_LEVEL {
        Verdict::Worse
    } else {
        Verdict::NoDifference
    };
    PairedTest {
        n,
        ml_smaller,
        p_ml_worse,
        p_ml_better,
        verdict,
    }
}

/// The standard normal distribution function ([`senloc_core::normal::cdf`]).
pub fn normal_cdf(z: f64) -> f64 {
    senloc_core::normal::cdf(z)
}

/// DR100 with the bias set wrong, one target.
pub const NOTE_DR100: &str = "DR100, bias set wrong (runs 2-4, 7-8, 14): our SPL misses the \
near-track sensor by 31-58% more than printed at 5-10 degrees (22% for run 14's 20-degree \
course error), while DR500 and DR1000 agree within 5%. 100 m from the track is where SPL's \
3-D sound-speed correction (r / sqrt(z^2 + r^2) near 0.45 at the closest approach) and its range weight exp(-(r/1000)^2) / r^2 act most, so it \
shows the differences between our SPL, whose lines lost in the scan are reconstructed, and the \
1975 program; nothing the text leaves open brings it closer (clock phases 0-2.5 s give 31-36 m \
at 5 degrees, NPASS 2-10 and M 1-8 give 32-54 m; printed 21 and 26).";

/// Run 2, DR100, bias set, one target.
pub const NOTE_RUN2: &str = "run 2 DR100: the printed 96 m for +20 degrees is hardly more \
than run 3's 79 m for +10, while run 9 prints 299 m for -20 (ours 203 and 304 m: the error \
grows with the amount either way); the printed pair contradicts itself.";

/// Runs 57-58, DR100, bias set, one target.
pub const NOTE_MISPRINT: &str = "runs 57-58 DR100: the printed 239 and 37 m stand where runs \
4/7 print 21/26 and runs 5/6 print 3 for the same bias errors, while their DR500 and DR1000 \
cells lie within 6% of runs 4 and 5: most likely 23.9 and 3.7 with the decimal point lost, \
which ours (29 and 3.8 m) meet within 25%.";

/// Two-target cells.
pub const NOTE_T2: &str = "two targets: the report does not say where its second vehicle \
went; ours (a crossing track, table1-two-targets.toml) is read from these numbers, not taken \
from the report, and the two-target course, speed and bias-set errors depend on it. The \
printed two-target values are also erratic where the one-target ones are smooth: run 14 \
DR100 bias set 2961 m (one target 960), run 41 DR1000 bias set 2635 m (run 36: 1378), run \
40 DR500 856 m (run 37: 602).";

/// Runs 13 and 56.
pub const NOTE_HUGE_NOISE: &str = "XK = 0.01 gives sigma = 0.5 rad (29 degrees) at 2500 m: \
one run's radial error spreads over hundreds of metres to kilometres (see our sd), so a \
single printed draw is no value to agree with; p% says where it falls among ours.";

/// Why cell `cell` of `row` cannot agree with the printed value: for a cell outside its
/// rule (`agrees == Some(false)`), the reason of its class, and for a few cells whose
/// printed value is in doubt, always. `None` for a cell outside its rule means that
/// nothing explains it.
pub fn note(row: &Table1Row, cell: usize, agrees: Option<bool>) -> Option<&'static str> {
    let cond = CONDITIONS[cell / 3];
    let dr100_set_1 = cell == 3;
    match (row.run, cell) {
        (13 | 56, _) => return Some(NOTE_HUGE_NOISE),
        (2, 3) => return Some(NOTE_RUN2),
        (57 | 58, 3) => return Some(NOTE_MISPRINT),
        _ => {}
    }
    if agrees != Some(false) {
        return None;
    }
    if cond.targets == 2 {
        Some(NOTE_T2)
    } else if dr100_set_1 && matches!(row.error, Bias | Course) {
        Some(NOTE_DR100)
    } else {
        None
    }
}

// ---------------------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------------------

/// Figures 16-22: which runs each plots (the error against the radial error).
pub const FIGURES: [(u32, ErrorType, &str); 7] = [
    (16, Bias, "bias"),
    (17, Noise, "K (Gaussian noise)"),
    (18, Course, "course"),
    (19, Z, "altitude"),
    (20, Speed, "velocity"),
    (21, Temperature, "temperature"),
    (22, Bins, "number of bearing bins"),
];

/// The choices behind the numbers, for the table's header.
pub const CHOICES: &str = "\
Choices the text leaves open (see examples/table1.toml and table1-two-targets.toml):
- target east at 50 m/s, 200 m up, through the reference point (0, 0) at t = 0, 2500 m before
  the sensors' closest approach (runs 14-21 and 36-41 imply it); DELTA 0.5 s, FREQ(1) 2.5 s,
  FREQ(2) 5 s, 15 C; RANGE 3000 m;
- DR100 and DR1000 north of the track, DR500 south (the bias-set cells of runs 14-21 and
  2-9 say so: a sensor on the other side sees the mirror image of the error);
- signs: runs 2-5 +BIAS, 6-9 -BIAS; 14-17 -dALA, 18-21 +dALA; in runs 22-47 the first
  half +, the second -;
- second target: north along x = 1500 through (1500, -2500) at t = 0, crossing the first
  track 1000 m before the sensors (the report does not say; read from the two-target cells);
- BIAS with the bias calculated is the noise mean XMEAN (listing line 37); with the bias set
  SPL is given the true bias + BIAS; XK rows: sigma = XK sqrt(D + 1) (SNCPA = 1);
- Monte Carlo runs (XK, and the coarse bins of runs 48-58): each trial has its own random
  stream and a random clock phase, U(0, FREQ(1)) added to every target's t_ref; without it
  runs 48-52 and 57-58 would give one value only.
- ml: senloc_core::ml::locate_ml on the same reports, sampled track and sound speed, told
  the sensors' bins (it then maximises the binned reports' exact likelihood) and, with the
  bias set, given classic's bias, which it tests against the bearings: where they put the
  bias elsewhere at the 0.1% level it estimates the bias and says so, as `senloc locate`
  does without --trust-bias. That is why ml's bias-set errors in runs 2-9 and 57-58 are
  near zero: the bearings overrule the wrong bias.";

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

/// The notes of a result, numbered in order of first appearance.
fn numbered_notes(res: &Table1Result) -> Vec<&'static str> {
    let mut notes: Vec<&'static str> = Vec::new();
    for r in &res.rows {
        for c in &r.cells {
            if let Some(n) = c.note {
                if !notes.contains(&n) {
                    notes.push(n);
                }
            }
        }
    }
    notes
}

/// Table 1 as Markdown: one table per condition, each cell's printed value, classic,
/// ml and ml/classic, the cells that miss their rule marked, the notes saying why.
pub fn to_markdown(res: &Table1Result) -> String {
    let notes = numbered_notes(res);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Table 1: error analysis of the Sensor Position Locator (NSWC/WOL/TR 76-8, appendix A)\n\n\
         Radial error (m) of each sensor's estimate: printed / classic (the 1975 SPL) / ml \
         (maximum likelihood) / ml ÷ classic. Deterministic runs (no noise, 100,000 bins) run \
         once. Monte Carlo runs (XK, and the bins of runs 48-58) show mean ± sd over {} trials \
         (seed {}); their printed values are single runs, and `p%` is where the printed value \
         falls among our classic trials. For those runs ml is compared with classic cell by cell \
         by one-sided Wilcoxon signed-rank tests on the paired per-trial radial errors, \
         Holm-corrected over all the table's cells at family level {}: \
         `+` ml significantly better, `=` no significant difference, `−` ml significantly \
         worse. `✗` marks a classic value outside its agreement rule; `[n]` the note saying \
         why.\n\n{CHOICES}\n",
        res.trials, res.seed, TEST_LEVEL
    );
    for (ci, cond) in CONDITIONS.iter().enumerate() {
        let mut title = cond.label();
        title[..1].make_ascii_uppercase();
        let _ = writeln!(out, "\n## {title}\n");
        out.push_str("| run | error | amount | trials |");
        for d in DISTANCES {
            let _ = write!(out, " DR{d} printed | classic | ml | ml/cl |");
        }
        out.push_str("\n|---|---|---|---|");
        out.push_str(&"---|---|---|---|".repeat(DISTANCES.len()));
        out.push('\n');
        for r in &res.rows {
            let mc = r.row.is_monte_carlo();
            let amount = if r.row.error == ErrorType::None {
                "-".to_string()
            } else if r.row.error == Noise || r.row.error == Bins {
                r.row.printed_amount.to_string()
            } else {
                format!("{:+} {}", r.row.amount, r.row.error.unit())
            };
            let _ = write!(
                out,
                "| {} | {} | {amount} | {} |",
                r.row.run,
                r.row.error.label(),
                r.trials
            );
            for d in 0..DISTANCES.len() {
                let i = ci * 3 + d;
                let c = &r.cells[i];
                let mut p = r.row.printed[i].to_string();
                if let Some(pc) = c.printed_percentile {
                    let _ = write!(p, " ({:.0}p%)", 100.0 * pc);
                }
                let mut cl = stat_text(&c.classic, mc);
                if c.agrees == Some(false) {
                    cl.push_str(" ✗");
                }
                if let Some(n) = c.note {
                    let k = notes.iter().position(|&x| x == n).unwrap_or(0) + 1;
                    let _ = write!(cl, " [{k}]");
                }
                let mut ratio = c.ratio.map_or("-".to_string(), |x| format!("{x:.2}"));
                if let Some(t) = &c.test {
                    ratio.push_str(match t.verdict {
                        Verdict::Better => " +",
                        Verdict::NoDifference => " =",
                        Verdict::Worse => " −",
                        Verdict::TooFew => " ?",
                    });
                }
                let _ = write!(out, " {p} | {cl} | {} | {ratio} |", stat_text(&c.ml, mc));
            }
            out.push('\n');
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

/// Counts of agreement and of the ml-classic comparison, in words.
pub fn summary(res: &Table1Result) -> String {
    let (mut held, mut missed, mut missed_noted) = (0, 0, 0);
    let (mut better, mut same, mut worse, mut few) = (0, 0, 0, 0);
    let mut worse_cells = Vec::new();
    for r in &res.rows {
        for (i, c) in r.cells.iter().enumerate() {
            match c.agrees {
                Some(true) => held += 1,
                Some(false) => {
                    missed += 1;
                    if c.note.is_some() {
                        missed_noted += 1;
                    }
                }
                None => {}
            }
            if let Some(t) = &c.test {
                match t.verdict {
                    Verdict::Better => better += 1,
                    Verdict::NoDifference => same += 1,
                    Verdict::Worse => {
                        worse += 1;
                        worse_cells.push(format!(
                            "run {} {} DR{} (ml/classic {}, p = {:.2e})",
                            r.row.run,
                            CONDITIONS[i / 3].label(),
                            DISTANCES[i % 3],
                            c.ratio.map_or("-".into(), |x| format!("{x:.2}")),
                            t.p_ml_worse
                        ));
                    }
                    Verdict::TooFew => few += 1,
                }
            }
        }
    }
    let mut s = format!(
        "Agreement of classic with the printed values: {held} cells within their rule, {missed} \
         outside ({missed_noted} of them with a note saying why).\n\
         ml against classic in the Monte Carlo cells (one-sided signed-rank tests, Holm-corrected \
         at family level {TEST_LEVEL}): {better} better, {same} no significant difference, {worse} worse, {few} with too few \
         differing trials."
    );
    if !worse_cells.is_empty() {
        let _ = write!(s, "\nml worse in: {}.", worse_cells.join("; "));
    }
    // The deterministic runs with the bias set wrong have one draw: their ratios, by sensor.
    let mut by_distance = Vec::new();
    for (d, dist) in DISTANCES.iter().enumerate() {
        let ratios: Vec<f64> = res
            .rows
            .iter()
            .filter(|r| r.row.error == Bias && !r.row.is_monte_carlo())
            .flat_map(|r| [r.cells[3 + d].ratio, r.cells[9 + d].ratio])
            .flatten()
            .collect();
        if let (Some(lo), Some(hi)) = (
            ratios.iter().copied().reduce(f64::min),
            ratios.iter().copied().reduce(f64::max),
        ) {
            by_distance.push(format!("DR{dist} {lo:.2}-{hi:.2}"));
        }
    }
    if !by_distance.is_empty() {
        let _ = write!(
            s,
            "\nml/classic with the bias set wrong (runs 2-9, one draw each): {}.",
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

/// Table 1 as CSV, one line per cell.
pub fn to_csv(res: &Table1Result) -> String {
    let mut out = String::from(
        "run,error_type,printed_amount,amount,bins,condition,bias,targets,distance,trials,\
         printed,classic,classic_sd,classic_failed,ml,ml_sd,ml_failed,ml_over_classic,\
         test_pairs,p_ml_worse,p_ml_better,verdict,printed_percentile,rule,agrees,note\n",
    );
    for r in &res.rows {
        for (i, c) in r.cells.iter().enumerate() {
            let cond = CONDITIONS[i / 3];
            let t = c.test.as_ref();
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
                c.rule.describe(),
                c.agrees.map_or(String::new(), |a| a.to_string()),
                c.note.unwrap_or("").to_string(),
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
        let label = if error != Bins && r.row.bins != FINE_BINS {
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
