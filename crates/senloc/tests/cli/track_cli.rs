//! `senloc track`: a located field's results and a vehicle's reports in, the path out
//! (CSV, GeoJSON), with the exit codes of `locate`.

use crate::util::{s, senloc, stderr, stdout};
use std::fmt::Write as _;

const C: f64 = 340.0;
const SENSORS: [(f64, f64, f64); 5] = [
    (-800.0, 600.0, 2.0),
    (0.0, -700.0, -1.0),
    (700.0, 500.0, 3.0),
    (-300.0, -400.0, 0.0),
    (400.0, 900.0, -2.0),
];

/// The vehicle: east along y = 100 at 10 m/s from x = -1000 at t = 0.
fn at(t: f64) -> (f64, f64) {
    (-1000.0 + 10.0 * t, 100.0)
}

fn field_json(origin: bool) -> String {
    let sensors: Vec<serde_json::Value> = SENSORS
        .iter()
        .enumerate()
        .map(|(i, &(x, y, b))| {
            let mut v = serde_json::json!({
                "id": format!("S{i}"), "x": x, "y": y, "bias_deg": b, "method": "ml",
                "sd_x": 3.0, "sd_y": 4.0, "cov_xy": 1.0, "sd_bias_deg": 0.2, "sigma_deg": 0.5,
            });
            if origin {
                v["origin_lat"] = 48.0.into();
                v["origin_lon"] = 11.0.into();
            }
            v
        })
        .collect();
    serde_json::json!({ "sensors": sensors, "failed": [] }).to_string()
}

/// Reports every second of reception from 5 to 195 s, the emission time by fixed point
/// (the vehicle is far slower than sound), bearings exact plus the bias.
fn reports_csv(only: Option<usize>) -> String {
    let mut out = String::from("sensor,time,bearing\n");
    for (i, &(x, y, b)) in SENSORS.iter().enumerate() {
        if only.is_some_and(|k| k != i) {
            continue;
        }
        for k in 5..=195 {
            let t = k as f64 + 0.01 * i as f64;
            let mut tau = t;
            for _ in 0..60 {
                let p = at(tau);
                tau = t - (p.0 - x).hypot(p.1 - y) / C;
            }
            let p = at(tau);
            let bearing = ((p.0 - x).atan2(p.1 - y).to_degrees() + b).rem_euclid(360.0);
            writeln!(out, "S{i},{t},{bearing:.6}").unwrap();
        }
    }
    out
}

#[test]
fn tracks_a_vehicle_through_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.json");
    let reps = dir.path().join("reports.csv");
    std::fs::write(&field, field_json(true)).unwrap();
    std::fs::write(&reps, reports_csv(None)).unwrap();
    let o = senloc(&[
        "track",
        "--field",
        s(&field),
        "--reports",
        s(&reps),
        "--sound-speed",
        "340",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..6], &["target", "t", "x", "y", "vx", "vy"]);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut rows = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let t: f64 = f[1].parse().unwrap();
        assert_eq!(f[col("status")], "tracked", "{line}");
        if (20.0..180.0).contains(&t) {
            let (x, y) = (f[2].parse::<f64>().unwrap(), f[3].parse::<f64>().unwrap());
            let truth = at(t);
            assert!((x - truth.0).hypot(y - truth.1) < 3.0, "{line}");
            // The field's uncertainty widens the ellipse over the sensors taken as exact.
            let sd: f64 = f[col("sd_x")].parse().unwrap();
            let sd_exact: f64 = f[col("sd_x_exact")].parse().unwrap();
            assert!(sd > sd_exact, "{line}");
            rows += 1;
        }
    }
    assert!(rows > 150);
    // GeoJSON: the path and its ellipses.
    let o = senloc(&[
        "track",
        "--field",
        s(&field),
        "--reports",
        s(&reps),
        "--sound-speed",
        "340",
        "--format",
        "geojson",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let kinds: Vec<&str> = v["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f["properties"]["kind"].as_str())
        .collect();
    assert!(
        kinds.contains(&"path") && kinds.contains(&"track_point"),
        "{kinds:?}"
    );
}

#[test]
fn one_sensor_is_not_a_path_and_bad_input_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.json");
    let reps = dir.path().join("reports.csv");
    std::fs::write(&field, field_json(false)).unwrap();
    std::fs::write(&reps, reports_csv(Some(0))).unwrap();
    let o = senloc(&["track", "--field", s(&field), "--reports", s(&reps)]);
    // Unlabelled: one sensor's lines never cross, so no path starts; a result, exit 3.
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("no target found"), "{}", stderr(&o));
    assert_eq!(
        stdout(&o).lines().count(),
        1,
        "the header alone: {}",
        stdout(&o)
    );
    // GeoJSON of a field with no origin: refused before anything is written.
    let o = senloc(&[
        "track",
        "--field",
        s(&field),
        "--reports",
        s(&reps),
        "--format",
        "geojson",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());
    let o = senloc(&[
        "track",
        "--field",
        "/nonexistent.json",
        "--reports",
        s(&reps),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
