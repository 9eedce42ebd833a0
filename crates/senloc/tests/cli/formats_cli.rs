//! Formats, messages and limits where a user meets them: every count of bench, simulate,
//! locate refused in words (no panic, no huge allocation), simulate refusing what locate
//! would refuse, CSV text escaped against formulas yet read back, control characters in
//! ids escaped in KML, JSON and the terminal table, time zones by RFC 3339, bad HDOPs named.

use crate::util::{root, s, senloc, stderr};

use std::path::Path;
use std::process::Output;

/// Each run must end in a usage or data error (exit 2) in words, never a panic (101), an
/// abort (134) or an allocation it cannot make.
fn refused(args: &[&str]) -> String {
    let o = senloc(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(
        !e.contains("panicked") && !e.contains("memory allocation"),
        "{args:?}: {e}"
    );
    e
}

#[test]
fn every_count_of_bench_is_capped_in_words() {
    const HUGE: &str = "18446744073709551615";
    for (args, says) in [
        (
            vec!["bench", "accuracy", "--trials", "10000000000"],
            "1..=1000000",
        ),
        (vec!["bench", "accuracy", "--trials", HUGE], "1..=1000000"),
        (vec!["bench", "accuracy", "--trials", "0"], "1..=1000000"),
        (vec!["bench", "table1", "--trials", HUGE], "at most 100000"),
        (vec!["bench", "plan", "--repeat", HUGE], "1 to 1000 runs"),
        (
            vec!["bench", "plan", "--points", HUGE],
            "1 to 10000000 points",
        ),
        (
            vec!["bench", "locate", "--sensors", HUGE],
            "1 to 1,000,000 sensors",
        ),
        (vec!["bench", "locate", "--reports", HUGE], "3 to 10,000"),
        (vec!["bench", "locate", "--repeat", HUGE], "1 to 1000 runs"),
    ] {
        let e = refused(&args);
        assert!(e.contains(says), "{args:?}: {e}");
    }
}

#[test]
fn every_count_of_locate_is_capped_in_words() {
    let d = field();
    let r = d.path().join("reports.csv");
    for (args, says) in [
        (
            vec!["--method", "classic", "--passes", "18446744073709551615"],
            "at most 1000",
        ),
        (vec!["--method", "classic", "--passes", "0"], "at least 2"),
        (vec!["--bins", "4294967296"], "0..=4294967295"),
        (vec!["--bins", "0"], "at least 1 bin"),
    ] {
        let o = locate_flat(d.path(), &r, &args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(says) && !e.contains("panicked"), "{args:?}: {e}");
    }
}

/// The appendix A field simulated, flat and on the earth, in a fresh folder.
fn field() -> tempfile::TempDir {
    crate::util::simulated("appendix-a.toml", 3, &["--geodetic", "45.07,7.68"])
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

fn locate_flat(d: &Path, reports: &Path, extra: &[&str]) -> Output {
    let track = d.join("track.csv");
    let mut a = vec![
        "locate",
        "--reports",
        s(reports),
        "--track",
        s(&track),
        "--temperature",
        "15",
    ];
    a.extend_from_slice(extra);
    senloc(&a)
}

#[test]
fn simulate_refuses_files_locate_would_refuse_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scenario = root().join("examples/appendix-a.toml");
    for (flag, value, why) in [
        ("--epoch", "9999-12-31T23:59:59Z", "outside the years"),
        ("--ground-alt", "1e300", "outside -1000 to 100000 m"),
    ] {
        let e = refused(&[
            "simulate",
            s(&scenario),
            "--out",
            s(&out),
            "--geodetic",
            "45.07,7.68",
            flag,
            value,
        ]);
        assert!(
            e.contains(&format!("senloc: {flag} ")) && e.contains(why),
            "{e}"
        );
        assert!(!out.exists(), "{flag} {value}: something was written");
    }
}

#[test]
fn time_zones_follow_rfc_3339() {
    let d = field();
    // The reports' times without their Z: a zone must be given.
    let utc = read(&d.path().join("reports-utc.csv"));
    let bare = d.path().join("bare.csv");
    std::fs::write(&bare, utc.replace("Z,", ",")).unwrap();
    let gpx = d.path().join("track.gpx");
    let run = |zone: &str| {
        senloc(&[
            "locate",
            "--reports",
            s(&bare),
            "--track",
            s(&gpx),
            "--temperature",
            "15",
            "--time-zone",
            zone,
        ])
    };
    assert_eq!(
        run("+00:00").status.code(),
        Some(0),
        "{}",
        stderr(&run("+00:00"))
    );
    for bad in [
        "+-1:00", "-+1:00", "+-0:30", "+24:00", "+01:60", "+0100", "+1:00",
    ] {
        let e = refused(&[
            "locate",
            "--reports",
            s(&bare),
            "--track",
            s(&gpx),
            "--time-zone",
            bad,
        ]);
        assert!(
            e.contains("--time-zone") && e.contains("is no UTC offset"),
            "{bad}: {e}"
        );
    }
    // RFC 3339's largest offsets are offsets (the times then miss the track: not a usage
    // error).
    for good in ["+23:59", "-23:59"] {
        let e = stderr(&run(good));
        assert!(
            !e.contains("is no UTC offset") && !e.contains("--time-zone"),
            "{good}: {e}"
        );
    }
    // The same rule inside the times, named at its line and field.
    let lines: Vec<&str> = utc.lines().collect();
    let mut text = lines.clone();
    let bad_row = lines[5].replacen("Z,", "+-1:00,", 1);
    text[5] = &bad_row;
    let bad = d.path().join("bad-offset.csv");
    std::fs::write(&bad, text.join("\n")).unwrap();
    let e = refused(&["locate", "--reports", s(&bad), "--track", s(&gpx)]);
    assert!(
        e.contains("bad-offset.csv:6") && e.contains("field 'time'"),
        "{e}"
    );
    assert!(e.contains("'+-1:00' is no UTC offset"), "{e}");
}

#[test]
fn bad_hdops_are_named_by_file_line_and_field() {
    let d = field();
    let gpx = read(&d.path().join("track.gpx"));
    let reports = d.path().join("reports-utc.csv");
    for h in ["0", "-1", "1e6", "NaN", "abc"] {
        // The tenth point's HDOP, on a line of its own.
        let at = gpx.match_indices("<trkpt").nth(9).unwrap().0;
        let end = at + gpx[at..].find("</trkpt>").unwrap();
        let text = format!("{}\n<hdop>{h}</hdop>{}", &gpx[..end], &gpx[end..]);
        let line = text[..end].lines().count() + 1;
        let p = d.path().join("hdop.gpx");
        std::fs::write(&p, &text).unwrap();
        let e = refused(&[
            "locate",
            "--reports",
            s(&reports),
            "--track",
            s(&p),
            "--track-sigma",
            "hdop",
        ]);
        assert!(e.contains(&format!("hdop.gpx:{line}")), "{h}: {e}");
        assert!(
            e.contains("field 'hdop'") && e.contains(&format!("HDOP '{h}'")),
            "{h}: {e}"
        );
        assert!(!e.contains("no HDOP in its fixes"), "{h}: {e}");
    }
}

#[test]
fn skipped_reports_are_counted_against_their_sensors() {
    let d = field();
    // The flat track cut to its first half: the later reports of every sensor fall after
    // its end.
    let track = read(&d.path().join("track.csv"));
    let keep = track.lines().count() / 2;
    let cut: Vec<&str> = track.lines().take(keep).collect();
    std::fs::write(d.path().join("track.csv"), cut.join("\n") + "\n").unwrap();
    let o = locate_flat(
        d.path(),
        &d.path().join("reports.csv"),
        &["--format", "json"],
    );
    let e = stderr(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let all: Vec<&serde_json::Value> = j["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .chain(j["failed"].as_array().unwrap())
        .collect();
    let skipped: u64 = all.iter().map(|s| s["n_skipped"].as_u64().unwrap()).sum();
    let with_skips = all
        .iter()
        .filter(|s| s["n_skipped"].as_u64().unwrap() > 0)
        .count();
    assert!(skipped > 3 && with_skips > 1, "{e}");
    assert!(e.contains(&format!("skipped {skipped} report(s)")), "{e}");
    // Each reason: its reports, then the sensors they came from, never more sensors than
    // there are.
    let reasons: Vec<&str> = e
        .lines()
        .filter(|l| l.contains(" report(s), from "))
        .collect();
    assert!(!reasons.is_empty(), "{e}");
    for l in reasons {
        let n: usize = l.split_whitespace().nth(1).unwrap().parse().unwrap();
        let k: usize = l
            .split(", from ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(k >= 1 && k <= with_skips && n >= k, "{l}");
    }
}

#[test]
fn too_few_reports_for_the_clock_counts_the_unknowns() {
    let d = field();
    let reports = read(&d.path().join("reports.csv"));
    // DR100 keeps three reports; the others all theirs.
    let mut n = 0;
    let kept: Vec<&str> = reports
        .lines()
        .filter(|l| {
            if l.starts_with("DR100,") {
                n += 1;
                n <= 3
            } else {
                true
            }
        })
        .collect();
    let p = d.path().join("three.csv");
    std::fs::write(&p, kept.join("\n") + "\n").unwrap();
    let o = locate_flat(d.path(), &p, &["--estimate", "clock", "--format", "json"]);
    let e = stderr(&o);
    assert!(
        e.contains("3 usable reports, at least 4 are needed (x, y, the bias and the clock offset: 4 unknowns)"),
        "{e}"
    );
    let o = locate_flat(
        d.path(),
        &p,
        &["--estimate", "clock", "--bias", "0", "--format", "json"],
    );
    let e = stderr(&o);
    assert!(!e.contains("at least 4 are needed"), "{e}");
}

#[test]
fn the_sensor_height_has_one_limit_said_with_its_range() {
    let d = field();
    let r = d.path().join("reports.csv");
    for h in ["10001", "-20000", "1e300"] {
        let o = locate_flat(d.path(), &r, &["--sensor-height", h]);
        assert_eq!(o.status.code(), Some(2), "{h}");
        let e = stderr(&o);
        assert!(
            e.contains("--sensor-height") && e.contains("expected -10000 to 10000 m"),
            "{h}: {e}"
        );
    }
    let o = locate_flat(
        d.path(),
        &r,
        &["--sensor-height", "-10000", "--format", "json"],
    );
    assert_ne!(o.status.code(), Some(2), "{}", stderr(&o));
    let help = String::from_utf8_lossy(&senloc(&["locate", "--help"]).stdout).into_owned();
    assert!(help.contains("-10000 to 10000"), "{help}");
    assert!(!help.contains("100000 to 100000"), "{help}");
}

/// The appendix A reports with sensor ids a spreadsheet would run, and one that holds
/// control characters (an ANSI colour escape), and a bad row to be rejected.
fn hostile_reports(d: &Path) -> std::path::PathBuf {
    let text = read(&d.join("reports.csv"))
        .replace("DR1000,", "A\u{1}\u{1b}[31mB,")
        .replace("DR100,", "=HYPERLINK(1),")
        .replace("DR500,", "-500,");
    let p = d.join("hostile.csv");
    std::fs::write(&p, format!("{text}=2+3,T1,abc,10,1\n")).unwrap();
    p
}

const CONTROL_ID: &str = "A\u{1}\u{1b}[31mB";

#[test]
fn csv_files_quote_formula_ids_and_read_back() {
    let d = field();
    let p = hostile_reports(d.path());
    let res = d.path().join("residuals.csv");
    let rej = d.path().join("rejects.csv");
    let o = locate_flat(
        d.path(),
        &p,
        &[
            "--format",
            "csv",
            "--skip-bad-rows",
            "--rejects",
            s(&rej),
            "--residuals",
            s(&res),
        ],
    );
    let csv = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        csv.contains("\n'=HYPERLINK(1),") && csv.contains("\n'-500,"),
        "{csv}"
    );
    let res = read(&res);
    assert!(
        res.contains("\n'=HYPERLINK(1),T1,") && res.contains("\n'-500,T1,"),
        "{res}"
    );
    // Numbers are never quoted: a negative residual is a number.
    assert!(
        res.contains(",-0.") || res.contains(",-1") || res.contains(",-2"),
        "{res}"
    );
    let rej = read(&rej);
    assert!(rej.contains("\"'=2+3,T1,abc,10,1\""), "{rej}");
    // What senloc writes, senloc reads back: the truth of these ids, written and read.
    let truth = d.path().join("truth-hostile.csv");
    std::fs::write(
        &truth,
        read(&d.path().join("truth.csv"))
            .replace("DR1000,", "A,")
            .replace("DR100,", "'=HYPERLINK(1),")
            .replace("DR500,", "'-500,"),
    )
    .unwrap();
    let o = senloc(&[
        "crlb",
        "--reports",
        s(&p),
        "--track",
        s(&d.path().join("track.csv")),
        "--truth",
        s(&truth),
        "--sigma",
        "0.5",
        "--skip-bad-rows",
    ]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        out.contains("\"=HYPERLINK(1)\"") && out.contains("\"-500\""),
        "{}{out}",
        stderr(&o)
    ); // crlb's CSV, written by hand, by the same rule.
    let o = senloc(&[
        "crlb",
        "--reports",
        s(&p),
        "--track",
        s(&d.path().join("track.csv")),
        "--truth",
        s(&truth),
        "--sigma",
        "0.5",
        "--skip-bad-rows",
        "--format",
        "csv",
    ]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        out.contains("\n'=HYPERLINK(1),") && out.contains("\n'-500,"),
        "{}{out}",
        stderr(&o)
    );
}

#[test]
fn control_characters_in_ids_are_escaped_in_kml_json_and_the_table() {
    let d = field();
    let p = hostile_reports(d.path());
    let run = |format: &str| {
        let o = locate_flat(
            d.path(),
            &p,
            &[
                "--format",
                format,
                "--skip-bad-rows",
                "--origin",
                "45.07,7.68",
            ],
        );
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{format}: {}",
            stderr(&o)
        );
        o.stdout
    };
    let raw_controls = |b: &[u8]| {
        b.iter()
            .filter(|c| c.is_ascii_control() && !matches!(c, b'\n' | b'\r' | b'\t'))
            .count()
    };
    // KML: well-formed XML 1.0, the id shown with its escapes.
    let kml = run("kml");
    assert_eq!(raw_controls(&kml), 0);
    let kml = String::from_utf8(kml).unwrap();
    assert!(kml.contains("A\\u{1}\\u{1b}[31mB"), "{kml}");
    // JSON: escaped by serde, and read back exactly.
    let json = run("json");
    assert_eq!(raw_controls(&json), 0);
    let j: serde_json::Value = serde_json::from_slice(&json).unwrap();
    let ids: Vec<&str> = j["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap())
        .collect();
    assert!(ids.contains(&CONTROL_ID), "{ids:?}");
    // The terminal table: shown, never sent.
    // Nor do the messages on standard error send them.
    let o = locate_flat(d.path(), &p, &["--format", "json", "--skip-bad-rows"]);
    assert_eq!(raw_controls(&o.stderr), 0, "{}", stderr(&o));
    let table = run("table");
    assert_eq!(raw_controls(&table), 0);
    let table = String::from_utf8(table).unwrap();
    assert!(table.contains("A\\u{1}\\u{1b}[31mB"), "{table}");
}

#[test]
fn locate_calls_a_k1_the_residuals_contradict_unreliable() {
    let dir = tempfile::tempdir().unwrap();
    let text = read(&root().join("examples/appendix-a.toml"))
        .replace("k = 0.0 ", "k = 0.0005 ")
        .replace("sn_cpa = 1.0", "sn_cpa = 4.0")
        .replace("write_snr = false", "write_snr = true");
    let sc = dir.path().join("snr.toml");
    std::fs::write(&sc, text).unwrap();
    let o = senloc(&["simulate", s(&sc), "--seed", "5", "--out", s(dir.path())]);
    assert!(o.status.success(), "{}", stderr(&o));
    // K1 = XK sqrt(SNCPA) = 0.001 rad, as simulate says.
    let k1 = 0.001f64.to_degrees();
    assert!(stderr(&o).contains("--k1 0.0572958"), "{}", stderr(&o));
    let truth = senloc_io_truth(&dir.path().join("truth.csv"));
    let run = |k: f64| {
        let k = k.to_string();
        let o = locate_flat(
            dir.path(),
            &dir.path().join("reports.csv"),
            &["--k1", &k, "--format", "json"],
        );
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (o, j)
    };
    // The right K1: located, and the 95% ellipses hold the truth.
    let (o, j) = run(k1);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for s in j["sensors"].as_array().unwrap() {
        assert_eq!(s["status"], "located", "{s}");
        let (x, y) = truth[s["id"].as_str().unwrap()];
        let err = (s["x"].as_f64().unwrap() - x).hypot(s["y"].as_f64().unwrap() - y);
        assert!(
            err < s["ellipse95"]["semi_major_m"].as_f64().unwrap(),
            "{err} m: {s}"
        );
    }
    // 100 times too small: every sensor unreliable, with the reason and the hint.
    let (o, j) = run(k1 / 100.0);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    for s in j["sensors"].as_array().unwrap() {
        assert_eq!(s["status"], "unreliable", "{s}");
        let why = s["status_reasons"].to_string();
        assert!(
            why.contains("the residuals contradict the bearing noise given"),
            "{why}"
        );
        assert!(why.contains("leaving out --sigma and --k1"), "{why}");
    }
    assert!(e.contains("3 are unreliable"), "{e}");
}

/// A truth CSV's positions by sensor (the simulator's, x and y in metres).
fn senloc_io_truth(p: &Path) -> std::collections::HashMap<String, (f64, f64)> {
    read(p)
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                (f[1].parse().unwrap(), f[2].parse().unwrap()),
            )
        })
        .collect()
}
