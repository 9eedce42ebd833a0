//! Errors of scenario reading and simulation, phrased for the person editing the file.

use senloc_core::CoreError;
use std::path::Path;
use thiserror::Error;

// The inner errors are part of each message rather than `#[source]`s, so that a reporter
// printing the whole chain does not print them twice.

/// Why a scenario cannot be used.
#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("cannot read scenario file {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Bad TOML, an unknown key, a missing key or a value of the wrong type; toml's message
    /// carries the line and column.
    #[error("{0}")]
    Parse(Box<toml::de::Error>),
    /// A value that parses but makes no sense; `key` names it, e.g. `sensor[2].x`.
    #[error("{key}: {message}")]
    Invalid { key: String, message: String },
    /// Any of the above, in a named file.
    #[error("scenario {path}: {error}")]
    InFile {
        path: String,
        error: Box<ScenarioError>,
    },
}

impl ScenarioError {
    /// Names the file the error came from.
    pub fn in_file(self, path: &Path) -> ScenarioError {
        ScenarioError::InFile {
            path: path.display().to_string(),
            error: Box::new(self),
        }
    }

    /// The key an `Invalid` error names (looking through `InFile`).
    pub fn key(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { key, .. } => Some(key),
            ScenarioError::InFile { error, .. } => error.key(),
            _ => None,
        }
    }
}

/// Why a simulation failed.
#[derive(Debug, Error)]
pub enum SimError {
    #[error("invalid scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// SIMULATE stops a target only when every sensor has it out of range at once.
    #[error(
        "target {target} was still within field.range_m of some sensor after {steps} time \
         steps (t = {time} s): its leg never leaves the field; shorten field.range_m or move \
         the sensors"
    )]
    NeverLeavesRange {
        target: String,
        steps: u64,
        time: f64,
    },
    #[error("cannot build the track handed to the locator for target {target}: {error}")]
    Track { target: String, error: CoreError },
}
