//! What the station holds in memory: the current estimate of every sensor, the data set
//! the solver solves, and of the stored data only what the solve needs beside it (the
//! track points, the reports that wait for a track, compactly), read from the database by
//! row id, so a restart rebuilds it.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::{Condvar, Mutex, RwLock};

use senloc_io::reports::{ReportRow, TimedReport};
use senloc_io::time::{TimeValue, UtcTime};
use senloc_io::track::{RawSample, RawTrack, SamplePos, TrackFile, TrackFormat};
use senloc_io::{LiveData, LoadOptions, ResidualRow, ResultsMeta, SensorFailure, SensorResult};
use serde::Serialize;
use tokio::sync::broadcast;

use crate::config::StationConfig;
use crate::db::{Pos, Report, StoredPoint, StoredReport, Time, TrackPoint};

/// A sensor's answer: located (perhaps unreliable), or failed with the reason.
#[derive(Debug, Clone)]
pub enum Outcome {
    Located(Box<SensorResult>),
    Failed(SensorFailure),
}

/// A report drawn as a ray on the map (local metres).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Ray {
    pub target: String,
    /// Reception time (s after the epoch, or the inputs' seconds).
    pub time: f64,
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// How many of a sensor's latest reports the map draws as rays.
pub const RAYS_KEPT: usize = 5;

/// A sensor's current estimate.
#[derive(Debug, Clone)]
pub struct SensorState {
    /// The station-wide number of this estimate (grows with every estimate).
    pub seq: u64,
    pub solved_ms: i64,
    pub config: StationConfig,
    /// The version of the settings this estimate was solved with ([`View::settings_version`]).
    pub settings_version: u64,
    pub outcome: Outcome,
    pub residuals: Residuals,
    pub rays: Vec<Ray>,
    /// Reports of the sensor waiting for the track to reach their time.
    pub n_waiting: usize,
    /// The estimate's GIS features, made when it was solved (none where the field has no
    /// place on the earth, or its warnings changed since: made when asked for).
    pub gis: Option<std::sync::Arc<senloc_io::gis::MadeFeatures>>,
}

/// A located sensor's GIS features as the station serves them: its record as shown (`shown`,
/// its notes in the station's words) with the settings version it was solved with among the
/// point's properties. `None` where they cannot be made (drawn again when asked for).
pub fn gis_features(
    frame: &senloc_io::geo::LocalFrame,
    shown: &senloc_io::SensorResult,
    settings_version: u64,
) -> Option<std::sync::Arc<senloc_io::gis::MadeFeatures>> {
    let mut extra = senloc_io::gis::Properties::new();
    extra.insert("settings_version".into(), settings_version.into());
    senloc_io::gis::MadeFeatures::with_properties(frame, shown, &extra)
        .ok()
        .map(std::sync::Arc::new)
}

/// A sensor's residuals, one per report of its latest estimate, kept compactly: the
/// sensor's name and each target's once, a row of numbers per report (a field of 10^6
/// reports would otherwise hold two strings a report).
#[derive(Debug, Clone, Default)]
pub struct Residuals {
    sensor: String,
    targets: Vec<String>,
    rows: Vec<Residual>,
}

/// One report's residual, its target an index into [`Residuals`]' targets.
#[derive(Debug, Clone, Copy)]
struct Residual {
    time: f64,
    residual_deg: f64,
    weight: f64,
    target: u32,
    outlier: bool,
}

impl Residuals {
    /// The residuals of these rows (one sensor's).
    pub fn from_rows(rows: Vec<ResidualRow>) -> Residuals {
        let mut out = Residuals {
            sensor: rows.first().map(|r| r.sensor.clone()).unwrap_or_default(),
            targets: Vec::new(),
            rows: Vec::with_capacity(rows.len()),
        };
        for r in rows {
            // A sensor hears few targets: a look along them beats a map.
            let target = match out.targets.iter().position(|t| *t == r.target) {
                Some(i) => i,
                None => {
                    out.targets.push(r.target);
                    out.targets.len() - 1
                }
            };
            out.rows.push(Residual {
                time: r.time,
                residual_deg: r.residual_deg,
                weight: r.weight,
                target: u32::try_from(target).unwrap_or(u32::MAX),
                outlier: r.outlier,
            });
        }
        out
    }

    /// The rows, as the API lists them.
    pub fn rows(&self) -> Vec<ResidualRow> {
        self.rows
            .iter()
            .map(|r| ResidualRow {
                sensor: self.sensor.clone(),
                target: self
                    .targets
                    .get(r.target as usize)
                    .cloned()
                    .unwrap_or_default(),
                time: r.time,
                residual_deg: r.residual_deg,
                weight: r.weight,
                outlier: r.outlier,
            })
            .collect()
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// Everything the API shows.
#[derive(Debug, Default)]
pub struct View {
    pub sensors: BTreeMap<String, SensorState>,
    /// Sensors with no estimate yet: their reports all wait for a track (count).
    pub waiting: BTreeMap<String, usize>,
    /// Each target's track in local metres, thinned for the map.
    pub tracks: Vec<(String, Vec<[f64; 2]>)>,
    /// Each target's track as the GIS documents show it (every fix), made by the solver
    /// when the tracks change ([`senloc_io::gis::MadeFeatures::track`]): a document copies
    /// them rather than taking thousands of fixes onto the earth at each request.
    pub gis_tracks: Vec<(String, std::sync::Arc<senloc_io::gis::MadeFeatures>)>,
    /// The time base, origin and input notes of the latest solve.
    pub meta: Option<ResultsMeta>,
    /// Why the latest solve could not load the data, when it could not.
    pub solve_error: Option<String>,
    pub config: StationConfig,
    /// The paths of the targets with no GPS track, as the solver last made them
    /// ([`crate::paths`]).
    pub paths: std::sync::Arc<crate::paths::Published>,
    /// The latest refinement from traffic ([`crate::refine`]), made here or kept in the
    /// database from before a restart (`seq` 0: none).
    pub refinement: std::sync::Arc<crate::model::RefinementAnswer>,
    /// The latest attempt since it, where it refined nothing (neither numbered nor kept).
    pub refine_attempt: Option<crate::model::RefineAttempt>,
    /// How often the station refines (`--refine-every`); `None`: it does not.
    pub refine_every: Option<std::time::Duration>,
    /// The version of the current settings: 1 for the defaults of a new database, one more
    /// with every `PUT /v1/config`. An estimate solved with an older one is `resolving`.
    pub settings_version: u64,
    /// The lag (ms) from the earliest report of the latest solve to its estimates.
    pub last_lag_ms: i64,
    /// The largest such lag since the start.
    pub max_lag_ms: i64,
    /// Solves done since the start.
    pub solves: u64,
    /// Of those, the passes that loaded the stored data whole.
    pub loads: u64,
    pub next_seq: u64,
}

/// What the solver is asked to do.
#[derive(Debug, Default)]
pub struct Wake {
    pub pending: bool,
    pub all: bool,
    pub stop: bool,
}

/// The data set the solver's latest pass solved from, with the load options it was made
/// with: the GIS documents are drawn from it and the view's estimates, never by loading
/// the stored data again.
pub struct Current {
    pub live: LiveData,
    pub options: LoadOptions,
}

/// What a GIS document was made of: the pass published ([`View::solves`]), the settings'
/// version, and the format (KML or GeoJSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GisKey {
    pub solves: u64,
    pub settings_version: u64,
    pub kml: bool,
}

/// The state every thread shares.
pub struct Shared {
    pub view: RwLock<View>,
    /// Written by the solver only, between its solves; read by the GIS documents.
    pub current: RwLock<Option<Current>>,
    /// The GIS documents (without rays) of the latest published pass, by format: a
    /// document costs its sensors' ellipses on the earth (72 points each), so it is made
    /// once a pass, not once a request (shared bytes: a request's copy is a count).
    pub gis: Mutex<Vec<(GisKey, axum::body::Bytes)>>,
    pub wake: Mutex<Wake>,
    pub wake_cv: Condvar,
    /// Each event's name (`estimate`, `paths`) and its data (JSON).
    pub events: broadcast::Sender<(&'static str, String)>,
    /// True once the station shuts down: event streams end, so the server can stop.
    pub closing: tokio::sync::watch::Sender<bool>,
}

impl Shared {
    /// The shared state of a station whose stored settings are `config`, nothing solved yet.
    pub fn new(config: StationConfig) -> Shared {
        let (events, _) = broadcast::channel(4096);
        Shared {
            view: RwLock::new(View {
                config,
                ..View::default()
            }),
            current: RwLock::new(None),
            gis: Mutex::new(Vec::new()),
            wake: Mutex::new(Wake::default()),
            wake_cv: Condvar::new(),
            events,
            closing: tokio::sync::watch::Sender::new(false),
        }
    }

    /// Asks the solver for a pass; `all` re-solves every sensor (new settings).
    pub fn poke(&self, all: bool) {
        let mut w = self.wake.lock().unwrap_or_else(|e| e.into_inner());
        w.pending = true;
        w.all |= all;
        self.wake_cv.notify_one();
    }

    /// Asks the solver to stop.
    pub fn stop(&self) {
        let mut w = self.wake.lock().unwrap_or_else(|e| e.into_inner());
        w.stop = true;
        self.wake_cv.notify_one();
    }
}

/// A report that waits for its track to reach its time, as compact as it can be kept:
/// its sensor an index into [`Store`]'s names, its target the key it is kept under.
#[derive(Debug, Clone, Copy)]
struct Waiting {
    id: i64,
    sensor: u32,
    time: Time,
    bearing_deg: f64,
    weight: f64,
    sigma_deg: Option<f64>,
    snr: Option<f64>,
}

/// What the solver keeps of the stored data: where its reading stands, which sensors
/// report on which target, the track points (few beside the reports), and the reports
/// that wait for a track. The reports a track reaches are not kept here: they are in the
/// data set the solver solves, and a whole load reads them from the database again.
#[derive(Debug, Default)]
pub struct Store {
    pub last_report: i64,
    pub last_point: i64,
    /// The sensors that report on each target ("" for none named).
    by_target: HashMap<String, BTreeSet<String>>,
    /// Each target's points (row id, point), sorted by time unless named in `unsorted`.
    points: BTreeMap<String, Vec<(i64, TrackPoint)>>,
    unsorted: BTreeSet<String>,
    /// The earliest UTC time stored (ns), when the times are UTC.
    min_utc_ns: Option<i64>,
    /// The reports waiting for their track, by target ("" for none named), in row order.
    waiting: HashMap<String, Vec<Waiting>>,
    /// The names of the sensors, indexed by [`Waiting::sensor`].
    names: Vec<String>,
    name_index: HashMap<String, u32>,
    /// How many reports of each sensor wait.
    n_waiting: HashMap<String, usize>,
    /// The origin kept where the settings give none ([`crate::db::pinned_origin`]).
    pub pinned: Option<[f64; 3]>,
    /// One more each time the waiting reports or the tracks change: the paths of the
    /// untracked targets are made again only then (or with new estimates).
    generation: u64,
}

/// The waiting reports of the targets with no track, in the latest window
/// ([`Store::untracked`]).
#[derive(Debug, Default)]
pub struct Untracked {
    /// As the pipeline takes them, in row order.
    pub reports: Vec<TimedReport>,
    /// The newest report time of any untracked target (s): the window's end.
    pub window_end: Option<f64>,
    /// Each target's latest report time in the window (s).
    pub last: BTreeMap<String, f64>,
    /// Reports before the window, and targets and reports beyond the bounds, left out.
    pub before_window: usize,
    pub targets_dropped: usize,
    pub reports_dropped: usize,
}

/// A stored time in seconds (UTC times as seconds since 1970): the window is told in the
/// reports' own time.
pub fn seconds_of(t: Time) -> f64 {
    match t {
        Time::Seconds(s) => s,
        Time::UtcNs(n) => n as f64 * 1e-9,
    }
}

/// The settings with the kept origin where they give none: `[lat, lon]` as the origin and
/// its altitude as the ground's (unless the settings give that). The solve and the export's
/// `config.json` take the same.
pub fn with_pinned(config: &StationConfig, pinned: Option<[f64; 3]>) -> StationConfig {
    let mut c = config.clone();
    if let (None, Some([lat, lon, alt])) = (c.origin, pinned) {
        c.origin = Some([lat, lon]);
        c.ground_alt_m = c.ground_alt_m.or(Some(alt));
    }
    c
}

/// The inputs of one whole load but the reports, which are read from the database.
pub struct Inputs {
    pub files: Vec<TrackFile>,
    pub options: LoadOptions,
}

fn time_value(t: Time) -> TimeValue {
    match t {
        Time::Seconds(s) => TimeValue::Seconds(s),
        Time::UtcNs(n) => TimeValue::Utc(UtcTime::from_timestamp_nanos(n)),
    }
}

/// The fewest points of a track the station solves with: one point is no path (the track
/// readers refuse such a track, so an export leaves it out as the solve does).
pub const MIN_TRACK_POINTS: usize = 2;

/// Whether a target's track of `points` points takes part in the solve; the one rule the
/// solve and the export ([`crate::export::export`]) share.
pub fn track_is_solved(points: usize) -> bool {
    points >= MIN_TRACK_POINTS
}

/// The end of each target's track, to tell which reports wait for it.
struct Reach {
    ends: HashMap<String, f64>,
    /// The end of the only track, which a report naming no target waits for.
    only: Option<f64>,
}

impl Reach {
    /// Whether the track of a report of `target` reaches `time` (else it waits).
    fn covers(&self, target: &str, time: Time) -> bool {
        let end = if target.is_empty() {
            self.only
        } else {
            self.ends.get(target).copied()
        };
        end.is_some_and(|e| time.order() <= e)
    }
}

/// A report as the pipeline takes it; its line is its row id.
fn timed(id: i64, p: &Report) -> TimedReport {
    TimedReport {
        row: ReportRow {
            sensor: p.sensor.clone(),
            target: (!p.target.is_empty()).then(|| p.target.clone()),
            time: match p.time {
                Time::Seconds(s) => s,
                Time::UtcNs(_) => 0.0,
            },
            bearing_deg: p.bearing_deg,
            weight: p.weight,
            sigma_deg: p.sigma_deg,
            snr: p.snr,
            line: usize::try_from(id).unwrap_or(0),
        },
        time: time_value(p.time),
    }
}

/// [`timed`] of a report read, its strings moved rather than copied (this runs for every
/// report a pass reads).
fn timed_owned(r: StoredReport) -> TimedReport {
    let StoredReport { id, report, .. } = r;
    let time = time_value(report.time);
    TimedReport {
        row: ReportRow {
            sensor: report.sensor,
            target: (!report.target.is_empty()).then_some(report.target),
            time: match report.time {
                Time::Seconds(s) => s,
                Time::UtcNs(_) => 0.0,
            },
            bearing_deg: report.bearing_deg,
            weight: report.weight,
            sigma_deg: report.sigma_deg,
            snr: report.snr,
            line: usize::try_from(id).unwrap_or(0),
        },
        time,
    }
}

/// The name the reports file has in messages of the pipeline.
pub const REPORTS_NAME: &str = "station reports";

impl Store {
    /// Takes note of new reports (in row order): the cursor, the earliest time, which
    /// sensor reports on which target. The reports themselves go to [`Store::split`].
    pub fn note_reports(&mut self, rows: &[StoredReport]) {
        for r in rows {
            self.last_report = self.last_report.max(r.id);
            if let Time::UtcNs(n) = r.report.time {
                self.min_utc_ns = Some(self.min_utc_ns.map_or(n, |m| m.min(n)));
            }
            let sensors = match self.by_target.get_mut(r.report.target.as_str()) {
                Some(s) => s,
                None => self.by_target.entry(r.report.target.clone()).or_default(),
            };
            if !sensors.contains(r.report.sensor.as_str()) {
                sensors.insert(r.report.sensor.clone());
            }
        }
    }

    /// Adds new track points; returns the sensors whose answer they may change.
    pub fn add_points(&mut self, rows: Vec<StoredPoint>) -> BTreeSet<String> {
        let mut targets = BTreeSet::new();
        for p in rows {
            self.last_point = self.last_point.max(p.id);
            if let Time::UtcNs(n) = p.point.time {
                self.min_utc_ns = Some(self.min_utc_ns.map_or(n, |m| m.min(n)));
            }
            self.unsorted.insert(p.target.clone());
            self.points
                .entry(p.target.clone())
                .or_default()
                .push((p.id, p.point));
            targets.insert(p.target);
            self.generation += 1;
        }
        let mut touched = BTreeSet::new();
        for t in targets.iter().map(String::as_str).chain([""]) {
            if let Some(s) = self.by_target.get(t) {
                touched.extend(s.iter().cloned());
            }
        }
        touched
    }

    fn sort_points(&mut self) {
        for t in std::mem::take(&mut self.unsorted) {
            if let Some(v) = self.points.get_mut(&t) {
                v.sort_by(|a, b| a.1.time.order().total_cmp(&b.1.time.order()));
            }
        }
    }

    /// How far the tracks reach (their points sorted): the last time of each target's
    /// track of at least [`MIN_TRACK_POINTS`] points.
    fn reach(&mut self) -> Reach {
        self.sort_points();
        let ends: HashMap<String, f64> = self
            .points
            .iter()
            .filter(|(_, v)| track_is_solved(v.len()))
            .filter_map(|(k, v)| Some((k.clone(), v.last()?.1.time.order())))
            .collect();
        let only = if ends.len() == 1 {
            ends.values().next().copied()
        } else {
            None
        };
        Reach { ends, only }
    }

    /// The sensor's index among the names of waiting reports.
    fn name(&mut self, sensor: &str) -> u32 {
        if let Some(&i) = self.name_index.get(sensor) {
            return i;
        }
        let i = u32::try_from(self.names.len()).unwrap_or(u32::MAX);
        self.names.push(sensor.to_string());
        self.name_index.insert(sensor.to_string(), i);
        i
    }

    /// Splits reports (in row order) by the tracks as they stand: those the tracks reach,
    /// as the pipeline takes them, are returned; the others are kept to wait.
    pub fn split(&mut self, rows: Vec<StoredReport>) -> Vec<TimedReport> {
        let reach = self.reach();
        let mut picked = Vec::with_capacity(rows.len());
        for r in rows {
            let p = &r.report;
            if reach.covers(&p.target, p.time) {
                picked.push(timed_owned(r));
                continue;
            }
            let sensor = self.name(&p.sensor);
            match self.n_waiting.get_mut(p.sensor.as_str()) {
                Some(n) => *n += 1,
                None => {
                    self.n_waiting.insert(p.sensor.clone(), 1);
                }
            }
            let w = Waiting {
                id: r.id,
                sensor,
                time: p.time,
                bearing_deg: p.bearing_deg,
                weight: p.weight,
                sigma_deg: p.sigma_deg,
                snr: p.snr,
            };
            match self.waiting.get_mut(p.target.as_str()) {
                Some(v) => v.push(w),
                None => {
                    self.waiting.insert(p.target.clone(), vec![w]);
                }
            }
            self.generation += 1;
        }
        picked
    }

    /// Takes the waiting reports the tracks now reach off the waiting ones (in row order),
    /// as the pipeline takes them.
    pub fn take_reached(&mut self) -> Vec<TimedReport> {
        let reach = self.reach();
        let mut out: Vec<TimedReport> = Vec::new();
        for (target, list) in &mut self.waiting {
            if !list.iter().any(|w| reach.covers(target, w.time)) {
                continue;
            }
            let (now, still): (Vec<Waiting>, Vec<Waiting>) =
                list.drain(..).partition(|w| reach.covers(target, w.time));
            *list = still;
            for w in now {
                let sensor = self
                    .names
                    .get(w.sensor as usize)
                    .cloned()
                    .unwrap_or_default();
                if let Some(n) = self.n_waiting.get_mut(&sensor) {
                    *n = n.saturating_sub(1);
                }
                let report = Report {
                    sensor,
                    target: target.clone(),
                    time: w.time,
                    bearing_deg: w.bearing_deg,
                    weight: w.weight,
                    sigma_deg: w.sigma_deg,
                    snr: w.snr,
                };
                out.push(timed(w.id, &report));
            }
        }
        self.waiting.retain(|_, v| !v.is_empty());
        self.n_waiting.retain(|_, n| *n > 0);
        out.sort_by_key(|r| r.row.line);
        if !out.is_empty() {
            self.generation += 1;
        }
        out
    }

    /// Forgets the waiting reports: a whole load splits every report again.
    pub fn clear_waiting(&mut self) {
        self.waiting.clear();
        self.n_waiting.clear();
        self.generation += 1;
    }

    /// The number of the waiting reports' and tracks' current state ([`Store::untracked`]
    /// gives the same answer while it stands).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The waiting reports of the targets that have no track taking part in the solve
    /// (those a track will reach are left for the solve), of weight above 0 and naming a
    /// target (a report naming none waits for the only track), whose times lie within
    /// `window_s` of the newest of them; of at most `max_targets` targets (the latest
    /// heard) and `max_reports` reports (the latest).
    pub fn untracked(&self, window_s: f64, max_targets: usize, max_reports: usize) -> Untracked {
        let mut out = Untracked::default();
        let lists: Vec<(&String, &Vec<Waiting>)> = self
            .waiting
            .iter()
            .filter(|(t, _)| !t.is_empty() && !self.is_solved_track(t))
            .collect();
        let end = lists
            .iter()
            .flat_map(|(_, v)| v.iter())
            .filter(|w| w.weight > 0.0)
            .map(|w| seconds_of(w.time))
            .fold(f64::NEG_INFINITY, f64::max);
        if !end.is_finite() {
            return out;
        }
        out.window_end = Some(end);
        let from = end - window_s;
        // Each target's latest report in the window, the latest heard first.
        let mut heard: Vec<(f64, &String, &Vec<Waiting>)> = lists
            .into_iter()
            .filter_map(|(t, v)| {
                let last = v
                    .iter()
                    .filter(|w| w.weight > 0.0)
                    .map(|w| seconds_of(w.time))
                    .filter(|&s| s >= from)
                    .fold(f64::NEG_INFINITY, f64::max);
                if last.is_finite() {
                    Some((last, t, v))
                } else {
                    out.before_window += v.len();
                    None
                }
            })
            .collect();
        heard.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(b.1)));
        if heard.len() > max_targets {
            out.targets_dropped = heard.len() - max_targets;
            for (_, _, v) in heard.drain(max_targets..) {
                out.reports_dropped += v.len();
            }
        }
        let mut picked: Vec<(f64, i64, &String, &Waiting)> = Vec::new();
        for (last, t, v) in heard {
            out.last.insert(t.clone(), last);
            for w in v {
                let s = seconds_of(w.time);
                if w.weight <= 0.0 {
                    continue;
                }
                if s < from {
                    out.before_window += 1;
                    continue;
                }
                picked.push((s, w.id, t, w));
            }
        }
        if picked.len() > max_reports {
            // The latest reports are kept: the window's newest part is the live one.
            picked.sort_by(|a, b| b.0.total_cmp(&a.0));
            out.reports_dropped += picked.len() - max_reports;
            picked.truncate(max_reports);
        }
        picked.sort_by_key(|p| p.1);
        out.reports = picked
            .into_iter()
            .map(|(_, id, target, w)| {
                let report = Report {
                    sensor: self
                        .names
                        .get(w.sensor as usize)
                        .cloned()
                        .unwrap_or_default(),
                    target: target.clone(),
                    time: w.time,
                    bearing_deg: w.bearing_deg,
                    weight: w.weight,
                    sigma_deg: w.sigma_deg,
                    snr: w.snr,
                };
                timed(id, &report)
            })
            .collect();
        // Targets whose every report in the window was cut by the cap have no path.
        let kept: BTreeSet<&str> = out
            .reports
            .iter()
            .filter_map(|r| r.row.target.as_deref())
            .collect();
        let kept: BTreeSet<String> = kept.into_iter().map(String::from).collect();
        out.last.retain(|t, _| kept.contains(t));
        out
    }

    /// How many reports of each sensor wait for a track.
    pub fn n_waiting(&self) -> &HashMap<String, usize> {
        &self.n_waiting
    }

    /// The inputs of a whole load but the reports: every track of at least
    /// [`MIN_TRACK_POINTS`] points, and the load options of the settings with the time
    /// base pinned to the earliest time stored ([`Store::load_options`]).
    pub fn inputs(&mut self, config: &StationConfig) -> Inputs {
        self.sort_points();
        let files = self
            .points
            .iter()
            .filter(|(_, v)| track_is_solved(v.len()))
            .map(|(target, v)| TrackFile {
                path: PathBuf::from(format!("station track {target}")),
                format: TrackFormat::Csv,
                tracks: vec![RawTrack {
                    id: Some(target.clone()),
                    first_line: usize::try_from(v[0].0).unwrap_or(0),
                    samples: v.iter().map(|(id, p)| raw_sample(*id, p)).collect(),
                }],
                notes: Vec::new(),
            })
            .collect();
        Inputs {
            files,
            options: self.load_options(config),
        }
    }

    /// The load options of the settings with the time base pinned to the earliest time
    /// stored, so that a solve of some sensors puts times where a solve of all would.
    pub fn load_options(&self, config: &StationConfig) -> LoadOptions {
        let mut options = with_pinned(config, self.pinned).load_options();
        options.time_epoch = self
            .min_utc_ns
            .map(|n| senloc_io::time::floor_second(UtcTime::from_timestamp_nanos(n)));
        options
    }

    /// Whether the target's track takes part in a solve.
    pub fn is_solved_track(&self, target: &str) -> bool {
        self.points
            .get(target)
            .is_some_and(|v| track_is_solved(v.len()))
    }

    /// Whether any track takes part in a solve.
    pub fn has_track(&self) -> bool {
        self.points.values().any(|v| track_is_solved(v.len()))
    }

    /// The earliest UTC second stored, the time base.
    pub fn epoch_second(&self) -> Option<i64> {
        self.min_utc_ns.map(|n| n.div_euclid(1_000_000_000))
    }

    /// Every sensor with a report.
    pub fn all_sensors(&self) -> BTreeSet<String> {
        self.by_target.values().flatten().cloned().collect()
    }
}

/// A stored point as the track readers give it; its line is its row id.
pub fn raw_sample(id: i64, p: &TrackPoint) -> RawSample {
    RawSample {
        line: usize::try_from(id).unwrap_or(0),
        time: time_value(p.time),
        pos: match p.pos {
            Pos::Local { x, y, z } => SamplePos::Local { x, y, z },
            Pos::Geodetic { lat, lon, alt } => SamplePos::Geodetic { lat, lon, alt },
        },
        hdop: p.hdop,
    }
}
