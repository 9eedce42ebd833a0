//! The readers of `senloc plan`: its areas (GeoJSON polygons or points, a sensor CSV, a
//! box), its routes (TOML, CSV, GPX timed or not) and the grid of an area, with and
//! without a WGS84 frame. The first byte picks what the rest is read as.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use senloc_app::plan::{RouteContext, grid, parse_route};
use senloc_io::plan::{parse_area, parse_box};
use senloc_io::geo::LocalFrame;
use senloc_sim::route::OpenLegs;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let frame = LocalFrame::new(45.07, 7.68, 0.0).ok();
    let frame = if pick & 1 == 1 { frame.as_ref() } else { None };
    match (pick >> 1) % 3 {
        0 => {
            let path = if pick & 8 == 0 { "area.geojson" } else { "sensors.csv" };
            if let Ok(area) = parse_area(text, Path::new(path), frame) {
                // A coarse grid, so that a run stays short; the bounds are the reader's.
                let _ = grid(&area, 50.0 + f64::from(pick >> 4) * 100.0);
            }
        }
        1 => {
            let open = OpenLegs {
                area: [0.0, 0.0, 2000.0, 2000.0],
                range: 3000.0,
            };
            let ctx = RouteContext {
                frame,
                ground_alt: 0.0,
                open: Some(&open),
                speed: (pick & 8 != 0).then_some(20.0),
            };
            let name = ["route.toml", "route.csv", "route.gpx"][usize::from(pick >> 4) % 3];
            let _ = parse_route(text, Path::new(name), &ctx);
        }
        _ => {
            if let Ok(area) = parse_box(text, frame) {
                let _ = grid(&area, 100.0);
            }
        }
    }
});
