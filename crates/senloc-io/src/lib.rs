//! File formats of senloc: reports and tracks in (CSV, GPX, NMEA; local metres or WGS84),
//! with errors that name the file, line and field; JSON, CSV, GeoJSON and KML results out.

// A library prints nothing: its callers decide what reaches the terminal.
#![warn(clippy::print_stdout, clippy::print_stderr)]

pub mod badrows;
pub mod dataset;
pub mod error;
pub mod filename;
pub mod files;
pub mod geo;
pub mod gis;
pub mod gpswrite;
pub mod input;
pub mod live;
pub mod observations;
pub mod plan;
pub mod reports;
mod table;
pub mod text;
pub mod time;
pub mod track;
pub mod truth;
pub mod write;

pub use track::{gpx, nmea};

pub use badrows::{BadRow, BadRows};
pub use dataset::{Dataset, LoadSkip, LoadSkipReason, SensorPass, SensorReports};
pub use error::InputError;
pub use input::{DEFAULT_UERE_M, LoadError, LoadOptions, Loaded, load, load_columns, load_parts};
pub use live::{LiveData, Reload, TrackGrowth};
pub use observations::{ObservationGroup, Observations, read_observations};
pub use reports::{
    REPORT_COLUMNS, ReportRow, TimedReport, parse_reports_all, parse_reports_timed,
    read_reports_all, read_reports_timed,
};
pub use table::Column;
pub use text::{MAX_INPUT_BYTES, read_text};
pub use track::{
    NamedTrack, RawTrack, SamplePos, TRACK_COLUMNS, TrackFile, TrackFormat, TrackSet,
    parse_track_file, read_track_file,
};
pub use truth::read_truth;
pub use write::{
    Ellipse95, Note, OriginMeta, ReasonNote, ResidualRow, ResultsFile, ResultsMeta, RunMeta,
    SensorFailure, SensorResult, SkipGroup, Status, TruthRow, WarningNote, WindMeta,
    write_reports_csv, write_residuals_csv, write_results_csv, write_results_json,
    write_results_json_meta, write_track_csv, write_truth_csv,
};
