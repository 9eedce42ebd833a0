//! Refining the field from its traffic, in the background (`senloc station --refine-every
//! SECONDS`): the reports of targets that have no GPS track, those of the latest window,
//! and the located sensors that heard them, calibrated together by senloc-app's
//! [`calibrate_reports`] (the one `senloc calibrate` runs): every lent sensor's position
//! and bias solved jointly with the vehicles' paths, anchored by each sensor's own estimate
//! (the GPS-logged passes that located it, to second order). The tracker's settings are
//! the paths' ([`crate::paths::settings`]), so the paths and the refinement read the
//! traffic alike.
//!
//! The located estimates are not replaced: they stay what `senloc locate` gives on the
//! stored data (the station's invariant). A refinement is an answer beside them, kept
//! in the database's history ([`crate::db::REFINEMENTS_KEPT`] of them) and drawn on the
//! map: where the traffic puts each sensor, how far that is from its estimate, and how
//! much surer it is.
//!
//! A refinement that refines no sensor (no traffic yet, too few sensors heard it) is an
//! attempt, shown with its reason but neither numbered nor kept: the history holds the
//! refinements that say something.
//!
//! The solver hands the refiner its inputs when a refinement is due and they changed
//! since the last one ([`Job`]); the refiner solves on its own thread (the joint solve
//! is serial), below ingest's priority, so a pass never waits for a refinement. Everything is bounded: the window,
//! the vehicles, the reports and the sensors a refinement takes.

use std::collections::BTreeMap;
use std::time::Duration;

use senloc_app::calibration::{CalibrateError, CalibrateOptions, calibrate_reports};
use senloc_io::{ResultsFile, ResultsMeta, SensorResult};

use crate::model::{
    PathEllipse, RefinedBump, RefinedSensor, RefinementAnswer, RefinementLeftOut, RefinementSummary,
};
use crate::state::Untracked;

/// The span of report time (s) a refinement takes the traffic from: the untracked
/// targets' reports no older than this before the newest of them.
pub const REFINE_WINDOW_S: f64 = 3600.0;

/// The most vehicles (untracked targets) one refinement takes: the latest heard.
pub const MAX_REFINE_TARGETS: usize = 500;

/// The most reports one refinement takes, of all vehicles together (the latest).
pub const MAX_REFINE_REPORTS: usize = 200_000;

/// The most sensors one refinement refines (those that heard the most of the window's
/// reports): the joint solve's reduced system is dense over them (1,000: 72 MB).
pub const MAX_REFINE_SENSORS: usize = 1_000;

/// The shortest and longest time between two refinements.
pub const MIN_REFINE_EVERY: Duration = Duration::from_secs(1);
pub const MAX_REFINE_EVERY: Duration = Duration::from_secs(86_400);

/// The rule of `--refine-every`: 1 s to a day.
pub fn every_rule(d: Duration) -> Result<Duration, String> {
    if d < MIN_REFINE_EVERY || d > MAX_REFINE_EVERY {
        return Err(format!(
            "refining every {} s: give {} to {} seconds",
            d.as_secs_f64(),
            MIN_REFINE_EVERY.as_secs(),
            MAX_REFINE_EVERY.as_secs()
        ));
    }
    Ok(d)
}

/// A located sensor lent to a refinement: its record, the settings version it was solved
/// with, and the number of its estimate.
#[derive(Debug, Clone)]
pub struct Lent {
    pub record: SensorResult,
    pub settings_version: u64,
    pub seq: u64,
    pub solved_ms: i64,
}

/// What a refinement is made of, as the solver hands it over.
pub struct Job {
    /// The located, reliable sensors that heard the window's reports.
    pub sensors: Vec<Lent>,
    pub meta: Option<ResultsMeta>,
    pub frame: Option<senloc_io::geo::LocalFrame>,
    /// The speed of sound of the settings (m/s).
    pub sound_speed: f64,
    pub untracked: Untracked,
}

/// Refines the field of `job`: the answer numbered `seq`, made at `made_ms` (its
/// `took_ms` is the caller's to set). A window with no traffic, too few sensors, or
/// anchors that leave the field free is an answer with the reason, not an error.
pub fn make(job: Job, seq: u64, made_ms: i64) -> RefinementAnswer {
    let Job {
        sensors,
        meta,
        frame,
        sound_speed,
        untracked,
    } = job;
    let mut answer = RefinementAnswer {
        seq,
        made_ms,
        window_s: REFINE_WINDOW_S,
        window_end: untracked.window_end,
        ..RefinementAnswer::default()
    };
    if untracked.before_window > 0 {
        answer.notes.push(format!(
            "{} reports of untracked targets are older than the window ({REFINE_WINDOW_S} s \
             before the newest): not used",
            untracked.before_window
        ));
    }
    if untracked.targets_dropped > 0 || untracked.reports_dropped > 0 {
        answer.notes.push(format!(
            "{} targets and {} reports beyond the bounds ({MAX_REFINE_TARGETS} targets, \
             {MAX_REFINE_REPORTS} reports a refinement; the latest kept): not used",
            untracked.targets_dropped, untracked.reports_dropped
        ));
    }
    if untracked.reports.is_empty() {
        answer.reason = Some(
            "no report of a target without a GPS track in the window: no traffic to refine \
             the field with"
                .into(),
        );
        return answer;
    }
    // The sensors that heard the most, where more heard than a refinement takes.
    let mut heard: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &untracked.reports {
        *heard.entry(r.row.sensor.as_str()).or_default() += 1;
    }
    let mut lent: Vec<&Lent> = sensors
        .iter()
        .filter(|s| crate::paths::usable(&s.record) && heard.contains_key(s.record.id.as_str()))
        .collect();
    if lent.len() > MAX_REFINE_SENSORS {
        lent.sort_by(|a, b| {
            heard[b.record.id.as_str()]
                .cmp(&heard[a.record.id.as_str()])
                .then_with(|| a.record.id.cmp(&b.record.id))
        });
        answer.notes.push(format!(
            "{} sensors heard the traffic; the {MAX_REFINE_SENSORS} that heard the most are \
             refined",
            lent.len()
        ));
        lent.truncate(MAX_REFINE_SENSORS);
    }
    lent.sort_by(|a, b| a.record.id.cmp(&b.record.id));
    answer.n_sensors = lent.len();
    answer.settings_version = lent.iter().map(|s| s.settings_version).min();
    if lent.len() < 2 {
        let only: Vec<&str> = heard.keys().copied().take(5).collect();
        answer.reason = Some(format!(
            "the untracked targets were heard by {} sensor{} ({}{}), {} of them located \
             (and not unreliable): a vehicle's path needs two located sensors' bearings to \
             cross",
            heard.len(),
            if heard.len() == 1 { "" } else { "s" },
            only.join(", "),
            if heard.len() > only.len() {
                ", ..."
            } else {
                ""
            },
            lent.len()
        ));
        return answer;
    }
    let meta = meta.unwrap_or_default();
    let field = ResultsFile {
        sensors: lent.iter().map(|s| s.record.clone()).collect(),
        failed: Vec::new(),
        meta,
    };
    let records: Vec<(&SensorResult, u64)> = lent
        .iter()
        .map(|s| (&s.record, s.settings_version))
        .collect();
    let settings = crate::paths::settings(&crate::paths::Field {
        records,
        meta: Some(&field.meta),
        frame,
        sound_speed,
    });
    // Only the sensors heard are lent, so a report of another is one the field lacks.
    let reports: Vec<_> = {
        let ids: std::collections::BTreeSet<&str> =
            lent.iter().map(|s| s.record.id.as_str()).collect();
        untracked
            .reports
            .iter()
            .filter(|r| ids.contains(r.row.sensor.as_str()))
            .cloned()
            .collect()
    };
    let run = match calibrate_reports(
        &field,
        &reports,
        &settings,
        &[],
        &CalibrateOptions::default(),
    ) {
        Ok(r) => r,
        Err(e) => {
            answer.reason = Some(match e {
                CalibrateError::Unfixed(m) => format!(
                    "the traffic cannot refine the field: {m} (the anchors are the sensors' \
                     own estimates)"
                ),
                other => format!("the traffic cannot refine the field: {other}"),
            });
            return answer;
        }
    };
    answer.notes.extend(run.notes.iter().cloned());
    if let Some(m) = &run.field.meta.calibration {
        answer.vehicles = m.vehicles;
        answer.iterations = m.iterations;
        answer.converged = m.converged;
        answer.vehicles_left_out = m
            .vehicles_left_out
            .iter()
            .map(|l| RefinementLeftOut {
                vehicle: l.vehicle.clone(),
                reason: l.reason.clone(),
            })
            .collect();
        if !m.converged {
            answer.notes.push(format!(
                "the joint solve did not converge in {} iterations: the refinement is where \
                 it stopped",
                m.iterations
            ));
        }
    }
    for (was, now) in lent.iter().zip(&run.field.sensors) {
        let Some(c) = &now.calibration else { continue };
        // A number that is not one would be written as null, and the answer not read back.
        if ![
            now.x,
            now.y,
            now.bias_deg,
            c.moved_m,
            c.bias_change_deg,
            c.sd_after_m,
        ]
        .iter()
        .all(|v| v.is_finite())
        {
            answer.notes.push(format!(
                "sensor {}: the joint solve gave no finite refinement: left out",
                now.id
            ));
            continue;
        }
        answer.sensors.push(RefinedSensor {
            id: now.id.clone(),
            seq,
            made_ms,
            x: now.x,
            y: now.y,
            lat: now.lat,
            lon: now.lon,
            bias_deg: now.bias_deg,
            sd_x: now.sd_x,
            sd_y: now.sd_y,
            sd_bias_deg: now.sd_bias_deg,
            ellipse95: now.ellipse95.as_ref().map(|e| PathEllipse {
                semi_major_m: e.semi_major_m,
                semi_minor_m: e.semi_minor_m,
                orientation_deg: e.orientation_deg,
            }),
            from_seq: was.seq,
            from_solved_ms: was.solved_ms,
            from_x: was.record.x,
            from_y: was.record.y,
            moved_m: c.moved_m,
            bias_change_deg: c.bias_change_deg,
            sd_before_m: c.sd_before_m,
            sd_after_m: c.sd_after_m,
            traffic_reports: c.traffic_reports,
            outliers: c.outliers,
            bump: c.bump.as_ref().map(|b| RefinedBump {
                between_s: b.between_s,
                bias_before_deg: b.bias_before_deg,
                bias_after_deg: b.bias_after_deg,
            }),
        });
    }
    answer.reports = answer.sensors.iter().map(|s| s.traffic_reports).sum();
    if answer.sensors.is_empty() {
        answer.reason = Some("the joint solve refined no sensor".into());
    }
    answer
}

/// What the history keeps of a refinement beside its sensors: the answer without them,
/// and its summary (which sums up their moves).
#[derive(serde::Serialize, serde::Deserialize)]
struct Kept {
    answer: RefinementAnswer,
    summary: RefinementSummary,
}

/// The history's row of a refinement: what is kept of it and each sensor's record, as
/// JSON.
pub fn row(a: &RefinementAnswer) -> crate::db::RefinementRow {
    let kept = Kept {
        answer: RefinementAnswer {
            sensors: Vec::new(),
            ..a.clone()
        },
        summary: a.summary(),
    };
    crate::db::RefinementRow {
        seq: a.seq,
        made_ms: a.made_ms,
        summary: serde_json::to_string(&kept).unwrap_or_default(),
        sensors: a
            .sensors
            .iter()
            .map(|s| (s.id.clone(), serde_json::to_string(s).unwrap_or_default()))
            .collect(),
    }
}

/// The summary of a kept refinement (`row`'s); `None` where the text is not one (a
/// later senloc's).
pub fn summary_of(kept: &str) -> Option<RefinementSummary> {
    serde_json::from_str::<Kept>(kept).ok().map(|k| k.summary)
}

/// A kept refinement whole (`row`'s text and sensors); `None` where the text is not one.
pub fn from_row(kept: &str, sensors: &[String]) -> Option<RefinementAnswer> {
    let mut a = serde_json::from_str::<Kept>(kept).ok()?.answer;
    a.sensors = sensors
        .iter()
        .filter_map(|s| serde_json::from_str(s).ok())
        .collect();
    Some(a)
}
