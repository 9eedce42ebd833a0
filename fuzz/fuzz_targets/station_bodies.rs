//! The JSON bodies the station's API parses (`POST /v1/reports`, a JSON `POST /v1/tracks`,
//! `PUT /v1/config`), through the functions its routes call: each body is stored checked
//! or refused with a client error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use senloc_station::api::{ApiError, config_body, reports_body, track_body};
use senloc_station::model::MAX_NAME_CHARS;

/// A refusal is the client's fault (4xx) and says what is wrong.
fn refused(e: &ApiError) {
    assert!(e.0.is_client_error(), "{:?}", e.0);
    assert!(!e.1.error.is_empty());
}

fuzz_target!(|data: &[u8]| {
    match reports_body(data) {
        Ok(rows) => {
            for r in &rows {
                assert!(r.bearing_deg.is_finite() && r.bearing_deg.abs() <= 720.0);
                assert!(r.sensor.chars().count() <= MAX_NAME_CHARS);
                assert!(r.target.chars().count() <= MAX_NAME_CHARS);
                assert!(r.weight.is_finite() && r.weight >= 0.0);
            }
        }
        Err(e) => refused(&e),
    }
    match track_body(data) {
        Ok((target, _points)) => assert!(target.chars().count() <= MAX_NAME_CHARS),
        Err(e) => refused(&e),
    }
    match config_body(data) {
        Ok(c) => {
            let _ = c.settings();
            let _ = c.load_options();
        }
        Err(e) => refused(&e),
    }
});
