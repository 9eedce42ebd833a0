//! What the station holds in memory: every stored report and track point (a cache of the
//! database, filled from it by row id, so a restart rebuilds it), the current estimate of
//! every sensor, and the inputs of the library pipeline built from the cache.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::{Condvar, Mutex, RwLock};

use senloc_io::reports::{ReportRow, TimedReport};
use senloc_io::time::{TimeValue, UtcTime};
use senloc_io::track::{RawSample, RawTrack, SamplePos, TrackFile, TrackFormat};
use senloc_io::{LoadOptions, ResidualRow, ResultsMeta, SensorFailure, SensorResult};
use serde::Serialize;
use tokio::sync::broadcast;

use crate::config::StationConfig;
use crate::db::{Pos, StoredPoint, StoredReport, Time};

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
}

/// A sensor's residuals, one per report of its latest estimate.
#[derive(Debug, Clone, Default)]
pub struct Residuals(Vec<ResidualRow>);

impl Residuals {
    /// The residuals of these rows.
    pub fn from_rows(rows: Vec<ResidualRow>) -> Residuals {
        Residuals(rows)
    }

    /// The rows, as the API lists them.
    pub fn rows(&self) -> Vec<ResidualRow> {
        self.0.clone()
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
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
    /// The time base, origin and input notes of the latest solve.
    pub meta: Option<ResultsMeta>,
    /// Why the latest solve could not load the data, when it could not.
    pub solve_error: Option<String>,
    pub config: StationConfig,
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

/// The state every thread shares.
pub struct Shared {
    pub view: RwLock<View>,
    pub cache: Mutex<Cache>,
    pub wake: Mutex<Wake>,
    pub wake_cv: Condvar,
    pub events: broadcast::Sender<String>,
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
            cache: Mutex::new(Cache::default()),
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

/// The stored data, in memory.
#[derive(Debug, Default)]
pub struct Cache {
    pub last_report: i64,
    pub last_point: i64,
    /// Each sensor's reports, in the order they came.
    pub reports: HashMap<String, Vec<StoredReport>>,
    /// The sensors that report on each target ("" for none named).
    pub by_target: HashMap<String, BTreeSet<String>>,
    /// Each target's points, sorted by time when `sorted`.
    pub points: BTreeMap<String, Vec<StoredPoint>>,
    pub unsorted: BTreeSet<String>,
    /// The earliest UTC time stored (ns), when the times are UTC.
    pub min_utc_ns: Option<i64>,
}

/// The inputs of one solve.
pub struct Inputs {
    pub reports: Vec<TimedReport>,
    pub files: Vec<TrackFile>,
    pub options: LoadOptions,
    /// Reports that wait for their track, per sensor.
    pub waiting: HashMap<String, usize>,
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
struct Reach<'a> {
    ends: HashMap<&'a str, f64>,
    /// The end of the only track, which a report naming no target waits for.
    only: Option<f64>,
}

impl Reach<'_> {
    /// Whether the report's track reaches its time (else it waits).
    fn covers(&self, r: &StoredReport) -> bool {
        let end = if r.report.target.is_empty() {
            self.only
        } else {
            self.ends.get(r.report.target.as_str()).copied()
        };
        end.is_some_and(|e| r.report.time.order() <= e)
    }
}

/// A stored report as the pipeline takes it; its line is its row id.
fn timed(r: &StoredReport) -> TimedReport {
    let p = &r.report;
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
            line: usize::try_from(r.id).unwrap_or(0),
        },
        time: time_value(p.time),
    }
}

/// The name the reports file has in messages of the pipeline.
pub const REPORTS_NAME: &str = "station reports";

impl Cache {
    /// Adds new reports.
    pub fn add_reports(&mut self, rows: Vec<StoredReport>) {
        for r in rows {
            self.last_report = self.last_report.max(r.id);
            if let Time::UtcNs(n) = r.report.time {
                self.min_utc_ns = Some(self.min_utc_ns.map_or(n, |m| m.min(n)));
            }
            self.by_target
                .entry(r.report.target.clone())
                .or_default()
                .insert(r.report.sensor.clone());
            self.reports
                .entry(r.report.sensor.clone())
                .or_default()
                .push(r);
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
            targets.insert(p.target.clone());
            self.unsorted.insert(p.target.clone());
            self.points.entry(p.target.clone()).or_default().push(p);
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
                v.sort_by(|a, b| a.point.time.order().total_cmp(&b.point.time.order()));
            }
        }
    }

    /// How far the tracks reach (their points sorted): the last time of each target's
    /// track of at least [`MIN_TRACK_POINTS`] points.
    fn reach(&self) -> Reach<'_> {
        let ends: HashMap<&str, f64> = self
            .points
            .iter()
            .filter(|(_, v)| track_is_solved(v.len()))
            .filter_map(|(k, v)| Some((k.as_str(), v.last()?.point.time.order())))
            .collect();
        let only = if ends.len() == 1 {
            ends.values().next().copied()
        } else {
            None
        };
        Reach { ends, only }
    }

    /// The pipeline's inputs for every stored report: the reports the tracks reach, every
    /// track of at least [`MIN_TRACK_POINTS`] points, and the load options of the settings
    /// with the time base pinned to the earliest time stored ([`Cache::load_options`]).
    pub fn inputs(&mut self, config: &StationConfig) -> Inputs {
        self.sort_points();
        let reach = self.reach();
        let mut picked: Vec<&StoredReport> = Vec::new();
        let mut waiting: HashMap<String, usize> = HashMap::new();
        for (name, rows) in &self.reports {
            for r in rows {
                if reach.covers(r) {
                    picked.push(r);
                } else {
                    *waiting.entry(name.clone()).or_default() += 1;
                }
            }
        }
        picked.sort_by_key(|r| r.id);
        let reports = picked.into_iter().map(timed).collect();
        let files = self
            .points
            .iter()
            .filter(|(_, v)| track_is_solved(v.len()))
            .map(|(target, v)| TrackFile {
                path: PathBuf::from(format!("station track {target}")),
                format: TrackFormat::Csv,
                tracks: vec![RawTrack {
                    id: Some(target.clone()),
                    first_line: usize::try_from(v[0].id).unwrap_or(0),
                    samples: v
                        .iter()
                        .map(|p| RawSample {
                            line: usize::try_from(p.id).unwrap_or(0),
                            time: time_value(p.point.time),
                            pos: match p.point.pos {
                                Pos::Local { x, y, z } => SamplePos::Local { x, y, z },
                                Pos::Geodetic { lat, lon, alt } => {
                                    SamplePos::Geodetic { lat, lon, alt }
                                }
                            },
                            hdop: p.point.hdop,
                        })
                        .collect(),
                }],
                notes: Vec::new(),
            })
            .collect();
        let options = self.load_options(config);
        Inputs {
            reports,
            files,
            options,
            waiting,
        }
    }

    /// The load options of the settings with the time base pinned to the earliest time
    /// stored, so that a solve of some sensors puts times where a solve of all would.
    pub fn load_options(&self, config: &StationConfig) -> LoadOptions {
        let mut options = config.load_options();
        options.time_epoch = self
            .min_utc_ns
            .map(|n| senloc_io::time::floor_second(UtcTime::from_timestamp_nanos(n)));
        options
    }

    /// New reports (in row order) split as [`Cache::inputs`] splits all of them: those the
    /// tracks reach, as the pipeline takes them, and the sensors of those that wait (one
    /// entry a report).
    pub fn split_new(&mut self, rows: &[StoredReport]) -> (Vec<TimedReport>, Vec<String>) {
        self.sort_points();
        let reach = self.reach();
        let mut picked = Vec::new();
        let mut waiting = Vec::new();
        for r in rows {
            if reach.covers(r) {
                picked.push(timed(r));
            } else {
                waiting.push(r.report.sensor.clone());
            }
        }
        (picked, waiting)
    }

    /// Every sensor with a report.
    pub fn all_sensors(&self) -> BTreeSet<String> {
        self.reports.keys().cloned().collect()
    }
}
