//! NMEA 0183 logs: one GPS receiver's fixes, from RMC and GGA sentences of any talker
//! (GP, GN, GL, GA, ...). RMC gives the date, which GGA lacks; GGA gives the altitude.
//!
//! Parsed here rather than with the nmea crate. That crate does tell a bad checksum apart
//! from a sentence that does not parse (its `ChecksumMismatch` error), so that is no
//! reason; these are: its parse errors name no field (a `nom` error on the rest of the
//! sentence), where senloc's messages say `file:line: field 'latitude': ...`, and it keeps
//! the GGA altitude as an f32 (seven digits), where senloc carries f64 from the file on.
//! Two sentence types need little code, tested below against published sentences.
//!
//! Every line must be a sentence (`$...*hh`) or blank. Skipped and counted, in the notes:
//! sentences with a bad or missing checksum (a log cut off mid-line ends in one), fixes
//! without a position (RMC status V, GGA quality 0), and sentences of other types. A fix
//! repeated at the same time and place as the fix before it is skipped, and the note names
//! its lines. When the log has GGA fixes the track is theirs (with altitudes) and RMC
//! serves for the dates; otherwise it is the RMC fixes', without altitudes. Receivers send
//! both sentences for every fix, and then the choice changes nothing but the altitudes: a
//! note speaks of it only when RMC fixes at times no GGA fix has are left out of the track.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use chrono::{NaiveDate, NaiveDateTime, NaiveTime, TimeDelta};

use super::{
    RawSample, RawTrack, SamplePos, altitude_problem, check_intervals, order_message, plural,
    show_time, some_lines,
};
use crate::error::{InputError, show_number, show_value};
use crate::time::TimeValue;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Rmc,
    Gga,
}

#[derive(Debug, Clone, Copy)]
struct Fix {
    line: usize,
    kind: Kind,
    tod: NaiveTime,
    date: Option<NaiveDate>,
    lat: f64,
    lon: f64,
    alt: Option<f64>,
    /// GGA's horizontal dilution of precision, where given.
    hdop: Option<f64>,
}

/// The years an NMEA date (ddmmyy) can mean: its two digits are read as 1980 to 2079, GPS
/// receivers being no older than 1980.
pub const NMEA_YEARS: std::ops::RangeInclusive<i32> = 1980..=2079;

/// The year of NMEA's two digits `yy` (0-99), within [`NMEA_YEARS`].
fn nmea_year(yy: i32) -> i32 {
    let start = *NMEA_YEARS.start();
    let y = 1900 + yy;
    if y >= start { y } else { y + 100 }
}

/// Why a fix at `t` cannot be written to an NMEA log that [`parse_nmea`] reads back at the
/// same time, if it cannot.
pub fn nmea_time_problem(t: crate::time::UtcTime) -> Option<String> {
    use chrono::Datelike;
    (!NMEA_YEARS.contains(&t.year())).then(|| {
        format!(
            "the time falls in the year {}, outside the years {} to {} an NMEA date (two \
             digits) can give",
            t.year(),
            NMEA_YEARS.start(),
            NMEA_YEARS.end()
        )
    })
}

struct Line<'a> {
    path: &'a Path,
    line: usize,
    kind: &'static str,
}

impl Line<'_> {
    fn err(&self, field: &str, message: impl Into<String>) -> InputError {
        InputError::at(
            self.path,
            self.line,
            field,
            format!("{} sentence: {}", self.kind, message.into()),
        )
    }

    /// hhmmss or hhmmss.sss
    fn time(&self, s: &str) -> Result<NaiveTime, InputError> {
        let bad = || {
            self.err(
                "time",
                format!("{} is not a time of day hhmmss.ss", show_value(s)),
            )
        };
        let (whole, frac) = s.split_once('.').unwrap_or((s, ""));
        if whole.len() != 6 || !whole.bytes().all(|c| c.is_ascii_digit()) {
            return Err(bad());
        }
        if !frac.bytes().all(|c| c.is_ascii_digit()) || frac.len() > 9 {
            return Err(bad());
        }
        let n = |r: std::ops::Range<usize>| whole[r].parse::<u32>().map_err(|_| bad());
        let nanos = if frac.is_empty() {
            0
        } else {
            format!("{frac:0<9}").parse::<u32>().map_err(|_| bad())?
        };
        NaiveTime::from_hms_nano_opt(n(0..2)?, n(2..4)?, n(4..6)?, nanos).ok_or_else(bad)
    }

    /// ddmmyy
    fn date(&self, s: &str) -> Result<NaiveDate, InputError> {
        let bad = || self.err("date", format!("{} is not a date ddmmyy", show_value(s)));
        if s.len() != 6 || !s.bytes().all(|c| c.is_ascii_digit()) {
            return Err(bad());
        }
        let n = |r: std::ops::Range<usize>| s[r].parse::<i32>().map_err(|_| bad());
        let yy = n(4..6)?;
        let year = nmea_year(yy);
        NaiveDate::from_ymd_opt(year, n(2..4)? as u32, n(0..2)? as u32).ok_or_else(bad)
    }

    /// `ddmm.mmmm` (latitude, `deg_digits` = 2) or `dddmm.mmmm` (longitude, 3) with its
    /// hemisphere letter, to signed degrees.
    fn angle(
        &self,
        field: &str,
        v: &str,
        hemi: &str,
        deg_digits: usize,
        pos: char,
        neg: char,
    ) -> Result<f64, InputError> {
        let form = if deg_digits == 2 {
            "ddmm.mmmm"
        } else {
            "dddmm.mmmm"
        };
        let bad = || self.err(field, format!("{} is not a {field} {form}", show_value(v)));
        let int_len = v.find('.').unwrap_or(v.len());
        if int_len < 3 || !v.bytes().all(|c| c.is_ascii_digit() || c == b'.') {
            return Err(bad());
        }
        let deg: f64 = v[..int_len - 2].parse().map_err(|_| bad())?;
        let min: f64 = v[int_len - 2..].parse().map_err(|_| bad())?;
        if min >= 60.0 {
            return Err(self.err(
                field,
                format!(
                    "{}: minutes {} are not below 60",
                    show_value(v),
                    show_number(min)
                ),
            ));
        }
        let value = deg + min / 60.0;
        let limit = if deg_digits == 2 { 90.0 } else { 180.0 };
        if value > limit {
            return Err(self.err(
                field,
                format!(
                    "{} is {} degrees, outside [-{limit}, {limit}]",
                    show_value(v),
                    show_number(value)
                ),
            ));
        }
        let h = hemi.trim();
        if h.len() == 1 && h.starts_with(pos) {
            Ok(value)
        } else if h.len() == 1 && h.starts_with(neg) {
            Ok(-value)
        } else {
            Err(self.err(
                field,
                format!("hemisphere {} is not {pos} or {neg}", show_value(h)),
            ))
        }
    }
}

/// What one sentence gave.
enum Parsed {
    Fix(Fix),
    NoFix,
}

fn field<'a>(f: &[&'a str], i: usize) -> &'a str {
    f.get(i).copied().unwrap_or("")
}

fn parse_rmc(l: &Line<'_>, f: &[&str]) -> Result<Parsed, InputError> {
    if f.len() < 10 {
        return Err(l.err(
            "fields",
            format!(
                "{} fields, but RMC has at least 10 (up to the date)",
                f.len()
            ),
        ));
    }
    let status = field(f, 2);
    // Mode indicator (NMEA 2.3+): N = data not valid.
    if status != "A" || field(f, 12) == "N" {
        return Ok(Parsed::NoFix);
    }
    Ok(Parsed::Fix(Fix {
        line: l.line,
        kind: Kind::Rmc,
        tod: l.time(field(f, 1))?,
        date: Some(l.date(field(f, 9))?),
        lat: l.angle("latitude", field(f, 3), field(f, 4), 2, 'N', 'S')?,
        lon: l.angle("longitude", field(f, 5), field(f, 6), 3, 'E', 'W')?,
        alt: None,
        hdop: None,
    }))
}

fn parse_gga(
    l: &Line<'_>,
    f: &[&str],
    bad_hdops: &mut super::BadHdops,
) -> Result<Parsed, InputError> {
    if f.len() < 10 {
        return Err(l.err(
            "fields",
            format!(
                "{} fields, but GGA has at least 10 (up to the altitude)",
                f.len()
            ),
        ));
    }
    let quality = field(f, 6);
    if quality.is_empty() || quality == "0" {
        return Ok(Parsed::NoFix);
    }
    if !quality.bytes().all(|c| c.is_ascii_digit()) {
        return Err(l.err(
            "quality",
            format!("{} is not a fix quality 0-8", show_value(quality)),
        ));
    }
    let alt_text = field(f, 9);
    let alt = if alt_text.is_empty() {
        None
    } else {
        match alt_text.parse::<f64>() {
            Ok(a) if a.is_finite() => match altitude_problem(a) {
                Some(m) => return Err(l.err("altitude", m)),
                None => Some(a),
            },
            _ => {
                return Err(l.err(
                    "altitude",
                    format!("{} is not a number", show_value(alt_text)),
                ));
            }
        }
    };
    Ok(Parsed::Fix(Fix {
        line: l.line,
        kind: Kind::Gga,
        tod: l.time(field(f, 1))?,
        date: None,
        lat: l.angle("latitude", field(f, 2), field(f, 3), 2, 'N', 'S')?,
        lon: l.angle("longitude", field(f, 4), field(f, 5), 3, 'E', 'W')?,
        alt,
        hdop: bad_hdops.read(field(f, 8), l.line, |m| l.err("hdop", m)),
    }))
}

/// A sentence type as the notes list it: an address is a few letters, but a damaged one may
/// be of any length.
fn short_kind(s: &str) -> String {
    const MAX: usize = 12;
    if s.chars().nth(MAX).is_some() {
        let kept: String = s.chars().take(MAX).collect();
        format!("{kept}…")
    } else {
        s.to_string()
    }
}

/// Whether `given` (after the `*`) is the two hex digits of the XOR of `body`'s bytes.
fn checksum_ok(body: &str, given: &str) -> bool {
    let Ok(want) = u8::from_str_radix(given.trim(), 16) else {
        return false;
    };
    given.trim().len() == 2 && body.bytes().fold(0u8, |a, c| a ^ c) == want
}

/// Parses an NMEA log into its one track (unnamed) and the notes on what was skipped:
/// the sentences read, the fixes dated from RMC, the GGA or RMC fixes chosen, then the
/// track.
pub fn parse_nmea(text: &str, path: &Path) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
    let (fixes, skipped) = read_sentences(text, path)?;
    let p = path.display();
    let mut notes = skipped.notes(&p);
    let dated = date_fixes(&fixes, path)?;
    let use_kind = choose_kind(&dated, &p, &mut notes);
    let samples = samples_of(dated, use_kind, path, &mut notes)?;
    if samples.len() < 2 {
        return Err(InputError::new(
            path,
            format!(
                "the log has {} with a position; a track needs at least 2",
                plural(samples.len(), "fix", "fixes")
            ),
        ));
    }
    let track = RawTrack {
        id: None,
        first_line: samples.first().map_or(1, |s| s.line),
        samples,
    };
    check_intervals(&track, path, "time")?;
    Ok((vec![track], notes))
}

/// The sentences a log skipped, counted for the notes.
#[derive(Default)]
struct Skipped {
    bad_checksum: usize,
    no_checksum: usize,
    no_fix: usize,
    /// Sentences of other types, by type.
    others: BTreeMap<String, usize>,
}

impl Skipped {
    /// A note for each kind skipped, in `p`'s name.
    fn notes(&self, p: &std::path::Display<'_>) -> Vec<String> {
        let mut notes = Vec::new();
        if self.bad_checksum > 0 {
            notes.push(format!(
                "{p}: skipped {} with bad checksums",
                plural(self.bad_checksum, "NMEA sentence", "NMEA sentences")
            ));
        }
        if self.no_checksum > 0 {
            notes.push(format!(
                "{p}: skipped {} without a checksum (a line cut short?)",
                plural(self.no_checksum, "NMEA sentence", "NMEA sentences")
            ));
        }
        if self.no_fix > 0 {
            notes.push(format!(
                "{p}: skipped {} without a fix (RMC status V, GGA quality 0)",
                plural(self.no_fix, "sentence", "sentences")
            ));
        }
        if !self.others.is_empty() {
            let n: usize = self.others.values().sum();
            const LISTED: usize = 10;
            let mut kinds = self
                .others
                .iter()
                .take(LISTED)
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ");
            if self.others.len() > LISTED {
                kinds.push_str(&format!(" and {} more types", self.others.len() - LISTED));
            }
            notes.push(format!(
                "{p}: ignored {} of other types ({kinds}): senloc reads RMC and GGA",
                plural(n, "sentence", "sentences")
            ));
        }
        notes
    }
}

/// What one line of a log holds, once its checksum is checked.
enum Sentence {
    Blank,
    Fix(Fix),
    NoFix,
    BadChecksum,
    NoChecksum,
    /// A sentence of another type, as the notes name it.
    Other(String),
}

/// The fixes of the log's sentences, in file order, and what was skipped.
fn read_sentences(text: &str, path: &Path) -> Result<(Vec<Fix>, Skipped), InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut fixes = Vec::new();
    let mut skipped = Skipped::default();
    let mut bad_hdops = super::BadHdops::default();
    for (i, raw) in text.lines().enumerate() {
        match sentence(raw.trim(), path, i + 1, &mut bad_hdops)? {
            Sentence::Blank => {}
            Sentence::Fix(fx) => fixes.push(fx),
            Sentence::NoFix => skipped.no_fix += 1,
            Sentence::BadChecksum => skipped.bad_checksum += 1,
            Sentence::NoChecksum => skipped.no_checksum += 1,
            Sentence::Other(kind) => *skipped.others.entry(kind).or_default() += 1,
        }
    }
    bad_hdops.finish()?;
    Ok((fixes, skipped))
}

/// Line `line` of the log, `s` (trimmed): a blank, a sentence skipped, or one parsed.
fn sentence(
    s: &str,
    path: &Path,
    line: usize,
    bad_hdops: &mut super::BadHdops,
) -> Result<Sentence, InputError> {
    if s.is_empty() {
        return Ok(Sentence::Blank);
    }
    if s.starts_with('!') {
        // Encapsulated sentences (AIS, ...) carry no fix of this receiver.
        return Ok(Sentence::Other("!".to_string() + s.get(3..6).unwrap_or("")));
    }
    if !s.starts_with('$') {
        return Err(InputError::new(
            path,
            format!(
                "{} is not an NMEA sentence (they start with '$'); an NMEA log holds one \
                 sentence per line",
                show_value(s)
            ),
        )
        .with_line(line));
    }
    let Some(star) = s.rfind('*') else {
        return Ok(Sentence::NoChecksum);
    };
    let body = &s[1..star];
    if !checksum_ok(body, &s[star + 1..]) {
        return Ok(Sentence::BadChecksum);
    }
    let f: Vec<&str> = body.split(',').collect();
    let address = f.first().copied().unwrap_or("");
    if address.len() < 5 || address.starts_with('P') {
        return Ok(Sentence::Other(short_kind(address)));
    }
    // `get`, not indexing: the address may hold non-ASCII bytes.
    let kind = address.get(address.len() - 3..).unwrap_or("");
    let parsed = match kind {
        "RMC" => parse_rmc(
            &Line {
                path,
                line,
                kind: "RMC",
            },
            &f,
        )?,
        "GGA" => parse_gga(
            &Line {
                path,
                line,
                kind: "GGA",
            },
            &f,
            bad_hdops,
        )?,
        _ => return Ok(Sentence::Other(short_kind(kind))),
    };
    Ok(match parsed {
        Parsed::Fix(fx) => Sentence::Fix(fx),
        Parsed::NoFix => Sentence::NoFix,
    })
}

/// Each fix with its date: RMC's own; a GGA's from the RMC before it, a day later where
/// midnight passed, and before the first RMC the day before it where the clock reads
/// later. A log with no RMC fix has no date and is refused.
fn date_fixes(fixes: &[Fix], path: &Path) -> Result<Vec<(NaiveDateTime, Fix)>, InputError> {
    let Some(first_rmc) = fixes.iter().find(|f| f.kind == Kind::Rmc).copied() else {
        let line = fixes.first().map_or(1, |f| f.line);
        return Err(InputError::new(
            path,
            "the log has no RMC sentence with a fix: GGA gives only the time of day, and \
             senloc needs the date (from RMC) to put the fixes in UTC",
        )
        .with_line(line));
    };
    let anchor = NaiveDateTime::new(first_rmc.date.unwrap_or_default(), first_rmc.tod);
    let half_day = TimeDelta::hours(12);
    let mut date = anchor.date();
    let mut prev: Option<NaiveDateTime> = None;
    let mut dated = Vec::with_capacity(fixes.len());
    for fx in fixes {
        let dt = if let Some(d) = fx.date {
            date = d;
            NaiveDateTime::new(d, fx.tod)
        } else {
            let mut c = NaiveDateTime::new(date, fx.tod);
            match prev {
                // Midnight passed since the last RMC.
                Some(p) if c < p - half_day => c += TimeDelta::days(1),
                // Before the first RMC: the day before it, if the clock reads later.
                None if c > anchor + half_day => c -= TimeDelta::days(1),
                _ => {}
            }
            c
        };
        prev = Some(dt);
        dated.push((dt, *fx));
    }
    Ok(dated)
}

/// Whose fixes make the track: GGA's where the log has any (they give altitudes), else
/// RMC's; a note names the RMC fixes at times no GGA fix has, which are left out.
fn choose_kind(
    dated: &[(NaiveDateTime, Fix)],
    p: &std::path::Display<'_>,
    notes: &mut Vec<String>,
) -> Kind {
    if !dated.iter().any(|(_, f)| f.kind == Kind::Gga) {
        return Kind::Rmc;
    }
    // Said, with their lines, since they would have made the track longer or denser.
    let gga_times: HashSet<NaiveDateTime> = dated
        .iter()
        .filter(|(_, f)| f.kind == Kind::Gga)
        .map(|(t, _)| *t)
        .collect();
    let left_out: Vec<String> = dated
        .iter()
        .filter(|(t, f)| f.kind == Kind::Rmc && !gga_times.contains(t))
        .map(|(_, f)| format!("line {}", f.line))
        .collect();
    if !left_out.is_empty() {
        let rmc = dated.iter().filter(|(_, f)| f.kind == Kind::Rmc).count();
        notes.push(format!(
            "{p}: the track is the GGA fixes (they give altitudes); {} of the {} are at times \
             no GGA fix has and were left out ({})",
            left_out.len(),
            plural(rmc, "RMC fix", "RMC fixes"),
            some_lines(&left_out)
        ));
    }
    Kind::Gga
}

/// The track's samples from the fixes of `kind`, in time order: every fix with an
/// altitude or none without one, a fix repeated at the same time and place skipped (and
/// noted), one at the same time elsewhere or earlier refused.
fn samples_of(
    dated: Vec<(NaiveDateTime, Fix)>,
    kind: Kind,
    path: &Path,
    notes: &mut Vec<String>,
) -> Result<Vec<RawSample>, InputError> {
    let mut samples: Vec<RawSample> = Vec::new();
    let mut repeats: Vec<String> = Vec::new();
    // Whether the first fix had an altitude, and its line.
    let mut alt_line: Option<(bool, usize)> = None;
    for (dt, fx) in dated.into_iter().filter(|(_, f)| f.kind == kind) {
        let time = TimeValue::Utc(dt.and_utc());
        let pos = SamplePos::Geodetic {
            lat: fx.lat,
            lon: fx.lon,
            alt: fx.alt,
        };
        match alt_line {
            None => alt_line = Some((fx.alt.is_some(), fx.line)),
            Some((had, at)) if had != fx.alt.is_some() => {
                let (with, without) = if had { (at, fx.line) } else { (fx.line, at) };
                return Err(InputError::at(
                    path,
                    without,
                    "altitude",
                    format!(
                        "GGA sentence: this fix has no altitude but the fix on line {with} \
                         has one"
                    ),
                ));
            }
            Some(_) => {}
        }
        if let Some(last) = samples.last() {
            let TimeValue::Utc(lt) = last.time else {
                continue;
            };
            if dt.and_utc() == lt && pos == last.pos {
                repeats.push(format!("line {} (as line {})", fx.line, last.line));
                continue;
            }
            if dt.and_utc() == lt {
                return Err(InputError::at(
                    path,
                    fx.line,
                    "time",
                    format!(
                        "time {} repeats the time of line {} at another place: a receiver is \
                         in one place at a time, so one of the two fixes is wrong",
                        show_time(&time),
                        last.line
                    ),
                ));
            }
            if dt.and_utc() < lt {
                return Err(InputError::at(
                    path,
                    fx.line,
                    "time",
                    order_message(&time, &last.time, last.line, ""),
                ));
            }
        }
        samples.push(RawSample {
            line: fx.line,
            time,
            pos,
            hdop: fx.hdop,
        });
    }
    if !repeats.is_empty() {
        notes.push(format!(
            "{}: skipped {}, each at the same time and place as the fix before it: {}",
            path.display(),
            plural(repeats.len(), "repeated fix", "repeated fixes"),
            some_lines(&repeats)
        ));
    }
    Ok(samples)
}

/// Appends `*hh`, the checksum, to a sentence body (`$` included, `*` not).
pub fn with_checksum(sentence: &str) -> String {
    let body = sentence.strip_prefix('$').unwrap_or(sentence);
    let sum = body.bytes().fold(0u8, |a, c| a ^ c);
    format!("${body}*{sum:02X}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_rfc3339;

    fn parse(text: &str) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
        parse_nmea(text, Path::new("t.nmea"))
    }

    #[test]
    fn checksum_of_a_published_sentence() {
        // The GGA example of the NMEA 0183 literature, with its published checksum 47.
        assert_eq!(
            with_checksum("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47"
        );
    }

    #[test]
    fn rmc_dates_gga_positions_any_talker() {
        let text = [
            with_checksum("$GNGGA,235959.5,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            with_checksum("$GPRMC,000000,A,4807.038,N,01131.000,E,022.4,084.4,150524,003.1,W"),
            with_checksum("$GLGGA,000000,4807.100,N,01131.000,W,1,08,0.9,546.4,M,46.9,M,,"),
            with_checksum("$GPGSV,3,1,11,03,03,111,00"),
            with_checksum("$GPGGA,000001,4807.100,N,01131.000,E,0,,,,M,,M,,"),
            "$GPGGA,000001,4807.200,S,01131.000,E,1,08,0.9,547.4,M,46.9,M,,*00".to_string(),
            "$GPGGA,000002,4807.300,N,01131.0".to_string(),
            with_checksum("$GAGGA,000002.25,4807.300,S,01131.000,E,1,08,0.9,547.4,M,46.9,M,,"),
        ]
        .join("\r\n");
        let (tracks, notes) = parse(&text).unwrap();
        let s = &tracks[0].samples;
        assert_eq!(s.len(), 3);
        assert_eq!(
            s[0].time,
            TimeValue::Utc(parse_rfc3339("2024-05-14T23:59:59.5Z").unwrap())
        );
        assert_eq!(
            s[2].time,
            TimeValue::Utc(parse_rfc3339("2024-05-15T00:00:02.25Z").unwrap())
        );
        assert_eq!(s[1].line, 3);
        let SamplePos::Geodetic { lat, lon, alt } = s[1].pos else {
            panic!()
        };
        assert!((lat - (48.0 + 7.1 / 60.0)).abs() < 1e-12);
        assert!((lon + (11.0 + 31.0 / 60.0)).abs() < 1e-12);
        assert_eq!(alt, Some(546.4));
        let SamplePos::Geodetic { lat, .. } = s[2].pos else {
            panic!()
        };
        assert!(lat < 0.0);
        let all = notes.join("\n");
        assert!(
            all.contains("skipped 1 NMEA sentence with bad checksums"),
            "{all}"
        );
        assert!(
            all.contains("skipped 1 NMEA sentence without a checksum"),
            "{all}"
        );
        assert!(all.contains("skipped 1 sentence without a fix"), "{all}");
        assert!(
            all.contains("ignored 1 sentence of other types (GSV 1)"),
            "{all}"
        );
    }

    #[test]
    fn located_errors() {
        let rmc = with_checksum("$GPRMC,000000,A,4807.038,N,01131.000,E,022.4,084.4,150524,,");
        let cases = [
            (
                with_checksum("$GPRMC,000001,A,9107.038,N,01131.000,E,022.4,084.4,150524,,"),
                "latitude",
                "outside [-90, 90]",
            ),
            (
                with_checksum("$GPRMC,000001,A,4807.0x8,N,01131.000,E,022.4,084.4,150524,,"),
                "latitude",
                "is not a latitude ddmm.mmmm",
            ),
            (
                with_checksum("$GPRMC,000001,A,4807.038,Q,01131.000,E,022.4,084.4,150524,,"),
                "latitude",
                "hemisphere 'Q'",
            ),
            (
                with_checksum("$GPRMC,250001,A,4807.038,N,01131.000,E,022.4,084.4,150524,,"),
                "time",
                "not a time of day",
            ),
            (
                with_checksum("$GPRMC,000001,A,4807.038,N,01131.000,E,022.4,084.4,310224,,"),
                "date",
                "not a date",
            ),
            (
                with_checksum("$GPRMC,000001,A,4807.038,N"),
                "fields",
                "at least 10",
            ),
            (
                with_checksum("$GPRMC,000000,A,4807.038,N,01131.100,E,022.4,084.4,150524,,"),
                "time",
                "repeats the time of line 1",
            ),
            ("GPRMC,000001,A".to_string(), "", "is not an NMEA sentence"),
        ];
        for (second, field, what) in cases {
            let e = parse(&format!("{rmc}\n{second}\n")).unwrap_err();
            assert_eq!(e.line, Some(2), "{e}");
            assert_eq!(e.field.as_deref().unwrap_or(""), field, "{e}");
            assert!(e.message.contains(what), "{e}");
        }
        let e = parse(&with_checksum(
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
        ))
        .unwrap_err();
        assert!(e.message.contains("no RMC sentence"), "{e}");
    }

    fn rmc(hms: &str, lat: &str) -> String {
        with_checksum(&format!(
            "$GPRMC,{hms},A,{lat},N,01131.000,E,022.4,084.4,150524,003.1,W"
        ))
    }

    fn gga(hms: &str, lat: &str, alt: &str) -> String {
        with_checksum(&format!(
            "$GPGGA,{hms},{lat},N,01131.000,E,1,08,0.9,{alt},M,46.9,M,,"
        ))
    }

    #[test]
    fn the_gga_notice_only_when_rmc_fixes_are_left_out() {
        // A receiver that sends both for every fix: the choice changes nothing to say.
        let both = [
            rmc("120000", "4807.000"),
            gga("120000", "4807.000", "545.4"),
            rmc("120001", "4807.010"),
            gga("120001", "4807.010", "545.5"),
        ]
        .join("\n");
        let (tracks, notes) = parse(&both).unwrap();
        assert_eq!(tracks[0].samples.len(), 2);
        assert!(notes.is_empty(), "{notes:?}");
        // GGA stops after two fixes while RMC goes on: the track is shorter than the log.
        let more = [
            both.clone(),
            rmc("120002", "4807.020"),
            rmc("120003", "4807.030"),
        ]
        .join("\n");
        let (tracks, notes) = parse(&more).unwrap();
        assert_eq!(tracks[0].samples.len(), 2);
        assert_eq!(
            notes,
            vec![
                "t.nmea: the track is the GGA fixes (they give altitudes); 2 of the 4 RMC fixes \
                 are at times no GGA fix has and were left out (line 5, line 6)"
            ]
        );
    }

    #[test]
    fn repeated_fixes_are_noted_by_line_and_a_moved_repeat_is_an_error() {
        let text = [
            rmc("120000", "4807.000"),
            rmc("120000", "4807.000"),
            rmc("120001", "4807.010"),
            rmc("120002", "4807.020"),
        ]
        .join("\n");
        let (tracks, notes) = parse(&text).unwrap();
        assert_eq!(tracks[0].samples.len(), 3);
        assert_eq!(
            notes,
            vec![
                "t.nmea: skipped 1 repeated fix, each at the same time and place as the fix \
                 before it: line 2 (as line 1)"
            ]
        );
        let text = [rmc("120000", "4807.000"), rmc("120000", "4807.001")].join("\n");
        let e = parse(&text).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("time")), "{e}");
        assert!(e.message.contains("at another place"), "{e}");
    }

    #[test]
    fn altitudes_and_values_beyond_sense() {
        let text = [
            rmc("120000", "4807.000"),
            gga("120000", "4807.000", "545.4"),
            gga("120001", "4807.010", "1e6"),
        ]
        .join("\n");
        let e = parse(&text).unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(3), Some("altitude")),
            "{e}"
        );
        assert!(
            e.message
                .contains("altitude 1000000 m is outside -1000 to 100000 m"),
            "{e}"
        );
        let long = "9".repeat(10_000);
        let text = [rmc("120000", "4807.000"), rmc("120001", &long)].join("\n");
        let e = parse(&text).unwrap_err();
        assert!(e.message.len() < 300, "{}", e.message.len());
        assert!(e.message.contains("(10000 characters)"), "{e}");
        let e = parse(&"x".repeat(10_000)).unwrap_err();
        assert!(e.message.len() < 300, "{}", e.message.len());
    }
}
