//! Operations on a station's database without the server: export of the reports, tracks
//! and estimates as the files `senloc locate` reads (so any answer can be derived again
//! offline), import of such files, and an online backup (SQLite's backup API, safe while
//! the station runs).

use senloc_io::write::{
    ReportCells, ReportColumns, ReportsCsvWriter, TrackColumns, TrackCsvWriter,
};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use rusqlite::TransactionBehavior;
use serde_json::{Value, json};

use crate::db::{self, DbError, Pos, StoredPoint, Time};
use senloc_io::{BadRow, BadRows};

/// Why an operation failed.
#[derive(Debug, thiserror::Error)]
pub enum OpError {
    #[error(transparent)]
    Db(#[from] DbError),
    /// An input file is bad (its message names the file and line).
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Io(String),
    /// Bad rows of the input files, every one.
    #[error("{0}")]
    Bad(BadInput),
}

/// What an export wrote.
#[derive(Debug, Clone, Default)]
pub struct Exported {
    pub reports: usize,
    pub track_files: Vec<PathBuf>,
    pub estimates: usize,
    pub files: Vec<PathBuf>,
    /// Files of the folder that were there before and are now replaced (with `force`).
    pub replaced: Vec<PathBuf>,
    /// `track-*.csv` files of the folder this export did not write (an earlier export's):
    /// a `--track out/track-*.csv` would take them too.
    pub stale: Vec<PathBuf>,
    /// Targets whose track the station leaves out of its solve, and so the export too.
    pub left_out: Vec<LeftOut>,
}

/// A target whose track has too few points for the station's solve
/// ([`crate::state::track_is_solved`]): the export writes no track file for it, since
/// `senloc locate` would refuse the track.
#[derive(Debug, Clone, PartialEq)]
pub struct LeftOut {
    pub target: String,
    /// The points of its track.
    pub points: usize,
    /// The reports that name it, which wait for its track.
    pub reports: usize,
}

impl std::fmt::Display for LeftOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "target '{}': its track has {} point(s), and a track needs at least {}, so the \
             station solves without it; its {} report(s) wait for its track",
            self.target,
            self.points,
            crate::state::MIN_TRACK_POINTS,
            self.reports
        )
    }
}

/// The database's own files beside it (SQLite's write-ahead log and shared memory), which
/// no output may replace.
fn database_files(db_path: &Path) -> Vec<(String, PathBuf)> {
    let mut out = vec![("--db".to_string(), db_path.to_path_buf())];
    for suffix in ["-wal", "-shm", "-journal"] {
        let mut name = db_path.as_os_str().to_os_string();
        name.push(suffix);
        out.push((format!("the database's {suffix} file"), PathBuf::from(name)));
    }
    out
}

/// Refuses outputs over the database (or its log files) or over each other, and, without
/// `force`, over files already in the folder; returns the files that will be replaced.
fn check_export_outputs(
    db_path: &Path,
    out: &Path,
    outputs: &[PathBuf],
    force: bool,
) -> Result<Vec<PathBuf>, OpError> {
    let inputs = database_files(db_path);
    let inputs: Vec<(&str, &Path)> = inputs
        .iter()
        .map(|(w, p)| (w.as_str(), p.as_path()))
        .collect();
    let names: Vec<String> = outputs
        .iter()
        .map(|p| format!("the export's {}", file_name(p)))
        .collect();
    let outs: Vec<(&str, &Path)> = names
        .iter()
        .zip(outputs)
        .map(|(w, p)| (w.as_str(), p.as_path()))
        .collect();
    senloc_io::files::check_outputs(&inputs, &outs)
        .map_err(|e| OpError::Input(format!("{e}: export into another folder (--out)")))?;
    let existing: Vec<PathBuf> = outputs
        .iter()
        .filter(|p| std::fs::symlink_metadata(p).is_ok())
        .cloned()
        .collect();
    if !existing.is_empty() && !force {
        let shown: Vec<String> = existing.iter().take(10).map(|p| file_name(p)).collect();
        let more = if existing.len() > shown.len() {
            format!(" and {} more", existing.len() - shown.len())
        } else {
            String::new()
        };
        return Err(OpError::Input(format!(
            "{} already holds {}{more}, which this export would replace: give --force to \
             replace them, or export into an empty folder",
            out.display(),
            shown.join(", ")
        )));
    }
    Ok(existing)
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The `track-*.csv` files of `out` that are not among `written`.
fn stale_tracks(out: &Path, written: &[PathBuf]) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    let mut stale: Vec<PathBuf> = dir
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            let n = file_name(p);
            n.starts_with("track-") && n.ends_with(".csv") && !written.contains(p)
        })
        .collect();
    stale.sort();
    stale
}

fn time_text(t: Time) -> String {
    match t {
        // Rust prints the shortest text that reads back to the same f64.
        Time::Seconds(s) => format!("{s}"),
        Time::UtcNs(n) => {
            senloc_io::time::format_utc(senloc_io::time::UtcTime::from_timestamp_nanos(n))
        }
    }
}

/// A file name for a target's track: the target made safe by the project's one rule
/// ([`senloc_io::filename::sanitise`]), and its index, which keeps two targets that
/// sanitise alike apart.
fn track_file_name(i: usize, target: &str) -> String {
    format!("track-{i}-{}.csv", senloc_io::filename::sanitise(target))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), OpError> {
    senloc_io::files::write_atomic(path, bytes)
        .map_err(|e| OpError::Io(format!("writing {}: {e}", path.display())))
}

/// Writes `reports.csv`, one `track-N-NAME.csv` per target the station solves with,
/// `estimates.json` (each sensor's latest estimate, with the settings it was solved with)
/// and `config.json` (those settings) into `out`. `senloc locate --settings out/config.json
/// --reports out/reports.csv --track out/track-1-A.csv out/track-2-B.csv ...` (every track
/// file written, [`Exported::track_files`]) derives the estimates again.
///
/// A target whose track the station leaves out of its solve (fewer than
/// [`crate::state::MIN_TRACK_POINTS`] points) has no track file, since `senloc locate`
/// would refuse it; it is listed in [`Exported::left_out`]. Its reports stay in
/// `reports.csv`: the station keeps them waiting for their track, and `senloc locate` skips
/// them as naming a target without one, so neither solves with them.
///
/// Every output is checked before any is written: none may be the database or its log
/// files, and files of those names already in `out` are replaced only with `force` (and
/// listed in [`Exported::replaced`]).
pub fn export(db_path: &Path, out: &Path, force: bool) -> Result<Exported, OpError> {
    if !db_path.exists() {
        return Err(OpError::Input(format!(
            "{}: no such database",
            db_path.display()
        )));
    }
    let conn = db::open(db_path)?;
    let mut done = Exported::default();
    let (points, left_out) = solved_tracks(&conn)?;
    done.left_out = left_out;
    let layout = ReportLayout::of(&conn, &points)?;
    let reports = out.join("reports.csv");
    let tracks: Vec<PathBuf> = points
        .keys()
        .enumerate()
        .map(|(i, t)| out.join(track_file_name(i + 1, t)))
        .collect();
    let (est, cfg) = (out.join("estimates.json"), out.join("config.json"));
    let mut outputs = vec![reports.clone()];
    outputs.extend(tracks.iter().cloned());
    outputs.extend([est.clone(), cfg.clone()]);
    done.replaced = check_export_outputs(db_path, out, &outputs, force)?;
    std::fs::create_dir_all(out)
        .map_err(|e| OpError::Io(format!("making {}: {e}", out.display())))?;
    done.reports = write_reports(&conn, &reports, &layout)?;
    done.files.push(reports);
    for ((target, pts), path) in points.into_iter().zip(tracks) {
        write_track(&path, &target, pts)?;
        done.track_files.push(path.clone());
        done.files.push(path);
    }
    done.estimates = write_estimates(&conn, &est)?;
    done.files.push(est);
    // The settings the station solves with, in the file `senloc locate --settings` reads.
    // With the origin it keeps where they give none, so locate's frame is the station's.
    let config =
        crate::state::with_pinned(&crate::config::stored(&conn)?, db::pinned_origin(&conn)?);
    let config = serde_json::to_string_pretty(&config).unwrap_or_default();
    write(&cfg, format!("{config}\n").as_bytes())?;
    done.files.push(cfg);
    done.stale = stale_tracks(out, &done.track_files);
    Ok(done)
}

/// Each target's stored track points.
type Tracks = BTreeMap<String, Vec<StoredPoint>>;

/// Every stored track point, by target: the tracks the station solves with
/// ([`crate::state::track_is_solved`]), and the targets it leaves out.
fn solved_tracks(conn: &rusqlite::Connection) -> Result<(Tracks, Vec<LeftOut>), OpError> {
    let mut points: Tracks = BTreeMap::new();
    let mut after = 0;
    loop {
        let rows = db::points_after(conn, after, 100_000)?;
        let Some(last) = rows.last() else { break };
        after = last.id;
        for p in rows {
            points.entry(p.target.clone()).or_default().push(p);
        }
    }
    let mut left_out = Vec::new();
    for (target, pts) in &points {
        if !crate::state::track_is_solved(pts.len()) {
            let reports: i64 = conn
                .query_row(
                    "SELECT COUNT(*) FROM reports WHERE target = ?1",
                    [target],
                    |r| r.get(0),
                )
                .map_err(DbError::from)?;
            left_out.push(LeftOut {
                target: target.clone(),
                points: pts.len(),
                reports: usize::try_from(reports).unwrap_or(0),
            });
        }
    }
    points.retain(|_, pts| crate::state::track_is_solved(pts.len()));
    Ok((points, left_out))
}

/// The columns of the exported reports file, and the target a report naming none takes.
struct ReportLayout {
    /// A target column where some report names its target (then every row gives one).
    columns: ReportColumns,
    /// The target written for a report that names none, beside reports that do.
    fill: Option<String>,
}

impl ReportLayout {
    /// The layout of the stored reports, written beside the tracks `points`; refuses
    /// reports the files `senloc locate` reads cannot hold.
    fn of(conn: &rusqlite::Connection, points: &Tracks) -> Result<Self, OpError> {
        // As the station does, a report naming no target takes the only track it solves
        // with (a left-out track is none).
        let only_target = (points.len() == 1)
            .then(|| points.keys().next().cloned())
            .flatten();
        let count =
            |sql: &str| -> Result<i64, DbError> { Ok(conn.query_row(sql, [], |r| r.get(0))?) };
        let untargeted = count("SELECT COUNT(*) FROM reports WHERE target = ''")? > 0;
        let targeted = count("SELECT COUNT(*) FROM reports WHERE target != ''")? > 0;
        // A report that names no target takes the only track; with targets in the file, its
        // row names that track.
        let fill = match (untargeted && targeted, &only_target) {
            (false, _) => None,
            (true, Some(t)) => Some(t.clone()),
            (true, None) => {
                return Err(OpError::Input(
                    "some reports name their target and some do not, with several tracks: the \
                     files senloc locate reads cannot say which track those take"
                        .into(),
                ));
            }
        };
        // An optional column is written where any report gives its value; a report
        // without it has an empty cell, which the reports reader reads as not given.
        let given = |name: &str| {
            count(&format!(
                "SELECT COUNT(*) FROM reports WHERE {name} IS NOT NULL"
            ))
            .map(|n| n > 0)
        };
        Ok(ReportLayout {
            columns: ReportColumns {
                target: targeted,
                sigma: given("sigma")?,
                snr: given("snr")?,
            },
            fill,
        })
    }

    /// The target cell of a stored report.
    fn target<'a>(&'a self, p: &'a db::Report) -> &'a str {
        match (&self.fill, p.target.is_empty()) {
            (Some(t), true) => t,
            _ => &p.target,
        }
    }
}

/// Streams the reports into `path` a page at a time, in the order they came (the order
/// the station solves them in), through senloc-io's one reports writer: a database of any
/// size is never held whole. Returns how many were written.
fn write_reports(
    conn: &rusqlite::Connection,
    path: &Path,
    layout: &ReportLayout,
) -> Result<usize, OpError> {
    let mut db_err = None;
    let mut n = 0;
    let written = senloc_io::files::write_with(path, |sink| {
        let mut w = ReportsCsvWriter::new(sink, layout.columns)?;
        let mut after = 0;
        loop {
            let rows = match db::reports_after(conn, after, 100_000) {
                Ok(rows) => rows,
                Err(e) => {
                    db_err = Some(e);
                    return Err(std::io::Error::other("reading the reports"));
                }
            };
            let Some(last) = rows.last() else { break };
            after = last.id;
            for r in rows {
                let p = &r.report;
                let time = time_text(p.time);
                w.write(&ReportCells {
                    sensor: &p.sensor,
                    target: layout.target(p),
                    time: &time,
                    bearing_deg: p.bearing_deg,
                    weight: p.weight,
                    sigma_deg: p.sigma_deg,
                    snr: p.snr,
                })?;
                n += 1;
            }
        }
        w.finish()
    });
    if let Some(e) = db_err {
        return Err(e.into());
    }
    written.map_err(|e| OpError::Io(format!("writing {}: {e}", path.display())))?;
    Ok(n)
}

/// Writes one target's track, its points in time order, with the columns its points give,
/// through senloc-io's one track writer.
fn write_track(path: &Path, target: &str, mut pts: Vec<StoredPoint>) -> Result<(), OpError> {
    pts.sort_by(|a, b| a.point.time.order().total_cmp(&b.point.time.order()));
    let columns = TrackColumns {
        geodetic: matches!(pts.first().map(|p| p.point.pos), Some(Pos::Geodetic { .. })),
        alt: pts
            .iter()
            .any(|p| matches!(p.point.pos, Pos::Geodetic { alt: Some(_), .. })),
        hdop: pts.iter().any(|p| p.point.hdop.is_some()),
    };
    let written = senloc_io::files::write_with(path, |sink| {
        let mut w = TrackCsvWriter::new(sink, columns)?;
        for p in &pts {
            w.write(target, &time_text(p.point.time), p.point.pos, p.point.hdop)?;
        }
        w.finish()
    });
    written.map_err(|e| OpError::Io(format!("writing {}: {e}", path.display())))
}

/// Writes the latest estimate of each sensor, from the history, with the settings it was
/// solved with; returns how many.
fn write_estimates(conn: &rusqlite::Connection, path: &Path) -> Result<usize, OpError> {
    let mut sensors = Vec::new();
    let mut failed = Vec::new();
    for e in db::latest_estimates(conn)? {
        let mut rec: Value = serde_json::from_str(&e.record).unwrap_or(Value::Null);
        if let Some(o) = rec.as_object_mut() {
            // Where the API's estimate has it (null: stored before versions were kept).
            o.insert("settings_version".into(), json!(e.settings_version));
            o.insert(
                "station".into(),
                json!({
                    "solved_ms": e.solved_ms,
                    "config": serde_json::from_str::<Value>(&e.config).unwrap_or(Value::Null),
                }),
            );
        }
        if rec.get("status").and_then(Value::as_str) == Some("failed") {
            failed.push(rec);
        } else {
            sensors.push(rec);
        }
    }
    let n = sensors.len() + failed.len();
    let text = serde_json::to_string_pretty(&json!({ "sensors": sensors, "failed": failed }))
        .unwrap_or_default();
    write(path, format!("{text}\n").as_bytes())?;
    Ok(n)
}

/// The most track files one import reads.
pub const MAX_IMPORT_TRACK_FILES: usize = 1_000;

/// The most rows (reports and track points together) one import stores, in one
/// transaction; a larger set is imported in parts.
pub const MAX_IMPORT_ROWS: usize = 10_000_000;

/// How many conflicting reports an import lists before it only counts the rest.
pub const LISTED_CONFLICTS: usize = 5;

/// A report of the import whose sensor, target and time are those of a report stored or
/// earlier in the file, with another bearing (or weight, sigma, SNR; [`db::same_report`]):
/// kept out, since which one is right is not for the station to guess (the API refuses
/// such a batch with 409).
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    pub file: PathBuf,
    /// Its line in the reports file.
    pub line: usize,
    /// The line of the report it conflicts with, when that is in the file; `None` when it
    /// is stored.
    pub with_line: Option<usize>,
    pub sensor: String,
    pub target: String,
    pub time: String,
    pub bearing_deg: f64,
    /// The bearing of the report already there.
    pub with_bearing_deg: f64,
}

impl std::fmt::Display for Conflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let target = if self.target.is_empty() {
            String::new()
        } else {
            format!(", target '{}'", self.target)
        };
        write!(
            f,
            "{}:{}: sensor '{}'{target}, time {}: bearing {} where {} has {}",
            self.file.display(),
            self.line,
            self.sensor,
            self.time,
            self.bearing_deg,
            match self.with_line {
                Some(l) => format!("line {l}"),
                None => "the report stored".to_string(),
            },
            self.with_bearing_deg
        )
    }
}

/// What an import stored.
#[derive(Debug, Clone, Default)]
pub struct Imported {
    pub reports_new: usize,
    /// Reports already stored or earlier in the file with the same values: a resend.
    pub reports_duplicate: usize,
    pub points_new: usize,
    pub points_duplicate: usize,
    /// Reports kept out for a conflict, counted.
    pub conflicts: usize,
    /// The first [`LISTED_CONFLICTS`] of them.
    pub conflicts_listed: Vec<Conflict>,
}

/// Every bad row of every file of an import, the file's rows first, then each track file.
#[derive(Debug, Clone, PartialEq)]
pub struct BadInput(pub Vec<senloc_io::LoadError>);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, e) in self.0.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

/// A bad row found after reading (a name, a time the station cannot keep).
fn bad_row(path: &Path, line: usize, owner: Option<&str>, field: &str, m: String) -> BadRow {
    BadRow {
        line,
        owner: owner.map(str::to_string),
        text: String::new(),
        error: senloc_io::InputError::at(path, line, field, m),
    }
}

/// The one kind of time of a station: the stored data's, else the import's first time's.
struct Kinds {
    kind: Option<(&'static str, String)>,
}

impl Kinds {
    /// Why `t` cannot be stored beside the times already decided, if it cannot.
    fn check(&mut self, t: Time, here: impl FnOnce() -> String) -> Option<String> {
        match &self.kind {
            Some((k, _)) if *k == t.kind() => None,
            Some((k, from)) => Some(format!(
                "a time in {}, where {from} is in {k}: a station keeps one kind of time \
                 (seconds, or UTC)",
                t.kind()
            )),
            None => {
                self.kind = Some((
                    t.kind(),
                    format!("the first time of this import ({})", here()),
                ));
                None
            }
        }
    }
}

/// A name of a sensor or target, checked by the API's rule ([`crate::model::check_name`]).
fn name_error(field: &'static str, name: &str) -> Option<String> {
    crate::model::check_name(0, field, name)
        .err()
        .map(|e| e.message)
}

/// Loads a reports CSV and track files (CSV, GPX, NMEA) into the database, in one
/// transaction; rows already stored are left as they are. A track the file does not
/// name is called after its file, as `senloc locate` calls it.
///
/// Every bad row of every file is found before anything is stored ([`OpError::Bad`]): a
/// value the readers refuse, a name the API would refuse, a time the station cannot keep
/// beside the others. A report with the sensor, target and time of one stored (or earlier
/// in the file) but other values is kept out and listed ([`Imported::conflicts`]); with
/// the same values it is a duplicate.
pub fn import(
    db_path: &Path,
    reports: Option<&Path>,
    tracks: &[PathBuf],
) -> Result<Imported, OpError> {
    // A refused import stores nothing; nor does it leave a new, empty database behind.
    let existed = db_path.exists();
    // Beside a running station an import would hold the database's write lock through
    // its one transaction, and the station's writes would wait (then fail: `database is
    // locked`); and the station would not know the rows came. So it is refused.
    let lock = crate::lock::StationLock::take(db_path, crate::lock::Holder::Import)
        .map_err(|e| import_refused(db_path, e))?;
    let done = import_into(db_path, reports, tracks);
    if done.is_err() && !existed {
        for suffix in ["", "-wal", "-shm", "-journal"] {
            let _ = std::fs::remove_file(with_suffix(db_path, suffix));
        }
    }
    // Released after the import's connection closed (see the lock's module).
    drop(lock);
    done
}

/// `path` with `suffix` added to its name.
fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}

/// An import's refusal when the lock cannot be taken: held by a station, it says to stop
/// it or post the data to it.
fn import_refused(db_path: &Path, e: crate::lock::LockError) -> OpError {
    use crate::lock::LockError;
    match e {
        LockError::Held { pid, addr, .. } => OpError::Input(format!(
            "a station serves the database {} (pid {pid}, listening on {addr}): an import \
             beside it would stall its writes, and it would not see the rows. Stop it \
             first, or POST the data to it (POST /v1/reports, POST /v1/tracks)",
            db_path.display()
        )),
        LockError::HeldElsewhere { .. } => OpError::Input(format!(
            "a station or an import holds the database {} (under another name, a hard \
             link?): stop it first, or POST the data to the station (POST /v1/reports, \
             POST /v1/tracks)",
            db_path.display()
        )),
        e @ (LockError::Importing { .. }
        | LockError::NotADatabase { .. }
        | LockError::NotAFile { .. }) => OpError::Input(e.to_string()),
        e @ LockError::Io { .. } => OpError::Io(e.to_string()),
    }
}

/// [`import`] into a database that is opened (made, if new) first.
fn import_into(
    db_path: &Path,
    reports: Option<&Path>,
    tracks: &[PathBuf],
) -> Result<Imported, OpError> {
    if tracks.len() > MAX_IMPORT_TRACK_FILES {
        return Err(OpError::Input(format!(
            "{} track files: one import reads at most {MAX_IMPORT_TRACK_FILES}; import them \
             in parts",
            tracks.len()
        )));
    }
    let mut conn = db::open(db_path)?;
    let mut kinds = Kinds {
        kind: db::setting(&conn, "time_kind")?.map(|k| {
            let k = if k == "utc" { "utc" } else { "seconds" };
            (k, "this station's stored data".to_string())
        }),
    };
    let mut bad: Vec<senloc_io::LoadError> = Vec::new();
    let (rows, lines) = match reports {
        Some(p) => read_import_reports(p, &mut kinds, &mut bad)?,
        None => (Vec::new(), Vec::new()),
    };
    let files = read_import_tracks(tracks, &mut kinds, &mut bad);
    if !bad.is_empty() {
        return Err(OpError::Bad(BadInput(bad)));
    }
    let n_rows = rows.len() + files.iter().map(|f| f.points.len()).sum::<usize>();
    if n_rows > MAX_IMPORT_ROWS {
        return Err(OpError::Input(format!(
            "{n_rows} reports and track points: one import stores at most {MAX_IMPORT_ROWS} \
             (in one transaction); import the files in parts"
        )));
    }
    let file = reports.map(Path::to_path_buf).unwrap_or_default();
    store_import(&mut conn, rows, &lines, &file, &files)
}

/// The reports of an import's reports file the station can store, with their lines; the
/// rows it cannot are added to `bad`.
fn read_import_reports(
    p: &Path,
    kinds: &mut Kinds,
    bad: &mut Vec<senloc_io::LoadError>,
) -> Result<(Vec<db::Report>, Vec<usize>), OpError> {
    let (mut rows, mut lines) = (Vec::new(), Vec::new());
    let (timed, mut bad_rows) = senloc_io::read_reports_all(p)
        .map_err(|e| OpError::Bad(BadInput(vec![senloc_io::LoadError::Input(e)])))?;
    for t in timed {
        let r = &t.row;
        let target = r.target.clone().unwrap_or_default();
        let mut err = |field: &str, m: String| {
            bad_rows.push(bad_row(p, r.line, Some(&r.sensor), field, m));
        };
        if let Some(m) = name_error("sensor", &r.sensor) {
            err("sensor", m);
            continue;
        }
        if let Some(m) = r.target.as_deref().and_then(|t| name_error("target", t)) {
            err("target", m);
            continue;
        }
        let time = match crate::model::kept_time(t.time) {
            Ok(time) => time,
            Err(m) => {
                err("time", m);
                continue;
            }
        };
        if let Some(m) = kinds.check(time, || format!("{}:{}", p.display(), r.line)) {
            err("time", m);
            continue;
        }
        rows.push(db::Report {
            sensor: r.sensor.clone(),
            target,
            time,
            bearing_deg: r.bearing_deg,
            weight: r.weight,
            sigma_deg: r.sigma_deg,
            snr: r.snr,
        });
        lines.push(r.line);
    }
    if !bad_rows.is_empty() {
        bad_rows.sort_by_key(|b| b.line);
        bad.push(senloc_io::LoadError::BadRows(BadRows {
            file: p.to_path_buf(),
            good: rows.len(),
            rows: bad_rows,
        }));
    }
    Ok((rows, lines))
}

/// One track of an import: its name, its points and their lines in `path`.
struct ImportTrack<'a> {
    name: String,
    points: Vec<db::TrackPoint>,
    lines: Vec<usize>,
    path: &'a Path,
}

/// The tracks of an import's track files the station can store; a file it cannot read,
/// and the rows it cannot store, are added to `bad`. A track the file does not name is
/// called after its file, as `senloc locate` calls it.
fn read_import_tracks<'a>(
    tracks: &'a [PathBuf],
    kinds: &mut Kinds,
    bad: &mut Vec<senloc_io::LoadError>,
) -> Vec<ImportTrack<'a>> {
    let mut files = Vec::new();
    let total: usize = tracks.len();
    for p in tracks {
        let f = match senloc_io::read_track_file(p, None) {
            Ok(f) => f,
            Err(e) => {
                bad.push(senloc_io::LoadError::Input(e));
                continue;
            }
        };
        let stem = p
            .file_stem()
            .map_or_else(|| "track".to_string(), |s| s.to_string_lossy().into_owned());
        let n = f.tracks.len();
        let (mut bad_rows, mut good) = (Vec::new(), 0);
        for (i, t) in f.tracks.iter().enumerate() {
            let name = match &t.id {
                Some(id) => id.clone(),
                None if total == 1 && n == 1 => "1".to_string(),
                None if n == 1 => stem.clone(),
                None => format!("{stem}#{}", i + 1),
            };
            if let Some(m) = name_error("target", &name) {
                bad_rows.push(bad_row(p, t.first_line, Some(&name), "target", m));
                continue;
            }
            let (mut pts, mut at) = (Vec::new(), Vec::new());
            for s in &t.samples {
                let time = match crate::model::kept_time(s.time) {
                    Ok(time) => time,
                    Err(m) => {
                        bad_rows.push(bad_row(p, s.line, Some(&name), "time", m));
                        continue;
                    }
                };
                if let Some(m) = kinds.check(time, || format!("{}:{}", p.display(), s.line)) {
                    bad_rows.push(bad_row(p, s.line, Some(&name), "time", m));
                    continue;
                }
                good += 1;
                at.push(s.line);
                pts.push(db::TrackPoint {
                    time,
                    pos: s.pos,
                    hdop: s.hdop,
                });
            }
            files.push(ImportTrack {
                name,
                points: pts,
                lines: at,
                path: p,
            });
        }
        if !bad_rows.is_empty() {
            bad.push(senloc_io::LoadError::BadRows(BadRows {
                file: p.clone(),
                rows: bad_rows,
                good,
            }));
        }
    }
    files
}

/// Stores an import's checked reports (from `file`, at `lines`) and tracks in one
/// transaction: all of it, or nothing.
fn store_import(
    conn: &mut rusqlite::Connection,
    rows: Vec<db::Report>,
    lines: &[usize],
    file: &Path,
    files: &[ImportTrack<'_>],
) -> Result<Imported, OpError> {
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(DbError::from)?;
    let mut out = Imported::default();
    let rows = keep_out_conflicts(&tx, rows, lines, file, &mut out)?;
    let werr = |e: db::WriteError| match e {
        db::WriteError::Row(r) | db::WriteError::Conflict(r) => OpError::Input(r.to_string()),
        db::WriteError::Db(d) => OpError::Db(d),
    };
    let (n, d) = db::insert_reports(&tx, &rows).map_err(werr)?;
    out.reports_new = n;
    out.reports_duplicate = d;
    for t in files {
        // A point that contradicts one stored refuses the import: nothing is stored.
        let (n, d) = db::insert_points(&tx, &t.name, &t.points).map_err(|e| match e {
            db::WriteError::Conflict(r) => {
                let line = r.row.and_then(|i| t.lines.get(i)).copied().unwrap_or(0);
                OpError::Input(format!(
                    "{}:{line}: {}; nothing was stored",
                    t.path.display(),
                    r.message
                ))
            }
            other => werr(other),
        })?;
        out.points_new += n;
        out.points_duplicate += d;
    }
    tx.commit().map_err(DbError::from)?;
    Ok(out)
}

/// The reports without those that conflict with one stored or earlier in the file (same
/// sensor, target and time, other values), which are counted and the first few listed.
fn keep_out_conflicts(
    tx: &rusqlite::Connection,
    rows: Vec<db::Report>,
    lines: &[usize],
    file: &Path,
    out: &mut Imported,
) -> Result<Vec<db::Report>, OpError> {
    let mut first: HashMap<(String, String, String), usize> = HashMap::new();
    let mut keep = vec![true; rows.len()];
    for (i, r) in rows.iter().enumerate() {
        let key = (r.sensor.clone(), r.target.clone(), r.time.key());
        let (earlier, with_line) = match first.get(&key) {
            Some(&j) => (Some(rows[j].clone()), Some(lines[j])),
            None => {
                first.insert(key, i);
                (db::stored_report(tx, &r.sensor, &r.target, r.time)?, None)
            }
        };
        let Some(e) = earlier else { continue };
        if db::same_report(r, &e) {
            continue;
        }
        keep[i] = false;
        out.conflicts += 1;
        if out.conflicts_listed.len() < LISTED_CONFLICTS {
            out.conflicts_listed.push(Conflict {
                file: file.to_path_buf(),
                line: lines[i],
                with_line,
                sensor: r.sensor.clone(),
                target: r.target.clone(),
                time: time_text(r.time),
                bearing_deg: r.bearing_deg,
                with_bearing_deg: e.bearing_deg,
            });
        }
    }
    Ok(rows
        .into_iter()
        .zip(keep)
        .filter_map(|(r, k)| k.then_some(r))
        .collect())
}

/// Copies the database at `db_path` to `dest` with SQLite's online backup (the station
/// may be running: the copy is one consistent state). `dest` must not exist; a failed
/// backup removes what it wrote.
pub fn backup(db_path: &Path, dest: &Path) -> Result<(), OpError> {
    if !db_path.exists() {
        return Err(OpError::Input(format!(
            "{}: no such database",
            db_path.display()
        )));
    }
    // Made here, new (never over a file that came meanwhile): the only file a failed
    // backup may remove.
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(dest)
    {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(OpError::Input(format!(
                "{}: already exists; a backup is written to a new file",
                dest.display()
            )));
        }
        Err(e) => return Err(OpError::Io(format!("{}: {e}", dest.display()))),
    }
    let done = db::open_unmigrated(db_path).and_then(|conn| db::backup(&conn, dest));
    if done.is_err() {
        for suffix in ["", "-journal", "-wal", "-shm"] {
            let _ = std::fs::remove_file(with_suffix(dest, suffix));
        }
    }
    done.map_err(OpError::from)
}
