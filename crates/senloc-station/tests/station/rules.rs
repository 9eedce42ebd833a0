//! One report rule: reports and track points drawn at, just inside and just past every
//! limit. What the station's JSON check takes, `senloc locate`'s readers take after
//! `station export`, with the same values; what it refuses, the CSV readers refuse with the
//! same field and reason.

use std::path::Path;

use proptest::prelude::*;
use senloc_station::db::{self, Pos, Time};
use senloc_station::model::{PointIn, ReportIn, TimeIn};

use crate::common::{in_memory, n_located, reports, track, track_json};

/// The f64 just below and just above `v` (f64::next_down and next_up, past the MSRV).
fn neighbours(v: f64) -> (f64, f64) {
    let bits = v.to_bits();
    if v > 0.0 {
        (f64::from_bits(bits - 1), f64::from_bits(bits + 1))
    } else if v < 0.0 {
        (f64::from_bits(bits + 1), f64::from_bits(bits - 1))
    } else {
        (-f64::from_bits(1), f64::from_bits(1))
    }
}

/// A number that decides a rule: one of `limits`, or the f64 just below or above it; a
/// number of any size and sign (10^-30 to 10^30); or 0.
fn near(limits: &'static [f64]) -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (prop::sample::select(limits), 0usize..3)
            .prop_map(|(v, k)| {
                let (below, above) = neighbours(v);
                [v, below, above][k]
            }),
        2 => (-30.0f64..30.0, any::<bool>())
            .prop_map(|(e, neg)| if neg { -(10f64.powf(e)) } else { 10f64.powf(e) }),
        1 => Just(0.0),
    ]
}

const TIMES: &[f64] = &[-1e10, 1e10, 0.0];
const BEARINGS: &[f64] = &[-720.0, 720.0, 0.0];
const WEIGHTS: &[f64] = &[0.0, 1e-9, 1e9, 1.0, 1e6];
const SIGMAS: &[f64] = &[0.0, 1e-6, 180.0, 1e6];
const SNRS: &[f64] = &[0.0, f64::MIN_POSITIVE, 1e12];
const XY: &[f64] = &[-1e7, 1e7, 1e9];
const Z: &[f64] = &[-1e5, 1e5, 0.0];
const LATS: &[f64] = &[-90.0, 90.0];
const LONS: &[f64] = &[-180.0, 180.0];
const ALTS: &[f64] = &[-1000.0, 100_000.0, 1e6];
const HDOPS: &[f64] = &[0.0, 100.0, 1.0, 1e3];

/// A number as the export writes it: the shortest text that reads back to the same f64.
fn cell(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

/// A name that decides a rule, for row `i` (the row in it where the rule allows, so that
/// no two rows meet): empty or blank; 256 and 257 characters (two bytes each); control
/// characters; quotes, commas and formula starts a spreadsheet would run; white space at
/// its ends (kept trimmed, as a CSV cell is read); or plain.
fn name(kind: usize, i: usize) -> String {
    let long = |n: usize| {
        let head = i.to_string();
        head.clone() + &"é".repeat(n - head.chars().count())
    };
    match kind {
        0 => String::new(),
        1 => "  ".into(),
        2 => long(senloc_station::model::MAX_NAME_CHARS),
        3 => long(senloc_station::model::MAX_NAME_CHARS + 1),
        4 => format!("S{i}\u{1b}[31m\u{1}"),
        5 => format!("S\"{i}\""),
        6 => format!("S,{i}"),
        7 => format!("=SUM(A{i})"),
        8 => format!("-{i}"),
        9 => format!("@{i}\t+"),
        10 => format!("  S{i} "),
        _ => format!("S{i}"),
    }
}

const NAME_KINDS: usize = 12;

/// An RFC 3339 time that decides the UTC rule: either end of 64-bit nanoseconds since
/// 1970 or the nanosecond past it, or any instant of the years 1676, 1677, 2262, 2263 (and
/// 2024), in UTC or with an offset.
fn utc_text() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => prop::sample::select(vec![
            "1677-09-21T00:12:43.145224192Z",
            "1677-09-21T00:12:43.145224191Z",
            "2262-04-11T23:47:16.854775807Z",
            "2262-04-12T01:47:16.854775808+02:00",
        ])
        .prop_map(str::to_string),
        3 => (
            prop::sample::select(vec![1676, 1677, 2024, 2262, 2263]),
            (1u32..13, 1u32..29, 0u32..24, 0u32..60, 0u32..60, 0u32..1_000_000_000),
            prop::sample::select(vec!["Z", "+02:00", "-05:30"]),
        )
            .prop_map(|(y, (mo, d, h, mi, s, ns), z)| {
                format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09}{z}")
            }),
    ]
}

#[derive(Debug, Clone)]
struct Drawn {
    sensor: usize,
    target: usize,
    time: f64,
    utc: String,
    bearing: f64,
    weight: Option<f64>,
    sigma: (f64, bool),
    snr: (f64, bool),
}

fn drawn() -> impl Strategy<Value = Drawn> {
    (
        (0..NAME_KINDS, 0..NAME_KINDS),
        near(TIMES),
        utc_text(),
        near(BEARINGS),
        prop::option::of(near(WEIGHTS)),
        (near(SIGMAS), any::<bool>()),
        (near(SNRS), any::<bool>()),
    )
        .prop_map(
            |((sensor, target), time, utc, bearing, weight, sigma, snr)| Drawn {
                sensor,
                target,
                time,
                utc,
                bearing,
                weight,
                sigma,
                snr,
            },
        )
}

/// Which reports give a sigma (or an snr): none, all, or each as it was drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Given {
    None,
    All,
    Some,
}

fn given(g: Given, (v, drawn): (f64, bool)) -> Option<f64> {
    match g {
        Given::None => None,
        Given::All => Some(v),
        Given::Some => drawn.then_some(v),
    }
}

fn givens() -> impl Strategy<Value = Given> {
    prop::sample::select(vec![Given::None, Given::All, Given::Some])
}

/// The reports of `rows`, each its own sensor so that no two meet, their times in seconds
/// or (`utc`) RFC 3339 as one reports file gives one kind; sigma and snr given as
/// `sigma` and `snr` say.
fn reports_in(rows: &[Drawn], utc: bool, sigma: Given, snr: Given) -> Vec<ReportIn> {
    rows.iter()
        .enumerate()
        .map(|(i, d)| ReportIn {
            sensor: name(d.sensor, i),
            target: Some(name(d.target, i)),
            time: if utc {
                TimeIn::Utc(d.utc.clone())
            } else {
                TimeIn::Seconds(d.time)
            },
            bearing: d.bearing,
            weight: d.weight,
            sigma: given(sigma, d.sigma),
            snr: given(snr, d.snr),
        })
        .collect()
}

/// A text cell quoted as CSV quotes it.
fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// The same reports as one reports CSV, row `i` on line `i + 2`; a report without a sigma
/// or snr leaves its cell empty where others give one.
fn reports_csv(rows: &[ReportIn]) -> String {
    let mut header = vec!["sensor", "target", "time", "bearing"];
    let weight = rows.iter().any(|r| r.weight.is_some());
    let sigma = rows.iter().any(|r| r.sigma.is_some());
    let snr = rows.iter().any(|r| r.snr.is_some());
    for (on, name) in [(weight, "weight"), (sigma, "sigma"), (snr, "snr")] {
        if on {
            header.push(name);
        }
    }
    let mut text = header.join(",") + "\n";
    for r in rows {
        let time = match &r.time {
            TimeIn::Seconds(t) => cell(Some(*t)),
            TimeIn::Utc(u) => u.clone(),
        };
        let mut cells = vec![
            quoted(&r.sensor),
            quoted(r.target.as_deref().unwrap_or_default()),
            time,
            cell(Some(r.bearing)),
        ];
        if weight {
            // A row without a weight in a file with the column: the default it stands for.
            cells.push(cell(Some(r.weight.unwrap_or(1.0))));
        }
        if sigma {
            cells.push(cell(r.sigma));
        }
        if snr {
            cells.push(cell(r.snr));
        }
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    text
}

/// A time the reader gave, as the station keeps it.
fn kept(t: senloc_io::time::TimeValue) -> Option<Time> {
    match t {
        senloc_io::time::TimeValue::Seconds(s) => Some(Time::Seconds(s)),
        senloc_io::time::TimeValue::Utc(u) => u.timestamp_nanos_opt().map(Time::UtcNs),
    }
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 64,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(19),
        ..ProptestConfig::default()
    }
}

#[test]
fn a_report_the_station_takes_locate_takes_after_export_and_one_it_refuses_the_reader_refuses() {
    proptest!(config(), |(rows in prop::collection::vec(drawn(), 1..10), utc in any::<bool>(), sigma in givens(), snr in givens())| {
        let ins = reports_in(&rows, utc, sigma, snr);
        let checked: Vec<_> = ins.iter().enumerate().map(|(i, r)| r.check(i)).collect();
        // The reader on the same values: every row the station refuses is a bad row of the
        // file, with the station's field and reason; every other row is read as it was.
        let path = Path::new("r.csv");
        let (good, bad) = senloc_io::reports::parse_reports_all(&reports_csv(&ins), path).unwrap();
        let mut good = good.into_iter();
        let mut bad = bad.into_iter();
        for (i, c) in checked.iter().enumerate() {
            let line = i + 2;
            match c {
                Err(e) => {
                    let b = bad.next();
                    prop_assert!(b.is_some(), "line {}: the station refuses ({}), the reader takes it", line, e);
                    let b = b.unwrap();
                    prop_assert_eq!(b.line, line);
                    prop_assert_eq!(b.error.field.as_deref(), Some(e.field));
                    prop_assert_eq!(&b.error.message, &e.message);
                }
                Ok(r) => {
                    let g = good.next();
                    prop_assert!(g.is_some(), "line {}: the station takes {:?}, the reader refuses it", line, r);
                    prop_assert_eq!(g.unwrap().row.line, line);
                }
            }
        }
        prop_assert!(bad.next().is_none() && good.next().is_none());

        // What the station took, stored and exported, is read back whole and unchanged.
        let mut taken: Vec<db::Report> = checked.into_iter().filter_map(Result::ok).collect();
        // Reports of which some give a sigma (or snr) and some do not are exported too: a
        // report without one has an empty cell, read back as not given.
        if taken.is_empty() {
            return Ok(());
        }
        let dir = tempfile::tempdir().unwrap();
        let dbp = dir.path().join("station.sqlite");
        let mut conn = db::open(&dbp).unwrap();
        let tx = conn.transaction().unwrap();
        db::insert_reports(&tx, &taken).unwrap();
        tx.commit().unwrap();
        drop(conn);
        let out = dir.path().join("out");
        senloc_station::export::export(&dbp, &out, false).unwrap();
        let (mut read, bad) = senloc_io::read_reports_all(&out.join("reports.csv")).unwrap();
        prop_assert!(bad.is_empty(), "locate refuses the export: {:?}", bad.first().map(|b| b.error.to_string()));
        prop_assert_eq!(read.len(), taken.len());
        // The export's order is its own; each sensor is one report's.
        read.sort_by(|a, b| a.row.sensor.cmp(&b.row.sensor));
        taken.sort_by(|a, b| a.sensor.cmp(&b.sensor));
        for (r, t) in read.iter().zip(&taken) {
            prop_assert_eq!(kept(r.time), Some(t.time));
            let r = &r.row;
            prop_assert_eq!(&r.sensor, &t.sensor);
            prop_assert_eq!(r.target.as_deref(), Some(t.target.as_str()));
            prop_assert_eq!(r.bearing_deg, t.bearing_deg);
            prop_assert_eq!(r.weight, t.weight);
            prop_assert_eq!(r.sigma_deg, t.sigma_deg);
            prop_assert_eq!(r.snr, t.snr);
        }
    });
}

#[derive(Debug, Clone)]
struct DrawnPoint {
    time: f64,
    a: f64,
    b: f64,
    c: Option<f64>,
    hdop: Option<f64>,
}

fn point_in(p: &DrawnPoint, time: f64, geo: bool) -> PointIn {
    let (ab, c) = (Some((p.a, p.b)), p.c);
    PointIn {
        time: TimeIn::Seconds(time),
        x: ab.filter(|_| !geo).map(|v| v.0),
        y: ab.filter(|_| !geo).map(|v| v.1),
        z: c.filter(|_| !geo),
        lat: ab.filter(|_| geo).map(|v| v.0),
        lon: ab.filter(|_| geo).map(|v| v.1),
        alt: c.filter(|_| geo),
        hdop: p.hdop,
    }
}

/// A track CSV of the point as the export writes it, the header naming only the columns
/// the point gives.
fn track_csv(p: &DrawnPoint, geo: bool) -> String {
    let names = if geo {
        ["lat", "lon", "alt"]
    } else {
        ["x", "y", "z"]
    };
    let mut header = vec!["time", names[0], names[1]];
    let mut cells = vec![cell(Some(p.time)), cell(Some(p.a)), cell(Some(p.b))];
    if p.c.is_some() {
        header.push(names[2]);
        cells.push(cell(p.c));
    }
    if p.hdop.is_some() {
        header.push("hdop");
        cells.push(cell(p.hdop));
    }
    format!("{}\n{}\n", header.join(","), cells.join(","))
}

fn drawn_point(geo: bool) -> BoxedStrategy<DrawnPoint> {
    let (a, b, c) = if geo {
        (near(LATS).boxed(), near(LONS).boxed(), near(ALTS).boxed())
    } else {
        (near(XY).boxed(), near(XY).boxed(), near(Z).boxed())
    };
    (
        near(TIMES),
        a,
        b,
        prop::option::of(c),
        prop::option::of(near(HDOPS)),
    )
        .prop_map(|(time, a, b, c, hdop)| DrawnPoint {
            time,
            a,
            b,
            c,
            hdop,
        })
        .boxed()
}

#[test]
fn a_track_point_the_station_takes_locate_takes_after_export_and_one_it_refuses_the_reader_refuses()
{
    let points = any::<bool>()
        .prop_flat_map(|geo| (Just(geo), prop::collection::vec(drawn_point(geo), 1..8)));
    proptest!(config(), |((geo, drawn) in points, bare in prop::collection::vec(any::<bool>(), 8))| {
        let dir = tempfile::tempdir().unwrap();
        let dbp = dir.path().join("station.sqlite");
        let mut conn = db::open(&dbp).unwrap();
        let tx = conn.transaction().unwrap();
        let mut taken = Vec::new();
        for (i, p) in drawn.iter().enumerate() {
            match point_in(p, p.time, geo).check(0) {
                Err(e) => {
                    // The track reader refuses the same point for the same field and reason.
                    let path = Path::new("t.csv");
                    let r = senloc_io::track::parse_track_csv(&track_csv(p, geo), path);
                    prop_assert!(r.is_err(), "the station refuses {:?} ({}), the reader takes it", p, e);
                    let r = r.unwrap_err();
                    prop_assert_eq!(r.line, Some(2));
                    prop_assert_eq!(r.field.as_deref(), Some(e.field));
                    prop_assert_eq!(&r.message, &e.message);
                }
                Ok(first) => {
                    // Each point its own target, with a second point a second away inside
                    // the time limit: a track is two samples at least.
                    let other = if p.time + 1.0 <= senloc_io::track::MAX_SECONDS {
                        p.time + 1.0
                    } else {
                        p.time - 1.0
                    };
                    // The second gives no HDOP or altitude where `bare` says so: a track
                    // whose fixes give one and not another is exported with empty cells.
                    let mut q = p.clone();
                    if bare.get(i).copied().unwrap_or(false) {
                        (q.c, q.hdop) = (None, None);
                    }
                    let second = point_in(&q, other, geo).check(0).unwrap();
                    let mut pts = vec![first, second];
                    pts.sort_by(|a, b| a.time.order().total_cmp(&b.time.order()));
                    let target = format!("T{i}");
                    db::insert_points(&tx, &target, &pts).unwrap();
                    taken.push((target, pts));
                }
            }
        }
        tx.commit().unwrap();
        drop(conn);
        if taken.is_empty() {
            return Ok(());
        }
        let out = dir.path().join("out");
        let done = senloc_station::export::export(&dbp, &out, false).unwrap();
        prop_assert_eq!(done.track_files.len(), taken.len());
        for f in &done.track_files {
            let read = senloc_io::read_track_file(f, None);
            prop_assert!(read.is_ok(), "locate refuses the export: {}", read.unwrap_err());
            let read = read.unwrap();
            prop_assert_eq!(read.tracks.len(), 1);
            let t = &read.tracks[0];
            let want = taken.iter().find(|(name, _)| t.id.as_deref() == Some(name.as_str()));
            prop_assert!(want.is_some(), "{:?} is not a target stored", t.id);
            let (_, pts) = want.unwrap();
            prop_assert_eq!(t.samples.len(), pts.len());
            for (s, p) in t.samples.iter().zip(pts) {
                prop_assert_eq!(Time::Seconds(match s.time {
                    senloc_io::time::TimeValue::Seconds(s) => s,
                    senloc_io::time::TimeValue::Utc(_) => f64::NAN,
                }), p.time);
                let pos = match s.pos {
                    senloc_io::SamplePos::Local { x, y, z } => Pos::Local { x, y, z },
                    senloc_io::SamplePos::Geodetic { lat, lon, alt } => Pos::Geodetic { lat, lon, alt },
                };
                prop_assert_eq!(pos, p.pos);
                prop_assert_eq!(s.hdop, p.hdop);
            }
        }
    });
}

/// The tester's report: a sigma of 200 degrees and a weight of 1e7 were taken by the
/// station and refused by `locate` after the export. Now the API refuses them, 400 with the
/// field named and the reader's reason, and takes the reader's edges.
#[test]
fn the_api_refuses_what_the_reader_refuses_with_the_field_named() {
    let st = in_memory(|_| {});
    for (extra, field, reason) in [
        (serde_json::json!({"sigma": 200.0}), "sigma", "beyond sense"),
        (
            serde_json::json!({"weight": 1e10}),
            "weight",
            "beyond sense",
        ),
        (
            serde_json::json!({"weight": 1e-12}),
            "weight",
            "beyond sense",
        ),
        (serde_json::json!({"snr": 1e13}), "snr", "beyond sense"),
    ] {
        let mut row = serde_json::json!({"sensor": "S", "time": 1, "bearing": 1});
        if let (Some(o), Some(e)) = (row.as_object_mut(), extra.as_object()) {
            o.extend(e.clone());
        }
        let r = st.post_json("/v1/reports", &serde_json::json!({"reports": [row]}));
        assert_eq!(r.status, 400, "{row}");
        let e = r.json();
        assert_eq!(e["code"], "bad_value", "{e}");
        assert_eq!(e["field"], field, "{e}");
        assert!(
            e["error"].as_str().is_some_and(|m| m.contains(reason)),
            "{e}"
        );
    }
    for (i, (x, hdop, field)) in [(2e7, 1.0, "x"), (0.0, 150.0, "hdop")]
        .into_iter()
        .enumerate()
    {
        let pts = serde_json::json!({"target": format!("P{i}"), "points": [
            {"time": 0, "x": 0, "y": 0}, {"time": 1, "x": x, "y": 0, "hdop": hdop}]});
        let r = st.post_json("/v1/tracks", &pts);
        assert_eq!(r.status, 400, "{pts}");
        assert_eq!(r.json()["field"], field, "{pts}");
    }
    // The reader's edges are taken.
    let row = serde_json::json!({"sensor": "S", "time": 1e10, "bearing": -720,
        "weight": 1e9, "sigma": 180, "snr": 1e12});
    let r = st.post_json("/v1/reports", &serde_json::json!({"reports": [row]}));
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    st.stop();
}

/// Reports of which some give a sigma and some do not: the station solves each sensor as
/// `locate` solves a reports file with empty sigma cells (the reader reads them as not
/// given): a sensor whose reports all give one, or none, is located; one that mixes them
/// fails, in locate's words (`senloc locate` on such a file: "22 of 44 reports give a
/// sigma: give it for all of a sensor's reports or for none").
#[test]
fn reports_with_and_without_a_sigma_are_solved_as_locate_solves_them() {
    let st = in_memory(|_| {});
    st.post_json("/v1/tracks", &track_json(&track()));
    let mut n_c = (0, 0);
    let rows: Vec<_> = reports()
        .into_iter()
        .enumerate()
        .map(|(i, (s, t, b))| {
            let sigma = match s.as_str() {
                "A" => true,
                "B" => false,
                _ => {
                    n_c.1 += 1;
                    n_c.0 += usize::from(i % 2 == 0);
                    i % 2 == 0
                }
            };
            let mut r = serde_json::json!({"sensor": s, "target": "T1", "time": t, "bearing": b});
            if let (true, Some(o)) = (sigma, r.as_object_mut()) {
                o.insert("sigma".into(), serde_json::json!(0.5));
            }
            r
        })
        .collect();
    let r = st.post_json("/v1/reports", &serde_json::json!({ "reports": rows }));
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let d =
        st.wait_for(|d| n_located(d) == 2 && d["failed"].as_array().is_some_and(|f| f.len() == 1));
    let ids: Vec<_> = d["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap_or_default().to_string())
        .collect();
    assert_eq!(ids, ["A", "B"], "{d:#}");
    let failed = &d["failed"][0];
    let want = format!(
        "{} of {} reports give a sigma: give it for all of a sensor's reports or for none",
        n_c.0, n_c.1
    );
    assert!(
        failed.to_string().contains(&want),
        "{failed:#} lacks {want:?}"
    );
    st.stop();
}
