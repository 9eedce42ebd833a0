//! Reading truth files, as `senloc simulate` writes them, for the bound and for
//! comparisons: `sensor,x,y[,bias_deg]` in local metres, or `sensor,lat,lon[,bias_deg]` in
//! WGS84 (`truth-latlon.csv`), chosen by the header. A truth must be in the frame of the
//! data it is compared with: [`read_truth_in_frame`] refuses a truth in metres beside a frame
//! whose origin was not given (the metres would be in some other frame), a truth in
//! degrees without a frame, and sensors more than [`crate::input::IMPLAUSIBLE_M`] from
//! every track fix (a truth of another field, or degrees read as metres).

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

/// The columns of a truth file in WGS84.
pub const TRUTH_LATLON_COLUMNS: &[Column] = &[
    Column {
        name: "sensor",
        required: true,
    },
    Column {
        name: "lat",
        required: true,
    },
    Column {
        name: "lon",
        required: true,
    },
    Column {
        name: "bias_deg",
        required: false,
    },
];

/// The frame the data a truth is compared with are in.
#[derive(Debug, Clone, Copy)]
pub enum TruthFrame<'a> {
    /// Local x, y metres, with no tie to the earth.
    Local,
    /// On the earth: the frame, and whether its origin was given (so that x, y metres of
    /// a truth can be in it).
    Earth {
        frame: &'a crate::geo::LocalFrame,
        origin_given: bool,
    },
}

/// Reads a truth CSV in metres or degrees into the data's frame; `extent` is the box
/// (x min, x max, y min, y max) of the data's track fixes, against which every sensor is
/// checked.
pub fn read_truth_in_frame(
    path: &Path,
    frame: TruthFrame<'_>,
    extent: Option<[f64; 4]>,
) -> Result<Vec<TruthRow>, InputError> {
    parse_truth_in_frame(&crate::text::read_text(path)?, path, frame, extent)
}

/// [`read_truth_in_frame`] on the text of a file.
pub fn parse_truth_in_frame(
    text: &str,
    path: &Path,
    frame: TruthFrame<'_>,
    extent: Option<[f64; 4]>,
) -> Result<Vec<TruthRow>, InputError> {
    let names = table::header_names(text);
    let degrees = names.iter().any(|n| n == "lat" || n == "latitude");
    let rows = if degrees {
        let TruthFrame::Earth { frame: fr, .. } = frame else {
            return Err(InputError::new(
                path,
                "the truth gives latitude and longitude but the tracks give x, y in local \
                 metres with no origin: give the origin (the WGS84 point where x = y = 0), or \
                 the truth in x, y",
            )
            .with_line(1));
        };
        let t = table::parse_table(text, path, TRUTH_LATLON_COLUMNS, "sensors")?;
        t.map_rows(|row| {
            let (lat, lon) = (row.required_number("lat")?, row.required_number("lon")?);
            crate::geo::check_geodetic(lat, lon, 0.0)
                .map_err(|e| row.error("lat", e.to_string()))?;
            let [x, y] = fr.ground_xy(lat, lon);
            Ok((
                TruthRow {
                    sensor: row.required_text("sensor")?.to_string(),
                    x,
                    y,
                    bias_deg: row.number("bias_deg")?.unwrap_or(0.0),
                },
                row.line,
            ))
        })?
    } else {
        if let TruthFrame::Earth {
            origin_given: false,
            ..
        } = frame
        {
            return Err(InputError::new(
                path,
                "the truth gives x, y in metres but the tracks are WGS84 and the frame's \
                 origin was not given, so these metres are in some other frame: give the \
                 origin the truth was made in (the point where x = y = 0, the simulation's \
                 origin), or the truth in lat, lon (truth-latlon.csv)",
            )
            .with_line(1));
        }
        let t = table::parse_table(text, path, TRUTH_COLUMNS, "sensors")?;
        t.map_rows(|row| {
            Ok((
                TruthRow {
                    sensor: row.required_text("sensor")?.to_string(),
                    x: row.required_number("x")?,
                    y: row.required_number("y")?,
                    bias_deg: row.number("bias_deg")?.unwrap_or(0.0),
                },
                row.line,
            ))
        })?
    };
    if let Some([x0, x1, y0, y1]) = extent {
        for (r, line) in &rows {
            let dx = (x0 - r.x).max(r.x - x1).max(0.0);
            let dy = (y0 - r.y).max(r.y - y1).max(0.0);
            let d = dx.hypot(dy);
            if d > crate::input::IMPLAUSIBLE_M || d.is_nan() {
                return Err(InputError::new(
                    path,
                    format!(
                        "sensor '{}' is {:.0} km from every track fix: a truth of another \
                         field, or in another frame{}?",
                        r.sensor,
                        d / 1000.0,
                        if degrees {
                            ""
                        } else {
                            " (degrees where metres are expected)"
                        }
                    ),
                )
                .with_line(*line));
            }
        }
    }
    Ok(rows.into_iter().map(|(r, _)| r).collect())
}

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

/// The columns of a list of expected sensor positions in local metres (`senloc plan`'s
/// areas): an optional id, x and y, and the columns the plan's own CSV adds, so that a plan
/// reads back as an area.
pub const POSITION_COLUMNS: &[Column] = &position_columns("x", "y");

/// [`POSITION_COLUMNS`] in WGS84 degrees.
pub const POSITION_LATLON_COLUMNS: &[Column] = &position_columns("lon", "lat");

const fn position_columns(a: &'static str, b: &'static str) -> [Column; 9] {
    const fn opt(name: &'static str) -> Column {
        Column {
            name,
            required: false,
        }
    }
    const fn req(name: &'static str) -> Column {
        Column {
            name,
            required: true,
        }
    }
    [
        opt("id"),
        opt("sensor"),
        req(a),
        req(b),
        opt("bias_deg"),
        opt("r95_m"),
        opt("rmse_m"),
        opt("reports"),
        opt("under_target"),
    ]
}

/// One expected sensor position.
#[derive(Debug, Clone, PartialEq)]
pub struct Position {
    /// The `id` (or `sensor`) column, else `S1`, `S2`, ... in file order.
    pub id: String,
    /// In the frame (m).
    pub x: f64,
    pub y: f64,
    pub line: usize,
}

/// Reads a list of expected sensor positions by the table rules every senloc CSV follows
/// (quoted values, comments, located errors): `x`, `y` in metres, or `lat`, `lon` in
/// degrees put into `frame` (refused without one). Every bad row is reported at once.
pub fn parse_positions(
    text: &str,
    path: &Path,
    frame: Option<&crate::geo::LocalFrame>,
) -> Result<Vec<Position>, crate::LoadError> {
    let names = table::header_names(text);
    let degrees = names
        .iter()
        .any(|n| matches!(n.as_str(), "lat" | "latitude"));
    if degrees && frame.is_none() {
        return Err(InputError::new(
            path,
            "the sensors are in latitude and longitude: give the WGS84 origin of the local \
             frame",
        )
        .with_line(1)
        .with_hint(crate::error::InputHint::Origin)
        .into());
    }
    let columns = if degrees {
        POSITION_LATLON_COLUMNS
    } else {
        POSITION_COLUMNS
    };
    let t = table::parse_table(text, path, columns, "sensors")?;
    let (rows, bad) = t.map_rows_all("id", |row| {
        let id = match row.text("id")? {
            Some(v) => Some(v.to_string()),
            None => row.text("sensor")?.map(str::to_string),
        };
        let (x, y) = match frame.filter(|_| degrees) {
            Some(fr) => {
                let (lat, lon) = (row.required_number("lat")?, row.required_number("lon")?);
                crate::geo::check_geodetic(lat, lon, 0.0)
                    .map_err(|e| row.error("lat", e.to_string()))?;
                let [x, y] = fr.ground_xy(lat, lon);
                (x, y)
            }
            None => (row.required_number("x")?, row.required_number("y")?),
        };
        Ok((id, x, y, row.line))
    })?;
    if !bad.is_empty() {
        return Err(crate::BadRows {
            file: path.to_path_buf(),
            rows: bad,
            good: rows.len(),
        }
        .into());
    }
    Ok(rows
        .into_iter()
        .enumerate()
        .map(|(k, (id, x, y, line))| Position {
            id: id.unwrap_or_else(|| format!("S{}", k + 1)),
            x,
            y,
            line,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truth_must_be_in_the_datas_frame() {
        let p = Path::new("truth.csv");
        let fr = crate::geo::LocalFrame::new(45.0, 7.0, 0.0).unwrap();
        let earth = |origin_given| TruthFrame::Earth {
            frame: &fr,
            origin_given,
        };
        let box_ = Some([-1000.0, 1000.0, -1000.0, 1000.0]);
        // Degrees go through the frame: 0.001 degree north is 111 m.
        let rows =
            parse_truth_in_frame("sensor,lat,lon\na,45.001,7\n", p, earth(false), box_).unwrap();
        assert!(
            (rows[0].y - 111.1).abs() < 0.5 && rows[0].x.abs() < 1e-6,
            "{rows:?}"
        );
        let e = parse_truth_in_frame("sensor,lat,lon\na,45,7\n", p, TruthFrame::Local, None)
            .unwrap_err();
        assert!(e.message.contains("no origin"), "{e}");
        // Metres beside a frame whose origin was a centroid: refused.
        let e = parse_truth_in_frame("sensor,x,y\na,1,2\n", p, earth(false), box_).unwrap_err();
        assert!(e.message.contains("in some other frame"), "{e}");
        assert!(parse_truth_in_frame("sensor,x,y\na,1,2\n", p, earth(true), box_).is_ok());
        // Swapped degrees land thousands of km away.
        let e =
            parse_truth_in_frame("sensor,lat,lon\na,7,45\n", p, earth(false), box_).unwrap_err();
        assert_eq!(e.line, Some(2));
        assert!(e.message.starts_with("sensor 'a' is"), "{e}");
        let e = parse_truth_in_frame(
            "sensor,x,y\na,3e5,0\n",
            p,
            TruthFrame::Local,
            Some([0.0, 10.0, 0.0, 10.0]),
        )
        .unwrap_err();
        assert!(e.message.contains("300 km from every track fix"), "{e}");
    }

    #[test]
    fn positions_read_quoted_ids_and_name_every_bad_row() {
        let p = Path::new("s.csv");
        let rows = parse_positions(
            "id,x,y,r95_m\n\"a, b\",1,2,3.5\n# a comment\n,5,6,\n",
            p,
            None,
        );
        // An empty id is a bad row, named with the others.
        let e = rows.unwrap_err().to_string();
        assert!(e.contains("s.csv:4: field 'id'"), "{e}");
        let rows = parse_positions("x,y\n1,2\n3,4\n", p, None).unwrap();
        assert_eq!(
            rows.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(),
            ["S1", "S2"]
        );
        let rows = parse_positions("id,x,y\n\"a, \"\"b\"\"\",1,2\n", p, None).unwrap();
        assert_eq!(
            (rows[0].id.as_str(), rows[0].x, rows[0].line),
            ("a, \"b\"", 1.0, 2)
        );
        let e = parse_positions("id,x,y\nA,1,zz\nB,q,2\n", p, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.csv:2: field 'y'") && e.contains("s.csv:3: field 'x'"),
            "{e}"
        );
        let e = parse_positions("id,lat,lon\nA,45,7\n", p, None).unwrap_err();
        assert!(e.to_string().contains("WGS84 origin"), "{e}");
        let fr = crate::geo::LocalFrame::new(45.0, 7.0, 0.0).unwrap();
        let rows = parse_positions("id,lat,lon\nA,45.001,7\n", p, Some(&fr)).unwrap();
        assert!((rows[0].y - 111.1).abs() < 0.5, "{rows:?}");
    }

    #[test]
    fn reads_and_locates_errors() {
        let p = Path::new("truth.csv");
        let rows = parse_truth("sensor,x,y\na,1,2\n", p).unwrap();
        assert_eq!(rows[0].bias_deg, 0.0);
        let e = parse_truth("sensor,x,y,bias_deg\na,1,2,3\nb,1,q,0\n", p).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("y")));
    }
}
