//! The HTTP API under `/v1`, the health check, the map page and the access rules. Every
//! error is JSON ([`ErrorBody`]) saying what and where; a write is answered only after
//! its transaction committed.

use std::convert::Infallible;
use std::path::Path;
use std::sync::{Arc, Mutex};

use axum::Router;
use axum::extract::{Query, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use rusqlite::Connection;
use serde_json::{Value, json};
use utoipa::OpenApi;

use crate::config::StationConfig;
use crate::db::{self, DbError, RowError, WriteError};
use crate::model::{
    ConfigAnswer, ErrorBody, MAX_BATCH_ROWS, MAX_BODY_BYTES, PointIn, ReportBatch, ReportIn,
    TrackIn, WriteAck,
};
use crate::solver::station_hint;
use crate::state::{Outcome, SensorState, Shared, View};
use crate::writer::{Job, Writer};

/// What every handler reaches.
#[derive(Clone)]
pub struct App {
    pub shared: Arc<Shared>,
    pub writer: Writer,
    /// A connection for reads (the history), apart from the writer's.
    pub reader: Arc<Mutex<Connection>>,
    /// The bearer token required, if any.
    pub token: Option<Arc<str>>,
    /// Whether reads go without the token.
    pub public_read: bool,
    /// A tile URL template for the map's base layer.
    pub tiles: Option<Arc<str>>,
    /// The MBTiles file the station serves as the base layer (`--mbtiles`).
    pub mbtiles: Option<Arc<crate::mbtiles::Mbtiles>>,
    /// When each sensor's newest report was stored (ms since the epoch, this process's
    /// own clock; empty after a restart until reports come): the map's "resolving" (an
    /// estimate older than the newest report) and "silent".
    pub received: Arc<Mutex<std::collections::HashMap<String, i64>>>,
    /// The socket's connections, for `/healthz`.
    pub connections: Arc<crate::serve::Connections>,
}

/// An error answer.
#[derive(Debug)]
pub struct ApiError(pub StatusCode, pub ErrorBody);

impl ApiError {
    /// An error of `status` with `code` (one of [`ErrorBody`]'s codes) and its message.
    pub(crate) fn new(status: StatusCode, code: &str, error: impl Into<String>) -> ApiError {
        ApiError(
            status,
            ErrorBody {
                error: error.into(),
                code: code.into(),
                field: None,
                row: None,
                line: None,
            },
        )
    }
    fn bad(error: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::BAD_REQUEST, "bad_value", error)
    }

    /// The error with the field (or path part) it is about.
    fn with_field(mut self, field: impl Into<String>) -> ApiError {
        self.1.field = Some(field.into());
        self
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.0, axum::Json(self.1)).into_response();
        if self.0 == StatusCode::UNAUTHORIZED {
            r.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"senloc\""),
            );
        }
        r
    }
}

impl From<RowError> for ApiError {
    fn from(e: RowError) -> Self {
        let mut a = ApiError::bad(match e.row {
            Some(r) => format!("row {r}: {}: {}", e.field, e.message),
            None => format!("{}: {}", e.field, e.message),
        })
        .with_field(e.field.to_string());
        a.1.row = e.row;
        a
    }
}

fn db_error(e: DbError) -> ApiError {
    match e {
        DbError::Unavailable(m) => ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            format!("{m}; nothing of this request was stored, send it again later"),
        ),
        DbError::Other(m) => ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!("{m}; nothing of this request was stored"),
        ),
    }
}

impl From<WriteError> for ApiError {
    fn from(e: WriteError) -> Self {
        match e {
            WriteError::Row(r) => r.into(),
            WriteError::Conflict(r) => {
                let mut a = ApiError::from(r);
                a.0 = StatusCode::CONFLICT;
                a.1.code = "conflict".into();
                a.1.error = format!("{}; nothing of this request was stored", a.1.error);
                a
            }
            WriteError::Db(d) => db_error(d),
        }
    }
}

/// Reads a body of at most [`MAX_BODY_BYTES`]: one whose `Content-Length` says more is
/// refused before a byte of it is read, and one without is cut off at the limit.
async fn body_bytes(req: Request) -> Result<(HeaderMap, axum::body::Bytes), ApiError> {
    let (parts, body) = req.into_parts();
    let declared = parts
        .headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|t| t.trim().parse::<u64>().ok());
    if let Some(n) = declared.filter(|&n| n > MAX_BODY_BYTES as u64) {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_large",
            format!(
                "the body is {} MiB (its Content-Length), more than the {} MiB one request \
                 may hold: send smaller batches",
                senloc_core::fmt::rounded(n as f64 / f64::from(1u32 << 20), 1),
                MAX_BODY_BYTES >> 20
            ),
        ));
    }
    let bytes = axum::body::to_bytes(body, MAX_BODY_BYTES)
        .await
        .map_err(|_| {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "too_large",
                format!(
                    "the body is larger than {} MiB (or could not be read): send smaller batches",
                    MAX_BODY_BYTES >> 20
                ),
            )
        })?;
    Ok((parts.headers, bytes))
}

/// Parses JSON into `T`, an error naming the field (a JSON path) and the line.
fn parse_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    let v: T = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.to_string();
        let mut a = ApiError::new(
            StatusCode::BAD_REQUEST,
            "bad_json",
            if path == "." || path.is_empty() {
                message
            } else {
                format!("{path}: {message}")
            },
        );
        a.1.line = Some(inner.line());
        if path != "." && !path.is_empty() {
            // The first index of the path is the row of the batch.
            a.1.row = path
                .split_once('[')
                .and_then(|(_, r)| r.split_once(']'))
                .and_then(|(n, _)| n.parse().ok());
            a.1.field = Some(path);
        }
        a
    })?;
    Ok(v)
}

/// The reports of a `POST /v1/reports` body as the route stores them, checked, or the
/// error it answers (the fuzz target `station_bodies` runs this).
pub fn reports_body(bytes: &[u8]) -> Result<Vec<db::Report>, ApiError> {
    let batch: ReportBatch = parse_json(bytes)?;
    if batch.reports.total > MAX_BATCH_ROWS {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_large",
            format!(
                "{} reports in one batch: at most {MAX_BATCH_ROWS}",
                batch.reports.total
            ),
        ));
    }
    Ok(batch
        .reports
        .items
        .iter()
        .enumerate()
        .map(|(i, r)| r.check(i))
        .collect::<Result<Vec<_>, _>>()?)
}

/// The target and points of a JSON `POST /v1/tracks` body, checked, or the error the
/// route answers.
pub fn track_body(bytes: &[u8]) -> Result<(String, Vec<db::TrackPoint>), ApiError> {
    let t: TrackIn = parse_json(bytes)?;
    crate::model::check_name(0, "target", &t.target).map_err(|mut e| {
        e.row = None;
        ApiError::from(e)
    })?;
    let points = t
        .points
        .iter()
        .enumerate()
        .map(|(i, p): (usize, &PointIn)| p.check(i))
        .collect::<Result<Vec<_>, _>>()?;
    // Kept as the CSV readers read it back (a cell is trimmed), so an export is the same.
    Ok((t.target.trim().to_string(), points))
}

/// The settings of a `PUT /v1/config` body, checked, or the error the route answers.
pub fn config_body(bytes: &[u8]) -> Result<StationConfig, ApiError> {
    let c: StationConfig = parse_json(bytes)?;
    c.validate()
        .map_err(|e| ApiError::bad(e.to_string()).with_field(e.field))?;
    Ok(c)
}

/// A query's parameters, or the error naming the parameter at fault (axum's own answer
/// is plain text).
fn query_of<T>(
    q: Result<Query<T>, axum::extract::rejection::QueryRejection>,
) -> Result<T, ApiError> {
    q.map(|Query(t)| t).map_err(|e| {
        let text = e.body_text();
        // axum's words: "Failed to deserialize query string: rays: provided string was
        // not `true` or `false`", the parameter before the reason.
        let words = text
            .strip_prefix("Failed to deserialize query string: ")
            .unwrap_or(&text);
        let named = words
            .split_once(": ")
            .filter(|(p, _)| p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
        let mut a = ApiError::new(
            StatusCode::BAD_REQUEST,
            "bad_query",
            match named {
                Some((p, why)) => format!("the query parameter {p}: {why}"),
                None => format!("the query: {words}"),
            },
        );
        a.1.field = named.map(|(p, _)| p.to_string());
        a
    })
}

fn ack(d: crate::writer::Done) -> axum::Json<WriteAck> {
    axum::Json(WriteAck {
        received: d.new + d.duplicate,
        new: d.new,
        duplicate: d.duplicate,
    })
}

/// Stores a batch of reports in one transaction (all or none); idempotent on (sensor,
/// target, time): a resend is a duplicate, another report at a stored one's sensor, target
/// and time is refused with 409 (`conflict`).
#[utoipa::path(post, path = "/v1/reports", request_body = ReportBatch,
    security(("bearer" = []), ("token_query" = [])),
    responses((status = 200, description = "stored (committed)", body = WriteAck),
              (status = 400, description = "a bad body or row: nothing stored", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one", body = ErrorBody),
              (status = 409, description = "a row contradicts one stored or earlier in the batch: nothing stored", body = ErrorBody),
              (status = 413, description = "the body or the batch is too large", body = ErrorBody),
              (status = 408, description = "the body came too slowly: nothing stored, the connection closed", body = ErrorBody),
              (status = 503, description = "the database cannot store data now: send again later", body = ErrorBody),
              (status = 500, description = "a fault of the station's: nothing of the request was stored", body = ErrorBody)))]
async fn post_reports(State(app): State<App>, req: Request) -> Result<Response, ApiError> {
    let (_, bytes) = body_bytes(req).await?;
    let rows = reports_body(&bytes)?;
    let mut sensors: Vec<String> = rows.iter().map(|r| r.sensor.clone()).collect();
    sensors.sort_unstable();
    sensors.dedup();
    let d = app.writer.write(Job::Reports(rows)).await?;
    // Only a batch that stored something makes an estimate due (a resend changes none).
    if d.new > 0 {
        let now = db::now_ms();
        let mut r = app.received.lock().unwrap_or_else(|e| e.into_inner());
        for s in sensors {
            r.insert(s, now);
        }
    }
    Ok(ack(d).into_response())
}

#[derive(serde::Deserialize)]
struct TrackQuery {
    target: Option<String>,
}

/// Stores track points: JSON (`TrackIn`), or a GPX, NMEA or CSV file read by senloc's
/// readers (errors give the file's line). A track the file does not name takes the
/// `target` query parameter, else the name `1`.
#[utoipa::path(post, path = "/v1/tracks",
    request_body(description = "JSON track points (`TrackIn`), or a GPX, NMEA or CSV track file",
        content(
            (TrackIn = "application/json"),
            (String = "application/gpx+xml"),
            (String = "application/vnd.nmea.0183"),
            (String = "text/csv"),
            (String = "text/plain"))),
    params(("target" = Option<String>, Query, description = "the target of an unnamed uploaded track")),
    security(("bearer" = []), ("token_query" = [])),
    responses((status = 200, description = "stored (committed)", body = WriteAck),
              (status = 400, description = "a bad body, file line or query: nothing stored", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one", body = ErrorBody),
              (status = 409, description = "a point contradicts one stored: nothing stored", body = ErrorBody),
              (status = 413, description = "the body is too large", body = ErrorBody),
              (status = 408, description = "the body came too slowly: nothing stored, the connection closed", body = ErrorBody),
              (status = 503, description = "the database cannot store data now: send again later", body = ErrorBody),
              (status = 500, description = "a fault of the station's: nothing of the request was stored", body = ErrorBody)))]
async fn post_tracks(
    State(app): State<App>,
    q: Result<Query<TrackQuery>, axum::extract::rejection::QueryRejection>,
    req: Request,
) -> Result<Response, ApiError> {
    let q = query_of(q)?;
    let (headers, bytes) = body_bytes(req).await?;
    let ctype = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mut jobs: Vec<(String, Vec<crate::db::TrackPoint>)> = Vec::new();
    if ctype.starts_with("application/json") {
        jobs.push(track_body(&bytes)?);
    } else {
        let text = std::str::from_utf8(&bytes)
            .map_err(|e| ApiError::bad(format!("the uploaded track is not UTF-8 text ({e})")))?;
        let file = senloc_io::parse_track_file(text, Path::new("upload"), None).map_err(|e| {
            let mut a = ApiError::bad(e.to_string());
            a.1.line = e.line;
            a.1.field = e.field.clone();
            a
        })?;
        let unnamed = q.target.clone().unwrap_or_else(|| "1".into());
        for t in file.tracks {
            let name = t.id.clone().unwrap_or_else(|| unnamed.clone());
            crate::model::check_name(0, "target", &name).map_err(|mut e| {
                e.row = None;
                ApiError::from(e)
            })?;
            let mut points = Vec::with_capacity(t.samples.len());
            for s in &t.samples {
                let time = crate::model::kept_time(s.time).map_err(|m| {
                    let mut a = ApiError::bad(m);
                    a.1.line = Some(s.line);
                    a
                })?;
                points.push(crate::db::TrackPoint {
                    time,
                    pos: s.pos,
                    hdop: s.hdop,
                });
            }
            jobs.push((name, points));
        }
    }
    let mut total = crate::writer::Done::default();
    for (target, points) in jobs {
        let d = app.writer.write(Job::Points { target, points }).await?;
        total.new += d.new;
        total.duplicate += d.duplicate;
    }
    Ok(ack(total).into_response())
}

/// A record's warnings or reasons in the station's words: the held records stay typed
/// (the field's median warning is replaced by its variant), and are rendered where served.
fn notes<T: senloc_core::warning::Advice>(n: &[senloc_io::Note<T>]) -> Vec<String> {
    n.iter().map(|w| w.render(station_hint)).collect()
}

/// Whether an estimate was solved with older settings than the current ones, and why it
/// then is `resolving`: its fields for the API and the map.
fn freshness(s: &SensorState, current: u64) -> serde_json::Map<String, Value> {
    let mut o = serde_json::Map::new();
    let resolving = s.settings_version < current;
    o.insert("settings_version".into(), json!(s.settings_version));
    o.insert("resolving".into(), json!(resolving));
    if resolving {
        o.insert(
            "resolving_reason".into(),
            json!(format!(
                "solved with settings version {}; the settings are version {} now (PUT \
                 /v1/config), and its estimate with them follows",
                s.settings_version, current
            )),
        );
    }
    o
}

fn located_value(id: &str, s: &SensorState, current: u64) -> Value {
    let mut v = match &s.outcome {
        Outcome::Located(r) => serde_json::to_value(r.rendered(station_hint)),
        Outcome::Failed(f) => serde_json::to_value(f),
    }
    .unwrap_or_else(|_| json!({ "id": id }));
    if let Some(o) = v.as_object_mut() {
        o.extend(freshness(s, current));
        o.insert(
            "station".into(),
            json!({
                "seq": s.seq,
                "solved_ms": s.solved_ms,
                "n_waiting": s.n_waiting,
                "config": s.config,
            }),
        );
    }
    v
}

/// The document of `GET /v1/sensors`: the locate JSON fields, and the station's.
pub fn sensors_doc(v: &View) -> Value {
    let mut sensors = Vec::new();
    let mut failed = Vec::new();
    for (id, s) in &v.sensors {
        match s.outcome {
            Outcome::Located(_) => sensors.push(located_value(id, s, v.settings_version)),
            Outcome::Failed(_) => failed.push(located_value(id, s, v.settings_version)),
        }
    }
    let mut doc = json!({ "sensors": sensors, "failed": failed });
    if let (Some(o), Some(m)) = (doc.as_object_mut(), &v.meta) {
        if let Ok(Value::Object(meta)) = serde_json::to_value(m) {
            o.extend(meta);
        }
    }
    if let Some(o) = doc.as_object_mut() {
        o.insert(
            "waiting".into(),
            v.waiting
                .iter()
                .map(|(id, n)| json!({ "id": id, "n_waiting": n }))
                .collect(),
        );
        o.insert("settings_version".into(), json!(v.settings_version));
        if let Some(e) = &v.solve_error {
            o.insert("solve_error".into(), json!(e));
        }
    }
    doc
}

/// Whether the solver's data set has a frame on the earth (its GeoJSON can be made).
fn on_earth(app: &App) -> bool {
    app.shared
        .current
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .is_some_and(|c| c.live.loaded().frame.is_some())
}

fn view(app: &App) -> std::sync::RwLockReadGuard<'_, View> {
    app.shared.view.read().unwrap_or_else(|e| e.into_inner())
}

/// The current estimate of every sensor, with the fields of `senloc locate` JSON.
#[utoipa::path(get, path = "/v1/sensors",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "every sensor's estimate", body = crate::model::SensorsAnswer),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn get_sensors(State(app): State<App>) -> Response {
    let doc = sensors_doc(&view(&app));
    axum::Json(doc).into_response()
}

/// One sensor: its estimate, each report's residual, and its past estimates.
#[utoipa::path(get, path = "/v1/sensors/{id}",
    params(("id" = String, Path, description = "the sensor's id")),
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the sensor", body = crate::model::SensorAnswer),
              (status = 400, description = "the id cannot be read (not UTF-8)", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 404, description = "no such sensor has reported", body = ErrorBody),
              (status = 503, description = "the history cannot be read now", body = ErrorBody),
              (status = 500, description = "a fault of the station's", body = ErrorBody)))]
async fn get_sensor(
    State(app): State<App>,
    id: Result<axum::extract::Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Response, ApiError> {
    let axum::extract::Path(id) = id.map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "bad_path",
            format!(
                "the sensor's id in the path cannot be read: {}",
                e.body_text()
            ),
        )
        .with_field("id")
    })?;
    let current = {
        let v = view(&app);
        match v.sensors.get(&id) {
            Some(s) => Some((
                located_value(&id, s, v.settings_version),
                s.residuals.rows(),
                s.rays.clone(),
            )),
            None if v.waiting.contains_key(&id) => None,
            None => {
                return Err(ApiError::new(
                    StatusCode::NOT_FOUND,
                    "not_found",
                    format!("no sensor '{id}' has reported to this station"),
                )
                .with_field("id"));
            }
        }
    };
    let sensor = id.clone();
    let (history, refined) = read_db(&app, move |c| {
        Ok((
            db::history(c, &sensor)?,
            db::sensor_refinements(c, &sensor)?,
        ))
    })
    .await?;
    let refinements: Vec<Value> = refined
        .iter()
        .filter_map(|r| serde_json::from_str::<Value>(r).ok())
        .collect();
    let history: Vec<Value> = history
        .into_iter()
        .map(|e| {
            json!({
                "solved_ms": e.solved_ms,
                // Null for an estimate stored before the versions were kept.
                "settings_version": e.settings_version,
                "config": serde_json::from_str::<Value>(&e.config).unwrap_or(Value::Null),
                "record": serde_json::from_str::<Value>(&e.record).unwrap_or(Value::Null),
            })
        })
        .collect();
    let doc = match current {
        Some((mut v, residuals, rays)) => {
            if let Some(o) = v.as_object_mut() {
                o.insert("residuals".into(), json!(residuals));
                o.insert("rays".into(), json!(rays));
                o.insert("history".into(), json!(history));
                o.insert("refinements".into(), json!(refinements));
            }
            v
        }
        None => json!({
            "id": id,
            "status": "waiting",
            "n_waiting": view(&app).waiting.get(&id).copied().unwrap_or(0),
            "history": history,
            "refinements": refinements,
        }),
    };
    Ok(axum::Json(doc).into_response())
}

#[derive(serde::Deserialize, Default)]
struct GisQuery {
    rays: Option<bool>,
}

/// GeoJSON or KML of every sensor, as `senloc locate --format geojson|kml` writes it.
/// A GIS document of the solver's current state: the data set its latest pass solved from
/// and the view's estimates, so a request costs the document's writing, never a load of
/// the stored data (and a 409 is answered at once).
fn gis(
    app: &App,
    format: senloc_app::OutputFormat,
    rays: bool,
) -> Result<axum::body::Bytes, ApiError> {
    let current = app.shared.current.read().unwrap_or_else(|e| e.into_inner());
    let Some(cur) = current.as_ref() else {
        let why = view(app)
            .solve_error
            .clone()
            .unwrap_or_else(|| "nothing is loaded yet".to_string());
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "not_solvable",
            format!("the stored data cannot be loaded: {why}"),
        ));
    };
    let loaded = cur.live.loaded();
    let t0 = std::time::Instant::now();
    let mut done = senloc_app::Located::default();
    // Each located sensor's features as the solver made them with its estimate: the
    // document copies them (a thousand ellipses taken onto the earth would take 0.1 s).
    let mut made: Vec<Option<std::sync::Arc<senloc_io::gis::MadeFeatures>>> = Vec::new();
    // Those made here (their warnings changed since they were solved): kept for the next
    // documents, by sensor and estimate.
    let mut made_now = Vec::new();
    // The tracks' features as the solver made them (used where they have the points of
    // the data set's tracks).
    let tracks;
    let (config, key) = {
        let v = view(app);
        let key = crate::state::GisKey {
            solves: v.solves,
            settings_version: v.settings_version,
            kml: format == senloc_app::OutputFormat::Kml,
        };
        // Without rays a document is kept for the pass it shows (with them it grows with
        // the reports, and is made each time).
        if !rays {
            let cached = app.shared.gis.lock().unwrap_or_else(|e| e.into_inner());
            if let Some((_, doc)) = cached.iter().find(|(k, _)| *k == key) {
                return Ok(doc.clone());
            }
        }
        for s in &loaded.dataset.sensors {
            let Some(st) = v.sensors.get(&s.id) else {
                continue;
            };
            match &st.outcome {
                Outcome::Located(r) => {
                    let shown = r.rendered(station_hint);
                    let m = st.gis.clone().or_else(|| {
                        let m = loaded.frame.as_ref().and_then(|f| {
                            crate::state::gis_features(f, &shown, st.settings_version)
                        });
                        made_now.push((s.id.clone(), st.seq, m.clone()));
                        m
                    });
                    done.ok.push(shown);
                    made.push(m);
                }
                Outcome::Failed(f) => done.failed.push(f.clone()),
            }
        }
        done.wind = v.meta.as_ref().and_then(|m| m.wind.clone());
        tracks = v.gis_tracks.clone();
        (v.config.clone(), key)
    };
    let t_features = t0.elapsed();
    let settings = config.settings();
    let run = settings.run_meta(&cur.options);
    let made_refs: Vec<Option<&senloc_io::gis::MadeFeatures>> =
        made.iter().map(|m| m.as_deref()).collect();
    let track_refs: Vec<(&str, &senloc_io::gis::MadeFeatures)> =
        tracks.iter().map(|(n, m)| (n.as_str(), &**m)).collect();
    let doc = senloc_app::format_located_made(
        loaded,
        &done,
        format,
        rays,
        settings.sound_speed(),
        Some(&run),
        &senloc_app::MadeBefore {
            sensors: &made_refs,
            tracks: &track_refs,
        },
    )
    .map_err(|e| ApiError::new(StatusCode::CONFLICT, "no_origin", e.to_string()))?;
    let doc = axum::body::Bytes::from(doc);
    tracing::debug!(
        features_ms = t_features.as_secs_f64() * 1e3,
        made = made_now.len(),
        ms = t0.elapsed().as_secs_f64() * 1e3,
        "GIS document"
    );
    // No lock of the data set is held while the view's is taken to write.
    drop(current);
    if !made_now.is_empty() {
        let mut v = app.shared.view.write().unwrap_or_else(|e| e.into_inner());
        // A pass published since may have changed their warnings again.
        let same_pass = v.solves == key.solves;
        for (id, seq, m) in made_now.into_iter().filter(|_| same_pass) {
            if let Some(st) = v.sensors.get_mut(&id) {
                // Only onto the estimate they were made of, while it still has none.
                if st.seq == seq && st.gis.is_none() {
                    st.gis = m;
                }
            }
        }
    }
    if !rays {
        let mut cached = app.shared.gis.lock().unwrap_or_else(|e| e.into_inner());
        cached.retain(|(k, _)| {
            (k.solves, k.settings_version) == (key.solves, key.settings_version) && k.kml != key.kml
        });
        cached.push((key, doc.clone()));
    }
    Ok(doc)
}

async fn gis_response(
    app: App,
    format: senloc_app::OutputFormat,
    rays: bool,
    ctype: &'static str,
) -> Result<Response, ApiError> {
    let bytes = tokio::task::spawn_blocking(move || gis(&app, format, rays))
        .await
        .map_err(|e| {
            ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string())
        })??;
    Ok(([(header::CONTENT_TYPE, ctype)], bytes).into_response())
}

/// Every sensor as GeoJSON (`?rays=true` adds the bearing rays).
#[utoipa::path(get, path = "/v1/sensors.geojson",
    params(("rays" = Option<bool>, Query, description = "add each report's ray")),
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "a GeoJSON FeatureCollection, as `senloc locate --format geojson` writes it", content_type = "application/geo+json", body = crate::model::GisCollection),
              (status = 400, description = "a bad query parameter", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 409, description = "the data cannot be loaded, or has no origin on the earth", body = ErrorBody),
              (status = 500, description = "a fault of the station's", body = ErrorBody)))]
async fn get_geojson(
    State(app): State<App>,
    q: Result<Query<GisQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let q = query_of(q)?;
    gis_response(
        app,
        senloc_app::OutputFormat::Geojson,
        q.rays.unwrap_or(false),
        "application/geo+json",
    )
    .await
}

/// Every sensor as KML (`?rays=true` adds the bearing rays).
#[utoipa::path(get, path = "/v1/sensors.kml",
    params(("rays" = Option<bool>, Query, description = "add each report's ray")),
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "KML, as `senloc locate --format kml` writes it", content_type = "application/vnd.google-earth.kml+xml", body = String),
              (status = 400, description = "a bad query parameter", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 409, description = "the data cannot be loaded, or has no origin on the earth", body = ErrorBody),
              (status = 500, description = "a fault of the station's", body = ErrorBody)))]
async fn get_kml(
    State(app): State<App>,
    q: Result<Query<GisQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let q = query_of(q)?;
    gis_response(
        app,
        senloc_app::OutputFormat::Kml,
        q.rays.unwrap_or(false),
        "application/vnd.google-earth.kml+xml",
    )
    .await
}

/// What the map draws: each sensor's estimate, 95% ellipse, status and latest rays, and
/// each track, in local metres.
#[utoipa::path(get, path = "/v1/map",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "what the map draws", body = crate::model::MapAnswer),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn get_map(State(app): State<App>) -> Response {
    // Each track's last fix (time and place) and heading, from the data set the solver
    // holds; taken before the view's lock, as `gis` takes them.
    let ends: std::collections::HashMap<String, Value> = {
        let current = app.shared.current.read().unwrap_or_else(|e| e.into_inner());
        current
            .as_ref()
            .map(|c| {
                c.live
                    .loaded()
                    .dataset
                    .tracks
                    .iter()
                    .filter_map(|(name, t)| match t {
                        senloc_core::Track::Sampled(s) => {
                            let p = s.samples();
                            let last = p.last()?;
                            // The heading over the last fixes that moved (a logger at rest
                            // repeats its place).
                            let prev = p
                                .iter()
                                .rev()
                                .skip(1)
                                .find(|q| (q.x - last.x).hypot(q.y - last.y) > 0.5);
                            let heading = prev.map(|q| {
                                (last.x - q.x)
                                    .atan2(last.y - q.y)
                                    .to_degrees()
                                    .rem_euclid(360.0)
                            });
                            Some((
                                name.clone(),
                                json!({ "time": last.t, "x": last.x, "y": last.y,
                                        "heading_deg": heading, "n_points": p.len() }),
                            ))
                        }
                        senloc_core::Track::Leg(_) => None,
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    let received = app
        .received
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .clone();
    let geojson = on_earth(&app);
    let v = view(&app);
    let mut newest_solved: Option<i64> = None;
    let sensors: Vec<Value> = v
        .sensors
        .iter()
        .map(|(id, s)| (id, s, match &s.outcome {
            Outcome::Located(r) => json!({
                "id": id, "status": r.status, "x": r.x, "y": r.y, "lat": r.lat, "lon": r.lon,
                "bias_deg": r.bias_deg, "sd_bias_deg": r.sd_bias_deg, "sd_x": r.sd_x,
                "sd_y": r.sd_y, "n_reports": r.n_reports, "n_skipped": r.n_skipped,
                "n_waiting": s.n_waiting,
                "ellipse95": r.ellipse95, "warnings": notes(&r.warnings),
                "status_reasons": notes(&r.status_reasons), "rays": s.rays, "seq": s.seq,
            }),
            Outcome::Failed(f) => json!({
                "id": id, "status": "failed", "error": f.error, "n_reports": f.n_reports,
                "n_skipped": f.n_skipped, "n_waiting": s.n_waiting, "seq": s.seq,
            }),
        }))
        .map(|(id, s, mut m)| {
            newest_solved = newest_solved.max(Some(s.solved_ms));
            if let Some(o) = m.as_object_mut() {
                o.extend(freshness(s, v.settings_version));
                o.insert("solved_ms".into(), json!(s.solved_ms));
                o.insert("received_ms".into(), json!(received.get(id)));
                // The newest report the estimate rests on, in the data's own seconds.
                let last = s.rays.iter().map(|r| r.time).fold(f64::NAN, f64::max);
                o.insert("last_report_time".into(), json!(last.is_finite().then_some(last)));
            }
            m
        })
        .chain(v.waiting.iter().map(|(id, n)| {
            json!({ "id": id, "status": "waiting", "n_waiting": n,
                    "received_ms": received.get(id) })
        }))
        .collect();
    let tracks: Vec<Value> = v
        .tracks
        .iter()
        .map(|(t, p)| json!({ "target": t, "points": p, "last": ends.get(t) }))
        .collect();
    let tiles = match &app.mbtiles {
        Some(m) => json!({
            "url": "/v1/tiles/{z}/{x}/{y}", "min_zoom": m.min_zoom, "max_zoom": m.max_zoom,
            "bounds": m.bounds, "name": m.name,
        }),
        None => json!(app.tiles.as_deref().map(|u| json!({ "url": u }))),
    };
    axum::Json(json!({
        "sensors": sensors,
        "tracks": tracks,
        "tiles": app.mbtiles.as_ref().map_or_else(|| json!(app.tiles.as_deref()), |_| json!("/v1/tiles/{z}/{x}/{y}")),
        "base_layer": tiles,
        "origin": v.meta.as_ref().and_then(|m| m.origin.clone()),
        "time_epoch": v.meta.as_ref().and_then(|m| m.time_epoch.clone()),
        "settings_version": v.settings_version,
        "now_ms": db::now_ms(),
        "newest_solved_ms": newest_solved,
        "newest_received_ms": received.values().max(),
        "silent_after_s": SILENT_AFTER_S,
        "geojson": geojson,
        "solve_error": v.solve_error,
    }))
    .into_response()
}

/// The paths of the targets that have no GPS track: their waiting reports of the latest
/// window tracked with the located field (`senloc track`'s tracker), each path's points
/// with their 95% ellipses, its gaps and its age. No paths is an answer with the reason.
#[utoipa::path(get, path = "/v1/paths",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "every untracked target's path", body = crate::model::PathsAnswer),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn get_paths(State(app): State<App>) -> Response {
    let paths = view(&app).paths.clone();
    axum::Json(&paths.answer).into_response()
}

/// The paths as GeoJSON, as `senloc track --format geojson` writes them.
#[utoipa::path(get, path = "/v1/paths.geojson",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "a GeoJSON FeatureCollection of the paths, their gaps and ellipses", content_type = "application/geo+json", body = crate::model::PathsCollection),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 409, description = "the field has no origin on the earth", body = ErrorBody)))]
async fn get_paths_geojson(State(app): State<App>) -> Result<Response, ApiError> {
    let on_earth = on_earth(&app);
    let paths = view(&app).paths.clone();
    let bytes = match &paths.geojson {
        Some(b) => b.clone(),
        // No path, on a field on the earth: an empty collection.
        None if on_earth => {
            axum::body::Bytes::from_static(b"{\"type\":\"FeatureCollection\",\"features\":[]}")
        }
        None => {
            return Err(ApiError::new(
                StatusCode::CONFLICT,
                "no_origin",
                "the field has no place on the earth (no WGS84 track, no origin in the \
                 settings): GET /v1/paths gives the paths in local metres",
            ));
        }
    };
    Ok(([(header::CONTENT_TYPE, "application/geo+json")], bytes).into_response())
}

/// The latest refinement of the field from its traffic (`senloc station --refine-every`):
/// each located sensor that heard targets with no GPS track, solved jointly with their
/// paths as `senloc calibrate` solves them, against the estimate it started from (how far
/// it moved, its sd before and after). `seq` 0: none made yet, with the reason.
#[utoipa::path(get, path = "/v1/refinement",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the latest refinement", body = crate::model::RefinementAnswer),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn get_refinement(State(app): State<App>) -> Response {
    let (kept, every, attempt) = {
        let v = view(&app);
        (
            v.refinement.clone(),
            v.refine_every,
            v.refine_attempt.clone(),
        )
    };
    let mut a = (*kept).clone();
    a.refine_every_s = every.map(|d| d.as_secs_f64());
    if a.seq == 0 {
        a.reason = Some(match (&attempt, every) {
            (Some(t), _) => t.reason.clone(),
            (None, Some(d)) => format!(
                "no refinement yet: the station tries every {} s, once the data changed",
                d.as_secs_f64()
            ),
            (None, None) => "this station does not refine the field from its traffic: start \
                             it with --refine-every SECONDS"
                .into(),
        });
    }
    a.latest_attempt = attempt;
    axum::Json(a).into_response()
}

/// Reads the database on a blocking thread through the API's reader.
async fn read_db<T: Send + 'static>(
    app: &App,
    f: impl FnOnce(&rusqlite::Connection) -> Result<T, DbError> + Send + 'static,
) -> Result<T, ApiError> {
    let reader = app.reader.clone();
    tokio::task::spawn_blocking(move || {
        let c = reader.lock().unwrap_or_else(|e| e.into_inner());
        f(&c)
    })
    .await
    .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string()))?
    .map_err(db_error)
}

/// The refinements kept (the latest 50), newest first, each summed up: when, how many
/// sensors it refined, the median and largest move. `GET /v1/refinements/{seq}` gives one
/// whole.
#[utoipa::path(get, path = "/v1/refinements",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the refinements kept", body = crate::model::RefinementsAnswer),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 503, description = "the history cannot be read now", body = ErrorBody),
              (status = 500, description = "a fault of the station's", body = ErrorBody)))]
async fn get_refinements(State(app): State<App>) -> Result<Response, ApiError> {
    let every = view(&app).refine_every;
    let kept = read_db(&app, db::refinement_summaries).await?;
    Ok(axum::Json(crate::model::RefinementsAnswer {
        refine_every_s: every.map(|d| d.as_secs_f64()),
        refinements: kept
            .iter()
            .filter_map(|k| crate::refine::summary_of(k))
            .collect(),
    })
    .into_response())
}

/// One refinement kept, whole.
#[utoipa::path(get, path = "/v1/refinements/{seq}",
    params(("seq" = u64, Path, description = "the refinement's number (1, 2, ...)")),
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the refinement", body = crate::model::RefinementAnswer),
              (status = 400, description = "the number in the path is not one", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 404, description = "no such refinement is kept", body = ErrorBody),
              (status = 503, description = "the history cannot be read now", body = ErrorBody),
              (status = 500, description = "a fault of the station's", body = ErrorBody)))]
async fn get_refinement_kept(
    State(app): State<App>,
    seq: Result<axum::extract::Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Response, ApiError> {
    let bad = |what: String| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "bad_path",
            format!(
                "the refinement's number in the path: {what}: give 1, 2, ... (GET /v1/refinements lists those kept)"
            ),
        ).with_field("seq")
    };
    let axum::extract::Path(text) = seq.map_err(|e| bad(e.body_text()))?;
    let seq: u64 = text
        .parse()
        .map_err(|_| bad(format!("{text:?} is not a refinement's number")))?;
    let kept = read_db(&app, move |c| db::refinement(c, seq)).await?;
    match kept.and_then(|(k, sensors)| crate::refine::from_row(&k, &sensors)) {
        Some(a) => Ok(axum::Json(a).into_response()),
        None => Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!(
                "no refinement {seq} is kept (the latest {} are: GET /v1/refinements)",
                db::REFINEMENTS_KEPT
            ),
        )
        .with_field("seq")),
    }
}

/// A sensor whose newest report was stored longer ago than this (seconds) is shown as
/// "silent" on the map.
pub const SILENT_AFTER_S: u64 = 60;

/// Server-sent events: an `estimate` event (JSON: sensor, seq, status, x, y,
/// settings_version, resolving) each time a sensor's estimate changes, and for each
/// estimate that a `PUT /v1/config` leaves resolving; `paths` (JSON: seq, paths, targets,
/// reason) each time the untracked targets' paths change (`GET /v1/paths`); `refinement`
/// (JSON: seq, n_refined, vehicles, reason) each time the field is refined from its
/// traffic, or an attempt refined nothing (`GET /v1/refinement`); `lagged` when this client fell behind (refetch).
#[utoipa::path(get, path = "/v1/events",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the event stream", content_type = "text/event-stream", body = String),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn get_events(State(app): State<App>) -> Response {
    let rx = app.shared.events.subscribe();
    let closing = app.shared.closing.subscribe();
    let stream = futures_util::stream::unfold((rx, closing), |(mut rx, mut closing)| async move {
        use tokio::sync::broadcast::error::RecvError;
        let got = tokio::select! {
            r = rx.recv() => r,
            _ = closing.wait_for(|c| *c) => return None,
        };
        let ev = match got {
            Ok((name, data)) => Event::default().event(name).data(data),
            Err(RecvError::Lagged(n)) => Event::default().event("lagged").data(n.to_string()),
            Err(RecvError::Closed) => return None,
        };
        Some((Ok::<_, Infallible>(ev), (rx, closing)))
    });
    Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// The field's settings (a key left out takes its default).
#[utoipa::path(get, path = "/v1/config",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the settings", body = crate::config::ConfigSchema),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn get_config(State(app): State<App>) -> Response {
    axum::Json(view(&app).config.clone()).into_response()
}

/// An `estimate` event for every estimate solved with older settings than the current
/// ones, saying it is resolving.
fn resolving_events(v: &View) -> Vec<String> {
    v.sensors
        .iter()
        .filter(|(_, s)| s.settings_version < v.settings_version)
        .map(|(id, s)| {
            let (status, xy) = match &s.outcome {
                Outcome::Located(r) => (json!(r.status), Some([r.x, r.y])),
                Outcome::Failed(_) => (json!("failed"), None),
            };
            json!({
                "sensor": id,
                "seq": s.seq,
                "status": status,
                "x": xy.map(|p| p[0]),
                "y": xy.map(|p| p[1]),
                "settings_version": s.settings_version,
                "resolving": true,
            })
            .to_string()
        })
        .collect()
}

/// Replaces the field's settings, all of them: a key the body leaves out takes its
/// default, not its value before (there is no partial change). Answers every setting and
/// their new version; every sensor is solved again with them, and until its new estimate
/// comes, each estimate solved with older settings says it is `resolving`.
#[utoipa::path(put, path = "/v1/config", request_body = crate::config::ConfigSchema,
    security(("bearer" = []), ("token_query" = [])),
    responses((status = 200, description = "stored: every setting and their version", body = ConfigAnswer),
              (status = 400, description = "a bad body or setting: nothing stored", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one", body = ErrorBody),
              (status = 413, description = "the body is too large", body = ErrorBody),
              (status = 408, description = "the body came too slowly: nothing stored, the connection closed", body = ErrorBody),
              (status = 503, description = "the database cannot store data now: send again later", body = ErrorBody),
              (status = 500, description = "a fault of the station's: nothing of the request was stored", body = ErrorBody)))]
async fn put_config(State(app): State<App>, req: Request) -> Result<Response, ApiError> {
    let (_, bytes) = body_bytes(req).await?;
    let c = config_body(&bytes)?;
    let text = serde_json::to_string(&c).unwrap_or_default();
    let d = app.writer.write(Job::Config(text)).await?;
    let resolving = {
        let mut v = app.shared.view.write().unwrap_or_else(|e| e.into_inner());
        // Two PUTs may commit in one order and reach here in the other: the later
        // version wins, as it did in the database.
        if d.version > v.settings_version {
            v.config = c.clone();
            v.settings_version = d.version;
        }
        resolving_events(&v)
    };
    // A client that follows the events (the map) learns at once that every estimate
    // solved before is now resolving, not only when each new one comes.
    for e in resolving {
        let _ = app.shared.events.send(("estimate", e));
    }
    app.shared.poke(true);
    Ok(axum::Json(ConfigAnswer {
        settings_version: d.version,
        config: c,
    })
    .into_response())
}

/// Liveness and the solver's state: always open (no token).
#[utoipa::path(get, path = "/healthz", security(()),
    responses((status = 200, description = "the station is up", body = crate::model::Health)))]
async fn healthz(State(app): State<App>) -> Response {
    let v = view(&app);
    // The document's schema, filled: the answer cannot drift from it.
    axum::Json(crate::model::Health {
        ok: true,
        sensors: v.sensors.len(),
        waiting: v.waiting.len(),
        solves: v.solves,
        loads: v.loads,
        last_lag_ms: v.last_lag_ms,
        max_lag_ms: v.max_lag_ms,
        solve_error: v.solve_error.clone(),
        schema_version: db::SCHEMA_VERSION,
        connections: app.connections.open(),
        max_connections: app.connections.cap(),
        connections_evicted: app.connections.evicted(),
    })
    .into_response()
}

/// This document (OpenAPI 3.1).
#[utoipa::path(get, path = "/v1/openapi.json",
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the OpenAPI document", body = Object),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody)))]
async fn openapi() -> Response {
    axum::Json(ApiDoc::openapi()).into_response()
}

/// The live map (HTML with its script on the vendored Leaflet). Served without the token
/// (it holds no data): on a token station it asks for the token and sends it with every
/// request it makes.
#[utoipa::path(get, path = "/", security(()),
    responses((status = 200, description = "the map page", content_type = "text/html", body = String)))]
async fn map_page() -> Html<&'static str> {
    Html(crate::map::PAGE)
}

/// A file the map page loads (Leaflet, vendored; its licence; the icon), from the binary.
#[utoipa::path(get, path = "/assets/{name}", security(()),
    params(("name" = String, Path, description = "the file's name: leaflet.js, leaflet.css, leaflet-LICENSE.txt, favicon.svg")),
    responses((status = 200, description = "the file",
                  content((String = "text/javascript"), (String = "text/css"), (String = "text/plain"), (String = "image/svg+xml"))),
              (status = 404, description = "no such file", body = ErrorBody)))]
async fn get_asset(
    axum::extract::Path(name): axum::extract::Path<String>,
) -> Result<Response, ApiError> {
    let Some((ctype, body)) = crate::map::asset(&name) else {
        let names: Vec<&str> = crate::map::asset_names().collect();
        return Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!(
                "no file '{}' here: the files are {}",
                name.chars().take(80).collect::<String>(),
                names.join(", ")
            ),
        ));
    };
    Ok((
        [
            (header::CONTENT_TYPE, ctype),
            // The files change only with the binary.
            (header::CACHE_CONTROL, "public, max-age=3600"),
        ],
        body,
    )
        .into_response())
}

/// The page's icon (SVG).
#[utoipa::path(get, path = "/favicon.ico", security(()),
    responses((status = 200, description = "the icon", content_type = "image/svg+xml", body = String)))]
async fn favicon() -> Response {
    (
        [
            (header::CONTENT_TYPE, "image/svg+xml"),
            (header::CACHE_CONTROL, "public, max-age=3600"),
        ],
        crate::map::FAVICON,
    )
        .into_response()
}

/// One raster tile of the base layer from the station's MBTiles file (`--mbtiles`), in
/// XYZ numbering (`y` may end in the tiles' extension, `.png`).
#[utoipa::path(get, path = "/v1/tiles/{z}/{x}/{y}",
    params(("z" = u32, Path, description = "zoom"), ("x" = u64, Path, description = "column, from the west"),
           ("y" = String, Path, description = "row, from the north (an extension such as `.png` may follow)")),
    security(("bearer" = []), ("token_query" = []), ()),
    responses((status = 200, description = "the tile", content_type = "image/png", body = Vec<u8>),
              (status = 400, description = "a zoom, column or row out of range or not a number", body = ErrorBody),
              (status = 401, description = "no token, or the wrong one (reads need it unless the station's reads are public)", body = ErrorBody),
              (status = 404, description = "no tile there, or the station serves no tiles (no --mbtiles)", body = ErrorBody),
              (status = 500, description = "the file's tile cannot be read, or is too large", body = ErrorBody)))]
async fn get_tile(
    State(app): State<App>,
    axum::extract::Path((z, x, y)): axum::extract::Path<(String, String, String)>,
) -> Result<Response, ApiError> {
    let Some(m) = app.mbtiles.clone() else {
        return Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            "this station serves no tiles: start it with --mbtiles FILE",
        ));
    };
    let number = |field: &str, t: &str| {
        t.parse::<u64>().map_err(|_| {
            ApiError::new(
                StatusCode::BAD_REQUEST,
                "bad_path",
                format!(
                    "the tile's {field} '{}' is not a whole number",
                    t.chars().take(40).collect::<String>()
                ),
            )
            .with_field(field)
        })
    };
    let y = y.split_once('.').map_or(y.as_str(), |(n, _)| n);
    let (zn, xn, yn) = (number("z", &z)?, number("x", &x)?, number("y", y)?);
    let zn = u32::try_from(zn).unwrap_or(u32::MAX);
    let ctype = m.media_type;
    let got = tokio::task::spawn_blocking(move || m.tile(zn, xn, yn))
        .await
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string()))?;
    use crate::mbtiles::{MAX_TILE_BYTES, TileError};
    match got {
        Ok(bytes) => Ok(([(header::CONTENT_TYPE, ctype)], bytes).into_response()),
        Err(TileError::Bad(why)) => Err(ApiError::new(StatusCode::BAD_REQUEST, "bad_path", why)),
        Err(TileError::Missing) => Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("the MBTiles file has no tile {zn}/{xn}/{yn}"),
        )),
        Err(TileError::TooLarge(n)) => Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!(
                "the MBTiles file's tile {zn}/{xn}/{yn} is {n} bytes, more than the {MAX_TILE_BYTES} served"
            ),
        )),
        Err(TileError::Read(e)) => Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!("the MBTiles file cannot be read: {e}"),
        )),
    }
}

async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "not_found",
        "no such path in this API",
    )
}

/// The code of an error answer the HTTP layer made itself (a method the path does not
/// take, a body it refused), by its status.
fn code_of(status: StatusCode) -> &'static str {
    match status {
        StatusCode::METHOD_NOT_ALLOWED => "method_not_allowed",
        StatusCode::NOT_FOUND => "not_found",
        StatusCode::PAYLOAD_TOO_LARGE => "too_large",
        StatusCode::UNAUTHORIZED => "unauthorized",
        StatusCode::SERVICE_UNAVAILABLE => "unavailable",
        StatusCode::BAD_REQUEST => "bad_request",
        s if s.is_client_error() => code_of(StatusCode::BAD_REQUEST),
        _ => "internal",
    }
}

/// Every error is JSON: an answer of axum's own (a 405 with an empty body, a rejection in
/// plain text) is given an [`ErrorBody`] with its words, its headers (`Allow`) kept.
async fn json_errors(req: Request, next: Next) -> Response {
    let method = req.method().clone();
    let r = next.run(req).await;
    let status = r.status();
    let is_json = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|t| t.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return r;
    }
    let (mut parts, body) = r.into_parts();
    // axum's own bodies are a line; a longer one is not read.
    let text = axum::body::to_bytes(body, 4096)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    // The router adds the `Allow` header after this layer (it wraps each route's
    // handlers): the message points to it rather than naming the methods.
    let error = if status == StatusCode::METHOD_NOT_ALLOWED {
        format!("this path does not take {method}: the Allow header names the methods it takes")
    } else if text.is_empty() {
        status
            .canonical_reason()
            .unwrap_or("the request was refused")
            .to_string()
    } else {
        text
    };
    let e = ApiError::new(status, code_of(status), error).into_response();
    let (p, b) = e.into_parts();
    parts.headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    parts.headers.remove(header::CONTENT_LENGTH);
    for (k, v) in &p.headers {
        if k != header::CONTENT_TYPE {
            parts.headers.insert(k.clone(), v.clone());
        }
    }
    Response::from_parts(parts, b)
}

/// The security schemes: the bearer token, or the same token as `?token=` (for the map
/// page's links and its event stream, which cannot set a header).
struct Security;

impl utoipa::Modify for Security {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{ApiKey, ApiKeyValue, HttpAuthScheme, HttpBuilder};
        let c = doc.components.get_or_insert_with(Default::default);
        c.add_security_scheme(
            "bearer",
            utoipa::openapi::security::SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "the station's token (`--token`): every write needs it, and every \
                         read unless the station's reads are public",
                    ))
                    .build(),
            ),
        );
        c.add_security_scheme(
            "token_query",
            utoipa::openapi::security::SecurityScheme::ApiKey(ApiKey::Query(
                ApiKeyValue::with_description("token", "the same token, as `?token=`"),
            )),
        );
    }
}

/// The OpenAPI document of the API.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "senloc station",
        description = "Live bearing reports in, every sensor's estimate out"
    ),
    paths(
        post_reports,
        post_tracks,
        get_sensors,
        get_sensor,
        get_geojson,
        get_kml,
        get_map,
        get_paths,
        get_paths_geojson,
        get_refinement,
        get_refinements,
        get_refinement_kept,
        get_events,
        get_config,
        put_config,
        healthz,
        openapi,
        map_page,
        get_asset,
        favicon,
        get_tile
    ),
    modifiers(&Security),
    components(schemas(
        ReportBatch,
        ReportIn,
        TrackIn,
        PointIn,
        crate::model::TimeIn,
        WriteAck,
        ErrorBody,
        crate::model::ErrorCode,
        ConfigAnswer,
        crate::model::SensorsAnswer,
        crate::model::SensorAnswer,
        crate::model::Estimate,
        crate::model::GisCollection,
        crate::model::GisCollectionType,
        crate::model::GisFeature,
        crate::model::GisFeatureType,
        crate::model::GisKind,
        crate::model::GisProperties,
        crate::model::EstimateStatus,
        crate::model::EstimateStation,
        crate::model::Waiting,
        crate::model::Residual,
        crate::model::PastEstimate,
        crate::model::MapAnswer,
        crate::model::MapSensor,
        crate::model::MapTrack,
        crate::model::MapTrackEnd,
        crate::model::MapBaseLayer,
        crate::model::Health,
        crate::model::PathsAnswer,
        crate::model::PathTrack,
        crate::model::PathPoint,
        crate::model::PathGap,
        crate::model::PathEllipse,
        crate::model::PathsCollection,
        crate::model::PathFeature,
        crate::model::RefinementAnswer,
        crate::model::RefinementLeftOut,
        crate::model::RefineAttempt,
        crate::model::RefinedSensor,
        crate::model::RefinedBump,
        crate::model::RefinementsAnswer,
        crate::model::RefinementSummary,
        crate::config::ConfigSchema,
        crate::config::MethodSchema,
        crate::config::LossSchema,
        crate::state::Ray
    ))
)]
pub struct ApiDoc;

/// One log line per request, at info.
async fn log(req: Request, next: Next) -> Response {
    let method = req.method().clone();
    let path = req.uri().path().to_string();
    let t0 = std::time::Instant::now();
    let r = next.run(req).await;
    tracing::info!(
        %method,
        path,
        status = r.status().as_u16(),
        ms = t0.elapsed().as_secs_f64() * 1e3,
        "request"
    );
    r
}

/// The router of the whole station.
pub fn router(app: App) -> Router {
    Router::new()
        .route("/", get(map_page))
        .route("/favicon.ico", get(favicon))
        .route("/assets/{name}", get(get_asset))
        .route("/v1/tiles/{z}/{x}/{y}", get(get_tile))
        .route("/healthz", get(healthz))
        .route("/v1/openapi.json", get(openapi))
        .route("/v1/reports", post(post_reports))
        .route("/v1/tracks", post(post_tracks))
        .route("/v1/sensors", get(get_sensors))
        .route("/v1/sensors.geojson", get(get_geojson))
        .route("/v1/sensors.kml", get(get_kml))
        .route("/v1/sensors/{id}", get(get_sensor))
        .route("/v1/map", get(get_map))
        .route("/v1/paths", get(get_paths))
        .route("/v1/paths.geojson", get(get_paths_geojson))
        .route("/v1/refinement", get(get_refinement))
        .route("/v1/refinements", get(get_refinements))
        .route("/v1/refinements/{seq}", get(get_refinement_kept))
        .route("/v1/events", get(get_events))
        .route("/v1/config", get(get_config).put(put_config))
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(
            app.clone(),
            crate::auth::auth,
        ))
        .layer(middleware::from_fn(json_errors))
        .layer(middleware::from_fn(log))
        .with_state(app)
}
