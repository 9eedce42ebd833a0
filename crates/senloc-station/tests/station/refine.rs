//! The field refined from its traffic in the background (`--refine-every`): a station
//! fed one GPS-logged pass (bearings with a seeded 1 degree noise) locates six sensors;
//! four vehicles with no track then cross the field, reported by an independent forward
//! model (the emission time by fixed point, the bearing from the truth plus each sensor's
//! bias and the same noise). The refinement brings the sensors nearer the truth than the
//! pass alone put them, each within its stated uncertainty, surer than before; it is kept
//! in the history (across a restart), one sensor's refinements in its detail. A station
//! without the flag never refines, and says how to ask. Through the router in memory.

use crate::common::{InMemory, in_memory, in_memory_in, n_located};
use serde_json::{Value, json};
use std::time::Duration;

/// The sensors (id, x, y) and their bias (degrees).
const SENSORS: [(&str, f64, f64, f64); 6] = [
    ("A", 500.0, 300.0, 2.0),
    ("B", -300.0, -600.0, -1.0),
    ("C", 1000.0, 800.0, 0.5),
    ("D", -900.0, 500.0, 3.0),
    ("E", 200.0, -900.0, -2.0),
    ("F", 1200.0, -300.0, 1.0),
];

/// The bearings' noise (degrees).
const NOISE_DEG: f64 = 1.0;

/// A seeded normal deviate generator (splitmix64 and Box-Muller): the test's own, so the
/// reports do not depend on anything the station uses.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The station's speed of sound with its default settings.
fn c() -> f64 {
    senloc_app::settings::sound_speed_of(None, None)
}

/// Each sensor's report of `target` on the ground path `at` at the reception times
/// `times`: the emission time by fixed point (the target is far slower than sound), the
/// bearing from the truth, plus the bias and the noise.
fn reports_of(
    target: &str,
    at: &Path,
    times: impl Iterator<Item = f64> + Clone,
    noise: &mut Noise,
) -> Vec<Value> {
    let mut rows = Vec::new();
    for t0 in times {
        for (i, (id, x, y, bias)) in SENSORS.iter().enumerate() {
            let t = t0 + 0.01 * i as f64;
            let mut tau = t;
            for _ in 0..60 {
                let p = at(tau);
                tau = t - (p.0 - x).hypot(p.1 - y) / c();
            }
            let p = at(tau);
            let b = (p.0 - x).atan2(p.1 - y).to_degrees() + bias + NOISE_DEG * noise.normal();
            rows.push(
                json!({"sensor": id, "target": target, "time": t, "bearing": b.rem_euclid(360.0)}),
            );
        }
    }
    rows
}

/// The GPS-logged pass: east along y = 0 at 50 m/s on the ground, a fix a second from
/// -40 s to 40 s, reported every second.
fn logged_pass(st: &InMemory, noise: &mut Noise) {
    let points: Vec<Value> = (-40..=40)
        .map(|i| json!({"time": i, "x": 50.0 * f64::from(i), "y": 0.0, "z": 0.0}))
        .collect();
    assert_eq!(
        st.post_json("/v1/tracks", &json!({"target": "T1", "points": points}))
            .status,
        200
    );
    let rows = reports_of("T1", &|t| (50.0 * t, 0.0), (-38..=38).map(f64::from), noise);
    assert_eq!(
        st.post_json("/v1/reports", &json!({ "reports": rows }))
            .status,
        200
    );
}

/// A ground path: the position (m) at a time (s).
type Path = dyn Fn(f64) -> (f64, f64);

/// Four vehicles nobody logged, crossing the field four ways at 12 m/s from 100 s to
/// 300 s, each reported every 2 s.
fn traffic(st: &InMemory, noise: &mut Noise) {
    let paths: [(&str, Box<Path>); 4] = [
        ("V1", Box::new(|t| (-1300.0 + 12.0 * (t - 100.0), 400.0))),
        ("V2", Box::new(|t| (300.0, -1300.0 + 12.0 * (t - 100.0)))),
        (
            "V3",
            Box::new(|t| {
                let s = 12.0 * (t - 100.0) / 2f64.sqrt();
                (-1000.0 + s, -1000.0 + s)
            }),
        ),
        ("V4", Box::new(|t| (1300.0 - 12.0 * (t - 100.0), -500.0))),
    ];
    let mut rows = Vec::new();
    for (name, at) in &paths {
        rows.extend(reports_of(
            name,
            at.as_ref(),
            (50..=150).map(|k| 2.0 * f64::from(k)),
            noise,
        ));
    }
    assert_eq!(
        st.post_json("/v1/reports", &json!({ "reports": rows }))
            .status,
        200
    );
}

/// Waits (bounded) until `ok` holds of `GET /v1/refinement`.
fn wait_refinement(st: &InMemory, ok: impl Fn(&Value) -> bool) -> Value {
    let mut last = Value::Null;
    for _ in 0..2400 {
        let d = st.get("/v1/refinement").json();
        if ok(&d) {
            return d;
        }
        last = d;
        std::thread::sleep(Duration::from_millis(25));
    }
    panic!("the refinement did not come: {last:#}");
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

/// The position error (m) of a record's (x, y) against the truth of sensor `id`.
fn error(id: &str, x: f64, y: f64) -> f64 {
    let (_, tx, ty, _) = SENSORS.iter().find(|s| s.0 == id).unwrap();
    (x - tx).hypot(y - ty)
}

#[test]
fn traffic_refines_the_field_toward_the_truth_and_the_history_keeps_it() {
    let st = in_memory(|o| o.refine_every = Some(Duration::from_secs(1)));
    let mut noise = Noise(20261225);
    logged_pass(&st, &mut noise);
    st.wait_for(|d| n_located(d) == SENSORS.len());
    // With no traffic yet, an attempt says there is none to refine with; it is neither
    // numbered nor kept.
    let none = wait_refinement(&st, |d| !d["latest_attempt"].is_null());
    assert!(
        none["reason"]
            .as_str()
            .is_some_and(|r| r.contains("no report of a target without a GPS track")),
        "{none:#}"
    );
    assert_eq!(none["reason"], none["latest_attempt"]["reason"]);
    assert_eq!(none["seq"], 0);
    assert_eq!(none["sensors"], json!([]));
    assert_eq!(none["refine_every_s"], 1.0);
    assert_eq!(st.get("/v1/refinements").json()["refinements"], json!([]));
    traffic(&st, &mut noise);
    let d = wait_refinement(&st, |d| {
        d["sensors"]
            .as_array()
            .is_some_and(|s| s.len() == SENSORS.len())
    });
    assert_eq!(d["vehicles"], 4, "{d:#}");
    assert_eq!(d["reports"], 4 * 101 * SENSORS.len(), "{d:#}");
    assert_eq!(d["n_sensors"], SENSORS.len());
    assert!(d["converged"].as_bool().unwrap(), "{d:#}");
    assert_eq!(d["settings_version"], 1);
    // The estimates as they stand (the traffic's reports, waiting for a track they will
    // never have, change none of them).
    let located = st.get("/v1/sensors").json();
    // Against the truth: the pass alone, and the pass with the traffic.
    let mut before = 0.0;
    let mut after = 0.0;
    for s in d["sensors"].as_array().unwrap() {
        let id = s["id"].as_str().unwrap();
        let rec = located["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["id"] == id)
            .unwrap();
        // It starts from the sensor's estimate, and says how far it moved from it.
        assert_eq!(s["from_seq"], rec["station"]["seq"], "{s:#}");
        assert_eq!(s["from_solved_ms"], rec["station"]["solved_ms"], "{s:#}");
        assert_eq!(f(&s["from_x"]), f(&rec["x"]));
        assert_eq!(f(&s["from_y"]), f(&rec["y"]));
        let moved = (f(&s["x"]) - f(&s["from_x"])).hypot(f(&s["y"]) - f(&s["from_y"]));
        assert!((f(&s["moved_m"]) - moved).abs() < 1e-6, "{s:#}");
        assert!(
            (f(&s["bias_change_deg"]) - (f(&s["bias_deg"]) - f(&rec["bias_deg"]))).abs() < 1e-9,
            "{s:#}"
        );
        // Surer than the pass alone made it.
        assert!(
            f(&s["sd_after_m"]) < f(&s["sd_before_m"]),
            "sensor {id}: {s:#}"
        );
        assert_eq!(f(&s["traffic_reports"]) as usize, 4 * 101, "{s:#}");
        let e0 = error(id, f(&rec["x"]), f(&rec["y"]));
        let e1 = error(id, f(&s["x"]), f(&s["y"]));
        // Within its stated uncertainty: the squared error's mean is sd_after^2.
        assert!(
            e1 < 3.5 * f(&s["sd_after_m"]),
            "sensor {id}: {e1:.2} m off, sd {}",
            s["sd_after_m"]
        );
        before += e0 * e0;
        after += e1 * e1;
    }
    let n = SENSORS.len() as f64;
    let (before, after) = ((before / n).sqrt(), (after / n).sqrt());
    eprintln!("the sensors' RMSE: {before:.2} m by the pass alone, {after:.2} m refined");
    assert!(after < 0.7 * before, "{before:.2} m -> {after:.2} m");
    let seq = d["seq"].as_u64().unwrap();
    // The history: newest first, this one summed up, the one before it kept too.
    let h = st.get("/v1/refinements").json();
    assert_eq!(h["refine_every_s"], 1.0);
    let list = h["refinements"].as_array().unwrap();
    assert_eq!(list[0]["seq"], seq, "{h:#}");
    // Only refinements that refined sensors are kept, numbered from 1.
    assert!(
        list.iter()
            .all(|r| r["n_refined"] == SENSORS.len() && r["reason"].is_null()),
        "{h:#}"
    );
    assert_eq!(list[list.len() - 1]["seq"], 1, "{h:#}");
    let mut moved: Vec<f64> = d["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| f(&s["moved_m"]))
        .collect();
    moved.sort_by(f64::total_cmp);
    assert_eq!(f(&list[0]["max_moved_m"]), moved[moved.len() - 1]);
    assert_eq!(f(&list[0]["median_moved_m"]), 0.5 * (moved[2] + moved[3]));
    // Kept as served, less what only the live answer says.
    let served = |mut v: Value| {
        let o = v.as_object_mut().unwrap();
        o.remove("refine_every_s");
        o.remove("latest_attempt");
        v
    };
    assert_eq!(
        served(st.get(&format!("/v1/refinements/{seq}")).json()),
        served(d.clone())
    );
    let r = st.get("/v1/refinements/999999");
    assert_eq!(r.status, 404);
    assert_eq!(r.json()["field"], "seq");
    for bad in ["abc", "-1", "1.5"] {
        let r = st.get(&format!("/v1/refinements/{bad}"));
        assert_eq!(r.status, 400);
        let m = r.json()["error"].as_str().unwrap().to_string();
        assert!(m.contains("is not a refinement's number"), "{m}");
    }
    // One sensor's refinements, newest first, in its detail.
    let a = st.get("/v1/sensors/A").json();
    assert_eq!(a["refinements"][0]["seq"], seq, "{a:#}");
    assert_eq!(a["refinements"][0]["id"], "A");
    crate::documented::assert_documented(&[d.clone(), h.clone(), a.clone(), none.clone()]);
    // A restart without the flag shows the latest kept, and refines no more.
    let dir = st.stop();
    let st = in_memory_in(dir, |_| {});
    let again = st.get("/v1/refinement").json();
    assert_eq!(served(again.clone()), served(d.clone()));
    // Served as one kept from an earlier run: this station does not refine.
    assert_eq!(again["refine_every_s"], Value::Null);
    let h = st.get("/v1/refinements").json();
    assert_eq!(h["refine_every_s"], Value::Null);
    assert_eq!(h["refinements"][0]["seq"], seq);
    st.stop();
}

#[test]
fn a_station_without_the_flag_never_refines() {
    let st = in_memory(|_| {});
    let mut noise = Noise(7);
    logged_pass(&st, &mut noise);
    st.wait_for(|d| n_located(d) == SENSORS.len());
    traffic(&st, &mut noise);
    // The paths come (the traffic was read and tracked); no refinement does.
    for _ in 0..1200 {
        let p = st.get("/v1/paths").json();
        if p["paths"].as_array().is_some_and(|p| p.len() == 4) {
            break;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    let d = st.get("/v1/refinement").json();
    assert_eq!(d["seq"], 0, "{d:#}");
    assert!(
        d["reason"]
            .as_str()
            .is_some_and(|r| r.contains("--refine-every")),
        "{d:#}"
    );
    let h = st.get("/v1/refinements").json();
    assert_eq!(h["refinements"], json!([]));
    assert_eq!(st.get("/v1/sensors/A").json()["refinements"], json!([]));
    st.stop();
}

#[test]
fn refining_every_zero_or_past_a_day_is_refused() {
    for s in [0.0, 0.5, 86_401.0] {
        let dir = tempfile::tempdir().unwrap();
        let o = senloc_station::StationOptions {
            db: dir.path().join("station.sqlite"),
            refine_every: Some(Duration::from_secs_f64(s)),
            ..senloc_station::StationOptions::new()
        };
        match senloc_station::Engine::start(&o) {
            Err(senloc_station::StationError::Usage(m)) => {
                assert!(m.contains("refining every"), "{m}");
            }
            Err(e) => panic!("{s} s: {e}"),
            Ok(_) => panic!("{s} s was taken"),
        }
        // Refused before the database was touched.
        assert!(!dir.path().join("station.sqlite").exists());
    }
}

#[test]
fn the_history_keeps_the_latest_refinements_and_their_sensors_only() {
    use senloc_station::db;
    let dir = tempfile::tempdir().unwrap();
    let c = db::open(&dir.path().join("station.sqlite")).unwrap();
    let n = db::REFINEMENTS_KEPT as u64 + 10;
    for seq in 1..=n {
        db::insert_refinement(
            &c,
            &db::RefinementRow {
                seq,
                made_ms: seq as i64,
                summary: format!("{{\"seq\": {seq}}}"),
                sensors: vec![("A".into(), format!("{{\"seq\": {seq}}}"))],
            },
        )
        .unwrap();
    }
    assert_eq!(db::last_refinement(&c).unwrap(), n);
    assert_eq!(
        db::refinement_summaries(&c).unwrap().len(),
        db::REFINEMENTS_KEPT
    );
    let a = db::sensor_refinements(&c, "A").unwrap();
    assert_eq!(a.len(), db::REFINEMENTS_KEPT);
    assert_eq!(a[0], format!("{{\"seq\": {n}}}"));
    // The oldest kept is the 50th from the newest; the one before it is gone, sensors too.
    let oldest = n - db::REFINEMENTS_KEPT as u64 + 1;
    assert!(db::refinement(&c, oldest).unwrap().is_some());
    assert!(db::refinement(&c, oldest - 1).unwrap().is_none());
    let rows: i64 = c
        .query_row("SELECT COUNT(*) FROM refined", [], |r| r.get(0))
        .unwrap();
    assert_eq!(rows, db::REFINEMENTS_KEPT as i64);
}
