//! Helpers the sim tests share.

use senloc_sim::Scenario;
use std::path::PathBuf;

/// The path of a scenario file in `examples/`.
pub(crate) fn example_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

/// A scenario of `examples/`, loaded.
pub(crate) fn example(name: &str) -> Scenario {
    Scenario::load(example_path(name)).unwrap()
}
