//! Reading from real files, and writing then reading back: the formats round-trip exactly.

use std::path::Path;

use crate::util::parse_reports;
use senloc_core::{SampledTrack, Track, TrackSample, Trajectory};
use senloc_io::{
    LoadOptions, ReportRow, SensorFailure, SensorResult, load, write_reports_csv,
    write_results_json, write_track_csv,
};

/// The reports of a file whose times are seconds, as rows.
fn read_reports(p: &Path) -> Result<Vec<ReportRow>, senloc_io::InputError> {
    Ok(senloc_io::read_reports_timed(p)?
        .into_iter()
        .map(|r| r.row)
        .collect())
}

fn sample(t: f64, x: f64, y: f64, z: f64) -> TrackSample {
    TrackSample { t, x, y, z }
}

/// Values whose decimal text is long or unusual, to catch any loss in formatting.
const AWKWARD: [f64; 6] = [
    0.1 + 0.2,
    1e-300,
    1.0 / 3.0,
    -0.0,
    123_456_789.123_456_79,
    2.5e17,
];

#[test]
fn reports_round_trip_through_a_file() {
    let rows: Vec<ReportRow> = AWKWARD
        .iter()
        .enumerate()
        .map(|(i, &v)| ReportRow {
            sensor: if i % 2 == 0 {
                "north, hill".into()
            } else {
                "s\"2\"".into()
            },
            target: Some(format!("t{}", i % 3)),
            // Awkward digits within the readers' limits of sense (fmod is exact).
            time: v % 1e10,
            bearing_deg: (-v * 7.0) % 720.0,
            weight: (v.abs() % 1e8) + 0.7,
            sigma_deg: Some((v.abs() % 179.0) + 0.25),
            snr: None,
            line: i + 2,
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("reports.csv");
    write_reports_csv(std::fs::File::create(&path).unwrap(), &rows).unwrap();
    let back = read_reports(&path).unwrap();
    assert_eq!(back, rows);
    for (a, b) in back.iter().zip(&rows) {
        // -0.0 == 0.0, so compare the bits as well.
        assert_eq!(a.time.to_bits(), b.time.to_bits());
    }
}

#[test]
fn reports_without_target_come_back_as_target_1() {
    let rows = vec![ReportRow {
        sensor: "s".into(),
        target: None,
        time: 1.0,
        bearing_deg: 2.0,
        weight: 1.0,
        sigma_deg: None,
        snr: None,
        line: 2,
    }];
    let mut buf = Vec::new();
    write_reports_csv(&mut buf, &rows).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert_eq!(text, "sensor,target,time,bearing,weight\ns,1,1,2,1\n");
    let back = senloc_io::parse_reports_timed(&text, Path::new("r.csv")).unwrap();
    assert_eq!(back[0].row.target.as_deref(), Some("1"));
}

#[test]
fn track_round_trip_and_assembly() {
    let a = SampledTrack::new(vec![
        sample(0.0, AWKWARD[0], AWKWARD[1], 150.0),
        // A long decimal within the 10^7 m a local coordinate may be.
        sample(AWKWARD[2], 1000.0, -AWKWARD[4] / 100.0, AWKWARD[3]),
        sample(100.0, 2000.0, 0.0, 150.0),
    ])
    .unwrap();
    let b = SampledTrack::new(vec![
        sample(-5.0, 0.0, 0.0, 0.0),
        sample(5.0, 0.0, 100.0, 0.0),
    ])
    .unwrap();
    let tracks = vec![
        ("alpha".to_string(), a.clone()),
        ("beta".to_string(), b.clone()),
    ];
    let dir = tempfile::tempdir().unwrap();
    let tpath = dir.path().join("track.csv");
    write_track_csv(std::fs::File::create(&tpath).unwrap(), &tracks).unwrap();
    let file = senloc_io::read_track_file(&tpath, None).unwrap();
    assert_eq!(file.tracks.len(), 2);
    assert_eq!(file.tracks[0].id.as_deref(), Some("alpha"));
    assert_eq!(file.tracks[1].first_line, 5);

    let rpath = dir.path().join("reports.csv");
    std::fs::write(
        &rpath,
        "sensor,target,time,bearing\ns,beta,0,90\ns,alpha,50,45\n",
    )
    .unwrap();
    let loaded = load(&rpath, &[tpath], &LoadOptions::default()).unwrap();
    let d = &loaded.dataset;
    // The tracks come back exactly, through the loader.
    assert_eq!(d.tracks[0].1, Track::Sampled(a));
    assert_eq!(d.tracks[1].1, Track::Sampled(b));
    let data = d.sensor_data(0);
    assert_eq!(data.passes.len(), 2);
    assert_eq!(data.passes[0].target, "alpha");
    assert_eq!(data.passes[0].track.span(), (0.0, 100.0));
    assert_eq!(data.passes[1].reports[0].bearing, 90f64.to_radians());
}

#[test]
fn file_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.csv");
    let e = read_reports(&missing).unwrap_err();
    assert_eq!(e.file, missing);
    assert_eq!(e.line, None);
    assert!(e.message.starts_with("cannot read the file"), "{e}");

    let latin1 = dir.path().join("latin1.csv");
    std::fs::write(&latin1, b"time,x,y\n0,0,0\n1,0,0\n# caf\xe9\n").unwrap();
    let e = senloc_io::read_track_file(&latin1, None).unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    assert!(e.message.contains("not UTF-8"), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("{}:4: ", latin1.display())),
        "{e}"
    );
}

#[test]
fn results_json_parses_back() {
    let ok = vec![
        SensorResult {
            id: "s1".into(),
            x: 2500.5,
            y: 499.75,
            bias_deg: 0.125,
            n_reports: 48,
            method: "classic".into(),
            bias_estimated: true,
            bias_spread_deg: Some(0.01),
            n_triplets: Some(11),
            increments: Some(vec![13]),
            passes: Some(2),
            ..SensorResult::default()
        },
        SensorResult {
            id: "s2".into(),
            x: -1.0,
            y: 2.0,
            bias_deg: 0.0,
            n_reports: 10,
            method: "classic".into(),
            bias_estimated: false,
            bias_spread_deg: None,
            n_triplets: None,
            increments: None,
            passes: None,
            ..SensorResult::default()
        },
    ];
    let failed = vec![SensorFailure::new(
        "s3",
        "degenerate geometry: the bearings do not move",
    )];
    let mut buf = Vec::new();
    write_results_json(&mut buf, &ok, &failed).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&buf).unwrap();
    let sensors = v["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), 2);
    assert_eq!(sensors[0]["id"], "s1");
    assert_eq!(sensors[0]["x"], 2500.5);
    assert_eq!(sensors[0]["increments"], serde_json::json!([13]));
    assert_eq!(sensors[0]["bias_estimated"], true);
    assert_eq!(sensors[1]["n_triplets"], serde_json::Value::Null);
    assert_eq!(sensors[1]["passes"], serde_json::Value::Null);
    assert_eq!(v["failed"][0]["id"], "s3");
    assert_eq!(v["failed"][0]["error"], failed[0].error);

    let mut buf = Vec::new();
    write_results_json(&mut buf, &[], &[]).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&buf).unwrap();
    assert_eq!(v, serde_json::json!({"sensors": [], "failed": []}));
}

#[test]
fn big_files_parse_in_chunks_with_the_right_lines() {
    // Over 2 MB, so the rows are parsed in parallel chunks split at line ends.
    let mut text = String::from("sensor,time,bearing\n");
    for i in 0..120_000 {
        text.push_str(&format!("s{},{}.25,{}\n", i % 7, i, (i % 360) as f64 + 0.5));
    }
    assert!(text.len() > 2 << 20);
    let rows = parse_reports(&text, Path::new("big.csv")).unwrap();
    assert_eq!(rows.len(), 120_000);
    for (i, r) in rows.iter().enumerate().step_by(9973) {
        assert_eq!(r.line, i + 2);
        assert_eq!(r.time, i as f64 + 0.25);
        assert_eq!(r.sensor, format!("s{}", i % 7));
    }
    // Errors far into the file, in a later chunk, name their own line; the earliest wins.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[99_001] = "s1,oops,3".into();
    lines[110_001] = "s1,4".into();
    let bad = lines.join("\n") + "\n";
    let e = parse_reports(&bad, Path::new("big.csv")).unwrap_err();
    assert_eq!(e.line, Some(99_002), "{e}");
    assert_eq!(e.field.as_deref(), Some("time"));
    lines[99_001] = "s1,5,3".into();
    let bad = lines.join("\n") + "\n";
    let e = parse_reports(&bad, Path::new("big.csv")).unwrap_err();
    assert_eq!(e.line, Some(110_002), "{e}");
    assert!(e.message.contains("2 fields"), "{e}");
}

#[cfg(unix)]
#[test]
fn an_output_keeps_the_mode_it_replaces_and_a_new_one_is_made_like_any_file() {
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let d = tempfile::tempdir().unwrap();
    let old = d.path().join("results.json");
    std::fs::write(&old, "old").unwrap();
    std::fs::set_permissions(&old, std::fs::Permissions::from_mode(0o640)).unwrap();
    senloc_io::files::write_atomic(&old, b"new").unwrap();
    assert_eq!(std::fs::read_to_string(&old).unwrap(), "new");
    assert_eq!(mode(&old), 0o640);
    // Not the temporary file's private 0600: what `std::fs::write` gives a new file.
    let new = d.path().join("new.json");
    senloc_io::files::write_atomic(&new, b"x").unwrap();
    let reference = d.path().join("reference");
    std::fs::write(&reference, "x").unwrap();
    assert_eq!(mode(&new), mode(&reference));
}
