//! The reports CSV reader, with times in seconds or RFC 3339.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // Files reach the readers as UTF-8 text (`read_text` refuses anything else).
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let p = Path::new("reports.csv");
    let _ = senloc_io::parse_reports_timed(text, p);
    let _ = senloc_io::parse_reports_all(text, p);
});
