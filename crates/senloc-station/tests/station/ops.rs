//! Export and import of files without the server: an export never writes over the
//! database (or its log files) or, unasked, over files already in its folder; an import
//! names every bad row of every file at once and keeps out a report that contradicts one
//! stored or earlier in the file.

use std::path::{Path, PathBuf};

use senloc_station::export::{self, OpError};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The reports a database holds, in the order they came: (sensor, time key, bearing).
fn stored(db: &Path) -> Vec<(String, f64)> {
    let c = senloc_station::db::open(db).unwrap();
    senloc_station::db::reports_after(&c, 0, 1_000_000)
        .unwrap()
        .into_iter()
        .map(|r| (r.report.sensor, r.report.bearing_deg))
        .collect()
}

const REPORTS: &str = "sensor,time,bearing\nA,0,10\nA,1,11\nB,0,20\n";
const TRACK: &str = "time,x,y\n0,0,0\n1,10,0\n2,20,0\n";

fn bad_input(e: OpError) -> Vec<senloc_io::LoadError> {
    match e {
        OpError::Bad(b) => b.0,
        other => panic!("expected bad rows, got {other}"),
    }
}

#[test]
fn an_export_never_writes_over_its_own_database() {
    let d = tempfile::tempdir().unwrap();
    let r = write(d.path(), "in.csv", REPORTS);
    let t = write(d.path(), "t.csv", TRACK);
    // The tester's case: the database lies in the export's folder under an output's name.
    let db = d.path().join("reports.csv");
    export::import(&db, Some(&r), &[t]).unwrap();
    let before = std::fs::read(&db).unwrap();
    let e = export::export(&db, d.path(), true).unwrap_err();
    let m = e.to_string();
    assert!(matches!(e, OpError::Input(_)), "{m}");
    assert!(m.contains("is the same file as --db"), "{m}");
    assert_eq!(
        std::fs::read(&db).unwrap(),
        before,
        "the database is as it was"
    );
    assert_eq!(stored(&db).len(), 3);
    // Every output is checked before any is written: a database under the name of the
    // last output written leaves no first one behind.
    let other = tempfile::tempdir().unwrap();
    let db2 = other.path().join("config.json");
    export::import(&db2, Some(&r), &[]).unwrap();
    let e = export::export(&db2, other.path(), true).unwrap_err();
    assert!(e.to_string().contains("is the same file as --db"), "{e}");
    assert!(!other.path().join("reports.csv").exists());
    assert_eq!(stored(&db2).len(), 3);
}

#[test]
fn files_already_in_the_folder_are_replaced_only_with_force_and_named() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    let r = write(d.path(), "in.csv", REPORTS);
    let t = write(d.path(), "t.csv", TRACK);
    export::import(&db, Some(&r), &[t]).unwrap();
    let out = d.path().join("out");
    let first = export::export(&db, &out, false).unwrap();
    assert!(first.replaced.is_empty() && first.stale.is_empty());
    assert_eq!(first.files.len(), 4, "{:?}", first.files);
    let mine = write(&out, "estimates.json", "my own notes\n");
    let e = export::export(&db, &out, false).unwrap_err();
    let m = e.to_string();
    assert!(matches!(e, OpError::Input(_)), "{m}");
    for name in [
        "reports.csv",
        "track-1-1.csv",
        "estimates.json",
        "config.json",
    ] {
        assert!(m.contains(name), "{name} in: {m}");
    }
    assert!(m.contains("--force"), "{m}");
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my own notes\n");
    // An earlier export's track that this one does not write is told of.
    let old = write(&out, "track-2-old.csv", TRACK);
    let again = export::export(&db, &out, true).unwrap();
    let mut replaced = again.replaced.clone();
    replaced.sort();
    let mut files = again.files.clone();
    files.sort();
    assert_eq!(replaced, files);
    assert_eq!(again.stale, vec![old]);
    assert_ne!(std::fs::read_to_string(&mine).unwrap(), "my own notes\n");
}

#[test]
fn every_bad_row_of_every_file_is_named_and_nothing_stored() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    let long = "s".repeat(300);
    let r = write(
        d.path(),
        "r.csv",
        &format!("sensor,time,bearing\nA,0,10\n{long},1,11\nB,2,north\nC,3,30\nD,4,1e9\n"),
    );
    // A UTC track beside reports in seconds.
    let t = write(
        d.path(),
        "t.csv",
        "time,x,y\n2024-05-01T00:00:00Z,0,0\n2024-05-01T00:00:01Z,1,0\n",
    );
    let bad_track = write(d.path(), "bad.csv", "time,x,y\n0,0,0\n1,1e300,0\n");
    let e = export::import(&db, Some(&r), &[t.clone(), bad_track.clone()]).unwrap_err();
    let m = e.to_string();
    let bad = bad_input(e);
    assert_eq!(bad.len(), 3, "{m}");
    let senloc_io::LoadError::BadRows(rows) = &bad[0] else {
        panic!("{m}")
    };
    assert_eq!(rows.file, r);
    let at: Vec<(usize, Option<&str>)> = rows
        .rows
        .iter()
        .map(|b| (b.line, b.error.field.as_deref()))
        .collect();
    assert_eq!(
        at,
        vec![
            (3, Some("sensor")),
            (4, Some("bearing")),
            (6, Some("bearing"))
        ],
        "{m}"
    );
    // The name's limit is the API's (256 characters), said as the API says it.
    assert!(
        rows.rows[0].error.message.contains(&format!(
            "longer than {} characters",
            senloc_station::model::MAX_NAME_CHARS
        )),
        "{m}"
    );
    // The kinds of time: nothing is stored, so the import's own first time decided; every
    // point of the UTC track is named.
    let senloc_io::LoadError::BadRows(track) = &bad[1] else {
        panic!("{m}")
    };
    assert_eq!(track.file, t);
    let lines: Vec<usize> = track.rows.iter().map(|b| b.line).collect();
    assert_eq!(lines, vec![2, 3], "{m}");
    let kind = &track.rows[0].error.message;
    assert!(!kind.contains("first data stored decided"), "{kind}");
    assert!(
        kind.contains(&format!(
            "the first time of this import ({}:2) is in seconds",
            r.display()
        )),
        "{kind}"
    );
    // The other track file's error, in the same run.
    let senloc_io::LoadError::Input(te) = &bad[2] else {
        panic!("{m}")
    };
    assert_eq!(
        (te.file.as_path(), te.line),
        (bad_track.as_path(), Some(3)),
        "{m}"
    );
    // Nothing stored, and no new database left behind; one that was there stays.
    for suffix in ["", "-wal", "-shm"] {
        assert!(
            !d.path().join(format!("s.sqlite{suffix}")).exists(),
            "{suffix}"
        );
    }
    let good = write(
        d.path(),
        "good.csv",
        "sensor,time,bearing
A,0,10
",
    );
    export::import(&db, Some(&good), &[]).unwrap();
    assert!(export::import(&db, Some(&r), &[]).is_err());
    assert_eq!(stored(&db).len(), 1, "the earlier import stays");
}

#[test]
fn a_report_that_contradicts_another_is_kept_out_and_a_resend_is_a_duplicate() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    // Line 4 resends line 2; line 5 gives A at time 0 another bearing.
    let r = write(
        d.path(),
        "r.csv",
        "sensor,time,bearing\nA,0,10\nB,0,20\nA,0,10\nA,0,12.5\nC,0,30\n",
    );
    let i = export::import(&db, Some(&r), &[]).unwrap();
    assert_eq!((i.reports_new, i.reports_duplicate), (3, 1));
    assert_eq!(i.conflicts, 1);
    let c = &i.conflicts_listed[0];
    assert_eq!((c.line, c.with_line), (5, Some(2)));
    assert_eq!((c.bearing_deg, c.with_bearing_deg), (12.5, 10.0));
    assert!(
        c.to_string()
            .contains("r.csv:5: sensor 'A', time 0: bearing 12.5 where line 2 has 10"),
        "{c}"
    );
    assert_eq!(
        stored(&db),
        vec![("A".into(), 10.0), ("B".into(), 20.0), ("C".into(), 30.0)]
    );
    // Against what is stored: a resend is a duplicate, another bearing a conflict.
    let again = write(
        d.path(),
        "again.csv",
        "sensor,time,bearing\nC,0,30\nB,0,21\nD,0,40\n",
    );
    let i = export::import(&db, Some(&again), &[]).unwrap();
    assert_eq!((i.reports_new, i.reports_duplicate, i.conflicts), (1, 1, 1));
    let c = &i.conflicts_listed[0];
    assert_eq!((c.line, c.with_line, c.with_bearing_deg), (3, None, 20.0));
    assert!(
        c.to_string().contains("where the report stored has 20"),
        "{c}"
    );
    // Many conflicts: counted, the first few listed.
    let mut text = String::from("sensor,time,bearing\n");
    for k in 0..20 {
        text.push_str(&format!("E,{k},1\nE,{k},2\n"));
    }
    let many = write(d.path(), "many.csv", &text);
    let i = export::import(&db, Some(&many), &[]).unwrap();
    assert_eq!((i.reports_new, i.conflicts), (20, 20));
    assert_eq!(i.conflicts_listed.len(), export::LISTED_CONFLICTS);
}

#[test]
fn a_track_point_moved_at_a_stored_time_refuses_the_import() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    let t = write(d.path(), "t.csv", TRACK);
    let r = write(d.path(), "r.csv", REPORTS);
    export::import(&db, None, std::slice::from_ref(&t)).unwrap();
    let i = export::import(&db, None, &[t]).unwrap();
    assert_eq!((i.points_new, i.points_duplicate), (0, 3));
    let moved = write(d.path(), "t.csv", "time,x,y\n2,25,0\n3,30,0\n");
    let e = export::import(&db, Some(&r), std::slice::from_ref(&moved)).unwrap_err();
    assert!(matches!(e, OpError::Input(_)), "{e}");
    let m = e.to_string();
    assert!(
        m.starts_with(&format!("{}:2: target '1'", moved.display())),
        "{m}"
    );
    assert!(m.contains("x 20") && m.contains("x 25"), "{m}");
    assert!(stored(&db).is_empty(), "nothing of the import stored: {m}");
}

#[test]
fn a_batch_of_two_kinds_of_time_says_the_batch_decided_not_the_store() {
    use senloc_station::db::{self, Report, Time};
    let d = tempfile::tempdir().unwrap();
    let mut c = db::open(&d.path().join("s.sqlite")).unwrap();
    let report = |time| Report {
        sensor: "A".into(),
        target: String::new(),
        time,
        bearing_deg: 1.0,
        weight: 1.0,
        sigma_deg: None,
        snr: None,
    };
    let tx = c.transaction().unwrap();
    let e =
        db::insert_reports(&tx, &[report(Time::Seconds(1.0)), report(Time::UtcNs(5))]).unwrap_err();
    let m = e.to_string();
    assert!(m.contains("this batch's first time is in seconds"), "{m}");
    drop(tx);
    // Once stored, the store decided.
    let tx = c.transaction().unwrap();
    db::insert_reports(&tx, &[report(Time::Seconds(1.0))]).unwrap();
    tx.commit().unwrap();
    let tx = c.transaction().unwrap();
    let m = db::insert_reports(&tx, &[report(Time::UtcNs(5))])
        .unwrap_err()
        .to_string();
    assert!(m.contains("the first data stored decided"), "{m}");
}

#[test]
fn an_import_of_too_many_track_files_is_refused_before_reading_any() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    let tracks: Vec<PathBuf> = (0..=export::MAX_IMPORT_TRACK_FILES)
        .map(|k| d.path().join(format!("missing-{k}.csv")))
        .collect();
    let e = export::import(&db, None, &tracks).unwrap_err();
    assert!(matches!(e, OpError::Input(_)), "{e}");
    assert!(e.to_string().contains("at most 1000"), "{e}");
}

/// A second station through another name of the database (a symbolic link, a hard link)
/// is refused: the lock is on the file, not on its name. Through the link the first
/// station's note is found and named; through a hard link it is not, and the refusal
/// still names the database. A start that fails to bind leaves no pid in the note.
#[test]
fn a_second_station_through_a_link_to_the_database_is_refused() {
    use senloc_station::lock::LockError;
    use senloc_station::{Station, StationError, StationOptions};
    let st = crate::common::start(|_| {});
    let db = st.db();
    let dir = db.parent().unwrap().to_path_buf();
    let other = dir.join("other");
    std::fs::create_dir(&other).unwrap();
    let link = other.join("station.sqlite");
    std::os::unix::fs::symlink(&db, &link).unwrap();
    let hard = dir.join("hard.sqlite");
    std::fs::hard_link(&db, &hard).unwrap();
    let on = |p: &Path| StationOptions {
        db: p.to_path_buf(),
        listen: "127.0.0.1:0".parse().unwrap(),
        ..StationOptions::new()
    };
    match Station::start(&on(&link)) {
        Err(StationError::Lock(LockError::Held { db: d, pid, addr })) => {
            assert_eq!(d, link);
            assert_eq!(pid, std::process::id().to_string());
            assert_eq!(addr, st.addr.to_string());
        }
        Err(other) => panic!("not the lock's refusal: {other}"),
        Ok(_) => panic!("a second station started through a symbolic link"),
    }
    match Station::start(&on(&hard)) {
        Err(StationError::Lock(e @ LockError::HeldElsewhere { .. })) => {
            let text = e.to_string();
            assert!(text.contains(&hard.display().to_string()), "{text}");
            assert!(text.contains("another station"), "{text}");
        }
        Err(other) => panic!("not the lock's refusal: {other}"),
        Ok(_) => panic!("a second station started through a hard link"),
    }
    // Neither refused start wrote a log of its own beside its name.
    assert!(!PathBuf::from(format!("{}-wal", hard.display())).exists());
    let kept = st.stop();
    // A start that fails to bind (the port is taken) leaves no pid in the note.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let o = StationOptions {
        listen: taken.local_addr().unwrap(),
        ..on(&db)
    };
    assert!(matches!(Station::start(&o), Err(StationError::Io(_))));
    let note = senloc_station::lock::lock_path(&db);
    assert_eq!(
        std::fs::read_to_string(&note).unwrap(),
        "",
        "{}",
        note.display()
    );
    drop(kept);
}

/// The database's path leads to a FIFO: refused without hanging, nothing written.
#[test]
fn a_database_that_is_a_fifo_is_refused() {
    use senloc_station::lock::LockError;
    use senloc_station::{Engine, StationError, StationOptions};
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    rustix::fs::mkfifoat(rustix::fs::CWD, &db, rustix::fs::Mode::from_raw_mode(0o600)).unwrap();
    let r = Engine::start(&StationOptions {
        db: db.clone(),
        ..StationOptions::new()
    });
    assert!(
        matches!(
            &r,
            Err(StationError::Lock(LockError::NotADatabase {
                what: "a FIFO",
                ..
            }))
        ),
        "{:?}",
        r.err()
    );
}

/// An import beside a running station is refused, naming it and saying what to do;
/// nothing is stored. Once it stopped, the import goes through.
#[test]
fn an_import_beside_a_running_station_is_refused_naming_it() {
    let st = crate::common::start(|_| {});
    let db = st.db();
    let d = tempfile::tempdir().unwrap();
    let r = write(d.path(), "in.csv", REPORTS);
    let Err(OpError::Input(text)) = export::import(&db, Some(&r), &[]) else {
        panic!("an import beside a running station was not refused");
    };
    for part in [
        db.display().to_string(),
        std::process::id().to_string(),
        st.addr.to_string(),
        "Stop it".to_string(),
        "POST /v1/reports".to_string(),
    ] {
        assert!(text.contains(&part), "{part} not in: {text}");
    }
    let kept = st.stop();
    assert!(stored(&db).is_empty());
    let i = export::import(&db, Some(&r), &[]).expect("an import once the station stopped");
    assert_eq!(i.reports_new, 3);
    // The import let go of the database: a station starts on it.
    let s = senloc_station::Station::start(&senloc_station::StationOptions {
        db: db.clone(),
        listen: "127.0.0.1:0".parse().unwrap(),
        ..senloc_station::StationOptions::new()
    })
    .expect("a station after the import");
    s.shutdown();
    s.wait().unwrap();
    drop(kept);
}

/// A backup beside a connection that commits without pause ends (in steps it would start
/// again at each commit, and end only once the writes stop), and the copy is whole: it
/// passes SQLite's integrity check and holds every row committed before it began, as one
/// unbroken run from the first.
#[test]
fn a_backup_beside_continuous_writes_ends_whole() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("s.sqlite");
    {
        let c = senloc_station::db::open(&db).unwrap();
        c.execute_batch(
            "CREATE TABLE filler (id INTEGER PRIMARY KEY, pad BLOB);
             CREATE TABLE w (id INTEGER PRIMARY KEY, v INTEGER);",
        )
        .unwrap();
        // About 2,500 pages: ten steps of 256 for a copy in steps.
        let tx = c.unchecked_transaction().unwrap();
        for _ in 0..2_500 {
            tx.execute("INSERT INTO filler (pad) VALUES (zeroblob(4000))", [])
                .unwrap();
        }
        tx.commit().unwrap();
    }
    let done = Arc::new(AtomicBool::new(false));
    let committed = Arc::new(AtomicI64::new(0));
    // Bounded, so that a backup that cannot end while writes go on fails the test rather
    // than hanging it: the writer stops after this many commits, far more than a
    // one-step copy of 10 MB waits for.
    const MOST: i64 = 200_000;
    let writer = {
        let (db, done, committed) = (db.clone(), done.clone(), committed.clone());
        std::thread::spawn(move || {
            let c = senloc_station::db::open(&db).unwrap();
            let mut n = 0;
            while !done.load(Ordering::SeqCst) && n < MOST {
                n += 1;
                c.execute("INSERT INTO w (id, v) VALUES (?1, ?1)", [n])
                    .unwrap();
                committed.store(n, Ordering::SeqCst);
            }
            n
        })
    };
    while committed.load(Ordering::SeqCst) < 100 {
        std::thread::yield_now();
    }
    let before = committed.load(Ordering::SeqCst);
    let copy = d.path().join("copy.sqlite");
    export::backup(&db, &copy).expect("the backup ends");
    let at_end = committed.load(Ordering::SeqCst);
    done.store(true, Ordering::SeqCst);
    let written = writer.join().unwrap();
    assert!(
        at_end < MOST && at_end > before,
        "the backup ended only after the writes: {before} rows before it, {at_end} at its \
         end, {written} in all"
    );
    // The copy is one file: no journal or log of an unfinished copy beside it.
    for suffix in ["-journal", "-wal"] {
        assert!(!PathBuf::from(format!("{}{suffix}", copy.display())).exists());
    }
    let c = rusqlite::Connection::open(&copy).unwrap();
    let ok: String = c
        .query_row("PRAGMA integrity_check", [], |r| r.get(0))
        .unwrap();
    assert_eq!(ok, "ok");
    let (n, top): (i64, i64) = c
        .query_row("SELECT count(*), coalesce(max(id), 0) FROM w", [], |r| {
            Ok((r.get(0)?, r.get(1)?))
        })
        .unwrap();
    assert!(
        top >= before,
        "{top} rows copied, {before} committed before"
    );
    assert_eq!(n, top, "the rows copied are one run from the first");
    let filler: i64 = c
        .query_row("SELECT count(*) FROM filler", [], |r| r.get(0))
        .unwrap();
    assert_eq!(filler, 2_500);
}

/// A failed backup (the source is not a database) leaves no partial copy behind.
#[test]
fn a_failed_backup_removes_its_partial_copy() {
    let d = tempfile::tempdir().unwrap();
    let db = write(d.path(), "s.sqlite", &"not a database\n".repeat(400));
    let copy = d.path().join("copy.sqlite");
    assert!(export::backup(&db, &copy).is_err());
    for suffix in ["", "-journal", "-wal"] {
        let p = PathBuf::from(format!("{}{suffix}", copy.display()));
        assert!(!p.exists(), "{} left", p.display());
    }
}
