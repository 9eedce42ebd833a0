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
use crate::reports::scan::{Block, Compact, CompactReports, NONE, Names, compact_of, compact_time};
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
/// time rules the table. The reports as the parallel compact reader (`read_report_columns_compact`) reads them.
pub fn read_report_columns(
    table: &ColumnTable<'_>,
    zone: Option<Zone>,
) -> Result<(Vec<TimedReport>, Vec<BadRow>), InputError> {
    let (c, bad) = read_report_columns_compact(table, zone)?;
    let out = c
        .rows()
        .map(|(b, r)| TimedReport {
            row: crate::reports::ReportRow {
                sensor: c.sensors.get(r.sensor).to_string(),
                target: (r.target != NONE).then(|| c.targets.get(r.target).to_string()),
                time: r.time,
                bearing_deg: r.bearing_deg,
                weight: r.weight,
                sigma_deg: r.sigma(),
                snr: r.snr(),
                line: usize::try_from(r.line).unwrap_or(usize::MAX),
            },
            time: b.time(r),
        })
        .collect();
    Ok((out, bad))
}

/// Below this many rows a table is read in one part: a thread's start costs more.
const MIN_PART_ROWS: usize = 16 * 1024;

/// How many parts the rows are cut into for each thread, at most.
const PARTS_A_THREAD: usize = 4;

/// A name column resolved once: a coded column's distinct names checked once each (`None`
/// where the name rule refuses one, or the code is a missing value), a text column read
/// a row at a time; any other kind (numbers as names) read by the one rule.
enum NameCol<'a> {
    Absent,
    Coded {
        codes: &'a [i64],
        names: Vec<Option<&'a str>>,
    },
    Text(&'a [Option<String>]),
    Other,
}

impl<'a> NameCol<'a> {
    fn of(c: Option<&NamedColumn<'a>>, field: &str) -> Self {
        let taken = |t: Option<&'a str>| {
            let t = t?.trim();
            (!t.is_empty() && name_problem(field, t).is_none()).then_some(t)
        };
        match c.map(|c| c.values) {
            None => NameCol::Absent,
            Some(Values::Coded { codes, names }) => NameCol::Coded {
                codes,
                names: names.iter().map(|n| taken(n.as_deref())).collect(),
            },
            Some(Values::Text(t)) => NameCol::Text(t),
            Some(_) => NameCol::Other,
        }
    }
}

/// A number column resolved once; text numbers (and a missing column that must be there)
/// are read by the one rule.
#[derive(Clone, Copy)]
enum NumCol<'a> {
    Absent,
    F64(&'a [f64]),
    I64(&'a [i64]),
    Other,
}

impl<'a> NumCol<'a> {
    fn of(c: Option<&NamedColumn<'a>>) -> Self {
        match c.map(|c| c.values) {
            None => NumCol::Absent,
            Some(Values::F64(v)) => NumCol::F64(v),
            Some(Values::I64(v)) => NumCol::I64(v),
            Some(_) => NumCol::Other,
        }
    }

    /// A finite number as [`Matched::number`] takes it: `Some(Some(x))`; `Some(None)` for
    /// an empty cell where `optional` (or no column); `None` where the fast path leaves
    /// the row to the one rule.
    fn at(self, row: usize, optional: bool) -> Option<Option<f64>> {
        match self {
            NumCol::Absent => Some(None),
            NumCol::F64(v) => {
                let x = *v.get(row)?;
                if x.is_nan() {
                    optional.then_some(None)
                } else {
                    x.is_finite().then_some(Some(x))
                }
            }
            #[allow(clippy::cast_precision_loss)]
            NumCol::I64(v) => v.get(row).map(|&i| Some(i as f64)),
            NumCol::Other => None,
        }
    }
}

/// The report columns resolved once, for the fast path.
struct Resolved<'a> {
    sensor: NameCol<'a>,
    target: NameCol<'a>,
    time: TimeCol<'a>,
    bearing: NumCol<'a>,
    weight: NumCol<'a>,
    sigma: NumCol<'a>,
    snr: NumCol<'a>,
}

/// The time column resolved once: numbers as seconds, text by the time reader.
enum TimeCol<'a> {
    Num(NumCol<'a>),
    Text(&'a [Option<String>]),
    Coded {
        codes: &'a [i64],
        names: &'a [Option<String>],
    },
}

/// One part's reports, their names in the part's own tables (in order of first
/// appearance), and its bad rows.
struct ColumnPart {
    rows: Vec<Compact>,
    utc: Vec<crate::time::UtcTime>,
    sensors: Names,
    targets: Names,
    bad: Vec<BadRow>,
}

/// A name the fast path took at a row, not yet interned.
#[derive(Clone, Copy)]
enum NameAt<'a> {
    /// No such column.
    Absent,
    /// A code of a coded column whose name the rule takes.
    Code(usize),
    /// A text cell: the cell as given, and the name (trimmed).
    Text(&'a str, &'a str),
}

impl<'a> NameCol<'a> {
    /// The name at `row` where the name rule takes it as it is; `None` where the one rule
    /// must read the row.
    fn at(&self, row: usize) -> Option<NameAt<'a>> {
        match self {
            NameCol::Absent => Some(NameAt::Absent),
            NameCol::Coded { codes, names } => {
                let k = usize::try_from(*codes.get(row)?).ok()?;
                names.get(k).copied().flatten().map(|_| NameAt::Code(k))
            }
            NameCol::Text(t) => {
                let v: &'a str = t.get(row)?.as_deref()?;
                let trimmed = v.trim();
                if trimmed.is_empty()
                    || (trimmed.len() > crate::reports::MAX_NAME_CHARS
                        && name_problem("name", trimmed).is_some())
                {
                    return None;
                }
                Some(NameAt::Text(v, trimmed))
            }
            NameCol::Other => None,
        }
    }

    /// The index of a name taken at a row, interned in `names` (in order of first
    /// appearance): `codes` caches a coded column's indices, `last` a text column's last
    /// cell.
    fn intern(
        &self,
        at: NameAt<'a>,
        names: &mut Names,
        codes: &mut [u32],
        last: &mut (&'a str, u32),
    ) -> u32 {
        match (at, self) {
            (NameAt::Code(k), NameCol::Coded { names: n, .. }) => {
                let Some(slot) = codes.get_mut(k) else {
                    return NONE;
                };
                if *slot == NONE {
                    *slot = names.intern(n.get(k).copied().flatten().unwrap_or(""));
                }
                *slot
            }
            (NameAt::Text(raw, name), _) => {
                if last.1 != NONE && last.0 == raw {
                    return last.1;
                }
                let i = names.intern(name);
                *last = (raw, i);
                i
            }
            _ => NONE,
        }
    }
}

/// A row read as [`report_of_cells`] reads it, where every value is plainly good (its
/// names not yet interned); `None` for anything else, which that rule reads (and names).
fn fast_row<'a>(
    c: &Resolved<'a>,
    row: usize,
    zone: Option<Zone>,
) -> Option<(
    NameAt<'a>,
    NameAt<'a>,
    TimeValue,
    crate::reports::ReportValues,
)> {
    let sensor = c.sensor.at(row)?;
    let target = c.target.at(row)?;
    let time = match &c.time {
        TimeCol::Num(n) => TimeValue::Seconds(n.at(row, false)??),
        TimeCol::Text(t) => {
            let v = t.get(row)?.as_deref()?.trim();
            crate::time::parse_time_in_zone(v, zone).ok()?
        }
        TimeCol::Coded { codes, names } => {
            let k = usize::try_from(*codes.get(row)?).ok()?;
            let v = names.get(k)?.as_deref()?.trim();
            crate::time::parse_time_in_zone(v, zone).ok()?
        }
    };
    let values = crate::reports::ReportValues {
        seconds: match time {
            TimeValue::Seconds(s) => Some(s),
            TimeValue::Utc(_) => None,
        },
        bearing_deg: c.bearing.at(row, false)??,
        weight: c.weight.at(row, false)?,
        sigma_deg: c.sigma.at(row, true)?,
        snr: c.snr.at(row, true)?,
    };
    if crate::reports::report_problem(&values).is_some() {
        return None;
    }
    Some((sensor, target, time, values))
}

/// The reports of rows `rows`: each by the fast path where every value is plainly good,
/// else by the one rule of a row ([`report_of_cells`]), which gives the same value or
/// names the bad field.
fn read_part(
    m: &Matched<'_, '_>,
    c: &Resolved<'_>,
    rows: std::ops::Range<usize>,
    zone: Option<Zone>,
) -> ColumnPart {
    let code_slots = |n: &NameCol<'_>| match n {
        NameCol::Coded { names, .. } => vec![NONE; names.len()],
        _ => Vec::new(),
    };
    let mut part = ColumnPart {
        rows: Vec::with_capacity(rows.len()),
        utc: Vec::new(),
        sensors: Names::default(),
        targets: Names::default(),
        bad: Vec::new(),
    };
    let mut sensor_codes = code_slots(&c.sensor);
    let mut target_codes = code_slots(&c.target);
    let mut last_sensor: (&str, u32) = ("", NONE);
    let mut last_target: (&str, u32) = ("", NONE);
    for row in rows {
        let fast = fast_row(c, row, zone);
        // The names interned only once the row is taken: a bad row's are not the table's.
        if let Some((sensor, target, time, v)) = fast {
            let sensor = c.sensor.intern(
                sensor,
                &mut part.sensors,
                &mut sensor_codes,
                &mut last_sensor,
            );
            let target = c.target.intern(
                target,
                &mut part.targets,
                &mut target_codes,
                &mut last_target,
            );
            let (seconds, utc) = compact_time(time, &mut part.utc).unwrap_or((0.0, NONE));
            part.rows.push(Compact {
                time: seconds,
                bearing_deg: v.bearing_deg,
                weight: v.weight.unwrap_or(1.0),
                sigma_deg: v.sigma_deg.unwrap_or(f64::NAN),
                snr: v.snr.unwrap_or(f64::NAN),
                line: row as u64 + 1,
                sensor,
                target,
                utc,
            });
            continue;
        }
        match report_of(m, row, zone) {
            Ok(r) => {
                last_sensor = ("", NONE);
                last_target = ("", NONE);
                // `None` only past 2^32 UTC times in one part: a table whose times alone
                // would fill 32 GiB, which no caller's memory gets to.
                if let Some(c) = compact_of(
                    &r,
                    row as u64 + 1,
                    &mut part.sensors,
                    &mut part.targets,
                    &mut part.utc,
                ) {
                    part.rows.push(c);
                }
            }
            Err(error) => part.bad.push(BadRow {
                line: row + 1,
                // The sensor a bad row is counted against.
                owner: m.name("sensor", row).ok().flatten(),
                text: m.row_text(row),
                error,
            }),
        }
    }
    part
}

/// [`read_report_columns`]'s reports, compact (their names interned, in order of first
/// appearance): the rows cut into parts read in parallel, each column resolved to its
/// typed values once and a coded column's names checked once each; a row that is not
/// plainly good is read by the one rule of a row, so that every bad row is named with
/// its row and column as ever.
pub(crate) fn read_report_columns_compact(
    table: &ColumnTable<'_>,
    zone: Option<Zone>,
) -> Result<(CompactReports, Vec<BadRow>), InputError> {
    use rayon::prelude::*;
    let m = Matched::new(table, REPORT_COLUMNS)?;
    if m.rows == 0 {
        return Err(InputError::new(
            m.path(),
            "no reports: the table has no rows",
        ));
    }
    let time = match m.column("time").map(|c| c.values) {
        Some(Values::Text(t)) => TimeCol::Text(t),
        Some(Values::Coded { codes, names }) => TimeCol::Coded { codes, names },
        other => TimeCol::Num(match other {
            Some(Values::F64(v)) => NumCol::F64(v),
            Some(Values::I64(v)) => NumCol::I64(v),
            _ => NumCol::Other,
        }),
    };
    let resolved = Resolved {
        sensor: NameCol::of(m.column("sensor"), "sensor"),
        target: NameCol::of(m.column("target"), "target"),
        time,
        // A required column that is missing is the one rule's to name.
        bearing: match NumCol::of(m.column("bearing")) {
            NumCol::Absent => NumCol::Other,
            n => n,
        },
        weight: NumCol::of(m.column("weight")),
        sigma: NumCol::of(m.column("sigma")),
        snr: NumCol::of(m.column("snr")),
    };
    let threads = rayon::current_num_threads().max(1);
    let n_parts = (m.rows / MIN_PART_ROWS).clamp(1, threads * PARTS_A_THREAD);
    let size = m.rows.div_ceil(n_parts);
    let ranges: Vec<std::ops::Range<usize>> = (0..n_parts)
        .map(|k| k * size..((k + 1) * size).min(m.rows))
        .filter(|r| !r.is_empty())
        .collect();
    let mut parts: Vec<ColumnPart> = if ranges.len() == 1 {
        ranges
            .into_iter()
            .map(|r| read_part(&m, &resolved, r, zone))
            .collect()
    } else {
        ranges
            .into_par_iter()
            .map(|r| read_part(&m, &resolved, r, zone))
            .collect()
    };
    // The parts' names into the table's, in order (first appearance is row order), the
    // rows renamed in parallel.
    let mut out = CompactReports::default();
    let maps: Vec<(Vec<u32>, Vec<u32>)> = parts
        .iter()
        .map(|p| {
            (
                p.sensors.iter().map(|n| out.sensors.intern(n)).collect(),
                p.targets.iter().map(|n| out.targets.intern(n)).collect(),
            )
        })
        .collect();
    parts
        .par_iter_mut()
        .zip(maps.par_iter())
        .for_each(|(p, (smap, tmap))| {
            for r in &mut p.rows {
                r.sensor = smap.get(r.sensor as usize).copied().unwrap_or(NONE);
                if r.target != NONE {
                    r.target = tmap.get(r.target as usize).copied().unwrap_or(NONE);
                }
            }
        });
    // One kind of time a table: the first good row's rules; another is a bad row.
    let mut bad = Vec::new();
    let mut mixed = false;
    for p in parts {
        let ColumnPart {
            mut rows,
            utc,
            bad: part_bad,
            ..
        } = p;
        bad.extend(part_bad);
        let kind = |r: &Compact| {
            if r.utc == NONE {
                crate::time::TimeKind::Seconds
            } else {
                crate::time::TimeKind::Utc
            }
        };
        if out.first.is_none() {
            out.first = rows
                .first()
                .map(|r| (kind(r), usize::try_from(r.line).unwrap_or(usize::MAX)));
        }
        if let Some(first) = out.first {
            if rows.iter().any(|r| kind(r) != first.0) {
                mixed = true;
                out.in_order = false;
                rows.retain(|r| {
                    let k = kind(r);
                    if k == first.0 {
                        return true;
                    }
                    let row = usize::try_from(r.line).unwrap_or(usize::MAX) - 1;
                    let message = crate::reports::mixed_time_message(k, first, "row");
                    bad.push(BadRow {
                        line: row + 1,
                        owner: Some(out.sensors.get(r.sensor).to_string()),
                        text: m.row_text(row),
                        error: m.error(row, "time", message),
                    });
                    false
                });
            }
        }
        out.blocks.push(Block { rows, utc });
    }
    if mixed {
        bad.sort_by_key(|b| b.line);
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

    /// The reports and bad rows of the one rule read row by row, as the reader was before
    /// its parts and fast path.
    fn row_by_row(t: &ColumnTable<'_>) -> (Vec<TimedReport>, Vec<(usize, Option<String>)>) {
        let m = Matched::new(t, REPORT_COLUMNS).unwrap();
        let (mut good, mut bad) = (Vec::new(), Vec::new());
        let mut first = None;
        for row in 0..m.rows {
            match report_of(&m, row, None) {
                Ok(r) if first.is_none_or(|k| k == r.time.kind()) => {
                    first = Some(r.time.kind());
                    good.push(r);
                }
                Ok(_) => bad.push((row + 1, Some("time".to_string()))),
                Err(e) => bad.push((row + 1, e.field)),
            }
        }
        (good, bad)
    }

    #[test]
    fn parts_in_parallel_read_as_the_one_rule_row_by_row() {
        // Coded sensors, text targets, times and bearings as numbers, over several parts;
        // bad rows of every kind spread through them, a name first seen on a bad row.
        let n = 3 * MIN_PART_ROWS + 123;
        let names: Vec<Option<String>> = (0..50)
            .map(|i| Some(format!("S{i}")))
            .chain([Some("  ".into()), Some("x".repeat(300)), None])
            .collect();
        let mut codes: Vec<i64> = (0..n).map(|i| ((i / 7) % 50) as i64).collect();
        let targets: Vec<Option<String>> = (0..n)
            .map(|i| Some(if i % 3 == 0 { " T1 " } else { "T2" }.to_string()))
            .collect();
        let times: Vec<f64> = (0..n).map(|i| i as f64 * 0.5).collect();
        let mut bearings: Vec<f64> = (0..n).map(|i| (i % 360) as f64).collect();
        let mut weights: Vec<i64> = vec![1; n];
        let mut sigmas: Vec<f64> = vec![f64::NAN; n];
        for (k, i) in [
            5,
            999,
            MIN_PART_ROWS,
            MIN_PART_ROWS + 1,
            2 * MIN_PART_ROWS + 7,
        ]
        .into_iter()
        .enumerate()
        {
            match k % 5 {
                0 => bearings[i] = 800.0,
                1 => codes[i] = 50 + (i as i64 % 3),
                2 => weights[i] = -1,
                3 => sigmas[i] = 0.0,
                _ => bearings[i] = f64::NAN,
            }
        }
        codes[3] = 51;
        sigmas[10] = 0.5;
        let col = |name, values| NamedColumn { name, values };
        let t = ColumnTable {
            name: "reports".into(),
            columns: vec![
                col(
                    "sensor",
                    Values::Coded {
                        codes: &codes,
                        names: &names,
                    },
                ),
                col("target", Values::Text(&targets)),
                col("time", Values::F64(&times)),
                col("bearing", Values::F64(&bearings)),
                col("weight", Values::I64(&weights)),
                col("sigma", Values::F64(&sigmas)),
            ],
        };
        let (good, bad) = read_report_columns(&t, None).unwrap();
        let (want_good, want_bad) = row_by_row(&t);
        assert_eq!(good, want_good);
        let got_bad: Vec<(usize, Option<String>)> = bad
            .iter()
            .map(|b| (b.line, b.error.field.clone()))
            .collect();
        assert_eq!(got_bad, want_bad);
        assert!(bad.iter().all(|b| !b.text.is_empty()));
        // The names in order of first appearance of a good row.
        let (c, _) = read_report_columns_compact(&t, None).unwrap();
        assert_eq!(c.sensors.get(0), "S0");
        assert_eq!(c.sensors.len(), 50);
        assert_eq!(c.targets.get(0), "T1");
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
