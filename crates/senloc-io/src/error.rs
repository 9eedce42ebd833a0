//! The one error of senloc-io: what is wrong with an input file, and where.

use std::fmt;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// A problem with an input file, located as precisely as the reader could.
///
/// Displays as `{file}:{line}: field '{field}': {message}`, leaving out the parts that
/// are `None`, so that editors and terminals can jump to the spot.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{}{}", Location(self), self.message)]
pub struct InputError {
    pub file: PathBuf,
    /// 1-based line in the file; the header is line 1.
    pub line: Option<usize>,
    /// The column (as named in the header) or the field the problem is in.
    pub field: Option<String>,
    pub message: String,
    /// What the user can give to fix it, where a front end has words for it: typed, so
    /// that this crate names no flag (the CLI renders it as one, the station as a
    /// setting); not part of the displayed message.
    pub hint: Option<InputHint>,
}

/// A setting that fixes an input error, for the front end to name in its own terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputHint {
    /// The WGS84 origin of the local frame (the point where x = y = 0).
    Origin,
    /// The UTC time of second 0 of the inputs in seconds.
    TimeEpoch,
    /// The UTC offset of times that give none.
    TimeZone,
    /// The sensors' ground altitude.
    GroundAlt,
    /// The speed a planned route without times is flown at.
    Speed,
}

impl InputError {
    /// An error about the file as a whole.
    pub fn new(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        InputError {
            file: file.into(),
            line: None,
            field: None,
            message: message.into(),
            hint: None,
        }
    }

    /// An error about one field of one line.
    pub fn at(file: &Path, line: usize, field: &str, message: impl Into<String>) -> Self {
        InputError::new(file, message)
            .with_line(line)
            .with_field(field)
    }

    pub fn with_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }

    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }

    pub fn with_hint(mut self, hint: InputHint) -> Self {
        self.hint = Some(hint);
        self
    }
}

/// The most characters of a value from a file that a message repeats whole; a longer value
/// (a run-away quoted cell can be megabytes) is cut by [`show_value`].
pub const SHOWN_CHARS: usize = 80;

/// How many characters of a longer value [`show_value`] keeps.
const KEPT_CHARS: usize = 60;

/// serde_json's words for an error without the " at line L column C" they end with: each
/// reader of JSON names the place itself, before the message and in its file's own lines
/// (a file read from past a byte-order mark or blank lines, a line of a larger file), so
/// the place is never said twice or twice differently.
pub fn json_words(e: &serde_json::Error) -> String {
    let words = e.to_string();
    match words.rsplit_once(" at line ") {
        Some((w, _)) => w.to_string(),
        None => words,
    }
}

/// A value from a file as a message shows it: in quotes, whole when it has at most
/// [`SHOWN_CHARS`] characters, else its first characters, an ellipsis and its length.
/// Control characters are escaped so that the message stays on one line.
///
/// ```
/// use senloc_io::error::show_value;
/// assert_eq!(show_value("north"), "'north'");
/// assert_eq!(show_value("a\tb"), "'a\\tb'");
/// let long = "9".repeat(1000);
/// assert_eq!(show_value(&long), format!("'{}…' (1000 characters)", "9".repeat(60)));
/// ```
pub fn show_value(value: &str) -> String {
    let long = value.chars().nth(SHOWN_CHARS).is_some();
    let kept = if long { KEPT_CHARS } else { SHOWN_CHARS };
    let mut out = String::with_capacity(kept + 24);
    out.push('\'');
    for c in value.chars().take(kept) {
        if hidden(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if long {
        out.push_str(&format!("…' ({} characters)", value.chars().count()));
    } else {
        out.push('\'');
    }
    out
}

/// Whether a character is shown escaped: a control character (C0, DEL, C1), which would
/// move a terminal's cursor, colour its text or end a line, and which XML 1.0 cannot carry
/// (most C0 controls not even as a reference); and U+FFFE and U+FFFF, which XML cannot
/// carry either.
fn hidden(c: char) -> bool {
    c.is_control() || c == '\u{fffe}' || c == '\u{ffff}'
}

/// Text from a file as a terminal table, a KML document or a GPX name shows it: each
/// control character (and U+FFFE, U+FFFF) replaced by its Rust escape as visible text, `\t`,
/// `\u{1b}`; everything else as it is. An id that holds `\u{1b}` as text looks the same
/// there: these outputs are for reading, and JSON and CSV keep every id exactly.
///
/// ```
/// use senloc_io::error::visible;
/// assert_eq!(visible("DR100"), "DR100");
/// assert_eq!(visible("a\u{1b}[31mb\u{1}"), "a\\u{1b}[31mb\\u{1}");
/// ```
pub fn visible(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(hidden) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if hidden(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// A number as a message shows it: as Rust prints it (the shortest text that reads back
/// the same) between 1e-4 and 1e15, in scientific notation outside (`1e308`, not 309
/// digits).
///
/// ```
/// use senloc_io::error::show_number;
/// assert_eq!(show_number(1e308), "1e308");
/// assert_eq!(show_number(-2.5e-7), "-2.5e-7");
/// assert_eq!(show_number(12.25), "12.25");
/// assert_eq!(show_number(0.0), "0");
/// ```
pub fn show_number(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// The `{file}:{line}: field '{field}': ` prefix of the message.
struct Location<'a>(&'a InputError);

impl fmt::Display for Location<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = self.0;
        write!(f, "{}", e.file.display())?;
        if let Some(line) = e.line {
            write!(f, ":{line}")?;
        }
        if let Some(field) = &e.field {
            write!(f, ": field '{field}'")?;
        }
        write!(f, ": ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_leaves_out_missing_parts() {
        let p = Path::new("r.csv");
        assert_eq!(
            InputError::at(p, 3, "time", "'x' is not a number").to_string(),
            "r.csv:3: field 'time': 'x' is not a number"
        );
        assert_eq!(
            InputError::new(p, "no reports").with_line(1).to_string(),
            "r.csv:1: no reports"
        );
        assert_eq!(
            InputError::new(p, "no reports")
                .with_field("target")
                .to_string(),
            "r.csv: field 'target': no reports"
        );
        assert_eq!(InputError::new(p, "empty").to_string(), "r.csv: empty");
    }

    #[test]
    fn values_are_cut_and_numbers_readable() {
        let v = "x".repeat(SHOWN_CHARS);
        assert_eq!(show_value(&v), format!("'{v}'"));
        let v = "é".repeat(SHOWN_CHARS + 1);
        let shown = show_value(&v);
        assert_eq!(
            shown,
            format!(
                "'{}…' ({} characters)",
                "é".repeat(KEPT_CHARS),
                SHOWN_CHARS + 1
            )
        );
        assert_eq!(show_value("a\nb"), "'a\\nb'");
        assert_eq!(show_number(1e308), "1e308");
        assert_eq!(show_number(f64::MAX), "1.7976931348623157e308");
        assert_eq!(show_number(1e15), "1e15");
        assert_eq!(show_number(999_999_999_999_999.0), "999999999999999");
        assert_eq!(show_number(1e-5), "1e-5");
        assert_eq!(show_number(0.0001), "0.0001");
        assert_eq!(show_number(-0.0), "-0");
    }
}
