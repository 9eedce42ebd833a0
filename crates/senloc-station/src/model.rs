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
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum TimeIn {
    Seconds(f64),
    Utc(String),
}

// Written by hand: the derive would describe the enum's Rust shape, where the JSON is a
// number or a string (serde's untagged), and the string's format is RFC 3339's.
impl utoipa::PartialSchema for TimeIn {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{
            KnownFormat, ObjectBuilder, OneOfBuilder, SchemaFormat, Type,
        };
        OneOfBuilder::new()
            .item(
                ObjectBuilder::new()
                    .schema_type(Type::Number)
                    .description(Some("seconds in the inputs' own epoch (-1e10 to 1e10)")),
            )
            .item(
                ObjectBuilder::new()
                    .schema_type(Type::String)
                    .format(Some(SchemaFormat::KnownFormat(KnownFormat::DateTime)))
                    .description(Some("UTC, RFC 3339 (2024-05-01T12:00:00.250Z)")),
            )
            .description(Some(
                "A time: seconds (a number) or UTC (RFC 3339 text); one kind per station",
            ))
            .into()
    }
}

impl ToSchema for TimeIn {}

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
    #[schema(value_type = Vec<ReportIn>)]
    pub reports: Capped<ReportIn>,
}

/// A JSON list of which at most [`MAX_BATCH_ROWS`] items are kept and the rest only counted
/// (read past, not held), so that a batch too large is refused before its rows expand in
/// memory (a 16 MiB body holds some 470,000 short reports, several times its size parsed).
#[derive(Debug, Clone, Default)]
pub struct Capped<T> {
    /// The first [`MAX_BATCH_ROWS`] items.
    pub items: Vec<T>,
    /// How many the list held.
    pub total: usize,
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Capped<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for Visit<T> {
            type Value = Capped<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a list")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Self::Value, A::Error> {
                let mut out = Capped {
                    items: Vec::new(),
                    total: 0,
                };
                while out.total < MAX_BATCH_ROWS {
                    match seq.next_element()? {
                        Some(x) => {
                            out.items.push(x);
                            out.total += 1;
                        }
                        None => return Ok(out),
                    }
                }
                while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
                    out.total += 1;
                }
                Ok(out)
            }
        }
        d.deserialize_seq(Visit(std::marker::PhantomData))
    }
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
    /// A stable code (the `ErrorCode` schema lists them all, with when each is sent).
    #[schema(value_type = ErrorCode)]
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

/// Every code an error carries, by status: `bad_json`, `bad_value`, `bad_query`,
/// `bad_path`, `bad_request` (400); `unauthorized` (401); `not_found` (404);
/// `method_not_allowed` (405); `timeout` (408); `conflict`, `not_solvable`, `no_origin`
/// (409); `too_large` (413); `internal` (500); `unavailable` (503: send again later).
///
/// The station sends them as text; a test finds every code the API's source sends among
/// these, and each of these sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The body is not JSON, or not of the request's shape (400).
    BadJson,
    /// A value is beyond sense or breaks a rule of the readers (400).
    BadValue,
    /// A query parameter is not of its type (400).
    BadQuery,
    /// A path parameter cannot be read (400).
    BadPath,
    /// Any other request the HTTP layer refused (400).
    BadRequest,
    /// The token is missing or wrong (401).
    Unauthorized,
    /// No such path, or no such sensor (404).
    NotFound,
    /// The path takes other methods: the `Allow` header names them (405).
    MethodNotAllowed,
    /// A report or point contradicts one stored or earlier in the batch (409).
    Conflict,
    /// The stored data cannot be loaded into a data set now (409).
    NotSolvable,
    /// The data set has no place on the earth (no origin) for GeoJSON or KML (409).
    NoOrigin,
    /// The request's body came too slowly (408; the connection is closed).
    Timeout,
    /// The body or the batch is too large (413).
    TooLarge,
    /// The database cannot store data now: send again later (503).
    Unavailable,
    /// A fault of the station's (500).
    Internal,
}

/// What `PUT /v1/config` stored: every setting (the whole set, replaced) and their new
/// version, which the estimates solved with them name.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ConfigAnswer {
    /// The version of these settings (one more than the ones they replaced).
    pub settings_version: u64,
    /// The settings, all of them: a key left out of the request takes its default.
    #[schema(value_type = crate::config::ConfigSchema)]
    pub config: crate::config::StationConfig,
}

// The pictures below only describe the GET answers to the OpenAPI document: those answers
// are built from senloc-io's records (the fields of `senloc locate` JSON, docs/output.md),
// which cannot derive utoipa's schemas. Each names the fields a client relies on, its
// objects open to the record's other fields; the station's tests check every answer they
// receive against them.

/// A located sensor's state (`located`, or `unreliable` with `status_reasons`).
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum EstimateStatus {
    Located,
    Unreliable,
    Failed,
    /// No estimate yet: every report waits for a track to reach its time.
    Waiting,
}

/// The station's part of an estimate.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct EstimateStation {
    /// The station-wide number of this estimate.
    pub seq: u64,
    /// When it was solved (ms since 1970).
    pub solved_ms: i64,
    /// Reports of the sensor waiting for the track to reach their time.
    pub n_waiting: usize,
    /// The settings it was solved with.
    #[schema(value_type = crate::config::ConfigSchema)]
    pub config: crate::config::StationConfig,
}

/// One sensor's estimate: the fields of `senloc locate` JSON (docs/output.md; those of a
/// failed sensor when `status` is `failed`), and the station's.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Estimate {
    pub id: String,
    pub status: EstimateStatus,
    /// Local metres (not for a failed sensor).
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub bias_deg: Option<f64>,
    pub n_reports: usize,
    /// Why a failed sensor has no estimate.
    pub error: Option<String>,
    pub warnings: Option<Vec<String>>,
    pub status_reasons: Option<Vec<String>>,
    /// The settings version the estimate was solved with.
    pub settings_version: u64,
    /// True while the estimate was solved with older settings than the station's
    /// current: a new one is being solved.
    pub resolving: bool,
    /// Why it is resolving (only then).
    pub resolving_reason: Option<String>,
    pub station: EstimateStation,
}

/// A sensor with no estimate yet.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Waiting {
    pub id: String,
    /// Its reports waiting for a track.
    pub n_waiting: usize,
}

/// `GET /v1/sensors`: the fields of `senloc locate` JSON (`sensors`, `failed`, and the
/// run's: `run`, `origin`, `time_epoch`...), and the station's.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SensorsAnswer {
    pub sensors: Vec<Estimate>,
    pub failed: Vec<Estimate>,
    pub waiting: Vec<Waiting>,
    /// The version of the station's current settings (an estimate solved with an older
    /// one is `resolving`).
    pub settings_version: u64,
    /// Why the latest solve could not load the data, when it could not.
    pub solve_error: Option<String>,
}

/// A report's residual in the sensor's latest estimate.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Residual {
    pub sensor: String,
    pub target: String,
    pub time: f64,
    pub residual_deg: f64,
    pub weight: f64,
    pub outlier: bool,
}

/// A past estimate of a sensor.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PastEstimate {
    pub solved_ms: i64,
    /// The settings version it was solved with (null for an estimate stored by a
    /// station before schema version 3, which did not keep it).
    #[schema(required = true)]
    pub settings_version: Option<u64>,
    /// The settings it was solved with.
    #[schema(value_type = Option<Object>)]
    pub config: Option<serde_json::Value>,
    /// The `senloc locate` record.
    #[schema(value_type = Option<Object>)]
    pub record: Option<serde_json::Value>,
}

/// `GET /v1/sensors/{id}`: the sensor's estimate (as in `GET /v1/sensors`) with each
/// report's residual, its latest rays and its past estimates; or, for a sensor that waits,
/// `status` `waiting`, `n_waiting` and the history.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SensorAnswer {
    pub id: String,
    pub status: EstimateStatus,
    pub settings_version: Option<u64>,
    pub resolving: Option<bool>,
    pub resolving_reason: Option<String>,
    pub n_waiting: Option<usize>,
    pub residuals: Option<Vec<Residual>>,
    pub rays: Option<Vec<crate::state::Ray>>,
    pub history: Vec<PastEstimate>,
    /// Its refinements from traffic kept (`GET /v1/refinement`), newest first.
    pub refinements: Vec<RefinedSensor>,
}

/// `GET /v1/sensors.geojson`: a GeoJSON FeatureCollection (RFC 7946) as `senloc locate
/// --format geojson` writes it (docs/output.md), each sensor's point with the settings
/// version its estimate was solved with.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct GisCollection {
    #[serde(rename = "type")]
    #[schema(rename = "type")]
    pub kind: GisCollectionType,
    pub features: Vec<GisFeature>,
    /// The sensors with no estimate (the `senloc locate` records of failed sensors).
    #[schema(value_type = Vec<Object>)]
    pub failed: Vec<serde_json::Value>,
}

/// A FeatureCollection's `type`.
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
pub enum GisCollectionType {
    FeatureCollection,
}

/// A feature's `type`.
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
pub enum GisFeatureType {
    Feature,
}

/// One feature of the GIS document: a sensor's point (with its record's fields), its 95%
/// ellipse, a ray or a track.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct GisFeature {
    #[serde(rename = "type")]
    #[schema(rename = "type")]
    pub kind: GisFeatureType,
    /// A GeoJSON geometry (WGS84 longitude, latitude).
    #[schema(value_type = Object)]
    pub geometry: serde_json::Value,
    pub properties: GisProperties,
}

/// What a feature is.
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum GisKind {
    Sensor,
    Ellipse95,
    Ray,
    Track,
}

/// A feature's properties: on a sensor's point the fields of its `senloc locate` record
/// and the station's `settings_version`; open to the record's other fields.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct GisProperties {
    pub kind: GisKind,
    /// The sensor's id (points, ellipses, rays).
    pub id: Option<String>,
    /// On a sensor's point: the version of the settings its estimate was solved with.
    pub settings_version: Option<u64>,
}

/// A sensor on the map.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MapSensor {
    pub id: String,
    pub status: EstimateStatus,
    pub x: Option<f64>,
    pub y: Option<f64>,
    /// WGS84 degrees, when the field is on the earth.
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    pub bias_deg: Option<f64>,
    pub sd_bias_deg: Option<f64>,
    pub sd_x: Option<f64>,
    pub sd_y: Option<f64>,
    #[schema(value_type = Option<Object>)]
    pub ellipse95: Option<serde_json::Value>,
    /// Reports its estimate used, and those left out of it.
    pub n_reports: Option<usize>,
    pub n_skipped: Option<usize>,
    pub n_waiting: usize,
    pub warnings: Option<Vec<String>>,
    pub status_reasons: Option<Vec<String>>,
    /// Why it failed.
    pub error: Option<String>,
    pub seq: Option<u64>,
    pub settings_version: Option<u64>,
    /// Drawn as resolving (greyed) while true.
    pub resolving: Option<bool>,
    pub resolving_reason: Option<String>,
    pub rays: Option<Vec<crate::state::Ray>>,
    /// When its estimate was solved (ms since the epoch, the station's clock).
    pub solved_ms: Option<i64>,
    /// When its newest report was stored (ms since the epoch, the station's clock; null
    /// before any since the station started).
    pub received_ms: Option<i64>,
    /// The time of the newest report its estimate rests on (the reports' own seconds).
    pub last_report_time: Option<f64>,
}

/// A track's last fix and heading.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MapTrackEnd {
    /// Its time (the reports' seconds).
    pub time: f64,
    pub x: f64,
    pub y: f64,
    /// The direction of travel over the last fixes that moved (degrees clockwise from
    /// the frame's y, north); null for a target at rest.
    pub heading_deg: Option<f64>,
    pub n_points: usize,
}

/// A target's track on the map (local metres, thinned).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MapTrack {
    pub target: String,
    pub points: Vec<[f64; 2]>,
    /// Its last fix (null where the solver's data set has none yet).
    pub last: Option<MapTrackEnd>,
}

/// The map's base layer.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MapBaseLayer {
    /// The tile URL template (`{z}/{x}/{y}`): `--tiles`, or the station's own
    /// `/v1/tiles/{z}/{x}/{y}` with `--mbtiles`.
    pub url: String,
    pub min_zoom: Option<u32>,
    pub max_zoom: Option<u32>,
    /// `[west, south, east, north]` degrees.
    pub bounds: Option<[f64; 4]>,
    pub name: Option<String>,
}

/// `GET /v1/map`: what the map draws.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MapAnswer {
    pub sensors: Vec<MapSensor>,
    pub tracks: Vec<MapTrack>,
    /// The tile URL template of the base layer, if any.
    pub tiles: Option<String>,
    pub base_layer: Option<MapBaseLayer>,
    /// The WGS84 origin of the local metres, when the data set has one.
    #[schema(value_type = Option<Object>)]
    pub origin: Option<serde_json::Value>,
    /// The UTC time of second 0 of the reports' times (RFC 3339), when they have one.
    pub time_epoch: Option<String>,
    /// The version of the station's current settings.
    pub settings_version: u64,
    /// The station's clock now (ms since the epoch): ages are told against it.
    pub now_ms: i64,
    /// The newest estimate's and the newest report's times (ms, the station's clock).
    pub newest_solved_ms: Option<i64>,
    pub newest_received_ms: Option<i64>,
    /// A sensor with no report stored for this long is shown as silent.
    pub silent_after_s: u64,
    /// Whether `/v1/sensors.geojson` and `.kml` can be served now (a data set on the
    /// earth is loaded).
    pub geojson: bool,
    /// Why the stored data cannot be solved now, if so.
    pub solve_error: Option<String>,
}

/// `GET /healthz`: liveness and the solver's state.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Health {
    pub ok: bool,
    /// Sensors with an estimate.
    pub sensors: usize,
    /// Sensors with none yet.
    pub waiting: usize,
    pub solves: u64,
    /// Passes that loaded the stored data whole.
    pub loads: u64,
    pub last_lag_ms: i64,
    pub max_lag_ms: i64,
    pub solve_error: Option<String>,
    pub schema_version: u32,
    /// Connections open now.
    pub connections: usize,
    /// The most open at once (`--max-connections`, at most the file limit less a reserve).
    pub max_connections: usize,
    /// Connections closed since the start to make room for new ones at the cap.
    pub connections_evicted: u64,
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

/// A 95% ellipse of position (metres): a path point's (the field's uncertainty carried),
/// or a refined sensor's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PathEllipse {
    pub semi_major_m: f64,
    pub semi_minor_m: f64,
    /// Compass direction of the major axis, degrees in [0, 180).
    pub orientation_deg: f64,
}

/// One point of a tracked path: tracked (a position, its velocity and 95% ellipse), or in
/// a gap (the path's guess only, with the reason: never a confident position).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PathPoint {
    /// Emission time (s, the field's time base: after `time_epoch` where it has one).
    pub t: f64,
    /// Local metres (east, north) of the station's frame.
    pub x: f64,
    pub y: f64,
    /// WGS84 degrees, where the station's frame has an origin on the earth.
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    /// Velocity (m/s, east and north).
    pub vx: f64,
    pub vy: f64,
    /// `tracked` or `gap`.
    pub status: String,
    /// A gap's reason (`not_heard`, `one_sensor`, `narrow_angle`).
    pub reason: Option<String>,
    /// The 95% ellipse of a tracked point (null in a gap).
    pub ellipse95: Option<PathEllipse>,
}

/// A span of a path that is not tracked, and why.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PathGap {
    pub from: f64,
    pub to: f64,
    /// `not_heard`, `one_sensor` or `narrow_angle`.
    pub reason: String,
    /// The reason in words.
    pub reason_text: String,
}

/// One target's path.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PathTrack {
    pub target: String,
    /// Seconds of report time from this target's latest report in the window to the
    /// newest report of any untracked target (`window_end`): 0 for the latest heard.
    pub age_s: f64,
    /// The time of its latest report in the window (the reports' own seconds; the field's
    /// time base for UTC times).
    pub last_report_time: f64,
    /// Its reports in the window that the tracker took.
    pub n_reports: usize,
    /// Whether the fit converged.
    pub converged: bool,
    /// Why no path could be made of its reports (then `points` is empty).
    pub error: Option<String>,
    /// The path, one point every `step_s` (at most `MAX_PATH_POINTS`).
    pub points: Vec<PathPoint>,
    pub gaps: Vec<PathGap>,
}

/// `GET /v1/paths`: the paths of the targets with no GPS track, from their waiting
/// reports in the latest window, tracked with the located field.
#[derive(Debug, Clone, Default, Serialize, ToSchema)]
pub struct PathsAnswer {
    pub paths: Vec<PathTrack>,
    /// Why there are no paths, where there are none (too few sensors located, no
    /// untracked report, ...).
    pub reason: Option<String>,
    /// Sensors of the field left out, targets and reports left out by the bounds.
    pub notes: Vec<String>,
    /// The version of the settings the field's estimates used were solved with (the
    /// oldest of them; null where no sensor was used).
    pub settings_version: Option<u64>,
    /// The located, reliable sensors the field lent the tracker.
    pub n_sensors: usize,
    /// The window: reports of time in `[window_end - window_s, window_end]` are tracked.
    pub window_s: f64,
    pub window_end: Option<f64>,
    /// The output step of the paths (s).
    pub step_s: f64,
    /// The UTC time of second 0 of the times, where they have one.
    pub time_epoch: Option<String>,
    /// The station-wide number of this set of paths (one more each time they change).
    pub seq: u64,
    /// When they were made (ms since the epoch, the station's clock).
    pub made_ms: i64,
}

/// `GET /v1/paths.geojson`: the paths as GeoJSON (`senloc track --format geojson`): each
/// tracked run of a path (`kind` path), each gap (`kind` gap) and a 95% ellipse every few
/// points (`kind` track_point and its ellipse).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PathsCollection {
    #[serde(rename = "type")]
    #[schema(rename = "type")]
    pub kind: GisCollectionType,
    pub features: Vec<PathFeature>,
}

/// One feature of the paths' GeoJSON.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PathFeature {
    #[serde(rename = "type")]
    #[schema(rename = "type")]
    pub kind: GisFeatureType,
    /// A GeoJSON geometry (WGS84 longitude, latitude).
    #[schema(value_type = Object)]
    pub geometry: serde_json::Value,
    /// `kind` (path, gap, track_point, ellipse95) and `target`, with the rest open.
    #[schema(value_type = Object)]
    pub properties: serde_json::Value,
}

/// `GET /v1/refinement` (the latest) and `GET /v1/refinements/{seq}` (one kept): the
/// field refined from its traffic in the background (`senloc station --refine-every`):
/// the located sensors that heard targets with no GPS track, each position and bias
/// solved jointly with those targets' paths, anchored by each sensor's own estimate (the
/// GPS-logged passes it was located with), as `senloc calibrate` solves them. The
/// located estimates stand as they are (`GET /v1/sensors`); this says where the traffic
/// puts each sensor, how far that is from its estimate and how much surer it is.
#[derive(Debug, Clone, Default, Serialize, Deserialize, ToSchema)]
pub struct RefinementAnswer {
    /// The station-wide number of this refinement (1, 2, ...; 0: none made yet).
    pub seq: u64,
    /// When it was made (ms since the epoch, the station's clock).
    pub made_ms: i64,
    /// The version of the settings the estimates it refined were solved with (the oldest
    /// of them; null where no sensor was lent).
    pub settings_version: Option<u64>,
    /// Why nothing was refined, where nothing was (no traffic, too few located sensors,
    /// anchors that leave the field free to move, ...).
    pub reason: Option<String>,
    /// What a user should know: sensors or vehicles left out, bounds reached.
    pub notes: Vec<String>,
    /// The window of report time it took the traffic from: `[window_end - window_s,
    /// window_end]`.
    pub window_s: f64,
    pub window_end: Option<f64>,
    /// The located sensors lent to it (those that heard the window's traffic).
    pub n_sensors: usize,
    /// The vehicles whose paths were solved, and the reports the refinement used (the
    /// sum of its sensors' `traffic_reports`).
    pub vehicles: usize,
    pub reports: usize,
    /// Vehicles whose path could not be solved, with the reason.
    pub vehicles_left_out: Vec<RefinementLeftOut>,
    /// The joint solve's iterations, and whether it converged.
    pub iterations: usize,
    pub converged: bool,
    /// How long the refinement took (ms).
    pub took_ms: f64,
    /// Each sensor refined, in id order.
    pub sensors: Vec<RefinedSensor>,
    /// As served by `GET /v1/refinement` (null in a kept one's): how often this station
    /// refines (s); null where it does not, the answer then one kept from an earlier run.
    #[serde(default)]
    pub refine_every_s: Option<f64>,
    /// As served by `GET /v1/refinement` (null in a kept one's): the latest attempt since
    /// this refinement, where it refined nothing (such an attempt is neither numbered nor
    /// kept), with when and why.
    #[serde(default)]
    pub latest_attempt: Option<RefineAttempt>,
}

/// An attempt at a refinement that refined nothing.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RefineAttempt {
    /// When it was made (ms since the epoch, the station's clock).
    pub made_ms: i64,
    /// Why it refined nothing.
    pub reason: String,
}

/// A vehicle a refinement could not use.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RefinementLeftOut {
    pub vehicle: String,
    pub reason: String,
}

/// One sensor as the traffic refined it, against the estimate it started from.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RefinedSensor {
    pub id: String,
    /// The refinement it belongs to (`RefinementAnswer.seq`) and when it was made.
    pub seq: u64,
    pub made_ms: i64,
    /// The refined position (local metres; WGS84 where the field has a place on the
    /// earth) and bias (degrees, the estimate's convention).
    pub x: f64,
    pub y: f64,
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    pub bias_deg: f64,
    pub sd_x: Option<f64>,
    pub sd_y: Option<f64>,
    pub sd_bias_deg: Option<f64>,
    pub ellipse95: Option<PathEllipse>,
    /// The estimate it started from: its number (`station.seq` of `GET /v1/sensors`,
    /// counted from each start of the station), when it was solved (ms since the epoch:
    /// its `solved_ms` in the sensor's history) and its position.
    pub from_seq: u64,
    pub from_solved_ms: i64,
    pub from_x: f64,
    pub from_y: f64,
    /// How far the traffic moved it from that estimate (m), and its bias (degrees).
    pub moved_m: f64,
    pub bias_change_deg: f64,
    /// The position's sd, `hypot(sd_x, sd_y)` (m), before (the estimate's; null where it
    /// had none) and after.
    pub sd_before_m: Option<f64>,
    pub sd_after_m: f64,
    /// The traffic's reports of it the solve used, and of those, outliers.
    pub traffic_reports: usize,
    pub outliers: usize,
    /// Where the traffic says its bias changed (kicked, blown over): the position and bias
    /// above are then the sensor's after the change.
    pub bump: Option<RefinedBump>,
}

/// A sensor whose bias the traffic says changed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RefinedBump {
    /// The change happened between these report times (s).
    pub between_s: [f64; 2],
    pub bias_before_deg: f64,
    /// Null where too few reports follow the change to solve the sensor after it.
    pub bias_after_deg: Option<f64>,
}

/// `GET /v1/refinements`: the refinements kept (the latest 50), newest first, each
/// without its sensors (`GET /v1/refinements/{seq}` gives them).
#[derive(Debug, Clone, Default, Serialize, ToSchema)]
pub struct RefinementsAnswer {
    /// Whether this station refines (`--refine-every`), and how often (s).
    pub refine_every_s: Option<f64>,
    pub refinements: Vec<RefinementSummary>,
}

/// A kept refinement, without its sensors.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RefinementSummary {
    pub seq: u64,
    pub made_ms: i64,
    pub settings_version: Option<u64>,
    pub reason: Option<String>,
    pub n_sensors: usize,
    /// The sensors refined.
    pub n_refined: usize,
    pub vehicles: usize,
    pub reports: usize,
    pub converged: bool,
    /// The median and largest move of its sensors (m; null where none was refined).
    pub median_moved_m: Option<f64>,
    pub max_moved_m: Option<f64>,
}

impl RefinementAnswer {
    /// The answer without its sensors, with their moves summed up.
    pub fn summary(&self) -> RefinementSummary {
        let mut moved: Vec<f64> = self.sensors.iter().map(|s| s.moved_m).collect();
        moved.sort_by(f64::total_cmp);
        let median = (!moved.is_empty()).then(|| {
            let n = moved.len();
            if n % 2 == 1 {
                moved[n / 2]
            } else {
                0.5 * (moved[n / 2 - 1] + moved[n / 2])
            }
        });
        RefinementSummary {
            seq: self.seq,
            made_ms: self.made_ms,
            settings_version: self.settings_version,
            reason: self.reason.clone(),
            n_sensors: self.n_sensors,
            n_refined: self.sensors.len(),
            vehicles: self.vehicles,
            reports: self.reports,
            converged: self.converged,
            median_moved_m: median,
            max_moved_m: moved.last().copied(),
        }
    }
}
