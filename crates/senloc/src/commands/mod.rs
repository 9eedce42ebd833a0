//! One module per subcommand; `run` dispatches.

mod demo;
mod locate;
mod paper;
mod simulate;

use crate::cli::{Cli, Command};
use crate::exit::Failure;

pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Locate(a) => locate::run(&a),
        Command::Paper(a) => paper::run(&a),
        Command::Demo(a) => demo::run(&a),
    }
}
