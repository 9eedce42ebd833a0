//! Reading station bearings for emitter fixes: `group`, the station's position as `x, y`
//! (local metres) or `lat, lon` (WGS84 degrees), `bearing` (degrees, from the station
//! toward the emitter), optionally `station` (a name for messages).
//!
//! Limits: a bearing must lie within [-720, 720] degrees and a coordinate in metres within
//! 1e8 m (a value beyond is a typo or another unit, not a station); the file is read whole
//! up to [`crate::text::MAX_INPUT_BYTES`].
//!
//! Every bad row is found in one pass ([`BadRows`], through [`LoadError::BadRows`]), each
//! with its file, line and field; an error of the file as a whole (its header) is
//! [`LoadError::Input`].

use std::path::Path;

use senloc_core::fix::StationBearing;

use crate::badrows::BadRows;
use crate::error::InputError;
use crate::input::LoadError;
use crate::table::{self, Column};

/// The columns of an observations file.
pub const OBSERVATION_COLUMNS: &[Column] = &[
    Column {
        name: "group",
        required: true,
    },
    Column {
        name: "x",
        required: false,
    },
    Column {
        name: "y",
        required: false,
    },
    Column {
        name: "bearing",
        required: true,
    },
    Column {
        name: "lat",
        required: false,
    },
    Column {
        name: "lon",
        required: false,
    },
    Column {
        name: "station",
        required: false,
    },
];

/// The largest bearing magnitude (degrees) read as a bearing.
pub const MAX_BEARING_DEG: f64 = 720.0;
/// The largest coordinate magnitude (m) read as a station position in metres.
pub const MAX_COORDINATE_M: f64 = 1e8;

/// The bearings of one group (one emitter), in file order, with their lines.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationGroup {
    pub group: String,
    /// The bearings; with geodetic stations `x, y` are 0 until a frame places them.
    pub bearings: Vec<StationBearing>,
    pub lines: Vec<usize>,
    /// Each bearing's station name, when the file has a `station` column (else empty).
    pub stations: Vec<Option<String>>,
    /// Each station's latitude and longitude (degrees), when the file gives them.
    pub lat_lon: Vec<[f64; 2]>,
}

/// An observations file: its groups, in order of first appearance.
#[derive(Debug, Clone, PartialEq)]
pub struct Observations {
    /// Whether the stations are given as latitude and longitude.
    pub geodetic: bool,
    pub groups: Vec<ObservationGroup>,
}

/// Reads an observations CSV, grouped by `group` in order of first appearance.
pub fn read_observations(path: &Path) -> Result<Observations, LoadError> {
    let text = crate::text::read_text(path)?;
    let (rows, geodetic) = parse_rows(&text, path)?;
    // The text goes before the groups are made: a big file is never held beside both.
    drop(text);
    Ok(Observations {
        geodetic,
        groups: group_rows(rows, geodetic),
    })
}

/// Parses the text of an observations CSV; `path` is only used in messages.
pub fn parse_observations(text: &str, path: &Path) -> Result<Observations, LoadError> {
    let (rows, geodetic) = parse_rows(text, path)?;
    Ok(Observations {
        geodetic,
        groups: group_rows(rows, geodetic),
    })
}

/// The good rows of an observations CSV and whether its stations are geodetic, or every
/// bad row.
fn parse_rows(text: &str, path: &Path) -> Result<(Vec<Row>, bool), LoadError> {
    let t = table::parse_table(text, path, OBSERVATION_COLUMNS, "observations")?;
    let geodetic = positions_kind(
        |c| t.has(c),
        |field, message| InputError::at(path, 1, field, message),
    )
    .map_err(LoadError::Input)?;
    let with_names = t.has("station");
    let (rows, bad) = t.map_rows_all("group", |row| row_of(row, geodetic, with_names))?;
    if !bad.is_empty() {
        return Err(LoadError::BadRows(BadRows {
            file: path.to_path_buf(),
            rows: bad,
            good: rows.len(),
        }));
    }
    Ok((rows, geodetic))
}

/// Whether the stations are geodetic (`lat`, `lon`) rather than `x`, `y`, by the columns a
/// table has (`has`), or the header's error (`header_error` of the column and message):
/// both kinds given, or one of a kind's two columns missing. One rule for a file and a
/// table of named columns.
pub(crate) fn positions_kind(
    has: impl Fn(&str) -> bool,
    header_error: impl Fn(&str, String) -> InputError,
) -> Result<bool, InputError> {
    let planar = has("x") || has("y");
    let geodetic = has("lat") || has("lon");
    if planar && geodetic {
        return Err(header_error(
            if has("x") { "x" } else { "y" },
            "the stations are given both as x, y and as lat, lon: give one of them (x, y in \
             local metres, or lat, lon in WGS84 degrees)"
                .into(),
        ));
    }
    let (a, b) = if geodetic { ("lat", "lon") } else { ("x", "y") };
    for c in [a, b] {
        if !has(c) {
            return Err(header_error(
                c,
                format!(
                    "missing column '{c}': the stations' positions are columns x, y (local \
                     metres) or lat, lon (WGS84 degrees)"
                ),
            ));
        }
    }
    Ok(geodetic)
}

/// The cells of one observation row, however it is held (a CSV line, a row of named
/// columns): what [`row_of`] reads an observation from.
pub(crate) trait ObservationCells {
    /// Text that must be there (not empty).
    fn required_text(&self, field: &str) -> Result<String, InputError>;
    /// A finite number that must be there.
    fn required_number(&self, field: &str) -> Result<f64, InputError>;
    /// An error at this row and `field`.
    fn error(&self, field: &str, message: String) -> InputError;
    /// The row's 1-based line (or row) for messages.
    fn line(&self) -> usize;
}

impl ObservationCells for table::Row<'_, '_> {
    fn required_text(&self, field: &str) -> Result<String, InputError> {
        table::Row::required_text(self, field).map(str::to_string)
    }
    fn required_number(&self, field: &str) -> Result<f64, InputError> {
        table::Row::required_number(self, field)
    }
    fn error(&self, field: &str, message: String) -> InputError {
        table::Row::error(self, field, message)
    }
    fn line(&self) -> usize {
        self.line
    }
}

/// One observation row read by the value rules, in one order for every reader: the
/// group, the bearing (within [`MAX_BEARING_DEG`]), the station's position (WGS84, or
/// within [`MAX_COORDINATE_M`]), its name.
pub(crate) fn row_of(
    row: &impl ObservationCells,
    geodetic: bool,
    with_names: bool,
) -> Result<Row, InputError> {
    let (a, b) = if geodetic { ("lat", "lon") } else { ("x", "y") };
    let group = row.required_text("group")?.into();
    let deg = row.required_number("bearing")?;
    if deg.abs() > MAX_BEARING_DEG {
        return Err(row.error(
            "bearing",
            format!(
                "{deg} is not a bearing in degrees (expected within [-{MAX_BEARING_DEG}, \
                 {MAX_BEARING_DEG}])"
            ),
        ));
    }
    let (p, q) = (row.required_number(a)?, row.required_number(b)?);
    if geodetic {
        crate::geo::check_geodetic(p, q, 0.0).map_err(|e| {
            let field = if (-90.0..=90.0).contains(&p) { b } else { a };
            row.error(field, e.to_string())
        })?;
    } else {
        for (v, c) in [(p, a), (q, b)] {
            if v.abs() > MAX_COORDINATE_M {
                return Err(row.error(
                    c,
                    format!(
                        "{v} m is beyond any station (|{c}| up to {MAX_COORDINATE_M:e} m): \
                         another unit?"
                    ),
                ));
            }
        }
    }
    let station = if with_names {
        Some(row.required_text("station")?.into())
    } else {
        None
    };
    Ok(Row {
        line: row.line(),
        group,
        rad: deg.to_radians(),
        p,
        q,
        station,
    })
}

/// One good row, as small as it can be: a big file holds millions of them at once.
pub(crate) struct Row {
    line: usize,
    group: Box<str>,
    rad: f64,
    p: f64,
    q: f64,
    station: Option<Box<str>>,
}

/// The rows grouped by `group` in order of first appearance, each group's vectors sized
/// once: the index borrows the rows' names (no copy of a name per row), and each group's
/// name is moved from its first row.
pub(crate) fn group_rows(rows: Vec<Row>, geodetic: bool) -> Vec<ObservationGroup> {
    let mut of_row: Vec<u32> = Vec::with_capacity(rows.len());
    let mut sizes: Vec<u32> = Vec::new();
    {
        let mut index: std::collections::HashMap<&str, u32> = std::collections::HashMap::new();
        for r in &rows {
            let next = sizes.len() as u32;
            let g = *index.entry(&r.group).or_insert(next);
            if g == next {
                sizes.push(0);
            }
            sizes[g as usize] += 1;
            of_row.push(g);
        }
    }
    let mut groups: Vec<ObservationGroup> = Vec::with_capacity(sizes.len());
    for (r, g) in rows.into_iter().zip(of_row) {
        let g = g as usize;
        if g == groups.len() {
            let n = sizes[g] as usize;
            groups.push(ObservationGroup {
                group: r.group.into(),
                bearings: Vec::with_capacity(n),
                lines: Vec::with_capacity(n),
                stations: Vec::with_capacity(if r.station.is_some() { n } else { 0 }),
                lat_lon: Vec::with_capacity(if geodetic { n } else { 0 }),
            });
        }
        let grp = &mut groups[g];
        let (x, y) = if geodetic { (0.0, 0.0) } else { (r.p, r.q) };
        grp.bearings.push(StationBearing {
            x,
            y,
            bearing: r.rad,
        });
        grp.lines.push(r.line);
        if let Some(name) = r.station {
            grp.stations.push(Some(name.into()));
        }
        if geodetic {
            grp.lat_lon.push([r.p, r.q]);
        }
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one error of a text with one bad row, or of its header.
    fn one(text: &str) -> InputError {
        match parse_observations(text, Path::new("o.csv")).unwrap_err() {
            LoadError::Input(e) => e,
            LoadError::BadRows(b) => {
                assert_eq!(b.rows.len(), 1, "{b}");
                b.rows.into_iter().next().unwrap().error
            }
        }
    }

    #[test]
    fn groups_in_order_and_errors_located() {
        let p = Path::new("o.csv");
        let o = parse_observations("group,x,y,bearing\nb,0,0,90\na,1,1,0\nb,2,2,45\n", p).unwrap();
        let g = &o.groups;
        assert!(!o.geodetic);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].group, "b");
        assert_eq!(g[0].lines, vec![2, 4]);
        assert!(g[0].stations.is_empty());
        assert_eq!(g[0].bearings[0].bearing, 90f64.to_radians());
        let e = one("group,x,y,bearing\na,0,0,north\n");
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("bearing")));
        let e = one("group,x,y,bearng\n");
        assert!(e.message.contains("did you mean"), "{e}");
    }

    #[test]
    fn stations_by_latitude_and_longitude_with_names() {
        let p = Path::new("o.csv");
        let o = parse_observations(
            "group,station,lat,lon,bearing\ng,T1,45.0,7.0,10\ng,T2,45.01,7.02,300\n",
            p,
        )
        .unwrap();
        assert!(o.geodetic);
        assert_eq!(o.groups[0].lat_lon, vec![[45.0, 7.0], [45.01, 7.02]]);
        assert_eq!(o.groups[0].stations[1].as_deref(), Some("T2"));
        let e = one("group,lat,lon,bearing\ng,95,7,10\n");
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("lat")), "{e}");
        let e = one("group,lat,lon,bearing\ng,45,190,10\n");
        assert_eq!(e.field.as_deref(), Some("lon"), "{e}");
    }

    #[test]
    fn positions_must_be_one_kind_and_complete() {
        let e = one("group,x,y,lat,lon,bearing\ng,0,0,1,1,5\n");
        assert!(e.message.contains("both as x, y and as lat, lon"), "{e}");
        let e = one("group,x,bearing\ng,0,5\n");
        assert_eq!(e.field.as_deref(), Some("y"), "{e}");
        let e = one("group,bearing\ng,5\n");
        assert!(e.message.contains("x, y (local metres) or lat, lon"), "{e}");
    }

    #[test]
    fn absurd_values_are_refused_with_the_field() {
        let e = one("group,x,y,bearing\ng,0,0,1e308\n");
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("bearing")));
        assert!(e.message.contains("not a bearing in degrees"), "{e}");
        let e = one("group,x,y,bearing\ng,0,1e12,5\n");
        assert_eq!(e.field.as_deref(), Some("y"), "{e}");
    }

    #[test]
    fn every_bad_row_is_told_in_one_run_with_its_line_and_field() {
        let text = "group,x,y,bearing\na,0,0,10\nb,0,zero,10\na,1,1,20\n,2,2,30\nc,3,3,1e9\n";
        let e = parse_observations(text, Path::new("o.csv")).unwrap_err();
        let LoadError::BadRows(b) = e else {
            panic!("{e}")
        };
        assert_eq!(b.good, 2);
        let at: Vec<(usize, Option<&str>)> = b
            .rows
            .iter()
            .map(|r| (r.line, r.error.field.as_deref()))
            .collect();
        assert_eq!(
            at,
            vec![(3, Some("y")), (5, Some("group")), (6, Some("bearing"))]
        );
        assert!(b.rows.iter().all(|r| r.error.file == Path::new("o.csv")));
        // Counted against the group, where it can be read.
        assert_eq!(b.rows[0].owner.as_deref(), Some("b"));
        assert!(
            b.to_string().starts_with("o.csv: 3 bad rows (and 2 good)"),
            "{b}"
        );
    }
}
