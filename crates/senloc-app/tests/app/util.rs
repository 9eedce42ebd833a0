//! What the test modules share: a loaded data set built in memory (no file read), as
//! `senloc_io::load` hands it to the pipeline.

use senloc_io::{Dataset, Loaded};

/// A planar data set (no frame, no epoch) as the loader gives it.
pub(crate) fn loaded(dataset: Dataset) -> Loaded {
    Loaded {
        dataset,
        frame: None,
        epoch: None,
        epoch_source: None,
        origin_source: None,
        geodetic: false,
        origin_given: false,
        notes: Vec::new(),
        bad_rows: Vec::new(),
    }
}
