//! The CSV rules shared by every senloc input table: named columns checked against a known
//! list, located errors, and strict parsing of values.

use std::path::Path;

use csv::StringRecord;

use crate::badrows::BadRow;
use crate::error::{InputError, SHOWN_CHARS, show_value};
use crate::time::{self, TimeValue};

/// One column a reader knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// Lower-case name, as matched (case-insensitively) against the header.
    pub name: &'static str,
    pub required: bool,
}

/// A table's header, matched against the known columns, over the text of its data rows.
pub(crate) struct Table<'a> {
    path: &'a Path,
    columns: &'static [Column],
    /// For each entry of `columns`, its position in the records, if the header has it.
    positions: Vec<Option<usize>>,
    /// Original spelling (trimmed) of each header cell, for messages.
    header: Vec<String>,
    text: &'a str,
    /// Byte offset of the first data row in `text`.
    data_start: usize,
    lines: LineIndex<'a>,
    what: String,
    /// The zone of times that give no UTC offset.
    zone: Option<time::Zone>,
}

/// `what` names the things the rows are ("reports", "track samples") in the message for a
/// file without any.
pub(crate) fn parse_table<'a>(
    text: &'a str,
    path: &'a Path,
    columns: &'static [Column],
    what: &str,
) -> Result<Table<'a>, InputError> {
    // Spreadsheets often save a byte-order mark, which would otherwise stick to the first
    // column name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines = LineIndex::new(text);
    if let Some(q) = unterminated_quote(text.as_bytes()) {
        return Err(quote_error(text, path, &lines, q));
    }
    let mut reader = reader_builder(true).from_reader(text.as_bytes());
    let header_record = reader
        .headers()
        .map_err(|e| csv_error(path, &lines, &e, 0))?
        .clone();
    let header_line = lines.of_record(&header_record).unwrap_or(1);
    let header: Vec<String> = header_record.iter().map(|h| h.trim().to_string()).collect();
    if matches!(header.as_slice(), [] | [_]) && header.iter().all(String::is_empty) {
        return Err(InputError::new(
            path,
            format!("the file is empty: no header and no {what}"),
        ));
    }
    let positions = match_header(&header, columns, path, header_line)?;
    let data_start = usize::try_from(reader.position().byte())
        .unwrap_or(text.len())
        .min(text.len());
    Ok(Table {
        path,
        columns,
        positions,
        header,
        text,
        data_start,
        lines,
        what: what.to_string(),
        zone: None,
    })
}

/// The header's cells, trimmed and lower-case, for readers that pick their columns by what
/// the header holds; empty when the file has no header.
pub(crate) fn header_names(text: &str) -> Vec<String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = reader_builder(true).from_reader(text.as_bytes());
    reader
        .headers()
        .map(|h| h.iter().map(|c| c.trim().to_lowercase()).collect())
        .unwrap_or_default()
}

/// An opening quote that no quote closes: where it is, and which field of its record it
/// opens (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct OpenQuote {
    byte: usize,
    record: usize,
    field: usize,
}

/// The quote that opens a field and is never closed, if any, read by the rules the csv
/// reader follows (no comment lines, `""` inside quotes is a quote): a quote opens a field
/// only at its start, and inside an unquoted field it is an ordinary character.
///
/// The csv reader itself takes such a quote to run to the end of the file, which would turn
/// the rest of the file into one value (and the message into one about field counts).
fn unterminated_quote(text: &[u8]) -> Option<OpenQuote> {
    #[derive(Clone, Copy)]
    enum State {
        FieldStart,
        Unquoted,
        Quoted(OpenQuote),
        /// A quote seen inside quotes: it closes them unless another follows.
        QuoteInQuoted(OpenQuote),
        /// A comment line (`#` where a record would start), skipped like the reader does.
        Comment,
    }
    // Most files hold no quote at all; they cost one fast search.
    if !text.contains(&b'"') {
        return None;
    }
    let (mut record, mut field) = (0usize, 0usize);
    let mut state = State::FieldStart;
    for (i, &c) in text.iter().enumerate() {
        let line_end = c == b'\n' || c == b'\r';
        state = match state {
            State::Quoted(q) if c == b'"' => State::QuoteInQuoted(q),
            State::Quoted(q) => State::Quoted(q),
            State::QuoteInQuoted(q) if c == b'"' => State::Quoted(q),
            State::Comment if !line_end => State::Comment,
            State::Comment => State::FieldStart,
            State::FieldStart if c == b'#' && field == 0 => State::Comment,
            State::FieldStart if c == b'"' => State::Quoted(OpenQuote {
                byte: i,
                record,
                field,
            }),
            _ if c == b',' => {
                field += 1;
                State::FieldStart
            }
            _ if line_end => {
                // Blank lines (and the "\n" of "\r\n") end no record.
                if field > 0 || !matches!(state, State::FieldStart) {
                    record += 1;
                }
                field = 0;
                State::FieldStart
            }
            _ => State::Unquoted,
        };
    }
    match state {
        State::Quoted(q) => Some(q),
        _ => None,
    }
}

fn quote_error(text: &str, path: &Path, lines: &LineIndex<'_>, q: OpenQuote) -> InputError {
    let line = lines.of_byte(q.byte as u64).unwrap_or(1);
    let e = InputError::new(
        path,
        format!(
            "unterminated quote starting at line {line}: no quote closes it, so the rest of the \
             file would be one value; close the quote (a quote inside a quoted value is \
             written twice, \"\") or remove it"
        ),
    )
    .with_line(line);
    if q.record == 0 {
        return e;
    }
    match header_names_original(text).get(q.field) {
        Some(name) if !name.is_empty() => e.with_field(name.clone()),
        _ => e,
    }
}

/// The header's cells, trimmed, as the file spells them.
fn header_names_original(text: &str) -> Vec<String> {
    let mut reader = reader_builder(true).from_reader(text.as_bytes());
    reader
        .headers()
        .map(|h| h.iter().map(|c| c.trim().to_string()).collect())
        .unwrap_or_default()
}

fn reader_builder(headers: bool) -> csv::ReaderBuilder {
    let mut b = csv::ReaderBuilder::new();
    // No reader-side trimming: it copies every record; `Row::text` trims the fields it reads.
    // Lines starting with `#` are comments, in the header position too.
    b.has_headers(headers).flexible(true).comment(Some(b'#'));
    b
}

/// Big data sections are split into chunks at line ends and parsed in parallel; below this
/// size one thread is faster.
const CHUNK_BYTES: usize = 1 << 20;

impl<'a> Table<'a> {
    /// The table with `zone` for its times that give no UTC offset.
    pub(crate) fn with_zone(mut self, zone: Option<time::Zone>) -> Self {
        self.zone = zone;
        self
    }

    /// Byte ranges of the data section that parse independently: split at line ends,
    /// which is only safe when no field is quoted (a quoted field may hold a line end).
    fn chunks(&self) -> Vec<(usize, usize)> {
        let (start, end) = (self.data_start, self.text.len());
        let data = &self.text.as_bytes()[start..end];
        if data.len() < 2 * CHUNK_BYTES || data.contains(&b'"') {
            return vec![(start, end)];
        }
        let mut out = Vec::new();
        let mut from = start;
        while end - from > CHUNK_BYTES {
            let probe = from + CHUNK_BYTES;
            match self.text.as_bytes()[probe..end]
                .iter()
                .position(|&c| c == b'\n')
            {
                Some(i) => {
                    out.push((from, probe + i + 1));
                    from = probe + i + 1;
                }
                None => break,
            }
        }
        out.push((from, end));
        out
    }

    /// Parses the rows of `start..end` in order: the good ones through `f`, the bad ones
    /// (a bad value, a row with the wrong number of fields) kept with their error.
    /// `owner` names the column (e.g. the sensor) a
    /// bad row is counted against, where its value can be read.
    fn parse_chunk<T>(
        &self,
        (start, end): (usize, usize),
        f: &(dyn Fn(&Row<'_, '_>) -> Result<T, InputError> + Sync),
        owner: Option<&str>,
    ) -> (Vec<T>, Vec<BadRow>) {
        let mut reader = reader_builder(false).from_reader(&self.text.as_bytes()[start..end]);
        let mut record = StringRecord::new();
        let mut out = Vec::new();
        let mut bad = Vec::new();
        let mut cursor = LineCursor::default();
        loop {
            match reader.read_record(&mut record) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => {
                    // The reader's place is lost: nothing after this can be trusted.
                    let error = csv_error(self.path, &self.lines, &e, start);
                    let line = error.line.unwrap_or(0);
                    bad.push(self.bad_row(line, error, None));
                    break;
                }
            }
            let line = record
                .position()
                .and_then(|p| {
                    self.lines
                        .of_byte_from(p.byte() + start as u64, &mut cursor)
                })
                .unwrap_or(0);
            let row = Row {
                table: self,
                line,
                record: &record,
            };
            // A row of the wrong width has its fields out of place: no owner is read.
            let aligned = record.len() == self.header.len();
            let result = if aligned {
                f(&row)
            } else {
                Err(self.width_error(record.len(), line))
            };
            match result {
                Ok(v) => out.push(v),
                Err(error) => {
                    let who = owner
                        .filter(|_| aligned)
                        .and_then(|o| row.text(o).ok().flatten().map(str::to_string));
                    bad.push(self.bad_row(line, error, who));
                }
            }
        }
        (out, bad)
    }

    fn bad_row(&self, line: usize, error: InputError, owner: Option<String>) -> BadRow {
        BadRow {
            line,
            owner,
            text: self.lines.text_of(line, MAX_REJECT_BYTES),
            error,
        }
    }

    /// The zone of times that give no UTC offset.
    pub(crate) fn zone(&self) -> Option<time::Zone> {
        self.zone
    }

    /// The width of the header: a row of another width is a bad row.
    pub(crate) fn width(&self) -> usize {
        self.header.len()
    }

    /// The position in a record of column `name`, if the header has it.
    pub(crate) fn column(&self, name: &str) -> Option<usize> {
        self.position(name)
    }

    /// Runs the rule `f` on one record (a data row read elsewhere, at `line`, whose raw
    /// bytes without their line end are `raw`) as [`Table::map_rows_all`] runs it on each
    /// of its own: the value, or the bad row with its error, owner and text.
    pub(crate) fn one_row<T>(
        &self,
        record: &StringRecord,
        line: usize,
        raw: &[u8],
        owner: &str,
        f: impl Fn(&Row<'_, '_>) -> Result<T, InputError>,
    ) -> Result<T, Box<BadRow>> {
        let row = Row {
            table: self,
            line,
            record,
        };
        let aligned = record.len() == self.header.len();
        let result = if aligned {
            f(&row)
        } else {
            Err(self.width_error(record.len(), line))
        };
        result.map_err(|error| {
            let who = Some(owner)
                .filter(|_| aligned)
                .and_then(|o| row.text(o).ok().flatten().map(str::to_string));
            Box::new(BadRow {
                line,
                owner: who,
                text: reject_text(raw),
                error,
            })
        })
    }

    fn width_error(&self, len: usize, line: usize) -> InputError {
        InputError::new(
            self.path,
            format!(
                "this row has {len} fields but the header has {}",
                self.header.len()
            ),
        )
        .with_line(line)
    }

    fn map_chunks<T: Send>(
        &self,
        f: &(dyn Fn(&Row<'_, '_>) -> Result<T, InputError> + Sync),
        owner: Option<&str>,
    ) -> (Vec<T>, Vec<BadRow>) {
        use rayon::prelude::*;
        let chunks = self.chunks();
        let parts: Vec<(Vec<T>, Vec<BadRow>)> = if chunks.len() == 1 {
            vec![self.parse_chunk(chunks[0], f, owner)]
        } else {
            chunks
                .par_iter()
                .map(|&c| self.parse_chunk(c, f, owner))
                .collect()
        };
        // One chunk is returned as it is, and several are joined into one allocation of
        // the right size: a big file's rows are never held twice over while growing.
        if parts.len() == 1 {
            return parts.into_iter().next().unwrap_or_default();
        }
        let mut out = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
        let mut bad = Vec::new();
        for (rows, b) in parts {
            out.extend(rows);
            bad.extend(b);
        }
        (out, bad)
    }

    /// Maps every data row, in file order, through `f`, in parallel for big files. A file
    /// with bad rows is refused by the error of the earliest, which also tells how many
    /// there are and the first few others ([`crate::badrows::LISTED_BAD_ROWS`]), so that one
    /// run names them all (a track or a truth file is all or nothing: a sample left out
    /// would change the path).
    pub(crate) fn map_rows<T: Send>(
        &self,
        f: impl Fn(&Row<'_, '_>) -> Result<T, InputError> + Sync,
    ) -> Result<Vec<T>, InputError> {
        let (out, bad) = self.map_chunks(&f, None);
        let n = bad.len();
        let mut bad = bad.into_iter();
        if let Some(first) = bad.next() {
            let mut e = first.error;
            if n > 1 {
                e.message
                    .push_str(&format!(" ({n} bad rows in this file; the others:"));
                let listed = crate::badrows::LISTED_BAD_ROWS.saturating_sub(1);
                for b in bad.by_ref().take(listed) {
                    e.message.push_str(&format!("\n  {}", b.error));
                }
                if n - 1 > listed {
                    e.message
                        .push_str(&format!("\n  ... and {} more", n - 1 - listed));
                }
                e.message.push(')');
            }
            return Err(e);
        }
        if out.is_empty() {
            return Err(self.no_rows());
        }
        Ok(out)
    }

    /// Maps every data row through `f` like [`Table::map_rows`], but goes on past bad rows
    /// and returns them all, in file order, beside the good ones; each is counted against
    /// the value of column `owner` where it can be read.
    pub(crate) fn map_rows_all<T: Send>(
        &self,
        owner: &str,
        f: impl Fn(&Row<'_, '_>) -> Result<T, InputError> + Sync,
    ) -> Result<(Vec<T>, Vec<BadRow>), InputError> {
        let (out, bad) = self.map_chunks(&f, Some(owner));
        if out.is_empty() && bad.is_empty() {
            return Err(self.no_rows());
        }
        Ok((out, bad))
    }

    pub(crate) fn no_rows(&self) -> InputError {
        InputError::new(
            self.path,
            format!("no {}: the file has a header but no data rows", self.what),
        )
    }
}

/// The most bytes of a bad row's text kept for the rejects file.
const MAX_REJECT_BYTES: usize = 4096;

/// Where a pass over increasing offsets last was, for [`LineIndex::of_byte_from`].
#[derive(Default)]
struct LineCursor(Option<usize>);

/// Line numbers from byte offsets.
///
/// The csv crate's own line count is off after CRLF line ends and blank lines, while its
/// byte offsets are right up to the line end before the record; so lines are counted here.
struct LineIndex<'t> {
    text: &'t [u8],
    /// Byte offset of the start of each line.
    starts: Vec<usize>,
}

impl<'t> LineIndex<'t> {
    fn new(text: &'t str) -> Self {
        let text = text.as_bytes();
        let mut starts = vec![0];
        for (i, &c) in text.iter().enumerate() {
            // "\r\n", "\n" and a lone "\r" each end a line.
            let ends = c == b'\n' || (c == b'\r' && text.get(i + 1) != Some(&b'\n'));
            if ends {
                starts.push(i + 1);
            }
        }
        LineIndex { text, starts }
    }

    fn of_byte(&self, byte: u64) -> Option<usize> {
        let at = self.record_start(usize::try_from(byte).ok()?);
        Some(self.starts.partition_point(|&s| s <= at))
    }

    /// Where the record whose reader position is `at` starts: the offset may point at the
    /// end of the previous line, at blank lines or at comment lines (`#` first), which the
    /// reader skipped.
    fn record_start(&self, mut at: usize) -> usize {
        loop {
            while matches!(self.text.get(at), Some(b'\r' | b'\n')) {
                at += 1;
            }
            let line_start = at == 0 || matches!(self.text.get(at - 1), Some(b'\r' | b'\n'));
            if !(line_start && self.text.get(at) == Some(&b'#')) {
                return at;
            }
            match self.text[at..]
                .iter()
                .position(|&c| c == b'\n' || c == b'\r')
            {
                Some(k) => at += k,
                None => return self.text.len(),
            }
        }
    }

    /// [`LineIndex::of_byte`] for increasing offsets: walks on from the last answer
    /// instead of searching, which makes a pass over a big file linear.
    fn of_byte_from(&self, byte: u64, cursor: &mut LineCursor) -> Option<usize> {
        let at = self.record_start(usize::try_from(byte).ok()?);
        let mut k = match cursor.0 {
            Some(k) if self.starts.get(k).is_some_and(|&s| s <= at) => k,
            _ => self.starts.partition_point(|&s| s <= at).saturating_sub(1),
        };
        while self.starts.get(k + 1).is_some_and(|&s| s <= at) {
            k += 1;
        }
        cursor.0 = Some(k);
        Some(k + 1)
    }

    /// The text of 1-based line `line`, without its line end, cut to at most `max` bytes
    /// (at a character boundary).
    fn text_of(&self, line: usize, max: usize) -> String {
        let Some(&from) = line.checked_sub(1).and_then(|i| self.starts.get(i)) else {
            return String::new();
        };
        let to = self.starts.get(line).copied().unwrap_or(self.text.len());
        let raw = &self.text[from..to.max(from)];
        let raw = raw.strip_suffix(b"\n").unwrap_or(raw);
        cut_text(raw, max)
    }

    fn of_record(&self, r: &StringRecord) -> Option<usize> {
        r.position().and_then(|p| self.of_byte(p.byte()))
    }
}

/// A bad row's text as the rejects file keeps it: its bytes without the line end, cut to
/// [`MAX_REJECT_BYTES`] at a character boundary.
pub(crate) fn reject_text(raw: &[u8]) -> String {
    let raw = raw.strip_suffix(b"\n").unwrap_or(raw);
    cut_text(raw, MAX_REJECT_BYTES)
}

/// `raw` without a final `\r`, cut to at most `max` bytes at a character boundary.
fn cut_text(raw: &[u8], max: usize) -> String {
    let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
    let mut end = raw.len().min(max);
    while end > 0 && std::str::from_utf8(&raw[..end]).is_err() {
        end -= 1;
    }
    String::from_utf8_lossy(&raw[..end]).into_owned()
}

/// `offset`: where in the text the failing reader started.
fn csv_error(path: &Path, lines: &LineIndex<'_>, e: &csv::Error, offset: usize) -> InputError {
    let line = e
        .position()
        .and_then(|p| lines.of_byte(p.byte() + offset as u64));
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("this row has {len} fields but the header has {expected_len}"),
        _ => e.to_string(),
    };
    let err = InputError::new(path, message);
    match line {
        Some(l) => err.with_line(l),
        None => err,
    }
}

/// Other names a column goes by in files from other tools, matched like the name itself.
const ALIASES: &[(&str, &[&str])] = &[
    ("sensor", &["sensor_id", "sensorid", "sensor_name"]),
    ("bearing", &["azimuth", "bearing_deg", "azimuth_deg"]),
    ("time", &["timestamp", "time_s", "datetime"]),
    ("target", &["target_id"]),
    ("sigma", &["sigma_deg"]),
    ("lat", &["latitude"]),
    ("lon", &["longitude", "lng"]),
    ("alt", &["altitude", "ele", "elevation"]),
];

/// The other names of column `name`.
fn aliases(name: &str) -> &'static [&'static str] {
    ALIASES
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(&[], |(_, a)| a)
}

fn known_list(columns: &[Column]) -> String {
    columns
        .iter()
        .map(|c| c.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The positions of `columns` in `header` (names and aliases, case-insensitive), with
/// the messages of a header that repeats, lacks or mistypes a column: the one header rule
/// of a file and of named columns ([`crate::reports::columns`]).
pub(crate) fn match_header(
    header: &[String],
    columns: &[Column],
    path: &Path,
    line: usize,
) -> Result<Vec<Option<usize>>, InputError> {
    let lower: Vec<String> = header.iter().map(|h| h.to_lowercase()).collect();
    // The first column of each name: a wide header is checked in linear time.
    let mut first: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for (k, name) in lower.iter().enumerate() {
        // Unnamed columns get their own message below.
        if name.is_empty() {
            continue;
        }
        if let Some(&i) = first.get(name.as_str()) {
            let field = header.get(i).map_or(name.as_str(), String::as_str);
            return Err(InputError::at(
                path,
                line,
                field,
                format!(
                    "column '{field}' appears twice (columns {} and {})",
                    i + 1,
                    k + 1
                ),
            ));
        }
        first.insert(name.as_str(), k);
    }
    let mut positions: Vec<Option<usize>> = Vec::with_capacity(columns.len());
    for c in columns {
        let names = std::iter::once(c.name).chain(aliases(c.name).iter().copied());
        let found: Vec<usize> = names.filter_map(|n| first.get(n).copied()).collect();
        if let [a, b, ..] = found.as_slice() {
            let (a, b) = ((*a).min(*b), (*a).max(*b));
            return Err(InputError::at(
                path,
                line,
                header.get(b).map_or(c.name, String::as_str),
                format!(
                    "columns '{}' and '{}' both give the {}: keep one",
                    header.get(a).map_or("", String::as_str),
                    header.get(b).map_or("", String::as_str),
                    c.name
                ),
            ));
        }
        positions.push(found.first().copied());
    }
    let is_known = |n: &str| {
        columns
            .iter()
            .any(|c| c.name == n || aliases(c.name).contains(&n))
    };

    let missing: Vec<&Column> = columns
        .iter()
        .zip(&positions)
        .filter(|(c, p)| c.required && p.is_none())
        .map(|(c, _)| c)
        .collect();
    if let Some(first) = missing.first() {
        let names = missing
            .iter()
            .map(|c| format!("'{}'", c.name))
            .collect::<Vec<_>>()
            .join(", ");
        let plural = if missing.len() > 1 { "s" } else { "" };
        let found = header.join(", ");
        let mut hints: Vec<String> = missing
            .iter()
            .filter_map(|c| {
                let unknown = header
                    .iter()
                    .zip(&lower)
                    .filter(|(_, l)| !is_known(l))
                    .map(|(h, l)| (h.as_str(), l.as_str()));
                closest(c.name, unknown).map(|h| format!("did you mean '{h}' for '{}'?", c.name))
            })
            .collect();
        if let [only] = header {
            for sep in [';', '\t', '|'] {
                if only.contains(sep) {
                    let shown = if sep == '\t' {
                        "tab".to_string()
                    } else {
                        format!("'{sep}'")
                    };
                    hints.push(format!(
                        "the file seems to separate columns by {shown}; senloc reads \
                         comma-separated values"
                    ));
                }
            }
        }
        let hints = if hints.is_empty() {
            String::new()
        } else {
            format!("; {}", hints.join("; "))
        };
        return Err(InputError::at(
            path,
            line,
            first.name,
            format!("missing column{plural} {names} (found: {found}{hints})"),
        ));
    }

    for (i, (h, l)) in header.iter().zip(&lower).enumerate() {
        if is_known(l) {
            continue;
        }
        if l.is_empty() {
            return Err(InputError::new(
                path,
                format!(
                    "column {} of the header has no name (a trailing comma?); known columns: {}",
                    i + 1,
                    known_list(columns)
                ),
            )
            .with_line(line));
        }
        // Prefer the known columns the header lacks: those are what a typo hides.
        let absent = columns
            .iter()
            .zip(&positions)
            .filter(|(_, p)| p.is_none())
            .map(|(c, _)| (c.name, c.name));
        let hint = closest(l, absent)
            .map(|c| format!(" (did you mean '{c}'?)"))
            .unwrap_or_default();
        return Err(InputError::at(
            path,
            line,
            h,
            format!(
                "column '{h}' is not one senloc reads{hint}; known columns: {}",
                known_list(columns)
            ),
        ));
    }
    Ok(positions)
}

/// The candidate (shown, lower-case) closest to `target`, if close enough to be a typo.
fn closest<'c>(
    target: &str,
    candidates: impl Iterator<Item = (&'c str, &'c str)>,
) -> Option<&'c str> {
    // A distance as large as the longer name means nothing is shared: 'w' is not "almost"
    // 'x'.
    let n = target.chars().count();
    candidates
        .map(|(shown, lower)| {
            (
                levenshtein(target, lower),
                lower.chars().count().max(n),
                shown,
            )
        })
        .filter(|&(d, longer, _)| d <= 2 && d < longer)
        .map(|(d, _, shown)| (d, shown))
        .min_by_key(|&(d, _)| d)
        .map(|(_, shown)| shown)
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// A number as `str::parse::<f64>` reads it (`None` where it reads none), the one number
/// parser of the tables: a plain decimal of at most 19 digits whose digits fit a double
/// exactly (up to 2^53) and whose fraction has at most 22 digits is one correctly rounded
/// division of two exact doubles (Clinger's fast path), so it gives the bits std gives;
/// everything else (exponents, long mantissas, `inf`, `nan`, odd forms) is std's.
pub(crate) fn decimal(s: &str) -> Option<f64> {
    /// Powers of ten that a double holds exactly.
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let b = s.as_bytes();
    let (negative, d) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        Some(b'+') => (false, &b[1..]),
        _ => (false, b),
    };
    if !d.is_empty() && d.len() <= 20 {
        // Digits, a point, digits: wrapping, as more than 19 digits are std's anyway.
        let mut m: u64 = 0;
        let mut i = 0;
        digits(d, &mut i, &mut m);
        let whole = i;
        let mut scale = 0;
        let mut plain = whole > 0;
        if plain && i < d.len() {
            // A point with digits on both sides: "1." and ".5" are std's.
            plain = d[i] == b'.';
            i += 1;
            let from = i;
            digits(d, &mut i, &mut m);
            scale = i - from;
            plain &= scale > 0 && i == d.len();
        }
        if plain && whole + scale <= 19 && m <= 1 << 53 && scale < POW10.len() {
            let v = m as f64 / POW10[scale];
            return Some(if negative { -v } else { v });
        }
    }
    s.parse::<f64>().ok()
}

/// The decimal digits of `d` from `*i` on added to `m` (wrapping), `*i` moved past them:
/// eight at a time where eight follow (the digits of a word turned into their value by
/// three multiplications, as fast_float does), which halves the chain of multiplications
/// a long number costs.
fn digits(d: &[u8], i: &mut usize, m: &mut u64) {
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    while let Some(w) = d.get(*i..*i + 8) {
        let mut lanes = [0u8; 8];
        lanes.copy_from_slice(w);
        let b = u64::from_le_bytes(lanes);
        // Every byte 0x30 to 0x39: its high nibble 3, and 3 still once 6 is added.
        let all_digits = (b & 0xF0F0_F0F0_F0F0_F0F0) == ZEROS
            && (b.wrapping_add(0x0606_0606_0606_0606) & 0xF0F0_F0F0_F0F0_F0F0) == ZEROS;
        if !all_digits {
            break;
        }
        let v = b - ZEROS;
        let v = v.wrapping_mul(10).wrapping_add(v >> 8);
        let v = (v & 0x0000_00FF_0000_00FF)
            .wrapping_mul(100 + (1_000_000 << 32))
            .wrapping_add(((v >> 16) & 0x0000_00FF_0000_00FF).wrapping_mul(1 + (10_000 << 32)))
            >> 32;
        *m = m.wrapping_mul(100_000_000).wrapping_add(v);
        *i += 8;
    }
    while let Some(c) = d.get(*i).filter(|c| c.is_ascii_digit()) {
        *m = m.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
        *i += 1;
    }
}

/// One data row of a table, with located accessors for its values.
pub(crate) struct Row<'t, 'r> {
    table: &'t Table<'t>,
    pub line: usize,
    record: &'r StringRecord,
}

impl Table<'_> {
    /// The error of a row met again after [`Table::map_rows`], located at its line and
    /// spelled as the header spells the column; building it only when needed keeps the
    /// per-row cost of big files down.
    pub(crate) fn error_at(
        &self,
        line: usize,
        field: &str,
        message: impl Into<String>,
    ) -> InputError {
        let shown = self
            .position(field)
            .and_then(|p| self.header.get(p))
            .map_or(field, String::as_str);
        InputError::at(self.path, line, shown, message)
    }

    pub(crate) fn has(&self, name: &str) -> bool {
        self.position(name).is_some()
    }

    fn position(&self, name: &str) -> Option<usize> {
        self.columns
            .iter()
            .position(|c| c.name == name)
            .and_then(|i| self.positions.get(i).copied().flatten())
    }
}

impl Row<'_, '_> {
    pub(crate) fn error(&self, field: &str, message: impl Into<String>) -> InputError {
        InputError::at(self.table.path, self.line, self.shown(field), message)
    }

    /// The column's name as the header spells it, so the user finds it in the file.
    fn shown<'s>(&'s self, name: &'s str) -> &'s str {
        self.table
            .position(name)
            .and_then(|p| self.table.header.get(p))
            .map_or(name, String::as_str)
    }

    /// The non-empty text of a column; `None` when the header has no such column.
    pub(crate) fn text(&self, name: &str) -> Result<Option<&str>, InputError> {
        let Some(pos) = self.table.position(name) else {
            return Ok(None);
        };
        // A cell senloc's writers quoted against spreadsheet formulas reads as it was.
        match self.record.get(pos).map(|v| crate::write::uncell(v.trim())) {
            Some(v) if !v.is_empty() => Ok(Some(v)),
            _ => Err(self.error(name, "the value is empty")),
        }
    }

    /// The text of a column a row may leave empty: an optional value of one fix (a track's
    /// HDOP or altitude, which GPX and NMEA leave out fix by fix, and which an export of
    /// fixes with and without one leaves empty); `None` when empty or not in the header.
    pub(crate) fn optional_text(&self, name: &str) -> Option<&str> {
        let pos = self.table.position(name)?;
        self.record
            .get(pos)
            .map(|v| crate::write::uncell(v.trim()))
            .filter(|v| !v.is_empty())
    }

    /// [`Self::number`] of a column a row may leave empty ([`Self::optional_text`]).
    pub(crate) fn optional_number(&self, name: &str) -> Result<Option<f64>, InputError> {
        match self.optional_text(name) {
            Some(_) => self.number(name),
            None => Ok(None),
        }
    }

    pub(crate) fn required_text(&self, name: &str) -> Result<&str, InputError> {
        self.text(name)?
            .ok_or_else(|| self.error(name, "the column is missing"))
    }

    /// A finite number from a column; `None` when the header has no such column.
    pub(crate) fn number(&self, name: &str) -> Result<Option<f64>, InputError> {
        let Some(v) = self.text(name)? else {
            return Ok(None);
        };
        match decimal(v) {
            Some(x) if x.is_finite() => Ok(Some(x)),
            Some(_) => Err(self.error(name, format!("{} is not a finite number", show_value(v)))),
            None => Err(self.error(name, format!("{} is not a number", show_value(v)))),
        }
    }

    pub(crate) fn required_number(&self, name: &str) -> Result<f64, InputError> {
        self.number(name)?
            .ok_or_else(|| self.error(name, "the column is missing"))
    }

    /// A time from a required column: seconds, or an RFC 3339 time.
    pub(crate) fn time(&self, name: &str) -> Result<TimeValue, InputError> {
        let v = self.required_text(name)?;
        time_cell(v, self.table.zone, |m| self.error(name, m))
    }
}

/// A time cell `v` read by the time reader in `zone`: the time, or `error` of its message
/// (a long value cut) with the zone's hint where `v` gives no UTC offset.
pub(crate) fn time_cell(
    v: &str,
    zone: Option<time::Zone>,
    error: impl FnOnce(String) -> InputError,
) -> Result<TimeValue, InputError> {
    time::parse_time_in_zone(v, zone).map_err(|m| {
        // The time reader's message quotes the value whole; a long one is cut here.
        let m = if v.chars().nth(SHOWN_CHARS).is_some() {
            m.replacen(&format!("'{v}'"), &show_value(v), 1)
        } else {
            m
        };
        let e = error(m);
        if time::lacks_offset(v) {
            e.with_hint(crate::error::InputHint::TimeZone)
        } else {
            e
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance() {
        assert_eq!(levenshtein("weight", "wieght"), 2);
        assert_eq!(levenshtein("bearing", "bering"), 1);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(levenshtein("time", "time"), 0);
    }

    #[test]
    fn decimals_read_as_std_reads_them() {
        for s in [
            "0",
            "-0",
            "+0",
            "1",
            "-1.5",
            "8.907825393007483",
            "10.617461616381135",
            "9007199254740992",
            "9007199254740993",
            "0.1",
            "1.",
            ".5",
            "1e3",
            "12345678901234567890",
            "1234567890123456789",
            "0.0000000000000000000001",
            "00000000000000000001.5",
            "inf",
            "-NaN",
            "",
            "-",
            "+",
            ".",
            "1..2",
            "1.2.3",
            "1,5",
            " 1",
            "1_0",
            "0x10",
        ] {
            assert_eq!(
                decimal(s).map(f64::to_bits),
                s.parse::<f64>().ok().map(f64::to_bits),
                "{s:?}"
            );
        }
    }

    proptest::proptest! {
        #[test]
        fn every_decimal_std_reads_gives_its_bits(
            s in "[+-]?[0-9]{0,22}(\\.[0-9]{0,24})?",
            x in proptest::num::f64::ANY,
        ) {
            proptest::prop_assert_eq!(
                decimal(&s).map(f64::to_bits),
                s.parse::<f64>().ok().map(f64::to_bits)
            );
            for t in [x.to_string(), format!("{x:e}"), format!("{x:.3}")] {
                proptest::prop_assert_eq!(
                    decimal(&t).map(f64::to_bits),
                    t.parse::<f64>().ok().map(f64::to_bits)
                );
            }
        }
    }

    #[test]
    fn no_suggestion_for_one_letter_names() {
        assert_eq!(closest("w", [("x", "x"), ("y", "y")].into_iter()), None);
        assert_eq!(closest("tim", [("time", "time")].into_iter()), Some("time"));
    }
}
