//! `senloc calibrate` end to end on examples/tracking.toml: the field located by its GPS
//! pass, refined by the vehicle nobody logged, held to the simulator's truth (which the
//! solve never sees); the refined field read back by `track`; a field with no anchors
//! refused by name, and fixed by surveyed sensors.

use crate::util::{examples, root, s, senloc, stderr};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn truth(out: &Path) -> HashMap<String, (f64, f64, f64)> {
    let text = std::fs::read_to_string(out.join("truth.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let f = |n: &str| c[col(n)].parse::<f64>().unwrap();
            (
                c[col("sensor")].to_string(),
                (f("x"), f("y"), f("bias_deg")),
            )
        })
        .collect()
}

/// RMS position and bias error of a results file against the truth.
fn errors(results: &Path, truth: &HashMap<String, (f64, f64, f64)>) -> (f64, f64, usize) {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(results).unwrap()).unwrap();
    let (mut sp, mut sb, mut n) = (0.0, 0.0, 0);
    for r in v["sensors"].as_array().unwrap() {
        let (x, y, b) = truth[r["id"].as_str().unwrap()];
        let f = |k: &str| r[k].as_f64().unwrap();
        sp += (f("x") - x).powi(2) + (f("y") - y).powi(2);
        sb += (f("bias_deg") - b).powi(2);
        n += 1;
    }
    ((sp / n as f64).sqrt(), (sb / n as f64).sqrt(), n)
}

fn simulated(d: &Path) -> PathBuf {
    simulated_with(d, "")
}

/// The example's sensor S03 (x 2209.0, y 150.2, bias 4.24 degrees).
const S03: &str = "id = \"S03\"\nx = 2209.0\ny = 150.2\nbias_deg = 4.24\n";

/// The example simulated into `d/tr`, with `s03_more` (TOML lines) added to sensor S03.
fn simulated_with(d: &Path, s03_more: &str) -> PathBuf {
    let out = d.join("tr");
    let text = std::fs::read_to_string(examples().join("tracking.toml")).unwrap();
    assert!(text.contains(S03));
    let sc = d.join("scenario.toml");
    std::fs::write(&sc, text.replace(S03, &format!("{S03}{s03_more}"))).unwrap();
    let o = senloc(&["simulate", s(&sc), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out
}

fn locate(out: &Path, field: &Path, more: &[&str]) {
    let (reports, track) = (out.join("reports.csv"), out.join("track.csv"));
    let mut args = vec![
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--temperature",
        "15",
        "--format",
        "json",
        "--output",
        s(field),
    ];
    args.extend(more);
    let o = senloc(&args);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
}

/// `senloc calibrate` of `field` from `reports` at 15 C into `output`, with `more`.
fn calibrate(field: &Path, reports: &Path, output: &Path, more: &[&str]) -> std::process::Output {
    let mut args = vec![
        "calibrate",
        "--field",
        s(field),
        "--reports",
        s(reports),
        "--temperature",
        "15",
        "--output",
        s(output),
    ];
    args.extend(more);
    senloc(&args)
}

#[test]
fn traffic_refines_the_example_field_toward_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = simulated(d);
    let field = d.join("field.json");
    locate(&out, &field, &[]);
    let refined = d.join("refined.json");
    let o = calibrate(&field, &out.join("vehicles.csv"), &refined, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("12 sensors refined from 1 vehicle ("),
        "{}",
        stderr(&o)
    );
    let t = truth(&out);
    let (p0, b0, n0) = errors(&field, &t);
    let (p1, b1, n1) = errors(&refined, &t);
    assert_eq!((n0, n1), (12, 12));
    // One draw: the error falls as the sds do (17 m to 7 m RMS), not to a set figure.
    assert!(p1 < 0.6 * p0, "position {p0} -> {p1}");
    assert!(b1 < 0.6 * b0, "bias {b0} -> {b1}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&refined).unwrap()).unwrap();
    let doc = std::fs::read_to_string(root().join("docs/output.md")).unwrap();
    for r in v["sensors"].as_array().unwrap() {
        let c = &r["calibration"];
        // The example's sensors stay put: no change found.
        assert!(c["bump"].is_null(), "{c}");
        let after = c["sd_after_m"].as_f64().unwrap();
        assert!(after < c["sd_before_m"].as_f64().unwrap());
        let f = |k: &str| r[k].as_f64().unwrap();
        assert!((f("sd_x").hypot(f("sd_y")) - after).abs() < 1e-9);
        for k in c.as_object().unwrap().keys() {
            assert!(
                doc.contains(&format!("`{k}`")),
                "{k} is not in docs/output.md"
            );
        }
    }
    let meta = &v["calibration"];
    assert_eq!(meta["vehicles"], 1);
    assert_eq!(meta["converged"], true);
    let mut keys: Vec<String> = meta.as_object().unwrap().keys().cloned().collect();
    keys.extend(["motion".into(), "sd_m".into(), "calibration".into()]);
    for k in keys {
        assert!(
            doc.contains(&format!("`{k}`")),
            "{k} is not in docs/output.md"
        );
    }
    // The refined field is a field: `track` reads it.
    let path = d.join("path.csv");
    let o = senloc(&[
        "track",
        "--field",
        s(&refined),
        "--reports",
        s(&out.join("vehicles.csv")),
        "--temperature",
        "15",
        "--output",
        s(&path),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn a_field_with_no_anchor_is_refused_by_name_and_surveyed_sensors_fix_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = simulated(d);
    // The classic method gives no covariance: no sensor brings an anchor.
    let field = d.join("classic.json");
    locate(&out, &field, &["--method", "classic"]);
    let refined = d.join("refined.json");
    let vehicles = out.join("vehicles.csv");
    let run = |more: &[&str]| {
        let mut args = vec![
            "calibrate",
            "--field",
            s(&field),
            "--reports",
            s(&vehicles),
            "--temperature",
            "15",
            "--sigma",
            "2",
            "--output",
            s(&refined),
        ];
        args.extend(more);
        senloc(&args)
    };
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("do not fix the field's translation x, translation y, rotation"),
        "{e}"
    );
    assert!(e.contains("surveyed sensor"), "{e}");
    assert!(!refined.exists(), "nothing written");
    // Three sensors surveyed (to 1 m): the field is fixed.
    let known = d.join("known.csv");
    let text = std::fs::read_to_string(out.join("truth.csv")).unwrap();
    let some: Vec<&str> = text.lines().take(4).collect();
    std::fs::write(&known, some.join("\n") + "\n").unwrap();
    let o = run(&["--known", s(&known)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Three surveyed sensors and one vehicle fix the field only so well (the classic
    // estimates bring no covariance, so the GPS pass counts only as the start): the
    // errors are what the ellipses say, about 1 sd each (chi-square, 2 dof, mean 2).
    let t = truth(&out);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&refined).unwrap()).unwrap();
    let mut m2 = Vec::new();
    for r in v["sensors"].as_array().unwrap() {
        let (x, y, _) = t[r["id"].as_str().unwrap()];
        let f = |k: &str| r[k].as_f64().unwrap();
        let (dx, dy) = (f("x") - x, f("y") - y);
        let (sx, sy, c) = (f("sd_x"), f("sd_y"), f("cov_xy"));
        let det = sx * sx * sy * sy - c * c;
        m2.push((dx * dx * sy * sy - 2.0 * dx * dy * c + dy * dy * sx * sx) / det);
    }
    assert_eq!(m2.len(), 12);
    let mean = m2.iter().sum::<f64>() / m2.len() as f64;
    assert!(
        (0.5..=5.0).contains(&mean),
        "mean squared Mahalanobis error {mean}"
    );
}

#[test]
fn a_bumped_sensor_is_found_and_recorded_as_it_is_after() {
    // The example with sensor S03 kicked from 4.24 to 8.24 degrees at 600 s, in the middle
    // of the vehicle's pass (the GPS pass is over by then).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = simulated_with(d, "bump = { at_s = 600.0, bias_deg = 8.24 }\n");
    let field = d.join("field.json");
    locate(&out, &field, &[]);
    let traffic = out.join("vehicles.csv");
    let calibrate = |more: &[&str]| {
        let refined = d.join("refined.json");
        let o = calibrate(&field, &traffic, &refined, more);
        let v: Option<serde_json::Value> = std::fs::read_to_string(&refined)
            .ok()
            .map(|t| serde_json::from_str(&t).unwrap());
        let _ = std::fs::remove_file(&refined);
        (o, v)
    };
    let (o, v) = calibrate(&[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("senloc: sensor S03: its bias changed between"),
        "{}",
        stderr(&o)
    );
    let v = v.unwrap();
    let doc = std::fs::read_to_string(root().join("docs/output.md")).unwrap();
    for r in v["sensors"].as_array().unwrap() {
        let b = &r["calibration"]["bump"];
        if r["id"] != "S03" {
            assert!(b.is_null(), "{r}");
            continue;
        }
        let f = |k: &str| b[k].as_f64().unwrap();
        let (lo, hi) = (
            b["bracket_s"][0].as_f64().unwrap(),
            b["bracket_s"][1].as_f64().unwrap(),
        );
        assert!(lo <= 600.0 && 600.0 <= hi, "{b}");
        assert!(f("z") > f("threshold") && f("false_alarm") == 1e-3);
        // One draw: each bias within 3 of its sds of the truth.
        assert!(
            (f("bias_before_deg") - 4.24).abs() < 3.0 * f("sd_bias_before_deg"),
            "{b}"
        );
        assert!(
            (f("bias_after_deg") - 8.24).abs() < 3.0 * f("sd_bias_after_deg"),
            "{b}"
        );
        // The record is the sensor after the change.
        assert_eq!(r["bias_deg"].as_f64().unwrap(), f("bias_after_deg"));
        assert_eq!(
            r["calibration"]["traffic_reports"].as_u64().unwrap(),
            b["reports_after"].as_u64().unwrap()
        );
        for k in b.as_object().unwrap().keys() {
            assert!(
                doc.contains(&format!("`{k}`")),
                "{k} is not in docs/output.md"
            );
        }
    }
    assert_eq!(v["calibration"]["bumped"], 1);
    // Not tested: no sensor changed, and S03 is one fit of both halves.
    let (o, v) = calibrate(&["--false-alarm", "0"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = v.unwrap();
    assert_eq!(v["calibration"]["bumped"], 0);
    assert!(
        v["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["calibration"]["bump"].is_null())
    );
    let (o, v) = calibrate(&["--false-alarm", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(v.is_none());
}

#[test]
fn a_bias_of_the_bearing_is_given_as_harmonics_where_asked() {
    // The example with sensor S03's bias 2 cos(bearing) degrees more.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = simulated_with(d, "harmonics = [[1, 2.0, 0.0]]\n");
    let field = d.join("field.json");
    locate(&out, &field, &[]);
    let refined = d.join("refined.json");
    let o = calibrate(
        &field,
        &out.join("vehicles.csv"),
        &refined,
        &["--harmonics", "2"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("harmonics of the bearing (BIC up to order 2)"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&refined).unwrap()).unwrap();
    assert_eq!(v["calibration"]["harmonics"], 2);
    let doc = std::fs::read_to_string(root().join("docs/output.md")).unwrap();
    let mut plain = 0;
    for r in v["sensors"].as_array().unwrap() {
        let h = &r["calibration"]["harmonics"];
        let order = h["order"].as_u64().unwrap() as usize;
        for k in ["cos_deg", "sin_deg", "sd_cos_deg", "sd_sin_deg"] {
            assert_eq!(h[k].as_array().unwrap().len(), order, "{h}");
        }
        // A score for every order tried, the chosen one among the least so far.
        assert!(h["bic"].as_array().unwrap().len() > order);
        for k in h.as_object().unwrap().keys() {
            assert!(
                doc.contains(&format!("`{k}`")),
                "{k} is not in docs/output.md"
            );
        }
        if r["id"] == "S03" {
            // One vehicle: the first harmonic found, within 3 sd of its 2 degrees.
            assert_eq!(order, 1, "{h}");
            let (c, sd) = (
                h["cos_deg"][0].as_f64().unwrap(),
                h["sd_cos_deg"][0].as_f64().unwrap(),
            );
            assert!((c - 2.0).abs() < 3.0 * sd && c > 0.0, "{h}");
        } else {
            plain += usize::from(order == 0);
        }
    }
    assert!(plain >= 10, "{plain} of 11 constant");
    let o = senloc(&[
        "calibrate",
        "--field",
        s(&field),
        "--reports",
        s(&out.join("vehicles.csv")),
        "--harmonics",
        "5",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
