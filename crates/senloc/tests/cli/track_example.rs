//! examples/tracking.toml end to end, as the README runs it: simulate, locate the field
//! from its GPS pass, track the vehicle nobody logged from its unnamed reports, and hold
//! the path to the simulator's truth (vehicles-truth.csv), which the tracker never sees.

use crate::util::{examples, s, senloc, stderr};

/// Rows of a CSV as maps of its header's names.
fn rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect()
}

#[test]
fn the_tracking_example_finds_the_vehicle_within_its_ellipses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = examples().join("tracking.toml");
    let out = d.join("tr");
    let o = senloc(&["simulate", s(&sc), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let vehicles = std::fs::read_to_string(out.join("vehicles.csv")).unwrap();
    assert!(
        vehicles.starts_with("sensor,time,bearing,weight\n"),
        "the vehicle's reports are unnamed, as a field's are"
    );
    let field = d.join("field.json");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&out.join("reports.csv")),
        "--track",
        s(&out.join("track.csv")),
        "--temperature",
        "15",
        "--format",
        "json",
        "--output",
        s(&field),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let path = d.join("path.csv");
    let o = senloc(&[
        "track",
        "--field",
        s(&field),
        "--reports",
        s(&out.join("vehicles.csv")),
        "--temperature",
        "15",
        "--output",
        s(&path),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 path found"), "{}", stderr(&o));

    let truth: Vec<(f64, f64, f64)> =
        rows(&std::fs::read_to_string(out.join("vehicles-truth.csv")).unwrap())
            .iter()
            .map(|r| {
                (
                    r["time"].parse().unwrap(),
                    r["x"].parse().unwrap(),
                    r["y"].parse().unwrap(),
                )
            })
            .collect();
    let at = |t: f64| -> Option<(f64, f64)> {
        let i = truth.partition_point(|p| p.0 < t);
        if i == 0 || i >= truth.len() {
            return None;
        }
        let (a, b) = (truth[i - 1], truth[i]);
        let f = (t - a.0) / (b.0 - a.0);
        Some((a.1 + f * (b.1 - a.1), a.2 + f * (b.2 - a.2)))
    };
    let (mut n, mut sq, mut inside) = (0usize, 0.0, 0usize);
    for r in rows(&std::fs::read_to_string(&path).unwrap()) {
        if r["status"] != "tracked" {
            continue;
        }
        let t: f64 = r["t"].parse().unwrap();
        let Some((x, y)) = at(t) else { continue };
        let f = |k: &str| r[k].parse::<f64>().unwrap();
        let (dx, dy) = (f("x") - x, f("y") - y);
        let (sx, sy, c) = (f("sd_x"), f("sd_y"), f("cov_xy"));
        let det = sx * sx * sy * sy - c * c;
        let m = (dx * dx * sy * sy - 2.0 * dx * dy * c + dy * dy * sx * sx) / det;
        n += 1;
        sq += dx * dx + dy * dy;
        // The 95% point of chi-square with 2 degrees of freedom: -2 ln 0.05.
        inside += usize::from(m < -2.0 * 0.05f64.ln());
    }
    let rmse = (sq / n as f64).sqrt();
    let coverage = inside as f64 / n as f64;
    // The README's figures: 20.6 m RMS over 357 s, 97% inside the ellipses.
    assert!(n > 300, "{n} tracked seconds");
    assert!(rmse < 30.0, "RMSE {rmse} m");
    assert!((0.9..=1.0).contains(&coverage), "coverage {coverage}");
}
