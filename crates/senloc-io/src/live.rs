//! A data set that grows as reports and track points come, for a front end that takes
//! them live (the station): new reports are put on the time base and joined to the tracks
//! by the rules a load of all of them follows ([`crate::load_parts`]), and added to their
//! sensors' passes in place; new points of a track are put in the ground frame and on the
//! time base by those rules too and put into the track where their times fall. A front end
//! re-solves only the sensors they touch, and nothing of the rest is copied.
//!
//! The rule: a data set loaded from some of the data and grown by the rest is, to the
//! bit, the data set a load of all of it gives (tracks, passes, skipped reports, notes;
//! only the order of the sensors differs, a sensor first heard in an extension coming
//! after the others), or the growth says why it cannot be ([`Reload`]) and changes
//! nothing, and the caller loads all of it again:
//! - reports: a UTC time before the epoch or a time of the other kind (`TimeBase`), a
//!   target named beside the only track (`Targets`), other options (`Options`). Reports at
//!   one time keep the order of their line numbers, which are taken to grow in the order
//!   the reports came (as a file's do), so that the passes are those of a load of every
//!   report in that order;
//! - track points ([`LiveData::extend_track`], in any order; those before the track's
//!   end are put in their place): a target with no track yet (`NewTrack`; a track needs
//!   two points, and a new one renumbers the tracks), no origin given beside WGS84 points
//!   (`Origin`: the centroid moves with every fix; pin it with [`LoadOptions::origin`]),
//!   a fix below the tracks' lowest altitude when no ground altitude is given (`Ground`:
//!   every height moves; pin it with [`LoadOptions::ground_alt`]), a point of the other
//!   kind than its track's (`Kind`), a point before the epoch or of the other kind of time
//!   (`TimeBase`), a time the track has already or a fix too far for one field (`Refused`:
//!   a load of all of it refuses it, and says why), and a track's span moved while a
//!   report naming no target is matched by the spans of several tracks (`Spans`);
//! - what a load notes of a track is said again as it grows, in the load's order: its
//!   farthest fix past 50 km, its gaps longer than the largest allowed (named by their
//!   fixes' lines), its GPS error from HDOP, a WGS84 track with no altitude, and the fix
//!   whose altitude is the sensors' ground (the first of the lowest).
//!
//! A growth names the sensors whose answers the new points may change
//! ([`TrackGrowth::sensors`]): those with a report on the track received from the point
//! before a new one to a minute after the point after it (the sound's travel from a target
//! beyond any acoustic sensor's range; [`crate::dataset::LATE_REPORT_S`]), from the start
//! when a new point is the first, to the end when it is the last; every sensor of the track
//! when its GPS error comes from HDOP and moved. Points after the track's last cost their
//! own number of steps whatever the track's length; points before it a rebuild of that
//! track alone.

mod grow;

use std::collections::{BTreeSet, HashMap, HashSet};
use std::fmt;
use std::path::Path;

use senloc_core::Trajectory;

use crate::dataset::{Join, LoadSkip, SensorPass, SensorReports, named_targets, observation};
use crate::input::{Ground, LoadError, LoadOptions, Loaded, load_parts_join, seconds_on};
use crate::reports::TimedReport;
use crate::time::{TimeValue, add_seconds};
use crate::track::TrackFile;
use grow::{LiveTrack, Lowest, lowest_fix};

/// Why new reports or track points cannot be added in place: the caller loads all of
/// them again.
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
    /// Whether a report (of nonzero weight) names no target: beside several tracks it is
    /// matched by their spans.
    untargeted: bool,
    /// The ground frame the tracks were put in.
    ground: Ground,
    /// Each track of the data set, in its order, as it grows.
    tracks: Vec<LiveTrack>,
    track_index: HashMap<String, usize>,
    /// The sensors with a pass on each track, sorted.
    on_track: Vec<Vec<usize>>,
    /// How many of the notes are the track files' own (the first ones).
    file_notes: usize,
    /// The fix whose altitude is the sensors' ground, when none was given.
    lowest: Option<Lowest>,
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
        let untargeted = reports
            .iter()
            .any(|r| r.row.target.is_none() && r.row.weight != 0.0);
        let (loaded, join, ground) = load_parts_join(reports_path, reports, Vec::new(), &files, o)?;
        let sensor_index = loaded
            .dataset
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id.clone(), i))
            .collect();
        let mut on_track = vec![Vec::new(); loaded.dataset.tracks.len()];
        for (si, s) in loaded.dataset.sensors.iter().enumerate() {
            for p in &s.passes {
                if let Some(v) = on_track.get_mut(p.track_index) {
                    v.push(si);
                }
            }
        }
        let file_notes = files.iter().map(|f| f.notes.len()).sum();
        let raw_tracks = files.into_iter().flat_map(|f| {
            let path = f.path;
            f.tracks.into_iter().map(move |t| (path.clone(), t))
        });
        let mut tracks = Vec::new();
        for ((path, t), (name, track)) in raw_tracks.zip(&loaded.dataset.tracks) {
            tracks.push(LiveTrack::new(path, name, t, track, &ground, &loaded, o));
        }
        let lowest = match o.ground_alt {
            Some(_) => None,
            None => lowest_fix(&tracks, &loaded),
        };
        let track_index = loaded
            .dataset
            .tracks
            .iter()
            .enumerate()
            .map(|(i, (n, _))| (n.clone(), i))
            .collect();
        Ok(LiveData {
            loaded,
            join,
            options: o.clone(),
            targets,
            sensor_index,
            untargeted,
            ground,
            tracks,
            track_index,
            on_track,
            file_notes,
            lowest,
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
        let k = *self.track_index.get(target)?;
        Some(self.loaded.dataset.tracks.get(k)?.1.span().1)
    }

    /// Whether a time fits the time base as it stands, `offset` (s) added to it.
    fn on_time_base(&self, t: &TimeValue, offset: f64) -> bool {
        // With the epoch given, every time is placed by it; else the epoch is the
        // earliest UTC time down to the second, which a later time leaves where it is.
        self.options.time_epoch.is_some()
            || match (t, self.loaded.epoch) {
                (TimeValue::Seconds(_), None) => true,
                (TimeValue::Utc(u), Some(e)) => add_seconds(*u, offset).is_some_and(|t| t >= e),
                _ => false,
            }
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
            if !self.on_time_base(&r.time, o.time_offset) {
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
            match row.target.as_deref() {
                Some(t) if !self.targets.contains(t) => {
                    self.targets.insert(t.to_string());
                }
                None if row.weight != 0.0 => self.untargeted = true,
                _ => {}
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
                            if let Some(on) = self.on_track.get_mut(ti) {
                                let at = on.partition_point(|&x| x < si);
                                on.insert(at, si);
                            }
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
