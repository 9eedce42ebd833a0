//! The 1975 report's own numbers: Figure 4 (eq. 13 tabulated) beside what eq. 13 gives, and
//! the field Runs #1 and #2 of chapter 5 with their printed SPL results.
//!
//! Everything here is copied from the report text (NSWC/WOL/TR 76-8) except the Runs'
//! target tracks: Figures 11 and 14, which held them (with the stake times), did not survive
//! the scan. A straight constant-speed track is *recovered* from the printed reports
//! themselves, given the sensor's surveyed position and the bias the prose gives, by least
//! squares on the wrapped bearing residuals with the exact propagation delay
//! ([`recover_track`]).
//!
//! The fit is a small Levenberg-Marquardt of its own (three or four unknowns, a numerical
//! Jacobian): ml's solver fits a sensor to a known track, this the dual (a track to a known
//! sensor), and the workspace has no general least-squares dependency to lean on.

use senloc_core::angle::{bearing, wrap_2pi, wrap_pi};
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::propagation::emission_time_leg;
use senloc_core::sound::{sound_lag_angle, speed_of_sound};
use senloc_core::{CoreError, Leg, Observation, SensorData, TargetPass, Track, Trajectory};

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
    /// The track SPL is run on: [`PaperRun::fit`]'s (the report's figure is lost).
    pub track: Leg,
    /// How the track was recovered from the reports (speed held at the prose's).
    pub fit: TrackFit,
    /// The other reading of the prose: the sensor held at its 100 m from the track, the
    /// speed fitted.
    pub fit_speed_free: Option<TrackFit>,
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
        ..ClassicOptions::default()
    }
}

fn observations(rows: &[(f64, f64, f64)]) -> Vec<Observation> {
    rows.iter()
        .map(|&(time, b, weight)| Observation::new(time, b.to_radians()).with_weight(weight))
        .collect()
}

/// The start of the fit: the line y = 0 westbound (course 270) at `speed`, on the ground,
/// passing the sensor at (0, `sensor_y`) at its closest point (0, 0), at the time the
/// report whose bias-corrected bearing is nearest the CPA direction puts there (its ray
/// meets y = 0 at x, the sound left at `t - D/c`, and the target passes (0, 0) x / speed
/// later).
fn start_track(rows: &[(f64, f64, f64)], sensor_y: f64, bias_deg: f64, speed: f64) -> Leg {
    let course = 270f64.to_radians();
    let cpa_dir = wrap_2pi(bearing(0.0, sensor_y, 0.0, 0.0));
    let off = |b: f64| {
        let d = wrap_2pi((b - bias_deg).to_radians() - cpa_dir);
        d.min(std::f64::consts::TAU - d)
    };
    let (t, b) = rows
        .iter()
        .min_by(|a, b| off(a.1).total_cmp(&off(b.1)))
        .map_or((0.0, 0.0), |r| (r.0, r.1));
    let theta = (b - bias_deg).to_radians();
    let r = -sensor_y / theta.cos();
    let x = r * theta.sin();
    let tau = t - r.abs() / paper_sound_speed();
    Leg {
        course,
        speed,
        x_ref: 0.0,
        y_ref: 0.0,
        t_ref: tau + x / speed,
        z: 0.0,
    }
}

/// What [`recover_track`] fits besides the course and the time of closest approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackUnknowns {
    /// The speed is held (m/s), the distance from the sensor to the track is fitted.
    SpeedHeld(f64),
    /// The distance from the sensor to the track is held (m), the speed is fitted.
    DistanceHeld(f64),
}

/// A straight constant-speed track fitted to one sensor's reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackFit {
    /// The track: its reference point is the closest approach to the sensor, `t_ref` the
    /// time the target is there.
    pub leg: Leg,
    pub unknowns: TrackUnknowns,
    /// The bias the bearings were corrected by (degrees).
    pub bias_deg: f64,
    pub course_deg: f64,
    pub course_sd_deg: f64,
    /// Distance from the sensor to the track (m) and its standard deviation (0 when held).
    pub distance_m: f64,
    pub distance_sd_m: f64,
    pub speed: f64,
    pub speed_sd: f64,
    pub t_cpa: f64,
    pub t_cpa_sd: f64,
    /// Root mean square and largest wrapped bearing residual (degrees).
    pub rms_deg: f64,
    pub max_abs_deg: f64,
    pub n_reports: usize,
    pub iterations: usize,
    /// The bias the reports imply if the track ran due west (course 270 degrees): the
    /// course and the bias trade one for one (a rotation about the sensor).
    pub bias_if_due_west_deg: f64,
}

impl TrackFit {
    /// The same fit turned about the sensor until the track runs due west (course 270
    /// degrees): it fits the bearings exactly as well with the bias
    /// [`TrackFit::bias_if_due_west_deg`].
    pub fn due_west(&self, sensor: (f64, f64)) -> Leg {
        let phi = wrap_pi(270f64.to_radians() - self.leg.course);
        let (dx, dy) = (self.leg.x_ref - sensor.0, self.leg.y_ref - sensor.1);
        // A compass (clockwise) turn by phi: bearings from the sensor grow by phi.
        Leg {
            course: 270f64.to_radians(),
            x_ref: sensor.0 + dx * phi.cos() + dy * phi.sin(),
            y_ref: sensor.1 - dx * phi.sin() + dy * phi.cos(),
            ..self.leg
        }
    }
}

/// The leg of the fit's parameters: course, signed offset of the track from the sensor
/// (to the right of the course positive), CPA time, speed.
fn leg_of(p: &[f64; 4], sensor: (f64, f64)) -> Leg {
    let [course, offset, t_cpa, speed] = *p;
    // The unit vector to the right of the course (compass): (cos c, -sin c).
    Leg {
        course,
        speed,
        x_ref: sensor.0 + offset * course.cos(),
        y_ref: sensor.1 - offset * course.sin(),
        t_ref: t_cpa,
        z: 0.0,
    }
}

/// The wrapped residuals (radians) of the bearings, corrected by `bias`, against a leg.
fn residuals(
    reports: &[Observation],
    leg: &Leg,
    sensor: (f64, f64),
    bias: f64,
    c: f64,
) -> Result<Vec<f64>, CoreError> {
    reports
        .iter()
        .map(|o| {
            let tau = emission_time_leg(leg, [sensor.0, sensor.1, 0.0], o.time, c)?;
            let [x, y, _] = leg.position(tau);
            Ok(wrap_pi(
                o.bearing - bias - bearing(sensor.0, sensor.1, x, y),
            ))
        })
        .collect()
}

/// Solves the small symmetric positive definite system `a x = b` (Cholesky); `None` when
/// `a` is not positive definite.
fn solve_spd<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                // Not positive, or NaN.
                if d.is_nan() || d <= 0.0 {
                    return None;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    let mut y = [0.0; N];
    for i in 0..N {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        x[i] = (y[i] - (i + 1..N).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

/// Recovers a straight constant-speed track from one sensor's reports, given where the
/// sensor is and its bias (radians): course, time of closest approach and (by `unknowns`)
/// the distance or the speed, by Levenberg-Marquardt on the wrapped bearing residuals,
/// each with the exact emission time on the candidate track (sound at `c`). The fit is
/// local: `start` should lie in the right basin (for the chapter 5 runs a test checks that
/// no start on a grid of courses, offsets and times finds a smaller misfit).
pub fn recover_track(
    reports: &[Observation],
    sensor: (f64, f64),
    bias: f64,
    unknowns: TrackUnknowns,
    c: f64,
    start: &Leg,
) -> Result<TrackFit, CoreError> {
    const N: usize = 3;
    let n = reports.len();
    if n <= N {
        return Err(CoreError::InvalidOption(format!(
            "{n} reports cannot fix a track's {N} unknowns and its misfit"
        )));
    }
    // The start's signed offset: the sensor seen from the track's reference point.
    let (rx, ry) = (sensor.0 - start.x_ref, sensor.1 - start.y_ref);
    let offset0 = -(rx * start.course.cos() - ry * start.course.sin());
    let along = rx * start.course.sin() + ry * start.course.cos();
    let mut full = [
        start.course,
        offset0,
        start.t_ref + along / start.speed,
        start.speed,
    ];
    match unknowns {
        TrackUnknowns::SpeedHeld(v) => full[3] = v,
        TrackUnknowns::DistanceHeld(d) => full[1] = d * offset0.signum(),
    }
    // Which of the four the fit moves: course, time, then distance or speed.
    let free: [usize; N] = match unknowns {
        TrackUnknowns::SpeedHeld(_) => [0, 2, 1],
        TrackUnknowns::DistanceHeld(_) => [0, 2, 3],
    };
    let steps = [1e-6, 1e-4, 1e-5, 1e-5];
    let eval = |p: &[f64; 4]| -> Result<Vec<f64>, CoreError> {
        residuals(reports, &leg_of(p, sensor), sensor, bias, c)
    };
    let cost = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let jacobian = |p: &[f64; 4]| -> Result<Vec<[f64; N]>, CoreError> {
        let mut j = vec![[0.0; N]; n];
        for (k, &q) in free.iter().enumerate() {
            let (mut hi, mut lo) = (*p, *p);
            hi[q] += steps[q];
            lo[q] -= steps[q];
            let (rh, rl) = (eval(&hi)?, eval(&lo)?);
            for i in 0..n {
                j[i][k] = wrap_pi(rh[i] - rl[i]) / (2.0 * steps[q]);
            }
        }
        Ok(j)
    };
    let normal = |j: &[[f64; N]], r: &[f64]| {
        let mut a = [[0.0; N]; N];
        let mut g = [0.0; N];
        for (row, &ri) in j.iter().zip(r) {
            for u in 0..N {
                g[u] += row[u] * ri;
                for v in 0..N {
                    a[u][v] += row[u] * row[v];
                }
            }
        }
        (a, g)
    };
    let mut r = eval(&full)?;
    let mut f = cost(&r);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for it in 1..=200 {
        iterations = it;
        let j = jacobian(&full)?;
        let (a, g) = normal(&j, &r);
        let mut improved = false;
        while lambda < 1e12 {
            let mut damped = a;
            for u in 0..N {
                damped[u][u] += lambda * a[u][u].max(1e-12);
            }
            let Some(delta) = solve_spd(&damped, &g.map(|x| -x)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = full;
            for (k, &q) in free.iter().enumerate() {
                trial[q] += delta[k];
            }
            match eval(&trial) {
                Ok(rt) if cost(&rt) < f => {
                    let gain = f - cost(&rt);
                    full = trial;
                    r = rt;
                    f = cost(&r);
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = gain > 1e-15 * f.max(1e-30);
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    // The covariance of the free parameters from the misfit.
    let j = jacobian(&full)?;
    let (a, _) = normal(&j, &r);
    let s2 = f / (n - N) as f64;
    let mut sd = [0.0; 4];
    for (k, &q) in free.iter().enumerate() {
        let mut e = [0.0; N];
        e[k] = 1.0;
        if let Some(col) = solve_spd(&a, &e) {
            sd[q] = (s2 * col[k]).sqrt();
        }
    }
    let leg = leg_of(&full, sensor);
    let max_abs = r.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let course_deg = wrap_2pi(full[0]).to_degrees();
    Ok(TrackFit {
        leg,
        unknowns,
        bias_deg: bias.to_degrees(),
        course_deg,
        course_sd_deg: sd[0].to_degrees(),
        distance_m: full[1].abs(),
        distance_sd_m: sd[1],
        speed: full[3],
        speed_sd: sd[3],
        t_cpa: full[2],
        t_cpa_sd: sd[2],
        rms_deg: (f / n as f64).sqrt().to_degrees(),
        max_abs_deg: max_abs.to_degrees(),
        n_reports: n,
        iterations,
        bias_if_due_west_deg: bias.to_degrees()
            + wrap_pi(full[0] - 270f64.to_radians()).to_degrees(),
    })
}

/// A run's two fits: the speed held at the prose's (the track SPL runs on), and the
/// distance held at the prose's 100 m.
fn fits(rows: &[(f64, f64, f64)], truth: &PaperTruth, speed: f64) -> (TrackFit, Option<TrackFit>) {
    let reports = observations(rows);
    let sensor = (truth.x, truth.y);
    let bias = truth.bias_deg.to_radians();
    let c = paper_sound_speed();
    let start = start_track(rows, truth.y, truth.bias_deg, speed);
    let held = recover_track(
        &reports,
        sensor,
        bias,
        TrackUnknowns::SpeedHeld(speed),
        c,
        &start,
    );
    let free = recover_track(
        &reports,
        sensor,
        bias,
        TrackUnknowns::DistanceHeld(truth.y.abs()),
        c,
        &start,
    )
    .ok();
    // The printed reports are fixed: a failure here is a bug, and the start itself, a
    // track the prose describes, is what is left to run on.
    let held = held.unwrap_or(TrackFit {
        leg: start,
        unknowns: TrackUnknowns::SpeedHeld(speed),
        bias_deg: truth.bias_deg,
        course_deg: 270.0,
        course_sd_deg: f64::NAN,
        distance_m: truth.y.abs(),
        distance_sd_m: f64::NAN,
        speed,
        speed_sd: 0.0,
        t_cpa: start.t_ref,
        t_cpa_sd: f64::NAN,
        rms_deg: f64::NAN,
        max_abs_deg: f64::NAN,
        n_reports: rows.len(),
        iterations: 0,
        bias_if_due_west_deg: truth.bias_deg,
    });
    (held, free)
}

/// Run #1: a truck at 20 mph past a sensor 100 m from its track, 25 reports.
///
/// Truth: the sensor at (0, 100); the prose gives its bias as -25 degrees, the printed REAL
/// rows as 0 (the "set -25" case, 4.9 m off, is the best of the three, which supports the
/// prose). The track is recovered from the reports with that bias and the prose's 20 mph
/// ([`recover_track`]; see `senloc paper runs` for the numbers).
pub fn run1() -> PaperRun {
    let truth = PaperTruth {
        x: 0.0,
        y: 100.0,
        bias_deg: -25.0,
        printed_real_alrot_deg: 0.0,
    };
    let (fit, fit_speed_free) = fits(&RUN1_REPORTS, &truth, MPH_20);
    PaperRun {
        name: "Run #1",
        reports: observations(&RUN1_REPORTS),
        track: fit.leg,
        fit,
        fit_speed_free,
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
/// rows as 0. The track is recovered from the reports with that bias and the prose's 9 m/s.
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
    let (fit, fit_speed_free) = fits(&RUN2_REPORTS, &truth, 9.0);
    PaperRun {
        name: "Run #2",
        reports: observations(&RUN2_REPORTS),
        track: fit.leg,
        fit,
        fit_speed_free,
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
    /// Distance from the printed CALCULATED position (m).
    pub from_printed: f64,
}

/// Runs every printed case of a run through `locate_classic` on `track`.
pub fn locate_run_on(run: &PaperRun, track: &Leg) -> Result<Vec<CaseOutcome>, CoreError> {
    let track = Track::Leg(*track);
    let data = SensorData {
        sensor: run.name,
        passes: vec![TargetPass {
            target: "truck",
            track: &track,
            reports: run.reports.as_slice().into(),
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
                from_printed: (s.x - case.printed_x).hypot(s.y - case.printed_y),
            })
        })
        .collect()
}

/// Runs every printed case of a run through `locate_classic` on the recovered track.
pub fn locate_run(run: &PaperRun) -> Result<Vec<CaseOutcome>, CoreError> {
    locate_run_on(run, &run.track)
}

/// A printed case counts as reproduced where our point lies within this of the printed
/// CALCULATED point (m): about the smallest printed radial error (4.9 m, Run #1, bias set
/// -25).
pub const REPRODUCED_WITHIN_M: f64 = 5.0;

/// The rms bearing error that rounding to whole degrees alone gives: 1 / sqrt(12) degree.
pub fn rounding_rms_deg() -> f64 {
    1.0 / 12f64.sqrt()
}

/// What a run's printed reports imply, in sentences with the numbers: how well a straight
/// constant-speed track explains them, where it passes, the bias they imply with the track
/// due west, and each printed case beside SPL on the recovered track and on its due-west
/// turn.
pub fn findings(run: &PaperRun) -> Result<Vec<String>, CoreError> {
    let f = &run.fit;
    let sensor = (run.truth.x, run.truth.y);
    let mut out = vec![format!(
        "A straight track at the prose's {:.2} m/s fits the {} reports, corrected by the \
         prose's bias of {:.0} degrees, to {:.2} degrees rms (largest {:.1}); whole-degree \
         bearings alone would give {:.2}.{}",
        f.speed,
        f.n_reports,
        f.bias_deg,
        f.rms_deg,
        f.max_abs_deg,
        rounding_rms_deg(),
        if f.rms_deg > 3.0 * rounding_rms_deg() {
            " That is more than the rounding explains: the rest is the sensor's own error or \
             a truck that did not keep a straight course at a constant speed, which the \
             reports cannot tell apart. The real track (the lost figure, with the stake times) \
             is not recoverable from them; the straight one is their best summary."
        } else {
            ""
        }
    )];
    let mut s = format!(
        "It runs on course {:.1} ± {:.1} degrees and passes {:.1} ± {:.1} m from the sensor \
         (the prose: 100 m) at t = {:.2} ± {:.2} s.",
        f.course_deg, f.course_sd_deg, f.distance_m, f.distance_sd_m, f.t_cpa, f.t_cpa_sd
    );
    if let Some(g) = &run.fit_speed_free {
        s.push_str(&format!(
            " Held at 100 m, the fit needs {:.2} ± {:.2} m/s (rms {:.2} degrees).",
            g.speed, g.speed_sd, g.rms_deg
        ));
    }
    out.push(s);
    let west = f.due_west(sensor);
    let on_fit = locate_run_on(run, &run.track)?;
    let on_west = locate_run_on(run, &west)?;
    let estimated = |o: &[CaseOutcome]| {
        o.iter()
            .find(|c| c.printed.bias == BiasMode::Estimate)
            .map(|c| (c.bias_deg, c.printed.printed_alrot_deg))
    };
    if let (Some((bf, printed)), Some((bw, _))) = (estimated(&on_fit), estimated(&on_west)) {
        out.push(format!(
            "The bias and the course trade one for one (a turn about the sensor). Turned \
             until the track runs due west, as the printed frame suggests (the sensor at \
             (0, {:.0}), 100 m from the track), the same fit implies a bias of {:.2} degrees; \
             SPL's triplets estimate {:.2} on it and {:.2} on the recovered track; printed \
             {:.2}.",
            run.truth.y, f.bias_if_due_west_deg, bw, bf, printed
        ));
    }
    for (a, b) in on_fit.iter().zip(&on_west) {
        let p = &a.printed;
        let verdict = |o: &CaseOutcome| {
            if o.from_printed <= REPRODUCED_WITHIN_M {
                format!(
                    "reproduced ({:.1} m from the printed point)",
                    o.from_printed
                )
            } else {
                format!(
                    "not reproduced: the reports put the sensor at ({:.2}, {:.2}), {:.1} m from \
                     the truth and {:.1} m from the printed point",
                    o.x, o.y, o.radial_error, o.from_printed
                )
            }
        };
        out.push(format!(
            "{}: printed ({:.2}, {:.2}), {:.2} m from the truth. On the recovered track {}; \
             on the due-west track {}.",
            p.label,
            p.printed_x,
            p.printed_y,
            p.printed_radial_error,
            verdict(a),
            verdict(b)
        ));
    }
    Ok(out)
}
