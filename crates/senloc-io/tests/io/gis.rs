//! The GIS writers read back: GeoJSON with the geojson crate (RFC 7946: longitude first,
//! counter-clockwise closed exterior rings), KML with the kml crate; the ellipse checked
//! against GeographicLib distances from the sensor.

use crate::util::signed_area;
use geographiclib_rs::{Geodesic, InverseGeodesic};
use senloc_io::geo::LocalFrame;
use senloc_io::gis::{ELLIPSE_VERTICES, GisInput, LocalRay, write_geojson, write_kml};
use senloc_io::{Ellipse95, ResultsMeta, SensorFailure, SensorResult};

fn sensor(frame: &LocalFrame) -> SensorResult {
    let (lat, lon) = frame.ground_to_geodetic(1500.0, -800.0);
    SensorResult {
        id: "DR100".into(),
        x: 1500.0,
        y: -800.0,
        bias_deg: 2.0,
        n_reports: 40,
        method: "ml".into(),
        bias_estimated: true,
        ellipse95: Some(Ellipse95 {
            semi_major_m: 12.0,
            semi_minor_m: 4.0,
            orientation_deg: 30.0,
        }),
        lat: Some(lat),
        lon: Some(lon),
        ..SensorResult::default()
    }
}

struct Fixture {
    frame: LocalFrame,
    sensors: Vec<SensorResult>,
    failed: Vec<SensorFailure>,
    rays: Vec<LocalRay>,
    tracks: Vec<(String, Vec<[f64; 2]>)>,
    meta: ResultsMeta,
}

fn fixture() -> Fixture {
    // Latitude 45 and longitude 7 differ enough that swapped coordinates would show.
    let frame = LocalFrame::new(45.0, 7.0, 250.0).unwrap();
    let s = sensor(&frame);
    Fixture {
        frame,
        rays: vec![LocalRay {
            sensor: s.id.clone(),
            target: "T1".into(),
            time: 12.5,
            bearing_deg: 10.0,
            from: [s.x, s.y],
            to: [s.x + 100.0, s.y + 1000.0],
        }],
        sensors: vec![s],
        failed: vec![SensorFailure::new("bad", "too few reports")],
        tracks: vec![("T1".into(), vec![[-3000.0, 0.0], [3000.0, 0.0]])],
        meta: ResultsMeta {
            time_epoch: Some("2024-05-14T09:30:00Z".into()),
            ..ResultsMeta::default()
        },
    }
}

impl Fixture {
    fn input(&self) -> GisInput<'_> {
        GisInput {
            frame: &self.frame,
            sensors: &self.sensors,
            failed: &self.failed,
            rays: &self.rays,
            tracks: &self.tracks,
            meta: &self.meta,
            made: &[],
            made_tracks: &[],
        }
    }
}

#[test]
fn geojson_follows_rfc_7946() {
    let fx = fixture();
    let mut buf = Vec::new();
    write_geojson(&mut buf, &fx.input()).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let gj: geojson::GeoJson = text.parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = gj else {
        panic!("not a FeatureCollection")
    };
    assert_eq!(fc.features.len(), 4, "point, ellipse, ray, track");
    let fm = fc.foreign_members.as_ref().unwrap();
    assert_eq!(fm["failed"][0]["id"], "bad");
    assert_eq!(fm["time_epoch"], "2024-05-14T09:30:00Z");

    let s = &fx.sensors[0];
    let (lat, lon) = (s.lat.unwrap(), s.lon.unwrap());
    let point = &fc.features[0];
    let props = point.properties.as_ref().unwrap();
    assert_eq!(props["kind"], "sensor");
    assert_eq!(props["id"], "DR100");
    assert_eq!(props["ellipse95"]["semi_major_m"], 12.0);
    let geojson::GeometryValue::Point { coordinates: p } = &point.geometry.as_ref().unwrap().value
    else {
        panic!("not a point")
    };
    assert_eq!((p[0], p[1]), (lon, lat), "longitude first");

    let ellipse = &fc.features[1];
    let geojson::GeometryValue::Polygon { coordinates } = &ellipse.geometry.as_ref().unwrap().value
    else {
        panic!("not a polygon")
    };
    assert_eq!(coordinates.len(), 1, "one exterior ring, no holes");
    let ring: Vec<[f64; 2]> = coordinates[0].iter().map(|p| [p[0], p[1]]).collect();
    assert_eq!(ring.len(), ELLIPSE_VERTICES + 1);
    assert_eq!(ring.first(), ring.last(), "closed");
    assert!(
        signed_area(&ring) > 0.0,
        "counter-clockwise (right-hand rule)"
    );
    // Every vertex lies on the ellipse: its geodesic distance r from the sensor and its
    // frame azimuth from the major axis t (the true azimuth plus the convergence, as the
    // ellipse is the frame's) satisfy (r cos t / a)^2 + (r sin t / b)^2 = 1, to the
    // ground frame's scale error (a few ppm) and the 250 m ground height (4e-5 relative).
    let g = Geodesic::wgs84();
    let gamma = fx.frame.convergence(lat, lon).to_degrees();
    let (mut rmin, mut rmax) = (f64::INFINITY, 0.0f64);
    for v in &ring {
        let (r, azi, _, _): (f64, f64, f64, f64) = g.inverse(lat, lon, v[1], v[0]);
        let t = (azi + gamma - 30.0).to_radians();
        let q = (r * t.cos() / 12.0).powi(2) + (r * t.sin() / 4.0).powi(2);
        assert!((q - 1.0).abs() < 2e-4, "vertex {v:?}: {q}");
        rmin = rmin.min(r);
        rmax = rmax.max(r);
    }
    assert!(
        (rmax - 12.0).abs() < 1e-3 && (rmin - 4.0).abs() < 0.05,
        "{rmin} {rmax}"
    );

    let ray = &fc.features[2];
    assert_eq!(ray.properties.as_ref().unwrap()["kind"], "ray");
    let geojson::GeometryValue::LineString { coordinates } = &ray.geometry.as_ref().unwrap().value
    else {
        panic!("not a line")
    };
    assert_eq!((coordinates[0][0], coordinates[0][1]), (lon, lat));
}

#[test]
fn kml_reads_back() {
    let fx = fixture();
    let mut buf = Vec::new();
    write_kml(&mut buf, &fx.input()).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert!(text.starts_with("<?xml"));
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
    assert_eq!(placemarks.len(), 4);
    let s = &fx.sensors[0];
    assert_eq!(placemarks[0].name.as_deref(), Some("DR100"));
    let Some(kml::types::Geometry::Point(p)) = &placemarks[0].geometry else {
        panic!("not a point")
    };
    assert_eq!((p.coord.x, p.coord.y), (s.lon.unwrap(), s.lat.unwrap()));
    let Some(kml::types::Geometry::Polygon(poly)) = &placemarks[1].geometry else {
        panic!("not a polygon")
    };
    let ring: Vec<[f64; 2]> = poly.outer.coords.iter().map(|c| [c.x, c.y]).collect();
    assert_eq!(ring.len(), ELLIPSE_VERTICES + 1);
    assert!(signed_area(&ring) > 0.0);
    assert!(
        text.contains("<Data name=\"bias_deg\"><value>2.0</value></Data>"),
        "{text}"
    );
}

/// XML 1.0 cannot carry most control characters, not even as references: an id that holds
/// them (an ANSI colour escape, a \x01) is written with each shown as its escape, and the
/// document stays well-formed (read through by quick-xml, an XML 1.0 parser).
#[test]
fn kml_shows_control_characters_and_stays_well_formed() {
    let mut fx = fixture();
    fx.sensors[0].id = "A\u{1}\u{1b}[31mB<&>".into();
    fx.sensors[0].warnings = vec!["tab\there\u{7f}".into()];
    fx.failed[0].id = "bad\u{0}\u{1f}".into();
    let mut buf = Vec::new();
    write_kml(&mut buf, &fx.input()).unwrap();
    assert!(
        !buf.iter().any(|c| c.is_ascii_control() && *c != b'\n'),
        "{}",
        String::from_utf8_lossy(&buf)
    );
    let text = String::from_utf8(buf).unwrap();
    assert!(
        text.contains("<name>A\\u{1}\\u{1b}[31mB&lt;&amp;&gt;</name>"),
        "{text}"
    );
    let mut r = quick_xml::Reader::from_str(&text);
    loop {
        match r.read_event() {
            Ok(quick_xml::events::Event::Eof) => break,
            Ok(quick_xml::events::Event::Text(t)) => {
                t.xml10_content().unwrap();
            }
            Ok(_) => {}
            Err(e) => panic!("{e}: {text}"),
        }
    }
    let kml: kml::Kml = text.parse().unwrap();
    assert!(matches!(kml, kml::Kml::KmlDocument(_)));
}

/// Features made before and written as they are give the document made at once, byte for
/// byte, in both formats; those made in another frame are made again, not copied.
#[test]
fn features_made_before_give_the_same_document() {
    use senloc_io::gis::MadeFeatures;
    let mut fx = fixture();
    let mut second = sensor(&fx.frame);
    second.id = "S2".into();
    second.x += 250.0;
    second.y -= 120.0;
    fx.sensors.push(second);
    let fresh = |f: fn(&mut Vec<u8>, &GisInput<'_>) -> std::io::Result<()>, g: GisInput<'_>| {
        let mut out = Vec::new();
        f(&mut out, &g).unwrap();
        out
    };
    let geo: fn(&mut Vec<u8>, &GisInput<'_>) -> std::io::Result<()> = |w, g| write_geojson(w, g);
    let kml: fn(&mut Vec<u8>, &GisInput<'_>) -> std::io::Result<()> = |w, g| write_kml(w, g);
    let here = MadeFeatures::of(&fx.frame, &fx.sensors[1]).unwrap();
    let elsewhere_frame = LocalFrame::new(46.0, 7.0, 250.0).unwrap();
    let elsewhere = MadeFeatures::of(&elsewhere_frame, &fx.sensors[0]).unwrap();
    assert_ne!(here.frame(), elsewhere.frame());
    for f in [geo, kml] {
        let whole = fresh(f, fx.input());
        // The second sensor made before, the first made in another frame (made again).
        let made = [Some(&elsewhere), Some(&here)];
        let mut g = fx.input();
        g.made = &made;
        assert_eq!(
            String::from_utf8(fresh(f, g)).unwrap(),
            String::from_utf8(whole.clone()).unwrap()
        );
        // Fewer made than sensors: the rest made now.
        let made = [None];
        let mut g = fx.input();
        g.made = &made;
        assert_eq!(fresh(f, g), whole);
    }
    // Features made for one sensor are its own: a document with them in another sensor's
    // place differs (the copy is not blind to what it copies).
    let wrong = [Some(&here), Some(&here)];
    let mut g = fx.input();
    g.made = &wrong;
    assert_ne!(fresh(geo, g), fresh(geo, fx.input()));
    // A track made before is written as made where it has the track's points; one of
    // another length (the track grew since) or frame is made again.
    assert!(!fx.tracks.is_empty(), "the fixture has a track");
    let (name, pts) = &fx.tracks[0];
    let track = MadeFeatures::track(&fx.frame, name, pts).unwrap();
    assert_eq!(track.line_points(), pts.len());
    let shorter = MadeFeatures::track(&fx.frame, name, &pts[..pts.len() - 1]).unwrap();
    let moved = MadeFeatures::track(&elsewhere_frame, name, pts).unwrap();
    for f in [geo, kml] {
        let whole = fresh(f, fx.input());
        for (m, same) in [(&track, true), (&shorter, false), (&moved, false)] {
            let made = [Some(m)];
            let mut g = fx.input();
            g.made_tracks = &made;
            assert_eq!(fresh(f, g), whole, "made again where it does not fit");
            // Where it fits it is copied: in another track's place it shows.
            if same {
                let mut other = fx.tracks.clone();
                other[0].1[0][0] += 1000.0;
                let mut g = fx.input();
                g.tracks = &other;
                let made = [Some(m)];
                g.made_tracks = &made;
                assert_ne!(
                    fresh(f, g),
                    fresh(
                        f,
                        GisInput {
                            tracks: &other,
                            ..fx.input()
                        }
                    )
                );
            }
        }
    }
}
