//! The request and response bodies of the HTTP API, with their checks. The OpenAPI
//! document is generated from these types (utoipa), so the document and the code agree.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::db::{Pos, Report, RowError, Time, TrackPoint};

/// The largest request body (bytes) the API reads: 16 MiB. A larger one is refused with
/// 413 before anything is parsed.
pub const MAX_BODY_BYTES: usize = 16 << 20;

/// The most reports one batch may hold (413 beyond).
pub const MAX_BATCH_ROWS: usize = 50_000;

/// The longest sensor or target name (characters): the readers' own
/// ([`senloc_io::reports::MAX_NAME_CHARS`]).
pub use senloc_io::reports::MAX_NAME_CHARS;

/// A time: seconds (a number) in the inputs' own epoch, or UTC (RFC 3339 text).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum TimeIn {
    Seconds(f64),
    Utc(String),
}

/// One report, with the fields of a reports CSV row, checked by the reports CSV reader's
/// rules (`senloc_io::reports::report_problem`): what the station takes, `senloc locate`
/// takes from its export.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReportIn {
    /// The sensor's id.
    pub sensor: String,
    /// The target it heard (optional when the field has one track).
    #[serde(default)]
    pub target: Option<String>,
    /// Reception time: seconds (-1e10 to 1e10), or RFC 3339 UTC text (one kind per
    /// station).
    #[schema(value_type = Object)]
    pub time: TimeIn,
    /// The bearing as the sensor reported it (degrees, -720 to 720).
    pub bearing: f64,
    /// 0 ignores the report, else 1e-9 to 1e9; default 1.
    #[serde(default)]
    pub weight: Option<f64>,
    /// The report's own bearing noise (degrees, 1e-6 to 180).
    #[serde(default)]
    pub sigma: Option<f64>,
    /// The sensor's signal-to-noise ratio for this report (> 0, up to 1e12).
    #[serde(default)]
    pub snr: Option<f64>,
}

/// A batch of reports: stored in one transaction, all or none.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReportBatch {
    pub reports: Vec<ReportIn>,
}

/// What a write stored.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct WriteAck {
    /// Rows the request held.
    pub received: usize,
    /// Rows stored now.
    pub new: usize,
    /// Rows already stored (same sensor, target and time; or target and time for track
    /// points): a resend changes nothing. A report with a stored one's sensor, target and
    /// time but other values, or a point elsewhere at a stored time, is refused (409,
    /// `conflict`).
    pub duplicate: usize,
}

/// One fix of a track: local `x`, `y` (m, within 1e7; `z` above the sensors, within 1e5,
/// default 0) or WGS84 `lat`, `lon` (degrees, `alt` -1000 to 100000 m optional); `hdop`
/// above 0, below 100. Checked by the track readers' rules
/// (`senloc_io::track::sample_problem`).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PointIn {
    #[schema(value_type = Object)]
    pub time: TimeIn,
    #[serde(default)]
    pub x: Option<f64>,
    #[serde(default)]
    pub y: Option<f64>,
    #[serde(default)]
    pub z: Option<f64>,
    #[serde(default)]
    pub lat: Option<f64>,
    #[serde(default)]
    pub lon: Option<f64>,
    #[serde(default)]
    pub alt: Option<f64>,
    #[serde(default)]
    pub hdop: Option<f64>,
}

/// Track points of one target, as JSON.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackIn {
    pub target: String,
    pub points: Vec<PointIn>,
}

/// An error: what is wrong and where.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ErrorBody {
    /// What is wrong, and what to do.
    pub error: String,
    /// A stable code: `bad_json`, `bad_value`, `conflict`, `too_large`, `unauthorized`,
    /// `not_found`, `unsupported_media_type`, `unavailable`, `internal`.
    pub code: String,
    /// The field at fault (a JSON path such as `reports[3].bearing`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// The row of the batch at fault (0-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub row: Option<usize>,
    /// The line of the body (JSON) or of the uploaded file at fault (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
}

fn row_err(row: usize, field: &'static str, message: String) -> RowError {
    RowError {
        row: Some(row),
        field,
        message,
    }
}

/// A name of a sensor or target, by the readers' one name rule
/// ([`senloc_io::reports::name_problem`]): not empty, not too long.
pub fn check_name(row: usize, field: &'static str, s: &str) -> Result<(), RowError> {
    refused(
        row,
        senloc_io::reports::name_problem(field, s).map(|m| (field, m)),
    )
}

/// A value rule of senloc-io's (the field and reason of the first value refused) as the
/// row's error: the station refuses exactly what the CSV readers refuse, in their words.
fn refused(row: usize, problem: Option<(&'static str, String)>) -> Result<(), RowError> {
    match problem {
        Some((field, message)) => Err(row_err(row, field, message)),
        None => Ok(()),
    }
}

/// The seconds of a time given in seconds.
fn seconds(t: &TimeIn) -> Option<f64> {
    match t {
        TimeIn::Seconds(s) => Some(*s),
        TimeIn::Utc(_) => None,
    }
}

/// A UTC time as the station keeps it (nanoseconds since 1970), or why it cannot be: the
/// readers' one rule ([`senloc_io::time::utc_problem`]), for the API, its uploads and
/// `station import`.
pub fn utc_ns(u: senloc_io::time::UtcTime) -> Result<i64, String> {
    // The rule refuses exactly the times that have no such nanoseconds.
    u.timestamp_nanos_opt()
        .ok_or_else(|| senloc_io::time::utc_problem(u).unwrap_or_default())
}

/// A time read from a file (an upload or `station import`) as the station keeps it, or
/// why it cannot be kept.
pub fn kept_time(t: senloc_io::time::TimeValue) -> Result<Time, String> {
    match t {
        senloc_io::time::TimeValue::Seconds(s) => Ok(Time::Seconds(s)),
        senloc_io::time::TimeValue::Utc(u) => utc_ns(u).map(Time::UtcNs),
    }
}

/// A time as the station keeps it.
pub fn time_of(row: usize, t: &TimeIn) -> Result<Time, RowError> {
    match t {
        TimeIn::Seconds(s) => {
            refused(
                row,
                senloc_io::track::seconds_problem(*s).map(|m| ("time", m)),
            )?;
            Ok(Time::Seconds(*s))
        }
        TimeIn::Utc(text) => {
            let u = senloc_io::time::parse_rfc3339(text)
                .map_err(|e| row_err(row, "time", format!("{text:?}: {e}")))?;
            // The rule's message names the time: the reader's words, unquoted.
            let n = utc_ns(u).map_err(|m| row_err(row, "time", m))?;
            Ok(Time::UtcNs(n))
        }
    }
}

impl ReportIn {
    /// The report as stored, or what is wrong with it (`row` is its place in the batch).
    pub fn check(&self, row: usize) -> Result<Report, RowError> {
        check_name(row, "sensor", &self.sensor)?;
        if let Some(t) = &self.target {
            check_name(row, "target", t)?;
        }
        let time = time_of(row, &self.time)?;
        refused(
            row,
            senloc_io::reports::report_problem(&senloc_io::reports::ReportValues {
                seconds: seconds(&self.time),
                bearing_deg: self.bearing,
                weight: self.weight,
                sigma_deg: self.sigma,
                snr: self.snr,
            }),
        )?;
        // Names kept as the CSV readers read them back (a cell is trimmed), so that an
        // export reads back as the same sensor and target.
        Ok(Report {
            sensor: self.sensor.trim().to_string(),
            target: self
                .target
                .as_deref()
                .map(str::trim)
                .unwrap_or_default()
                .to_string(),
            time,
            bearing_deg: self.bearing,
            weight: self.weight.unwrap_or(1.0),
            sigma_deg: self.sigma,
            snr: self.snr,
        })
    }
}

impl PointIn {
    /// The point as stored, or what is wrong with it.
    pub fn check(&self, row: usize) -> Result<TrackPoint, RowError> {
        let time = time_of(row, &self.time)?;
        let pos = match (self.x, self.y, self.lat, self.lon) {
            (Some(x), Some(y), None, None) => {
                if self.alt.is_some() {
                    return Err(row_err(
                        row,
                        "alt",
                        "alt goes with lat, lon; x, y take z".into(),
                    ));
                }
                Pos::Local {
                    x,
                    y,
                    z: self.z.unwrap_or(0.0),
                }
            }
            (None, None, Some(lat), Some(lon)) => {
                if self.z.is_some() {
                    return Err(row_err(
                        row,
                        "z",
                        "z goes with x, y; lat, lon take alt".into(),
                    ));
                }
                Pos::Geodetic {
                    lat,
                    lon,
                    alt: self.alt,
                }
            }
            _ => {
                return Err(row_err(
                    row,
                    "x",
                    "a point gives x and y (local metres) or lat and lon (WGS84), one pair".into(),
                ));
            }
        };
        let sample = match pos {
            Pos::Local { x, y, z } => senloc_io::SamplePos::Local { x, y, z },
            Pos::Geodetic { lat, lon, alt } => senloc_io::SamplePos::Geodetic { lat, lon, alt },
        };
        refused(
            row,
            senloc_io::track::sample_problem(seconds(&self.time), &sample, self.hdop),
        )?;
        Ok(TrackPoint {
            time,
            pos,
            hdop: self.hdop,
        })
    }
}
