//! Joining reports to tracks: which target each report heard, checked against the track's
//! span, grouped into the per-sensor passes the estimators take.

use std::collections::HashMap;
use std::path::Path;

use senloc_core::{Observation, SensorData, TargetPass, Track, Trajectory};

use crate::error::InputError;
use crate::reports::ReportRow;
use crate::time::{UtcTime, add_seconds, format_utc};
use crate::track::TrackSet;

/// Reports matched to tracks, ready for the estimators.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Every target of the track file, in its order; an unnamed target is called "1".
    pub tracks: Vec<(String, Track)>,
    /// Sensors in order of first appearance in the reports.
    pub sensors: Vec<SensorReports>,
}

/// All reports of one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorReports {
    pub id: String,
    /// One pass per target the sensor heard, in the order of `Dataset::tracks`.
    pub passes: Vec<SensorPass>,
}

/// One sensor's reports of one target.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorPass {
    /// Index into `Dataset::tracks`.
    pub track_index: usize,
    /// Bearings in radians, sorted by time (ties keep file order).
    pub reports: Vec<Observation>,
    /// The file line of each report, in the same order.
    pub lines: Vec<usize>,
}

impl Dataset {
    /// The borrowed view of sensor `i` the estimators take.
    ///
    /// # Panics
    /// If `i` is not an index of `sensors`, or a pass's `track_index` is not one of
    /// `tracks` (which `assemble` never produces).
    pub fn sensor_data(&self, i: usize) -> SensorData<'_> {
        let s = &self.sensors[i];
        SensorData {
            sensor: &s.id,
            passes: s
                .passes
                .iter()
                .map(|p| {
                    let (target, track) = &self.tracks[p.track_index];
                    TargetPass {
                        target,
                        track,
                        reports: p.reports.clone(),
                    }
                })
                .collect(),
        }
    }
}

/// One sensor's reports of one track, with their lines, in file order.
type Unsorted = Vec<(Observation, usize)>;

fn name_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A time in a message: seconds, and with a UTC epoch the UTC time too.
fn show_time(t: f64, epoch: Option<UtcTime>) -> String {
    match epoch.and_then(|e| add_seconds(e, t)) {
        Some(u) => format!("{} ({t} s)", format_utc(u)),
        None => t.to_string(),
    }
}

fn show_span(start: f64, end: f64, epoch: Option<UtcTime>) -> String {
    match (
        epoch.and_then(|e| add_seconds(e, start)),
        epoch.and_then(|e| add_seconds(e, end)),
    ) {
        (Some(a), Some(b)) => format!(
            "{} to {} ({start} to {end} s)",
            format_utc(a),
            format_utc(b)
        ),
        _ => format!("[{start}, {end}] s"),
    }
}

/// Matches each report to its target's track and groups the reports by sensor and target.
///
/// A report that names no target, when there are several, goes to the one track whose
/// span holds its time. Errors are located in the reports file (`reports_path`), at the
/// report that does not fit.
pub fn assemble(
    reports: &[ReportRow],
    reports_path: &Path,
    tracks: &TrackSet,
) -> Result<Dataset, InputError> {
    assemble_in(reports, reports_path, tracks, None)
}

/// [`assemble`], with the UTC time of second 0 (when the data set has one) for messages.
pub fn assemble_in(
    reports: &[ReportRow],
    reports_path: &Path,
    tracks: &TrackSet,
    epoch: Option<UtcTime>,
) -> Result<Dataset, InputError> {
    if tracks.targets.is_empty() {
        return Err(InputError::new(
            reports_path,
            "the track file gives no target",
        ));
    }
    if reports.is_empty() {
        return Err(InputError::new(reports_path, "there are no reports"));
    }
    let names: Vec<String> = tracks
        .targets
        .iter()
        .enumerate()
        .map(|(i, t)| t.id.clone().unwrap_or_else(|| (i + 1).to_string()))
        .collect();
    let unnamed_single = matches!(tracks.targets.as_slice(), [only] if only.id.is_none());

    let mut report_targets: Vec<&str> = Vec::new();
    for r in reports {
        if let Some(t) = r.target.as_deref() {
            if !report_targets.contains(&t) {
                report_targets.push(t);
            }
        }
    }
    if unnamed_single && report_targets.len() > 1 {
        let first_line = reports
            .iter()
            .find(|r| r.target.as_deref() == report_targets.get(1).copied())
            .map_or(1, |r| r.line);
        return Err(InputError::at(
            reports_path,
            first_line,
            "target",
            format!(
                "the track file has one unnamed target but the reports name {} targets ({}); \
                 add a target column to the track file",
                report_targets.len(),
                name_list(&report_targets)
            ),
        ));
    }

    let index_of: HashMap<&str, usize> = tracks
        .targets
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.id.as_deref().map(|id| (id, i)))
        .collect();
    let known: Vec<&str> = names.iter().map(String::as_str).collect();

    let mut sensor_index: HashMap<&str, usize> = HashMap::new();
    let mut grouped: Vec<(String, Vec<Unsorted>)> = Vec::new();
    for r in reports {
        let ti = if unnamed_single {
            0
        } else {
            match r.target.as_deref() {
                Some(t) => *index_of.get(t).ok_or_else(|| {
                    InputError::at(
                        reports_path,
                        r.line,
                        "target",
                        format!(
                            "target '{t}' is not in the track file; its targets are {}",
                            name_list(&known)
                        ),
                    )
                })?,
                None if tracks.targets.len() == 1 => 0,
                None => {
                    let covering: Vec<usize> = tracks
                        .targets
                        .iter()
                        .enumerate()
                        .filter(|(_, t)| {
                            let (a, b) = t.track.span();
                            (a..=b).contains(&r.time)
                        })
                        .map(|(i, _)| i)
                        .collect();
                    match covering.as_slice() {
                        [only] => *only,
                        [] => {
                            let spans = tracks
                                .targets
                                .iter()
                                .zip(&names)
                                .map(|(t, n)| {
                                    let (a, b) = t.track.span();
                                    format!("'{n}' {}", show_span(a, b, epoch))
                                })
                                .collect::<Vec<_>>()
                                .join(", ");
                            return Err(InputError::at(
                                reports_path,
                                r.line,
                                "time",
                                format!(
                                    "time {} lies outside every track ({spans}); a report \
                                     must fall within the track of the target it heard",
                                    show_time(r.time, epoch)
                                ),
                            ));
                        }
                        many => {
                            let within: Vec<&str> = many
                                .iter()
                                .filter_map(|&i| names.get(i).map(String::as_str))
                                .collect();
                            return Err(InputError::new(
                                reports_path,
                                format!(
                                    "the reports name no target but the track file has {} \
                                     targets ({}), and time {} lies within the tracks of {}; \
                                     add a target column to the reports",
                                    tracks.targets.len(),
                                    name_list(&known),
                                    show_time(r.time, epoch),
                                    name_list(&within)
                                ),
                            )
                            .with_line(r.line));
                        }
                    }
                }
            }
        };
        let (Some(target), Some(name)) = (tracks.targets.get(ti), names.get(ti)) else {
            continue;
        };
        let (start, end) = target.track.span();
        if !(start..=end).contains(&r.time) {
            return Err(InputError::at(
                reports_path,
                r.line,
                "time",
                format!(
                    "time {} lies outside the track of target '{name}', which spans {}",
                    show_time(r.time, epoch),
                    show_span(start, end, epoch)
                ),
            ));
        }
        let si = *sensor_index.entry(r.sensor.as_str()).or_insert_with(|| {
            grouped.push((r.sensor.clone(), vec![Vec::new(); tracks.targets.len()]));
            grouped.len() - 1
        });
        if let Some(pass) = grouped.get_mut(si).and_then(|(_, p)| p.get_mut(ti)) {
            pass.push((
                Observation {
                    time: r.time,
                    bearing: r.bearing_deg.to_radians(),
                    weight: r.weight,
                    sigma: r.sigma_deg.map(f64::to_radians),
                },
                r.line,
            ));
        }
    }

    let sensors = grouped
        .into_iter()
        .map(|(id, per_track)| SensorReports {
            id,
            passes: per_track
                .into_iter()
                .enumerate()
                .filter(|(_, reps)| !reps.is_empty())
                .map(|(track_index, mut reps)| {
                    // Stable, so reports at one time keep their file order.
                    reps.sort_by(|a, b| a.0.time.total_cmp(&b.0.time));
                    let (reports, lines) = reps.into_iter().unzip();
                    SensorPass {
                        track_index,
                        reports,
                        lines,
                    }
                })
                .collect(),
        })
        .collect();
    Ok(Dataset {
        tracks: names
            .into_iter()
            .zip(tracks.targets.iter().map(|t| t.track.clone()))
            .collect(),
        sensors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reports::parse_reports;
    use crate::track::parse_track;

    fn run(reports: &str, track: &str) -> Result<Dataset, InputError> {
        let r = parse_reports(reports, Path::new("r.csv")).unwrap();
        let t = parse_track(track, Path::new("t.csv")).unwrap();
        assemble(&r, Path::new("r.csv"), &t)
    }

    fn err(reports: &str, track: &str) -> InputError {
        match run(reports, track) {
            Ok(d) => panic!("expected an error, got {d:?}"),
            Err(e) => e,
        }
    }

    const TWO: &str = "target,time,x,y\na,0,0,0\nb,0,0,0\na,100,1000,0\nb,50,0,500\n";

    #[test]
    fn groups_by_sensor_and_target_and_sorts_by_time() {
        let d = run(
            "sensor,target,time,bearing,weight\n\
             s2,b,10,90,1\n\
             s1,a,30,10,1\n\
             s1,b,5,20,2\n\
             s1,a,20,30,1\n\
             s1,a,20,40,1\n\
             s2,b,1,45,1\n",
            TWO,
        )
        .unwrap();
        assert_eq!(d.tracks.len(), 2);
        assert_eq!(d.tracks[0].0, "a");
        assert_eq!(d.tracks[1].0, "b");
        let ids: Vec<_> = d.sensors.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(ids, vec!["s2", "s1"]);
        let s1 = &d.sensors[1];
        assert_eq!(s1.passes.len(), 2);
        assert_eq!(s1.passes[0].track_index, 0);
        assert_eq!(s1.passes[0].lines, vec![5, 6, 3]);
        let times: Vec<_> = s1.passes[0].reports.iter().map(|o| o.time).collect();
        assert_eq!(times, vec![20.0, 20.0, 30.0]);
        assert!((s1.passes[0].reports[0].bearing - 30f64.to_radians()).abs() < 1e-15);
        assert_eq!(s1.passes[1].track_index, 1);
        assert_eq!(s1.passes[1].reports[0].weight, 2.0);
        let s2 = &d.sensors[0];
        assert_eq!(s2.passes.len(), 1);
        assert_eq!(s2.passes[0].track_index, 1);
        assert_eq!(s2.passes[0].lines, vec![7, 2]);

        let data = d.sensor_data(1);
        assert_eq!(data.sensor, "s1");
        assert_eq!(data.n_reports(), 4);
        assert_eq!(data.passes[0].target, "a");
        assert_eq!(data.passes[1].target, "b");
        assert_eq!(data.passes[1].track, &d.tracks[1].1);
    }

    #[test]
    fn unnamed_track_takes_every_report() {
        let track = "time,x,y\n0,0,0\n10,100,0\n";
        let d = run("sensor,time,bearing\ns,1,10\ns,2,20\n", track).unwrap();
        assert_eq!(d.tracks[0].0, "1");
        assert_eq!(d.sensors[0].passes[0].reports.len(), 2);
        // One named target in the reports is still that one track.
        let d = run("sensor,target,time,bearing\ns,x,1,10\n", track).unwrap();
        assert_eq!(d.sensors[0].passes[0].track_index, 0);
    }

    #[test]
    fn several_report_targets_against_unnamed_track() {
        let e = err(
            "sensor,target,time,bearing\ns,a,1,10\ns,a,2,10\ns,b,3,10\n",
            "time,x,y\n0,0,0\n10,100,0\n",
        );
        assert_eq!((e.line, e.field.as_deref()), (Some(4), Some("target")));
        assert!(
            e.message.starts_with(
                "the track file has one unnamed target but the reports name 2 targets ('a', 'b')"
            ),
            "{e}"
        );
    }

    #[test]
    fn reports_without_target_need_a_single_track() {
        let e = err("sensor,time,bearing\ns,1,10\n", TWO);
        assert_eq!(e.line, Some(2));
        assert!(
            e.message
                .contains("the track file has 2 targets ('a', 'b')"),
            "{e}"
        );
        let d = run(
            "sensor,time,bearing\ns,1,10\n",
            "target,time,x,y\nonly,0,0,0\nonly,10,1,0\n",
        )
        .unwrap();
        assert_eq!(d.tracks[0].0, "only");
    }

    #[test]
    fn unknown_target() {
        let e = err("sensor,target,time,bearing\ns,a,1,10\ns,c,2,10\n", TWO);
        assert_eq!(
            e.to_string(),
            "r.csv:3: field 'target': target 'c' is not in the track file; its targets are 'a', \
             'b'"
        );
    }

    #[test]
    fn report_outside_track_span() {
        let e = err("sensor,target,time,bearing\ns,a,100,10\ns,b,50.5,10\n", TWO);
        assert_eq!(
            e.to_string(),
            "r.csv:3: field 'time': time 50.5 lies outside the track of target 'b', which spans \
             [0, 50] s"
        );
        let e = err("sensor,target,time,bearing\ns,a,-1,10\n", TWO);
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("time")));
    }

    #[test]
    fn reports_without_target_go_to_the_track_that_covers_them() {
        let two = "target,time,x,y\na,0,0,0\na,10,100,0\nb,20,0,0\nb,30,0,100\n";
        let d = run("sensor,time,bearing\ns,5,10\ns,25,20\n", two).unwrap();
        let p = &d.sensors[0].passes;
        assert_eq!((p[0].track_index, p[1].track_index), (0, 1));
        let e = err("sensor,time,bearing\ns,5,10\ns,15,20\n", two);
        assert_eq!(
            e.to_string(),
            "r.csv:3: field 'time': time 15 lies outside every track ('a' [0, 10] s, 'b' [20, \
             30] s); a report must fall within the track of the target it heard"
        );
    }

    #[test]
    fn messages_show_utc_with_an_epoch() {
        let r = parse_reports(
            "sensor,target,time,bearing\ns,a,100.5,10\n",
            Path::new("r.csv"),
        )
        .unwrap();
        let t = parse_track(TWO, Path::new("t.csv")).unwrap();
        let epoch = crate::time::parse_rfc3339("2024-05-14T09:30:00Z").ok();
        let e = assemble_in(&r, Path::new("r.csv"), &t, epoch).unwrap_err();
        assert_eq!(
            e.message,
            "time 2024-05-14T09:31:40.500Z (100.5 s) lies outside the track of target 'a', \
             which spans 2024-05-14T09:30:00Z to 2024-05-14T09:31:40Z (0 to 100 s)"
        );
    }
}
