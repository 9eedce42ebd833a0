//! Errors of scenario reading and simulation, phrased for the person editing the file.

use senloc_core::CoreError;
use std::path::Path;
use thiserror::Error;

// The inner errors are part of each message rather than `#[source]`s, so that a reporter
// printing the whole chain does not print them twice.

/// Why a scenario cannot be used.
#[derive(Debug, Error)]
pub enum ScenarioError {
    // Not named `source`: thiserror would make it the error's source, and a reporter
    // printing the chain would print the OS message twice.
    #[error("cannot read scenario file {path}: {error}")]
    Io { path: String, error: std::io::Error },
    /// A scenario beyond [`crate::scenario::MAX_SCENARIO_BYTES`].
    #[error(
        "more than {} MiB of text, the most senloc reads from a scenario (a device or a \
         pipe that never ends?)",
        max_bytes >> 20
    )]
    TooLarge { max_bytes: u64 },
    /// Bytes that are not UTF-8, from `line` on.
    #[error("line {line}: the file is not UTF-8 text; save it as UTF-8")]
    NotUtf8 { line: usize },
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
    Scenario(ScenarioError),
    /// SIMULATE stops a target only when every sensor has it out of range at once; the
    /// loop stopped at its planned bound ([`crate::simulate::plan`]) without that.
    #[error(
        "target {target} was still within field.range_m of some sensor after {steps} time \
         steps (t = {time} s), more than its leg should take to leave the field; shorten \
         field.range_m or move the sensors"
    )]
    NeverLeavesRange {
        target: String,
        steps: u64,
        time: f64,
    },
    /// A target that stands still within range of a sensor: the loop would never end.
    #[error(
        "target {target} (target[{index}]) stands still within field.range_m of sensor \
         {sensor}, so the simulation would never end; give target[{index}].speed above 0, \
         move the target, or shorten field.range_m"
    )]
    NeverLeaves {
        target: String,
        index: usize,
        sensor: String,
    },
    /// A target whose loop would take more than [`crate::simulate::MAX_STEPS`] steps (all
    /// targets together: `before` were planned for the targets before it).
    #[error(
        "target {target} (target[{index}]) would take {} time steps to leave every \
         sensor's range{}, beyond the {max_steps} senloc simulates in all targets together; \
         raise field.delta_s, shorten field.range_m or field.freq_change_s, or make \
         target[{index}].speed larger{}",
        show_steps(*steps),
        if *before > 0 { format!(" after {before} for the targets before it") } else { String::new() },
        if steps.is_finite() { "" } else { " (or its t_ref, x, y nearer 0)" }
    )]
    TooLong {
        target: String,
        index: usize,
        steps: f64,
        before: u64,
        max_steps: u64,
    },
    /// More than [`crate::simulate::MAX_LOOKS`] sensor looks.
    #[error(
        "the simulation would look at each of {sensors} sensors at every time step, at \
         least {looks} looks over its {targets} targets, beyond the {max_looks} senloc \
         allows; use fewer [[sensor]] or [[target]] tables, raise field.delta_s, shorten \
         field.range_m or field.freq_change_s, or make the targets faster (target[i].speed)"
    )]
    TooMuchWork {
        looks: u64,
        sensors: u64,
        targets: usize,
        max_looks: u64,
    },
    /// More than [`crate::simulate::MAX_REPORTS`] reports could come out.
    #[error(
        "the simulation could give more than {max_reports} reports, the most senloc \
         simulates; lower field.max_reports, raise field.freq_change_s, shorten \
         field.range_m, or use fewer [[sensor]] or [[target]] tables"
    )]
    TooManyReports { max_reports: u64 },
    #[error("cannot build the track handed to the locator for target {target}: {error}")]
    Track { target: String, error: CoreError },
}

// By hand rather than `#[from]`, which would make the scenario error a source as well
// as part of the message.
impl From<ScenarioError> for SimError {
    fn from(e: ScenarioError) -> Self {
        SimError::Scenario(e)
    }
}

/// A step count for a message: whole below 10^15, else in e-notation, "unbounded" when
/// not finite.
fn show_steps(n: f64) -> String {
    if !n.is_finite() {
        "unboundedly many".into()
    } else if n < 1e15 {
        format!("{n:.0}")
    } else {
        format!("{n:.1e}")
    }
}
