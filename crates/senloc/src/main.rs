//! `senloc`, the command line: simulate a sensor field, locate sensors, reproduce the paper.

mod cli;
mod commands;
mod exit;

use clap::Parser;

fn main() {
    let cli = cli::Cli::parse();
    let code = match commands::run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("senloc: {}", e.message());
            e.code()
        }
    };
    std::process::exit(code);
}
