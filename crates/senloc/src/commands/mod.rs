//! One module per subcommand; `run` dispatches.

pub(crate) mod bench;
pub(crate) mod calibrate;
pub(crate) mod crlb;
mod demo;
mod fix;
pub(crate) mod input;
pub(crate) mod locate;
pub(crate) mod paper;
pub(crate) mod plan;
pub(crate) mod plot;
pub(crate) mod simulate;
pub(crate) mod station;
pub(crate) mod track;

use crate::cli::{Cli, Command};
use crate::exit::Failure;

/// The report's appendix A field, shipped inside the binary so the demo runs anywhere.
pub(crate) const APPENDIX_A: &str = senloc_sim::scenario::APPENDIX_A_TOML;

pub(crate) fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Locate(a) => locate::run(&a),
        Command::Paper(a) => paper::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Crlb(a) => crlb::run(&a),
        Command::Fix(a) => fix::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Plot(a) => plot::run(&a),
        Command::Plan(a) => plan::run(&a),
        Command::Station(a) => station::run(&a),
        Command::Track(a) => track::run(&a),
        Command::Calibrate(a) => calibrate::run(&a),
    }
}

/// Writes a command's output to `output` (atomically: a temporary file, then a rename), or
/// to standard output when none is given; a reader that stops early (`| head`) is no
/// failure.
pub(crate) fn emit(bytes: &[u8], output: Option<&std::path::Path>) -> Result<(), Failure> {
    emit_with(output, |w| w.write_all(bytes))
}

/// [`emit`] for an output made piece by piece: streamed through
/// `senloc_io::files::write_with` (a temporary file renamed into place), or to standard
/// output, never held whole; a reader that stops early is no failure.
pub(crate) fn emit_with(
    output: Option<&std::path::Path>,
    fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), Failure> {
    use crate::exit::OtherContext;
    use std::io::Write as _;
    if let Some(p) = output {
        return senloc_io::files::write_with(p, fill).other_ctx(format!("writing {}", p.display()));
    }
    let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    match fill(&mut out).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(e).other_ctx("writing to standard output")
        }
        _ => Ok(()),
    }
}
