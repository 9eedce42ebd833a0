//! End-to-end tests of real-world data: `senloc simulate --geodetic` writes the appendix A
//! field on the earth (GPX, NMEA, lat/lon CSV, UTC reports, lat/lon truth), `senloc locate`
//! finds it from each format, and bad GPS input is refused with file, line and exit 2.

use crate::util::{senloc, stderr, write};

use std::path::Path;
use std::process::Output;

use geographiclib_rs::{Geodesic, InverseGeodesic};

const ORIGIN: &str = "45.07,7.68";
const GROUND: &str = "250";

/// The noise-free appendix A field (100,000 bins) with x = y = 0 at 45.07 N, 7.68 E and
/// the sensors' ground 250 m above the ellipsoid.
fn field() -> tempfile::TempDir {
    crate::util::simulated(
        "appendix-a.toml",
        3,
        &["--geodetic", ORIGIN, "--ground-alt", GROUND],
    )
}

struct Truth {
    sensor: String,
    lat: f64,
    lon: f64,
    bias_deg: f64,
}

fn truth(dir: &Path) -> Vec<Truth> {
    let text = std::fs::read_to_string(dir.join("truth-latlon.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("sensor,lat,lon,bias_deg"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Truth {
                sensor: f[0].into(),
                lat: f[1].parse().unwrap(),
                lon: f[2].parse().unwrap(),
                bias_deg: f[3].parse().unwrap(),
            }
        })
        .collect()
}

fn locate(dir: &Path, reports: &str, track: &str, extra: &[&str]) -> Output {
    let r = dir.join(reports);
    let t = dir.join(track);
    let mut a = vec![
        "locate",
        "--reports",
        r.to_str().unwrap(),
        "--track",
        t.to_str().unwrap(),
        "--temperature",
        "15",
    ];
    a.extend_from_slice(extra);
    senloc(&a)
}

/// Each located sensor's distance (m, GeographicLib) from its truth, and its bias error.
fn errors(o: &Output, truth: &[Truth]) -> Vec<(f64, f64)> {
    assert!(o.status.success(), "{}", stderr(o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = Geodesic::wgs84();
    let sensors = v["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), truth.len());
    truth
        .iter()
        .map(|t| {
            let s = sensors
                .iter()
                .find(|s| s["id"] == t.sensor.as_str())
                .unwrap();
            let (lat, lon) = (s["lat"].as_f64().unwrap(), s["lon"].as_f64().unwrap());
            let d: f64 = g.inverse(lat, lon, t.lat, t.lon);
            (d, s["bias_deg"].as_f64().unwrap() - t.bias_deg)
        })
        .collect()
}

#[test]
fn every_gps_format_finds_the_truth() {
    let dir = field();
    let truth = truth(dir.path());
    for track in ["track.gpx", "T1.nmea", "track-latlon.csv"] {
        for method in ["ml", "classic"] {
            let o = locate(
                dir.path(),
                "reports-utc.csv",
                track,
                &["--ground-alt", GROUND, "--method", method],
            );
            for (d, db) in errors(&o, &truth) {
                // Noise-free with 0.0036 degree bins: within a metre (the requirement; the
                // local field gives millimetres for ml, decimetres for classic), and the
                // bias against true north within 0.01 degree (the bins are 0.0036).
                println!("{track} {method}: {d:.4} m, bias {db:.6} deg");
                assert!(d < 1.0, "{track} {method}: {d} m off");
                assert!(db.abs() < 0.01, "{track} {method}: bias {db} off");
            }
        }
    }
    let o = locate(
        dir.path(),
        "reports-utc.csv",
        "track.gpx",
        &["--ground-alt", GROUND],
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The data set's epoch: the first GPS fix (17 s before the simulation's 09:30:00).
    assert_eq!(v["time_epoch"], "2024-05-14T09:29:43Z");
    assert_eq!(v["sensors"][0]["time_epoch"], "2024-05-14T09:29:43Z");
    assert_eq!(v["origin"]["ground_alt_m"], 250.0);
    assert!(v["sensors"][0]["origin_lat"].is_number());
    // The simulated log gives an RMC and a GGA sentence for every fix: taking the GGA
    // fixes leaves nothing out, and nothing is said of it (the reader's tests show the
    // notice where RMC fixes are left out).
    let o = locate(
        dir.path(),
        "reports-utc.csv",
        "T1.nmea",
        &["--ground-alt", GROUND],
    );
    assert!(
        !stderr(&o).contains("the track is the GGA fixes"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn without_ground_altitude_the_lowest_fix_is_assumed_and_said() {
    let dir = field();
    let o = locate(dir.path(), "reports-utc.csv", "track.gpx", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = v["input_warnings"][0].as_str().unwrap();
    assert!(w.contains("lowest altitude, 450 m"), "{w}");
    assert!(stderr(&o).contains("senloc: warning: no ground altitude given"));
}

#[test]
fn reports_in_seconds_need_the_epoch_of_a_gps_track() {
    let dir = field();
    let o = locate(
        dir.path(),
        "reports.csv",
        "track.gpx",
        &["--ground-alt", GROUND],
    );
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("reports.csv:2: field 'time'"), "{e}");
    assert!(e.contains("seconds cannot be matched to UTC times"), "{e}");
    assert!(e.contains("--time-epoch"), "{e}");
    // The simulation's second 0 is 09:30:00 UTC (simulate's default --epoch).
    let o = locate(
        dir.path(),
        "reports.csv",
        "track.gpx",
        &[
            "--ground-alt",
            GROUND,
            "--time-epoch",
            "2024-05-14T09:30:00Z",
        ],
    );
    for (d, _) in errors(&o, &truth(dir.path())) {
        assert!(d < 1.0, "{d} m off");
    }
    // A receiver clock 2 s fast, corrected by --time-offset -2.
    let shifted = std::fs::read_to_string(dir.path().join("reports.csv"))
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return l.to_string();
            }
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            f[2] = (f[2].parse::<f64>().unwrap() + 2.0).to_string();
            f.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(dir.path().join("fast.csv"), shifted).unwrap();
    let o = locate(
        dir.path(),
        "fast.csv",
        "track.gpx",
        &[
            "--ground-alt",
            GROUND,
            "--time-epoch",
            "2024-05-14T09:30:00Z",
            "--time-offset",
            "-2",
        ],
    );
    for (d, _) in errors(&o, &truth(dir.path())) {
        assert!(d < 1.0, "{d} m off");
    }
}

/// A given bias is against true north: with the origin 14 km west of the sensors, true
/// north there is 0.13 degree off the frame's y axis, which would move a sensor 1 km from
/// the track by about 2 m if the bias were taken as the frame's.
#[test]
fn a_given_bias_is_against_true_north() {
    let dir = field();
    let truth = truth(dir.path());
    let bias = truth.iter().map(|t| t.bias_deg).sum::<f64>() / truth.len() as f64;
    let bias = bias.to_string();
    let o = locate(
        dir.path(),
        "reports-utc.csv",
        "track.gpx",
        &[
            "--ground-alt",
            GROUND,
            "--origin",
            "45.07,7.53",
            "--bias",
            &bias,
        ],
    );
    for (d, db) in errors(&o, &truth) {
        assert!(d < 1.0, "{d} m off");
        assert!(db.abs() < 1e-4, "{db}");
    }
}

/// Twice the signed area of a ring (positive: counter-clockwise), about its first vertex,
/// since the noise-free ellipses are millimetres across at 45 degrees of latitude.
fn ring_area(ring: &[Vec<f64>]) -> f64 {
    let (x0, y0) = (ring[0][0], ring[0][1]);
    ring.windows(2)
        .map(|w| (w[0][0] - x0) * (w[1][1] - y0) - (w[1][0] - x0) * (w[0][1] - y0))
        .sum()
}

#[test]
fn geojson_and_kml_of_the_answer() {
    let dir = field();
    let o = locate(
        dir.path(),
        "reports-utc.csv",
        "track.gpx",
        &["--ground-alt", GROUND, "--format", "geojson", "--rays"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let fc: geojson::FeatureCollection = String::from_utf8(o.stdout)
        .unwrap()
        .parse::<geojson::GeoJson>()
        .unwrap()
        .try_into()
        .unwrap();
    let kind = |f: &geojson::Feature| {
        f.properties.as_ref().unwrap()["kind"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let count = |k: &str| fc.features.iter().filter(|f| kind(f) == k).count();
    assert_eq!(count("sensor"), 3);
    assert_eq!(count("ellipse95"), 3);
    assert_eq!(count("track"), 1);
    let reports = std::fs::read_to_string(dir.path().join("reports-utc.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(count("ray"), reports);
    let truth = truth(dir.path());
    let g = Geodesic::wgs84();
    for f in &fc.features {
        match &f.geometry.as_ref().unwrap().value {
            geojson::GeometryValue::Polygon { coordinates } => {
                let ring: Vec<Vec<f64>> = coordinates[0]
                    .iter()
                    .map(|p| p.as_slice().to_vec())
                    .collect();
                assert_eq!(ring.first(), ring.last());
                assert!(ring_area(&ring) > 0.0, "counter-clockwise");
            }
            geojson::GeometryValue::Point { coordinates } => {
                let id = f.properties.as_ref().unwrap()["id"].as_str().unwrap();
                let t = truth.iter().find(|t| t.sensor == id).unwrap();
                let d: f64 = g.inverse(coordinates[1], coordinates[0], t.lat, t.lon);
                assert!(d < 1.0, "{id}: {d} m (longitude first?)");
            }
            _ => {}
        }
    }
    // Rays end near the track: the target's range at emission, along the bearing.
    let o = locate(
        dir.path(),
        "reports-utc.csv",
        "track.gpx",
        &["--ground-alt", GROUND, "--format", "kml"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let k: kml::Kml = text.parse().unwrap();
    assert!(matches!(k, kml::Kml::KmlDocument(_)));
    assert_eq!(text.matches("<Placemark>").count(), 7);
}

#[test]
fn gis_output_of_local_tracks_needs_an_origin() {
    let dir = field();
    let o = locate(
        dir.path(),
        "reports.csv",
        "track.csv",
        &["--format", "geojson"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("give --origin LAT,LON"),
        "{}",
        stderr(&o)
    );
    // With the simulation's origin the local answer is on the earth, at the truth.
    let o = locate(
        dir.path(),
        "reports.csv",
        "track.csv",
        &["--origin", ORIGIN, "--ground-alt", GROUND],
    );
    for (d, db) in errors(&o, &truth(dir.path())) {
        assert!(d < 1.0 && db.abs() < 0.01, "{d} m, {db} deg");
    }
    let o = locate(dir.path(), "reports.csv", "track.csv", &["--rays"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bad_gps_input_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reports = write(
        d,
        "r.csv",
        "sensor,time,bearing\nA,2024-05-14T09:30:05Z,10\n",
    );
    let gpx = |pts: &str| {
        format!(
            "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\">\n<trk><trkseg>\n{pts}</trkseg></trk>\n</gpx>\n"
        )
    };
    let pt = |lat: &str, t: &str| {
        format!("<trkpt lat=\"{lat}\" lon=\"7\"><time>2024-05-14T09:30:{t}Z</time></trkpt>\n")
    };
    let no_time = write(
        d,
        "no-time.gpx",
        &gpx(&format!(
            "{}<trkpt lat=\"45\" lon=\"7\"></trkpt>\n",
            pt("45", "00")
        )),
    );
    let bad_lat = write(
        d,
        "lat.gpx",
        &gpx(&format!("{}{}", pt("45", "00"), pt("95", "01"))),
    );
    let gap = write(
        d,
        "gap.gpx",
        &gpx(&format!("{}{}", pt("45", "00"), pt("45.001", "30"))),
    );
    let nmea = write(
        d,
        "bad.nmea",
        "$GPRMC,093000,A,4500.000,N,00700.000,E,0.0,0.0,140524,,,A*6A\nnot a sentence\n",
    );
    let cases: &[(&str, &str)] = &[
        (
            &no_time,
            "no-time.gpx:5: field 'time': the track point has no <time>",
        ),
        (
            &bad_lat,
            "lat.gpx:5: field 'lat': latitude 95 is outside [-90, 90] degrees",
        ),
        (
            &nmea,
            "bad.nmea:2: 'not a sentence' is not an NMEA sentence",
        ),
    ];
    for (track, want) in cases {
        let o = senloc(&["locate", "--reports", &reports, "--track", track]);
        assert_eq!(o.status.code(), Some(2), "{track}");
        assert!(stderr(&o).contains(want), "{track}: {}", stderr(&o));
    }
    // A report in a gap is skipped with the gap named, and its sensor (with nothing else
    // left) fails: results are written, exit 3, never a failure of the whole file.
    let o = senloc(&["locate", "--reports", &reports, "--track", &gap]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("gap.gpx:4: target '1' has a gap of 30 s between fixes (to line 5)"),
        "{e}"
    );
    // Forcing the format overrides the content.
    let o = senloc(&[
        "locate",
        "--reports",
        &reports,
        "--track",
        &gap,
        "--track-format",
        "nmea",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("gap.gpx:1:"), "{}", stderr(&o));
}
