//! File formats of senloc: reports and track CSV in, with errors that name the file, line
//! and column; JSON and CSV results out.

pub mod dataset;
pub mod error;
pub mod observations;
pub mod reports;
mod table;
pub mod track;
pub mod truth;
pub mod write;

pub use dataset::{Dataset, SensorPass, SensorReports, assemble};
pub use error::InputError;
pub use observations::{ObservationGroup, read_observations};
pub use reports::{REPORT_COLUMNS, ReportRow, parse_reports, read_reports};
pub use table::Column;
pub use track::{NamedTrack, TRACK_COLUMNS, TrackSet, parse_track, read_track};
pub use truth::read_truth;
pub use write::{
    Ellipse95, ResidualRow, SensorFailure, SensorResult, TruthRow, write_reports_csv,
    write_residuals_csv, write_results_csv, write_results_json, write_track_csv, write_truth_csv,
};
