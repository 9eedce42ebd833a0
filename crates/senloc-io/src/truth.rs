//! Reading truth files (`sensor,x,y[,bias_deg]`), as `senloc simulate` writes them, for
//! the bound and for comparisons.

use std::path::Path;

use crate::error::InputError;
use crate::table::{self, Column};
use crate::write::TruthRow;

/// The columns of a truth file.
pub const TRUTH_COLUMNS: &[Column] = &[
    Column {
        name: "sensor",
        required: true,
    },
    Column {
        name: "x",
        required: true,
    },
    Column {
        name: "y",
        required: true,
    },
    Column {
        name: "bias_deg",
        required: false,
    },
];

/// Reads a truth CSV; a missing `bias_deg` column reads as 0.
pub fn read_truth(path: &Path) -> Result<Vec<TruthRow>, InputError> {
    parse_truth(&crate::text::read_text(path)?, path)
}

/// Parses the text of a truth CSV; `path` is only used in messages.
pub fn parse_truth(text: &str, path: &Path) -> Result<Vec<TruthRow>, InputError> {
    let t = table::parse_table(text, path, TRUTH_COLUMNS, "sensors")?;
    t.map_rows(|row| {
        Ok(TruthRow {
            sensor: row.required_text("sensor")?.to_string(),
            x: row.required_number("x")?,
            y: row.required_number("y")?,
            bias_deg: row.number("bias_deg")?.unwrap_or(0.0),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_locates_errors() {
        let p = Path::new("truth.csv");
        let rows = parse_truth("sensor,x,y\na,1,2\n", p).unwrap();
        assert_eq!(rows[0].bias_deg, 0.0);
        let e = parse_truth("sensor,x,y,bias_deg\na,1,2,3\nb,1,q,0\n", p).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("y")));
    }
}
