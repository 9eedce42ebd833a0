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
use std::path::{Path, PathBuf};

use senloc_core::{Track, TrackSample, Trajectory};

use crate::dataset::{
    Join, LATE_REPORT_S, LoadSkip, SensorPass, SensorReports, named_targets, observation,
};
use crate::input::{
    Ground, HdopSum, LoadError, LoadOptions, Loaded, far_note, frame_sample, gap_note,
    has_no_altitude, load_parts_join, lowest_note, max_gap_of, seconds_on, sigma_note,
};
use crate::reports::TimedReport;
use crate::time::{TimeValue, add_seconds};
use crate::track::{RawSample, RawTrack, SamplePos, TrackFile};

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

/// What a load says of one track, kept to say it again as the track grows.
#[derive(Debug, Clone)]
struct LiveTrack {
    /// Its file, and its name, as the notes give them.
    path: PathBuf,
    name: String,
    /// Whether its first fix is WGS84 (a GPS track), and whether any is of the other kind.
    geodetic: bool,
    mixed: bool,
    /// Its samples as given, in time order (the lines, HDOP and altitudes of the notes).
    raw: Vec<RawSample>,
    /// Its farthest fix from the origin (the first of them in time): distance, time, line.
    farthest: (f64, f64, usize),
    hdop: HdopSum,
    /// Its notes, in the order a load gives them: the far fix, the gaps, the GPS error.
    far_note: bool,
    gap_notes: usize,
    sigma_note: bool,
    /// Whether the note of a WGS84 track without altitudes is given.
    no_alt_note: bool,
}

impl LiveTrack {
    fn n_notes(&self) -> usize {
        usize::from(self.far_note) + self.gap_notes + usize::from(self.sigma_note)
    }
}

/// The lowest fix (the first of them, tracks and fixes in order): its altitude, track,
/// time and line.
#[derive(Debug, Clone, Copy)]
struct Lowest {
    alt: f64,
    track: usize,
    t: f64,
    line: usize,
}

fn is_geodetic(s: &RawSample) -> bool {
    matches!(s.pos, SamplePos::Geodetic { .. })
}

fn altitude(s: &RawSample) -> Option<f64> {
    match s.pos {
        SamplePos::Geodetic { alt, .. } => alt,
        SamplePos::Local { .. } => None,
    }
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

    /// Adds points (in any order) to the track of `target`, loaded with options `o`: the
    /// sensors whose answers they may change and the track's new end, or why they cannot
    /// be added in place, in which case nothing was added.
    pub fn extend_track(
        &mut self,
        target: &str,
        samples: Vec<RawSample>,
        o: &LoadOptions,
    ) -> Result<TrackGrowth, Reload> {
        let (k, framed) = self.check_points(target, samples, o)?;
        let Some((_, Track::Sampled(tr))) = self.loaded.dataset.tracks.get_mut(k) else {
            return Err(Reload::NewTrack);
        };
        let (start, end) = tr.span();
        let moves_span = framed.iter().any(|f| f.0.t < start || f.0.t > end);
        if moves_span && self.untargeted && self.join.by_spans() {
            return Err(Reload::Spans);
        }
        let appended = framed.first().is_some_and(|f| f.0.t > end);
        // The track refuses a repeated time or a value that is not finite, as a load
        // does, and then changes nothing; past it nothing can fail.
        let changed = tr
            .insert_samples(framed.iter().map(|f| f.0).collect())
            .map_err(|_| Reload::Refused)?;
        let old_sigma = tr.position_sigma();
        let lt = &mut self.tracks[k];
        let mut new_raw = Vec::with_capacity(framed.len());
        for (p, d, raw) in framed {
            // The first of the farthest fixes in time is the one a load names.
            let far = lt.farthest;
            if lt.geodetic && (d > far.0 || (d == far.0 && d > 0.0 && p.t < far.1)) {
                lt.farthest = (d, p.t, raw.line);
            }
            new_raw.push((p.t, raw));
        }
        let has_altitude = new_raw.iter().any(|(_, r)| altitude(r).is_some());
        if appended {
            for (_, r) in &new_raw {
                lt.hdop.add(r);
            }
            lt.raw.extend(new_raw.iter().map(|(_, r)| *r));
        } else {
            lt.raw = merge_raw(std::mem::take(&mut lt.raw), tr.samples(), &new_raw);
            lt.hdop = HdopSum::of(&lt.raw);
        }
        let mut all_sensors = false;
        if let Some(uere) = o.track_sigma_from_hdop {
            if let Some(sigma) = lt.hdop.sigma(uere) {
                tr.set_position_sigma(sigma);
            }
            // Every report of the track rests on its GPS error.
            all_sensors = tr.position_sigma().map(f64::to_bits) != old_sigma.map(f64::to_bits);
        }
        self.renote_track(k, appended, end);
        if has_altitude {
            self.renote_altitudes(k, &new_raw);
        }
        if moves_span {
            let spans: Vec<(f64, f64)> = self
                .loaded
                .dataset
                .tracks
                .iter()
                .map(|(_, t)| t.span())
                .collect();
            self.join.set_spans(&spans, self.loaded.epoch);
        }
        let track = &self.loaded.dataset.tracks[k].1;
        let sensors = self.on_track[k]
            .iter()
            .copied()
            .filter(|&si| {
                all_sensors
                    || self.loaded.dataset.sensors[si]
                        .passes
                        .iter()
                        .filter(|p| p.track_index == k)
                        .any(|p| heard_in(p, &changed))
            })
            .collect();
        Ok(TrackGrowth {
            sensors,
            end: track.span().1,
        })
    }

    /// The track of `target` and the new points in its frame and on the time base (in
    /// time order, with their distance from the origin), or why they cannot be added in
    /// place; nothing is changed.
    #[allow(clippy::type_complexity)]
    fn check_points(
        &self,
        target: &str,
        samples: Vec<RawSample>,
        o: &LoadOptions,
    ) -> Result<(usize, Vec<(TrackSample, f64, RawSample)>), Reload> {
        if *o != self.options {
            return Err(Reload::Options);
        }
        let Some(&k) = self.track_index.get(target) else {
            return Err(Reload::NewTrack);
        };
        if o.origin.is_none() && (self.loaded.geodetic || samples.iter().any(is_geodetic)) {
            return Err(Reload::Origin);
        }
        let lt = &self.tracks[k];
        if lt.mixed || samples.iter().any(|s| is_geodetic(s) != lt.geodetic) {
            return Err(Reload::Kind);
        }
        if !samples.iter().all(|s| self.on_time_base(&s.time, 0.0)) {
            return Err(Reload::TimeBase);
        }
        let mut framed = Vec::with_capacity(samples.len());
        for s in samples {
            let (p, d) = frame_sample(&lt.path, &s, &self.ground, self.loaded.epoch)
                .map_err(|_| Reload::Refused)?;
            // A fix too far for one field: the load's error.
            if lt.geodetic && far_note(&lt.path, &lt.name, (d, s.line)).is_err() {
                return Err(Reload::Refused);
            }
            if o.ground_alt.is_none() {
                if let Some(a) = altitude(&s) {
                    if self.lowest.is_none_or(|l| a.total_cmp(&l.alt).is_lt()) {
                        return Err(Reload::Ground);
                    }
                }
            }
            framed.push((p, d, s));
        }
        framed.sort_by(|a, b| a.0.t.total_cmp(&b.0.t));
        Ok((k, framed))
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

    /// Where the notes of track `k` start: after the files' own, the ground's, the
    /// WGS84 tracks' without altitudes and the earlier tracks'.
    fn notes_of(&self, k: usize) -> usize {
        self.file_notes
            + usize::from(self.lowest.is_some())
            + self.tracks.iter().filter(|t| t.no_alt_note).count()
            + self.tracks[..k]
                .iter()
                .map(LiveTrack::n_notes)
                .sum::<usize>()
    }

    /// Says again what a load says of track `k` after its growth: its farthest fix, its
    /// gaps (only those after `old_end` are new when the points were `appended`), its
    /// GPS error.
    fn renote_track(&mut self, k: usize, appended: bool, old_end: f64) {
        let at = self.notes_of(k);
        let Some((_, Track::Sampled(tr))) = self.loaded.dataset.tracks.get(k) else {
            return;
        };
        let notes = &mut self.loaded.notes;
        let lt = &mut self.tracks[k];
        let (d, _, line) = lt.farthest;
        if let Ok(Some(n)) = far_note(&lt.path, &lt.name, (d, line)) {
            put_note(notes, at, &mut lt.far_note, n);
        }
        if let Some(g) = max_gap_of(&self.options, lt.geodetic) {
            let gaps_at = at + usize::from(lt.far_note);
            let first_new = if appended { lt.gap_notes } else { 0 };
            let keep = if appended { old_end } else { f64::NEG_INFINITY };
            let fresh: Vec<String> = tr
                .long_gaps()
                .filter(|&(from, _)| from >= keep)
                .map(|(from, to)| {
                    let i = tr.samples().partition_point(|p| p.t < from);
                    let line_of = |i: usize| lt.raw.get(i).map_or(0, |r| r.line);
                    gap_note(
                        &lt.path,
                        &lt.name,
                        (line_of(i), line_of(i + 1)),
                        (from, to),
                        g,
                    )
                })
                .collect();
            let range = gaps_at + first_new..gaps_at + lt.gap_notes;
            lt.gap_notes = first_new + fresh.len();
            notes.splice(range, fresh);
        }
        if let Some(uere) = self.options.track_sigma_from_hdop {
            if let Some(sigma) = lt.hdop.sigma(uere) {
                let n = sigma_note(&lt.path, &lt.name, sigma, uere);
                let sigma_at = at + usize::from(lt.far_note) + lt.gap_notes;
                put_note(notes, sigma_at, &mut lt.sigma_note, n);
            }
        }
    }

    /// Says again what a load says of the altitudes after new fixes of track `k` (time,
    /// sample): the track has altitudes now, and the first of the lowest fixes may be one
    /// of them.
    fn renote_altitudes(&mut self, k: usize, new_raw: &[(f64, RawSample)]) {
        if self.tracks[k].no_alt_note {
            let at = self.file_notes
                + usize::from(self.lowest.is_some())
                + self.tracks[..k].iter().filter(|t| t.no_alt_note).count();
            if at < self.loaded.notes.len() {
                self.loaded.notes.remove(at);
            }
            self.tracks[k].no_alt_note = false;
        }
        let Some(mut low) = self.lowest else { return };
        let mut moved = false;
        for &(t, r) in new_raw {
            let Some(a) = altitude(&r) else { continue };
            // Lower fixes asked for a reload: an equal one earlier in order is the first.
            if a.total_cmp(&low.alt).is_eq() && (k, t) < (low.track, low.t) {
                low = Lowest {
                    alt: a,
                    track: k,
                    t,
                    line: r.line,
                };
                moved = true;
            }
        }
        if moved {
            let n = lowest_note(low.alt, &self.tracks[low.track].path, low.line);
            if let Some(slot) = self.loaded.notes.get_mut(self.file_notes) {
                *slot = n;
            }
        }
        self.lowest = Some(low);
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

impl LiveTrack {
    /// What a load said of track `t` of file `path`, named `name`, put in the data set as
    /// `track`.
    fn new(
        path: PathBuf,
        name: &str,
        t: RawTrack,
        track: &Track,
        ground: &Ground,
        loaded: &Loaded,
        o: &LoadOptions,
    ) -> LiveTrack {
        let geodetic = t.is_geodetic();
        let mixed = t.samples.iter().any(|s| is_geodetic(s) != geodetic);
        // As the load finds it: the first, in time, of the farthest.
        let mut farthest = (0.0, 0.0, 0);
        for s in t.samples.iter().filter(|_| geodetic) {
            if let Ok((p, d)) = frame_sample(&path, s, ground, loaded.epoch) {
                if d > farthest.0 {
                    farthest = (d, p.t, s.line);
                }
            }
        }
        let far = matches!(far_note(&path, name, (farthest.0, farthest.2)), Ok(Some(_)));
        let gap_notes = match track {
            Track::Sampled(s) => s.long_gaps().count(),
            Track::Leg(_) => 0,
        };
        LiveTrack {
            name: name.to_string(),
            geodetic,
            mixed,
            farthest,
            hdop: HdopSum::of(&t.samples),
            far_note: far,
            gap_notes,
            sigma_note: o.track_sigma_from_hdop.is_some(),
            no_alt_note: has_no_altitude(&t),
            raw: t.samples,
            path,
        }
    }
}

/// The first of the lowest fixes of the tracks, tracks and fixes in order, as a load
/// takes the sensors' ground.
fn lowest_fix(tracks: &[LiveTrack], loaded: &Loaded) -> Option<Lowest> {
    let mut best: Option<Lowest> = None;
    for (k, (lt, (_, track))) in tracks.iter().zip(&loaded.dataset.tracks).enumerate() {
        let Track::Sampled(st) = track else { continue };
        for (s, p) in lt.raw.iter().zip(st.samples()) {
            if let Some(a) = altitude(s) {
                if best.is_none_or(|b| a.total_cmp(&b.alt).is_lt()) {
                    best = Some(Lowest {
                        alt: a,
                        track: k,
                        t: p.t,
                        line: s.line,
                    });
                }
            }
        }
    }
    best
}

/// The raw samples of a track after new ones (time, sample) were put in: in the order of
/// the track's samples, each new one where its time is.
fn merge_raw(
    old: Vec<RawSample>,
    samples: &[TrackSample],
    new: &[(f64, RawSample)],
) -> Vec<RawSample> {
    let mut out = Vec::with_capacity(samples.len());
    let (mut old, mut new) = (old.into_iter(), new.iter().peekable());
    for p in samples {
        let next = match new.peek() {
            Some((t, r)) if *t == p.t => {
                new.next();
                Some(*r)
            }
            _ => old.next(),
        };
        out.extend(next);
    }
    out
}

/// Sets the note at `at`, or puts it in there when there was none (`present`).
fn put_note(notes: &mut Vec<String>, at: usize, present: &mut bool, n: String) {
    if *present {
        if let Some(slot) = notes.get_mut(at) {
            *slot = n;
        }
    } else {
        notes.insert(at.min(notes.len()), n);
        *present = true;
    }
}

/// Whether a pass has a report whose emission may fall in one of the `changed` spans
/// of its track: received in it or at most [`LATE_REPORT_S`] after (the sound's travel
/// from a target beyond any acoustic sensor's range; the emission is never after the
/// reception).
fn heard_in(p: &SensorPass, changed: &[(f64, f64)]) -> bool {
    changed.iter().any(|&(lo, hi)| {
        let i = p.reports.partition_point(|o| o.time < lo);
        p.reports
            .get(i)
            .is_some_and(|o| o.time <= hi + LATE_REPORT_S)
    })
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
