//! The answer on the earth, for GIS tools: each located sensor (or emitter fix) as a point
//! with its estimate and uncertainty, its 95% ellipse as a polygon, optionally the bearing
//! rays, and the tracks, written as GeoJSON (RFC 7946) or KML (Google Earth).
//!
//! Everything is computed in the local ground frame and mapped to WGS84 point by point
//! ([`LocalFrame::ground_to_geodetic`]), so the ellipse is the one the covariance gives in
//! metres. RFC 7946 rules kept: longitude before latitude, exterior rings counter-clockwise
//! (the ellipse is traced counter-clockwise in x east, y north, and the map to longitude,
//! latitude keeps the sense), first position = last, and a ring or line that crosses the
//! antimeridian is cut there (section 3.1.9) into a MultiPolygon or MultiLineString whose
//! parts meet at longitude 180 and -180, so that GIS tools do not draw it around the globe.
//! The cut interpolates linearly in longitude and latitude, which over the few kilometres
//! of a ring's edge is the geodesic to well under a millimetre; a ring around a pole is
//! left whole.

use std::collections::HashMap;
use std::io::{self, Write};

use geojson::{Feature, Geometry, JsonObject, JsonValue};

use crate::geo::LocalFrame;
use crate::write::{Ellipse95, ResultsMeta, SensorFailure, SensorResult};

pub use geojson::JsonObject as Properties;

/// Vertices of an ellipse polygon (the ring has one more, the first repeated).
pub const ELLIPSE_VERTICES: usize = 72;

/// A bearing ray in the local frame: from the estimated sensor along the reported bearing
/// less the estimated bias, to about the target's range.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalRay {
    pub sensor: String,
    pub target: String,
    /// Reception time (s after the epoch).
    pub time: f64,
    /// The bearing as reported (degrees).
    pub bearing_deg: f64,
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// Everything a GIS file shows.
#[derive(Debug, Clone, Copy)]
pub struct GisInput<'a> {
    pub frame: &'a LocalFrame,
    pub sensors: &'a [SensorResult],
    pub failed: &'a [SensorFailure],
    pub rays: &'a [LocalRay],
    /// Each target's track in the local frame (x, y).
    pub tracks: &'a [(String, Vec<[f64; 2]>)],
    pub meta: &'a ResultsMeta,
    /// Features made before for some of `sensors` ([`MadeFeatures`], by sensor index):
    /// written as they are where made in this frame, made now for the others. Empty: all
    /// made now.
    pub made: &'a [Option<&'a MadeFeatures>],
    /// Features made before for some of `tracks` ([`MadeFeatures::track`], by track
    /// index): written where made in this frame of as many points, made now for the
    /// others. Empty: all made now.
    pub made_tracks: &'a [Option<&'a MadeFeatures>],
}

/// One located sensor's features (its point, then its 95% ellipse) as the GIS writers
/// write them, made once and written into many documents: a front end that keeps its
/// sensors' answers (the station) makes a sensor's features when it solves it, so that a
/// document of a thousand sensors is a copy of their bytes, not a thousand ellipses taken
/// onto the earth (72 points each, a Newton inverse of the ground frame per point) at
/// every request. The bytes are those [`GisWriter::write`] writes for the sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct MadeFeatures {
    frame: LocalFrame,
    /// The points of the line they were made of (a track's; 0 for a sensor's).
    line_points: usize,
    /// Each feature's pretty-printed GeoJSON, nested as in a document.
    geojson: Vec<Vec<u8>>,
    /// The placemarks' KML.
    kml: Vec<u8>,
}

impl MadeFeatures {
    /// The features of located sensor `r` in `frame` (`r` as the document shows it: its
    /// notes rendered).
    pub fn of(frame: &LocalFrame, r: &SensorResult) -> io::Result<MadeFeatures> {
        Self::with_properties(frame, r, &Properties::new())
    }

    /// [`MadeFeatures::of`] with `extra` among the point's properties, after the record's
    /// (a front end's own facts about the estimate: the station's settings version).
    pub fn with_properties(
        frame: &LocalFrame,
        r: &SensorResult,
        extra: &Properties,
    ) -> io::Result<MadeFeatures> {
        let mut point = sensor_point(r);
        point
            .properties
            .extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        let mut geojson = Vec::new();
        let mut kml = Vec::new();
        for n in layer_features(frame, &[point], &[]) {
            geojson.push(nested_json(&n.feature, b"    ")?);
            write_placemark(&mut kml, n)?;
        }
        Ok(MadeFeatures {
            frame: *frame,
            line_points: 0,
            geojson,
            kml,
        })
    }

    /// The feature of target `name`'s track through `points` (local x, y) in `frame`, as
    /// the GIS writers write it: a track of thousands of fixes is as many points taken
    /// onto the earth, made once while it stands rather than at every document.
    pub fn track(frame: &LocalFrame, name: &str, points: &[[f64; 2]]) -> io::Result<MadeFeatures> {
        let mut geojson = Vec::new();
        let mut kml = Vec::new();
        for n in layer_features(frame, &[], &[track_line(name, points)]) {
            geojson.push(nested_json(&n.feature, b"    ")?);
            write_placemark(&mut kml, n)?;
        }
        Ok(MadeFeatures {
            frame: *frame,
            line_points: points.len(),
            geojson,
            kml,
        })
    }

    /// The points of the track they were made of (0 for a sensor's features).
    pub fn line_points(&self) -> usize {
        self.line_points
    }

    /// The frame they were made in.
    pub fn frame(&self) -> &LocalFrame {
        &self.frame
    }
}

/// The ellipse as a closed ring of [lon, lat], counter-clockwise.
pub fn ellipse_ring(frame: &LocalFrame, x: f64, y: f64, e: &Ellipse95) -> Vec<[f64; 2]> {
    let (so, co) = e.orientation_deg.to_radians().sin_cos();
    // u along the major axis (compass orientation), v a quarter turn counter-clockwise
    // from it, so that u x v = +1 and the ring runs counter-clockwise.
    let u = [so, co];
    let v = [-co, so];
    let mut ring: Vec<[f64; 2]> = (0..ELLIPSE_VERTICES)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / ELLIPSE_VERTICES as f64;
            let (s, c) = t.sin_cos();
            let px = x + e.semi_major_m * c * u[0] + e.semi_minor_m * s * v[0];
            let py = y + e.semi_major_m * c * u[1] + e.semi_minor_m * s * v[1];
            lon_lat(frame, px, py)
        })
        .collect();
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    ring
}

fn lon_lat(frame: &LocalFrame, x: f64, y: f64) -> [f64; 2] {
    let (lat, lon) = frame.ground_to_geodetic(x, y);
    [lon, lat]
}

/// A point a GIS file shows: a located sensor or an emitter fix, with its 95% ellipse.
#[derive(Debug, Clone, PartialEq)]
pub struct GisPoint {
    pub id: String,
    /// The point's `kind` property ("sensor", "fix").
    pub kind: &'static str,
    /// Local frame (m).
    pub x: f64,
    pub y: f64,
    pub ellipse95: Option<Ellipse95>,
    /// The properties of the point (its result record); `kind` is added.
    pub properties: Properties,
    /// The KML placemark's description.
    pub description: Option<String>,
}

/// A line a GIS file shows: a bearing ray or a track, in the local frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GisLine {
    /// The line's `kind` property ("ray", "track").
    pub kind: &'static str,
    /// The KML placemark's name.
    pub name: String,
    pub points: Vec<[f64; 2]>,
    /// The properties of the line; `kind` is added.
    pub properties: Properties,
}

/// Everything a GIS file shows, in any application's terms.
#[derive(Debug, Clone, Copy)]
pub struct GisLayers<'a> {
    pub frame: &'a LocalFrame,
    pub points: &'a [GisPoint],
    pub lines: &'a [GisLine],
    /// Members of the GeoJSON FeatureCollection beside its features (failed items, the
    /// time base, the origin).
    pub foreign: &'a Properties,
    /// Items with no place on the map (name, description), as KML placemarks without
    /// geometry.
    pub unplaced: &'a [(String, String)],
    /// The KML document's description.
    pub description: Option<&'a str>,
}

/// Unwraps longitudes so that consecutive ones never differ by more than 180 degrees.
fn unwrap_lon(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    for &[lon, lat] in points {
        let next = match out.last() {
            Some(&[prev, _]) => {
                let d = (lon - prev).rem_euclid(360.0);
                prev + if d > 180.0 { d - 360.0 } else { d }
            }
            None => lon,
        };
        out.push([next, lat]);
    }
    out
}

/// Which 360-degree band an unwrapped longitude lies in (band 0 is [-180, 180)).
fn band(lon: f64) -> i64 {
    ((lon + 180.0) / 360.0).floor() as i64
}

fn push_distinct(v: &mut Vec<[f64; 2]>, p: [f64; 2]) {
    if v.last() != Some(&p) {
        v.push(p);
    }
}

/// A line of [lon, lat] cut where it crosses the antimeridian: one part when it does not,
/// else parts that end and start at longitude 180 and -180 (RFC 7946 section 3.1.9).
pub fn split_line(points: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let u = unwrap_lon(points);
    let mut parts: Vec<Vec<[f64; 2]>> = Vec::new();
    let Some(&first) = u.first() else {
        return parts;
    };
    let shift = |p: [f64; 2], m: i64| [p[0] - 360.0 * m as f64, p[1]];
    let mut m = band(first[0]);
    let mut cur = vec![shift(first, m)];
    for w in u.windows(2) {
        let (a, b) = (w[0], w[1]);
        let mb = band(b[0]);
        while mb != m {
            // The boundary between band m and the next one toward b.
            let east = mb > m;
            let edge = if east { 180.0 } else { -180.0 } + 360.0 * m as f64;
            let t = if b[0] == a[0] {
                0.0
            } else {
                ((edge - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0)
            };
            let lat = a[1] + t * (b[1] - a[1]);
            push_distinct(&mut cur, [if east { 180.0 } else { -180.0 }, lat]);
            if cur.len() >= 2 {
                parts.push(std::mem::take(&mut cur));
            } else {
                cur.clear();
            }
            m += if east { 1 } else { -1 };
            cur.push([if east { -180.0 } else { 180.0 }, lat]);
        }
        push_distinct(&mut cur, shift(b, m));
    }
    if cur.len() >= 2 {
        parts.push(cur);
    }
    parts
}

/// The part of a polygon (open ring, no closing vertex) with `sign * (lon - edge) >= 0`
/// (Sutherland-Hodgman against one vertical line); the ring's orientation is kept.
fn clip(ring: &[[f64; 2]], edge: f64, sign: f64) -> Vec<[f64; 2]> {
    let inside = |p: [f64; 2]| sign * (p[0] - edge) >= 0.0;
    let cross = |a: [f64; 2], b: [f64; 2]| {
        let t = (edge - a[0]) / (b[0] - a[0]);
        [edge, a[1] + t * (b[1] - a[1])]
    };
    let mut out = Vec::new();
    for k in 0..ring.len() {
        let a = ring[k];
        let b = ring[(k + 1) % ring.len()];
        match (inside(a), inside(b)) {
            (true, true) => push_distinct(&mut out, b),
            (true, false) => push_distinct(&mut out, cross(a, b)),
            (false, true) => {
                push_distinct(&mut out, cross(a, b));
                push_distinct(&mut out, b);
            }
            (false, false) => {}
        }
    }
    out
}

/// A closed ring of [lon, lat] cut where it crosses the antimeridian: the ring itself when
/// it does not (or when it winds around a pole), else one closed ring per side, each
/// along the meridian at 180 or -180 (RFC 7946 section 3.1.9); orientation is kept.
pub fn split_ring(ring: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let u = unwrap_lon(ring);
    let (Some(first), Some(last)) = (u.first(), u.last()) else {
        return Vec::new();
    };
    if (last[0] - first[0]).abs() > 180.0 {
        // Around a pole: no cut makes two rings of it.
        return vec![ring.to_vec()];
    }
    let closed = ring.len() > 1 && ring.first() == ring.last();
    let open: &[[f64; 2]] = if closed { &u[..u.len() - 1] } else { &u };
    let lo = open.iter().map(|p| band(p[0])).min().unwrap_or(0);
    let hi = open.iter().map(|p| band(p[0])).max().unwrap_or(0);
    if lo == hi {
        return vec![ring.to_vec()];
    }
    let mut parts = Vec::new();
    for m in lo..=hi {
        let west = -180.0 + 360.0 * m as f64;
        let mut piece = clip(&clip(open, west, 1.0), west + 360.0, -1.0);
        if piece.len() < 3 {
            continue;
        }
        for p in &mut piece {
            p[0] -= 360.0 * m as f64;
        }
        let start = piece[0];
        piece.push(start);
        parts.push(piece);
    }
    parts
}

fn line_geometry(points: &[[f64; 2]]) -> Geometry {
    let mut parts = split_line(points);
    if parts.len() == 1 {
        Geometry::new_line_string(parts.remove(0))
    } else {
        Geometry::new_multi_line_string(parts)
    }
}

fn ring_geometry(ring: &[[f64; 2]]) -> Geometry {
    let mut parts = split_ring(ring);
    if parts.len() == 1 {
        Geometry::new_polygon([parts.remove(0)])
    } else {
        Geometry::new_multi_polygon(parts.into_iter().map(|r| [r]))
    }
}

fn props(pairs: impl IntoIterator<Item = (&'static str, JsonValue)>) -> JsonObject {
    pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

fn feature(geometry: Geometry, properties: JsonObject) -> Feature {
    Feature {
        geometry: Some(geometry),
        properties: Some(properties),
        ..Feature::default()
    }
}

/// A feature with its KML placemark's name and description.
struct Named {
    feature: Feature,
    name: String,
    description: Option<String>,
}

/// The features, in order: per point its point then its ellipse; then the lines.
fn layer_features(frame: &LocalFrame, points: &[GisPoint], lines: &[GisLine]) -> Vec<Named> {
    let mut out = Vec::new();
    for pt in points {
        let [lon, lat] = lon_lat(frame, pt.x, pt.y);
        let mut p = pt.properties.clone();
        p.insert("kind".into(), pt.kind.into());
        out.push(Named {
            feature: feature(Geometry::new_point([lon, lat]), p),
            name: pt.id.clone(),
            description: pt.description.clone(),
        });
        if let Some(e) = &pt.ellipse95 {
            out.push(Named {
                feature: feature(
                    ring_geometry(&ellipse_ring(frame, pt.x, pt.y, e)),
                    props([
                        ("kind", "ellipse95".into()),
                        ("id", pt.id.clone().into()),
                        ("semi_major_m", e.semi_major_m.into()),
                        ("semi_minor_m", e.semi_minor_m.into()),
                        ("orientation_deg", e.orientation_deg.into()),
                    ]),
                ),
                name: format!("{} 95% ellipse", pt.id),
                description: None,
            });
        }
    }
    for l in lines {
        let mut p = l.properties.clone();
        p.insert("kind".into(), l.kind.into());
        let pts: Vec<[f64; 2]> = l
            .points
            .iter()
            .map(|q| lon_lat(frame, q[0], q[1]))
            .collect();
        out.push(Named {
            feature: feature(line_geometry(&pts), p),
            name: l.name.clone(),
            description: None,
        });
    }
    out
}

/// The GeoJSON features of `points` (each point, then its 95% ellipse) and `lines`, in the
/// order the writers put them.
pub fn geojson_features(
    frame: &LocalFrame,
    points: &[GisPoint],
    lines: &[GisLine],
) -> Vec<Feature> {
    layer_features(frame, points, lines)
        .into_iter()
        .map(|n| n.feature)
        .collect()
}

/// The two GIS formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GisFormat {
    /// A GeoJSON FeatureCollection (RFC 7946), pretty-printed.
    GeoJson,
    /// A KML 2.2 document.
    Kml,
}

/// The KML namespace of the document element.
const KML_NS: &str = "http://www.opengis.net/kml/2.2";

/// A GIS document written a few layers at a time, so that a run of any size holds one
/// chunk of its features, not the whole collection: [`GisWriter::begin`], any number of
/// [`GisWriter::write`], then [`GisWriter::finish`] with what has no place (GeoJSON's
/// foreign members, KML's unplaced placemarks). The bytes are those of the whole document
/// made at once (`serde_json`'s pretty printing of the `geojson` crate's FeatureCollection,
/// the `kml` crate's writer of a KmlDocument), which the tests check; [`write_layers_geojson`]
/// and [`write_layers_kml`] are this writer with one chunk.
pub struct GisWriter<'a, W: Write> {
    w: W,
    format: GisFormat,
    frame: &'a LocalFrame,
    any_feature: bool,
}

/// `value` pretty-printed, its lines after the first indented by `indent`, as it would be
/// nested in a pretty-printed document: a JSON text breaks lines only between tokens.
fn nested_json<T: serde::Serialize>(value: &T, indent: &[u8]) -> io::Result<Vec<u8>> {
    let text = serde_json::to_vec_pretty(value)?;
    let mut out = Vec::with_capacity(text.len() + text.len() / 8);
    for &b in &text {
        out.push(b);
        if b == b'\n' {
            out.extend_from_slice(indent);
        }
    }
    Ok(out)
}

impl<'a, W: Write> GisWriter<'a, W> {
    /// Writes the document's opening; `description` is the KML document's.
    pub fn begin(
        mut w: W,
        format: GisFormat,
        frame: &'a LocalFrame,
        description: Option<&str>,
    ) -> io::Result<Self> {
        match format {
            GisFormat::GeoJson => {
                w.write_all(b"{\n  \"type\": \"FeatureCollection\",\n  \"features\": [")?
            }
            GisFormat::Kml => {
                writeln!(w, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>")?;
                write!(w, "<kml xmlns=\"{KML_NS}\"><Document>")?;
                let mut kw = kml::KmlWriter::<_, f64>::from_writer(&mut w);
                kw.write(&kml::Kml::Element(text_element("name", "senloc".into())))
                    .map_err(io::Error::other)?;
                if let Some(d) = description {
                    kw.write(&kml::Kml::Element(text_element("description", d.into())))
                        .map_err(io::Error::other)?;
                }
            }
        }
        Ok(GisWriter {
            w,
            format,
            frame,
            any_feature: false,
        })
    }

    /// Writes the features of `points` (each point, then its ellipse) and then `lines`.
    pub fn write(&mut self, points: &[GisPoint], lines: &[GisLine]) -> io::Result<()> {
        for n in layer_features(self.frame, points, lines) {
            match self.format {
                GisFormat::GeoJson => {
                    self.w.write_all(if self.any_feature {
                        b",\n    "
                    } else {
                        b"\n    "
                    })?;
                    self.w.write_all(&nested_json(&n.feature, b"    ")?)?;
                    self.any_feature = true;
                }
                GisFormat::Kml => write_placemark(&mut self.w, n)?,
            }
        }
        Ok(())
    }

    /// Writes features made before ([`MadeFeatures::of`]) as [`GisWriter::write`] would
    /// write them; features made in another frame are refused.
    pub fn write_made(&mut self, m: &MadeFeatures) -> io::Result<()> {
        if m.frame != *self.frame {
            return Err(io::Error::other("features made in another frame"));
        }
        match self.format {
            GisFormat::GeoJson => {
                for f in &m.geojson {
                    self.w.write_all(if self.any_feature {
                        b",\n    "
                    } else {
                        b"\n    "
                    })?;
                    self.w.write_all(f)?;
                    self.any_feature = true;
                }
            }
            GisFormat::Kml => self.w.write_all(&m.kml)?,
        }
        Ok(())
    }

    /// Writes the members beside the features (GeoJSON) or the placemarks without a place
    /// (KML), and the document's end, and hands the writer back.
    pub fn finish(mut self, foreign: &Properties, unplaced: &[(String, String)]) -> io::Result<W> {
        match self.format {
            GisFormat::GeoJson => {
                self.w
                    .write_all(if self.any_feature { b"\n  ]" } else { b"]" })?;
                for (k, v) in foreign {
                    self.w.write_all(b",\n  ")?;
                    serde_json::to_writer(&mut self.w, k)?;
                    self.w.write_all(b": ")?;
                    self.w.write_all(&nested_json(v, b"  ")?)?;
                }
                self.w.write_all(b"\n}\n")?;
            }
            GisFormat::Kml => {
                let mut kw = kml::KmlWriter::<_, f64>::from_writer(&mut self.w);
                for (name, description) in unplaced {
                    kw.write(&kml::Kml::Placemark(kml::types::Placemark {
                        name: Some(xml_text(name.clone())),
                        description: Some(xml_text(description.clone())),
                        ..Default::default()
                    }))
                    .map_err(io::Error::other)?;
                }
                self.w.write_all(b"</Document></kml>\n")?;
            }
        }
        self.w.flush()?;
        Ok(self.w)
    }
}

/// A feature as a KML placemark (none for a feature without a geometry KML has).
fn write_placemark<W: Write>(w: W, n: Named) -> io::Result<()> {
    let (Some(geom), Some(p)) = (&n.feature.geometry, &n.feature.properties) else {
        return Ok(());
    };
    let Some(geometry) = kml_geometry(&geom.value) else {
        return Ok(());
    };
    kml::KmlWriter::<_, f64>::from_writer(w)
        .write(&placemark(n.name, n.description, p, geometry))
        .map_err(io::Error::other)
}

/// Writes a GeoJSON FeatureCollection (RFC 7946), pretty-printed, with the foreign
/// members.
pub fn write_layers_geojson<W: Write>(w: W, g: &GisLayers<'_>) -> io::Result<()> {
    let mut out = GisWriter::begin(w, GisFormat::GeoJson, g.frame, g.description)?;
    out.write(g.points, g.lines)?;
    out.finish(g.foreign, g.unplaced).map(drop)
}

fn describe(r: &SensorResult) -> String {
    let mut d = format!(
        "x {:.2} m, y {:.2} m, bias {:.4} deg ({}, {} reports)",
        r.x, r.y, r.bias_deg, r.method, r.n_reports
    );
    if let Some(e) = &r.ellipse95 {
        d.push_str(&format!(
            "; 95% ellipse {:.2} x {:.2} m at {:.1} deg",
            e.semi_major_m, e.semi_minor_m, e.orientation_deg
        ));
    }
    d
}

/// A located sensor as a GIS point.
fn sensor_point(r: &SensorResult) -> GisPoint {
    GisPoint {
        id: r.id.clone(),
        kind: "sensor",
        x: r.x,
        y: r.y,
        ellipse95: r.ellipse95,
        properties: match serde_json::to_value(r) {
            Ok(JsonValue::Object(o)) => o,
            _ => JsonObject::new(),
        },
        description: Some(describe(r)),
    }
}

/// Writes the sensors' points (made before where [`GisInput::made`] has them in this
/// frame), then the rays, then the tracks (made before where [`GisInput::made_tracks`] has
/// them in this frame, of as many points).
fn write_sensor_layers<W: Write>(out: &mut GisWriter<'_, W>, g: &GisInput<'_>) -> io::Result<()> {
    for (i, r) in g.sensors.iter().enumerate() {
        match g.made.get(i).copied().flatten() {
            Some(m) if m.frame == *g.frame => out.write_made(m)?,
            _ => out.write(&[sensor_point(r)], &[])?,
        }
    }
    out.write(&[], &ray_lines(g))?;
    for (i, (name, pts)) in g.tracks.iter().enumerate() {
        match g.made_tracks.get(i).copied().flatten() {
            Some(m) if m.frame == *g.frame && m.line_points == pts.len() => out.write_made(m)?,
            _ => out.write(&[], &[track_line(name, pts)])?,
        }
    }
    Ok(())
}

/// The rays beside the located sensors.
fn ray_lines(g: &GisInput<'_>) -> Vec<GisLine> {
    g.rays
        .iter()
        .map(|ray| GisLine {
            kind: "ray",
            name: format!("{} ray", ray.sensor),
            points: vec![ray.from, ray.to],
            properties: props([
                ("id", ray.sensor.clone().into()),
                ("target", ray.target.clone().into()),
                ("time", ray.time.into()),
                ("bearing_deg", ray.bearing_deg.into()),
            ]),
        })
        .collect()
}

/// Target `name`'s track as a GIS line.
fn track_line(name: &str, pts: &[[f64; 2]]) -> GisLine {
    GisLine {
        kind: "track",
        name: format!("track {name}"),
        points: pts.to_vec(),
        properties: props([("target", name.to_string().into())]),
    }
}

/// Writes a GeoJSON FeatureCollection (RFC 7946), pretty-printed, with the failed sensors
/// and the time base, origin and input warnings as foreign members.
pub fn write_geojson<W: Write>(w: W, g: &GisInput<'_>) -> io::Result<()> {
    let mut foreign = JsonObject::new();
    foreign.insert("failed".into(), serde_json::to_value(g.failed)?);
    if let Ok(JsonValue::Object(m)) = serde_json::to_value(g.meta) {
        foreign.extend(m);
    }
    let mut out = GisWriter::begin(w, GisFormat::GeoJson, g.frame, None)?;
    write_sensor_layers(&mut out, g)?;
    out.finish(&foreign, &[]).map(drop)
}

fn text_element(name: &str, content: String) -> kml::types::Element {
    kml::types::Element {
        name: name.into(),
        content: Some(xml_text(content)),
        ..Default::default()
    }
}

/// Text as a KML document can carry it: XML 1.0 has no place for most control characters,
/// not even as character references, so each is written as its visible escape (`\u{1b}`,
/// [`crate::error::visible`]); the kml crate escapes `&`, `<` and `>`.
fn xml_text(s: String) -> String {
    match crate::error::visible(&s) {
        std::borrow::Cow::Borrowed(_) => s,
        std::borrow::Cow::Owned(v) => v,
    }
}

/// `<ExtendedData>` with one `<Data name=..><value>..</value></Data>` per property.
fn extended_data(p: &JsonObject) -> kml::types::Element {
    let data = p
        .iter()
        .filter(|(_, v)| !v.is_null())
        .map(|(k, v)| kml::types::Element {
            name: "Data".into(),
            attrs: HashMap::from([("name".to_string(), xml_text(k.clone()))]),
            children: vec![text_element(
                "value",
                match v {
                    JsonValue::String(s) => s.clone(),
                    other => other.to_string(),
                },
            )],
            ..Default::default()
        })
        .collect();
    kml::types::Element {
        name: "ExtendedData".into(),
        children: data,
        ..Default::default()
    }
}

fn coords(points: impl IntoIterator<Item = [f64; 2]>) -> Vec<kml::types::Coord> {
    points
        .into_iter()
        .map(|[x, y]| kml::types::Coord { x, y, z: None })
        .collect()
}

fn placemark(
    name: String,
    description: Option<String>,
    p: &JsonObject,
    geometry: kml::types::Geometry,
) -> kml::Kml {
    kml::Kml::Placemark(kml::types::Placemark {
        name: Some(xml_text(name)),
        description: description.map(xml_text),
        geometry: Some(geometry),
        children: vec![extended_data(p)],
        ..Default::default()
    })
}

/// A KML geometry of a GeoJSON one (lines and polygons cut at the antimeridian become a
/// MultiGeometry of their parts).
fn kml_geometry(v: &geojson::GeometryValue) -> Option<kml::types::Geometry> {
    use kml::types::{Geometry as G, LineString, LinearRing, MultiGeometry, Point, Polygon};
    let polygon = |rings: &Vec<Vec<geojson::Position>>| {
        let outer = rings
            .first()
            .map(|r| coords(r.iter().map(|p| [p[0], p[1]])))
            .unwrap_or_default();
        G::Polygon(Polygon {
            outer: LinearRing {
                coords: outer,
                ..Default::default()
            },
            tessellate: true,
            ..Default::default()
        })
    };
    let line = |pts: &Vec<geojson::Position>| {
        G::LineString(LineString {
            coords: coords(pts.iter().map(|p| [p[0], p[1]])),
            tessellate: true,
            ..Default::default()
        })
    };
    Some(match v {
        geojson::GeometryValue::Point { coordinates } => G::Point(Point {
            coord: kml::types::Coord {
                x: coordinates[0],
                y: coordinates[1],
                z: None,
            },
            ..Default::default()
        }),
        geojson::GeometryValue::Polygon { coordinates } => polygon(coordinates),
        geojson::GeometryValue::MultiPolygon { coordinates } => G::MultiGeometry(
            MultiGeometry::new(coordinates.iter().map(polygon).collect()),
        ),
        geojson::GeometryValue::LineString { coordinates } => line(coordinates),
        geojson::GeometryValue::MultiLineString { coordinates } => {
            G::MultiGeometry(MultiGeometry::new(coordinates.iter().map(line).collect()))
        }
        _ => return None,
    })
}

/// Writes a KML 2.2 document: the same features as the GeoJSON, as placemarks with their
/// properties in `ExtendedData`, then the unplaced items as placemarks without geometry.
pub fn write_layers_kml<W: Write>(w: W, g: &GisLayers<'_>) -> io::Result<()> {
    let mut out = GisWriter::begin(w, GisFormat::Kml, g.frame, g.description)?;
    out.write(g.points, g.lines)?;
    out.finish(g.foreign, g.unplaced).map(drop)
}

/// Writes a KML 2.2 document: the same features as the GeoJSON, as placemarks with their
/// properties in `ExtendedData`.
pub fn write_kml<W: Write>(w: W, g: &GisInput<'_>) -> io::Result<()> {
    let description = g
        .meta
        .time_epoch
        .as_ref()
        .map(|t| format!("times are seconds after {t}"));
    let mut out = GisWriter::begin(w, GisFormat::Kml, g.frame, description.as_deref())?;
    write_sensor_layers(&mut out, g)?;
    out.finish(&JsonObject::new(), &[]).map(drop)
}
