//! Writers: reports, tracks and simulated truth as CSV that the readers take back, and the
//! located sensors as JSON or CSV.
//!
//! The result types ([`SensorResult`], [`SensorFailure`], [`Status`], [`RunMeta`]) live
//! here, not in senloc-app that fills them, because they are a file format: the JSON and
//! CSV fields are a public contract, and the results file is read back here
//! ([`parse_results_json`]) by front ends that never run the pipeline (`plot`, `crlb`).
//! The data still flow one way: readers, core, the app assembling records, the writers;
//! senloc-io never calls the app.
//!
//! A record's warnings and reasons are typed ([`Note`]) until the front end renders them
//! with its words for the hints ([`SensorResult::rendered`]); a results file read back
//! holds them as the text it was written with.
//!
//! Floats are written with Rust's `{}` (shortest text that reads back to the same value),
//! so files round-trip exactly.

use std::io::{self, Write};

use senloc_core::SampledTrack;
use senloc_core::reliability::Unreliable;
use senloc_core::warning::{Advice, HintText, Warning, no_hints};
use serde::{Deserialize, Serialize};

use crate::reports::ReportRow;
use crate::track::SamplePos;

/// The true position and bias of a simulated sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthRow {
    pub sensor: String,
    pub x: f64,
    pub y: f64,
    pub bias_deg: f64,
}

fn yes() -> bool {
    true
}

/// Whether a sensor's answer can be used.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Located, with an uncertainty that means something.
    #[default]
    Located,
    /// An answer was computed, but the data cannot support it: `status_reasons` say why.
    Unreliable,
    /// No answer: `error` says why.
    Failed,
}

impl Status {
    /// The word the outputs use.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Located => "located",
            Status::Unreliable => "unreliable",
            Status::Failed => "failed",
        }
    }
}

/// A warning or reason of a record: typed ([`Warning`], [`Unreliable`]) from the pipeline
/// until a front end renders it ([`Note::render`]), or the text it was written with, read
/// back from a results file. Written as its text: a typed note written as it is has the
/// model's message without a hint, so a front end renders its records first
/// ([`SensorResult::rendered`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Note<T> {
    /// As the pipeline found it.
    Typed(T),
    /// Already rendered: read back from a results file, at the edge it came in by.
    Text(String),
}

/// A record's warning.
pub type WarningNote = Note<Warning>;

/// A record's reason for being unreliable.
pub type ReasonNote = Note<Unreliable>;

impl<T: Advice> Note<T> {
    /// The text, with the hint in the front end's words ([`senloc_core::warning::render`]);
    /// a text note is as it was written.
    pub fn render(&self, hints: HintText) -> String {
        match self {
            Note::Typed(t) => senloc_core::warning::render(t, hints),
            Note::Text(s) => s.clone(),
        }
    }

    /// The note rendered, as text.
    pub fn rendered(&self, hints: HintText) -> Note<T> {
        Note::Text(self.render(hints))
    }
}

impl<T> Note<T> {
    /// The typed value, where the note was not read back as text.
    pub fn typed(&self) -> Option<&T> {
        match self {
            Note::Typed(t) => Some(t),
            Note::Text(_) => None,
        }
    }
}

impl<T: Advice> std::fmt::Display for Note<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Note::Typed(t) => f.write_str(&senloc_core::warning::render(t, no_hints)),
            Note::Text(s) => f.write_str(s),
        }
    }
}

impl<T> From<&str> for Note<T> {
    fn from(s: &str) -> Self {
        Note::Text(s.to_string())
    }
}

impl<T> From<String> for Note<T> {
    fn from(s: String) -> Self {
        Note::Text(s)
    }
}

impl<T: Advice> Serialize for Note<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Note::Text(t) => s.serialize_str(t),
            Note::Typed(_) => s.collect_str(self),
        }
    }
}

impl<'de, T> Deserialize<'de> for Note<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        String::deserialize(d).map(Note::Text)
    }
}

/// The reports of a sensor left out for one reason: `reason` a stable code, `message` the
/// sentence, `count` how many, `lines` the first of their lines in the reports file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SkipGroup {
    pub reason: String,
    pub message: String,
    pub count: usize,
    pub lines: Vec<usize>,
}

/// How many lines a [`SkipGroup`] lists.
pub const SKIP_LINES_LISTED: usize = 10;

/// One located sensor. The field names are a public contract (JSON keys and CSV columns):
/// add fields, never rename them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorResult {
    pub id: String,
    pub x: f64,
    pub y: f64,
    pub bias_deg: f64,
    #[serde(default)]
    pub n_reports: usize,
    #[serde(default)]
    pub method: String,
    #[serde(default = "yes")]
    pub bias_estimated: bool,
    pub bias_spread_deg: Option<f64>,
    pub n_triplets: Option<usize>,
    pub increments: Option<Vec<usize>>,
    pub passes: Option<usize>,
    /// Standard deviations (m) and covariance (m^2) of the position; ml only.
    pub sd_x: Option<f64>,
    pub sd_y: Option<f64>,
    pub cov_xy: Option<f64>,
    /// Standard deviation of the bias (degrees); ml with the bias estimated.
    pub sd_bias_deg: Option<f64>,
    pub ellipse95: Option<Ellipse95>,
    /// Bearing noise (degrees): estimated from the residuals, or the reports' own.
    pub sigma_deg: Option<f64>,
    pub rms_residual_deg: Option<f64>,
    pub iterations: Option<usize>,
    pub converged: Option<bool>,
    /// Things about the fit a user should act on; empty when there are none.
    #[serde(default)]
    pub warnings: Vec<WarningNote>,
    /// WGS84 latitude and longitude of the sensor (degrees), when the data set is on the
    /// earth (WGS84 tracks, or `--origin`); left out of the JSON otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    /// The origin of the local frame x, y are in (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin_lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin_lon: Option<f64>,
    /// The sensors' ground altitude (m, in the tracks' datum): the height of the frame's
    /// origin, z = 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_alt_m: Option<f64>,
    /// Grid azimuth of true north at the sensor (degrees, clockwise from the frame's y
    /// axis). On the earth `bias_deg` is against true north: the bias in the frame is
    /// `bias_deg - convergence_deg`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence_deg: Option<f64>,
    /// The UTC time of second 0 of the data set's times (RFC 3339), when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_epoch: Option<String>,
    /// `located`, or `unreliable` with the reasons in `status_reasons`.
    #[serde(default)]
    pub status: Status,
    /// Why the answer is unreliable, each with what would fix it; empty when located.
    #[serde(default)]
    pub status_reasons: Vec<ReasonNote>,
    /// Reports of this sensor left out of its fit, and why.
    #[serde(default)]
    pub n_skipped: usize,
    #[serde(default)]
    pub skipped: Vec<SkipGroup>,
    /// How the solver stopped (ml): `step_small`, `cost_flat`, `no_descent_at_minimum`,
    /// `no_descent`, `max_iterations`.
    pub termination: Option<String>,
    /// The clock offset (s, the reports' clock minus the track's) and its standard
    /// deviation, where it was estimated (ml).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clock_offset_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sd_clock_s: Option<f64>,
    /// The full covariance of the sensor's unknowns (ml, where the uncertainty is known):
    /// what a later step that carries the field's uncertainty reads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<Covariance>,
    /// What calibration from traffic (`senloc calibrate`) did to the record, where it ran
    /// (boxed: most records have none, and a field's records are held together).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Box<SensorCalibration>>,
}

/// A sensor refined by calibration from traffic: how far it moved, its position sd
/// (`sqrt(sd_x^2 + sd_y^2)`) before and after, and the traffic reports it rests on.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SensorCalibration {
    pub moved_m: f64,
    pub bias_change_deg: f64,
    /// `None` where the record had no uncertainty (an unanchored start).
    pub sd_before_m: Option<f64>,
    pub sd_after_m: f64,
    pub traffic_reports: usize,
    pub outliers: usize,
    /// Where the traffic says its bias changed (kicked, blown over): the record's
    /// position, bias and sds are then the sensor's after the change.
    pub bump: Option<BumpRecord>,
    /// Where asked (`--harmonics`): its bias's harmonics of the bearing.
    pub harmonics: Option<HarmonicsRecord>,
}

/// A sensor's bias as harmonics of the bearing `theta` (the reported bearing less the
/// bias): `bias_deg + sum_k cos_deg[k-1] cos(k theta) + sin_deg[k-1] sin(k theta)`, with
/// each term's sd; `bic` the score of each order tried from 0 (the least chosen).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HarmonicsRecord {
    pub order: usize,
    pub cos_deg: Vec<f64>,
    pub sin_deg: Vec<f64>,
    pub sd_cos_deg: Vec<f64>,
    pub sd_sin_deg: Vec<f64>,
    pub bic: Vec<f64>,
}

/// A sensor's bias changed during the traffic: when, how sure, and the sensor before and
/// after (the bias in the record's convention, degrees; the position in the field's
/// frame, m).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BumpRecord {
    /// The last report before the change and the first after (s, the sensor's clock).
    pub between_s: [f64; 2],
    /// The 95% bracket of the change's time (s).
    pub bracket_s: [f64; 2],
    /// The test's statistic, the threshold it passed and the false-alarm rate (per
    /// sensor, at most) that threshold stands for.
    pub z: f64,
    pub threshold: f64,
    pub false_alarm: f64,
    pub bias_before_deg: f64,
    pub sd_bias_before_deg: Option<f64>,
    pub x_before: f64,
    pub y_before: f64,
    /// `None` where the reports after the change were too few to solve the sensor
    /// again: the record is then the constant-bias fit's.
    pub bias_after_deg: Option<f64>,
    pub sd_bias_after_deg: Option<f64>,
    /// How far it moved with the change (m).
    pub moved_m: Option<f64>,
    pub reports_before: usize,
    pub reports_after: usize,
}

/// A sensor's covariance as a matrix: the unknowns it covers, in order (`x`, `y`, `bias`,
/// and `clock` where estimated), their units (m, m, degrees as `bias_deg`, s) and the
/// symmetric matrix, row by row. The bias row and column are zero where the bias was
/// given.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Covariance {
    pub parameters: Vec<String>,
    pub units: Vec<String>,
    pub matrix: Vec<Vec<f64>>,
}

impl SensorResult {
    /// The record with its warnings and reasons rendered in a front end's words for the
    /// hints: what it writes, prints or serves.
    pub fn rendered(&self, hints: HintText) -> SensorResult {
        let mut r = self.clone();
        r.render_notes(hints);
        r
    }

    /// [`SensorResult::rendered`] in place, for a record that is not kept typed.
    pub fn render_notes(&mut self, hints: HintText) {
        for w in &mut self.warnings {
            *w = w.rendered(hints);
        }
        for w in &mut self.status_reasons {
            *w = w.rendered(hints);
        }
    }
}

/// The notes of a CSV cell: each rendered, joined by ` | `.
fn notes_cell<T: Advice>(notes: &[Note<T>]) -> String {
    notes
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(" | ")
}

/// What the whole answer was computed in, written beside the sensors in JSON (and in the
/// GIS files); each part is left out when absent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ResultsMeta {
    /// The UTC time of second 0 (RFC 3339).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_epoch: Option<String>,
    /// How the epoch was chosen.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_epoch_source: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<OriginMeta>,
    /// What was skipped or assumed in reading the inputs.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub input_warnings: Vec<String>,
    /// The run: senloc's version, the method and every option that changes the answer.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run: Option<RunMeta>,
    /// Bad rows of the reports skipped that no sensor could be named for.
    #[serde(skip_serializing_if = "is_zero")]
    pub unattributed_bad_rows: usize,
    /// The field's wind, where it was asked to be estimated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindMeta>,
    /// The calibration from traffic that refined the field, where one did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationMeta>,
}

/// A calibration from traffic: the vehicles it solved with, those left out and why, the
/// solve, and how well the anchors fix each motion of the whole field.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibrationMeta {
    pub vehicles: usize,
    pub vehicles_left_out: Vec<LeftOut>,
    pub reports: usize,
    pub iterations: usize,
    pub converged: bool,
    /// Each motion of the whole field (`translation_x`, `translation_y`, `rotation`,
    /// `scale`) and its sd (m of RMS motion of the sensors).
    pub motions: Vec<MotionSd>,
    /// The change test's false-alarm rate per sensor (at most; 0: not tested).
    pub bump_false_alarm: f64,
    /// The sensors whose bias changed.
    pub bumped: usize,
    /// The highest order of the biases' harmonics asked (0: a constant bias).
    pub harmonics: usize,
}

/// A vehicle left out of a calibration, and why.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LeftOut {
    pub vehicle: String,
    pub reason: String,
}

/// A motion of the whole field and its sd.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MotionSd {
    pub motion: String,
    pub sd_m: f64,
}

/// The wind the field was solved in (m/s, east and north of the frame), estimated from
/// every sensor's bearings or, where they do not fix it, the one given (`note` says why).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WindMeta {
    pub east_m_s: f64,
    pub north_m_s: f64,
    pub sd_east_m_s: Option<f64>,
    pub sd_north_m_s: Option<f64>,
    /// The covariance of (east, north) ((m/s)^2).
    pub cov: [[f64; 2]; 2],
    /// Whether the data fixed it (else it is the one given).
    pub estimated: bool,
    /// The sensors whose bearings it rests on.
    pub sensors: usize,
    /// Gauss-Newton steps taken.
    pub steps: usize,
    pub note: Option<String>,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// What a run assumed: enough to compute the same answer again, and for `plot` and
/// `crlb` to work in the same frame and with the same sound.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunMeta {
    pub senloc_version: String,
    /// `ml` or `classic`.
    pub method: String,
    /// The speed of sound (m/s); `null` for no propagation delay.
    pub sound_speed_m_s: Option<f64>,
    /// The air temperature (C) the speed of sound came from, when it was given so.
    pub temperature_c: Option<f64>,
    /// `estimate`, or the given bias (degrees, against true north on the earth).
    pub bias: String,
    /// A bias prior (degrees): mean and standard deviation.
    pub bias_prior_deg: Option<[f64; 2]>,
    pub trust_bias: bool,
    /// ml's loss: `l2`, `huber`, `andrews`, `cauchy`.
    pub loss: Option<String>,
    /// Bearing bins per circle (ml).
    pub bins: Option<u32>,
    /// The bearing noise given (degrees), known instead of estimated (ml).
    pub sigma_deg: Option<f64>,
    /// The K1 of eq. 35 given (degrees): each report's noise K1 / SNR (ml).
    pub k1_deg: Option<f64>,
    /// The wind given (east, north; m/s), or the start of its estimate (ml).
    pub wind_m_s: Option<[f64; 2]>,
    pub estimate_wind: bool,
    /// Whether a clock offset was estimated per sensor (ml).
    pub estimate_clock: bool,
    /// The sensors' height above the ground plane (m).
    pub sensor_height_m: Option<f64>,
    /// The track's GPS error given (m per axis; ml), where it was.
    pub track_sigma_m: Option<f64>,
    /// The UERE (m) each track's GPS error was taken from with its HDOP, where it was.
    pub track_sigma_uere_m: Option<f64>,
    /// ml's noise model: `constant`, `range`.
    pub noise_model: Option<String>,
    /// classic's NPASS and increment factor M.
    pub passes: Option<usize>,
    pub increment: Option<usize>,
    /// Seconds added to every report time.
    pub time_offset_s: f64,
    /// The largest track gap allowed (s), when one was given.
    pub max_gap_s: Option<f64>,
    pub skip_bad_rows: bool,
}

/// The local frame's origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OriginMeta {
    pub lat: f64,
    pub lon: f64,
    /// The sensors' ground altitude: target z is its altitude minus this.
    pub ground_alt_m: f64,
    /// How the origin was chosen ("--origin", "the centroid of the track samples").
    pub source: String,
}

/// The 95% error ellipse of a position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipse95 {
    pub semi_major_m: f64,
    pub semi_minor_m: f64,
    /// Compass direction of the major axis, degrees in [0, 180).
    pub orientation_deg: f64,
}

impl From<senloc_core::uncertainty::Ellipse> for Ellipse95 {
    /// The record of an ellipse: its semi-axes, its orientation in degrees.
    fn from(e: senloc_core::uncertainty::Ellipse) -> Self {
        Ellipse95 {
            semi_major_m: e.semi_major,
            semi_minor_m: e.semi_minor,
            orientation_deg: e.orientation.to_degrees(),
        }
    }
}

/// A sensor that could not be located, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SensorFailure {
    pub id: String,
    pub error: String,
    /// Always `failed`.
    pub status: Status,
    /// Reports the sensor had that were not skipped.
    pub n_reports: usize,
    /// Reports of this sensor left out, and why.
    pub n_skipped: usize,
    pub skipped: Vec<SkipGroup>,
}

impl Default for SensorFailure {
    fn default() -> Self {
        SensorFailure {
            id: String::new(),
            error: String::new(),
            status: Status::Failed,
            n_reports: 0,
            n_skipped: 0,
            skipped: Vec::new(),
        }
    }
}

impl SensorFailure {
    /// A failure with its error and no report counts.
    pub fn new(id: impl Into<String>, error: impl Into<String>) -> Self {
        SensorFailure {
            id: id.into(),
            error: error.into(),
            ..SensorFailure::default()
        }
    }
}

fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new().has_headers(false).from_writer(w)
}

/// The optional columns of a reports CSV file: each is there for every row or for none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReportColumns {
    pub target: bool,
    pub sigma: bool,
    pub snr: bool,
}

impl ReportColumns {
    /// The header: `sensor[,target],time,bearing,weight[,sigma][,snr]`.
    pub fn header(self) -> Vec<&'static str> {
        let mut header = vec!["sensor"];
        if self.target {
            header.push("target");
        }
        header.extend(["time", "bearing", "weight"]);
        if self.sigma {
            header.push("sigma");
        }
        if self.snr {
            header.push("snr");
        }
        header
    }
}

/// One row of a reports CSV file, as [`ReportsCsvWriter::write`] takes it.
#[derive(Debug, Clone, Copy)]
pub struct ReportCells<'a> {
    /// A text cell ([`cell`]), as the target is.
    pub sensor: &'a str,
    pub target: &'a str,
    /// The time as the file gives it: seconds, or an RFC 3339 UTC time.
    pub time: &'a str,
    pub bearing_deg: f64,
    pub weight: f64,
    pub sigma_deg: Option<f64>,
    pub snr: Option<f64>,
}

impl<'a> ReportCells<'a> {
    /// A report read from a file, with its target and time cells.
    pub fn of(r: &'a ReportRow, target: &'a str, time: &'a str) -> Self {
        ReportCells {
            sensor: &r.sensor,
            target,
            time,
            bearing_deg: r.bearing_deg,
            weight: r.weight,
            sigma_deg: r.sigma_deg,
            snr: r.snr,
        }
    }
}

/// The one writer of the reports CSV format, a row at a time (so a caller with more rows
/// than it holds, such as the station's export, streams them), which the whole-file
/// writers use too.
pub struct ReportsCsvWriter<W: Write> {
    out: csv::Writer<W>,
    columns: ReportColumns,
}

impl<W: Write> ReportsCsvWriter<W> {
    /// Starts the file: writes its header.
    pub fn new(w: W, columns: ReportColumns) -> io::Result<Self> {
        let mut out = csv_writer(w);
        out.write_record(columns.header())?;
        Ok(ReportsCsvWriter { out, columns })
    }

    /// Writes one report; a row without a sigma or SNR the file has a column for leaves it
    /// empty, and its target is left out where the file has no such column.
    pub fn write(&mut self, r: &ReportCells<'_>) -> io::Result<()> {
        let mut rec = vec![cell(r.sensor)];
        if self.columns.target {
            rec.push(cell(r.target));
        }
        rec.extend([
            r.time.to_string(),
            r.bearing_deg.to_string(),
            r.weight.to_string(),
        ]);
        if self.columns.sigma {
            rec.push(opt(r.sigma_deg));
        }
        if self.columns.snr {
            rec.push(opt(r.snr));
        }
        self.out.write_record(&rec)?;
        Ok(())
    }

    /// Flushes what is written.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// The columns of whole-file writers: a target for every row (an absent one is written as
/// "1", the name an unnamed track's target gets), a `sigma` column when any row has one,
/// an `snr` column when any row has one.
pub(crate) fn whole_file_columns(rows: &[ReportRow]) -> ReportColumns {
    ReportColumns {
        target: true,
        sigma: rows.iter().any(|r| r.sigma_deg.is_some()),
        snr: rows.iter().any(|r| r.snr.is_some()),
    }
}

/// Writes reports in the reports CSV format; an absent target is written as "1", the name
/// an unnamed track's target gets.
/// A `sigma` column is written when any row has one, an `snr` column when any row has one
/// (a row without is left empty there).
pub fn write_reports_csv<W: Write>(w: W, rows: &[ReportRow]) -> io::Result<()> {
    let mut out = ReportsCsvWriter::new(w, whole_file_columns(rows))?;
    for r in rows {
        let time = r.time.to_string();
        out.write(&ReportCells::of(
            r,
            r.target.as_deref().unwrap_or("1"),
            &time,
        ))?;
    }
    out.finish()
}

/// One report's fit, for `--residuals`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualRow {
    pub sensor: String,
    pub target: String,
    pub time: f64,
    pub residual_deg: f64,
    pub weight: f64,
    pub outlier: bool,
}

/// Writes the per-report residuals: `sensor,target,time,residual_deg,weight,outlier`.
pub fn write_residuals_csv<W: Write>(w: W, rows: &[ResidualRow]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record([
        "sensor",
        "target",
        "time",
        "residual_deg",
        "weight",
        "outlier",
    ])?;
    for r in rows {
        out.write_record([
            &cell(&r.sensor),
            &cell(&r.target),
            &r.time.to_string(),
            &r.residual_deg.to_string(),
            &r.weight.to_string(),
            &r.outlier.to_string(),
        ])?;
    }
    out.flush()
}

/// The columns of a track CSV file: `target,time,x,y,z[,hdop]`, or with `geodetic`
/// `target,time,lat,lon[,alt][,hdop]`; each optional column is there for every row or for
/// none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrackColumns {
    pub geodetic: bool,
    /// An `alt` column (of a geodetic file).
    pub alt: bool,
    pub hdop: bool,
}

impl TrackColumns {
    /// The header of the file.
    pub fn header(self) -> Vec<&'static str> {
        let mut header = vec!["target", "time"];
        if self.geodetic {
            header.extend(["lat", "lon"]);
            if self.alt {
                header.push("alt");
            }
        } else {
            header.extend(["x", "y", "z"]);
        }
        if self.hdop {
            header.push("hdop");
        }
        header
    }
}

/// The one writer of the track CSV format, a row at a time, which the whole-file writers
/// use too.
pub struct TrackCsvWriter<W: Write> {
    out: csv::Writer<W>,
    columns: TrackColumns,
}

impl<W: Write> TrackCsvWriter<W> {
    /// Starts the file: writes its header.
    pub fn new(w: W, columns: TrackColumns) -> io::Result<Self> {
        let mut out = csv_writer(w);
        out.write_record(columns.header())?;
        Ok(TrackCsvWriter { out, columns })
    }

    /// Writes one point of `target`'s track, its time cell as `time` (seconds, or RFC 3339
    /// UTC); an absent altitude or HDOP the file has a column for is left empty. A
    /// position of the other kind than the file's is an error, not a row of wrong columns.
    pub fn write(
        &mut self,
        target: &str,
        time: &str,
        pos: SamplePos,
        hdop: Option<f64>,
    ) -> io::Result<()> {
        let mut rec = vec![cell(target), time.to_string()];
        match (pos, self.columns.geodetic) {
            (SamplePos::Local { x, y, z }, false) => {
                rec.extend([x.to_string(), y.to_string(), z.to_string()]);
            }
            (SamplePos::Geodetic { lat, lon, alt }, true) => {
                rec.extend([lat.to_string(), lon.to_string()]);
                if self.columns.alt {
                    rec.push(opt(alt));
                }
            }
            _ => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    "a local and a geodetic position in one track file",
                ));
            }
        }
        if self.columns.hdop {
            rec.push(opt(hdop));
        }
        self.out.write_record(&rec)?;
        Ok(())
    }

    /// Flushes what is written.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// Writes named tracks in the track CSV format.
pub fn write_track_csv<W: Write>(w: W, tracks: &[(String, SampledTrack)]) -> io::Result<()> {
    let columns = TrackColumns {
        geodetic: false,
        alt: false,
        hdop: false,
    };
    let mut out = TrackCsvWriter::new(w, columns)?;
    for (id, track) in tracks {
        for s in track.samples() {
            let pos = SamplePos::Local {
                x: s.x,
                y: s.y,
                z: s.z,
            };
            out.write(id, &s.t.to_string(), pos, None)?;
        }
    }
    out.finish()
}

/// Writes the true sensor positions and biases of a simulation.
pub fn write_truth_csv<W: Write>(w: W, rows: &[TruthRow]) -> io::Result<()> {
    let mut out = csv_writer(w);
    out.write_record(["sensor", "x", "y", "bias_deg"])?;
    for r in rows {
        out.write_record([
            &cell(&r.sensor),
            &r.x.to_string(),
            &r.y.to_string(),
            &r.bias_deg.to_string(),
        ])?;
    }
    out.flush()
}

#[derive(Serialize)]
struct Results<'a> {
    sensors: &'a [SensorResult],
    failed: &'a [SensorFailure],
    #[serde(flatten)]
    meta: &'a ResultsMeta,
}

/// A results file as `locate` writes it, read back: every field the writer emits.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct ResultsFile {
    pub sensors: Vec<SensorResult>,
    #[serde(default)]
    pub failed: Vec<SensorFailure>,
    #[serde(flatten)]
    pub meta: ResultsMeta,
}

/// The largest coordinate or length (m) a results file may hold: a map is drawn in metres
/// about the field, and beyond 1e9 m no value is a place.
pub const MAX_RESULT_M: f64 = 1e9;

/// Reads back the results JSON that `locate` writes; errors name the file, the line and
/// column of bad JSON, and the sensor and field of a value beyond sense.
pub fn parse_results_json(
    text: &str,
    path: &std::path::Path,
) -> Result<ResultsFile, crate::InputError> {
    let shape = "expected {\"sensors\": [...], \"failed\": [...]} as `senloc locate` writes \
                 it in JSON";
    let de = &mut serde_json::Deserializer::from_str(text);
    let r: ResultsFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let at = e.path().to_string();
        let inner = e.into_inner();
        let message = crate::error::json_words(&inner);
        let err = if inner.is_syntax() || inner.is_eof() {
            crate::InputError::new(
                path,
                format!("not JSON ({message}, column {}); {shape}", inner.column()),
            )
        } else if at == "." {
            crate::InputError::new(path, format!("{message}; {shape}"))
        } else {
            crate::InputError::new(path, message).with_field(at)
        };
        err.with_line(inner.line())
    })?;
    for s in &r.sensors {
        let bad = |field: &str, why: String| {
            crate::InputError::new(path, format!("sensor '{}': {why}", s.id)).with_field(field)
        };
        for (field, v) in [("x", s.x), ("y", s.y)] {
            if v.is_nan() || v.abs() >= MAX_RESULT_M {
                return Err(bad(
                    field,
                    format!(
                        "{} is too large for a position in metres",
                        senloc_core::fmt::number(v)
                    ),
                ));
            }
        }
        if let Some(e) = s.ellipse95 {
            let (a, b) = (e.semi_major_m, e.semi_minor_m);
            if !(a >= 0.0 && b >= 0.0 && a < MAX_RESULT_M && b < MAX_RESULT_M) {
                return Err(bad(
                    "ellipse95",
                    format!(
                        "semi-axes {} and {} m: expected lengths of 0 to 1e9 m",
                        senloc_core::fmt::number(a),
                        senloc_core::fmt::number(b)
                    ),
                ));
            }
        }
        if let Some(c) = &s.covariance {
            c.check().map_err(|why| bad("covariance", why))?;
        }
    }
    Ok(r)
}

impl Covariance {
    /// The unknowns a covariance may name, in the order they come.
    pub const PARAMETERS: [&'static str; 4] = ["x", "y", "bias", "clock"];

    /// Whether a covariance read from a file is one: parameters named and ordered as the
    /// writer does (`x`, `y`, `bias`[, `clock`]), a unit each, a square matrix of their
    /// size, finite, symmetric, and no negative variance.
    pub fn check(&self) -> Result<(), String> {
        let k = self.parameters.len();
        if !(3..=4).contains(&k)
            || self
                .parameters
                .iter()
                .zip(Self::PARAMETERS)
                .any(|(a, b)| a != b)
        {
            return Err(format!(
                "parameters {:?}: expected [\"x\", \"y\", \"bias\"] or with \"clock\" after",
                self.parameters
            ));
        }
        if self.units.len() != k {
            return Err(format!("{} units for {k} parameters", self.units.len()));
        }
        if self.matrix.len() != k || self.matrix.iter().any(|r| r.len() != k) {
            return Err(format!("expected a {k}x{k} matrix, one row per parameter"));
        }
        for i in 0..k {
            if self.matrix[i][i].is_nan() || self.matrix[i][i] < 0.0 {
                return Err(format!(
                    "the variance of {} is {}: expected 0 or more",
                    self.parameters[i],
                    senloc_core::fmt::number(self.matrix[i][i])
                ));
            }
            for j in 0..k {
                let (a, b) = (self.matrix[i][j], self.matrix[j][i]);
                if !a.is_finite() || a.abs() >= MAX_RESULT_M * MAX_RESULT_M {
                    return Err(format!(
                        "entry ({i}, {j}) is {}: expected a finite covariance",
                        senloc_core::fmt::number(a)
                    ));
                }
                if (a - b).abs() > 1e-9 * (a.abs() + b.abs()) {
                    return Err(format!("not symmetric at ({i}, {j}): {a} and {b}"));
                }
            }
        }
        Ok(())
    }
}

/// Writes `{"sensors": [...], "failed": [...]}`, pretty-printed, with a final newline.
pub fn write_results_json<W: Write>(
    w: W,
    ok: &[SensorResult],
    failed: &[SensorFailure],
) -> io::Result<()> {
    write_results_json_meta(w, ok, failed, &ResultsMeta::default())
}

/// [`write_results_json`] with the time base, origin and input warnings after `failed`.
///
/// The bytes are serde_json's pretty document of the whole; the records are made in
/// parallel, a block of them per task, and put in place: a field of 10^5 sensors is 90
/// MB of text, a third of a second on one core.
pub fn write_results_json_meta<W: Write>(
    mut w: W,
    ok: &[SensorResult],
    failed: &[SensorFailure],
    meta: &ResultsMeta,
) -> io::Result<()> {
    // The frame: the document with both lists empty, whose first lines hold them.
    let mut frame = Vec::new();
    serde_json::to_writer_pretty(
        &mut frame,
        &Results {
            sensors: &[],
            failed: &[],
            meta,
        },
    )?;
    const HEAD: &[u8] = b"{\n  \"sensors\": [],\n  \"failed\": []";
    let Some(rest) = frame.strip_prefix(HEAD) else {
        return Err(io::Error::other(
            "the results document does not start with its lists",
        ));
    };
    w.write_all(b"{\n  \"sensors\": ")?;
    write_pretty_list(&mut w, ok)?;
    w.write_all(b",\n  \"failed\": ")?;
    write_pretty_list(&mut w, failed)?;
    w.write_all(rest)?;
    writeln!(w)?;
    w.flush()
}

/// A list as serde_json pretty-prints it as a field of a top-level object (its items four
/// spaces in), the items made in parallel blocks. JSON text holds no raw line end (a
/// string's is escaped), so indenting is putting spaces after each one.
fn write_pretty_list<W: Write, T: Serialize + Sync>(w: &mut W, items: &[T]) -> io::Result<()> {
    use rayon::prelude::*;
    if items.is_empty() {
        return w.write_all(b"[]");
    }
    const BLOCK: usize = 64;
    // Blocks made a wave at a time, each wave written while the next is made: what is
    // held is two waves (a few MB), never the whole list's text, and the writing (one
    // thread's copy into the file) no longer waits for the making or holds it up. A
    // wave's buffers, once written, take the wave after next: fresh memory is the dearest
    // part of a buffer (a page fault each 4 KiB), and a field's text is tens of MB.
    const WAVE: usize = 16 * BLOCK;
    let make = |wave: &[T], mut spare: Vec<Vec<u8>>| -> Vec<io::Result<Vec<u8>>> {
        spare.resize_with(wave.len().div_ceil(BLOCK), Vec::new);
        wave.par_chunks(BLOCK)
            .zip(spare.into_par_iter())
            .map(|(block, mut out)| {
                out.clear();
                out.reserve(block.len() * 1024);
                let mut one = Vec::with_capacity(1024);
                for item in block {
                    one.clear();
                    serde_json::to_writer_pretty(&mut one, item)?;
                    out.extend_from_slice(b",\n    ");
                    for line in one.split_inclusive(|&b| b == b'\n') {
                        out.extend_from_slice(line);
                        if line.ends_with(b"\n") {
                            out.extend_from_slice(b"    ");
                        }
                    }
                }
                Ok(out)
            })
            .collect()
    };
    w.write_all(b"[")?;
    let mut first = true;
    let mut waves = items.chunks(WAVE);
    let mut made = waves.next().map(|wave| make(wave, Vec::new()));
    let mut written_buffers: Vec<Vec<u8>> = Vec::new();
    while let Some(blocks) = made.take() {
        let mut next = None;
        let spare = std::mem::take(&mut written_buffers);
        let written = rayon::in_place_scope(|s| {
            if let Some(wave) = waves.next() {
                let next = &mut next;
                s.spawn(move |_| *next = Some(make(wave, spare)));
            }
            for block in blocks {
                let block = block?;
                // Each item is led by ",\n    "; the first of the list by "\n    ".
                w.write_all(if first { &block[1..] } else { &block })?;
                first = false;
                written_buffers.push(block);
            }
            Ok::<(), io::Error>(())
        });
        written?;
        made = next;
    }
    w.write_all(b"\n  ]")
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// The first characters that make a spreadsheet run a cell as a formula (OWASP's list), and
/// `#`, which senloc's readers take as a comment where a line starts: an id `#A` in the
/// first column would otherwise vanish from the file that holds it.
const FORMULA_STARTS: [char; 7] = ['=', '+', '-', '@', '\t', '\r', '#'];

/// Whether `text`, past any leading `'`, starts as a formula: the cells [`cell`] quotes and
/// [`uncell`] unquotes, the one test of both so that each undoes the other.
fn quoted_as_formula(text: &str) -> bool {
    text.trim_start_matches('\'').starts_with(FORMULA_STARTS)
}

/// The one rule for every text cell senloc writes to a CSV file: a text a spreadsheet would
/// run as a formula (`=`, `+`, `-`, `@`, a tab or a carriage return first, past any leading
/// `'`), or one a reader would take for a comment (`#`), gets a leading `'`, as OWASP
/// advises. Numbers are never text cells, so a negative number is untouched. Every CSV reader undoes it ([`uncell`]), so what is written reads
/// back as it was: `-5` is written `'-5` and read `-5`, `'=x` is written `''=x`.
pub fn cell(text: &str) -> String {
    if quoted_as_formula(text) {
        format!("'{text}")
    } else {
        text.to_string()
    }
}

/// A text field of a CSV line written by hand, not through the csv crate: [`cell`]'s quote
/// against formulas, then RFC 4180's double quotes where the text holds a comma, a quote or
/// a line end.
pub fn csv_text(text: &str) -> String {
    let c = cell(text);
    if c.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", c.replace('"', "\"\""))
    } else {
        c
    }
}

/// The text a cell written by [`cell`] held: one leading `'` dropped where what follows it
/// starts as a formula. A file written by hand reads as before (`-5` is `-5`, `'x` is
/// `'x`); only a `'` before a formula character, the spreadsheets' own escape, is taken as
/// one.
pub fn uncell(text: &str) -> &str {
    match text.strip_prefix('\'') {
        Some(rest) if quoted_as_formula(rest) => rest,
        _ => text,
    }
}

fn skipped_cell(groups: &[SkipGroup]) -> String {
    groups
        .iter()
        .map(|g| format!("{}: {}", g.message, g.count))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// Writes one row per sensor, located, unreliable or failed (`status`); `increments` are
/// joined by ';', warnings by ' | ', the ellipse is flattened into `ellipse95_*` columns,
/// absent values are empty. Columns `lat`, `lon`, `origin_lat`, `origin_lon`,
/// `ground_alt_m`, `convergence_deg` follow when any sensor is on the earth, and
/// `time_epoch` when any has one; then `status`, `status_reasons`, `n_skipped`, `skipped`
/// (each reason with its count), `termination`, `clock_offset_s` and `sd_clock_s` when any
/// sensor's clock was estimated, and `error`. Text that a spreadsheet would
/// run as a formula starts with `'`.
pub fn write_results_csv<W: Write>(
    w: W,
    ok: &[SensorResult],
    failed: &[SensorFailure],
) -> io::Result<()> {
    let mut out = csv_writer(w);
    let geo = ok.iter().any(|r| r.lat.is_some());
    let epoch = ok.iter().any(|r| r.time_epoch.is_some());
    let clock = ok.iter().any(|r| r.clock_offset_s.is_some());
    let mut header = vec![
        "id",
        "x",
        "y",
        "bias_deg",
        "n_reports",
        "method",
        "bias_estimated",
        "bias_spread_deg",
        "n_triplets",
        "increments",
        "passes",
        "sd_x",
        "sd_y",
        "cov_xy",
        "sd_bias_deg",
        "ellipse95_semi_major_m",
        "ellipse95_semi_minor_m",
        "ellipse95_orientation_deg",
        "sigma_deg",
        "rms_residual_deg",
        "iterations",
        "converged",
        "warnings",
    ];
    let geo_columns = [
        "lat",
        "lon",
        "origin_lat",
        "origin_lon",
        "ground_alt_m",
        "convergence_deg",
    ];
    if geo {
        header.extend(geo_columns);
    }
    if epoch {
        header.push("time_epoch");
    }
    header.extend([
        "status",
        "status_reasons",
        "n_skipped",
        "skipped",
        "termination",
    ]);
    if clock {
        header.extend(["clock_offset_s", "sd_clock_s"]);
    }
    header.push("error");
    out.write_record(&header)?;
    for r in ok {
        let increments = r
            .increments
            .as_ref()
            .map(|v| v.iter().map(usize::to_string).collect::<Vec<_>>().join(";"));
        let mut rec = vec![
            cell(&r.id),
            r.x.to_string(),
            r.y.to_string(),
            r.bias_deg.to_string(),
            r.n_reports.to_string(),
            r.method.clone(),
            r.bias_estimated.to_string(),
            opt(r.bias_spread_deg),
            opt(r.n_triplets),
            increments.unwrap_or_default(),
            opt(r.passes),
            opt(r.sd_x),
            opt(r.sd_y),
            opt(r.cov_xy),
            opt(r.sd_bias_deg),
            opt(r.ellipse95.map(|e| e.semi_major_m)),
            opt(r.ellipse95.map(|e| e.semi_minor_m)),
            opt(r.ellipse95.map(|e| e.orientation_deg)),
            opt(r.sigma_deg),
            opt(r.rms_residual_deg),
            opt(r.iterations),
            opt(r.converged),
            cell(&notes_cell(&r.warnings)),
        ];
        if geo {
            rec.extend([
                opt(r.lat),
                opt(r.lon),
                opt(r.origin_lat),
                opt(r.origin_lon),
                opt(r.ground_alt_m),
                opt(r.convergence_deg),
            ]);
        }
        if epoch {
            rec.push(r.time_epoch.clone().unwrap_or_default());
        }
        rec.extend([
            r.status.as_str().to_string(),
            cell(&notes_cell(&r.status_reasons)),
            r.n_skipped.to_string(),
            cell(&skipped_cell(&r.skipped)),
            r.termination.clone().unwrap_or_default(),
        ]);
        if clock {
            rec.extend([opt(r.clock_offset_s), opt(r.sd_clock_s)]);
        }
        rec.push(String::new());
        out.write_record(&rec)?;
    }
    for f in failed {
        let mut rec = vec![cell(&f.id)];
        rec.extend(std::iter::repeat_n(String::new(), 3));
        rec.push(f.n_reports.to_string());
        rec.extend(std::iter::repeat_n(String::new(), 18));
        if geo {
            rec.extend(std::iter::repeat_n(String::new(), geo_columns.len()));
        }
        if epoch {
            rec.push(String::new());
        }
        rec.extend([
            Status::Failed.as_str().to_string(),
            String::new(),
            f.n_skipped.to_string(),
            cell(&skipped_cell(&f.skipped)),
            String::new(),
        ]);
        if clock {
            rec.extend([String::new(), String::new()]);
        }
        rec.push(cell(&f.error));
        out.write_record(&rec)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn result(id: &str, full: bool) -> SensorResult {
        SensorResult {
            id: id.into(),
            x: 2500.125,
            y: -0.1,
            bias_deg: 1.5,
            n_reports: 48,
            method: "classic".into(),
            bias_estimated: full,
            bias_spread_deg: full.then_some(0.25),
            n_triplets: full.then_some(12),
            increments: full.then(|| vec![13, 14]),
            passes: full.then_some(2),
            ellipse95: full.then_some(Ellipse95 {
                semi_major_m: 3.0,
                semi_minor_m: 1.0,
                orientation_deg: 45.0,
            }),
            warnings: if full {
                vec!["a".into(), "b".into()]
            } else {
                vec![]
            },
            ..SensorResult::default()
        }
    }

    #[test]
    fn results_csv_has_every_sensor_with_its_status() {
        let mut buf = Vec::new();
        let mut unreliable = result("s,2", false);
        unreliable.status = Status::Unreliable;
        unreliable.status_reasons = vec!["why".into()];
        unreliable.n_skipped = 3;
        unreliable.skipped = vec![SkipGroup {
            reason: "weight_zero".into(),
            message: "weight 0".into(),
            count: 3,
            lines: vec![4, 5, 6],
        }];
        let failed = SensorFailure {
            n_reports: 2,
            ..SensorFailure::new("=cmd", "too few reports")
        };
        write_results_csv(&mut buf, &[result("s1", true), unreliable], &[failed]).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "id,x,y,bias_deg,n_reports,method,bias_estimated,bias_spread_deg,n_triplets,\
             increments,passes,sd_x,sd_y,cov_xy,sd_bias_deg,ellipse95_semi_major_m,\
             ellipse95_semi_minor_m,ellipse95_orientation_deg,sigma_deg,rms_residual_deg,\
             iterations,converged,warnings,status,status_reasons,n_skipped,skipped,\
             termination,error\n\
             s1,2500.125,-0.1,1.5,48,classic,true,0.25,12,13;14,2,,,,,3,1,45,,,,,a | b,\
             located,,0,,,\n\
             \"s,2\",2500.125,-0.1,1.5,48,classic,false,,,,,,,,,,,,,,,,,unreliable,why,3,\
             weight 0: 3,,\n\
             '=cmd,,,,2,,,,,,,,,,,,,,,,,,,failed,,0,,,too few reports\n"
        );
    }

    /// Ids a spreadsheet would run, or that look like its escape, and plain ones.
    const HOSTILE_IDS: [&str; 14] = [
        "=SUM(A1)", "+1", "-5", "@x", "\tTAB", "\rCR", "'=x", "''+y", "'plain", "DR100", "-", "'",
        "#A", "'#",
    ];

    #[test]
    fn every_csv_writer_quotes_formulas_and_its_reader_reads_them_back() {
        for id in HOSTILE_IDS {
            let quoted = cell(id);
            // Quoted exactly where a spreadsheet would run it (or a reader skip it as a
            // comment), by the one rule.
            let runs = id
                .trim_start_matches('\'')
                .starts_with(['=', '+', '-', '@', '\t', '\r', '#']);
            assert_eq!(
                quoted.starts_with('\'') && quoted[1..] == *id,
                runs,
                "{id:?}"
            );
            assert_eq!(uncell(&quoted), id, "{id:?}");
            assert!(
                !quoted.starts_with(['=', '+', '-', '@', '\t', '\r']),
                "{id:?}"
            );
        }
        // Reports, truth and tracks: written, read back with the same ids (a tab or CR in
        // front is trimmed by the readers, as in any file, so those two are left out).
        let ids: Vec<&str> = HOSTILE_IDS
            .iter()
            .copied()
            .filter(|i| !i.starts_with(['\t', '\r']) && *i != "'")
            .collect();
        let rows: Vec<ReportRow> = ids
            .iter()
            .enumerate()
            .flat_map(|(k, id)| {
                (0..3).map(move |j| ReportRow {
                    sensor: id.to_string(),
                    target: Some(format!("-T{k}")),
                    time: -(j as f64) - 0.5,
                    bearing_deg: -10.0 * j as f64,
                    weight: 1.0,
                    sigma_deg: None,
                    snr: None,
                    line: 0,
                })
            })
            .collect();
        let mut buf = Vec::new();
        write_reports_csv(&mut buf, &rows).unwrap();
        let text = String::from_utf8(buf).unwrap();
        // Numbers are never quoted.
        assert!(
            text.contains(",-0.5,-0,") || text.contains(",-0.5,0,"),
            "{text}"
        );
        assert!(text.contains(",-1.5,-10,"), "{text}");
        let back = crate::reports::parse_reports(&text, Path::new("r.csv")).unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!((&a.sensor, &a.target), (&b.sensor, &b.target));
            assert_eq!((a.time, a.bearing_deg), (b.time, b.bearing_deg));
        }
        let truth: Vec<TruthRow> = ids
            .iter()
            .map(|id| TruthRow {
                sensor: id.to_string(),
                x: -1.0,
                y: 2.0,
                bias_deg: -3.0,
            })
            .collect();
        let mut buf = Vec::new();
        write_truth_csv(&mut buf, &truth).unwrap();
        let back =
            crate::truth::parse_truth(&String::from_utf8(buf).unwrap(), Path::new("t")).unwrap();
        assert_eq!(back, truth);
        let res = vec![ResidualRow {
            sensor: "=cmd".into(),
            target: "-T".into(),
            time: -1.0,
            residual_deg: -0.5,
            weight: 1.0,
            outlier: false,
        }];
        let mut buf = Vec::new();
        write_residuals_csv(&mut buf, &res).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap().lines().nth(1),
            Some("'=cmd,'-T,-1,-0.5,1,false")
        );
        // By hand, the same rule and the csv crate's quoting.
        assert_eq!(csv_text("=a,b"), "\"'=a,b\"");
        assert_eq!(csv_text("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_text("DR1"), "DR1");
    }

    #[test]
    fn formula_cells_are_escaped_and_numbers_are_not() {
        assert_eq!(cell("=SUM(A1)"), "'=SUM(A1)");
        assert_eq!(cell("+1"), "'+1");
        assert_eq!(cell("-x"), "'-x");
        assert_eq!(cell("@x"), "'@x");
        assert_eq!(cell("DR100"), "DR100");
        let mut buf = Vec::new();
        let mut r = result("ok", false);
        r.x = -3.5;
        write_results_csv(&mut buf, &[r], &[]).unwrap();
        assert!(String::from_utf8(buf).unwrap().contains("\nok,-3.5,"));
    }

    #[test]
    fn results_json_round_trips_every_field() {
        let full = SensorResult {
            id: "DR1".into(),
            x: 1.25,
            y: -2.5,
            bias_deg: 3.0,
            n_reports: 40,
            method: "ml".into(),
            bias_estimated: true,
            bias_spread_deg: Some(0.5),
            n_triplets: Some(9),
            increments: Some(vec![13]),
            passes: Some(5),
            sd_x: Some(1.0),
            sd_y: Some(2.0),
            cov_xy: Some(0.1),
            sd_bias_deg: Some(0.2),
            ellipse95: Some(Ellipse95 {
                semi_major_m: 3.0,
                semi_minor_m: 1.0,
                orientation_deg: 45.0,
            }),
            sigma_deg: Some(0.5),
            rms_residual_deg: Some(0.49),
            iterations: Some(4),
            converged: Some(true),
            warnings: vec!["w".into()],
            lat: Some(45.0),
            lon: Some(7.0),
            origin_lat: Some(45.0),
            origin_lon: Some(7.0),
            ground_alt_m: Some(250.0),
            convergence_deg: Some(0.01),
            time_epoch: Some("2024-05-14T09:30:00Z".into()),
            status: Status::Unreliable,
            status_reasons: vec!["r".into()],
            n_skipped: 2,
            skipped: vec![SkipGroup {
                reason: "bad_row".into(),
                message: "m".into(),
                count: 2,
                lines: vec![7, 9],
            }],
            termination: Some("step_small".into()),
            clock_offset_s: Some(0.25),
            sd_clock_s: Some(0.01),
            covariance: Some(Covariance {
                parameters: ["x", "y", "bias", "clock"].map(String::from).to_vec(),
                units: ["m", "m", "deg", "s"].map(String::from).to_vec(),
                matrix: vec![
                    vec![1.0, 0.1, 0.05, 0.001],
                    vec![0.1, 4.0, -0.1, 0.002],
                    vec![0.05, -0.1, 0.04, 0.0],
                    vec![0.001, 0.002, 0.0, 1e-4],
                ],
            }),
            calibration: Some(Box::new(SensorCalibration {
                moved_m: 3.5,
                bias_change_deg: -0.25,
                sd_before_m: Some(10.0),
                sd_after_m: 4.0,
                traffic_reports: 321,
                outliers: 2,
                bump: Some(BumpRecord {
                    between_s: [5755.0, 6009.0],
                    bracket_s: [5750.0, 6012.0],
                    z: 25.8,
                    threshold: 4.98,
                    false_alarm: 1e-3,
                    bias_before_deg: 2.0,
                    sd_bias_before_deg: Some(0.1),
                    x_before: 10.0,
                    y_before: -20.0,
                    bias_after_deg: Some(5.0),
                    sd_bias_after_deg: Some(0.15),
                    moved_m: Some(0.4),
                    reports_before: 200,
                    reports_after: 121,
                }),
                harmonics: Some(HarmonicsRecord {
                    order: 1,
                    cos_deg: vec![1.5],
                    sin_deg: vec![-0.5],
                    sd_cos_deg: vec![0.1],
                    sd_sin_deg: vec![0.12],
                    bic: vec![330.0, 290.5],
                }),
            })),
        };
        let failed = SensorFailure {
            n_reports: 1,
            n_skipped: 1,
            skipped: full.skipped.clone(),
            ..SensorFailure::new("F", "too few")
        };
        let meta = ResultsMeta {
            time_epoch: Some("2024-05-14T09:30:00Z".into()),
            time_epoch_source: Some("s".into()),
            origin: Some(OriginMeta {
                lat: 45.0,
                lon: 7.0,
                ground_alt_m: 250.0,
                source: "--origin".into(),
            }),
            input_warnings: vec!["i".into()],
            run: Some(RunMeta {
                senloc_version: "0.1.0".into(),
                method: "ml".into(),
                sound_speed_m_s: Some(340.5),
                temperature_c: Some(15.0),
                bias: "estimate".into(),
                bias_prior_deg: Some([1.0, 2.0]),
                trust_bias: false,
                loss: Some("huber".into()),
                bins: Some(512),
                sigma_deg: Some(0.5),
                k1_deg: None,
                wind_m_s: Some([3.0, -1.0]),
                estimate_wind: true,
                estimate_clock: true,
                sensor_height_m: Some(2.0),
                track_sigma_m: Some(3.0),
                track_sigma_uere_m: None,
                noise_model: Some("range".into()),
                passes: None,
                increment: None,
                time_offset_s: 0.5,
                max_gap_s: Some(10.0),
                skip_bad_rows: true,
            }),
            unattributed_bad_rows: 4,
            wind: Some(WindMeta {
                east_m_s: 3.5,
                north_m_s: -1.25,
                sd_east_m_s: Some(0.5),
                sd_north_m_s: Some(0.75),
                cov: [[0.25, 0.01], [0.01, 0.5625]],
                estimated: true,
                sensors: 12,
                steps: 4,
                note: None,
            }),
            calibration: Some(CalibrationMeta {
                vehicles: 3,
                vehicles_left_out: vec![LeftOut {
                    vehicle: "T4".into(),
                    reason: "too few reports".into(),
                }],
                reports: 900,
                iterations: 6,
                converged: true,
                motions: vec![MotionSd {
                    motion: "scale".into(),
                    sd_m: 1.5,
                }],
                bump_false_alarm: 1e-3,
                bumped: 0,
                harmonics: 2,
            }),
        };
        let mut buf = Vec::new();
        write_results_json_meta(
            &mut buf,
            std::slice::from_ref(&full),
            std::slice::from_ref(&failed),
            &meta,
        )
        .unwrap();
        let back = parse_results_json(
            std::str::from_utf8(&buf).unwrap(),
            std::path::Path::new("r"),
        )
        .unwrap();
        assert_eq!(back.sensors, vec![full]);
        assert_eq!(back.failed, vec![failed]);
        assert_eq!(back.meta, meta);
    }

    /// The document made in parallel blocks is serde_json's pretty text of the whole, byte
    /// for byte: empty lists, one record, and many crossing the blocks, with ids that hold
    /// line ends, quotes and letters beyond ASCII, in more than one wave of blocks.
    #[test]
    fn results_json_in_blocks_is_serde_jsons_pretty_document() {
        let meta = ResultsMeta {
            time_epoch: Some("2024-05-14T09:30:00Z".into()),
            input_warnings: vec!["a\nb".into()],
            unattributed_bad_rows: 2,
            ..ResultsMeta::default()
        };
        let many: Vec<SensorResult> = (0..4200)
            .map(|i| result(&format!("s{i}\n\"é"), i % 3 == 0))
            .collect();
        let failed: Vec<SensorFailure> = (0..300)
            .map(|i| SensorFailure::new(format!("f{i}"), "too few\nreports"))
            .collect();
        for (ok, bad, meta) in [
            (&many[..0], &failed[..0], &ResultsMeta::default()),
            (&many[..1], &failed[..0], &meta),
            (&many[..0], &failed[..1], &meta),
            (&many[..], &failed[..], &meta),
            (&many[..257], &failed[..256], &ResultsMeta::default()),
        ] {
            let mut whole = serde_json::to_vec_pretty(&Results {
                sensors: ok,
                failed: bad,
                meta,
            })
            .unwrap();
            whole.push(b'\n');
            let mut buf = Vec::new();
            write_results_json_meta(&mut buf, ok, bad, meta).unwrap();
            assert!(buf == whole, "{} and {} records", ok.len(), bad.len());
        }
    }

    /// Each warning and reason the pipeline gives, with the text a user reads for it (the
    /// messages as the locators word them, written out here by hand) and whether it has
    /// a hint.
    /// A note, the text a user reads for it, whether it has a hint.
    type Worded<T> = Vec<(T, &'static str, bool)>;

    fn every_note() -> (Worded<Warning>, Worded<Unreliable>) {
        let warnings = vec![
            (
                Warning::SmallBearingSpan {
                    span_deg: 12.34,
                    inflation: 3.21,
                },
                "the bearings span only 12.3 degrees, too little to separate the bias from the \
                 position: the unknown bias inflates the position uncertainty 3.2x; a second \
                 leg on the other side of the sensor fixes it, or a compass reading of the bias",
                true,
            ),
            (
                Warning::TrackNearSensor {
                    distance_m: 4.26,
                    typical_range_m: 812.4,
                },
                "the track passes within 4.3 m of the sensor (typical range 812 m): bearings \
                 swing through 180 degrees there and the position along the track is poorly \
                 fixed; a pass offset to one side fixes it",
                false,
            ),
            (
                Warning::Mirrored {
                    rms_deg: 12.5,
                    mirrored_rms_deg: 0.51,
                },
                "the negated bearings fit far better (rms 0.51 vs 12.50 degrees): the sensor \
                 reports counter-clockwise (mirrored); negate its bearings",
                false,
            ),
            (
                Warning::NotConverged { iterations: 200 },
                "the fit did not converge in 200 iterations; the answer is the last iterate \
                 and may be poor",
                false,
            ),
            (
                Warning::Outliers {
                    n: 3,
                    of: 40,
                    moved_sd: 1.26,
                },
                "3 of 40 reports were down-weighted as outliers, which moved the answer 1.3 \
                 standard deviations from least squares'",
                true,
            ),
            (
                Warning::ExtrapolatedTrack { n: 2 },
                "2 report(s) were emitted just beyond the track's ends; the track was \
                 extrapolated along its end segments there: give the track the fixes before \
                 and after the pass",
                false,
            ),
            (
                Warning::GivenBiasRejected {
                    given_deg: 5.0,
                    estimated_deg: 1.234,
                    sd_deg: 0.25,
                    z: -15.06,
                },
                "the bearings put the bias at 1.23 ± 0.25 degrees, 15.1 standard deviations \
                 from the 5.00 given: the given bias is wrong (or the data are), so the bias \
                 was estimated; check the sensor's orientation, or keep the given bias \
                 whatever the bearings say",
                true,
            ),
            (
                Warning::WildBearings {
                    n: 2,
                    of: 50,
                    worst_sd: 9.4,
                },
                "2 of 50 bearings lie more than 4 standard deviations from the fit (the worst \
                 9): wild bearings pull a least-squares answer; a robust loss resists them",
                true,
            ),
            (
                Warning::BiasSpread { spread_deg: 12.26 },
                "the triplet biases spread 12.3 degrees (eq. 9): the bearings do not agree on \
                 one bias, so the 1975 answer is poorly fixed; the modern method tells how \
                 poorly",
                false,
            ),
            (
                Warning::ClockConfounded {
                    inflation: 2.04,
                    sd_s: 0.1234,
                },
                "the clock offset is barely told from the position (known only to ± 0.123 s): \
                 not knowing it inflates the position uncertainty 2.0x; a second leg in \
                 another direction or at another speed separates them, or the offset measured \
                 and given",
                true,
            ),
            (
                Warning::ClockNotIdentifiable { offset_s: 0.0 },
                "the clock offset cannot be told from the position on these passes (a \
                 straight leg at one speed: a late clock and a sensor further along the track \
                 give the same bearings), so it was not estimated but taken as 0 s; a second \
                 leg in another direction or at another speed separates them",
                true,
            ),
            (
                Warning::WorseThanField {
                    rms_deg: 2.0,
                    median_deg: 0.1,
                },
                "the rms residual, 2 degrees, is 20 times the field's median (0.1 degrees): \
                 this sensor fits far worse than the others; a mirrored or misread sensor, \
                 reports of another target, or its clock off?",
                false,
            ),
        ];
        let reasons = vec![
            (
                Unreliable::NoNoiseDof { n: 3, unknowns: 3 },
                "3 reports fix 3 unknowns exactly: no uncertainty can be estimated; give the \
                 bearing noise, or more reports",
                true,
            ),
            (
                Unreliable::FewNoiseDof { dof: 1 },
                "only 1 degree(s) of freedom are left to estimate the bearing noise (at least \
                 2 are needed for it to mean something): give the bearing noise, or more \
                 reports",
                true,
            ),
            (
                Unreliable::BiasSd { sd_deg: 41.6 },
                "the bias is known only to ± 42 degrees (more than 30): the bearings cannot \
                 tell the bias from the position; a second leg at an angle, a pass on the \
                 other side, or a compass reading of the bias fixes it",
                true,
            ),
            (
                Unreliable::EllipseBeyondTrack {
                    semi_major_m: 1234.567,
                    distance_m: 800.0,
                    bound: true,
                },
                "the 95% ellipse of the Cramér-Rao bound at this answer (1234.57 m) is larger \
                 than the sensor's distance to the track (800 m): the data do not fix the \
                 sensor; more reports, or a pass closer to it, fix it",
                false,
            ),
            (
                Unreliable::NotConverged,
                "the solver did not converge: the answer is where it stopped",
                false,
            ),
            (
                Unreliable::NoiseContradicted {
                    rms_deg: 1.5,
                    sigma_deg: 0.5,
                    chi2: 812.34,
                    dof: 97,
                },
                "the residuals contradict the bearing noise given: they are 1.5 degrees rms \
                 against 0.5 degrees (chi-square 812.3 on 97 degrees of freedom, beyond its \
                 99.9% point), so the ellipse drawn from that noise is too small for the \
                 errors; let the noise be estimated from the residuals, or check the track, \
                 the clock and the sound speed",
                true,
            ),
            (
                Unreliable::BiasSpread { spread_deg: 41.6 },
                "the triplet biases spread 42 degrees (more than 30): the 1975 method's bias, \
                 and so its position, are not fixed; the modern method tells by how much",
                false,
            ),
        ];
        (warnings, reasons)
    }

    /// A front end's words for the hints, as a test names them; none for the trusted bias,
    /// as the station has none.
    fn words(h: senloc_core::warning::Hint) -> Option<String> {
        (h != senloc_core::warning::Hint::TrustBias).then(|| format!("do {h:?}"))
    }

    #[test]
    fn every_note_is_written_as_its_text_with_the_front_ends_hint() {
        let (warnings, reasons) = every_note();
        let expect =
            |text: &str, typed: Option<senloc_core::warning::Hint>| match typed.and_then(words) {
                Some(h) => format!("{text} ({h})"),
                None => text.to_string(),
            };
        // Which notes have a hint in these words: all that the table says have one, less
        // the trusted bias's (no words for it).
        for (w, _, hinted) in &warnings {
            let worded = *hinted && !matches!(w, Warning::GivenBiasRejected { .. });
            assert_eq!(w.hint().and_then(words).is_some(), worded, "{w:?}");
        }
        for (u, _, hinted) in &reasons {
            assert_eq!(u.hint().is_some(), *hinted, "{u:?}");
        }
        let want_w: Vec<String> = warnings
            .iter()
            .map(|(w, t, _)| expect(t, w.hint()))
            .collect();
        let want_r: Vec<String> = reasons
            .iter()
            .map(|(u, t, _)| expect(t, u.hint()))
            .collect();
        let typed = SensorResult {
            status: Status::Unreliable,
            warnings: warnings
                .iter()
                .map(|(w, _, _)| Note::Typed(w.clone()))
                .collect(),
            status_reasons: reasons
                .iter()
                .map(|(u, _, _)| Note::Typed(u.clone()))
                .collect(),
            ..result("S1", false)
        };
        let shown = typed.rendered(words);
        // JSON: the rendered texts, in order, read back as text notes.
        let mut buf = Vec::new();
        write_results_json(&mut buf, std::slice::from_ref(&shown), &[]).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        assert_eq!(v["sensors"][0]["warnings"], serde_json::json!(want_w));
        assert_eq!(v["sensors"][0]["status_reasons"], serde_json::json!(want_r));
        let back = parse_results_json(std::str::from_utf8(&buf).unwrap(), Path::new("r")).unwrap();
        assert_eq!(back.sensors, vec![shown.clone()]);
        assert!(back.sensors[0].warnings.iter().all(|w| w.typed().is_none()));
        // CSV: joined by " | " in one cell each.
        let mut buf = Vec::new();
        write_results_csv(&mut buf, std::slice::from_ref(&shown), &[]).unwrap();
        let mut rd = csv::Reader::from_reader(buf.as_slice());
        let header = rd.headers().unwrap().clone();
        let row = rd.records().next().unwrap().unwrap();
        let col = |name: &str| &row[header.iter().position(|h| h == name).unwrap()];
        assert_eq!(col("warnings"), want_w.join(" | "));
        assert_eq!(col("status_reasons"), want_r.join(" | "));
        // Written typed, as it is, a note has the model's message and no hint.
        let mut buf = Vec::new();
        write_results_json(&mut buf, std::slice::from_ref(&typed), &[]).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        let plain: Vec<&str> = warnings.iter().map(|(_, t, _)| *t).collect();
        assert_eq!(v["sensors"][0]["warnings"], serde_json::json!(plain));
        // Rendering twice is rendering once: a text note is as it was written.
        assert_eq!(shown.rendered(words), shown);
        let mut again = typed.clone();
        again.render_notes(words);
        assert_eq!(again, shown);
    }

    #[test]
    fn results_json_errors_name_file_line_sensor_and_field() {
        let err = |t: &str| parse_results_json(t, std::path::Path::new("res.json")).unwrap_err();
        let e = err("{");
        assert_eq!(e.line, Some(1));
        assert!(e.message.contains("as `senloc locate` writes it"), "{e}");
        assert!(e.message.starts_with("not JSON (EOF while parsing"), "{e}");
        let e = err("{\"sensors\": [{\"x\": 1}]}");
        assert_eq!(e.field.as_deref(), Some("sensors[0]"), "{e}");
        assert!(e.message.contains("missing field `id`"), "{e}");
        let e = err("{\"sensors\": [{\"id\": \"DR1\", \"x\": \"a\", \"y\": 1, \"bias_deg\": 0}]}");
        assert_eq!(
            e.to_string(),
            "res.json:1: field 'sensors[0].x': invalid type: string \"a\", expected f64"
        );
        let e = err("{\"sensors\": [{\"id\": \"DR1\", \"x\": 1e300, \"y\": 1, \"bias_deg\": 0}]}");
        assert_eq!(
            e.to_string(),
            "res.json: field 'x': sensor 'DR1': 1e300 is too large for a position in metres"
        );
        let e = err(
            "{\"sensors\": [{\"id\": \"s\", \"x\": 1, \"y\": 1, \"bias_deg\": 0, \
             \"ellipse95\": {\"semi_major_m\": 1, \"semi_minor_m\": -1, \"orientation_deg\": 0}}]}",
        );
        assert_eq!(e.field.as_deref(), Some("ellipse95"));
    }

    /// A covariance that is not one (wrong names, shape, asymmetric, a negative variance)
    /// is refused with the sensor and the field named.
    #[test]
    fn a_results_covariance_that_is_not_one_is_refused() {
        let err = |cov: &str| {
            let text = format!(
                "{{\"sensors\": [{{\"id\": \"s\", \"x\": 1, \"y\": 1, \"bias_deg\": 0, \
                 \"covariance\": {cov}}}]}}"
            );
            parse_results_json(&text, std::path::Path::new("res.json")).unwrap_err()
        };
        let ok = "{\"parameters\": [\"x\", \"y\", \"bias\"], \"units\": [\"m\", \"m\", \"deg\"], \
                  \"matrix\": [[1, 0.5, 0], [0.5, 2, 0], [0, 0, 0.1]]}";
        let text = format!(
            "{{\"sensors\": [{{\"id\": \"s\", \"x\": 1, \"y\": 1, \"bias_deg\": 0, \"covariance\": {ok}}}]}}"
        );
        let r = parse_results_json(&text, std::path::Path::new("res.json")).unwrap();
        assert_eq!(r.sensors[0].covariance.as_ref().unwrap().matrix[0][1], 0.5);
        for (cov, says) in [
            (ok.replace("\"bias\"]", "\"clock\"]"), "parameters"),
            (ok.replace("[0, 0, 0.1]]", "[0, 0, 0.1], [0, 0, 0]]"), "3x3"),
            (ok.replace("[0.5, 2, 0]", "[0.4, 2, 0]"), "not symmetric"),
            (ok.replace("0.1]]", "-0.1]]"), "variance of bias"),
            (ok.replace("\"deg\"]", "\"deg\", \"s\"]"), "units"),
        ] {
            let e = err(&cov);
            assert_eq!(e.field.as_deref(), Some("covariance"), "{e}");
            assert!(e.to_string().contains(says), "{e} lacks {says}");
            assert!(e.to_string().contains("sensor 's'"), "{e}");
        }
    }

    #[test]
    fn results_json_has_every_field() {
        let mut buf = Vec::new();
        write_results_json(&mut buf, &[result("s1", false)], &[]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.ends_with("}\n"));
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["failed"], serde_json::json!([]));
        let s = &v["sensors"][0];
        assert_eq!(s["bias_spread_deg"], serde_json::Value::Null);
        assert_eq!(s["increments"], serde_json::Value::Null);
        // The covariance is left out where there is none (classic, or an exact fit).
        assert_eq!(s.as_object().map(|o| o.len()), Some(26));
        assert!(s.get("covariance").is_none());
        assert_eq!(s["status"], "located");
        assert_eq!(s["warnings"], serde_json::json!([]));
        assert_eq!(s["ellipse95"], serde_json::Value::Null);
    }

    /// The row writer leaves out the columns the file has not, writes the time cell as
    /// given, quotes ids against formulas and leaves an absent sigma empty.
    #[test]
    fn the_reports_row_writer_writes_only_the_columns_asked() {
        let mut buf = Vec::new();
        let columns = ReportColumns {
            target: false,
            sigma: true,
            snr: false,
        };
        let mut w = ReportsCsvWriter::new(&mut buf, columns).unwrap();
        let row = |sensor, sigma_deg| ReportCells {
            sensor,
            target: "ignored",
            time: "2026-01-02T03:04:05.000000006Z",
            bearing_deg: 12.5,
            weight: 1.0,
            sigma_deg,
            snr: Some(3.0),
        };
        w.write(&row("=A", Some(0.5))).unwrap();
        w.write(&row("B,C", None)).unwrap();
        w.finish().unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "sensor,time,bearing,weight,sigma\n\
             '=A,2026-01-02T03:04:05.000000006Z,12.5,1,0.5\n\
             \"B,C\",2026-01-02T03:04:05.000000006Z,12.5,1,\n"
        );
    }

    /// The track row writer writes the columns asked, leaves an absent altitude or HDOP
    /// empty, and refuses a position of the other kind than the file's.
    #[test]
    fn the_track_row_writer_writes_only_the_columns_asked() {
        let mut buf = Vec::new();
        let columns = TrackColumns {
            geodetic: true,
            alt: true,
            hdop: true,
        };
        let mut w = TrackCsvWriter::new(&mut buf, columns).unwrap();
        let at = |alt| SamplePos::Geodetic {
            lat: 59.5,
            lon: -10.25,
            alt,
        };
        w.write("-T", "0.5", at(Some(12.0)), None).unwrap();
        w.write("-T", "1.5", at(None), Some(0.9)).unwrap();
        let local = SamplePos::Local {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        };
        assert!(w.write("-T", "2.5", local, None).is_err());
        w.finish().unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "target,time,lat,lon,alt,hdop\n'-T,0.5,59.5,-10.25,12,\n'-T,1.5,59.5,-10.25,,0.9\n"
        );
    }

    #[test]
    fn truth_csv() {
        let mut buf = Vec::new();
        let rows = [TruthRow {
            sensor: "s1".into(),
            x: 1.0,
            y: 2.5,
            bias_deg: -3.0,
        }];
        write_truth_csv(&mut buf, &rows).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "sensor,x,y,bias_deg\ns1,1,2.5,-3\n"
        );
    }

    #[test]
    fn geodetic_fields_only_when_present() {
        let mut r = result("s1", false);
        r.lat = Some(45.5);
        r.lon = Some(7.25);
        r.origin_lat = Some(45.0);
        r.origin_lon = Some(7.0);
        r.ground_alt_m = Some(300.0);
        r.convergence_deg = Some(-0.1);
        r.time_epoch = Some("2024-05-14T09:30:00Z".into());
        let mut buf = Vec::new();
        write_results_csv(&mut buf, &[r.clone(), result("s2", false)], &[]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        assert!(lines.next().unwrap().ends_with(
            ",warnings,lat,lon,origin_lat,origin_lon,ground_alt_m,convergence_deg,time_epoch,\
             status,status_reasons,n_skipped,skipped,termination,error"
        ));
        assert!(
            lines
                .next()
                .unwrap()
                .ends_with(",,45.5,7.25,45,7,300,-0.1,2024-05-14T09:30:00Z,located,,0,,,")
        );
        assert!(lines.next().unwrap().ends_with(",,,,,,,,located,,0,,,"));
        let meta = ResultsMeta {
            time_epoch: r.time_epoch.clone(),
            input_warnings: vec!["w".into()],
            ..ResultsMeta::default()
        };
        let mut buf = Vec::new();
        write_results_json_meta(&mut buf, &[r], &[], &meta).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        assert_eq!(v["sensors"][0].as_object().map(|o| o.len()), Some(33));
        assert_eq!(v["sensors"][0]["lat"], 45.5);
        assert_eq!(v["time_epoch"], "2024-05-14T09:30:00Z");
        assert_eq!(v["input_warnings"], serde_json::json!(["w"]));
        assert!(v.get("origin").is_none());
    }
}
