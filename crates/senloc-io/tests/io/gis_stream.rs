//! The GIS writer a few layers at a time: whatever the chunks, its bytes are the document
//! the `geojson` crate (through `serde_json`'s pretty printer) and the `kml` crate write
//! of the same features at once, so a run streamed in pieces is the file a whole run makes.

use senloc_io::Ellipse95;
use senloc_io::geo::LocalFrame;
use senloc_io::gis::{GisFormat, GisLine, GisPoint, GisWriter, Properties, geojson_features};

fn points(n: usize) -> Vec<GisPoint> {
    (0..n)
        .map(|i| {
            let mut p = Properties::new();
            p.insert("id".into(), format!("F{i} \"quoted\" & <tagged>").into());
            p.insert("n".into(), (i as u64).into());
            p.insert("sd".into(), serde_json::json!([1.5, 0.25, null]));
            GisPoint {
                id: format!("F{i}"),
                kind: "fix",
                x: 100.0 * i as f64,
                y: -50.0 * i as f64,
                ellipse95: (i % 2 == 0).then_some(Ellipse95 {
                    semi_major_m: 40.0 + i as f64,
                    semi_minor_m: 10.0,
                    orientation_deg: 30.0,
                }),
                properties: p,
                description: Some(format!("fix {i}")),
            }
        })
        .collect()
}

fn lines(n: usize) -> Vec<GisLine> {
    (0..n)
        .map(|i| GisLine {
            kind: "ray",
            name: format!("S{i} ray"),
            points: vec![[0.0, 0.0], [500.0, 100.0 * i as f64]],
            properties: Properties::new(),
        })
        .collect()
}

fn foreign() -> Properties {
    let mut f = Properties::new();
    f.insert(
        "failed".into(),
        serde_json::json!([{"group": "G9", "error": "one bearing"}]),
    );
    f.insert(
        "summary".into(),
        serde_json::json!({"fixed": 5, "failed": 1}),
    );
    f.insert(
        "origin".into(),
        serde_json::json!({"lat": 45.0, "lon": 7.0}),
    );
    f
}

fn frame() -> LocalFrame {
    LocalFrame::new(45.0, 7.0, 200.0).unwrap()
}

/// The document written with the points in chunks of `chunk`, then the lines.
fn streamed(format: GisFormat, pts: &[GisPoint], lns: &[GisLine], chunk: usize) -> String {
    let frame = frame();
    let unplaced = [("G9".to_string(), "failed: one bearing".to_string())];
    let mut w = GisWriter::begin(Vec::new(), format, &frame, Some("fixes & <rays>")).unwrap();
    for c in pts.chunks(chunk.max(1)) {
        w.write(c, &[]).unwrap();
    }
    w.write(&[], lns).unwrap();
    String::from_utf8(w.finish(&foreign(), &unplaced).unwrap()).unwrap()
}

#[test]
fn a_geojson_written_in_pieces_is_the_crates_document() {
    for (n, m) in [(0, 0), (1, 0), (0, 2), (5, 3)] {
        let (pts, lns) = (points(n), lines(m));
        let whole = streamed(GisFormat::GeoJson, &pts, &lns, usize::MAX);
        for chunk in [1, 2, 3] {
            assert_eq!(streamed(GisFormat::GeoJson, &pts, &lns, chunk), whole);
        }
        let features = geojson_features(&frame(), &pts, &lns);
        assert_eq!(
            features.len(),
            n + n.div_ceil(2) + m,
            "points, ellipses, rays"
        );
        let fc = geojson::FeatureCollection {
            bbox: None,
            features,
            foreign_members: Some(foreign()),
        };
        let expected = serde_json::to_string_pretty(&fc).unwrap() + "\n";
        assert_eq!(whole, expected, "{n} points, {m} lines");
    }
}

fn rewritten(text: &str) -> String {
    let doc: kml::Kml = text.parse().unwrap();
    let mut out = b"<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n".to_vec();
    kml::KmlWriter::<_, f64>::from_writer(&mut out)
        .write(&doc)
        .unwrap();
    out.push(b'\n');
    String::from_utf8(out).unwrap()
}

#[test]
fn a_kml_written_in_pieces_is_the_crates_document() {
    for (n, m) in [(0, 0), (1, 0), (0, 2), (5, 3)] {
        let (pts, lns) = (points(n), lines(m));
        let whole = streamed(GisFormat::Kml, &pts, &lns, usize::MAX);
        for chunk in [1, 2, 3] {
            assert_eq!(streamed(GisFormat::Kml, &pts, &lns, chunk), whole);
        }
        assert_eq!(
            whole.matches("<Placemark>").count(),
            n + n.div_ceil(2) + m + 1,
            "points, ellipses, rays and the unplaced group"
        );
        assert_eq!(rewritten(&whole), whole, "{n} points, {m} lines");
    }
}
