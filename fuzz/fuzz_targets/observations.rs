//! The observations CSV reader (`group,x,y,bearing`).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = senloc_io::observations::parse_observations(text, Path::new("observations.csv"));
});
