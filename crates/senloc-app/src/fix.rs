//! Emitter fixes of a whole observations file (the telemetry dual): the stations put in
//! one local frame, every group solved (in parallel, results in file order), each group a
//! record with its status, and the records in every output format.
//!
//! Statuses: `located` (a fix whose uncertainty the bearings support), `unreliable` (a fix
//! is given, with the reason its uncertainty cannot be trusted), `failed` (no fix, with the
//! reason). One group's trouble never stops the others.
//!
//! Stations given as latitude and longitude are solved in a local east-north-up frame
//! ([`LocalFrame`]) about the given origin or the stations' centroid; their bearings
//! (against true north) are turned into the frame's by the convergence of the meridians at
//! each station. An origin more than [`MAX_FRAME_DISTANCE_M`] from every station, or a
//! station that far from the origin, is refused: the first is most often latitude and
//! longitude swapped, the second a frame too wide for one plane.

use rayon::prelude::*;
use senloc_core::fix::{self as core_fix, Fix, FixError, FixEstimator, FixOptions, fmt_length};
use senloc_io::geo::{self, GeoError, LocalFrame};
use senloc_io::gis::{GisFormat, GisLine, GisPoint, GisWriter, Properties};
use senloc_io::write::cell;
use senloc_io::{Ellipse95, ObservationGroup, Observations};
use serde::Serialize;
use serde_json::Value;
use std::io::Write;

use crate::output::OutputFormat;
use crate::table::{Align, TextTable, decimals_for};
use senloc_core::fmt::significant;

/// The farthest an origin may lie from every station, and a station from the origin (m):
/// locate's rule for data far from its origin ([`senloc_io::input::IMPLAUSIBLE_M`]).
pub const MAX_FRAME_DISTANCE_M: f64 = senloc_io::input::IMPLAUSIBLE_M;

/// What the fixes assume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixSettings {
    /// The solver's options; its `sigma` is set from `sigma_deg`.
    pub options: FixOptions,
    /// The bearing error's standard deviation (degrees), when known.
    pub sigma_deg: Option<f64>,
    /// The WGS84 origin (latitude, longitude in degrees) of the local frame: with x, y
    /// stations it places them on the earth; with lat, lon stations it replaces their
    /// centroid.
    pub origin: Option<(f64, f64)>,
}

/// The estimator a front end names (the CLI's `--estimator`, Python's `estimator=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixEstimatorName {
    Mle,
    Huber,
    Andrews,
    Lsq,
}

impl FixEstimatorName {
    /// Every estimator, by the name the outputs give it.
    pub const ALL: [(&'static str, FixEstimatorName); 4] = [
        ("mle", FixEstimatorName::Mle),
        ("huber", FixEstimatorName::Huber),
        ("andrews", FixEstimatorName::Andrews),
        ("lsq", FixEstimatorName::Lsq),
    ];

    /// The estimator of a name (as the outputs give it), if one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, e)| *e)
    }
}

/// The M-estimators' tuning constant when none is given (Lenth's 1.5).
pub const DEFAULT_TUNING: f64 = 1.5;

/// An option of `fix`, as a front end names it ([`FixSettingsError::render`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixOpt {
    Tuning,
    Sigma,
}

/// A refused option of `fix`: which (none for the solver's own check), its value, and
/// why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{value}: {message}")]
pub struct FixSettingsError {
    pub option: Option<FixOpt>,
    pub value: String,
    pub message: String,
}

impl FixSettingsError {
    /// The error in a front end's words, the option named by `name` (`--tuning 0: ...`).
    pub fn render(&self, name: fn(FixOpt) -> &'static str) -> String {
        match self.option {
            Some(o) => format!("{} {}: {}", name(o), self.value, self.message),
            None => self.message.clone(),
        }
    }
}

impl FixSettings {
    /// The settings of a front end's options, checked: the tuning constant positive
    /// (whatever the estimator), the bearing error (degrees) above 0 and below 90, then
    /// the solver's own check.
    pub fn new(
        estimator: FixEstimatorName,
        tuning: f64,
        sigma_deg: Option<f64>,
        origin: Option<(f64, f64)>,
    ) -> Result<FixSettings, FixSettingsError> {
        if !(tuning.is_finite() && tuning > 0.0) {
            return Err(FixSettingsError {
                option: Some(FixOpt::Tuning),
                value: tuning.to_string(),
                message: "expected a positive constant".into(),
            });
        }
        if let Some(s) = sigma_deg {
            if !(s.is_finite() && s > 0.0 && s < 90.0) {
                return Err(FixSettingsError {
                    option: Some(FixOpt::Sigma),
                    value: s.to_string(),
                    message: "expected the bearing error in degrees, above 0 and below 90".into(),
                });
            }
        }
        let estimator = match estimator {
            FixEstimatorName::Mle => FixEstimator::Mle,
            FixEstimatorName::Huber => FixEstimator::Huber(tuning),
            FixEstimatorName::Andrews => FixEstimator::Andrews(tuning),
            FixEstimatorName::Lsq => FixEstimator::Lsq,
        };
        let options = FixOptions {
            estimator,
            sigma: sigma_deg.map(f64::to_radians),
            ..FixOptions::default()
        };
        // The checks above are the solver's, in the options' words; this one is the rest.
        options.validate().map_err(|e| FixSettingsError {
            option: None,
            value: String::new(),
            message: e.to_string(),
        })?;
        Ok(FixSettings {
            options,
            sigma_deg,
            origin,
        })
    }
}

/// A group's status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FixStatus {
    Located,
    Unreliable,
    Failed,
}

impl FixStatus {
    pub fn name(self) -> &'static str {
        match self {
            FixStatus::Located => "located",
            FixStatus::Unreliable => "unreliable",
            FixStatus::Failed => "failed",
        }
    }
}

/// One fix (located or unreliable). Field names are a contract: extend, never rename.
/// The position and ellipse are in the local frame (x east, y north, m); `lat`, `lon` are
/// written when the frame is on the earth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixRecord {
    /// The group, as `id` is the sensor in `locate`'s records.
    pub id: String,
    pub group: String,
    pub status: FixStatus,
    pub x: f64,
    pub y: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    pub sd_x: Option<f64>,
    pub sd_y: Option<f64>,
    /// m^2.
    pub cov_xy: Option<f64>,
    pub ellipse95: Option<Ellipse95>,
    /// The ellipse's quantile `k^2` (the ellipse is `d^T C^-1 d <= k^2`): 5.991 with the
    /// bearing error given, `2 F(2, dof)` at 95% with it estimated.
    pub ellipse_quantile: Option<f64>,
    /// Bearings in the group.
    pub n: usize,
    /// Bearings the fix rests on (all but a station's own at a peak on that station).
    pub n_used: usize,
    pub kappa: Option<f64>,
    /// The bearing error (degrees): given, or estimated from the residuals.
    pub sigma_deg: Option<f64>,
    pub sigma_estimated: bool,
    /// Degrees of freedom of the residuals: the bearings used (not rejected) less 2.
    pub dof: f64,
    pub estimator: &'static str,
    pub iterations: usize,
    pub starts: usize,
    pub converged: bool,
    /// Why the solver stopped: "converged", "closed form", "step small", "no descent",
    /// "max iterations", "on station".
    pub termination: &'static str,
    /// The station the fix is on, where the likelihood peaks on a station.
    pub on_station: Option<String>,
    /// Why the status is `unreliable`; absent when located.
    pub reason: Option<String>,
    pub warnings: Vec<String>,
    /// The file's line of the group's first bearing.
    pub line: usize,
}

/// A group with no fix, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixFailure {
    pub id: String,
    pub group: String,
    pub status: FixStatus,
    pub n: usize,
    pub error: String,
    pub line: usize,
}

/// One group's outcome.
#[derive(Debug, Clone, PartialEq)]
pub enum GroupOutcome {
    Fixed(Box<FixRecord>),
    Failed(FixFailure),
}

impl GroupOutcome {
    pub fn status(&self) -> FixStatus {
        match self {
            GroupOutcome::Fixed(r) => r.status,
            GroupOutcome::Failed(_) => FixStatus::Failed,
        }
    }
    pub fn group(&self) -> &str {
        match self {
            GroupOutcome::Fixed(r) => &r.group,
            GroupOutcome::Failed(f) => &f.group,
        }
    }
}

/// The counts of each status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FixSummary {
    pub groups: usize,
    pub located: usize,
    pub unreliable: usize,
    pub failed: usize,
}

impl FixSummary {
    /// Counts one more group of this status.
    pub fn add(&mut self, status: FixStatus) {
        self.groups += 1;
        match status {
            FixStatus::Located => self.located += 1,
            FixStatus::Unreliable => self.unreliable += 1,
            FixStatus::Failed => self.failed += 1,
        }
    }
}

/// Where the frame's origin came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixOrigin {
    pub lat: f64,
    pub lon: f64,
    /// "given", or "the stations' centroid".
    pub source: String,
}

/// Every group's outcome, in file order, and the frame they were solved in.
#[derive(Debug, Clone)]
pub struct FixRun {
    pub outcomes: Vec<GroupOutcome>,
    pub frame: Option<LocalFrame>,
    pub origin: Option<FixOrigin>,
    pub settings: FixSettings,
    /// The groups as solved: stations in the frame, bearings against its y axis.
    pub groups: Vec<ObservationGroup>,
}

impl FixRun {
    pub fn fixes(&self) -> impl Iterator<Item = &FixRecord> {
        self.outcomes.iter().filter_map(|o| match o {
            GroupOutcome::Fixed(r) => Some(r.as_ref()),
            GroupOutcome::Failed(_) => None,
        })
    }
    pub fn failures(&self) -> impl Iterator<Item = &FixFailure> {
        self.outcomes.iter().filter_map(|o| match o {
            GroupOutcome::Failed(f) => Some(f),
            GroupOutcome::Fixed(_) => None,
        })
    }
    pub fn summary(&self) -> FixSummary {
        let mut s = FixSummary::default();
        for o in &self.outcomes {
            s.add(o.status());
        }
        s
    }
}

/// Why no group could be solved at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FixRunError {
    #[error("{0}")]
    Options(FixError),
    #[error("the origin: {0}")]
    Origin(#[from] GeoError),
    #[error(
        "the origin {lat}, {lon} lies {} from the nearest station, more than {} from every \
         one: are latitude and longitude swapped (the origin is LAT,LON)?",
        fmt_length(*distance_m),
        fmt_length(MAX_FRAME_DISTANCE_M)
    )]
    OriginFar { lat: f64, lon: f64, distance_m: f64 },
    #[error(
        "a station (group '{group}', line {line}) lies {} from the origin {lat}, {lon}, more \
         than the {} one local frame covers: fix stations that far apart in separate files, \
         or check that the file's lat and lon columns are not swapped",
        fmt_length(*distance_m),
        fmt_length(MAX_FRAME_DISTANCE_M)
    )]
    StationFar {
        group: String,
        line: usize,
        lat: f64,
        lon: f64,
        distance_m: f64,
    },
}

/// The name of a group's `i`-th bearing's station, for messages: its name when the file
/// has one, else its position; with its line.
pub fn station_label(g: &ObservationGroup, i: usize) -> String {
    let line = g.lines.get(i).copied().unwrap_or(0);
    if let Some(Some(name)) = g.stations.get(i) {
        return format!("station '{name}' (line {line})");
    }
    if let Some([lat, lon]) = g.lat_lon.get(i) {
        return format!("the station at {lat:.5}, {lon:.5} (line {line})");
    }
    let b = g.bearings.get(i).map_or([0.0, 0.0], |b| [b.x, b.y]);
    format!(
        "the station at x {}, y {} (line {line})",
        significant(b[0], 7),
        significant(b[1], 7)
    )
}

fn distance_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (p, q) = (
        geo::geodetic_to_ecef(a.0, a.1, 0.0),
        geo::geodetic_to_ecef(b.0, b.1, 0.0),
    );
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// The frame of the observations, with the stations put into it: `None` for x, y stations
/// without an origin.
fn frame_of(
    obs: &mut Observations,
    origin: Option<(f64, f64)>,
) -> Result<Option<(LocalFrame, FixOrigin)>, FixRunError> {
    if !obs.geodetic {
        let Some((lat, lon)) = origin else {
            return Ok(None);
        };
        let frame = LocalFrame::new(lat, lon, 0.0)?;
        return Ok(Some((
            frame,
            FixOrigin {
                lat,
                lon,
                source: "given".into(),
            },
        )));
    }
    let all = || obs.groups.iter().flat_map(|g| g.lat_lon.iter());
    let (lat, lon, source) = match origin {
        Some((lat, lon)) => (lat, lon, "given"),
        None => {
            let (lat, lon) = geo::centroid(all().map(|p| (p[0], p[1]))).unwrap_or((0.0, 0.0));
            (lat, lon, "the stations' centroid")
        }
    };
    let frame = LocalFrame::new(lat, lon, 0.0)?;
    let nearest = all()
        .map(|p| distance_m((lat, lon), (p[0], p[1])))
        .fold(f64::INFINITY, f64::min);
    if nearest > MAX_FRAME_DISTANCE_M {
        return Err(FixRunError::OriginFar {
            lat,
            lon,
            distance_m: nearest,
        });
    }
    for g in &mut obs.groups {
        for (k, p) in g.lat_lon.iter().enumerate() {
            let d = distance_m((lat, lon), (p[0], p[1]));
            if d > MAX_FRAME_DISTANCE_M {
                return Err(FixRunError::StationFar {
                    group: g.group.clone(),
                    line: g.lines.get(k).copied().unwrap_or(0),
                    lat,
                    lon,
                    distance_m: d,
                });
            }
            let [x, y] = frame.ground_xy(p[0], p[1]);
            let b = &mut g.bearings[k];
            b.x = x;
            b.y = y;
            // A true azimuth A is the frame azimuth A + convergence.
            b.bearing += frame.convergence(p[0], p[1]);
        }
    }
    Ok(Some((
        frame,
        FixOrigin {
            lat,
            lon,
            source: source.into(),
        },
    )))
}

/// The record of one group's fix; `given_deg` is the bearing error given, in degrees.
pub fn fix_record(
    g: &ObservationGroup,
    f: &Fix,
    opts: &FixOptions,
    given_deg: Option<f64>,
    frame: Option<&LocalFrame>,
) -> FixRecord {
    let label = |i: usize| station_label(g, i);
    let e = f.ellipse95();
    let (lat, lon) = match frame {
        Some(fr) => {
            let (lat, lon) = fr.ground_to_geodetic(f.x, f.y);
            (Some(lat), Some(lon))
        }
        None => (None, None),
    };
    let status = if f.is_reliable() {
        FixStatus::Located
    } else {
        FixStatus::Unreliable
    };
    FixRecord {
        id: g.group.clone(),
        group: g.group.clone(),
        status,
        x: f.x,
        y: f.y,
        lat,
        lon,
        sd_x: f.cov.map(|c| c[0][0].sqrt()),
        sd_y: f.cov.map(|c| c[1][1].sqrt()),
        cov_xy: f.cov.map(|c| c[0][1]),
        ellipse95: e.map(Ellipse95::from),
        ellipse_quantile: f.cov.and(f.quantile95()),
        n: f.n,
        n_used: f.n_used,
        kappa: (f.kappa.is_finite() && f.kappa > 0.0).then_some(f.kappa),
        sigma_deg: match given_deg {
            Some(d) if !f.sigma_estimated => Some(d),
            _ => f.sigma.map(f64::to_degrees),
        },
        sigma_estimated: f.sigma_estimated,
        dof: f.dof,
        estimator: opts.estimator.name(),
        iterations: f.iterations,
        starts: f.starts,
        converged: f.converged,
        termination: f.termination.name(),
        on_station: f.on_station.map(label),
        reason: (!f.unreliable.is_empty()).then(|| {
            f.unreliable
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; ")
        }),
        warnings: f.warnings.iter().map(|w| w.message(&label)).collect(),
        line: g.lines.first().copied().unwrap_or(0),
    }
}

fn solve_group(g: &ObservationGroup, s: &FixSettings, frame: Option<&LocalFrame>) -> GroupOutcome {
    match core_fix::fix(&g.bearings, &s.options) {
        Ok(f) => GroupOutcome::Fixed(Box::new(fix_record(g, &f, &s.options, s.sigma_deg, frame))),
        Err(e) => GroupOutcome::Failed(FixFailure {
            id: g.group.clone(),
            group: g.group.clone(),
            status: FixStatus::Failed,
            n: g.bearings.len(),
            error: e.to_string(),
            line: g.lines.first().copied().unwrap_or(0),
        }),
    }
}

/// How many groups are solved at a time when the fixes are streamed: enough to keep every
/// thread busy, few enough that a chunk's outcomes are all that is held while they are
/// written.
pub const SOLVE_CHUNK: usize = 4096;

/// A run made ready to solve: the settings checked, the stations put in one frame (as
/// solved: stations in the frame, bearings against its y axis); nothing solved yet.
#[derive(Debug, Clone)]
pub struct PreparedFixes {
    pub groups: Vec<ObservationGroup>,
    pub frame: Option<LocalFrame>,
    pub origin: Option<FixOrigin>,
    pub settings: FixSettings,
}

/// Checks the settings and puts the stations in one frame; every error that stops the
/// whole run is found here, before anything is solved or written.
pub fn prepare_fixes(
    mut obs: Observations,
    settings: &FixSettings,
) -> Result<PreparedFixes, FixRunError> {
    let mut settings = *settings;
    settings.options.sigma = settings.sigma_deg.map(f64::to_radians);
    settings.options.validate().map_err(FixRunError::Options)?;
    let framed = frame_of(&mut obs, settings.origin)?;
    Ok(PreparedFixes {
        groups: obs.groups,
        frame: framed.as_ref().map(|f| f.0),
        origin: framed.map(|f| f.1),
        settings,
    })
}

impl PreparedFixes {
    /// Solves the groups [`SOLVE_CHUNK`] at a time (in parallel within a chunk) and hands
    /// each outcome to `f` in file order, whatever the thread count; `f`'s error stops it.
    pub fn solve_each<E>(
        &self,
        mut f: impl FnMut(&ObservationGroup, GroupOutcome) -> Result<(), E>,
    ) -> Result<(), E> {
        let frame = self.frame.as_ref();
        for chunk in self.groups.chunks(SOLVE_CHUNK) {
            let outcomes: Vec<GroupOutcome> = chunk
                .par_iter()
                .map(|g| solve_group(g, &self.settings, frame))
                .collect();
            for (g, o) in chunk.iter().zip(outcomes) {
                f(g, o)?;
            }
        }
        Ok(())
    }

    /// Every group solved, the outcomes held.
    pub fn solve_all(self) -> FixRun {
        self.solve_until(&|| true)
            .unwrap_or_else(|| unreachable!("a run told to go on stopped"))
    }

    /// [`PreparedFixes::solve_all`], asking `go_on` before each chunk of
    /// [`SOLVE_CHUNK`] groups (on the calling thread: a front end's interrupt); `None`
    /// once it says no.
    pub fn solve_until(self, go_on: &dyn Fn() -> bool) -> Option<FixRun> {
        let mut outcomes = Vec::with_capacity(self.groups.len());
        let stopped = self.solve_each(|_, o| {
            if outcomes.len() % SOLVE_CHUNK == 0 && !go_on() {
                return Err(());
            }
            outcomes.push(o);
            Ok(())
        });
        if stopped.is_err() {
            return None;
        }
        Some(FixRun {
            outcomes,
            frame: self.frame,
            origin: self.origin,
            settings: self.settings,
            groups: self.groups,
        })
    }
}

/// Fixes every group of an observations file: the stations put in one frame, the groups
/// solved in parallel, their outcomes in file order whatever the thread count.
pub fn fix_observations(obs: Observations, settings: &FixSettings) -> Result<FixRun, FixRunError> {
    Ok(prepare_fixes(obs, settings)?.solve_all())
}

/// Why fixes could not be formatted.
#[derive(Debug, thiserror::Error)]
pub enum FixOutputError {
    #[error(
        "{} places the fixes on the earth, but the stations are x, y in local metres and no \
         origin ties them to the earth",
        format.name()
    )]
    NoOrigin { format: OutputFormat },
    #[error("formatting the fixes: {0}")]
    Io(#[from] std::io::Error),
}

/// What a streaming writer does with each outcome, in file order.
type Each<'a> = &'a mut dyn FnMut(&GroupOutcome) -> std::io::Result<()>;

/// Writes `v` as pretty JSON at the depth of one member of the document's top object.
fn write_nested<T: Serialize + ?Sized>(
    w: &mut dyn Write,
    v: &T,
    indent: &str,
    buf: &mut Vec<u8>,
) -> std::io::Result<()> {
    buf.clear();
    serde_json::to_writer_pretty(&mut *buf, v).map_err(std::io::Error::other)?;
    // A JSON text holds a line break only between its tokens (strings escape theirs), so
    // each line is indented as a whole.
    for (k, line) in buf.split(|&c| c == b'\n').enumerate() {
        if k > 0 {
            w.write_all(b"\n")?;
            w.write_all(indent.as_bytes())?;
        }
        w.write_all(line)?;
    }
    Ok(())
}

/// The JSON document of the fixes, written as each chunk is solved: `fixes` (in file
/// order), `failed`, `summary`, `estimator`, `sigma_deg_given` and, on the earth, `origin`.
/// Only the failed groups wait for the end, as their JSON text.
fn stream_json(
    settings: &FixSettings,
    origin: Option<&FixOrigin>,
    outcomes: impl FnOnce(Each<'_>) -> std::io::Result<()>,
    w: &mut dyn Write,
) -> std::io::Result<FixSummary> {
    let mut summary = FixSummary::default();
    let mut failed: Vec<u8> = Vec::new();
    let mut buf = Vec::new();
    w.write_all(b"{\n  \"fixes\": [")?;
    let mut first = true;
    outcomes(&mut |o| {
        summary.add(o.status());
        match o {
            GroupOutcome::Fixed(r) => {
                w.write_all(if first { b"\n    " } else { b",\n    " })?;
                first = false;
                write_nested(w, r.as_ref(), "    ", &mut buf)?;
            }
            GroupOutcome::Failed(f) => {
                failed.extend_from_slice(if failed.is_empty() {
                    b"\n    "
                } else {
                    b",\n    "
                });
                write_nested(&mut failed, f, "    ", &mut buf)?;
            }
        }
        Ok(())
    })?;
    w.write_all(if first { b"],\n" } else { b"\n  ],\n" })?;
    w.write_all(b"  \"failed\": [")?;
    w.write_all(&failed)?;
    w.write_all(if failed.is_empty() {
        b"],\n"
    } else {
        b"\n  ],\n"
    })?;
    w.write_all(b"  \"summary\": ")?;
    write_nested(w, &summary, "  ", &mut buf)?;
    w.write_all(b",\n  \"estimator\": ")?;
    write_nested(w, settings.options.estimator.name(), "  ", &mut buf)?;
    w.write_all(b",\n  \"sigma_deg_given\": ")?;
    write_nested(w, &settings.sigma_deg, "  ", &mut buf)?;
    if let Some(o) = origin {
        w.write_all(b",\n  \"origin\": ")?;
        write_nested(w, o, "  ", &mut buf)?;
    }
    w.write_all(b"\n}\n")?;
    Ok(summary)
}

/// The CSV columns; the first 14 are the original contract, in its order.
pub const FIX_CSV_COLUMNS: &[&str] = &[
    "group",
    "x",
    "y",
    "sd_x",
    "sd_y",
    "cov_xy",
    "ellipse95_semi_major_m",
    "ellipse95_semi_minor_m",
    "ellipse95_orientation_deg",
    "n",
    "kappa",
    "estimator",
    "iterations",
    "converged",
    "status",
    "lat",
    "lon",
    "sigma_deg",
    "sigma_estimated",
    "dof",
    "n_used",
    "termination",
    "on_station",
    "reason",
    "warnings",
];

/// One outcome's CSV row, in [`FIX_CSV_COLUMNS`]' order.
fn csv_row(out: &GroupOutcome, est: &str) -> Vec<String> {
    let o = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
    match out {
        GroupOutcome::Fixed(r) => vec![
            cell(&r.group),
            r.x.to_string(),
            r.y.to_string(),
            o(r.sd_x),
            o(r.sd_y),
            o(r.cov_xy),
            o(r.ellipse95.map(|e| e.semi_major_m)),
            o(r.ellipse95.map(|e| e.semi_minor_m)),
            o(r.ellipse95.map(|e| e.orientation_deg)),
            r.n.to_string(),
            o(r.kappa),
            r.estimator.into(),
            r.iterations.to_string(),
            r.converged.to_string(),
            r.status.name().into(),
            o(r.lat),
            o(r.lon),
            o(r.sigma_deg),
            r.sigma_estimated.to_string(),
            r.dof.to_string(),
            r.n_used.to_string(),
            r.termination.into(),
            cell(r.on_station.as_deref().unwrap_or_default()),
            cell(r.reason.as_deref().unwrap_or_default()),
            cell(&r.warnings.join("; ")),
        ],
        GroupOutcome::Failed(f) => {
            let mut v = vec![String::new(); FIX_CSV_COLUMNS.len()];
            v[0] = cell(&f.group);
            v[9] = f.n.to_string();
            v[11] = est.into();
            v[14] = f.status.name().into();
            v[23] = cell(&f.error);
            v
        }
    }
}

/// The CSV of the fixes, a row written as each group is solved.
fn stream_csv(
    settings: &FixSettings,
    outcomes: impl FnOnce(Each<'_>) -> std::io::Result<()>,
    w: &mut dyn Write,
) -> std::io::Result<FixSummary> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record(FIX_CSV_COLUMNS)?;
    let est = settings.options.estimator.name();
    let mut summary = FixSummary::default();
    outcomes(&mut |o| {
        summary.add(o.status());
        out.write_record(csv_row(o, est))?;
        Ok(())
    })?;
    out.flush()?;
    Ok(summary)
}

/// The table of the fixes for a terminal, then the notes its rows point to.
pub fn fixes_table(run: &FixRun) -> String {
    let geo = run.frame.is_some();
    let (a, b) = if geo { ("lat", "lon") } else { ("x m", "y m") };
    let mut t = TextTable::new(&[
        ("group", Align::Left),
        ("n", Align::Right),
        (a, Align::Right),
        (b, Align::Right),
        ("95% ellipse m", Align::Right),
        ("at deg", Align::Right),
        ("sigma deg", Align::Right),
        ("status", Align::Left),
        ("notes", Align::Left),
    ]);
    let mut notes: Vec<String> = Vec::new();
    let mut note = |text: String| {
        // A note quotes ids and messages from the file: shown, never sent raw.
        notes.push(senloc_io::error::visible(&text).into_owned());
        format!("[{}]", notes.len())
    };
    for out in &run.outcomes {
        match out {
            GroupOutcome::Fixed(r) => {
                let sd = r.sd_x.zip(r.sd_y).map(|(a, b)| a.min(b));
                let d = decimals_for(sd);
                let (p, q) = match (r.lat, r.lon) {
                    (Some(lat), Some(lon)) => (
                        format!("{lat:.*}", (d + 5).min(8)),
                        format!("{lon:.*}", (d + 5).min(8)),
                    ),
                    _ => (format!("{:.*}", d, r.x), format!("{:.*}", d, r.y)),
                };
                let (ell, at) = match r.ellipse95 {
                    Some(e) => (
                        format!(
                            "{} x {}",
                            significant(e.semi_major_m, 3),
                            significant(e.semi_minor_m, 3)
                        ),
                        format!("{:.0}", e.orientation_deg),
                    ),
                    None => ("-".into(), "-".into()),
                };
                let sigma = match r.sigma_deg {
                    Some(s) if r.sigma_estimated => significant(s, 2),
                    Some(s) => format!("{} given", significant(s, 2)),
                    None => "-".into(),
                };
                let mut marks = Vec::new();
                if let Some(reason) = &r.reason {
                    marks.push(note(format!("{}: {reason}", r.group)));
                }
                for w in &r.warnings {
                    marks.push(note(format!("{}: {w}", r.group)));
                }
                t.push(vec![
                    r.group.clone(),
                    r.n.to_string(),
                    p,
                    q,
                    ell,
                    at,
                    sigma,
                    r.status.name().into(),
                    marks.join(" "),
                ]);
            }
            GroupOutcome::Failed(f) => {
                let mark = note(format!("{}: {}", f.group, f.error));
                t.push(vec![
                    f.group.clone(),
                    f.n.to_string(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "failed".into(),
                    mark,
                ]);
            }
        }
    }
    let s = run.summary();
    let mut out = t.render();
    out.push_str(&format!(
        "\n{} groups: {} located, {} unreliable, {} failed. 95% ellipse: semi-axes (m) and the \
         compass direction of the major axis; {}.\n",
        s.groups,
        s.located,
        s.unreliable,
        s.failed,
        if run.settings.sigma_deg.is_some() {
            "chi-square quantile 5.991 with the bearing error given"
        } else {
            "quantile 2 F(2, n - 2) at 95% with the bearing error estimated"
        }
    ));
    if let Some(o) = &run.origin {
        out.push_str(&format!(
            "Frame origin {:.6}, {:.6} ({}).\n",
            o.lat, o.lon, o.source
        ));
    }
    if !notes.is_empty() {
        out.push('\n');
        for (k, n) in notes.iter().enumerate() {
            out.push_str(&format!("[{}] {n}\n", k + 1));
        }
    }
    out
}

/// Each bearing's ray in the frame: from its station along its bearing, as far as the fix
/// is from the station (to the station's distance to the fix, and at least a tenth of the
/// stations' spread where the fix is on the station).
pub fn fix_rays(run: &FixRun) -> Vec<GisLine> {
    let mut out = Vec::new();
    for (g, o) in run.groups.iter().zip(&run.outcomes) {
        if let GroupOutcome::Fixed(r) = o {
            out.extend(group_rays(g, r));
        }
    }
    out
}

/// The rays of one group's bearings to its fix (see [`fix_rays`]).
fn group_rays(g: &ObservationGroup, r: &FixRecord) -> Vec<GisLine> {
    let spread = g
        .bearings
        .iter()
        .map(|b| (b.x - g.bearings[0].x).hypot(b.y - g.bearings[0].y))
        .fold(0.0, f64::max);
    let mut out = Vec::with_capacity(g.bearings.len());
    for (i, b) in g.bearings.iter().enumerate() {
        let len = (r.x - b.x).hypot(r.y - b.y).max(0.1 * spread);
        let (s, c) = b.bearing.sin_cos();
        let mut p = Properties::new();
        p.insert("id".into(), g.group.clone().into());
        p.insert("station".into(), station_label(g, i).into());
        p.insert("line".into(), g.lines.get(i).copied().unwrap_or(0).into());
        out.push(GisLine {
            kind: "ray",
            name: format!("{} ray {}", g.group, i + 1),
            points: vec![[b.x, b.y], [b.x + len * s, b.y + len * c]],
            properties: p,
        });
    }
    out
}

/// How many groups a GIS document is made of at a time: each group's features are whole
/// trees (every property, an ellipse ring of 72 vertices), some 20 KB, so the document is
/// written in pieces of this many groups, joined.
pub const GIS_CHUNK: usize = 256;

/// The description of the fixes' GIS documents.
const GIS_DESCRIPTION: &str = "emitter fixes from station bearings (senloc fix)";

/// What a GIS writer does with each group and its outcome, in file order.
type EachGroup<'a> = &'a mut dyn FnMut(&ObservationGroup, &GroupOutcome) -> std::io::Result<()>;

fn fix_point(r: &FixRecord) -> GisPoint {
    GisPoint {
        id: r.group.clone(),
        kind: "fix",
        x: r.x,
        y: r.y,
        ellipse95: r.ellipse95,
        properties: match serde_json::to_value(r) {
            Ok(Value::Object(o)) => o,
            _ => Properties::new(),
        },
        description: Some(describe(r)),
    }
}

/// The members beside the features (GeoJSON) and the placemarks without a place (KML) of
/// the failed groups, the summary and the origin.
fn gis_tail(
    failed: &[FixFailure],
    summary: &FixSummary,
    origin: Option<&FixOrigin>,
) -> (Properties, Vec<(String, String)>) {
    let mut foreign = Properties::new();
    foreign.insert("failed".into(), serde_json::json!(failed));
    foreign.insert("summary".into(), serde_json::json!(summary));
    if let Some(o) = origin {
        foreign.insert("origin".into(), serde_json::json!(o));
    }
    let unplaced = failed
        .iter()
        .map(|f| (f.group.clone(), format!("failed: {}", f.error)))
        .collect();
    (foreign, unplaced)
}

/// The GIS document of the fixes, a [`GIS_CHUNK`] of groups at a time.
fn stream_gis(
    frame: LocalFrame,
    origin: Option<&FixOrigin>,
    format: OutputFormat,
    with_rays: bool,
    outcomes: impl FnOnce(EachGroup<'_>) -> std::io::Result<()>,
    w: &mut dyn Write,
) -> std::io::Result<FixSummary> {
    let gis_format = match format {
        OutputFormat::Kml => GisFormat::Kml,
        _ => GisFormat::GeoJson,
    };
    let mut out = GisWriter::begin(w, gis_format, &frame, Some(GIS_DESCRIPTION))?;
    let mut summary = FixSummary::default();
    let mut failed: Vec<FixFailure> = Vec::new();
    let (mut points, mut lines, mut groups) = (Vec::new(), Vec::new(), 0usize);
    outcomes(&mut |g, o| {
        summary.add(o.status());
        match o {
            GroupOutcome::Fixed(r) => {
                points.push(fix_point(r));
                if with_rays {
                    lines.extend(group_rays(g, r));
                }
            }
            GroupOutcome::Failed(f) => failed.push(f.clone()),
        }
        groups += 1;
        if groups == GIS_CHUNK {
            // A piece holds its points, then its rays, as one document would.
            out.write(&points, &lines)?;
            points.clear();
            lines.clear();
            groups = 0;
        }
        Ok(())
    })?;
    out.write(&points, &lines)?;
    let (foreign, unplaced) = gis_tail(&failed, &summary, origin);
    out.finish(&foreign, &unplaced)?;
    Ok(summary)
}

/// Writes the fixes of a prepared run to `w` in any format, handing every outcome to
/// `seen` in file order. JSON and CSV are streamed: a chunk of groups is solved, written
/// and let go ([`SOLVE_CHUNK`]), so memory holds the groups, one chunk's outcomes and the
/// failed groups' text, whatever the count; GeoJSON and KML too, made by senloc-io's writers
/// a [`GIS_CHUNK`] of groups at a time. The table (for a terminal) is made from every
/// outcome held.
pub fn write_fixes(
    p: PreparedFixes,
    format: OutputFormat,
    with_rays: bool,
    w: &mut dyn Write,
    seen: &mut dyn FnMut(&GroupOutcome),
) -> Result<FixSummary, FixOutputError> {
    if format.is_geographic() && p.frame.is_none() {
        return Err(FixOutputError::NoOrigin { format });
    }
    let streamed = |f: Each<'_>| {
        p.solve_each(|_, o| {
            seen(&o);
            f(&o)
        })
    };
    match format {
        OutputFormat::Json => Ok(stream_json(&p.settings, p.origin.as_ref(), streamed, w)?),
        OutputFormat::Csv => Ok(stream_csv(&p.settings, streamed, w)?),
        OutputFormat::Geojson | OutputFormat::Kml => {
            let Some(frame) = p.frame else {
                return Err(FixOutputError::NoOrigin { format });
            };
            let each = |f: EachGroup<'_>| {
                p.solve_each(|g, o| {
                    seen(&o);
                    f(g, &o)
                })
            };
            Ok(stream_gis(
                frame,
                p.origin.as_ref(),
                format,
                with_rays,
                each,
                w,
            )?)
        }
        OutputFormat::Table => {
            let run = p.solve_all();
            run.outcomes.iter().for_each(&mut *seen);
            w.write_all(fixes_table(&run).as_bytes())?;
            Ok(run.summary())
        }
    }
}

/// Formats the run in any format; `with_rays` adds each bearing's ray to the GIS formats.
pub fn format_fixes(
    run: &FixRun,
    format: OutputFormat,
    with_rays: bool,
) -> Result<Vec<u8>, FixOutputError> {
    match format {
        OutputFormat::Json => {
            let mut buf = Vec::new();
            let held = |f: Each<'_>| run.outcomes.iter().try_for_each(f);
            stream_json(&run.settings, run.origin.as_ref(), held, &mut buf)?;
            Ok(buf)
        }
        OutputFormat::Csv => {
            let mut buf = Vec::new();
            let held = |f: Each<'_>| run.outcomes.iter().try_for_each(f);
            stream_csv(&run.settings, held, &mut buf)?;
            Ok(buf)
        }
        OutputFormat::Table => Ok(fixes_table(run).into_bytes()),
        OutputFormat::Geojson | OutputFormat::Kml => {
            let Some(frame) = run.frame else {
                return Err(FixOutputError::NoOrigin { format });
            };
            let mut buf = Vec::new();
            let held = |f: EachGroup<'_>| {
                run.groups
                    .iter()
                    .zip(&run.outcomes)
                    .try_for_each(|(g, o)| f(g, o))
            };
            stream_gis(
                frame,
                run.origin.as_ref(),
                format,
                with_rays,
                held,
                &mut buf,
            )?;
            Ok(buf)
        }
    }
}

fn describe(r: &FixRecord) -> String {
    let mut d = format!("{} ({} bearings)", r.status.name(), r.n);
    if let Some(e) = &r.ellipse95 {
        d.push_str(&format!(
            "; 95% ellipse {} x {} m at {:.0} deg",
            significant(e.semi_major_m, 3),
            significant(e.semi_minor_m, 3),
            e.orientation_deg
        ));
    }
    if let Some(reason) = &r.reason {
        d.push_str(&format!("; {reason}"));
    }
    for w in &r.warnings {
        d.push_str(&format!("; {w}"));
    }
    d
}
