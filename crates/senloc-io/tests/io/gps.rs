//! GPS inputs end to end: the writers' GPX, NMEA and lat/lon CSV read back, and
//! `senloc_io::load` joining UTC and second-based files, choosing the origin, the ground
//! altitude and the epoch, and refusing what it cannot join.

use std::path::{Path, PathBuf};

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use senloc_core::{Track, Trajectory};
use senloc_io::gpswrite::{GeoFix, write_geo_track_csv, write_gpx, write_nmea};
use senloc_io::time::{UtcTime, add_seconds, parse_rfc3339};
use senloc_io::{LoadOptions, SamplePos, TrackFormat, load, read_track_file};

/// The earth's mean radius: good to 0.5% for the radius of curvature anywhere, which is
/// what the height scale 300 m / R needs (2e-7 relative).
const EARTH_R: f64 = 6_371_000.0;

fn t0() -> UtcTime {
    parse_rfc3339("2024-05-14T09:30:00Z").unwrap()
}

/// A straight track heading north-east from (45.07, 7.68) at 20 m/s, one fix a second
/// at the times given (seconds after 09:30:00), 300 m above the WGS84 ellipsoid plus 1 m
/// per second.
fn fixes(times: &[f64]) -> Vec<GeoFix> {
    let g = Geodesic::wgs84();
    times
        .iter()
        .map(|&t| {
            let (lat, lon): (f64, f64) = g.direct(45.07, 7.68, 45.0, 20.0 * t);
            GeoFix {
                time: add_seconds(t0(), t).unwrap(),
                lat,
                lon,
                alt: Some(300.0 + t),
            }
        })
        .collect()
}

fn secs(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64).collect()
}

fn write_file(dir: &Path, name: &str, f: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let mut buf = Vec::new();
    f(&mut buf);
    let p = dir.join(name);
    std::fs::write(&p, buf).unwrap();
    p
}

fn text(dir: &Path, name: &str, t: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, t).unwrap();
    p
}

fn geodetic(p: &SamplePos) -> (f64, f64, Option<f64>) {
    match *p {
        SamplePos::Geodetic { lat, lon, alt } => (lat, lon, alt),
        SamplePos::Local { .. } => panic!("expected a geodetic sample"),
    }
}

#[test]
fn every_writer_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let fx = fixes(&[0.0, 1.0, 2.5, 4.0]);
    let tracks = vec![("truck".to_string(), fx.clone())];
    let gpx = write_file(dir.path(), "t.gpx", |b| write_gpx(b, &tracks).unwrap());
    let nmea = write_file(dir.path(), "t.nmea", |b| write_nmea(b, &fx).unwrap());
    let csv = write_file(dir.path(), "t.csv", |b| {
        write_geo_track_csv(b, &tracks).unwrap()
    });
    let g = Geodesic::wgs84();
    for (p, format, tol_m, tol_s) in [
        (&gpx, TrackFormat::Gpx, 0.0, 0.0),
        // 7 decimals of minutes: 1.85e-4 m of latitude at most, half that rounded.
        (&nmea, TrackFormat::Nmea, 1e-4, 5e-4),
        (&csv, TrackFormat::Csv, 0.0, 0.0),
    ] {
        let f = read_track_file(p, None).unwrap();
        assert_eq!(f.format, format);
        let t = &f.tracks[0];
        assert_eq!(t.samples.len(), fx.len(), "{format:?}");
        for (s, want) in t.samples.iter().zip(&fx) {
            let (lat, lon, alt) = geodetic(&s.pos);
            let d: f64 = g.inverse(lat, lon, want.lat, want.lon);
            assert!(d <= tol_m, "{format:?}: {d} m off");
            if tol_m == 0.0 {
                assert_eq!((lat, lon), (want.lat, want.lon));
            }
            assert!((alt.unwrap() - want.alt.unwrap()).abs() <= 5e-4);
            let senloc_io::time::TimeValue::Utc(u) = s.time else {
                panic!()
            };
            let dt = senloc_io::time::seconds_between(want.time, u).abs();
            assert!(dt <= tol_s, "{format:?}: {dt} s off");
        }
    }
}

/// The one file error of a load that must fail as a whole.
fn input_err(r: Result<senloc_io::Loaded, senloc_io::LoadError>) -> senloc_io::InputError {
    match r {
        Err(senloc_io::LoadError::Input(e)) => e,
        other => panic!("expected a file error, got {other:?}"),
    }
}

fn opts() -> LoadOptions {
    LoadOptions::default()
}

#[test]
fn utc_reports_on_a_gpx_track() {
    let dir = tempfile::tempdir().unwrap();
    let tracks = vec![("truck".to_string(), fixes(&secs(30)))];
    let gpx = write_file(dir.path(), "t.gpx", |b| write_gpx(b, &tracks).unwrap());
    let reports = text(
        dir.path(),
        "r.csv",
        "sensor,time,bearing\na,2024-05-14T09:30:05.25Z,10\na,2024-05-14T11:30:06+02:00,12\n",
    );
    let l = load(&reports, std::slice::from_ref(&gpx), &opts()).unwrap();
    assert_eq!(l.epoch, Some(t0()));
    let times: Vec<f64> = l.dataset.sensors[0].passes[0]
        .reports
        .iter()
        .map(|o| o.time)
        .collect();
    assert_eq!(times, vec![5.25, 6.0]);
    // The named trk of the only file keeps its name; the only track takes every report.
    assert_eq!(l.dataset.tracks[0].0, "truck");
    assert!(l.geodetic);
    // Ground altitude: the lowest fix, 300 m, said in the notes; z is the height above it.
    assert!(
        l.notes.iter().any(|n| n.contains("lowest altitude, 300 m")),
        "{:?}",
        l.notes
    );
    let Track::Sampled(s) = &l.dataset.tracks[0].1 else {
        panic!()
    };
    assert!((s.samples()[10].z - 10.0).abs() < 1e-9);
    // The origin is the centroid; the track's x, y distances are the geodesic ones on the
    // ellipsoid scaled to the ground's height (1 + 300 m / R), to within the ground
    // frame's 5 ppm.
    let f = l.frame.unwrap();
    let (a, b) = (s.samples()[0], s.samples()[29]);
    let d = (b.x - a.x).hypot(b.y - a.y);
    let want = 580.0 * (1.0 + 300.0 / EARTH_R);
    assert!((d - want).abs() < 580.0 * 5e-6, "{d} vs {want}");
    assert!(f.origin_lat > 45.07 && f.origin_lon > 7.68);

    // The time offset is added to the reports.
    let l = load(
        &reports,
        std::slice::from_ref(&gpx),
        &LoadOptions {
            time_offset: -1.5,
            ground_alt: Some(290.0),
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(l.dataset.sensors[0].passes[0].reports[0].time, 3.75);
    assert!(!l.notes.iter().any(|n| n.contains("lowest altitude")));
    let Track::Sampled(s) = &l.dataset.tracks[0].1 else {
        panic!()
    };
    assert!((s.samples()[0].z - 10.0).abs() < 1e-9);
}

#[test]
fn seconds_do_not_meet_utc_without_an_epoch() {
    let dir = tempfile::tempdir().unwrap();
    let tracks = vec![("truck".to_string(), fixes(&secs(30)))];
    let gpx = write_file(dir.path(), "t.gpx", |b| write_gpx(b, &tracks).unwrap());
    let reports = text(dir.path(), "r.csv", "sensor,time,bearing\na,5,10\na,6,12\n");
    let e = input_err(load(&reports, std::slice::from_ref(&gpx), &opts()));
    assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("time")), "{e}");
    assert!(
        e.message.contains("seconds cannot be matched to UTC times")
            && e.hint == Some(senloc_io::error::InputHint::TimeEpoch),
        "{e}"
    );
    let l = load(
        &reports,
        std::slice::from_ref(&gpx),
        &LoadOptions {
            time_epoch: Some(t0()),
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(l.dataset.sensors[0].passes[0].reports[0].time, 5.0);
    assert!(l.epoch_source.unwrap().starts_with("given"));

    // A local track in seconds beside UTC reports is refused the same way, at the track.
    let local = text(dir.path(), "l.csv", "time,x,y\n0,0,0\n100,1000,0\n");
    let utc = text(
        dir.path(),
        "u.csv",
        "sensor,time,bearing\na,2024-05-14T09:30:05Z,1\n",
    );
    let e = input_err(load(&utc, &[local], &opts()));
    assert!(e.file.ends_with("l.csv") && e.line == Some(2), "{e}");
    assert!(e.message.contains("seconds cannot be matched"), "{e}");
}

#[test]
fn gaps_and_reports_outside_every_track() {
    let dir = tempfile::tempdir().unwrap();
    let mut times = secs(10);
    times.extend((30..40).map(f64::from));
    let tracks = vec![("truck".to_string(), fixes(&times))];
    let gpx = write_file(dir.path(), "t.gpx", |b| write_gpx(b, &tracks).unwrap());
    let r = text(
        dir.path(),
        "r.csv",
        "sensor,time,bearing\na,2024-05-14T09:30:05Z,1\na,2024-05-14T09:30:20Z,1\n",
    );
    // The gap is named in the notes, and the track knows it: a report emitted in it is
    // skipped when the sensor is located, never a failure of the whole file.
    let l = load(&r, std::slice::from_ref(&gpx), &opts()).unwrap();
    assert!(
        l.notes.iter().any(|n| n.contains(
            "t.gpx:15: target 'truck' has a gap of 21 s \
             between fixes (to line 16), longer than the 10 s allowed"
        )),
        "{:?}",
        l.notes
    );
    let track = &l.dataset.tracks[0].1;
    assert!(matches!(
        track.uncovered(20.0),
        Some(senloc_core::Uncovered::InGap {
            from: 9.0,
            to: 30.0
        })
    ));
    assert_eq!(track.uncovered(5.0), None);
    let ok = LoadOptions {
        max_gap: Some(25.0),
        ..opts()
    };
    let l = load(&r, std::slice::from_ref(&gpx), &ok).unwrap();
    assert_eq!(l.dataset.tracks[0].1.uncovered(20.0), None);

    // Two targets from two files, named by the files; the reports name none, and each
    // goes to the track its time lies on.
    let a = write_file(dir.path(), "a.nmea", |b| {
        write_nmea(b, &fixes(&secs(10))).unwrap()
    });
    let b = write_file(dir.path(), "b.nmea", |b| {
        write_nmea(b, &fixes(&(20..30).map(f64::from).collect::<Vec<_>>())).unwrap()
    });
    let r = text(
        dir.path(),
        "r2.csv",
        "sensor,time,bearing\nx,2024-05-14T09:30:25Z,1\nx,2024-05-14T09:30:05Z,2\n",
    );
    let l = load(&r, &[a.clone(), b.clone()], &opts()).unwrap();
    let names: Vec<&str> = l.dataset.tracks.iter().map(|t| t.0.as_str()).collect();
    assert_eq!(names, ["a", "b"]);
    let passes = &l.dataset.sensors[0].passes;
    assert_eq!((passes[0].track_index, passes[0].lines[0]), (0, 3));
    assert_eq!((passes[1].track_index, passes[1].lines[0]), (1, 2));
    let r = text(
        dir.path(),
        "r3.csv",
        "sensor,time,bearing\nx,2024-05-14T09:30:25Z,1\nx,2024-05-14T09:30:15Z,2\n",
    );
    // Between the tracks, within a minute after 'a' ended: 'a' may still be heard.
    let l = load(&r, &[a.clone(), b.clone()], &opts()).unwrap();
    assert_eq!(l.dataset.sensors[0].passes[0].track_index, 0);
    assert!(l.dataset.sensors[0].skipped.is_empty());
    let r = text(
        dir.path(),
        "r4.csv",
        "sensor,time,bearing\nx,2024-05-14T09:30:25Z,1\nx,2024-05-14T09:35:15Z,2\n",
    );
    let l = load(&r, &[a, b], &opts()).unwrap();
    let skipped = &l.dataset.sensors[0].skipped;
    assert_eq!(skipped[0].line, 3);
    assert!(
        skipped[0]
            .reason
            .to_string()
            .contains("lies outside every track ('a' 2024-05-14T09:30:00Z"),
        "{skipped:?}"
    );
}

#[test]
fn local_and_geodetic_tracks_need_an_origin() {
    let dir = tempfile::tempdir().unwrap();
    let gpx = write_file(dir.path(), "g.gpx", |b| {
        write_gpx(b, &[("g".to_string(), fixes(&secs(30)))]).unwrap()
    });
    let local = text(
        dir.path(),
        "l.csv",
        "target,time,x,y\nl,2024-05-14T09:30:00Z,0,0\nl,2024-05-14T09:30:30Z,100,0\n",
    );
    let r = text(
        dir.path(),
        "r.csv",
        "sensor,target,time,bearing\ns,l,2024-05-14T09:30:05Z,1\ns,g,2024-05-14T09:30:06Z,1\n",
    );
    let tracks = [gpx, local];
    let e = input_err(load(&r, &tracks, &opts()));
    assert!(e.file.ends_with("l.csv"), "{e}");
    assert!(e.message.contains("give the origin"), "{e}");
    assert_eq!(e.hint, Some(senloc_io::error::InputHint::Origin));
    let l = load(
        &r,
        &tracks,
        &LoadOptions {
            origin: Some((45.07, 7.68)),
            ground_alt: Some(300.0),
            ..opts()
        },
    )
    .unwrap();
    let f = l.frame.unwrap();
    assert_eq!(
        (f.origin_lat, f.origin_lon, f.origin_h),
        (45.07, 7.68, 300.0)
    );
    // The GPX track starts at the origin: x = y = 0 there, to rounding.
    let p = l.dataset.tracks[0].1.position(0.0);
    assert!(
        p[0].abs() < 1e-6 && p[1].abs() < 1e-6 && p[2].abs() < 1e-9,
        "{p:?}"
    );
    // 25 s later it is 500 m north-east on the ellipsoid: on the ground 300 m above it,
    // 500 (1 + 300 / R) m, to the frame's 5 ppm.
    let p = l.dataset.tracks[0].1.position(25.0);
    let want = 500.0 * (1.0 + 300.0 / EARTH_R);
    assert!((p[0].hypot(p[1]) - want).abs() < 500.0 * 5e-6, "{p:?}");
    assert!((p[0].atan2(p[1]).to_degrees() - 45.0).abs() < 1e-4, "{p:?}");
}

#[test]
fn format_is_chosen_by_content_unless_told() {
    let dir = tempfile::tempdir().unwrap();
    // A GPX file with a .csv name is still read as GPX; forced to CSV it fails as CSV.
    let p = write_file(dir.path(), "odd.csv", |b| {
        write_gpx(b, &[("g".to_string(), fixes(&secs(3)))]).unwrap()
    });
    assert_eq!(read_track_file(&p, None).unwrap().format, TrackFormat::Gpx);
    assert!(read_track_file(&p, Some(TrackFormat::Csv)).is_err());
    let e = read_track_file(&p, Some(TrackFormat::Nmea)).unwrap_err();
    assert_eq!(e.line, Some(1), "{e}");
    assert!(e.message.contains("is not an NMEA sentence"), "{e}");
}

#[test]
fn lat_lon_csv_errors_are_located() {
    let dir = tempfile::tempdir().unwrap();
    let p = text(
        dir.path(),
        "t.csv",
        "time,lat,lon\n2024-05-14T09:30:00Z,45,7\n2024-05-14T09:30:01Z,95,7\n",
    );
    let e = read_track_file(&p, None).unwrap_err();
    assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("lat")), "{e}");
    assert_eq!(e.message, "latitude 95 is outside [-90, 90] degrees");
    let p = text(
        dir.path(),
        "t2.csv",
        "time,lat,lon\n2024-05-14T09:30:00Z,45,7\n12,45,7\n",
    );
    let e = read_track_file(&p, None).unwrap_err();
    assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("time")), "{e}");
    assert!(e.message.contains("must all be of one kind"), "{e}");
    let p = text(dir.path(), "t3.csv", "time,lat,lon,x\n0,45,7,1\n1,45,7,1\n");
    let e = read_track_file(&p, None).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("x"), "{e}");
}

/// Damaged files never panic the readers: every byte of a valid GPX, NMEA and CSV track
/// in turn replaced by characters that matter to the formats (and a two-byte one), and
/// every prefix of them (a file cut short).
#[test]
fn damaged_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let fx = fixes(&secs(3));
    let tracks = vec![("t".to_string(), fx.clone())];
    let mut texts = Vec::new();
    let mut buf = Vec::new();
    write_gpx(&mut buf, &tracks).unwrap();
    texts.push((String::from_utf8(buf).unwrap(), TrackFormat::Gpx));
    let mut buf = Vec::new();
    write_nmea(&mut buf, &fx).unwrap();
    texts.push((String::from_utf8(buf).unwrap(), TrackFormat::Nmea));
    let mut buf = Vec::new();
    write_geo_track_csv(&mut buf, &tracks).unwrap();
    texts.push((String::from_utf8(buf).unwrap(), TrackFormat::Csv));
    let p = dir.path().join("x");
    for (text, format) in &texts {
        let chars: Vec<char> = text.chars().collect();
        for i in 0..chars.len() {
            for c in ['<', '>', '"', '&', ',', '*', '$', '.', '\n', 'é'] {
                let mut v = chars.clone();
                v[i] = c;
                let damaged: String = v.into_iter().collect();
                let _ = senloc_io::parse_track_file(&damaged, &p, Some(*format));
            }
            let cut: String = chars[..i].iter().collect();
            let _ = senloc_io::parse_track_file(&cut, &p, Some(*format));
        }
    }
}
