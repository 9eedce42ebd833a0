//! The plan's GPX routes, on the earth: tracks of timed points (each pass's times from its
//! first point), or planned points without times (each `rte` and `trk` a pass) flown at a
//! given speed; heights are elevations above the sensors' ground altitude. Both are read
//! by [`crate::track::gpx`]'s one reader and its line index, so a bad point is named by its
//! line in time linear in the file. Its waypoint CSVs (`x`, `y`, `speed`, optionally `z`
//! and `pass`) are read by the table rules every CSV of the project is read by (quoted
//! cells, comments, every bad row named at once). The passes and waypoints become
//! senloc-sim's `Route` in senloc-app.

use std::path::Path;

use senloc_core::TrackSample;

use super::PlanError;
use crate::geo::LocalFrame;
use crate::gpx::{PlannedPass, Planning, parse_planned};
use crate::table::{self, Column};
use crate::time::TimeValue;
use crate::track::SamplePos;

/// A pass of a route: its id, the line it starts on and its timed samples in the frame.
pub type RoutePass = (String, usize, Vec<TrackSample>);

/// A waypoint of a route CSV: its pass, its line, its position (x, y, z in m) and the speed
/// (m/s) flown from it to the next (the last one's is read past).
pub type RouteWaypoint = (String, usize, [f64; 3], f64);

/// The columns of a route CSV.
pub const ROUTE_COLUMNS: &[Column] = &[
    Column {
        name: "x",
        required: true,
    },
    Column {
        name: "y",
        required: true,
    },
    Column {
        name: "speed",
        required: true,
    },
    Column {
        name: "z",
        required: false,
    },
    Column {
        name: "pass",
        required: false,
    },
];

/// Parses a route CSV into its waypoints in file order (a pass without an id is `route`);
/// over `max_points` waypoints is refused at the line past the limit, before the rows
/// are read into memory.
pub fn parse_route_csv(
    text: &str,
    path: &Path,
    max_points: usize,
) -> Result<Vec<RouteWaypoint>, PlanError> {
    // A row is a line that is neither blank nor a comment; the header is the first.
    let rows = text
        .lines()
        .enumerate()
        .filter(|(_, l)| {
            let l = l.trim();
            !l.is_empty() && !l.starts_with('#')
        })
        .skip(1);
    if let Some((i, _)) = rows.clone().nth(max_points) {
        return Err(PlanError::new(
            Some(path),
            Some(i + 1),
            format!("over {max_points} waypoints"),
        ));
    }
    let t = table::parse_table(text, path, ROUTE_COLUMNS, "waypoints").map_err(PlanError::from)?;
    t.map_rows(|row| {
        let point = [
            row.required_number("x")?,
            row.required_number("y")?,
            row.number("z")?.unwrap_or(0.0),
        ];
        let pass = row.text("pass")?.unwrap_or("route").to_string();
        Ok((pass, row.line, point, row.required_number("speed")?))
    })
    .map_err(PlanError::from)
}

/// What a GPX route needs besides its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpxRoute<'a> {
    /// The local frame the points are put into.
    pub frame: &'a LocalFrame,
    /// The sensors' ground altitude (m) the elevations are measured from.
    pub ground_alt: f64,
    /// The speed (m/s) planned points without times are flown at.
    pub speed: Option<f64>,
    /// The most points the route may have (senloc-sim's `route::MAX_WAYPOINTS`).
    pub max_points: usize,
}

/// Parses a GPX route into its passes: timed tracks as they are, planned points at the
/// speed (a point repeated in place is dropped: the route does not move there).
pub fn parse_gpx_route(
    text: &str,
    path: &Path,
    ctx: &GpxRoute<'_>,
) -> Result<Vec<RoutePass>, PlanError> {
    match parse_planned(text, path, ctx.max_points)? {
        Planning::Timed(tracks, _) => Ok(tracks
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let first = t.samples.first().map(|s| s.time);
                let samples = t
                    .samples
                    .iter()
                    .map(|s| {
                        let time = match (s.time, first) {
                            (TimeValue::Utc(u), Some(TimeValue::Utc(f))) => {
                                crate::time::seconds_between(f, u)
                            }
                            (v, _) => v.seconds_since(None, None),
                        };
                        let (x, y, z) = match s.pos {
                            SamplePos::Local { x, y, z } => (x, y, z),
                            SamplePos::Geodetic { lat, lon, alt } => {
                                let [x, y] = ctx.frame.ground_xy(lat, lon);
                                (x, y, alt.map_or(0.0, |a| a - ctx.ground_alt))
                            }
                        };
                        TrackSample { t: time, x, y, z }
                    })
                    .collect();
                let id = t.id.clone().unwrap_or_else(|| format!("track{}", i + 1));
                (id, t.first_line, samples)
            })
            .collect()),
        Planning::Planned(passes) => flown(passes, path, ctx),
    }
}

/// Planned passes flown at the speed, their times from the distances.
fn flown(
    passes: Vec<PlannedPass>,
    path: &Path,
    ctx: &GpxRoute<'_>,
) -> Result<Vec<RoutePass>, PlanError> {
    if passes.is_empty() {
        return Err(PlanError::new(
            Some(path),
            None,
            "the GPX has no route or track with points",
        ));
    }
    let Some(v) = ctx.speed.filter(|v| v.is_finite() && *v > 0.0) else {
        return Err(PlanError::new(
            Some(path),
            None,
            "the GPX's points have no times; give the speed the route is flown at",
        )
        .with_hint(crate::error::InputHint::Speed));
    };
    let mut out = Vec::with_capacity(passes.len());
    for (i, pass) in passes.into_iter().enumerate() {
        let mut t = 0.0;
        let mut samples: Vec<TrackSample> = Vec::with_capacity(pass.points.len());
        for p in pass.points {
            let [x, y] = ctx.frame.ground_xy(p.lat, p.lon);
            let z = p.ele.map_or(0.0, |e| e - ctx.ground_alt);
            if let Some(q) = samples.last() {
                let d = ((x - q.x).powi(2) + (y - q.y).powi(2) + (z - q.z).powi(2)).sqrt();
                if d == 0.0 {
                    continue;
                }
                t += d / v;
            }
            samples.push(TrackSample { t, x, y, z });
        }
        let id = pass.name.unwrap_or_else(|| format!("route{}", i + 1));
        out.push((id, pass.line, samples));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_route_csv_is_read_by_the_table_rules() {
        let text = "\u{feff}# a survey\nx,y,speed,pass\n0,0,20,\"leg, north\"\n\n100,0,20,\"leg, north\"\n\
                    # the second\n0,50,15,\"=SUM(A1)\"\n200,50,15,\"=SUM(A1)\"\n";
        let w = parse_route_csv(text, Path::new("r.csv"), 10).unwrap();
        let got: Vec<(&str, usize, [f64; 3], f64)> = w
            .iter()
            .map(|(p, l, x, v)| (p.as_str(), *l, *x, *v))
            .collect();
        assert_eq!(
            got,
            [
                ("leg, north", 3, [0.0, 0.0, 0.0], 20.0),
                ("leg, north", 5, [100.0, 0.0, 0.0], 20.0),
                ("=SUM(A1)", 7, [0.0, 50.0, 0.0], 15.0),
                ("=SUM(A1)", 8, [200.0, 50.0, 0.0], 15.0),
            ]
        );
        // Every bad row in one run, each by its line and field.
        let e = parse_route_csv(
            "x,y,speed\n0,a,20\n1,0,20\nb,0,20\n",
            Path::new("r.csv"),
            10,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("r.csv:2: field 'y'") && e.contains("r.csv:4: field 'x'"),
            "{e}"
        );
        assert!(e.contains("2 bad rows"), "{e}");
        let e = parse_route_csv("x,y\n0,0\n", Path::new("r.csv"), 10).unwrap_err();
        assert!(e.to_string().contains("speed"), "{e}");
    }

    #[test]
    fn a_route_csv_past_its_limit_is_refused_at_the_line_past_it() {
        let mut text = String::from("x,y,speed\n# comment\n");
        for i in 0..5 {
            text.push_str(&format!("{i},0,20\n"));
        }
        assert_eq!(
            parse_route_csv(&text, Path::new("r.csv"), 5).unwrap().len(),
            5
        );
        let e = parse_route_csv(&text, Path::new("r.csv"), 4).unwrap_err();
        assert_eq!(e.line, Some(7), "{e}");
        assert!(e.to_string().contains("over 4 waypoints"), "{e}");
    }

    fn frame() -> LocalFrame {
        LocalFrame::new(45.07, 7.68, 0.0).unwrap()
    }

    fn untimed(points: usize, comment_bytes: usize) -> String {
        let mut s = String::from("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\">\n");
        s.push_str("<metadata><time>2026-01-01T00:00:00Z</time></metadata>\n<rte>\n");
        s.push_str(&format!("<!-- {} -->\n", "x\n".repeat(comment_bytes / 2)));
        for i in 0..points {
            s.push_str(&format!(
                "<rtept lat=\"{:.6}\" lon=\"7.68\"><ele>100</ele></rtept>\n<!-- {} -->\n",
                45.07 + i as f64 * 1e-5,
                "y\n".repeat(comment_bytes / 2 / points.max(1))
            ));
        }
        s.push_str("</rte>\n</gpx>\n");
        s
    }

    fn ctx(f: &LocalFrame) -> GpxRoute<'_> {
        GpxRoute {
            frame: f,
            ground_alt: 0.0,
            speed: Some(20.0),
            max_points: 1_000_000,
        }
    }

    #[test]
    fn an_untimed_gpx_with_a_timed_metadata_is_flown_at_the_speed() {
        let f = frame();
        let r = parse_gpx_route(&untimed(3, 0), Path::new("r.gpx"), &ctx(&f)).unwrap();
        assert_eq!(r.len(), 1);
        let s = &r[0].2;
        // Two steps of 1e-5 degree of latitude (1.11 m each) at 20 m/s.
        assert!((s[2].t - 2.0 * 1.1114 / 20.0).abs() < 1e-3, "{:?}", s[2]);
        // A bad point is named by its line, past the comments.
        let text = untimed(3, 200).replace("lat=\"45.070010\"", "lat=\"north\"");
        let e = parse_gpx_route(&text, Path::new("r.gpx"), &ctx(&f)).unwrap_err();
        let want = text.lines().position(|l| l.contains("north")).unwrap() + 1;
        assert_eq!(e.line, Some(want), "{e}");
    }

    #[test]
    fn tracks_and_routes_with_and_without_times_are_one_reader() {
        let f = frame();
        // A trk of planned points (no times) and an rte: two passes, named, at the speed;
        // their heights above the ground altitude.
        let text = "<gpx version=\"1.1\">\n<trk><name>T</name><trkseg>\n\
             <trkpt lat=\"45.07\" lon=\"7.68\"><ele>150</ele></trkpt>\n\
             <trkpt lat=\"45.07\" lon=\"7.68\"><ele>150</ele></trkpt>\n\
             <trkpt lat=\"45.08\" lon=\"7.68\"><ele>150</ele></trkpt>\n\
             </trkseg></trk>\n<rte><rtept lat=\"45.07\" lon=\"7.69\"/><rtept lat=\"45.07\" lon=\"7.70\"/></rte>\n</gpx>\n";
        let c = GpxRoute {
            ground_alt: 100.0,
            ..ctx(&f)
        };
        let r = parse_gpx_route(text, Path::new("r.gpx"), &c).unwrap();
        assert_eq!((r[0].0.as_str(), r[0].1), ("T", 2));
        assert_eq!((r[1].0.as_str(), r[1].1), ("route2", 7));
        // The repeated point is dropped; 0.01 degree of latitude is 1112 m, at 20 m/s.
        assert_eq!(r[0].2.len(), 2);
        assert!((r[0].2[1].t - 1111.9 / 20.0).abs() < 0.1, "{:?}", r[0].2[1]);
        assert_eq!(r[0].2[1].z, 50.0);
        // With times it is the track reader's, times from the first point's.
        let timed = "<gpx version=\"1.1\"><trk><trkseg>\n\
             <trkpt lat=\"45.07\" lon=\"7.68\"><time>2026-01-01T00:00:00Z</time></trkpt>\n\
             <trkpt lat=\"45.08\" lon=\"7.68\"><time>2026-01-01T00:01:40Z</time></trkpt>\n\
             </trkseg></trk></gpx>\n";
        let r = parse_gpx_route(timed, Path::new("r.gpx"), &c).unwrap();
        assert_eq!(r[0].2[1].t, 100.0);
        // Without the speed, or without points, the file is refused as a whole; a bad
        // elevation is named by its line and field, by the track reader's rule.
        let no_speed = GpxRoute { speed: None, ..c };
        let e = parse_gpx_route(text, Path::new("r.gpx"), &no_speed).unwrap_err();
        assert!(e.message.contains("give the speed"), "{e}");
        let e = parse_gpx_route("<gpx><rte/></gpx>", Path::new("r.gpx"), &c).unwrap_err();
        assert!(e.message.contains("no route or track with points"), "{e}");
        let bad = text.replacen("<ele>150</ele>", "<ele>1e6</ele>", 1);
        let e = parse_gpx_route(&bad, Path::new("r.gpx"), &c).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.message.starts_with("field 'ele': altitude"), "{e}");
        // Past the most points.
        let few = GpxRoute { max_points: 2, ..c };
        let e = parse_gpx_route(text, Path::new("r.gpx"), &few).unwrap_err();
        assert_eq!(e.line, Some(5), "{e}");
    }

    #[test]
    fn an_untimed_gpx_is_read_in_linear_time() {
        let f = frame();
        for (small, large) in [
            (untimed(20_000, 0), untimed(200_000, 0)),
            (untimed(3, 80_000), untimed(3, 800_000)),
        ] {
            let read = |text: &str| {
                parse_gpx_route(text, Path::new("r.gpx"), &ctx(&f)).unwrap();
            };
            let ratio = senloc_testkit::growth(&|| read(&small), &|| read(&large));
            assert!(
                ratio < 20.0,
                "10 times the file took {ratio:.1} times as long"
            );
        }
    }
}

/// The GPX route reader on arbitrary and broken input (proptest, a fixed seed): an error
/// or a value, never a panic, and a broken point named by its line.
#[cfg(test)]
mod props {
    use super::*;
    use proptest::prelude::*;

    fn frame() -> LocalFrame {
        LocalFrame::new(45.07, 7.68, 0.0).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 200,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(18),
            ..ProptestConfig::default()
        })]

        #[test]
        fn the_gpx_route_reader_never_panics(text in ".{0,400}", speed in any::<bool>()) {
            let f = frame();
            let ctx = GpxRoute { frame: &f, ground_alt: 0.0, speed: speed.then_some(20.0), max_points: 1000 };
            let gpx = format!("<gpx version=\"1.1\"><rte><rtept lat=\"45.07\" lon=\"7.68\">{text}</rtept></rte></gpx>");
            let _ = parse_gpx_route(&gpx, Path::new("r.gpx"), &ctx);
            let _ = parse_gpx_route(&text, Path::new("r.gpx"), &ctx);
        }

        #[test]
        fn a_bad_gpx_point_is_named_by_its_line(points in 2usize..30, bad in 0usize..30, pad in 0usize..5) {
            let bad = bad % points;
            let f = frame();
            let ctx = GpxRoute { frame: &f, ground_alt: 0.0, speed: Some(10.0), max_points: 1000 };
            let mut text = String::from("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\"><rte>\n");
            let mut line = 0;
            for i in 0..points {
                text.push_str(&"<!-- pad -->\n".repeat(pad));
                if i == bad {
                    line = text.matches('\n').count() + 1;
                    text.push_str("<rtept lat=\"91\" lon=\"7.68\"/>\n");
                } else {
                    text.push_str(&format!("<rtept lat=\"{}\" lon=\"7.68\"/>\n", 45.0 + i as f64 * 1e-3));
                }
            }
            text.push_str("</rte></gpx>\n");
            let e = parse_gpx_route(&text, Path::new("r.gpx"), &ctx).unwrap_err();
            prop_assert_eq!(e.line, Some(line), "{}", e);
        }

    }
}
