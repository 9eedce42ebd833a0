//! The schema: a database made by an older version opens, migrates, and keeps its data;
//! a stored row reads back as written.

use senloc_station::db;

#[test]
fn a_version_1_database_opens_and_migrates_keeping_its_reports() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("old.sqlite");
    {
        let mut c = db::open_unmigrated(&path).unwrap();
        db::migrate_to(&c, 1).unwrap();
        assert_eq!(db::schema_version(&c).unwrap(), 1);
        let tx = c.transaction().unwrap();
        let r = db::Report {
            sensor: "S1".into(),
            target: String::new(),
            time: db::Time::Seconds(1.5),
            bearing_deg: 10.0,
            weight: 1.0,
            sigma_deg: None,
            snr: None,
        };
        assert_eq!(db::insert_reports(&tx, &[r]).unwrap(), (1, 0));
        tx.commit().unwrap();
        // Version 1 has no history of estimates.
        assert!(c.prepare("SELECT * FROM estimates").is_err());
    }
    let c = db::open(&path).unwrap();
    assert_eq!(db::schema_version(&c).unwrap(), db::SCHEMA_VERSION);
    let rows = db::reports_after(&c, 0, 10).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].report.sensor, "S1");
    assert_eq!(rows[0].report.time, db::Time::Seconds(1.5));
    assert!(db::history(&c, "S1").unwrap().is_empty());
    drop(c);
    // Opening again changes nothing, and the station starts on it.
    let c = db::open(&path).unwrap();
    assert_eq!(db::schema_version(&c).unwrap(), db::SCHEMA_VERSION);
    drop(c);
    let s = senloc_station::Station::start(&senloc_station::StationOptions {
        db: path.clone(),
        listen: "127.0.0.1:0".parse().unwrap(),
        ..senloc_station::StationOptions::new()
    })
    .unwrap();
    let h = crate::http::get(s.addr(), "/healthz").json();
    assert_eq!(h["schema_version"], db::SCHEMA_VERSION);
    s.shutdown();
    s.wait().unwrap();
}

#[test]
fn a_newer_database_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("new.sqlite");
    let c = db::open(&path).unwrap();
    c.execute(
        "INSERT INTO schema_migrations (version, applied_ms) VALUES (?1, 0)",
        [db::SCHEMA_VERSION + 1],
    )
    .unwrap();
    drop(c);
    let e = db::open(&path).unwrap_err().to_string();
    assert!(e.contains("newer"), "{e}");
}

#[test]
fn the_database_is_in_wal_mode_with_full_sync() {
    let dir = tempfile::tempdir().unwrap();
    let c = db::open(&dir.path().join("x.sqlite")).unwrap();
    let mode: String = c
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    let sync: i64 = c.query_row("PRAGMA synchronous", [], |r| r.get(0)).unwrap();
    assert_eq!(mode, "wal");
    assert_eq!(sync, 2, "synchronous=FULL is 2");
}

#[test]
fn a_stored_report_reads_back_every_column_and_when_it_came() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = db::open(&dir.path().join("x.sqlite")).unwrap();
    let r = db::Report {
        sensor: "S1".into(),
        target: "T1".into(),
        time: db::Time::UtcNs(1_700_000_000_123_456_789),
        bearing_deg: 271.25,
        weight: 0.5,
        sigma_deg: Some(1.5),
        snr: Some(12.0),
    };
    let before = db::now_ms();
    let tx = c.transaction().unwrap();
    assert_eq!(
        db::insert_reports(&tx, std::slice::from_ref(&r)).unwrap(),
        (1, 0)
    );
    tx.commit().unwrap();
    let after = db::now_ms();
    let rows = db::reports_after(&c, 0, 10).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].report, r);
    assert!(rows[0].id > 0);
    assert!(
        (before..=after).contains(&rows[0].received_ms),
        "received at {} outside {before}..={after}",
        rows[0].received_ms
    );
}

/// A history stored before the settings versions were kept (schema 2) migrates with no
/// version (null); the estimates stored after name theirs, in the history and in the
/// export's `estimates.json`.
#[test]
fn a_version_2_history_migrates_with_no_settings_version_and_new_estimates_name_theirs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v2.sqlite");
    {
        let c = db::open_unmigrated(&path).unwrap();
        db::migrate_to(&c, 2).unwrap();
        for sensor in ["OLD", "BOTH"] {
            c.execute(
                "INSERT INTO estimates (sensor, solved_ms, config, record) VALUES (?1, 5, '{}', ?2)",
                [sensor, &format!("{{\"id\":\"{sensor}\",\"status\":\"located\"}}")],
            )
            .unwrap();
        }
        // Version 2 has no column for it.
        assert!(c.prepare("SELECT settings_version FROM estimates").is_err());
    }
    let c = db::open(&path).unwrap();
    assert_eq!(db::schema_version(&c).unwrap(), db::SCHEMA_VERSION);
    // And on to the refinements of version 4.
    assert!(
        c.prepare("SELECT id, made_ms, summary FROM refinements")
            .is_ok()
    );
    let old = db::history(&c, "OLD").unwrap();
    assert_eq!(old.len(), 1);
    assert_eq!(old[0].settings_version, None);
    assert_eq!(old[0].solved_ms, 5);
    db::insert_estimates(
        &c,
        &[db::EstimateRow {
            sensor: "BOTH".into(),
            solved_ms: 9,
            config: "{}".into(),
            settings_version: 7,
            record: "{\"id\":\"BOTH\",\"status\":\"located\"}".into(),
        }],
    )
    .unwrap();
    let both = db::history(&c, "BOTH").unwrap();
    let versions: Vec<(i64, Option<u64>)> = both
        .iter()
        .map(|e| (e.solved_ms, e.settings_version))
        .collect();
    assert_eq!(versions, [(9, Some(7)), (5, None)], "newest first");
    drop(c);
    let out = dir.path().join("export");
    let e = senloc_station::export::export(&path, &out, false).unwrap();
    assert_eq!(e.estimates, 2);
    let est: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("estimates.json")).unwrap())
            .unwrap();
    let by: std::collections::BTreeMap<&str, &serde_json::Value> = est["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["id"].as_str().unwrap(), &s["settings_version"]))
        .collect();
    assert_eq!(by["BOTH"], &serde_json::json!(7));
    assert_eq!(by["OLD"], &serde_json::Value::Null);
}
