//! `senloc paper`: the 1975 report's figures and runs, computed beside the printed values.

use crate::exit::{DataContext, Failure};
use clap::{Subcommand, ValueEnum};
use senloc_sim::paper;
use std::fmt::Write;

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

pub fn run(a: &PaperArgs) -> Result<(), Failure> {
    let text = match a.what {
        PaperCommand::Fig4 { format } => fig4(format),
        PaperCommand::Runs { format } => runs(format)?,
    };
    print!("{text}");
    Ok(())
}

/// Figure 4 as a table of `printed / computed` cells, disagreements marked.
pub fn fig4(format: TableFormat) -> String {
    let rows = paper::fig4();
    let mut out = String::new();
    match format {
        TableFormat::Csv => {
            out.push_str("beta_deg,v_over_c,printed_deg,computed_deg,agrees\n");
            for r in &rows {
                for c in &r.cells {
                    let _ = writeln!(
                        out,
                        "{},{},{},{:.4},{}",
                        r.beta_deg, c.v_over_c, c.printed_deg, c.computed_deg, !c.disagrees
                    );
                }
            }
        }
        TableFormat::Md => {
            out.push_str(
                "Figure 4: bearing error (degrees) due to the speed of sound, eq. 13.\n\
                 Each cell: printed / computed. **Bold** cells disagree after rounding.\n\n",
            );
            out.push_str("| beta \\ V/C |");
            let ncol = rows.first().map_or(0, |r| r.cells.len());
            if let Some(r) = rows.first() {
                for c in &r.cells {
                    let _ = write!(out, " {} |", c.v_over_c);
                }
            }
            out.push_str("\n|---|");
            out.push_str(&"---|".repeat(ncol));
            out.push('\n');
            let mut bad = Vec::new();
            for r in &rows {
                let _ = write!(out, "| {} |", r.beta_deg);
                for c in &r.cells {
                    let cell = format!("{} / {:.1}", c.printed_deg, c.computed_deg);
                    if c.disagrees {
                        let _ = write!(out, " **{cell}** |");
                        bad.push(format!(
                            "beta {} at V/C {}: printed {}, eq. 13 gives {:.2}",
                            r.beta_deg, c.v_over_c, c.printed_deg, c.computed_deg
                        ));
                    } else {
                        let _ = write!(out, " {cell} |");
                    }
                }
                out.push('\n');
            }
            let _ = writeln!(out, "\n{} disagreement(s): {}", bad.len(), bad.join("; "));
        }
    }
    out
}

fn runs(format: TableFormat) -> Result<String, Failure> {
    let mut out = String::new();
    if format == TableFormat::Csv {
        out.push_str("run,case,printed_x,printed_y,printed_alrot_deg,printed_radial_error,x,y,alrot_deg,radial_error\n");
    } else {
        out.push_str(
            "Runs #1 and #2 of chapter 5. Their tracks (Figures 11 and 14) are not in the \
             text: these use ASSUMED straight tracks built from the prose, so the printed \
             values are not expected to be reproduced.\n\n\
             | run | case | printed x | printed y | printed ALROT | printed radial | x | y | ALROT | radial |\n\
             |---|---|---|---|---|---|---|---|---|---|\n",
        );
    }
    for run in [paper::run1(), paper::run2()] {
        for c in paper::locate_run(&run).data_err()? {
            let sep = if format == TableFormat::Csv {
                ","
            } else {
                " | "
            };
            let cells = [
                run.name.to_string(),
                c.printed.label.to_string(),
                format!("{:.2}", c.printed.printed_x),
                format!("{:.2}", c.printed.printed_y),
                format!("{:.2}", c.printed.printed_alrot_deg),
                format!("{:.2}", c.printed.printed_radial_error),
                format!("{:.2}", c.x),
                format!("{:.2}", c.y),
                format!("{:.2}", c.bias_deg),
                format!("{:.2}", c.radial_error),
            ];
            if format == TableFormat::Csv {
                let _ = writeln!(out, "{}", cells.join(sep));
            } else {
                let _ = writeln!(out, "| {} |", cells.join(sep));
            }
        }
    }
    Ok(out)
}
