//! Track files: the known positions of one or more targets over time. A CSV of local x, y
//! (metres, as senloc always read) or of WGS84 lat, lon ([`csv`]); GPX ([`gpx`]) and NMEA
//! ([`nmea`]) logs. [`read_track_file`] picks the reader from the content.
//!
//! Every reader gives [`RawTrack`]s whose samples are in strictly increasing time order and
//! within physical sense, each refused value named by its file, line and field:
//! - times in seconds within ±[`MAX_SECONDS`] (10^10 s, 317 years: Unix times fit, and an
//!   f64 there still holds microseconds); `1e308` is a typo, not a time;
//! - no interval between two samples more than [`MAX_INTERVAL_RATIO`] (10^6) times the
//!   track's median interval (a logger that pauses overnight at one fix a second is at
//!   4 10^4; a time with a digit too many is far beyond);
//! - local x, y within ±[`MAX_LOCAL_XY_M`] (10^7 m, a quarter of the earth) and z within
//!   ±[`MAX_LOCAL_Z_M`] (10^5 m) of the sensors;
//! - altitudes (GPX `ele`, NMEA GGA altitude, CSV `alt`) within [`MIN_ALTITUDE_M`] to
//!   [`MAX_ALTITUDE_M`] (-1000 to 100 000 m: the Dead Sea shore to the edge of space).

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use senloc_core::Track;

use crate::error::{InputError, show_number, show_value};
use crate::text::read_text;
use crate::time::{TimeKind, TimeValue, format_utc, seconds_between};

pub mod csv;
pub mod gpx;
pub mod nmea;

#[cfg(test)]
pub(crate) use self::csv::parse_track;
pub use self::csv::{GEO_TRACK_COLUMNS, TRACK_COLUMNS, parse_track_csv};

/// The largest magnitude (s) of a time given in seconds.
pub const MAX_SECONDS: f64 = 1e10;

/// The most median intervals that two neighbouring samples of a track may be apart.
pub const MAX_INTERVAL_RATIO: f64 = 1e6;

/// The largest magnitude (m) of a local x or y.
pub const MAX_LOCAL_XY_M: f64 = 1e7;

/// The largest magnitude (m) of a local z, the height above the sensors.
pub const MAX_LOCAL_Z_M: f64 = 1e5;

/// The lowest altitude (m) a track may give.
pub const MIN_ALTITUDE_M: f64 = -1000.0;

/// The highest altitude (m) a track may give.
pub const MAX_ALTITUDE_M: f64 = 100_000.0;

/// The bound an HDOP stays below. A dilution of precision is a ratio at least near 1: 1-2
/// is a good fix, above 20 a poor one, and receivers write at most 99.99 (the NMEA field's
/// two integer digits); 0, a negative, a NaN or 100 and above is no HDOP but a damaged
/// field, refused with its line like any other.
pub const MAX_HDOP: f64 = 100.0;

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

/// The readers of track files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackFormat {
    /// GPX 1.0 or 1.1: `trk/trkseg/trkpt` with `time` and optional `ele`.
    Gpx,
    /// NMEA 0183 logs: RMC and GGA sentences from any talker.
    Nmea,
    /// CSV: `time`, `x`, `y` (local metres) or `time`, `lat`, `lon` (WGS84).
    Csv,
}

impl TrackFormat {
    pub fn name(self) -> &'static str {
        match self {
            TrackFormat::Gpx => "GPX",
            TrackFormat::Nmea => "NMEA",
            TrackFormat::Csv => "CSV",
        }
    }
}

/// Where a track sample is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SamplePos {
    /// Local metres: x east, y north, z above the sensors (0 when the file gives none).
    Local { x: f64, y: f64, z: f64 },
    /// WGS84 latitude and longitude (degrees) and the altitude (m, in the file's own
    /// datum: GPX ele, NMEA GGA altitude above mean sea level), when the file gives one.
    Geodetic {
        lat: f64,
        lon: f64,
        alt: Option<f64>,
    },
}

/// One sample as its file gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawSample {
    pub line: usize,
    pub time: TimeValue,
    pub pos: SamplePos,
    /// The fix's horizontal dilution of precision, where the file gives it (GPX `hdop`,
    /// NMEA GGA field 8).
    pub hdop: Option<f64>,
}

/// One target's samples as its file gave them, in strictly increasing time order, at least
/// two.
#[derive(Debug, Clone, PartialEq)]
pub struct RawTrack {
    /// The name the file gives it (a CSV `target`, a GPX `trk/name`), if any.
    pub id: Option<String>,
    pub first_line: usize,
    pub samples: Vec<RawSample>,
}

impl RawTrack {
    pub fn is_geodetic(&self) -> bool {
        self.samples
            .first()
            .is_some_and(|s| matches!(s.pos, SamplePos::Geodetic { .. }))
    }
    pub fn time_kind(&self) -> TimeKind {
        self.samples
            .first()
            .map_or(TimeKind::Seconds, |s| s.time.kind())
    }
}

/// A track file read by whichever reader fits it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackFile {
    pub path: PathBuf,
    pub format: TrackFormat,
    /// Every target of the file, in its order.
    pub tracks: Vec<RawTrack>,
    /// What the reader skipped or assumed, counted ("skipped 3 NMEA sentences with bad
    /// checksums"), for the warnings.
    pub notes: Vec<String>,
}

/// The reader that fits a text: GPX for XML with a `<gpx` element, NMEA for lines starting
/// with `$`, CSV otherwise.
pub fn detect_format(text: &str) -> TrackFormat {
    let t = text.strip_prefix('\u{feff}').unwrap_or(text).trim_start();
    if t.starts_with('<') && t.contains("<gpx") {
        TrackFormat::Gpx
    } else if t.starts_with('$') {
        TrackFormat::Nmea
    } else {
        TrackFormat::Csv
    }
}

/// Reads a track file of any format; `format` overrides the choice by content.
pub fn read_track_file(path: &Path, format: Option<TrackFormat>) -> Result<TrackFile, InputError> {
    read_track_file_in_zone(path, format, None)
}

/// [`read_track_file`], with the zone of CSV times that give no UTC offset.
pub fn read_track_file_in_zone(
    path: &Path,
    format: Option<TrackFormat>,
    zone: Option<crate::time::Zone>,
) -> Result<TrackFile, InputError> {
    parse_track_file_in_zone(&read_text(path)?, path, format, zone)
}

/// Parses the text of a track file of any format; `path` is used in messages.
pub fn parse_track_file(
    text: &str,
    path: &Path,
    format: Option<TrackFormat>,
) -> Result<TrackFile, InputError> {
    parse_track_file_in_zone(text, path, format, None)
}

/// [`parse_track_file`], with the zone of CSV times that give no UTC offset.
pub fn parse_track_file_in_zone(
    text: &str,
    path: &Path,
    format: Option<TrackFormat>,
    zone: Option<crate::time::Zone>,
) -> Result<TrackFile, InputError> {
    let format = format.unwrap_or_else(|| detect_format(text));
    let (tracks, notes) = match format {
        TrackFormat::Gpx => gpx::parse_gpx(text, path)?,
        TrackFormat::Nmea => nmea::parse_nmea(text, path)?,
        TrackFormat::Csv => (csv::parse_track_csv_in_zone(text, path, zone)?, Vec::new()),
    };
    // A log's track name is its target's: held to the one name rule (a CSV's cells are,
    // row by row), as the station holds an uploaded log's.
    for t in &tracks {
        if let Some(m) =
            t.id.as_deref()
                .and_then(|id| crate::reports::name_problem("target", id))
        {
            return Err(InputError::at(path, t.first_line, "target", m));
        }
    }
    Ok(TrackFile {
        path: path.to_path_buf(),
        format,
        tracks,
        notes,
    })
}

/// A time as messages show it: seconds in a readable form, UTC in RFC 3339.
pub(crate) fn show_time(t: &TimeValue) -> String {
    match t {
        TimeValue::Seconds(s) => show_number(*s),
        TimeValue::Utc(u) => format_utc(*u),
    }
}

/// Orders two times of one kind; `None` across kinds.
pub(crate) fn time_cmp(a: &TimeValue, b: &TimeValue) -> Option<Ordering> {
    match (a, b) {
        (TimeValue::Seconds(a), TimeValue::Seconds(b)) => a.partial_cmp(b),
        (TimeValue::Utc(a), TimeValue::Utc(b)) => Some(a.cmp(b)),
        _ => None,
    }
}

/// The error for a time that does not come after the previous sample of its track.
pub(crate) fn order_message(
    time: &TimeValue,
    prev: &TimeValue,
    prev_line: usize,
    of: &str,
) -> String {
    let what = if time_cmp(time, prev) == Some(Ordering::Equal) {
        format!(
            "time {} repeats the time of line {prev_line}",
            show_time(time)
        )
    } else {
        format!(
            "time {} comes before {} on line {prev_line}",
            show_time(time),
            show_time(prev)
        )
    };
    format!("{what}: the samples{of} must be in strictly increasing time order")
}

/// Why a time in seconds is beyond sense, if it is: the one rule of every time in seconds
/// (track samples, reports, the station's JSON).
pub fn seconds_problem(t: f64) -> Option<String> {
    (!(-MAX_SECONDS..=MAX_SECONDS).contains(&t)).then(|| {
        format!(
            "time {} s is more than 10^10 s (317 years) from second 0: a typo? (times in \
             seconds count from the data set's own second 0)",
            show_number(t)
        )
    })
}

/// What about a local track sample (`t` s, `x`, `y`, `z` m) the track CSV reader would
/// refuse, if anything: the field and the reader's own message. Writers check with it
/// before they write what they could not read back.
pub fn local_sample_problem(t: f64, x: f64, y: f64, z: f64) -> Option<(&'static str, String)> {
    sample_problem(Some(t), &SamplePos::Local { x, y, z }, None)
}

/// Why a local coordinate (`name` x, y or z) is beyond sense, if it is.
pub fn local_problem(name: &str, v: f64) -> Option<String> {
    let (limit, what) = if name == "z" {
        (MAX_LOCAL_Z_M, "10^5 m (100 km) above or below the sensors")
    } else {
        (MAX_LOCAL_XY_M, "10^7 m (10 000 km) from the origin")
    };
    (!(-limit..=limit).contains(&v)).then(|| {
        format!(
            "{name} = {} m is more than {what}, beyond any sensor field: a typo, or not \
             metres?",
            show_number(v)
        )
    })
}

/// Why a latitude (degrees) is outside its range, if it is.
pub fn latitude_problem(lat: f64) -> Option<String> {
    (!(-90.0..=90.0).contains(&lat))
        .then(|| format!("latitude {} is outside [-90, 90] degrees", show_number(lat)))
}

/// Why a longitude (degrees) is outside its range, if it is.
pub fn longitude_problem(lon: f64) -> Option<String> {
    (!(-180.0..=180.0).contains(&lon)).then(|| {
        format!(
            "longitude {} is outside [-180, 180] degrees",
            show_number(lon)
        )
    })
}

/// Why an altitude is beyond sense, if it is.
pub fn altitude_problem(a: f64) -> Option<String> {
    (!(MIN_ALTITUDE_M..=MAX_ALTITUDE_M).contains(&a)).then(|| {
        format!(
            "altitude {} m is outside {} to {} m: a typo, or not metres (feet?)",
            show_number(a),
            show_number(MIN_ALTITUDE_M),
            show_number(MAX_ALTITUDE_M)
        )
    })
}

/// An HDOP field's value: `None` when empty (the fix gives none), else a finite number
/// above 0 and below [`MAX_HDOP`], or the message that says why not. The one rule of every
/// track reader (GPX `hdop`, NMEA GGA field 8, a CSV `hdop` column).
pub(crate) fn parse_hdop(text: &str) -> Result<Option<f64>, String> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(h) => match hdop_outside(h, &show_value(t)) {
            Some(m) => Err(m),
            None => Ok(Some(h)),
        },
        Err(_) => Err(format!("HDOP {} is not a number", show_value(t))),
    }
}

/// Why an HDOP is refused, if it is: a finite number above 0 and below [`MAX_HDOP`]. The
/// message shows the number as Rust writes it (the shortest text that reads back), as a
/// field of that text shows it.
pub fn hdop_problem(h: f64) -> Option<String> {
    hdop_outside(h, &show_value(&h.to_string()))
}

/// The HDOP rule, with the value as the message shows it (a field's own text, or a number).
fn hdop_outside(h: f64, shown: &str) -> Option<String> {
    (!(h.is_finite() && h > 0.0 && h < MAX_HDOP)).then(|| {
        format!(
            "HDOP {shown} is outside the open interval 0 to {}: a dilution of precision is a \
             finite ratio above 0, below {} (receivers write at most 99.99)",
            show_number(MAX_HDOP),
            show_number(MAX_HDOP)
        )
    })
}

/// The one value rule of a track point, for every front end (the track readers, the
/// station's JSON check and so `station import`): the field and reason of the first value
/// refused, in the order time (where in seconds), position (x, y, z or lat, lon, alt),
/// hdop; `None` when all are good.
pub fn sample_problem(
    seconds: Option<f64>,
    pos: &SamplePos,
    hdop: Option<f64>,
) -> Option<(&'static str, String)> {
    if let Some(m) = seconds.and_then(seconds_problem) {
        return Some(("time", m));
    }
    let at = match *pos {
        SamplePos::Local { x, y, z } => [("x", x), ("y", y), ("z", z)]
            .into_iter()
            .find_map(|(name, v)| local_problem(name, v).map(|m| (name, m))),
        SamplePos::Geodetic { lat, lon, alt } => latitude_problem(lat)
            .map(|m| ("lat", m))
            .or_else(|| longitude_problem(lon).map(|m| ("lon", m)))
            .or_else(|| alt.and_then(altitude_problem).map(|m| ("alt", m))),
    };
    at.or_else(|| hdop.and_then(hdop_problem).map(|m| ("hdop", m)))
}

/// Every bad HDOP of a file, found in one pass: the reader keeps going past one (the fix
/// stays, without an HDOP) and refuses the file at its end with the first, located at its
/// file, line and field, and the count and lines of all.
#[derive(Debug, Default)]
pub(crate) struct BadHdops {
    first: Option<InputError>,
    /// The lines of the first few, for the message.
    lines: Vec<String>,
    n: usize,
}

impl BadHdops {
    /// The HDOP field `text` of the fix at `line`: its value, or `None` with the error kept.
    pub(crate) fn read(
        &mut self,
        text: &str,
        line: usize,
        error: impl FnOnce(String) -> InputError,
    ) -> Option<f64> {
        match parse_hdop(text) {
            Ok(h) => h,
            Err(m) => {
                self.n += 1;
                if self.lines.len() < 5 {
                    self.lines.push(line.to_string());
                }
                if self.first.is_none() {
                    self.first = Some(error(m));
                }
                None
            }
        }
    }

    /// The file's verdict: nothing when every HDOP was good.
    pub(crate) fn finish(self) -> Result<(), InputError> {
        let Some(mut e) = self.first else {
            return Ok(());
        };
        if self.n > 1 {
            let lines = self.lines;
            let more = self.n - lines.len();
            e.message.push_str(&format!(
                " ({} bad HDOPs in this file, at lines {}{})",
                self.n,
                lines.join(", "),
                if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                }
            ));
        }
        Err(e)
    }
}

/// Seconds from `a` to `b`, times of one kind.
fn interval(a: &TimeValue, b: &TimeValue) -> f64 {
    match (a, b) {
        (TimeValue::Seconds(a), TimeValue::Seconds(b)) => b - a,
        (TimeValue::Utc(a), TimeValue::Utc(b)) => seconds_between(*a, *b),
        _ => 0.0,
    }
}

/// Refuses a track one of whose intervals is more than [`MAX_INTERVAL_RATIO`] times its
/// median interval (the lower median: with two intervals, the shorter). Linear: the median
/// is found by selection. A track of two samples has no scale to judge by.
pub(crate) fn check_intervals(
    track: &RawTrack,
    path: &Path,
    field: &str,
) -> Result<(), InputError> {
    let s = &track.samples;
    if s.len() < 3 {
        return Ok(());
    }
    let gaps: Vec<f64> = s
        .windows(2)
        .map(|w| interval(&w[0].time, &w[1].time))
        .collect();
    let mut sorted = gaps.clone();
    let k = (sorted.len() - 1) / 2;
    let (_, &mut median, _) = sorted.select_nth_unstable_by(k, f64::total_cmp);
    // Strictly increasing times give positive intervals; the guard keeps a division by 0
    // out all the same.
    if median.partial_cmp(&0.0) != Some(Ordering::Greater) {
        return Ok(());
    }
    let Some(i) = gaps.iter().position(|&g| g > MAX_INTERVAL_RATIO * median) else {
        return Ok(());
    };
    let (a, b) = (&s[i], &s[i + 1]);
    let gap = gaps[i];
    let ratio = show_number((gap / median).round());
    let why = format!(
        "{ratio} times the track's median interval of {} s: a typo? (a log that pauses this \
         long is better given as two tracks)",
        show_number(median)
    );
    // The first interval is long when the first time is wrong; any other, when the later.
    let (at, message) = if i == 0 {
        (
            a,
            format!(
                "time {} is {} s before the next sample (line {}), {why}",
                show_time(&a.time),
                show_number(gap),
                b.line
            ),
        )
    } else {
        (
            b,
            format!(
                "time {} is {} s after the sample before it (line {}), {why}",
                show_time(&b.time),
                show_number(gap),
                a.line
            ),
        )
    };
    Err(InputError::at(path, at.line, field, message))
}

/// A list of lines for a note: the first five, then how many more.
pub(crate) fn some_lines(lines: &[String]) -> String {
    const SHOWN: usize = 5;
    let mut out = lines
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if lines.len() > SHOWN {
        out.push_str(&format!(" and {} more", lines.len() - SHOWN));
    }
    out
}

/// `n` with the singular or plural noun.
pub(crate) fn plural(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("{n} {one}")
    } else {
        format!("{n} {many}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_track_csv_target_is_held_to_the_reports_name_rule() {
        let p = std::path::Path::new("t.csv");
        let at = "é".repeat(crate::reports::MAX_NAME_CHARS);
        let set =
            parse_track_csv(&format!("target,time,x,y\n{at},0,0,0\n{at},1,1,0\n"), p).unwrap();
        assert_eq!(set[0].id.as_deref(), Some(at.as_str()));
        for (cell, message) in [
            (format!("{at}x"), "the target is longer than 256 characters"),
            ("\" \"".to_string(), "the target is empty"),
        ] {
            let e = parse_track_csv(&format!("target,time,x,y\n{cell},0,0,0\n"), p).unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref(), e.message.as_str()),
                (Some(2), Some("target"), message)
            );
        }
        // UTC times beyond 64-bit nanoseconds are refused as the reports reader refuses them.
        let e = parse_track_csv("time,x,y\n2263-01-01T00:00:00Z,0,0\n", p).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("time"));
        assert!(e.message.contains("outside the years 1677 to 2262"), "{e}");
    }

    #[test]
    fn a_gpx_tracks_name_is_held_to_the_name_rule() {
        let gpx = |name: &str| {
            format!(
                "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\">\n<trk><name>{name}</name><trkseg>\n\
                 <trkpt lat=\"45\" lon=\"7\"><time>2026-01-01T00:00:00Z</time></trkpt>\n\
                 <trkpt lat=\"45.001\" lon=\"7\"><time>2026-01-01T00:00:10Z</time></trkpt>\n\
                 </trkseg></trk>\n</gpx>\n"
            )
        };
        let p = std::path::Path::new("t.gpx");
        let at = "é".repeat(crate::reports::MAX_NAME_CHARS);
        let f = parse_track_file(&gpx(&at), p, None).unwrap();
        assert_eq!(f.tracks[0].id.as_deref(), Some(at.as_str()));
        let e = parse_track_file(&gpx(&format!("{at}x")), p, None).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("target"), "{e}");
        assert_eq!(e.message, "the target is longer than 256 characters");
        assert!(e.line.is_some(), "{e}");
    }

    fn track(times: &[f64]) -> RawTrack {
        RawTrack {
            id: None,
            first_line: 2,
            samples: times
                .iter()
                .enumerate()
                .map(|(i, &t)| RawSample {
                    line: i + 2,
                    time: TimeValue::Seconds(t),
                    pos: SamplePos::Local {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                    },
                    hdop: None,
                })
                .collect(),
        }
    }

    /// A track of two fixes in `format`, the second giving the HDOP text `h`; the line of
    /// that HDOP.
    fn with_hdop(format: TrackFormat, h: &str) -> (String, usize) {
        match format {
            TrackFormat::Gpx => (
                format!(
                    "<gpx version=\"1.1\"><trk><trkseg>\n\
                     <trkpt lat=\"45\" lon=\"7\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
                     <trkpt lat=\"45.001\" lon=\"7\"><time>2024-05-14T09:30:01Z</time>\n\
                     <hdop>{h}</hdop></trkpt>\n</trkseg></trk></gpx>\n"
                ),
                4,
            ),
            TrackFormat::Nmea => {
                let s = [
                    "$GPRMC,093000,A,4500.000,N,00700.000,E,0,0,140524,,".to_string(),
                    "$GPGGA,093000,4500.000,N,00700.000,E,1,08,1.0,100,M,0,M,,".to_string(),
                    format!("$GPGGA,093001,4500.060,N,00700.000,E,1,08,{h},100,M,0,M,,"),
                ];
                (
                    s.iter()
                        .map(|l| nmea::with_checksum(l))
                        .collect::<Vec<_>>()
                        .join("\n"),
                    3,
                )
            }
            _ => (format!("time,x,y,hdop\n0,0,0,1.0\n1,10,0,{h}\n"), 3),
        }
    }

    proptest::proptest! {
        /// Whatever an HDOP field holds, the readers never panic: a finite ratio in (0, 100)
        /// is read as itself, anything else refused at its file, line and field.
        #[test]
        fn an_hdop_is_read_as_itself_or_named(
            h in "[0-9eE+\\-.naifNAIF]{1,8}|-?[0-9]{1,4}(\\.[0-9]{1,3})?|[a-z]{1,4}",
            which in 0usize..3,
        ) {
            let format = [TrackFormat::Gpx, TrackFormat::Nmea, TrackFormat::Csv][which];
            let (text, line) = with_hdop(format, &h);
            let path = Path::new("fixes.any");
            let got = parse_track_file(&text, path, Some(format));
            let want = parse_hdop(&h);
            match (got, want) {
                (Ok(f), Ok(v)) => {
                    let s = &f.tracks[0].samples;
                    proptest::prop_assert_eq!(s[s.len() - 1].hdop, v);
                    if let Some(v) = v {
                        proptest::prop_assert!(v > 0.0 && v < MAX_HDOP);
                        proptest::prop_assert_eq!(Some(v), h.trim().parse::<f64>().ok());
                    }
                }
                (Err(e), Err(m)) => {
                    proptest::prop_assert_eq!(e.file.as_path(), path);
                    proptest::prop_assert_eq!(e.line, Some(line), "{}", e);
                    proptest::prop_assert_eq!(e.field.as_deref(), Some("hdop"), "{}", e);
                    // NMEA's messages name their sentence first.
                    proptest::prop_assert!(e.message.ends_with(&m), "{} against {}", e.message, m);
                }
                (got, want) => proptest::prop_assert!(false, "{h:?} in {format:?}: {got:?} against {want:?}"),
            }
        }
    }

    #[test]
    fn hdops_that_are_no_dilution_are_refused_by_every_reader() {
        for h in ["0", "-1", "1e6", "NaN", "abc", "100", "inf"] {
            for format in [TrackFormat::Gpx, TrackFormat::Nmea, TrackFormat::Csv] {
                let (text, line) = with_hdop(format, h);
                let e = parse_track_file(&text, Path::new("f"), Some(format)).unwrap_err();
                assert_eq!(
                    (e.line, e.field.as_deref()),
                    (Some(line), Some("hdop")),
                    "{e}"
                );
                assert!(e.message.contains(&format!("HDOP '{h}'")), "{e}");
            }
        }
        for (h, v) in [("0.6", 0.6), ("99.99", 99.99), (" 2 ", 2.0)] {
            assert_eq!(parse_hdop(h), Ok(Some(v)));
        }
        assert_eq!(parse_hdop(""), Ok(None));
    }

    #[test]
    fn every_bad_hdop_of_a_file_is_counted_with_the_first() {
        let gpx = "<gpx version=\"1.1\"><trk><trkseg>\n\
                   <trkpt lat=\"45\" lon=\"7\"><time>2024-05-14T09:30:00Z</time><hdop>0</hdop></trkpt>\n\
                   <trkpt lat=\"45.001\" lon=\"7\"><time>2024-05-14T09:30:01Z</time><hdop>1</hdop></trkpt>\n\
                   <trkpt lat=\"45.002\" lon=\"7\"><time>2024-05-14T09:30:02Z</time><hdop>abc</hdop></trkpt>\n\
                   </trkseg></trk></gpx>\n";
        let nmea = [
            "$GPRMC,093000,A,4500.000,N,00700.000,E,0,0,140524,,",
            "$GPGGA,093000,4500.000,N,00700.000,E,1,08,0,100,M,0,M,,",
            "$GPGGA,093001,4500.060,N,00700.000,E,1,08,1.0,100,M,0,M,,",
            "$GPGGA,093002,4500.120,N,00700.000,E,1,08,abc,100,M,0,M,,",
        ]
        .map(nmea::with_checksum)
        .join("\n");
        let csv = "time,x,y,hdop\n0,0,0,0\n1,10,0,1\n2,20,0,abc\n";
        for (format, text, first) in [
            (TrackFormat::Gpx, gpx.to_string(), 2),
            (TrackFormat::Nmea, nmea, 2),
            (TrackFormat::Csv, csv.to_string(), 2),
        ] {
            let e = parse_track_file(&text, Path::new("f"), Some(format)).unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref()),
                (Some(first), Some("hdop")),
                "{e}"
            );
            assert!(e.message.contains("HDOP '0'"), "{e}");
            assert!(
                e.message
                    .ends_with("(2 bad HDOPs in this file, at lines 2, 4)"),
                "{format:?}: {e}"
            );
        }
    }

    #[test]
    fn an_interval_far_beyond_the_median_is_refused() {
        let p = Path::new("t.csv");
        // A day's pause in a log at one fix a second: 86400 intervals, well inside.
        assert!(check_intervals(&track(&[0.0, 1.0, 2.0, 86_402.0, 86_403.0]), p, "time").is_ok());
        // A last time with six digits too many.
        let e = check_intervals(&track(&[0.0, 1.0, 2.0, 3.0, 3e6 + 4.0]), p, "time").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(6), Some("time")), "{e}");
        assert!(
            e.message.starts_with(
                "time 3000004 is 3000001 s after the sample before it (line 5), 3000001 times \
                 the track's median interval of 1 s"
            ),
            "{e}"
        );
        // A wrong first time is blamed on the first sample.
        let e = check_intervals(&track(&[-5e9, 0.0, 1.0, 2.0]), p, "time").unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
        assert!(e.message.contains("before the next sample (line 3)"), "{e}");
        assert!(e.message.contains("5000000000 times"), "{e}");
        // Two samples give no scale.
        assert!(check_intervals(&track(&[0.0, 1e9]), p, "time").is_ok());
    }

    #[test]
    fn limits_explain_themselves() {
        assert!(seconds_problem(1e10).is_none());
        let m = seconds_problem(1e308).unwrap();
        assert!(m.starts_with("time 1e308 s is more than 10^10 s"), "{m}");
        assert!(local_problem("x", -1e7).is_none());
        let m = local_problem("y", 2.5e7).unwrap();
        assert!(m.starts_with("y = 25000000 m is more than 10^7 m"), "{m}");
        assert!(
            local_problem("z", 1.5e5)
                .unwrap()
                .contains("above or below the sensors")
        );
        assert!(altitude_problem(-1000.0).is_none() && altitude_problem(1e5).is_none());
        let m = altitude_problem(-1e4).unwrap();
        assert_eq!(
            m,
            "altitude -10000 m is outside -1000 to 100000 m: a typo, or not metres (feet?)"
        );
    }
}
