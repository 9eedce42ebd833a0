//! Times in the inputs: seconds in a data set's own epoch, or UTC instants (RFC 3339, GPS),
//! and the arithmetic that brings them onto one time base.

use chrono::{DateTime, NaiveDateTime, SecondsFormat, TimeDelta, Utc};

/// A UTC instant, to the nanosecond.
pub type UtcTime = DateTime<Utc>;

/// A time as an input file gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeValue {
    /// Seconds in the data set's own epoch (what senloc always read).
    Seconds(f64),
    /// An absolute time: RFC 3339 text, or a GPS fix.
    Utc(UtcTime),
}

/// Which of the two kinds a time is, for the checks that a file does not mix them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeKind {
    Seconds,
    Utc,
}

impl TimeValue {
    pub fn kind(&self) -> TimeKind {
        match self {
            TimeValue::Seconds(_) => TimeKind::Seconds,
            TimeValue::Utc(_) => TimeKind::Utc,
        }
    }

    /// Seconds after `epoch` (UTC times) or the seconds themselves shifted to that epoch
    /// (`seconds_epoch`: the UTC time of second 0 of inputs in seconds, when known).
    pub fn seconds_since(&self, epoch: Option<UtcTime>, seconds_epoch: Option<UtcTime>) -> f64 {
        match (self, epoch) {
            (TimeValue::Seconds(s), Some(e)) => match seconds_epoch {
                Some(z) => seconds_between(e, z) + s,
                None => *s,
            },
            (TimeValue::Seconds(s), None) => *s,
            (TimeValue::Utc(t), Some(e)) => seconds_between(e, *t),
            // No epoch means no UTC input; a caller that mixes is a bug, and 0 is harmless.
            (TimeValue::Utc(_), None) => 0.0,
        }
    }
}

impl TimeKind {
    pub fn describe(self) -> &'static str {
        match self {
            TimeKind::Seconds => "seconds",
            TimeKind::Utc => "UTC times (RFC 3339)",
        }
    }
}

/// An example shown in messages about times.
pub const RFC3339_EXAMPLE: &str = "2024-05-14T09:30:07.25Z";

/// A UTC offset for times that give none (`+02:00`, `-05:30`, `Z`), as a clock on the
/// wall of the field would show them.
pub type Zone = chrono::FixedOffset;

/// Parses a zone: `Z`, `UTC`, `+HH:MM`, `-HH:MM`, `+HHMM` or `+HH`.
pub fn parse_zone(text: &str) -> Result<Zone, String> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("z") || t.eq_ignore_ascii_case("utc") {
        return Zone::east_opt(0).ok_or_else(|| "no zone".to_string());
    }
    let bad = || format!("'{t}' is no UTC offset; expected e.g. +02:00, -05:30 or Z");
    let (sign, rest) = match t.as_bytes().first() {
        Some(b'+') => (1, &t[1..]),
        Some(b'-') => (-1, &t[1..]),
        _ => return Err(bad()),
    };
    let digits: String = rest.chars().filter(|c| *c != ':').collect();
    let (h, m) = match digits.len() {
        2 => (digits.parse::<i32>().map_err(|_| bad())?, 0),
        4 => (
            digits[..2].parse::<i32>().map_err(|_| bad())?,
            digits[2..].parse::<i32>().map_err(|_| bad())?,
        ),
        _ => return Err(bad()),
    };
    if h > 14 || m > 59 {
        return Err(bad());
    }
    Zone::east_opt(sign * (h * 3600 + m * 60)).ok_or_else(bad)
}

/// A time from a table cell: a finite number of seconds, or an RFC 3339 time with its
/// offset. The error is the message, without a location.
pub fn parse_time(text: &str) -> Result<TimeValue, String> {
    parse_time_in(text, None)
}

/// [`parse_time`], with the zone of times that give no UTC offset of their own.
pub fn parse_time_in(text: &str, zone: Option<Zone>) -> Result<TimeValue, String> {
    let text = text.trim();
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() => return Ok(TimeValue::Seconds(s)),
        Ok(_) => return Err(format!("'{text}' is not a finite number")),
        Err(_) => {}
    }
    if let Ok(t) = DateTime::parse_from_rfc3339(text) {
        return Ok(TimeValue::Utc(t.with_timezone(&Utc)));
    }
    if let Some(n) = zoneless(text) {
        return match zone.map(|z| (z, n.and_local_timezone(z))) {
            Some((_, chrono::LocalResult::Single(d))) => Ok(TimeValue::Utc(d.with_timezone(&Utc))),
            Some((z, _)) => Err(format!("'{text}' is not a time in the zone {z}")),
            None => Err(format!("'{text}' has no UTC offset: {NO_OFFSET_FIX}")),
        };
    }
    parse_rfc3339(text).map(TimeValue::Utc).map_err(|why| {
        format!("'{text}' is neither a number of seconds nor an RFC 3339 time ({why})")
    })
}

/// What to do about a time with no UTC offset.
const NO_OFFSET_FIX: &str = "add Z for UTC, e.g. 2024-05-14T09:30:07.25Z, or give the zone of \
                             such times (+02:00, say)";

/// Whether a time fails for want of a UTC offset alone (so that a zone would fix it).
pub fn lacks_offset(text: &str) -> bool {
    zoneless(text.trim()).is_some()
}

/// A date and time with no UTC offset, as `2024-05-14T11:30:00` or `2024-05-14 11:30:00`.
fn zoneless(text: &str) -> Option<NaiveDateTime> {
    ["%Y-%m-%dT%H:%M:%S%.f", "%Y-%m-%d %H:%M:%S%.f"]
        .iter()
        .find_map(|f| NaiveDateTime::parse_from_str(text, f).ok())
}

/// An RFC 3339 time such as `2024-05-14T09:30:07.25Z` or `...+02:00`.
pub fn parse_rfc3339(text: &str) -> Result<UtcTime, String> {
    let text = text.trim();
    match DateTime::parse_from_rfc3339(text) {
        Ok(t) => Ok(t.with_timezone(&Utc)),
        Err(e) => {
            // A time without its zone is the commonest slip; say so rather than "premature
            // end of input".
            if zoneless(text).is_some() {
                Err(format!("the time has no UTC offset: {NO_OFFSET_FIX}"))
            } else {
                Err(format!("{e}; expected e.g. {RFC3339_EXAMPLE}"))
            }
        }
    }
}

/// An xsd:dateTime as GPX files give it: RFC 3339, or without an offset, which the GPX 1.1
/// schema defines to be UTC.
pub fn parse_gpx_time(text: &str) -> Result<UtcTime, String> {
    let text = text.trim();
    parse_rfc3339(text).or_else(|e| {
        NaiveDateTime::parse_from_str(text, "%Y-%m-%dT%H:%M:%S%.f")
            .map(|n| n.and_utc())
            .map_err(|_| e)
    })
}

/// RFC 3339 in UTC with a `Z`, with as many fraction digits as the time needs.
pub fn format_utc(t: UtcTime) -> String {
    t.to_rfc3339_opts(SecondsFormat::AutoSi, true)
}

/// `to - from` in seconds, exact to the nanosecond before the conversion to f64.
pub fn seconds_between(from: UtcTime, to: UtcTime) -> f64 {
    let d = to - from;
    // num_seconds rounds toward zero and subsec_nanos has the sign of d, so the sum is d.
    d.num_seconds() as f64 + f64::from(d.subsec_nanos()) * 1e-9
}

/// `t + s` seconds, rounded to the nanosecond; `None` out of chrono's range.
pub fn add_seconds(t: UtcTime, s: f64) -> Option<UtcTime> {
    if !s.is_finite() || s.abs() > 1e15 {
        return None;
    }
    let whole = s.floor();
    let nanos = ((s - whole) * 1e9).round() as i64;
    let d = TimeDelta::try_seconds(whole as i64)?.checked_add(&TimeDelta::nanoseconds(nanos))?;
    t.checked_add_signed(d)
}

/// The whole second at or before `t`: epochs are chosen on whole seconds so that times
/// after them stay readable.
pub fn floor_second(t: UtcTime) -> UtcTime {
    DateTime::from_timestamp(t.timestamp(), 0).unwrap_or(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn utc(s: &str) -> UtcTime {
        parse_rfc3339(s).unwrap()
    }

    #[test]
    fn zones_apply_to_times_without_one() {
        let z = parse_zone("+02:00").unwrap();
        assert_eq!(parse_zone("+0200").unwrap(), z);
        assert_eq!(parse_zone("Z").unwrap().local_minus_utc(), 0);
        assert_eq!(parse_zone("-05:30").unwrap().local_minus_utc(), -19_800);
        assert!(parse_zone("2").is_err() && parse_zone("+25:00").is_err());
        let t = parse_time_in("2024-05-14T11:30:00", Some(z)).unwrap();
        assert_eq!(
            t,
            TimeValue::Utc(parse_rfc3339("2024-05-14T09:30:00Z").unwrap())
        );
        // A time with its own offset keeps it.
        let t = parse_time_in("2024-05-14T11:30:00+01:00", Some(z)).unwrap();
        assert_eq!(
            t,
            TimeValue::Utc(parse_rfc3339("2024-05-14T10:30:00Z").unwrap())
        );
        let e = parse_time_in("2024-05-14T11:30:00", None).unwrap_err();
        assert!(
            e.contains("add Z for UTC") && e.contains("the zone of such times"),
            "{e}"
        );
    }

    #[test]
    fn seconds_and_rfc3339_cells() {
        assert_eq!(parse_time(" 12.5 "), Ok(TimeValue::Seconds(12.5)));
        assert_eq!(
            parse_time("NaN"),
            Err("'NaN' is not a finite number".to_string())
        );
        let t = parse_time("2024-05-14T11:30:07.25+02:00").unwrap();
        assert_eq!(t, TimeValue::Utc(utc("2024-05-14T09:30:07.250Z")));
        let e = parse_time("2024-05-14T09:30:07").unwrap_err();
        assert!(e.contains("no UTC offset: add Z"), "{e}");
        let e = parse_time("abc").unwrap_err();
        assert!(
            e.starts_with("'abc' is neither a number of seconds nor an RFC 3339 time"),
            "{e}"
        );
    }

    #[test]
    fn differences_keep_nanoseconds() {
        let a = utc("2024-05-14T09:30:00Z");
        let b = utc("2024-05-14T09:30:07.000000001Z");
        assert_eq!(seconds_between(a, b), 7.000000001);
        assert_eq!(seconds_between(b, a), -7.000000001);
        assert_eq!(add_seconds(a, -0.25), Some(utc("2024-05-14T09:29:59.75Z")));
        assert_eq!(add_seconds(a, 7.000000001), Some(b));
        assert_eq!(format_utc(b), "2024-05-14T09:30:07.000000001Z");
        assert_eq!(format_utc(a), "2024-05-14T09:30:00Z");
        assert_eq!(floor_second(b), utc("2024-05-14T09:30:07Z"));
        assert_eq!(
            floor_second(utc("1969-12-31T23:59:59.5Z")),
            utc("1969-12-31T23:59:59Z")
        );
    }

    #[test]
    fn gpx_times_without_offset_are_utc() {
        assert_eq!(
            parse_gpx_time("2024-05-14T09:30:07"),
            Ok(utc("2024-05-14T09:30:07Z"))
        );
    }
}
