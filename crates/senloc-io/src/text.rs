//! Reading an input file as text, with a bound: every reader of senloc-io takes its file
//! through [`read_text`], which reads at most [`MAX_INPUT_BYTES`] (1 GiB) and one byte more;
//! the one other is the reports file of `load`, read a block at a time up to
//! [`crate::reports::MAX_REPORTS_BYTES`] ([`crate::reports`]'s block reader), which leaves
//! to [`read_text`] every file it would not read as this reader does.
//!
//! A regular file larger than the cap is refused from its size, before anything is read;
//! a device or a pipe (`/dev/zero`, a FIFO that never ends) is read until the cap is passed
//! and then refused, so memory stays bounded whatever the path names. Text never holds a
//! NUL byte: the first one ends the reading with an error (a binary file, UTF-16 text, or a
//! device such as `/dev/zero`), without reading on to the cap. The cap is far above what a
//! survey needs (10^7 reports are about 400 MB of CSV) and below what one machine can hold
//! once parsed.

use std::fs::File;
use std::io::{ErrorKind, Read};
use std::path::Path;

use crate::error::InputError;

/// The most bytes senloc reads from one input file: 1 GiB.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// How much is read at a time from a file whose size is not known.
const CHUNK: usize = 1 << 16;

/// Line numbers of byte offsets, counted forward from the last offset asked (offsets asked
/// in increasing order cost one pass over the text in all): the one line counter of the
/// XML readers (the GPX tracks here, the planned GPX routes of `senloc-app`).
pub struct LineCounter<'t> {
    text: &'t [u8],
    at: usize,
    line: usize,
}

impl<'t> LineCounter<'t> {
    pub fn new(text: &'t str) -> Self {
        LineCounter {
            text: text.as_bytes(),
            at: 0,
            line: 1,
        }
    }

    /// The line (from 1) of byte offset `byte` (past the end: the last line).
    pub fn of(&mut self, byte: usize) -> usize {
        let byte = byte.min(self.text.len());
        if byte < self.at {
            // Only an error looks back; count from the start.
            self.at = 0;
            self.line = 1;
        }
        let newlines = self
            .text
            .get(self.at..byte)
            .map_or(0, |s| s.iter().filter(|&&c| c == b'\n').count());
        self.line += newlines;
        self.at = byte;
        self.line
    }
}

/// Reads a whole input file as UTF-8 text, refusing one larger than [`MAX_INPUT_BYTES`],
/// one that holds a NUL byte, and one that is not UTF-8; each message names the file.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    read_text_with_limit(path, MAX_INPUT_BYTES)
}

/// [`read_text`] with another cap (`max_bytes`), for tests and for callers with their own.
pub fn read_text_with_limit(path: &Path, max_bytes: u64) -> Result<String, InputError> {
    let cannot = |e: std::io::Error| InputError::new(path, format!("cannot read the file: {e}"));
    let file = File::open(path).map_err(cannot)?;
    let meta = file.metadata().map_err(cannot)?;
    if meta.is_dir() {
        return Err(InputError::new(path, "this is a folder, not a file"));
    }
    if meta.is_file() && meta.len() > max_bytes {
        return Err(InputError::new(
            path,
            format!(
                "the file has {} bytes, more than the {} senloc reads from one input; split it",
                meta.len(),
                show_bytes(max_bytes)
            ),
        ));
    }
    // A regular file's size is a good first guess; a device or pipe starts small and grows.
    let guess = if meta.is_file() {
        usize::try_from(meta.len()).unwrap_or(0)
    } else {
        CHUNK
    };
    let mut bytes: Vec<u8> = Vec::with_capacity(guess.saturating_add(1));
    let mut reader = file.take(max_bytes.saturating_add(1));
    let mut chunk = vec![0u8; CHUNK];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(cannot(e)),
        };
        let got = chunk.get(..n).unwrap_or_default();
        if let Some(i) = got.iter().position(|&b| b == 0) {
            let at = bytes.len() + i;
            let line = 1
                + bytes.iter().filter(|&&c| c == b'\n').count()
                + got[..i].iter().filter(|&&c| c == b'\n').count();
            return Err(InputError::new(
                path,
                format!(
                    "byte {} is a NUL byte, which no text holds: this is not UTF-8 text (a \
                     binary file, UTF-16 text, or a device such as /dev/zero?); save it as \
                     UTF-8",
                    at + 1
                ),
            )
            .with_line(line));
        }
        bytes.extend_from_slice(got);
    }
    if bytes.len() as u64 > max_bytes {
        return Err(InputError::new(
            path,
            format!(
                "the input goes on past {}, the most senloc reads from one input (a device or \
                 a pipe that never ends?)",
                show_bytes(max_bytes)
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let line = 1 + e
            .as_bytes()
            .get(..valid)
            .map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
        InputError::new(path, "the file is not UTF-8 text; save it as UTF-8").with_line(line)
    })
}

/// A byte count in the largest binary unit that divides it (`1 GiB`, `64 KiB`, `1000 bytes`).
fn show_bytes(n: u64) -> String {
    for (unit, size) in [("GiB", 1u64 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)] {
        if n >= size && n % size == 0 {
            return format!("{} {unit}", n / size);
        }
    }
    format!("{n} bytes")
}

/// A small JSON document (a settings file) read into `T` by serde: at most `max_bytes`;
/// an error names the file, the line and the column, and says the text is not `what`.
pub fn parse_json_doc<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
    max_bytes: u64,
    what: &str,
) -> Result<T, String> {
    if text.len() as u64 > max_bytes {
        return Err(format!("{file}: over {max_bytes} bytes: not {what}"));
    }
    serde_json::from_str(text).map_err(|e| {
        format!(
            "{file}: line {}, column {}: not {what}: {}",
            e.line(),
            e.column(),
            crate::error::json_words(&e)
        )
    })
}

/// The line (1-based) of a JSON text where `key` is first named, else 1: where a value
/// refused after parsing is shown.
pub fn line_of_key(text: &str, key: &str) -> usize {
    let quoted = format!("\"{key}\"");
    text.find(&quoted).map_or(1, |at| {
        1 + text[..at].bytes().filter(|&b| b == b'\n').count()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_read_as_units() {
        assert_eq!(show_bytes(MAX_INPUT_BYTES), "1 GiB");
        assert_eq!(show_bytes(3 << 20), "3 MiB");
        assert_eq!(show_bytes(1000), "1000 bytes");
    }
}
