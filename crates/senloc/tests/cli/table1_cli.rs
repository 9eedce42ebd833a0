//! `senloc paper table1`, `senloc paper runs` and `senloc bench table1` end to end: output,
//! files, exit codes.

use crate::util::senloc;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn table1_markdown_has_every_condition_and_the_notes() {
    let o = senloc(&["paper", "table1", "--trials", "2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let md = text(&o.stdout);
    for want in [
        "# Table 1",
        "## Bias calculated 1 target",
        "## Bias set 1 target",
        "## Bias calculated 2 targets",
        "## Bias set 2 targets",
        "## Bias set 1 target: ml with --trust-bias",
        "## Bias set 2 targets: ml with --trust-bias",
        "## Score",
        "**One target (the headline): ",
        "to the printed digit",
        "bias overruled",
        "239 (doubt: 23.9?)",
        "SPL's iteration does not settle",
        "## Notes",
        "## Summary",
        "mean ± sd over 2 trials",
    ] {
        assert!(md.contains(want), "missing {want:?}");
    }
    // 58 runs in each of the four tables and the two --trust-bias ones.
    assert_eq!(md.lines().filter(|l| l.starts_with("| 58 |")).count(), 6);
    // Piped standard error: no progress bar, nothing at all.
    assert!(o.stderr.is_empty(), "{}", text(&o.stderr));
}

#[test]
fn table1_csv_and_out_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t1");
    let o = senloc(&[
        "paper",
        "table1",
        "--trials",
        "2",
        "--seed",
        "4",
        "--format",
        "csv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let csv = text(&o.stdout);
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("run,error_type,printed_amount,amount,")
    );
    assert_eq!(lines.count(), 58 * 12);
    // The columns of earlier versions come first, unchanged; the new ones follow.
    assert!(csv.lines().next().unwrap().starts_with(
        "run,error_type,printed_amount,amount,bins,condition,bias,targets,distance,trials,\
         printed,classic,classic_sd,classic_failed,ml,ml_sd,ml_failed,ml_over_classic,\
         test_pairs,p_ml_worse,p_ml_better,verdict,printed_percentile,rule,agrees,note,\
         printed_text,"
    ));
    // The file is what was printed.
    assert_eq!(
        std::fs::read_to_string(out.join("table1.csv")).unwrap(),
        csv
    );
    assert!(
        std::fs::read_to_string(out.join("table1.md"))
            .unwrap()
            .starts_with("# Table 1")
    );
    for fig in 16..=22 {
        let f = std::fs::read_to_string(out.join(format!("fig{fig}.csv"))).unwrap();
        assert!(
            f.starts_with(
                "figure,error_type,amount,condition,distance,printed,classic,ml,classic_sd,ml_sd\n"
            ),
            "fig{fig}"
        );
        assert!(f.lines().skip(1).all(|l| l.starts_with(&format!("{fig},"))));
    }
}

#[test]
fn bad_trial_counts_exit_2() {
    let o = senloc(&["paper", "table1", "--trials", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("--trials 0"),
        "{}",
        text(&o.stderr)
    );
    let o = senloc(&["paper", "table1", "--trials", "many"]);
    assert_eq!(o.status.code(), Some(2));
    let o = senloc(&["paper", "table1", "--trials", "100000000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("at most 100000"),
        "{}",
        text(&o.stderr)
    );
    let o = senloc(&["bench", "table1", "--trials", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
}

#[test]
fn bench_table1_reports_its_speed() {
    let o = senloc(&["bench", "table1", "--trials", "2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    // 50 runs without noise once, 15 Monte Carlo runs (7 of them also among the 50) twice,
    // under four conditions.
    assert!(s.contains("320 simulated trials"), "{s}");
    assert!(s.contains("to the printed digit"), "{s}");
    assert!(s.contains("trials/s"), "{s}");
}

#[test]
fn paper_runs_shows_the_recovered_tracks_beside_the_printed_results() {
    let o = senloc(&["paper", "runs"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let md = text(&o.stdout);
    for want in [
        "## Run #1",
        "## Run #2",
        "Recovered track: course 289.2",
        "least squares on the wrapped bearing residuals",
        "exact propagation delay",
        "What the reports imply:",
        "| rotational bias set -25 degrees | -3.74 | 103.15 | -25.00 | 4.89 |",
        "implies a bias of -5.79 degrees",
    ] {
        assert!(md.contains(want), "missing {want:?} in\n{md}");
    }
    let o = senloc(&["paper", "runs", "--format", "csv"]);
    assert!(o.status.success());
    let csv = text(&o.stdout);
    assert!(csv.starts_with(
        "run,case,printed_x,printed_y,printed_alrot_deg,printed_radial_error,x,y,alrot_deg,\
         radial_error,"
    ));
    assert_eq!(csv.lines().count(), 1 + 5);
}
