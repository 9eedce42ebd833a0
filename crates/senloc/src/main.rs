//! `senloc`, the command line: simulate a sensor field, locate sensors, reproduce the paper.

/// Standard error as the command's messages use it: a write that fails (a reader of the
/// pipe gone, `2>&1 | head`) is no reason to stop, where std's `eprintln!` panics and the
/// run would end with 101 instead of its own exit code. Defined before the modules, so it
/// is the `eprintln!` they all call.
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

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
