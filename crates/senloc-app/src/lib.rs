//! The application layer of senloc: the pipeline every front end shares (the `senloc` CLI,
//! and the central station), from loaded files to result records and output files; the
//! emitter fixes of `fix`; tables for a terminal.
//!
//! Front ends turn their own inputs (flags, HTTP requests) into the typed options here and
//! render the typed errors; nothing in this crate knows a flag name or an HTTP status.

// A library prints nothing: its callers decide what reaches the terminal.
#![warn(clippy::print_stdout, clippy::print_stderr)]

pub mod calibration;
pub mod crlb;
pub mod fix;
pub mod options;
pub mod output;
pub mod pipeline;
pub mod plan;
pub mod plan_run;
pub mod settings;
pub mod simulation;
pub mod table;
pub mod tracking;

pub use output::{
    MadeBefore, OutputError, OutputFormat, format_located, format_located_made, latest_rays,
    located_table, rays, results_meta, write_located,
};
pub use pipeline::{
    HintText, Located, RMS_ABOVE_MEDIAN, classic_record, estimate_wind, locate, locate_on_earth,
    locate_planar, locate_sensors, locate_until, ml_record, no_hints,
};
pub use settings::{FieldSettings, LocateSettings, Method, SettingsError};
