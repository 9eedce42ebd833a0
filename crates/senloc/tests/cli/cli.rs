//! End-to-end tests of the `senloc` binary: exit codes, messages, the files it writes.

use crate::util::{examples, senloc, stderr, write};

use std::path::Path;
use std::process::Output;

/// Simulates the appendix A field into a fresh folder.
fn simulated() -> tempfile::TempDir {
    crate::util::simulated("appendix-a.toml", 3, &[])
}

fn json_of(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn locate(reports: &str, track: &str, extra: &[&str]) -> Output {
    let mut a = vec!["locate", "--reports", reports, "--track", track];
    a.extend_from_slice(extra);
    senloc(&a)
}

#[test]
fn help_on_every_subcommand() {
    for sub in [
        vec!["--help"],
        vec!["simulate", "--help"],
        vec!["locate", "--help"],
        vec!["paper", "--help"],
        vec!["paper", "fig4", "--help"],
        vec!["demo", "--help"],
    ] {
        let o = senloc(&sub);
        assert!(o.status.success(), "{sub:?}");
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Usage"),
            "{sub:?}"
        );
    }
    let o = senloc(&["locate", "--bogus"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn simulate_then_locate_finds_the_truth() {
    let dir = simulated();
    for f in ["reports.csv", "track.csv", "truth.csv"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let truth = std::fs::read_to_string(dir.path().join("truth.csv")).unwrap();
    assert!(truth.starts_with("sensor,x,y,bias_deg"));
    let r = dir.path().join("reports.csv");
    let t = dir.path().join("track.csv");
    for method in ["classic", "ml"] {
        for bias in ["estimate", "0"] {
            let o = locate(
                r.to_str().unwrap(),
                t.to_str().unwrap(),
                &[
                    "--method",
                    method,
                    "--bias",
                    bias,
                    "--temperature",
                    "15",
                    "--passes",
                    "8",
                ],
            );
            assert!(o.status.success(), "{}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let sensors = v["sensors"].as_array().unwrap();
            assert_eq!(sensors.len(), 3);
            for s in sensors {
                let off: f64 = s["id"].as_str().unwrap()[2..].parse().unwrap();
                let (x, y) = (s["x"].as_f64().unwrap(), s["y"].as_f64().unwrap());
                // Noise-free, 100000 bins (0.0036 degree): both methods within a metre.
                assert!((x - 2500.0).hypot(y - off) < 1.0, "{s}");
                assert_eq!(s["method"], method);
                assert!(s["n_reports"].as_u64().unwrap() > 10);
                if method == "ml" {
                    for k in ["sd_x", "sd_y", "cov_xy", "sigma_deg", "rms_residual_deg"] {
                        assert!(s[k].is_number(), "{k}: {s}");
                    }
                    assert!(s["ellipse95"]["semi_major_m"].as_f64().unwrap() > 0.0);
                    assert_eq!(s["converged"], true);
                    assert!(s["warnings"].as_array().unwrap().is_empty(), "{s}");
                    assert_eq!(s["sd_bias_deg"].is_number(), bias == "estimate");
                }
            }
        }
    }
    // CSV output, to a file.
    let out = dir.path().join("out.csv");
    let o = locate(
        r.to_str().unwrap(),
        t.to_str().unwrap(),
        &[
            "--method",
            "classic",
            "--format",
            "csv",
            "--output",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out).unwrap();
    assert!(csv.starts_with("id,x,y,bias_deg,n_reports,method"));
    assert_eq!(csv.lines().count(), 4);
}

#[test]
fn bad_report_files_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let track = write(
        dir.path(),
        "t.csv",
        "time,x,y,z\n0,0,0,0\n10,500,0,0\n20,1000,0,0\n",
    );
    let cases: &[(&str, &str, &[&str])] = &[
        ("sensor,time\nA,1\n", "r.csv:1", &["bearing"]),
        (
            "sensor,time,bering\nA,1,2\n",
            "r.csv:1",
            &["bering", "bearing"],
        ),
        (
            "sensor,time,bearing\nA,1,abc\n",
            "r.csv:2",
            &["bearing", "abc"],
        ),
        (
            "sensor,time,bearing\nA,1,2\nA,NaN,3\n",
            "r.csv:3",
            &["time"],
        ),
        ("sensor,time,bearing\nA,1,inf\n", "r.csv:2", &["bearing"]),
        (
            "sensor,time,bearing,weight\nA,1,2,-1\n",
            "r.csv:2",
            &["weight"],
        ),
    ];
    for (text, place, words) in cases {
        let r = write(dir.path(), "r.csv", text);
        let o = locate(&r, &track, &[]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        let e = stderr(&o);
        assert!(e.contains(place), "{text}: {e}");
        for w in *words {
            assert!(e.contains(w), "{text}: missing '{w}' in {e}");
        }
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn bad_track_files_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let r = write(
        dir.path(),
        "r.csv",
        "sensor,time,bearing\nA,1,10\nA,5,20\nA,9,30\n",
    );
    for (text, place, word) in [
        ("time,x,y\n0,0,0\n10,1,0\n5,2,0\n", "t.csv:4", "time"),
        ("time,x,y\n0,0,0\n0,1,0\n", "t.csv:3", "time"),
        ("time,x\n0,0\n", "t.csv:1", "y"),
        ("time,x,y\n0,0,oops\n", "t.csv:2", "y"),
    ] {
        let t = write(dir.path(), "t.csv", text);
        let o = locate(&r, &t, &[]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        let e = stderr(&o);
        assert!(e.contains(place) && e.contains(word), "{text}: {e}");
    }
    let o = locate(&r, dir.path().join("missing.csv").to_str().unwrap(), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing.csv"));
}

#[test]
fn one_bad_sensor_does_not_stop_the_others() {
    let dir = simulated();
    let reports = std::fs::read_to_string(dir.path().join("reports.csv")).unwrap();
    // Add a sensor with two reports (too few for the bias) and one whose bearings never move.
    let mut text = reports.clone();
    text.push_str("FEW,1,10,0,1\nFEW,2,20,0,1\n");
    for i in 0..6 {
        text.push_str(&format!("STILL,{},42,0,1\n", 10 + i));
    }
    // The column order of the simulated file decides the meaning of each field above.
    assert!(reports.starts_with("sensor,target,time,bearing,weight"));
    let text = text
        .replace("FEW,1,10,0,1", "FEW,T1,1,10,1")
        .replace("FEW,2,20,0,1", "FEW,T1,2,20,1");
    let text: String = text
        .lines()
        .map(|l| {
            if let Some(rest) = l.strip_prefix("STILL,") {
                let t: Vec<&str> = rest.split(',').collect();
                format!("STILL,T1,{},42,1\n", t[0])
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let r = write(dir.path(), "r2.csv", &text);
    let t = dir.path().join("track.csv");
    let o = locate(&r, t.to_str().unwrap(), &[]);
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    assert!(e.contains("sensor 'FEW'") && e.contains("3"), "{e}");
    assert!(
        e.contains("sensor 'STILL'") && e.contains("do not move"),
        "{e}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["sensors"].as_array().unwrap().len(), 3);
    assert_eq!(v["failed"].as_array().unwrap().len(), 2);
}

#[test]
fn bad_options_exit_2() {
    let dir = simulated();
    let r = dir.path().join("reports.csv");
    let t = dir.path().join("track.csv");
    for extra in [
        vec!["--bias", "north"],
        vec!["--sound-speed", "fast"],
        vec!["--temperature", "500"],
        vec!["--method", "classic", "--passes", "1"],
        vec!["--method", "classic", "--increment", "0"],
        vec!["--method", "classic", "--loss", "huber"],
        vec!["--method", "classic", "--noise-model", "range"],
        vec!["--method", "classic", "--passes", "1000000"],
        vec!["--noise-model", "quadratic"],
        vec!["--bias-prior", "12"],
        vec!["--bias-prior", "12,-1"],
        vec!["--bias-prior", "12,2", "--bias", "3"],
        vec!["--bins", "0"],
        vec!["--trust-bias"],
        vec!["--method", "classic", "--bias", "3", "--trust-bias"],
        vec!["--loss", "median"],
        vec!["--method", "fast"],
    ] {
        let o = locate(r.to_str().unwrap(), t.to_str().unwrap(), &extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn paper_fig4_marks_two_disagreements() {
    let o = senloc(&["paper", "fig4"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("2 disagreement(s)"), "{s}");
    let o = senloc(&["paper", "fig4", "--format", "csv"]);
    let s = String::from_utf8_lossy(&o.stdout);
    assert_eq!(s.lines().filter(|l| l.ends_with(",false")).count(), 2);
}

#[test]
fn demo_runs_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = senloc(&["demo", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    for id in ["DR100", "DR500", "DR1000"] {
        assert!(s.contains(id), "{s}");
    }
    assert!(out.join("reports.csv").exists());
    for f in [
        "field.png",
        "field.svg",
        "sensor-DR100.png",
        "sensor-DR1000.svg",
    ] {
        assert!(out.join("plots").join(f).exists(), "{f}");
    }
}

#[test]
fn locate_writes_plots_on_request() {
    let dir = simulated();
    let r = dir.path().join("reports.csv");
    let t = dir.path().join("track.csv");
    let plots = dir.path().join("maps");
    let o = locate(
        r.to_str().unwrap(),
        t.to_str().unwrap(),
        &["--plot", plots.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(plots.join("sensor-DR500.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(plots.join("field.svg").exists());
}

/// A noisy field with a sigma column, simulated here: three sensors, 2 degrees of noise.
fn noisy_field(dir: &Path, sigma_col: bool, wild_every: usize) -> (String, String) {
    use std::fmt::Write as _;
    let c = 340.504f64;
    let mut track = String::from("time,x,y,z\n");
    for i in -20..=140 {
        let _ = writeln!(track, "{i},{},0,200", 50.0 * f64::from(i));
    }
    let mut reports = String::from(if sigma_col {
        "sensor,time,bearing,sigma\n"
    } else {
        "sensor,time,bearing\n"
    });
    let mut k = 0usize;
    for (id, sx, sy, bias) in [("A", 2500.0, 300.0, 4.0), ("B", 3000.0, -800.0, -7.0)] {
        for i in 0..100 {
            let t = f64::from(i) + 0.5;
            // Emission time by fixed-point iteration on the straight track.
            let mut tau = t;
            for _ in 0..50 {
                let (px, py) = (50.0 * tau, 0.0);
                let d = ((px - sx) * (px - sx) + (py - sy) * (py - sy) + 200.0 * 200.0f64).sqrt();
                tau = t - d / c;
            }
            let b = (50.0 * tau - sx).atan2(0.0 - sy).to_degrees() + bias;
            k += 1;
            // A fixed pseudo-noise of about 2 degrees rms, and every n-th report wild.
            let noise = 2.0 * 1.2247 * (1.37 * k as f64).sin();
            let b = if wild_every > 0 && k % wild_every == 0 {
                b + 97.0
            } else {
                b + noise
            };
            if sigma_col {
                let _ = writeln!(reports, "{id},{t},{b},2");
            } else {
                let _ = writeln!(reports, "{id},{t},{b}");
            }
        }
    }
    (write(dir, "r.csv", &reports), write(dir, "t.csv", &track))
}

#[test]
fn ml_options_sigma_prior_residuals_loss_and_bins() {
    let dir = tempfile::tempdir().unwrap();
    let (r, t) = noisy_field(dir.path(), true, 0);
    let json = |extra: &[&str]| -> serde_json::Value {
        let o = locate(&r, &t, extra);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let v = json(&[]);
    let a = &v["sensors"][0];
    assert_eq!(a["id"], "A");
    // The reports' own sigma (2 degrees) is used, not estimated.
    assert!((a["sigma_deg"].as_f64().unwrap() - 2.0).abs() < 1e-9, "{a}");
    assert!((a["x"].as_f64().unwrap() - 2500.0).abs() < 5.0 * a["sd_x"].as_f64().unwrap());
    // A tight compass prior pins the bias. Sensor B's bias is -7 degrees, not 4: pinned
    // there, its residuals contradict the 2 degrees its reports give, and it is unreliable.
    let o = locate(&r, &t, &["--bias-prior", "4,0.001"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["sensors"][0]["bias_deg"].as_f64().unwrap() - 4.0).abs() < 0.01);
    assert_eq!(v["sensors"][0]["status"], "located", "{v}");
    assert_eq!(v["sensors"][1]["status"], "unreliable", "{v}");
    assert!(
        v["sensors"][1]["status_reasons"][0]
            .as_str()
            .unwrap()
            .contains("contradict")
    );
    // Quantised bearings widen the uncertainty.
    let coarse = json(&["--bins", "64"]);
    assert!(coarse["sensors"][0]["sd_x"].as_f64() > a["sd_x"].as_f64());
    // Residuals file.
    let res = dir.path().join("res.csv");
    let o = locate(&r, &t, &["--residuals", res.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&res).unwrap();
    assert!(text.starts_with("sensor,target,time,residual_deg,weight,outlier\n"));
    assert_eq!(text.lines().count(), 201);
    // Wild bearings: the robust loss marks them.
    let (r2, t2) = noisy_field(dir.path(), false, 17);
    let o = locate(
        &r2,
        &t2,
        &["--loss", "andrews", "--residuals", res.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&res).unwrap();
    let flagged = text.lines().filter(|l| l.ends_with(",true")).count();
    assert_eq!(flagged, 200 / 17, "{text}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = v["sensors"][0]["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| w.as_str().unwrap().contains("outliers")),
        "{w:?}"
    );
    // No delay (radio): accepted.
    let o = locate(&r, &t, &["--sound-speed", "none"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Noise growing with range: the estimate stays within its own uncertainty.
    let (r3, t3) = noisy_field(dir.path(), false, 0);
    let v = json_of(&locate(&r3, &t3, &["--noise-model", "range"]));
    let a = &v["sensors"][0];
    assert!(
        (a["x"].as_f64().unwrap() - 2500.0).abs() < 5.0 * a["sd_x"].as_f64().unwrap(),
        "{a}"
    );
}

#[test]
fn bad_sigma_column() {
    let dir = tempfile::tempdir().unwrap();
    let t = write(dir.path(), "t.csv", "time,x,y\n0,0,0\n100,5000,0\n");
    let r = write(
        dir.path(),
        "r.csv",
        "sensor,time,bearing,sigma\nA,1,10,1\nA,2,20,-1\n",
    );
    let o = locate(&r, &t, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("r.csv:3: field 'sigma'"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn crlb_command() {
    let dir = simulated();
    let p = |f: &str| dir.path().join(f).to_str().unwrap().to_string();
    let o = senloc(&[
        "crlb",
        "--truth",
        &p("truth.csv"),
        "--track",
        &p("track.csv"),
        "--reports",
        &p("reports.csv"),
        "--sigma",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let b = v["bounds"].as_array().unwrap();
    assert_eq!(b.len(), 3);
    let known = senloc(&[
        "crlb",
        "--truth",
        &p("truth.csv"),
        "--track",
        &p("track.csv"),
        "--reports",
        &p("reports.csv"),
        "--sigma",
        "1",
        "--bias-known",
        "--format",
        "csv",
    ]);
    let text = String::from_utf8_lossy(&known.stdout);
    assert!(text.starts_with("id,n_reports,bias_known,sigma_deg,crlb_rmse_m"));
    // Knowing the bias never hurts, and the bound scales with sigma.
    let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let known_rmse: f64 = first[4].parse().unwrap();
    assert!(known_rmse <= b[0]["crlb_rmse_m"].as_f64().unwrap());
    let o = senloc(&[
        "crlb",
        "--truth",
        &p("truth.csv"),
        "--track",
        &p("track.csv"),
        "--reports",
        &p("reports.csv"),
        "--sigma",
        "2",
    ]);
    let v2: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r =
        v2["bounds"][0]["crlb_rmse_m"].as_f64().unwrap() / b[0]["crlb_rmse_m"].as_f64().unwrap();
    assert!((r - 2.0).abs() < 1e-9);
    let o = senloc(&[
        "crlb",
        "--truth",
        &p("truth.csv"),
        "--track",
        &p("track.csv"),
        "--reports",
        &p("reports.csv"),
        "--sigma",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn fix_command_every_estimator() {
    let dir = tempfile::tempdir().unwrap();
    // Four stations see an emitter at (400, 300); a fifth bearing in group g1 is wild.
    let mut text = String::from("group,x,y,bearing\n");
    let src = (400.0f64, 300.0f64);
    for (i, (x, y)) in [
        (0.0, 0.0),
        (1000.0, 0.0),
        (1000.0, 1000.0),
        (0.0, 1000.0),
        (500.0, -400.0),
    ]
    .iter()
    .enumerate()
    {
        let b = (src.0 - x).atan2(src.1 - y).to_degrees();
        let noise = [0.8, -0.5, 0.3, -0.9, 0.6][i];
        text.push_str(&format!("g1,{x},{y},{}\n", b + noise));
        text.push_str(&format!("g2,{x},{y},{}\n", b + noise));
    }
    text.push_str("g1,-300,200,170\n");
    text.push_str("lonely,0,0,10\n");
    let obs = write(dir.path(), "o.csv", &text);
    for est in ["mle", "huber", "andrews", "lsq"] {
        let o = senloc(&["fix", "--observations", &obs, "--estimator", est]);
        // The lonely group has one bearing: reported, exit 3 (results written, one group
        // failed), the others still fixed.
        assert_eq!(o.status.code(), Some(3), "{est}");
        assert!(stderr(&o).contains("group 'lonely'"), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let f = v["fixes"].as_array().unwrap();
        assert_eq!(f.len(), 2);
        let g2 = &f[1];
        assert_eq!(g2["group"], "g2");
        assert_eq!(g2["n"], 5);
        let (x, y) = (g2["x"].as_f64().unwrap(), g2["y"].as_f64().unwrap());
        assert!((x - src.0).hypot(y - src.1) < 20.0, "{est}: {g2}");
        for k in ["sd_x", "sd_y", "cov_xy"] {
            assert!(g2[k].is_number(), "{k}");
        }
        assert!(g2["ellipse95"]["semi_major_m"].as_f64().unwrap() > 0.0);
        if est == "andrews" {
            // The wild bearing in g1 is rejected: g1 lands near the source too.
            let g1 = &f[0];
            let (x, y) = (g1["x"].as_f64().unwrap(), g1["y"].as_f64().unwrap());
            assert!((x - src.0).hypot(y - src.1) < 20.0, "{g1}");
        }
    }
    let o = senloc(&["fix", "--observations", &obs, "--tuning", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_accuracy_small() {
    let o = senloc(&["bench", "accuracy", "--trials", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        s.lines()
            .filter(|l| l.starts_with("| 1") || l.starts_with("| 5"))
            .count(),
        6,
        "{s}"
    );
    assert!(s.contains("worst ml/CRLB"));
}

#[test]
fn paper_figures_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = senloc(&["paper", "runs", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["fig12.png", "fig13.svg", "fig15.png"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let o = senloc(&["paper", "table1", "--trials", "3", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "fig16-bias-set-1-target.png",
        "fig17-bias-calculated-1-target.svg",
        "fig22-bias-set-2-targets.png",
        "table1.md",
        "fig19.csv",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // Figure 16 has no bias-calculated chart: Table 1 prints none.
    assert!(
        !dir.path()
            .join("fig16-bias-calculated-1-target.png")
            .exists()
    );
}

#[test]
fn hostile_inputs_are_refused_not_crashed_on() {
    let dir = simulated();
    let r = dir.path().join("reports.csv");
    let t = dir.path().join("track.csv");
    // A GPX nested 100,000 deep: refused, not a stack overflow.
    let n = 100_000;
    let deep = format!(
        "<?xml version=\"1.0\"?>\n<gpx>{}{}</gpx>\n",
        "<a>".repeat(n),
        "</a>".repeat(n)
    );
    let g = write(dir.path(), "deep.gpx", &deep);
    let o = locate(r.to_str().unwrap(), &g, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nested"), "{}", stderr(&o));
    // Results with a position of 1e308: refused by `plot`, not a hang.
    let res = dir.path().join("res.json");
    let o = locate(
        r.to_str().unwrap(),
        t.to_str().unwrap(),
        &["--output", res.to_str().unwrap()],
    );
    assert!(o.status.success());
    let text = std::fs::read_to_string(&res).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let x = v["sensors"][0]["x"].to_string();
    let bad = write(dir.path(), "bad.json", &text.replacen(&x, "1e308", 1));
    let o = senloc(&[
        "plot",
        "--reports",
        r.to_str().unwrap(),
        "--track",
        t.to_str().unwrap(),
        "--results",
        &bad,
        "--out",
        dir.path().join("p").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("too large"), "{}", stderr(&o));
    // A scenario whose track would need 10^8 samples: refused before allocating.
    let sc = std::fs::read_to_string(examples().join("appendix-a.toml")).unwrap();
    let sc = sc
        .replace("range_m = 3000.0", "range_m = 340000000.0")
        .replace("delta_s = 0.5", "delta_s = 0.01")
        .replace("y = 1000.0", "y = 339999000.0");
    let scp = write(dir.path(), "huge.toml", &sc);
    let o = senloc(&[
        "simulate",
        &scp,
        "--out",
        dir.path().join("h").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("delta_s") || e.contains("range"), "{e}");
    let o = senloc(&["bench", "locate", "--sensors", "1000000000"]);
    assert_eq!(o.status.code(), Some(2));
}

/// `bench locate` times each phase of every run, and `--from` times the files an earlier
/// `--out` kept: the same sensors and reports.
#[test]
fn bench_locate_phases_and_the_files_kept() {
    let dir = tempfile::tempdir().unwrap();
    let kept = dir.path().join("f");
    let o = senloc(&[
        "bench",
        "locate",
        "--sensors",
        "40",
        "--reports",
        "8",
        "--repeat",
        "2",
        "--out",
        kept.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let first = String::from_utf8_lossy(&o.stdout).to_string();
    for phase in ["read and join", "solve", "format JSON", "write", "total"] {
        assert!(first.contains(&format!("  {phase}")), "{first}");
    }
    // The field's size as the first run read it: the same files give the same again.
    let size = first
        .split(": ")
        .nth(1)
        .and_then(|t| t.split(" (").next())
        .unwrap()
        .to_string();
    assert!(size.ends_with(" reports"), "{first}");
    assert!(first.contains("2 run(s)"), "{first}");
    assert!(first.contains("mean radial error"), "{first}");
    let o = senloc(&[
        "bench",
        "locate",
        "--from",
        kept.to_str().unwrap(),
        "--repeat",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let again = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(again.contains(&size), "{size}: {again}");
    assert!(again.contains("files given"), "{again}");
}

#[test]
fn a_wrong_given_bias_is_overruled_unless_trusted() {
    // The appendix A field's sensors have bias 0; the compass says 3 degrees.
    let dir = simulated();
    let r = dir.path().join("reports.csv");
    let t = dir.path().join("track.csv");
    let (r, t) = (r.to_str().unwrap(), t.to_str().unwrap());
    let checked = locate(r, t, &["--temperature", "15", "--bias", "3"]);
    let j = json_of(&checked);
    let err = stderr(&checked);
    for s in j["sensors"].as_array().unwrap() {
        assert_eq!(s["bias_estimated"], true, "{s}");
        assert!(s["bias_deg"].as_f64().unwrap().abs() < 0.01, "{s}");
        let w = s["warnings"][0].as_str().unwrap();
        assert!(
            w.contains("from the 3.0") && w.contains("--trust-bias"),
            "{w}"
        );
        assert!(err.contains(w), "{err}");
    }
    let trusted = locate(
        r,
        t,
        &["--temperature", "15", "--bias", "3", "--trust-bias"],
    );
    let j = json_of(&trusted);
    for s in j["sensors"].as_array().unwrap() {
        assert_eq!(s["bias_estimated"], false, "{s}");
        assert!((s["bias_deg"].as_f64().unwrap() - 3.0).abs() < 1e-9, "{s}");
        assert!(s["warnings"].as_array().unwrap().is_empty(), "{s}");
    }
    // The true bias is kept, without a warning.
    let right = json_of(&locate(r, t, &["--temperature", "15", "--bias", "0"]));
    for s in right["sensors"].as_array().unwrap() {
        assert_eq!(s["bias_estimated"], false, "{s}");
        assert!(s["warnings"].as_array().unwrap().is_empty(), "{s}");
    }
}

/// The two-target field of table 1, simulated, with one track file per target.
fn two_targets() -> (tempfile::TempDir, String, [String; 2]) {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc(&[
        "simulate",
        examples().join("table1-two-targets.toml").to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let all = std::fs::read_to_string(dir.path().join("track.csv")).unwrap();
    let (head, rows) = all.split_once('\n').unwrap();
    let file = |target: &str, name: &str| {
        let mine: String = rows
            .lines()
            .filter(|l| l.starts_with(&format!("{target},")))
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(!mine.is_empty());
        write(dir.path(), name, &format!("{head}\n{mine}"))
    };
    let tracks = [file("T1", "t1.csv"), file("T2", "t2.csv")];
    let reports = dir.path().join("reports.csv").to_str().unwrap().to_string();
    (dir, reports, tracks)
}

#[test]
fn track_takes_several_files_after_one_flag_as_after_one_flag_each() {
    let (dir, r, [t1, t2]) = two_targets();
    let whole = dir.path().join("track.csv");
    let run = |tracks: &[&str]| {
        let mut a = vec!["locate", "--reports", &r];
        a.extend_from_slice(tracks);
        a.extend_from_slice(&["--temperature", "0", "--format", "json"]);
        let o = senloc(&a);
        assert_eq!(o.status.code(), Some(0), "{tracks:?}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["sensors"].clone()
    };
    let one_flag = run(&["--track", &t1, &t2]);
    assert_eq!(one_flag.as_array().unwrap().len(), 3);
    assert_eq!(one_flag, run(&["--track", &t1, "--track", &t2]));
    // The two targets in one file are the same field.
    let both = run(&["--track", whole.to_str().unwrap()]);
    for (a, b) in one_flag
        .as_array()
        .unwrap()
        .iter()
        .zip(both.as_array().unwrap())
    {
        let d = (a["x"].as_f64().unwrap() - b["x"].as_f64().unwrap())
            .hypot(a["y"].as_f64().unwrap() - b["y"].as_f64().unwrap());
        assert!(d < 1e-9, "{a} {b}");
    }
}

#[test]
fn a_settings_file_gives_what_the_flags_of_the_same_settings_give() {
    let (dir, r, [t1, t2]) = two_targets();
    let run = |extra: &[&str]| {
        let mut a = vec![
            "locate",
            "--reports",
            &r,
            "--track",
            &t1,
            &t2,
            "--format",
            "json",
        ];
        a.extend_from_slice(extra);
        senloc(&a)
    };
    let file = write(
        dir.path(),
        "config.json",
        r#"{"sound_speed_m_s": 331.5, "loss": "huber", "method": "ml"}"#,
    );
    let by_file = run(&["--settings", &file]);
    assert_eq!(by_file.status.code(), Some(0), "{}", stderr(&by_file));
    let by_flags = run(&["--sound-speed", "331.5", "--loss", "huber"]);
    assert_eq!(by_file.stdout, by_flags.stdout);
    let v: serde_json::Value = serde_json::from_slice(&by_file.stdout).unwrap();
    assert_eq!(v["run"]["loss"], "huber");
    assert_eq!(v["run"]["sound_speed_m_s"], 331.5);
    // The settings matter: the defaults give other answers.
    assert_ne!(run(&[]).stdout, by_file.stdout);
}

#[test]
fn a_bad_settings_file_is_refused_by_file_line_and_field_with_nothing_written() {
    let (dir, r, [t1, _]) = two_targets();
    let out = dir.path().join("out.json");
    let refused = |name: &str, text: &str, extra: &[&str], want: &[&str]| {
        let file = write(dir.path(), name, text);
        let mut a = vec![
            "locate",
            "--reports",
            &r,
            "--track",
            &t1,
            "--settings",
            &file,
        ];
        a.extend_from_slice(&["--output", out.to_str().unwrap()]);
        a.extend_from_slice(extra);
        let o = senloc(&a);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        for w in want {
            assert!(stderr(&o).contains(w), "{name}: {w}: {}", stderr(&o));
        }
        assert!(!out.exists());
    };
    // The station's own range of sound speed is the command line's: 200 to 2000 m/s.
    refused(
        "slow.json",
        "{\n  \"sound_speed_m_s\": 150\n}",
        &[],
        &["slow.json: line 2", "sound_speed_m_s", "200 to 2000"],
    );
    refused(
        "classic.json",
        "{\"method\": \"classic\",\n \"loss\": \"huber\"}",
        &[],
        &["classic.json: line 2", "loss", "1975 method"],
    );
    refused(
        "typo.json",
        "{\"sound_sped_m_s\": 340}",
        &[],
        &["typo.json: line 1", "unknown field `sound_sped_m_s`"],
    );
    refused("both.json", "{}", &["--temperature", "10"], &["--settings"]);
    refused(
        "ml.json",
        "{\"method\": \"classic\"}",
        &["--sigma", "1"],
        &["belong to --method ml"],
    );
}

#[test]
fn station_export_says_the_command_that_derives_its_field_again() {
    let (dir, r, [t1, t2]) = two_targets();
    let db = dir.path().join("station.sqlite");
    let db = db.to_str().unwrap();
    let o = senloc(&[
        "station",
        "import",
        "--db",
        db,
        "--reports",
        &r,
        "--track",
        &t1,
        &t2,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A folder whose name a shell would split and unquote: the command printed quotes it.
    let out = dir.path().join("the export's  files");
    let o = senloc(&[
        "station",
        "export",
        "--db",
        db,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let line = e
        .lines()
        .find_map(|l| l.split_once("again with: senloc "))
        .map(|(_, c)| c.to_string())
        .unwrap_or_else(|| panic!("{e}"));
    assert_eq!(line.matches("track-").count(), 2, "{line}");
    // Run as pasted into a POSIX shell (the binary is `$0`, so only the line is parsed).
    let again = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("\"$0\" {line} --format json"))
        .arg(env!("CARGO_BIN_EXE_senloc"))
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(0), "{line}: {}", stderr(&again));
    // The same field as the files imported, with the station's (default) settings.
    let direct = senloc(&[
        "locate",
        "--reports",
        &r,
        "--track",
        &t1,
        &t2,
        "--format",
        "json",
    ]);
    let sensors = |o: &Output| {
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["sensors"].clone()
    };
    let (x, y) = (sensors(&again), sensors(&direct));
    assert_eq!(x.as_array().unwrap().len(), 3);
    for (a, b) in x.as_array().unwrap().iter().zip(y.as_array().unwrap()) {
        let d = (a["x"].as_f64().unwrap() - b["x"].as_f64().unwrap())
            .hypot(a["y"].as_f64().unwrap() - b["y"].as_f64().unwrap());
        assert!(d < 1e-9, "{a} {b}");
    }
}
