//! The command-line grammar (clap).

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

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
    /// The main job: simulate the report's appendix A field, locate every sensor, print a
    /// table of truth, estimate and radial error.
    Demo(DemoArgs),
}

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML; see examples/appendix-a.toml).
    pub scenario: PathBuf,
    /// Seed of the random noise (default: the scenario's `seed`, else 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Folder to write reports.csv, track.csv and truth.csv into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// The 1975 Sensor Position Locator.
    Classic,
    /// Maximum likelihood (not yet available: runs classic, with a warning).
    Ml,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutFormat {
    Json,
    Csv,
}

#[derive(Debug, clap::Args)]
pub struct LocateArgs {
    /// Reports CSV: columns sensor, time (s), bearing (deg, as reported), optional target,
    /// weight.
    #[arg(long)]
    pub reports: PathBuf,
    /// Track CSV: columns time (s), x, y (m), optional z (m above the sensors), target.
    #[arg(long)]
    pub track: PathBuf,
    #[arg(long, value_enum, default_value_t = Method::Classic)]
    pub method: Method,
    /// `estimate`, or the sensors' bias in degrees (reported minus true bearing).
    #[arg(long, default_value = "estimate")]
    pub bias: String,
    /// Air temperature (Celsius) for the speed of sound (default 15).
    #[arg(long, conflicts_with = "sound_speed", allow_hyphen_values = true)]
    pub temperature: Option<f64>,
    /// Speed of sound (m/s), or `none` for no propagation delay (radio sensors).
    #[arg(long)]
    pub sound_speed: Option<String>,
    /// Passes over the reports (the report's NPASS).
    #[arg(long, default_value_t = 5)]
    pub passes: usize,
    /// Increment factor M of the bias triplets (chains step by 1 + NREP/M reports).
    #[arg(long, default_value_t = 4)]
    pub increment: usize,
    #[arg(long, value_enum, default_value_t = OutFormat::Json)]
    pub format: OutFormat,
    /// Write the results here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    #[command(subcommand)]
    pub what: PaperCommand,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TableFormat {
    Md,
    Csv,
}

#[derive(Debug, Subcommand)]
pub enum PaperCommand {
    /// Figure 4: the bearing error due to the speed of sound (eq. 13), computed beside the
    /// printed values, with every disagreement marked.
    Fig4 {
        #[arg(long, value_enum, default_value_t = TableFormat::Md)]
        format: TableFormat,
    },
    /// Runs #1 and #2 of chapter 5 on the tracks we assume for them.
    Runs {
        #[arg(long, value_enum, default_value_t = TableFormat::Md)]
        format: TableFormat,
    },
}

#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Folder for the files the demo writes and uses.
    #[arg(long, default_value = "senloc-demo")]
    pub out: PathBuf,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}
