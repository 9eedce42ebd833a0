//! `senloc paper`: the 1975 report's figures, runs and Table 1, computed beside the printed
//! values.

use crate::exit::{DataContext, Failure, OtherContext};
use clap::{Subcommand, ValueEnum};
use senloc_sim::paper;
use senloc_sim::table1::{self, Table1Result};
use std::fmt::Write;
use std::path::{Path, PathBuf};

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
        /// Also draw Figures 12, 13 and 15 (the bearing lines) into this folder, PNG and SVG.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Table 1 (appendix A): all 58 runs under the four conditions, the printed value,
    /// the 1975 locator and maximum likelihood in every cell; noise and bins runs are
    /// Monte Carlo means and spreads. With --out, also Figures 16-22 (data and plots).
    Table1 {
        /// Trials of each Monte Carlo cell (the noise and bins runs).
        #[arg(long, default_value_t = 50)]
        trials: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_enum, default_value_t = TableFormat::Md)]
        format: TableFormat,
        /// Write table1.md, table1.csv, fig16.csv .. fig22.csv and the Figures 16-22 as
        /// PNG and SVG (one per column group) into this folder.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

pub fn run(a: &PaperArgs) -> Result<(), Failure> {
    let text = match &a.what {
        PaperCommand::Fig4 { format } => fig4(*format),
        PaperCommand::Runs { format, out } => {
            if let Some(dir) = out {
                let files = super::paper_figures::runs_figures(dir)?;
                eprintln!(
                    "senloc: wrote {} figure files to {}",
                    files.len(),
                    dir.display()
                );
            }
            runs(*format)?
        }
        PaperCommand::Table1 {
            trials,
            seed,
            format,
            out,
        } => {
            let res = run_table1(*trials, *seed)?;
            if let Some(dir) = out {
                write_table1(&res, dir)?;
                let files = super::paper_figures::table1_figures(&res, dir)?;
                eprintln!(
                    "senloc: wrote {} figure files to {}",
                    files.len(),
                    dir.display()
                );
            }
            match format {
                TableFormat::Md => table1::to_markdown(&res),
                TableFormat::Csv => table1::to_csv(&res),
            }
        }
    };
    super::emit(text.as_bytes(), None)
}

/// Runs Table 1 with a progress bar on a terminal (none when standard error is piped); a
/// bad trial count is bad usage (exit 2).
pub(crate) fn run_table1(trials: usize, seed: u64) -> Result<Table1Result, Failure> {
    let pb = super::bench::progress(table1::total_trials(trials), "table 1");
    let tick = || pb.inc(1);
    let res = table1::run_table1(trials, seed, &tick).data_err();
    pb.finish_and_clear();
    res
}

/// Writes table1.md, table1.csv and the figure CSVs into `dir` (created if missing).
fn write_table1(res: &Table1Result, dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).other_ctx(format!("creating {}", dir.display()))?;
    let mut files = vec![
        ("table1.md".to_string(), table1::to_markdown(res)),
        ("table1.csv".to_string(), table1::to_csv(res)),
    ];
    for &(fig, _, _) in &table1::FIGURES {
        if let Some(text) = table1::figure_csv(res, fig) {
            files.push((format!("fig{fig}.csv"), text));
        }
    }
    for (name, text) in files {
        let path = dir.join(&name);
        std::fs::write(&path, text).other_ctx(format!("writing {}", path.display()))?;
    }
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
