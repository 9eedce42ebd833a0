//! The command-line grammar (clap).

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

pub use crate::commands::bench::BenchArgs;
pub use crate::commands::crlb::CrlbArgs;
pub use crate::commands::locate::LocateArgs;
pub use crate::commands::paper::PaperArgs;
pub use crate::commands::plot::PlotArgs;
pub use crate::commands::simulate::SimulateArgs;

/// Locate unattended bearing sensors, and their compass bias, from the bearings they report
/// while a target of known track passes by.
#[derive(Debug, Parser)]
#[command(name = "senloc", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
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
pub enum OutFormat {
    Json,
    Csv,
}

#[derive(Debug, clap::Args)]
pub struct DemoArgs {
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
pub enum FixEstimatorArg {
    /// Lenth's von Mises maximum likelihood.
    Mle,
    /// Lenth's Huber M-estimator.
    Huber,
    /// Lenth's Andrews M-estimator.
    Andrews,
    /// The plain least-squares intersection.
    Lsq,
}

#[derive(Debug, clap::Args)]
pub struct FixArgs {
    /// Observations CSV: group, x, y, bearing (degrees, from the station toward the
    /// emitter).
    #[arg(long)]
    pub observations: PathBuf,
    #[arg(long, value_enum, default_value_t = FixEstimatorArg::Mle)]
    pub estimator: FixEstimatorArg,
    /// Tuning constant c of the M-estimators.
    #[arg(long, default_value_t = 1.5)]
    pub tuning: f64,
    #[arg(long, value_enum, default_value_t = OutFormat::Json)]
    pub format: OutFormat,
    /// Write the fixes here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
}
