//! GeoJSON across the antimeridian (RFC 7946 section 3.1.9): an ellipse ring and a ray of a
//! point at longitude 179.999 are cut into a MultiPolygon and a MultiLineString whose parts
//! meet at 180 and -180 and together are the uncut shape.

use crate::util::signed_area;
use senloc_io::Ellipse95;
use senloc_io::geo::LocalFrame;
use senloc_io::gis::{
    ELLIPSE_VERTICES, GisLayers, GisLine, GisPoint, Properties, ellipse_ring, split_line,
    split_ring, write_layers_geojson, write_layers_kml,
};

/// The ring with longitudes unwrapped east of 0 (as the uncut shape is, on a map centred
/// on 180).
fn east(ring: &[[f64; 2]]) -> Vec<[f64; 2]> {
    ring.iter()
        .map(|p| [if p[0] < 0.0 { p[0] + 360.0 } else { p[0] }, p[1]])
        .collect()
}

fn ellipse() -> Ellipse95 {
    Ellipse95 {
        semi_major_m: 900.0,
        semi_minor_m: 300.0,
        orientation_deg: 70.0,
    }
}

#[test]
fn an_ellipse_at_longitude_179_999_is_cut_into_two_rings() {
    let frame = LocalFrame::new(-16.5, 179.999, 0.0).unwrap();
    let ring = ellipse_ring(&frame, 0.0, 0.0, &ellipse());
    assert!(
        ring.iter().any(|p| p[0] < 0.0) && ring.iter().any(|p| p[0] > 0.0),
        "the ring straddles 180: {ring:?}"
    );
    let parts = split_ring(&ring);
    assert_eq!(parts.len(), 2, "{parts:?}");
    let (mut west_edge, mut east_edge) = (0, 0);
    for part in &parts {
        assert!(part.len() >= 4);
        assert_eq!(part.first(), part.last(), "closed");
        assert!(signed_area(part) > 0.0, "counter-clockwise");
        let all_east = part.iter().all(|p| p[0] >= 179.9 && p[0] <= 180.0);
        let all_west = part.iter().all(|p| p[0] <= -179.9 && p[0] >= -180.0);
        assert!(all_east ^ all_west, "one side each: {part:?}");
        west_edge += part.iter().filter(|p| p[0] == -180.0).count();
        east_edge += part.iter().filter(|p| p[0] == 180.0).count();
    }
    // Each part runs along the cut between the ring's two crossings of it.
    assert!(west_edge >= 2 && east_edge >= 2, "{west_edge} {east_edge}");
    // Together the parts cover exactly the uncut ring.
    let whole = signed_area(&east(&ring));
    let sum: f64 = parts.iter().map(|p| signed_area(&east(p))).sum();
    assert!((sum - whole).abs() < 1e-9 * whole, "{sum} {whole}");
    // Every vertex of the ellipse is in one of the parts (to the rounding of the shift
    // by 360 degrees).
    for v in &ring[..ELLIPSE_VERTICES] {
        let kept = parts
            .iter()
            .flatten()
            .any(|p| (p[0] - v[0]).abs() < 1e-9 && (p[1] - v[1]).abs() < 1e-12);
        assert!(kept, "{v:?} lost");
    }
}

#[test]
fn lines_are_cut_at_every_crossing_and_others_left_alone() {
    let parts = split_line(&[[179.5, 0.0], [-179.5, 1.0], [179.5, 2.0]]);
    assert_eq!(
        parts,
        vec![
            vec![[179.5, 0.0], [180.0, 0.5]],
            vec![[-180.0, 0.5], [-179.5, 1.0], [-180.0, 1.5]],
            vec![[180.0, 1.5], [179.5, 2.0]],
        ]
    );
    let plain = [[7.0, 45.0], [7.1, 45.1], [7.2, 45.0]];
    assert_eq!(split_line(&plain), vec![plain.to_vec()]);
    let ring = [[7.0, 45.0], [7.1, 45.0], [7.1, 45.1], [7.0, 45.0]];
    assert_eq!(split_ring(&ring), vec![ring.to_vec()]);
}

#[test]
fn geojson_and_kml_carry_the_cut_shapes() {
    let frame = LocalFrame::new(-16.5, 179.999, 0.0).unwrap();
    let points = vec![GisPoint {
        id: "F1".into(),
        kind: "fix",
        x: 0.0,
        y: 0.0,
        ellipse95: Some(ellipse()),
        properties: Properties::new(),
        description: Some("a fix on the antimeridian".into()),
    }];
    // A ray from a station 2 km west of the fix to 1 km east of it.
    let lines = vec![GisLine {
        kind: "ray",
        name: "S1 ray".into(),
        points: vec![[-2000.0, 100.0], [1000.0, -50.0]],
        properties: Properties::new(),
    }];
    let foreign = Properties::new();
    let layers = GisLayers {
        frame: &frame,
        points: &points,
        lines: &lines,
        foreign: &foreign,
        unplaced: &[("F2".into(), "failed: 1 bearing".into())],
        description: None,
    };
    let mut buf = Vec::new();
    write_layers_geojson(&mut buf, &layers).unwrap();
    let gj: geojson::GeoJson = String::from_utf8(buf).unwrap().parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = gj else {
        panic!("not a FeatureCollection")
    };
    assert_eq!(fc.features.len(), 3);
    let value = |i: usize| fc.features[i].geometry.as_ref().unwrap().value.clone();
    let geojson::GeometryValue::MultiPolygon { coordinates } = value(1) else {
        panic!("the ellipse is not a MultiPolygon: {:?}", value(1))
    };
    assert_eq!(coordinates.len(), 2);
    let geojson::GeometryValue::MultiLineString { coordinates } = value(2) else {
        panic!("the ray is not a MultiLineString: {:?}", value(2))
    };
    assert_eq!(coordinates.len(), 2);
    let (end, start) = (coordinates[0].last().unwrap(), &coordinates[1][0]);
    assert_eq!((end[0], start[0]), (180.0, -180.0));
    assert_eq!(end[1], start[1], "the parts meet");
    for part in &coordinates {
        for p in part {
            assert!((-180.0..=180.0).contains(&p[0]), "{p:?}");
        }
    }

    let mut buf = Vec::new();
    write_layers_kml(&mut buf, &layers).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let kml: kml::Kml = text.parse().unwrap();
    let mut placemarks = Vec::new();
    fn walk(k: &kml::Kml, out: &mut Vec<kml::types::Placemark>) {
        match k {
            kml::Kml::KmlDocument(d) => d.elements.iter().for_each(|e| walk(e, out)),
            kml::Kml::Document { elements, .. } => elements.iter().for_each(|e| walk(e, out)),
            kml::Kml::Placemark(p) => out.push(p.clone()),
            _ => {}
        }
    }
    walk(&kml, &mut placemarks);
    assert_eq!(placemarks.len(), 4, "point, ellipse, ray, the unplaced F2");
    assert_eq!(placemarks[1].name.as_deref(), Some("F1 95% ellipse"));
    let Some(kml::types::Geometry::MultiGeometry(m)) = &placemarks[1].geometry else {
        panic!("not a MultiGeometry: {:?}", placemarks[1].geometry)
    };
    assert_eq!(m.geometries.len(), 2);
    assert_eq!(placemarks[3].name.as_deref(), Some("F2"));
    assert!(placemarks[3].geometry.is_none());
}
