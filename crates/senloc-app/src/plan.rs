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
//! (rows times edges, never points times edges).

use std::fmt::{self, Write as _};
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
    /// Polygons, each its rings (outer first, then holes), filled even-odd.
    Polygons(Vec<Vec<Vec<[f64; 2]>>>),
    /// Expected sensor positions, with their ids.
    Points(Vec<(String, [f64; 2])>),
}

impl Area {
    /// The box around the area.
    pub fn bounds(&self) -> Option<[f64; 4]> {
        let pts: Vec<[f64; 2]> = match self {
            Area::Box(b) => return Some(*b),
            Area::Polygons(p) => p.iter().flatten().flatten().copied().collect(),
            Area::Points(p) => p.iter().map(|(_, q)| *q).collect(),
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

/// Parses a box `x_min,y_min,x_max,y_max` (metres), or with a frame
/// `west,south,east,north` (degrees, turned into the polygon of its corners).
pub fn parse_box(text: &str, frame: Option<&LocalFrame>) -> Result<Area, String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{text:?}: a box is four numbers x_min,y_min,x_max,y_max"))?;
    let [a, b, c, d] = v[..] else {
        return Err(format!(
            "{text:?}: a box is four numbers x_min,y_min,x_max,y_max"
        ));
    };
    if !([a, b, c, d].iter().all(|x| x.is_finite()) && a < c && b < d) {
        return Err(format!(
            "{text:?}: the box needs x_min < x_max and y_min < y_max, all finite"
        ));
    }
    match frame {
        None => Ok(Area::Box([a, b, c, d])),
        Some(f) => {
            if !(-90.0..=90.0).contains(&b) || !(-90.0..=90.0).contains(&d) {
                return Err(format!("{text:?}: latitudes must lie in [-90, 90]"));
            }
            let ring = [[a, b], [c, b], [c, d], [a, d], [a, b]]
                .iter()
                .map(|p| f.ground_xy(p[1], p[0]))
                .collect();
            Ok(Area::Polygons(vec![vec![ring]]))
        }
    }
}

/// A point of a file in the local frame: lon/lat through the frame, else as given.
fn local(frame: Option<&LocalFrame>, a: f64, b: f64) -> [f64; 2] {
    match frame {
        Some(f) => f.ground_xy(b, a),
        None => [a, b],
    }
}

fn json_line(e: &serde_json::Error) -> Option<usize> {
    (e.line() > 0).then_some(e.line())
}

/// Parses an area file: a CSV of sensor positions (`id`, `x`, `y`, or `lat`, `lon` with a
/// frame), or GeoJSON (Polygon and MultiPolygon geometries are the area; Point and
/// MultiPoint ones are sensors, their id from a property `id` or `name`).
pub fn parse_area(text: &str, path: &Path, frame: Option<&LocalFrame>) -> Result<Area, PlanError> {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with('{') {
        let v: Value = serde_json::from_str(t)
            .map_err(|e| perr(Some(path), json_line(&e), format!("not GeoJSON: {e}")))?;
        let mut polys = Vec::new();
        let mut points = Vec::new();
        collect_geojson(&v, None, frame, &mut polys, &mut points, 0)
            .map_err(|m| perr(Some(path), None, m))?;
        let n: usize = polys.iter().flatten().map(Vec::len).sum();
        if n > MAX_POLYGON_VERTICES {
            return Err(perr(
                Some(path),
                None,
                format!("the polygons have over {MAX_POLYGON_VERTICES} vertices"),
            ));
        }
        return match (polys.is_empty(), points.is_empty()) {
            (false, true) => Ok(Area::Polygons(polys)),
            (true, false) => Ok(Area::Points(points)),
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

fn coord(v: &Value, frame: Option<&LocalFrame>) -> Result<[f64; 2], String> {
    let a = v.as_array().ok_or("a position is not an array")?;
    let x = a.first().and_then(Value::as_f64);
    let y = a.get(1).and_then(Value::as_f64);
    match (x, y) {
        (Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
            if frame.is_some() && !(-90.0..=90.0).contains(&y) {
                return Err(format!("latitude {y} is out of [-90, 90]"));
            }
            Ok(local(frame, x, y))
        }
        _ => Err("a position needs two numbers".into()),
    }
}

fn polygon(v: &Value, frame: Option<&LocalFrame>) -> Result<Vec<Vec<[f64; 2]>>, String> {
    let rings = v
        .as_array()
        .ok_or("a Polygon's coordinates are not rings")?;
    let mut out = Vec::with_capacity(rings.len());
    for r in rings {
        let pts = r
            .as_array()
            .ok_or("a ring is not an array")?
            .iter()
            .map(|p| coord(p, frame))
            .collect::<Result<Vec<_>, _>>()?;
        if pts.len() < 4 {
            return Err(format!(
                "a ring has {} positions; GeoJSON rings have at least 4 (closed)",
                pts.len()
            ));
        }
        out.push(pts);
    }
    if out.is_empty() {
        return Err("a Polygon has no ring".into());
    }
    Ok(out)
}

type Polys = Vec<Vec<Vec<[f64; 2]>>>;

fn collect_geojson(
    v: &Value,
    props: Option<&Value>,
    frame: Option<&LocalFrame>,
    polys: &mut Polys,
    points: &mut Vec<(String, [f64; 2])>,
    depth: usize,
) -> Result<(), String> {
    if depth > 8 {
        return Err("GeoJSON nested too deeply".into());
    }
    let kind = v.get("type").and_then(Value::as_str).unwrap_or("");
    let name = |n: usize| {
        props
            .and_then(|p| p.get("id").or_else(|| p.get("name")))
            .map(|x| x.as_str().map_or_else(|| x.to_string(), str::to_string))
            .unwrap_or_else(|| format!("P{n}"))
    };
    let coords = || {
        v.get("coordinates")
            .ok_or(format!("a {kind} has no coordinates"))
    };
    match kind {
        "FeatureCollection" => {
            let fs = v
                .get("features")
                .and_then(Value::as_array)
                .ok_or("a FeatureCollection has no features")?;
            for (i, f) in fs.iter().enumerate() {
                collect_geojson(f, None, frame, polys, points, depth + 1)
                    .map_err(|m| format!("feature {i}: {m}"))?;
            }
        }
        "Feature" => {
            if let Some(g) = v.get("geometry").filter(|g| !g.is_null()) {
                collect_geojson(g, v.get("properties"), frame, polys, points, depth + 1)?;
            }
        }
        "GeometryCollection" => {
            for g in v
                .get("geometries")
                .and_then(Value::as_array)
                .ok_or("a GeometryCollection has no geometries")?
            {
                collect_geojson(g, props, frame, polys, points, depth + 1)?;
            }
        }
        "Polygon" => polys.push(polygon(coords()?, frame)?),
        "MultiPolygon" => {
            for p in coords()?.as_array().ok_or("a MultiPolygon is not a list")? {
                polys.push(polygon(p, frame)?);
            }
        }
        "Point" => {
            let id = name(points.len() + 1);
            points.push((id, coord(coords()?, frame)?));
        }
        "MultiPoint" => {
            for p in coords()?.as_array().ok_or("a MultiPoint is not a list")? {
                let id = format!("{}.{}", name(points.len() + 1), points.len() + 1);
                points.push((id, coord(p, frame)?));
            }
        }
        "" => return Err("a GeoJSON object has no type".into()),
        _ => {}
    }
    if points.len() > MAX_POINTS {
        return Err(format!("over {MAX_POINTS} sensors"));
    }
    Ok(())
}

/// A CSV of sensor positions: `x`, `y` (or `lat`, `lon` with a frame) and an optional
/// `id` (else S1, S2, ...); `#` starts a comment line.
pub fn parse_points_csv(
    text: &str,
    path: &Path,
    frame: Option<&LocalFrame>,
) -> Result<Vec<(String, [f64; 2])>, PlanError> {
    let at = |line: usize, m: String| perr(Some(path), Some(line), m);
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hl, header)) = rows.next() else {
        return Err(perr(Some(path), None, "the sensor list is empty"));
    };
    let names: Vec<String> = header
        .trim_start_matches('\u{feff}')
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let col = |n: &str| names.iter().position(|c| c == n);
    let (ca, cb, geo) = match (col("x"), col("y"), col("lon"), col("lat")) {
        (Some(x), Some(y), _, _) => (x, y, false),
        (_, _, Some(lon), Some(lat)) => (lon, lat, true),
        _ => {
            return Err(at(
                hl,
                format!("the header ({header}) needs x and y, or lat and lon, columns"),
            ));
        }
    };
    if geo && frame.is_none() {
        return Err(at(
            hl,
            "lat/lon positions need the WGS84 origin of the local frame".into(),
        ));
    }
    let cid = col("id").or_else(|| col("sensor"));
    let mut out = Vec::new();
    for (line, l) in rows {
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(at(
                line,
                format!("{} fields; the header has {}", cells.len(), names.len()),
            ));
        }
        let num = |c: usize| -> Result<f64, PlanError> {
            cells[c]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    at(
                        line,
                        format!("{} = {:?} is not a number", names[c], cells[c]),
                    )
                })
        };
        let (a, b) = (num(ca)?, num(cb)?);
        if geo && !(-90.0..=90.0).contains(&b) {
            return Err(at(line, format!("latitude {b} is out of [-90, 90]")));
        }
        let p = if geo { local(frame, a, b) } else { [a, b] };
        let id = cid.map_or_else(|| format!("S{}", out.len() + 1), |c| cells[c].to_string());
        out.push((id, p));
        if out.len() > MAX_POINTS {
            return Err(at(line, format!("over {MAX_POINTS} sensors")));
        }
    }
    if out.is_empty() {
        return Err(perr(Some(path), None, "the sensor list has no sensor"));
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
        if !text.contains("<time") {
            return untimed_gpx(text, path, frame, ground_alt, ctx.speed);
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
/// `trkpt`s) a pass flown at `speed`, heights from `ele` above `ground_alt` (0 without).
fn untimed_gpx(
    text: &str,
    path: &Path,
    frame: &LocalFrame,
    ground_alt: f64,
    speed: Option<f64>,
) -> Result<Route, PlanError> {
    use quick_xml::events::Event;
    let line_at = |pos: u64| {
        let pos = usize::try_from(pos).unwrap_or(usize::MAX).min(text.len());
        1 + text.as_bytes()[..pos]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    };
    let mut reader = quick_xml::Reader::from_str(text);
    // (name, first line, points (lat, lon, ele, line))
    type Pass = (Option<String>, usize, Vec<(f64, f64, Option<f64>, usize)>);
    let mut passes: Vec<Pass> = Vec::new();
    let mut stack: Vec<Vec<u8>> = Vec::new();
    let mut current: Option<Pass> = None;
    let mut point: Option<(f64, f64, Option<f64>, usize)> = None;
    let mut total = 0usize;
    loop {
        let pos = reader.buffer_position();
        let ev = reader.read_event().map_err(|e| {
            perr(
                Some(path),
                Some(line_at(reader.error_position())),
                e.to_string(),
            )
        })?;
        let line = line_at(pos);
        match ev {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let name = e.local_name().as_ref().to_vec();
                let parent = stack.last().map(Vec::as_slice);
                match (parent, name.as_slice()) {
                    (Some(b"gpx"), b"rte" | b"trk") => current = Some((None, line, Vec::new())),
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
    Route::from_samples(out).map_err(|e| perr(Some(path), e.line, e.message))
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

/// The grid of an area: cell centres `spacing` apart over its box (inside its polygons),
/// or its sensors. Refused past [`MAX_POINTS`] before any point is made.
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
    let nx = ((b[2] - b[0]) / spacing).ceil().max(1.0);
    let ny = ((b[3] - b[1]) / spacing).ceil().max(1.0);
    if nx.is_nan() || ny.is_nan() || nx * ny > MAX_POINTS as f64 {
        return Err(format!(
            "a {spacing} m grid over {:.0} x {:.0} m is {:.0} points, over {MAX_POINTS}; make \
             the spacing coarser",
            b[2] - b[0],
            b[3] - b[1],
            nx * ny
        ));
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
        Area::Polygons(polys) => {
            // Edges by their lowest y, swept up the rows with an active list, so that a row
            // looks only at the edges that span it.
            let mut edges: Vec<([f64; 2], [f64; 2])> = polys
                .iter()
                .flatten()
                .flat_map(|r| r.windows(2).map(|w| (w[0], w[1])))
                .filter(|(a, c)| a[1] != c[1])
                .collect();
            edges.sort_by(|e, f| e.0[1].min(e.1[1]).total_cmp(&f.0[1].min(f.1[1])));
            let mut next = 0usize;
            let mut active: Vec<([f64; 2], [f64; 2])> = Vec::new();
            let mut xs = Vec::new();
            for j in 0..ny {
                let y = y0 + j as f64 * spacing;
                while next < edges.len() && edges[next].0[1].min(edges[next].1[1]) <= y {
                    active.push(edges[next]);
                    next += 1;
                }
                active.retain(|(a, c)| a[1].max(c[1]) >= y);
                xs.clear();
                for (a, c) in &active {
                    if (a[1] > y) != (c[1] > y) {
                        xs.push(a[0] + (y - a[1]) * (c[0] - a[0]) / (c[1] - a[1]));
                    }
                }
                xs.sort_by(f64::total_cmp);
                for pair in xs.chunks_exact(2) {
                    // Cell centres between the crossings: even-odd inside.
                    let i0 = ((pair[0] - x0) / spacing).ceil().max(0.0) as usize;
                    let i1 = ((pair[1] - x0) / spacing).floor();
                    if i1 < 0.0 {
                        continue;
                    }
                    let i1 = (i1 as usize).min(nx - 1);
                    for i in i0..=i1 {
                        points.push([x0 + i as f64 * spacing, y]);
                    }
                }
            }
        }
        Area::Points(_) => unreachable!(),
    }
    if points.is_empty() {
        return Err(format!(
            "no {spacing} m grid point falls inside the area; make the spacing finer"
        ));
    }
    Ok(Grid {
        points,
        ids: None,
        spacing: Some(spacing),
    })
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

/// The plan of a route over a grid.
pub fn plan(
    route: &Route,
    rules: &PlanRules,
    grid: Grid,
    target_error: f64,
) -> Result<PlanOutcome, String> {
    let sampled = SampledRoute::new(route, rules)?;
    Ok(outcome(
        survey::predict(&sampled, &grid.points),
        grid,
        target_error,
    ))
}

fn outcome(predictions: Vec<Prediction>, grid: Grid, target_error: f64) -> PlanOutcome {
    let r: Vec<f64> = predictions.iter().map(|p| p.r95).collect();
    let mut sorted = r.clone();
    sorted.sort_by(f64::total_cmp);
    PlanOutcome {
        share_under: share_under(&r, target_error),
        worst: Worst::of(r.iter().copied()),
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
    let sampled =
        SampledRoute::of_passes(route.passes.iter().chain(std::iter::once(&s.pass)), rules)?;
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

/// The CSV grid: `x`, `y` (or `lon`, `lat` with a frame), `id` for sensors, `r95_m`,
/// `rmse_m`, `reports`, `under_target`.
pub fn plan_csv(o: &PlanOutcome, frame: Option<&LocalFrame>) -> String {
    let mut s = String::new();
    let head = if frame.is_some() { "lon,lat" } else { "x,y" };
    let id = if o.grid.ids.is_some() { "id," } else { "" };
    let _ = writeln!(s, "{id}{head},r95_m,rmse_m,reports,under_target");
    for (k, (p, pr)) in o.grid.points.iter().zip(&o.predictions).enumerate() {
        if let Some(ids) = &o.grid.ids {
            let _ = write!(s, "{},", quote(&senloc_io::write::cell(&ids[k])));
        }
        match frame {
            Some(f) => {
                let (lat, lon) = f.ground_to_geodetic(p[0], p[1]);
                let _ = write!(s, "{lon:.8},{lat:.8}");
            }
            None => {
                let _ = write!(s, "{:.3},{:.3}", p[0], p[1]);
            }
        }
        let _ = writeln!(
            s,
            ",{},{},{},{}",
            fmt_opt(pr.r95),
            fmt_opt(pr.rmse),
            pr.reports,
            u8::from(pr.r95 <= o.target_error)
        );
    }
    s
}

/// The GeoJSON grid: a FeatureCollection of the cells as squares (a grid) or of the
/// sensors as points, each with `r95_m`, `rmse_m`, `reports`, `under_target` (and `id`).
pub fn plan_geojson(o: &PlanOutcome, frame: Option<&LocalFrame>) -> String {
    let at = |x: f64, y: f64| match frame {
        Some(f) => {
            let (lat, lon) = f.ground_to_geodetic(x, y);
            json!([round(lon, 1e8), round(lat, 1e8)])
        }
        None => json!([round(x, 1e3), round(y, 1e3)]),
    };
    let features: Vec<Value> = o
        .grid
        .points
        .iter()
        .zip(&o.predictions)
        .enumerate()
        .map(|(k, (p, pr))| {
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
            json!({"type": "Feature", "geometry": geometry, "properties": props})
        })
        .collect();
    let fc = json!({"type": "FeatureCollection", "features": features});
    let mut s = serde_json::to_string(&fc).unwrap_or_default();
    s.push('\n');
    s
}

/// A CSV cell quoted where it holds a comma, a quote or a line break.
fn quote(t: &str) -> String {
    if t.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", t.replace('"', "\"\""))
    } else {
        t.to_string()
    }
}

fn round(v: f64, scale: f64) -> f64 {
    (v * scale).round() / scale
}

/// The summary of a plan, as JSON: see docs/output.md, "plan".
pub fn plan_summary(o: &PlanOutcome) -> Value {
    json!({
        "points": o.grid.points.len(),
        "spacing_m": o.grid.spacing,
        "target_error_m": o.target_error,
        "share_under_target": o.share_under,
        "worst_r95_m": if o.worst.unlocatable > 0 { Value::Null } else { num(o.worst.max_r95) },
        "max_finite_r95_m": num(o.worst.max_r95),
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

    #[test]
    fn a_huge_grid_is_refused_before_it_is_made() {
        let e = grid(&Area::Box([0.0, 0.0, 1e7, 1e7]), 1.0).unwrap_err();
        assert!(e.contains("coarser"), "{e}");
    }
}
