//! Operations on a station's database without the server: export of the reports, tracks
//! and estimates as the files `senloc locate` reads (so any answer can be derived again
//! offline), import of such files, and an online backup (SQLite's backup API, safe while
//! the station runs).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rusqlite::TransactionBehavior;
use serde_json::{Value, json};

use crate::db::{self, DbError, Pos, StoredPoint, Time};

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
}

/// What an export wrote.
#[derive(Debug, Clone, Default)]
pub struct Exported {
    pub reports: usize,
    pub track_files: Vec<PathBuf>,
    pub estimates: usize,
    pub files: Vec<PathBuf>,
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

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

/// A file name for a target's track: its characters that are safe, and its index.
fn track_file_name(i: usize, target: &str) -> String {
    let safe: String = target
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect();
    format!("track-{i}-{safe}.csv")
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), OpError> {
    senloc_io::files::write_atomic(path, bytes)
        .map_err(|e| OpError::Io(format!("writing {}: {e}", path.display())))
}

/// Writes `reports.csv`, one `track-N-NAME.csv` per target, `estimates.json` (each
/// sensor's latest estimate, with the settings it was solved with) and `config.json`
/// into `out`. `senloc locate --reports out/reports.csv --track out/track-*.csv` derives
/// the estimates again.
pub fn export(db_path: &Path, out: &Path) -> Result<Exported, OpError> {
    if !db_path.exists() {
        return Err(OpError::Input(format!(
            "{}: no such database",
            db_path.display()
        )));
    }
    let conn = db::open(db_path)?;
    std::fs::create_dir_all(out)
        .map_err(|e| OpError::Io(format!("making {}: {e}", out.display())))?;
    let mut done = Exported::default();
    let mut points: BTreeMap<String, Vec<StoredPoint>> = BTreeMap::new();
    let mut after = 0;
    loop {
        let rows = db::points_after(&conn, after, 100_000)?;
        let Some(last) = rows.last() else { break };
        after = last.id;
        for p in rows {
            points.entry(p.target.clone()).or_default().push(p);
        }
    }
    let only_target = (points.len() == 1)
        .then(|| points.keys().next().cloned())
        .flatten();
    let count = |sql: &str| -> Result<i64, DbError> { Ok(conn.query_row(sql, [], |r| r.get(0))?) };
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
    // A column of the reports file is there for every row or for none: an optional
    // value some reports give and some do not cannot be written so.
    let mut optional = Vec::new();
    for (col, name) in [("sigma", "sigma"), ("snr", "snr")] {
        let with = count(&format!(
            "SELECT COUNT(*) FROM reports WHERE {col} IS NOT NULL"
        ))?;
        let total = count("SELECT COUNT(*) FROM reports")?;
        if with > 0 && with < total {
            return Err(OpError::Input(format!(
                "{with} of {total} reports give a {name} and the others do not: the reports \
                 file senloc locate reads has the column for every row or for none"
            )));
        }
        optional.push(with > 0);
    }
    let (has_sigma, has_snr) = (optional[0], optional[1]);
    let mut w = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| OpError::Io(format!("formatting the reports: {e}"));
    let mut header = vec!["sensor"];
    if targeted {
        header.push("target");
    }
    header.extend(["time", "bearing", "weight"]);
    if has_sigma {
        header.push("sigma");
    }
    if has_snr {
        header.push("snr");
    }
    w.write_record(&header).map_err(csv_err)?;
    // Reports, in the order they came (the order the station solves them in).
    let mut after = 0;
    loop {
        let rows = db::reports_after(&conn, after, 100_000)?;
        let Some(last) = rows.last() else { break };
        after = last.id;
        for r in rows {
            let p = &r.report;
            let mut cells = vec![p.sensor.clone()];
            if targeted {
                cells.push(match (&fill, p.target.is_empty()) {
                    (Some(t), true) => t.clone(),
                    _ => p.target.clone(),
                });
            }
            cells.extend([
                time_text(p.time),
                format!("{}", p.bearing_deg),
                format!("{}", p.weight),
            ]);
            if has_sigma {
                cells.push(opt(p.sigma_deg));
            }
            if has_snr {
                cells.push(opt(p.snr));
            }
            w.write_record(&cells).map_err(csv_err)?;
            done.reports += 1;
        }
    }
    let csv = w
        .into_inner()
        .map_err(|e| OpError::Io(format!("formatting the reports: {e}")))?;
    let reports = out.join("reports.csv");
    write(&reports, &csv)?;
    done.files.push(reports);
    for (i, (target, mut pts)) in points.into_iter().enumerate() {
        pts.sort_by(|a, b| a.point.time.order().total_cmp(&b.point.time.order()));
        let geo = matches!(pts.first().map(|p| p.point.pos), Some(Pos::Geodetic { .. }));
        let mut text = if geo {
            String::from("time,lat,lon,alt,hdop,target\n")
        } else {
            String::from("time,x,y,z,hdop,target\n")
        };
        let has_hdop = pts.iter().any(|p| p.point.hdop.is_some());
        let has_alt = pts
            .iter()
            .any(|p| matches!(p.point.pos, Pos::Geodetic { alt: Some(_), .. }));
        if !has_hdop {
            text = text.replace("hdop,", "");
        }
        if geo && !has_alt {
            text = text.replace("alt,", "");
        }
        for p in &pts {
            let mut cells: Vec<String> = vec![time_text(p.point.time)];
            match p.point.pos {
                Pos::Local { x, y, z } => {
                    cells.extend([format!("{x}"), format!("{y}"), format!("{z}")]);
                }
                Pos::Geodetic { lat, lon, alt } => {
                    cells.extend([format!("{lat}"), format!("{lon}")]);
                    if has_alt {
                        cells.push(opt(alt));
                    }
                }
            }
            if has_hdop {
                cells.push(opt(p.point.hdop));
            }
            cells.push(target.clone());
            text.push_str(&csv_line(&cells));
            text.push('\n');
        }
        let path = out.join(track_file_name(i + 1, &target));
        write(&path, text.as_bytes())?;
        done.track_files.push(path.clone());
        done.files.push(path);
    }
    // The latest estimate of each sensor, from the history.
    let mut stmt = conn
        .prepare(
            "SELECT sensor, solved_ms, config, record FROM estimates WHERE id IN
             (SELECT MAX(id) FROM estimates GROUP BY sensor) ORDER BY sensor",
        )
        .map_err(DbError::from)?;
    let rows = stmt
        .query_map([], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, String>(3)?,
            ))
        })
        .map_err(DbError::from)?
        .collect::<Result<Vec<_>, _>>()
        .map_err(DbError::from)?;
    let mut sensors = Vec::new();
    let mut failed = Vec::new();
    for (_, ms, config, record) in rows {
        let mut rec: Value = serde_json::from_str(&record).unwrap_or(Value::Null);
        if let Some(o) = rec.as_object_mut() {
            o.insert(
                "station".into(),
                json!({
                    "solved_ms": ms,
                    "config": serde_json::from_str::<Value>(&config).unwrap_or(Value::Null),
                }),
            );
        }
        if rec.get("status").and_then(Value::as_str) == Some("failed") {
            failed.push(rec);
        } else {
            sensors.push(rec);
        }
    }
    done.estimates = sensors.len() + failed.len();
    let est = out.join("estimates.json");
    let text = serde_json::to_string_pretty(&json!({ "sensors": sensors, "failed": failed }))
        .unwrap_or_default();
    write(&est, format!("{text}\n").as_bytes())?;
    done.files.push(est);
    let config = db::setting(&conn, "config")?.unwrap_or_else(|| "{}".into());
    let cfg = out.join("config.json");
    write(&cfg, format!("{config}\n").as_bytes())?;
    done.files.push(cfg);
    Ok(done)
}

/// One CSV line: cells quoted where they hold a comma, a quote or a line break.
fn csv_line(cells: &[String]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(cells);
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8_lossy(&bytes).trim_end().to_string()
}

/// What an import stored.
#[derive(Debug, Clone, Copy, Default)]
pub struct Imported {
    pub reports_new: usize,
    pub reports_duplicate: usize,
    pub points_new: usize,
    pub points_duplicate: usize,
}

fn time_of(t: senloc_io::time::TimeValue, what: &str) -> Result<Time, OpError> {
    match t {
        senloc_io::time::TimeValue::Seconds(s) => Ok(Time::Seconds(s)),
        senloc_io::time::TimeValue::Utc(u) => u
            .timestamp_nanos_opt()
            .map(Time::UtcNs)
            .ok_or_else(|| OpError::Input(format!("{what}: a time beyond 1677 to 2262"))),
    }
}

/// Loads a reports CSV and track files (CSV, GPX, NMEA) into the database, in one
/// transaction; rows already stored are left as they are. A track the file does not
/// name is called after its file, as `senloc locate` calls it.
pub fn import(
    db_path: &Path,
    reports: Option<&Path>,
    tracks: &[PathBuf],
) -> Result<Imported, OpError> {
    let mut conn = db::open(db_path)?;
    let mut rows = Vec::new();
    if let Some(p) = reports {
        let timed = senloc_io::read_reports_timed(p).map_err(|e| OpError::Input(e.to_string()))?;
        for t in timed {
            rows.push(db::Report {
                sensor: t.row.sensor.clone(),
                target: t.row.target.clone().unwrap_or_default(),
                time: time_of(t.time, &format!("{}:{}", p.display(), t.row.line))?,
                bearing_deg: t.row.bearing_deg,
                weight: t.row.weight,
                sigma_deg: t.row.sigma_deg,
                snr: t.row.snr,
            });
        }
    }
    let mut files = Vec::new();
    let total: usize = tracks.len();
    for p in tracks {
        let f = senloc_io::read_track_file(p, None).map_err(|e| OpError::Input(e.to_string()))?;
        let stem = p
            .file_stem()
            .map_or_else(|| "track".to_string(), |s| s.to_string_lossy().into_owned());
        let n = f.tracks.len();
        for (i, t) in f.tracks.iter().enumerate() {
            let name = match &t.id {
                Some(id) => id.clone(),
                None if total == 1 && n == 1 => "1".to_string(),
                None if n == 1 => stem.clone(),
                None => format!("{stem}#{}", i + 1),
            };
            let mut pts = Vec::new();
            for s in &t.samples {
                pts.push(db::TrackPoint {
                    time: time_of(s.time, &format!("{}:{}", p.display(), s.line))?,
                    pos: match s.pos {
                        senloc_io::SamplePos::Local { x, y, z } => Pos::Local { x, y, z },
                        senloc_io::SamplePos::Geodetic { lat, lon, alt } => {
                            Pos::Geodetic { lat, lon, alt }
                        }
                    },
                    hdop: s.hdop,
                });
            }
            files.push((name, pts));
        }
    }
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(DbError::from)?;
    let mut out = Imported::default();
    let werr = |e: db::WriteError| match e {
        db::WriteError::Row(r) => OpError::Input(r.to_string()),
        db::WriteError::Db(d) => OpError::Db(d),
    };
    let (n, d) = db::insert_reports(&tx, &rows).map_err(werr)?;
    out.reports_new = n;
    out.reports_duplicate = d;
    for (name, pts) in &files {
        let (n, d) = db::insert_points(&tx, name, pts).map_err(werr)?;
        out.points_new += n;
        out.points_duplicate += d;
    }
    tx.commit().map_err(DbError::from)?;
    Ok(out)
}

/// Copies the database at `db_path` to `dest` with SQLite's online backup (the station
/// may be running: the copy is one consistent state). `dest` must not exist.
pub fn backup(db_path: &Path, dest: &Path) -> Result<(), OpError> {
    if dest.exists() {
        return Err(OpError::Input(format!(
            "{}: already exists; a backup is written to a new file",
            dest.display()
        )));
    }
    if !db_path.exists() {
        return Err(OpError::Input(format!(
            "{}: no such database",
            db_path.display()
        )));
    }
    let conn = db::open_unmigrated(db_path)?;
    db::backup(&conn, dest)?;
    Ok(())
}
