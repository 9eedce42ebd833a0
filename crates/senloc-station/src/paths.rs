//! The live paths of targets nobody logged: the reports that wait for a track of a target
//! that has none ([`crate::state::Store::untracked`]), those of the latest window, tracked
//! with the field as the station has located it, by senloc-app's tracker
//! ([`senloc_app::tracking::track_with_records`], the one `senloc track` runs), one path
//! per target. The solver makes them after a pass ([`make`]); the API serves what it
//! made (`GET /v1/paths`, `/v1/paths.geojson`) and an event says when they changed.
//!
//! Everything is bounded, as a network service's must be: the window's span of report
//! time, the targets and reports it takes, the points a path keeps and the ellipses the
//! GeoJSON draws.

use std::collections::BTreeMap;

use senloc_app::tracking::{
    TrackSettings, gap_words, meta_epoch, point_ellipse95, track_with_records, write_track_gis,
};
use senloc_core::ml::Medium;
use senloc_core::tracking::PointStatus;
use senloc_io::{ResultsMeta, SensorResult, Status};

use crate::model::{PathEllipse, PathGap, PathPoint, PathTrack, PathsAnswer};
use crate::state::Untracked;

/// The span of report time (s) the paths are tracked over: the reports of the untracked
/// targets no older than this before the newest of them. A smoother over a sliding
/// window: each pass tracks the window anew, so its cost does not grow with the record.
pub const PATH_WINDOW_S: f64 = 300.0;

/// The most targets tracked in one window (the latest heard; the rest are counted in the
/// notes).
pub const MAX_PATH_TARGETS: usize = 100;

/// The most reports tracked in one window, of all targets together (the latest).
pub const MAX_PATH_REPORTS: usize = 20_000;

/// The output step of a path (s): one point every 2 s.
pub const PATH_STEP_S: f64 = 2.0;

/// The most points a path keeps (thinned evenly beyond; the window at the step gives 151).
pub const MAX_PATH_POINTS: usize = 400;

/// The GeoJSON draws a 95% ellipse every this many points of a path (every 10 s).
pub const PATH_ELLIPSE_EVERY: usize = 5;

/// What the solver publishes of the paths: the answer of `GET /v1/paths` and the GeoJSON
/// document of `/v1/paths.geojson` (made once here, not at every request; `None` where
/// the station's frame has no place on the earth).
#[derive(Debug, Default)]
pub struct Published {
    pub answer: PathsAnswer,
    pub geojson: Option<axum::body::Bytes>,
}

/// The field the paths are tracked with: each located (not unreliable) sensor's current
/// record with the settings version it was solved with.
pub struct Field<'a> {
    pub records: Vec<(&'a SensorResult, u64)>,
    pub meta: Option<&'a ResultsMeta>,
    pub frame: Option<senloc_io::geo::LocalFrame>,
    /// The speed of sound of the settings (m/s).
    pub sound_speed: f64,
}

/// Whether a sensor's estimate lends itself to the tracker: located, not unreliable (an
/// unreliable one's covariance means nothing).
pub fn usable(r: &SensorResult) -> bool {
    r.status == Status::Located
}

/// The tracker's settings in the station: `senloc track`'s defaults (a robust loss, the
/// knots widened where reports are sparse), the settings' speed of sound, the field's wind
/// where it is estimated, and the station's step.
pub fn settings(field: &Field<'_>) -> TrackSettings {
    let wind = field
        .meta
        .and_then(|m| m.wind.as_ref())
        .map_or([0.0, 0.0], |w| [w.east_m_s, w.north_m_s]);
    TrackSettings {
        medium: Medium {
            c: field.sound_speed,
            wind,
            sensor_z: 0.0,
        },
        time_offset: 0.0,
        sigma_deg: None,
        knot_spacing_s: None,
        step_s: PATH_STEP_S,
        min_crossing_deg: senloc_app::tracking::DEFAULT_MIN_CROSSING_DEG,
        loss: senloc_app::settings::LossName::Huber.loss(),
    }
}

/// The paths of `untracked` with `field`: every target's path (or why it has none), and
/// the GeoJSON where the frame is on the earth. A field of fewer than two usable sensors,
/// or no untracked report, is an empty answer with the reason, not an error.
pub fn make(field: &Field<'_>, untracked: Untracked, seq: u64, made_ms: i64) -> Published {
    let mut answer = PathsAnswer {
        window_s: PATH_WINDOW_S,
        window_end: untracked.window_end,
        step_s: PATH_STEP_S,
        time_epoch: field.meta.and_then(|m| m.time_epoch.clone()),
        seq,
        made_ms,
        ..PathsAnswer::default()
    };
    if untracked.before_window > 0 {
        answer.notes.push(format!(
            "{} waiting reports of untracked targets are older than the window ({} s before \
             the newest): not tracked",
            untracked.before_window, PATH_WINDOW_S
        ));
    }
    if untracked.targets_dropped > 0 || untracked.reports_dropped > 0 {
        answer.notes.push(format!(
            "{} targets and {} reports beyond the bounds ({MAX_PATH_TARGETS} targets, \
             {MAX_PATH_REPORTS} reports a window; the latest kept): not tracked",
            untracked.targets_dropped, untracked.reports_dropped
        ));
    }
    // Only the sensors the window's reports name are lent: the others add nothing.
    let heard: std::collections::BTreeSet<&str> = untracked
        .reports
        .iter()
        .map(|r| r.row.sensor.as_str())
        .collect();
    let records: Vec<(&SensorResult, u64)> = field
        .records
        .iter()
        .copied()
        .filter(|(r, _)| usable(r) && heard.contains(r.id.as_str()))
        .collect();
    answer.n_sensors = records.len();
    answer.settings_version = records.iter().map(|r| r.1).min();
    if untracked.reports.is_empty() {
        answer.reason = Some(
            "no report of a target without a GPS track waits in the window: nothing to track"
                .into(),
        );
        return Published {
            answer,
            geojson: None,
        };
    }
    if records.len() < 2 {
        answer.reason = Some(format!(
            "{} of the sensors that heard the untracked targets are located (and not \
             unreliable): a path needs two sensors' bearings to cross",
            records.len()
        ));
        return Published {
            answer,
            geojson: None,
        };
    }
    let empty = ResultsMeta::default();
    let meta = field.meta.unwrap_or(&empty);
    let run = match track_with_records(
        records.iter().map(|r| r.0),
        meta,
        &untracked.reports,
        &settings(field),
    ) {
        Ok(r) => r,
        Err(e) => {
            answer.reason = Some(format!("the untracked reports cannot be tracked: {e}"));
            return Published {
                answer,
                geojson: None,
            };
        }
    };
    let mut run = run;
    answer.notes.extend(run.notes.iter().cloned());
    let mut n_reports: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &untracked.reports {
        if let Some(t) = r.row.target.as_deref() {
            *n_reports.entry(t).or_default() += 1;
        }
    }
    let end = untracked.window_end.unwrap_or(0.0);
    for tr in &mut run.targets {
        // The per-report fit is not shown: a path keeps only its points, thinned.
        if let Ok(sol) = &mut tr.result {
            sol.taus = Vec::new();
            sol.residuals = Vec::new();
            sol.weights = Vec::new();
            let step = sol.points.len().div_ceil(MAX_PATH_POINTS).max(1);
            if step > 1 {
                sol.points = sol.points.iter().step_by(step).copied().collect();
            }
        }
        let last = untracked.last.get(&tr.target).copied().unwrap_or(end);
        let mut path = PathTrack {
            target: tr.target.clone(),
            age_s: (end - last).max(0.0),
            last_report_time: last,
            n_reports: n_reports.get(tr.target.as_str()).copied().unwrap_or(0),
            converged: false,
            error: None,
            points: Vec::new(),
            gaps: Vec::new(),
        };
        match &tr.result {
            Ok(sol) => {
                path.converged = sol.converged;
                path.points = sol
                    .points
                    .iter()
                    .map(|p| {
                        let ll = field
                            .frame
                            .as_ref()
                            .map(|f| f.ground_to_geodetic(p.pos[0], p.pos[1]));
                        let (status, reason, ellipse95) = match p.status {
                            PointStatus::Tracked => {
                                let e = point_ellipse95(p);
                                (
                                    "tracked",
                                    None,
                                    Some(PathEllipse {
                                        semi_major_m: e.semi_major_m,
                                        semi_minor_m: e.semi_minor_m,
                                        orientation_deg: e.orientation_deg,
                                    }),
                                )
                            }
                            PointStatus::Gap(r) => ("gap", Some(r.code().to_string()), None),
                        };
                        PathPoint {
                            t: p.t,
                            x: p.pos[0],
                            y: p.pos[1],
                            lat: ll.map(|l| l.0),
                            lon: ll.map(|l| l.1),
                            vx: p.vel[0],
                            vy: p.vel[1],
                            status: status.into(),
                            reason,
                            ellipse95,
                        }
                    })
                    .collect();
                path.gaps = sol
                    .gaps
                    .iter()
                    .map(|g| PathGap {
                        from: g.from,
                        to: g.to,
                        reason: g.reason.code().into(),
                        reason_text: gap_words(&g.reason),
                    })
                    .collect();
            }
            Err(e) => path.error = Some(e.clone()),
        }
        answer.paths.push(path);
    }
    // The document `senloc track --format geojson` writes (with the field's time base).
    let geojson = field.frame.as_ref().and_then(|f| {
        let mut bytes = Vec::new();
        write_track_gis(
            &mut bytes,
            senloc_io::gis::GisFormat::GeoJson,
            f,
            &run,
            PATH_ELLIPSE_EVERY,
            meta_epoch(meta).ok().flatten(),
        )
        .ok()
        .map(|()| axum::body::Bytes::from(bytes))
    });
    if answer.paths.is_empty() {
        answer.reason = Some("no report names a located sensor".into());
    }
    Published { answer, geojson }
}
