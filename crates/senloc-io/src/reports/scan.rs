//! The reports CSV read in bounded blocks into compact rows, for files of any size up to
//! [`super::MAX_REPORTS_BYTES`]: the one reader of `load`, in parallel on every thread.
//!
//! The file is read a block at a time (about [`BLOCK`] bytes, cut after a line end, the line
//! count carried on), each block split at line ends into a few parts per thread (the thread
//! that reads the next block meanwhile takes fewer of them), and each part parsed into
//! [`Compact`] rows (64 bytes: the values as doubles, the line, the sensor and the target as
//! indices into tables of names, interned) before the block is dropped; the text is never
//! held whole, and the rows are folded into the data set's passes a block at a time
//! ([`crate::dataset`]), each block dropped once no pass still to be made has rows in it, so
//! that the rows and the data set are not both held whole either where a file lists a
//! sensor's reports together (a pass is made once its last report's block is reached: a
//! file whose sensors take turns, sorted by time, has its passes made while its rows are
//! all held).
//!
//! Fields are cut by hand at commas rather than by the csv crate: without quotes a CSV
//! line is its commas, which one pass eight bytes at a time finds (with the line ends,
//! quotes and NUL bytes that send a file back to the csv reader) and hands out as slices
//! of the block, where the crate steps a state machine a byte and copies each record out
//! of its buffer. On the 23 MB field of `senloc bench locate`, `load` by this reader runs
//! at about 300 MB/s on 2 threads, the csv reader's path (`read_reports_all`, rows alone)
//! at about 100 (`cargo bench -p senloc-io --bench parse`). What that cut
//! cannot read the same way is left to the csv reader of [`crate::table`] whole, as
//! before: a file with a quote (a quoted field may hold a comma or a line end), a NUL byte,
//! bytes that are not UTF-8 or a lone carriage return (all of which that reader names), and
//! anything that is not a regular file (a pipe cannot be read twice).
//!
//! A row is read by a fast path that takes only what the value rules take as they are
//! (names by [`super::name_problem`], numbers by [`crate::table::decimal`], values by
//! [`super::report_problem`]); any row it does not take, bad or only unusual (an RFC 3339
//! time, a row of another width), is read again by [`super::report_of_row`], the one rule
//! of a row, which gives the same value or the same located error as ever.

use std::collections::HashMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use csv::StringRecord;
use rayon::prelude::*;

use super::{
    MAX_REPORTS, MAX_REPORTS_BYTES, REPORT_COLUMNS, ReportRow, ReportValues, TimedReport,
    name_problem, report_problem,
};
use crate::badrows::BadRow;
use crate::error::InputError;
use crate::table::{self, Table, decimal};
use crate::time::{TimeKind, TimeValue, UtcTime, Zone};
use crate::write::uncell;

/// No index (a report that names no target, a time in seconds).
pub(crate) const NONE: u32 = u32::MAX;

/// How many bytes are read at a time: big enough that the threads' parts amortise their
/// start, small enough that the text in memory is nothing beside the rows.
const BLOCK: usize = 4 << 20;

/// Below this many bytes a block is one part: a thread's start costs more than it saves.
const MIN_PART: usize = 256 << 10;

/// How many parts a block is cut into for each thread, at most.
const PARTS_A_THREAD: usize = 4;

/// One report, compact: its values, its line, and its names as indices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Compact {
    /// Seconds as the file gave them (0 for a UTC time, which is in its block's `utc`); on
    /// the data set's time base once joined.
    pub time: f64,
    pub bearing_deg: f64,
    pub weight: f64,
    /// NaN where the report gives none (a value read is always finite).
    pub sigma_deg: f64,
    /// NaN where the report gives none.
    pub snr: f64,
    pub line: u64,
    /// Index into [`CompactReports::sensors`] (the join reuses it for a pass's index).
    pub sensor: u32,
    /// Index into [`CompactReports::targets`], or [`NONE`] (the join reuses it for a
    /// track's index).
    pub target: u32,
    /// Index into its block's `utc`, or [`NONE`] for a time in seconds.
    pub utc: u32,
}

impl Compact {
    pub(crate) fn sigma(&self) -> Option<f64> {
        (!self.sigma_deg.is_nan()).then_some(self.sigma_deg)
    }

    pub(crate) fn snr(&self) -> Option<f64> {
        (!self.snr.is_nan()).then_some(self.snr)
    }
}

/// Rows read together, with the UTC times they give.
#[derive(Debug, Clone, Default)]
pub(crate) struct Block {
    pub rows: Vec<Compact>,
    pub utc: Vec<UtcTime>,
}

impl Block {
    /// The time of a row as the file gave it.
    pub(crate) fn time(&self, r: &Compact) -> TimeValue {
        Block::time_in(&self.utc, r)
    }

    /// [`Block::time`] of a row whose block's UTC times are `utc`.
    pub(crate) fn time_in(utc: &[UtcTime], r: &Compact) -> TimeValue {
        match utc.get(r.utc as usize) {
            Some(u) if r.utc != NONE => TimeValue::Utc(*u),
            _ => TimeValue::Seconds(r.time),
        }
    }
}

/// Names by index, in the order first given, each held once.
#[derive(Debug, Clone, Default)]
pub(crate) struct Names {
    list: Vec<Box<str>>,
    index: HashMap<Box<str>, u32>,
    /// The last name given: a file lists a sensor's rows together, so most rows hit it.
    last: Option<u32>,
}

impl Names {
    pub(crate) fn intern(&mut self, name: &str) -> u32 {
        if let Some(i) = self.last {
            if self.list.get(i as usize).is_some_and(|n| &**n == name) {
                return i;
            }
        }
        let i = match self.index.get(name) {
            Some(&i) => i,
            None => {
                // Fewer names than reports, and the reports are bounded below u32::MAX.
                let i = u32::try_from(self.list.len()).unwrap_or(NONE - 1);
                self.list.push(name.into());
                self.index.insert(name.into(), i);
                i
            }
        };
        self.last = Some(i);
        i
    }

    pub(crate) fn get(&self, i: u32) -> &str {
        self.list.get(i as usize).map_or("", |n| n)
    }

    /// The names in order of their indices.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &str> {
        self.list.iter().map(|n| &**n)
    }

    pub(crate) fn len(&self) -> usize {
        self.list.len()
    }
}

/// The good reports of a file, compact, in file order.
#[derive(Debug, Clone)]
pub(crate) struct CompactReports {
    pub sensors: Names,
    pub targets: Names,
    pub blocks: Vec<Block>,
    /// The kind and line of the first report: every other is of that kind.
    pub first: Option<(TimeKind, usize)>,
    /// Whether the names were given in the order the reports name them first (not so
    /// where a report was taken out after its names were).
    pub in_order: bool,
}

impl Default for CompactReports {
    fn default() -> Self {
        CompactReports {
            sensors: Names::default(),
            targets: Names::default(),
            blocks: Vec::new(),
            first: None,
            in_order: true,
        }
    }
}

impl CompactReports {
    pub(crate) fn len(&self) -> usize {
        self.blocks.iter().map(|b| b.rows.len()).sum()
    }

    /// Every report with its block, in file order.
    pub(crate) fn rows(&self) -> impl Iterator<Item = (&Block, &Compact)> {
        self.blocks
            .iter()
            .flat_map(|b| b.rows.iter().map(move |r| (b, r)))
    }

    fn push(&mut self, row: &ReportRow, time: TimeValue) {
        if self.blocks.is_empty() {
            self.blocks.push(Block::default());
        }
        let sensor = self.sensors.intern(&row.sensor);
        let target = row
            .target
            .as_deref()
            .map_or(NONE, |t| self.targets.intern(t));
        let Some(block) = self.blocks.last_mut() else {
            return;
        };
        let (seconds, utc) = compact_time(time, &mut block.utc).unwrap_or((0.0, NONE));
        block.rows.push(Compact {
            time: seconds,
            bearing_deg: row.bearing_deg,
            weight: row.weight,
            sigma_deg: row.sigma_deg.unwrap_or(f64::NAN),
            snr: row.snr.unwrap_or(f64::NAN),
            line: row.line as u64,
            sensor,
            target,
            utc,
        });
        if self.first.is_none() {
            self.first = Some((time.kind(), row.line));
        }
    }

    /// Reports read elsewhere (the csv reader, a front end's own), their times as given.
    pub(crate) fn from_timed(reports: Vec<TimedReport>) -> Self {
        let mut out = CompactReports::default();
        for r in &reports {
            out.push(&r.row, r.time);
        }
        out
    }

    /// Report rows whose times are on the data set's time base already.
    pub(crate) fn from_rows(rows: &[ReportRow]) -> Self {
        let mut out = CompactReports::default();
        for r in rows {
            out.push(r, TimeValue::Seconds(r.time));
        }
        out
    }
}

/// Reads a reports CSV: the good reports, compact, and every bad row, as
/// [`super::read_reports_all_in_zone`] reads them.
pub(crate) fn read_compact(
    path: &Path,
    zone: Option<Zone>,
) -> Result<(CompactReports, Vec<BadRow>), InputError> {
    if let Some(done) = scan(path, zone, BLOCK, MIN_PART)? {
        return Ok(done);
    }
    let (rows, bad) = super::read_reports_all_in_zone(path, zone)?;
    Ok((CompactReports::from_timed(rows), bad))
}

/// Appends up to `n` more bytes of `file` to `buf`; whether the file ended.
fn read_more(file: &mut File, buf: &mut Vec<u8>, n: usize) -> Result<bool, std::io::Error> {
    let got = file.by_ref().take(n as u64).read_to_end(buf)?;
    Ok(got < n)
}

/// Whether the csv reader of [`crate::table`] would read `bytes` otherwise than the cut
/// at commas and line ends does, or would refuse them.
fn needs_csv_reader(bytes: &[u8]) -> bool {
    bytes.contains(&b'"') || bytes.contains(&0) || std::str::from_utf8(bytes).is_err()
}

/// The file read by blocks of `block` bytes, parts of at least `min_part`; `None` where the
/// whole-text reader must read it.
fn scan(
    path: &Path,
    zone: Option<Zone>,
    block: usize,
    min_part: usize,
) -> Result<Option<(CompactReports, Vec<BadRow>)>, InputError> {
    let cannot = |e: std::io::Error| InputError::new(path, format!("cannot read the file: {e}"));
    // Anything the whole-text reader refuses in its own words is left to it.
    let Ok(mut file) = File::open(path) else {
        return Ok(None);
    };
    match file.metadata() {
        Ok(m) if m.is_file() => {
            if m.len() > MAX_REPORTS_BYTES {
                return Err(InputError::new(
                    path,
                    format!(
                        "the file has {} bytes, more than the {} GiB senloc reads from one \
                         reports file; split it",
                        m.len(),
                        MAX_REPORTS_BYTES >> 30
                    ),
                ));
            }
        }
        _ => return Ok(None),
    }
    let mut buf: Vec<u8> = Vec::with_capacity(block + (64 << 10));
    let mut spare: Vec<u8> = Vec::with_capacity(block + (64 << 10));
    let mut eof = false;
    // The header: the first line that is neither blank nor a comment, whole.
    let head_end = loop {
        if let Some(end) = header_end(&buf, eof) {
            break end;
        }
        if eof {
            break buf.len();
        }
        eof = read_more(&mut file, &mut buf, block).map_err(cannot)?;
    };
    let lone_cr = |b: &[u8]| {
        b.iter()
            .enumerate()
            .any(|(i, &c)| c == b'\r' && b.get(i + 1) != Some(&b'\n'))
    };
    if needs_csv_reader(&buf[..head_end]) || lone_cr(&buf[..head_end]) {
        return Ok(None);
    }
    let head = String::from_utf8_lossy(&buf[..head_end]).into_owned();
    buf.drain(..head_end);
    let table = table::parse_table(&head, path, REPORT_COLUMNS, "reports")?.with_zone(zone);
    let cols = Cols::of(&table);
    let mut line: u64 = 1 + newlines(head.as_bytes());
    let mut out = CompactReports::default();
    let mut bad: Vec<BadRow> = Vec::new();
    let mut mixed = false;
    let mut total: u64 = head_end as u64;
    let threads = rayon::current_num_threads().max(1);
    let mut good = 0usize;
    loop {
        while buf.len() < block && !eof {
            let want = block - buf.len();
            eof = read_more(&mut file, &mut buf, want).map_err(cannot)?;
        }
        let cut = if eof {
            buf.len()
        } else {
            match buf.iter().rposition(|&c| c == b'\n') {
                Some(i) => i + 1,
                None => {
                    // One line longer than a block: read on to its end.
                    eof = read_more(&mut file, &mut buf, block).map_err(cannot)?;
                    continue;
                }
            }
        };
        total += cut as u64;
        if total > MAX_REPORTS_BYTES {
            return Err(InputError::new(
                path,
                format!(
                    "the file goes on past {} GiB, the most senloc reads from one reports file",
                    MAX_REPORTS_BYTES >> 30
                ),
            ));
        }
        // The next block is read while this one is parsed.
        spare.clear();
        spare.extend_from_slice(&buf[cut..]);
        let (parsed, next) = rayon::join(
            || {
                // Parts a few a thread: the thread that reads the next block takes fewer
                // of them, where a part a thread would leave the other idle meanwhile.
                let parts = split(&buf[..cut], threads * PARTS_A_THREAD, min_part);
                let parsed: Vec<Option<Part>> = if parts.len() == 1 {
                    parts.iter().map(|t| parse_part(t, &table, &cols)).collect()
                } else {
                    parts
                        .par_iter()
                        .map(|t| parse_part(t, &table, &cols))
                        .collect()
                };
                parsed
            },
            || {
                let mut ended = eof;
                while spare.len() < block && !ended {
                    let want = block - spare.len();
                    ended = read_more(&mut file, &mut spare, want)?;
                }
                Ok::<bool, std::io::Error>(ended)
            },
        );
        std::mem::swap(&mut buf, &mut spare);
        eof = next.map_err(cannot)?;
        let Some(mut parsed) = parsed.into_iter().collect::<Option<Vec<Part>>>() else {
            return Ok(None);
        };
        // The names into the file's tables, in order (first appearance is file order); the
        // rows renamed and their lines placed in parallel.
        let mut maps = Vec::with_capacity(parsed.len());
        for part in &parsed {
            let smap: Vec<u32> = part
                .sensors
                .list
                .iter()
                .map(|n| out.sensors.intern(n))
                .collect();
            let tmap: Vec<u32> = part
                .targets
                .list
                .iter()
                .map(|n| out.targets.intern(n))
                .collect();
            maps.push((smap, tmap, line));
            line += part.lines;
        }
        parsed
            .par_iter_mut()
            .zip(maps.par_iter())
            .for_each(|(part, (smap, tmap, first))| remap(part, smap, tmap, *first));
        for part in parsed {
            mixed |= merge(&mut out, &mut bad, part, &table);
            good += out.blocks.last().map_or(0, |b| b.rows.len());
        }
        if good + bad.len() > MAX_REPORTS {
            return Err(InputError::new(
                path,
                format!(
                    "the file has more than {MAX_REPORTS} reports, the most senloc reads from \
                     one reports file; split it"
                ),
            ));
        }
        if eof && buf.is_empty() {
            break;
        }
    }
    if out.blocks.iter().all(|b| b.rows.is_empty()) && bad.is_empty() {
        return Err(table.no_rows());
    }
    if mixed {
        bad.sort_by_key(|b| b.line);
    }
    Ok(Some((out, bad)))
}

fn newlines(bytes: &[u8]) -> u64 {
    bytes.iter().filter(|&&c| c == b'\n').count() as u64
}

/// Where the header line ends (after its line end) in the start of a file, once it is
/// there whole; blank lines and comment lines before it are skipped as the csv reader
/// skips them.
fn header_end(buf: &[u8], eof: bool) -> Option<usize> {
    let bom = if buf.starts_with("\u{feff}".as_bytes()) {
        3
    } else {
        0
    };
    let mut at = bom;
    while at < buf.len() {
        let (end, next) = match buf[at..].iter().position(|&c| c == b'\n') {
            Some(i) => (at + i, at + i + 1),
            None if eof => (buf.len(), buf.len()),
            None => return None,
        };
        let raw = &buf[at..end];
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        if !(raw.is_empty() || raw.starts_with(b"#")) {
            return Some(next);
        }
        at = next;
    }
    None
}

/// `bytes` (whole lines) cut at line ends into about `n` parts of at least `min_part`.
fn split(bytes: &[u8], n: usize, min_part: usize) -> Vec<&[u8]> {
    if n < 2 || bytes.len() < min_part * 2 {
        return vec![bytes];
    }
    let size = bytes.len().div_ceil(n).max(min_part);
    let mut out = Vec::with_capacity(n);
    let mut from = 0usize;
    while from < bytes.len() {
        let probe = (from + size).min(bytes.len());
        let to = match bytes[probe..].iter().position(|&c| c == b'\n') {
            Some(i) => probe + i + 1,
            None => bytes.len(),
        };
        out.push(&bytes[from..to]);
        from = to;
    }
    out
}

/// Where the columns of a reports file are in its rows.
struct Cols {
    width: usize,
    sensor: usize,
    time: usize,
    bearing: usize,
    target: Option<usize>,
    weight: Option<usize>,
    sigma: Option<usize>,
    snr: Option<usize>,
}

impl Cols {
    fn of(t: &Table) -> Self {
        Cols {
            width: t.width(),
            // The required columns are there: the header was checked.
            sensor: t.column("sensor").unwrap_or(usize::MAX),
            time: t.column("time").unwrap_or(usize::MAX),
            bearing: t.column("bearing").unwrap_or(usize::MAX),
            target: t.column("target"),
            weight: t.column("weight"),
            sigma: t.column("sigma"),
            snr: t.column("snr"),
        }
    }
}

/// The most fields the fast path reads: the known columns, each once.
const MAX_FIELDS: usize = 8;

/// One part's reports, their names interned in the part's own tables.
struct Part {
    /// The line ends in the part: its rows' lines (and its bad rows') count from 0.
    lines: u64,
    rows: Vec<Compact>,
    utc: Vec<UtcTime>,
    sensors: Names,
    targets: Names,
    bad: Vec<BadRow>,
    /// Whether the rows give times in seconds, and UTC times.
    kinds: (bool, bool),
}

/// A cell's text as the table rules read it: trimmed, a spreadsheet's escape undone.
fn cell(s: &str) -> &str {
    // Printable ASCII at both ends: nothing to trim, and no escape unless it is a quote.
    let plain = |b: u8| b > b' ' && b < 0x7f;
    match (s.as_bytes().first(), s.as_bytes().last()) {
        (Some(&a), Some(&z)) if plain(a) && plain(z) && a != b'\'' => s,
        _ => uncell(s.trim()),
    }
}

/// A finite number as [`table::Row::number`] reads one, or `None`.
fn number(s: &str) -> Option<f64> {
    decimal(cell(s)).filter(|x| x.is_finite())
}

/// An optional number as [`table::Row::optional_number`] reads one: `Some(None)` for an
/// empty cell, `None` where the fast path does not take it.
fn optional(f: &[&str; MAX_FIELDS], c: Option<usize>) -> Option<Option<f64>> {
    match c {
        None => Some(None),
        Some(c) => {
            let v = cell(f.get(c)?);
            if v.is_empty() {
                Some(None)
            } else {
                number(v).map(Some)
            }
        }
    }
}

/// A name the name rule takes, or `None`.
fn name<'l>(s: &'l str, field: &str) -> Option<&'l str> {
    let v = cell(s);
    // Trimmed, not empty and no longer in bytes than the limit in characters: taken.
    if !v.is_empty() && v.len() <= super::MAX_NAME_CHARS && !v.starts_with(char::is_whitespace) {
        return Some(v);
    }
    (!v.is_empty() && name_problem(field, v).is_none()).then_some(v)
}

/// The parsed rows of one part (`None`: the csv reader must read the file), its lines
/// counted from 0.
fn parse_part(bytes: &[u8], table: &Table, c: &Cols) -> Option<Part> {
    // Quotes and NUL bytes are met by the cut itself.
    let text = std::str::from_utf8(bytes).ok()?;
    let mut part = Part {
        lines: 0,
        // Room for the most rows the bytes can hold (six bytes a row): pages never written
        // cost nothing, and the rest is given back below.
        rows: Vec::with_capacity(bytes.len() / 6 + 1),
        utc: Vec::new(),
        sensors: Names::default(),
        targets: Names::default(),
        bad: Vec::new(),
        kinds: (false, false),
    };
    let mut record = StringRecord::new();
    // The raw sensor and target cells of the last row taken, with their indices: most
    // rows repeat them.
    let mut last_sensor: (&str, u32) = ("", NONE);
    let mut last_target: (&str, u32) = ("", NONE);
    let mut line: u64 = 0;
    let mut pos = 0usize;
    let len = bytes.len();
    while pos < len {
        let at = line;
        line += 1;
        let start = pos;
        // The line's fields, cut at commas in one pass to its end.
        let mut f: [&str; MAX_FIELDS] = [""; MAX_FIELDS];
        let mut n = 0usize;
        let mut from = pos;
        let mut i = pos;
        let end = loop {
            i = next_special(bytes, i);
            match bytes.get(i) {
                None => {
                    pos = len;
                    break len;
                }
                Some(b'\n') => {
                    pos = i + 1;
                    break i;
                }
                Some(b',') => {
                    if let Some(slot) = f.get_mut(n) {
                        *slot = text.get(from..i)?;
                    }
                    n += 1;
                    from = i + 1;
                }
                // A lone carriage return ends a line for the csv reader.
                Some(b'\r') if bytes.get(i + 1) != Some(&b'\n') => return None,
                Some(b'"' | 0) => return None,
                Some(_) => {}
            }
            i += 1;
        };
        let content_end = if end > start && bytes.get(end - 1) == Some(&b'\r') {
            end - 1
        } else {
            end
        };
        let l = text.get(start..content_end)?;
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        if let Some(slot) = f.get_mut(n) {
            *slot = text.get(from.min(content_end)..content_end)?;
        }
        n += 1;
        if n == c.width {
            if let Some(r) = fast(&f, c, table.zone()) {
                let sensor = match last_sensor {
                    (s, i) if i != NONE && s == f[c.sensor] => i,
                    _ => {
                        let i = part.sensors.intern(r.sensor);
                        last_sensor = (f[c.sensor], i);
                        i
                    }
                };
                let target = match (r.target, c.target) {
                    (Some(t), Some(k)) => match last_target {
                        (s, i) if i != NONE && s == f[k] => i,
                        _ => {
                            let i = part.targets.intern(t);
                            last_target = (f[k], i);
                            i
                        }
                    },
                    _ => NONE,
                };
                let (time, utc) = compact_time(r.time, &mut part.utc)?;
                part.rows.push(Compact {
                    time,
                    bearing_deg: r.values.bearing_deg,
                    weight: r.values.weight.unwrap_or(1.0),
                    sigma_deg: r.values.sigma_deg.unwrap_or(f64::NAN),
                    snr: r.values.snr.unwrap_or(f64::NAN),
                    line: at,
                    sensor,
                    target,
                    utc,
                });
                continue;
            }
        }
        // The one rule of a row reads what the fast path did not take.
        record.clear();
        for v in l.split(',') {
            record.push_field(v);
        }
        let raw = bytes.get(start..end)?;
        let at = usize::try_from(at).ok()?;
        match table.one_row(&record, at, raw, "sensor", super::report_of_row) {
            Ok(r) => {
                last_sensor = ("", NONE);
                last_target = ("", NONE);
                let c = compact_of(
                    &r,
                    r.row.line as u64,
                    &mut part.sensors,
                    &mut part.targets,
                    &mut part.utc,
                )?;
                part.rows.push(c);
            }
            Err(b) => part.bad.push(*b),
        }
    }
    part.rows.shrink_to_fit();
    part.lines = line - u64::from(bytes.last().is_some_and(|&c| c != b'\n'));
    Some(part)
}

/// A time as a compact row keeps it: seconds with no UTC index, or 0 and the index of the
/// UTC time pushed on `utc`; `None` past 2^32 UTC times. The one home of that layout.
pub(crate) fn compact_time(time: TimeValue, utc: &mut Vec<UtcTime>) -> Option<(f64, u32)> {
    match time {
        TimeValue::Seconds(s) => Some((s, NONE)),
        TimeValue::Utc(u) => {
            utc.push(u);
            Some((0.0, u32::try_from(utc.len() - 1).ok()?))
        }
    }
}

/// A report the one row rule read (`line` its line, 1-based) as a compact row: its names
/// interned in `sensors` and `targets`, its UTC time, where it gives one, kept in `utc`;
/// `None` past a part's 2^32 UTC times (more rows than a reports file may hold). The one
/// home of that step for the CSV reader and the column reader alike.
pub(crate) fn compact_of(
    r: &super::TimedReport,
    line: u64,
    sensors: &mut Names,
    targets: &mut Names,
    utc: &mut Vec<UtcTime>,
) -> Option<Compact> {
    let sensor = sensors.intern(&r.row.sensor);
    let target = r.row.target.as_deref().map_or(NONE, |t| targets.intern(t));
    let (_, utc) = compact_time(r.time, utc)?;
    Some(Compact {
        time: r.row.time,
        bearing_deg: r.row.bearing_deg,
        weight: r.row.weight,
        sigma_deg: r.row.sigma_deg.unwrap_or(f64::NAN),
        snr: r.row.snr.unwrap_or(f64::NAN),
        line,
        sensor,
        target,
        utc,
    })
}

/// The first byte at or after `i` that is a comma, a line feed, a carriage return, a quote
/// or a NUL byte (the end of `bytes` if none): eight bytes at a time, a byte equal to `c`
/// being a zero byte
/// of the word XOR `c` in every lane, found by the borrow of subtracting one from each
/// (the lowest lane flagged is always a true one).
fn next_special(bytes: &[u8], mut i: usize) -> usize {
    const ONES: u64 = 0x0101_0101_0101_0101;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    let zero = |v: u64| v.wrapping_sub(ONES) & !v & HIGH;
    while let Some(w) = bytes.get(i..i + 8) {
        let mut lanes = [0u8; 8];
        lanes.copy_from_slice(w);
        let v = u64::from_le_bytes(lanes);
        let m = zero(v ^ (ONES * u64::from(b',')))
            | zero(v ^ (ONES * u64::from(b'\n')))
            | zero(v ^ (ONES * u64::from(b'\r')))
            | zero(v ^ (ONES * u64::from(b'"')))
            | zero(v);
        if m != 0 {
            return i + (m.trailing_zeros() / 8) as usize;
        }
        i += 8;
    }
    while let Some(&c) = bytes.get(i) {
        if matches!(c, b',' | b'\n' | b'\r' | b'"' | 0) {
            return i;
        }
        i += 1;
    }
    i
}

/// A row the fast path took.
struct Fast<'l> {
    sensor: &'l str,
    target: Option<&'l str>,
    time: TimeValue,
    values: ReportValues,
}

/// A row read as [`super::report_of_row`] reads it, where every value is plainly good;
/// `None` for anything else, which that rule reads (and names) itself.
fn fast<'l>(f: &[&'l str; MAX_FIELDS], c: &Cols, zone: Option<Zone>) -> Option<Fast<'l>> {
    let sensor = name(f.get(c.sensor)?, "sensor")?;
    let target = match c.target {
        Some(k) => Some(name(f.get(k)?, "target")?),
        None => None,
    };
    let t = cell(f.get(c.time)?);
    if t.is_empty() {
        return None;
    }
    let time = match decimal(t) {
        Some(s) if s.is_finite() => TimeValue::Seconds(s),
        Some(_) => return None,
        None => crate::time::parse_time_in_zone(t, zone).ok()?,
    };
    let weight = match c.weight {
        Some(k) => Some(number(f.get(k)?)?),
        None => None,
    };
    let values = ReportValues {
        seconds: match time {
            TimeValue::Seconds(s) => Some(s),
            TimeValue::Utc(_) => None,
        },
        bearing_deg: number(f.get(c.bearing)?)?,
        weight,
        sigma_deg: optional(f, c.sigma)?,
        snr: optional(f, c.snr)?,
    };
    if report_problem(&values).is_some() {
        return None;
    }
    Some(Fast {
        sensor,
        target,
        time,
        values,
    })
}

/// Adds a part's reports and bad rows to the file's, its names put in the file's tables;
/// a report whose time is not of the first report's kind is a bad row. Whether there was
/// one (the bad rows are then out of line order).
fn merge(out: &mut CompactReports, bad: &mut Vec<BadRow>, part: Part, table: &Table) -> bool {
    let Part {
        mut rows,
        utc,
        bad: part_bad,
        kinds,
        ..
    } = part;
    if out.first.is_none() {
        out.first = rows
            .first()
            .map(|r| (kind_of(r), usize::try_from(r.line).unwrap_or(usize::MAX)));
    }
    bad.extend(part_bad);
    let mut mixed = false;
    if let Some(first) = out.first {
        let other = match first.0 {
            TimeKind::Seconds => kinds.1,
            TimeKind::Utc => kinds.0,
        };
        if other {
            mixed = true;
            out.in_order = false;
            rows.retain(|r| {
                let kind = kind_of(r);
                if kind == first.0 {
                    return true;
                }
                let line = usize::try_from(r.line).unwrap_or(usize::MAX);
                bad.push(super::mixed_time(
                    table,
                    line,
                    out.sensors.get(r.sensor),
                    kind,
                    first,
                ));
                false
            });
        }
    }
    out.blocks.push(Block { rows, utc });
    mixed
}

fn kind_of(r: &Compact) -> TimeKind {
    if r.utc == NONE {
        TimeKind::Seconds
    } else {
        TimeKind::Utc
    }
}

/// A part's rows and bad rows put at their lines (the part's first is `first_line`) and
/// their names at their indices in the file's tables (`smap`, `tmap`); the kinds of time
/// the rows give noted.
fn remap(part: &mut Part, smap: &[u32], tmap: &[u32], first_line: u64) {
    let shift = usize::try_from(first_line).unwrap_or(usize::MAX);
    for b in &mut part.bad {
        b.line = b.line.saturating_add(shift);
        b.error.line = b.error.line.map(|l| l.saturating_add(shift));
    }
    let (mut seconds, mut utc) = (false, false);
    for r in &mut part.rows {
        r.line += first_line;
        r.sensor = smap.get(r.sensor as usize).copied().unwrap_or(NONE);
        if r.target != NONE {
            r.target = tmap.get(r.target as usize).copied().unwrap_or(NONE);
        }
        if r.utc == NONE {
            seconds = true;
        } else {
            utc = true;
        }
    }
    part.kinds = (seconds, utc);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The reports of compact rows as the whole-text reader gives them.
    fn timed(c: &CompactReports) -> Vec<TimedReport> {
        c.rows()
            .map(|(b, r)| TimedReport {
                row: ReportRow {
                    sensor: c.sensors.get(r.sensor).to_string(),
                    target: (r.target != NONE).then(|| c.targets.get(r.target).to_string()),
                    time: r.time,
                    bearing_deg: r.bearing_deg,
                    weight: r.weight,
                    sigma_deg: r.sigma(),
                    snr: r.snr(),
                    line: r.line as usize,
                },
                time: b.time(r),
            })
            .collect()
    }

    /// Reads `text` from a file by blocks of `block` bytes (forced to be parts of 8 bytes
    /// up, so that small files take every path) and by the whole-text reader: the same
    /// reports, the same bad rows, the same error; and whether the block reader read it.
    fn same(text: &str, block: usize) -> bool {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        std::fs::write(&p, text).unwrap();
        let zone = Some(crate::time::parse_zone("+02:00").unwrap());
        let whole = super::super::read_reports_all_in_zone(&p, zone);
        let scanned = scan(&p, zone, block, 8);
        match (whole, scanned) {
            (Ok((rows, bad)), Ok(Some((c, b)))) => {
                assert_eq!(timed(&c), rows, "{text:?}");
                assert_eq!(b, bad, "{text:?}");
                true
            }
            (Err(e), Err(f)) => {
                assert_eq!(e, f, "{text:?}");
                true
            }
            (_, Ok(None)) => false,
            (w, s) => panic!("{text:?}: whole {w:?}, by blocks {s:?}"),
        }
    }

    #[test]
    fn blocks_read_as_the_whole_text_does() {
        let header = "# a comment\n\n sensor , Target,time,bearing,weight,sigma,snr\n";
        let rows = [
            "s1,a,1,10,1,0.5,12",
            "s1,a,2,10,1,,",
            "s1,a,2.5,10,1, 0.25 ,",
            "  s1 ,a,3,10,1,,",
            "s2,a,3,1e308,1,,",
            "s2,b,x,10,1,,",
            "s2,,4,10,1,,",
            "s2,b,4,10,-1,,",
            "s2,b,4,10,0,,",
            "s3,b,4,10",
            "s3,b,4,10,1,,,",
            "",
            "# between",
            "\u{e9}t\u{e9},b,5,20,1,,",
            "s3,b,5,20,1,nan,",
            "s3,b,5,20,1,-0,",
            "'=s,b,6,20,1,,",
            "s4,b,2024-05-14T09:30:07.5Z,20,1,,",
            "s4,b,2024-05-14T09:30:07.5,20,1,,",
            "s4,b,7.123456789012345678,20,1,,",
            "s4,b,-0,-720,1e-9,180,1e12",
        ];
        let mut read = 0;
        for crlf in [false, true] {
            let end = if crlf { "\r\n" } else { "\n" };
            let body: String = rows.iter().map(|r| format!("{r}{end}")).collect();
            let text = format!("{header}{body}");
            for block in [1, 7, 64, 1 << 20] {
                read += usize::from(same(&text, block));
                read += usize::from(same(text.trim_end(), block));
                read += usize::from(same(&format!("\u{feff}{text}"), block));
            }
        }
        // The block reader read them all, not the whole-text reader for it.
        assert_eq!(read, 2 * 4 * 3);
    }

    #[test]
    fn utc_files_and_mixed_kinds_read_as_the_whole_text_does() {
        let text = "sensor,time,bearing\ns,2024-05-14T09:30:07.5Z,2\ns,12,3\n\
                    t,2024-05-14T09:30:09Z,2\nt,2024-05-14T09:30:10+01:00,2\n";
        for block in [1, 16, 1 << 20] {
            assert!(same(text, block));
            assert!(same(&text.replace("s,12,3", "s,12,x"), block));
        }
    }

    #[test]
    fn files_without_rows_fail_as_the_whole_text_does() {
        for text in [
            "",
            "\n\n",
            "# only\n",
            "sensor,time,bearing\n",
            "sensor,time,bering\ns,1,2\n",
        ] {
            assert!(same(text, 4), "{text:?}");
        }
    }

    #[test]
    fn what_the_cut_at_commas_cannot_read_is_left_to_the_csv_reader() {
        for text in [
            "sensor,time,bearing\n\"a,b\",1,2\n",
            "sensor,time,bearing\rs,1,2\r",
            "sensor,time,bearing\ns,1,2\r s,2,3\n",
            "sensor,time,bearing\ns\u{0},1,2\n",
        ] {
            assert!(!same(text, 1 << 20), "{text:?}");
            let dir = tempfile::tempdir().unwrap();
            let p = dir.path().join("r.csv");
            std::fs::write(&p, text).unwrap();
            let got = read_compact(&p, None).map(|(c, bad)| (timed(&c), bad));
            assert_eq!(got, super::super::read_reports_all(&p));
        }
        // Met late, after blocks were read: the whole file is the csv reader's still.
        let rows: String = (0..50).map(|i| format!("s,{i},2\n")).collect();
        for late in ["\"s\",51,2\n", "s,51\u{0},2\n", "s,51,2\r"] {
            let text = format!("sensor,time,bearing\n{rows}{late}");
            for block in [16, 64] {
                assert!(!same(&text, block), "{text:?}");
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        std::fs::write(&p, b"sensor,time,bearing\ns\xff,1,2\n").unwrap();
        assert!(scan(&p, None, 64, 8).unwrap().is_none());
        assert_eq!(
            read_compact(&p, None).unwrap_err(),
            super::super::read_reports_all(&p).unwrap_err()
        );
    }

    #[test]
    fn load_by_blocks_gives_the_data_set_of_the_whole_text_reader() {
        use crate::input::{LoadError, LoadOptions, load, load_parts};
        let dir = tempfile::tempdir().unwrap();
        let track = dir.path().join("t.csv");
        std::fs::write(
            &track,
            "target,time,x,y\na,0,0,0\na,100,1000,0\nb,50,0,0\nb,150,0,500\n",
        )
        .unwrap();
        let reports = dir.path().join("r.csv");
        let mut text = String::from("sensor,target,time,bearing,weight\n");
        for i in 0..3000usize {
            // Sensors in runs and back again, times out of order, some weights 0, some
            // rows bad (an empty target), some targets unknown.
            let s = (i / 40) % 7;
            let t = ["a", "b", "a", "", "c"][i % 5];
            let time = (i * 37 % 200) as f64 * 0.75;
            let w = if i % 11 == 0 { 0 } else { 1 };
            text.push_str(&format!("s{s},{t},{time},{},{w}\n", i % 360));
        }
        std::fs::write(&reports, &text).unwrap();
        for skip_bad_rows in [false, true] {
            let o = LoadOptions {
                skip_bad_rows,
                time_offset: 0.5,
                ..LoadOptions::default()
            };
            let got = load(&reports, std::slice::from_ref(&track), &o);
            let want = (|| {
                let (rows, bad) = super::super::read_reports_all(&reports)?;
                if !bad.is_empty() && !skip_bad_rows {
                    return Err(LoadError::BadRows(crate::BadRows {
                        file: reports.clone(),
                        good: rows.len(),
                        rows: bad,
                    }));
                }
                let files = vec![crate::track::read_track_file(&track, None)?];
                load_parts(&reports, rows, bad, files, &o)
            })();
            assert_eq!(got, want);
            if let Ok(l) = got {
                assert_eq!(l.dataset.sensors.len(), 7);
            }
        }
    }

    #[test]
    fn names_are_interned_in_order_of_first_appearance() {
        let mut n = Names::default();
        assert_eq!(
            ["b", "a", "b", "b", "c", "a"].map(|s| n.intern(s)),
            [0, 1, 0, 0, 2, 1]
        );
        assert_eq!((n.get(2), n.len()), ("c", 3));
    }

    /// A row of random cells, most good, some not.
    fn cell_of() -> impl Strategy<Value = String> {
        prop_oneof![
            4 => (-1000.0f64..1000.0).prop_map(|x| x.to_string()),
            2 => (0u32..50).prop_map(|x| x.to_string()),
            1 => "[ a-z0-9.eE+-]{0,6}",
            1 => Just(String::new()),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
        #[test]
        fn random_files_read_as_the_whole_text_does(
            rows in proptest::collection::vec(
                ((0u8..4), proptest::collection::vec(cell_of(), 4..6)),
                1..60,
            ),
            block in 1usize..200,
        ) {
            let mut text = String::from("sensor,time,bearing,weight,snr\n");
            for (s, cells) in &rows {
                text.push_str(&format!("s{s},{}\n", cells.join(",")));
            }
            prop_assert!(same(&text, block));
        }
    }
}
