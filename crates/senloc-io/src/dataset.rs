//! Joining reports to tracks: which target each report heard, grouped into the per-sensor
//! passes the estimators take, with every report that cannot be joined skipped and counted
//! against its sensor with the reason (it never stops the other reports).
//!
//! Whether a track covers a report is judged later, by the report's emission time at the
//! sensor's estimate ([`senloc_core::screen`]); here a report is only matched to a target.
//! Memory grows with the reports, not with sensors times targets: passes are kept only for
//! the (sensor, target) pairs that occur.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::Path;

use senloc_core::track::END_ALLOWANCE_S;
use senloc_core::{Observation, SensorData, TargetPass, Track, Trajectory};

use crate::error::InputError;
use crate::reports::ReportRow;
use crate::reports::scan::{Block, Compact, CompactReports, NONE};
use crate::time::{UtcTime, add_seconds, format_utc};
use crate::track::TrackSet;
use rayon::prelude::*;

/// How long (s) after a track's last fix a report naming no target may still be matched
/// to that track when no track spans its time: sound heard a minute after the last fix
/// left the target some 20 km away, beyond any acoustic sensor's range.
pub const LATE_REPORT_S: f64 = 60.0;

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
    /// The sensor's reports that could not be used at all, in file order.
    pub skipped: Vec<LoadSkip>,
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

/// A report left out while reading and joining, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadSkip {
    /// Its line in the reports file.
    pub line: usize,
    pub reason: LoadSkipReason,
}

/// Why a report was left out while reading and joining.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadSkipReason {
    /// The row could not be read (skipped on request); `message` says why.
    BadRow {
        field: Option<String>,
        message: String,
    },
    /// Its weight is 0: "ignore this report".
    ZeroWeight,
    /// It names a target that no track gives.
    UnknownTarget { target: String, known: String },
    /// It names no target, and its time lies within no track.
    OutsideEveryTrack { spans: String },
    /// It names no target, and its time lies within the tracks of several.
    AmbiguousTarget { within: String },
}

impl LoadSkipReason {
    /// A stable short name of the reason, for machine-readable outputs.
    pub fn code(&self) -> &'static str {
        match self {
            LoadSkipReason::BadRow { .. } => "bad_row",
            LoadSkipReason::ZeroWeight => "weight_zero",
            LoadSkipReason::UnknownTarget { .. } => "unknown_target",
            LoadSkipReason::OutsideEveryTrack { .. } => "outside_every_track",
            LoadSkipReason::AmbiguousTarget { .. } => "ambiguous_target",
        }
    }
}

impl fmt::Display for LoadSkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoadSkipReason::BadRow { field, message } => match field {
                Some(fl) => write!(f, "bad row: field '{fl}': {message}"),
                None => write!(f, "bad row: {message}"),
            },
            LoadSkipReason::ZeroWeight => write!(f, "weight 0: ignored as asked"),
            LoadSkipReason::UnknownTarget { target, known } => {
                write!(f, "target '{target}' has no track (the tracks are {known})")
            }
            LoadSkipReason::OutsideEveryTrack { spans } => write!(
                f,
                "no target named, and the time lies outside every track ({spans})"
            ),
            LoadSkipReason::AmbiguousTarget { within } => write!(
                f,
                "no target named, and the time lies within the tracks of {within}: add a \
                 target column to the reports"
            ),
        }
    }
}

impl SensorReports {
    /// The reports of every pass.
    pub fn n_reports(&self) -> usize {
        self.passes.iter().map(|p| p.reports.len()).sum()
    }
}

impl Dataset {
    /// The box (x min, x max, y min, y max) of every sampled track's fixes; `None` for
    /// legs only.
    pub fn track_extent(&self) -> Option<[f64; 4]> {
        let mut b: Option<[f64; 4]> = None;
        for (_, t) in &self.tracks {
            let Track::Sampled(s) = t else { continue };
            for p in s.samples() {
                let e = b.get_or_insert([p.x, p.x, p.y, p.y]);
                *e = [e[0].min(p.x), e[1].max(p.x), e[2].min(p.y), e[3].max(p.y)];
            }
        }
        b
    }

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
                        reports: std::borrow::Cow::Borrowed(&p.reports),
                    }
                })
                .collect(),
        }
    }
}

fn name_list<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names
        .into_iter()
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn show_span(start: f64, end: f64, epoch: Option<UtcTime>) -> String {
    let (a, b) = (
        senloc_core::fmt::seconds(start),
        senloc_core::fmt::seconds(end),
    );
    match (
        epoch.and_then(|e| add_seconds(e, start)),
        epoch.and_then(|e| add_seconds(e, end)),
    ) {
        (Some(u), Some(v)) => format!("{} to {} ({a} to {b} s)", format_utc(u), format_utc(v)),
        _ => format!("[{a}, {b}] s"),
    }
}

/// Which of a set of time spans (widened by `before` and `after`) hold a time, the first
/// two by index: a sweep over the spans' ends cuts the time line into pieces, each with
/// the spans that hold all of it, so a query is one binary search whatever the overlaps.
#[derive(Debug, Clone)]
struct SpanIndex {
    /// Start of each piece, increasing; a piece ends where the next starts.
    starts: Vec<f64>,
    /// The first two spans (by index) holding each piece, both ends included.
    holders: Vec<Vec<usize>>,
}

impl SpanIndex {
    fn new(spans: &[(f64, f64)], before: f64, after: f64) -> Self {
        let mut cuts: Vec<f64> = spans
            .iter()
            .flat_map(|&(a, b)| [a - before, b + after])
            .collect();
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        // Events: spans opening at each cut, and closing just after it (ends included).
        let mut opening: Vec<(f64, usize)> = spans
            .iter()
            .enumerate()
            .map(|(i, &(a, _))| (a - before, i))
            .collect();
        let mut closing: Vec<(f64, usize)> = spans
            .iter()
            .enumerate()
            .map(|(i, &(_, b))| (b + after, i))
            .collect();
        opening.sort_by(|x, y| x.0.total_cmp(&y.0));
        closing.sort_by(|x, y| x.0.total_cmp(&y.0));
        let (mut o, mut c) = (0, 0);
        let mut active = std::collections::BTreeSet::new();
        let mut starts = Vec::with_capacity(2 * cuts.len());
        let mut holders = Vec::with_capacity(2 * cuts.len());
        for &t in &cuts {
            while o < opening.len() && opening[o].0 <= t {
                active.insert(opening[o].1);
                o += 1;
            }
            // The cut itself: spans open at it or closing at it hold it.
            starts.push(t);
            holders.push(active.iter().take(2).copied().collect());
            while c < closing.len() && closing[c].0 <= t {
                active.remove(&closing[c].1);
                c += 1;
            }
            // The open piece after the cut, up to the next one.
            starts.push(next_up(t));
            holders.push(active.iter().take(2).copied().collect());
        }
        SpanIndex { starts, holders }
    }

    fn covering(&self, t: f64) -> Vec<usize> {
        let k = self.starts.partition_point(|&s| s <= t);
        match k.checked_sub(1) {
            Some(i) => self.holders[i].clone(),
            None => Vec::new(),
        }
    }
}

/// The next float above `t` (finite `t`): the first time after a cut.
fn next_up(t: f64) -> f64 {
    if t == 0.0 {
        return f64::from_bits(1);
    }
    let b = t.to_bits();
    f64::from_bits(if t > 0.0 { b + 1 } else { b - 1 })
}

/// Matches each report to its target's track and groups the reports by sensor and target.
///
/// A report that names no target, when there are several, goes to the one track whose
/// span holds its time (or, where none does, the one that ended less than
/// [`LATE_REPORT_S`] before it). Reports that cannot be matched are skipped and counted
/// against their sensor; errors are kept for what makes the whole file unusable.
#[cfg(test)]
pub(crate) fn assemble(
    reports: &[ReportRow],
    reports_path: &Path,
    tracks: &TrackSet,
) -> Result<Dataset, InputError> {
    assemble_with_epoch(reports, reports_path, tracks, None).map(|(d, _)| d)
}

/// How each report is matched to a track: the rules of [`assemble_with_epoch`], kept apart so
/// that a data set that grows report by report ([`crate::live`]) joins its new reports
/// exactly as a load of all of them would.
#[derive(Debug, Clone)]
pub(crate) struct Join {
    /// Each track's name in the data set ("1", "2", ... for unnamed ones).
    names: Vec<String>,
    /// The track of each target name the reports may give.
    index_of: HashMap<String, usize>,
    /// One unnamed track: it takes every report.
    unnamed_single: bool,
    n_tracks: usize,
    /// The tracks holding a time, strictly and with the allowances (several tracks only).
    strict: Option<SpanIndex>,
    wide: Option<SpanIndex>,
    /// The tracks' names, and their spans, as messages list them.
    known: String,
    spans: String,
}

impl Join {
    /// The rules for `tracks`, given the targets the reports name (in order of first
    /// appearance); also the notes on what was assumed.
    fn new(
        tracks: &TrackSet,
        report_targets: &[&str],
        epoch: Option<UtcTime>,
    ) -> (Join, Vec<String>) {
        let mut notes = Vec::new();
        let names: Vec<String> = tracks
            .targets
            .iter()
            .enumerate()
            .map(|(i, t)| t.id.clone().unwrap_or_else(|| (i + 1).to_string()))
            .collect();
        let unnamed_single = matches!(tracks.targets.as_slice(), [only] if only.id.is_none());
        let mut index_of: HashMap<String, usize> = tracks
            .targets
            .iter()
            .enumerate()
            .filter_map(|(i, t)| t.id.clone().map(|id| (id, i)))
            .collect();
        // One named track, and reports that name one other target: that is the track (a
        // GPX trk name seldom matches the name the sensors' network gives the target).
        if let ([only], [named]) = (tracks.targets.as_slice(), report_targets) {
            if let Some(id) = only.id.as_deref() {
                if id != *named {
                    index_of.insert((*named).to_string(), 0);
                    notes.push(format!(
                        "the reports name target '{named}' and the only track is '{id}': it \
                         is taken as that target's track"
                    ));
                }
            }
        }
        let known = name_list(names.iter().take(20).map(String::as_str));
        let spans: Vec<(f64, f64)> = tracks.targets.iter().map(|t| t.track.span()).collect();
        let mut join = Join {
            n_tracks: tracks.targets.len(),
            strict: None,
            wide: None,
            names,
            index_of,
            unnamed_single,
            known,
            spans: String::new(),
        };
        join.set_spans(&spans, epoch);
        (join, notes)
    }

    /// Sets the tracks' spans (each track's first and last time, in order), by which
    /// reports naming no target are matched, and the text messages list them in.
    pub(crate) fn set_spans(&mut self, spans: &[(f64, f64)], epoch: Option<UtcTime>) {
        self.spans = self
            .names
            .iter()
            .zip(spans)
            .take(20)
            .map(|(n, &(a, b))| format!("'{n}' {}", show_span(a, b, epoch)))
            .collect::<Vec<_>>()
            .join(", ");
        // Reports that name no target, against several tracks: which tracks hold a time.
        let several = !self.unnamed_single && self.n_tracks > 1;
        self.strict = several.then(|| SpanIndex::new(spans, 0.0, 0.0));
        self.wide = several.then(|| SpanIndex::new(spans, END_ALLOWANCE_S, LATE_REPORT_S));
    }

    /// Whether a report naming no target is matched by the tracks' spans (several
    /// tracks), which then change how it is joined as they grow.
    pub(crate) fn by_spans(&self) -> bool {
        self.strict.is_some()
    }

    /// Whether the targets the reports name change how reports are matched: with one
    /// track, a second target named (or a first one other than the track's) does.
    pub(crate) fn depends_on_targets(&self) -> bool {
        self.n_tracks == 1
    }

    /// The track of a report (of nonzero weight), or why it has none.
    fn target_of(&self, r: &ReportRow) -> Result<usize, LoadSkipReason> {
        if self.unnamed_single {
            return Ok(0);
        }
        match r.target.as_deref() {
            Some(t) => self.named(t),
            None => self.unnamed(r.time),
        }
    }

    /// The track of a report that names target `t` (unless one unnamed track takes all).
    fn named(&self, t: &str) -> Result<usize, LoadSkipReason> {
        self.index_of
            .get(t)
            .copied()
            .ok_or_else(|| LoadSkipReason::UnknownTarget {
                target: t.to_string(),
                known: self.known.clone(),
            })
    }

    /// The track of a report at `time` (s, on the time base) that names no target.
    fn unnamed(&self, time: f64) -> Result<usize, LoadSkipReason> {
        if self.n_tracks == 1 {
            return Ok(0);
        }
        let (Some(strict), Some(wide)) = (&self.strict, &self.wide) else {
            return Err(LoadSkipReason::OutsideEveryTrack {
                spans: self.spans.clone(),
            });
        };
        let mut hit = strict.covering(time);
        if hit.is_empty() {
            hit = wide.covering(time);
        }
        match hit.as_slice() {
            [only] => Ok(*only),
            [] => Err(LoadSkipReason::OutsideEveryTrack {
                spans: self.spans.clone(),
            }),
            _ => Err(LoadSkipReason::AmbiguousTarget {
                within: name_list(
                    hit.iter()
                        .filter_map(|&i| self.names.get(i).map(String::as_str)),
                ),
            }),
        }
    }

    /// Where a report goes: `Ok(track index)`, or the reason it is skipped.
    pub(crate) fn place(&self, r: &ReportRow) -> Result<usize, LoadSkipReason> {
        if r.weight == 0.0 {
            return Err(LoadSkipReason::ZeroWeight);
        }
        self.target_of(r)
    }
}

/// A report row as the estimators take it (bearings in radians).
pub(crate) fn observation(r: &ReportRow) -> Observation {
    observation_of(r.time, r.bearing_deg, r.weight, r.sigma_deg, r.snr)
}

/// A report's values as the estimators take them: the one conversion (degrees to radians).
fn observation_of(
    time: f64,
    bearing_deg: f64,
    weight: f64,
    sigma_deg: Option<f64>,
    snr: Option<f64>,
) -> Observation {
    Observation::from_parts(
        time,
        bearing_deg.to_radians(),
        weight,
        sigma_deg.map(f64::to_radians),
        snr,
    )
}

/// The targets the reports name, in order of first appearance (a set keeps it linear).
pub(crate) fn named_targets<'a>(reports: impl IntoIterator<Item = &'a ReportRow>) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    let mut seen: HashSet<&str> = HashSet::new();
    for r in reports {
        if let Some(t) = r.target.as_deref() {
            if seen.insert(t) {
                out.push(t);
            }
        }
    }
    out
}

/// Matches each report to its target's track and groups the reports by sensor and target,
/// with the UTC time of second 0 (when the data set has one) for messages;
/// also returns the notes on what was assumed.
pub fn assemble_with_epoch(
    reports: &[ReportRow],
    reports_path: &Path,
    tracks: &TrackSet,
    epoch: Option<UtcTime>,
) -> Result<(Dataset, Vec<String>), InputError> {
    assemble_join(reports, reports_path, tracks, epoch).map(|(d, n, _)| (d, n))
}

/// [`assemble_with_epoch`], with the rules it joined by.
pub(crate) fn assemble_join(
    reports: &[ReportRow],
    reports_path: &Path,
    tracks: &TrackSet,
    epoch: Option<UtcTime>,
) -> Result<(Dataset, Vec<String>, Join), InputError> {
    assemble_compact(
        CompactReports::from_rows(reports),
        reports_path,
        tracks,
        epoch,
        None,
    )
}

/// The targets the reports name, in order of first appearance, by index.
fn first_targets(reports: &CompactReports) -> Vec<u32> {
    if reports.in_order {
        return (0..u32::try_from(reports.targets.len()).unwrap_or(NONE)).collect();
    }
    let mut seen = vec![false; reports.targets.len()];
    let mut out = Vec::new();
    for (_, r) in reports.rows() {
        if let Some(s) = seen.get_mut(r.target as usize) {
            if !*s {
                *s = true;
                out.push(r.target);
            }
        }
    }
    out
}

/// [`assemble_join`] on compact reports, consumed block by block so that the rows and the
/// passes they fill are not both held whole. `base`: the epoch and the offset (s) that put
/// the reports' times on the time base, or `None` where they are on it already.
pub(crate) fn assemble_compact(
    reports: CompactReports,
    reports_path: &Path,
    tracks: &TrackSet,
    epoch: Option<UtcTime>,
    base: Option<(Option<UtcTime>, f64)>,
) -> Result<(Dataset, Vec<String>, Join), InputError> {
    if tracks.targets.is_empty() {
        return Err(InputError::new(
            reports_path,
            "the track file gives no target",
        ));
    }
    if reports.len() == 0 {
        return Err(InputError::new(reports_path, "there are no reports"));
    }
    let target_ids = first_targets(&reports);
    let report_targets: Vec<&str> = target_ids.iter().map(|&t| reports.targets.get(t)).collect();
    let unnamed_single = matches!(tracks.targets.as_slice(), [only] if only.id.is_none());
    if unnamed_single && report_targets.len() > 1 {
        let second = target_ids.get(1).copied();
        let first_line = reports
            .rows()
            .find(|(_, r)| Some(r.target) == second)
            .map_or(1, |(_, r)| usize::try_from(r.line).unwrap_or(usize::MAX));
        return Err(InputError::at(
            reports_path,
            first_line,
            "target",
            format!(
                "the track file has one unnamed target but the reports name {} targets ({}); \
                 add a target column to the track file",
                report_targets.len(),
                name_list(report_targets.iter().take(10).copied())
            ),
        ));
    }
    let (join, notes) = Join::new(tracks, &report_targets, epoch);
    // A named target's track depends on the name alone: found once a name.
    let by_target: Vec<Result<usize, LoadSkipReason>> = (0..reports.targets.len())
        .map(|t| join.named(reports.targets.get(t as u32)))
        .collect();
    // Where each report goes: its track, or why it has none.
    let place = |r: &Compact| {
        if r.weight == 0.0 {
            Err(LoadSkipReason::ZeroWeight)
        } else if unnamed_single {
            Ok(0)
        } else {
            match by_target.get(r.target as usize) {
                Some(t) => t.clone(),
                None => join.unnamed(r.time),
            }
        }
    };
    let sensors = fold_by_sensor(reports, base, &place);
    Ok((
        Dataset {
            tracks: join
                .names
                .iter()
                .cloned()
                .zip(tracks.targets.iter().map(|t| t.track.clone()))
                .collect(),
            sensors,
        },
        notes,
        join,
    ))
}

/// A run of consecutive rows of one block with one sensor and one track ([`NONE`]: rows
/// skipped), by where they are: the unit the fold below works in, so that a file that
/// lists a sensor's reports together costs a step a pass, not a step a row.
#[derive(Debug, Clone, Copy)]
struct Run {
    /// The sensor's index in the file's names.
    sensor: u32,
    track: u32,
    block: u32,
    start: u32,
    len: u32,
}

impl Run {
    /// The run's rows in the blocks read (none where a block was dropped).
    fn rows<'a>(&self, blocks: &'a [Block]) -> &'a [Compact] {
        blocks
            .get(self.block as usize)
            .and_then(|b| {
                b.rows
                    .get(self.start as usize..(self.start + self.len) as usize)
            })
            .unwrap_or(&[])
    }
}

/// The runs of one block, in row order.
fn runs_of(block: &Block, b: u32) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for (i, r) in block.rows.iter().enumerate() {
        match out.last_mut() {
            Some(run) if run.sensor == r.sensor && run.track == r.utc => run.len += 1,
            _ => out.push(Run {
                sensor: r.sensor,
                track: r.utc,
                block: b,
                start: u32::try_from(i).unwrap_or(u32::MAX),
                len: 1,
            }),
        }
    }
    out
}

/// One pass in the making: its sensor and track, its size, and where its runs are.
struct PassPlan {
    sensor: usize,
    track: usize,
    n: usize,
    /// The first and last block it has rows in.
    blocks: (u32, u32),
}

/// The rows of compact reports, their times put on the time base (`base`, as
/// [`assemble_compact`] takes it) and each placed on its track (`place`), grouped into each
/// sensor's passes: sensors in order of their first report,
/// each sensor's passes in the order of the tracks, each pass's reports sorted by time
/// (ties in file order), each skipped report with its reason (`place`'s) in file order.
///
/// In three steps, the first and last on every thread: each block's rows are placed and
/// its runs (rows of one sensor and track) found; the runs, in file order, name the sensors and passes
/// (a step a run); then each pass is filled from its runs, in parallel over the passes, a
/// block's worth at a time (the passes whose last rows are in it), and each block is
/// dropped once no pass still to fill has rows in it: where a file lists a sensor's
/// reports together, the rows and the passes are not both held whole. What each step
/// computes depends on the rows alone, never on which thread ran it.
fn fold_by_sensor(
    mut reports: CompactReports,
    base: Option<(Option<UtcTime>, f64)>,
    place: &(impl Fn(&Compact) -> Result<usize, LoadSkipReason> + Sync),
) -> Vec<SensorReports> {
    // Each report's time on the base and its track ([`NONE`] where it has none) in its
    // `utc` slot, which the time no longer needs, then the block's runs: rows apart, so
    // in parallel.
    let runs: Vec<Vec<Run>> = reports
        .blocks
        .par_iter_mut()
        .enumerate()
        .map(|(b, block)| {
            let Block { rows, utc } = block;
            for r in rows.iter_mut() {
                if let Some((e, offset)) = base {
                    r.time = crate::input::seconds_on(&Block::time_in(utc, r), e) + offset;
                }
                r.utc = match place(r) {
                    Ok(ti) => u32::try_from(ti).unwrap_or(NONE),
                    Err(_) => NONE,
                };
            }
            runs_of(block, u32::try_from(b).unwrap_or(u32::MAX))
        })
        .collect();
    let mut sensor_of: Vec<u32> = vec![NONE; reports.sensors.len()];
    let mut sensors: Vec<SensorReports> = Vec::new();
    let mut pass_index: HashMap<(usize, usize), u32> = HashMap::new();
    let mut plans: Vec<PassPlan> = Vec::new();
    // Each run's pass (in file order, the runs of skipped rows left out).
    let mut run_pass: Vec<(u32, Run)> = Vec::new();
    let mut last_pass: Option<(usize, usize, u32)> = None;
    let mut last_sensor: (u32, usize) = (NONE, 0);
    let names = &reports.sensors;
    for run in runs.iter().flatten() {
        let si = match last_sensor {
            (g, si) if g == run.sensor => si,
            _ => {
                let g = run.sensor as usize;
                let si = match sensor_of.get(g) {
                    Some(&si) if si != NONE => si as usize,
                    _ => {
                        sensors.push(SensorReports {
                            id: names.get(run.sensor).to_string(),
                            passes: Vec::new(),
                            skipped: Vec::new(),
                        });
                        let si = sensors.len() - 1;
                        if let Some(slot) = sensor_of.get_mut(g) {
                            *slot = u32::try_from(si).unwrap_or(NONE);
                        }
                        si
                    }
                };
                last_sensor = (run.sensor, si);
                si
            }
        };
        if run.track == NONE {
            for r in run.rows(&reports.blocks) {
                if let Err(reason) = place(r) {
                    sensors[si].skipped.push(LoadSkip {
                        line: usize::try_from(r.line).unwrap_or(usize::MAX),
                        reason,
                    });
                }
            }
            continue;
        }
        let ti = run.track as usize;
        let k = match last_pass {
            Some((a, b, k)) if (a, b) == (si, ti) => k,
            _ => {
                let k = *pass_index.entry((si, ti)).or_insert_with(|| {
                    plans.push(PassPlan {
                        sensor: si,
                        track: ti,
                        n: 0,
                        blocks: (run.block, run.block),
                    });
                    u32::try_from(plans.len() - 1).unwrap_or(NONE)
                });
                last_pass = Some((si, ti, k));
                k
            }
        };
        if let Some(p) = plans.get_mut(k as usize) {
            p.n += run.len as usize;
            p.blocks.1 = run.block;
        }
        run_pass.push((k, *run));
    }
    drop(pass_index);
    drop(runs);
    // Each pass's runs together, in file order (a stable counting sort by pass).
    let mut first_run: Vec<usize> = vec![0; plans.len() + 1];
    for &(k, _) in &run_pass {
        first_run[k as usize + 1] += 1;
    }
    for k in 0..plans.len() {
        first_run[k + 1] += first_run[k];
    }
    let mut at = first_run.clone();
    let mut by_pass: Vec<Run> = vec![
        Run {
            sensor: 0,
            track: 0,
            block: 0,
            start: 0,
            len: 0
        };
        run_pass.len()
    ];
    for (k, run) in run_pass {
        by_pass[at[k as usize]] = run;
        at[k as usize] += 1;
    }
    drop(at);
    // The passes by the block of their last rows; a block is needed until the first
    // block of every pass after it in that order is past it.
    let mut order: Vec<usize> = (0..plans.len()).collect();
    order.sort_by_key(|&k| plans[k].blocks.1);
    let mut keep_from: Vec<u32> = vec![u32::MAX; order.len() + 1];
    for (j, &k) in order.iter().enumerate().rev() {
        keep_from[j] = keep_from[j + 1].min(plans[k].blocks.0);
    }
    // A pass's room is taken here, on the calling thread, and only filled on the others:
    // a worker's own heap grows a page range at a time, each growth a change to the
    // process's map that stops the other thread's page faults meanwhile, and memory freed
    // where it was taken is freed cheaper at the run's end.
    let room = |k: usize| SensorPass {
        track_index: plans[k].track,
        reports: Vec::with_capacity(plans[k].n),
        lines: Vec::with_capacity(plans[k].n),
    };
    let fill = |k: usize, p: &mut SensorPass, blocks: &[Block]| {
        let mut sorted = true;
        for run in &by_pass[first_run[k]..first_run[k + 1]] {
            for r in run.rows(blocks) {
                if let Some(last) = p.reports.last() {
                    sorted &= last.time.total_cmp(&r.time).is_le();
                }
                p.reports.push(observation_of(
                    r.time,
                    r.bearing_deg,
                    r.weight,
                    r.sigma(),
                    r.snr(),
                ));
                p.lines.push(usize::try_from(r.line).unwrap_or(usize::MAX));
            }
        }
        if !sorted {
            sort_by_time(p);
        }
    };
    let mut filled: Vec<Option<SensorPass>> = (0..plans.len()).map(|_| None).collect();
    let mut dropped = 0usize;
    let mut j = 0usize;
    while j < order.len() {
        let last = plans[order[j]].blocks.1;
        let end = j + order[j..].partition_point(|&k| plans[k].blocks.1 == last);
        let mut made: Vec<(usize, SensorPass)> =
            order[j..end].iter().map(|&k| (k, room(k))).collect();
        made.par_iter_mut()
            .for_each(|(k, p)| fill(*k, p, &reports.blocks));
        for (k, p) in made {
            filled[k] = Some(p);
        }
        j = end;
        // The blocks before the first one a pass still to fill reads are done with.
        let keep = (keep_from[j] as usize).min(reports.blocks.len());
        while dropped < keep {
            reports.blocks[dropped] = Block::default();
            dropped += 1;
        }
    }
    drop(reports);
    // Each sensor's passes in the order of the tracks.
    let mut by_sensor: Vec<usize> = (0..plans.len()).collect();
    by_sensor.sort_by_key(|&k| (plans[k].sensor, plans[k].track));
    for k in by_sensor {
        if let Some(p) = filled.get_mut(k).and_then(Option::take) {
            sensors[plans[k].sensor].passes.push(p);
        }
    }
    sensors
}

/// A pass's reports sorted by time, stably (reports at one time keep their file order).
fn sort_by_time(p: &mut SensorPass) {
    let mut order: Vec<usize> = (0..p.reports.len()).collect();
    order.sort_by(|&a, &b| p.reports[a].time.total_cmp(&p.reports[b].time));
    p.reports = order.iter().map(|&k| p.reports[k]).collect();
    p.lines = order.iter().map(|&k| p.lines[k]).collect();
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

    /// The reasons of the reports skipped for each sensor, with their lines.
    fn skips(d: &Dataset) -> Vec<(String, usize, String)> {
        d.sensors
            .iter()
            .flat_map(|s| {
                s.skipped
                    .iter()
                    .map(|k| (s.id.clone(), k.line, k.reason.to_string()))
            })
            .collect()
    }

    #[test]
    fn reports_without_target_against_several_tracks_are_skipped_with_the_reason() {
        // Both tracks span t = 1: no telling which target the report heard.
        let d = run("sensor,time,bearing\ns,1,10\n", TWO).unwrap();
        assert_eq!(
            skips(&d),
            vec![(
                "s".to_string(),
                2,
                "no target named, and the time lies within the tracks of 'a', 'b': add a \
                 target column to the reports"
                    .to_string()
            )]
        );
        let d = run(
            "sensor,time,bearing\ns,1,10\n",
            "target,time,x,y\nonly,0,0,0\nonly,10,1,0\n",
        )
        .unwrap();
        assert_eq!(d.tracks[0].0, "only");
        assert!(skips(&d).is_empty());
    }

    #[test]
    fn an_unknown_target_is_skipped_and_the_others_kept() {
        let d = run("sensor,target,time,bearing\ns,a,1,10\ns,c,2,10\n", TWO).unwrap();
        assert_eq!(d.sensors[0].passes[0].reports.len(), 1);
        assert_eq!(
            skips(&d),
            vec![(
                "s".to_string(),
                3,
                "target 'c' has no track (the tracks are 'a', 'b')".to_string()
            )]
        );
    }

    #[test]
    fn the_only_track_named_otherwise_takes_the_reports_single_target() {
        let r = parse_reports(
            "sensor,target,time,bearing\ns,T1,1,10\n",
            Path::new("r.csv"),
        )
        .unwrap();
        let t = parse_track(
            "target,time,x,y\nMorning drive,0,0,0\nMorning drive,10,1,0\n",
            Path::new("t.csv"),
        )
        .unwrap();
        let (d, notes) = assemble_with_epoch(&r, Path::new("r.csv"), &t, None).unwrap();
        assert_eq!(d.sensors[0].passes[0].reports.len(), 1);
        assert_eq!(
            notes,
            vec![
                "the reports name target 'T1' and the only track is 'Morning drive': it is taken \
                 as that target's track"
            ]
        );
    }

    #[test]
    fn reception_times_beyond_the_track_are_kept_for_the_emission_test() {
        // Received after the last fix: may have been emitted inside the track, which only
        // the sensor's estimate tells (senloc_core::screen).
        let d = run("sensor,target,time,bearing\ns,a,100,10\ns,b,50.5,10\n", TWO).unwrap();
        assert_eq!(d.sensors[0].n_reports(), 2);
        assert!(skips(&d).is_empty());
    }

    #[test]
    fn weight_zero_is_skipped_and_counted() {
        let d = run(
            "sensor,target,time,bearing,weight\ns,a,1,10,1\ns,a,2,10,0\n",
            TWO,
        )
        .unwrap();
        assert_eq!(d.sensors[0].n_reports(), 1);
        assert_eq!(skips(&d)[0].2, "weight 0: ignored as asked");
    }

    #[test]
    fn reports_without_target_go_to_the_track_that_covers_them() {
        let two = "target,time,x,y\na,0,0,0\na,10,100,0\nb,20,0,0\nb,30,0,100\n";
        let d = run("sensor,time,bearing\ns,5,10\ns,25,20\n", two).unwrap();
        let p = &d.sensors[0].passes;
        assert_eq!((p[0].track_index, p[1].track_index), (0, 1));
        // Between the tracks: within a minute after 'a' ended, and not yet 'b': it goes to
        // 'a', whose last sound may still be arriving.
        let d = run("sensor,time,bearing\ns,5,10\ns,15,20\n", two).unwrap();
        assert_eq!(d.sensors[0].passes[0].reports.len(), 2);
        // Long after both: outside every track, said with the spans.
        let d = run("sensor,time,bearing\ns,5,10\ns,200,20\n", two).unwrap();
        assert_eq!(
            skips(&d)[0].2,
            "no target named, and the time lies outside every track ('a' [0, 10] s, 'b' \
             [20, 30] s)"
        );
    }

    #[test]
    fn messages_show_utc_with_an_epoch() {
        let r = parse_reports("sensor,time,bearing\ns,500.5,10\n", Path::new("r.csv")).unwrap();
        let t = parse_track(TWO, Path::new("t.csv")).unwrap();
        let epoch = crate::time::parse_rfc3339("2024-05-14T09:30:00Z").ok();
        let (d, _) = assemble_with_epoch(&r, Path::new("r.csv"), &t, epoch).unwrap();
        assert_eq!(
            skips(&d)[0].2,
            "no target named, and the time lies outside every track ('a' \
             2024-05-14T09:30:00Z to 2024-05-14T09:31:40Z (0 to 100 s), 'b' \
             2024-05-14T09:30:00Z to 2024-05-14T09:30:50Z (0 to 50 s))"
        );
    }

    #[test]
    fn span_index_finds_the_spans_that_hold_a_time() {
        let spans = [(0.0, 10.0), (5.0, 20.0), (30.0, 40.0)];
        let ix = SpanIndex::new(&spans, 0.0, 0.0);
        assert_eq!(ix.covering(-1.0), Vec::<usize>::new());
        assert_eq!(ix.covering(0.0), vec![0]);
        assert_eq!(ix.covering(7.0), vec![0, 1]);
        assert_eq!(ix.covering(10.0), vec![0, 1]);
        assert_eq!(ix.covering(10.5), vec![1]);
        assert_eq!(ix.covering(25.0), Vec::<usize>::new());
        assert_eq!(ix.covering(40.0), vec![2]);
        assert_eq!(ix.covering(40.1), Vec::<usize>::new());
        // Many nested spans: still only the first two.
        let many: Vec<(f64, f64)> = (0..10_000).map(|i| (-(i as f64), i as f64)).collect();
        let ix = SpanIndex::new(&many, 0.0, 0.0);
        assert_eq!(ix.covering(0.0), vec![0, 1]);
        assert_eq!(ix.covering(9_999.0), vec![9_999]);
    }

    /// The reports of `rows` cut into blocks of `k` rows, as the reader hands them over.
    fn in_blocks(rows: &[ReportRow], k: usize) -> CompactReports {
        let mut c = CompactReports::from_rows(rows);
        let all = std::mem::take(&mut c.blocks);
        c.blocks = all
            .into_iter()
            .flat_map(|b| b.rows)
            .collect::<Vec<_>>()
            .chunks(k)
            .map(|rows| Block {
                rows: rows.to_vec(),
                utc: Vec::new(),
            })
            .collect();
        c
    }

    #[test]
    fn the_blocks_a_file_is_read_in_do_not_change_the_data_set() {
        // Sensors listed together, sensors taking turns, passes that span blocks, times
        // out of order, skipped rows between: cut anywhere, the same data set.
        let mut reports = String::from("sensor,target,time,bearing,weight\n");
        for i in 0..40 {
            let s = if i < 20 { i / 7 } else { i % 3 };
            let t = if i % 5 == 0 { "b" } else { "a" };
            let w = if i % 11 == 0 { 0 } else { 1 };
            reports.push_str(&format!("s{s},{t},{},{},{w}\n", (i * 37) % 50, i));
        }
        reports.push_str("s9,c,1,1,1\n");
        let r = parse_reports(&reports, Path::new("r.csv")).unwrap();
        let t = parse_track(TWO, Path::new("t.csv")).unwrap();
        let one = assemble(&r, Path::new("r.csv"), &t).unwrap();
        assert_eq!(one.sensors.iter().map(|s| s.n_reports()).sum::<usize>(), 36);
        for k in [1, 2, 3, 7, 16, 41] {
            let (d, _, _) =
                assemble_compact(in_blocks(&r, k), Path::new("r.csv"), &t, None, None).unwrap();
            assert_eq!(d, one, "blocks of {k} rows");
        }
    }

    #[test]
    fn many_sensors_and_targets_keep_only_the_passes_that_occur() {
        // 2,000 sensors and 2,000 targets, one report each: memory must follow the reports
        // (a pass per sensor and target would be 4 million).
        let mut track = String::from("target,time,x,y\n");
        let mut reports = String::from("sensor,target,time,bearing\n");
        for i in 0..2000 {
            track.push_str(&format!("t{i},0,0,0\nt{i},10,100,0\n"));
            reports.push_str(&format!("s{i},t{i},5,10\n"));
        }
        let d = run(&reports, &track).unwrap();
        assert_eq!(d.sensors.len(), 2000);
        let passes: usize = d.sensors.iter().map(|s| s.passes.len()).sum();
        assert_eq!(passes, 2000);
        assert_eq!(d.sensors[1999].passes[0].track_index, 1999);
    }
}
