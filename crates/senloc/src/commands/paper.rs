//! `senloc paper`: the 1975 report's figures, runs and Table 1, computed beside the printed
//! values.

use crate::exit::{DataContext, Failure, OtherContext};
use clap::{Subcommand, ValueEnum};
use senloc_sim::paper;
use senloc_sim::table1::{self, Table1Result};
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub(crate) struct PaperArgs {
    #[command(subcommand)]
    pub what: PaperCommand,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TableFormat {
    Md,
    Csv,
}

#[derive(Debug, Subcommand)]
pub(crate) enum PaperCommand {
    /// Figure 4: the bearing error due to the speed of sound (eq. 13), computed beside the
    /// printed values, with every disagreement marked.
    Fig4 {
        #[arg(long, value_enum, default_value_t = TableFormat::Md)]
        format: TableFormat,
    },
    /// Runs #1 and #2 of chapter 5 on straight tracks recovered from their printed reports,
    /// beside the printed results, with what the reports imply.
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

pub(crate) fn run(a: &PaperArgs) -> Result<(), Failure> {
    let text = match &a.what {
        PaperCommand::Fig4 { format } => fig4(*format),
        PaperCommand::Runs { format, out } => {
            if let Some(dir) = out {
                let files = runs_figures(dir)?;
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
                let files = senloc_plot::paper::table1_figures(&res, dir)
                    .other_ctx("drawing Figures 16-22")?;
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

/// Figures 12, 13 and 15, drawn by senloc-plot from our SPL answers: Run #1 with its bias
/// set to 0 and to -25 degrees, Run #2 with its bias set to 0 (printed cases 1, 2 and 1).
fn runs_figures(dir: &Path) -> Result<Vec<PathBuf>, Failure> {
    let figures = [
        (12, paper::run1(), 1),
        (13, paper::run1(), 2),
        (15, paper::run2(), 1),
    ];
    let mut files = Vec::new();
    for (fig, run, case) in figures {
        let outcomes = paper::locate_run(&run).data_err()?;
        let Some(o) = outcomes.get(case) else {
            continue;
        };
        let f = senloc_plot::paper::run_figure(fig, &run, o, dir)
            .other_ctx(format!("drawing Figure {fig}"))?;
        files.extend([f.png, f.svg]);
    }
    Ok(files)
}

/// Runs Table 1 with a progress bar on a terminal (none when standard error is piped); a
/// bad trial count is bad usage (exit 2).
pub(crate) fn run_table1(trials: usize, seed: u64) -> Result<Table1Result, Failure> {
    let pb = super::bench::progress(table1::total_trials(trials), "table 1");
    let tick = || pb.inc(1);
    let res = table1::run_table1(trials, seed, &tick).data_ctx(format!("--trials {trials}"));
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
        senloc_io::files::write_atomic(&path, text.as_bytes())
            .other_ctx(format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Figure 4 as a table of `printed / computed` cells, disagreements marked.
pub(crate) fn fig4(format: TableFormat) -> String {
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
    let csv = format == TableFormat::Csv;
    if csv {
        out.push_str(
            "run,case,printed_x,printed_y,printed_alrot_deg,printed_radial_error,x,y,alrot_deg,\
             radial_error,from_printed,west_x,west_y,west_alrot_deg,west_radial_error,\
             west_from_printed,track_course_deg,track_distance_m,track_speed,track_t_cpa,\
             track_rms_deg,bias_if_due_west_deg\n",
        );
    } else {
        let _ = write!(
            out,
            "# Runs #1 and #2 of chapter 5\n\n\
             Their tracks (Figures 11 and 14, with the stake times) are lost. A straight \
             constant-speed track is recovered from the printed reports themselves: the sensor \
             at its surveyed position, the bearings corrected by the bias the prose gives, the \
             speed the prose gives, and course, time of closest approach and distance from the \
             sensor fitted by least squares on the wrapped bearing residuals, each with the \
             exact propagation delay (sound at 15 C; the text gives no temperature). The fit \
             and the course trade against the bias one for one, so each case is also run on \
             the same track turned due west (the printed frame's). SPL: NPASS 5, M 4. A printed \
             point counts as reproduced where ours lies within {} m of it.\n",
            paper::REPRODUCED_WITHIN_M
        );
    }
    for run in [paper::run1(), paper::run2()] {
        let f = &run.fit;
        let sensor = (run.truth.x, run.truth.y);
        let west = f.due_west(sensor);
        let on_fit = paper::locate_run(&run).data_err()?;
        let on_west = paper::locate_run_on(&run, &west).data_err()?;
        if !csv {
            let _ = writeln!(
                out,
                "\n## {}\n\n\
                 Recovered track: course {:.1} ± {:.1} deg, {:.1} ± {:.1} m from the sensor, \
                 closest at t = {:.2} ± {:.2} s, {:.2} m/s (held), bias {:.0} deg (held); \
                 rms residual {:.2} deg, largest {:.1} deg, {} reports.\n\n\
                 | case | printed x | printed y | printed ALROT | printed radial | x | y | ALROT | radial | from printed | due west: x | y | ALROT | radial | from printed |\n\
                 |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
                run.name,
                f.course_deg,
                f.course_sd_deg,
                f.distance_m,
                f.distance_sd_m,
                f.t_cpa,
                f.t_cpa_sd,
                f.speed,
                f.bias_deg,
                f.rms_deg,
                f.max_abs_deg,
                f.n_reports
            );
        }
        for (a, w) in on_fit.iter().zip(&on_west) {
            let p = &a.printed;
            let mut cells = vec![
                format!("{:.2}", p.printed_x),
                format!("{:.2}", p.printed_y),
                format!("{:.2}", p.printed_alrot_deg),
                format!("{:.2}", p.printed_radial_error),
            ];
            for o in [a, w] {
                cells.extend([
                    format!("{:.2}", o.x),
                    format!("{:.2}", o.y),
                    format!("{:.2}", o.bias_deg),
                    format!("{:.2}", o.radial_error),
                    format!("{:.2}", o.from_printed),
                ]);
            }
            if csv {
                cells.extend([
                    format!("{:.4}", f.course_deg),
                    format!("{:.3}", f.distance_m),
                    format!("{:.4}", f.speed),
                    format!("{:.3}", f.t_cpa),
                    format!("{:.4}", f.rms_deg),
                    format!("{:.4}", f.bias_if_due_west_deg),
                ]);
                let _ = writeln!(out, "{},{},{}", run.name, p.label, cells.join(","));
            } else {
                let _ = writeln!(out, "| {} | {} |", p.label, cells.join(" | "));
            }
        }
        if !csv {
            out.push_str("\nWhat the reports imply:\n\n");
            for line in paper::findings(&run).data_err()? {
                let _ = writeln!(out, "- {line}");
            }
        }
    }
    Ok(out)
}
