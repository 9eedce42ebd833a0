//! The reports CSV: one bearing report per row, as the sensors gave them.

use std::path::Path;

use crate::error::InputError;
use crate::table::{self, Column};
use crate::time::TimeValue;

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
    /// Greater than 0; 1 when the file has no `weight` column.
    pub weight: f64,
    /// The report's own bearing noise (degrees, greater than 0), when the file has a
    /// `sigma` column.
    pub sigma_deg: Option<f64>,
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

/// Reads a reports CSV file whose times are seconds.
pub fn read_reports(path: &Path) -> Result<Vec<ReportRow>, InputError> {
    parse_reports(&crate::text::read_text(path)?, path)
}

/// Parses the text of a reports CSV whose times are seconds; `path` is only used in
/// messages. Reports with RFC 3339 times need the data set's epoch: [`crate::input::load`].
pub fn parse_reports(text: &str, path: &Path) -> Result<Vec<ReportRow>, InputError> {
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

/// Parses the text of a reports CSV whose times are seconds or RFC 3339.
pub fn parse_reports_timed(text: &str, path: &Path) -> Result<Vec<TimedReport>, InputError> {
    let t = table::parse_table(text, path, REPORT_COLUMNS, "reports")?;
    let rows = t.map_rows(|row| {
        let sensor = row.required_text("sensor")?.to_string();
        let target = row.text("target")?.map(str::to_string);
        let time = row.time("time")?;
        let bearing_deg = row.required_number("bearing")?;
        let weight = match row.number("weight")? {
            None => 1.0,
            Some(w) if w > 0.0 => w,
            Some(w) => {
                return Err(row.error("weight", format!("weight must be greater than 0, got {w}")));
            }
        };
        let sigma_deg = match row.number("sigma")? {
            None => None,
            Some(v) if v > 0.0 => Some(v),
            Some(v) => {
                return Err(row.error(
                    "sigma",
                    format!("sigma (degrees) must be greater than 0, got {v}"),
                ));
            }
        };
        let seconds = match time {
            TimeValue::Seconds(s) => s,
            TimeValue::Utc(_) => 0.0,
        };
        Ok(TimedReport {
            row: ReportRow {
                sensor,
                target,
                time: seconds,
                bearing_deg,
                weight,
                sigma_deg,
                line: row.line,
            },
            time,
        })
    })?;
    let first = rows.first().map(|r| (r.time.kind(), r.row.line));
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        if let Some((kind, at)) = first {
            if r.time.kind() != kind {
                return Err(t.error_at(
                    r.row.line,
                    "time",
                    format!(
                        "this time is {} but line {at} gives {}: the times of one file must \
                         all be of one kind",
                        r.time.kind().describe(),
                        kind.describe()
                    ),
                ));
            }
        }
        out.push(r);
    }
    Ok(out)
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
                    line: 2,
                },
                ReportRow {
                    sensor: "s2".into(),
                    target: Some("b".into()),
                    time: 4.0,
                    bearing_deg: -20.0,
                    weight: 0.5,
                    sigma_deg: None,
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
             sensor, time, bearing, target, weight, sigma"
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
    fn unknown_column_without_suggestion() {
        let e = err("sensor,time,bearing,colour\ns,1,2,red\n");
        located(&e, 1, "colour");
        assert_eq!(
            e.message,
            "column 'colour' is not one senloc reads; known columns: sensor, time, bearing, \
             target, weight, sigma"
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
    fn weight_must_be_positive() {
        let e = err("sensor,time,bearing,weight\ns,1,2,0\n");
        located(&e, 2, "weight");
        assert_eq!(e.message, "weight must be greater than 0, got 0");
        let e = err("sensor,time,bearing,weight\ns,1,2,1\ns,2,2,-0.5\n");
        located(&e, 3, "weight");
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
