//! The NMEA 0183 reader (RMC and GGA of any talker).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use senloc_io::TrackFormat;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = senloc_io::parse_track_file(text, Path::new("track.nmea"), Some(TrackFormat::Nmea));
});
