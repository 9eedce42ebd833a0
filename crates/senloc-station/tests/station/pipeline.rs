//! The station's estimates against the library pipeline run on the same data (what
//! `senloc locate` runs), the reports that wait for the track, the settings, the events,
//! and the export that derives the answers again offline.

use crate::common::{n_located, reports, reports_json, start, track, track_json, wait_for};
use crate::http::{get, post_json, request};
use senloc_app::{LocateSettings, Method};
use senloc_core::classic::ClassicOptions;
use senloc_core::ml::MlOptions;
use serde_json::json;
use std::io::{BufRead, BufReader, Write};

/// `senloc locate --reports R --track T` with its defaults, as a library call.
fn locate_files(reports: &std::path::Path, tracks: &[std::path::PathBuf]) -> senloc_app::Located {
    let loaded =
        senloc_io::load(reports, tracks, &senloc_io::LoadOptions::default()).expect("loads");
    let settings = LocateSettings {
        method: Method::Ml,
        classic: ClassicOptions::default(),
        ml: MlOptions::default(),
        temperature_c: None,
    };
    senloc_app::locate(&loaded, &settings, false)
}

fn write_csvs(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let r = dir.join("reports.csv");
    let t = dir.join("track.csv");
    let mut f = std::fs::File::create(&r).unwrap();
    writeln!(f, "sensor,target,time,bearing").unwrap();
    for (s, time, b) in reports() {
        writeln!(f, "{s},T1,{time},{b}").unwrap();
    }
    let mut f = std::fs::File::create(&t).unwrap();
    writeln!(f, "target,time,x,y,z").unwrap();
    for (time, x, y, z) in track() {
        writeln!(f, "T1,{time},{x},{y},{z}").unwrap();
    }
    (r, t)
}

fn assert_same(station: &serde_json::Value, lib: &senloc_app::Located) {
    let sensors = station["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), lib.ok.len());
    for r in &lib.ok {
        let s = sensors.iter().find(|s| s["id"] == r.id.as_str()).unwrap();
        let dx = s["x"].as_f64().unwrap() - r.x;
        let dy = s["y"].as_f64().unwrap() - r.y;
        assert!(dx.abs() < 1e-9 && dy.abs() < 1e-9, "{}: {dx} {dy}", r.id);
        assert!((s["bias_deg"].as_f64().unwrap() - r.bias_deg).abs() < 1e-9);
        assert_eq!(s["n_reports"].as_u64().unwrap() as usize, r.n_reports);
        let a = s["ellipse95"]["semi_major_m"].as_f64().unwrap();
        let b = r.ellipse95.unwrap().semi_major_m;
        assert!((a - b).abs() <= 1e-9 * b.max(1.0));
    }
}

#[test]
fn the_station_gives_what_locate_gives_on_the_same_data_and_export_derives_it_again() {
    let st = start(|_| {});
    let a = post_json(st.addr, "/v1/tracks", &track_json(&track()));
    assert_eq!(a.status, 200);
    // The reports in three batches, in order.
    let rows = reports();
    for chunk in rows.chunks(40) {
        let a = post_json(st.addr, "/v1/reports", &reports_json(chunk));
        assert_eq!(a.status, 200, "{}", String::from_utf8_lossy(&a.body));
    }
    let d =
        wait_for(st.addr, |d| {
            n_located(d) == 3
                && d["sensors"].as_array().unwrap().iter().all(|s| {
                    s["n_reports"].as_u64().unwrap() + s["n_skipped"].as_u64().unwrap() == 39
                })
        });
    let dir = tempfile::tempdir().unwrap();
    let (r, t) = write_csvs(dir.path());
    let lib = locate_files(&r, &[t]);
    assert_eq!(lib.ok.len(), 3);
    assert_same(&d, &lib);
    // Export (while the station runs) and locate on the files exported.
    let out = dir.path().join("export");
    let e = senloc_station::export::export(&st.db(), &out, false).unwrap();
    assert_eq!(e.reports, rows.len());
    let again = locate_files(&out.join("reports.csv"), &e.track_files);
    assert_same(&d, &again);
    let est: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("estimates.json")).unwrap())
            .unwrap();
    assert_eq!(est["sensors"].as_array().unwrap().len(), 3);
    // Import into a new database: the same reports, and a second import adds none.
    let db2 = dir.path().join("copy.sqlite");
    let i = senloc_station::export::import(&db2, Some(&out.join("reports.csv")), &e.track_files)
        .unwrap();
    assert_eq!(i.reports_new, rows.len());
    let i = senloc_station::export::import(&db2, Some(&out.join("reports.csv")), &e.track_files)
        .unwrap();
    assert_eq!((i.reports_new, i.reports_duplicate), (0, rows.len()));
    // An online backup has every report.
    let bk = dir.path().join("backup.sqlite");
    senloc_station::export::backup(&st.db(), &bk).unwrap();
    let c = senloc_station::db::open(&bk).unwrap();
    assert_eq!(
        senloc_station::db::reports_after(&c, 0, 100_000)
            .unwrap()
            .len(),
        rows.len()
    );
    st.stop();
}

/// Every report the station has taken into account: in an estimate, skipped, or waiting.
fn seen(d: &serde_json::Value) -> u64 {
    let n = |v: &serde_json::Value| v.as_u64().unwrap_or(0);
    let answered: u64 = d["sensors"]
        .as_array()
        .into_iter()
        .flatten()
        .chain(d["failed"].as_array().into_iter().flatten())
        .map(|s| n(&s["n_reports"]) + n(&s["n_skipped"]) + n(&s["station"]["n_waiting"]))
        .sum();
    let waiting: u64 = d["waiting"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|w| n(&w["n_waiting"]))
        .sum();
    answered + waiting
}

#[test]
fn a_field_grown_batch_by_batch_is_solved_as_locate_solves_it_whole() {
    let st = start(|_| {});
    let all = track();
    // Half the track first: the later reports wait for the rest.
    let (first, rest) = all.split_at(41);
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(first)).status,
        200
    );
    // The latest reports first, a small batch at a time, each taken in before the next is
    // posted: they wait for the rest of the track.
    let mut rows = reports();
    rows.reverse();
    let (early, late) = rows.split_at(rows.len() / 2);
    let mut posted = 0u64;
    let mut post_each = |part: &[(String, f64, f64)]| {
        for chunk in part.chunks(9) {
            let a = post_json(st.addr, "/v1/reports", &reports_json(chunk));
            assert_eq!(a.status, 200);
            posted += chunk.len() as u64;
            wait_for(st.addr, |d| seen(d) == posted);
        }
    };
    post_each(early);
    // The rest of the track loads the data set whole; the earlier reports then go into it
    // in place, each batch before the times already there.
    let a = post_json(st.addr, "/v1/tracks", &track_json(rest));
    assert_eq!(a.status, 200);
    post_each(late);
    let d = wait_for(st.addr, |d| {
        n_located(d) == 3
            && d["sensors"].as_array().unwrap().iter().all(|s| {
                s["station"]["n_waiting"] == 0
                    && s["n_reports"].as_u64().unwrap() + s["n_skipped"].as_u64().unwrap() == 39
            })
    });
    let dir = tempfile::tempdir().unwrap();
    let (r, t) = write_csvs(dir.path());
    assert_same(&d, &locate_files(&r, &[t]));
    // The first half's reports all wait (nothing to solve); the second half of the track
    // loads the data set whole, and each later batch's pass grows it in place.
    let h = get(st.addr, "/healthz").json();
    let (solves, loads) = (h["solves"].as_u64().unwrap(), h["loads"].as_u64().unwrap());
    assert!(loads <= 2, "{h}");
    assert!(solves >= loads + late.chunks(9).len() as u64 - 1, "{h}");
    st.stop();
}

/// A GPS track through `(x, y)` metres at `z` m up, at times `ts`, near 45 N 7 E.
fn gps_track(target: &str, ts: std::ops::RangeInclusive<i32>, y: f64) -> serde_json::Value {
    let points: Vec<_> = ts
        .map(|t| {
            let x = 50.0 * f64::from(t);
            json!({
                "time": t,
                "lat": 45.0 + y / 111_132.954,
                "lon": 7.0 + x / (111_319.49 * 45f64.to_radians().cos()),
                "alt": 200.0,
            })
        })
        .collect();
    json!({ "target": target, "points": points })
}

/// The frame's origin is kept from the first load with one (the settings give none): a
/// GPS track that grows, which would move the centroid of the fixes, moves neither the
/// origin nor the sensors; the export's `config.json` gives that origin, so `senloc locate
/// --settings` on the export gives the station's estimates.
#[test]
fn a_gps_track_that_grows_keeps_the_origin_and_every_sensor_where_it_was() {
    // Sensor A hears T2 only. T1's track grows later.
    let st = start(|_| {});
    let t2 = post_json(st.addr, "/v1/tracks", &gps_track("T2", -40..=40, 0.0));
    assert_eq!(t2.status, 200);
    let t1 = post_json(st.addr, "/v1/tracks", &gps_track("T1", -40..=0, 3000.0));
    assert_eq!(t1.status, 200);
    let rows: Vec<_> = reports().into_iter().filter(|r| r.0 == "A").collect();
    let body = json!({
        "reports": rows.iter().map(|(s, t, b)| json!({"sensor": s, "target": "T2", "time": t, "bearing": b})).collect::<Vec<_>>(),
    });
    assert_eq!(post_json(st.addr, "/v1/reports", &body).status, 200);
    let before = wait_for(st.addr, |d| n_located(d) == 1);
    // The centroid of the fixes first posted: T2's 81 at y = 0 and x from -2 to 2 km, T1's
    // 41 at y = 3 km and x from -2 km to 0; T1's 40 more would move it to (0, 1500) m.
    let lat0 = 45.0 + 3000.0 * 41.0 / 122.0 / 111_132.954;
    assert!(
        (before["origin"]["lat"].as_f64().unwrap() - lat0).abs() < 1e-4,
        "{}",
        before["origin"]
    );
    // The GIS document of the current state: made once a pass, the same bytes again.
    let g1 = get(st.addr, "/v1/sensors.geojson");
    assert_eq!(g1.status, 200);
    assert_eq!(get(st.addr, "/v1/sensors.geojson").body, g1.body);
    let line_points = |g: &serde_json::Value, target: &str| {
        g["features"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["geometry"]["type"] == "LineString" && f.to_string().contains(target))
            .map_or(0, |f| {
                f["geometry"]["coordinates"].as_array().unwrap().len()
            })
    };
    assert_eq!(line_points(&g1.json(), "T1"), 41, "{}", g1.json());
    let loads = get(st.addr, "/healthz").json()["loads"].clone();
    let t1 = post_json(st.addr, "/v1/tracks", &gps_track("T1", 1..=40, 3000.0));
    assert_eq!(t1.status, 200);
    let n_points = |m: &serde_json::Value| {
        m["tracks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["target"] == "T1")
            .map_or(0, |t| t["points"].as_array().unwrap().len())
    };
    for _ in 0..400 {
        if n_points(&get(st.addr, "/v1/map").json()) == 81 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    assert_eq!(n_points(&get(st.addr, "/v1/map").json()), 81);
    let after = get(st.addr, "/v1/sensors").json();
    assert_eq!(after["origin"], before["origin"]);
    // The kept origin lets the track grow in place: no whole load.
    assert_eq!(get(st.addr, "/healthz").json()["loads"], loads);
    // The GIS document shows the grown track.
    assert_eq!(
        line_points(&get(st.addr, "/v1/sensors.geojson").json(), "T1"),
        81
    );
    for k in ["x", "y"] {
        assert_eq!(after["sensors"][0][k], before["sensors"][0][k], "{k}");
    }
    // As `senloc locate --settings config.json` on the files the station exports.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("export");
    let e = senloc_station::export::export(&st.db(), &out, false).unwrap();
    let text = std::fs::read_to_string(out.join("config.json")).unwrap();
    let field = senloc_app::FieldSettings::parse(&text, "config.json").unwrap();
    let origin = field.origin.expect("the kept origin");
    assert_eq!(Some(origin[0]), before["origin"]["lat"].as_f64(), "{text}");
    let loaded = senloc_io::load(
        &out.join("reports.csv"),
        &e.track_files,
        &field.load_options(),
    )
    .expect("loads");
    let mut lib = senloc_app::locate(&loaded, &field.settings(), false);
    assert_same(&after, &lib);
    // Its GIS document (each sensor's features made as it was solved, and copied) is the
    // one locate writes of the same answers, to rounding.
    lib.ok = lib
        .ok
        .iter()
        .map(|r| r.rendered(senloc_station::solver::station_hint))
        .collect();
    let doc = senloc_app::format_located(
        &loaded,
        &lib,
        senloc_app::OutputFormat::Geojson,
        false,
        field.settings().sound_speed(),
        None,
    )
    .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&doc).unwrap();
    let mut g = get(st.addr, "/v1/sensors.geojson").json();
    assert_eq!(
        g["features"].as_array().unwrap().len(),
        doc["features"].as_array().unwrap().len()
    );
    // Beyond locate's fields, each sensor's point names the settings version its estimate
    // was solved with, as the API's estimate does.
    let versions: std::collections::HashMap<String, serde_json::Value> =
        get(st.addr, "/v1/sensors").json()["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["id"].as_str().unwrap().to_string(),
                    s["settings_version"].clone(),
                )
            })
            .collect();
    let mut points = 0;
    for f in g["features"].as_array_mut().unwrap() {
        let p = f["properties"].as_object_mut().unwrap();
        if p["kind"] == "sensor" {
            let v = p.remove("settings_version").expect("a settings version");
            assert_eq!(v, versions[p["id"].as_str().unwrap()], "{p:?}");
            assert!(v.as_u64().is_some_and(|v| v >= 1));
            points += 1;
        } else {
            assert!(p.get("settings_version").is_none(), "{p:?}");
        }
    }
    assert_eq!(points, versions.len());
    // The station's answer and locate's differ in the last bits only.
    fn close(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
        use serde_json::Value as V;
        match (a, b) {
            (V::Number(x), V::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{at}: {x} {y}");
            }
            (V::Array(x), V::Array(y)) => {
                assert_eq!(x.len(), y.len(), "{at}");
                for (i, (p, q)) in x.iter().zip(y).enumerate() {
                    close(p, q, &format!("{at}[{i}]"));
                }
            }
            (V::Object(x), V::Object(y)) => {
                for (k, p) in x {
                    // Lines are the station's row ids there, the export's CSV lines here.
                    if k == "lines" || k == "line" {
                        continue;
                    }
                    close(p, y.get(k).unwrap_or(&V::Null), &format!("{at}.{k}"));
                }
            }
            _ => assert_eq!(a, b, "{at}"),
        }
    }
    for (i, (a, b)) in g["features"]
        .as_array()
        .unwrap()
        .iter()
        .zip(doc["features"].as_array().unwrap())
        .enumerate()
    {
        close(a, b, &format!("features[{i}]"));
    }
    // A restart keeps it too.
    let db = st.db();
    let dir2 = st.stop();
    let st = start(|o| o.db = db.clone());
    let again = wait_for(st.addr, |d| n_located(d) == 1);
    assert_eq!(again["origin"], before["origin"]);
    st.stop();
    drop(dir2);
}

#[test]
fn shifting_the_track_and_the_sensors_by_10_m_shifts_the_estimates_by_10_m() {
    let run = |shift: f64| {
        let st = start(|_| {});
        let pts: Vec<_> = track()
            .into_iter()
            .map(|(t, x, y, z)| (t, x + shift, y, z))
            .collect();
        assert_eq!(
            post_json(st.addr, "/v1/tracks", &track_json(&pts)).status,
            200
        );
        assert_eq!(
            post_json(st.addr, "/v1/reports", &reports_json(&reports())).status,
            200
        );
        let d = wait_for(st.addr, |d| n_located(d) == 3);
        st.stop();
        d
    };
    let (a, b) = (run(0.0), run(10.0));
    for s in a["sensors"].as_array().unwrap() {
        let t = b["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|u| u["id"] == s["id"])
            .unwrap();
        let dx = t["x"].as_f64().unwrap() - s["x"].as_f64().unwrap();
        assert!((dx - 10.0).abs() < 1e-6, "{dx}");
    }
}

#[test]
fn reports_after_the_track_wait_and_are_solved_once_it_catches_up() {
    let st = start(|_| {});
    assert_eq!(
        post_json(st.addr, "/v1/reports", &reports_json(&reports())).status,
        200
    );
    // No track: every sensor waits.
    let d = wait_for(st.addr, |d| {
        d["waiting"].as_array().is_some_and(|w| w.len() == 3)
    });
    assert_eq!(n_located(&d), 0);
    let w = get(st.addr, "/v1/sensors/A").json();
    assert_eq!(w["status"], "waiting");
    assert_eq!(w["n_waiting"], 39);
    // Half the track: the reports after its end wait.
    let all = track();
    let (first, rest) = all.split_at(41); // up to t = 0
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(first)).status,
        200
    );
    let answered =
        |d: &serde_json::Value| n_located(d) + d["failed"].as_array().map_or(0, Vec::len) == 3;
    let d = wait_for(st.addr, answered);
    for s in d["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .chain(d["failed"].as_array().unwrap())
    {
        // Reports at -38, -36, ..., 0 are placed (20); the 19 after wait.
        assert_eq!(s["station"]["n_waiting"], 19, "{s}");
    }
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(rest)).status,
        200
    );
    let d = wait_for(st.addr, |d| {
        n_located(d) == 3
            && d["sensors"].as_array().unwrap().iter().all(|s| {
                s["station"]["n_waiting"] == 0
                    && s["n_reports"].as_u64().unwrap() + s["n_skipped"].as_u64().unwrap() == 39
            })
    });
    // The history keeps the earlier estimate (it trails the estimates by at most a pass).
    let mut one = get(st.addr, "/v1/sensors/A").json();
    for _ in 0..100 {
        if one["history"].as_array().unwrap().len() >= 2 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
        one = get(st.addr, "/v1/sensors/A").json();
    }
    assert!(one["history"].as_array().unwrap().len() >= 2);
    assert!(!one["residuals"].as_array().unwrap().is_empty());
    assert_eq!(n_located(&d), 3);
    // The rest of the track grew the data set in place, the waiting reports put into it:
    // one whole load (the first half's), and the answers `senloc locate` gives on all of it.
    let h = get(st.addr, "/healthz").json();
    assert_eq!(h["loads"], 1, "{h}");
    let dir = tempfile::tempdir().unwrap();
    let (r, t) = write_csvs(dir.path());
    assert_same(&d, &locate_files(&r, &[t]));
    st.stop();
}

#[test]
fn settings_change_the_answer_and_are_recorded_with_it() {
    let st = start(|_| {});
    post_json(st.addr, "/v1/tracks", &track_json(&track()));
    post_json(st.addr, "/v1/reports", &reports_json(&reports()));
    wait_for(st.addr, |d| n_located(d) == 3);
    let r = request(
        st.addr,
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        json!({"bias_deg": 2.0, "temperature_c": 20.0})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let d = wait_for(st.addr, |d| {
        d["sensors"].as_array().unwrap().iter().all(|s| {
            // The bias given is tested against the bearings (which ignore the sound's
            // delay here, so it fails and is estimated, with a warning saying so).
            s["station"]["config"]["bias_deg"] == 2.0
                && !s["warnings"].as_array().unwrap().is_empty()
        })
    });
    assert!((d["run"]["temperature_c"].as_f64().unwrap() - 20.0).abs() < 1e-12);
    assert_eq!(d["run"]["bias"], "2");
    assert_eq!(get(st.addr, "/v1/config").json()["bias_deg"], 2.0);
    st.stop();
}

#[test]
fn an_event_comes_when_an_estimate_changes() {
    let st = start(|_| {});
    let mut s = std::net::TcpStream::connect(st.addr).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    write!(
        s,
        "GET /v1/events HTTP/1.1\r\nHost: x\r\nAccept: text/event-stream\r\n\r\n"
    )
    .unwrap();
    let mut r = BufReader::new(s);
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert!(line.contains("200"), "{line}");
    post_json(st.addr, "/v1/tracks", &track_json(&track()));
    post_json(st.addr, "/v1/reports", &reports_json(&reports()));
    let mut seen = false;
    for _ in 0..200 {
        line.clear();
        if r.read_line(&mut line).unwrap_or(0) == 0 {
            break;
        }
        if line.starts_with("event: estimate") {
            seen = true;
            break;
        }
    }
    assert!(seen, "no estimate event");
    drop(r);
    st.stop();
}

#[test]
fn a_sensor_solved_alone_is_still_weighed_against_the_whole_fields_median() {
    let st = start(|_| {});
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(&track())).status,
        200
    );
    // Three sensors that fit to about 0.04 degrees, and D with degrees of noise.
    let mut rows = reports();
    let noisy = |k: u32| {
        let t = -38.0 + 2.0 * f64::from(k);
        let b = (50.0 * t - 200.0).atan2(-500.0).to_degrees() + 3.0 * (2.1 * f64::from(k)).sin();
        ("D".to_string(), t, b)
    };
    rows.extend((0..39).map(noisy));
    assert_eq!(
        post_json(st.addr, "/v1/reports", &reports_json(&rows)).status,
        200
    );
    let warned = |d: &serde_json::Value, id: &str| {
        d["sensors"].as_array().unwrap().iter().any(|s| {
            s["id"] == id
                && s["warnings"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|w| w.as_str().unwrap().contains("times the field's median"))
        })
    };
    let d = wait_for(st.addr, |d| n_located(d) == 4);
    assert!(warned(&d, "D"), "{d:#}");
    // One more report of D alone: the pass solves D by itself, and the median is still
    // the field's.
    let t: f64 = 39.0;
    let b = (50.0 * t - 200.0).atan2(-500.0).to_degrees() + 2.5;
    assert_eq!(
        post_json(
            st.addr,
            "/v1/reports",
            &reports_json(&[("D".to_string(), t, b)])
        )
        .status,
        200
    );
    let d = wait_for(st.addr, |d| {
        d["sensors"].as_array().unwrap().iter().any(|s| {
            s["id"] == "D"
                && s["n_reports"].as_u64().unwrap() + s["n_skipped"].as_u64().unwrap() == 40
        })
    });
    assert!(warned(&d, "D"), "{d:#}");
    for id in ["A", "B", "C"] {
        assert!(!warned(&d, id), "{d:#}");
    }
    st.stop();
}

/// A field of two targets (one flying east along y = 0, one north along x = -800), heard
/// through air of 330 m/s, with settings of the station's own (that speed, and the Cauchy
/// loss): its export's `config.json`, read as `senloc locate
/// --settings` reads it, with the exported reports and both tracks, gives the station's
/// estimates again to 1e-9 m; the defaults give other answers.
#[test]
fn a_two_target_export_with_its_settings_file_derives_the_estimates_again() {
    let sensors: [(&str, f64, f64); 3] = [
        ("A", 500.0, 300.0),
        ("B", -300.0, -600.0),
        ("C", 1000.0, 800.0),
    ];
    let east = |t: f64| (50.0 * t, 0.0, 200.0);
    let north = |t: f64| (-800.0, 40.0 * t, 300.0);
    let points = |name: &str, at: &dyn Fn(f64) -> (f64, f64, f64)| {
        json!({"target": name, "points": (-40..=40).map(|i| {
            let (x, y, z) = at(f64::from(i));
            json!({"time": f64::from(i), "x": x, "y": y, "z": z})
        }).collect::<Vec<_>>()})
    };
    let mut rows = Vec::new();
    for (name, at) in [("EAST", &east as &dyn Fn(f64) -> _), ("NORTH", &north)] {
        for k in 0..39 {
            let t = -38.0 + 2.0 * f64::from(k);
            for (j, (id, sx, sy)) in sensors.iter().enumerate() {
                // Heard at t, the sound left the target at te, |p(te) - s| = 330 (t - te)
                // (a contraction: the target is slower than the sound).
                let mut te = t;
                for _ in 0..60 {
                    let (x, y, z) = at(te);
                    te = t - (x - sx).hypot(y - sy).hypot(z) / 330.0;
                }
                let (x, y, _) = at(te);
                let b = (x - sx).atan2(y - sy).to_degrees()
                    + 2.0
                    + 0.05 * (7.3 * f64::from(k) + f64::from(j as u32)).sin();
                rows.push(json!({"sensor": id, "target": name, "time": t, "bearing": b}));
            }
        }
    }
    let st = start(|_| {});
    let config = json!({"sound_speed_m_s": 330.0, "loss": "cauchy"});
    let r = request(
        st.addr,
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        config.to_string().as_bytes(),
    );
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    for t in [points("EAST", &east), points("NORTH", &north)] {
        assert_eq!(post_json(st.addr, "/v1/tracks", &t).status, 200);
    }
    let a = post_json(st.addr, "/v1/reports", &json!({ "reports": rows }));
    assert_eq!(a.status, 200, "{}", String::from_utf8_lossy(&a.body));
    let d = wait_for(st.addr, |d| {
        n_located(d) == 3
            && d["sensors"].as_array().unwrap().iter().all(|s| {
                s["n_reports"].as_u64().unwrap() + s["n_skipped"].as_u64().unwrap() == 78
                    && s["station"]["config"]["loss"] == "cauchy"
            })
    });
    // Each estimate lies within 2 m of its sensor (the noise is 0.05 degree): the delay
    // of 330 m/s is modelled, as the settings say.
    for (id, sx, sy) in sensors {
        let s = d["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap();
        let (dx, dy) = (s["x"].as_f64().unwrap() - sx, s["y"].as_f64().unwrap() - sy);
        assert!(dx.hypot(dy) < 2.0, "{id}: {dx} {dy}");
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("export");
    let e = senloc_station::export::export(&st.db(), &out, false).unwrap();
    assert_eq!((e.reports, e.track_files.len()), (rows.len(), 2));
    let text = std::fs::read_to_string(out.join("config.json")).unwrap();
    let field = senloc_app::FieldSettings::parse(&text, "config.json").unwrap();
    assert_eq!(field.sound_speed_m_s, Some(330.0));
    let loaded = senloc_io::load(
        &out.join("reports.csv"),
        &e.track_files,
        &field.load_options(),
    )
    .expect("loads");
    let again = senloc_app::locate(&loaded, &field.settings(), false);
    assert_eq!(again.ok.len(), 3);
    assert_same(&d, &again);
    // Without the settings the same files give other estimates.
    let plain = locate_files(&out.join("reports.csv"), &e.track_files);
    let moved = plain
        .ok
        .iter()
        .zip(&again.ok)
        .map(|(p, q)| (p.x - q.x).hypot(p.y - q.y));
    assert!(moved.fold(0.0, f64::max) > 1e-6);
    st.stop();
}

/// A target whose track has one point is left out of the station's solve; the export
/// leaves out its track file as well (`senloc locate` refuses a one-point track), names it
/// in its summary, and its files, read as `senloc locate --settings` reads them, give the
/// station's estimates again to 1e-9 m.
#[test]
fn an_export_leaves_out_a_one_point_track_as_the_station_does_and_derives_the_estimates() {
    let st = start(|_| {});
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(&track())).status,
        200
    );
    let lone =
        json!({"target": "LONE", "points": [{"time": 0.0, "x": 10.0, "y": 20.0, "z": 30.0}]});
    assert_eq!(post_json(st.addr, "/v1/tracks", &lone).status, 200);
    let rows = reports();
    assert_eq!(
        post_json(st.addr, "/v1/reports", &reports_json(&rows)).status,
        200
    );
    let waiting = json!({"reports": [
        {"sensor": "A", "target": "LONE", "time": 0.0, "bearing": 10.0},
        {"sensor": "B", "target": "LONE", "time": 0.0, "bearing": 20.0},
    ]});
    assert_eq!(post_json(st.addr, "/v1/reports", &waiting).status, 200);
    let d =
        wait_for(st.addr, |d| {
            n_located(d) == 3
                && d["sensors"].as_array().unwrap().iter().all(|s| {
                    s["n_reports"].as_u64().unwrap() + s["n_skipped"].as_u64().unwrap() == 39
                })
        });
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("export");
    let e = senloc_station::export::export(&st.db(), &out, false).unwrap();
    assert_eq!(e.track_files, vec![out.join("track-1-T1.csv")]);
    assert_eq!(
        e.left_out,
        vec![senloc_station::export::LeftOut {
            target: "LONE".into(),
            points: 1,
            reports: 2,
        }]
    );
    let said = e.left_out[0].to_string();
    assert!(
        said.starts_with("target 'LONE': its track has 1 point(s)"),
        "{said}"
    );
    // Every report is kept, the two that wait for LONE's track among them.
    assert_eq!(e.reports, rows.len() + 2);
    let text = std::fs::read_to_string(out.join("config.json")).unwrap();
    let field = senloc_app::FieldSettings::parse(&text, "config.json").unwrap();
    let loaded = senloc_io::load(
        &out.join("reports.csv"),
        &e.track_files,
        &field.load_options(),
    )
    .expect("loads");
    let again = senloc_app::locate(&loaded, &field.settings(), false);
    assert_eq!(again.ok.len(), 3);
    assert_same(&d, &again);
    st.stop();
}

/// With the field's wind estimated (`estimate_wind` in the settings), the sensors posted
/// one batch each, each solved before the next comes: every later batch moves the wind,
/// and the sensors solved before it are solved again with the new one, so each ends with
/// the answer `senloc locate --settings config.json` gives on the export, to 1e-9 m.
#[test]
fn with_the_wind_estimated_every_sensor_ends_with_locates_answer_on_the_export() {
    let sensors: [(&str, f64, f64); 3] = [
        ("A", 500.0, 300.0),
        ("B", -300.0, -600.0),
        ("C", 1000.0, 800.0),
    ];
    let east = |t: f64| (50.0 * t, 0.0, 200.0);
    let north = |t: f64| (-800.0, 40.0 * t, 300.0);
    let points = |name: &str, at: &dyn Fn(f64) -> (f64, f64, f64)| {
        json!({"target": name, "points": (-40..=40).map(|i| {
            let (x, y, z) = at(f64::from(i));
            json!({"time": f64::from(i), "x": x, "y": y, "z": z})
        }).collect::<Vec<_>>()})
    };
    // Each sensor's bearings, heard in a wind of 4 m/s (the sound left the target at te,
    // |p(te) + w (t - te) - s| = 330 (t - te)): a field whose wind the data fix.
    let wind = (4.0, 0.0);
    let mut batches: Vec<Vec<serde_json::Value>> = vec![Vec::new(); sensors.len()];
    for (name, at) in [("EAST", &east as &dyn Fn(f64) -> _), ("NORTH", &north)] {
        for k in 0..39 {
            let t = -38.0 + 2.0 * f64::from(k);
            for (j, (id, sx, sy)) in sensors.iter().enumerate() {
                let mut te = t;
                for _ in 0..80 {
                    let (x, y, z) = at(te);
                    let dt = t - te;
                    let (wx, wy) = (x + wind.0 * dt, y + wind.1 * dt);
                    te = t - (wx - sx).hypot(wy - sy).hypot(z) / 330.0;
                }
                let (x, y, _) = at(te);
                let b = (x - sx).atan2(y - sy).to_degrees()
                    + 2.0
                    + 0.05 * (7.3 * f64::from(k) + f64::from(j as u32)).sin();
                batches[j].push(json!({"sensor": id, "target": name, "time": t, "bearing": b}));
            }
        }
    }
    let st = start(|_| {});
    let config = json!({"sound_speed_m_s": 330.0, "estimate_wind": true});
    let r = request(
        st.addr,
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        config.to_string().as_bytes(),
    );
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    for t in [points("EAST", &east), points("NORTH", &north)] {
        assert_eq!(post_json(st.addr, "/v1/tracks", &t).status, 200);
    }
    for (j, rows) in batches.iter().enumerate() {
        let a = post_json(st.addr, "/v1/reports", &json!({ "reports": rows }));
        assert_eq!(a.status, 200, "{}", String::from_utf8_lossy(&a.body));
        wait_for(st.addr, |d| n_located(d) == j + 1);
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("export");
    let e = senloc_station::export::export(&st.db(), &out, false).unwrap();
    let text = std::fs::read_to_string(out.join("config.json")).unwrap();
    let field = senloc_app::FieldSettings::parse(&text, "config.json").unwrap();
    assert!(field.estimate_wind, "{text}");
    let loaded = senloc_io::load(
        &out.join("reports.csv"),
        &e.track_files,
        &field.load_options(),
    )
    .expect("loads");
    let again = senloc_app::locate(&loaded, &field.settings(), false);
    assert_eq!(again.ok.len(), 3);
    let w = again.wind.clone().expect("the wind is estimated");
    assert!(w.estimated, "{w:?}");
    let same = |d: &serde_json::Value| {
        let sensors = d["sensors"].as_array().unwrap();
        sensors.len() == again.ok.len()
            && again.ok.iter().all(|r| {
                sensors.iter().any(|s| {
                    s["id"] == r.id.as_str()
                        && (s["x"].as_f64().unwrap() - r.x).abs() < 1e-9
                        && (s["y"].as_f64().unwrap() - r.y).abs() < 1e-9
                })
            })
    };
    let d = wait_for(st.addr, same);
    assert_same(&d, &again);
    assert_eq!(d["wind"]["east_m_s"].as_f64(), Some(w.east_m_s), "{d}");
    st.stop();
}

/// Reports with no track posted wait, and the station says so in its own words (not the
/// CLI's "no track file given"); the GIS documents answer 409 with the same words.
#[test]
fn a_station_without_a_track_says_so_in_its_own_words() {
    let st = start(|_| {});
    assert_eq!(
        post_json(st.addr, "/v1/reports", &reports_json(&reports())).status,
        200
    );
    let d = wait_for(st.addr, |d| {
        d["waiting"].as_array().map_or(0, Vec::len) == 3
            && d["waiting"]
                .as_array()
                .unwrap()
                .iter()
                .all(|w| w["n_waiting"] == 39)
    });
    let why = d["solve_error"].as_str().unwrap_or_default();
    assert!(
        why.starts_with("no track posted yet (POST /v1/tracks)"),
        "{d}"
    );
    assert!(!why.contains("track file"), "{why}");
    let g = get(st.addr, "/v1/sensors.geojson");
    assert_eq!(g.status, 409);
    let e = g.json();
    assert_eq!(e["code"], "not_solvable", "{e}");
    assert!(
        e["error"].as_str().unwrap().contains("no track posted yet"),
        "{e}"
    );
    // A track of another target: still no report a track reaches.
    let other = json!({"target": "T0", "points": [
        {"time": 0.0, "x": 0.0, "y": 0.0, "z": 100.0},
        {"time": 1.0, "x": 10.0, "y": 0.0, "z": 100.0},
    ]});
    assert_eq!(post_json(st.addr, "/v1/tracks", &other).status, 200);
    let d = wait_for(st.addr, |d| {
        d["solve_error"]
            .as_str()
            .is_some_and(|e| e.starts_with("no report yet that a track reaches"))
    });
    assert_eq!(d["waiting"].as_array().unwrap().len(), 3, "{d}");
    // The track comes: every report is solved.
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(&track())).status,
        200
    );
    let d = wait_for(st.addr, |d| n_located(d) == 3);
    assert!(d.get("solve_error").is_none(), "{d}");
    st.stop();
}

/// The lag after a restart is counted from the restart: the reports stored before it
/// arrive, for the lag, when the station starts again, so `last_lag_ms` is at most the
/// time since the start, never the downtime with it.
#[test]
fn the_lag_after_a_restart_is_counted_from_the_restart() {
    let st = start(|_| {});
    assert_eq!(
        post_json(st.addr, "/v1/tracks", &track_json(&track())).status,
        200
    );
    assert_eq!(
        post_json(st.addr, "/v1/reports", &reports_json(&reports())).status,
        200
    );
    wait_for(st.addr, |d| n_located(d) == 3);
    let db = st.db();
    let dir = st.stop();
    // Down for a while: the old rule would count this in the lag.
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let ms = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_millis() as i64
    };
    let before_start = ms();
    let st = start(|o| o.db = db.clone());
    wait_for(st.addr, |d| n_located(d) == 3);
    let h = get(st.addr, "/healthz").json();
    let since_start = ms() - before_start;
    let lag = h["last_lag_ms"].as_i64().unwrap();
    assert!(
        lag <= since_start,
        "lag {lag} ms, {since_start} ms since the start: {h}"
    );
    assert!(h["max_lag_ms"].as_i64().unwrap() <= since_start, "{h}");
    st.stop();
    drop(dir);
}
