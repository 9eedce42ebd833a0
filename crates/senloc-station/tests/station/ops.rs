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
