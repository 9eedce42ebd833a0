//! Reading station bearings for emitter fixes: `group,x,y,bearing` (bearing in degrees,
//! from the station toward the emitter).

use std::path::Path;

use senloc_core::fix::StationBearing;

use crate::error::InputError;
use crate::table::{self, Column};

/// The columns of an observations file.
pub const OBSERVATION_COLUMNS: &[Column] = &[
    Column {
        name: "group",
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
        name: "bearing",
        required: true,
    },
];

/// The bearings of one group (one emitter), in file order, with their lines.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationGroup {
    pub group: String,
    pub bearings: Vec<StationBearing>,
    pub lines: Vec<usize>,
}

/// Reads an observations CSV, grouped by `group` in order of first appearance.
pub fn read_observations(path: &Path) -> Result<Vec<ObservationGroup>, InputError> {
    parse_observations(&crate::text::read_text(path)?, path)
}

/// Parses the text of an observations CSV; `path` is only used in messages.
pub fn parse_observations(text: &str, path: &Path) -> Result<Vec<ObservationGroup>, InputError> {
    let t = table::parse_table(text, path, OBSERVATION_COLUMNS, "observations")?;
    let mut groups: Vec<ObservationGroup> = Vec::new();
    let mut index = std::collections::HashMap::new();
    let rows = t.map_rows(|row| {
        let g = row.required_text("group")?.to_string();
        let b = StationBearing {
            x: row.required_number("x")?,
            y: row.required_number("y")?,
            bearing: row.required_number("bearing")?.to_radians(),
        };
        Ok((row.line, g, b))
    })?;
    for (line, g, b) in rows {
        let i = *index.entry(g.clone()).or_insert_with(|| {
            groups.push(ObservationGroup {
                group: g,
                bearings: Vec::new(),
                lines: Vec::new(),
            });
            groups.len() - 1
        });
        groups[i].bearings.push(b);
        groups[i].lines.push(line);
    }
    Ok(groups)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_in_order_and_errors_located() {
        let p = Path::new("o.csv");
        let g = parse_observations("group,x,y,bearing\nb,0,0,90\na,1,1,0\nb,2,2,45\n", p).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].group, "b");
        assert_eq!(g[0].lines, vec![2, 4]);
        assert_eq!(g[0].bearings[0].bearing, 90f64.to_radians());
        let e = parse_observations("group,x,y,bearing\na,0,0,north\n", p).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("bearing")));
        let e = parse_observations("group,x,y,bearng\n", p).unwrap_err();
        assert!(e.message.contains("did you mean"), "{e}");
    }
}
