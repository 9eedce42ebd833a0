//! The figures: files written in both formats, PNGs of the size asked for, SVG text that a
//! reader sees, true aspect on maps, errors instead of panics.

use std::f64::consts::PI;

use senloc_core::uncertainty::Ellipse;
use senloc_plot::{
    BearingLines, FieldPlot, LineChart, Marker, PlotError, ReportMark, SensorLayer, Series,
    TrackLine, Window, field_plot, line_chart,
};

use crate::util::{out_dir, png_size, svg, texts};

/// A sample of the 1975 report's Figures 16-22: radial error against an error amount, a
/// line per sensor distance for each method and the printed values as markers. The numbers
/// are made up (about 43.6 m per degree of course error, times a distance factor).
fn radial_error_chart() -> LineChart {
    let mut c = LineChart::new(
        "Radial error against course error (sample)",
        "course error (deg)",
        "radial error (m)",
    );
    c.log_y = true;
    let amounts = [0.0, 0.5, 1.0, 2.0, 3.0, 5.0];
    for (k, (d, f)) in [(100.0, 1.0), (500.0, 1.3), (1000.0, 1.8)]
        .into_iter()
        .enumerate()
    {
        let classic: Vec<(f64, f64)> = amounts.iter().map(|&a| (a, (0.4 + 43.6 * a) * f)).collect();
        let ml: Vec<(f64, f64)> = amounts.iter().map(|&a| (a, (0.2 + 40.0 * a) * f)).collect();
        let printed: Vec<(f64, f64)> = amounts
            .iter()
            .step_by(2)
            .map(|&a| (a, (0.5 + 45.0 * a) * f))
            .collect();
        c.series
            .push(Series::line(format!("classic, {d} m"), classic, k));
        c.series.push(
            Series::line(format!("ml, {d} m"), ml, k)
                .dashed()
                .with_marker(Marker::Triangle),
        );
        c.series.push(Series::markers(
            format!("printed (1975), {d} m"),
            printed,
            k,
        ));
    }
    c.note = Some("values are made up for this test; at 0 deg the errors are the noise's".into());
    c
}

#[test]
fn line_chart_writes_png_and_svg() {
    let (_keep, dir) = out_dir();
    let chart = radial_error_chart();
    let files = line_chart(&chart, &dir.join("line-chart")).unwrap();
    assert_eq!(files.png, dir.join("line-chart.png"));
    assert_eq!(files.svg, dir.join("line-chart.svg"));
    assert_eq!(png_size(&files.png), (1400, 900));
    let s = svg(&files.svg);
    for text in [
        "Radial error against course error (sample)",
        "course error (deg)",
        "radial error (m)",
        "classic, 500 m",
        "printed (1975), 1000 m",
    ] {
        assert!(s.contains(text), "the SVG lacks '{text}'");
    }
    // Every decade of the log axis is labelled with a plain number, the lowest too.
    let t = texts(&s);
    for tick in ["0.1", "1", "10", "100", "1000"] {
        assert!(t.iter().any(|x| x == tick), "no tick '{tick}' in {t:?}");
    }

    // A linear axis, another size, and points that cannot be drawn.
    let mut lin = chart.clone();
    lin.log_y = false;
    lin.size = (800, 500);
    lin.series.push(Series::line(
        "bad",
        vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
        9,
    ));
    let files = line_chart(&lin, &dir.join("line-chart-linear")).unwrap();
    assert_eq!(png_size(&files.png), (800, 500));
}

#[test]
fn line_chart_without_drawable_points() {
    let (_keep, dir) = out_dir();
    let mut c = LineChart::new("Nothing", "x (s)", "y (m)");
    c.log_y = true;
    c.series
        .push(Series::line("zeros", vec![(0.0, 0.0), (1.0, -1.0)], 0));
    c.series.push(Series::markers("empty", vec![], 1));
    let files = line_chart(&c, &dir.join("line-empty")).unwrap();
    assert!(svg(&files.svg).contains("no data to plot"));
    line_chart(&LineChart::new("", "", ""), &dir.join("line-bare")).unwrap();
}

/// A sensor at (2500, 500) with bias `bias_deg`, heard from a straight eastbound track;
/// reported bearings are true + bias.
fn one_sensor(bias_deg: f64, n: usize, ellipse: Option<Ellipse>) -> FieldPlot {
    let s = [2500.0, 500.0];
    let bias = bias_deg.to_radians();
    let reports = (0..n)
        .map(|i| {
            let x = if n == 1 {
                2000.0
            } else {
                5000.0 * i as f64 / (n - 1) as f64
            };
            let target = [x, 0.0];
            // The model bearing from the sensor to the target.
            let truth = (x - s[0]).atan2(0.0 - s[1]);
            ReportMark {
                track: 0,
                target,
                bearing: truth + bias,
            }
        })
        .collect();
    let mut p = FieldPlot::new("Sensor S1: test map");
    p.tracks.push(TrackLine {
        name: "T1".into(),
        // 50 km: the map must clip it to the reports.
        points: vec![[-25_000.0, 0.0], [25_000.0, 0.0]],
    });
    p.sensors.push(SensorLayer {
        id: "S1".into(),
        estimate: Some([2501.0, 499.0]),
        ellipse,
        truth: Some(s),
        bias,
        reports,
        info: vec!["method test".into()],
    });
    p.note = Some("track ASSUMED: not given in the report".into());
    p
}

#[test]
fn field_plot_writes_png_and_svg() {
    let (_keep, dir) = out_dir();
    let e = Ellipse {
        semi_major: 4.0,
        semi_minor: 2.0,
        orientation: 30f64.to_radians(),
    };
    let mut plot = one_sensor(7.5, 40, Some(e));
    plot.fit_height = false;
    let files = field_plot(&plot, &dir.join("sensor-S1")).unwrap();
    assert_eq!(png_size(&files.png), (1600, 1000));
    let s = svg(&files.svg);
    for text in [
        "Sensor S1: test map",
        "x (m, east)",
        "y (m, north)",
        "track ASSUMED: not given in the report",
        "semi-axes 4.00 m and 2.00 m",
        "zoom around the estimate",
    ] {
        assert!(s.contains(text), "the SVG lacks '{text}'");
    }
    // Fitted: as tall as the view needs, within the bounds.
    plot.fit_height = true;
    let files = field_plot(&plot, &dir.join("sensor-S1-fitted")).unwrap();
    let (w, h) = png_size(&files.png);
    assert_eq!(w, 1600);
    assert!((800..=1000).contains(&h), "height {h}");
}

/// The outline of a circle on the map must be as wide as it is tall (in pixels): the map's
/// metres are equal on both axes, even for a view four times wider than tall.
#[test]
fn map_aspect_is_true() {
    let (_keep, dir) = out_dir();
    let mut plot = one_sensor(0.0, 10, None);
    plot.sensors[0].ellipse = Some(Ellipse {
        semi_major: 400.0,
        semi_minor: 400.0,
        orientation: 0.0,
    });
    plot.window = Some(Window {
        x_min: 0.0,
        x_max: 6000.0,
        y_min: -500.0,
        y_max: 1000.0,
    });
    let files = field_plot(&plot, &dir.join("aspect")).unwrap();
    let s = svg(&files.svg);
    // The map's ellipse is the widest polyline in the estimate's red.
    let mut best = (0.0f64, 0.0f64);
    for el in s
        .split('<')
        .filter(|e| e.starts_with("polyline") && e.contains("#D62728"))
    {
        let Some(pts) = el
            .split("points=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
        else {
            continue;
        };
        let xy: Vec<(f64, f64)> = pts
            .split_whitespace()
            .filter_map(|p| {
                let (x, y) = p.split_once(',')?;
                Some((x.parse().ok()?, y.parse().ok()?))
            })
            .collect();
        let span = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = xy.iter().map(f).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        let (w, h) = (span(|p| p.0), span(|p| p.1));
        if w > best.0 {
            best = (w, h);
        }
    }
    let (w, h) = best;
    assert!(w > 40.0, "no ellipse found ({w} px)");
    assert!((w / h - 1.0).abs() < 0.03, "a circle drawn {w} x {h} px");
}

#[test]
fn unwritable_path_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("no-such-folder").join("plot");
    match line_chart(&radial_error_chart(), &stem) {
        Err(PlotError::Write { file, .. }) => assert_eq!(file, stem.with_extension("png")),
        other => panic!("expected a write error, got {other:?}"),
    }
    // Below a regular file.
    let f = dir.path().join("file");
    std::fs::write(&f, "x").unwrap();
    let e = field_plot(&one_sensor(0.0, 5, None), &f.join("map")).unwrap_err();
    assert!(e.to_string().contains("map.png"), "{e}");
}

#[test]
fn degenerate_fields_do_not_panic() {
    let (_keep, dir) = out_dir();
    let zero = Ellipse {
        semi_major: 0.0,
        semi_minor: 0.0,
        orientation: 0.0,
    };
    field_plot(&one_sensor(0.0, 30, Some(zero)), &dir.join("zero-ellipse")).unwrap();
    field_plot(&one_sensor(3.0, 1, Some(zero)), &dir.join("single-report")).unwrap();
    // No estimate, no truth, nothing but a track; and nothing at all.
    let mut p = one_sensor(0.0, 3, None);
    p.sensors[0].estimate = None;
    p.sensors[0].truth = None;
    field_plot(&p, &dir.join("no-estimate")).unwrap();
    field_plot(&FieldPlot::new("empty"), &dir.join("empty")).unwrap();
    // Values that are not numbers, and an unusable window.
    let mut p = one_sensor(
        0.0,
        4,
        Some(Ellipse {
            semi_major: f64::NAN,
            semi_minor: -1.0,
            orientation: f64::INFINITY,
        }),
    );
    p.sensors[0].reports[0].target = [f64::NAN, 0.0];
    p.sensors[0].reports[1].bearing = f64::NAN;
    p.window = Some(Window {
        x_min: 1.0,
        x_max: 1.0,
        y_min: 0.0,
        y_max: f64::NAN,
    });
    field_plot(&p, &dir.join("nan")).unwrap();
    // All reports at one spot, at the estimate itself.
    let mut p = one_sensor(0.0, 3, None);
    for r in &mut p.sensors[0].reports {
        r.target = [2501.0, 499.0];
        r.bearing = PI;
    }
    p.sensors[0].truth = None;
    field_plot(&p, &dir.join("one-spot")).unwrap();
}

#[test]
fn whole_field_with_several_sensors() {
    let (_keep, dir) = out_dir();
    let mut p = one_sensor(0.0, 30, None);
    p.title = "Sensor field: 3 sensors".into();
    p.bearing_lines = BearingLines::Thin;
    let base = p.sensors[0].clone();
    p.sensors.clear();
    for (i, y) in [100.0, 500.0, 1000.0].into_iter().enumerate() {
        let mut s = base.clone();
        s.id = format!("DR{y}");
        s.estimate = Some([2500.0 + i as f64, y + 1.0]);
        s.truth = Some([2500.0, y]);
        s.ellipse = Some(Ellipse {
            semi_major: 5.0 * (i + 1) as f64,
            semi_minor: 3.0,
            orientation: 1.0,
        });
        p.sensors.push(s);
    }
    p.sensors.push(SensorLayer {
        id: "lost".into(),
        estimate: None,
        ellipse: None,
        truth: Some([4000.0, 800.0]),
        bias: 0.0,
        reports: vec![],
        info: vec!["too few reports".into()],
    });
    let files = field_plot(&p, &dir.join("field")).unwrap();
    let s = svg(&files.svg);
    for text in ["DR1000", "lost: not located", "semi-axes 15.0 m and 3.00 m"] {
        assert!(s.contains(text), "the SVG lacks '{text}'");
    }
}
