//! examples/tracking.toml end to end, as the README runs it: simulate, locate the field
//! from its GPS pass, track the vehicle nobody logged from its unnamed reports, and hold
//! the path to the simulator's truth (vehicles-truth.csv), which the tracker never sees;
//! and the bound along that truth (`track --bound`).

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

/// The example simulated and its field located in `d`: the simulation's folder and the
/// field's results.
fn located(d: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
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
    (out, field)
}

/// The true path of vehicles-truth.csv: time, x, y.
fn truth(out: &std::path::Path) -> Vec<(f64, f64, f64)> {
    rows(&std::fs::read_to_string(out.join("vehicles-truth.csv")).unwrap())
        .iter()
        .map(|r| {
            (
                r["time"].parse().unwrap(),
                r["x"].parse().unwrap(),
                r["y"].parse().unwrap(),
            )
        })
        .collect()
}

/// The truth at `t`, linear between its samples (0.1 s apart); `None` outside them.
fn truth_at(truth: &[(f64, f64, f64)], t: f64) -> Option<(f64, f64)> {
    let i = truth.partition_point(|p| p.0 < t);
    if i == 0 || i >= truth.len() {
        return None;
    }
    let (a, b) = (truth[i - 1], truth[i]);
    let f = (t - a.0) / (b.0 - a.0);
    Some((a.1 + f * (b.1 - a.1), a.2 + f * (b.2 - a.2)))
}

#[test]
fn the_tracking_example_finds_the_vehicle_within_its_ellipses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (out, field) = located(d);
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

    let truth = truth(&out);
    let at = |t: f64| truth_at(&truth, t);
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

/// The bound along the true path: its rows are the truth, each sd at least the one with
/// the sensors exact, and the sds with the sensors exact at most double with the bearing
/// noise (the reports' information goes as 1 / sigma^2, the weak prior's not); the tracker's
/// error on these reports is of the bound's size; a path that starts late leaves reports
/// out and says so (exit 3); unnamed reports and two paths are refused (exit 2).
#[test]
fn the_bound_along_the_true_path_is_the_trackers_measure() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (out, field) = located(d);
    let truth_file = out.join("vehicles-truth.csv");
    let truth = truth(&out);
    let vehicles = out.join("vehicles.csv");
    let bound = |sigma: Option<&str>, paths: &std::path::Path, name: &str| {
        let file = d.join(name);
        let mut args = vec![
            "track",
            "--field",
            s(&field),
            "--reports",
            s(&vehicles),
            "--temperature",
            "15",
            "--bound",
            s(paths),
            "--output",
            s(&file),
        ];
        if let Some(v) = sigma {
            args.extend(["--sigma", v]);
        }
        let o = senloc(&args);
        let rows = std::fs::read_to_string(&file)
            .map(|t| rows(&t))
            .unwrap_or_default();
        (o, rows)
    };
    let (o, at1) = bound(Some("1"), &truth_file, "b1.csv");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("target V1: the bound along its path"),
        "{}",
        stderr(&o)
    );
    let (o, at2) = bound(Some("2"), &truth_file, "b2.csv");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(at1.len(), at2.len());
    let f = |r: &std::collections::HashMap<String, String>, k: &str| r[k].parse::<f64>().unwrap();
    let mut ratios = Vec::new();
    let mut n = 0;
    for (a, b) in at1.iter().zip(&at2) {
        assert_eq!(a["target"], "V1");
        if a["status"] != "tracked" {
            continue;
        }
        let t = f(a, "t");
        if let Some((x, y)) = truth_at(&truth, t) {
            n += 1;
            assert!((f(a, "x") - x).hypot(f(a, "y") - y) < 0.5, "t {t}");
        }
        assert!(f(a, "sd_x") >= f(a, "sd_x_exact") && f(a, "sd_y") >= f(a, "sd_y_exact"));
        ratios.push(f(b, "sd_x_exact") / f(a, "sd_x_exact"));
    }
    assert!(n > 300, "{n}");
    // With the prior's information P fixed, 4 (I/4 + P) >= I + P: no sd more than doubles,
    // and where the reports dominate the prior each nearly does.
    ratios.sort_by(f64::total_cmp);
    assert!(
        ratios.iter().all(|&r| r <= 2.0 * (1.0 + 1e-6)),
        "{:?}",
        ratios.last()
    );
    let median = ratios[ratios.len() / 2];
    assert!(median > 1.85, "median sd ratio {median}");

    // The tracker on the same reports (at the field's own noise), against the bound at it.
    let (o, own) = bound(None, &truth_file, "b.csv");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let bound_sq: f64 = own
        .iter()
        .filter(|r| r["status"] == "tracked")
        .map(|r| f(r, "sd_x").powi(2) + f(r, "sd_y").powi(2))
        .sum::<f64>()
        / own.iter().filter(|r| r["status"] == "tracked").count() as f64;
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
    let (mut k, mut sq) = (0usize, 0.0);
    for r in rows(&std::fs::read_to_string(&path).unwrap()) {
        let Some((x, y)) = truth_at(&truth, f(&r, "t")) else {
            continue;
        };
        if r["status"] == "tracked" {
            k += 1;
            sq += (f(&r, "x") - x).powi(2) + (f(&r, "y") - y).powi(2);
        }
    }
    // One draw, associated with clutter: the error is of the bound's size, not equal.
    let ratio = (sq / k as f64).sqrt() / bound_sq.sqrt();
    assert!((0.7..=1.5).contains(&ratio), "RMSE / bound {ratio}");

    // A path logged from 450 s: the earlier reports are left out and counted.
    let late = d.join("late.csv");
    let text = std::fs::read_to_string(&truth_file).unwrap();
    let mut kept: Vec<&str> = text.lines().take(1).collect();
    kept.extend(
        text.lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap() >= 450.0),
    );
    std::fs::write(&late, kept.join("\n") + "\n").unwrap();
    let (o, rows_late) = bound(None, &late, "bl.csv");
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("left out of the bound"),
        "{}",
        stderr(&o)
    );
    assert!(rows_late.iter().all(|r| f(r, "t") > 440.0));

    // Two paths and reports that name none: which is whose is not to be guessed.
    let two = d.join("two.csv");
    let v2: String = text
        .lines()
        .skip(1)
        .map(|l| l.replacen("V1", "V2", 1) + "\n")
        .collect();
    std::fs::write(&two, text.clone() + &v2).unwrap();
    let (o, _) = bound(None, &two, "b2p.csv");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("add a target column"), "{}", stderr(&o));
    assert!(!d.join("b2p.csv").exists(), "nothing written on bad input");
}
