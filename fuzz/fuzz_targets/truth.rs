//! The truth CSV reader (`sensor,x,y[,bias_deg]`).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = senloc_io::truth::parse_truth(text, Path::new("truth.csv"));
});
