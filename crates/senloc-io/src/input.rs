//! Loading a data set from real-world files: a reports CSV and any number of track files
//! (CSV, GPX, NMEA), put on one time base (seconds after a UTC epoch when any time is UTC)
//! and, for WGS84 tracks, into the local ground frame of [`crate::geo`].
//!
//! Rules, each with its message when it does not hold:
//! - several track files, or several tracks in one, are several targets; a track the file
//!   does not name is called after its file (`field.gpx` is target `field`), unless it is
//!   the only track, which then takes every report as before;
//! - times are seconds or UTC (RFC 3339, GPS); the data set's epoch is `--time-epoch` when
//!   given (the UTC time of second 0 of the inputs in seconds), else the earliest UTC time
//!   of the inputs, down to the whole second. Inputs in seconds cannot be put beside UTC
//!   ones without `--time-epoch`. The time offset is added to every report time;
//! - the origin is `--origin` or the centroid of the WGS84 samples; the sensors' ground
//!   altitude is `--ground-alt` or the lowest altitude of the tracks (said in the notes);
//! - a gap of a GPS track longer than the largest allowed (10 s unless said; local x, y
//!   tracks are only checked when a gap is given) is named in the notes, and the reports
//!   emitted in it are skipped when the sensors are located ([`senloc_core::screen`]);
//! - bad rows of the reports are all found in one pass: an error listing them
//!   ([`LoadError::BadRows`]), or, when asked to skip them, counted against their sensors
//!   and kept for a rejects file.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use senloc_core::{SampledTrack, Track, TrackSample};

use crate::badrows::{BadRow, BadRows};
use crate::dataset::{Dataset, Join, LoadSkip, LoadSkipReason, SensorReports, assemble_compact};
use crate::error::InputError;
use crate::geo::LocalFrame;
use crate::reports::TimedReport;
use crate::reports::scan::{CompactReports, read_compact};
use crate::time::{
    RFC3339_EXAMPLE, TimeKind, TimeValue, UtcTime, add_seconds, floor_second, seconds_between,
};
use crate::track::{
    NamedTrack, RawSample, SamplePos, TrackFile, TrackFormat, TrackSet, read_track_file_in_zone,
};

/// The largest gap (s) between two fixes of a GPS track that a report may fall in, unless
/// told otherwise.
pub const DEFAULT_MAX_GAP_S: f64 = 10.0;

/// Beyond this distance from the origin (m) the ground frame's distortion, (d / R)^2 / 2,
/// passes 3e-5 and the notes say so.
const FAR_M: f64 = 50_000.0;

/// Beyond this distance (m) between the origin and a GPS fix, the data cannot be one field:
/// latitude and longitude swapped (45.07,7.68 for 7.68,45.07), or a fix from elsewhere.
pub const IMPLAUSIBLE_M: f64 = 200_000.0;

/// How to read and join the inputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadOptions {
    /// Overrides the choice of track reader by content.
    pub track_format: Option<TrackFormat>,
    /// Origin of the local frame (latitude, longitude in degrees); default: the centroid of
    /// the WGS84 track samples. Needed to put local x, y results on the earth.
    pub origin: Option<(f64, f64)>,
    /// The sensors' ground altitude (m, in the tracks' altitude datum).
    pub ground_alt: Option<f64>,
    /// Seconds added to every report time (a receiver clock that runs off).
    pub time_offset: f64,
    /// The UTC time of second 0 of every input whose times are seconds.
    pub time_epoch: Option<UtcTime>,
    /// The largest track gap (s) a report may fall in; `None`: [`DEFAULT_MAX_GAP_S`] for
    /// GPS (WGS84) tracks, no check for local x, y tracks.
    pub max_gap: Option<f64>,
    /// The UTC offset of the times, in reports or CSV tracks, that give none.
    pub time_zone: Option<crate::time::Zone>,
    /// Skip the reports' bad rows (counted against their sensors, and kept in
    /// [`Loaded::bad_rows`]) instead of failing with all of them listed.
    pub skip_bad_rows: bool,
    /// Take each track's GPS error (m per axis) from its fixes' HDOP: the rms HDOP times
    /// this user equivalent range error (m), over sqrt 2 (HDOP times UERE is the horizontal
    /// radial error, two axes). A track with no HDOP is refused.
    pub track_sigma_from_hdop: Option<f64>,
}

/// A user equivalent range error (m) of a consumer GPS receiver, for track errors from HDOP.
pub const DEFAULT_UERE_M: f64 = 5.0;

/// Why a data set could not be loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadError {
    /// A file cannot be used as a whole.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The reports have bad rows, and skipping them was not asked for.
    #[error(transparent)]
    BadRows(#[from] BadRows),
}

/// The HDOP of a track's fixes as its GPS error is taken from it: the sum of the squares,
/// in time order, of the fixes that give one. Kept apart so that a track that grows adds
/// its new fixes' squares to the sum and reaches the sum of all of them to the bit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct HdopSum {
    sum: f64,
    n: usize,
}

impl HdopSum {
    /// The sum of samples in time order.
    pub(crate) fn of<'a>(samples: impl IntoIterator<Item = &'a RawSample>) -> Self {
        let mut h = HdopSum::default();
        for s in samples {
            h.add(s);
        }
        h
    }

    /// Adds a fix after the others.
    pub(crate) fn add(&mut self, s: &RawSample) {
        if let Some(h) = s.hdop {
            self.sum += h * h;
            self.n += 1;
        }
    }

    /// The GPS error per axis (m) from the rms HDOP and the `uere`; none without HDOP.
    pub(crate) fn sigma(&self, uere: f64) -> Option<f64> {
        (self.n > 0).then(|| (self.sum / self.n as f64).sqrt() * uere / std::f64::consts::SQRT_2)
    }
}

/// A data set and what was assumed to build it.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    /// Times in seconds after `epoch` (or in the inputs' own seconds without one).
    pub dataset: Dataset,
    /// The ground frame (origin at the sensors' ground altitude), when the tracks are WGS84
    /// or an origin was given.
    pub frame: Option<LocalFrame>,
    /// The UTC time of second 0, when any time is UTC or `time_epoch` was given.
    pub epoch: Option<UtcTime>,
    /// How the epoch was chosen, for the output.
    pub epoch_source: Option<String>,
    /// How the origin was chosen, for the output.
    pub origin_source: Option<String>,
    /// Whether any track was WGS84.
    pub geodetic: bool,
    /// Whether the frame's origin was given (not the tracks' centroid).
    pub origin_given: bool,
    /// Things skipped or assumed, each a sentence for the warnings.
    pub notes: Vec<String>,
    /// The reports' bad rows that were skipped, in file order.
    pub bad_rows: Vec<BadRow>,
}

fn stem(p: &Path) -> String {
    p.file_stem().map_or_else(
        || p.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// Reads the reports and the track files and joins them into a data set.
///
/// # Examples
///
/// ```
/// use senloc_io::{LoadOptions, load};
/// let dir = tempfile::tempdir().unwrap();
/// let reports = dir.path().join("reports.csv");
/// let track = dir.path().join("track.gpx");
/// std::fs::write(&reports, "sensor,time,bearing\n\
///     S1,2024-05-14T09:30:01Z,10\nS1,2024-05-14T09:30:02Z,12\nS1,2024-05-14T09:30:03Z,15\n")
///     .unwrap();
/// std::fs::write(&track, r#"<gpx version="1.1" creator="t"><trk><name>truck</name><trkseg>
/// <trkpt lat="45.070" lon="7.680"><time>2024-05-14T09:30:00Z</time></trkpt>
/// <trkpt lat="45.070" lon="7.681"><time>2024-05-14T09:30:05Z</time></trkpt>
/// </trkseg></trk></gpx>"#).unwrap();
/// let l = load(&reports, &[track], &LoadOptions::default()).unwrap();
/// // One sensor, its three reports joined to the only track, on the earth.
/// assert_eq!(l.dataset.sensors[0].n_reports(), 3);
/// assert!(l.frame.is_some() && l.epoch.is_some());
/// ```
pub fn load(
    reports_path: &Path,
    track_paths: &[PathBuf],
    o: &LoadOptions,
) -> Result<Loaded, LoadError> {
    // The time offset and the track files given are checked by `load_parts`, for every
    // front end.
    let read_tracks = || -> Result<Vec<TrackFile>, InputError> {
        track_paths
            .iter()
            .map(|p| read_track_file_in_zone(p, o.track_format, o.time_zone))
            .collect()
    };
    // The tracks are read while the reports are (the reports' blocks leave a thread free
    // at their ends), where they are plain files: a pipe is read only once the reports
    // are known good, as ever. The reports' errors still come first.
    let plain = track_paths
        .iter()
        .all(|p| std::fs::metadata(p).is_ok_and(|m| m.is_file()));
    let (read, tracks) = if plain {
        let (r, t) = rayon::join(|| read_compact(reports_path, o.time_zone), read_tracks);
        (r, Some(t))
    } else {
        (read_compact(reports_path, o.time_zone), None)
    };
    let (reports, bad_rows) = read?;
    if !bad_rows.is_empty() && !o.skip_bad_rows {
        return Err(BadRows {
            file: reports_path.to_path_buf(),
            rows: bad_rows,
            good: reports.len(),
        }
        .into());
    }
    let files: Vec<TrackFile> = match tracks {
        Some(t) => t?,
        None => read_tracks()?,
    };
    load_compact_join(reports_path, reports, bad_rows, &files, o).map(|(l, _, _)| l)
}

/// [`load`] on reports and track files already read (a front end that holds its data in
/// memory, like the station, passes what it has): the same checks, frame, time base and
/// joining, so that the same data give the same data set. `reports_path` names the
/// reports in messages; `bad_rows` are the reports' skipped bad rows.
pub fn load_parts(
    reports_path: &Path,
    reports: Vec<TimedReport>,
    bad_rows: Vec<BadRow>,
    files: Vec<TrackFile>,
    o: &LoadOptions,
) -> Result<Loaded, LoadError> {
    load_parts_join(reports_path, reports, bad_rows, &files, o).map(|(l, _, _)| l)
}

/// [`load`] on named columns instead of files (a data frame's, an Arrow table's): the
/// reports and each track read by the files' header and value rules
/// ([`crate::reports::columns`]), then [`load_parts`]'s checks, frame, time base and join.
pub fn load_columns(
    reports: &crate::reports::columns::ColumnTable<'_>,
    tracks: &[crate::reports::columns::ColumnTable<'_>],
    o: &LoadOptions,
) -> Result<Loaded, LoadError> {
    use crate::reports::columns::{read_report_columns_compact, read_track_columns};
    let path = PathBuf::from(&reports.name);
    let (compact, bad_rows) = read_report_columns_compact(reports, o.time_zone)?;
    if !bad_rows.is_empty() && !o.skip_bad_rows {
        return Err(BadRows {
            file: path,
            rows: bad_rows,
            good: compact.len(),
        }
        .into());
    }
    let files: Vec<TrackFile> = tracks
        .iter()
        .map(|t| read_track_columns(t, o.time_zone))
        .collect::<Result<_, _>>()?;
    load_compact_join(&path, compact, bad_rows, &files, o).map(|(l, _, _)| l)
}

/// [`load_parts`], with the rules the reports were joined by: the parts checked, the
/// targets named, the time base, the ground frame, the tracks in it, then the join.
pub(crate) fn load_parts_join(
    reports_path: &Path,
    reports: Vec<TimedReport>,
    bad_rows: Vec<BadRow>,
    files: &[TrackFile],
    o: &LoadOptions,
) -> Result<(Loaded, Join, Ground), LoadError> {
    let reports = CompactReports::from_timed(reports);
    load_compact_join(reports_path, reports, bad_rows, files, o)
}

/// [`load_parts_join`] on compact reports, the one path of every load.
fn load_compact_join(
    reports_path: &Path,
    reports: CompactReports,
    bad_rows: Vec<BadRow>,
    files: &[TrackFile],
    o: &LoadOptions,
) -> Result<(Loaded, Join, Ground), LoadError> {
    let first_track = check_parts(reports_path, files, o)?;
    let mut notes: Vec<String> = files.iter().flat_map(|f| f.notes.clone()).collect();
    let names = name_tracks(files)?;
    let (epoch, epoch_source) = time_base(&reports, reports_path, files, o)?;
    let ground = ground_frame(files, &names, first_track, o, &mut notes)?;
    let set = local_tracks(files, &names, &ground, epoch, o, &mut notes)?;
    let (mut dataset, joined, join) = join_reports(reports, reports_path, &set, epoch, o)?;
    notes.extend(joined);
    attribute_bad_rows(&mut dataset, &bad_rows);
    let frame = ground.frame;
    let loaded = Loaded {
        dataset,
        frame,
        epoch,
        epoch_source,
        origin_source: frame.map(|_| {
            if o.origin.is_some() {
                "given".to_string()
            } else {
                "the centroid of the WGS84 track samples".to_string()
            }
        }),
        geodetic: ground.geodetic,
        origin_given: o.origin.is_some(),
        notes,
        bad_rows,
    };
    Ok((loaded, join, ground))
}

/// The options and parts every load needs: a finite time offset and a track file (the
/// first names the frame's errors).
fn check_parts<'f>(
    reports_path: &Path,
    files: &'f [TrackFile],
    o: &LoadOptions,
) -> Result<&'f Path, InputError> {
    if !o.time_offset.is_finite() {
        return Err(InputError::new(
            reports_path,
            format!("the time offset {} is not a finite number", o.time_offset),
        ));
    }
    match files.first() {
        Some(f) => Ok(f.path.as_path()),
        None => Err(InputError::new(reports_path, "no track file given")),
    }
}

/// Each WGS84 sample of the track files: its file, line, latitude, longitude, altitude.
fn geo_samples(
    files: &[TrackFile],
) -> impl Iterator<Item = (&TrackFile, usize, f64, f64, Option<f64>)> + '_ {
    files.iter().flat_map(|f| {
        f.tracks.iter().flat_map(move |t| {
            t.samples.iter().filter_map(move |s| match s.pos {
                SamplePos::Geodetic { lat, lon, alt } => Some((f, s.line, lat, lon, alt)),
                SamplePos::Local { .. } => None,
            })
        })
    })
}

/// The ground frame the tracks are put in.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ground {
    /// The frame, when the tracks are WGS84 or an origin was given.
    frame: Option<LocalFrame>,
    /// Whether any track was WGS84.
    geodetic: bool,
    /// The sensors' ground altitude (m, in the tracks' datum): z = 0 of the frame.
    alt: f64,
}

/// The frame: its origin (given, or the centroid of the WGS84 samples) at the sensors'
/// ground altitude (given, or the tracks' lowest), with the notes of what was assumed.
fn ground_frame(
    files: &[TrackFile],
    names: &HashMap<PathBuf, Vec<String>>,
    first_track: &Path,
    o: &LoadOptions,
    notes: &mut Vec<String>,
) -> Result<Ground, InputError> {
    let geo_files: Vec<&TrackFile> = files
        .iter()
        .filter(|f| f.tracks.iter().any(|t| t.is_geodetic()))
        .collect();
    let geodetic = !geo_files.is_empty();
    if let (Some(g), None) = (geo_files.first(), o.origin) {
        check_one_kind(files, g)?;
    }
    let alt = match o.ground_alt {
        Some(g) => g,
        None => lowest_altitude(files, notes),
    };
    note_no_altitudes(&geo_files, names, notes);
    let origin = match o.origin {
        Some(p) => Some(p),
        None if geodetic => {
            crate::geo::centroid(geo_samples(files).map(|(_, _, lat, lon, _)| (lat, lon)))
        }
        None => None,
    };
    let frame = origin
        .map(|(lat, lon)| LocalFrame::new(lat, lon, alt))
        .transpose()
        .map_err(|e| InputError::new(first_track, format!("the origin: {e}")))?;
    if let (Some(fr), Some((lat, lon))) = (&frame, o.origin) {
        check_origin_near_fixes(
            fr,
            (lat, lon),
            geo_samples(files).map(|(f, line, la, lo, _)| (f, line, la, lo)),
        )?;
    }
    Ok(Ground {
        frame,
        geodetic,
        alt,
    })
}

/// Without an origin, x, y tracks cannot sit beside the WGS84 track of file `geo`.
fn check_one_kind(files: &[TrackFile], geo: &TrackFile) -> Result<(), InputError> {
    let Some(local) = files
        .iter()
        .find(|f| f.tracks.iter().any(|t| !t.is_geodetic()))
    else {
        return Ok(());
    };
    Err(InputError::new(
        &local.path,
        format!(
            "this track gives x, y in metres but {} gives latitude and longitude: give the \
             origin, the WGS84 point where x = y = 0, to put them in one frame",
            geo.path.display()
        ),
    )
    .with_hint(crate::error::InputHint::Origin)
    .with_line(local.tracks.first().map_or(1, |t| t.first_line)))
}

/// The tracks' lowest altitude, said in the notes (0 where no track has one).
fn lowest_altitude(files: &[TrackFile], notes: &mut Vec<String>) -> f64 {
    // The first of the lowest, files and fixes in order (a track that grows keeps to it).
    let lowest = geo_samples(files)
        .filter_map(|(f, line, _, _, alt)| alt.map(|a| (a, f, line)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((a, f, line)) = lowest else {
        return 0.0;
    };
    notes.push(lowest_note(a, &f.path, line));
    a
}

/// The note of the ground altitude taken as the tracks' lowest, `a` at `path`:`line`.
pub(crate) fn lowest_note(a: f64, path: &Path, line: usize) -> String {
    format!(
        "no ground altitude given: the sensors' ground altitude is taken as the tracks' \
         lowest altitude, {} ({}:{line}); give it, in the tracks' altitude datum, for heights \
         above the real ground",
        senloc_core::fmt::metres(a),
        path.display()
    )
}

/// A note for each WGS84 target with no altitude at all: it moves at the sensors' height.
fn note_no_altitudes(
    geo_files: &[&TrackFile],
    names: &HashMap<PathBuf, Vec<String>>,
    notes: &mut Vec<String>,
) {
    for f in geo_files {
        for (t, name) in f
            .tracks
            .iter()
            .zip(names.get(&f.path).into_iter().flatten())
        {
            if has_no_altitude(t) {
                notes.push(no_altitude_note(&f.path, name));
            }
        }
    }
}

/// Whether a track is WGS84 with no altitude at all: then it is said in the notes.
pub(crate) fn has_no_altitude(t: &crate::track::RawTrack) -> bool {
    t.is_geodetic()
        && t.samples
            .iter()
            .all(|s| matches!(s.pos, SamplePos::Geodetic { alt: None, .. }))
}

/// The note of a WGS84 target `name` of file `path` with no altitudes.
pub(crate) fn no_altitude_note(path: &Path, name: &str) -> String {
    format!(
        "{}: target '{name}' has no altitudes: it is taken at the sensors' height (z = 0), as \
         for a ground vehicle",
        path.display()
    )
}

/// The largest gap (s) a track's reports may fall in: given, or the default for a GPS
/// track; none for local x, y tracks without one given.
pub(crate) fn max_gap_of(o: &LoadOptions, geodetic: bool) -> Option<f64> {
    o.max_gap.or(geodetic.then_some(DEFAULT_MAX_GAP_S))
}

/// Every track of every file in the ground frame, on the time base, as a named target.
fn local_tracks(
    files: &[TrackFile],
    names: &HashMap<PathBuf, Vec<String>>,
    ground: &Ground,
    epoch: Option<UtcTime>,
    o: &LoadOptions,
    notes: &mut Vec<String>,
) -> Result<TrackSet, InputError> {
    let mut targets = Vec::new();
    for f in files {
        let file_names = names.get(&f.path).cloned().unwrap_or_default();
        for (t, name) in f.tracks.iter().zip(file_names) {
            let samples = framed_samples(f, t, &name, ground, epoch, notes)?;
            let mut track = SampledTrack::new(samples)
                .map_err(|e| InputError::new(&f.path, e.to_string()).with_line(t.first_line))?;
            if let Some(g) = max_gap_of(o, t.is_geodetic()) {
                track = track.with_max_gap(g);
                note_gaps(f, t, &name, &track, g, notes);
            }
            if let Some(uere) = o.track_sigma_from_hdop {
                let sigma = track_sigma(f, t, &name, uere, notes)?;
                track = track.with_position_sigma(sigma);
            }
            targets.push(NamedTrack {
                id: Some(name),
                track: Track::Sampled(track),
                first_line: t.first_line,
            });
        }
    }
    // The only track keeps the old rule: unnamed, it takes every report.
    if let ([only], [file]) = (targets.as_mut_slice(), files) {
        if file.tracks.first().is_some_and(|t| t.id.is_none()) {
            only.id = None;
        }
    }
    Ok(TrackSet { targets })
}

/// A known path: its name in its file (`None` for an unnamed one) and its samples.
pub type KnownPath = (Option<String>, SampledTrack);

/// The paths of a track file put in a located field's frame (`frame`, where the field is
/// on the earth) and on its time base (`epoch`, the UTC time of its second 0, where it
/// has one), by the rules the tracks of a data set are put there: what a bound along
/// known paths (`senloc track --bound`) reads them with. Each path keeps the name its
/// file gives it (`None` for an unnamed one); the notes say what was assumed.
pub fn read_paths_in_frame(
    path: &Path,
    frame: Option<&LocalFrame>,
    epoch: Option<UtcTime>,
) -> Result<(Vec<KnownPath>, Vec<String>), InputError> {
    let file = read_track_file_in_zone(path, None, None)?;
    let ground = Ground {
        frame: frame.copied(),
        geodetic: file.tracks.iter().any(|t| t.is_geodetic()),
        alt: frame.map_or(0.0, |f| f.origin_h),
    };
    let mut notes = file.notes.clone();
    let mut out = Vec::with_capacity(file.tracks.len());
    for (k, t) in file.tracks.iter().enumerate() {
        let first = t.samples.first().map_or(t.first_line, |s| s.line);
        if t.is_geodetic() && frame.is_none() {
            return Err(InputError::at(
                path,
                first,
                "lat",
                "this path gives latitude and longitude, but the field is in local metres \
                 with no origin: give the path in the field's x, y",
            ));
        }
        if epoch.is_none() && t.time_kind() == TimeKind::Utc {
            return Err(InputError::at(
                path,
                first,
                "time",
                "this path gives UTC times, but the field has no time_epoch to put them on \
                 its time base: give them in the field's seconds",
            ));
        }
        let name = t.id.clone().unwrap_or_else(|| format!("path {}", k + 1));
        let samples = framed_samples(&file, t, &name, &ground, epoch, &mut notes)?;
        let track = SampledTrack::new(samples)
            .map_err(|e| InputError::new(path, e.to_string()).with_line(t.first_line))?;
        out.push((t.id.clone(), track));
    }
    Ok((out, notes))
}

/// A track's samples in the ground frame and on the time base; a WGS84 fix too far for
/// one field is refused, one far enough to distort the flat frame noted.
fn framed_samples(
    f: &TrackFile,
    t: &crate::track::RawTrack,
    name: &str,
    ground: &Ground,
    epoch: Option<UtcTime>,
    notes: &mut Vec<String>,
) -> Result<Vec<TrackSample>, InputError> {
    let mut samples = Vec::with_capacity(t.samples.len());
    let mut farthest: (f64, usize) = (0.0, 0);
    for s in &t.samples {
        let (sample, d) = frame_sample(&f.path, s, ground, epoch)?;
        if t.is_geodetic() && d > farthest.0 {
            farthest = (d, s.line);
        }
        samples.push(sample);
    }
    notes.extend(far_note(&f.path, name, farthest)?);
    Ok(samples)
}

/// A sample in the ground frame and on the time base, with its distance (m) from the
/// origin on the ground.
pub(crate) fn frame_sample(
    path: &Path,
    s: &RawSample,
    ground: &Ground,
    epoch: Option<UtcTime>,
) -> Result<(TrackSample, f64), InputError> {
    let (x, y, z) = match (s.pos, &ground.frame) {
        (SamplePos::Local { x, y, z }, _) => (x, y, z),
        (SamplePos::Geodetic { lat, lon, alt }, Some(fr)) => {
            let [x, y] = fr.ground_xy(lat, lon);
            (x, y, alt.map_or(0.0, |a| a - ground.alt))
        }
        // WGS84 samples whose centroid is no point (antipodal fixes) give no origin.
        (SamplePos::Geodetic { .. }, None) => {
            return Err(InputError::new(path, "no origin for the WGS84 track").with_line(s.line));
        }
    };
    let sample = TrackSample {
        t: seconds_on(&s.time, epoch),
        x,
        y,
        z,
    };
    Ok((sample, x.hypot(y)))
}

/// What the farthest fix of WGS84 target `name` of file `path`, `d` m from the origin at
/// line `line`, says: an error beyond one field, a note where the flat frame distorts.
pub(crate) fn far_note(
    path: &Path,
    name: &str,
    (d, line): (f64, usize),
) -> Result<Option<String>, InputError> {
    if d > IMPLAUSIBLE_M {
        return Err(InputError::new(
            path,
            format!(
                "target '{name}' has a fix {:.0} km from the origin, more than the {:.0} km one \
                 field can span: a fix from elsewhere (a GPS glitch)? remove it",
                d / 1000.0,
                IMPLAUSIBLE_M / 1000.0
            ),
        )
        .with_line(line));
    }
    Ok((d > FAR_M).then(|| {
        format!(
            "{}:{line}: target '{name}' reaches {:.0} km from the origin; the flat ground frame \
             is meant for fields within about 20 km (give an origin near the sensors)",
            path.display(),
            d / 1000.0
        )
    }))
}

/// A note for each gap of `track` longer than `max_gap` (s), with the lines of its fixes.
fn note_gaps(
    f: &TrackFile,
    t: &crate::track::RawTrack,
    name: &str,
    track: &SampledTrack,
    max_gap: f64,
    notes: &mut Vec<String>,
) {
    let lines: Vec<usize> = t.samples.iter().map(|s| s.line).collect();
    let mut k = 0;
    for (from, to) in track.long_gaps() {
        // The gaps come in time order: find each one's fixes walking on.
        while k + 1 < track.samples().len() && track.samples()[k].t < from {
            k += 1;
        }
        let at = (
            lines.get(k).copied().unwrap_or(0),
            lines.get(k + 1).copied().unwrap_or(0),
        );
        notes.push(gap_note(&f.path, name, at, (from, to), max_gap));
    }
}

/// The note of a gap of target `name` of file `path` from time `from` to `to` between the
/// fixes at lines `at`, longer than `max_gap` (s).
pub(crate) fn gap_note(
    path: &Path,
    name: &str,
    at: (usize, usize),
    (from, to): (f64, f64),
    max_gap: f64,
) -> String {
    format!(
        "{}:{}: target '{name}' has a gap of {} between fixes (to line {}), longer than the {} \
         allowed: the reports emitted in it are skipped",
        path.display(),
        at.0,
        senloc_core::fmt::duration(to - from),
        at.1,
        senloc_core::fmt::duration(max_gap)
    )
}

/// A track's GPS error per axis (m) from its HDOP and the `uere`, said in the notes; an
/// error for a track with no HDOP.
fn track_sigma(
    f: &TrackFile,
    t: &crate::track::RawTrack,
    name: &str,
    uere: f64,
    notes: &mut Vec<String>,
) -> Result<f64, InputError> {
    let sigma = HdopSum::of(&t.samples).sigma(uere).ok_or_else(|| {
        InputError::new(
            &f.path,
            format!(
                "target '{name}' has no HDOP in its fixes (GPX <hdop>, the NMEA GGA field, a \
                 CSV hdop column) to take its GPS error from: give the error in metres instead"
            ),
        )
        .with_line(t.first_line)
    })?;
    notes.push(sigma_note(&f.path, name, sigma, uere));
    Ok(sigma)
}

/// The note of target `name` of file `path` whose GPS error `sigma` (m per axis) comes
/// from its HDOP and the `uere` (m).
pub(crate) fn sigma_note(path: &Path, name: &str, sigma: f64, uere: f64) -> String {
    format!(
        "{}: target '{name}': GPS error {} m per axis, from its rms HDOP and a UERE of {} m",
        path.display(),
        senloc_core::fmt::rounded(sigma, 2),
        senloc_core::fmt::number(uere)
    )
}

/// The reports on the time base (their offset added), joined to the targets.
fn join_reports(
    reports: CompactReports,
    reports_path: &Path,
    set: &TrackSet,
    epoch: Option<UtcTime>,
    o: &LoadOptions,
) -> Result<(Dataset, Vec<String>, Join), InputError> {
    assemble_compact(
        reports,
        reports_path,
        set,
        epoch,
        Some((epoch, o.time_offset)),
    )
}

/// A time on the data set's time base: seconds after `epoch` (a UTC time without an epoch
/// cannot occur once the time base is checked).
pub(crate) fn seconds_on(t: &TimeValue, epoch: Option<UtcTime>) -> f64 {
    match (t, epoch) {
        (TimeValue::Seconds(s), _) => *s,
        (TimeValue::Utc(u), Some(e)) => seconds_between(e, *u),
        (TimeValue::Utc(_), None) => 0.0,
    }
}

impl Loaded {
    /// The frame a truth file must be in to be compared with this data set.
    pub fn truth_frame(&self) -> crate::truth::TruthFrame<'_> {
        match &self.frame {
            Some(frame) => crate::truth::TruthFrame::Earth {
                frame,
                origin_given: self.origin_given,
            },
            None => crate::truth::TruthFrame::Local,
        }
    }
}

/// Counts each skipped bad row against its sensor (a sensor all of whose rows are bad
/// still appears, with no reports), in file order.
fn attribute_bad_rows(ds: &mut Dataset, bad: &[BadRow]) {
    // Without bad rows there is nothing to attribute: no index of every sensor's name.
    if !bad.is_empty() {
        let mut index: HashMap<String, usize> = ds
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id.clone(), i))
            .collect();
        for b in bad {
            let Some(owner) = &b.owner else { continue };
            let i = *index.entry(owner.clone()).or_insert_with(|| {
                ds.sensors.push(SensorReports {
                    id: owner.clone(),
                    passes: Vec::new(),
                    skipped: Vec::new(),
                });
                ds.sensors.len() - 1
            });
            ds.sensors[i].skipped.push(LoadSkip {
                line: b.line,
                reason: LoadSkipReason::BadRow {
                    field: b.error.field.clone(),
                    message: b.error.message.clone(),
                },
            });
        }
    }
    for s in &mut ds.sensors {
        s.skipped.sort_by_key(|k| k.line);
    }
}

/// An origin given more than [`IMPLAUSIBLE_M`] from every GPS fix is no origin of this
/// field: the error says how far, and whether latitude and longitude swapped would fit.
fn check_origin_near_fixes<'f>(
    frame: &LocalFrame,
    (lat, lon): (f64, f64),
    fixes: impl Iterator<Item = (&'f TrackFile, usize, f64, f64)>,
) -> Result<(), InputError> {
    let mut nearest: Option<(f64, &Path, usize, f64, f64)> = None;
    for (f, line, la, lo) in fixes {
        let [x, y] = frame.ground_xy(la, lo);
        let d = x.hypot(y);
        if nearest.is_none_or(|n| d < n.0) {
            nearest = Some((d, f.path.as_path(), line, la, lo));
        }
    }
    let Some((d, path, line, la, lo)) = nearest else {
        return Ok(());
    };
    if d <= IMPLAUSIBLE_M {
        return Ok(());
    }
    let swapped = LocalFrame::new(lon, lat, 0.0).ok().map(|sw| {
        let [x, y] = sw.ground_xy(la, lo);
        x.hypot(y)
    });
    let hint = match swapped {
        Some(s) if s <= IMPLAUSIBLE_M => format!(
            "latitude and longitude look swapped: {}, {} is {:.1} km from it (LAT,LON is \
             wanted)",
            senloc_core::fmt::rounded(lon, 5),
            senloc_core::fmt::rounded(lat, 5),
            s / 1000.0
        ),
        _ => "were latitude and longitude swapped (LAT,LON is wanted, e.g. 45.07,7.68)?".into(),
    };
    Err(InputError::new(
        path,
        format!(
            "the origin {}, {} is {:.0} km from the nearest fix of the tracks (this one), more \
             than the {:.0} km one field can span: {hint}",
            senloc_core::fmt::rounded(lat, 5),
            senloc_core::fmt::rounded(lon, 5),
            d / 1000.0,
            IMPLAUSIBLE_M / 1000.0
        ),
    )
    .with_line(line))
}

/// The target name of each track of each file, in order.
fn name_tracks(files: &[TrackFile]) -> Result<HashMap<PathBuf, Vec<String>>, InputError> {
    let total: usize = files.iter().map(|f| f.tracks.len()).sum();
    let mut seen: HashMap<String, (PathBuf, usize)> = HashMap::new();
    let mut out = HashMap::new();
    for f in files {
        let mut v = Vec::new();
        for (i, t) in f.tracks.iter().enumerate() {
            let name = match &t.id {
                Some(id) => id.clone(),
                None if total == 1 => "1".to_string(),
                None if f.tracks.len() == 1 => stem(&f.path),
                None => format!("{}#{}", stem(&f.path), i + 1),
            };
            if let Some((p, line)) = seen.get(&name) {
                return Err(InputError::new(
                    &f.path,
                    format!(
                        "target '{name}' is also the name of the track at {}:{line}; the \
                         targets of a data set need different names",
                        p.display()
                    ),
                )
                .with_line(t.first_line));
            }
            seen.insert(name.clone(), (f.path.clone(), t.first_line));
            v.push(name);
        }
        if out.insert(f.path.clone(), v).is_some() {
            return Err(InputError::new(&f.path, "this track file is given twice"));
        }
    }
    Ok(out)
}

/// The epoch and how it was chosen; an error where seconds meet UTC times without one.
fn time_base(
    reports: &CompactReports,
    reports_path: &Path,
    files: &[TrackFile],
    o: &LoadOptions,
) -> Result<(Option<UtcTime>, Option<String>), InputError> {
    let report_kind = reports.first.map_or(TimeKind::Seconds, |(k, _)| k);
    let utc_track = files
        .iter()
        .find(|f| f.tracks.iter().any(|t| t.time_kind() == TimeKind::Utc));
    let seconds_track = files
        .iter()
        .find(|f| f.tracks.iter().any(|t| t.time_kind() == TimeKind::Seconds));
    let any_utc = report_kind == TimeKind::Utc || utc_track.is_some();
    if let Some(e) = o.time_epoch {
        return Ok((
            Some(e),
            Some("given: the UTC time of second 0 of the inputs in seconds".into()),
        ));
    }
    if !any_utc {
        return Ok((None, None));
    }
    let fix = format!(
        "give RFC 3339 times (such as {RFC3339_EXAMPLE}), or say which UTC time second 0 is \
         (the time epoch)"
    );
    // Reports in seconds here mean a UTC track (else no time was UTC): the track is named.
    if let (TimeKind::Seconds, Some(utc)) = (report_kind, utc_track) {
        let track = utc.path.display();
        return Err(InputError::at(
            reports_path,
            reports.first.map_or(1, |(_, line)| line),
            "time",
            format!(
                "the report times are seconds but the track {track} gives UTC times: seconds \
                 cannot be matched to UTC times; {fix}"
            ),
        )
        .with_hint(crate::error::InputHint::TimeEpoch));
    }
    if let Some(f) = seconds_track {
        return Err(InputError::at(
            &f.path,
            f.tracks.first().map_or(1, |t| t.first_line),
            "time",
            format!(
                "the track times are seconds but the reports ({}) give UTC times: seconds \
                 cannot be matched to UTC times; {fix}",
                reports_path.display()
            ),
        )
        .with_hint(crate::error::InputHint::TimeEpoch));
    }
    // Only a file of UTC times gives any (every report is of its first's kind).
    let utc_reports = reports.first.is_some_and(|(k, _)| k == TimeKind::Utc);
    let earliest = reports
        .rows()
        .take_while(|_| utc_reports)
        .filter_map(|(b, r)| match b.time(r) {
            TimeValue::Utc(u) => add_seconds(u, o.time_offset),
            TimeValue::Seconds(_) => None,
        })
        .chain(files.iter().flat_map(|f| {
            f.tracks.iter().flat_map(|t| {
                t.samples.iter().filter_map(|s| match s.time {
                    TimeValue::Utc(u) => Some(u),
                    TimeValue::Seconds(_) => None,
                })
            })
        }))
        .min();
    Ok((
        earliest.map(floor_second),
        Some("the earliest time of the inputs, down to the whole second".into()),
    ))
}
