//! Survey planning for every front end: the area of interest (a box, GeoJSON polygons, or
//! a list of expected sensor positions), the route (TOML, CSV or a GPX of timed planned
//! points), the grid, the predictions of [`senloc_sim::survey`], and their files: a CSV
//! grid, a GeoJSON grid (cells as polygons, or the sensors as points) and a JSON summary.
//!
//! Coordinates: local metres (x east, y north), or with a WGS84 origin longitude and
//! latitude in degrees (a box `west,south,east,north`, GeoJSON in lon/lat as RFC 7946 has
//! it, CSV `lat`/`lon` columns); the outputs are then in lon/lat too.
//!
//! Bounds: a grid of at most [`senloc_sim::survey::MAX_POINTS`] points, found before any
//! is made; polygons of at most [`MAX_POLYGON_VERTICES`] vertices, filled by scanlines
//! whose crossings (an edge a grid row, never points times edges) are counted from the
//! edges and bounded by [`MAX_SCAN_CROSSINGS`] before a row is scanned; the work of the
//! plan (points times looks) bounded by [`senloc_sim::survey::check_work`]. The files are
//! written a row or a feature at a time into any writer, never built whole.
//!
//! What cannot be right is refused, never planned as another shape: a ring that is not
//! closed, a hole outside its outer ring (both named by feature, polygon and ring), a box
//! that reads as degrees given without the origin, an area where no cell centre falls, and
//! on the earth a position beyond locate's [`senloc_io::input::IMPLAUSIBLE_M`] of the
//! origin.

use std::fmt;
use std::path::{Path, PathBuf};

use senloc_core::TrackSample;
use senloc_io::geo::LocalFrame;
use senloc_io::track::{SamplePos, TrackFormat};
use senloc_sim::route::{OpenLegs, Route};
use senloc_sim::survey::{
    self, MAX_POINTS, PlanRules, Prediction, SampledRoute, Suggestion, Worst, share_under,
};
use serde_json::{Value, json};

/// The most vertices of an area's polygons, all rings together.
pub const MAX_POLYGON_VERTICES: usize = 1_000_000;

/// What is wrong with a planning input: the file and line where known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanError {
    pub file: Option<PathBuf>,
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(p), Some(l)) => write!(f, "{}:{l}: {}", p.display(), self.message),
            (Some(p), None) => write!(f, "{}: {}", p.display(), self.message),
            (None, _) => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for PlanError {}

fn perr(file: Option<&Path>, line: Option<usize>, message: impl Into<String>) -> PlanError {
    PlanError {
        file: file.map(Path::to_path_buf),
        line,
        message: message.into(),
    }
}

/// The area of interest, in local metres.
#[derive(Debug, Clone, PartialEq)]
pub enum Area {
    /// `[x_min, y_min, x_max, y_max]`.
    Box([f64; 4]),
    /// Polygons, each its rings (outer first, then holes inside it), filled even-odd.
    Polygons(Vec<Vec<Vec<[f64; 2]>>>),
    /// Expected sensor positions, with their ids.
    Points(Vec<(String, [f64; 2])>),
}

impl Area {
    /// The box around the area.
    pub fn bounds(&self) -> Option<[f64; 4]> {
        let pts: Box<dyn Iterator<Item = [f64; 2]> + '_> = match self {
            Area::Box(b) => return Some(*b),
            Area::Polygons(p) => Box::new(p.iter().flatten().flatten().copied()),
            Area::Points(p) => Box::new(p.iter().map(|(_, q)| *q)),
        };
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in pts {
            b = [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ];
        }
        b[0].is_finite().then_some(b)
    }
}

/// The widest a box in local metres may be, in either direction, and still be taken for
/// metres when its corners would also read as longitudes and latitudes: a box of a metre
/// or less is degrees given without the frame's origin, never a survey area.
const DEGREE_BOX_MAX_M: f64 = 1.0;

/// Parses a box `x_min,y_min,x_max,y_max` (metres), or with a frame
/// `west,south,east,north` (degrees, turned into the polygon of its corners, each within
/// [`senloc_io::input::IMPLAUSIBLE_M`] of the origin as locate has it).
pub fn parse_box(text: &str, frame: Option<&LocalFrame>) -> Result<Area, String> {
    let four = |n: usize| {
        format!(
            "{text:?}: a box is four numbers x_min,y_min,x_max,y_max (with the WGS84 origin \
             west,south,east,north in degrees), not {n}"
        )
    };
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 4 {
        return Err(four(parts.len()));
    }
    let mut v = [0.0; 4];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p
            .trim()
            .parse::<f64>()
            .map_err(|_| format!("{text:?}: {:?} is not a number", p.trim()))?;
    }
    let [a, b, c, d] = v;
    if !(v.iter().all(|x| x.is_finite()) && a < c && b < d) {
        return Err(format!(
            "{text:?}: the box needs x_min < x_max and y_min < y_max, all finite"
        ));
    }
    match frame {
        None => {
            let degrees = senloc_io::geo::check_geodetic(b, a, 0.0).is_ok()
                && senloc_io::geo::check_geodetic(d, c, 0.0).is_ok();
            if degrees && c - a <= DEGREE_BOX_MAX_M && d - b <= DEGREE_BOX_MAX_M {
                return Err(format!(
                    "{text:?} reads as degrees west,south,east,north, but without the WGS84 \
                     origin of the local frame a box is metres ({} x {} m here): give the \
                     origin, or the box in metres",
                    senloc_core::fmt::rounded(c - a, 3),
                    senloc_core::fmt::rounded(d - b, 3)
                ));
            }
            Ok(Area::Box([a, b, c, d]))
        }
        Some(f) => {
            for (lat, lon) in [(b, a), (d, c)] {
                senloc_io::geo::check_geodetic(lat, lon, 0.0)
                    .map_err(|e| format!("{text:?}: {e}"))?;
            }
            let ring: Vec<[f64; 2]> = [[a, b], [c, b], [c, d], [a, d], [a, b]]
                .iter()
                .map(|p| f.ground_xy(p[1], p[0]))
                .collect();
            for (p, q) in ring.iter().zip([[a, b], [c, b], [c, d], [a, d]]) {
                near_origin(*p)
                    .map_err(|m| format!("{text:?}: the corner {}, {} {m}", q[0], q[1]))?;
            }
            Ok(Area::Polygons(vec![vec![ring]]))
        }
    }
}

/// Whether a point of the area in the frame (m) is close enough to the origin to be of one
/// field, by locate's rule ([`senloc_io::input::IMPLAUSIBLE_M`]); the error completes a
/// sentence naming the point.
fn near_origin(p: [f64; 2]) -> Result<(), String> {
    let d = p[0].hypot(p[1]);
    if d <= senloc_io::input::IMPLAUSIBLE_M {
        return Ok(());
    }
    Err(format!(
        "is {:.0} km from the origin, more than the {:.0} km one field can span: give an \
         origin near the area (latitude and longitude swapped?)",
        d / 1000.0,
        senloc_io::input::IMPLAUSIBLE_M / 1000.0
    ))
}

/// A point of a file in the local frame: lon/lat through the frame (and near its origin),
/// else as given.
fn local(frame: Option<&LocalFrame>, a: f64, b: f64) -> Result<[f64; 2], String> {
    match frame {
        Some(f) => {
            let p = f.ground_xy(b, a);
            near_origin(p).map_err(|m| format!("position {a}, {b} {m}"))?;
            Ok(p)
        }
        None => Ok([a, b]),
    }
}

fn json_line(e: &serde_json::Error) -> Option<usize> {
    (e.line() > 0).then_some(e.line())
}

/// Parses an area file: a CSV of sensor positions (`id`, `x`, `y`, or `lat`, `lon` with a
/// frame, read by senloc-io's table rules), or GeoJSON (Polygon and MultiPolygon
/// geometries are the area, each ring closed and each hole inside its outer ring; Point and
/// MultiPoint ones are sensors, their id from a property `id` or `name`). With a frame,
/// every position lies within [`senloc_io::input::IMPLAUSIBLE_M`] of the origin.
///
/// The GeoJSON is walked on `serde_json`'s tree rather than the `geojson` crate's: a
/// message names the feature, the polygon and the ring where it is wrong, which the walk
/// knows as it goes, and the crate would add a second tree and nothing to the ring checks.
pub fn parse_area(text: &str, path: &Path, frame: Option<&LocalFrame>) -> Result<Area, PlanError> {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with('{') {
        let v: Value = serde_json::from_str(t)
            .map_err(|e| perr(Some(path), json_line(&e), format!("not GeoJSON: {e}")))?;
        let mut acc = Collected::default();
        collect_geojson(&v, None, frame, &mut acc, 0, &Place::default())
            .map_err(|m| perr(Some(path), None, m))?;
        if frame.is_none() {
            degrees_without_origin(&acc).map_err(|m| perr(Some(path), None, m))?;
        }
        return match (acc.polys.is_empty(), acc.points.is_empty()) {
            (false, true) => Ok(Area::Polygons(acc.polys)),
            (true, false) => Ok(Area::Points(acc.points)),
            (true, true) => Err(perr(
                Some(path),
                None,
                "no Polygon, MultiPolygon, Point or MultiPoint geometry in the GeoJSON",
            )),
            (false, false) => Err(perr(
                Some(path),
                None,
                "the GeoJSON mixes polygons (an area) and points (sensors); give one kind",
            )),
        };
    }
    parse_points_csv(text, path, frame).map(Area::Points)
}

/// Where in a GeoJSON the walk is, for messages: "feature 3" (from 0, as the features
/// array counts), "geometry 1" inside a GeometryCollection, "polygon 2" of a MultiPolygon.
#[derive(Debug, Clone, Default)]
struct Place(String);

impl Place {
    fn then(&self, what: &str, i: usize) -> Place {
        if self.0.is_empty() {
            Place(format!("{what} {i}"))
        } else {
            Place(format!("{}, {what} {i}", self.0))
        }
    }

    /// The place as the start of a message: "feature 3: ".
    fn prefix(&self) -> String {
        if self.0.is_empty() {
            String::new()
        } else {
            format!("{}: ", self.0)
        }
    }
}

#[derive(Default)]
struct Collected {
    polys: Vec<Vec<Vec<[f64; 2]>>>,
    points: Vec<(String, [f64; 2])>,
    vertices: usize,
}

/// GeoJSON positions are longitudes and latitudes (RFC 7946): read without the frame's
/// origin they are metres, and an area whose every position would be a longitude and a
/// latitude, within a metre or less, is degrees, never a survey area in metres.
fn degrees_without_origin(acc: &Collected) -> Result<(), String> {
    let all = || {
        acc.polys
            .iter()
            .flatten()
            .flatten()
            .copied()
            .chain(acc.points.iter().map(|(_, p)| *p))
    };
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in all() {
        if senloc_io::geo::check_geodetic(p[1], p[0], 0.0).is_err() {
            return Ok(());
        }
        b = [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ];
    }
    if b[0].is_finite() && b[2] - b[0] <= DEGREE_BOX_MAX_M && b[3] - b[1] <= DEGREE_BOX_MAX_M {
        return Err(format!(
            "the GeoJSON's positions read as longitudes and latitudes (as RFC 7946 has them), \
             but without the WGS84 origin of the local frame they are metres ({} x {} m \
             here): give the origin, or positions in metres",
            senloc_core::fmt::rounded(b[2] - b[0], 3),
            senloc_core::fmt::rounded(b[3] - b[1], 3)
        ));
    }
    Ok(())
}

fn coord(v: &Value, frame: Option<&LocalFrame>) -> Result<[f64; 2], String> {
    let a = v.as_array().ok_or("a position is not an array")?;
    let x = a.first().and_then(Value::as_f64);
    let y = a.get(1).and_then(Value::as_f64);
    match (x, y) {
        (Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
            if frame.is_some() {
                senloc_io::geo::check_geodetic(y, x, 0.0)
                    .map_err(|e| format!("position {x}, {y}: {e}"))?;
            }
            local(frame, x, y)
        }
        _ => Err("a position needs two numbers".into()),
    }
}

/// Whether `p` lies inside `ring` (closed), even-odd.
fn inside(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut odd = false;
    for w in ring.windows(2) {
        let (a, c) = (w[0], w[1]);
        if (a[1] > p[1]) != (c[1] > p[1])
            && p[0] < a[0] + (p[1] - a[1]) * (c[0] - a[0]) / (c[1] - a[1])
        {
            odd = !odd;
        }
    }
    odd
}

/// Whether `p` lies on an edge of `ring` (within a part in 10^9 of the edge's length): a
/// hole may touch its outer ring.
fn on_ring(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    ring.windows(2).any(|w| {
        let (a, c) = (w[0], w[1]);
        let (dx, dy) = (c[0] - a[0], c[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
        let (ex, ey) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
        len2 > 0.0 && (0.0..=1.0).contains(&t) && (ex * ex + ey * ey) <= 1e-18 * len2
    })
}

fn polygon(
    v: &Value,
    frame: Option<&LocalFrame>,
    at: &Place,
    acc: &mut Collected,
) -> Result<(), String> {
    let p = at.prefix();
    let rings = v
        .as_array()
        .ok_or_else(|| format!("{p}a Polygon's coordinates are not rings"))?;
    let mut out: Vec<Vec<[f64; 2]>> = Vec::with_capacity(rings.len());
    for (ri, r) in rings.iter().enumerate() {
        let name = if ri == 0 {
            format!("{p}ring 0 (the outer ring)")
        } else {
            format!("{p}ring {ri} (a hole)")
        };
        let positions = r
            .as_array()
            .ok_or_else(|| format!("{name} is not an array of positions"))?;
        acc.vertices += positions.len();
        if acc.vertices > MAX_POLYGON_VERTICES {
            return Err(format!(
                "the polygons have over {MAX_POLYGON_VERTICES} vertices"
            ));
        }
        let pts = positions
            .iter()
            .map(|q| coord(q, frame))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|m| format!("{name}: {m}"))?;
        if pts.len() < 4 {
            return Err(format!(
                "{name} has {} positions; a GeoJSON ring has at least 4, its last the same as \
                 its first",
                pts.len()
            ));
        }
        let (first, last) = (positions[0].clone(), positions[positions.len() - 1].clone());
        if first != last {
            return Err(format!(
                "{name} is not closed: its last position {last} is not its first {first} \
                 (RFC 7946 3.1.6); repeat the first position at the end"
            ));
        }
        out.push(pts);
    }
    let Some(shell) = out.first() else {
        return Err(format!("{p}a Polygon has no ring"));
    };
    // Every vertex of every hole inside the outer ring (or on it: a hole may touch it), a
    // pass over the outer ring a vertex: bounded like the scan (hole vertices times outer
    // vertices). A hole that crosses its outer ring has a vertex outside it.
    let hole_vertices: usize = out.iter().skip(1).map(Vec::len).sum();
    if (hole_vertices as u64).saturating_mul(shell.len() as u64) > MAX_SCAN_CROSSINGS {
        return Err(format!(
            "{p}holes of {hole_vertices} vertices in all in an outer ring of {} vertices are \
             more than senloc checks ({MAX_SCAN_CROSSINGS} vertex tests); split the polygon",
            shell.len()
        ));
    }
    for (ri, hole) in out.iter().enumerate().skip(1) {
        let outside = hole
            .iter()
            .filter(|&&v| !inside(shell, v) && !on_ring(shell, v))
            .count();
        if outside == hole.len() {
            return Err(format!(
                "{p}ring {ri} (a hole) lies outside ring 0, its polygon's outer ring: a hole \
                 must be inside it (give the outside area as a polygon of its own)"
            ));
        }
        if outside > 0 {
            return Err(format!(
                "{p}ring {ri} (a hole) crosses ring 0, its polygon's outer ring ({outside} of \
                 its {} vertices lie outside it): a hole must be inside it",
                hole.len()
            ));
        }
    }
    acc.polys.push(out);
    Ok(())
}

fn collect_geojson(
    v: &Value,
    props: Option<&Value>,
    frame: Option<&LocalFrame>,
    acc: &mut Collected,
    depth: usize,
    at: &Place,
) -> Result<(), String> {
    if depth > 8 {
        return Err("GeoJSON nested too deeply".into());
    }
    let p = at.prefix();
    let kind = v.get("type").and_then(Value::as_str).unwrap_or("");
    let name = |n: usize| {
        props
            .and_then(|p| p.get("id").or_else(|| p.get("name")))
            .map(|x| x.as_str().map_or_else(|| x.to_string(), str::to_string))
            .unwrap_or_else(|| format!("P{n}"))
    };
    let coords = || {
        v.get("coordinates")
            .ok_or(format!("{p}a {kind} has no coordinates"))
    };
    match kind {
        "FeatureCollection" => {
            let fs = v
                .get("features")
                .and_then(Value::as_array)
                .ok_or("a FeatureCollection has no features")?;
            for (i, f) in fs.iter().enumerate() {
                collect_geojson(f, None, frame, acc, depth + 1, &at.then("feature", i))?;
            }
        }
        "Feature" => {
            if let Some(g) = v.get("geometry").filter(|g| !g.is_null()) {
                collect_geojson(g, v.get("properties"), frame, acc, depth + 1, at)?;
            }
        }
        "GeometryCollection" => {
            let gs = v
                .get("geometries")
                .and_then(Value::as_array)
                .ok_or(format!("{p}a GeometryCollection has no geometries"))?;
            for (i, g) in gs.iter().enumerate() {
                collect_geojson(g, props, frame, acc, depth + 1, &at.then("geometry", i))?;
            }
        }
        "Polygon" => polygon(coords()?, frame, at, acc)?,
        "MultiPolygon" => {
            let ps = coords()?
                .as_array()
                .ok_or(format!("{p}a MultiPolygon is not a list"))?;
            for (i, q) in ps.iter().enumerate() {
                polygon(q, frame, &at.then("polygon", i), acc)?;
            }
        }
        "Point" => {
            let id = name(acc.points.len() + 1);
            let q = coord(coords()?, frame).map_err(|m| format!("{p}{m}"))?;
            acc.points.push((id, q));
        }
        "MultiPoint" => {
            let ps = coords()?
                .as_array()
                .ok_or(format!("{p}a MultiPoint is not a list"))?;
            for q in ps {
                let n = acc.points.len() + 1;
                let id = format!("{}.{n}", name(n));
                let q = coord(q, frame).map_err(|m| format!("{p}{m}"))?;
                acc.points.push((id, q));
                if acc.points.len() > MAX_POINTS {
                    break;
                }
            }
        }
        "" => return Err(format!("{p}a GeoJSON object has no type")),
        _ => {}
    }
    if acc.points.len() > MAX_POINTS {
        return Err(format!("over {MAX_POINTS} sensors"));
    }
    Ok(())
}

/// A CSV of sensor positions, read by senloc-io's table rules
/// ([`senloc_io::truth::parse_positions`]): `x`, `y` (or `lat`, `lon` with a frame) and an
/// optional `id` (else S1, S2, ...); the plan's own CSV reads back.
pub fn parse_points_csv(
    text: &str,
    path: &Path,
    frame: Option<&LocalFrame>,
) -> Result<Vec<(String, [f64; 2])>, PlanError> {
    // The error displays its own file, line and field.
    let rows = senloc_io::truth::parse_positions(text, path, frame)
        .map_err(|e| perr(None, None, e.to_string()))?;
    if rows.len() > MAX_POINTS {
        return Err(perr(
            Some(path),
            Some(rows[MAX_POINTS].line),
            format!("over {MAX_POINTS} sensors"),
        ));
    }
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        if frame.is_some() {
            near_origin([r.x, r.y])
                .map_err(|m| perr(Some(path), Some(r.line), format!("sensor '{}' {m}", r.id)))?;
        }
        out.push((r.id, [r.x, r.y]));
    }
    Ok(out)
}

/// Reads an area file (see [`parse_area`]).
pub fn read_area(path: &Path, frame: Option<&LocalFrame>) -> Result<Area, PlanError> {
    let text = senloc_io::read_text(path).map_err(|e| perr(None, None, e.to_string()))?;
    parse_area(&text, path, frame)
}

/// What a route file needs besides its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteContext<'a> {
    /// The local frame, for a GPX route.
    pub frame: Option<&'a LocalFrame>,
    /// The sensors' ground altitude (m) a GPX route's elevations are measured from.
    pub ground_alt: f64,
    /// Bounds legs given without a duration.
    pub open: Option<&'a OpenLegs>,
    /// The speed (m/s) of a GPX route whose points have no times.
    pub speed: Option<f64>,
}

/// Parses a route file: a GPX (its tracks of timed points, or without times its routes
/// and tracks flown at `ctx.speed`; on the earth: a frame is needed, heights above the
/// ground altitude), a CSV of waypoints, or route TOML (see [`senloc_sim::route`]).
pub fn parse_route(text: &str, path: &Path, ctx: &RouteContext<'_>) -> Result<Route, PlanError> {
    let (frame, ground_alt, open) = (ctx.frame, ctx.ground_alt, ctx.open);
    let in_file = |e: senloc_sim::route::RouteError| perr(Some(path), e.line, e.message);
    if senloc_io::track::detect_format(text) == TrackFormat::Gpx {
        let Some(frame) = frame else {
            return Err(perr(
                Some(path),
                None,
                "a GPX route is on the earth; give the WGS84 origin of the local frame",
            ));
        };
        // Planned points without times are flown at the speed; a <time> elsewhere (the
        // file's <metadata>) makes no point timed.
        if let Some(route) = untimed_gpx(text, path, frame, ground_alt, ctx.speed)? {
            return Ok(route);
        }
        let file = senloc_io::track::parse_track_file(text, path, Some(TrackFormat::Gpx))
            .map_err(|e| perr(None, None, e.to_string()))?;
        let passes = file
            .tracks
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let first = t.samples.first().map(|s| s.time);
                let samples = t
                    .samples
                    .iter()
                    .map(|s| {
                        let time = match (s.time, first) {
                            (
                                senloc_io::time::TimeValue::Utc(u),
                                Some(senloc_io::time::TimeValue::Utc(f)),
                            ) => senloc_io::time::seconds_between(f, u),
                            (v, _) => v.seconds_since(None, None),
                        };
                        let (x, y, z) = match s.pos {
                            SamplePos::Local { x, y, z } => (x, y, z),
                            SamplePos::Geodetic { lat, lon, alt } => {
                                let [x, y] = frame.ground_xy(lat, lon);
                                (x, y, alt.map_or(0.0, |a| a - ground_alt))
                            }
                        };
                        TrackSample { t: time, x, y, z }
                    })
                    .collect();
                let id = t.id.clone().unwrap_or_else(|| format!("track{}", i + 1));
                (id, t.first_line, samples)
            })
            .collect();
        return Route::from_samples(passes).map_err(in_file);
    }
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        Route::from_csv_str(text).map_err(in_file)
    } else {
        Route::from_toml_str(text, open).map_err(in_file)
    }
}

/// Reads a route file (see [`parse_route`]).
pub fn read_route(path: &Path, ctx: &RouteContext<'_>) -> Result<Route, PlanError> {
    let text = senloc_io::read_text(path).map_err(|e| perr(None, None, e.to_string()))?;
    parse_route(&text, path, ctx)
}

/// A GPX of planned points without times: each `rte` (its `rtept`s) and each `trk` (its
/// `trkpt`s) a pass flown at `speed`, heights from `ele` above `ground_alt` (0 without);
/// `None` where a point has a `<time>` (a timed track, for senloc-io's reader). Linear in
/// the file: one forward line count ([`senloc_io::text::LineCounter`]).
fn untimed_gpx(
    text: &str,
    path: &Path,
    frame: &LocalFrame,
    ground_alt: f64,
    speed: Option<f64>,
) -> Result<Option<Route>, PlanError> {
    use quick_xml::events::Event;
    // One forward pass of the line counter over the file, as the track reader has it.
    let mut lines = senloc_io::text::LineCounter::new(text);
    let mut reader = quick_xml::Reader::from_str(text);
    // (name, first line, points (lat, lon, ele, line))
    type Pass = (Option<String>, usize, Vec<(f64, f64, Option<f64>, usize)>);
    let mut passes: Vec<Pass> = Vec::new();
    let mut stack: Vec<Vec<u8>> = Vec::new();
    let mut current: Option<Pass> = None;
    let mut point: Option<(f64, f64, Option<f64>, usize)> = None;
    let mut total = 0usize;
    let mut timed = false;
    loop {
        let pos = reader.buffer_position();
        let ev = match reader.read_event() {
            Ok(ev) => ev,
            Err(e) => {
                let at = usize::try_from(reader.error_position()).unwrap_or(usize::MAX);
                return Err(perr(Some(path), Some(lines.of(at)), e.to_string()));
            }
        };
        let line = lines.of(usize::try_from(pos).unwrap_or(usize::MAX));
        match ev {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let name = e.local_name().as_ref().to_vec();
                let parent = stack.last().map(Vec::as_slice);
                match (parent, name.as_slice()) {
                    (Some(b"gpx"), b"rte" | b"trk") => current = Some((None, line, Vec::new())),
                    (Some(b"rtept" | b"trkpt"), b"time") => timed = true,
                    (Some(b"rte"), b"rtept") | (Some(b"trkseg"), b"trkpt") => {
                        let mut ll = [None, None];
                        for a in e.attributes().with_checks(false) {
                            let a = a.map_err(|x| perr(Some(path), Some(line), x.to_string()))?;
                            let k = match a.key.local_name().as_ref() {
                                b"lat" => 0,
                                b"lon" => 1,
                                _ => continue,
                            };
                            ll[k] = std::str::from_utf8(&a.value)
                                .ok()
                                .and_then(|v| v.trim().parse::<f64>().ok());
                        }
                        let (Some(lat), Some(lon)) = (ll[0], ll[1]) else {
                            return Err(perr(
                                Some(path),
                                Some(line),
                                "a point needs numeric lat and lon attributes",
                            ));
                        };
                        senloc_io::geo::check_geodetic(lat, lon, 0.0)
                            .map_err(|x| perr(Some(path), Some(line), x.to_string()))?;
                        total += 1;
                        if total > senloc_sim::route::MAX_WAYPOINTS {
                            return Err(perr(
                                Some(path),
                                Some(line),
                                format!("over {} points", senloc_sim::route::MAX_WAYPOINTS),
                            ));
                        }
                        point = Some((lat, lon, None, line));
                    }
                    _ => {}
                }
                if matches!(ev, Event::Start(_)) {
                    if stack.len() >= 64 {
                        return Err(perr(Some(path), Some(line), "XML nested too deeply"));
                    }
                    stack.push(name);
                } else if let Some(p) = point.take() {
                    if let Some(c) = current.as_mut() {
                        c.2.push(p);
                    }
                }
            }
            Event::Text(t) => {
                let inside = stack.last().map(Vec::as_slice);
                if let (Some(b"ele"), Some(p)) = (inside, point.as_mut()) {
                    let v = t
                        .xml10_content()
                        .map_err(|x| perr(Some(path), Some(line), x.to_string()))?;
                    p.2 = Some(v.trim().parse::<f64>().map_err(|_| {
                        perr(
                            Some(path),
                            Some(line),
                            format!("ele {:?} is not a number", v.trim()),
                        )
                    })?);
                } else if let (Some(b"name"), Some(c)) = (inside, current.as_mut()) {
                    if stack.len() == 3 && c.0.is_none() {
                        let v = t
                            .xml10_content()
                            .map_err(|x| perr(Some(path), Some(line), x.to_string()))?;
                        c.0 = Some(v.trim().to_string());
                    }
                }
            }
            Event::End(_) => {
                let name = stack.pop().unwrap_or_default();
                match name.as_slice() {
                    b"rtept" | b"trkpt" => {
                        if let (Some(p), Some(c)) = (point.take(), current.as_mut()) {
                            c.2.push(p);
                        }
                    }
                    b"rte" | b"trk" if stack.len() == 1 => {
                        if let Some(c) = current.take() {
                            if !c.2.is_empty() {
                                passes.push(c);
                            }
                        }
                    }
                    _ => {}
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if timed {
        return Ok(None);
    }
    if passes.is_empty() {
        return Err(perr(
            Some(path),
            None,
            "the GPX has no route or track with points",
        ));
    }
    let Some(v) = speed.filter(|v| v.is_finite() && *v > 0.0) else {
        return Err(perr(
            Some(path),
            None,
            "the GPX's points have no times; give the speed the route is flown at",
        ));
    };
    let mut out = Vec::with_capacity(passes.len());
    for (i, (name, line, pts)) in passes.into_iter().enumerate() {
        let mut t = 0.0;
        let mut samples: Vec<TrackSample> = Vec::with_capacity(pts.len());
        for (lat, lon, ele, _) in pts {
            let [x, y] = frame.ground_xy(lat, lon);
            let z = ele.map_or(0.0, |e| e - ground_alt);
            if let Some(q) = samples.last() {
                let d = ((x - q.x).powi(2) + (y - q.y).powi(2) + (z - q.z).powi(2)).sqrt();
                if d == 0.0 {
                    // A point repeated: the route does not move there.
                    continue;
                }
                t += d / v;
            }
            samples.push(TrackSample { t, x, y, z });
        }
        out.push((
            name.unwrap_or_else(|| format!("route{}", i + 1)),
            line,
            samples,
        ));
    }
    Route::from_samples(out)
        .map(Some)
        .map_err(|e| perr(Some(path), e.line, e.message))
}

/// The points a plan evaluates.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub points: Vec<[f64; 2]>,
    /// The sensors' ids, for an area of sensors; `None` for a grid.
    pub ids: Option<Vec<String>>,
    /// The grid spacing (m), for a grid.
    pub spacing: Option<f64>,
}

/// The most row crossings a polygon's scan may take (an edge crosses every grid row its
/// height spans): about a second of work, and a bound known from the edges alone before
/// any row is scanned.
pub const MAX_SCAN_CROSSINGS: u64 = 50_000_000;

/// The grid of an area: cell centres `spacing` apart over its box (each inside the box, or
/// inside its polygons), or its sensors. Refused past [`MAX_POINTS`] points or
/// [`MAX_SCAN_CROSSINGS`] crossings before any point is made.
pub fn grid(area: &Area, spacing: f64) -> Result<Grid, String> {
    if let Area::Points(p) = area {
        return Ok(Grid {
            points: p.iter().map(|(_, q)| *q).collect(),
            ids: Some(p.iter().map(|(id, _)| id.clone()).collect()),
            spacing: None,
        });
    }
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(format!("grid spacing {spacing} m: it must be positive"));
    }
    let b = area.bounds().ok_or("the area is empty")?;
    // Cell centres at x0 + i g up to the box's edge: no centre outside it.
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    let nx = (w / spacing + 0.5).floor();
    let ny = (h / spacing + 0.5).floor();
    let none_inside = || {
        format!(
            "no {spacing} m grid point falls inside the area ({} x {} m): make the spacing \
             finer",
            senloc_core::fmt::rounded(w, 3),
            senloc_core::fmt::rounded(h, 3)
        )
    };
    if nx.is_nan() || ny.is_nan() || nx * ny > MAX_POINTS as f64 {
        return Err(format!(
            "a {spacing} m grid over {:.0} x {:.0} m is {:.0} points, over {MAX_POINTS}; make \
             the spacing coarser",
            w,
            h,
            nx * ny
        ));
    }
    if nx < 1.0 || ny < 1.0 {
        return Err(none_inside());
    }
    let (nx, ny) = (nx as usize, ny as usize);
    let x0 = b[0] + 0.5 * spacing;
    let y0 = b[1] + 0.5 * spacing;
    let mut points = Vec::new();
    match area {
        Area::Box(_) => {
            points.reserve(nx * ny);
            for j in 0..ny {
                for i in 0..nx {
                    points.push([x0 + i as f64 * spacing, y0 + j as f64 * spacing]);
                }
            }
        }
        Area::Polygons(polys) => scan(polys, x0, y0, spacing, nx, ny, &mut points)?,
        Area::Points(_) => unreachable!(),
    }
    if points.is_empty() {
        return Err(none_inside());
    }
    Ok(Grid {
        points,
        ids: None,
        spacing: Some(spacing),
    })
}

/// The rows `j` (centre `y0 + j g`, `j < ny`) an edge from `ya` to `yb` crosses, half-open
/// in y as the crossing test is: `y` in `[min, max)`.
fn rows_of(ya: f64, yb: f64, y0: f64, g: f64, ny: usize) -> std::ops::Range<usize> {
    let (lo, hi) = (ya.min(yb), ya.max(yb));
    let first = ((lo - y0) / g).ceil().max(0.0);
    let end = ((hi - y0) / g).ceil().clamp(0.0, ny as f64);
    let first = first.min(end);
    first as usize..end as usize
}

/// The cell centres inside the polygons (even-odd), row by row: the edges sorted once by
/// their first row, an active list of those spanning the row, so that a row costs its
/// crossings; the crossings of all rows are counted from the edges first and bounded.
fn scan(
    polys: &[Vec<Vec<[f64; 2]>>],
    x0: f64,
    y0: f64,
    g: f64,
    nx: usize,
    ny: usize,
    points: &mut Vec<[f64; 2]>,
) -> Result<(), String> {
    // Each edge that crosses a row: its rows and its line, x = x_a + (y - y_a) s.
    struct Edge {
        first: u32,
        end: u32,
        xa: f64,
        ya: f64,
        slope: f64,
    }
    let n: usize = polys.iter().flatten().map(Vec::len).sum();
    let mut edges: Vec<Edge> = Vec::with_capacity(n);
    for r in polys.iter().flatten() {
        for w in r.windows(2) {
            let (a, c) = (w[0], w[1]);
            let rows = rows_of(a[1], c[1], y0, g, ny);
            if a[1] != c[1] && !rows.is_empty() {
                edges.push(Edge {
                    // Rows fit u32: there are at most MAX_POINTS of them.
                    first: rows.start as u32,
                    end: rows.end as u32,
                    xa: a[0],
                    ya: a[1],
                    slope: (c[0] - a[0]) / (c[1] - a[1]),
                });
            }
        }
    }
    let crossings: u64 = edges.iter().map(|e| u64::from(e.end - e.first)).sum();
    if crossings > MAX_SCAN_CROSSINGS {
        return Err(format!(
            "the polygons' edges cross the {g} m grid's rows {crossings} times, more than the \
             {MAX_SCAN_CROSSINGS} senloc scans: make the spacing coarser or simplify the \
             polygons"
        ));
    }
    // The edge table by first row, a counting sort: linear in the edges and the rows.
    let mut starts = vec![0u32; ny + 1];
    for e in &edges {
        starts[e.first as usize + 1] += 1;
    }
    for j in 0..ny {
        starts[j + 1] += starts[j];
    }
    let mut order = vec![0u32; edges.len()];
    let mut fill = starts.clone();
    for (k, e) in edges.iter().enumerate() {
        let f = &mut fill[e.first as usize];
        order[*f as usize] = k as u32;
        *f += 1;
    }
    drop(fill);
    // The points may be as many as the box's cells; only those made are touched.
    points.reserve(nx * ny);
    let mut next = 0usize;
    let mut active: Vec<&Edge> = Vec::new();
    let mut xs = Vec::new();
    for j in 0..ny {
        let y = y0 + j as f64 * g;
        while next < order.len() && (next as u32) < starts[j + 1] {
            active.push(&edges[order[next] as usize]);
            next += 1;
        }
        active.retain(|e| e.end as usize > j);
        xs.clear();
        xs.extend(active.iter().map(|e| e.xa + (y - e.ya) * e.slope));
        xs.sort_unstable_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Cell centres between the crossings: even-odd inside.
            let i0 = ((pair[0] - x0) / g).ceil().max(0.0);
            let i1 = ((pair[1] - x0) / g).floor().min(nx as f64 - 1.0);
            if i1 < i0 {
                continue;
            }
            for i in i0 as usize..=i1 as usize {
                points.push([x0 + i as f64 * g, y]);
            }
        }
    }
    Ok(())
}

/// A plan: the predictions at every point of a grid, and their summary.
#[derive(Debug, Clone)]
pub struct PlanOutcome {
    pub grid: Grid,
    pub predictions: Vec<Prediction>,
    pub target_error: f64,
    /// The share of the points whose 95% radius is at most `target_error`.
    pub share_under: f64,
    pub worst: Worst,
    /// The median 95% radius (m); infinite when more than half are unlocatable.
    pub median_r95: f64,
}

/// The plan of a route over a grid; its work (points times looks) bounded before it
/// starts ([`survey::check_work`]).
pub fn plan(
    route: &Route,
    rules: &PlanRules,
    grid: Grid,
    target_error: f64,
) -> Result<PlanOutcome, String> {
    survey::check_work(route.passes.iter(), rules, grid.points.len())?;
    let sampled = SampledRoute::new(route, rules)?;
    Ok(outcome(
        survey::predict(&sampled, &grid.points),
        grid,
        target_error,
    ))
}

fn outcome(predictions: Vec<Prediction>, grid: Grid, target_error: f64) -> PlanOutcome {
    let mut sorted: Vec<f64> = predictions.iter().map(|p| p.r95).collect();
    let share = share_under(&sorted, target_error);
    let worst = Worst::of(sorted.iter().copied());
    sorted.sort_unstable_by(f64::total_cmp);
    PlanOutcome {
        share_under: share,
        worst,
        median_r95: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        grid,
        predictions,
        target_error,
    }
}

/// The plan of a route with a suggested second leg added, on the same grid.
pub fn plan_with(
    route: &Route,
    s: &Suggestion,
    rules: &PlanRules,
    grid: Grid,
    target_error: f64,
) -> Result<PlanOutcome, String> {
    let passes = || route.passes.iter().chain(std::iter::once(&s.pass));
    survey::check_work(passes(), rules, grid.points.len())?;
    let sampled = SampledRoute::of_passes(passes(), rules)?;
    Ok(outcome(
        survey::predict(&sampled, &grid.points),
        grid,
        target_error,
    ))
}

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn fmt_opt(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        String::new()
    }
}

/// Writes the CSV grid, a row at a time: `x`, `y` (or `lon`, `lat` with a frame), `id` for
/// sensors, `r95_m`, `rmse_m`, `reports`, `under_target`.
pub fn write_plan_csv(
    w: &mut dyn std::io::Write,
    o: &PlanOutcome,
    frame: Option<&LocalFrame>,
) -> std::io::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    let mut head: Vec<&str> = Vec::with_capacity(7);
    if o.grid.ids.is_some() {
        head.push("id");
    }
    head.extend(if frame.is_some() {
        ["lon", "lat"]
    } else {
        ["x", "y"]
    });
    head.extend(["r95_m", "rmse_m", "reports", "under_target"]);
    out.write_record(&head)?;
    let mut row: Vec<String> = Vec::with_capacity(7);
    for (k, (p, pr)) in o.grid.points.iter().zip(&o.predictions).enumerate() {
        row.clear();
        if let Some(ids) = &o.grid.ids {
            row.push(senloc_io::write::cell(&ids[k]));
        }
        match frame {
            Some(f) => {
                let (lat, lon) = f.ground_to_geodetic(p[0], p[1]);
                row.push(format!("{lon:.8}"));
                row.push(format!("{lat:.8}"));
            }
            None => {
                row.push(format!("{:.3}", p[0]));
                row.push(format!("{:.3}", p[1]));
            }
        }
        row.push(fmt_opt(pr.r95));
        row.push(fmt_opt(pr.rmse));
        row.push(pr.reports.to_string());
        row.push(u8::from(pr.r95 <= o.target_error).to_string());
        out.write_record(&row)?;
    }
    out.flush()
}

/// The CSV grid as a string (see [`write_plan_csv`]).
pub fn plan_csv(o: &PlanOutcome, frame: Option<&LocalFrame>) -> String {
    let mut v = Vec::new();
    let _ = write_plan_csv(&mut v, o, frame);
    String::from_utf8(v).unwrap_or_default()
}

/// Writes the GeoJSON grid, a feature at a time: a FeatureCollection of the cells as
/// squares (a grid) or of the sensors as points, each with `r95_m`, `rmse_m`, `reports`,
/// `under_target` (and `id`).
pub fn write_plan_geojson(
    w: &mut dyn std::io::Write,
    o: &PlanOutcome,
    frame: Option<&LocalFrame>,
) -> std::io::Result<()> {
    let at = |x: f64, y: f64| match frame {
        Some(f) => {
            let (lat, lon) = f.ground_to_geodetic(x, y);
            json!([round(lon, 1e8), round(lat, 1e8)])
        }
        None => json!([round(x, 1e3), round(y, 1e3)]),
    };
    w.write_all(br#"{"type":"FeatureCollection","features":["#)?;
    for (k, (p, pr)) in o.grid.points.iter().zip(&o.predictions).enumerate() {
        let geometry = match o.grid.spacing {
            Some(g) => {
                let h = 0.5 * g;
                let ring: Vec<Value> = [[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]]
                    .iter()
                    .map(|d| at(p[0] + d[0], p[1] + d[1]))
                    .collect();
                json!({"type": "Polygon", "coordinates": [ring]})
            }
            None => json!({"type": "Point", "coordinates": at(p[0], p[1])}),
        };
        let mut props = json!({
            "r95_m": num(pr.r95),
            "rmse_m": num(pr.rmse),
            "reports": pr.reports,
            "under_target": pr.r95 <= o.target_error,
        });
        if let Some(ids) = &o.grid.ids {
            props["id"] = json!(ids[k]);
        }
        if k > 0 {
            w.write_all(b",")?;
        }
        serde_json::to_writer(
            &mut *w,
            &json!({"type": "Feature", "geometry": geometry, "properties": props}),
        )?;
    }
    w.write_all(b"]}\n")
}

/// The GeoJSON grid as a string (see [`write_plan_geojson`]).
pub fn plan_geojson(o: &PlanOutcome, frame: Option<&LocalFrame>) -> String {
    let mut v = Vec::new();
    let _ = write_plan_geojson(&mut v, o, frame);
    String::from_utf8(v).unwrap_or_default()
}

fn round(v: f64, scale: f64) -> f64 {
    (v * scale).round() / scale
}

/// The summary of a plan, as JSON: see docs/output.md, "plan". The largest finite radius
/// is null where no point is locatable.
pub fn plan_summary(o: &PlanOutcome) -> Value {
    let max_finite = if o.worst.located > 0 {
        num(o.worst.max_r95)
    } else {
        Value::Null
    };
    json!({
        "points": o.grid.points.len(),
        "spacing_m": o.grid.spacing,
        "target_error_m": o.target_error,
        "share_under_target": o.share_under,
        "worst_r95_m": if o.worst.unlocatable > 0 { Value::Null } else { max_finite.clone() },
        "max_finite_r95_m": max_finite,
        "median_r95_m": num(o.median_r95),
        "unlocatable": o.worst.unlocatable,
    })
}

/// The JSON summary of a run: the plan, the rules, and with a suggestion its leg and the
/// plan after it.
pub fn summary_json(
    before: &PlanOutcome,
    rules: &PlanRules,
    route: &Route,
    suggested: Option<(&Suggestion, &PlanOutcome)>,
) -> String {
    let noise = match rules.noise {
        survey::PlanNoise::Constant(s) => json!({"model": "constant", "sigma_deg": s.to_degrees()}),
        survey::PlanNoise::SqrtRange(s) => {
            json!({"model": "sqrt_range", "sigma0_deg": s.to_degrees()})
        }
        survey::PlanNoise::Elevation(s) => {
            json!({"model": "elevation", "sigma_deg": s.to_degrees()})
        }
    };
    let mut v = json!({
        "plan": plan_summary(before),
        "route": {
            "passes": route.passes.iter().map(|p| json!({
                "id": p.id,
                "waypoints": p.track.samples().len(),
                "duration_s": p.track.samples().last().map_or(0.0, |s| s.t),
            })).collect::<Vec<_>>(),
        },
        "rules": {
            "range_m": rules.range,
            "look_interval_s": rules.delta,
            "report_interval_s": rules.interval,
            "max_reports": rules.max_reports,
            "sound_speed_mps": rules.sound_speed,
            "bin_width_deg": rules.bin_width.to_degrees(),
            "bias_known": rules.bias_known,
            "track_sigma_m": rules.track_sigma,
            "sensor_height_m": rules.sensor_height,
            "noise": noise,
        },
    });
    if let Some((s, after)) = suggested {
        let [a, b] = [s.pass.track.samples()[0], s.pass.track.samples()[1]];
        v["suggestion"] = json!({
            "direction_deg": s.direction_deg,
            "offset_m": s.offset_m,
            "height_m": s.height_m,
            "speed_mps": s.speed,
            "start": [a.x, a.y],
            "end": [b.x, b.y],
            "duration_s": b.t,
            "candidates": s.tried,
            "plan": plan_summary(after),
        });
    }
    let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polygon_grid_holds_the_cells_inside_it() {
        // A 1000 m square with a 400 m square hole: 100 - 16 cells of 100 m.
        let outer = vec![
            [0.0, 0.0],
            [1000.0, 0.0],
            [1000.0, 1000.0],
            [0.0, 1000.0],
            [0.0, 0.0],
        ];
        let hole = vec![
            [300.0, 300.0],
            [700.0, 300.0],
            [700.0, 700.0],
            [300.0, 700.0],
            [300.0, 300.0],
        ];
        let g = grid(&Area::Polygons(vec![vec![outer, hole]]), 100.0).unwrap();
        assert_eq!(g.points.len(), 84);
        assert!(!g.points.contains(&[450.0, 450.0]));
        let b = grid(&Area::Box([0.0, 0.0, 1000.0, 1000.0]), 100.0).unwrap();
        assert_eq!(b.points.len(), 100);
    }

    fn frame() -> LocalFrame {
        LocalFrame::new(45.07, 7.68, 0.0).unwrap()
    }

    fn square(x0: f64, y0: f64, s: f64) -> String {
        format!(
            "[[{x0},{y0}],[{},{y0}],[{},{}],[{x0},{}],[{x0},{y0}]]",
            x0 + s,
            x0 + s,
            y0 + s,
            y0 + s
        )
    }

    fn area_err(text: &str, frame: Option<&LocalFrame>) -> String {
        parse_area(text, Path::new("a.geojson"), frame)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn an_open_ring_is_refused_by_its_feature_and_ring() {
        // Feature 1's hole ends short of its start: the fill would be another shape.
        let open = "[[200,200],[300,200],[300,300],[200,300],[200,210]]";
        let text = format!(
            r#"{{"type":"FeatureCollection","features":[
              {{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{}]}}}},
              {{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{},{open}]}}}}]}}"#,
            square(0.0, 0.0, 100.0),
            square(0.0, 0.0, 1000.0)
        );
        let e = area_err(&text, None);
        assert!(
            e.starts_with("a.geojson: feature 1: ring 1 (a hole) is not closed"),
            "{e}"
        );
        // A ring of three positions is no ring either.
        let e = area_err(
            r#"{"type":"Polygon","coordinates":[[[0,0],[1,0],[0,0]]]}"#,
            None,
        );
        assert!(e.contains("ring 0 (the outer ring) has 3 positions"), "{e}");
        // Inside a MultiPolygon the polygon is named too.
        let text = format!(
            r#"{{"type":"MultiPolygon","coordinates":[[{}],[[[0,0],[5,0],[5,5],[0,5],[0,1]]]]}}"#,
            square(0.0, 0.0, 1.0)
        );
        let e = area_err(&text, None);
        assert!(
            e.contains("polygon 1: ring 0 (the outer ring) is not closed"),
            "{e}"
        );
    }

    #[test]
    fn a_hole_outside_its_shell_is_refused() {
        let text = format!(
            r#"{{"type":"Feature","geometry":{{"type":"Polygon","coordinates":[{},{}]}}}}"#,
            square(0.0, 0.0, 1000.0),
            square(2000.0, 0.0, 100.0)
        );
        let e = area_err(&text, None);
        assert!(e.contains("ring 1 (a hole) lies outside ring 0"), "{e}");
        // A hole that crosses its outer ring (the reviewer's case: x 500..1500).
        let crossing = r#"[[500,500],[1500,500],[1500,600],[500,600],[500,500]]"#;
        let text = format!(
            r#"{{"type":"Polygon","coordinates":[{},{crossing}]}}"#,
            square(0.0, 0.0, 1000.0)
        );
        let e = area_err(&text, None);
        assert!(e.contains("ring 1 (a hole) crosses ring 0"), "{e}");
        assert!(e.contains("2 of its 5 vertices lie outside"), "{e}");
        // A hole that touches its outer ring along an edge is a hole.
        let touching = r#"[[0,400],[200,400],[200,600],[0,600],[0,400]]"#;
        let text = format!(
            r#"{{"type":"Polygon","coordinates":[{},{touching}]}}"#,
            square(0.0, 0.0, 1000.0)
        );
        assert!(
            parse_area(&text, Path::new("a.geojson"), None).is_ok(),
            "{text}"
        );
        // The same hole inside: 100 cells less 1.
        let text = format!(
            r#"{{"type":"Polygon","coordinates":[{},{}]}}"#,
            square(0.0, 0.0, 1000.0),
            square(410.0, 410.0, 80.0)
        );
        let a = parse_area(&text, Path::new("a.geojson"), None).unwrap();
        assert_eq!(grid(&a, 100.0).unwrap().points.len(), 99);
    }

    #[test]
    fn a_degree_box_without_the_origin_is_refused() {
        let e = parse_box("7.68,45.07,7.72,45.09", None).unwrap_err();
        assert!(
            e.contains("reads as degrees") && e.contains("0.04 x 0.02 m"),
            "{e}"
        );
        // In metres a box of the same numbers scaled is a box.
        assert_eq!(
            parse_box("768,4507,772,4509", None).unwrap(),
            Area::Box([768.0, 4507.0, 772.0, 4509.0])
        );
        // With the origin it is the polygon of its corners, about 3.2 x 2.2 km.
        let f = frame();
        let Area::Polygons(p) = parse_box("7.68,45.07,7.72,45.09", Some(&f)).unwrap() else {
            panic!("a polygon")
        };
        let c = p[0][0][2];
        assert!(
            (c[0] - 3152.0).abs() < 20.0 && (c[1] - 2224.0).abs() < 10.0,
            "{c:?}"
        );
        let e = parse_box("1,2,3", None).unwrap_err();
        assert!(e.contains("four numbers") && e.contains("not 3"), "{e}");
    }

    #[test]
    fn a_degree_geojson_without_the_origin_is_refused() {
        let text = r#"{"type":"Polygon","coordinates":[[[7.68,45.07],[7.72,45.07],[7.72,45.09],[7.68,45.09],[7.68,45.07]]]}"#;
        let e = area_err(text, None);
        assert!(
            e.contains("read as longitudes and latitudes") && e.contains("origin"),
            "{e}"
        );
        let f = frame();
        assert!(parse_area(text, Path::new("a.geojson"), Some(&f)).is_ok());
        let text = r#"{"type":"Point","coordinates":[7.68,45.07]}"#;
        assert!(area_err(text, None).contains("read as longitudes"));
        // Small numbers across more than a metre are metres.
        let text = format!(
            r#"{{"type":"Polygon","coordinates":[{}]}}"#,
            square(0.0, 0.0, 90.0)
        );
        assert!(parse_area(&text, Path::new("a.geojson"), None).is_ok());
    }

    #[test]
    fn areas_far_from_the_origin_or_off_the_earth_are_refused() {
        let f = frame();
        let e = parse_box("-200,45,-199,46", Some(&f)).unwrap_err();
        assert!(e.contains("longitude"), "{e}");
        // Thousands of km wide: past locate's limit, whose number is senloc-io's.
        let e = parse_box("0,40,20,50", Some(&f)).unwrap_err();
        let km = format!(
            "{:.0} km one field",
            senloc_io::input::IMPLAUSIBLE_M / 1000.0
        );
        assert!(e.contains(&km), "{e}");
        let e = area_err(
            r#"{"type":"Feature","properties":{"id":"far"},"geometry":{"type":"Point","coordinates":[45.07,7.68]}}"#,
            Some(&f),
        );
        assert!(e.contains("km from the origin"), "{e}");
        let e = parse_points_csv(
            "id,lat,lon\nA,45.07,7.68\nB,7.68,45.07\n",
            Path::new("s.csv"),
            Some(&f),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("s.csv:3: sensor 'B' is"), "{e}");
    }

    #[test]
    fn no_cell_centre_lies_outside_a_box() {
        let e = grid(&Area::Box([0.0, 0.0, 10.0, 10.0]), 1e9).unwrap_err();
        assert!(e.contains("no 1000000000 m grid point falls inside"), "{e}");
        // 120 m across at 100 m: one centre (50 m in), not a second at 150 m.
        for (b, g) in [
            ([0.0, 0.0, 120.0, 120.0], 100.0),
            ([-3.0, 2.0, 97.5, 41.0], 7.0),
        ] {
            let pts = grid(&Area::Box(b), g).unwrap().points;
            assert!(!pts.is_empty());
            for p in &pts {
                assert!(
                    p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3],
                    "{p:?}"
                );
            }
            // Every centre of the cells that fit: floor(w / g + 1/2) a row.
            let per = |w: f64| (w / g + 0.5).floor() as usize;
            assert_eq!(pts.len(), per(b[2] - b[0]) * per(b[3] - b[1]));
        }
    }

    #[test]
    fn the_plans_own_csv_reads_back_as_an_area() {
        let ids = ["a,b", "say \"hi\"", "=SUM(A1)", "plain"];
        let pts: Vec<(String, [f64; 2])> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| (id.to_string(), [i as f64 * 100.0, 50.0]))
            .collect();
        let g = grid(&Area::Points(pts.clone()), 50.0).unwrap();
        let n = g.points.len();
        let o = outcome(
            vec![
                Prediction {
                    r95: 3.0,
                    rmse: 1.0,
                    cov: None,
                    reports: 4
                };
                n
            ],
            g,
            10.0,
        );
        let csv = plan_csv(&o, None);
        let back = parse_points_csv(&csv, Path::new("plan.csv"), None).unwrap();
        // The writer quotes a formula and the reader takes the quote off: ids come back as
        // they were.
        let want: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
        let got: Vec<String> = back.iter().map(|(id, _)| id.clone()).collect();
        assert_eq!(got, want);
        assert_eq!(back[3].1, [300.0, 50.0]);
    }

    #[test]
    fn every_bad_row_of_a_sensor_list_is_named() {
        let e = parse_points_csv("id,x,y\nA,1,2\nB,abc,3\nC,4,\n", Path::new("s.csv"), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.csv:3: field 'x'") && e.contains("s.csv:4: field 'y'"),
            "{e}"
        );
    }

    fn untimed(points: usize, comment_bytes: usize) -> String {
        let mut s = String::from("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\">\n");
        s.push_str("<metadata><time>2026-01-01T00:00:00Z</time></metadata>\n<rte>\n");
        s.push_str(&format!("<!-- {} -->\n", "x\n".repeat(comment_bytes / 2)));
        for i in 0..points {
            s.push_str(&format!(
                "<rtept lat=\"{:.6}\" lon=\"7.68\"><ele>100</ele></rtept>\n<!-- {} -->\n",
                45.07 + i as f64 * 1e-5,
                "y\n".repeat(comment_bytes / 2 / points.max(1))
            ));
        }
        s.push_str("</rte>\n</gpx>\n");
        s
    }

    fn ctx(f: &LocalFrame) -> RouteContext<'_> {
        RouteContext {
            frame: Some(f),
            ground_alt: 0.0,
            open: None,
            speed: Some(20.0),
        }
    }

    #[test]
    fn an_untimed_gpx_with_a_timed_metadata_is_flown_at_the_speed() {
        let f = frame();
        let r = parse_route(&untimed(3, 0), Path::new("r.gpx"), &ctx(&f)).unwrap();
        assert_eq!(r.passes.len(), 1);
        let s = r.passes[0].track.samples();
        // Two steps of 1e-5 degree of latitude (1.11 m each) at 20 m/s.
        assert!((s[2].t - 2.0 * 1.1114 / 20.0).abs() < 1e-3, "{:?}", s[2]);
        // A bad point is named by its line, past the comments.
        let text = untimed(3, 200).replace("lat=\"45.070010\"", "lat=\"north\"");
        let e = parse_route(&text, Path::new("r.gpx"), &ctx(&f)).unwrap_err();
        let want = text.lines().position(|l| l.contains("north")).unwrap() + 1;
        assert_eq!(e.line, Some(want), "{e}");
    }

    /// The least of three timings (s) of `f` run `times` times.
    fn best(f: &dyn Fn(), times: usize) -> f64 {
        (0..3)
            .map(|_| {
                let t = std::time::Instant::now();
                for _ in 0..times {
                    f();
                }
                t.elapsed().as_secs_f64() / times as f64
            })
            .fold(f64::INFINITY, f64::min)
            .max(1e-9)
    }

    /// How many times as long `large` (ten times `small`) takes. The small one is timed ten
    /// times over, so that both timings are as long and a machine shared with other work
    /// (builds, the other tests) slows both alike; the least ratio of a few tries, so that
    /// a moment of it does not fail a linear path, while a quadratic one (a ratio near 100)
    /// fails every try.
    fn growth(small: &dyn Fn(), large: &dyn Fn()) -> f64 {
        let mut least = f64::INFINITY;
        for _ in 0..10 {
            least = least.min(best(large, 1) / best(small, 10));
            if least < 20.0 {
                break;
            }
        }
        least
    }

    #[test]
    fn an_untimed_gpx_is_read_in_linear_time() {
        let f = frame();
        for (small, large) in [
            (untimed(20_000, 0), untimed(200_000, 0)),
            (untimed(3, 80_000), untimed(3, 800_000)),
        ] {
            let read = |text: &str| {
                parse_route(text, Path::new("r.gpx"), &ctx(&f)).unwrap();
            };
            let ratio = growth(&|| read(&small), &|| read(&large));
            assert!(
                ratio < 20.0,
                "10 times the file took {ratio:.1} times as long"
            );
        }
    }

    /// A comb of `n` horizontal teeth on a spine: rows grow with the vertices, but each row
    /// crosses a few edges, so a scan that looks at every edge a row is quadratic. The teeth
    /// hold whole cells: 2 rows of 2 (x 1.5, 2.5) a tooth, beside 4 of the spine's.
    fn comb(n: usize) -> Area {
        let mut ring = vec![[0.0, 0.0]];
        for j in 0..n {
            let y = 4.0 * j as f64;
            ring.extend([[1.0, y], [1.0, y + 1.0], [3.0, y + 1.0], [3.0, y + 3.0]]);
            ring.extend([[1.0, y + 3.0], [1.0, y + 4.0]]);
        }
        ring.extend([[0.0, 4.0 * n as f64], [0.0, 0.0]]);
        Area::Polygons(vec![vec![ring]])
    }

    #[test]
    fn a_polygon_is_scanned_in_linear_time() {
        let (small, large) = (comb(20_000), comb(200_000));
        assert_eq!(
            grid(&small, 1.0).unwrap().points.len(),
            20_000 * (2 * 2 + 4)
        );
        let scan = |a: &Area| {
            grid(a, 1.0).unwrap();
        };
        let ratio = growth(&|| scan(&small), &|| scan(&large));
        assert!(
            ratio < 20.0,
            "10 times the vertices took {ratio:.1} times as long"
        );
    }

    #[test]
    fn a_scan_past_its_crossings_is_refused_before_it_starts() {
        // A tall comb of 5,000 narrow teeth, 5,000 rows high: 5e7 crossings and more, none
        // of them a cell.
        let (n, h) = (5_000usize, 5_001.0);
        let mut ring = vec![[0.0, 0.0], [2.0 * n as f64, 0.0]];
        for i in (0..n).rev() {
            let x = 2.0 * i as f64;
            ring.extend([[x + 0.2, 0.1], [x + 0.2, h], [x + 0.1, h], [x + 0.1, 0.1]]);
        }
        ring.push([0.0, 0.0]);
        let t = std::time::Instant::now();
        let e = grid(&Area::Polygons(vec![vec![ring]]), 1.0).unwrap_err();
        assert!(e.contains("make the spacing coarser"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 2.0);
    }

    #[test]
    fn a_huge_grid_is_refused_before_it_is_made() {
        let e = grid(&Area::Box([0.0, 0.0, 1e7, 1e7]), 1.0).unwrap_err();
        assert!(e.contains("coarser"), "{e}");
    }
}

/// The plan's readers on arbitrary and broken input (proptest, a fixed seed): an
/// error or a value, never a panic, and a broken row or point named by its line and field.
#[cfg(test)]
mod props {
    use super::*;
    use proptest::prelude::*;

    fn frame() -> LocalFrame {
        LocalFrame::new(45.07, 7.68, 0.0).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 200,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(18),
            ..ProptestConfig::default()
        })]

        #[test]
        fn the_area_readers_never_panic(text in ".{0,400}", geo in any::<bool>()) {
            let f = frame();
            let fr = geo.then_some(&f);
            for name in ["a.geojson", "a.csv"] {
                if let Ok(a) = parse_area(&text, Path::new(name), fr) {
                    let _ = grid(&a, 50.0);
                }
            }
            let json = format!("{{\"type\":\"Polygon\",\"coordinates\":[{text}]}}");
            let _ = parse_area(&json, Path::new("a.geojson"), fr);
            if let Ok(a) = parse_box(&text, fr) {
                let _ = grid(&a, 100.0);
            }
        }

        #[test]
        fn the_route_readers_never_panic(text in ".{0,400}", speed in any::<bool>()) {
            let f = frame();
            let open = OpenLegs { area: [0.0, 0.0, 1000.0, 1000.0], range: 3000.0 };
            let ctx = RouteContext {
                frame: Some(&f),
                ground_alt: 0.0,
                open: Some(&open),
                speed: speed.then_some(20.0),
            };
            for name in ["r.toml", "r.csv"] {
                let _ = parse_route(&text, Path::new(name), &ctx);
            }
            let gpx = format!("<gpx version=\"1.1\"><rte><rtept lat=\"45.07\" lon=\"7.68\">{text}</rtept></rte></gpx>");
            let _ = parse_route(&gpx, Path::new("r.gpx"), &ctx);
        }

        #[test]
        fn a_bad_sensor_row_is_named_by_line_and_field(
            rows in 1usize..40,
            bad in 0usize..40,
            col in 0usize..2,
            junk in "[a-z]{1,6}",
        ) {
            let bad = bad % rows;
            let mut text = String::from("id,x,y\n# a comment line\n");
            for i in 0..rows {
                let (x, y) = if i == bad {
                    if col == 0 { (junk.clone(), "1".to_string()) } else { ("1".to_string(), junk.clone()) }
                } else {
                    (format!("{}", i * 10), "5".to_string())
                };
                text.push_str(&format!("\"S,{i}\",{x},{y}\n"));
            }
            let e = parse_points_csv(&text, Path::new("s.csv"), None).unwrap_err().to_string();
            let field = ["x", "y"][col];
            let want = format!("s.csv:{}: field '{field}'", bad + 3);
            prop_assert!(e.contains(&want), "{} in {}", want, e);
        }

        #[test]
        fn a_bad_gpx_point_is_named_by_its_line(points in 2usize..30, bad in 0usize..30, pad in 0usize..5) {
            let bad = bad % points;
            let f = frame();
            let ctx = RouteContext { frame: Some(&f), ground_alt: 0.0, open: None, speed: Some(10.0) };
            let mut text = String::from("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\"><rte>\n");
            let mut line = 0;
            for i in 0..points {
                text.push_str(&"<!-- pad -->\n".repeat(pad));
                if i == bad {
                    line = text.matches('\n').count() + 1;
                    text.push_str("<rtept lat=\"91\" lon=\"7.68\"/>\n");
                } else {
                    text.push_str(&format!("<rtept lat=\"{}\" lon=\"7.68\"/>\n", 45.0 + i as f64 * 1e-3));
                }
            }
            text.push_str("</rte></gpx>\n");
            let e = parse_route(&text, Path::new("r.gpx"), &ctx).unwrap_err();
            prop_assert_eq!(e.line, Some(line), "{}", e);
        }

        #[test]
        fn an_open_ring_is_named_wherever_it_is(
            features in 1usize..6,
            which in 0usize..6,
            holes in 0usize..3,
            ring in 0usize..3,
        ) {
            let which = which % features;
            let ring = ring % (holes + 1);
            let sq = |x0: f64, s: f64, open: bool| {
                let end = if open { x0 + 1.0 } else { x0 };
                format!("[[{x0},{x0}],[{},{x0}],[{},{}],[{x0},{}],[{end},{x0}]]", x0 + s, x0 + s, x0 + s, x0 + s)
            };
            let fs: Vec<String> = (0..features)
                .map(|k| {
                    let mut rings = vec![sq(0.0, 1000.0, k == which && ring == 0)];
                    for h in 0..holes {
                        rings.push(sq(100.0 + 200.0 * h as f64, 100.0, k == which && ring == h + 1));
                    }
                    format!("{{\"type\":\"Feature\",\"geometry\":{{\"type\":\"Polygon\",\"coordinates\":[{}]}}}}", rings.join(","))
                })
                .collect();
            let text = format!("{{\"type\":\"FeatureCollection\",\"features\":[{}]}}", fs.join(","));
            let e = parse_area(&text, Path::new("a.geojson"), None).unwrap_err().to_string();
            let want = format!("feature {which}: ring {ring} ");
            prop_assert!(e.contains(&want) && e.contains("not closed"), "{} in {}", want, e);
        }
    }
}
