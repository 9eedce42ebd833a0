//! Calibrating a located field from ordinary traffic (`senloc calibrate`): the field's
//! results and the vehicles' reports turned into the joint solve's inputs
//! ([`senloc_core::calibrate`]), and the refined field written back as results.
//!
//! The anchors: each sensor's record brings its estimate and covariance of (x, y, bias)
//! (as [`crate::tracking::sensor_covariance`] reads it) as a prior: the GPS-logged
//! passes `locate` used, to second order. A sensor without one (the classic method's)
//! starts at its estimate, unanchored. Surveyed sensors (`known`) add their position's
//! information. The vehicles: one per `target` label; reports that name none are
//! associated with the field as it stands, as `track` does.
//!
//! The refined record keeps the locate run's status, warnings and counts; its position,
//! bias, sds, ellipse and covariance are the calibration's, and `calibration` says how
//! far it moved and how much surer it is. A sensor whose bias the traffic says changed
//! ([`senloc_core::calibrate::change`]) is recorded as it is after the change, its
//! `calibration.bump` saying when and what it was before.

use crate::tracking::{TrackRunError, TrackSettings, group_by_target, own_reports};
use senloc_core::calibrate::change::{ChangeOptions, calibrate_with_changes};
use senloc_core::calibrate::{CalError, CalOptions, CalSensor, Prior};
use senloc_core::tracking::associate::{AssociateOptions, associate};
use senloc_core::tracking::{TrackReport, TrackSensor};
use senloc_core::uncertainty::Ellipse;
use senloc_io::reports::TimedReport;
use senloc_io::write::{
    BumpRecord, CalibrationMeta, Ellipse95, HarmonicsRecord, LeftOut, MotionSd, ResultsFile,
    SensorCalibration,
};

/// A surveyed sensor: its position in the field's frame (m) and that position's sd (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Surveyed {
    pub id: String,
    pub x: f64,
    pub y: f64,
    pub sd_m: f64,
}

/// Why a field cannot be calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrateError {
    #[error("{0}")]
    Input(String),
    /// The anchors leave the field free to move: no answer is given.
    #[error("{0}")]
    Unfixed(String),
    #[error("{0}")]
    Solve(String),
}

impl From<TrackRunError> for CalibrateError {
    fn from(e: TrackRunError) -> Self {
        CalibrateError::Input(e.to_string())
    }
}

/// A calibration run: the refined field, and what a user should know.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateRun {
    pub field: ResultsFile,
    pub notes: Vec<String>,
    /// Reports of sensors the field does not hold (or left out).
    pub reports_unplaced: usize,
    /// How unlabelled reports were associated, where they were.
    pub association: Option<crate::tracking::AssociationCounts>,
}

impl CalibrateRun {
    /// Whether every vehicle was used, the solve converged and nothing was left out.
    pub fn complete(&self) -> bool {
        let m = self.field.meta.calibration.as_ref();
        self.notes.is_empty()
            && self.reports_unplaced == 0
            && m.is_some_and(|m| m.converged && m.vehicles_left_out.is_empty())
    }
}

/// A sensor's prior with its surveyed position added ([`Prior::and`]).
fn with_survey(prior: Option<Prior>, s: &Surveyed, bias: f64) -> Option<Prior> {
    let w = 1.0 / (s.sd_m * s.sd_m);
    let survey = Prior {
        mean: [s.x, s.y, bias],
        info: [[w, 0.0, 0.0], [0.0, w, 0.0], [0.0, 0.0, 0.0]],
    };
    match prior {
        None => Some(survey),
        Some(p) => p.and(&survey),
    }
}

/// The unnamed `reports` associated with `sensors` (as [`associate`] does), each
/// vehicle's reports naming their sensor as `back` maps it.
fn associated(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &senloc_core::tracking::TrackOptions,
    back: &dyn Fn(usize) -> usize,
) -> Result<(crate::tracking::AssociationCounts, Vec<Vec<TrackReport>>), CalibrateError> {
    let out = associate(sensors, reports, &AssociateOptions::new(*opts))
        .map_err(|e| CalibrateError::Input(e.to_string()))?;
    let counts = crate::tracking::AssociationCounts {
        assigned: out.assigned,
        shared: out.shared,
        clutter: out.clutter,
    };
    let own = own_reports(&out, reports)
        .into_iter()
        .map(|v| {
            v.into_iter()
                .map(|r| TrackReport {
                    sensor: back(r.sensor),
                    ..r
                })
                .collect()
        })
        .collect();
    Ok((counts, own))
}

/// The change test's false-alarm rate per sensor that `calibrate` uses unless told.
pub const BUMP_FALSE_ALARM: f64 = 1e-3;

/// What a calibration does beyond the joint solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrateOptions {
    /// Each sensor tested for a change of its bias at this false-alarm rate (per sensor,
    /// at most; 0 tests none).
    pub false_alarm: f64,
    /// The highest order of harmonics of the bearing in each sensor's bias (0: a
    /// constant bias; up to `calibrate::MAX_HARMONIC_ORDER`).
    pub harmonics: usize,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            false_alarm: BUMP_FALSE_ALARM,
            harmonics: 0,
        }
    }
}

/// Calibrates `field` from the vehicles' `reports`, anchored by the field's own records
/// and the `surveyed` sensors, as `how` says.
pub fn calibrate_reports(
    field: &ResultsFile,
    reports: &[TimedReport],
    settings: &TrackSettings,
    surveyed: &[Surveyed],
    how: &CalibrateOptions,
) -> Result<CalibrateRun, CalibrateError> {
    let false_alarm = how.false_alarm;
    if !(0.0..1.0).contains(&false_alarm) {
        return Err(CalibrateError::Input(format!(
            "the false-alarm rate {false_alarm}: expected at least 0 and below 1"
        )));
    }
    if how.harmonics > senloc_core::calibrate::MAX_HARMONIC_ORDER {
        return Err(CalibrateError::Input(format!(
            "harmonics of order {}: expected 0 to {}",
            how.harmonics,
            senloc_core::calibrate::MAX_HARMONIC_ORDER
        )));
    }
    let mut notes = Vec::new();
    let survey: std::collections::HashMap<&str, &Surveyed> =
        surveyed.iter().map(|s| (s.id.as_str(), s)).collect();
    // The field's sensors as the solve takes them: where each starts, its noise, its
    // anchor; by index, with the record it came from.
    let mut sensors: Vec<CalSensor> = Vec::new();
    let mut records: Vec<usize> = Vec::new();
    for (k, s) in field.sensors.iter().enumerate() {
        let Some(sigma) = settings.sigma_deg.or(s.sigma_deg).filter(|v| *v > 0.0) else {
            notes.push(format!(
                "sensor {} has no bearing noise in the field's results: left as it is (give \
                 the noise for every sensor)",
                s.id
            ));
            continue;
        };
        let bias = (s.bias_deg - s.convergence_deg.unwrap_or(0.0)).to_radians();
        let mut prior = crate::tracking::sensor_covariance(s)
            .and_then(|c| Prior::from_cov([s.x, s.y, bias], c));
        if let Some(sv) = survey.get(s.id.as_str()) {
            prior = with_survey(prior, sv, bias);
        }
        sensors.push(CalSensor {
            x: s.x,
            y: s.y,
            bias,
            sigma: sigma.to_radians(),
            clock: s.clock_offset_s.unwrap_or(0.0),
            prior,
        });
        records.push(k);
    }
    for sv in surveyed {
        if !field.sensors.iter().any(|s| s.id == sv.id) {
            notes.push(format!(
                "surveyed sensor {} is not in the field's results: not used",
                sv.id
            ));
        }
    }
    let ids: Vec<&str> = records
        .iter()
        .map(|&k| field.sensors[k].id.as_str())
        .collect();
    let (groups, unplaced, labelled) = group_by_target(&ids, &field.meta, reports, settings)?;
    let opts = settings.options();
    let mut association = None;
    let mut unlabelled = None;
    let (mut names, mut vehicles): (Vec<String>, Vec<Vec<TrackReport>>) = if labelled {
        groups.into_iter().unzip()
    } else {
        let Some((_, reps)) = groups.into_iter().next() else {
            return Err(CalibrateError::Input(
                "no report names a sensor of the field".into(),
            ));
        };
        let as_track: Vec<TrackSensor> = sensors.iter().map(CalSensor::track_sensor).collect();
        let (counts, own) = associated(&as_track, &reps, &opts, &|i| i)?;
        association = Some(counts);
        unlabelled = Some(reps);
        ((1..=own.len()).map(|k| format!("T{k}")).collect(), own)
    };
    if vehicles.is_empty() {
        return Err(CalibrateError::Input(
            "no vehicle found in the reports: none of their bearings cross often enough at \
             one place to start a path"
                .into(),
        ));
    }
    let change = ChangeOptions {
        false_alarm,
        ..ChangeOptions::default()
    };
    let solve = |vehicles: &[Vec<TrackReport>]| {
        let cal_opts = CalOptions {
            harmonics: how.harmonics,
            ..CalOptions::new(opts)
        };
        calibrate_with_changes(&sensors, vehicles, &cal_opts, &change).map_err(|e| match e {
            CalError::Unfixed(_) => CalibrateError::Unfixed(e.to_string()),
            CalError::Core(c) => CalibrateError::Solve(c.to_string()),
        })
    };
    let (mut cal, mut bumped) = solve(&vehicles)?;
    // Unnamed reports were associated with the field as it stood: a bumped sensor's
    // reports after its change, off by the change, fell outside the gates as clutter.
    // Associated again with each such sensor as it is after its change, and solved again.
    if let Some(reps) = unlabelled
        .as_ref()
        .filter(|_| bumped.iter().any(|b| b.after.is_some()))
    {
        let mut as_track: Vec<TrackSensor> = cal
            .sensors
            .iter()
            .zip(&sensors)
            .map(|(e, s)| {
                CalSensor {
                    x: e.x,
                    y: e.y,
                    bias: e.bias,
                    ..*s
                }
                .track_sensor()
            })
            .collect();
        let n = as_track.len();
        let mut split = vec![None; n];
        let mut of = Vec::new();
        for b in &bumped {
            if let Some(a) = b.after {
                split[b.sensor] = Some((b.change.between[1], as_track.len()));
                as_track.push(
                    CalSensor {
                        x: a.x,
                        y: a.y,
                        bias: a.bias,
                        ..sensors[b.sensor]
                    }
                    .track_sensor(),
                );
                of.push(b.sensor);
            }
        }
        let moved: Vec<TrackReport> = reps
            .iter()
            .map(|r| match split[r.sensor] {
                Some((t, v)) if r.t >= t => TrackReport { sensor: v, ..*r },
                _ => *r,
            })
            .collect();
        let back = |i: usize| if i < n { i } else { of[i - n] };
        let (counts, own) = associated(&as_track, &moved, &opts, &back)?;
        if !own.is_empty() {
            (cal, bumped) = solve(&own)?;
            association = Some(counts);
            names = (1..=own.len()).map(|k| format!("T{k}")).collect();
            vehicles = own;
        }
    }
    let frame = crate::tracking::field_frame(field)?;
    let mut out = field.clone();
    for (i, ((was, &k), start)) in cal.sensors.iter().zip(&records).zip(&sensors).enumerate() {
        let bump = bumped.iter().find(|b| b.sensor == i);
        // A bumped sensor's record is the sensor as it is now: after the change.
        let est = bump.and_then(|b| b.after.as_ref()).unwrap_or(was);
        let Some(c) = est.cov else { continue };
        let rec = &mut out.sensors[k];
        let before = rec
            .sd_x
            .zip(rec.sd_y)
            .map(|(a, b)| a.hypot(b))
            .filter(|_| start.prior.is_some());
        let conv = rec.convergence_deg.unwrap_or(0.0);
        let bias_deg = est.bias.to_degrees() + conv;
        let e = Ellipse::from_cov(
            [[c[0][0], c[0][1]], [c[1][0], c[1][1]]],
            senloc_core::dist::CHI2_2_95,
        );
        rec.calibration = Some(Box::new(SensorCalibration {
            moved_m: (est.x - rec.x).hypot(est.y - rec.y),
            bias_change_deg: bias_deg - rec.bias_deg,
            sd_before_m: before,
            sd_after_m: (c[0][0] + c[1][1]).sqrt(),
            traffic_reports: est.reports,
            outliers: est.outliers,
            bump: bump.map(|b| {
                let sd = |e: &senloc_core::calibrate::SensorEstimate| {
                    e.cov.map(|c| c[2][2].sqrt().to_degrees())
                };
                BumpRecord {
                    between_s: b.change.between,
                    bracket_s: b.change.bracket,
                    z: b.change.z,
                    threshold: b.change.threshold,
                    false_alarm,
                    bias_before_deg: was.bias.to_degrees() + conv,
                    sd_bias_before_deg: sd(was),
                    x_before: was.x,
                    y_before: was.y,
                    bias_after_deg: b.after.map(|a| a.bias.to_degrees() + conv),
                    sd_bias_after_deg: b.after.as_ref().and_then(sd),
                    moved_m: b.after.map(|a| (a.x - was.x).hypot(a.y - was.y)),
                    reports_before: was.reports,
                    reports_after: b.after.map_or(0, |a| a.reports),
                }
            }),
            harmonics: cal.harmonics.get(i).and_then(Option::as_ref).map(|h| {
                let deg = |v: &[f64], odd: usize| -> Vec<f64> {
                    v.iter()
                        .skip(odd)
                        .step_by(2)
                        .map(|x| x.to_degrees())
                        .collect()
                };
                let sd = h.sd();
                HarmonicsRecord {
                    order: h.order,
                    cos_deg: deg(&h.coef, 0),
                    sin_deg: deg(&h.coef, 1),
                    sd_cos_deg: deg(&sd, 0),
                    sd_sin_deg: deg(&sd, 1),
                    bic: h.bic.clone(),
                }
            }),
        }));
        rec.x = est.x;
        rec.y = est.y;
        rec.bias_deg = bias_deg;
        rec.sd_x = Some(c[0][0].sqrt());
        rec.sd_y = Some(c[1][1].sqrt());
        rec.cov_xy = Some(c[0][1]);
        rec.sd_bias_deg = rec.bias_estimated.then(|| c[2][2].sqrt().to_degrees());
        rec.ellipse95 = Some(Ellipse95::from(e));
        rec.covariance = Some(crate::pipeline::covariance_of(
            c.iter().map(|row| row.to_vec()).collect(),
        ));
        if let Some(f) = &frame {
            let (lat, lon) = f.ground_to_geodetic(est.x, est.y);
            rec.lat = Some(lat);
            rec.lon = Some(lon);
        }
    }
    let left_out: Vec<LeftOut> = cal
        .paths
        .iter()
        .zip(&names)
        .filter_map(|(p, n)| {
            p.as_ref().err().map(|why| LeftOut {
                vehicle: n.clone(),
                reason: why.clone(),
            })
        })
        .collect();
    out.meta.calibration = Some(CalibrationMeta {
        vehicles: cal.paths.iter().filter(|p| p.is_ok()).count(),
        vehicles_left_out: left_out,
        reports: vehicles.iter().map(Vec::len).sum(),
        iterations: cal.iterations,
        converged: cal.converged,
        motions: cal
            .motions
            .iter()
            .map(|(m, sd)| MotionSd {
                motion: m.code().into(),
                sd_m: *sd,
            })
            .collect(),
        bump_false_alarm: false_alarm,
        bumped: bumped.len(),
        harmonics: how.harmonics,
    });
    Ok(CalibrateRun {
        field: out,
        notes,
        reports_unplaced: unplaced,
        association,
    })
}
