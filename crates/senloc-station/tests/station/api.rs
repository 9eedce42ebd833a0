//! Bad input: each gets a 4xx with a JSON error saying what and where, and a bad batch
//! writes nothing. A full database gives 503 and keeps what it acknowledged; a read-only
//! one gives 503 and writes nothing. Through the router in memory.

use crate::common::{InMemory, in_memory, n_located, reports, reports_json, track, track_json};
use serde_json::json;

fn post_raw(st: &InMemory, path: &str, ctype: &str, body: &[u8]) -> crate::http::Resp {
    st.request("POST", path, &[("Content-Type", ctype)], body)
}

fn report(bearing: serde_json::Value) -> serde_json::Value {
    json!({"sensor": "S1", "target": "T1", "time": 1.0, "bearing": bearing})
}

#[test]
fn bad_json_says_where() {
    let st = in_memory(|_| {});
    let r = post_raw(
        &st,
        "/v1/reports",
        "application/json",
        b"{\"reports\": [\n{\"sensor\": ",
    );
    assert_eq!(r.status, 400);
    let e = r.json();
    assert_eq!(e["code"], "bad_json");
    assert_eq!(e["line"], 2);
    // A wrong type names the field and the row of the batch.
    let r = st.post_json(
        "/v1/reports",
        &json!({"reports": [report(json!(10.0)), report(json!("ten"))]}),
    );
    assert_eq!(r.status, 400);
    let e = r.json();
    assert_eq!(e["row"], 1, "{e}");
    assert_eq!(e["field"], "reports[1].bearing", "{e}");
    // An unknown field is refused, named.
    let mut bad = report(json!(10.0));
    bad["bearnig"] = json!(3);
    let r = st.post_json("/v1/reports", &json!({"reports": [bad]}));
    assert_eq!(r.status, 400);
    assert!(r.json()["error"].as_str().unwrap().contains("bearnig"));
    let r = st.post_json("/v1/reports", &json!({"reports": [], "extra": 1}));
    assert_eq!(r.status, 400);
    // Non-finite numbers: JSON has none, and a number beyond f64 is refused.
    for body in [
        &b"{\"reports\": [{\"sensor\": \"S\", \"time\": 1, \"bearing\": NaN}]}"[..],
        b"{\"reports\": [{\"sensor\": \"S\", \"time\": 1, \"bearing\": 1e999}]}",
        b"{\"reports\": [{\"sensor\": \"S\", \"time\": Infinity, \"bearing\": 1}]}",
    ] {
        let r = post_raw(&st, "/v1/reports", "application/json", body);
        assert_eq!(r.status, 400, "{}", String::from_utf8_lossy(body));
        assert_eq!(r.json()["code"], "bad_json");
    }
    st.stop();
}

#[test]
fn a_value_beyond_sense_names_its_row_and_the_batch_writes_nothing() {
    let st = in_memory(|_| {});
    let good = [
        report(json!(10.0)),
        json!({"sensor": "S2", "time": 2.0, "bearing": 5}),
    ];
    let r = st.post_json(
        "/v1/reports",
        &json!({"reports": [good[0], good[1], report(json!(1000.0))]}),
    );
    assert_eq!(r.status, 400);
    let e = r.json();
    assert_eq!(e["code"], "bad_value");
    assert_eq!(e["row"], 2);
    assert_eq!(e["field"], "bearing");
    // Nothing of the bad batch was stored: the good rows are new now.
    let r = st.post_json("/v1/reports", &json!({"reports": good}));
    assert_eq!(r.json()["new"], 2);
    // And a resend says so.
    let r = st.post_json("/v1/reports", &json!({"reports": good}));
    let a = r.json();
    assert_eq!(
        (a["new"].as_u64(), a["duplicate"].as_u64()),
        (Some(0), Some(2))
    );
    // Other values: an empty sensor, a negative weight, a bad UTC time, mixed kinds.
    for (row, field) in [
        (json!({"sensor": "", "time": 1, "bearing": 1}), "sensor"),
        (
            json!({"sensor": "S", "time": 1, "bearing": 1, "weight": -1}),
            "weight",
        ),
        (
            json!({"sensor": "S", "time": 1, "bearing": 1, "sigma": 0}),
            "sigma",
        ),
        (
            json!({"sensor": "S", "time": "2024-13-01T00:00:00Z", "bearing": 1}),
            "time",
        ),
        (
            json!({"sensor": "S", "time": "2024-05-01T00:00:00Z", "bearing": 1}),
            "time",
        ),
    ] {
        let r = st.post_json("/v1/reports", &json!({"reports": [row]}));
        assert_eq!(r.status, 400, "{row}");
        assert_eq!(r.json()["field"], field, "{row}");
    }
    st.stop();
}

#[test]
fn an_oversize_body_is_refused_with_413() {
    let st = in_memory(|_| {});
    let big = vec![b' '; senloc_station::model::MAX_BODY_BYTES + 10];
    let r = post_raw(&st, "/v1/reports", "application/json", &big);
    assert_eq!(r.status, 413);
    assert_eq!(r.json()["code"], "too_large");
    st.stop();
}

/// A batch of more rows than a batch may hold is refused by its count, the rows past the
/// limit read past, not held; rows past the limit that are not even reports do not change
/// the answer (they are never parsed as reports).
#[test]
fn a_batch_past_its_row_limit_is_refused_with_its_count() {
    use senloc_station::model::MAX_BATCH_ROWS;
    let row = r#"{"sensor":"S1","target":"T1","time":1.0,"bearing":10.0}"#;
    let mut body = String::from(r#"{"reports":["#);
    for i in 0..MAX_BATCH_ROWS + 2 {
        if i > 0 {
            body.push(',');
        }
        // The last row is no report at all.
        body.push_str(if i == MAX_BATCH_ROWS + 1 {
            "[1,2]"
        } else {
            row
        });
    }
    body.push_str("]}");
    let e = senloc_station::api::reports_body(body.as_bytes()).unwrap_err();
    let v = serde_json::to_value(&e.1).unwrap();
    assert_eq!(e.0, 413);
    assert_eq!(v["code"], "too_large");
    assert_eq!(
        v["error"],
        format!(
            "{} reports in one batch: at most {MAX_BATCH_ROWS}",
            MAX_BATCH_ROWS + 2
        )
    );
    // At the limit the batch is taken.
    let mut at = String::from(r#"{"reports":["#);
    at.push_str(&vec![row; MAX_BATCH_ROWS].join(","));
    at.push_str("]}");
    assert_eq!(
        senloc_station::api::reports_body(at.as_bytes())
            .unwrap()
            .len(),
        MAX_BATCH_ROWS
    );
}

#[test]
fn an_upload_error_names_its_line() {
    let st = in_memory(|_| {});
    let csv = "time,x,y,z\n0,0,0,200\n1,abc,0,200\n2,100,0,200\n";
    let r = post_raw(&st, "/v1/tracks", "text/csv", csv.as_bytes());
    assert_eq!(r.status, 400);
    let e = r.json();
    assert_eq!(e["line"], 3, "{e}");
    // A good upload, named by the query, and a JSON point with both kinds of position.
    let csv = "time,x,y,z\n0,0,0,200\n1,50,0,200\n2,100,0,200\n";
    let r = post_raw(&st, "/v1/tracks?target=T9", "text/csv", csv.as_bytes());
    assert_eq!(r.status, 200);
    assert_eq!(r.json()["new"], 3);
    let r = st.post_json(
        "/v1/tracks",
        &json!({"target": "T9", "points": [{"time": 5, "x": 1, "y": 2, "lat": 3, "lon": 4}]}),
    );
    assert_eq!(r.status, 400);
    assert_eq!(r.json()["row"], 0);
    // A GPX upload is read by the GPX reader: a broken one says where.
    let r = post_raw(
        &st,
        "/v1/tracks",
        "application/gpx+xml",
        b"<gpx><trk><trkseg><trkpt lat=\"x\"",
    );
    assert_eq!(r.status, 400);
    st.stop();
}

#[test]
fn unknown_sensor_and_path_are_404_and_bad_settings_400() {
    let st = in_memory(|_| {});
    let r = st.get("/v1/sensors/nobody");
    assert_eq!(r.status, 404);
    assert_eq!(r.json()["field"], "id");
    assert_eq!(st.get("/v1/nothing").status, 404);
    for (body, field) in [
        (json!({"temperature_c": 500}), "temperature_c"),
        (
            json!({"sound_speed_m_s": 340, "temperature_c": 10}),
            "temperature_c",
        ),
        (json!({"method": "classic", "loss": "huber"}), "loss"),
        (json!({"origin": [95, 0]}), "origin"),
        // `senloc locate --sound-speed`'s range: 200 to 2000 m/s.
        (json!({"sound_speed_m_s": 150}), "sound_speed_m_s"),
        (json!({"sound_speed_m_s": 50000}), "sound_speed_m_s"),
        (json!({"ground_alt_m": 2e5}), "ground_alt_m"),
    ] {
        let r = st.request(
            "PUT",
            "/v1/config",
            &[("Content-Type", "application/json")],
            body.to_string().as_bytes(),
        );
        assert_eq!(r.status, 400, "{body}");
        assert_eq!(r.json()["field"], field, "{body}");
    }
    let r = st.request(
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        b"{\"methd\": \"ml\"}",
    );
    assert_eq!(r.status, 400);
    st.stop();
}

#[test]
fn the_openapi_document_lists_every_path() {
    let st = in_memory(|_| {});
    let d = st.get("/v1/openapi.json").json();
    for p in [
        "/v1/reports",
        "/v1/tracks",
        "/v1/sensors",
        "/v1/sensors/{id}",
        "/v1/sensors.geojson",
        "/v1/sensors.kml",
        "/v1/events",
        "/v1/config",
        "/healthz",
    ] {
        assert!(d["paths"].get(p).is_some(), "{p} missing");
    }
    assert!(d["components"]["schemas"].get("ReportIn").is_some());
    st.stop();
}

/// Every method and loss senloc-app names: the `match` stops compiling when one is added,
/// so a new name cannot miss the schema's check.
fn every_method_and_loss() -> Vec<(
    senloc_app::settings::MethodName,
    senloc_app::settings::LossName,
)> {
    use senloc_app::settings::{LossName as L, MethodName as M};
    let methods = [M::Ml, M::Classic];
    let losses = [L::L2, L::Huber, L::Andrews, L::Cauchy];
    for m in methods {
        match m {
            M::Ml | M::Classic => {}
        }
    }
    for l in losses {
        match l {
            L::L2 | L::Huber | L::Andrews | L::Cauchy => {}
        }
    }
    methods
        .iter()
        .flat_map(|&m| losses.iter().map(move |&l| (m, l)))
        .collect()
}

/// Whether a schema's `type` (one name or a list) names `t`.
fn has_type(schema: &serde_json::Value, t: &str) -> bool {
    match &schema["type"] {
        serde_json::Value::String(s) => s == t,
        serde_json::Value::Array(a) => a.iter().any(|x| x == t),
        _ => false,
    }
}

/// The station's `ConfigSchema` is a picture of senloc-app's `FieldSettings` kept apart for
/// utoipa (see `config.rs`): the OpenAPI document must say what the type does, key by key.
#[test]
fn the_settings_schema_says_what_field_settings_serialise() {
    let st = in_memory(|_| {});
    let d = st.get("/v1/openapi.json").json();
    st.stop();
    let schemas = &d["components"]["schemas"];
    let config = &schemas["StationConfig"];
    let props = config["properties"]
        .as_object()
        .expect("a StationConfig schema");
    // `{}` is the default settings: no key may be required.
    let empty: senloc_app::FieldSettings = serde_json::from_str("{}").unwrap();
    assert_eq!(empty, senloc_app::FieldSettings::default());
    assert!(
        config["required"].as_array().is_none_or(Vec::is_empty),
        "{config:#}"
    );
    assert_eq!(
        config["additionalProperties"],
        json!(false),
        "unknown keys are refused"
    );
    let mut values = vec![senloc_app::FieldSettings::default()];
    for (method, loss) in every_method_and_loss() {
        values.push(senloc_app::FieldSettings {
            sound_speed_m_s: Some(330.0),
            temperature_c: Some(10.0),
            origin: Some([45.0, 7.0]),
            ground_alt_m: Some(200.0),
            method,
            loss,
            bias_deg: Some(2.0),
            estimate_wind: method == senloc_app::settings::MethodName::Ml,
        });
    }
    let mut seen = std::collections::BTreeSet::new();
    for settings in &values {
        let v = serde_json::to_value(settings).unwrap();
        for (key, value) in v.as_object().unwrap() {
            seen.insert(key.clone());
            let p = props
                .get(key)
                .unwrap_or_else(|| panic!("{key} is not in the schema"));
            match value {
                serde_json::Value::Number(_) => assert!(has_type(p, "number"), "{key}: {p}"),
                serde_json::Value::Bool(_) => assert!(has_type(p, "boolean"), "{key}: {p}"),
                serde_json::Value::Array(a) => {
                    assert!(has_type(p, "array"), "{key}: {p}");
                    for x in a {
                        assert!(
                            x.is_number() && has_type(&p["items"], "number"),
                            "{key}: {p}"
                        );
                    }
                }
                serde_json::Value::String(name) => {
                    // A name: one of the schema's enum, through its reference.
                    let r = p["oneOf"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .chain([p])
                        .find_map(|x| x["$ref"].as_str())
                        .unwrap_or_else(|| panic!("{key}: no reference to its names: {p}"));
                    let target = &schemas[r.trim_start_matches("#/components/schemas/")];
                    let names = target["enum"].as_array().expect("an enum");
                    assert!(
                        names.iter().any(|n| n == name),
                        "{key}: {name} not in {target}"
                    );
                    // And every name of the schema is one the type takes.
                    for n in names {
                        let one: senloc_app::FieldSettings =
                            serde_json::from_value(json!({ key: n }))
                                .unwrap_or_else(|e| panic!("{key}: {n}: {e}"));
                        assert_eq!(serde_json::to_value(one).unwrap()[key], *n);
                    }
                }
                other => panic!("{key}: a value of a kind the test knows not: {other}"),
            }
        }
    }
    // No more keys than the type has, and null where the type takes null, only there.
    let mut keys: Vec<&String> = props.keys().collect();
    keys.sort();
    assert_eq!(keys, seen.iter().collect::<Vec<_>>());
    for (key, p) in props {
        let says_null = has_type(p, "null")
            || p["oneOf"]
                .as_array()
                .is_some_and(|o| o.iter().any(|x| has_type(x, "null")));
        let takes_null =
            serde_json::from_value::<senloc_app::FieldSettings>(json!({ key: null })).is_ok();
        assert_eq!(
            says_null, takes_null,
            "{key}: null in the schema and the type: {p}"
        );
    }
    // The words too: each description is the type's doc comment of that field.
    let source = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../senloc-app/src/settings.rs"),
    )
    .unwrap();
    for (key, p) in props {
        let text = p["description"]
            .as_str()
            .or_else(|| {
                p["oneOf"]
                    .as_array()?
                    .iter()
                    .find_map(|x| x["description"].as_str())
            })
            .unwrap_or_else(|| panic!("{key} has no description"));
        let doc: String = text.lines().map(|l| format!("    /// {l}\n")).collect();
        assert!(
            source.contains(&doc),
            "{key}: the schema says {text:?}, not FieldSettings' doc comment"
        );
    }
}

#[test]
fn geojson_needs_an_origin_and_has_the_sensors_with_one() {
    let st = in_memory(|_| {});
    st.post_json("/v1/tracks", &track_json(&track()));
    st.post_json("/v1/reports", &reports_json(&reports()));
    st.wait_for(|d| crate::common::n_located(d) == 3);
    // Local metres without an origin: no place on the earth.
    assert_eq!(st.get("/v1/sensors.geojson").status, 409);
    let r = st.request(
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        b"{\"origin\": [45.07, 7.68]}",
    );
    assert_eq!(r.status, 200);
    st.wait_for(|d| {
        d["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["lat"].is_number())
    });
    let g = st.get("/v1/sensors.geojson?rays=true").json();
    assert_eq!(g["type"], "FeatureCollection");
    let k = st.get("/v1/sensors.kml");
    assert_eq!(k.status, 200);
    assert!(String::from_utf8_lossy(&k.body).contains("<kml"));
    let m = st.get("/v1/map").json();
    assert_eq!(m["sensors"].as_array().unwrap().len(), 3);
    assert_eq!(m["tracks"].as_array().unwrap().len(), 1);
    st.stop();
}

#[test]
fn a_full_database_gives_503_and_keeps_what_it_acknowledged() {
    // A quota of 64 pages (256 KiB) stands for a full disk: SQLite fails the same way.
    let st = in_memory(|o| o.max_db_pages = Some(64));
    let mut acked = 0usize;
    let mut refused = None;
    for k in 0..200 {
        let rows: Vec<(String, f64, f64)> = (0..500)
            .map(|i| (format!("S{}", i % 7), f64::from(k * 500 + i), 10.0))
            .collect();
        let r = st.post_json("/v1/reports", &reports_json(&rows));
        match r.status {
            200 => acked += r.json()["new"].as_u64().unwrap() as usize,
            503 => {
                refused = Some(r.json());
                break;
            }
            s => panic!("status {s}"),
        }
    }
    let e = refused.expect("the quota was reached");
    assert_eq!(e["code"], "unavailable");
    assert!(e["error"].as_str().unwrap().contains("full"), "{e}");
    let db = st.db();
    let _dir = st.stop();
    let c = senloc_station::db::open(&db).unwrap();
    assert_eq!(
        senloc_station::db::reports_after(&c, 0, 1_000_000)
            .unwrap()
            .len(),
        acked
    );
}

#[test]
fn a_read_only_database_gives_503_and_writes_nothing() {
    // The writer opens the file as SQLite opens one it may not write (the tests run as
    // root, for whom a file's mode forbids nothing).
    let st = in_memory(|o| o.read_only_db = true);
    let rows: Vec<(String, f64, f64)> = (0..20)
        .map(|i| (format!("S{}", i % 3), f64::from(i), 10.0))
        .collect();
    let r = st.post_json("/v1/reports", &reports_json(&rows));
    assert_eq!(r.status, 503, "{}", String::from_utf8_lossy(&r.body));
    let e = r.json();
    assert_eq!(e["code"], "unavailable");
    assert!(e["error"].as_str().unwrap().contains("read-only"), "{e}");
    let t = st.post_json("/v1/tracks", &track_json(&track()));
    assert_eq!(t.status, 503, "{}", String::from_utf8_lossy(&t.body));
    assert!(t.json()["error"].as_str().unwrap().contains("read-only"));
    // Reads go on.
    assert_eq!(st.get("/healthz").status, 200);
    let db = st.db();
    let _dir = st.stop();
    let c = senloc_station::db::open(&db).unwrap();
    assert!(
        senloc_station::db::reports_after(&c, 0, 10)
            .unwrap()
            .is_empty()
    );
    assert!(
        senloc_station::db::points_after(&c, 0, 10)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn a_report_contradicting_one_stored_is_refused_with_409_and_a_resend_is_a_duplicate() {
    let st = in_memory(|_| {});
    let one = json!({"reports": [report(json!(10.0))]});
    let r = st.post_json("/v1/reports", &one);
    assert_eq!(r.status, 200);
    // The same report again: a duplicate.
    let r = st.post_json("/v1/reports", &one);
    assert_eq!(r.status, 200);
    assert_eq!(
        (r.json()["new"].as_u64(), r.json()["duplicate"].as_u64()),
        (Some(0), Some(1))
    );
    // Another bearing at the same sensor, target and time: 409, and the batch's new report
    // is not stored either.
    let mut other = report(json!(11.0));
    other["time"] = json!(1.0);
    let mut fresh = report(json!(12.0));
    fresh["time"] = json!(2.0);
    let r = st.post_json("/v1/reports", &json!({"reports": [fresh, other]}));
    assert_eq!(r.status, 409, "{}", String::from_utf8_lossy(&r.body));
    let e = r.json();
    assert_eq!(e["code"], "conflict");
    assert_eq!(e["row"], 1, "{e}");
    assert!(e["error"].as_str().unwrap().contains("bearing 10"), "{e}");
    // Within one batch too.
    let mut a = report(json!(20.0));
    a["time"] = json!(5.0);
    let mut b = report(json!(21.0));
    b["time"] = json!(5.0);
    let r = st.post_json("/v1/reports", &json!({"reports": [a.clone(), b]}));
    assert_eq!(r.status, 409);
    // Both rows named: the earlier one of the batch, and the one refused.
    let e = r.json();
    assert_eq!(e["row"], 1, "{e}");
    let text = e["error"].as_str().unwrap();
    assert!(
        text.contains("row 0 of this batch has bearing 20")
            && text.contains("row 1 has bearing 21"),
        "{e}"
    );
    // Against a stored one, the message says so.
    assert!(
        st.post_json("/v1/reports", &json!({"reports": [report(json!(13.0))]}))
            .json()["error"]
            .as_str()
            .unwrap()
            .contains("a report stored before has bearing 10, weight 1, row 0 has bearing 13"),
    );
    // The field named is the one that differs.
    let e = st
        .post_json("/v1/reports", &json!({"reports": [report(json!(13.0))]}))
        .json();
    assert_eq!(e["field"], "bearing", "{e}");
    for (field, value) in [
        ("weight", json!(0.5)),
        ("sigma", json!(2.0)),
        ("snr", json!(9.0)),
    ] {
        let mut same_bearing = report(json!(10.0));
        same_bearing[field] = value;
        let e = st.post_json("/v1/reports", &json!({"reports": [same_bearing]}));
        assert_eq!(e.status, 409, "{field}");
        assert_eq!(e.json()["field"], field, "{}", e.json());
    }
    // The same row twice in one batch is one report and a duplicate, never a conflict.
    let mut c = a.clone();
    c["time"] = json!(6.0);
    let r = st.post_json("/v1/reports", &json!({"reports": [c.clone(), c]}));
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(
        (r.json()["new"].as_u64(), r.json()["duplicate"].as_u64()),
        (Some(1), Some(1))
    );
    let dir = st.stop();
    let c = senloc_station::db::open(&dir.path().join("station.sqlite")).unwrap();
    let stored = senloc_station::db::reports_after(&c, 0, 100).unwrap();
    assert_eq!(
        stored.len(),
        2,
        "only the first report, and the one sent twice"
    );
}

#[test]
fn a_track_point_moved_at_a_stored_time_is_refused_with_409() {
    let st = in_memory(|_| {});
    let pts = [(0.0, 0.0, 0.0, 200.0), (1.0, 50.0, 0.0, 200.0)];
    assert_eq!(st.post_json("/v1/tracks", &track_json(&pts)).status, 200);
    let r = st.post_json("/v1/tracks", &track_json(&pts));
    assert_eq!(r.status, 200);
    assert_eq!(r.json()["duplicate"], 2);
    let moved = [(1.0, 60.0, 0.0, 200.0), (2.0, 100.0, 0.0, 200.0)];
    let r = st.post_json("/v1/tracks", &track_json(&moved));
    assert_eq!(r.status, 409, "{}", String::from_utf8_lossy(&r.body));
    let e = r.json();
    assert_eq!(
        (e["code"].as_str(), e["row"].as_u64()),
        (Some("conflict"), Some(0))
    );
    assert!(
        e["error"]
            .as_str()
            .unwrap()
            .contains("a point stored before is at x 50, y 0, z 200, row 0 at x 60"),
        "{e}"
    );
    // Within one batch: both rows named.
    let twice = [(7.0, 1.0, 0.0, 200.0), (7.0, 2.0, 0.0, 200.0)];
    let r = st.post_json("/v1/tracks", &track_json(&twice));
    assert_eq!(r.status, 409);
    let e = r.json();
    assert!(
        e["error"]
            .as_str()
            .unwrap()
            .contains("row 0 of this batch is at x 1, y 0, z 200, row 1 at x 2"),
        "{e}"
    );
    let dir = st.stop();
    let c = senloc_station::db::open(&dir.path().join("station.sqlite")).unwrap();
    assert_eq!(
        senloc_station::db::points_after(&c, 0, 100).unwrap().len(),
        2
    );
}

#[test]
fn held_warnings_are_served_in_the_stations_words() {
    use senloc_core::reliability::Unreliable;
    use senloc_core::warning::Warning;
    use senloc_io::{Note, SensorResult, Status};
    use senloc_station::state::{Outcome, SensorState, View};
    // The record as the solver holds it: typed, as the pipeline gave it.
    let wild = Warning::WildBearings {
        n: 2,
        of: 50,
        worst_sd: 9.4,
    };
    let record = SensorResult {
        id: "S".into(),
        status: Status::Unreliable,
        warnings: vec![Note::Typed(wild)],
        status_reasons: vec![Note::Typed(Unreliable::FewNoiseDof { dof: 1 })],
        ..SensorResult::default()
    };
    let mut view = View::default();
    view.sensors.insert(
        "S".into(),
        SensorState {
            seq: 1,
            solved_ms: 0,
            config: Default::default(),
            settings_version: 1,
            outcome: Outcome::Located(Box::new(record)),
            residuals: Default::default(),
            gis: None,
            rays: Vec::new(),
            n_waiting: 0,
        },
    );
    let doc = senloc_station::api::sensors_doc(&view);
    let s = &doc["sensors"][0];
    assert_eq!(
        s["warnings"],
        json!([
            "2 of 50 bearings lie more than 4 standard deviations from the fit (the worst 9): \
             wild bearings pull a least-squares answer; a robust loss resists them (PUT \
             /v1/config with loss huber or andrews)"
        ])
    );
    assert_eq!(
        s["status_reasons"],
        json!([
            "only 1 degree(s) of freedom are left to estimate the bearing noise (at least 2 \
             are needed for it to mean something): give the bearing noise, or more reports (a \
             sigma in each report gives the noise)"
        ])
    );
}

#[test]
fn every_error_is_json_a_405_and_a_bad_query_too() {
    let st = in_memory(|_| {});
    // A path that takes other methods: 405, JSON, the methods it takes in Allow.
    let r = st.request("DELETE", "/v1/reports", &[], b"");
    assert_eq!(r.status, 405);
    let e = r.json();
    assert_eq!(e["code"], "method_not_allowed", "{e}");
    assert!(e["error"].as_str().unwrap().contains("DELETE"), "{e}");
    assert!(
        r.headers.to_ascii_lowercase().contains("allow: post"),
        "{}",
        r.headers
    );
    let r = st.request("POST", "/v1/sensors", &[], b"");
    assert_eq!(
        (r.status, r.json()["code"].as_str()),
        (405, Some("method_not_allowed"))
    );
    // A query parameter of the wrong type: 400, JSON, the parameter named.
    let r = st.get("/v1/sensors.geojson?rays=maybe");
    assert_eq!(r.status, 400);
    let e = r.json();
    assert_eq!(
        (e["code"].as_str(), e["field"].as_str()),
        (Some("bad_query"), Some("rays")),
        "{e}"
    );
    let r = st.get("/v1/sensors.kml?rays=2");
    assert_eq!(
        (r.status, r.json()["code"].as_str()),
        (400, Some("bad_query"))
    );
    // A path parameter that is not UTF-8 once decoded.
    let r = st.get("/v1/sensors/%FF");
    assert_eq!(r.status, 400);
    let e = r.json();
    assert_eq!(
        (e["code"].as_str(), e["field"].as_str()),
        (Some("bad_path"), Some("id")),
        "{e}"
    );
    st.stop();
}

#[test]
fn a_body_declared_too_large_is_refused_before_it_is_read() {
    let st = in_memory(|_| {});
    // The header alone decides: the few bytes sent are never looked at.
    let len = (100u64 << 20).to_string();
    for (method, path) in [
        ("POST", "/v1/reports"),
        ("POST", "/v1/tracks"),
        ("PUT", "/v1/config"),
    ] {
        let r = st.request(
            method,
            path,
            &[
                ("Content-Type", "application/json"),
                ("Content-Length", &len),
            ],
            b"{}",
        );
        assert_eq!(r.status, 413, "{method} {path}");
        let e = r.json();
        assert_eq!(e["code"], "too_large");
        assert!(e["error"].as_str().unwrap().contains("100 MiB"), "{e}");
    }
    st.stop();
    // Over a socket: a client that declares 100 MB and sends none of it is answered at once.
    let running = crate::common::start(|_| {});
    let mut s = std::net::TcpStream::connect(running.addr).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .unwrap();
    use std::io::{Read, Write};
    write!(
        s,
        "POST /v1/reports HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {len}\r\n\r\n"
    )
    .unwrap();
    let mut buf = [0u8; 4096];
    let n = s.read(&mut buf).expect("an answer before the body");
    let head = String::from_utf8_lossy(&buf[..n]);
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    assert!(head.contains("too_large"), "{head}");
}

#[test]
fn an_absurd_number_is_written_short() {
    let st = in_memory(|_| {});
    let absurd = [
        ("/v1/reports", json!({"reports": [report(json!(-1e308))]})),
        (
            "/v1/reports",
            json!({"reports": [{"sensor": "S", "time": -1e308, "bearing": 1}]}),
        ),
        (
            "/v1/reports",
            json!({"reports": [{"sensor": "S", "time": 1, "bearing": 1, "weight": 1e308}]}),
        ),
        (
            "/v1/tracks",
            json!({"target": "T", "points": [{"time": 1, "x": -1e308, "y": 0}]}),
        ),
    ];
    for (path, body) in absurd {
        let r = st.post_json(path, &body);
        assert_eq!(r.status, 400, "{body}");
        let text = r.json()["error"].as_str().unwrap().to_string();
        assert!(text.contains("e308") && text.len() < 300, "{text}");
    }
    st.stop();
}

#[test]
fn settings_have_a_version_kept_across_a_restart() {
    let st = in_memory(|_| {});
    assert_eq!(st.get("/v1/sensors").json()["settings_version"], 1);
    let put = |st: &InMemory, body: serde_json::Value| {
        st.request(
            "PUT",
            "/v1/config",
            &[("Content-Type", "application/json")],
            body.to_string().as_bytes(),
        )
    };
    let r = put(&st, json!({"bias_deg": 2.0, "loss": "huber"}));
    assert_eq!(r.status, 200);
    let a = r.json();
    assert_eq!(a["settings_version"], 2, "{a}");
    assert_eq!(a["config"]["bias_deg"], 2.0);
    assert_eq!(a["config"]["loss"], "huber");
    // A PUT replaces them all: the bias left out goes back to its default (estimated).
    let a = put(&st, json!({"temperature_c": 20.0})).json();
    assert_eq!(a["settings_version"], 3);
    assert!(a["config"].get("bias_deg").is_none(), "{a}");
    assert_eq!(a["config"]["loss"], "l2", "{a}");
    assert_eq!(st.get("/v1/config").json(), a["config"]);
    // A bad one stores nothing, and the version stays.
    assert_eq!(put(&st, json!({"temperature_c": 500})).status, 400);
    assert_eq!(st.get("/v1/sensors").json()["settings_version"], 3);
    assert_eq!(st.get("/v1/map").json()["settings_version"], 3);
    let dir = st.stop();
    let st = crate::common::in_memory_in(dir, |_| {});
    assert_eq!(st.get("/v1/sensors").json()["settings_version"], 3);
    assert_eq!(st.get("/v1/config").json()["temperature_c"], 20.0);
    assert_eq!(put(&st, json!({})).json()["settings_version"], 4);
    st.stop();
}

#[test]
fn an_estimate_solved_with_older_settings_says_it_is_resolving() {
    let st = in_memory(|_| {});
    st.post_json("/v1/tracks", &track_json(&track()));
    st.post_json("/v1/reports", &reports_json(&reports()));
    let d = st.wait_for(|d| crate::common::n_located(d) == 3);
    for s in d["sensors"].as_array().unwrap() {
        assert_eq!(
            (s["settings_version"].as_u64(), s["resolving"].as_bool()),
            (Some(1), Some(false)),
            "{s}"
        );
        assert!(s.get("resolving_reason").is_none());
    }
    let r = st.request(
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        b"{\"temperature_c\": 25}",
    );
    assert_eq!(r.json()["settings_version"], 2);
    // Each sensor is resolving or solved anew, never an old estimate said to be current;
    // in the end every one is solved with version 2.
    let d = st.wait_for(|d| {
        d["sensors"].as_array().unwrap().iter().all(|s| {
            let v = s["settings_version"].as_u64().unwrap();
            assert_eq!(s["resolving"].as_bool(), Some(v < 2), "{s}");
            if v < 2 {
                assert!(
                    s["resolving_reason"]
                        .as_str()
                        .unwrap()
                        .contains("version 2"),
                    "{s}"
                );
            }
            v == 2 && s["station"]["config"]["temperature_c"] == 25.0
        })
    });
    assert_eq!(d["settings_version"], 2);
    let one = st.get("/v1/sensors/A").json();
    assert_eq!(
        (one["settings_version"].as_u64(), one["resolving"].as_bool()),
        (Some(2), Some(false))
    );
    // The history names the version of each past estimate: the latest's is stored a
    // pass after it is shown, the first ones were solved with version 1.
    let mut history = Vec::new();
    for _ in 0..200 {
        history = st.get("/v1/sensors/A").json()["history"]
            .as_array()
            .unwrap()
            .clone();
        if history.first().is_some_and(|h| h["settings_version"] == 2) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let versions: Vec<u64> = history
        .iter()
        .map(|h| h["settings_version"].as_u64().expect("a version"))
        .collect();
    assert_eq!(versions.first(), Some(&2), "{history:?}");
    assert_eq!(versions.last(), Some(&1), "{history:?}");
    assert!(
        versions.windows(2).all(|w| w[0] >= w[1]),
        "newest first: {versions:?}"
    );
    for h in &history {
        let v = h["settings_version"].as_u64().unwrap();
        let t = h["config"]["temperature_c"].as_f64();
        // Version 2 is the PUT's 25 C; version 1 the default (none given).
        assert_eq!(v == 2, t == Some(25.0), "{h}");
    }
    let m = st.get("/v1/map").json();
    assert!(
        m["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["resolving"] == false)
    );
    st.stop();
}

#[test]
fn the_api_and_the_map_say_resolving_from_the_versions() {
    use senloc_io::{SensorResult, Status};
    use senloc_station::state::{Outcome, SensorState, View};
    let state = |version| SensorState {
        seq: 1,
        solved_ms: 0,
        config: Default::default(),
        settings_version: version,
        outcome: Outcome::Located(Box::new(SensorResult {
            id: "S".into(),
            status: Status::Located,
            ..SensorResult::default()
        })),
        residuals: Default::default(),
        rays: Vec::new(),
        n_waiting: 0,
        gis: None,
    };
    let mut view = View {
        settings_version: 3,
        ..View::default()
    };
    view.sensors.insert("OLD".into(), state(2));
    view.sensors.insert("NEW".into(), state(3));
    let doc = senloc_station::api::sensors_doc(&view);
    let by: std::collections::BTreeMap<&str, &serde_json::Value> = doc["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["NEW", "OLD"])
        .map(|(s, id)| (id, s))
        .collect();
    assert_eq!(by["OLD"]["resolving"], true);
    assert_eq!(by["OLD"]["settings_version"], 2);
    assert!(
        by["OLD"]["resolving_reason"]
            .as_str()
            .unwrap()
            .contains("version 3")
    );
    assert_eq!(by["NEW"]["resolving"], false);
    assert_eq!(doc["settings_version"], 3);
    // The map page greys such a sensor and labels it.
    let page = senloc_station::map::PAGE;
    assert!(page.contains("if (s.resolving || newer) return \"resolving\";"));
    assert!(page.contains("resolving: \"#999\""));
}

#[test]
fn the_events_name_the_version_and_a_put_says_each_old_estimate_is_resolving() {
    use std::io::{BufRead, Write};
    let st = crate::common::start(|_| {});
    crate::http::post_json(st.addr, "/v1/tracks", &track_json(&track()));
    crate::http::post_json(st.addr, "/v1/reports", &reports_json(&reports()));
    crate::common::wait_for(st.addr, |d| crate::common::n_located(d) == 3);
    let mut s = std::net::TcpStream::connect(st.addr).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    write!(
        s,
        "GET /v1/events HTTP/1.1\r\nHost: x\r\nAccept: text/event-stream\r\n\r\n"
    )
    .unwrap();
    let mut r = std::io::BufReader::new(s);
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert!(line.contains("200"), "{line}");
    let put = crate::http::request(
        st.addr,
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        b"{\"temperature_c\": 25}",
    );
    assert_eq!(put.status, 200);
    // Each sensor's estimate first said to be resolving (version 1), then solved anew
    // (version 2, not resolving).
    let mut resolving = std::collections::BTreeSet::new();
    let mut fresh = std::collections::BTreeSet::new();
    for _ in 0..2000 {
        line.clear();
        if r.read_line(&mut line).unwrap_or(0) == 0 || fresh.len() == 3 {
            break;
        }
        let Some(data) = line.strip_prefix("data: ") else {
            continue;
        };
        let e: serde_json::Value = serde_json::from_str(data.trim()).unwrap();
        let id = e["sensor"].as_str().unwrap().to_string();
        match (e["settings_version"].as_u64(), e["resolving"].as_bool()) {
            (Some(1), Some(true)) => {
                assert!(
                    !fresh.contains(&id),
                    "{e}: resolving after its new estimate"
                );
                resolving.insert(id);
            }
            (Some(2), Some(false)) => {
                fresh.insert(id);
            }
            _ => panic!("an event that names no version, or the wrong one: {e}"),
        }
    }
    assert_eq!(resolving.len(), 3, "{resolving:?}");
    assert_eq!(fresh.len(), 3, "{fresh:?}");
    drop(r);
    st.stop();
}

/// An MBTiles file of `tiles` (zoom, column, TMS row, bytes) and `format`.
fn mbtiles_file(dir: &std::path::Path, tiles: &[(u32, u32, u32, &[u8])]) -> std::path::PathBuf {
    let p = dir.join("base.mbtiles");
    let c = rusqlite::Connection::open(&p).unwrap();
    c.execute_batch(
        "CREATE TABLE metadata (name TEXT, value TEXT);
         CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER,
                             tile_data BLOB);
         INSERT INTO metadata VALUES ('format', 'png'), ('name', 'field');",
    )
    .unwrap();
    for (z, x, row, b) in tiles {
        c.execute(
            "INSERT INTO tiles VALUES (?1, ?2, ?3, ?4)",
            rusqlite::params![z, x, row, b],
        )
        .unwrap();
    }
    p
}

#[test]
fn mbtiles_tiles_are_served_in_xyz_numbering_and_every_refusal_is_json() {
    let dir = tempfile::tempdir().unwrap();
    // At zoom 2 the XYZ row 0 (the north) is the file's TMS row 3.
    let file = mbtiles_file(dir.path(), &[(2, 1, 3, b"north"), (2, 1, 0, b"south")]);
    let st = in_memory(|o| o.mbtiles = Some(file.clone()));
    let r = st.get("/v1/tiles/2/1/0.png");
    assert_eq!(r.status, 200);
    assert_eq!(r.body, b"north");
    assert!(
        r.headers.contains("content-type: image/png"),
        "{}",
        r.headers
    );
    assert_eq!(st.get("/v1/tiles/2/1/3").body, b"south");
    for (path, status, code) in [
        ("/v1/tiles/2/2/2", 404, "not_found"),
        ("/v1/tiles/2/4/0", 400, "bad_path"),
        ("/v1/tiles/99/0/0", 400, "bad_path"),
        ("/v1/tiles/a/0/0", 400, "bad_path"),
        ("/v1/tiles/2/-1/0", 400, "bad_path"),
        ("/v1/tiles/2/99999999999999999999999/0", 400, "bad_path"),
    ] {
        let r = st.get(path);
        assert_eq!(r.status, status, "{path}");
        assert_eq!(r.json()["code"], code, "{path}");
    }
    let m = st.get("/v1/map").json();
    assert_eq!(m["tiles"], "/v1/tiles/{z}/{x}/{y}");
    assert_eq!(m["base_layer"]["max_zoom"], 2);
    assert_eq!(m["base_layer"]["name"], "field");
    st.stop();
    // Without --mbtiles there are none, in JSON.
    let st = in_memory(|_| {});
    let r = st.get("/v1/tiles/0/0/0");
    assert_eq!(
        (r.status, r.json()["code"].as_str()),
        (404, Some("not_found"))
    );
    assert!(st.get("/v1/map").json()["base_layer"].is_null());
    st.stop();
}

#[test]
fn a_file_that_cannot_serve_tiles_stops_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc_station::StationOptions {
        db: dir.path().join("s.sqlite"),
        mbtiles: Some(dir.path().join("missing.mbtiles")),
        ..senloc_station::StationOptions::new()
    };
    let e = senloc_station::Engine::start(&o).err().expect("refused");
    assert!(e.to_string().contains("no such file"), "{e}");
}

#[test]
fn the_page_its_files_and_icon_are_served_from_the_binary() {
    let st = in_memory(|_| {});
    let page = st.get("/");
    let text = String::from_utf8_lossy(&page.body).to_string();
    assert!(text.contains("/assets/leaflet.js") && text.contains("/favicon.ico"));
    let js = st.get("/assets/leaflet.js");
    assert_eq!(js.status, 200);
    assert!(js.headers.contains("text/javascript"));
    assert!(String::from_utf8_lossy(&js.body).contains("version=\"1.9.4\""));
    let lic = st.get("/assets/leaflet-LICENSE.txt");
    assert!(String::from_utf8_lossy(&lic.body).contains("Volodymyr Agafonkin"));
    let icon = st.get("/favicon.ico");
    assert_eq!(icon.status, 200);
    assert!(icon.headers.contains("image/svg+xml"));
    let r = st.get("/assets/nothing.js");
    assert_eq!(
        (r.status, r.json()["code"].as_str()),
        (404, Some("not_found"))
    );
    st.stop();
}

#[test]
fn the_map_tells_ages_tracks_and_whether_geojson_is_served() {
    let st = in_memory(|_| {});
    let m = st.get("/v1/map").json();
    // An empty station: nothing newest, nothing to export.
    assert!(m["newest_received_ms"].is_null() && m["newest_solved_ms"].is_null());
    assert_eq!(m["geojson"], false);
    st.post_json("/v1/tracks", &track_json(&track()));
    let before = m["now_ms"].as_i64().unwrap();
    st.post_json("/v1/reports", &reports_json(&reports()));
    st.wait_for(|d| n_located(d) == 3);
    let m = st.get("/v1/map").json();
    let received = m["newest_received_ms"].as_i64().unwrap();
    let solved = m["newest_solved_ms"].as_i64().unwrap();
    // The reports were stored after the empty answer, and solved after they were stored.
    assert!(
        before <= received && received <= solved,
        "{before} {received} {solved}"
    );
    assert!(solved <= m["now_ms"].as_i64().unwrap());
    for s in m["sensors"].as_array().unwrap() {
        assert_eq!(s["received_ms"].as_i64(), Some(received), "{s}");
        assert!(s["n_skipped"].is_u64() && s["sd_x"].is_number(), "{s}");
    }
    // The track's last fix is its last point, and its heading its direction (common's
    // track runs along x).
    let t = track();
    let (lt, lx, ly, _) = t[t.len() - 1];
    let last = &m["tracks"][0]["last"];
    assert_eq!(last["time"].as_f64(), Some(lt));
    assert_eq!(
        (last["x"].as_f64(), last["y"].as_f64()),
        (Some(lx), Some(ly))
    );
    let (_, px, py, _) = t[t.len() - 2];
    let heading = (lx - px).atan2(ly - py).to_degrees().rem_euclid(360.0);
    assert!((last["heading_deg"].as_f64().unwrap() - heading).abs() < 1e-9);
    assert_eq!(last["n_points"].as_u64(), Some(t.len() as u64));
    st.stop();
}
