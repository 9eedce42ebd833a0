//! The station's SQLite database: its schema and versioned migrations, the rows it keeps
//! (reports, track points, the settings, the history of estimates) and the queries on them.
//!
//! The database is opened in WAL mode with `synchronous=FULL`: a transaction that has
//! committed is on the disk, so a report acknowledged after its commit survives a crash
//! or a power cut. The schema's version is the highest row of `schema_migrations`; each
//! migration runs in its own transaction, so a crash in one leaves the older version.

use rusqlite::{Connection, ErrorCode, OptionalExtension, params};
use std::path::Path;

/// The schema version this build writes; an older database is migrated up to it.
pub const SCHEMA_VERSION: u32 = 4;

/// The migrations, in order: (version, SQL).
const MIGRATIONS: &[(u32, &str)] = &[
    (
        1,
        "CREATE TABLE reports (
            id INTEGER PRIMARY KEY,
            sensor TEXT NOT NULL,
            target TEXT NOT NULL,
            tkey TEXT NOT NULL,
            t_s REAL,
            t_ns INTEGER,
            bearing REAL NOT NULL,
            weight REAL NOT NULL,
            sigma REAL,
            snr REAL,
            received_ms INTEGER NOT NULL
        );
        CREATE UNIQUE INDEX reports_key ON reports(sensor, target, tkey);
        CREATE TABLE track_points (
            id INTEGER PRIMARY KEY,
            target TEXT NOT NULL,
            tkey TEXT NOT NULL,
            t_s REAL,
            t_ns INTEGER,
            x REAL, y REAL, z REAL,
            lat REAL, lon REAL, alt REAL,
            hdop REAL
        );
        CREATE UNIQUE INDEX track_key ON track_points(target, tkey);
        CREATE TABLE settings (key TEXT PRIMARY KEY, value TEXT NOT NULL);",
    ),
    (
        2,
        "CREATE TABLE estimates (
            id INTEGER PRIMARY KEY,
            sensor TEXT NOT NULL,
            solved_ms INTEGER NOT NULL,
            config TEXT NOT NULL,
            record TEXT NOT NULL
        );
        CREATE INDEX estimates_sensor ON estimates(sensor, id);",
    ),
    // The settings version each estimate was solved with; the rows of older builds have
    // none (null).
    (
        3,
        "ALTER TABLE estimates ADD COLUMN settings_version INTEGER;",
    ),
    // The refinements from traffic (`--refine-every`): each run's summary, and each
    // sensor it refined, by sensor for a sensor's history.
    (
        4,
        "CREATE TABLE refinements (
            id INTEGER PRIMARY KEY,
            made_ms INTEGER NOT NULL,
            summary TEXT NOT NULL
        );
        CREATE TABLE refined (
            refinement INTEGER NOT NULL,
            sensor TEXT NOT NULL,
            record TEXT NOT NULL
        );
        CREATE INDEX refined_run ON refined(refinement);
        CREATE INDEX refined_sensor ON refined(sensor, refinement);",
    ),
];

/// How many past estimates of each sensor are kept (older ones are deleted as new ones
/// come), so that the history stays bounded however long the station runs.
pub const HISTORY_KEPT: usize = 50;

/// A database error, sorted by what the client can do about it.
#[derive(Debug, thiserror::Error)]
pub enum DbError {
    /// The database cannot take writes now: a full disk, a read-only file, an I/O error.
    /// Nothing was written; the client may retry later.
    #[error("the database cannot store data now: {0}")]
    Unavailable(String),
    /// Anything else (a bug, a corrupt file).
    #[error("database error: {0}")]
    Other(String),
}

impl From<rusqlite::Error> for DbError {
    fn from(e: rusqlite::Error) -> Self {
        let unavailable = matches!(
            e.sqlite_error_code(),
            Some(
                ErrorCode::DiskFull
                    | ErrorCode::ReadOnly
                    | ErrorCode::CannotOpen
                    | ErrorCode::SystemIoFailure
                    | ErrorCode::DatabaseBusy
                    | ErrorCode::DatabaseLocked
                    | ErrorCode::PermissionDenied
            )
        );
        let text = match e.sqlite_error_code() {
            Some(ErrorCode::DiskFull) => format!("the disk is full ({e})"),
            Some(ErrorCode::ReadOnly) => format!("the database file is read-only ({e})"),
            _ => e.to_string(),
        };
        if unavailable {
            DbError::Unavailable(text)
        } else {
            DbError::Other(text)
        }
    }
}

/// A time as the station keeps it: seconds in the inputs' own epoch, or a UTC instant
/// (nanoseconds since 1970). One station holds one kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Time {
    Seconds(f64),
    UtcNs(i64),
}

impl Time {
    /// The text that makes (sensor, target, time) unique: exact, so that a resent report
    /// matches its first copy bit for bit.
    pub fn key(self) -> String {
        match self {
            // -0 and 0 are one time.
            Time::Seconds(s) => format!("s{}", if s == 0.0 { 0.0 } else { s }),
            Time::UtcNs(n) => format!("u{n}"),
        }
    }
    /// The kind's name, as the settings table keeps it.
    pub fn kind(self) -> &'static str {
        match self {
            Time::Seconds(_) => "seconds",
            Time::UtcNs(_) => "utc",
        }
    }
    /// An order within one kind (seconds, or nanoseconds as f64 for comparisons only).
    pub fn order(self) -> f64 {
        match self {
            Time::Seconds(s) => s,
            Time::UtcNs(n) => n as f64,
        }
    }
    fn columns(self) -> (Option<f64>, Option<i64>) {
        match self {
            Time::Seconds(s) => (Some(s), None),
            Time::UtcNs(n) => (None, Some(n)),
        }
    }
    fn from_columns(s: Option<f64>, n: Option<i64>) -> Time {
        match (s, n) {
            (_, Some(n)) => Time::UtcNs(n),
            (s, None) => Time::Seconds(s.unwrap_or(0.0)),
        }
    }
}

/// One report, as posted.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub sensor: String,
    /// Empty when the report names no target.
    pub target: String,
    pub time: Time,
    pub bearing_deg: f64,
    pub weight: f64,
    pub sigma_deg: Option<f64>,
    pub snr: Option<f64>,
}

/// A stored report with its row id and the time it was received (ms since 1970).
#[derive(Debug, Clone, PartialEq)]
pub struct StoredReport {
    pub id: i64,
    pub received_ms: i64,
    pub report: Report,
}

/// Where a track point is: local metres or WGS84, as the track readers give it (one type,
/// so a file's point is kept and written back without a conversion).
pub use senloc_io::SamplePos as Pos;

/// One fix of a target's track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    pub time: Time,
    pub pos: Pos,
    pub hdop: Option<f64>,
}

/// A stored track point.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredPoint {
    pub id: i64,
    pub target: String,
    pub point: TrackPoint,
}

/// A batch row the database refuses for what it is (not for the state of the disk).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct RowError {
    /// The row of the batch (0-based), where the error is one row's.
    pub row: Option<usize>,
    pub field: &'static str,
    pub message: String,
}

/// Why a write did not happen.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error(transparent)]
    Row(#[from] RowError),
    /// A report with the sensor, target and time of one stored but other values, or a
    /// track point at a stored one's target and time elsewhere: a resend must be the same,
    /// and which of two is right is not for the station to guess.
    #[error("{0}")]
    Conflict(RowError),
    #[error(transparent)]
    Db(#[from] DbError),
}

impl From<rusqlite::Error> for WriteError {
    fn from(e: rusqlite::Error) -> Self {
        WriteError::Db(e.into())
    }
}

/// Opens (creating it if missing) the database at `path` and migrates it to
/// [`SCHEMA_VERSION`].
pub fn open(path: &Path) -> Result<Connection, DbError> {
    let conn = open_unmigrated(path)?;
    migrate_to(&conn, SCHEMA_VERSION)?;
    Ok(conn)
}

/// Opens the database with the station's pragmas, as it is.
pub fn open_unmigrated(path: &Path) -> Result<Connection, DbError> {
    let conn = Connection::open(path)?;
    conn.busy_timeout(std::time::Duration::from_secs(5))?;
    // journal_mode answers with the mode set; a read-only file keeps its own.
    let _mode: String = conn.query_row("PRAGMA journal_mode=WAL", [], |r| r.get(0))?;
    conn.execute_batch("PRAGMA synchronous=FULL;")?;
    Ok(conn)
}

/// Opens an existing database read-only, as SQLite opens a file it may not write.
pub fn open_read_only(path: &Path) -> Result<Connection, DbError> {
    let conn = Connection::open_with_flags(
        path,
        rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )?;
    conn.busy_timeout(std::time::Duration::from_secs(5))?;
    Ok(conn)
}

/// The schema version of a database (0: empty).
pub fn schema_version(conn: &Connection) -> Result<u32, DbError> {
    conn.execute_batch(
        "CREATE TABLE IF NOT EXISTS schema_migrations (
            version INTEGER PRIMARY KEY, applied_ms INTEGER NOT NULL)",
    )?;
    let v: Option<u32> = conn.query_row("SELECT MAX(version) FROM schema_migrations", [], |r| {
        r.get(0)
    })?;
    Ok(v.unwrap_or(0))
}

/// Applies the migrations above the database's version up to `target`, each in its own
/// transaction. A database newer than this build is refused.
pub fn migrate_to(conn: &Connection, target: u32) -> Result<(), DbError> {
    let have = schema_version(conn)?;
    if have > SCHEMA_VERSION {
        return Err(DbError::Other(format!(
            "the database has schema version {have}, newer than this senloc's \
             {SCHEMA_VERSION}: use a newer senloc"
        )));
    }
    for (v, sql) in MIGRATIONS {
        if *v <= have || *v > target {
            continue;
        }
        conn.execute_batch("BEGIN IMMEDIATE")?;
        let r = conn.execute_batch(sql).and_then(|()| {
            conn.execute(
                "INSERT INTO schema_migrations (version, applied_ms) VALUES (?1, ?2)",
                params![v, now_ms()],
            )
        });
        match r {
            Ok(_) => conn.execute_batch("COMMIT")?,
            Err(e) => {
                let _ = conn.execute_batch("ROLLBACK");
                return Err(e.into());
            }
        }
    }
    Ok(())
}

/// Milliseconds since 1970 on the station's clock.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

/// A value of the settings table.
pub fn setting(conn: &Connection, key: &str) -> Result<Option<String>, DbError> {
    Ok(conn
        .query_row("SELECT value FROM settings WHERE key = ?1", [key], |r| {
            r.get(0)
        })
        .optional()?)
}

/// Sets a value of the settings table.
pub fn set_setting(tx: &Connection, key: &str, value: &str) -> Result<(), DbError> {
    tx.execute(
        "INSERT INTO settings (key, value) VALUES (?1, ?2)
         ON CONFLICT(key) DO UPDATE SET value = excluded.value",
        params![key, value],
    )?;
    Ok(())
}

/// The settings table's key of the frame's origin the station keeps when its settings give
/// none (`[lat, lon, ground altitude]`, JSON).
const PINNED_ORIGIN: &str = "pinned_origin";

/// The origin the station keeps when its settings give none: that of the first whole load
/// with a frame (`[lat, lon, ground altitude]`), so that a GPS track that grows does not
/// move it, and a restart and an export use the same.
pub fn pinned_origin(conn: &Connection) -> Result<Option<[f64; 3]>, DbError> {
    Ok(setting(conn, PINNED_ORIGIN)?.and_then(|t| serde_json::from_str(&t).ok()))
}

/// Keeps the origin (see [`pinned_origin`]).
pub fn set_pinned_origin(conn: &Connection, origin: [f64; 3]) -> Result<(), DbError> {
    let text = serde_json::to_string(&origin).map_err(|e| DbError::Other(e.to_string()))?;
    set_setting(conn, PINNED_ORIGIN, &text)
}

/// The kind of time a station keeps, and whether its stored data decided it (else the
/// first row of the batch being written did).
type TimeKind = Option<(String, bool)>;

/// Checks that a time is of the station's kind (the first time stored decides), and
/// records the kind when it is the first.
fn check_time_kind(
    tx: &Connection,
    t: Time,
    row: Option<usize>,
    kind: &mut TimeKind,
) -> Result<(), WriteError> {
    if kind.is_none() {
        *kind = setting(tx, "time_kind")?.map(|k| (k, true));
    }
    match kind {
        Some((k, _)) if k == t.kind() => Ok(()),
        Some((k, stored)) => Err(RowError {
            row,
            field: "time",
            message: if *stored {
                format!(
                    "this station's times are {k} (the first data stored decided): a time in \
                     {} cannot be put beside them",
                    t.kind()
                )
            } else {
                format!(
                    "this batch's first time is in {k}, and a station keeps one kind of time: \
                     a time in {} cannot be put beside it",
                    t.kind()
                )
            },
        }
        .into()),
        None => {
            set_setting(tx, "time_kind", t.kind())?;
            *kind = Some((t.kind().to_string(), false));
            Ok(())
        }
    }
}

/// Whether two reports of one sensor, target and time say the same (a resend).
pub fn same_report(a: &Report, b: &Report) -> bool {
    differing_field(a, b).is_none()
}

/// The first value in which two reports of one key differ, by its name in a batch's rows
/// (`bearing`, `weight`, `sigma`, `snr`); `None` when they are the same report.
pub fn differing_field(a: &Report, b: &Report) -> Option<&'static str> {
    [
        ("bearing", a.bearing_deg == b.bearing_deg),
        ("weight", a.weight == b.weight),
        ("sigma", a.sigma_deg == b.sigma_deg),
        ("snr", a.snr == b.snr),
    ]
    .into_iter()
    .find_map(|(field, same)| (!same).then_some(field))
}

/// The report stored for a sensor, target and time, if any.
pub fn stored_report(
    tx: &Connection,
    sensor: &str,
    target: &str,
    time: Time,
) -> Result<Option<Report>, DbError> {
    Ok(stored_report_row(tx, sensor, target, time)?.map(|(_, r)| r))
}

/// [`stored_report`] with its row id.
fn stored_report_row(
    tx: &Connection,
    sensor: &str,
    target: &str,
    time: Time,
) -> Result<Option<(i64, Report)>, DbError> {
    let mut stmt = tx.prepare_cached(
        "SELECT id, bearing, weight, sigma, snr FROM reports
         WHERE sensor = ?1 AND target = ?2 AND tkey = ?3",
    )?;
    Ok(stmt
        .query_row(params![sensor, target, time.key()], |r| {
            Ok((
                r.get(0)?,
                Report {
                    sensor: sensor.to_string(),
                    target: target.to_string(),
                    time,
                    bearing_deg: r.get(1)?,
                    weight: r.get(2)?,
                    sigma_deg: r.get(3)?,
                    snr: r.get(4)?,
                },
            ))
        })
        .optional()?)
}

/// Two values that differ, each rounded by `show` where that still tells them apart, else
/// written out whole (a bearing of 10.0001 against 10.0002 must not read as 10 against 10).
fn two_values(a: f64, b: f64, show: fn(f64) -> String) -> (String, String) {
    let (x, y) = (show(a), show(b));
    if x == y && a.to_bits() != b.to_bits() {
        (a.to_string(), b.to_string())
    } else {
        (x, y)
    }
}

/// What a report says, for a conflict's message: its bearing, and what else it gives.
fn report_values(r: &Report, other: &Report) -> String {
    use senloc_core::fmt::{degrees, number};
    let (b, _) = two_values(r.bearing_deg, other.bearing_deg, degrees);
    let (w, _) = two_values(r.weight, other.weight, number);
    let mut s = format!("bearing {b}, weight {w}");
    let opt = |v: Option<f64>, o: Option<f64>, show: fn(f64) -> String| match (v, o) {
        (Some(v), Some(o)) => two_values(v, o, show).0,
        (Some(v), None) => show(v),
        (None, _) => "none".into(),
    };
    if r.sigma_deg.is_some() || other.sigma_deg.is_some() {
        s.push_str(&format!(
            ", sigma {}",
            opt(r.sigma_deg, other.sigma_deg, degrees)
        ));
    }
    if r.snr.is_some() || other.snr.is_some() {
        s.push_str(&format!(", snr {}", opt(r.snr, other.snr, number)));
    }
    s
}

/// Inserts a batch of reports; a report already stored (same sensor, target and time)
/// with the same values is left as it is, and one with other values is a
/// [`WriteError::Conflict`] (the batch is refused) naming both: the stored one, or the
/// batch's earlier row. Returns (new, duplicate).
pub fn insert_reports(tx: &Connection, rows: &[Report]) -> Result<(usize, usize), WriteError> {
    let mut kind = None;
    let mut stmt = tx.prepare_cached(
        "INSERT OR IGNORE INTO reports
            (sensor, target, tkey, t_s, t_ns, bearing, weight, sigma, snr, received_ms)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
    )?;
    let now = now_ms();
    let mut new = 0;
    // The row ids this batch stored, with their rows: ids grow within a transaction, so
    // a report met again is the batch's own when its id is here (found by a search).
    let mut ours: Vec<(i64, usize)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        check_time_kind(tx, r.time, Some(i), &mut kind)?;
        let (s, n) = r.time.columns();
        let stored = stmt.execute(params![
            r.sensor,
            r.target,
            r.time.key(),
            s,
            n,
            r.bearing_deg,
            r.weight,
            r.sigma_deg,
            r.snr,
            now
        ])?;
        if stored > 0 {
            ours.push((tx.last_insert_rowid(), i));
        } else if let Some((id, there)) = stored_report_row(tx, &r.sensor, &r.target, r.time)? {
            // Only a report not stored anew pays for the look at the one there.
            if let Some(field) = differing_field(r, &there) {
                let whose = holder(batch_row(&ours, id), "a report");
                return Err(WriteError::Conflict(RowError {
                    row: Some(i),
                    field,
                    message: format!(
                        "sensor '{}'{} at this time: {whose} has {}, row {i} has {}: a resend \
                         must be the same report, and which of two is right is not for the \
                         station to guess",
                        r.sensor,
                        if r.target.is_empty() {
                            String::new()
                        } else {
                            format!(", target '{}',", r.target)
                        },
                        report_values(&there, r),
                        report_values(r, &there),
                    ),
                }));
            }
        }
        new += stored;
    }
    Ok((new, rows.len() - new))
}

/// A point's place for a message: metres to the millimetre, degrees to 1e-7 (1 cm), with
/// senloc's rounding (an absurd value in scientific notation).
fn pos_text(p: Pos) -> String {
    use senloc_core::fmt::rounded;
    match p {
        Pos::Local { x, y, z } => format!(
            "x {}, y {}, z {}",
            rounded(x, 3),
            rounded(y, 3),
            rounded(z, 3)
        ),
        Pos::Geodetic { lat, lon, alt } => match alt {
            Some(a) => format!(
                "lat {}, lon {}, alt {}",
                rounded(lat, 7),
                rounded(lon, 7),
                rounded(a, 3)
            ),
            None => format!("lat {}, lon {}", rounded(lat, 7), rounded(lon, 7)),
        },
    }
}

/// The point stored for a target at a time, if any, with its row id.
pub fn stored_point(
    tx: &Connection,
    target: &str,
    time: Time,
) -> Result<Option<(i64, TrackPoint)>, DbError> {
    let mut stmt = tx.prepare_cached(
        "SELECT x, y, z, lat, lon, alt, hdop, id FROM track_points
         WHERE target = ?1 AND tkey = ?2",
    )?;
    Ok(stmt
        .query_row(params![target, time.key()], |r| {
            let lat: Option<f64> = r.get(3)?;
            let pos = match lat {
                Some(lat) => Pos::Geodetic {
                    lat,
                    lon: r.get(4)?,
                    alt: r.get(5)?,
                },
                None => Pos::Local {
                    x: r.get(0)?,
                    y: r.get(1)?,
                    z: r.get(2)?,
                },
            };
            Ok((
                r.get(7)?,
                TrackPoint {
                    time,
                    pos,
                    hdop: r.get(6)?,
                },
            ))
        })
        .optional()?)
}

/// The row of this batch that stored row id `id`, if one did: `ours` holds the ids the
/// batch stored, in order (ids grow within a transaction), with their rows.
fn batch_row(ours: &[(i64, usize)], id: i64) -> Option<usize> {
    ours.binary_search_by_key(&id, |&(id, _)| id)
        .ok()
        .map(|k| ours[k].1)
}

/// Who holds a key a row contradicts: an earlier row of the batch, or the stored data
/// (`what`: a report, a point).
fn holder(earlier: Option<usize>, what: &str) -> String {
    match earlier {
        Some(j) => format!("row {j} of this batch"),
        None => format!("{what} stored before"),
    }
}

/// Inserts a target's track points; a point at a time already stored is left as it is
/// when it is the same, and one at another place is a [`WriteError::Conflict`]. A target's
/// points are all local or all WGS84. Returns (new, duplicate).
pub fn insert_points(
    tx: &Connection,
    target: &str,
    points: &[TrackPoint],
) -> Result<(usize, usize), WriteError> {
    let geodetic: Option<bool> = tx
        .query_row(
            "SELECT lat IS NOT NULL FROM track_points WHERE target = ?1 LIMIT 1",
            [target],
            |r| r.get(0),
        )
        .optional()?;
    let mut kind = None;
    let mut stmt = tx.prepare_cached(
        "INSERT OR IGNORE INTO track_points
            (target, tkey, t_s, t_ns, x, y, z, lat, lon, alt, hdop)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
    )?;
    let mut new = 0;
    // As in `insert_reports`: the ids this batch stored, to name an earlier row.
    let mut ours: Vec<(i64, usize)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        check_time_kind(tx, p.time, Some(i), &mut kind)?;
        let is_geo = matches!(p.pos, Pos::Geodetic { .. });
        if geodetic.is_some_and(|g| g != is_geo) {
            return Err(RowError {
                row: Some(i),
                field: "points",
                message: format!(
                    "target '{target}' has {} points stored: a target's track is all local x, \
                     y or all latitude, longitude",
                    if is_geo {
                        "local x, y"
                    } else {
                        "latitude, longitude"
                    }
                ),
            }
            .into());
        }
        let (s, n) = p.time.columns();
        let (x, y, z, lat, lon, alt) = match p.pos {
            Pos::Local { x, y, z } => (Some(x), Some(y), Some(z), None, None, None),
            Pos::Geodetic { lat, lon, alt } => (None, None, None, Some(lat), Some(lon), alt),
        };
        let stored = stmt.execute(params![
            target,
            p.time.key(),
            s,
            n,
            x,
            y,
            z,
            lat,
            lon,
            alt,
            p.hdop
        ])?;
        if stored > 0 {
            ours.push((tx.last_insert_rowid(), i));
        } else if let Some((id, there)) = stored_point(tx, target, p.time)? {
            // Only a point not stored anew pays for the look at the one there.
            if there.pos != p.pos || there.hdop != p.hdop {
                let hdop = |h: Option<f64>| {
                    h.map(|h| format!(", hdop {}", senloc_core::fmt::number(h)))
                        .unwrap_or_default()
                };
                return Err(WriteError::Conflict(RowError {
                    row: Some(i),
                    field: "points",
                    message: format!(
                        "target '{target}' at this time: {} is at {}{}, row {i} at {}{}: a \
                         resend must be the same point",
                        holder(batch_row(&ours, id), "a point"),
                        pos_text(there.pos),
                        hdop(there.hdop),
                        pos_text(p.pos),
                        hdop(p.hdop)
                    ),
                }));
            }
        }
        new += stored;
    }
    Ok((new, points.len() - new))
}

fn report_of(r: &rusqlite::Row<'_>) -> rusqlite::Result<StoredReport> {
    Ok(StoredReport {
        id: r.get(0)?,
        received_ms: r.get(9)?,
        report: Report {
            sensor: r.get(1)?,
            target: r.get(2)?,
            time: Time::from_columns(r.get(3)?, r.get(4)?),
            bearing_deg: r.get(5)?,
            weight: r.get(6)?,
            sigma_deg: r.get(7)?,
            snr: r.get(8)?,
        },
    })
}

/// The columns [`report_of`] reads, in its order.
const REPORT_COLUMNS: &str =
    "id, sensor, target, t_s, t_ns, bearing, weight, sigma, snr, received_ms";

/// The reports stored after row `after`, in the order they came, at most `limit`.
pub fn reports_after(
    conn: &Connection,
    after: i64,
    limit: usize,
) -> Result<Vec<StoredReport>, DbError> {
    let mut stmt = conn.prepare_cached(&format!(
        "SELECT {REPORT_COLUMNS} FROM reports WHERE id > ?1 ORDER BY id LIMIT ?2"
    ))?;
    let rows = stmt
        .query_map(params![after, limit as i64], report_of)?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// The reports stored after row `after` up to row `upto`, in the order they came, at most
/// `limit`: a whole load reads the stored reports a part at a time, up to where its pass
/// read.
pub fn reports_upto(
    conn: &Connection,
    after: i64,
    upto: i64,
    limit: usize,
) -> Result<Vec<StoredReport>, DbError> {
    let mut stmt = conn.prepare_cached(&format!(
        "SELECT {REPORT_COLUMNS} FROM reports WHERE id > ?1 AND id <= ?2 ORDER BY id LIMIT ?3"
    ))?;
    let rows = stmt
        .query_map(params![after, upto, limit as i64], report_of)?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// The track points stored after row `after`, at most `limit`.
pub fn points_after(
    conn: &Connection,
    after: i64,
    limit: usize,
) -> Result<Vec<StoredPoint>, DbError> {
    let mut stmt = conn.prepare_cached(
        "SELECT id, target, t_s, t_ns, x, y, z, lat, lon, alt, hdop
         FROM track_points WHERE id > ?1 ORDER BY id LIMIT ?2",
    )?;
    let rows = stmt
        .query_map(params![after, limit as i64], |r| {
            let lat: Option<f64> = r.get(7)?;
            let pos = match lat {
                Some(lat) => Pos::Geodetic {
                    lat,
                    lon: r.get(8)?,
                    alt: r.get(9)?,
                },
                None => Pos::Local {
                    x: r.get(4)?,
                    y: r.get(5)?,
                    z: r.get(6)?,
                },
            };
            Ok(StoredPoint {
                id: r.get(0)?,
                target: r.get(1)?,
                point: TrackPoint {
                    time: Time::from_columns(r.get(2)?, r.get(3)?),
                    pos,
                    hdop: r.get(10)?,
                },
            })
        })?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// One estimate to keep in the history.
#[derive(Debug, Clone)]
pub struct EstimateRow {
    pub sensor: String,
    pub solved_ms: i64,
    /// The settings it was solved with (JSON).
    pub config: String,
    /// The version of those settings (`View::settings_version` when it was solved).
    pub settings_version: u64,
    /// The record (JSON): the locate fields.
    pub record: String,
}

/// An estimate read back from the history.
#[derive(Debug, Clone, PartialEq)]
pub struct PastEstimate {
    pub sensor: String,
    pub solved_ms: i64,
    /// The version of the settings it was solved with; `None` for an estimate stored by a
    /// build before schema version 3, which did not keep it.
    pub settings_version: Option<u64>,
    /// The settings (JSON).
    pub config: String,
    /// The record (JSON).
    pub record: String,
}

fn past_estimate(r: &rusqlite::Row<'_>) -> rusqlite::Result<PastEstimate> {
    Ok(PastEstimate {
        sensor: r.get(0)?,
        solved_ms: r.get(1)?,
        // Stored as SQLite's integer (i64); a version is never negative.
        settings_version: r
            .get::<_, Option<i64>>(2)?
            .and_then(|v| u64::try_from(v).ok()),
        config: r.get(3)?,
        record: r.get(4)?,
    })
}

/// Appends estimates to the history, keeping the last [`HISTORY_KEPT`] of each sensor.
pub fn insert_estimates(tx: &Connection, rows: &[EstimateRow]) -> Result<(), DbError> {
    let mut ins = tx.prepare_cached(
        "INSERT INTO estimates (sensor, solved_ms, config, record, settings_version)
         VALUES (?1, ?2, ?3, ?4, ?5)",
    )?;
    let mut prune = tx.prepare_cached(
        "DELETE FROM estimates WHERE sensor = ?1 AND id <= (SELECT id FROM estimates
         WHERE sensor = ?1 ORDER BY id DESC LIMIT 1 OFFSET ?2)",
    )?;
    for r in rows {
        ins.execute(params![
            r.sensor,
            r.solved_ms,
            r.config,
            r.record,
            i64::try_from(r.settings_version).unwrap_or(i64::MAX)
        ])?;
        prune.execute(params![r.sensor, HISTORY_KEPT as i64])?;
    }
    Ok(())
}

/// How many refinements are kept (older ones and their sensors are deleted as new ones
/// come): the history of the traffic's refinements stays bounded however long the
/// station runs.
pub const REFINEMENTS_KEPT: usize = 50;

/// A refinement as the history keeps it: its number, when it was made, its answer
/// without the sensors (JSON), and each sensor's refined record (id, JSON).
#[derive(Debug, Clone)]
pub struct RefinementRow {
    pub seq: u64,
    pub made_ms: i64,
    pub summary: String,
    pub sensors: Vec<(String, String)>,
}

/// Stores a refinement, keeping the last [`REFINEMENTS_KEPT`].
pub fn insert_refinement(tx: &Connection, r: &RefinementRow) -> Result<(), DbError> {
    let seq = i64::try_from(r.seq).unwrap_or(i64::MAX);
    tx.execute(
        "INSERT OR REPLACE INTO refinements (id, made_ms, summary) VALUES (?1, ?2, ?3)",
        params![seq, r.made_ms, r.summary],
    )?;
    tx.execute("DELETE FROM refined WHERE refinement = ?1", params![seq])?;
    let mut ins =
        tx.prepare_cached("INSERT INTO refined (refinement, sensor, record) VALUES (?1, ?2, ?3)")?;
    for (id, rec) in &r.sensors {
        ins.execute(params![seq, id, rec])?;
    }
    let oldest = seq.saturating_sub(REFINEMENTS_KEPT as i64);
    tx.execute(
        "DELETE FROM refined WHERE refinement <= ?1",
        params![oldest],
    )?;
    tx.execute("DELETE FROM refinements WHERE id <= ?1", params![oldest])?;
    Ok(())
}

/// The number of the latest refinement stored (0: none).
pub fn last_refinement(conn: &Connection) -> Result<u64, DbError> {
    let n: Option<i64> = conn.query_row("SELECT MAX(id) FROM refinements", [], |r| r.get(0))?;
    Ok(n.and_then(|v| u64::try_from(v).ok()).unwrap_or(0))
}

/// The summaries (JSON) of the refinements kept, newest first.
pub fn refinement_summaries(conn: &Connection) -> Result<Vec<String>, DbError> {
    let mut stmt =
        conn.prepare_cached("SELECT summary FROM refinements ORDER BY id DESC LIMIT ?1")?;
    let rows = stmt
        .query_map(params![REFINEMENTS_KEPT as i64], |r| r.get(0))?
        .collect::<Result<Vec<String>, _>>()?;
    Ok(rows)
}

/// One refinement kept: its summary and its sensors' records (JSON, in id order);
/// `None` where it is not kept.
pub fn refinement(conn: &Connection, seq: u64) -> Result<Option<(String, Vec<String>)>, DbError> {
    let Ok(seq) = i64::try_from(seq) else {
        return Ok(None);
    };
    let summary: Option<String> = conn
        .query_row(
            "SELECT summary FROM refinements WHERE id = ?1",
            params![seq],
            |r| r.get(0),
        )
        .optional()?;
    let Some(summary) = summary else {
        return Ok(None);
    };
    let mut stmt =
        conn.prepare_cached("SELECT record FROM refined WHERE refinement = ?1 ORDER BY sensor")?;
    let sensors = stmt
        .query_map(params![seq], |r| r.get(0))?
        .collect::<Result<Vec<String>, _>>()?;
    Ok(Some((summary, sensors)))
}

/// A sensor's refined records (JSON), newest first.
pub fn sensor_refinements(conn: &Connection, sensor: &str) -> Result<Vec<String>, DbError> {
    let mut stmt = conn.prepare_cached(
        "SELECT record FROM refined WHERE sensor = ?1 ORDER BY refinement DESC LIMIT ?2",
    )?;
    let rows = stmt
        .query_map(params![sensor, REFINEMENTS_KEPT as i64], |r| r.get(0))?
        .collect::<Result<Vec<String>, _>>()?;
    Ok(rows)
}

/// Copies what the log holds into the database file as far as readers allow, without
/// waiting for them: (frames in the log, frames copied). Once every frame is copied, the
/// next transaction writes the log from its start again, so the log stays as large as
/// the writes between two checkpoints.
pub fn checkpoint(conn: &Connection) -> Result<(i64, i64), DbError> {
    let r = conn.query_row("PRAGMA wal_checkpoint(PASSIVE)", [], |r| {
        Ok((r.get(1)?, r.get(2)?))
    })?;
    Ok(r)
}

/// A sensor's past estimates, newest first.
pub fn history(conn: &Connection, sensor: &str) -> Result<Vec<PastEstimate>, DbError> {
    let mut stmt = conn.prepare_cached(
        "SELECT sensor, solved_ms, settings_version, config, record FROM estimates
         WHERE sensor = ?1 ORDER BY id DESC LIMIT ?2",
    )?;
    let rows = stmt
        .query_map(params![sensor, HISTORY_KEPT as i64], past_estimate)?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// The latest estimate of each sensor, by sensor.
pub fn latest_estimates(conn: &Connection) -> Result<Vec<PastEstimate>, DbError> {
    let mut stmt = conn.prepare(
        "SELECT sensor, solved_ms, settings_version, config, record FROM estimates
         WHERE id IN (SELECT MAX(id) FROM estimates GROUP BY sensor) ORDER BY sensor",
    )?;
    let rows = stmt
        .query_map([], past_estimate)?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows)
}

/// Copies the live database into `dest` with SQLite's online backup, in one step: one
/// read transaction, a snapshot of the log, which writers beside it do not disturb. (A
/// copy in steps starts again whenever another connection writes between two of them,
/// and beside a busy station never ends.) The copy is one consistent state, the one
/// committed when the step began.
pub fn backup(conn: &Connection, dest: &Path) -> Result<(), DbError> {
    use rusqlite::backup::StepResult;
    let mut out = Connection::open(dest)?;
    let b = rusqlite::backup::Backup::new(conn, &mut out)?;
    // Busy only while the step cannot begin its read (another connection recovering the
    // log, or the copy's own file locked): a few tries, then the error.
    for _ in 0..BACKUP_TRIES {
        match b.step(-1)? {
            StepResult::Done => return Ok(()),
            StepResult::More => {}
            StepResult::Busy | StepResult::Locked => {
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            _ => {}
        }
    }
    Err(DbError::Unavailable(format!(
        "the backup could not begin its read in {BACKUP_TRIES} tries (the database is \
         busy): try again"
    )))
}

/// Tries of a backup's one step while the database is busy (50 ms apart).
const BACKUP_TRIES: usize = 100;
