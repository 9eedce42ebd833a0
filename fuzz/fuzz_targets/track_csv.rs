//! The track CSV reader: local x, y or WGS84 lat, lon; seconds or RFC 3339.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use senloc_io::TrackFormat;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let p = Path::new("track.csv");
    let _ = senloc_io::parse_track_file(text, p, Some(TrackFormat::Csv));
    // The reader chosen by content, as `load` does.
    let _ = senloc_io::parse_track_file(text, p, None);
});
