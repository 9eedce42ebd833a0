//! The reports CSV: one bearing report per row, as the sensors gave them.
//!
//! Columns by name, in any order (case and spaces ignored; common other names such as
//! `sensor_id`, `azimuth` and `timestamp` are taken too): `sensor`, `time` (seconds or RFC
//! 3339), `bearing` (degrees), optional `target`, `weight`, `sigma` (degrees) and `snr`.
//! Lines starting with `#` are comments. Values beyond sense are bad rows, each named with
//! its line and field: a bearing outside +-720 degrees, a time in seconds beyond 1e10
//! (317 years), a weight other than 0 or 1e-9 to 1e9 (0 means "ignore this report"), a
//! sigma outside 1e-6 to 180 degrees, an SNR that is not a positive number up to 1e12, a
//! sensor or target name that is empty or longer than [`MAX_NAME_CHARS`], a UTC time
//! outside the years [`crate::time::utc_problem`] takes. An empty `sigma` or `snr` cell
//! is a report that gives none, as the reports writer writes it. Every bad row of a file is
//! found in one pass. These checks ([`report_problem`]) are the one rule of a report's
//! values: the station's JSON check calls them too, and `load`'s block reader (`scan`,
//! compact rows, files up to [`MAX_REPORTS_BYTES`]) reads every row it does not take
//! plainly by `report_of_row`.

use std::path::Path;

use crate::badrows::BadRow;
use crate::error::InputError;
use crate::table::{self, Column};
use crate::time::TimeValue;

pub mod columns;
pub(crate) mod scan;

/// The largest bearing (degrees, either sign) a report may give: twice round the circle
/// covers any sensor that does not wrap its output; beyond is a typo.
pub const MAX_BEARING_DEG: f64 = 720.0;
/// The largest time (s, either sign) in seconds a report may give: a track's
/// ([`crate::track::MAX_SECONDS`]), one rule for every time in seconds.
pub const MAX_SECONDS: f64 = crate::track::MAX_SECONDS;
/// The range of a weight other than 0: weights are relative, and beyond nine orders of
/// magnitude either way one report would drown (or vanish beside) all others.
pub const WEIGHT_RANGE: (f64, f64) = (1e-9, 1e9);
/// The range of a report's own sigma (degrees).
pub const SIGMA_RANGE_DEG: (f64, f64) = (1e-6, 180.0);
/// The largest signal-to-noise ratio a report may give.
pub const MAX_SNR: f64 = 1e12;
/// The longest sensor or target name (characters): room for any id a sensor or a
/// tracker gives, and a bound on what one name costs every table, file name and map.
pub const MAX_NAME_CHARS: usize = 256;

/// The most bytes of a reports file `load` reads (64 GiB, 10^9 reports or so): it is read
/// a block at a time, so the limit is what the reports cost once read, not the text. A
/// file the block reader leaves to the csv reader whole (a quoted field, a NUL byte, text
/// that is not UTF-8, a pipe) keeps [`crate::text::MAX_INPUT_BYTES`].
pub const MAX_REPORTS_BYTES: u64 = 64 << 30;
/// The most rows (good and bad) of a reports file `load` reads: 10^9, some 64 GB once read,
/// which no machine senloc runs on holds.
pub const MAX_REPORTS: usize = 1_000_000_000;

/// The columns of a reports file, in the order the messages list them.
pub const REPORT_COLUMNS: &[Column] = &[
    Column {
        name: "sensor",
        required: true,
    },
    Column {
        name: "time",
        required: true,
    },
    Column {
        name: "bearing",
        required: true,
    },
    Column {
        name: "target",
        required: false,
    },
    Column {
        name: "weight",
        required: false,
    },
    Column {
        name: "sigma",
        required: false,
    },
    Column {
        name: "snr",
        required: false,
    },
];

/// One row of a reports file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportRow {
    pub sensor: String,
    /// `None` when the file has no `target` column.
    pub target: Option<String>,
    /// Reception time (s).
    pub time: f64,
    /// The bearing as the sensor reported it (degrees, compass, the sensor's own north).
    pub bearing_deg: f64,
    /// 0 ("ignore this report"), or greater than 0; 1 when the file has no `weight`
    /// column.
    pub weight: f64,
    /// The report's own bearing noise (degrees, greater than 0), when the file has a
    /// `sigma` column.
    pub sigma_deg: Option<f64>,
    /// The sensor's signal-to-noise ratio for this report, when the file has an `snr`
    /// column: the report's noise is K1 / SNR (the 1975 report's eq. 35).
    pub snr: Option<f64>,
    /// 1-based line of the row in its file, for later messages.
    pub line: usize,
}

/// A report with its time as the file gave it.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedReport {
    /// The report; its `time` is the seconds of a `Seconds` time and 0 for a UTC time
    /// until the data set's epoch is known ([`crate::input::load`]).
    pub row: ReportRow,
    pub time: TimeValue,
}

/// Parses the text of a reports CSV whose times are seconds; `path` is only used in
/// messages. Reports with RFC 3339 times need the data set's epoch: [`crate::input::load`].
#[cfg(test)]
pub(crate) fn parse_reports(text: &str, path: &Path) -> Result<Vec<ReportRow>, InputError> {
    parse_reports_timed(text, path)?
        .into_iter()
        .map(|r| match r.time {
            TimeValue::Seconds(_) => Ok(r.row),
            TimeValue::Utc(_) => Err(InputError::at(
                path,
                r.row.line,
                "time",
                "this reader takes times in seconds; reports with RFC 3339 times are read \
                 with senloc_io::load, which puts them on the data set's time base",
            )),
        })
        .collect()
}

/// Reads a reports CSV file whose times are seconds or RFC 3339 (one kind in a file).
pub fn read_reports_timed(path: &Path) -> Result<Vec<TimedReport>, InputError> {
    parse_reports_timed(&crate::text::read_text(path)?, path)
}

/// Parses the text of a reports CSV whose times are seconds or RFC 3339; the first bad
/// row is the error.
pub fn parse_reports_timed(text: &str, path: &Path) -> Result<Vec<TimedReport>, InputError> {
    let (rows, bad) = parse_reports_all(text, path)?;
    match bad.into_iter().next() {
        Some(b) => Err(b.error),
        None => Ok(rows),
    }
}

/// Reads a reports CSV file, going on past bad rows: the good reports and every bad row,
/// each counted against its sensor where that can be read.
pub fn read_reports_all(path: &Path) -> Result<(Vec<TimedReport>, Vec<BadRow>), InputError> {
    read_reports_all_in_zone(path, None)
}

/// [`read_reports_all`], with the zone of times that give no UTC offset.
pub fn read_reports_all_in_zone(
    path: &Path,
    zone: Option<crate::time::Zone>,
) -> Result<(Vec<TimedReport>, Vec<BadRow>), InputError> {
    parse_reports_all_in_zone(&crate::read_text(path)?, path, zone)
}

/// Why `v` is outside `[lo, hi]` (or not a number), if it is.
fn range_problem(v: f64, (lo, hi): (f64, f64), what: &str) -> Option<String> {
    (!(lo..=hi).contains(&v)).then(|| {
        format!(
            "{what} {} is beyond sense: expected {} to {}",
            senloc_core::fmt::number(v),
            senloc_core::fmt::number(lo),
            senloc_core::fmt::number(hi)
        )
    })
}

/// Why a report's bearing (degrees) is beyond sense, if it is.
pub fn bearing_problem(v: f64) -> Option<String> {
    range_problem(
        v,
        (-MAX_BEARING_DEG, MAX_BEARING_DEG),
        "the bearing (degrees)",
    )
}

/// Why a report's weight is refused, if it is: 0 ("ignore this report") or within
/// [`WEIGHT_RANGE`].
pub fn weight_problem(w: f64) -> Option<String> {
    if w == 0.0 {
        None
    } else if w < 0.0 {
        Some(format!(
            "a weight must not be negative, got {} (0 ignores the report)",
            senloc_core::fmt::number(w)
        ))
    } else {
        range_problem(w, WEIGHT_RANGE, "the weight")
    }
}

/// Why a report's own sigma (degrees) is refused, if it is: above 0 and within
/// [`SIGMA_RANGE_DEG`].
pub fn sigma_problem(v: f64) -> Option<String> {
    if v > 0.0 {
        range_problem(v, SIGMA_RANGE_DEG, "sigma (degrees)")
    } else {
        Some(format!(
            "sigma (degrees) must be greater than 0, got {}",
            senloc_core::fmt::number(v)
        ))
    }
}

/// Why a report's signal-to-noise ratio is refused, if it is: above 0, up to [`MAX_SNR`].
pub fn snr_problem(v: f64) -> Option<String> {
    if v > 0.0 {
        range_problem(v, (f64::MIN_POSITIVE, MAX_SNR), "the SNR")
    } else {
        Some(format!(
            "the signal-to-noise ratio must be greater than 0, got {}",
            senloc_core::fmt::number(v)
        ))
    }
}

/// Why a sensor's or target's name (`field` says which) is refused, if it is: empty (or
/// blank) or longer than [`MAX_NAME_CHARS`]; the one name rule of the reports and track
/// readers, the station's JSON check and `station import`. Control characters are taken:
/// ids from the field are read as they are, and every edge that shows one (the table,
/// JSON, KML, plots) escapes it.
pub fn name_problem(field: &str, name: &str) -> Option<String> {
    if name.trim().is_empty() {
        Some(format!("the {field} is empty"))
    } else if name.chars().count() > MAX_NAME_CHARS {
        Some(format!(
            "the {field} is longer than {MAX_NAME_CHARS} characters"
        ))
    } else {
        None
    }
}

/// The name in a row's `field` column, by [`name_problem`]; `None` when the header has
/// no such column.
pub(crate) fn name_cell(row: &table::Row, field: &str) -> Result<Option<String>, InputError> {
    let problem = |v: &str| name_problem(field, v).map(|m| row.error(field, m));
    match row.text(field) {
        Ok(None) => Ok(None),
        Ok(Some(v)) => match problem(v) {
            Some(e) => Err(e),
            None => Ok(Some(v.to_string())),
        },
        // An empty cell, the one error of `text`: refused in the name rule's words.
        Err(e) => Err(problem("").unwrap_or(e)),
    }
}

/// The values of one report, as a reports CSV row or the station's JSON gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportValues {
    /// The time, where it is given in seconds (a UTC time has no range of its own).
    pub seconds: Option<f64>,
    pub bearing_deg: f64,
    pub weight: Option<f64>,
    pub sigma_deg: Option<f64>,
    pub snr: Option<f64>,
}

/// The one value rule of a report, for every front end (the reports CSV reader, the
/// station's JSON check and so `station import`): the field and reason of the first value
/// refused, in the order time, bearing, weight, sigma, snr; `None` when all are good.
pub fn report_problem(v: &ReportValues) -> Option<(&'static str, String)> {
    let time = v.seconds.and_then(crate::track::seconds_problem);
    let each = [
        ("time", time),
        ("bearing", bearing_problem(v.bearing_deg)),
        ("weight", v.weight.and_then(weight_problem)),
        ("sigma", v.sigma_deg.and_then(sigma_problem)),
        ("snr", v.snr.and_then(snr_problem)),
    ];
    each.into_iter()
        .find_map(|(field, m)| m.map(|m| (field, m)))
}

/// The cells of one report row, however it is held (a CSV line, a row of named columns):
/// what [`report_of_cells`] reads a report from.
pub(crate) trait ReportCells {
    /// The name in a `field` column, by [`name_problem`]; `None` without the column.
    fn name(&self, field: &str) -> Result<Option<String>, InputError>;
    /// The row's time (`time`).
    fn time(&self) -> Result<TimeValue, InputError>;
    /// A number that must be there.
    fn required_number(&self, field: &str) -> Result<f64, InputError>;
    /// A number whose column may be absent (an empty cell is an error).
    fn number(&self, field: &str) -> Result<Option<f64>, InputError>;
    /// A number that may be absent or empty.
    fn optional_number(&self, field: &str) -> Result<Option<f64>, InputError>;
    /// An error at this row and `field`.
    fn error(&self, field: &str, message: String) -> InputError;
    /// The row's 1-based line (or row) for messages and the report.
    fn line(&self) -> usize;
}

impl ReportCells for table::Row<'_, '_> {
    fn name(&self, field: &str) -> Result<Option<String>, InputError> {
        name_cell(self, field)
    }
    fn time(&self) -> Result<TimeValue, InputError> {
        table::Row::time(self, "time")
    }
    fn required_number(&self, field: &str) -> Result<f64, InputError> {
        table::Row::required_number(self, field)
    }
    fn number(&self, field: &str) -> Result<Option<f64>, InputError> {
        table::Row::number(self, field)
    }
    fn optional_number(&self, field: &str) -> Result<Option<f64>, InputError> {
        table::Row::optional_number(self, field)
    }
    fn error(&self, field: &str, message: String) -> InputError {
        table::Row::error(self, field, message)
    }
    fn line(&self) -> usize {
        self.line
    }
}

/// One row of a reports CSV read by the value rules: see [`report_of_cells`].
pub(crate) fn report_of_row(row: &table::Row) -> Result<TimedReport, InputError> {
    report_of_cells(row)
}

/// One report row read by the value rules ([`name_problem`], the time reader,
/// [`report_problem`]), each value checked as soon as it is read, the later ones still
/// unset: the report, or the error of its first bad field (as the station names it). The
/// one order of the checks for every reader of reports.
pub(crate) fn report_of_cells(row: &impl ReportCells) -> Result<TimedReport, InputError> {
    let sensor = row
        .name("sensor")?
        .ok_or_else(|| row.error("sensor", "the column is missing".into()))?;
    let target = row.name("target")?;
    let time = row.time()?;
    let seconds = match time {
        TimeValue::Seconds(s) => Some(s),
        TimeValue::Utc(_) => None,
    };
    let check = |v: ReportValues| match report_problem(&v) {
        Some((field, m)) => Err(row.error(field, m)),
        None => Ok(()),
    };
    let mut v = ReportValues {
        seconds,
        bearing_deg: 0.0,
        weight: None,
        sigma_deg: None,
        snr: None,
    };
    check(v)?;
    v.bearing_deg = row.required_number("bearing")?;
    check(v)?;
    v.weight = row.number("weight")?;
    check(v)?;
    // An empty sigma or snr is a report that gives none, as the writer writes it and
    // as the station takes a report without one beside others with one.
    v.sigma_deg = row.optional_number("sigma")?;
    check(v)?;
    v.snr = row.optional_number("snr")?;
    check(v)?;
    Ok(TimedReport {
        row: ReportRow {
            sensor,
            target,
            time: seconds.unwrap_or(0.0),
            bearing_deg: v.bearing_deg,
            weight: v.weight.unwrap_or(1.0),
            sigma_deg: v.sigma_deg,
            snr: v.snr,
            line: row.line(),
        },
        time,
    })
}

/// [`read_reports_all`] on the text of a file.
pub fn parse_reports_all(
    text: &str,
    path: &Path,
) -> Result<(Vec<TimedReport>, Vec<BadRow>), InputError> {
    parse_reports_all_in_zone(text, path, None)
}

/// [`parse_reports_all`], with the zone of times that give no UTC offset.
pub fn parse_reports_all_in_zone(
    text: &str,
    path: &Path,
    zone: Option<crate::time::Zone>,
) -> Result<(Vec<TimedReport>, Vec<BadRow>), InputError> {
    let t = table::parse_table(text, path, REPORT_COLUMNS, "reports")?.with_zone(zone);
    let (rows, mut bad) = t.map_rows_all("sensor", report_of_row)?;
    // One kind of time per file: the first good row's kind rules.
    let first = rows.first().map(|r| (r.time.kind(), r.row.line));
    let mut out = Vec::with_capacity(rows.len());
    let mut mixed = Vec::new();
    for r in rows {
        if let Some((kind, at)) = first {
            if r.time.kind() != kind {
                mixed.push(mixed_time(
                    &t,
                    r.row.line,
                    &r.row.sensor,
                    r.time.kind(),
                    (kind, at),
                ));
                continue;
            }
        }
        out.push(r);
    }
    if !mixed.is_empty() {
        bad.extend(mixed);
        bad.sort_by_key(|b| b.line);
    }
    Ok((out, bad))
}

/// Why a time of kind `kind` is refused where the first good row, at `first.1` (a `place`,
/// `line` or `row`), gives times of kind `first.0`.
pub(crate) fn mixed_time_message(
    kind: crate::time::TimeKind,
    first: (crate::time::TimeKind, usize),
    place: &str,
) -> String {
    format!(
        "this time is {} but {place} {} gives {}: the times of one file must all be of one \
         kind",
        kind.describe(),
        first.1,
        first.0.describe()
    )
}

/// The bad row of a report at `line` of sensor `sensor` whose time is of kind `kind`
/// where the file's first good row, at line `first.1`, gives times of kind `first.0`.
pub(crate) fn mixed_time(
    t: &table::Table,
    line: usize,
    sensor: &str,
    kind: crate::time::TimeKind,
    first: (crate::time::TimeKind, usize),
) -> BadRow {
    let error = t.error_at(line, "time", mixed_time_message(kind, first, "line"));
    BadRow {
        line,
        owner: Some(sensor.to_string()),
        text: String::new(),
        error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<ReportRow>, InputError> {
        parse_reports(text, Path::new("r.csv"))
    }

    fn err(text: &str) -> InputError {
        match parse(text) {
            Ok(rows) => panic!("expected an error, got {rows:?}"),
            Err(e) => e,
        }
    }

    fn located(e: &InputError, line: usize, field: &str) {
        assert_eq!(e.line, Some(line), "{e}");
        assert_eq!(e.field.as_deref(), Some(field), "{e}");
        let shown = e.to_string();
        assert!(
            shown.starts_with(&format!("r.csv:{line}: field '{field}': ")),
            "{shown}"
        );
    }

    #[test]
    fn columns_in_any_order_with_spaces_and_case() {
        let rows = parse(
            " Weight , BEARING,time ,  Sensor,target\n 2 , 10.5 , 3, s1 , a\n0.5,-20,4,s2,b\n",
        )
        .unwrap();
        assert_eq!(
            rows,
            vec![
                ReportRow {
                    sensor: "s1".into(),
                    target: Some("a".into()),
                    time: 3.0,
                    bearing_deg: 10.5,
                    weight: 2.0,
                    sigma_deg: None,
                    snr: None,
                    line: 2,
                },
                ReportRow {
                    sensor: "s2".into(),
                    target: Some("b".into()),
                    time: 4.0,
                    bearing_deg: -20.0,
                    weight: 0.5,
                    sigma_deg: None,
                    snr: None,
                    line: 3,
                },
            ]
        );
    }

    #[test]
    fn defaults_for_target_and_weight() {
        let rows = parse("sensor,time,bearing\ns,1,2\n").unwrap();
        assert_eq!(rows[0].target, None);
        assert_eq!(rows[0].weight, 1.0);
    }

    #[test]
    fn byte_order_mark_and_crlf() {
        let rows = parse("\u{feff}sensor,time,bearing\r\ns,1,2\r\ns,2,3\r\n").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].line, 3);
    }

    #[test]
    fn line_numbers_count_blank_lines_and_line_ends() {
        let rows = parse("sensor,time,bearing\n\ns,1,2\n\n\ns,2,3\n").unwrap();
        assert_eq!((rows[0].line, rows[1].line), (3, 6));
        let rows = parse("\r\n\r\nsensor,time,bearing\r\n\r\ns,1,2\r\n").unwrap();
        assert_eq!(rows[0].line, 5);
        let rows = parse("sensor,time,bearing\rs,1,2\rs,2,3\r").unwrap();
        assert_eq!(rows[1].line, 3);
        let rows = parse("sensor,time,bearing\n\"a\nb\",1,2\ns,2,3\n").unwrap();
        assert_eq!((rows[0].line, rows[1].line), (2, 4));
        let e = err("sensor,time,bearing\r\n\r\ns,1\r\n");
        assert_eq!(e.line, Some(3), "{e}");
        let e = err("\r\nsensor,time,bering\r\ns,1,2\r\n");
        assert_eq!(e.line, Some(2), "{e}");
    }

    #[test]
    fn missing_required_column_with_suggestion() {
        let e = err("sensor,time,bering\ns,1,2\n");
        located(&e, 1, "bearing");
        assert_eq!(
            e.message,
            "missing column 'bearing' (found: sensor, time, bering; did you mean 'bering' for \
             'bearing'?)"
        );
    }

    #[test]
    fn missing_column_without_suggestion() {
        let e = err("sensor,bearing\ns,2\n");
        located(&e, 1, "time");
        assert_eq!(e.message, "missing column 'time' (found: sensor, bearing)");
    }

    #[test]
    fn several_missing_columns() {
        let e = err("sensor\ns\n");
        located(&e, 1, "time");
        assert!(
            e.message.starts_with("missing columns 'time', 'bearing'"),
            "{e}"
        );
    }

    #[test]
    fn semicolon_separated_file_is_explained() {
        let e = err("sensor;time;bearing\ns;1;2\n");
        assert!(e.message.contains("separate columns by ';'"), "{e}");
    }

    #[test]
    fn misspelled_optional_column() {
        let e = err("sensor,time,bearing,Wieght\ns,1,2,1\n");
        located(&e, 1, "Wieght");
        assert_eq!(
            e.message,
            "column 'Wieght' is not one senloc reads (did you mean 'weight'?); known columns: \
             sensor, time, bearing, target, weight, sigma, snr"
        );
    }

    #[test]
    fn sigma_column_in_degrees_must_be_positive() {
        let rows = parse("sensor,time,bearing,sigma\ns,1,2,0.5\n").unwrap();
        assert_eq!(rows[0].sigma_deg, Some(0.5));
        let e = err("sensor,time,bearing,sigma\ns,1,2,0.5\ns,2,2,0\n");
        located(&e, 3, "sigma");
        let e = err("sensor,time,bearing,sigma\ns,1,2,nan\n");
        located(&e, 2, "sigma");
        assert!(
            parse("sensor,time,bearing\ns,1,2\n").unwrap()[0]
                .sigma_deg
                .is_none()
        );
    }

    #[test]
    fn an_empty_sigma_or_snr_is_none_beside_given_ones() {
        let rows = parse("sensor,time,bearing,sigma,snr\ns,1,2,0.5,\ns,2,3,,12\n").unwrap();
        let got: Vec<_> = rows.iter().map(|r| (r.sigma_deg, r.snr)).collect();
        assert_eq!(got, vec![(Some(0.5), None), (None, Some(12.0))]);
    }

    #[test]
    fn names_are_not_empty_nor_longer_than_the_limit() {
        let at = "é".repeat(MAX_NAME_CHARS);
        let rows = parse(&format!(
            "sensor,time,bearing,target\n{at},1,2,\"a,\"\"b\"\"\"\n"
        ))
        .unwrap();
        assert_eq!(
            (rows[0].sensor.as_str(), rows[0].target.as_deref()),
            (at.as_str(), Some("a,\"b\""))
        );
        let e = err(&format!("sensor,time,bearing\n{at}x,1,2\n"));
        located(&e, 2, "sensor");
        assert_eq!(e.message, "the sensor is longer than 256 characters");
        let e = err("sensor,time,bearing,target\ns,1,2,  \n");
        located(&e, 2, "target");
        assert_eq!(e.message, "the target is empty");
        let e = err("sensor,time,bearing\n\"\",1,2\n");
        assert_eq!(e.message, "the sensor is empty");
        // Control characters are ids as the field gave them: the edges escape them.
        assert_eq!(
            parse("sensor,time,bearing\na\u{1b}b,1,2\n").unwrap()[0].sensor,
            "a\u{1b}b"
        );
    }

    #[test]
    fn unknown_column_without_suggestion() {
        let e = err("sensor,time,bearing,colour\ns,1,2,red\n");
        located(&e, 1, "colour");
        assert_eq!(
            e.message,
            "column 'colour' is not one senloc reads; known columns: sensor, time, bearing, \
             target, weight, sigma, snr"
        );
    }

    #[test]
    fn unnamed_column() {
        let e = err("sensor,time,bearing,\ns,1,2,\n");
        assert_eq!(e.line, Some(1));
        assert!(
            e.message.contains("column 4 of the header has no name"),
            "{e}"
        );
    }

    #[test]
    fn duplicate_column() {
        let e = err("sensor,time,bearing,Time\ns,1,2,3\n");
        located(&e, 1, "time");
        assert_eq!(e.message, "column 'time' appears twice (columns 2 and 4)");
    }

    #[test]
    fn non_numeric_value() {
        let e = err("sensor,time,bearing\ns,1,2\ns,2,abc\n");
        located(&e, 3, "bearing");
        assert_eq!(e.message, "'abc' is not a number");
    }

    #[test]
    fn non_finite_values() {
        for bad in ["NaN", "inf", "-infinity"] {
            let e = err(&format!("sensor,time,bearing\ns,{bad},2\n"));
            located(&e, 2, "time");
            assert_eq!(e.message, format!("'{bad}' is not a finite number"));
        }
    }

    #[test]
    fn empty_values() {
        let e = err("sensor,time,bearing,weight\ns,1,2,1\ns,2,,1\n");
        located(&e, 3, "bearing");
        assert_eq!(e.message, "the value is empty");
        let e = err("sensor,time,bearing\n  ,1,2\n");
        located(&e, 2, "sensor");
        let e = err("sensor,time,bearing,target\ns,1,2,\n");
        located(&e, 2, "target");
    }

    #[test]
    fn weight_zero_ignores_and_negative_is_an_error() {
        let rows = parse("sensor,time,bearing,weight\ns,1,2,0\n").unwrap();
        assert_eq!(rows[0].weight, 0.0);
        let e = err("sensor,time,bearing,weight\ns,1,2,1\ns,2,2,-0.5\n");
        located(&e, 3, "weight");
        assert_eq!(
            e.message,
            "a weight must not be negative, got -0.5 (0 ignores the report)"
        );
        let e = err("sensor,time,bearing,weight\ns,1,2,1e300\n");
        located(&e, 2, "weight");
        assert_eq!(
            e.message,
            "the weight 1e300 is beyond sense: expected 1e-9 to 1e9"
        );
    }

    #[test]
    fn absurd_values_are_bad_rows_named_by_field() {
        let e = err("sensor,time,bearing\ns,1,1e308\n");
        located(&e, 2, "bearing");
        assert_eq!(
            e.message,
            "the bearing (degrees) 1e308 is beyond sense: expected -720 to 720"
        );
        let e = err("sensor,time,bearing\ns,1e308,2\n");
        located(&e, 2, "time");
        let e = err("sensor,time,bearing,sigma\ns,1,2,1e-300\n");
        located(&e, 2, "sigma");
        let e = err("sensor,time,bearing,snr\ns,1,2,-3\n");
        located(&e, 2, "snr");
        let rows = parse("sensor,time,bearing,snr\ns,1,2,12.5\n").unwrap();
        assert_eq!(rows[0].snr, Some(12.5));
    }

    #[test]
    fn every_bad_row_in_one_pass_with_its_sensor() {
        let mut text = String::from("# a comment before the header\nsensor,time,bearing\n");
        for i in 0..1000 {
            text.push_str(&format!("s{},{i},{}\n", i % 3, i % 360));
        }
        text.push_str("s1,1001,2 63\n# a comment\ns2,1002,NaN\nhello there\ns0,1003,5\n");
        let (rows, bad) = parse_reports_all(&text, Path::new("r.csv")).unwrap();
        assert_eq!(rows.len(), 1001);
        let lines: Vec<usize> = bad.iter().map(|b| b.line).collect();
        assert_eq!(lines, vec![1003, 1005, 1006]);
        assert_eq!(bad[0].owner.as_deref(), Some("s1"));
        assert_eq!(bad[0].error.field.as_deref(), Some("bearing"));
        assert_eq!(bad[0].text, "s1,1001,2 63");
        assert_eq!(bad[1].error.message, "'NaN' is not a finite number");
        assert_eq!(bad[2].owner, None);
        assert_eq!(
            bad[2].error.message,
            "this row has 1 fields but the header has 3"
        );
    }

    #[test]
    fn wrong_field_count() {
        let e = err("sensor,time,bearing\ns,1,2\ns,2\n");
        assert_eq!(e.line, Some(3), "{e}");
        assert_eq!(e.message, "this row has 2 fields but the header has 3");
        let e = err("sensor,time,bearing\ns,1,2,7\n");
        assert_eq!(e.line, Some(2), "{e}");
    }

    #[test]
    fn empty_file_and_header_only() {
        for text in ["", "\n\n"] {
            let e = err(text);
            assert!(e.message.contains("empty"), "{e}");
            assert!(e.message.contains("reports"), "{e}");
        }
        let e = err("sensor,time,bearing\n");
        assert_eq!(
            e.message,
            "no reports: the file has a header but no data rows"
        );
    }

    #[test]
    fn quoted_values() {
        let rows = parse("sensor,time,bearing\n\"north, hill\",1,\" 2 \"\n").unwrap();
        assert_eq!(rows[0].sensor, "north, hill");
        assert_eq!(rows[0].bearing_deg, 2.0);
    }

    #[test]
    fn rfc3339_times_and_one_kind_per_file() {
        let p = Path::new("r.csv");
        let rows =
            parse_reports_timed("sensor,time,bearing\ns,2024-05-14T09:30:07.5Z,2\n", p).unwrap();
        assert!(matches!(rows[0].time, TimeValue::Utc(_)));
        let e = parse_reports_timed(
            "sensor,time,bearing\ns,2024-05-14T09:30:07.5Z,2\ns,12,3\n",
            p,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.csv:3: field 'time': this time is seconds but line 2 gives UTC times (RFC 3339): \
             the times of one file must all be of one kind"
        );
        let e = err("sensor,time,bearing\ns,2024-05-14T09:30:07.5Z,2\n");
        located(&e, 2, "time");
        let e = err("sensor,time,bearing\ns,yesterday,2\n");
        located(&e, 2, "time");
        assert!(
            e.message
                .starts_with("'yesterday' is neither a number of seconds nor an RFC 3339 time"),
            "{e}"
        );
    }
}
