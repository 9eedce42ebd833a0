//! The maps of a data set and its results ([`senloc_plot::write_plots`]): which files, under
//! which names, what the whole field's map says about the sensors not located, and where a
//! report puts the target (checked against the closed form of a straight leg).

use senloc_core::{Leg, Observation, SampledTrack, Track, TrackSample};
use senloc_io::{
    Dataset, Ellipse95, SensorFailure, SensorPass, SensorReports, SensorResult, TruthRow,
};
use senloc_plot::{PlotError, PlotOptions, layer_of, track_lines, write_plots};

use crate::util::{out_dir, png_size, svg, texts};

/// Target speed (m/s) and distance (m) of every sensor north of the track.
const V: f64 = 50.0;
const D: f64 = 1000.0;

/// A leg due east along y = 0, at x = 0 when t = 0.
fn leg() -> Leg {
    Leg {
        course: 90f64.to_radians(),
        speed: V,
        x_ref: 0.0,
        y_ref: 0.0,
        t_ref: 0.0,
        z: 0.0,
    }
}

/// The compass bearing from a sensor at (0, D) to the target at x on the track.
fn bearing_to(x: f64) -> f64 {
    x.atan2(-D)
}

/// Sensors `ids`, each at (0, D), hearing the target at reception times `times` with no
/// delay (the bearings only need to be plausible here).
fn dataset(ids: &[&str], times: &[f64]) -> Dataset {
    Dataset {
        tracks: vec![("truck".into(), Track::Leg(leg()))],
        sensors: ids
            .iter()
            .map(|id| SensorReports {
                id: (*id).into(),
                passes: vec![SensorPass {
                    track_index: 0,
                    reports: times
                        .iter()
                        .map(|&t| Observation::new(t, bearing_to(V * t)))
                        .collect(),
                    lines: (2..2 + times.len()).collect(),
                }],
                skipped: Vec::new(),
            })
            .collect(),
    }
}

fn located(id: &str) -> SensorResult {
    SensorResult {
        id: id.into(),
        x: 3.0,
        y: D - 4.0,
        bias_deg: 2.0,
        n_reports: 5,
        method: "ml".into(),
        bias_estimated: true,
        ellipse95: Some(Ellipse95 {
            semi_major_m: 30.0,
            semi_minor_m: 10.0,
            orientation_deg: 30.0,
        }),
        ..SensorResult::default()
    }
}

fn file_names(files: &[std::path::PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn maps_are_named_safely_and_never_overwrite_each_other() {
    let (_keep, dir) = out_dir();
    let dir = dir.join("names");
    let ids = ["a/b", "a_b", "A", "a", ".."];
    let ds = dataset(&ids, &[-20.0, -10.0, 0.0, 10.0, 20.0]);
    let results: Vec<SensorResult> = ids.iter().map(|id| located(id)).collect();
    let files = write_plots(&ds, &results, None, &dir, &PlotOptions::default()).unwrap();
    let expect: Vec<String> = [
        "field",
        "sensor-a_b",
        "sensor-a_b-2",
        "sensor-A",
        "sensor-a-2",
        "sensor-_..",
    ]
    .iter()
    .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
    .collect();
    assert_eq!(file_names(&files), expect);
    for f in &files {
        assert!(f.starts_with(&dir) && f.is_file(), "{}", f.display());
    }
    let (w, _) = png_size(&files[0]);
    assert_eq!(w, 1600);
    // Each map is its own sensor's, whatever its file is called.
    let t = texts(&svg(&dir.join("sensor-a_b-2.svg")));
    assert!(
        t.iter()
            .any(|l| l == "Sensor a_b: located by ml from 5 bearings"),
        "{t:?}"
    );
}

#[test]
fn only_the_sensors_asked_for_are_mapped_and_the_field_names_the_others() {
    let (_keep, dir) = out_dir();
    let dir = dir.join("field");
    let ds = dataset(&["S1", "S2", "S3"], &[-20.0, -10.0, 0.0, 10.0, 20.0]);
    let results = vec![located("S1"), located("S2")];
    let truth: Vec<TruthRow> = ["S1", "S2", "S4"]
        .iter()
        .map(|s| TruthRow {
            sensor: (*s).into(),
            x: 0.0,
            y: D,
            bias_deg: 2.0,
        })
        .collect();
    let opts = PlotOptions {
        only: Some(vec!["S2".into()]),
        failed: vec![SensorFailure {
            id: "S3".into(),
            error: "too few reports".into(),
            ..SensorFailure::default()
        }],
        note: Some("a test note".into()),
        ..PlotOptions::default()
    };
    let files = write_plots(&ds, &results, Some(&truth), &dir, &opts).unwrap();
    assert_eq!(
        file_names(&files),
        ["field.png", "field.svg", "sensor-S2.png", "sensor-S2.svg"]
    );
    // The panel wraps its lines: look for the texts in them joined.
    let t = texts(&svg(&dir.join("field.svg"))).join(" ");
    // S1 and S2 are 5 m from their truth (3, -4).
    for want in [
        "Sensor field: 2 sensors located, 1 not",
        "S1: 95% semi-axes 30.0 m and 10.0 m, 5.00 m from the truth",
        "S3: not located",
        "too few reports",
        "S4: not located",
        "in the truth file only",
        "a test note",
        "target at each report placed with sound at 340.5 m/s",
    ] {
        assert!(t.contains(want), "no '{want}' in {t}");
    }
    let t = texts(&svg(&dir.join("sensor-S2.svg"))).join(" ");
    for want in [
        "Sensor S2: located by ml from 5 bearings",
        "method ml, 5 reports, bias estimated",
        "bias 2.00 deg",
        "truth: x 0.00 m, y 1000.00 m, bias 2.00 deg",
        "distance from the truth: 5.00 m",
    ] {
        assert!(t.contains(want), "no '{want}' in {t}");
    }
}

#[test]
fn each_report_puts_the_target_where_its_sound_left_it() {
    // Sound emitted at tau from x = V tau reaches the sensor at (0, D) at
    // t = tau + sqrt((V tau)^2 + D^2) / c.
    let c = 340.0;
    let taus = [-30.0, -7.5, 0.0, 4.0, 25.0];
    let times: Vec<f64> = taus
        .iter()
        .map(|&tau: &f64| tau + (V * tau).hypot(D) / c)
        .collect();
    let ds = dataset(&["S1"], &times);
    let r = SensorResult {
        x: 0.0,
        y: D,
        ..located("S1")
    };
    let truth = TruthRow {
        sensor: "S1".into(),
        x: 1.0,
        y: D + 1.0,
        bias_deg: 2.5,
    };
    let layer = layer_of(&ds, &r, Some(&truth), c);
    assert_eq!(layer.reports.len(), taus.len());
    for (m, &tau) in layer.reports.iter().zip(&taus) {
        assert!(
            (m.target[0] - V * tau).abs() < 1e-6 && m.target[1].abs() < 1e-9,
            "tau {tau}: {:?}",
            m.target
        );
    }
    // Without a delay the target is where it was at reception.
    let layer = layer_of(&ds, &r, None, f64::INFINITY);
    for (m, &t) in layer.reports.iter().zip(&times) {
        assert!((m.target[0] - V * t).abs() < 1e-9, "{t}: {:?}", m.target);
    }
    let layer = layer_of(&ds, &r, Some(&truth), c);
    assert_eq!(layer.estimate, Some([0.0, D]));
    assert_eq!(layer.truth, Some([1.0, D + 1.0]));
    assert!((layer.bias - 2f64.to_radians()).abs() < 1e-15);
    let e = layer.ellipse.unwrap();
    assert_eq!((e.semi_major, e.semi_minor), (30.0, 10.0));
    assert!((e.orientation - 30f64.to_radians()).abs() < 1e-15);
}

#[test]
fn tracks_become_polylines() {
    let samples = vec![
        TrackSample {
            t: 0.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        TrackSample {
            t: 10.0,
            x: 100.0,
            y: 50.0,
            z: 0.0,
        },
    ];
    let ds = Dataset {
        tracks: vec![
            ("leg".into(), Track::Leg(leg())),
            (
                "gps".into(),
                Track::Sampled(SampledTrack::new(samples).unwrap()),
            ),
        ],
        sensors: Vec::new(),
    };
    let lines = track_lines(&ds);
    assert_eq!(lines[0].name, "leg");
    // A leg: 200 km through its reference point, along its course.
    let [a, b] = [lines[0].points[0], lines[0].points[1]];
    assert!(
        (a[0] + 1e5).abs() < 1e-6 && (b[0] - 1e5).abs() < 1e-6,
        "{a:?} {b:?}"
    );
    assert!(a[1].abs() < 1e-6 && b[1].abs() < 1e-6);
    assert_eq!(lines[1].name, "gps");
    assert_eq!(lines[1].points, vec![[0.0, 0.0], [100.0, 50.0]]);
}

#[test]
fn a_folder_that_cannot_be_made_is_an_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let dir = file.join("plots");
    let ds = dataset(&["S1"], &[0.0, 1.0]);
    match write_plots(&ds, &[located("S1")], None, &dir, &PlotOptions::default()) {
        Err(e @ PlotError::Folder { .. }) => {
            assert!(e.to_string().contains(&*dir.to_string_lossy()), "{e}")
        }
        other => panic!("expected a folder error, got {other:?}"),
    }
}
