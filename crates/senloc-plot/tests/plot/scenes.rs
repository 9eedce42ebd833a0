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

/// `n` sensors and `n` targets, target k flying east along y = 4000 k from x = 0 to 5000 m
/// (a sample a second) and sensor k 300 m north of its middle hearing it `per` times;
/// each sensor located where it is. A neighbour's track is 3700 m off or more.
fn rows(n: usize, per: usize) -> (Dataset, Vec<SensorResult>) {
    let y = |k: usize| 4000.0 * k as f64;
    let tracks = (0..n)
        .map(|k| {
            let samples = (0..=100)
                .map(|i| TrackSample {
                    t: f64::from(i),
                    x: V * f64::from(i),
                    y: y(k),
                    z: 0.0,
                })
                .collect();
            (
                format!("T{k:04}"),
                Track::Sampled(SampledTrack::new(samples).unwrap()),
            )
        })
        .collect();
    let sensors = (0..n)
        .map(|k| SensorReports {
            id: format!("S{k:04}"),
            passes: vec![SensorPass {
                track_index: k,
                reports: (0..per)
                    .map(|i| {
                        let t = 100.0 * (i as f64 + 0.5) / per as f64;
                        Observation::new(t, (V * t - 2500.0).atan2(-300.0))
                    })
                    .collect(),
                lines: (2..2 + per).collect(),
            }],
            skipped: Vec::new(),
        })
        .collect();
    let results = (0..n)
        .map(|k| SensorResult {
            x: 2500.0,
            y: y(k) + 300.0,
            ..located(&format!("S{k:04}"))
        })
        .collect();
    (Dataset { tracks, sensors }, results)
}

/// The tracks a map was given, by name (the others stay in its list empty).
fn drawn_tracks(plot: &senloc_plot::FieldPlot) -> Vec<&str> {
    plot.tracks
        .iter()
        .filter(|t| !t.points.is_empty())
        .map(|t| t.name.as_str())
        .collect()
}

/// The CPU time of this thread (s), where there is a clock of it; the wall clock elsewhere.
fn cpu_seconds() -> f64 {
    #[cfg(unix)]
    {
        let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
        t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
    }
    #[cfg(not(unix))]
    {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
    }
}

/// Building the maps (the layers, the tracks each map is given) is linear: plot_scenes
/// builds them on the calling thread, so its CPU time is their cost.
#[test]
fn building_the_maps_is_linear_in_sensors_and_targets() {
    let opts = PlotOptions {
        max_maps: usize::MAX,
        ..PlotOptions::default()
    };
    let dir = std::path::Path::new("unused");
    let sizes = [rows(40, 40), rows(400, 40)];
    let time = |(ds, results): &(Dataset, Vec<SensorResult>)| {
        let t0 = cpu_seconds();
        let scenes = senloc_plot::plot_scenes(ds, results, None, dir, &opts);
        let dt = cpu_seconds() - t0;
        assert_eq!(scenes.maps.len(), results.len());
        // Each map shows its own sensor's track and no other: the next is 3700 m off a
        // frame about 3800 m high around the sensor.
        for (k, m) in scenes.maps.iter().enumerate() {
            assert_eq!(drawn_tracks(&m.plot), [format!("T{k:04}")], "map {k}");
        }
        dt
    };
    // The least of several runs, the sizes taking turns: other work on the machine (the
    // caches it takes) only ever adds time, and a busy spell then weighs on both.
    let (mut small, mut large) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..7 {
        small = small.min(time(&sizes[0]));
        large = large.min(time(&sizes[1]));
    }
    // Linear is 10; sensors times targets would be 100.
    assert!(
        large / small <= 20.0,
        "40 sensors and targets {small:.4} s, 400 {large:.4} s: ratio {:.1}",
        large / small
    );
}

#[test]
fn a_map_takes_only_the_pieces_of_a_long_track_in_its_frame() {
    // One 100 km track sampled every 10 m, a sensor at its middle hearing it within 1 km.
    let samples: Vec<TrackSample> = (0..=10_000)
        .map(|i| TrackSample {
            t: f64::from(i),
            x: 10.0 * f64::from(i) - 50_000.0,
            y: 0.0,
            z: 0.0,
        })
        .collect();
    let times: Vec<f64> = (0..=20).map(|i| 4900.0 + 10.0 * f64::from(i)).collect();
    let mut ds = dataset(&["S1"], &times);
    ds.tracks = vec![(
        "long".into(),
        Track::Sampled(SampledTrack::new(samples).unwrap()),
    )];
    let r = SensorResult {
        x: 0.0,
        y: 300.0,
        ..located("S1")
    };
    let opts = PlotOptions {
        sound_speed: f64::INFINITY,
        ..PlotOptions::default()
    };
    let scenes = senloc_plot::plot_scenes(&ds, &[r], None, std::path::Path::new("x"), &opts);
    let pts = &scenes.maps[0].plot.tracks[0].points;
    // Every point the reports span is there, in order, and little more: the frame is a
    // few km wide, a piece 640 m.
    let inside: Vec<[f64; 2]> = (0..=200)
        .map(|i| [10.0 * f64::from(i) - 1000.0, 0.0])
        .collect();
    let start = pts
        .iter()
        .position(|p| *p == inside[0])
        .expect("x = -1000 kept");
    assert_eq!(&pts[start..start + inside.len()], &inside[..]);
    assert!(pts.len() < 1500, "{} of 10001 points kept", pts.len());
    // The whole field's map, framed by the same sensor, takes the same few.
    assert!(scenes.field.plot.tracks[0].points.len() < 1500);
}

#[test]
fn past_the_bound_the_first_sensors_by_id_are_mapped() {
    let ids = ["g", "b", "f", "a", "e", "c", "d"];
    let results: Vec<SensorResult> = ids.iter().map(|id| located(id)).collect();
    let dir = std::path::Path::new("plots");
    let opts = PlotOptions {
        max_maps: 3,
        ..PlotOptions::default()
    };
    let paths = senloc_plot::plot_paths(&results, dir, &opts);
    assert_eq!((paths.maps(), paths.left_out), (3, 4));
    // a, b and c, in the results' order.
    assert_eq!(
        file_names(&paths.files()),
        [
            "field.png",
            "field.svg",
            "sensor-b.png",
            "sensor-b.svg",
            "sensor-a.png",
            "sensor-a.svg",
            "sensor-c.png",
            "sensor-c.svg"
        ]
    );
    // The library's own bound.
    let many: Vec<SensorResult> = (0..senloc_plot::MAX_SENSOR_MAPS + 50)
        .map(|i| located(&format!("S{i:03}")))
        .collect();
    let paths = senloc_plot::plot_paths(&many, dir, &PlotOptions::default());
    assert_eq!(
        (paths.maps(), paths.left_out),
        (senloc_plot::MAX_SENSOR_MAPS, 50)
    );
    assert_eq!(paths.files().len(), 2 * (senloc_plot::MAX_SENSOR_MAPS + 1));
}

#[test]
fn a_map_draws_at_most_its_bound_of_tracks_and_reports() {
    use senloc_plot::{MAX_MAP_REPORTS, MAX_MAP_TRACKS};
    // 600 tracks crossing the sensor's frame north-south, 12,000 reports of the last
    // (north at 100 m/s from y = -5000 at t = 0).
    let n_tracks = MAX_MAP_TRACKS + 100;
    let n_reports = 12_000;
    let times: Vec<f64> = (0..n_reports).map(|i| f64::from(i) * 1e-3).collect();
    let mut ds = dataset(&["S1", "S2"], &times);
    ds.sensors[0].passes[0].track_index = n_tracks - 1;
    ds.sensors[1].passes[0].reports.truncate(10);
    ds.tracks = (0..n_tracks)
        .map(|k| {
            let x = k as f64 - 300.0;
            let samples = vec![
                TrackSample {
                    t: 0.0,
                    x,
                    y: -5000.0,
                    z: 0.0,
                },
                TrackSample {
                    t: 100.0,
                    x,
                    y: 5000.0,
                    z: 0.0,
                },
            ];
            (
                format!("T{k}"),
                Track::Sampled(SampledTrack::new(samples).unwrap()),
            )
        })
        .collect();
    let results = vec![located("S1"), located("S2")];
    let opts = PlotOptions {
        sound_speed: f64::INFINITY,
        ..PlotOptions::default()
    };
    let scenes = senloc_plot::plot_scenes(&ds, &results, None, std::path::Path::new("x"), &opts);
    let map = &scenes.maps[0].plot;
    let drawn = drawn_tracks(map);
    assert_eq!(drawn.len(), MAX_MAP_TRACKS);
    // The track the sensor heard is kept though it is the last, and its reports point at
    // it; the others are the first 499, in order.
    let last = format!("T{}", n_tracks - 1);
    assert_eq!(drawn.last(), Some(&last.as_str()));
    assert_eq!(drawn[..3], ["T0", "T1", "T2"]);
    let r = &map.sensors[0].reports;
    assert!(r.iter().all(|m| m.track == MAX_MAP_TRACKS - 1));
    let info = map.info.join(" | ");
    assert!(info.contains("100 more tracks cross the map"), "{info}");
    assert_eq!(r.len(), MAX_MAP_REPORTS);
    assert!(info.contains("5000 of its 12000 reports drawn"), "{info}");
    // Evenly spread: the first report and every 2.4th after it, on the track at x = 299.
    assert_eq!(r[0].target, [299.0, -5000.0]);
    let steps: Vec<f64> = r
        .windows(2)
        .map(|w| w[1].target[1] - w[0].target[1])
        .collect();
    let (lo, hi) = (100.0 * 2e-3, 100.0 * 3e-3);
    assert!(
        steps.iter().all(|&d| d > lo - 1e-9 && d < hi + 1e-9),
        "{:?}",
        &steps[..5]
    );
    // The field shares the bound: each sensor keeps some, all keep about the bound.
    let f = &scenes.field.plot;
    let kept: Vec<usize> = f.sensors.iter().map(|s| s.reports.len()).collect();
    assert!(kept.iter().all(|&k| k >= 1), "{kept:?}");
    assert!(
        kept.iter().sum::<usize>() <= MAX_MAP_REPORTS + f.sensors.len(),
        "{kept:?}"
    );
    assert!(
        f.info.join(" ").contains("of the 12010 reports marked"),
        "{:?}",
        f.info
    );
}

#[cfg(unix)]
#[test]
fn a_plot_written_through_a_symbolic_link_keeps_the_link() {
    let (_keep, dir) = out_dir();
    let dir = dir.join("links");
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).unwrap();
    for name in ["field.png", "field.svg"] {
        let target = elsewhere.join(name);
        std::fs::write(&target, "old").unwrap();
        let _ = std::fs::remove_file(plots.join(name));
        std::os::unix::fs::symlink(&target, plots.join(name)).unwrap();
    }
    let ds = dataset(&["S1"], &[-20.0, -10.0, 0.0, 10.0, 20.0]);
    write_plots(&ds, &[located("S1")], None, &plots, &PlotOptions::default()).unwrap();
    for name in ["field.png", "field.svg"] {
        let link = plots.join(name);
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink(),
            "{name} is no longer a link"
        );
    }
    assert_eq!(png_size(&elsewhere.join("field.png")).0, 1600);
    svg(&elsewhere.join("field.svg"));
    // Nothing but the plots in either folder: no temporary file left behind.
    let mut names: Vec<String> = std::fs::read_dir(&elsewhere)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["field.png", "field.svg"]);
}

/// Whether `c` is a character XML 1.0 allows in a document (its production 2, Char).
fn xml_char(c: char) -> bool {
    matches!(c, '\u{9}' | '\u{A}' | '\u{D}' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}')
        || c >= '\u{10000}'
}

/// Reads an SVG through to its end with quick-xml, which checks that every tag closes
/// the one it should, and checks every character against XML 1.0's Char.
fn assert_well_formed(path: &std::path::Path) -> String {
    let text = svg(path);
    if let Some((i, c)) = text.char_indices().find(|&(_, c)| !xml_char(c)) {
        panic!(
            "{}: byte {i}: {c:?} cannot stand in XML 1.0",
            path.display()
        );
    }
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut depth = 0i64;
    loop {
        match reader.read_event() {
            Ok(quick_xml::events::Event::Start(_)) => depth += 1,
            Ok(quick_xml::events::Event::End(_)) => depth -= 1,
            Ok(quick_xml::events::Event::Eof) => break,
            Ok(_) => {}
            Err(e) => panic!(
                "{}: not well-formed at byte {}: {e}",
                path.display(),
                reader.error_position()
            ),
        }
    }
    assert_eq!(depth, 0, "{}: unclosed elements", path.display());
    text
}

#[test]
fn control_characters_in_ids_leave_the_svg_well_formed_and_visible() {
    let (_keep, dir) = out_dir();
    let dir = dir.join("controls");
    let ids = ["ctl\u{1}id", "esc\u{1b}[31m", "<&'\">", "del\u{7f}\u{85}x"];
    let ds = dataset(&ids, &[-20.0, -10.0, 0.0, 10.0, 20.0]);
    let results: Vec<SensorResult> = ids.iter().map(|id| located(id)).collect();
    let opts = PlotOptions {
        note: Some("a note with a bell \u{7} in it".into()),
        ..PlotOptions::default()
    };
    let files = write_plots(&ds, &results, None, &dir, &opts).unwrap();
    let svgs: Vec<&std::path::PathBuf> = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
        .collect();
    assert_eq!(svgs.len(), 1 + ids.len());
    let mut all = String::new();
    for f in svgs {
        all.push_str(&assert_well_formed(f));
    }
    // Each control character written out as Rust escapes it, the markup escaped.
    for want in [
        "Sensor ctl\\u{1}id: located by ml",
        "Sensor esc\\u{1b}[31m: located by ml",
        "Sensor &lt;&amp;&apos;&quot;&gt;: located by ml",
        "Sensor del\\u{7f}\\u{85}x: located by ml",
        "a bell \\u{7} in it",
    ] {
        assert!(all.contains(want), "no '{want}' in the SVGs");
    }
}

#[test]
fn the_field_map_draws_at_most_its_bound_of_sensors_the_first_by_id() {
    use senloc_plot::MAX_FIELD_SENSORS;
    let n = MAX_FIELD_SENSORS + 5;
    // Ids counting down, so that the first by id are the last given.
    let ids: Vec<String> = (0..n).rev().map(|i| format!("S{i:05}")).collect();
    let id_refs: Vec<&str> = ids.iter().map(String::as_str).collect();
    let ds = dataset(&id_refs, &[-10.0, 0.0, 10.0]);
    let results: Vec<SensorResult> = ids.iter().map(|id| located(id)).collect();
    let opts = PlotOptions {
        max_maps: 0,
        ..PlotOptions::default()
    };
    let scenes = senloc_plot::plot_scenes(&ds, &results, None, std::path::Path::new("x"), &opts);
    let f = &scenes.field.plot;
    assert_eq!(f.sensors.len(), MAX_FIELD_SENSORS);
    assert_eq!(f.sensors[0].id, "S00000");
    assert_eq!(
        f.sensors.last().map(|s| s.id.as_str()),
        Some(format!("S{:05}", MAX_FIELD_SENSORS - 1).as_str())
    );
    assert!(
        f.info
            .iter()
            .any(|l| l.contains(&format!("the first {MAX_FIELD_SENSORS} of the {n} sensors"))),
        "{:?}",
        f.info
    );
    assert!(
        f.title.contains(&format!("{n} sensors located")),
        "{}",
        f.title
    );
    assert!(scenes.maps.is_empty());
    assert_eq!(scenes.paths.left_out, n);
}
