//! One module per subcommand; `run` dispatches.

pub(crate) mod bench;
mod crlb;
mod demo;
mod fix;
pub(crate) mod locate;
pub(crate) mod paper;
mod paper_figures;
pub(crate) mod plot;
pub(crate) mod simulate;

use crate::cli::{Cli, Command};
use crate::exit::Failure;

/// The report's appendix A field, shipped inside the binary so the demo runs anywhere.
pub(crate) const APPENDIX_A: &str = include_str!("../../../../examples/appendix-a.toml");

pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Locate(a) => locate::run(&a),
        Command::Paper(a) => paper::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Crlb(a) => crlb::run(&a),
        Command::Fix(a) => fix::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Plot(a) => plot::run(&a),
    }
}
