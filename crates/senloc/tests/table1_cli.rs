//! `senloc paper table1` and `senloc bench table1` end to end: output, files, exit codes.

use std::process::{Command, Output};

fn senloc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_senloc"))
        .args(args)
        .output()
        .expect("run senloc")
}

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
        "## Notes",
        "## Summary",
        "mean ± sd over 2 trials",
    ] {
        assert!(md.contains(want), "missing {want:?}");
    }
    // 58 runs in each of the four tables.
    assert_eq!(md.lines().filter(|l| l.starts_with("| 58 |")).count(), 4);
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
    // 43 deterministic runs once, 15 Monte Carlo runs twice, under four conditions.
    assert!(s.contains("292 simulated trials"), "{s}");
    assert!(s.contains("trials/s"), "{s}");
}
