//! The live paths of targets nobody logged (`GET /v1/paths`, `/v1/paths.geojson`): a
//! station fed a GPS-logged pass that locates its field, and reports of a second target
//! with no track, made by an independent forward model (the emission time by fixed point,
//! the bearing from the truth plus the sensor's bias), gives that target's path within
//! its 95% ellipses of the truth; reports older than the window are not tracked; a field
//! with fewer than two located sensors is an empty answer with the reason. Through the
//! router in memory.

use crate::common::{InMemory, in_memory, n_located};
use serde_json::json;

/// The sensors of `common::reports` and their bias (degrees).
const SENSORS: [(&str, f64, f64); 3] = [
    ("A", 500.0, 300.0),
    ("B", -300.0, -600.0),
    ("C", 1000.0, 800.0),
];
const BIAS_DEG: f64 = 2.0;

/// The untracked vehicle: east along y = 200 at 10 m/s from x = -300 at t = 0, on the
/// ground.
fn at(t: f64) -> (f64, f64) {
    (-300.0 + 10.0 * t, 200.0)
}

/// The station's speed of sound with its default settings.
fn c() -> f64 {
    senloc_app::settings::sound_speed_of(None, None)
}

/// Each sensor's report of `target` every second of reception in `times`, the emission
/// time by fixed point (the vehicle is far slower than sound), the bearing exact plus the
/// bias.
fn vehicle_reports(target: &str, times: std::ops::RangeInclusive<i32>) -> serde_json::Value {
    let mut rows = Vec::new();
    for k in times {
        for (i, (id, x, y)) in SENSORS.iter().enumerate() {
            let t = f64::from(k) + 0.01 * i as f64;
            let mut tau = t;
            for _ in 0..60 {
                let p = at(tau);
                tau = t - (p.0 - x).hypot(p.1 - y) / c();
            }
            let p = at(tau);
            let b = ((p.0 - x).atan2(p.1 - y).to_degrees() + BIAS_DEG).rem_euclid(360.0);
            rows.push(json!({"sensor": id, "target": target, "time": t, "bearing": b}));
        }
    }
    json!({ "reports": rows })
}

/// The logged pass that locates the field: east along y = 0 at 50 m/s on the ground, one
/// fix a second from -40 s to 40 s, and each sensor's report every second by the same
/// forward model, with a small deterministic noise (so the bearing noise is estimated).
fn logged_pass(st: &InMemory) {
    let points: Vec<serde_json::Value> = (-40..=40)
        .map(|i| json!({"time": i, "x": 50.0 * f64::from(i), "y": 0.0, "z": 0.0}))
        .collect();
    let r = st.post_json("/v1/tracks", &json!({"target": "T1", "points": points}));
    assert_eq!(r.status, 200);
    let mut rows = Vec::new();
    for k in -38..=38 {
        for (j, (id, x, y)) in SENSORS.iter().enumerate() {
            let t = f64::from(k) + 0.01 * j as f64;
            let mut tau = t;
            for _ in 0..60 {
                tau = t - (50.0 * tau - x).hypot(*y) / c();
            }
            let noise = 0.05 * (7.3 * f64::from(k) + j as f64).sin();
            let b = (50.0 * tau - x).atan2(-y).to_degrees() + BIAS_DEG + noise;
            rows.push(
                json!({"sensor": id, "target": "T1", "time": t, "bearing": b.rem_euclid(360.0)}),
            );
        }
    }
    assert_eq!(
        st.post_json("/v1/reports", &json!({"reports": rows}))
            .status,
        200
    );
}

/// Waits (bounded) until `ok` holds of `GET /v1/paths`.
fn wait_paths(st: &InMemory, ok: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
    let mut last = serde_json::Value::Null;
    for _ in 0..1200 {
        let d = st.get("/v1/paths").json();
        if ok(&d) {
            return d;
        }
        last = d;
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    panic!("the paths did not come: {last:#}");
}

#[test]
fn an_untracked_target_is_tracked_within_its_ellipses() {
    let st = in_memory(|_| {});
    logged_pass(&st);
    st.wait_for(|d| n_located(d) == 3);
    // The vehicle, heard from 0 to 60 s; and an old target heard long before the window.
    assert_eq!(
        st.post_json("/v1/reports", &vehicle_reports("V", 0..=60))
            .status,
        200
    );
    assert_eq!(
        st.post_json("/v1/reports", &vehicle_reports("OLD", -420..=-400))
            .status,
        200
    );
    let d = wait_paths(&st, |d| {
        d["paths"].as_array().is_some_and(|p| {
            p.iter()
                .any(|p| p["target"] == "V" && p["points"].as_array().is_some_and(|v| v.len() > 10))
        }) && d["n_sensors"] == 3
    });
    let paths = d["paths"].as_array().unwrap();
    // The old target's reports lie before the window: no path, and a note says so.
    assert_eq!(paths.len(), 1, "{d:#}");
    assert!(
        d["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("older than the window")),
        "{d:#}"
    );
    assert_eq!(d["window_end"].as_f64(), Some(60.02));
    assert_eq!(d["settings_version"], 1);
    let v = &paths[0];
    assert_eq!(v["age_s"].as_f64(), Some(0.0));
    assert_eq!(v["n_reports"], 3 * 61);
    let mut inside = 0;
    let mut checked = 0;
    for p in v["points"].as_array().unwrap() {
        let t = p["t"].as_f64().unwrap();
        if !(5.0..=55.0).contains(&t) || p["status"] != "tracked" {
            continue;
        }
        checked += 1;
        let truth = at(t);
        let (dx, dy) = (
            p["x"].as_f64().unwrap() - truth.0,
            p["y"].as_f64().unwrap() - truth.1,
        );
        let e = &p["ellipse95"];
        let (a, b) = (
            e["semi_major_m"].as_f64().unwrap(),
            e["semi_minor_m"].as_f64().unwrap(),
        );
        // The major axis's compass direction: (sin, cos) of it is its (x, y).
        let o = e["orientation_deg"].as_f64().unwrap().to_radians();
        let (u, w) = (dx * o.sin() + dy * o.cos(), -dx * o.cos() + dy * o.sin());
        let m = (u / a).powi(2) + (w / b).powi(2);
        assert!(m < 4.0, "t={t}: off by ({dx:.2}, {dy:.2}) m, ellipse {e}");
        inside += usize::from(m <= 1.0);
    }
    assert!(checked >= 20, "{v:#}");
    // Within the 95% ellipse at (nearly) every time: the points' errors are correlated
    // along a path, so not an exact 95%.
    assert!(
        inside * 10 >= checked * 8,
        "{inside} of {checked} inside: {v:#}"
    );
    // The GeoJSON: the frame is local (no WGS84 track, no origin), so not on the earth.
    let r = st.get("/v1/paths.geojson");
    assert_eq!(r.status, 409, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["code"], "no_origin");
    st.stop();
}

#[test]
fn paths_on_the_earth_have_lat_lon_and_geojson() {
    let st = in_memory(|_| {});
    let r = st.request(
        "PUT",
        "/v1/config",
        &[("Content-Type", "application/json")],
        json!({"origin": [48.0, 11.0]}).to_string().as_bytes(),
    );
    assert_eq!(r.status, 200);
    logged_pass(&st);
    assert_eq!(
        st.post_json("/v1/reports", &vehicle_reports("V", 0..=60))
            .status,
        200
    );
    let d = wait_paths(&st, |d| {
        d["paths"].as_array().is_some_and(|p| {
            p.iter()
                .any(|p| p["target"] == "V" && p["points"].as_array().is_some_and(|v| v.len() > 10))
        }) && d["n_sensors"] == 3
            && d["settings_version"] == 2
    });
    let p = &d["paths"][0]["points"][5];
    assert!(
        p["lat"].as_f64().is_some_and(|l| (l - 48.0).abs() < 0.1),
        "{p}"
    );
    assert!(
        p["lon"].as_f64().is_some_and(|l| (l - 11.0).abs() < 0.1),
        "{p}"
    );
    let r = st.get("/v1/paths.geojson");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let g = r.json();
    let kinds: Vec<&str> = g["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f["properties"]["kind"].as_str())
        .collect();
    assert!(
        kinds.contains(&"path") && kinds.contains(&"track_point"),
        "{kinds:?}"
    );
    st.stop();
}

#[test]
fn too_few_located_sensors_is_an_empty_answer_with_the_reason() {
    let st = in_memory(|_| {});
    // No track: no sensor is located, and the vehicle's reports wait.
    assert_eq!(
        st.post_json("/v1/reports", &vehicle_reports("V", 0..=30))
            .status,
        200
    );
    let d = wait_paths(&st, |d| {
        d["reason"]
            .as_str()
            .is_some_and(|r| r.contains("of the sensors"))
    });
    assert_eq!(d["paths"], json!([]), "{d:#}");
    assert!(
        d["reason"].as_str().unwrap().contains("0 of the sensors"),
        "{d:#}"
    );
    assert_eq!(d["n_sensors"], 0);
    st.stop();
}
