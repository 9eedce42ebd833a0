//! Table 1 as the report prints it: the runs, their error amounts (signed as we read them),
//! the four column groups, and the printed values we doubt (marked, never corrected).

/// The bearing bins of runs 1-47 ("number of Bins = 100,000").
pub const FINE_BINS: u64 = 100_000;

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
    /// The amount as applied, with the sign we read (see the comments of
    /// `examples/table1.toml`): degrees, XK, metres, m/s, C or bins.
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

    /// Whether the run has no noise, and so was one deterministic run in 1975: every run
    /// but the XK runs (10-13, 53-56). The bins runs among them (48-52, 57-58) are run once
    /// with the clock at t = 0, as SIMULATE starts it, and also as a Monte Carlo.
    pub fn is_deterministic(&self) -> bool {
        self.error != ErrorType::Noise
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

/// Table 1 as printed (every cell copied from the report), with the amounts signed: in
/// every group of repeated runs (2-9, 14-21, 22-25, 26-29, 30-35, 36-41, 42-47) the first
/// half is + and the second - (`examples/table1.toml` says why; the sign of dX and dY
/// cannot show: eq. 38); runs 57-58 are + like runs 4-5, whose DR500 and DR1000 cells
/// they repeat.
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
    row(14, Course, "20°", 20.0, 100_000, ["869", "885", "935", "960", "546", "1263", "901", "1038", "1236", "2961", "1301", "1565"]),
    row(15, Course, "10°", 10.0, 100_000, ["436", "444", "469", "514", "349", "560", "444", "447", "491", "521", "505", "549"]),
    row(16, Course, "5°", 5.0, 100_000, ["218", "222", "235", "235", "199", "255", "209", "177", "188", "212", "175", "154"]),
    row(17, Course, "1°", 1.0, 100_000, ["43", "44", "47", "44", "44", "47", "34", "29", "32", "32", "18", "8.8"]),
    row(18, Course, "1°", -1.0, 100_000, ["43", "44", "47", "42", "46", "45", "38", "30", "33", "37", "18", "9.3"]),
    row(19, Course, "5°", -5.0, 100_000, ["218", "222", "235", "195", "248", "205", "210", "178", "189", "228", "181", "159"]),
    row(20, Course, "10°", -10.0, 100_000, ["436", "444", "469", "355", "538", "358", "403", "435", "445", "503", "636", "489"]),
    row(21, Course, "20°", -20.0, 100_000, ["869", "885", "935", "899", "1190", "546", "884", "1020", "1040", "504", "1171", "1332"]),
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

/// A printed value we doubt, shown beside it: the score still takes the value as printed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Doubt {
    pub run: u32,
    /// Cell index (0..12), [`CONDITIONS`] order.
    pub cell: usize,
    /// The reading we suspect, as text ("23.9?"), or "?" where no one reading stands out.
    pub reading: &'static str,
    pub why: &'static str,
}

/// The printed values that look misread (an OCR slip or a lost decimal point).
pub const DOUBTS: [Doubt; 3] = [
    Doubt {
        run: 57,
        cell: 3,
        reading: "23.9?",
        why: "run 57 (BIAS 5 degrees, 256 bins) prints 239 m at DR100 with the bias set, where \
              runs 4 and 7 print 21 and 26 m for the same bias error and its own DR500 and \
              DR1000 cells (63.7, 107.5) repeat theirs (63, 108 and 65, 107): a lost decimal \
              point would make it 23.9",
    },
    Doubt {
        run: 58,
        cell: 3,
        reading: "3.7?",
        why: "run 58 (BIAS 1 degree, 256 bins) prints 37 m at DR100 with the bias set, where \
              runs 5 and 6 print 3 m for the same bias error and its own DR500 and DR1000 cells \
              (12.7, 21.2) repeat theirs (12, 21): a lost decimal point would make it 3.7",
    },
    Doubt {
        run: 42,
        cell: 4,
        reading: "?",
        why: "run 42 (dTEMP 20 C) prints 2.3 m at DR500 with the bias set, out of line with \
              its own rows: 5 C prints 0.9 (runs 44, 45), 10 C 1.7 and 1.8 (runs 43, 46) and \
              -20 C 3.6 (run 47), growing in proportion everywhere else in these rows; a \
              misread digit is likely",
    },
];

/// The doubt about cell `cell` of run `run`, if any.
pub fn doubt(run: u32, cell: usize) -> Option<&'static Doubt> {
    DOUBTS.iter().find(|d| d.run == run && d.cell == cell)
}
