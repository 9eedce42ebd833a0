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

/// Parses a UTC offset by RFC 3339's grammar (section 5.6), the one rule for `--time-zone`
/// and for the offset inside every timestamp: `time-offset = "Z" / time-numoffset`,
/// `time-numoffset = ("+" / "-") time-hour ":" time-minute`, the hour 00-23 and the minute
/// 00-59, two digits each; `Z` in either case (RFC 3339 lets it be lower case). Nothing
/// else is an offset: no `+2`, no `+0200`, no second sign, no `UTC`.
pub fn parse_zone(text: &str) -> Result<Zone, String> {
    let t = text.trim();
    let bad = |why: &str| {
        format!(
            "{} is no UTC offset ({why}); expected +HH:MM or -HH:MM (hour 00-23, minute \
             00-59), e.g. +02:00 or -05:30, or Z",
            crate::error::show_value(t)
        )
    };
    if t == "Z" || t == "z" {
        return Zone::east_opt(0).ok_or_else(|| bad("no zone"));
    }
    let b = t.as_bytes();
    let sign = match b.first() {
        Some(b'+') => 1,
        Some(b'-') => -1,
        _ => return Err(bad("it starts with neither + nor -")),
    };
    let two = |i: usize| match (b.get(i), b.get(i + 1)) {
        (Some(x @ b'0'..=b'9'), Some(y @ b'0'..=b'9')) => {
            Some(i32::from((x - b'0') * 10 + (y - b'0')))
        }
        _ => None,
    };
    let (Some(h), Some(b':'), Some(m), 6) = (two(1), b.get(3), two(4), b.len()) else {
        return Err(bad("not two digits, a colon and two digits after the sign"));
    };
    if h > 23 {
        return Err(bad("the hour is beyond 23"));
    }
    if m > 59 {
        return Err(bad("the minute is beyond 59"));
    }
    Zone::east_opt(sign * (h * 3600 + m * 60)).ok_or_else(|| bad("out of range"))
}

/// Splits a date-time into its local part and its offset, the text after the seconds and
/// their fraction (empty when it has none). The fixed part `YYYY-MM-DDTHH:MM:SS` is 19
/// bytes; a text too short or not ASCII there has no offset to split off.
fn split_offset(text: &str) -> (&str, &str) {
    let b = text.as_bytes();
    if b.len() < 19 || !text.is_char_boundary(19) {
        return (text, "");
    }
    let end = b[19..]
        .iter()
        .position(|c| !(c.is_ascii_digit() || *c == b'.'))
        .map_or(b.len(), |i| 19 + i);
    text.split_at(end)
}

/// A time from a table cell: a finite number of seconds, or an RFC 3339 time with its
/// offset. The error is the message, without a location.
pub fn parse_time(text: &str) -> Result<TimeValue, String> {
    parse_time_in_zone(text, None)
}

/// [`parse_time`], with the zone of times that give no UTC offset of their own.
pub fn parse_time_in_zone(text: &str, zone: Option<Zone>) -> Result<TimeValue, String> {
    let text = text.trim();
    match crate::table::decimal(text) {
        Some(s) if s.is_finite() => return Ok(TimeValue::Seconds(s)),
        Some(_) => return Err(format!("'{text}' is not a finite number")),
        None => {}
    }
    let err = match parse_rfc3339(text) {
        Ok(t) => return kept(t).map(TimeValue::Utc),
        Err(e) => e,
    };
    if let Some(n) = zoneless(text) {
        return match zone.map(|z| (z, n.and_local_timezone(z))) {
            Some((_, chrono::LocalResult::Single(d))) => {
                kept(d.with_timezone(&Utc)).map(TimeValue::Utc)
            }
            Some((z, _)) => Err(format!("'{text}' is not a time in the zone {z}")),
            None => Err(format!("'{text}' has no UTC offset: {NO_OFFSET_FIX}")),
        };
    }
    Err(format!(
        "'{text}' is neither a number of seconds nor an RFC 3339 time ({err})"
    ))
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

/// An RFC 3339 time such as `2024-05-14T09:30:07.25Z` or `...+02:00`: its offset read by
/// [`parse_zone`], the rest by chrono's RFC 3339 parser (which, given an offset that rule
/// takes, reads the same offset).
pub fn parse_rfc3339(text: &str) -> Result<UtcTime, String> {
    let text = text.trim();
    let (_, offset) = split_offset(text);
    // A time without its zone is the commonest slip; say so rather than "premature end of
    // input".
    if offset.is_empty() && zoneless(text).is_some() {
        return Err(format!("the time has no UTC offset: {NO_OFFSET_FIX}"));
    }
    if !offset.is_empty() {
        parse_zone(offset)?;
    }
    DateTime::parse_from_rfc3339(text)
        .map(|t| t.with_timezone(&Utc))
        .map_err(|e| format!("{e}; expected e.g. {RFC3339_EXAMPLE}"))
}

/// An xsd:dateTime as GPX files give it: RFC 3339, or without an offset, which the GPX 1.1
/// schema defines to be UTC; a time [`utc_problem`] refuses is refused.
pub fn parse_gpx_time(text: &str) -> Result<UtcTime, String> {
    let text = text.trim();
    parse_rfc3339(text)
        .or_else(|e| {
            NaiveDateTime::parse_from_str(text, "%Y-%m-%dT%H:%M:%S%.f")
                .map(|n| n.and_utc())
                .map_err(|_| e)
        })
        .and_then(kept)
}

/// Why a UTC time is refused as an input's, if it is: outside the instants of 64-bit
/// nanoseconds since 1970, 1677-09-21T00:12:43.145224192Z to
/// 2262-04-11T23:47:16.854775807Z. Why that range: the station keeps every time so, and no
/// GPS log or bearing report of a real field lies beyond, so one range for every reader
/// (the CSV tables, GPX, the station's JSON and `station import`; NMEA's two-digit years
/// cannot leave it) means a time one front end takes, every other takes too. The message
/// names the time itself, so that every front end refuses it in the same words.
pub fn utc_problem(t: UtcTime) -> Option<String> {
    t.timestamp_nanos_opt().is_none().then(|| {
        format!(
            "the time {} is outside the years 1677 to 2262 senloc takes (64-bit nanoseconds \
             since 1970: {} to {})",
            format_utc(t),
            format_utc(first_utc()),
            format_utc(last_utc())
        )
    })
}

/// The first instant [`utc_problem`] takes.
fn first_utc() -> UtcTime {
    DateTime::from_timestamp_nanos(i64::MIN)
}

/// The last instant [`utc_problem`] takes.
fn last_utc() -> UtcTime {
    DateTime::from_timestamp_nanos(i64::MAX)
}

/// `t` where [`utc_problem`] takes it, else its refusal.
fn kept(t: UtcTime) -> Result<UtcTime, String> {
    utc_problem(t).map_or(Ok(t), Err)
}

/// The years an RFC 3339 time can give: `date-fullyear = 4DIGIT`.
pub const RFC3339_YEARS: std::ops::RangeInclusive<i32> = 0..=9999;

/// Why `t` cannot be written as an RFC 3339 time that the readers take back, if it
/// cannot: the writers' check against the readers' own range ([`utc_problem`], inside
/// the years RFC 3339 can give).
pub fn rfc3339_problem(t: UtcTime) -> Option<String> {
    use chrono::Datelike;
    if let Some(m) = utc_problem(t) {
        return Some(m);
    }
    (!RFC3339_YEARS.contains(&t.year())).then(|| {
        format!(
            "the time falls in the year {}, outside the years {} to {} an RFC 3339 time can \
             give",
            t.year(),
            RFC3339_YEARS.start(),
            RFC3339_YEARS.end()
        )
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
        assert_eq!(parse_zone("Z").unwrap().local_minus_utc(), 0);
        assert_eq!(parse_zone("-05:30").unwrap().local_minus_utc(), -19_800);
        assert!(parse_zone("2").is_err() && parse_zone("+25:00").is_err());
        let t = parse_time_in_zone("2024-05-14T11:30:00", Some(z)).unwrap();
        assert_eq!(
            t,
            TimeValue::Utc(parse_rfc3339("2024-05-14T09:30:00Z").unwrap())
        );
        // A time with its own offset keeps it.
        let t = parse_time_in_zone("2024-05-14T11:30:00+01:00", Some(z)).unwrap();
        assert_eq!(
            t,
            TimeValue::Utc(parse_rfc3339("2024-05-14T10:30:00Z").unwrap())
        );
        let e = parse_time_in_zone("2024-05-14T11:30:00", None).unwrap_err();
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
    fn offsets_follow_rfc_3339_and_nothing_else() {
        // RFC 3339's extremes are offsets; the hour's and the minute's bounds hold.
        assert_eq!(parse_zone("+23:59").unwrap().local_minus_utc(), 86_340);
        assert_eq!(parse_zone("-23:59").unwrap().local_minus_utc(), -86_340);
        assert_eq!(parse_zone("-00:00").unwrap().local_minus_utc(), 0);
        assert_eq!(parse_zone("z").unwrap().local_minus_utc(), 0);
        // A second sign, one digit, no colon, a name, the bounds passed: none is an offset
        // (the old parser read "+-1:00" and "-+1:00" as -01:00, "+-0:30" as +00:30).
        for bad in [
            "+-1:00",
            "-+1:00",
            "+-0:30",
            "+1:00",
            "+01:0",
            "+0100",
            "+01",
            "+24:00",
            "+01:60",
            "UTC",
            "01:00",
            "+01:00:00",
            "+\u{2212}01:00",
            "\u{2212}01:00",
            "",
        ] {
            let e = parse_zone(bad).unwrap_err();
            assert!(
                e.contains("is no UTC offset") && e.contains("+HH:MM"),
                "{bad}: {e}"
            );
        }
        // The same rule inside a timestamp.
        assert_eq!(
            utc("2024-05-14T23:59:00+23:59"),
            utc("2024-05-14T00:00:00Z")
        );
        for bad in [
            "2024-05-14T09:30:00+-1:00",
            "2024-05-14T09:30:00.5-+1:00",
            "2024-05-14T09:30:00+24:00",
            "2024-05-14T09:30:00\u{2212}01:00",
        ] {
            let e = parse_rfc3339(bad).unwrap_err();
            assert!(e.contains("is no UTC offset"), "{bad}: {e}");
            let e = parse_time(bad).unwrap_err();
            assert!(e.contains("is no UTC offset"), "{bad}: {e}");
        }
        assert_eq!(
            parse_rfc3339("2024-05-14t09:30:00.25z"),
            Ok(utc("2024-05-14T09:30:00.25Z"))
        );
    }

    proptest::proptest! {
        #[test]
        fn any_text_is_an_offset_or_a_message(t in "\\PC{0,8}|[+\\-\u{2212}Zz0-9:]{0,8}") {
            match parse_zone(&t) {
                Ok(z) => {
                    // Only the grammar's texts pass, and they say what they read.
                    let tt = t.trim();
                    proptest::prop_assert!(tt.eq_ignore_ascii_case("z") || tt.len() == 6, "{t}");
                    proptest::prop_assert!(z.local_minus_utc().abs() < 86_400);
                }
                Err(e) => proptest::prop_assert!(e.contains("is no UTC offset"), "{t}: {e}"),
            }
        }

        #[test]
        fn a_valid_offset_round_trips(neg in proptest::bool::ANY, h in 0i32..24, m in 0i32..60) {
            let text = format!("{}{h:02}:{m:02}", if neg { '-' } else { '+' });
            let z = parse_zone(&text).unwrap();
            let secs = (h * 3600 + m * 60) * if neg { -1 } else { 1 };
            proptest::prop_assert_eq!(z.local_minus_utc(), secs);
            // The zone as chrono writes it reads back as itself, and so does a time in it.
            proptest::prop_assert_eq!(parse_zone(&z.to_string()).unwrap(), z);
            let local = format!("2024-05-14T12:00:00{text}");
            let t = parse_rfc3339(&local).unwrap();
            proptest::prop_assert_eq!(
                seconds_between(t, utc("2024-05-14T12:00:00Z")),
                f64::from(secs)
            );
        }

        #[test]
        fn an_offset_in_a_file_is_read_or_named_at_its_field(
            off in "[+\\-\u{2212}]?[0-9]{0,3}:?[0-9]{0,3}|[Zz]|[+\\-][0-9]{2}:[0-9]{2}",
        ) {
            let text = format!("sensor,time,bearing\nS1,2024-05-14T12:00:00{off},10\n");
            let path = std::path::Path::new("r.csv");
            match crate::reports::parse_reports_timed(&text, path) {
                Ok(rows) => {
                    let z = parse_zone(&off).unwrap();
                    let want = utc("2024-05-14T12:00:00Z") - chrono::TimeDelta::seconds(i64::from(z.local_minus_utc()));
                    proptest::prop_assert_eq!(rows[0].time, TimeValue::Utc(want));
                }
                Err(e) => {
                    proptest::prop_assert!(parse_zone(&off).is_err(), "{}: {}", off, e);
                    proptest::prop_assert_eq!(e.line, Some(2));
                    proptest::prop_assert_eq!(e.field.as_deref(), Some("time"));
                }
            }
        }

        #[test]
        fn an_hour_or_minute_out_of_range_is_refused(h in 0i32..100, m in 0i32..100) {
            let text = format!("+{h:02}:{m:02}");
            let r = parse_zone(&text);
            proptest::prop_assert_eq!(r.is_ok(), h <= 23 && m <= 59, "{}", text);
            let r = parse_rfc3339(&format!("2024-05-14T12:00:00{text}"));
            proptest::prop_assert_eq!(r.is_ok(), h <= 23 && m <= 59, "{}", text);
        }
    }

    #[test]
    fn a_time_is_writable_where_the_reader_takes_it_back() {
        // The two ends of 64-bit nanoseconds since 1970, by hand from i64::MIN and MAX.
        let last = utc("2262-04-11T23:47:16.854775807Z");
        let first = utc("1677-09-21T00:12:43.145224192Z");
        for t in [first, last] {
            assert_eq!(rfc3339_problem(t), None);
            assert_eq!(parse_time(&format_utc(t)), Ok(TimeValue::Utc(t)));
        }
        for beyond in [
            add_seconds(last, 1e-9).unwrap(),
            add_seconds(first, -1e-9).unwrap(),
            utc("9999-12-31T23:59:59.999Z"),
        ] {
            let m = rfc3339_problem(beyond).unwrap();
            assert!(m.contains("outside the years 1677 to 2262"), "{m}");
            // What the writer would make of it every reader refuses, in the same words.
            assert_eq!(parse_time(&format_utc(beyond)), Err(m.clone()));
            assert_eq!(parse_gpx_time(&format_utc(beyond)), Err(m.clone()));
            assert_eq!(utc_problem(beyond), Some(m));
        }
        let m = utc_problem(utc("2263-01-01T00:00:00Z")).unwrap();
        assert_eq!(
            m,
            "the time 2263-01-01T00:00:00Z is outside the years 1677 to 2262 senloc takes \
             (64-bit nanoseconds since 1970: 1677-09-21T00:12:43.145224192Z to \
             2262-04-11T23:47:16.854775807Z)"
        );
        // A time without an offset in a zone, or in a GPX file, is held to the same range.
        let z = parse_zone("+02:00").unwrap();
        assert!(parse_time_in_zone("1676-06-01T00:00:00", Some(z)).is_err());
        assert!(parse_gpx_time("2262-12-01T00:00:00").is_err());
        assert!(parse_gpx_time("2262-01-01T00:00:00").is_ok());
    }

    #[test]
    fn gpx_times_without_offset_are_utc() {
        assert_eq!(
            parse_gpx_time("2024-05-14T09:30:07"),
            Ok(utc("2024-05-14T09:30:07Z"))
        );
    }
}
