//! The answer on the earth, for GIS tools: each located sensor as a point with its estimate
//! and uncertainty, its 95% ellipse as a polygon, optionally the bearing rays, and the
//! tracks, written as GeoJSON (RFC 7946) or KML (Google Earth).
//!
//! Everything is computed in the local ground frame and mapped to WGS84 point by point
//! ([`LocalFrame::ground_to_geodetic`]), so the ellipse is the one the covariance gives in
//! metres. RFC 7946 rules kept: longitude before latitude, exterior rings counter-clockwise
//! (the ellipse is traced counter-clockwise in x east, y north, and the map to longitude,
//! latitude keeps the sense), first position = last. Rings are not split at the
//! antimeridian.

use std::collections::HashMap;
use std::io::{self, Write};

use geojson::{Feature, FeatureCollection, Geometry, JsonObject, JsonValue};

use crate::geo::LocalFrame;
use crate::write::{Ellipse95, ResultsMeta, SensorFailure, SensorResult};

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

fn sensor_properties(r: &SensorResult) -> JsonObject {
    let mut p = match serde_json::to_value(r) {
        Ok(JsonValue::Object(o)) => o,
        _ => JsonObject::new(),
    };
    p.insert("kind".into(), "sensor".into());
    p
}

/// The features, in order: per sensor its point then its ellipse; the rays; the tracks.
fn features(g: &GisInput<'_>) -> Vec<Feature> {
    let mut out = Vec::new();
    for r in g.sensors {
        let [lon, lat] = lon_lat(g.frame, r.x, r.y);
        out.push(feature(
            Geometry::new_point([lon, lat]),
            sensor_properties(r),
        ));
        if let Some(e) = &r.ellipse95 {
            out.push(feature(
                Geometry::new_polygon([ellipse_ring(g.frame, r.x, r.y, e)]),
                props([
                    ("kind", "ellipse95".into()),
                    ("id", r.id.clone().into()),
                    ("semi_major_m", e.semi_major_m.into()),
                    ("semi_minor_m", e.semi_minor_m.into()),
                    ("orientation_deg", e.orientation_deg.into()),
                ]),
            ));
        }
    }
    for ray in g.rays {
        out.push(feature(
            Geometry::new_line_string([
                lon_lat(g.frame, ray.from[0], ray.from[1]),
                lon_lat(g.frame, ray.to[0], ray.to[1]),
            ]),
            props([
                ("kind", "ray".into()),
                ("id", ray.sensor.clone().into()),
                ("target", ray.target.clone().into()),
                ("time", ray.time.into()),
                ("bearing_deg", ray.bearing_deg.into()),
            ]),
        ));
    }
    for (name, pts) in g.tracks {
        out.push(feature(
            Geometry::new_line_string(pts.iter().map(|p| lon_lat(g.frame, p[0], p[1]))),
            props([("kind", "track".into()), ("target", name.clone().into())]),
        ));
    }
    out
}

/// Writes a GeoJSON FeatureCollection (RFC 7946), pretty-printed, with the failed sensors
/// and the time base, origin and input warnings as foreign members.
pub fn write_geojson<W: Write>(mut w: W, g: &GisInput<'_>) -> io::Result<()> {
    let mut foreign = JsonObject::new();
    foreign.insert("failed".into(), serde_json::to_value(g.failed)?);
    if let Ok(JsonValue::Object(m)) = serde_json::to_value(g.meta) {
        foreign.extend(m);
    }
    let fc = FeatureCollection {
        bbox: None,
        features: features(g),
        foreign_members: Some(foreign),
    };
    serde_json::to_writer_pretty(&mut w, &fc)?;
    writeln!(w)?;
    w.flush()
}

fn text_element(name: &str, content: String) -> kml::types::Element {
    kml::types::Element {
        name: name.into(),
        content: Some(content),
        ..Default::default()
    }
}

/// `<ExtendedData>` with one `<Data name=..><value>..</value></Data>` per property.
fn extended_data(p: &JsonObject) -> kml::types::Element {
    let data = p
        .iter()
        .filter(|(_, v)| !v.is_null())
        .map(|(k, v)| kml::types::Element {
            name: "Data".into(),
            attrs: HashMap::from([("name".to_string(), k.clone())]),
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
        name: Some(name),
        description,
        geometry: Some(geometry),
        children: vec![extended_data(p)],
        ..Default::default()
    })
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

/// Writes a KML 2.2 document: the same features as the GeoJSON, as placemarks with their
/// properties in `ExtendedData`.
pub fn write_kml<W: Write>(mut w: W, g: &GisInput<'_>) -> io::Result<()> {
    let mut elements = Vec::new();
    let fs = features(g);
    for f in &fs {
        let (Some(geom), Some(p)) = (&f.geometry, &f.properties) else {
            continue;
        };
        let kind = p.get("kind").and_then(JsonValue::as_str).unwrap_or("");
        let id = p
            .get("id")
            .or_else(|| p.get("target"))
            .and_then(JsonValue::as_str)
            .unwrap_or("")
            .to_string();
        let geometry = match &geom.value {
            geojson::GeometryValue::Point { coordinates } => {
                kml::types::Geometry::Point(kml::types::Point {
                    coord: kml::types::Coord {
                        x: coordinates[0],
                        y: coordinates[1],
                        z: None,
                    },
                    ..Default::default()
                })
            }
            geojson::GeometryValue::Polygon { coordinates } => {
                let outer = coordinates
                    .first()
                    .map(|r| coords(r.iter().map(|p| [p[0], p[1]])))
                    .unwrap_or_default();
                kml::types::Geometry::Polygon(kml::types::Polygon {
                    outer: kml::types::LinearRing {
                        coords: outer,
                        ..Default::default()
                    },
                    tessellate: true,
                    ..Default::default()
                })
            }
            geojson::GeometryValue::LineString { coordinates } => {
                kml::types::Geometry::LineString(kml::types::LineString {
                    coords: coords(coordinates.iter().map(|p| [p[0], p[1]])),
                    tessellate: true,
                    ..Default::default()
                })
            }
            _ => continue,
        };
        let (name, description) = match kind {
            "sensor" => (
                id.clone(),
                g.sensors.iter().find(|r| r.id == id).map(describe),
            ),
            "ellipse95" => (format!("{id} 95% ellipse"), None),
            "ray" => (format!("{id} ray"), None),
            _ => (format!("track {id}"), None),
        };
        elements.push(placemark(name, description, p, geometry));
    }
    let mut doc_children = Vec::new();
    doc_children.push(kml::Kml::Element(text_element("name", "senloc".into())));
    if let Some(t) = &g.meta.time_epoch {
        doc_children.push(kml::Kml::Element(text_element(
            "description",
            format!("times are seconds after {t}"),
        )));
    }
    doc_children.extend(elements);
    let doc = kml::Kml::KmlDocument(kml::KmlDocument {
        version: kml::KmlVersion::V22,
        attrs: HashMap::from([(
            "xmlns".to_string(),
            "http://www.opengis.net/kml/2.2".to_string(),
        )]),
        elements: vec![kml::Kml::Document {
            attrs: HashMap::new(),
            elements: doc_children,
        }],
    });
    writeln!(w, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>")?;
    let mut kw = kml::KmlWriter::<_, f64>::from_writer(&mut w);
    kw.write(&doc).map_err(io::Error::other)?;
    writeln!(w)?;
    w.flush()
}
