//! Bad rows of an input table: every one found in a run, so that one bad line among
//! thousands is told with all the others at once, and can be skipped and written out with
//! its reason.

use std::fmt;
use std::io::{self, Write};
use std::path::PathBuf;

use crate::error::InputError;

/// How many bad rows a message lists before it only counts the rest.
pub const LISTED_BAD_ROWS: usize = 20;

/// One row that could not be read, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct BadRow {
    /// 1-based line in its file.
    pub line: usize,
    /// The value of the row's owner column (the sensor of a report) where it could be
    /// read, so the row is counted against it.
    pub owner: Option<String>,
    /// The row as the file has it (cut at 4 KiB), for a rejects file.
    pub text: String,
    /// What is wrong, located at the file, line and field.
    pub error: InputError,
}

/// Every bad row of one file: the error of a run that was not told to skip them.
#[derive(Debug, Clone, PartialEq)]
pub struct BadRows {
    pub file: PathBuf,
    /// In file order.
    pub rows: Vec<BadRow>,
    /// Rows read well, for the message.
    pub good: usize,
}

impl BadRows {
    /// The message of every bad row: the count, the first [`LISTED_BAD_ROWS`] each in the
    /// words `each` gives it (a front end names its own options in the hints), the rest
    /// counted. The one shape of the message for every front end.
    pub fn message_with(&self, each: impl Fn(&InputError) -> String) -> String {
        let n = self.rows.len();
        let mut text = format!(
            "{}: {n} bad row{} (and {} good)",
            self.file.display(),
            if n == 1 { "" } else { "s" },
            self.good
        );
        for r in self.rows.iter().take(LISTED_BAD_ROWS) {
            text.push_str("\n  ");
            text.push_str(&each(&r.error));
        }
        if n > LISTED_BAD_ROWS {
            text.push_str(&format!("\n  ... and {} more", n - LISTED_BAD_ROWS));
        }
        text
    }
}

impl fmt::Display for BadRows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message_with(|e| e.to_string()))
    }
}

impl std::error::Error for BadRows {}

/// Writes bad rows as CSV: `file,line,field,reason,row`, the row as its file had it; each
/// text by the one rule of CSV cells ([`crate::write::cell`]: a formula is quoted).
pub fn write_rejects_csv<W: Write>(w: W, file: &str, rows: &[BadRow]) -> io::Result<()> {
    use crate::write::cell;
    let mut out = csv::WriterBuilder::new().has_headers(false).from_writer(w);
    out.write_record(["file", "line", "field", "reason", "row"])?;
    let file = cell(file);
    for r in rows {
        out.write_record([
            &file,
            &r.line.to_string(),
            &cell(r.error.field.as_deref().unwrap_or("")),
            &cell(&r.error.message),
            &cell(&r.text),
        ])?;
    }
    out.flush()
}
