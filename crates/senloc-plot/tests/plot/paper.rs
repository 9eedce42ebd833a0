//! The 1975 report's figures drawn from our runs (the `paper` feature): Figure 12 from
//! Run #1 as our SPL answer locates it, and Figures 16-22 of a Table 1 without rows.

use senloc_plot::paper::{run_figure, table1_figures};
use senloc_sim::paper::{locate_run, run1};
use senloc_sim::table1::Table1Result;

use crate::util::{out_dir, png_size, svg, texts};

#[test]
fn figure_12_draws_every_report_of_run_1() {
    let (_keep, dir) = out_dir();
    let run = run1();
    let outcomes = locate_run(&run).unwrap();
    let f = run_figure(12, &run, &outcomes[1], &dir).unwrap();
    assert_eq!(f.png, dir.join("fig12.png"));
    assert_eq!(png_size(&f.png).0, 1600);
    let t = texts(&svg(&f.svg)).join(" ");
    for want in [
        "Figure 12: simulated SPL lines",
        outcomes[1].printed.label,
        // Run #1 printed 25 reports.
        "sound left it (25)",
        "track RECOVERED",
        "ours (classic)",
    ] {
        assert!(t.contains(want), "no '{want}' in {t}");
    }
}

#[test]
fn table_1_figures_without_rows_say_so() {
    let (_keep, dir) = out_dir();
    let dir = dir.join("table1");
    let res = Table1Result {
        trials: 1,
        seed: 1,
        rows: Vec::new(),
    };
    let files = table1_figures(&res, &dir).unwrap();
    assert!(!files.is_empty() && files.len() % 2 == 0);
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
    {
        let t = texts(&svg(f));
        assert!(t.iter().any(|l| l == "no data to plot"), "{}", f.display());
        assert!(
            t.iter().any(|l| l.starts_with("Figure ")),
            "{}",
            f.display()
        );
    }
}
