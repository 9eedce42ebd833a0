//! End-to-end tests of `senloc plot`: simulate, locate, plot; the files it writes and how it
//! refuses a bad results file.

use crate::util::{names, s, senloc, stderr};

use std::path::{Path, PathBuf};
use std::process::Output;

/// The appendix A field, simulated with seed 3 and located, in a fresh folder.
struct Field {
    dir: tempfile::TempDir,
}

impl Field {
    fn new(method: &str) -> Field {
        let dir = tempfile::tempdir().unwrap();
        let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/appendix-a.toml");
        let o = senloc(&[
            "simulate",
            s(&scenario),
            "--seed",
            "3",
            "--out",
            s(dir.path()),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let f = Field { dir };
        let o = senloc(&[
            "locate",
            "--reports",
            s(&f.path("reports.csv")),
            "--track",
            s(&f.path("track.csv")),
            "--method",
            method,
            "--output",
            s(&f.path("results.json")),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        f
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn plot(&self, results: &Path, extra: &[&str]) -> Output {
        let out = self.path("plots");
        let (r, t, tr) = (
            self.path("reports.csv"),
            self.path("track.csv"),
            self.path("truth.csv"),
        );
        let mut a = vec![
            "plot",
            "--reports",
            s(&r),
            "--track",
            s(&t),
            "--results",
            s(results),
            "--truth",
            s(&tr),
            "--out",
            s(&out),
        ];
        a.extend_from_slice(extra);
        senloc(&a)
    }
}

fn assert_png(p: &Path) {
    let b = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
    assert_eq!(&b[12..16], b"IHDR", "{}", p.display());
    let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
    assert_eq!(w, 1600, "{}", p.display());
}

#[test]
fn help() {
    let o = senloc(&["plot", "--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--reports",
        "--track",
        "--results",
        "--truth",
        "--out",
        "--sensor",
    ] {
        assert!(text.contains(flag), "no {flag} in: {text}");
    }
}

#[test]
fn plots_every_sensor_and_the_field() {
    let f = Field::new("ml");
    let o = f.plot(&f.path("results.json"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrote 8 plots"), "{}", stderr(&o));
    let dir = f.path("plots");
    assert_eq!(
        names(&dir),
        [
            "field.png",
            "field.svg",
            "sensor-DR100.png",
            "sensor-DR100.svg",
            "sensor-DR1000.png",
            "sensor-DR1000.svg",
            "sensor-DR500.png",
            "sensor-DR500.svg",
        ]
    );
    for n in ["field", "sensor-DR100", "sensor-DR500", "sensor-DR1000"] {
        assert_png(&dir.join(format!("{n}.png")));
    }
    let svg = std::fs::read_to_string(dir.join("sensor-DR500.svg")).unwrap();
    for text in [
        "Sensor DR500: located by ml",
        "x (m, east)",
        "y (m, north)",
        "95% error ellipse",
    ] {
        assert!(svg.contains(text), "sensor-DR500.svg lacks '{text}'");
    }
    let svg = std::fs::read_to_string(dir.join("field.svg")).unwrap();
    assert!(svg.contains("Sensor field: 3 sensors located"));
}

#[test]
fn only_the_sensors_asked_for_and_classic_results() {
    let f = Field::new("classic");
    let o = f.plot(
        &f.path("results.json"),
        &["--sensor", "DR500", "--note", "track ASSUMED: a test"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        names(&f.path("plots")),
        [
            "field.png",
            "field.svg",
            "sensor-DR500.png",
            "sensor-DR500.svg"
        ]
    );
    let svg = std::fs::read_to_string(f.path("plots/sensor-DR500.svg")).unwrap();
    assert!(svg.contains("track ASSUMED: a test"));
    assert!(svg.contains("located by classic"));

    let o = f.plot(&f.path("results.json"), &["--sensor", "DR7"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--sensor 'DR7'"), "{}", stderr(&o));
}

#[test]
fn bad_results_file_is_exit_2_naming_it() {
    let f = Field::new("ml");
    let cases = [
        ("not-json.json", "{\"sensors\": [", vec!["not JSON"]),
        (
            "no-sensors.json",
            "{\"located\": []}",
            vec!["missing field `sensors`"],
        ),
        (
            "bad-x.json",
            "{\"sensors\": [{\"id\": \"DR100\", \"x\": \"east\", \"y\": 1, \"bias_deg\": 0}]}",
            vec!["field 'sensors[0].x'", "expected f64"],
        ),
        (
            "bad-ellipse.json",
            "{\"sensors\": [{\"id\": \"DR100\", \"x\": 1, \"y\": 1, \"bias_deg\": 0, \
             \"ellipse95\": {\"semi_major_m\": 1}}]}",
            vec!["field 'sensors[0].ellipse95'", "semi_minor_m"],
        ),
        (
            "stranger.json",
            "{\"sensors\": [{\"id\": \"X9\", \"x\": 1, \"y\": 1, \"bias_deg\": 0}]}",
            vec!["sensor 'X9' is not in the reports"],
        ),
    ];
    for (name, text, wants) in cases {
        let p = f.path(name);
        std::fs::write(&p, text).unwrap();
        let o = f.plot(&p, &[]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert!(
            e.contains(s(&p)),
            "{name}: the message does not name the file: {e}"
        );
        for w in wants {
            assert!(e.contains(w), "{name}: no '{w}' in: {e}");
        }
    }
    let missing = f.path("missing.json");
    let o = f.plot(&missing, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(s(&missing)), "{}", stderr(&o));
}

/// A file's bytes, to show that a refused run left it as it was.
fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_plot_over_an_input_is_refused_with_exit_2_and_the_input_untouched() {
    let f = Field::new("ml");
    let plots = f.path("plots");
    std::fs::create_dir(&plots).unwrap();
    // The track as the field's SVG, the truth as a sensor's PNG: each an input of the run.
    let track = plots.join("field.svg");
    let truth = plots.join("sensor-DR500.png");
    std::fs::copy(f.path("track.csv"), &track).unwrap();
    std::fs::copy(f.path("truth.csv"), &truth).unwrap();
    let (track_was, truth_was) = (bytes(&track), bytes(&truth));
    for (flag, input, track_arg, truth_arg) in [
        ("--track", &track, track.clone(), f.path("truth.csv")),
        ("--truth", &truth, f.path("track.csv"), truth.clone()),
    ] {
        let o = senloc(&[
            "plot",
            "--reports",
            s(&f.path("reports.csv")),
            "--track",
            s(&track_arg),
            "--results",
            s(&f.path("results.json")),
            "--truth",
            s(&truth_arg),
            "--out",
            s(&plots),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag}: {e}");
        assert!(
            e.contains(&format!("is the same file as {flag} {}", input.display())),
            "{flag}: {e}"
        );
        assert_eq!(names(&plots), ["field.svg", "sensor-DR500.png"], "{flag}");
    }
    assert_eq!(bytes(&track), track_was);
    assert_eq!(bytes(&truth), truth_was);

    // locate --plot: the maps are named once the sensors are located, and refused before
    // the results are written.
    let reports = plots.join("sensor-DR1000.svg");
    std::fs::copy(f.path("reports.csv"), &reports).unwrap();
    let reports_was = bytes(&reports);
    let out = f.path("again.json");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&f.path("track.csv")),
        "--output",
        s(&out),
        "--plot",
        s(&plots),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("is the same file as --reports"), "{e}");
    assert!(!out.exists(), "the results were written: {e}");
    assert_eq!(bytes(&reports), reports_was);
    assert_eq!(
        names(&plots),
        ["field.svg", "sensor-DR1000.svg", "sensor-DR500.png"]
    );
}

#[test]
fn past_the_bound_on_maps_the_run_says_how_many_it_left_out() {
    // 101 sensors, each 300 m off its own target's track, the tracks 10 km apart.
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/appendix-a.toml"),
    )
    .unwrap();
    let (head, rest) = base.split_once("[[sensor]]").unwrap();
    let tail = &rest[rest.find("[input_error]").unwrap()..];
    let n = 101;
    let mut toml = head.to_string();
    for k in 0..n {
        toml.push_str(&format!(
            "[[sensor]]\nid = \"S{k:03}\"\nx = 2500.0\ny = {}\nbias_deg = 0.0\n\n",
            10_000 * k + 300
        ));
    }
    for k in 0..n {
        toml.push_str(&format!(
            "[[target]]\nid = \"T{k:03}\"\ncourse_deg = 90.0\nx = 0.0\ny = {}\nz = 200.0\n\
             t_ref = 0.0\nspeed = 50.0\n\n",
            10_000 * k
        ));
    }
    toml.push_str(tail);
    let scenario = dir.path().join("many.toml");
    std::fs::write(&scenario, toml).unwrap();
    let p = |name: &str| dir.path().join(name);
    let o = senloc(&["simulate", s(&scenario), "--out", s(dir.path())]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plots = p("plots");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&p("reports.csv")),
        "--track",
        s(&p("track.csv")),
        "--output",
        s(&p("results.json")),
        "--plot",
        s(&plots),
    ]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains(&format!(
            "--plot {}: 100 sensors mapped one by one (at most 100 a run, the first by id), \
             1 left out",
            plots.display()
        )),
        "{e}"
    );
    assert!(e.contains("senloc plot --sensor ID"), "{e}");
    let files = names(&plots);
    assert_eq!(files.len(), 2 * 101, "{files:?}");
    assert!(files.contains(&"sensor-S099.svg".to_string()));
    assert!(
        !files.iter().any(|f| f.starts_with("sensor-S100")),
        "{files:?}"
    );
    // The one left out is mapped when asked for.
    let o = senloc(&[
        "plot",
        "--reports",
        s(&p("reports.csv")),
        "--track",
        s(&p("track.csv")),
        "--results",
        s(&p("results.json")),
        "--sensor",
        "S100",
        "--out",
        s(&p("one")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("left out"), "{}", stderr(&o));
    assert_eq!(
        names(&p("one")),
        [
            "field.png",
            "field.svg",
            "sensor-S100.png",
            "sensor-S100.svg"
        ]
    );
}
