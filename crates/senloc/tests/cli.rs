//! End-to-end tests of the `senloc` binary: exit codes, messages, the files it writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn senloc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_senloc"))
        .args(args)
        .output()
        .expect("run senloc")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// Simulates the appendix A field into a fresh folder.
fn simulated() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc(&[
        "simulate",
        examples().join("appendix-a.toml").to_str().unwrap(),
        "--seed",
        "3",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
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
    for bias in ["estimate", "0"] {
        let o = locate(
            r.to_str().unwrap(),
            t.to_str().unwrap(),
            &["--bias", bias, "--temperature", "15", "--passes", "8"],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let sensors = v["sensors"].as_array().unwrap();
        assert_eq!(sensors.len(), 3);
        for s in sensors {
            let off: f64 = s["id"].as_str().unwrap()[2..].parse().unwrap();
            let (x, y) = (s["x"].as_f64().unwrap(), s["y"].as_f64().unwrap());
            // Noise-free, 100000 bins: the 1975 method is within a metre.
            assert!((x - 2500.0).hypot(y - off) < 1.0, "{s}");
            assert_eq!(s["method"], "classic");
            assert!(s["n_reports"].as_u64().unwrap() > 10);
        }
    }
    // CSV output, to a file.
    let out = dir.path().join("out.csv");
    let o = locate(
        r.to_str().unwrap(),
        t.to_str().unwrap(),
        &["--format", "csv", "--output", out.to_str().unwrap()],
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
            "sensor,time,bearing\nA,1,2\nA,25,3\n",
            "r.csv:3",
            &["time", "span"],
        ),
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
    assert_eq!(o.status.code(), Some(2));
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
        vec!["--passes", "1"],
        vec!["--increment", "0"],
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
}
