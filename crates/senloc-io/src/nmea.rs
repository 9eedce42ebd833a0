//! NMEA 0183 logs: one GPS receiver's fixes, from RMC and GGA sentences of any talker
//! (GP, GN, GL, GA, ...). RMC gives the date, which GGA lacks; GGA gives the altitude.
//!
//! Parsed here rather than with the nmea crate: a log needs sentences with bad checksums
//! told apart from sentences that do not parse (the first are skipped and counted, the
//! second are errors), and each error named by its line and field, which the crate's
//! parser errors do not give.
//!
//! Every line must be a sentence (`$...*hh`) or blank. Skipped and counted, in the notes:
//! sentences with a bad or missing checksum (a log cut off mid-line ends in one), fixes
//! without a position (RMC status V, GGA quality 0), and sentences of other types. When the
//! log has GGA fixes the track is theirs (with altitudes) and RMC serves for the dates;
//! otherwise it is the RMC fixes', without altitudes.

use std::collections::BTreeMap;
use std::path::Path;

use chrono::{NaiveDate, NaiveDateTime, NaiveTime, TimeDelta};

use crate::error::InputError;
use crate::time::TimeValue;
use crate::track::{RawSample, RawTrack, SamplePos, order_message};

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
}

fn plural(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("{n} {one}")
    } else {
        format!("{n} {many}")
    }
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
        let bad = || self.err("time", format!("'{s}' is not a time of day hhmmss.ss"));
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
        let bad = || self.err("date", format!("'{s}' is not a date ddmmyy"));
        if s.len() != 6 || !s.bytes().all(|c| c.is_ascii_digit()) {
            return Err(bad());
        }
        let n = |r: std::ops::Range<usize>| s[r].parse::<i32>().map_err(|_| bad());
        let yy = n(4..6)?;
        // NMEA's two-digit year; GPS receivers exist since 1980.
        let year = if yy >= 80 { 1900 + yy } else { 2000 + yy };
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
        let bad = || self.err(field, format!("'{v}' is not a {field} {form}"));
        let int_len = v.find('.').unwrap_or(v.len());
        if int_len < 3 || !v.bytes().all(|c| c.is_ascii_digit() || c == b'.') {
            return Err(bad());
        }
        let deg: f64 = v[..int_len - 2].parse().map_err(|_| bad())?;
        let min: f64 = v[int_len - 2..].parse().map_err(|_| bad())?;
        if min >= 60.0 {
            return Err(self.err(field, format!("'{v}': minutes {min} are not below 60")));
        }
        let value = deg + min / 60.0;
        let limit = if deg_digits == 2 { 90.0 } else { 180.0 };
        if value > limit {
            return Err(self.err(
                field,
                format!("'{v}' is {value} degrees, outside [-{limit}, {limit}]"),
            ));
        }
        let h = hemi.trim();
        if h.len() == 1 && h.starts_with(pos) {
            Ok(value)
        } else if h.len() == 1 && h.starts_with(neg) {
            Ok(-value)
        } else {
            Err(self.err(field, format!("hemisphere '{h}' is not {pos} or {neg}")))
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
    }))
}

fn parse_gga(l: &Line<'_>, f: &[&str]) -> Result<Parsed, InputError> {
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
        return Err(l.err("quality", format!("'{quality}' is not a fix quality 0-8")));
    }
    let alt_text = field(f, 9);
    let alt = if alt_text.is_empty() {
        None
    } else {
        match alt_text.parse::<f64>() {
            Ok(a) if a.is_finite() => Some(a),
            _ => return Err(l.err("altitude", format!("'{alt_text}' is not a number"))),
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
    }))
}

fn checksum_ok(body: &str, given: &str) -> bool {
    let Ok(want) = u8::from_str_radix(given.trim(), 16) else {
        return false;
    };
    given.trim().len() == 2 && body.bytes().fold(0u8, |a, c| a ^ c) == want
}

/// Parses an NMEA log into its one track (unnamed) and the notes on what was skipped.
pub fn parse_nmea(text: &str, path: &Path) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut fixes = Vec::new();
    let (mut bad_sum, mut no_sum, mut no_fix) = (0usize, 0usize, 0usize);
    let mut others: BTreeMap<String, usize> = BTreeMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim();
        if s.is_empty() {
            continue;
        }
        if s.starts_with('!') {
            // Encapsulated sentences (AIS, ...) carry no fix of this receiver.
            *others
                .entry("!".to_string() + s.get(3..6).unwrap_or(""))
                .or_default() += 1;
            continue;
        }
        if !s.starts_with('$') {
            let shown: String = s.chars().take(40).collect();
            return Err(InputError::new(
                path,
                format!(
                    "'{shown}' is not an NMEA sentence (they start with '$'); an NMEA log \
                     holds one sentence per line"
                ),
            )
            .with_line(line));
        }
        let Some(star) = s.rfind('*') else {
            no_sum += 1;
            continue;
        };
        let body = &s[1..star];
        if !checksum_ok(body, &s[star + 1..]) {
            bad_sum += 1;
            continue;
        }
        let f: Vec<&str> = body.split(',').collect();
        let address = f.first().copied().unwrap_or("");
        if address.len() < 5 || address.starts_with('P') {
            *others.entry(address.to_string()).or_default() += 1;
            continue;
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
            )?,
            _ => {
                *others.entry(kind.to_string()).or_default() += 1;
                continue;
            }
        };
        match parsed {
            Parsed::Fix(fx) => fixes.push(fx),
            Parsed::NoFix => no_fix += 1,
        }
    }

    let mut notes = Vec::new();
    let p = path.display();
    if bad_sum > 0 {
        notes.push(format!(
            "{p}: skipped {} with bad checksums",
            plural(bad_sum, "NMEA sentence", "NMEA sentences")
        ));
    }
    if no_sum > 0 {
        notes.push(format!(
            "{p}: skipped {} without a checksum (a line cut short?)",
            plural(no_sum, "NMEA sentence", "NMEA sentences")
        ));
    }
    if no_fix > 0 {
        notes.push(format!(
            "{p}: skipped {} without a fix (RMC status V, GGA quality 0)",
            plural(no_fix, "sentence", "sentences")
        ));
    }
    if !others.is_empty() {
        let n: usize = others.values().sum();
        let kinds = others
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        notes.push(format!(
            "{p}: ignored {} of other types ({kinds}): senloc reads RMC and GGA",
            plural(n, "sentence", "sentences")
        ));
    }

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
    for fx in &fixes {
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

    let use_kind = if fixes.iter().any(|f| f.kind == Kind::Gga) {
        Kind::Gga
    } else {
        Kind::Rmc
    };
    let mut samples: Vec<RawSample> = Vec::new();
    let mut repeats = 0usize;
    let mut alt_line: Option<(bool, usize)> = None;
    for (dt, fx) in dated.into_iter().filter(|(_, f)| f.kind == use_kind) {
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
                repeats += 1;
                continue;
            }
            if dt.and_utc() <= lt {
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
        });
    }
    if repeats > 0 {
        notes.push(format!(
            "{p}: skipped {} (same time and place as the fix before)",
            plural(repeats, "repeated fix", "repeated fixes")
        ));
    }
    if use_kind == Kind::Gga {
        let rmc = fixes.iter().filter(|f| f.kind == Kind::Rmc).count();
        notes.push(format!(
            "{p}: the track is the GGA fixes (with altitudes); the {} gave the dates",
            plural(rmc, "RMC fix", "RMC fixes")
        ));
    }
    if samples.len() < 2 {
        return Err(InputError::new(
            path,
            format!(
                "the log has {} with a position; a track needs at least 2",
                plural(samples.len(), "fix", "fixes")
            ),
        ));
    }
    Ok((
        vec![RawTrack {
            id: None,
            first_line: samples[0].line,
            samples,
        }],
        notes,
    ))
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
}
