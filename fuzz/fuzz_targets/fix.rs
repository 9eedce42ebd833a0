//! Observations to fixes: the reader, then `senloc_core::fix` on every group with the
//! estimators `senloc fix` offers.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use senloc_core::fix::{FixEstimator, FixOptions, fix};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(groups) = senloc_io::observations::parse_observations(text, Path::new("o.csv")) else {
        return;
    };
    for g in &groups.groups {
        for est in [
            FixEstimator::Lsq,
            FixEstimator::Mle,
            FixEstimator::Huber(1.5),
            FixEstimator::Andrews(1.5),
        ] {
            if let Ok(f) = fix(&g.bearings, &FixOptions::new(est)) {
                let _ = f.ellipse95();
            }
        }
    }
});
