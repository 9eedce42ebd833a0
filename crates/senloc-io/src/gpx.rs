//! GPX tracks (1.1, and 1.0, which has the same track elements): each `trk` is a target,
//! its `trkseg`s joined in order, each `trkpt` a sample with its `time` and optional `ele`.
//!
//! Read with senloc's own XML reader ([`crate::xml`]) instead of the gpx crate, because
//! the gpx crate keeps no line numbers: a point without a time or with a latitude out of
//! range must be named by its line.

use std::cmp::Ordering;
use std::path::Path;

use crate::error::InputError;
use crate::geo::GeoError;
use crate::time::{TimeValue, parse_gpx_time};
use crate::track::{RawSample, RawTrack, SamplePos, order_message, time_cmp};
use crate::xml::{self, Element};

fn plural(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("{n} {one}")
    } else {
        format!("{n} {many}")
    }
}

fn number(path: &Path, e: &Element, field: &str, text: &str) -> Result<f64, InputError> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(InputError::at(
            path,
            e.line,
            field,
            format!("'{t}' is not a number"),
        )),
    }
}

fn point(path: &Path, p: &Element) -> Result<(RawSample, bool), InputError> {
    let coord = |name: &str| -> Result<f64, InputError> {
        let v = p.attr(name).ok_or_else(|| {
            InputError::at(
                path,
                p.line,
                name,
                format!("the track point has no '{name}' attribute"),
            )
        })?;
        number(path, p, name, v)
    };
    let lat = coord("lat")?;
    let lon = coord("lon")?;
    if !(-90.0..=90.0).contains(&lat) {
        return Err(InputError::at(
            path,
            p.line,
            "lat",
            GeoError::Latitude(lat).to_string(),
        ));
    }
    if !(-180.0..=180.0).contains(&lon) {
        return Err(InputError::at(
            path,
            p.line,
            "lon",
            GeoError::Longitude(lon).to_string(),
        ));
    }
    let Some(t) = p.child("time") else {
        return Err(InputError::at(
            path,
            p.line,
            "time",
            "the track point has no <time>; senloc needs the time of every point (a track \
             saved without times, or a route, cannot be matched to the reports)",
        ));
    };
    let time = parse_gpx_time(&t.text)
        .map_err(|m| InputError::at(path, t.line, "time", format!("'{}': {m}", t.text.trim())))?;
    let alt = p
        .child("ele")
        .map(|e| number(path, e, "ele", &e.text))
        .transpose()?;
    let has_ele = alt.is_some();
    Ok((
        RawSample {
            line: p.line,
            time: TimeValue::Utc(time),
            pos: SamplePos::Geodetic { lat, lon, alt },
        },
        has_ele,
    ))
}

/// Parses a GPX document: one [`RawTrack`] per `trk` with points, and notes on what was
/// skipped. Tracks get their `name`; unnamed ones in a file of several get
/// "{file stem}#{index}" (1-based, counting every `trk`).
pub fn parse_gpx(text: &str, path: &Path) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
    let root = xml::parse(text).map_err(|e| {
        InputError::new(
            path,
            format!("the GPX file is not well-formed XML: {}", e.message),
        )
        .with_line(e.line)
    })?;
    if root.name != "gpx" {
        return Err(InputError::new(
            path,
            format!(
                "the root element is <{}>, not <gpx>: this is not a GPX file",
                root.name
            ),
        )
        .with_line(root.line));
    }
    let trks: Vec<&Element> = root.children_named("trk").collect();
    let mut notes = Vec::new();
    let wpt = root.children_named("wpt").count();
    let rte = root.children_named("rte").count();
    if wpt + rte > 0 {
        notes.push(format!(
            "{}: ignored {} and {}: senloc reads tracks (<trk>) only",
            path.display(),
            plural(wpt, "waypoint (<wpt>)", "waypoints (<wpt>)"),
            plural(rte, "route (<rte>)", "routes (<rte>)")
        ));
    }
    if trks.is_empty() {
        return Err(InputError::new(
            path,
            "the GPX file has no track (<trk>); senloc needs a track with timed points",
        )
        .with_line(root.line));
    }
    let stem = path
        .file_stem()
        .map_or_else(|| "track".to_string(), |s| s.to_string_lossy().into_owned());
    let mut out = Vec::new();
    for (k, trk) in trks.iter().enumerate() {
        let name = trk
            .child("name")
            .map(|n| n.text.trim().to_string())
            .filter(|n| !n.is_empty());
        let shown = name
            .as_ref()
            .map_or_else(|| format!("#{}", k + 1), |n| format!("'{n}'"));
        let mut samples: Vec<RawSample> = Vec::new();
        let mut first_ele: Option<(bool, usize)> = None;
        let mut duplicates = 0usize;
        let segments = trk.children_named("trkseg").count();
        for p in trk
            .children_named("trkseg")
            .flat_map(|s| s.children_named("trkpt"))
        {
            let (s, has_ele) = point(path, p)?;
            match first_ele {
                None => first_ele = Some((has_ele, p.line)),
                Some((had, at)) if had != has_ele => {
                    let (with, without) = if has_ele { (p.line, at) } else { (at, p.line) };
                    return Err(InputError::at(
                        path,
                        without,
                        "ele",
                        format!(
                            "this point has no <ele> but the point on line {with} has one: \
                             give every point of the track its elevation, or none"
                        ),
                    ));
                }
                Some(_) => {}
            }
            if let Some(prev) = samples.last() {
                match time_cmp(&s.time, &prev.time) {
                    Some(Ordering::Greater) => {}
                    Some(Ordering::Equal) if s.pos == prev.pos => {
                        duplicates += 1;
                        continue;
                    }
                    _ => {
                        return Err(InputError::at(
                            path,
                            p.line,
                            "time",
                            order_message(
                                &s.time,
                                &prev.time,
                                prev.line,
                                &format!(" of track {shown}"),
                            ),
                        ));
                    }
                }
            }
            samples.push(s);
        }
        if duplicates > 0 {
            notes.push(format!(
                "{}: track {shown}: skipped {} (same time and place as the point before)",
                path.display(),
                plural(duplicates, "repeated point", "repeated points")
            ));
        }
        if segments > 1 {
            notes.push(format!(
                "{}: track {shown}: joined its {segments} segments (<trkseg>) into one track",
                path.display()
            ));
        }
        match samples.len() {
            0 => {
                notes.push(format!(
                    "{}:{}: skipped track {shown}: it has no points",
                    path.display(),
                    trk.line
                ));
                continue;
            }
            1 => {
                return Err(InputError::new(
                    path,
                    format!("track {shown} has only 1 point; a track needs at least 2"),
                )
                .with_line(trk.line));
            }
            _ => {}
        }
        let id = match (&name, trks.len()) {
            (Some(n), _) => Some(n.clone()),
            (None, 1) => None,
            (None, _) => Some(format!("{stem}#{}", k + 1)),
        };
        out.push(RawTrack {
            id,
            first_line: samples[0].line,
            samples,
        });
    }
    if out.is_empty() {
        return Err(InputError::new(
            path,
            "no track of the GPX file has points; senloc needs a track with timed points",
        )
        .with_line(root.line));
    }
    Ok((out, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
        parse_gpx(text, Path::new("t.gpx"))
    }

    const HEAD: &str = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
        <gpx version=\"1.1\" creator=\"x\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n";

    #[test]
    fn tracks_segments_and_names() {
        let text = format!(
            "{HEAD}<wpt lat=\"1\" lon=\"2\"/>\n<trk><name>Truck</name><trkseg>\n\
             <trkpt lat=\"45.5\" lon=\"7.25\"><ele>300.5</ele><time>2024-05-14T09:30:00Z</time></trkpt>\n\
             <trkpt lat=\"45.6\" lon=\"7.25\"><ele>301</ele><time>2024-05-14T09:30:01Z</time></trkpt>\n\
             </trkseg><trkseg>\n\
             <trkpt lat=\"45.7\" lon=\"7.25\"><ele>302</ele><time>2024-05-14T09:30:02Z</time></trkpt>\n\
             </trkseg></trk>\n<trk><trkseg>\n\
             <trkpt lat=\"-1\" lon=\"-2\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
             <trkpt lat=\"-1\" lon=\"-2\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
             <trkpt lat=\"-1\" lon=\"-3\"><time>2024-05-14T09:30:01Z</time></trkpt>\n\
             </trkseg></trk></gpx>\n"
        );
        let (tracks, notes) = parse(&text).unwrap();
        assert_eq!(tracks.len(), 2);
        assert_eq!(tracks[0].id.as_deref(), Some("Truck"));
        assert_eq!(tracks[0].samples.len(), 3);
        assert_eq!(tracks[0].first_line, 5);
        assert_eq!(
            tracks[0].samples[2].pos,
            SamplePos::Geodetic {
                lat: 45.7,
                lon: 7.25,
                alt: Some(302.0)
            }
        );
        assert_eq!(tracks[1].id.as_deref(), Some("t#2"));
        assert_eq!(tracks[1].samples.len(), 2);
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(
            notes[0].contains("ignored 1 waypoint (<wpt>) and 0 routes"),
            "{notes:?}"
        );
        assert!(
            notes.iter().any(|n| n.contains("skipped 1 repeated point")),
            "{notes:?}"
        );
    }

    #[test]
    fn located_errors() {
        let pt = |attrs: &str, inner: &str| {
            format!(
                "{HEAD}<trk><trkseg>\n<trkpt lat=\"1\" lon=\"1\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
                 <trkpt {attrs}>{inner}</trkpt>\n</trkseg></trk></gpx>"
            )
        };
        let t1 = "<time>2024-05-14T09:30:01Z</time>";
        let cases = [
            (pt("lat=\"2\" lon=\"1\"", ""), 5, "time", "has no <time>"),
            (
                pt("lat=\"91\" lon=\"1\"", t1),
                5,
                "lat",
                "latitude 91 is outside",
            ),
            (
                pt("lat=\"1\" lon=\"-190\"", t1),
                5,
                "lon",
                "longitude -190 is outside",
            ),
            (pt("lon=\"1\"", t1), 5, "lat", "no 'lat' attribute"),
            (
                pt("lat=\"x\" lon=\"1\"", t1),
                5,
                "lat",
                "'x' is not a number",
            ),
            (
                pt("lat=\"1\" lon=\"1\"", "<time>2024-05-14T09:29:00Z</time>"),
                5,
                "time",
                "comes before",
            ),
            (
                pt("lat=\"1\" lon=\"1\"", &format!("{t1}<ele>3</ele>")),
                4,
                "ele",
                "has no <ele>",
            ),
            (
                pt("lat=\"1\" lon=\"1\"", "<time>noon</time>"),
                5,
                "time",
                "'noon'",
            ),
        ];
        for (text, line, field, what) in cases {
            let e = parse(&text).unwrap_err();
            assert_eq!(e.line, Some(line), "{e}");
            assert_eq!(e.field.as_deref(), Some(field), "{e}");
            assert!(e.message.contains(what), "{e}");
        }
        let e = parse("<gpx>\n<trk>\n</gpx>").unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(
            e.message.starts_with("the GPX file is not well-formed XML"),
            "{e}"
        );
        let e = parse("<kml></kml>").unwrap_err();
        assert!(e.message.contains("not a GPX file"), "{e}");
        let e = parse(&format!("{HEAD}</gpx>")).unwrap_err();
        assert!(e.message.contains("has no track"), "{e}");
    }
}
