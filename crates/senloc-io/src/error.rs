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
}

impl InputError {
    /// An error about the file as a whole.
    pub fn new(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        InputError {
            file: file.into(),
            line: None,
            field: None,
            message: message.into(),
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
}
