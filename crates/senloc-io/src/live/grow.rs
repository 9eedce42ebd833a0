//! A track of a live data set grown in place ([`LiveData::extend_track`]): what a load
//! says of each track, kept to say it again as the track grows by the load's own rules
//! (the rules are [`crate::live`]'s).

use std::path::PathBuf;

use senloc_core::{Track, TrackSample, Trajectory};

use super::{LiveData, Reload, TrackGrowth};
use crate::dataset::{LATE_REPORT_S, SensorPass};
use crate::input::{
    Ground, HdopSum, LoadOptions, Loaded, far_note, frame_sample, gap_note, has_no_altitude,
    lowest_note, max_gap_of, sigma_note,
};
use crate::track::{RawSample, RawTrack, SamplePos};

/// What a load says of one track, kept to say it again as the track grows.
#[derive(Debug, Clone)]
pub(super) struct LiveTrack {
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
pub(super) struct Lowest {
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
        if framed.is_empty() {
            return Ok(TrackGrowth {
                sensors: Vec::new(),
                end: self.track_end(target).unwrap_or(f64::NAN),
            });
        }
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
        let sensors = self
            .on_track
            .get(k)
            .into_iter()
            .flatten()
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
            end: self.track_end(target).unwrap_or(f64::NAN),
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
        let Some(lt) = self.tracks.get(k) else {
            return Err(Reload::NewTrack);
        };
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
}

impl LiveTrack {
    /// What a load said of track `t` of file `path`, named `name`, put in the data set as
    /// `track`.
    pub(super) fn new(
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
pub(super) fn lowest_fix(tracks: &[LiveTrack], loaded: &Loaded) -> Option<Lowest> {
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
