//! Track CSV files: `time`, `x`, `y` (local metres east and north, `z` above the sensors)
//! or `time`, `lat`, `lon` (WGS84 degrees, `alt` in metres), with an optional `target`
//! column for several targets in one file; the CSV rules are those of every table
//! (`table.rs`), but for `alt` and `hdop`, which a fix may leave empty (it gives none), as
//! GPX and NMEA fixes leave them out one by one.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::path::Path;

use super::{RawSample, RawTrack, SamplePos, check_intervals, order_message, time_cmp};
use crate::error::InputError;
use crate::table::{self, Column};
use crate::time::{TimeKind, TimeValue};

/// The columns of a local track file, in the order the messages list them.
pub const TRACK_COLUMNS: &[Column] = &[
    Column {
        name: "time",
        required: true,
    },
    Column {
        name: "x",
        required: true,
    },
    Column {
        name: "y",
        required: true,
    },
    Column {
        name: "z",
        required: false,
    },
    Column {
        name: "target",
        required: false,
    },
    Column {
        name: "hdop",
        required: false,
    },
];

/// The columns of a geodetic (GPS) track CSV.
pub const GEO_TRACK_COLUMNS: &[Column] = &[
    Column {
        name: "time",
        required: true,
    },
    Column {
        name: "lat",
        required: true,
    },
    Column {
        name: "lon",
        required: true,
    },
    Column {
        name: "alt",
        required: false,
    },
    Column {
        name: "target",
        required: false,
    },
    Column {
        name: "hdop",
        required: false,
    },
];

struct Group {
    id: Option<String>,
    first_line: usize,
    samples: Vec<RawSample>,
    last_line: usize,
}

/// Parses a track CSV of either kind: `x`, `y` columns give local metres, `lat`, `lon`
/// columns WGS84; `time` is seconds or RFC 3339 (one kind per file).
pub fn parse_track_csv(text: &str, path: &Path) -> Result<Vec<RawTrack>, InputError> {
    parse_track_csv_in_zone(text, path, None)
}

/// [`parse_track_csv`], with the zone of times that give no UTC offset.
pub fn parse_track_csv_in_zone(
    text: &str,
    path: &Path,
    zone: Option<crate::time::Zone>,
) -> Result<Vec<RawTrack>, InputError> {
    let header = table::header_names(text);
    let geodetic = header.iter().any(|h| h == "lat" || h == "lon");
    let columns = if geodetic {
        GEO_TRACK_COLUMNS
    } else {
        TRACK_COLUMNS
    };
    let t = table::parse_table(text, path, columns, "track samples")?.with_zone(zone);
    let rows = t.map_rows(|row| {
        let time = row.time("time")?;
        let pos = if geodetic {
            SamplePos::Geodetic {
                lat: row.required_number("lat")?,
                lon: row.required_number("lon")?,
                alt: row.optional_number("alt")?,
            }
        } else {
            SamplePos::Local {
                x: row.required_number("x")?,
                y: row.required_number("y")?,
                z: row.number("z")?.unwrap_or(0.0),
            }
        };
        // The one value rule of a track point (the station's too); the HDOP apart, below.
        let seconds = match time {
            TimeValue::Seconds(s) => Some(s),
            TimeValue::Utc(_) => None,
        };
        if let Some((field, m)) = super::sample_problem(seconds, &pos, None) {
            return Err(row.error(field, m));
        }
        let id = crate::reports::name_cell(row, "target")?;
        // A bad HDOP does not stop the rows: each is kept, with its error, to count them all.
        let (hdop, hdop_error) = match row.optional_text("hdop") {
            Some(h) => match super::parse_hdop(h) {
                Ok(v) => (v, None),
                Err(m) => (None, Some((h.to_string(), row.error("hdop", m)))),
            },
            None => (None, None),
        };
        Ok((
            row.line,
            id,
            RawSample {
                line: row.line,
                time,
                pos,
                hdop,
            },
            hdop_error,
        ))
    })?;
    // Every bad HDOP of the file, told at once with the first.
    let mut bad_hdops = super::BadHdops::default();
    let rows: Vec<_> = rows
        .into_iter()
        .map(|(line, id, mut sample, hdop_error)| {
            if let Some((text, e)) = hdop_error {
                sample.hdop = bad_hdops.read(&text, line, |_| e);
            }
            (line, id, sample)
        })
        .collect();
    bad_hdops.finish()?;
    group_samples(rows, t.has("target"), path, |line, field, m| {
        t.error_at(line, field, m)
    })
}

/// The samples of a track table, in row order, grouped by target into tracks: one kind of
/// time in the table, strictly increasing times in each track, at least two samples, no
/// interval far beyond the median. The one rule of a track CSV and of named track columns
/// ([`crate::reports::columns`]); `error_at` locates an error at a row and column.
pub(crate) fn group_samples(
    rows: Vec<(usize, Option<String>, RawSample)>,
    has_target: bool,
    path: &Path,
    error_at: impl Fn(usize, &str, String) -> InputError,
) -> Result<Vec<RawTrack>, InputError> {
    let mut groups: Vec<Group> = Vec::new();
    let mut by_id: HashMap<Option<String>, usize> = HashMap::new();
    let mut first_kind: Option<(TimeKind, usize)> = None;
    for (line, id, sample) in rows {
        let kind = sample.time.kind();
        match first_kind {
            None => first_kind = Some((kind, line)),
            Some((k, at)) if k != kind => {
                return Err(error_at(
                    line,
                    "time",
                    format!(
                        "this time is {} but line {at} gives {}: the times of one file must \
                         all be of one kind",
                        kind.describe(),
                        k.describe()
                    ),
                ));
            }
            Some(_) => {}
        }
        let gi = match by_id.get(&id) {
            Some(&gi) => gi,
            None => {
                by_id.insert(id.clone(), groups.len());
                groups.push(Group {
                    id,
                    first_line: line,
                    samples: Vec::new(),
                    last_line: line,
                });
                groups.len() - 1
            }
        };
        let Some(g) = groups.get_mut(gi) else {
            continue;
        };
        if let Some(prev) = g.samples.last() {
            if time_cmp(&sample.time, &prev.time) != Some(Ordering::Greater) {
                let of =
                    g.id.as_ref()
                        .map(|id| format!(" of target '{id}'"))
                        .unwrap_or_default();
                return Err(error_at(
                    line,
                    "time",
                    order_message(&sample.time, &prev.time, g.last_line, &of),
                ));
            }
        }
        g.samples.push(sample);
        g.last_line = line;
    }

    groups
        .into_iter()
        .map(|g| {
            if g.samples.len() < 2 {
                let who =
                    g.id.as_ref()
                        .map_or_else(|| "the track".to_string(), |id| format!("target '{id}'"));
                let e = InputError::new(
                    path,
                    format!(
                        "{who} has only {} sample; a track needs at least 2",
                        g.samples.len()
                    ),
                )
                .with_line(g.first_line);
                return Err(if has_target {
                    e.with_field("target")
                } else {
                    e
                });
            }
            let track = RawTrack {
                id: g.id,
                first_line: g.first_line,
                samples: g.samples,
            };
            check_intervals(&track, path, "time")
                .map_err(|e| error_at(e.line.unwrap_or(0), "time", e.message))?;
            Ok(track)
        })
        .collect()
}

/// Parses the text of a track CSV of local x, y and seconds; `path` is only used in
/// messages. Geodetic or UTC tracks need the data set's origin and epoch:
/// [`crate::input::load`] reads those.
#[cfg(test)]
pub(crate) fn parse_track(text: &str, path: &Path) -> Result<super::TrackSet, InputError> {
    use super::{NamedTrack, TrackSet};
    use senloc_core::{SampledTrack, Track, TrackSample};
    let raw = parse_track_csv(text, path)?;
    let targets = raw
        .into_iter()
        .map(|r| {
            let mut samples = Vec::with_capacity(r.samples.len());
            for s in &r.samples {
                let (TimeValue::Seconds(t), SamplePos::Local { x, y, z }) = (s.time, s.pos) else {
                    return Err(InputError::new(
                        path,
                        "this track gives lat, lon or RFC 3339 times, which need the data \
                         set's origin and time base: read it with senloc_io::load",
                    )
                    .with_line(s.line));
                };
                samples.push(TrackSample { t, x, y, z });
            }
            let track = SampledTrack::new(samples)
                .map_err(|e| InputError::new(path, e.to_string()).with_line(r.first_line))?;
            Ok(NamedTrack {
                id: r.id,
                track: Track::Sampled(track),
                first_line: r.first_line,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(TrackSet { targets })
}

#[cfg(test)]
mod tests {
    use super::super::{NamedTrack, TrackSet};
    use super::*;
    use senloc_core::Trajectory;
    use senloc_core::{Track, TrackSample};

    fn parse(text: &str) -> Result<TrackSet, InputError> {
        parse_track(text, Path::new("t.csv"))
    }

    fn err(text: &str) -> InputError {
        match parse(text) {
            Ok(t) => panic!("expected an error, got {t:?}"),
            Err(e) => e,
        }
    }

    fn samples(t: &NamedTrack) -> &[TrackSample] {
        match &t.track {
            Track::Sampled(s) => s.samples(),
            Track::Leg(_) => panic!("a file gives sampled tracks"),
        }
    }

    #[test]
    fn single_unnamed_target_with_default_z() {
        let set = parse(" Y ,X,Time\n0,0,0\n10,100,5\n").unwrap();
        assert_eq!(set.targets.len(), 1);
        let t = &set.targets[0];
        assert_eq!(t.id, None);
        assert_eq!(t.first_line, 2);
        assert_eq!(
            samples(t)[1],
            TrackSample {
                t: 5.0,
                x: 100.0,
                y: 10.0,
                z: 0.0
            }
        );
        assert_eq!(t.track.span(), (0.0, 5.0));
    }

    #[test]
    fn interleaved_targets_group_in_order_of_appearance() {
        let set =
            parse("target,time,x,y,z\nb,0,0,0,100\na,0,5,5,0\nb,1,1,0,100\na,2,6,5,0\na,3,7,5,0\n")
                .unwrap();
        let ids: Vec<_> = set.targets.iter().map(|t| t.id.as_deref()).collect();
        assert_eq!(ids, vec![Some("b"), Some("a")]);
        assert_eq!(set.targets[0].first_line, 2);
        assert_eq!(set.targets[1].first_line, 3);
        assert_eq!(samples(&set.targets[0]).len(), 2);
        assert_eq!(samples(&set.targets[0])[0].z, 100.0);
        assert_eq!(samples(&set.targets[1]).len(), 3);
        assert_eq!(set.targets[1].track.span(), (0.0, 3.0));
    }

    #[test]
    fn unsorted_time() {
        let e = err("target,time,x,y\na,0,0,0\na,5,1,0\nb,1,0,0\nb,2,0,0\na,4,2,0\n");
        assert_eq!(e.line, Some(6));
        assert_eq!(e.field.as_deref(), Some("time"));
        assert_eq!(
            e.to_string(),
            "t.csv:6: field 'time': time 4 comes before 5 on line 3: the samples of target 'a' \
             must be in strictly increasing time order"
        );
    }

    #[test]
    fn duplicate_time() {
        let e = err("time,x,y\n0,0,0\n1,1,0\n1,2,0\n");
        assert_eq!(e.line, Some(4));
        assert_eq!(e.field.as_deref(), Some("time"));
        assert!(
            e.message.starts_with("time 1 repeats the time of line 3"),
            "{e}"
        );
    }

    #[test]
    fn target_with_one_sample() {
        let e = err("target,time,x,y\na,0,0,0\nb,0,0,0\na,1,1,0\n");
        assert_eq!(e.line, Some(3));
        assert_eq!(e.field.as_deref(), Some("target"));
        assert_eq!(
            e.message,
            "target 'b' has only 1 sample; a track needs at least 2"
        );
        let e = err("time,x,y\n0,0,0\n");
        assert_eq!(e.line, Some(2));
        assert_eq!(e.field, None);
        assert!(e.message.starts_with("the track has only 1 sample"), "{e}");
    }

    #[test]
    fn column_rules_apply() {
        let e = err("time,x,y,zz\n0,0,0,0\n1,0,0,0\n");
        assert_eq!(e.field.as_deref(), Some("zz"));
        assert!(e.message.contains("(did you mean 'z'?)"), "{e}");
        assert!(
            e.message
                .ends_with("known columns: time, x, y, z, target, hdop"),
            "{e}"
        );
        let e = err("time,x\n0,0\n1,0\n");
        assert_eq!(e.field.as_deref(), Some("y"));
        let e = err("time,x,y\n0,0,0\n1,inf,0\n");
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("x")));
        let e = err("time,x,y,z\n0,0,0,\n1,0,0,0\n");
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("z")));
        let e = err("time,x,y\n");
        assert!(e.message.starts_with("no track samples"), "{e}");
    }

    #[test]
    fn a_fix_may_leave_its_hdop_and_altitude_empty() {
        let t = parse_track_csv(
            "time,lat,lon,alt,hdop\n0,50,8,120,1.5\n1,50.001,8,,\n2,50.002,8,130,\n",
            Path::new("t.csv"),
        )
        .unwrap();
        let got: Vec<_> = t[0]
            .samples
            .iter()
            .map(|s| match s.pos {
                SamplePos::Geodetic { alt, .. } => (alt, s.hdop),
                SamplePos::Local { .. } => panic!("lat, lon give WGS84"),
            })
            .collect();
        assert_eq!(
            got,
            [(Some(120.0), Some(1.5)), (None, None), (Some(130.0), None)]
        );
        // An empty cell is still no position: z, x, lat are not optional by the fix.
        let e = parse_track_csv("time,lat,lon\n0,,8\n1,50,8\n", Path::new("t.csv")).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("lat")));
    }

    #[test]
    fn every_bad_row_of_a_track_is_named_in_one_run() {
        let mut text = String::from("time,x,y\n0,0,0\n1,a,0\n2,0,0\n3,0,b\n4,0,0\n5,c,0\n");
        let e = parse_track_csv(&text, Path::new("t.csv")).unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(3), Some("x")),
            "the first"
        );
        assert!(e.message.contains("3 bad rows in this file"), "{e}");
        for (line, field) in [(5, "y"), (7, "x")] {
            assert!(
                e.message
                    .contains(&format!("t.csv:{line}: field '{field}'")),
                "{line}: {e}"
            );
        }
        // Past the listed ones, the rest are counted.
        for i in 6..60 {
            text.push_str(&format!("{i},z,0\n"));
        }
        let e = parse_track_csv(&text, Path::new("t.csv")).unwrap_err();
        assert!(e.message.contains("57 bad rows in this file"), "{e}");
        assert!(e.message.contains("... and 37 more"), "{e}");
    }
}
