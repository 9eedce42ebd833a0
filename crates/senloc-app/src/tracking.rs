//! Tracking targets with a located field (`senloc track`): the field's results and the
//! targets' reports turned into the tracker's inputs, each target tracked, and the paths
//! written (CSV; on the earth also GeoJSON and KML of the path, its gaps and its
//! ellipses, and GPX of its tracked stretches; the places of the reports a map draws). Reports that name their
//! target give one path per label; reports that name none are associated
//! ([`senloc_core::tracking::associate`]): paths `T1`, `T2`, ... and the reports that fit
//! none counted as clutter.
//!
//! The field's uncertainty: each sensor's covariance of (x, y, bias) from its results
//! record's `covariance` matrix, or from `sd_x`, `sd_y`, `cov_xy` and `sd_bias_deg` (the
//! cross terms between position and bias taken as zero) in a file written before it.
//! A sensor's estimated clock offset is taken off its reports' times. A sensor with no
//! covariance (the classic method's) or no bearing noise is left out, and said so: taken
//! as exact it would make the ellipses too small.

use senloc_core::ml::{Loss, Medium};
use senloc_core::tracking::associate::{AssociateOptions, Label, associate};
use senloc_core::tracking::{
    GapReason, PointStatus, TrackOptions, TrackPoint, TrackReport, TrackSensor, TrackSolution,
    track,
};
use senloc_core::uncertainty::Ellipse;
use senloc_io::geo::LocalFrame;
use senloc_io::gis::{GisFormat, GisLine, GisPoint, GisWriter, Properties};
use senloc_io::reports::TimedReport;
use senloc_io::time::UtcTime;
use senloc_io::write::{Ellipse95, ResultsFile, SensorResult};
use std::io::{self, Write};

/// Most targets one run tracks (each labelled target is its own path).
pub const MAX_TRACK_TARGETS: usize = 10_000;

/// The least crossing angle (degrees) of two sensors' lines for a span to be tracked,
/// unless told otherwise: every front end's default (`track --min-crossing`, the
/// station's paths).
pub const DEFAULT_MIN_CROSSING_DEG: f64 = 15.0;

/// What `track` needs beyond the files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSettings {
    /// Sound speed (m/s; infinite for none), wind (east, north; m/s), sensors' height (m).
    pub medium: Medium,
    /// Seconds added to every report time.
    pub time_offset: f64,
    /// Every sensor's bearing noise (degrees), instead of each one's `sigma_deg`.
    pub sigma_deg: Option<f64>,
    pub knot_spacing_s: Option<f64>,
    pub step_s: f64,
    pub min_crossing_deg: f64,
    pub loss: Loss,
}

impl TrackSettings {
    /// The tracker's options.
    pub fn options(&self) -> TrackOptions {
        TrackOptions {
            knot_spacing_s: self.knot_spacing_s,
            step_s: self.step_s,
            min_crossing_deg: self.min_crossing_deg,
            loss: self.loss,
            ..TrackOptions::new(self.medium)
        }
    }
}

/// Why a run cannot track.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackRunError {
    #[error("{0}")]
    Input(String),
    #[error("over {MAX_TRACK_TARGETS} targets in the reports")]
    TooManyTargets,
}

/// One target's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracked {
    pub target: String,
    pub result: Result<TrackSolution, String>,
    /// The reports the path was fitted to (a shared one with the path it fits best),
    /// their `sensor` an index into [`TrackRun::sensors`]: what a map draws the rays of.
    pub reports: Vec<TrackReport>,
}

/// The whole run.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRun {
    pub targets: Vec<Tracked>,
    /// The field's sensors the tracker took, by [`TrackReport::sensor`] index, with their
    /// ids.
    pub sensors: Vec<(String, TrackSensor)>,
    /// Sensors of the field left out, and why; reports of sensors the field does not
    /// hold, counted.
    pub notes: Vec<String>,
    pub reports_unplaced: usize,
    /// Where the reports named no target: how they were associated.
    pub association: Option<AssociationCounts>,
}

/// How unlabelled reports were associated: to one path, shared between two (weighted),
/// or to none (clutter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AssociationCounts {
    pub assigned: usize,
    pub shared: usize,
    pub clutter: usize,
}

impl TrackRun {
    /// Whether everything was tracked with no gap and no note (exit 0), or something is
    /// to be read (exit 3).
    pub fn complete(&self) -> bool {
        self.notes.is_empty()
            && self.reports_unplaced == 0
            && self.targets.iter().all(|t| {
                t.result
                    .as_ref()
                    .is_ok_and(|s| s.gaps.is_empty() && s.converged)
            })
    }
}

/// The covariance of (x, y, bias rad) of a results record, where it has one: its
/// `covariance` matrix (the bias in degrees there), or else `sd_x`, `sd_y`, `cov_xy` and
/// `sd_bias_deg` with the cross terms of position and bias taken as zero. With a clock the
/// (x, y, bias) block is the marginal; the clock's own share of the path is not carried.
pub fn sensor_covariance(s: &SensorResult) -> Option<[[f64; 3]; 3]> {
    if let Some(c) = &s.covariance
        && c.check().is_ok()
    {
        let scale = |i: usize| if i == 2 { 1f64.to_radians() } else { 1.0 };
        return Some(std::array::from_fn(|i| {
            std::array::from_fn(|j| c.matrix[i][j] * scale(i) * scale(j))
        }));
    }
    let (sx, sy) = (s.sd_x?, s.sd_y?);
    let cxy = s.cov_xy.unwrap_or(0.0);
    // A bias that was given, not estimated, is exact.
    let sb = if s.bias_estimated {
        s.sd_bias_deg?.to_radians()
    } else {
        0.0
    };
    Some([
        [sx * sx, cxy, 0.0],
        [cxy, sy * sy, 0.0],
        [0.0, 0.0, sb * sb],
    ])
}

/// The field's sensors as the tracker takes them, by id; the ones left out, with why.
pub fn field_sensors(
    field: &ResultsFile,
    sigma_deg: Option<f64>,
) -> (Vec<(String, TrackSensor)>, Vec<String>) {
    records_sensors(&field.sensors, sigma_deg)
}

/// [`field_sensors`] of sensor records held apart from a results file (the station's
/// current estimates): the one rule for both.
pub fn records_sensors<'a>(
    records: impl IntoIterator<Item = &'a SensorResult>,
    sigma_deg: Option<f64>,
) -> (Vec<(String, TrackSensor)>, Vec<String>) {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    for s in records {
        let Some(cov) = sensor_covariance(s) else {
            notes.push(format!(
                "sensor {} has no covariance in the field's results (located by the classic \
                 method?): its reports are left out, since taken as exact it would make the \
                 ellipses too small",
                s.id
            ));
            continue;
        };
        let Some(sigma) = sigma_deg.or(s.sigma_deg).filter(|v| *v > 0.0) else {
            notes.push(format!(
                "sensor {} has no bearing noise in the field's results: its reports are left \
                 out (give the noise for every sensor)",
                s.id
            ));
            continue;
        };
        // On the earth the bias is against true north; in the frame, less the convergence.
        let bias = s.bias_deg - s.convergence_deg.unwrap_or(0.0);
        out.push((
            s.id.clone(),
            TrackSensor {
                x: s.x,
                y: s.y,
                bias: bias.to_radians(),
                sigma: sigma.to_radians(),
                cov,
                clock: s.clock_offset_s.unwrap_or(0.0),
            },
        ));
    }
    (out, notes)
}

/// The reports of a run on the field's sensors and time base, by target.
struct Grouped {
    sensors: Vec<(String, TrackSensor)>,
    notes: Vec<String>,
    /// Each target's reports (`target` for all of them when none is named).
    groups: std::collections::BTreeMap<String, Vec<TrackReport>>,
    /// Reports of sensors the field does not hold (or left out).
    unplaced: usize,
    /// Whether any report names its target.
    labelled: bool,
}

/// The one rule by which a run's reports reach the tracker (or the bound): the field's
/// usable sensors, each report's time on the field's time base plus the offset, reports
/// of weight 0 dropped, reports of other sensors counted, at most
/// [`MAX_TRACK_TARGETS`] targets.
fn group_reports<'a>(
    records: impl IntoIterator<Item = &'a SensorResult>,
    meta: &senloc_io::write::ResultsMeta,
    reports: &[TimedReport],
    settings: &TrackSettings,
) -> Result<Grouped, TrackRunError> {
    let (sensors, notes) = records_sensors(records, settings.sigma_deg);
    let ids: Vec<&str> = sensors.iter().map(|s| s.0.as_str()).collect();
    let (groups, unplaced, labelled) = group_by_target(&ids, meta, reports, settings)?;
    Ok(Grouped {
        sensors,
        notes,
        groups,
        unplaced,
        labelled,
    })
}

/// Each target's reports (`target` for all when none is named), `sensor` the index of
/// its id in `ids`; the reports of other sensors counted; whether any names its target.
pub(crate) type TargetGroups = (
    std::collections::BTreeMap<String, Vec<TrackReport>>,
    usize,
    bool,
);

/// [`group_reports`] on the sensors' ids alone: the one rule for the tracker and the
/// calibration.
pub(crate) fn group_by_target(
    ids: &[&str],
    meta: &senloc_io::write::ResultsMeta,
    reports: &[TimedReport],
    settings: &TrackSettings,
) -> Result<TargetGroups, TrackRunError> {
    let epoch = meta_epoch(meta)?;
    if epoch.is_none()
        && reports
            .iter()
            .any(|r| matches!(r.time, senloc_io::time::TimeValue::Utc(_)))
    {
        return Err(TrackRunError::Input(
            "the reports give RFC 3339 times but the field's results have no time_epoch to \
             put them on its time base: give the reports in the field's seconds"
                .into(),
        ));
    }
    // Sensor ids to indices once (not a search per report).
    let by_id: std::collections::HashMap<&str, usize> =
        ids.iter().enumerate().map(|(i, s)| (*s, i)).collect();
    let mut groups: std::collections::BTreeMap<String, Vec<TrackReport>> = Default::default();
    let mut unplaced = 0;
    let mut labelled = false;
    for r in reports {
        if r.row.weight == 0.0 {
            continue;
        }
        let Some(&k) = by_id.get(r.row.sensor.as_str()) else {
            unplaced += 1;
            continue;
        };
        let t = r.time.seconds_since(epoch, None) + settings.time_offset;
        let key = r.row.target.clone().unwrap_or_else(|| "target".into());
        if !groups.contains_key(&key) && groups.len() >= MAX_TRACK_TARGETS {
            return Err(TrackRunError::TooManyTargets);
        }
        if r.row.target.is_some() {
            labelled = true;
        }
        groups
            .entry(key)
            .or_default()
            .push(TrackReport::new(k, t, r.row.bearing_deg.to_radians()));
    }
    Ok((groups, unplaced, labelled))
}

/// Each associated path's own reports, by the association's labels: a shared report goes
/// to the path it fits best, clutter to none.
pub(crate) fn own_reports(
    out: &senloc_core::tracking::associate::Association,
    reps: &[TrackReport],
) -> Vec<Vec<TrackReport>> {
    let mut own: Vec<Vec<TrackReport>> = vec![Vec::new(); out.tracks.len()];
    for (r, label) in reps.iter().zip(&out.labels) {
        let k = match *label {
            Label::Target(k) => k,
            Label::Shared { paths, weights } => {
                if weights[0] >= weights[1] {
                    paths[0]
                } else {
                    paths[1]
                }
            }
            Label::Clutter => continue,
        };
        if let Some(v) = own.get_mut(k) {
            v.push(*r);
        }
    }
    own
}

/// Tracks every target of `reports` (one path per `target` label; all of them one path
/// when the file has none).
pub fn track_reports(
    field: &ResultsFile,
    reports: &[TimedReport],
    settings: &TrackSettings,
) -> Result<TrackRun, TrackRunError> {
    track_with_records(&field.sensors, &field.meta, reports, settings)
}

/// [`track_reports`] with the field's records and its metadata (time base) held apart
/// from a results file: the station tracks with its current estimates this way, without
/// copying them into one.
pub fn track_with_records<'a>(
    records: impl IntoIterator<Item = &'a SensorResult>,
    meta: &senloc_io::write::ResultsMeta,
    reports: &[TimedReport],
    settings: &TrackSettings,
) -> Result<TrackRun, TrackRunError> {
    let Grouped {
        sensors,
        notes,
        groups,
        unplaced,
        labelled,
    } = group_reports(records, meta, reports, settings)?;
    let field_sensors: Vec<TrackSensor> = sensors.iter().map(|s| s.1).collect();
    let opts = settings.options();
    if !labelled && let Some((_, reps)) = groups.iter().next() {
        let out = associate(&field_sensors, reps, &AssociateOptions::new(opts))
            .map_err(|e| TrackRunError::Input(e.to_string()))?;
        let clutter = out.clutter;
        let own = own_reports(&out, reps);
        let mut run = TrackRun {
            targets: out
                .tracks
                .into_iter()
                .zip(own)
                .enumerate()
                .map(|(k, (sol, reports))| Tracked {
                    target: format!("T{}", k + 1),
                    result: Ok(sol),
                    reports,
                })
                .collect(),
            sensors,
            notes,
            reports_unplaced: unplaced,
            association: Some(AssociationCounts {
                assigned: out.assigned,
                shared: out.shared,
                clutter,
            }),
        };
        if run.targets.is_empty() {
            run.notes.push(format!(
                "no target found: none of the {} reports' bearings cross often enough at \
                 one place to start a path",
                reps.len()
            ));
        }
        return Ok(run);
    }
    use rayon::prelude::*;
    let groups: Vec<(String, Vec<TrackReport>)> = groups.into_iter().collect();
    let targets = groups
        .into_par_iter()
        .map(|(target, reps)| Tracked {
            result: track(&field_sensors, &reps, &opts).map_err(|e| e.to_string()),
            target,
            reports: reps,
        })
        .collect();
    Ok(TrackRun {
        targets,
        sensors,
        notes,
        reports_unplaced: unplaced,
        association: None,
    })
}

/// The Cramér–Rao bound along known paths (`senloc track --bound`): for each target of
/// `reports` its path in `paths` (by name; an only path takes reports that name no
/// target, or a single target), the bound at the tracker's output times with the
/// field's uncertainty carried (`cov`) and with the sensors exact (`cov_exact`), in the
/// tracker's own result so every output of `track` writes it. The bearings give only
/// the residuals. A target with no path, and reports outside a path's samples, are in
/// the notes (exit 3 for the CLI).
pub fn bound_reports(
    field: &ResultsFile,
    reports: &[TimedReport],
    settings: &TrackSettings,
    paths: &[senloc_io::input::KnownPath],
) -> Result<TrackRun, TrackRunError> {
    let Grouped {
        sensors,
        mut notes,
        groups,
        unplaced,
        labelled,
    } = group_reports(&field.sensors, &field.meta, reports, settings)?;
    // The matching rule of `locate`'s tracks: by name, except that an only path takes
    // reports that name no target, and an only unnamed path the one target named.
    let only = match paths {
        [one] if !labelled || one.0.is_none() => Some(&one.1),
        _ => None,
    };
    if !labelled && only.is_none() && !groups.is_empty() {
        return Err(TrackRunError::Input(format!(
            "the reports name no target but the paths file holds {} paths: add a target \
             column to the reports, naming each report's path",
            paths.len()
        )));
    }
    if labelled && only.is_some() && groups.len() > 1 {
        return Err(TrackRunError::Input(format!(
            "the paths file has one unnamed path but the reports name {} targets: add a \
             target column to the paths file",
            groups.len()
        )));
    }
    let by_name: std::collections::HashMap<&str, &senloc_core::SampledTrack> = paths
        .iter()
        .filter_map(|(n, t)| n.as_deref().map(|n| (n, t)))
        .collect();
    let field_sensors: Vec<TrackSensor> = sensors.iter().map(|s| s.1).collect();
    let opts = settings.options();
    use rayon::prelude::*;
    // Reports that name no target are the only path's, and take its name.
    let only_name = paths
        .first()
        .and_then(|p| p.0.clone())
        .filter(|_| !labelled);
    let groups: Vec<(String, Vec<TrackReport>)> = groups
        .into_iter()
        .map(|(k, v)| (only_name.clone().unwrap_or(k), v))
        .collect();
    let done: Vec<(Tracked, usize)> = groups
        .into_par_iter()
        .map(|(target, reps)| {
            let path = by_name.get(target.as_str()).copied().or(only);
            let (result, outside) = match path {
                None => (
                    Err("no path of this name in the paths file: no bound".to_string()),
                    0,
                ),
                Some(p) => {
                    let samples: Vec<(f64, [f64; 2])> =
                        p.samples().iter().map(|s| (s.t, [s.x, s.y])).collect();
                    match senloc_core::tracking::path_bound(&field_sensors, &reps, &opts, &samples)
                    {
                        Ok(b) => (Ok(b.solution), b.outside),
                        Err(e) => (Err(e.to_string()), 0),
                    }
                }
            };
            (
                Tracked {
                    target,
                    result,
                    reports: reps,
                },
                outside,
            )
        })
        .collect();
    let mut targets = Vec::with_capacity(done.len());
    for (t, outside) in done {
        if outside > 0 {
            notes.push(format!(
                "target {}: {outside} reports whose sound left the target before its path's \
                 first sample or after its last: left out of the bound",
                t.target
            ));
        }
        targets.push(t);
    }
    Ok(TrackRun {
        targets,
        sensors,
        notes,
        reports_unplaced: unplaced,
        association: None,
    })
}

/// The root mean square over a path's tracked points of the position sd `sqrt(sd_x^2 + sd_y^2)`, with the field's uncertainty and with the
/// sensors exact, and how many points: the one figure of a bound (`track --bound`'s
/// summary), `None` where no point is tracked.
pub fn rms_position_sd(sol: &TrackSolution) -> Option<(f64, f64, usize)> {
    let tracked: Vec<&TrackPoint> = sol
        .points
        .iter()
        .filter(|p| p.status == PointStatus::Tracked)
        .collect();
    let n = tracked.len();
    if n == 0 {
        return None;
    }
    let mean =
        |f: &dyn Fn(&TrackPoint) -> f64| tracked.iter().map(|p| f(p)).sum::<f64>() / n as f64;
    Some((
        mean(&|p| p.cov[0][0] + p.cov[1][1]).sqrt(),
        mean(&|p| p.cov_exact[0][0] + p.cov_exact[1][1]).sqrt(),
        n,
    ))
}

/// A gap's reason in words.
pub fn gap_words(r: &GapReason) -> String {
    match r {
        GapReason::NotHeard => "no sensor heard the target".into(),
        GapReason::OneSensor => "only one sensor heard the target: a bearing fixes no point".into(),
        GapReason::NarrowAngle { angle_deg } => format!(
            "the sensors' lines cross at {angle_deg:.1} degrees at most: too narrow to fix a point"
        ),
    }
}

fn sub2(c: &[[f64; 4]; 4], a: usize) -> [[f64; 2]; 2] {
    [[c[a][a], c[a][a + 1]], [c[a + 1][a], c[a + 1][a + 1]]]
}

/// A tracked point's 95% ellipse of position.
fn ellipse95(p: &TrackPoint) -> Ellipse {
    Ellipse::from_cov(sub2(&p.cov, 0), senloc_core::dist::CHI2_2_95)
}

/// The UTC time of the field's second 0, where its results give one (`time_epoch`): the
/// paths' times are seconds on that base.
pub fn field_epoch(field: &ResultsFile) -> Result<Option<UtcTime>, TrackRunError> {
    meta_epoch(&field.meta)
}

/// [`field_epoch`] of a field's metadata held apart from its results file.
pub fn meta_epoch(meta: &senloc_io::write::ResultsMeta) -> Result<Option<UtcTime>, TrackRunError> {
    meta.time_epoch
        .as_deref()
        .map(|e| {
            senloc_io::time::parse_rfc3339(e)
                .map_err(|m| TrackRunError::Input(format!("the field's time_epoch: {m}")))
        })
        .transpose()
}

/// The field's frame on the earth: the results' `origin`, else the origin its sensors'
/// records carry (`origin_lat`, `origin_lon`, `ground_alt_m`); `None` for a field in
/// local metres with no origin, which no geodetic output can place.
pub fn field_frame(field: &ResultsFile) -> Result<Option<LocalFrame>, TrackRunError> {
    let (lat, lon, h) = match &field.meta.origin {
        Some(o) => (o.lat, o.lon, o.ground_alt_m),
        None => match field
            .sensors
            .iter()
            .find(|s| s.origin_lat.is_some() && s.origin_lon.is_some())
        {
            Some(s) => (
                s.origin_lat.unwrap_or(0.0),
                s.origin_lon.unwrap_or(0.0),
                s.ground_alt_m.unwrap_or(0.0),
            ),
            None => return Ok(None),
        },
    };
    LocalFrame::new(lat, lon, h)
        .map(Some)
        .map_err(|e| TrackRunError::Input(format!("the field's origin: {e}")))
}

/// The tracked stretches of a path: each run of consecutive tracked points (a gap ends
/// one), as ranges of [`TrackSolution::points`].
pub fn tracked_stretches(points: &[TrackPoint]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, p) in points.iter().enumerate() {
        match (p.status, start) {
            (PointStatus::Tracked, None) => start = Some(i),
            (PointStatus::Gap(_), Some(a)) => {
                out.push(a..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        out.push(a..points.len());
    }
    out
}

/// A path point's 95% ellipse of position (the field's uncertainty carried), as every
/// output of the paths gives it.
pub fn point_ellipse95(p: &TrackPoint) -> Ellipse95 {
    Ellipse95::from(ellipse95(p))
}

/// Writes the paths as CSV: one row per target and output time. A gap's row gives the
/// time, `gap` and its reason, and no position: a gap is never a confident path. With
/// the field on the earth (`frame`), each tracked row ends with its WGS84 `lat`, `lon`
/// (degrees, 9 decimals: 0.1 mm).
pub fn write_track_csv<W: Write>(
    w: W,
    run: &TrackRun,
    frame: Option<&LocalFrame>,
) -> io::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    let mut header = vec![
        "target",
        "t",
        "x",
        "y",
        "vx",
        "vy",
        "sd_x",
        "sd_y",
        "cov_xy",
        "sd_vx",
        "sd_vy",
        "semi_major_m",
        "semi_minor_m",
        "orientation_deg",
        "sd_x_exact",
        "sd_y_exact",
        "status",
        "reason",
    ];
    if frame.is_some() {
        header.extend(["lat", "lon"]);
    }
    out.write_record(&header)?;
    for tr in &run.targets {
        let Ok(sol) = &tr.result else { continue };
        for p in &sol.points {
            let f = |v: f64| format!("{v:.3}");
            let mut row = vec![tr.target.clone(), format!("{:.3}", p.t)];
            match p.status {
                PointStatus::Tracked => {
                    let c = &p.cov;
                    let e = ellipse95(p);
                    row.extend([
                        f(p.pos[0]),
                        f(p.pos[1]),
                        f(p.vel[0]),
                        f(p.vel[1]),
                        f(c[0][0].sqrt()),
                        f(c[1][1].sqrt()),
                        f(c[0][1]),
                        f(c[2][2].sqrt()),
                        f(c[3][3].sqrt()),
                        f(e.semi_major),
                        f(e.semi_minor),
                        format!("{:.2}", e.orientation.to_degrees()),
                        f(p.cov_exact[0][0].sqrt()),
                        f(p.cov_exact[1][1].sqrt()),
                        "tracked".into(),
                        String::new(),
                    ]);
                    if let Some(fr) = frame {
                        let (lat, lon) = fr.ground_to_geodetic(p.pos[0], p.pos[1]);
                        row.extend([format!("{lat:.9}"), format!("{lon:.9}")]);
                    }
                }
                PointStatus::Gap(r) => {
                    row.extend(std::iter::repeat_n(String::new(), 14));
                    row.extend(["gap".into(), r.code().into()]);
                    if frame.is_some() {
                        row.extend([String::new(), String::new()]);
                    }
                }
            }
            out.write_record(&row)?;
        }
    }
    out.flush()
}

/// The paths as GIS layers in the local frame: each tracked run of a path as a line
/// (`kind` "path"), each gap as a line of the path's guess (`kind` "gap", with its
/// reason: drawn apart so no one reads it as tracked), and a 95% ellipse every
/// `ellipse_every` points of the tracked runs (`kind` "track_point"; none for 0).
pub fn track_layers(run: &TrackRun, ellipse_every: usize) -> (Vec<GisPoint>, Vec<GisLine>) {
    let mut points = Vec::new();
    let mut lines = Vec::new();
    for tr in &run.targets {
        let Ok(sol) = &tr.result else { continue };
        let mut run_pts: Vec<[f64; 2]> = Vec::new();
        let mut state: Option<PointStatus> = None;
        let mut flush = |pts: &mut Vec<[f64; 2]>, st: Option<PointStatus>| {
            if pts.len() >= 2 {
                let mut props = Properties::new();
                props.insert("target".into(), tr.target.clone().into());
                let kind = match st {
                    Some(PointStatus::Gap(r)) => {
                        props.insert("reason".into(), r.code().into());
                        props.insert("reason_text".into(), gap_words(&r).into());
                        "gap"
                    }
                    _ => "path",
                };
                lines.push(GisLine {
                    kind,
                    name: format!("{} {kind}", tr.target),
                    points: std::mem::take(pts),
                    properties: props,
                });
            }
            pts.clear();
        };
        for (i, p) in sol.points.iter().enumerate() {
            if state.is_some() && state != Some(p.status) {
                let last = run_pts.last().copied();
                flush(&mut run_pts, state);
                // The runs meet: the next one starts where this one ended.
                run_pts.extend(last);
            }
            state = Some(p.status);
            run_pts.push(p.pos);
            if p.status == PointStatus::Tracked && ellipse_every > 0 && i % ellipse_every == 0 {
                let mut props = Properties::new();
                props.insert("target".into(), tr.target.clone().into());
                props.insert("t".into(), p.t.into());
                props.insert("vx".into(), p.vel[0].into());
                props.insert("vy".into(), p.vel[1].into());
                points.push(GisPoint {
                    id: format!("{} t={}", tr.target, p.t),
                    kind: "track_point",
                    x: p.pos[0],
                    y: p.pos[1],
                    ellipse95: Some(point_ellipse95(p)),
                    properties: props,
                    description: None,
                });
            }
        }
        flush(&mut run_pts, state);
    }
    (points, lines)
}

/// Writes the paths on the earth as GeoJSON (a FeatureCollection, with the field's
/// `time_epoch` as a foreign member where it has one) or KML (placemarks; the document's
/// description says the time base): the layers of [`track_layers`], through the GIS
/// writer every map of senloc shares ([`senloc_io::gis::GisWriter`]: ellipses as
/// polygons, lines and rings cut at the antimeridian).
pub fn write_track_gis<W: Write>(
    w: W,
    format: GisFormat,
    frame: &LocalFrame,
    run: &TrackRun,
    ellipse_every: usize,
    epoch: Option<UtcTime>,
) -> io::Result<()> {
    let (points, lines) = track_layers(run, ellipse_every);
    let epoch = epoch.map(senloc_io::time::format_utc);
    let mut foreign = Properties::new();
    if let Some(e) = &epoch {
        foreign.insert("time_epoch".into(), e.clone().into());
    }
    let description = epoch.map(|e| format!("times are seconds after {e}"));
    let mut out = GisWriter::begin(w, format, frame, description.as_deref())?;
    out.write(&points, &lines)?;
    out.finish(&foreign, &[]).map(drop)
}

/// Writes the paths as GPX 1.1 ([`senloc_io::gpswrite::GpxWriter`]): a `trk` per target
/// with a tracked stretch (a failed target, or one that is all gap, has none), a `trkseg`
/// per tracked stretch (a gap ends one: a GPS tool draws no line across it), each point at
/// its WGS84 place with its RFC 3339 `time` where the field's time base is absolute
/// (`epoch`), its 95% ellipse in words (`desc`), and in `extensions`
/// ([`senloc_io::gpswrite::GPX_EXTENSIONS_NS`]) its time in seconds, velocity, standard
/// deviations and ellipse. The track's `desc` names its gaps.
pub fn write_track_gpx<W: Write>(
    w: W,
    frame: &LocalFrame,
    run: &TrackRun,
    epoch: Option<UtcTime>,
) -> io::Result<()> {
    use senloc_io::gpswrite::{GpxPoint, GpxWriter};
    let mut out = GpxWriter::begin(w, true)?;
    for tr in &run.targets {
        let Ok(sol) = &tr.result else { continue };
        let stretches = tracked_stretches(&sol.points);
        if stretches.is_empty() {
            continue;
        }
        let desc = (!sol.gaps.is_empty()).then(|| {
            sol.gaps
                .iter()
                .map(|g| {
                    format!(
                        "gap from t = {:.1} to {:.1} s: {}",
                        g.from,
                        g.to,
                        gap_words(&g.reason)
                    )
                })
                .collect::<Vec<_>>()
                .join("; ")
        });
        out.begin_track(&tr.target, desc.as_deref())?;
        for r in stretches {
            let mut bad = None;
            let points = sol.points[r].iter().map(|p| {
                let (lat, lon) = frame.ground_to_geodetic(p.pos[0], p.pos[1]);
                let e = ellipse95(p);
                let time = epoch.and_then(|e| {
                    let t = senloc_io::time::add_seconds(e, p.t);
                    if t.is_none() {
                        bad = Some(p.t);
                    }
                    t
                });
                GpxPoint {
                    lat,
                    lon,
                    ele: None,
                    time,
                    desc: Some(format!(
                        "t = {:.3} s; 95% ellipse {:.1} x {:.1} m, major axis toward {:.1} deg",
                        p.t,
                        e.semi_major,
                        e.semi_minor,
                        e.orientation.to_degrees()
                    )),
                    extensions: vec![
                        ("t_s", p.t),
                        ("vx_m_s", p.vel[0]),
                        ("vy_m_s", p.vel[1]),
                        ("sd_x_m", p.cov[0][0].sqrt()),
                        ("sd_y_m", p.cov[1][1].sqrt()),
                        ("cov_xy_m2", p.cov[0][1]),
                        ("semi_major_m", e.semi_major),
                        ("semi_minor_m", e.semi_minor),
                        ("orientation_deg", e.orientation.to_degrees()),
                    ],
                }
            });
            out.segment(points)?;
            if let Some(t) = bad {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("t = {t} s after the field's time_epoch is no UTC time"),
                ));
            }
        }
        out.end_track()?;
    }
    out.finish().map(drop)
}

/// Where a map draws one report's ray: the path's place when the report's sound left it
/// (`at`, m), the sensor (an index into [`TrackRun::sensors`]), the bearing as reported
/// (radians), and the path (an index into [`TrackRun::targets`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportPlace {
    pub path: usize,
    pub sensor: usize,
    pub at: [f64; 2],
    pub bearing: f64,
}

/// The places of at most about `max` reports, evenly spread over each path's own
/// (shared out by their numbers, at least one each): a report whose sound left the path
/// in a gap, or that no emission time fits, has none. The emission time is solved on the
/// path's spline in `medium` after the sensor's clock is taken off, as the tracker does.
pub fn report_places(run: &TrackRun, medium: &Medium, max: usize) -> Vec<ReportPlace> {
    let total: usize = run.targets.iter().map(|t| t.reports.len()).sum();
    let mut out = Vec::new();
    for (k, tr) in run.targets.iter().enumerate() {
        let Ok(sol) = &tr.result else { continue };
        let n = tr.reports.len();
        let keep = if total > max {
            (n * max).div_ceil(total.max(1)).min(n)
        } else {
            n
        };
        let vmax = senloc_core::tracking::model::air_speed_bound(&sol.spline, medium);
        for j in 0..keep {
            let r = &tr.reports[j * n / keep];
            let Some((_, s)) = run.sensors.get(r.sensor) else {
                continue;
            };
            let Ok(tau) = senloc_core::tracking::model::emission_on(
                &sol.spline,
                [s.x, s.y],
                r.t - s.clock,
                medium,
                vmax,
            ) else {
                continue;
            };
            // Tracked there: the output point nearest the emission is.
            let i = sol.points.partition_point(|p| p.t < tau);
            let near = [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|i| sol.points.get(i))
                .min_by(|a, b| (a.t - tau).abs().total_cmp(&(b.t - tau).abs()));
            if near.is_none_or(|p| p.status != PointStatus::Tracked) {
                continue;
            }
            out.push(ReportPlace {
                path: k,
                sensor: r.sensor,
                at: sol.spline.eval(tau).0,
                bearing: r.bearing,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(t: f64, status: PointStatus) -> TrackPoint {
        TrackPoint {
            t,
            pos: [t, 0.0],
            vel: [1.0, 0.0],
            cov: [[0.0; 4]; 4],
            cov_exact: [[0.0; 4]; 4],
            status,
        }
    }

    /// A gap ends a stretch; a path that starts or ends in a gap has its stretches
    /// between.
    #[test]
    fn stretches_are_the_runs_of_tracked_points() {
        let (ok, gap) = (PointStatus::Tracked, PointStatus::Gap(GapReason::OneSensor));
        let pts: Vec<TrackPoint> = [gap, ok, ok, gap, gap, ok, ok, ok, gap, ok]
            .iter()
            .enumerate()
            .map(|(i, s)| point(i as f64, *s))
            .collect();
        assert_eq!(tracked_stretches(&pts), vec![1..3, 5..8, 9..10]);
        assert!(tracked_stretches(&pts[..1]).is_empty());
        assert_eq!(tracked_stretches(&pts[1..3]), vec![0..2]);
    }
}
