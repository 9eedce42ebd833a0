//! The plan's areas of interest: a box (`x_min,y_min,x_max,y_max` in metres, or with a
//! WGS84 origin `west,south,east,north` in degrees), GeoJSON (Polygon and MultiPolygon
//! geometries the area, Point and MultiPoint ones expected sensors; bare, in a Feature, a
//! FeatureCollection or a GeometryCollection) read through the `geojson` crate, or a CSV of
//! sensors read by the table rules ([`crate::truth::parse_positions`]).
//!
//! What cannot be right is refused, never planned as another shape, and named by feature,
//! polygon and ring: a ring that is not closed, a ring that crosses itself (a bow-tie,
//! found by a sweep in n log n time), a hole outside its outer ring, a box or GeoJSON that
//! reads as degrees given without the origin, and on the earth a position beyond locate's
//! [`crate::input::IMPLAUSIBLE_M`] of the origin.

use std::collections::BTreeSet;
use std::path::Path;

use geojson::{GeoJson, Geometry, GeometryValue, JsonObject, JsonValue, Position};

use super::PlanError;
use crate::error::InputHint;
use crate::geo::{LocalFrame, check_geodetic};
use crate::input::IMPLAUSIBLE_M;

/// The most vertices of an area's polygons, all rings together.
pub const MAX_POLYGON_VERTICES: usize = 1_000_000;

/// The most sensors an area may list: senloc-sim's `survey::MAX_POINTS`, the most points a
/// plan evaluates (senloc-app checks the two are one number; senloc-io cannot name it).
pub const MAX_AREA_SENSORS: usize = 10_000_000;

/// The most point-in-ring tests of a polygon's holes against its outer ring (hole vertices
/// times outer vertices): about a second of work, as the scan's bound in senloc-app.
pub const MAX_HOLE_TESTS: u64 = 50_000_000;

/// The widest a box in local metres may be, in either direction, and still be taken for
/// metres when its corners would also read as longitudes and latitudes: a box of a metre
/// or less is degrees given without the frame's origin, never a survey area.
pub const DEGREE_BOX_MAX_M: f64 = 1.0;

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
        match self {
            Area::Box(b) => Some(*b),
            Area::Polygons(p) => bounds_of(p.iter().flatten().flatten().copied()),
            Area::Points(p) => bounds_of(p.iter().map(|(_, q)| *q)),
        }
    }
}

/// `[x_min, y_min, x_max, y_max]` of the points; `None` without any.
fn bounds_of(pts: impl Iterator<Item = [f64; 2]>) -> Option<[f64; 4]> {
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

/// Parses a box `x_min,y_min,x_max,y_max` (metres), or with a frame
/// `west,south,east,north` (degrees, turned into the polygon of its corners, each within
/// [`IMPLAUSIBLE_M`] of the origin as locate has it).
pub fn parse_box(text: &str, frame: Option<&LocalFrame>) -> Result<Area, PlanError> {
    let bad = |m: String| PlanError::new(None, None, m);
    let four = |n: usize| {
        format!(
            "{text:?}: a box is four numbers x_min,y_min,x_max,y_max (with the WGS84 origin \
             west,south,east,north in degrees), not {n}"
        )
    };
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 4 {
        return Err(bad(four(parts.len())));
    }
    let mut v = [0.0; 4];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p
            .trim()
            .parse::<f64>()
            .map_err(|_| bad(format!("{text:?}: {:?} is not a number", p.trim())))?;
    }
    let [a, b, c, d] = v;
    if !(v.iter().all(|x| x.is_finite()) && a < c && b < d) {
        return Err(bad(format!(
            "{text:?}: the box needs x_min < x_max and y_min < y_max, all finite"
        )));
    }
    match frame {
        None => {
            let degrees = check_geodetic(b, a, 0.0).is_ok() && check_geodetic(d, c, 0.0).is_ok();
            if degrees && c - a <= DEGREE_BOX_MAX_M && d - b <= DEGREE_BOX_MAX_M {
                return Err(bad(format!(
                    "{text:?} reads as degrees west,south,east,north, but without the WGS84 \
                     origin of the local frame a box is metres ({} x {} m here): give the \
                     origin, or the box in metres",
                    senloc_core::fmt::rounded(c - a, 3),
                    senloc_core::fmt::rounded(d - b, 3)
                ))
                .with_hint(InputHint::Origin));
            }
            Ok(Area::Box([a, b, c, d]))
        }
        Some(f) => {
            for (lat, lon) in [(b, a), (d, c)] {
                check_geodetic(lat, lon, 0.0).map_err(|e| bad(format!("{text:?}: {e}")))?;
            }
            let ring: Vec<[f64; 2]> = [[a, b], [c, b], [c, d], [a, d], [a, b]]
                .iter()
                .map(|p| f.ground_xy(p[1], p[0]))
                .collect();
            for (p, q) in ring.iter().zip([[a, b], [c, b], [c, d], [a, d]]) {
                near_origin(*p)
                    .map_err(|m| bad(format!("{text:?}: the corner {}, {} {m}", q[0], q[1])))?;
            }
            Ok(Area::Polygons(vec![vec![ring]]))
        }
    }
}

/// Whether a point of the area in the frame (m) is close enough to the origin to be of one
/// field, by locate's rule ([`IMPLAUSIBLE_M`]); the error completes a sentence naming the
/// point.
pub fn near_origin(p: [f64; 2]) -> Result<(), String> {
    let d = p[0].hypot(p[1]);
    if d <= IMPLAUSIBLE_M {
        return Ok(());
    }
    Err(format!(
        "is {:.0} km from the origin, more than the {:.0} km one field can span: give an \
         origin near the area (latitude and longitude swapped?)",
        d / 1000.0,
        IMPLAUSIBLE_M / 1000.0
    ))
}

/// Parses an area file: a CSV of sensor positions (see [`parse_points_csv`]) or GeoJSON
/// (Polygon and MultiPolygon geometries are the area, each ring closed, not crossing
/// itself, and each hole inside its outer ring; Point and MultiPoint ones are sensors,
/// their id from a property `id` or `name`). With a frame, every position lies within
/// [`IMPLAUSIBLE_M`] of the origin.
///
/// The GeoJSON is read by the `geojson` crate (a malformed file is named by its line, as
/// serde_json counts them); the walk over its tree names the feature, the polygon and the
/// ring where a check fails.
pub fn parse_area(text: &str, path: &Path, frame: Option<&LocalFrame>) -> Result<Area, PlanError> {
    let body = text.trim_start_matches('\u{feff}');
    let t = body.trim_start();
    if !t.starts_with('{') {
        return parse_points_csv(text, path, frame).map(Area::Points);
    }
    // The lines trimmed off the start, so that serde_json's line is the file's.
    let skipped = body[..body.len() - t.len()].matches('\n').count();
    let g: GeoJson = serde_json::from_str(t).map_err(|e| {
        let line = (e.line() > 0).then_some(e.line() + skipped);
        let words = crate::error::json_words(&e);
        PlanError::new(
            Some(path),
            line,
            format!("not GeoJSON (column {}): {words}", e.column()),
        )
    })?;
    let mut acc = Collected {
        frame,
        ..Collected::default()
    };
    let whole = |m: String| PlanError::new(Some(path), None, m);
    match &g {
        GeoJson::FeatureCollection(fc) => {
            for (i, f) in fc.features.iter().enumerate() {
                if let Some(geo) = &f.geometry {
                    acc.geometry(geo, f.properties.as_ref(), 0, &Place::of("feature", i))
                        .map_err(whole)?;
                }
            }
        }
        GeoJson::Feature(f) => {
            if let Some(geo) = &f.geometry {
                acc.geometry(geo, f.properties.as_ref(), 0, &Place::default())
                    .map_err(whole)?;
            }
        }
        GeoJson::Geometry(geo) => acc
            .geometry(geo, None, 0, &Place::default())
            .map_err(whole)?,
    }
    if frame.is_none() {
        degrees_without_origin(&acc).map_err(|m| whole(m).with_hint(InputHint::Origin))?;
    }
    match (acc.polys.is_empty(), acc.points.is_empty()) {
        (false, true) => Ok(Area::Polygons(acc.polys)),
        (true, false) => Ok(Area::Points(acc.points)),
        (true, true) => Err(whole(
            "no Polygon, MultiPolygon, Point or MultiPoint geometry in the GeoJSON".into(),
        )),
        (false, false) => Err(whole(
            "the GeoJSON mixes polygons (an area) and points (sensors); give one kind".into(),
        )),
    }
}

/// Reads an area file (see [`parse_area`]).
pub fn read_area(path: &Path, frame: Option<&LocalFrame>) -> Result<Area, PlanError> {
    let text = crate::read_text(path).map_err(|e| PlanError::located(&e))?;
    parse_area(&text, path, frame)
}

/// A CSV of sensor positions, read by the table rules
/// ([`crate::truth::parse_positions`]: quoted ids, comments, every bad row named): `x`,
/// `y` (or `lat`, `lon` with a frame) and an optional `id` (else S1, S2, ...); the plan's
/// own CSV reads back, its ids as they were.
pub fn parse_points_csv(
    text: &str,
    path: &Path,
    frame: Option<&LocalFrame>,
) -> Result<Vec<(String, [f64; 2])>, PlanError> {
    let rows =
        crate::truth::parse_positions(text, path, frame).map_err(|e| PlanError::located(&e))?;
    if let Some(r) = rows.get(MAX_AREA_SENSORS) {
        return Err(PlanError::new(
            Some(path),
            Some(r.line),
            format!("over {MAX_AREA_SENSORS} sensors"),
        ));
    }
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        if frame.is_some() {
            near_origin([r.x, r.y]).map_err(|m| {
                PlanError::new(Some(path), Some(r.line), format!("sensor '{}' {m}", r.id))
            })?;
        }
        out.push((r.id, [r.x, r.y]));
    }
    Ok(out)
}

/// Where in a GeoJSON the walk is, for messages: "feature 3" (from 0, as the features
/// array counts), "geometry 1" inside a GeometryCollection, "polygon 2" of a MultiPolygon.
#[derive(Debug, Clone, Default)]
struct Place(String);

impl Place {
    fn of(what: &str, i: usize) -> Place {
        Place::default().then(what, i)
    }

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

/// What the walk has found so far.
#[derive(Default)]
struct Collected<'f> {
    frame: Option<&'f LocalFrame>,
    polys: Vec<Vec<Vec<[f64; 2]>>>,
    points: Vec<(String, [f64; 2])>,
    vertices: usize,
}

/// The deepest GeometryCollection nesting read: real files have none.
const MAX_NESTING: usize = 8;

impl Collected<'_> {
    fn geometry(
        &mut self,
        g: &Geometry,
        props: Option<&JsonObject>,
        depth: usize,
        at: &Place,
    ) -> Result<(), String> {
        if depth > MAX_NESTING {
            return Err("GeoJSON nested too deeply".into());
        }
        let p = at.prefix();
        let name = |n: usize| {
            props
                .and_then(|p| p.get("id").or_else(|| p.get("name")))
                .map(|x| match x {
                    JsonValue::String(s) => s.clone(),
                    other => other.to_string(),
                })
                .unwrap_or_else(|| format!("P{n}"))
        };
        match &g.value {
            GeometryValue::GeometryCollection { geometries } => {
                for (i, q) in geometries.iter().enumerate() {
                    self.geometry(q, props, depth + 1, &at.then("geometry", i))?;
                }
            }
            GeometryValue::Polygon { coordinates } => self.polygon(coordinates, at)?,
            GeometryValue::MultiPolygon { coordinates } => {
                for (i, q) in coordinates.iter().enumerate() {
                    self.polygon(q, &at.then("polygon", i))?;
                }
            }
            GeometryValue::Point { coordinates } => {
                let id = name(self.points.len() + 1);
                let q = coord(coordinates, self.frame).map_err(|m| format!("{p}{m}"))?;
                self.points.push((id, q));
            }
            GeometryValue::MultiPoint { coordinates } => {
                for q in coordinates {
                    let n = self.points.len() + 1;
                    let id = format!("{}.{n}", name(n));
                    let q = coord(q, self.frame).map_err(|m| format!("{p}{m}"))?;
                    self.points.push((id, q));
                    if self.points.len() > MAX_AREA_SENSORS {
                        break;
                    }
                }
            }
            // Lines are neither an area nor sensors.
            GeometryValue::LineString { .. } | GeometryValue::MultiLineString { .. } => {}
        }
        if self.points.len() > MAX_AREA_SENSORS {
            return Err(format!("over {MAX_AREA_SENSORS} sensors"));
        }
        Ok(())
    }

    fn polygon(&mut self, rings: &[Vec<Position>], at: &Place) -> Result<(), String> {
        let p = at.prefix();
        let mut out: Vec<Vec<[f64; 2]>> = Vec::with_capacity(rings.len());
        for (ri, r) in rings.iter().enumerate() {
            let name = ring_name(&p, ri);
            self.vertices += r.len();
            if self.vertices > MAX_POLYGON_VERTICES {
                return Err(format!(
                    "the polygons have over {MAX_POLYGON_VERTICES} vertices"
                ));
            }
            let pts = r
                .iter()
                .map(|q| coord(q, self.frame))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|m| format!("{name}: {m}"))?;
            let (Some(first), Some(last)) = (r.first(), r.last()) else {
                return Err(ring_too_short(&name, 0));
            };
            if pts.len() < 4 {
                return Err(ring_too_short(&name, pts.len()));
            }
            if first != last {
                return Err(format!(
                    "{name} is not closed: its last position {} is not its first {} (RFC 7946 \
                     3.1.6); repeat the first position at the end",
                    shown(last),
                    shown(first)
                ));
            }
            if let Some((a, b)) = self_crossing(&pts) {
                return Err(format!(
                    "{name} crosses itself: its edge from position {a} and its edge from \
                     position {b} (from 0) meet, so the ring has no one inside (a bow-tie); \
                     give each loop as a polygon of its own"
                ));
            }
            out.push(pts);
        }
        let Some(shell) = out.first() else {
            return Err(format!("{p}a Polygon has no ring"));
        };
        holes_inside(&p, shell, &out[1..])?;
        self.polys.push(out);
        Ok(())
    }
}

fn ring_name(p: &str, ri: usize) -> String {
    if ri == 0 {
        format!("{p}ring 0 (the outer ring)")
    } else {
        format!("{p}ring {ri} (a hole)")
    }
}

fn ring_too_short(name: &str, n: usize) -> String {
    format!(
        "{name} has {n} positions; a GeoJSON ring has at least 4, its last the same as its first"
    )
}

/// A position as the file gave it: `[7.68,45.07]`.
fn shown(p: &Position) -> String {
    JsonValue::from(p.as_slice()).to_string()
}

/// A position in the local frame: lon/lat through the frame (checked, and near its origin),
/// else as given.
fn coord(v: &Position, frame: Option<&LocalFrame>) -> Result<[f64; 2], String> {
    let (Some(&x), Some(&y)) = (v.as_slice().first(), v.as_slice().get(1)) else {
        return Err("a position needs two numbers".into());
    };
    if !(x.is_finite() && y.is_finite()) {
        return Err("a position needs two numbers".into());
    }
    match frame {
        Some(f) => {
            check_geodetic(y, x, 0.0).map_err(|e| format!("position {x}, {y}: {e}"))?;
            let q = f.ground_xy(y, x);
            near_origin(q).map_err(|m| format!("position {x}, {y} {m}"))?;
            Ok(q)
        }
        None => Ok([x, y]),
    }
}

/// GeoJSON positions are longitudes and latitudes (RFC 7946): read without the frame's
/// origin they are metres, and an area whose every position would be a longitude and a
/// latitude, within a metre or less, is degrees, never a survey area in metres.
fn degrees_without_origin(acc: &Collected<'_>) -> Result<(), String> {
    let mut all = acc
        .polys
        .iter()
        .flatten()
        .flatten()
        .copied()
        .chain(acc.points.iter().map(|(_, p)| *p));
    if all
        .clone()
        .any(|p| check_geodetic(p[1], p[0], 0.0).is_err())
    {
        return Ok(());
    }
    let Some(b) = bounds_of(&mut all) else {
        return Ok(());
    };
    if b[2] - b[0] <= DEGREE_BOX_MAX_M && b[3] - b[1] <= DEGREE_BOX_MAX_M {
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

/// Every vertex of every hole inside the outer ring (or on it: a hole may touch it), a
/// pass over the outer ring a vertex, bounded by [`MAX_HOLE_TESTS`]. A hole that crosses
/// its outer ring has a vertex outside it.
fn holes_inside(p: &str, shell: &[[f64; 2]], holes: &[Vec<[f64; 2]>]) -> Result<(), String> {
    let hole_vertices: usize = holes.iter().map(Vec::len).sum();
    if (hole_vertices as u64).saturating_mul(shell.len() as u64) > MAX_HOLE_TESTS {
        return Err(format!(
            "{p}holes of {hole_vertices} vertices in all in an outer ring of {} vertices are \
             more than senloc checks ({MAX_HOLE_TESTS} vertex tests); split the polygon",
            shell.len()
        ));
    }
    for (k, hole) in holes.iter().enumerate() {
        let ri = k + 1;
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
    Ok(())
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

/// The sign of the turn a, b, c: positive counter-clockwise, 0 on one line.
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether `q`, on the line of `a`-`b`, lies within the segment's box.
fn within(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> bool {
    q[0] >= a[0].min(b[0])
        && q[0] <= a[0].max(b[0])
        && q[1] >= a[1].min(b[1])
        && q[1] <= a[1].max(b[1])
}

/// Whether `q` lies on the segment `a`-`b`.
fn on_segment(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> bool {
    orient(a, b, q) == 0.0 && within(a, b, q)
}

/// Whether the segments `a`-`b` and `c`-`d` share a point.
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    on_segment(c, d, a) || on_segment(c, d, b) || on_segment(a, b, c) || on_segment(a, b, d)
}

/// An edge of a ring in the sweep: its ends left to right (x, then y), and its place.
#[derive(Debug, Clone, Copy)]
struct Edge {
    l: [f64; 2],
    r: [f64; 2],
    /// The edge's first position in the ring (its position from 0), once repeated
    /// positions are dropped.
    k: usize,
}

impl Edge {
    /// The edge's height at `x`, within its x span (a vertical edge: its lower end).
    fn y_at(&self, x: f64) -> f64 {
        if self.r[0] == self.l[0] {
            self.l[1]
        } else {
            self.l[1] + (x - self.l[0]) * (self.r[1] - self.l[1]) / (self.r[0] - self.l[0])
        }
    }
}

/// Edges ordered bottom to top where both span the sweep's x: of two edges that do not
/// cross, the one below at any x both span is below at every such x, so the order compares
/// them where the later starts, and at a shared point by their slope. The order is fixed
/// while no two edges in the set cross, and the sweep ends at the first crossing it meets,
/// before one could unsettle the set.
impl Ord for Edge {
    fn cmp(&self, o: &Edge) -> std::cmp::Ordering {
        let x = self.l[0].max(o.l[0]);
        by_value(self.y_at(x), o.y_at(x))
            .then_with(|| {
                // Above at the shared point: the one that turns counter-clockwise from it.
                let turn = (self.r[0] - self.l[0]) * (o.r[1] - o.l[1])
                    - (self.r[1] - self.l[1]) * (o.r[0] - o.l[0]);
                by_value(0.0, turn)
            })
            .then(self.k.cmp(&o.k))
    }
}

/// Numbers by value (0 and -0 alike, as the order needs to be the same both ways).
fn by_value(a: f64, b: f64) -> std::cmp::Ordering {
    a.partial_cmp(&b).unwrap_or(std::cmp::Ordering::Equal)
}

impl PartialOrd for Edge {
    fn partial_cmp(&self, o: &Edge) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl PartialEq for Edge {
    fn eq(&self, o: &Edge) -> bool {
        self.cmp(o).is_eq()
    }
}

impl Eq for Edge {}

/// Two edges of a closed ring of `n` edges that meet where a simple ring's edges do not
/// (any two edges but neighbours, which share one end; neighbours that fold back over each
/// other): the first positions of the two, in the ring's order from 0. A sweep from left
/// to right (Shamos and Hoey) keeps the edges that span the sweep's x in height order and
/// tests each edge against its neighbours there as it enters and leaves: n log n, where
/// testing every pair would be quadratic in a ring that may have a million vertices.
fn self_crossing(ring: &[[f64; 2]]) -> Option<(usize, usize)> {
    // Repeated positions (an edge of no length) are no edge; `at` keeps each kept
    // position's place in the ring as given.
    let mut pts: Vec<([f64; 2], usize)> = Vec::with_capacity(ring.len());
    for (i, &p) in ring.iter().enumerate() {
        if pts.last().is_none_or(|q| q.0 != p) {
            pts.push((p, i));
        }
    }
    let n = pts.len().saturating_sub(1);
    if n < 3 {
        return None;
    }
    let edges: Vec<Edge> = (0..n)
        .map(|k| {
            let (a, b) = (pts[k].0, pts[k + 1].0);
            let (l, r) = if (a[0], a[1]) <= (b[0], b[1]) {
                (a, b)
            } else {
                (b, a)
            };
            Edge { l, r, k }
        })
        .collect();
    let place = |k: usize| pts[k].1;
    let neighbours = |i: usize, j: usize| (i + 1) % n == j || (j + 1) % n == i;
    // Neighbours share one end; they meet elsewhere only when they fold back along one
    // line (a spike), where the far end of one lies on the other.
    let meet = |i: usize, j: usize| -> bool {
        let (a, b) = (pts[i].0, pts[i + 1].0);
        let (c, d) = (pts[j].0, pts[j + 1].0);
        if neighbours(i, j) {
            // The end each does not share, on the other edge: the ring folds back.
            let far_i = if a == c || a == d { b } else { a };
            let far_j = if c == a || c == b { d } else { c };
            return on_segment(c, d, far_i) || on_segment(a, b, far_j);
        }
        segments_meet(a, b, c, d)
    };
    let found = |i: usize, j: usize| Some((place(i.min(j)), place(i.max(j))));
    // Events: each edge enters at its left end and leaves at its right; at one x, entries
    // first, so that edges that touch there are both in the order and tested.
    let mut events: Vec<(f64, u8, f64, usize)> = Vec::with_capacity(2 * n);
    for (k, e) in edges.iter().enumerate() {
        events.push((e.l[0], 0, e.l[1], k));
        events.push((e.r[0], 1, e.r[1], k));
    }
    events.sort_unstable_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then(a.1.cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
    });
    let mut order: BTreeSet<Edge> = BTreeSet::new();
    for &(_, leaves, _, k) in &events {
        let e = edges[k];
        let below = order.range(..e).next_back().map(|x| x.k);
        let above = order
            .range((std::ops::Bound::Excluded(e), std::ops::Bound::Unbounded))
            .next()
            .map(|x| x.k);
        if leaves == 0 {
            for o in [below, above].into_iter().flatten() {
                if meet(k, o) {
                    return found(k, o);
                }
            }
            order.insert(e);
        } else {
            order.remove(&e);
            if let (Some(b), Some(a)) = (below, above) {
                if meet(a, b) {
                    return found(a, b);
                }
            }
        }
    }
    None
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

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
    }

    #[test]
    fn a_ring_that_crosses_itself_is_refused_by_its_feature_and_ring() {
        // A bow-tie: the edges from (0,0) to (100,100) and from (100,0) to (0,100) cross at
        // (50,50), so no one side is inside.
        let bow = "[[0,0],[100,100],[100,0],[0,100],[0,0]]";
        let text = format!(
            r#"{{"type":"FeatureCollection","features":[
              {{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{}]}}}},
              {{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{bow}]}}}}]}}"#,
            square(0.0, 0.0, 100.0)
        );
        let e = area_err(&text, None);
        assert!(
            e.starts_with("a.geojson: feature 1: ring 0 (the outer ring) crosses itself"),
            "{e}"
        );
        assert!(e.contains("position 0") && e.contains("position 2"), "{e}");
        // A hole that crosses itself is named as the hole, inside a MultiPolygon's polygon.
        let text = format!(
            r#"{{"type":"MultiPolygon","coordinates":[[{}],[{},[[200,200],[300,300],[300,200],[200,300],[200,200]]]]}}"#,
            square(0.0, 0.0, 100.0),
            square(0.0, 0.0, 1000.0)
        );
        let e = area_err(&text, None);
        assert!(
            e.contains("polygon 1: ring 1 (a hole) crosses itself"),
            "{e}"
        );
        // A ring that folds back on itself (a spike) and one that touches itself at a
        // vertex are no simple rings either; a square with a repeated vertex is one.
        for ring in [
            "[[0,0],[100,0],[100,100],[100,50],[100,150],[0,100],[0,0]]",
            "[[0,0],[100,0],[50,50],[100,100],[0,100],[50,50],[0,0]]",
        ] {
            let text = format!(r#"{{"type":"Polygon","coordinates":[{ring}]}}"#);
            assert!(area_err(&text, None).contains("crosses itself"), "{ring}");
        }
        let text =
            r#"{"type":"Polygon","coordinates":[[[0,0],[100,0],[100,0],[100,100],[0,100],[0,0]]]}"#;
        assert!(parse_area(text, Path::new("a.geojson"), None).is_ok());
    }

    /// An independent check: every pair of edges that are not neighbours, tested directly,
    /// and every two neighbours for a fold back (the far ends on one side of the shared
    /// vertex, on one line).
    pub(super) fn crosses_by_pairs(ring: &[[f64; 2]]) -> bool {
        let n = ring.len() - 1;
        let folds = (0..n).any(|i| {
            let (a, b, c) = (ring[i], ring[i + 1], ring[(i + 2) % n]);
            let dot = (a[0] - b[0]) * (c[0] - b[0]) + (a[1] - b[1]) * (c[1] - b[1]);
            orient(a, b, c) == 0.0 && dot > 0.0
        });
        folds
            || (0..n).any(|i| {
                (i + 2..n).any(|j| {
                    !(i == 0 && j == n - 1)
                        && segments_meet(ring[i], ring[i + 1], ring[j], ring[j + 1])
                })
            })
    }

    #[test]
    fn the_sweep_finds_what_every_pair_finds() {
        // Star polygons {n/k}: simple for k = 1, crossing for k > 1; and random rings on a
        // small integer grid (many touching and collinear cases), by a fixed seed.
        for n in 5..12usize {
            for k in 1..3usize {
                let ring: Vec<[f64; 2]> = (0..=n)
                    .map(|i| {
                        let a = std::f64::consts::TAU * ((i * k) % n) as f64 / n as f64;
                        [(1000.0 * a.cos()).round(), (1000.0 * a.sin()).round()]
                    })
                    .collect();
                if n % k == 0 && k > 1 {
                    continue;
                }
                assert_eq!(self_crossing(&ring).is_some(), k > 1, "{n}/{k}");
            }
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % m) as f64
        };
        let mut simple = 0;
        for _ in 0..3000 {
            let n = 3 + next(5) as usize;
            let mut ring: Vec<[f64; 2]> = (0..n).map(|_| [next(6), next(6)]).collect();
            ring.dedup();
            if ring.len() < 3 || ring.first() == ring.last() {
                continue;
            }
            ring.push(ring[0]);
            let want = crosses_by_pairs(&ring);
            simple += usize::from(!want);
            assert_eq!(self_crossing(&ring).is_some(), want, "{ring:?}");
        }
        assert!(simple > 100, "{simple} simple rings");
    }

    #[test]
    fn a_ring_of_a_million_vertices_is_checked_in_n_log_n() {
        // A comb of 160,000 teeth: a sweep holds many edges at once, pairs would be 10^12.
        let n = 160_000;
        let mut ring = vec![[0.0, 0.0]];
        for j in 0..n {
            let y = 4.0 * j as f64;
            ring.extend([[1.0, y], [1.0, y + 1.0], [3.0, y + 1.0], [3.0, y + 3.0]]);
            ring.extend([[1.0, y + 3.0], [1.0, y + 4.0]]);
        }
        ring.extend([[0.0, 4.0 * n as f64], [0.0, 0.0]]);
        assert!(ring.len() < MAX_POLYGON_VERTICES);
        assert_eq!(self_crossing(&ring), None);
        // One tooth's far corner pulled up across the next tooth: found.
        let j = n / 2;
        ring[6 * j + 4] = [2.0, 4.0 * j as f64 + 6.0];
        assert!(self_crossing(&ring).is_some());
    }

    #[test]
    fn broken_geojson_is_named_by_the_files_line_once() {
        let e = parse_area(
            "\n\n{\"type\": \"Polygon\",\n  \"coordinates\": [[}",
            Path::new("a.geojson"),
            None,
        )
        .unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        assert!(!e.message.contains("at line"), "the place said once: {e}");
        assert!(e.message.starts_with("not GeoJSON (column"), "{e}");
    }

    #[test]
    fn a_degree_box_without_the_origin_is_refused() {
        let e = parse_box("7.68,45.07,7.72,45.09", None).unwrap_err();
        assert_eq!(e.hint, Some(InputHint::Origin), "the origin fixes it");
        let e = e.message;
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
        assert_eq!(e.hint, None, "no origin fixes a count");
        let e = e.message;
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
        let e = parse_box("-200,45,-199,46", Some(&f)).unwrap_err().message;
        assert!(e.contains("longitude"), "{e}");
        // Thousands of km wide: past locate's limit, whose number is senloc-io's.
        let e = parse_box("0,40,20,50", Some(&f)).unwrap_err().message;
        let km = format!("{:.0} km one field", IMPLAUSIBLE_M / 1000.0);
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
    fn every_bad_row_of_a_sensor_list_is_named() {
        let e = parse_points_csv("id,x,y\nA,1,2\nB,abc,3\nC,4,\n", Path::new("s.csv"), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.csv:3: field 'x'") && e.contains("s.csv:4: field 'y'"),
            "{e}"
        );
    }
}

/// The area readers on arbitrary and broken input (proptest, a fixed seed): an error or a
/// value, never a panic, and a broken row or ring named by its line, field or ring.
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
        fn the_sweep_agrees_with_every_pair(
            pts in proptest::collection::vec((0u8..40, 0u8..40), 3..14),
            scale in 0.5f64..300.0,
        ) {
            // Rings on a grid of 40 (touching and collinear edges are common) scaled by a
            // factor that is no power of two (the arithmetic rounds).
            let mut ring: Vec<[f64; 2]> = pts
                .iter()
                .map(|&(x, y)| [f64::from(x) * scale, f64::from(y) * scale])
                .collect();
            ring.dedup();
            prop_assume!(ring.len() >= 3 && ring.first() != ring.last());
            ring.push(ring[0]);
            prop_assert_eq!(self_crossing(&ring).is_some(), tests::crosses_by_pairs(&ring));
        }

        #[test]
        fn the_area_readers_never_panic(text in ".{0,400}", geo in any::<bool>()) {
            let f = frame();
            let fr = geo.then_some(&f);
            for name in ["a.geojson", "a.csv"] {
                let _ = parse_area(&text, Path::new(name), fr);
            }
            let json = format!("{{\"type\":\"Polygon\",\"coordinates\":[{text}]}}");
            let _ = parse_area(&json, Path::new("a.geojson"), fr);
            let _ = parse_box(&text, fr);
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
