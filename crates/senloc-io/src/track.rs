//! The track CSV: the known positions of one or more targets over time.

use std::collections::HashMap;
use std::path::Path;

use senloc_core::{SampledTrack, Track, TrackSample};

use crate::error::InputError;
use crate::table::{self, Column};

/// The columns of a track file, in the order the messages list them.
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
];

/// Every target of a track file, in order of first appearance.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackSet {
    pub targets: Vec<NamedTrack>,
}

/// One target's track.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTrack {
    /// `None` when the file has no `target` column (then it holds this one target only).
    pub id: Option<String>,
    /// Always `Track::Sampled`.
    pub track: Track,
    /// Line of the target's first sample.
    pub first_line: usize,
}

/// Reads a track CSV file.
pub fn read_track(path: &Path) -> Result<TrackSet, InputError> {
    parse_track(&table::read_text(path)?, path)
}

struct Group {
    id: Option<String>,
    first_line: usize,
    samples: Vec<TrackSample>,
    last_line: usize,
}

/// Parses the text of a track CSV; `path` is only used in messages.
pub fn parse_track(text: &str, path: &Path) -> Result<TrackSet, InputError> {
    let t = table::parse_table(text, path, TRACK_COLUMNS, "track samples")?;
    let mut groups: Vec<Group> = Vec::new();
    let mut by_id: HashMap<Option<String>, usize> = HashMap::new();
    let rows = t.map_rows(|row| {
        let time = row.required_number("time")?;
        let x = row.required_number("x")?;
        let y = row.required_number("y")?;
        let z = row.number("z")?.unwrap_or(0.0);
        let id = row.text("target")?.map(str::to_string);
        // The order check below needs the row's own error, with its spelling of 'time'.
        let order_error = row.error("time", "");
        Ok((row.line, id, TrackSample { t: time, x, y, z }, order_error))
    })?;
    for (line, id, sample, order_error) in rows {
        let time = sample.t;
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
            if time <= prev.t {
                let of =
                    g.id.as_ref()
                        .map(|id| format!(" of target '{id}'"))
                        .unwrap_or_default();
                let what = if time == prev.t {
                    format!("time {time} repeats the time of line {}", g.last_line)
                } else {
                    format!(
                        "time {time} comes before {} on line {}",
                        prev.t, g.last_line
                    )
                };
                return Err(InputError {
                    message: format!(
                        "{what}: the samples{of} must be in strictly increasing time order"
                    ),
                    ..order_error
                });
            }
        }
        g.samples.push(sample);
        g.last_line = line;
    }

    let has_target = t.has("target");
    let targets = groups
        .into_iter()
        .map(|g| {
            let located = |message: String| {
                let e = InputError::new(path, message).with_line(g.first_line);
                if has_target {
                    e.with_field("target")
                } else {
                    e
                }
            };
            if g.samples.len() < 2 {
                let who =
                    g.id.as_ref()
                        .map_or_else(|| "the track".to_string(), |id| format!("target '{id}'"));
                return Err(located(format!(
                    "{who} has only {} sample; a track needs at least 2",
                    g.samples.len()
                )));
            }
            let track = SampledTrack::new(g.samples).map_err(|e| located(e.to_string()))?;
            Ok(NamedTrack {
                id: g.id,
                track: Track::Sampled(track),
                first_line: g.first_line,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(TrackSet { targets })
}

#[cfg(test)]
mod tests {
    use super::*;
    use senloc_core::Trajectory;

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
            e.message.ends_with("known columns: time, x, y, z, target"),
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
}
