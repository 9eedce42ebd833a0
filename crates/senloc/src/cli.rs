//! The command-line grammar (clap).

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

pub(crate) use crate::commands::bench::BenchArgs;
pub(crate) use crate::commands::calibrate::CalibrateArgs;
pub(crate) use crate::commands::crlb::CrlbArgs;
pub(crate) use crate::commands::locate::LocateArgs;
pub(crate) use crate::commands::paper::PaperArgs;
pub(crate) use crate::commands::plan::PlanArgs;
pub(crate) use crate::commands::plot::PlotArgs;
pub(crate) use crate::commands::simulate::SimulateArgs;
pub(crate) use crate::commands::station::StationArgs;
pub(crate) use crate::commands::track::TrackArgs;

/// Locate unattended bearing sensors, and their compass bias, from the bearings they report
/// while a target of known track passes by.
#[derive(Debug, Parser)]
#[command(name = "senloc", version, about, long_about = None)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Simulate a sensor field (the 1975 report's SIMULATE/SENCHK) from a scenario file.
    Simulate(SimulateArgs),
    /// Locate every sensor in a reports file against a target track.
    Locate(LocateArgs),
    /// Reproduce tables and figures of the 1975 report.
    Paper(PaperArgs),
    /// The main job: simulate the report's appendix A field, locate every sensor both
    /// ways (1975 and maximum likelihood), print a table of truth, estimate and error.
    Demo(DemoArgs),
    /// The Cramér–Rao bound of each sensor's position and bias, from the truth, the track
    /// and the reception times of the reports.
    Crlb(CrlbArgs),
    /// Fix emitters from bearings taken at known stations (radio telemetry, direction
    /// finding): one fix per group.
    Fix(FixArgs),
    /// Benchmarks: accuracy against the bound, and locating speed.
    Bench(BenchArgs),
    /// Maps of each located sensor and of the whole field (PNG and SVG), from the reports,
    /// the track and the results of `locate`.
    Plot(PlotArgs),
    /// Plan a survey: the predicted 95% radial error of a route over an area (PNG, SVG,
    /// GeoJSON, CSV, JSON), and with --suggest the best second leg.
    Plan(PlanArgs),
    /// The central station: live reports into a database, every estimate kept current, an
    /// HTTP API and a live map (also export, import, backup of its database).
    Station(StationArgs),
    /// Track targets nobody logged from a located field's reports: each path with its 95%
    /// ellipses (the field's uncertainty carried) and its gaps.
    Track(TrackArgs),
    /// Refine a located field from ordinary traffic: every sensor's position and bias
    /// solved jointly with the paths of the vehicles it heard (bundle adjustment).
    Calibrate(CalibrateArgs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// The 1975 Sensor Position Locator.
    Classic,
    /// Maximum likelihood with the exact propagation delay, covariance and diagnostics.
    Ml,
}

impl From<Method> for senloc_app::Method {
    fn from(m: Method) -> Self {
        match m {
            Method::Classic => senloc_app::Method::Classic,
            Method::Ml => senloc_app::Method::Ml,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum OutFormat {
    Json,
    Csv,
}

#[derive(Debug, clap::Args)]
pub(crate) struct DemoArgs {
    /// Folder for the files the demo writes and uses.
    #[arg(long, default_value = "senloc-demo")]
    pub out: PathBuf,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The report's noise constant XK (sigma = XK sqrt(D + 1) radians, D in metres);
    /// 0 gives the noise-free field of Table 1's first row.
    #[arg(long, default_value_t = 0.0005)]
    pub xk: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FixEstimatorArg {
    /// Lenth's von Mises maximum likelihood.
    Mle,
    /// Lenth's Huber M-estimator.
    Huber,
    /// Lenth's Andrews M-estimator.
    Andrews,
    /// The plain least-squares intersection.
    Lsq,
}

/// Output formats of `fix`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FixFormatArg {
    /// JSON: fixes (located and unreliable), failed, summary.
    Json,
    /// CSV: one row per group, failed ones included, with its status.
    Csv,
    /// A GeoJSON FeatureCollection (RFC 7946): fixes with their 95% ellipses (cut at the
    /// antimeridian), optionally the rays; failed groups as a foreign member.
    Geojson,
    /// KML for Google Earth: the same, failed groups as placemarks without a place.
    Kml,
    /// The table printed on a terminal.
    Table,
}

/// What `fix --help` says after the options.
const FIX_AFTER_HELP: &str = "\
The 95% ellipse is d' C^-1 d <= k2: k2 = 5.991, the chi-square quantile with 2 degrees of
freedom, when --sigma gives the bearing error; k2 = 2 F(2, n - 2) at 95% (n bearings used)
when the error is estimated from the group's residuals.

Each group gets a status: located; unreliable (a fix is given, with the reason its
uncertainty cannot be trusted: the error estimated from fewer than 2 degrees of freedom,
that is under 4 bearings without --sigma; residuals all zero; no convergence; residuals
far beyond the --sigma given (chi-square above its 99.9% point); or a 95% ellipse larger
than the fix's distance to its farthest station); failed (no fix, with the reason). A
likelihood that peaks on a station gives that station's position, with a warning naming
it.

Exit codes: 0 every group located; 3 the results were written but some groups failed or
are unreliable; 2 bad input or usage, nothing written; 1 an internal error (a file that
cannot be written, ...).";

#[derive(Debug, clap::Args)]
#[command(after_help = FIX_AFTER_HELP)]
pub(crate) struct FixArgs {
    /// Observations CSV: group, the station as x, y (local metres) or lat, lon (WGS84
    /// degrees), bearing (degrees from the station toward the emitter; against true north
    /// with lat, lon), optional station (a name for the messages).
    #[arg(long)]
    pub observations: PathBuf,
    #[arg(long, value_enum, default_value_t = FixEstimatorArg::Mle)]
    pub estimator: FixEstimatorArg,
    /// Tuning constant c of the M-estimators.
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
    pub tuning: f64,
    /// The bearing error's standard deviation in degrees, when it is known (from beacon
    /// trials): the covariance and the 95% ellipse then use it (chi-square quantile), and
    /// the M-estimators scale by it. Without it the error is estimated from each group.
    #[arg(long, allow_hyphen_values = true)]
    pub sigma: Option<f64>,
    /// Origin of the local frame, LAT,LON in degrees (default: the stations' centroid).
    /// With x, y stations it places them on the earth.
    #[arg(long, allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Output format (default: a table when standard output is a terminal, JSON
    /// otherwise).
    #[arg(long, value_enum)]
    pub format: Option<FixFormatArg>,
    /// With --format geojson or kml: each bearing's ray from its station.
    #[arg(long)]
    pub rays: bool,
    /// Write the fixes here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
}
