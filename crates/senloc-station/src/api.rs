//! The HTTP API under `/v1`, the health check, the map page and the access rules. Every
//! error is JSON ([`ErrorBody`]) saying what and where; a write is answered only after
//! its transaction committed.

use std::convert::Infallible;
use std::path::Path;
use std::sync::{Arc, Mutex};

use axum::Router;
use axum::extract::{Query, Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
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
    ErrorBody, MAX_BATCH_ROWS, MAX_BODY_BYTES, PointIn, ReportBatch, ReportIn, TrackIn, WriteAck,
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
}

/// An error answer.
#[derive(Debug)]
pub struct ApiError(pub StatusCode, pub ErrorBody);

impl ApiError {
    fn new(status: StatusCode, code: &str, error: impl Into<String>) -> ApiError {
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
        });
        a.1.row = e.row;
        a.1.field = Some(e.field.to_string());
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

/// Reads a body of at most [`MAX_BODY_BYTES`].
async fn body_bytes(req: Request) -> Result<(HeaderMap, axum::body::Bytes), ApiError> {
    let (parts, body) = req.into_parts();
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
    if batch.reports.len() > MAX_BATCH_ROWS {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_large",
            format!(
                "{} reports in one batch: at most {MAX_BATCH_ROWS}",
                batch.reports.len()
            ),
        ));
    }
    Ok(batch
        .reports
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
    c.validate().map_err(|e| {
        let mut a = ApiError::bad(e.to_string());
        a.1.field = Some(e.field.to_string());
        a
    })?;
    Ok(c)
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
    responses((status = 200, body = WriteAck), (status = 400, body = ErrorBody),
              (status = 409, body = ErrorBody), (status = 413, body = ErrorBody),
              (status = 503, body = ErrorBody)))]
async fn post_reports(State(app): State<App>, req: Request) -> Result<Response, ApiError> {
    let (_, bytes) = body_bytes(req).await?;
    let rows = reports_body(&bytes)?;
    let d = app.writer.write(Job::Reports(rows)).await?;
    Ok(ack(d).into_response())
}

#[derive(serde::Deserialize)]
struct TrackQuery {
    target: Option<String>,
}

/// Stores track points: JSON (`TrackIn`), or a GPX, NMEA or CSV file read by senloc's
/// readers (errors give the file's line). A track the file does not name takes the
/// `target` query parameter, else the name `1`.
#[utoipa::path(post, path = "/v1/tracks", request_body = TrackIn,
    params(("target" = Option<String>, Query, description = "the target of an unnamed uploaded track")),
    responses((status = 200, body = WriteAck), (status = 400, body = ErrorBody),
              (status = 409, body = ErrorBody), (status = 413, body = ErrorBody),
              (status = 503, body = ErrorBody)))]
async fn post_tracks(
    State(app): State<App>,
    Query(q): Query<TrackQuery>,
    req: Request,
) -> Result<Response, ApiError> {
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

fn located_value(id: &str, s: &SensorState) -> Value {
    let mut v = match &s.outcome {
        Outcome::Located(r) => serde_json::to_value(r.rendered(station_hint)),
        Outcome::Failed(f) => serde_json::to_value(f),
    }
    .unwrap_or_else(|_| json!({ "id": id }));
    if let Some(o) = v.as_object_mut() {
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
            Outcome::Located(_) => sensors.push(located_value(id, s)),
            Outcome::Failed(_) => failed.push(located_value(id, s)),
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
        if let Some(e) = &v.solve_error {
            o.insert("solve_error".into(), json!(e));
        }
    }
    doc
}

fn view(app: &App) -> std::sync::RwLockReadGuard<'_, View> {
    app.shared.view.read().unwrap_or_else(|e| e.into_inner())
}

/// The current estimate of every sensor, with the fields of `senloc locate` JSON.
#[utoipa::path(get, path = "/v1/sensors", responses((status = 200, body = Object)))]
async fn get_sensors(State(app): State<App>) -> Response {
    let doc = sensors_doc(&view(&app));
    axum::Json(doc).into_response()
}

/// One sensor: its estimate, each report's residual, and its past estimates.
#[utoipa::path(get, path = "/v1/sensors/{id}",
    params(("id" = String, Path, description = "the sensor's id")),
    responses((status = 200, body = Object), (status = 404, body = ErrorBody)))]
async fn get_sensor(
    State(app): State<App>,
    axum::extract::Path(id): axum::extract::Path<String>,
) -> Result<Response, ApiError> {
    let current = {
        let v = view(&app);
        match v.sensors.get(&id) {
            Some(s) => Some((located_value(&id, s), s.residuals.rows(), s.rays.clone())),
            None if v.waiting.contains_key(&id) => None,
            None => {
                let mut e = ApiError::new(
                    StatusCode::NOT_FOUND,
                    "not_found",
                    format!("no sensor '{id}' has reported to this station"),
                );
                e.1.field = Some("id".into());
                return Err(e);
            }
        }
    };
    let reader = app.reader.clone();
    let sensor = id.clone();
    let history = tokio::task::spawn_blocking(move || {
        let c = reader.lock().unwrap_or_else(|e| e.into_inner());
        db::history(&c, &sensor)
    })
    .await
    .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string()))?
    .map_err(db_error)?;
    let history: Vec<Value> = history
        .into_iter()
        .map(|(ms, config, record)| {
            json!({
                "solved_ms": ms,
                "config": serde_json::from_str::<Value>(&config).unwrap_or(Value::Null),
                "record": serde_json::from_str::<Value>(&record).unwrap_or(Value::Null),
            })
        })
        .collect();
    let doc = match current {
        Some((mut v, residuals, rays)) => {
            if let Some(o) = v.as_object_mut() {
                o.insert("residuals".into(), json!(residuals));
                o.insert("rays".into(), json!(rays));
                o.insert("history".into(), json!(history));
            }
            v
        }
        None => json!({
            "id": id,
            "status": "waiting",
            "n_waiting": view(&app).waiting.get(&id).copied().unwrap_or(0),
            "history": history,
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
fn gis(app: &App, format: senloc_app::OutputFormat, rays: bool) -> Result<Vec<u8>, ApiError> {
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
    let mut done = senloc_app::Located::default();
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
            match v.sensors.get(&s.id).map(|s| &s.outcome) {
                Some(Outcome::Located(r)) => done.ok.push(r.rendered(station_hint)),
                Some(Outcome::Failed(f)) => done.failed.push(f.clone()),
                None => {}
            }
        }
        done.wind = v.meta.as_ref().and_then(|m| m.wind.clone());
        (v.config.clone(), key)
    };
    let settings = config.settings();
    let run = settings.run_meta(&cur.options);
    let doc = senloc_app::format_located(
        loaded,
        &done,
        format,
        rays,
        settings.sound_speed(),
        Some(&run),
    )
    .map_err(|e| ApiError::new(StatusCode::CONFLICT, "no_origin", e.to_string()))?;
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
    responses((status = 200, body = Object), (status = 409, body = ErrorBody)))]
async fn get_geojson(
    State(app): State<App>,
    Query(q): Query<GisQuery>,
) -> Result<Response, ApiError> {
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
    responses((status = 200, body = String), (status = 409, body = ErrorBody)))]
async fn get_kml(State(app): State<App>, Query(q): Query<GisQuery>) -> Result<Response, ApiError> {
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
#[utoipa::path(get, path = "/v1/map", responses((status = 200, body = Object)))]
async fn get_map(State(app): State<App>) -> Response {
    let v = view(&app);
    let sensors: Vec<Value> = v
        .sensors
        .iter()
        .map(|(id, s)| match &s.outcome {
            Outcome::Located(r) => json!({
                "id": id, "status": r.status, "x": r.x, "y": r.y, "lat": r.lat, "lon": r.lon,
                "bias_deg": r.bias_deg, "n_reports": r.n_reports, "n_waiting": s.n_waiting,
                "ellipse95": r.ellipse95, "warnings": notes(&r.warnings),
                "status_reasons": notes(&r.status_reasons), "rays": s.rays, "seq": s.seq,
            }),
            Outcome::Failed(f) => json!({
                "id": id, "status": "failed", "error": f.error, "n_reports": f.n_reports,
                "n_waiting": s.n_waiting, "seq": s.seq,
            }),
        })
        .chain(
            v.waiting
                .iter()
                .map(|(id, n)| json!({ "id": id, "status": "waiting", "n_waiting": n })),
        )
        .collect();
    let tracks: Vec<Value> = v
        .tracks
        .iter()
        .map(|(t, p)| json!({ "target": t, "points": p }))
        .collect();
    axum::Json(json!({
        "sensors": sensors,
        "tracks": tracks,
        "tiles": app.tiles.as_deref(),
        "origin": v.meta.as_ref().and_then(|m| m.origin.clone()),
    }))
    .into_response()
}

/// Server-sent events: an `estimate` event (JSON: sensor, seq, status, x, y) each time a
/// sensor's estimate changes; `lagged` when this client fell behind (refetch).
#[utoipa::path(get, path = "/v1/events", responses((status = 200, content_type = "text/event-stream", body = String)))]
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
            Ok(data) => Event::default().event("estimate").data(data),
            Err(RecvError::Lagged(n)) => Event::default().event("lagged").data(n.to_string()),
            Err(RecvError::Closed) => return None,
        };
        Some((Ok::<_, Infallible>(ev), (rx, closing)))
    });
    Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// The field's settings.
#[utoipa::path(get, path = "/v1/config", responses((status = 200, body = crate::config::ConfigSchema)))]
async fn get_config(State(app): State<App>) -> Response {
    axum::Json(view(&app).config.clone()).into_response()
}

/// Replaces the field's settings; every sensor is solved again with them, and each
/// estimate records the settings it was solved with.
#[utoipa::path(put, path = "/v1/config", request_body = crate::config::ConfigSchema,
    responses((status = 200, body = crate::config::ConfigSchema), (status = 400, body = ErrorBody),
              (status = 503, body = ErrorBody)))]
async fn put_config(State(app): State<App>, req: Request) -> Result<Response, ApiError> {
    let (_, bytes) = body_bytes(req).await?;
    let c = config_body(&bytes)?;
    let text = serde_json::to_string(&c).unwrap_or_default();
    app.writer
        .write(Job::Setting("config".into(), text))
        .await?;
    app.shared
        .view
        .write()
        .unwrap_or_else(|e| e.into_inner())
        .config = c.clone();
    app.shared.poke(true);
    Ok(axum::Json(c).into_response())
}

/// Liveness and the solver's state: always open (no token).
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = Object)))]
async fn healthz(State(app): State<App>) -> Response {
    let v = view(&app);
    axum::Json(json!({
        "ok": true,
        "sensors": v.sensors.len(),
        "waiting": v.waiting.len(),
        "solves": v.solves,
        "loads": v.loads,
        "last_lag_ms": v.last_lag_ms,
        "max_lag_ms": v.max_lag_ms,
        "solve_error": v.solve_error,
        "schema_version": db::SCHEMA_VERSION,
    }))
    .into_response()
}

async fn openapi() -> Response {
    axum::Json(ApiDoc::openapi()).into_response()
}

async fn map_page() -> Html<&'static str> {
    Html(crate::map::PAGE)
}

async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "not_found",
        "no such path in this API",
    )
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
        get_events,
        get_config,
        put_config,
        healthz
    ),
    components(schemas(
        ReportBatch,
        ReportIn,
        TrackIn,
        PointIn,
        WriteAck,
        ErrorBody,
        crate::config::ConfigSchema,
        crate::config::MethodSchema,
        crate::config::LossSchema,
        crate::state::Ray
    ))
)]
pub struct ApiDoc;

/// Byte strings equal, in time that depends on their lengths only.
pub fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    let mut diff = a.len() ^ b.len();
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= usize::from(x ^ y);
    }
    diff == 0
}

/// The token a request carries: `Authorization: Bearer T`, or `?token=T` (for the map
/// page's links and EventSource, which cannot set headers).
fn token_of(req: &Request) -> Option<String> {
    if let Some(h) = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
    {
        return h.strip_prefix("Bearer ").map(|t| t.trim().to_string());
    }
    req.uri().query().and_then(|q| {
        q.split('&')
            .find_map(|kv| kv.strip_prefix("token=").map(str::to_string))
    })
}

async fn auth(State(app): State<App>, req: Request, next: Next) -> Response {
    let Some(token) = app.token.as_deref() else {
        return next.run(req).await;
    };
    let write = !matches!(*req.method(), Method::GET | Method::HEAD);
    if req.uri().path() == "/healthz" || (!write && app.public_read) {
        return next.run(req).await;
    }
    match token_of(&req) {
        Some(t) if constant_time_eq(t.as_bytes(), token.as_bytes()) => next.run(req).await,
        _ => ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            if write {
                "this station takes writes with its token only: send Authorization: Bearer TOKEN"
            } else {
                "this station's reads need its token: send Authorization: Bearer TOKEN, or \
                 ?token=TOKEN"
            },
        )
        .into_response(),
    }
}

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
        .route("/healthz", get(healthz))
        .route("/v1/openapi.json", get(openapi))
        .route("/v1/reports", post(post_reports))
        .route("/v1/tracks", post(post_tracks))
        .route("/v1/sensors", get(get_sensors))
        .route("/v1/sensors.geojson", get(get_geojson))
        .route("/v1/sensors.kml", get(get_kml))
        .route("/v1/sensors/{id}", get(get_sensor))
        .route("/v1/map", get(get_map))
        .route("/v1/events", get(get_events))
        .route("/v1/config", get(get_config).put(put_config))
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(app.clone(), auth))
        .layer(middleware::from_fn(log))
        .with_state(app)
}
