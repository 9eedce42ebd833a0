//! A data set that grows as reports come, for a front end that takes them live (the
//! station): new reports are put on the time base and joined to the tracks by the rules a
//! load of all of them follows ([`crate::load_parts`]), and added to their sensors' passes in
//! place, so that a front end re-solves only the sensors they touch and copies nothing of
//! the rest.
//!
//! It says when it cannot ([`Reload`]): reports that would change how every report is put
//! on the time base or joined (a UTC time before the epoch, a time of the other kind, a
//! target named beside the only track, other options) ask for a load of all of them again.
//! Reports at one time keep the order of their line numbers, which are taken to grow in
//! the order the reports came (as a file's do), so that the passes are those of a load of
//! every report in that order. A sensor first heard in an extension comes after the
//! others.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::fmt;
use std::path::Path;

use crate::dataset::{Join, LoadSkip, SensorPass, SensorReports, named_targets, observation};
use crate::input::{LoadError, LoadOptions, Loaded, load_parts_join, seconds_on};
use crate::reports::TimedReport;
use crate::time::{TimeValue, add_seconds};
use crate::track::{RawSample, SamplePos, TrackFile};
use senloc_core::Trajectory;

/// Why new reports cannot be added in place: the caller loads all of them again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reload {
    /// The options differ from those the data set was loaded with.
    Options,
    /// A report's time would move the time base, or is of the other kind (seconds beside
    /// UTC times).
    TimeBase,
    /// A report names a target the others did not, beside the only track: which track the
    /// reports go to may change.
    Targets,
    /// No origin was given and the tracks are WGS84: the frame's origin, the centroid of
    /// every fix, moves with each new one (pin it with [`LoadOptions::origin`]).
    Origin,
    /// The points are of a target with no track yet: the tracks' indices may change.
    NewTrack,
    /// A fix below the tracks' lowest altitude (or the first altitude) moves the sensors'
    /// ground, and with it every height (pin it with [`LoadOptions::ground_alt`]).
    Ground,
    /// A point of the other kind (local x, y beside latitude, longitude) in a track.
    Kind,
    /// A load of all the data refuses the new points (a time repeated, a fix too far from
    /// the origin, a value out of range): a load says which.
    Refused,
    /// Reports that name no target are matched to one of several tracks by the tracks'
    /// spans, which the new points change.
    Spans,
}

impl fmt::Display for Reload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Reload::Options => "the load options changed",
            Reload::TimeBase => "a report's time moves the time base",
            Reload::Targets => "a report names a new target beside the only track",
            Reload::Origin => "no origin is given and the WGS84 tracks' centroid moves",
            Reload::NewTrack => "the points are of a target with no track yet",
            Reload::Ground => "a fix moves the tracks' lowest altitude, the sensors' ground",
            Reload::Kind => "a point is of the other kind (x, y beside latitude, longitude)",
            Reload::Refused => "a load of all the data refuses the new points",
            Reload::Spans => {
                "the new points move a track's span, by which reports naming no target are \
                 matched"
            }
        })
    }
}

/// What new points of a track changed, for the caller to re-solve.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackGrowth {
    /// Sensors (indices) whose reports on this track the new points may change: those with
    /// a report in a span the new points change (interpolation neighbours), or all of the
    /// track's sensors when its GPS sigma comes from HDOP (it moves with every fix).
    pub sensors: Vec<usize>,
    /// The track's last time after the growth.
    pub end: f64,
}

/// A loaded data set that takes more reports in place.
#[derive(Debug, Clone)]
pub struct LiveData {
    loaded: Loaded,
    join: Join,
    options: LoadOptions,
    /// The targets the reports named.
    targets: HashSet<String>,
    sensor_index: HashMap<String, usize>,
}

impl LiveData {
    /// Loads the reports and track files as [`crate::load_parts`] does (no bad rows).
    pub fn load(
        reports_path: &Path,
        reports: Vec<TimedReport>,
        files: Vec<TrackFile>,
        o: &LoadOptions,
    ) -> Result<LiveData, LoadError> {
        let targets: HashSet<String> = named_targets(reports.iter().map(|r| &r.row))
            .into_iter()
            .map(str::to_string)
            .collect();
        let (loaded, join) = load_parts_join(reports_path, reports, Vec::new(), files, o)?;
        let sensor_index = loaded
            .dataset
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id.clone(), i))
            .collect();
        Ok(LiveData {
            loaded,
            join,
            options: o.clone(),
            targets,
            sensor_index,
        })
    }

    /// The data set as it stands.
    pub fn loaded(&self) -> &Loaded {
        &self.loaded
    }

    /// The index in [`Loaded::dataset`] of a sensor.
    pub fn sensor_index(&self, id: &str) -> Option<usize> {
        self.sensor_index.get(id).copied()
    }

    /// The last time of a target's track on the data set's time base (s), if it has one.
    pub fn track_end(&self, target: &str) -> Option<f64> {
        self.loaded
            .dataset
            .tracks
            .iter()
            .find(|(n, _)| n == target)
            .map(|(_, t)| t.span().1)
    }

    /// Adds points (in any order) to the track of `target`, loaded with options `o`: the
    /// sensors whose answers they may change and the track's new end, or why they cannot
    /// be added in place, in which case nothing was added.
    pub fn extend_track(
        &mut self,
        target: &str,
        samples: Vec<RawSample>,
        o: &LoadOptions,
    ) -> Result<TrackGrowth, Reload> {
        if *o != self.options {
            return Err(Reload::Options);
        }
        if self.track_end(target).is_none() {
            return Err(Reload::NewTrack);
        }
        if o.origin.is_none()
            && (self.loaded.geodetic
                || samples
                    .iter()
                    .any(|s| matches!(s.pos, SamplePos::Geodetic { .. })))
        {
            return Err(Reload::Origin);
        }
        // Not yet grown in place.
        Err(Reload::Refused)
    }

    /// Adds reports, loaded with options `o`: the indices of the sensors they touch
    /// (sorted), or why they cannot be added in place, in which case nothing was added.
    pub fn extend(
        &mut self,
        reports: Vec<TimedReport>,
        o: &LoadOptions,
    ) -> Result<Vec<usize>, Reload> {
        if *o != self.options {
            return Err(Reload::Options);
        }
        let epoch = self.loaded.epoch;
        for r in &reports {
            // With the epoch given, every time is placed by it; else the epoch is the
            // earliest UTC time down to the second, which a later time leaves where it is.
            let fits = o.time_epoch.is_some()
                || match (&r.time, epoch) {
                    (TimeValue::Seconds(_), None) => true,
                    (TimeValue::Utc(u), Some(e)) => {
                        add_seconds(*u, o.time_offset).is_some_and(|t| t >= e)
                    }
                    _ => false,
                };
            if !fits {
                return Err(Reload::TimeBase);
            }
            if self.join.depends_on_targets() {
                if let Some(t) = r.row.target.as_deref() {
                    if !self.targets.contains(t) {
                        return Err(Reload::Targets);
                    }
                }
            }
        }
        let ds = &mut self.loaded.dataset;
        let mut touched: BTreeSet<usize> = BTreeSet::new();
        let mut grown: HashSet<(usize, usize)> = HashSet::new();
        let mut skipped: BTreeSet<usize> = BTreeSet::new();
        for r in reports {
            let mut row = r.row;
            row.time = seconds_on(&r.time, epoch) + o.time_offset;
            if let Some(t) = row.target.as_deref() {
                if !self.targets.contains(t) {
                    self.targets.insert(t.to_string());
                }
            }
            let si = match self.sensor_index.get(row.sensor.as_str()) {
                Some(&i) => i,
                None => {
                    ds.sensors.push(SensorReports {
                        id: row.sensor.clone(),
                        passes: Vec::new(),
                        skipped: Vec::new(),
                    });
                    let i = ds.sensors.len() - 1;
                    self.sensor_index.insert(row.sensor.clone(), i);
                    i
                }
            };
            touched.insert(si);
            let s = &mut ds.sensors[si];
            match self.join.place(&row) {
                Err(reason) => {
                    s.skipped.push(LoadSkip {
                        line: row.line,
                        reason,
                    });
                    skipped.insert(si);
                }
                Ok(ti) => {
                    // Passes in the order of the tracks, as a load makes them.
                    let k = match s.passes.iter().position(|p| p.track_index == ti) {
                        Some(k) => k,
                        None => {
                            let k = s.passes.partition_point(|p| p.track_index < ti);
                            s.passes.insert(
                                k,
                                SensorPass {
                                    track_index: ti,
                                    reports: Vec::new(),
                                    lines: Vec::new(),
                                },
                            );
                            k
                        }
                    };
                    s.passes[k].reports.push(observation(&row));
                    s.passes[k].lines.push(row.line);
                    grown.insert((si, ti));
                }
            }
        }
        for (si, ti) in grown {
            if let Some(p) = ds.sensors[si]
                .passes
                .iter_mut()
                .find(|p| p.track_index == ti)
            {
                sort_pass(p);
            }
        }
        for si in skipped {
            ds.sensors[si].skipped.sort_by_key(|k| k.line);
        }
        Ok(touched.into_iter().collect())
    }
}

/// Sorts a pass by time, reports at one time by line: nothing to do in the usual case of
/// reports that came in time order.
fn sort_pass(p: &mut SensorPass) {
    let key = |i: usize| (p.reports[i].time, p.lines[i]);
    let sorted = (1..p.reports.len()).all(|i| {
        let (a, b) = (key(i - 1), key(i));
        a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).is_le()
    });
    if sorted {
        return;
    }
    let mut both: Vec<_> = p.reports.drain(..).zip(p.lines.drain(..)).collect();
    both.sort_by(|a, b| a.0.time.total_cmp(&b.0.time).then(a.1.cmp(&b.1)));
    (p.reports, p.lines) = both.into_iter().unzip();
}
