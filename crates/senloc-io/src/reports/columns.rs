//! Reports and tracks as named columns (a data frame's, an Arrow table's, a dict of arrays')
//! instead of a CSV file: the same header rule (names, aliases, case), the same value rules
//! with the same messages, every bad row found in one pass, and the same join
//! ([`crate::input::load_columns`]).
//!
//! A message names the table (`reports`, or the track's name) where a file's path would
//! stand, the 1-based row where the line would (row 1 is the first row: there is no
//! header line), and the column as the caller named it. A number column is borrowed as it
//! is (`f64` or `i64`); a missing value (NaN, or `None` in a text column) is an empty cell.

use std::path::Path;

use crate::badrows::{BadRow, BadRows};
use crate::error::{InputError, show_value};
use crate::input::LoadError;
use crate::observations::{self, OBSERVATION_COLUMNS, Observations};
use crate::reports::{REPORT_COLUMNS, ReportCells, TimedReport, name_problem, report_of_cells};
use crate::table::{self, Column};
use crate::time::{TimeValue, Zone};
use crate::track::csv::{GEO_TRACK_COLUMNS, TRACK_COLUMNS, group_samples};
use crate::track::{RawSample, SamplePos, TrackFile, TrackFormat};

/// The values of one column.
#[derive(Debug, Clone, Copy)]
pub enum Values<'a> {
    /// Numbers; NaN is a missing value.
    F64(&'a [f64]),
    /// Whole numbers.
    I64(&'a [i64]),
    /// Text (names, RFC 3339 times); `None` is a missing value.
    Text(&'a [Option<String>]),
    /// Text as codes into its distinct values (a pandas categorical, an Arrow dictionary):
    /// a code outside `names` (-1) is a missing value.
    Coded {
        codes: &'a [i64],
        names: &'a [Option<String>],
    },
}

impl Values<'_> {
    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::Text(v) => v.len(),
            Values::Coded { codes, .. } => codes.len(),
        }
    }
}

/// One named column.
#[derive(Debug, Clone, Copy)]
pub struct NamedColumn<'a> {
    /// The name as the caller gives it (matched like a file's header cell).
    pub name: &'a str,
    pub values: Values<'a>,
}

/// A table of named columns of one length.
#[derive(Debug, Clone)]
pub struct ColumnTable<'a> {
    /// What messages call the table where a file's path would stand (`reports`; a track's
    /// name, which names its target as a file's name does).
    pub name: String,
    pub columns: Vec<NamedColumn<'a>>,
}

/// A cell of a column.
enum Cell<'a> {
    Empty,
    Number(f64),
    Whole(i64),
    Text(&'a str),
}

/// The table with its columns matched against the known ones.
struct Matched<'t, 'a> {
    table: &'t ColumnTable<'a>,
    known: &'static [Column],
    positions: Vec<Option<usize>>,
    rows: usize,
}

impl<'t, 'a> Matched<'t, 'a> {
    fn new(table: &'t ColumnTable<'a>, known: &'static [Column]) -> Result<Self, InputError> {
        let path = Path::new(&table.name);
        let header: Vec<String> = table
            .columns
            .iter()
            .map(|c| c.name.trim().to_string())
            .collect();
        let positions = table::match_header(&header, known, path, 0).map_err(|mut e| {
            // Named columns have no header line.
            e.line = None;
            e
        })?;
        let rows = table.columns.first().map_or(0, |c| c.values.len());
        if let Some(c) = table.columns.iter().find(|c| c.values.len() != rows) {
            return Err(InputError::new(
                path,
                format!(
                    "column '{}' has {} rows but column '{}' has {rows}: the columns of a \
                     table must be of one length",
                    c.name,
                    c.values.len(),
                    table.columns.first().map_or("", |c| c.name)
                ),
            )
            .with_field(c.name));
        }
        Ok(Matched {
            table,
            known,
            positions,
            rows,
        })
    }

    fn path(&self) -> &Path {
        Path::new(&self.table.name)
    }

    fn column(&self, name: &str) -> Option<&NamedColumn<'a>> {
        let i = self.known.iter().position(|c| c.name == name)?;
        let p = self.positions.get(i).copied().flatten()?;
        self.table.columns.get(p)
    }

    fn has(&self, name: &str) -> bool {
        self.column(name).is_some()
    }

    /// The column's name as the caller spelled it.
    fn shown<'s>(&'s self, name: &'s str) -> &'s str {
        self.column(name).map_or(name, |c| c.name.trim())
    }

    fn error(&self, row: usize, field: &str, m: impl Into<String>) -> InputError {
        InputError::at(self.path(), row + 1, self.shown(field), m)
    }

    /// The cell at `row` of column `name`; `None` when the table has no such column.
    fn cell(&self, name: &str, row: usize) -> Option<Cell<'a>> {
        let c = self.column(name)?;
        Some(match c.values {
            Values::F64(v) => match v.get(row) {
                Some(x) if !x.is_nan() => Cell::Number(*x),
                _ => Cell::Empty,
            },
            Values::I64(v) => v.get(row).map_or(Cell::Empty, |x| Cell::Whole(*x)),
            Values::Text(v) => match v.get(row).and_then(Option::as_deref) {
                Some(t) if !t.trim().is_empty() => Cell::Text(t.trim()),
                _ => Cell::Empty,
            },
            Values::Coded { codes, names } => {
                let name = codes
                    .get(row)
                    .and_then(|&c| usize::try_from(c).ok())
                    .and_then(|c| names.get(c))
                    .and_then(Option::as_deref);
                match name {
                    Some(t) if !t.trim().is_empty() => Cell::Text(t.trim()),
                    _ => Cell::Empty,
                }
            }
        })
    }

    /// A name (sensor, target) by [`name_problem`]; `None` when there is no such column.
    fn name(&self, field: &str, row: usize) -> Result<Option<String>, InputError> {
        let text = match self.cell(field, row) {
            None => return Ok(None),
            Some(Cell::Empty) => String::new(),
            Some(Cell::Text(t)) => t.to_string(),
            Some(Cell::Whole(i)) => i.to_string(),
            Some(Cell::Number(x)) => x.to_string(),
        };
        match name_problem(field, &text) {
            Some(m) => Err(self.error(row, field, m)),
            None => Ok(Some(text)),
        }
    }

    /// A finite number as a number cell gives it; `None` when there is no such column or,
    /// `optional`, the cell is empty.
    fn number(&self, name: &str, row: usize, optional: bool) -> Result<Option<f64>, InputError> {
        match self.cell(name, row) {
            None => Ok(None),
            Some(Cell::Empty) if optional => Ok(None),
            Some(Cell::Empty) => Err(self.error(row, name, "the value is empty")),
            #[allow(clippy::cast_precision_loss)]
            Some(Cell::Whole(i)) => Ok(Some(i as f64)),
            Some(Cell::Number(x)) if x.is_finite() => Ok(Some(x)),
            Some(Cell::Number(x)) => Err(self.error(
                row,
                name,
                format!("{} is not a finite number", show_value(&x.to_string())),
            )),
            Some(Cell::Text(t)) => match table::decimal(t) {
                Some(x) if x.is_finite() => Ok(Some(x)),
                Some(_) => Err(self.error(
                    row,
                    name,
                    format!("{} is not a finite number", show_value(t)),
                )),
                None => Err(self.error(row, name, format!("{} is not a number", show_value(t)))),
            },
        }
    }

    fn required_number(&self, name: &str, row: usize) -> Result<f64, InputError> {
        self.number(name, row, false)?
            .ok_or_else(|| self.error(row, name, "the column is missing"))
    }

    /// A time: seconds from a number cell, seconds or RFC 3339 from a text cell.
    fn time(&self, name: &str, row: usize, zone: Option<Zone>) -> Result<TimeValue, InputError> {
        match self.cell(name, row) {
            None => Err(self.error(row, name, "the column is missing")),
            Some(Cell::Text(t)) => table::time_cell(t, zone, |m| self.error(row, name, m)),
            Some(_) => self.required_number(name, row).map(TimeValue::Seconds),
        }
    }

    /// Text that must be there: a text cell, or a number cell as its digits.
    fn required_text(&self, name: &str, row: usize) -> Result<String, InputError> {
        match self.cell(name, row) {
            None => Err(self.error(row, name, "the column is missing")),
            Some(Cell::Empty) => Err(self.error(row, name, "the value is empty")),
            Some(Cell::Text(t)) => Ok(t.to_string()),
            Some(Cell::Whole(i)) => Ok(i.to_string()),
            Some(Cell::Number(x)) => Ok(x.to_string()),
        }
    }

    /// The row as a rejects file shows it: its cells joined by commas.
    fn row_text(&self, row: usize) -> String {
        let cells: Vec<String> = self
            .table
            .columns
            .iter()
            .map(|c| match c.values {
                Values::F64(v) => v.get(row).map_or(String::new(), |x| {
                    if x.is_nan() {
                        String::new()
                    } else {
                        x.to_string()
                    }
                }),
                Values::I64(v) => v.get(row).map_or(String::new(), i64::to_string),
                Values::Text(v) => v.get(row).cloned().flatten().unwrap_or_default(),
                Values::Coded { codes, names } => codes
                    .get(row)
                    .and_then(|&c| usize::try_from(c).ok())
                    .and_then(|c| names.get(c))
                    .cloned()
                    .flatten()
                    .unwrap_or_default(),
            })
            .collect();
        cells.join(",")
    }
}

/// Every report of a table of named columns ([`REPORT_COLUMNS`] and their aliases) read by
/// the reports file's value rules ([`name_problem`], the time reader,
/// [`crate::reports::report_problem`]), with every bad row; the first good row's kind of
/// time rules the table.
pub fn read_report_columns(
    table: &ColumnTable<'_>,
    zone: Option<Zone>,
) -> Result<(Vec<TimedReport>, Vec<BadRow>), InputError> {
    let m = Matched::new(table, REPORT_COLUMNS)?;
    if m.rows == 0 {
        return Err(InputError::new(
            m.path(),
            "no reports: the table has no rows",
        ));
    }
    let mut out: Vec<TimedReport> = Vec::with_capacity(m.rows);
    let mut bad = Vec::new();
    let mut first: Option<(crate::time::TimeKind, usize)> = None;
    for row in 0..m.rows {
        // The sensor a bad row is counted against, read only for a bad row.
        let owner = || m.name("sensor", row).ok().flatten();
        match report_of(&m, row, zone) {
            Ok(r) => {
                let kind = r.time.kind();
                match first {
                    Some((k, at)) if k != kind => {
                        let message = crate::reports::mixed_time_message(kind, (k, at), "row");
                        bad.push(BadRow {
                            line: row + 1,
                            owner: Some(r.row.sensor),
                            text: m.row_text(row),
                            error: m.error(row, "time", message),
                        });
                    }
                    Some(_) => out.push(r),
                    None => {
                        first = Some((kind, row + 1));
                        out.push(r);
                    }
                }
            }
            Err(error) => bad.push(BadRow {
                line: row + 1,
                owner: owner(),
                text: m.row_text(row),
                error,
            }),
        }
    }
    Ok((out, bad))
}

/// One row of a table of reports as [`ReportCells`], for [`report_of_cells`]: the file
/// reader's checks in its order.
struct ColumnRow<'m, 't, 'a> {
    m: &'m Matched<'t, 'a>,
    row: usize,
    zone: Option<Zone>,
}

impl ReportCells for ColumnRow<'_, '_, '_> {
    fn name(&self, field: &str) -> Result<Option<String>, InputError> {
        self.m.name(field, self.row)
    }
    fn time(&self) -> Result<TimeValue, InputError> {
        self.m.time("time", self.row, self.zone)
    }
    fn required_number(&self, field: &str) -> Result<f64, InputError> {
        self.m.required_number(field, self.row)
    }
    fn number(&self, field: &str) -> Result<Option<f64>, InputError> {
        self.m.number(field, self.row, false)
    }
    fn optional_number(&self, field: &str) -> Result<Option<f64>, InputError> {
        self.m.number(field, self.row, true)
    }
    fn error(&self, field: &str, message: String) -> InputError {
        self.m.error(self.row, field, message)
    }
    fn line(&self) -> usize {
        self.row + 1
    }
}

/// One report of the table, checked value by value in the file reader's order: the first
/// bad field is the one named.
fn report_of(
    m: &Matched<'_, '_>,
    row: usize,
    zone: Option<Zone>,
) -> Result<TimedReport, InputError> {
    report_of_cells(&ColumnRow { m, row, zone })
}

/// Station bearings as a table of named columns ([`OBSERVATION_COLUMNS`] and their
/// aliases: `group`, `x`, `y` or `lat`, `lon`, `bearing`, optional `station`), by the
/// observations file's rules ([`crate::observations`]: the same header rule, the same
/// value checks in the same order, every bad row found), grouped in order of first
/// appearance.
pub fn read_observation_columns(table: &ColumnTable<'_>) -> Result<Observations, LoadError> {
    let m = Matched::new(table, OBSERVATION_COLUMNS)?;
    if m.rows == 0 {
        return Err(LoadError::Input(InputError::new(
            m.path(),
            "no observations: the table has no rows",
        )));
    }
    let geodetic = observations::positions_kind(
        |c| m.has(c),
        |field, message| InputError::new(m.path(), message).with_field(field),
    )?;
    let with_names = m.has("station");
    let mut rows = Vec::with_capacity(m.rows);
    let mut bad = Vec::new();
    for row in 0..m.rows {
        match observations::row_of(&ObservationRow { m: &m, row }, geodetic, with_names) {
            Ok(r) => rows.push(r),
            Err(error) => bad.push(BadRow {
                line: row + 1,
                owner: m.required_text("group", row).ok(),
                text: m.row_text(row),
                error,
            }),
        }
    }
    if !bad.is_empty() {
        return Err(LoadError::BadRows(BadRows {
            file: m.path().to_path_buf(),
            rows: bad,
            good: rows.len(),
        }));
    }
    Ok(Observations {
        geodetic,
        groups: observations::group_rows(rows, geodetic),
    })
}

/// One row of a table of observations as [`observations::ObservationCells`].
struct ObservationRow<'m, 't, 'a> {
    m: &'m Matched<'t, 'a>,
    row: usize,
}

impl observations::ObservationCells for ObservationRow<'_, '_, '_> {
    fn required_text(&self, field: &str) -> Result<String, InputError> {
        self.m.required_text(field, self.row)
    }
    fn required_number(&self, field: &str) -> Result<f64, InputError> {
        self.m.required_number(field, self.row)
    }
    fn error(&self, field: &str, message: String) -> InputError {
        self.m.error(self.row, field, message)
    }
    fn line(&self) -> usize {
        self.row + 1
    }
}

/// A track as a table of named columns: `time`, `x`, `y` (optional `z`) in local metres or
/// `time`, `lat`, `lon` (optional `alt`) in WGS84, optional `target` and `hdop`, by the
/// track CSV's rules ([`crate::track::sample_problem`], [`crate::track::hdop_problem`],
/// the order and interval checks); its name names its target as a file's does.
pub fn read_track_columns(
    table: &ColumnTable<'_>,
    zone: Option<Zone>,
) -> Result<TrackFile, InputError> {
    let geodetic = table.columns.iter().any(|c| {
        let n = c.name.trim().to_lowercase();
        n == "lat" || n == "lon"
    });
    let known = if geodetic {
        GEO_TRACK_COLUMNS
    } else {
        TRACK_COLUMNS
    };
    let m = Matched::new(table, known)?;
    if m.rows == 0 {
        return Err(InputError::new(
            m.path(),
            "no track samples: the table has no rows",
        ));
    }
    let mut rows = Vec::with_capacity(m.rows);
    let mut bad_hdops = crate::track::BadHdops::default();
    for row in 0..m.rows {
        let time = m.time("time", row, zone)?;
        let pos = if geodetic {
            SamplePos::Geodetic {
                lat: m.required_number("lat", row)?,
                lon: m.required_number("lon", row)?,
                alt: m.number("alt", row, true)?,
            }
        } else {
            SamplePos::Local {
                x: m.required_number("x", row)?,
                y: m.required_number("y", row)?,
                z: m.number("z", row, false)?.unwrap_or(0.0),
            }
        };
        let seconds = match time {
            TimeValue::Seconds(s) => Some(s),
            TimeValue::Utc(_) => None,
        };
        if let Some((field, message)) = crate::track::sample_problem(seconds, &pos, None) {
            return Err(m.error(row, field, message));
        }
        let id = m.name("target", row)?;
        // The HDOP's own rule reads its text, as a file's cell (every bad one counted).
        let hdop_text = match m.cell("hdop", row) {
            None | Some(Cell::Empty) => None,
            Some(Cell::Text(t)) => Some(t.to_string()),
            Some(Cell::Number(x)) => Some(x.to_string()),
            Some(Cell::Whole(i)) => Some(i.to_string()),
        };
        let hdop = hdop_text
            .and_then(|h| bad_hdops.read(&h, row + 1, |message| m.error(row, "hdop", message)));
        rows.push((
            row + 1,
            id,
            RawSample {
                line: row + 1,
                time,
                pos,
                hdop,
            },
        ));
    }
    bad_hdops.finish()?;
    let tracks = group_samples(rows, m.has("target"), m.path(), |line, field, message| {
        InputError::at(m.path(), line, m.shown(field), message)
    })?;
    Ok(TrackFile {
        path: m.path().to_path_buf(),
        format: TrackFormat::Csv,
        tracks,
        notes: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: &[&str]) -> Vec<Option<String>> {
        v.iter().map(|s| Some((*s).to_string())).collect()
    }

    #[test]
    fn aliases_and_every_bad_row_with_its_row_and_column() {
        let sensors = text(&["A", "A", "", "A"]);
        let times = [1.0, 2.0, 3.0, 4.0];
        let bearings = [10.0, 800.0, 5.0, f64::NAN];
        let t = ColumnTable {
            name: "reports".into(),
            columns: vec![
                NamedColumn {
                    name: "Sensor_ID",
                    values: Values::Text(&sensors),
                },
                NamedColumn {
                    name: "time",
                    values: Values::F64(&times),
                },
                NamedColumn {
                    name: "azimuth",
                    values: Values::F64(&bearings),
                },
            ],
        };
        let (good, bad) = read_report_columns(&t, None).unwrap();
        assert_eq!(good.len(), 1);
        assert_eq!(good[0].row.bearing_deg, 10.0);
        let at: Vec<(usize, Option<&str>)> = bad
            .iter()
            .map(|b| (b.line, b.error.field.as_deref()))
            .collect();
        assert_eq!(
            at,
            [
                (2, Some("azimuth")),
                (3, Some("Sensor_ID")),
                (4, Some("azimuth"))
            ]
        );
        assert_eq!(
            bad[0].error.message,
            crate::reports::bearing_problem(800.0).unwrap()
        );
        assert_eq!(bad[2].error.message, "the value is empty");
        assert_eq!(bad[1].owner, None);
        assert_eq!(bad[2].owner.as_deref(), Some("A"));
    }

    #[test]
    fn a_missing_column_is_named_as_a_file_header_names_it() {
        let times = [1.0];
        let t = ColumnTable {
            name: "reports".into(),
            columns: vec![NamedColumn {
                name: "time",
                values: Values::F64(&times),
            }],
        };
        let e = read_report_columns(&t, None).unwrap_err();
        assert!(e.message.contains("'sensor'"), "{e}");
        assert_eq!(e.line, None);
    }

    #[test]
    fn observations_as_columns_read_as_the_file_reads_them() {
        let groups = text(&["b", "a", "b"]);
        let stations = text(&["T1", "T2", "T3"]);
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0, 2.0];
        let bearings = [90.0, 0.0, 45.0];
        let col = |name, values| NamedColumn { name, values };
        let t = ColumnTable {
            name: "observations".into(),
            columns: vec![
                col("Group", Values::Text(&groups)),
                col("station", Values::Text(&stations)),
                col("x", Values::F64(&x)),
                col("y", Values::F64(&y)),
                col("azimuth", Values::F64(&bearings)),
            ],
        };
        let got = read_observation_columns(&t).unwrap();
        let file = crate::observations::parse_observations(
            "group,station,x,y,bearing\nb,T1,0,0,90\na,T2,1,1,0\nb,T3,2,2,45\n",
            Path::new("o.csv"),
        )
        .unwrap();
        assert_eq!(got.geodetic, file.geodetic);
        assert_eq!(got.groups.len(), file.groups.len());
        for (g, f) in got.groups.iter().zip(&file.groups) {
            assert_eq!(
                (&g.group, &g.bearings, &g.stations),
                (&f.group, &f.bearings, &f.stations)
            );
            // A file's line counts its header; a table's row does not.
            let lines: Vec<usize> = f.lines.iter().map(|l| l - 1).collect();
            assert_eq!(g.lines, lines);
        }
        // Every bad row, with the file reader's message and the caller's column name.
        let bad = [800.0, 0.0, f64::NAN];
        let t = ColumnTable {
            name: "observations".into(),
            columns: vec![
                col("group", Values::Text(&groups)),
                col("x", Values::F64(&x)),
                col("y", Values::F64(&y)),
                col("azimuth", Values::F64(&bad)),
            ],
        };
        let LoadError::BadRows(b) = read_observation_columns(&t).unwrap_err() else {
            panic!("expected bad rows")
        };
        let at: Vec<(usize, Option<&str>)> = b
            .rows
            .iter()
            .map(|r| (r.line, r.error.field.as_deref()))
            .collect();
        assert_eq!(at, [(1, Some("azimuth")), (3, Some("azimuth"))]);
        assert!(b.rows[0].error.message.contains("not a bearing in degrees"));
        assert_eq!(b.rows[1].owner.as_deref(), Some("b"));
        // Both kinds of position is the file's header error.
        let t = ColumnTable {
            name: "observations".into(),
            columns: vec![
                col("group", Values::Text(&groups)),
                col("x", Values::F64(&x)),
                col("lat", Values::F64(&y)),
                col("bearing", Values::F64(&bearings)),
            ],
        };
        let LoadError::Input(e) = read_observation_columns(&t).unwrap_err() else {
            panic!("expected a header error")
        };
        assert!(e.message.contains("both as x, y and as lat, lon"), "{e}");
    }

    #[test]
    fn a_track_out_of_order_names_its_row() {
        let times = [0.0, 2.0, 1.0];
        let x = [0.0, 1.0, 2.0];
        let t = ColumnTable {
            name: "track".into(),
            columns: vec![
                NamedColumn {
                    name: "time",
                    values: Values::F64(&times),
                },
                NamedColumn {
                    name: "x",
                    values: Values::F64(&x),
                },
                NamedColumn {
                    name: "y",
                    values: Values::F64(&x),
                },
            ],
        };
        let e = read_track_columns(&t, None).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("time")));
        assert!(e.message.contains("strictly increasing"), "{e}");
    }
}
