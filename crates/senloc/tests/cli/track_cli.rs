//! `senloc track`: a located field's results and a vehicle's reports in, the path out
//! (CSV, GeoJSON, KML, GPX, a map), with the exit codes of `locate`.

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
    field_json_at(origin, [0.0, 0.0], None)
}

/// The field with every sensor moved by `shift` (m), and a time base where `epoch` is
/// given.
fn field_json_at(origin: bool, shift: [f64; 2], epoch: Option<&str>) -> String {
    let sensors: Vec<serde_json::Value> = SENSORS
        .iter()
        .enumerate()
        .map(|(i, &(x, y, b))| {
            let (x, y) = (x + shift[0], y + shift[1]);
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
    let mut f = serde_json::json!({ "sensors": sensors, "failed": [] });
    if let Some(e) = epoch {
        f["time_epoch"] = e.into();
    }
    f.to_string()
}

/// Reports every second of reception from 5 to 195 s, the emission time by fixed point
/// (the vehicle is far slower than sound), bearings exact plus the bias.
fn reports_csv(only: Option<usize>) -> String {
    reports_csv_gap(only, None)
}

/// [`reports_csv`] with only sensor 0 heard over `gap` (s of reception): a span one
/// sensor hears is a gap of the path.
fn reports_csv_gap(only: Option<usize>, gap: Option<(f64, f64)>) -> String {
    let mut out = String::from("sensor,time,bearing\n");
    for (i, &(x, y, b)) in SENSORS.iter().enumerate() {
        if only.is_some_and(|k| k != i) {
            continue;
        }
        for k in 5..=195 {
            if i > 0 && gap.is_some_and(|(a, z)| (a..=z).contains(&f64::from(k))) {
                continue;
            }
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
    // Unlabelled, one sensor's bearings never cross: no path is found, and nothing is
    // written (exit 2).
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
    // Labelled, the target is tracked and fails: the others' output is written (exit 3).
    let labelled: String = reports_csv(Some(0))
        .lines()
        .enumerate()
        .map(|(i, l)| format!("{l},{}\n", if i == 0 { "target" } else { "V" }))
        .collect();
    std::fs::write(&reps, labelled).unwrap();
    let o = senloc(&["track", "--field", s(&field), "--reports", s(&reps)]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("failed"), "{}", stderr(&o));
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
    // Every bad row of the reports in one run, each with its line and field.
    std::fs::write(&reps, "sensor,time,bearing\nS0,1,x\nS1,2,10\nS2,nan,3\n").unwrap();
    let o = senloc(&["track", "--field", s(&field), "--reports", s(&reps)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("2 bad rows") && e.contains(":2:") && e.contains(":4:"),
        "{e}"
    );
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

/// A run's CSV rows: (t, x, y, tracked, lat, lon), the last two where the CSV has them.
type Row = (f64, f64, f64, bool, Option<f64>, Option<f64>);

fn csv_rows(text: &str) -> Vec<Row> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (status, lat, lon) = (col("status").unwrap(), col("lat"), col("lon"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |i: usize| f[i].parse::<f64>().unwrap_or(f64::NAN);
            (
                num(1),
                num(2),
                num(3),
                f[status] == "tracked",
                lat.and_then(|i| f[i].parse().ok()),
                lon.and_then(|i| f[i].parse().ok()),
            )
        })
        .collect()
}

/// Runs of consecutive tracked rows.
fn stretches(rows: &[Row]) -> usize {
    let mut n = 0;
    let mut before = false;
    for r in rows {
        if r.3 && !before {
            n += 1;
        }
        before = r.3;
    }
    n
}

fn track_args<'a>(field: &'a str, reps: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "track",
        "--field",
        field,
        "--reports",
        reps,
        "--sound-speed",
        "340",
    ];
    v.extend_from_slice(extra);
    v
}

/// GPX read back by the project's own GPX reader, as a track: its points at the CSV's
/// latitudes and longitudes, its times the field's epoch plus the CSV's seconds, a
/// trkseg per tracked stretch; and on the earth where the vehicle was (metres per degree
/// of WGS84 at the origin, a formula apart from the frame's).
#[test]
fn gpx_reads_back_at_the_csv_places_with_a_segment_per_stretch() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.json");
    let reps = dir.path().join("reports.csv");
    let epoch = "2024-05-01T12:00:00Z";
    std::fs::write(&field, field_json_at(true, [0.0, 0.0], Some(epoch))).unwrap();
    std::fs::write(&reps, reports_csv_gap(None, Some((80.0, 100.0)))).unwrap();
    let (csv, gpx) = (dir.path().join("p.csv"), dir.path().join("p.gpx"));
    let o = senloc(&track_args(s(&field), s(&reps), &["-o", s(&csv)]));
    assert_eq!(o.status.code(), Some(3), "a gap: {}", stderr(&o));
    let o = senloc(&track_args(
        s(&field),
        s(&reps),
        &["--format", "gpx", "-o", s(&gpx)],
    ));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    let tracked: Vec<&Row> = rows.iter().filter(|r| r.3).collect();
    assert_eq!(stretches(&rows), 2, "the gap splits the path");
    let text = std::fs::read_to_string(&gpx).unwrap();
    assert_eq!(text.matches("<trkseg>").count(), 2, "{text:.2000}");
    let (tracks, _) = senloc_io::gpx::parse_gpx(&text, &gpx).unwrap();
    assert_eq!(tracks.len(), 1);
    let samples = &tracks[0].samples;
    assert_eq!(samples.len(), tracked.len());
    let e0 = senloc_io::time::parse_rfc3339(epoch).unwrap();
    // WGS84 radii of curvature at 48 degrees: metres per degree north and east.
    let (a, f) = (6_378_137.0f64, 1.0 / 298.257_223_563);
    let e2 = f * (2.0 - f);
    let phi = 48f64.to_radians();
    let w = (1.0 - e2 * phi.sin().powi(2)).sqrt();
    let per_lat = a * (1.0 - e2) / w.powi(3) * std::f64::consts::PI / 180.0;
    let per_lon = a / w * phi.cos() * std::f64::consts::PI / 180.0;
    for (smp, row) in samples.iter().zip(&tracked) {
        let senloc_io::SamplePos::Geodetic { lat, lon, .. } = smp.pos else {
            panic!("not geodetic: {smp:?}");
        };
        assert!((lat - row.4.unwrap()).abs() < 1e-7, "{lat} vs {row:?}");
        assert!((lon - row.5.unwrap()).abs() < 1e-7, "{lon} vs {row:?}");
        let senloc_io::time::TimeValue::Utc(t) = smp.time else {
            panic!("no time: {smp:?}");
        };
        assert!((senloc_io::time::seconds_between(e0, t) - row.0).abs() < 1e-6);
        if (20.0..180.0).contains(&row.0) && !(75.0..105.0).contains(&row.0) {
            let truth = at(row.0);
            let (x, y) = ((lon - 11.0) * per_lon, (lat - 48.0) * per_lat);
            assert!(
                (x - truth.0).hypot(y - truth.1) < 4.0,
                "{x}, {y} at {row:?}"
            );
        }
    }
    // The ellipse rides in the extensions, in the project's namespace.
    assert!(text.contains("<senloc:semi_major_m>"), "{text:.2000}");
    // Without a time base the points have no time.
    std::fs::write(&field, field_json(true)).unwrap();
    let o = senloc(&track_args(s(&field), s(&reps), &["--format", "gpx"]));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("<trkpt") && !text.contains("<time>"),
        "{text:.2000}"
    );
}

/// GPX, KML and GeoJSON place the path on the earth: a field in local metres is refused
/// with exit 2 and nothing written.
#[test]
fn geodetic_formats_are_refused_on_a_planar_field() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.json");
    let reps = dir.path().join("reports.csv");
    std::fs::write(&field, field_json(false)).unwrap();
    std::fs::write(&reps, reports_csv(None)).unwrap();
    for format in ["gpx", "kml", "geojson"] {
        let out = dir.path().join(format!("p.{format}"));
        let plots = dir.path().join(format!("plots-{format}"));
        let o = senloc(&track_args(
            s(&field),
            s(&reps),
            &["--format", format, "-o", s(&out), "--plot", s(&plots)],
        ));
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("--origin"), "{}", stderr(&o));
        assert!(
            !out.exists() && !plots.exists(),
            "{format}: something written"
        );
    }
    // The CSV of the same field has no lat, lon.
    let o = senloc(&track_args(s(&field), s(&reps), &[]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stdout(&o).lines().next().unwrap().contains("lat"));
}

/// KML: valid for the kml crate, a LineString per tracked stretch (placemarks of kind
/// path), a polygon per ellipse (one per tracked point with --ellipse-every 1).
#[test]
fn kml_has_a_line_per_stretch_and_a_polygon_per_ellipse() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.json");
    let reps = dir.path().join("reports.csv");
    std::fs::write(&field, field_json(true)).unwrap();
    std::fs::write(&reps, reports_csv_gap(None, Some((80.0, 100.0)))).unwrap();
    let o = senloc(&track_args(s(&field), s(&reps), &[]));
    let rows = csv_rows(&stdout(&o));
    let o = senloc(&track_args(
        s(&field),
        s(&reps),
        &["--format", "kml", "--ellipse-every", "1"],
    ));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let text = stdout(&o);
    text.parse::<kml::Kml>().expect("valid KML");
    let placemarks: Vec<&str> = text.split("<Placemark>").skip(1).collect();
    let of_kind = |k: &str| {
        let tag = format!("<Data name=\"kind\"><value>{k}</value></Data>");
        placemarks
            .iter()
            .filter(|p| p.contains(&tag))
            .copied()
            .collect::<Vec<_>>()
    };
    let paths = of_kind("path");
    assert_eq!(paths.len(), stretches(&rows), "{text:.3000}");
    assert!(paths.iter().all(|p| p.matches("<LineString>").count() == 1));
    let ellipses = of_kind("ellipse95");
    assert_eq!(ellipses.len(), rows.iter().filter(|r| r.3).count());
    assert!(ellipses.iter().all(|p| p.contains("<Polygon>")));
    assert_eq!(of_kind("gap").len(), 1);
}

/// --plot writes the tracking map as a PNG (its signature) and an SVG, beside the CSV.
#[test]
fn plot_writes_the_tracking_map() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.json");
    let reps = dir.path().join("reports.csv");
    std::fs::write(&field, field_json(false)).unwrap();
    std::fs::write(&reps, reports_csv_gap(None, Some((80.0, 100.0)))).unwrap();
    let plots = dir.path().join("plots");
    let out = dir.path().join("p.csv");
    let o = senloc(&track_args(
        s(&field),
        s(&reps),
        &["--plot", s(&plots), "-o", s(&out)],
    ));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let png = std::fs::read(plots.join("track.png")).unwrap();
    assert!(png.len() > 1000 && png.starts_with(b"\x89PNG\r\n\x1a\n"));
    let svg = std::fs::read_to_string(plots.join("track.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("path T1"), "the legend names the path");
    // A plot folder over an input is refused before anything is written.
    let o = senloc(&track_args(s(&field), s(&reps), &["--plot", s(&reps)]));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// Bearings do not change when the whole field moves: the same reports with every sensor
/// moved by an offset give the path moved by that offset.
#[test]
fn moving_the_field_moves_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let reps = dir.path().join("reports.csv");
    std::fs::write(&reps, reports_csv(None)).unwrap();
    let shift = [500.0, -300.0];
    let mut runs = Vec::new();
    for (name, d) in [("a.json", [0.0, 0.0]), ("b.json", shift)] {
        let field = dir.path().join(name);
        std::fs::write(&field, field_json_at(false, d, None)).unwrap();
        let o = senloc(&track_args(s(&field), s(&reps), &[]));
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        runs.push(csv_rows(&stdout(&o)));
    }
    assert_eq!(runs[0].len(), runs[1].len());
    for (a, b) in runs[0].iter().zip(&runs[1]) {
        assert_eq!(a.0, b.0);
        assert!((b.1 - a.1 - shift[0]).abs() < 0.01, "{a:?} {b:?}");
        assert!((b.2 - a.2 - shift[1]).abs() < 0.01, "{a:?} {b:?}");
    }
}
