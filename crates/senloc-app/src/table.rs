//! Plain-text tables for a terminal: headers, rows of cells, each column aligned to its
//! widest cell, and numbers rounded to what they mean.

/// How a column's cells line up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// A table of text cells.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TextTable {
    headers: Vec<String>,
    align: Vec<Align>,
    rows: Vec<Vec<String>>,
}

impl TextTable {
    /// A table with these column headers and alignments.
    pub fn new(columns: &[(&str, Align)]) -> Self {
        TextTable {
            headers: columns.iter().map(|c| c.0.to_string()).collect(),
            align: columns.iter().map(|c| c.1).collect(),
            rows: Vec::new(),
        }
    }

    /// Adds a row; missing cells are blank, extra ones dropped. A control character in a
    /// cell (an id from a file may hold an ANSI escape) is shown as its escape, `\u{1b}`
    /// ([`senloc_io::error::visible`]), never sent to the terminal.
    pub fn push(&mut self, mut row: Vec<String>) {
        row.resize(self.headers.len(), String::new());
        for c in &mut row {
            if let std::borrow::Cow::Owned(v) = senloc_io::error::visible(c) {
                *c = v;
            }
        }
        self.rows.push(row);
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table: the header, a rule, the rows; columns two spaces apart, the last one
    /// not padded (so that a long note does not pad every line).
    pub fn render(&self) -> String {
        let width = |s: &str| s.chars().count();
        let n = self.headers.len();
        let mut widths: Vec<usize> = self.headers.iter().map(|h| width(h)).collect();
        for r in &self.rows {
            for (w, c) in widths.iter_mut().zip(r) {
                *w = (*w).max(width(c));
            }
        }
        let line = |cells: &[String]| {
            let mut s = String::new();
            for (k, c) in cells.iter().enumerate() {
                if k > 0 {
                    s.push_str("  ");
                }
                let pad = widths[k] - width(c);
                let last = k + 1 == n;
                match self.align[k] {
                    Align::Right => {
                        s.extend(std::iter::repeat_n(' ', pad));
                        s.push_str(c);
                    }
                    Align::Left => {
                        s.push_str(c);
                        if !last {
                            s.extend(std::iter::repeat_n(' ', pad));
                        }
                    }
                }
            }
            s.truncate(s.trim_end().len());
            s.push('\n');
            s
        };
        let mut out = line(&self.headers);
        let total: usize = widths.iter().sum::<usize>() + 2 * n.saturating_sub(1);
        out.push_str(&"-".repeat(total));
        out.push('\n');
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }
}

/// The decimals that show a value whose standard deviation is `sd` to a tenth of it (0 to
/// 3 for metres; 1 when no sd is known).
pub fn decimals_for(sd: Option<f64>) -> usize {
    match sd {
        Some(s) if s.is_finite() && s > 0.0 => (1.0 - s.log10().floor()).clamp(0.0, 3.0) as usize,
        _ => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_line_up_and_the_last_is_not_padded() {
        let mut t = TextTable::new(&[
            ("id", Align::Left),
            ("x", Align::Right),
            ("note", Align::Left),
        ]);
        t.push(vec!["a".into(), "1.5".into(), "ok".into()]);
        t.push(vec!["long-id".into(), "-1234.5".into()]);
        assert_eq!(
            t.render(),
            "id             x  note\n\
             ----------------------\n\
             a            1.5  ok\n\
             long-id  -1234.5\n"
        );
        assert_eq!(t.len(), 2);
    }

    #[test]
    fn control_characters_are_shown_not_sent() {
        let mut t = TextTable::new(&[("id", Align::Left), ("n", Align::Right)]);
        t.push(vec!["a\u{1b}[31mred\u{1}".into(), "1".into()]);
        t.push(vec!["tab\there".into(), "22".into()]);
        let r = t.render();
        assert!(!r.chars().any(|c| c.is_control() && c != '\n'), "{r:?}");
        assert!(r.contains("a\\u{1b}[31mred\\u{1}   1\n"), "{r}");
        assert!(
            r.contains(&format!("tab\\there{}22\n", " ".repeat(12))),
            "{r}"
        );
    }

    #[test]
    fn numbers_rounded_to_their_meaning() {
        assert_eq!(decimals_for(Some(25.0)), 0);
        assert_eq!(decimals_for(Some(3.0)), 1);
        assert_eq!(decimals_for(Some(0.04)), 3);
        assert_eq!(decimals_for(None), 1);
    }
}
