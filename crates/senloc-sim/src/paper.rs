//! The 1975 report's own numbers: Figure 4 (eq. 13 tabulated) beside what eq. 13 gives, and
//! the field Runs #1 and #2 of chapter 5 with their printed SPL results.
//!
//! Everything here is copied from the report text (NSWC/WOL/TR 76-8) except the Runs'
//! target tracks: Figures 11 and 14, which held them, did not survive the scan, so the
//! tracks are *assumed* from the prose and the reports (see [`run1`] and [`run2`]).

use senloc_core::angle::{bearing, wrap_2pi};
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::sound::{sound_lag_angle, speed_of_sound};
use senloc_core::{CoreError, Leg, Observation, SensorData, TargetPass, Track};

// ---------------------------------------------------------------------------------------
// Figure 4
// ---------------------------------------------------------------------------------------

/// Figure 4's columns: V/C.
pub const FIG4_V_OVER_C: [f64; 13] = [
    0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.05, 0.025, 0.0125, 0.0,
];

/// Figure 4's rows: beta (degrees).
pub const FIG4_BETA_DEG: [f64; 10] = [
    180.0, 150.0, 135.0, 120.0, 90.0, 60.0, 45.0, 30.0, 10.0, 0.0,
];

/// Figure 4 as printed (degrees), rows as [`FIG4_BETA_DEG`], columns as [`FIG4_V_OVER_C`].
pub const FIG4_PRINTED: [[u8; 13]; 10] = [
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [14, 13, 12, 11, 10, 8, 7, 5, 3, 1, 1, 0, 0],
    [21, 20, 18, 17, 15, 12, 10, 7, 4, 2, 1, 1, 0],
    [32, 26, 24, 22, 19, 16, 13, 9, 5, 2, 1, 1, 0],
    [42, 39, 35, 31, 27, 22, 17, 11, 6, 3, 1, 1, 0],
    [55, 49, 43, 37, 30, 23, 17, 11, 5, 3, 1, 1, 0],
    [60, 52, 44, 36, 27, 22, 15, 9, 4, 2, 1, 1, 0],
    [64, 52, 42, 32, 24, 17, 11, 7, 3, 1, 1, 0, 0],
    [54, 33, 21, 14, 10, 7, 4, 2, 1, 1, 0, 0, 0],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
];

/// One cell of Figure 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fig4Cell {
    pub v_over_c: f64,
    /// As printed, whole degrees.
    pub printed_deg: f64,
    /// Eq. 13, `senloc_core::sound::sound_lag_angle(beta, C/V)`, degrees (0 at V/C = 0).
    pub computed_deg: f64,
    /// `computed_deg.round() != printed_deg`.
    pub disagrees: bool,
}

/// One row (one beta) of Figure 4.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig4Row {
    pub beta_deg: f64,
    pub cells: Vec<Fig4Cell>,
}

/// Figure 4 beside eq. 13.
///
/// Exactly two cells disagree: beta 120 at V/C 0.9 (printed 32, eq. 13 gives 28.26) and
/// beta 45 at V/C 0.5 (printed 27, eq. 13 gives 28.68), both misprints or slips of the
/// 1975 hand: their neighbours agree. Rounding is `f64::round` (half away from zero), but
/// the rule does not matter: no cell lies within 0.003 degrees of a half (the closest are
/// 1.497, beta 30 at 0.05, printed 1, and 0.502, beta 135 at 0.0125, printed 1).
pub fn fig4() -> Vec<Fig4Row> {
    FIG4_BETA_DEG
        .iter()
        .zip(FIG4_PRINTED.iter())
        .map(|(&beta_deg, printed)| Fig4Row {
            beta_deg,
            cells: FIG4_V_OVER_C
                .iter()
                .zip(printed.iter())
                .map(|(&v_over_c, &p)| {
                    let computed_deg = if v_over_c == 0.0 {
                        0.0
                    } else {
                        sound_lag_angle(beta_deg.to_radians(), 1.0 / v_over_c).to_degrees()
                    };
                    let printed_deg = f64::from(p);
                    Fig4Cell {
                        v_over_c,
                        printed_deg,
                        computed_deg,
                        disagrees: computed_deg.round() != printed_deg,
                    }
                })
                .collect(),
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Runs #1 and #2
// ---------------------------------------------------------------------------------------

/// Run #1's sensor reports as printed: (time s, bearing degrees, W).
pub const RUN1_REPORTS: [(f64, f64, f64); 25] = [
    (34.00, 116.00, 1.00),
    (35.00, 119.00, 1.00),
    (38.00, 122.00, 1.00),
    (39.00, 127.00, 1.00),
    (40.00, 136.00, 1.00),
    (41.00, 144.00, 1.00),
    (45.00, 147.00, 1.00),
    (46.00, 153.00, 1.00),
    (47.00, 158.00, 1.00),
    (48.00, 164.00, 1.00),
    (49.00, 172.00, 1.00),
    (50.00, 178.00, 1.00),
    (51.00, 186.00, 1.00),
    (52.00, 192.00, 1.00),
    (53.00, 198.00, 1.00),
    (54.00, 203.00, 1.00),
    (55.00, 209.00, 1.00),
    (57.00, 212.00, 1.00),
    (58.00, 217.00, 1.00),
    (59.00, 223.00, 1.00),
    (63.00, 226.00, 1.00),
    (65.00, 229.00, 1.00),
    (66.00, 231.00, 1.00),
    (67.00, 234.00, 1.00),
    (69.00, 237.00, 1.00),
];

/// Run #2's sensor reports as printed: (time s, bearing degrees, W).
pub const RUN2_REPORTS: [(f64, f64, f64); 7] = [
    (23.00, 51.00, 1.00),
    (25.00, 46.00, 1.00),
    (28.00, 43.00, 1.00),
    (29.00, 37.00, 1.00),
    (30.00, 34.00, 1.00),
    (31.00, 26.00, 1.00),
    (32.00, 23.00, 1.00),
];

/// 20 miles per hour in m/s (Run #1's truck).
pub const MPH_20: f64 = 20.0 * 0.44704;

/// The real sensor of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperTruth {
    pub x: f64,
    pub y: f64,
    /// The bias the prose gives (degrees).
    pub bias_deg: f64,
    /// The bias the printed REAL rows show (degrees): 0 in every table, although the
    /// prose says -25 (Run #1) and 9 (Run #2).
    pub printed_real_alrot_deg: f64,
}

/// One printed SPL result of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintedCase {
    pub label: &'static str,
    /// How SPL treated the bias (given values in radians).
    pub bias: BiasMode,
    pub printed_x: f64,
    pub printed_y: f64,
    pub printed_alrot_deg: f64,
    pub printed_radial_error: f64,
}

/// A field run of chapter 5.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperRun {
    pub name: &'static str,
    /// The reports, bearings in radians.
    pub reports: Vec<Observation>,
    /// The ASSUMED target track (the report's figure is lost).
    pub track: Leg,
    pub truth: PaperTruth,
    pub cases: Vec<PrintedCase>,
}

/// The sound speed the runs are located with: 15 C, the report gives none.
pub fn paper_sound_speed() -> f64 {
    speed_of_sound(15.0)
}

/// SPL's options for the runs: NPASS = 5, M = 4, sound at 15 C.
pub fn paper_options(bias: BiasMode) -> ClassicOptions {
    ClassicOptions {
        bias,
        passes: 5,
        increment: 4,
        sound_speed: paper_sound_speed(),
    }
}

fn observations(rows: &[(f64, f64, f64)]) -> Vec<Observation> {
    rows.iter()
        .map(|&(time, b, weight)| Observation {
            time,
            bearing: b.to_radians(),
            weight,
            sigma: None,
            snr: None,
        })
        .collect()
}

/// The assumed straight track of a run: the line y = 0 westbound (course 270) at `speed`,
/// on the ground (z = 0), passing the sensor at (0, `sensor_y`) at its closest point (0, 0).
///
/// The time of closest approach comes from the report whose bias-corrected bearing
/// (reported - bias) is nearest the CPA direction (the bearing from the sensor to (0, 0)):
/// that ray crosses the track at a point x, the sound left it at `t - D/c` (D the distance
/// along the ray, c at 15 C), and the target, moving at `speed`, passes (0, 0) x / speed
/// later. Using the report nearest the CPA keeps the bias and speed errors of the far
/// reports out of the choice.
fn assumed_track(rows: &[(f64, f64, f64)], sensor_y: f64, bias_deg: f64, speed: f64) -> Leg {
    let course = 270f64.to_radians();
    let cpa_dir = wrap_2pi(bearing(0.0, sensor_y, 0.0, 0.0));
    let off = |b: f64| {
        let d = wrap_2pi((b - bias_deg).to_radians() - cpa_dir);
        d.min(std::f64::consts::TAU - d)
    };
    let &(t, b, _) = rows
        .iter()
        .min_by(|a, b| off(a.1).total_cmp(&off(b.1)))
        .expect("a run has reports");
    let theta = (b - bias_deg).to_radians();
    // The ray from (0, sensor_y) along theta meets y = 0 at parameter r.
    let r = -sensor_y / theta.cos();
    let x = r * theta.sin();
    let tau = t - r.abs() / paper_sound_speed();
    // Westbound: x(t) = -speed (t - t_cpa).
    let t_cpa = tau + x / speed;
    Leg {
        course,
        speed,
        x_ref: 0.0,
        y_ref: 0.0,
        t_ref: t_cpa,
        z: 0.0,
    }
}

/// Run #1: a truck at 20 mph past a sensor 100 m from its track, 25 reports.
///
/// Truth: the sensor at (0, 100); the prose gives its bias as -25 degrees, the printed REAL
/// rows as 0 (the "set -25" case, 4.9 m off, is the best of the three, which supports the
/// prose).
///
/// ASSUMED track (Figure 11 is lost): the line y = 0, westbound at 8.9408 m/s, z = 0. The
/// sensor is north of the track because the bias-corrected bearings (116..237 + 25 =
/// 141..262 degrees) lie south of it, and the target goes west because they turn clockwise
/// through south. The closest approach is at t = 46.10 s (emission time), from the report at
/// 46 s (153 + 25 = 178 degrees); see the rule in `assumed_track`. The corrected bearings
/// are not symmetric about south (39 degrees before, 82 after), so no straight track at
/// 20 mph fits all the reports: this is field data.
///
/// What we get (`locate_run`: passes 5, M 4, c at 15 C; senloc-core as of this writing)
/// beside the printed results:
/// - bias calculated: (-24.48, 87.46), bias -5.90 deg, 27.5 m off; printed (-38.22, 86.88),
///   -5.30 deg, 40.4 m;
/// - bias set 0: (-36.69, 90.08), 38.0 m off; printed (-50.52, 88.82), 51.7 m;
/// - bias set -25: (13.77, 87.45), 18.6 m off; printed (-3.74, 103.15), 4.9 m.
///
/// The estimated bias comes within 0.6 degree of the printed one: the triplet bias depends
/// on the track only through its course and the ratio of track distances, which the
/// assumption cannot get wrong at constant speed. The positions do depend on the assumed
/// CPA time, which moves them along the track (8.94 m per second): with the CPA 1.5 s
/// earlier (44.6 s) the first two cases land within 1.5 m of the printed points, while the
/// third stays 16 m short in y. We keep the rule above rather than fit the printed answers;
/// the real track (stake times, Figure 11) was probably not a constant-speed line.
pub fn run1() -> PaperRun {
    let truth = PaperTruth {
        x: 0.0,
        y: 100.0,
        bias_deg: -25.0,
        printed_real_alrot_deg: 0.0,
    };
    PaperRun {
        name: "Run #1",
        reports: observations(&RUN1_REPORTS),
        track: assumed_track(&RUN1_REPORTS, truth.y, truth.bias_deg, MPH_20),
        truth,
        cases: vec![
            PrintedCase {
                label: "rotational bias calculated",
                bias: BiasMode::Estimate,
                printed_x: -38.21974,
                printed_y: 86.88408,
                printed_alrot_deg: -5.29993,
                printed_radial_error: 40.40762,
            },
            PrintedCase {
                label: "rotational bias set = 0 degrees",
                bias: BiasMode::Given(0.0),
                printed_x: -50.52054,
                printed_y: 88.81540,
                printed_alrot_deg: 0.0,
                printed_radial_error: 51.74380,
            },
            PrintedCase {
                label: "rotational bias set -25 degrees",
                bias: BiasMode::Given((-25f64).to_radians()),
                printed_x: -3.74224,
                printed_y: 103.15131,
                printed_alrot_deg: -25.0,
                printed_radial_error: 4.89235,
            },
        ],
    }
}

/// Run #2: a truck at 9 m/s past a sensor on the other side of the track, CPA 100 m,
/// 7 reports.
///
/// Truth: the sensor at (0, -100); the prose gives its bias as 9 degrees, the printed REAL
/// rows as 0.
///
/// ASSUMED track (Figure 14 is lost): the line y = 0, westbound at 9 m/s, z = 0, so the
/// sensor is on the other (south) side of the same road as in Run #1. The bias-corrected
/// bearings (51..23 - 9 = 42..14 degrees) lie north-east and turn counter-clockwise towards
/// north, so the target is coming west towards its closest point and the reports end before
/// it: they never reach the CPA direction. The closest approach is at t = 34.47 s, from the
/// report at 32 s (23 - 9 = 14 degrees) by the rule in `assumed_track` (the median over all
/// seven reports of the same construction is also 34.47 s).
///
/// What we get beside the printed results:
/// - bias calculated: (-13.51, -42.66), bias -19.38 deg, 58.9 m off; printed (1.47,
///   -67.60), -23.99 deg, 32.4 m. Seven reports give few triplets, and the printed estimate
///   (-24 degrees against a true 9) is as poor, for the reason the report gives.
/// - bias set 0: (-14.90, -92.47), 16.7 m off; printed (-3.68, -86.62), 12.0 m.
///
/// The printed "bias set 0" table is not self-consistent: Y0 = -86.62461 gives a Y
/// difference of -13.37539, but the DIFFERENCE row prints -11.37539 and the RADIAL ERROR
/// 11.95482 agrees with the latter (Y0 = -88.62461). We keep Y0 and the radial error as
/// printed.
pub fn run2() -> PaperRun {
    let truth = PaperTruth {
        x: 0.0,
        y: -100.0,
        bias_deg: 9.0,
        printed_real_alrot_deg: 0.0,
    };
    PaperRun {
        name: "Run #2",
        reports: observations(&RUN2_REPORTS),
        track: assumed_track(&RUN2_REPORTS, truth.y, truth.bias_deg, 9.0),
        truth,
        cases: vec![
            PrintedCase {
                label: "bias calculated",
                bias: BiasMode::Estimate,
                printed_x: 1.47177,
                printed_y: -67.59963,
                printed_alrot_deg: -23.99265,
                printed_radial_error: 32.43378,
            },
            PrintedCase {
                label: "bias set = 0 degrees",
                bias: BiasMode::Given(0.0),
                printed_x: -3.67670,
                printed_y: -86.62461,
                printed_alrot_deg: 0.0,
                printed_radial_error: 11.95482,
            },
        ],
    }
}

/// Our answer for one printed case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseOutcome {
    pub printed: PrintedCase,
    pub x: f64,
    pub y: f64,
    pub bias_deg: f64,
    /// Distance from the run's true sensor position (the report's RADIAL ERROR).
    pub radial_error: f64,
}

/// Runs every printed case of a run through `locate_classic` on the assumed track.
pub fn locate_run(run: &PaperRun) -> Result<Vec<CaseOutcome>, CoreError> {
    let track = Track::Leg(run.track);
    let data = SensorData {
        sensor: run.name,
        passes: vec![TargetPass {
            target: "truck",
            track: &track,
            reports: run.reports.clone(),
        }],
    };
    run.cases
        .iter()
        .map(|case| {
            let s = locate_classic(&data, &paper_options(case.bias))?;
            Ok(CaseOutcome {
                printed: *case,
                x: s.x,
                y: s.y,
                bias_deg: s.bias.to_degrees(),
                radial_error: (s.x - run.truth.x).hypot(s.y - run.truth.y),
            })
        })
        .collect()
}
