//! The one output rule as a user meets it: `--output` through a symbolic link, onto a
//! FIFO, onto a device node the test makes (root only; CI runs as root), onto
//! `/dev/stdout`, and onto an input through a link.

use crate::util::{examples, s, senloc, stderr};

use std::io::Read;
use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::Command;

/// Simulates the appendix A field into a fresh folder.
fn field() -> tempfile::TempDir {
    crate::util::simulated("appendix-a.toml", 5, &[])
}

fn locate_to(dir: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let reports = dir.join("reports.csv");
    let track = dir.join("track.csv");
    let mut a = vec![
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--format",
        "json",
        "--output",
        s(out),
    ];
    a.extend_from_slice(extra);
    senloc(&a)
}

fn is_results(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text).is_ok_and(|v| v["sensors"].is_array())
}

#[test]
fn output_through_a_symlink_replaces_its_target_and_keeps_the_link() {
    let d = field();
    let target = d.path().join("kept.json");
    std::fs::write(&target, "old").unwrap();
    let link = d.path().join("link.json");
    std::os::unix::fs::symlink("kept.json", &link).unwrap();
    let o = locate_to(d.path(), &link, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(is_results(&std::fs::read_to_string(&target).unwrap()));
}

#[test]
fn output_onto_an_input_through_a_link_is_refused_and_the_input_kept() {
    let d = field();
    let reports = d.path().join("reports.csv");
    let before = std::fs::read(&reports).unwrap();
    let link = d.path().join("out.json");
    std::os::unix::fs::symlink("reports.csv", &link).unwrap();
    let o = locate_to(d.path(), &link, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("never writes over an input"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&reports).unwrap(), before);
}

#[test]
fn output_onto_a_fifo_streams_into_it_and_the_fifo_stays() {
    let d = field();
    let fifo = d.path().join("results.pipe");
    let made = Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()));
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut got = String::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_string(&mut got)
                .unwrap();
            got
        })
    };
    let o = locate_to(d.path(), &fifo, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(is_results(&reader.join().unwrap()));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
}

#[test]
fn output_to_dev_stdout_reaches_the_pipe_and_the_file_behind_it() {
    let d = field();
    let reports = d.path().join("reports.csv");
    let track = d.path().join("track.csv");
    let args = [
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--format",
        "json",
        "--output",
        "/dev/stdout",
    ];
    // Standard output a pipe.
    let o = senloc(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(is_results(&String::from_utf8_lossy(&o.stdout)));
    // Standard output a file the shell holds: the results land where its redirection
    // puts them, between what the shell writes before and after, as any command's output
    // would (`>>` appends, a group shares one offset).
    let bin = env!("CARGO_BIN_EXE_senloc");
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let run = quoted.join(" ");
    let log = d.path().join("log.txt");
    std::fs::write(&log, "earlier line\n").unwrap();
    let script = format!(
        "{{ echo HEAD; '{bin}' {run}; echo TAIL; }} >> '{}'",
        log.display()
    );
    let status = Command::new("sh").arg("-c").arg(&script).status().unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(&log).unwrap();
    let body = text
        .strip_prefix("earlier line\nHEAD\n")
        .and_then(|t| t.strip_suffix("TAIL\n"))
        .unwrap_or_else(|| panic!("not in order: {text}"));
    assert!(is_results(body), "{body}");
}

#[test]
fn output_onto_a_device_node_leaves_the_node() {
    let d = field();
    let null = d.path().join("null");
    let probe = d.path().join("probe");
    std::fs::write(&probe, "").unwrap();
    let root = {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(&probe).unwrap().uid() == 0
    };
    if !root {
        eprintln!("not root: no private device node here (CI runs as root)");
        return;
    }
    let made = Command::new("mknod")
        .arg(&null)
        .args(["c", "1", "3"])
        .status();
    assert!(made.is_ok_and(|s| s.success()));
    let residuals = d.path().join("null-link");
    std::os::unix::fs::symlink(&null, &residuals).unwrap();
    let o = locate_to(d.path(), &null, &["--residuals", s(&residuals)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = std::fs::symlink_metadata(&null).unwrap().file_type();
    assert!(t.is_char_device(), "the node was replaced: {t:?}");
    // A device that cannot take the bytes is an internal error (1), said, and stays.
    let full = d.path().join("full");
    let made = Command::new("mknod")
        .arg(&full)
        .args(["c", "1", "7"])
        .status();
    assert!(made.is_ok_and(|s| s.success()));
    let o = locate_to(d.path(), &full, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("full"), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&full)
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn simulate_writes_its_files_through_links_in_its_folder() {
    let d = tempfile::tempdir().unwrap();
    let elsewhere = d.path().join("elsewhere.csv");
    std::fs::write(&elsewhere, "old").unwrap();
    let out = d.path().join("field");
    std::fs::create_dir(&out).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("reports.csv")).unwrap();
    let o = senloc(&[
        "simulate",
        s(&examples().join("appendix-a.toml")),
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(out.join("reports.csv"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&elsewhere)
            .unwrap()
            .starts_with("sensor,")
    );
}

#[test]
fn simulate_never_writes_over_its_own_scenario() {
    let d = tempfile::tempdir().unwrap();
    let scenario = d.path().join("truth.csv");
    std::fs::copy(examples().join("appendix-a.toml"), &scenario).unwrap();
    let before = std::fs::read(&scenario).unwrap();
    let o = senloc(&["simulate", s(&scenario), "--out", s(d.path())]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("never writes over an input"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&scenario).unwrap(), before);
    assert_eq!(
        std::fs::read_dir(d.path()).unwrap().count(),
        1,
        "nothing written"
    );
}

#[test]
fn two_outputs_one_through_a_link_not_made_yet_are_refused() {
    let d = field();
    let link = d.path().join("al.json");
    std::os::unix::fs::symlink("a.json", &link).unwrap();
    let a = d.path().join("a.json");
    let o = locate_to(d.path(), &a, &["--residuals", s(&link)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("each output needs its own file"),
        "{}",
        stderr(&o)
    );
    assert!(!a.exists());
    // A plot folder whose field.svg links to the results file.
    let pd = d.path().join("pd");
    std::fs::create_dir(&pd).unwrap();
    std::os::unix::fs::symlink("../o.json", pd.join("field.svg")).unwrap();
    let out = d.path().join("o.json");
    let o = locate_to(d.path(), &out, &["--plot", s(&pd)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn outputs_that_cannot_be_written_exit_2_before_anything_is_written() {
    let d = field();
    let ok = d.path().join("ok.json");
    let afile = d.path().join("reports.csv");
    let trailing = format!("{}/x.json/", d.path().display());
    for (bad, says) in [
        (d.path().join("nodir/r.csv"), "does not exist"),
        (d.path().to_path_buf(), "is a folder"),
        (afile.join("r.csv"), "not a folder"),
        (Path::new(&trailing).to_path_buf(), "names a folder"),
    ] {
        let o = locate_to(d.path(), &ok, &["--residuals", s(&bad)]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: {}",
            bad.display(),
            stderr(&o)
        );
        assert!(
            stderr(&o).contains(says),
            "{}: {}",
            bad.display(),
            stderr(&o)
        );
        assert!(!ok.exists(), "nothing is written");
    }
    let o = locate_to(d.path(), &ok, &["--plot", s(&afile.join("sub"))]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!ok.exists());
}

#[test]
fn a_closed_standard_error_changes_no_exit_code() {
    // A reader of standard error gone before senloc says anything: the run still ends
    // with its own code (3 here: one sensor is left with too few reports), not a panic.
    let d = field();
    let reports = d.path().join("reports.csv");
    let text = std::fs::read_to_string(&reports).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let keep = lines.len() - 1;
    lines.retain(|l| !l.starts_with("DR1000") || l.contains("sensor"));
    lines.truncate(keep);
    let cut = format!("{}\nDR1000,T1,60,10,1\n", lines.join("\n"));
    std::fs::write(&reports, cut).unwrap();
    let (r, w) = std::io::pipe().unwrap();
    drop(r);
    let out = d.path().join("out.json");
    let status = Command::new(env!("CARGO_BIN_EXE_senloc"))
        .args([
            "locate",
            "--reports",
            s(&reports),
            "--track",
            s(&d.path().join("track.csv")),
            "--format",
            "json",
            "--output",
            s(&out),
        ])
        .stderr(w)
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(3));
    assert!(is_results(&std::fs::read_to_string(&out).unwrap()));
}
