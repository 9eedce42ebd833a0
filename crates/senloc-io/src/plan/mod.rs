//! The file formats of survey planning (`senloc plan`): its areas ([`area`]: a box, GeoJSON
//! polygons or points, a sensor CSV), its GPX routes ([`route`]: timed tracks or planned
//! points flown at a speed) and its outputs ([`out`]: the CSV and GeoJSON grid, the JSON
//! summary). The planning itself (the grid, the predictions) is senloc-app's; route TOML
//! and waypoint CSV are senloc-sim's, which owns the route's model.

use std::fmt;
use std::path::{Path, PathBuf};

pub mod area;
pub mod out;
pub mod route;

pub use area::{
    Area, DEGREE_BOX_MAX_M, MAX_AREA_SENSORS, MAX_HOLE_TESTS, MAX_POLYGON_VERTICES, near_origin,
    parse_area, parse_box, parse_points_csv, read_area,
};
pub use out::{
    OutcomeSummary, PassSummary, PlanCell, PlanCells, RulesSummary, SuggestionSummary, plan_csv,
    plan_geojson, plan_summary, summary_json, write_plan_csv, write_plan_geojson,
};
pub use route::{
    GpxRoute, ROUTE_COLUMNS, RoutePass, RouteWaypoint, parse_gpx_route, parse_route_csv,
};

/// What is wrong with a planning input: the file and line where known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanError {
    pub file: Option<PathBuf>,
    pub line: Option<usize>,
    pub message: String,
    /// The field (column) the error is in, where it is one; its message names it too.
    pub field: Option<String>,
    /// What the user can give to fix it, typed for the front end to name (not displayed).
    pub hint: Option<crate::error::InputHint>,
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(p), Some(l)) => write!(f, "{}:{l}: {}", p.display(), self.message),
            (Some(p), None) => write!(f, "{}: {}", p.display(), self.message),
            (None, _) => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for PlanError {}

/// senloc-io's located error, displayed as it displays itself (`file:line: field 'f': `).
impl From<crate::InputError> for PlanError {
    fn from(e: crate::InputError) -> Self {
        let message = match &e.field {
            Some(f) => format!("field '{f}': {}", e.message),
            None => e.message,
        };
        PlanError {
            file: Some(e.file),
            line: e.line,
            message,
            field: e.field,
            hint: e.hint,
        }
    }
}

impl PlanError {
    /// An error of `file` (where known) at `line` (where known).
    pub fn new(file: Option<&Path>, line: Option<usize>, message: impl Into<String>) -> Self {
        PlanError {
            file: file.map(Path::to_path_buf),
            line,
            message: message.into(),
            field: None,
            hint: None,
        }
    }

    /// The error with the setting that fixes it.
    pub fn with_hint(mut self, hint: crate::error::InputHint) -> Self {
        self.hint = Some(hint);
        self
    }

    /// An error that displays its own place (senloc-io's [`crate::InputError`] and
    /// [`crate::LoadError`] name their file, line and field).
    pub fn located(e: &impl fmt::Display) -> Self {
        PlanError::new(None, None, e.to_string())
    }
}
