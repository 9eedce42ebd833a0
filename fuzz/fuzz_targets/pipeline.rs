//! The whole `locate` path on files: a reports file and a track file (any format) through
//! `senloc_io::load`, then `senloc_core::ml::locate_ml` on every sensor.
//!
//! The input is the reports file's bytes, a NUL byte, and the track file's bytes (the
//! seeds in `seeds/pipeline/` are made so); inputs without a NUL are skipped.
#![no_main]

use libfuzzer_sys::fuzz_target;
use senloc_core::ml::{MlOptions, locate_ml};
use senloc_io::LoadOptions;

fuzz_target!(|data: &[u8]| {
    let Some(split) = data.iter().position(|&b| b == 0) else {
        return;
    };
    let (reports, track) = (&data[..split], &data[split + 1..]);
    let Ok(dir) = tempfile::tempdir() else {
        return;
    };
    let rp = dir.path().join("reports.csv");
    let tp = dir.path().join("track");
    if std::fs::write(&rp, reports).is_err() || std::fs::write(&tp, track).is_err() {
        return;
    }
    let Ok(loaded) = senloc_io::load(&rp, &[tp], &LoadOptions::default()) else {
        return;
    };
    let opts = MlOptions::default();
    for i in 0..loaded.dataset.sensors.len() {
        let _ = locate_ml(&loaded.dataset.sensor_data(i), &opts);
    }
});
