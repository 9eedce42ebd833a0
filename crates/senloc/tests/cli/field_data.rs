//! Field data as it comes, end to end through the `senloc` binary: a GPS log that stops
//! before the last reports, a gap, bad rows, swapped coordinates, a sensor with too few
//! reports, wild bearings, the 1975 method's diagnostics, exit codes; and every field the
//! outputs write is documented in docs/output.md.

use crate::util::{json, root, s, senloc, stderr};

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Output;

/// The appendix A field simulated on the earth (GPX track, RFC 3339 reports), in a
/// fresh folder.
fn geodetic() -> tempfile::TempDir {
    crate::util::simulated(
        "appendix-a.toml",
        3,
        &["--geodetic", "45.07,7.68", "--ground-alt", "250"],
    )
}

/// The GPX with its last `cut` track points removed.
fn gpx_cut(text: &str, cut: usize) -> String {
    let starts: Vec<usize> = text.match_indices("<trkpt").map(|(i, _)| i).collect();
    let end_of_points = text.rfind("</trkpt>").unwrap() + "</trkpt>".len();
    let keep_to = starts[starts.len() - cut];
    format!("{}{}", &text[..keep_to], &text[end_of_points..])
}

#[test]
fn a_gps_log_that_stops_before_the_last_reports_skips_only_what_it_cannot_place() {
    let d = geodetic();
    let gpx = std::fs::read_to_string(d.path().join("track.gpx")).unwrap();
    // The truck's log stops 30 fixes (about 30 s) before the simulation's end: the last
    // reports arrive after the last fix, some emitted within the track, some not.
    let cut = d.path().join("cut.gpx");
    std::fs::write(&cut, gpx_cut(&gpx, 30)).unwrap();
    let reports = d.path().join("reports-utc.csv");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&cut),
        "--ground-alt",
        "250",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    let sensors = v["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), 3);
    let mut skipped_after = 0;
    for s in sensors {
        assert_eq!(s["status"], "located", "{s}");
        for g in s["skipped"].as_array().unwrap() {
            assert_eq!(g["reason"], "emitted_after_track", "{g}");
            skipped_after += g["count"].as_u64().unwrap();
        }
    }
    // Some reports were dropped, and the stderr summary says why.
    assert!(skipped_after > 0);
    assert!(
        stderr(&o).contains("emitted after the track's last fix"),
        "{}",
        stderr(&o)
    );
    // A report received after the last fix but emitted within the track is used: the far
    // sensor (1000 m) keeps reports received after the last fix.
    let last_fix = gpx_cut(&gpx, 30)
        .rsplit("<time>")
        .next()
        .unwrap()
        .split('<')
        .next()
        .unwrap()
        .to_string();
    let text = std::fs::read_to_string(&reports).unwrap();
    let late: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("DR1000,") && l.split(',').nth(2).unwrap() > last_fix.as_str())
        .collect();
    let dr1000 = sensors.iter().find(|s| s["id"] == "DR1000").unwrap();
    let skipped = dr1000["n_skipped"].as_u64().unwrap() as usize;
    assert!(
        late.len() > skipped,
        "DR1000 received {} reports after the last fix ({last_fix}) and all {skipped} skipped",
        late.len()
    );
}

#[test]
fn a_track_gap_skips_the_reports_emitted_in_it_with_a_warning_naming_it() {
    let d = geodetic();
    let gpx = std::fs::read_to_string(d.path().join("track.gpx")).unwrap();
    // Drop 20 fixes in the middle of the pass.
    let starts: Vec<usize> = gpx.match_indices("<trkpt").map(|(i, _)| i).collect();
    let gapped = format!("{}{}", &gpx[..starts[60]], &gpx[starts[80]..]);
    let p = d.path().join("gap.gpx");
    std::fs::write(&p, gapped).unwrap();
    let o = senloc(&[
        "locate",
        "--reports",
        s(&d.path().join("reports-utc.csv")),
        "--track",
        s(&p),
        "--ground-alt",
        "250",
        "--format",
        "json",
    ]);
    let e = stderr(&o);
    assert!(e.contains("has a gap of 21 s between fixes"), "{e}");
    let v = json(&o);
    let gap_skips: u64 = v["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["skipped"].as_array().unwrap().clone())
        .filter(|g| g["reason"] == "emitted_in_track_gap")
        .map(|g| g["count"].as_u64().unwrap())
        .sum();
    assert!(gap_skips > 0, "{v}");
    assert!(e.contains("emitted in a gap of 21 s between fixes"), "{e}");
}

#[test]
fn bad_rows_are_all_named_in_one_run_and_skipped_on_request() {
    let d = geodetic();
    let reports = std::fs::read_to_string(d.path().join("reports-utc.csv")).unwrap();
    let mut lines: Vec<String> = reports.lines().map(str::to_string).collect();
    lines.insert(20, "DR100,T1,2024-05-14T09:30:40Z,2 63,1".into());
    lines.insert(40, "# a comment the reader skips".into());
    lines.insert(60, "DR500,T1,2024-05-14T09:31:00Z,NaN,1".into());
    lines.insert(80, "a stray line".into());
    lines.insert(90, "DR1000,T1,2024-05-14T09:31:10Z,10,0".into());
    let messy = d.path().join("messy.csv");
    std::fs::write(&messy, lines.join("\n") + "\n").unwrap();
    let track = d.path().join("track.gpx");
    let base = [
        "locate",
        "--reports",
        s(&messy),
        "--track",
        s(&track),
        "--ground-alt",
        "250",
        "--format",
        "json",
    ];
    let o = senloc(&base);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let e = stderr(&o);
    assert!(e.contains("3 bad rows"), "{e}");
    assert!(
        e.contains("messy.csv:21: field 'bearing': '2 63' is not a number"),
        "{e}"
    );
    assert!(
        e.contains("messy.csv:61: field 'bearing': 'NaN' is not a finite number"),
        "{e}"
    );
    assert!(
        e.contains("messy.csv:81: this row has 1 fields but the header has 5"),
        "{e}"
    );
    assert!(e.contains("--skip-bad-rows"), "{e}");

    let rejects = d.path().join("rejects.csv");
    let mut args = base.to_vec();
    args.extend(["--skip-bad-rows", "--rejects", s(&rejects)]);
    let o = senloc(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    let by_id = |id: &str| {
        v["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap()
            .clone()
    };
    assert_eq!(by_id("DR100")["skipped"][0]["reason"], "bad_row");
    assert_eq!(
        by_id("DR100")["skipped"][0]["lines"],
        serde_json::json!([21])
    );
    assert_eq!(by_id("DR500")["skipped"][0]["reason"], "bad_row");
    assert_eq!(by_id("DR1000")["skipped"][0]["reason"], "weight_zero");
    assert_eq!(v["unattributed_bad_rows"], 1);
    let rej = std::fs::read_to_string(&rejects).unwrap();
    assert_eq!(rej.lines().count(), 4, "{rej}");
    assert!(rej.contains(",21,bearing,'2 63' is not a number,"), "{rej}");
    assert!(rej.contains("a stray line"), "{rej}");
}

#[test]
fn swapped_coordinates_are_refused_asking_whether_they_were_swapped() {
    let d = geodetic();
    let o = senloc(&[
        "locate",
        "--reports",
        s(&d.path().join("reports-utc.csv")),
        "--track",
        s(&d.path().join("track.gpx")),
        "--origin",
        "7.68,45.07",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let e = stderr(&o);
    assert!(
        e.contains("latitude and longitude look swapped: 45.07, 7.68"),
        "{e}"
    );
    // The truth in metres beside GPS tracks whose origin is the centroid is in another
    // frame: crlb refuses it rather than bound the wrong point.
    let o = senloc(&[
        "crlb",
        "--truth",
        s(&d.path().join("truth.csv")),
        "--reports",
        s(&d.path().join("reports-utc.csv")),
        "--track",
        s(&d.path().join("track.gpx")),
        "--sigma",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("in some other frame"), "{}", stderr(&o));
}

#[test]
fn crlb_and_plot_work_in_the_frame_of_locate() {
    let d = geodetic();
    let reports = d.path().join("reports-utc.csv");
    let track = d.path().join("track.gpx");
    let bound = |truth: &str, extra: &[&str]| {
        let mut a = vec![
            "crlb",
            "--truth",
            truth,
            "--reports",
            s(&reports),
            "--track",
            s(&track),
            "--sigma",
            "0.5",
            "--ground-alt",
            "250",
        ];
        a.extend_from_slice(extra);
        let o = senloc(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        json(&o)["bounds"][0]["crlb_rmse_m"].as_f64().unwrap()
    };
    // The truth in lat/lon, or in metres with the simulation's own origin: one bound.
    let latlon = bound(s(&d.path().join("truth-latlon.csv")), &[]);
    let metres = bound(s(&d.path().join("truth.csv")), &["--origin", "45.07,7.68"]);
    assert!(
        (latlon - metres).abs() < 1e-3 * metres,
        "{latlon} vs {metres}"
    );
    // And it is the bound of DR100 100 m from the track, about a metre at 0.5 degree.
    assert!(latlon > 0.2 && latlon < 3.0, "{latlon}");

    // plot takes the results' own origin: the bearing lines meet at the estimate.
    let results = d.path().join("r.json");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--origin",
        "45.0705,7.6805",
        "--ground-alt",
        "250",
        "--output",
        s(&results),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&results).unwrap()).unwrap();
    assert_eq!(v["origin"]["lat"], 45.0705);
    assert_eq!(v["run"]["sound_speed_m_s"], 340.504);
    let o = senloc(&[
        "plot",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--results",
        s(&results),
        "--truth",
        s(&d.path().join("truth-latlon.csv")),
        "--out",
        s(&d.path().join("plots")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn too_few_reports_is_unreliable_with_no_ellipse_and_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc(&[
        "simulate",
        s(&root().join("examples/appendix-a.toml")),
        "--out",
        s(dir.path()),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.path().join("reports.csv")).unwrap();
    // Keep three reports of DR500 spread along its pass: they fix three unknowns exactly.
    let dr500: Vec<&str> = text.lines().filter(|l| l.starts_with("DR500,")).collect();
    let keep = [dr500[2], dr500[dr500.len() / 2], dr500[dr500.len() - 3]];
    let mut out = String::from("sensor,target,time,bearing,weight\n");
    for l in text.lines().skip(1) {
        if !l.starts_with("DR500,") || keep.contains(&l) {
            out.push_str(l);
            out.push('\n');
        }
    }
    let r = dir.path().join("few.csv");
    std::fs::write(&r, out).unwrap();
    let o = senloc(&[
        "locate",
        "--reports",
        s(&r),
        "--track",
        s(&dir.path().join("track.csv")),
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let v = json(&o);
    let dr500 = v["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "DR500")
        .unwrap();
    assert_eq!(dr500["status"], "unreliable");
    assert!(dr500["ellipse95"].is_null(), "{dr500}");
    assert!(dr500["sd_x"].is_null(), "{dr500}");
    assert!(
        dr500["status_reasons"][0]
            .as_str()
            .unwrap()
            .starts_with("3 reports fix 3 unknowns exactly: no uncertainty can be estimated"),
        "{dr500}"
    );
    assert!(
        stderr(&o).contains("sensor 'DR500' is unreliable"),
        "{}",
        stderr(&o)
    );
    // Every sensor is in the CSV too, with its status.
    let o = senloc(&[
        "locate",
        "--reports",
        s(&r),
        "--track",
        s(&dir.path().join("track.csv")),
        "--format",
        "csv",
    ]);
    assert_eq!(o.status.code(), Some(3));
    let csv = String::from_utf8(o.stdout).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(
        csv.lines()
            .any(|l| l.starts_with("DR500,") && l.contains(",unreliable,"))
    );
}

#[test]
fn one_wild_bearing_under_least_squares_is_named_with_the_robust_fix() {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc(&[
        "simulate",
        s(&root().join("examples/appendix-a.toml")),
        "--out",
        s(dir.path()),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.path().join("reports.csv")).unwrap();
    // One DR500 bearing 40 degrees off, near closest approach where it pulls hardest.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let k = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.starts_with("DR500,"))
        .map(|(i, _)| i)
        .nth(22)
        .unwrap();
    let mut f: Vec<String> = lines[k].split(',').map(str::to_string).collect();
    let b: f64 = f[3].parse().unwrap();
    f[3] = format!("{}", (b + 40.0) % 360.0);
    lines[k] = f.join(",");
    let r = dir.path().join("wild.csv");
    std::fs::write(&r, lines.join("\n") + "\n").unwrap();
    let track = dir.path().join("track.csv");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&r),
        "--track",
        s(&track),
        "--format",
        "json",
    ]);
    let e = stderr(&o);
    assert!(
        e.contains("sensor 'DR500': 1 of") && e.contains("--loss huber or --loss andrews"),
        "{e}"
    );
    // Under Huber the bearing is down-weighted, and said so since it moved the answer.
    let o = senloc(&[
        "locate",
        "--reports",
        s(&r),
        "--track",
        s(&track),
        "--format",
        "json",
        "--loss",
        "huber",
    ]);
    let e = stderr(&o);
    assert!(e.contains("down-weighted as outliers, which moved"), "{e}");
    // The clean field under Huber: no outlier warning where nothing moved.
    let o = senloc(&[
        "locate",
        "--reports",
        s(&dir.path().join("reports.csv")),
        "--track",
        s(&track),
        "--format",
        "json",
        "--loss",
        "huber",
    ]);
    assert!(!stderr(&o).contains("down-weighted"), "{}", stderr(&o));
}

#[test]
fn the_1975_method_runs_the_same_diagnostics() {
    // A sensor 9 m from the track: classic's answer is poor, and it says so.
    let dir = tempfile::tempdir().unwrap();
    let scenario = std::fs::read_to_string(root().join("examples/appendix-a.toml"))
        .unwrap()
        .replace("y = 100.0", "y = 9.0");
    let sc = dir.path().join("near.toml");
    std::fs::write(&sc, scenario).unwrap();
    let o = senloc(&["simulate", s(&sc), "--out", s(dir.path()), "--seed", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = senloc(&[
        "locate",
        "--reports",
        s(&dir.path().join("reports.csv")),
        "--track",
        s(&dir.path().join("track.csv")),
        "--method",
        "classic",
        "--format",
        "json",
    ]);
    let e = stderr(&o);
    assert!(e.contains("sensor 'DR100': the track passes within"), "{e}");
}

/// Every key of a JSON document, nested keys by their own names.
fn keys(v: &serde_json::Value, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.insert(k.clone());
                keys(x, out);
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| keys(x, out)),
        _ => {}
    }
}

fn csv_header(o: &Output) -> Vec<String> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect()
}

#[test]
fn every_field_written_is_documented() {
    let doc = std::fs::read_to_string(root().join("docs/output.md")).unwrap();
    let d = geodetic();
    let p = |n: &str| d.path().join(n);
    let reports = p("reports-utc.csv");
    let text = std::fs::read_to_string(&reports).unwrap();
    // One bad row and one the reader cannot attribute, so the skip fields appear.
    let messy = p("messy.csv");
    std::fs::write(
        &messy,
        format!("{text}DR100,T1,2024-05-14T09:31:00Z,x,1\nstray\n"),
    )
    .unwrap();
    let track = p("track.gpx");
    let base = |extra: &[&str]| {
        let mut a = vec![
            "locate",
            "--reports",
            s(&messy),
            "--track",
            s(&track),
            "--ground-alt",
            "250",
            "--skip-bad-rows",
            "--temperature",
            "15",
        ];
        a.extend_from_slice(extra);
        senloc(&a)
    };
    let mut fields = BTreeSet::new();
    let residuals = p("res.csv");
    let rejects = p("rej.csv");
    for o in [
        base(&[
            "--format",
            "json",
            "--residuals",
            s(&residuals),
            "--rejects",
            s(&rejects),
        ]),
        base(&["--format", "json", "--method", "classic"]),
        base(&["--format", "geojson", "--rays"]),
    ] {
        assert!(
            o.status.code().is_some_and(|c| c == 0 || c == 3),
            "{}",
            stderr(&o)
        );
        keys(&json(&o), &mut fields);
    }
    fields.extend(csv_header(&base(&["--format", "csv"])));
    for f in [&residuals, &rejects] {
        let t = std::fs::read_to_string(f).unwrap();
        fields.extend(t.lines().next().unwrap().split(',').map(str::to_string));
    }
    let fix = root().join("tests/data/fix/lenth1981.csv");
    let o = senloc(&["fix", "--observations", s(&fix), "--format", "json"]);
    keys(&json(&o), &mut fields);
    let o = senloc(&["fix", "--observations", s(&fix), "--format", "csv"]);
    fields.extend(csv_header(&o));
    let o = senloc(&[
        "crlb",
        "--truth",
        s(&p("truth-latlon.csv")),
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--sigma",
        "1",
        "--ground-alt",
        "250",
    ]);
    keys(&json(&o), &mut fields);
    // The unknowns beyond the 1975 model, on two passes that fix them.
    let t = two_targets();
    let tp = |n: &str| t.path().join(n);
    let (t_reports, t_track) = (tp("reports.csv"), tp("track.csv"));
    let beyond = |extra: &[&str]| {
        let mut a = vec![
            "locate",
            "--reports",
            s(&t_reports),
            "--track",
            s(&t_track),
            "--estimate",
            "clock",
            "--estimate",
            "wind",
            "--track-sigma",
            "3",
            "--sensor-height",
            "1",
        ];
        a.extend_from_slice(extra);
        let o = senloc(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    keys(&json(&beyond(&["--format", "json"])), &mut fields);
    fields.extend(csv_header(&beyond(&["--format", "csv"])));
    for format in ["json", "csv"] {
        let o = senloc(&[
            "crlb",
            "--truth",
            s(&tp("truth.csv")),
            "--reports",
            s(&tp("reports.csv")),
            "--track",
            s(&tp("track.csv")),
            "--sigma",
            "1",
            "--estimate",
            "clock",
            "--estimate",
            "wind",
            "--format",
            format,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        if format == "json" {
            keys(&json(&o), &mut fields);
        } else {
            fields.extend(csv_header(&o));
        }
    }
    // GeoJSON's own structure is RFC 7946's, not ours.
    for own in ["type", "features", "geometry", "coordinates", "properties"] {
        fields.remove(own);
    }
    let missing: Vec<&String> = fields
        .iter()
        .filter(|f| !doc.contains(&format!("`{f}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "fields written but not in docs/output.md: {missing:?}"
    );
}

#[test]
fn outputs_never_overwrite_inputs_and_a_plot_file_is_named_as_such() {
    let d = geodetic();
    let reports = d.path().join("reports-utc.csv");
    let before = std::fs::read(&reports).unwrap();
    let track = d.path().join("track.gpx");
    for (flag, target) in [("--output", &reports), ("--residuals", &track)] {
        let o = senloc(&[
            "locate",
            "--reports",
            s(&reports),
            "--track",
            s(&track),
            flag,
            s(target),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("never writes over an input"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(std::fs::read(&reports).unwrap(), before);
    let out = d.path().join("same.json");
    let o = senloc(&[
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--output",
        s(&out),
        "--residuals",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("each output needs its own file"),
        "{}",
        stderr(&o)
    );
    let file = d.path().join("notes.txt");
    std::fs::write(&file, "a file").unwrap();
    let o = senloc(&[
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--plot",
        s(&file),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("this is a file, not a folder"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn other_tools_column_names_and_zoneless_times_with_a_zone() {
    let d = geodetic();
    let text = std::fs::read_to_string(d.path().join("reports-utc.csv")).unwrap();
    // Another tool's names, and times on the field's wall clock (UTC+2) without a zone.
    let mut out = String::from("sensor_id,target,timestamp,azimuth,weight\n");
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let t = senloc_io::time::parse_rfc3339(f[2]).unwrap();
        let t = senloc_io::time::add_seconds(t, 7200.0).unwrap();
        let local = senloc_io::time::format_utc(t)
            .trim_end_matches('Z')
            .to_string();
        out.push_str(&format!("{},{},{local},{},{}\n", f[0], f[1], f[3], f[4]));
    }
    let r = d.path().join("other.csv");
    std::fs::write(&r, out).unwrap();
    let track = d.path().join("track.gpx");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "locate",
            "--reports",
            s(&r),
            "--track",
            s(&track),
            "--ground-alt",
            "250",
            "--format",
            "json",
        ];
        a.extend_from_slice(extra);
        senloc(&a)
    };
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("field 'timestamp': '2024-05-14T11:30:") && e.contains("has no UTC offset"),
        "{e}"
    );
    assert!(e.contains("--time-zone"), "{e}");
    let o = run(&["--time-zone", "+02:00"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(json(&o)["sensors"].as_array().unwrap().len(), 3);
}

#[test]
fn a_bad_classic_option_is_said_once_not_once_per_sensor() {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc(&[
        "simulate",
        s(&root().join("examples/appendix-a.toml")),
        "--out",
        s(dir.path()),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = senloc(&[
        "locate",
        "--reports",
        s(&dir.path().join("reports.csv")),
        "--track",
        s(&dir.path().join("track.csv")),
        "--method",
        "classic",
        "--passes",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("pass(es): SPL needs at least 2"), "{e}");
}

/// The appendix A field with a second target flying the other way (two passes), simulated
/// in local metres, in a fresh folder.
fn two_targets() -> tempfile::TempDir {
    crate::util::simulated("appendix-a-two-targets.toml", 3, &[])
}

/// The reports file with `dt` seconds added to every report's time: a clock that runs
/// `dt` late.
fn shift_times(text: &str, dt: f64) -> String {
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let col = header.split(',').position(|c| c == "time").unwrap();
    let mut out = format!("{header}\n");
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
        let t: f64 = f[col].parse().unwrap();
        f[col] = format!("{}", t + dt);
        out.push_str(&f.join(","));
        out.push('\n');
    }
    out
}

#[test]
fn a_late_clock_is_estimated_where_two_passes_separate_it() {
    let d = two_targets();
    let p = |n: &str| d.path().join(n);
    let text = std::fs::read_to_string(p("reports.csv")).unwrap();
    let late = p("late.csv");
    std::fs::write(&late, shift_times(&text, 0.7)).unwrap();
    let track = p("track.csv");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "locate",
            "--reports",
            s(&late),
            "--track",
            s(&track),
            "--format",
            "json",
        ];
        a.extend_from_slice(extra);
        senloc(&a)
    };
    let o = run(&["--estimate", "clock"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["run"]["estimate_clock"], true);
    let truth = std::fs::read_to_string(p("truth.csv")).unwrap();
    for (sensor, line) in v["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .zip(truth.lines().skip(1))
    {
        let off = sensor["clock_offset_s"].as_f64().unwrap();
        let sd = sensor["sd_clock_s"].as_f64().unwrap();
        assert!(sd > 0.0 && sd < 0.05, "{sensor}");
        covariance_agrees_with_the_sds(sensor, &["x", "y", "bias", "clock"]);
        assert!((off - 0.7).abs() < 4.0 * sd + 1e-3, "{off} ± {sd}");
        let t: Vec<f64> = line
            .split(',')
            .skip(1)
            .take(2)
            .map(|x| x.parse().unwrap())
            .collect();
        let (x, y) = (sensor["x"].as_f64().unwrap(), sensor["y"].as_f64().unwrap());
        assert!(
            ((x - t[0]).powi(2) + (y - t[1]).powi(2)).sqrt() < 0.5,
            "{sensor}"
        );
    }
    // The offset corrected (`--time-offset` is added to the report times) leaves none to
    // estimate.
    let o = run(&["--estimate", "clock", "--time-offset", "-0.7"]);
    let v = json(&o);
    for sensor in v["sensors"].as_array().unwrap() {
        let off = sensor["clock_offset_s"].as_f64().unwrap();
        assert!(off.abs() < 1e-3, "{sensor}");
    }
    // Neither estimated nor corrected, the late clock moves the sensors off their truth.
    let o = run(&[]);
    let v = json(&o);
    assert!(v["sensors"][0].get("clock_offset_s").is_none());
    covariance_agrees_with_the_sds(&v["sensors"][0], &["x", "y", "bias"]);
    let off: Vec<f64> = v["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .zip(truth.lines().skip(1))
        .map(|(sensor, line)| {
            let t: Vec<f64> = line
                .split(',')
                .skip(1)
                .take(2)
                .map(|x| x.parse().unwrap())
                .collect();
            (sensor["x"].as_f64().unwrap() - t[0]).hypot(sensor["y"].as_f64().unwrap() - t[1])
        })
        .collect();
    assert!(off.iter().any(|&e| e > 1.0), "{off:?}");
}

/// The results' full covariance (docs/output.md) names its unknowns, and its diagonal
/// and x-y entry are the record's own `sd_x`, `sd_y`, `cov_xy`, `sd_bias_deg` and
/// `sd_clock_s`; it is symmetric with correlations inside [-1, 1].
fn covariance_agrees_with_the_sds(sensor: &serde_json::Value, names: &[&str]) {
    let c = &sensor["covariance"];
    assert_eq!(c["parameters"], serde_json::json!(names), "{sensor}");
    let units = ["m", "m", "deg", "s"];
    assert_eq!(
        c["units"],
        serde_json::json!(units[..names.len()]),
        "{sensor}"
    );
    let m: Vec<Vec<f64>> = serde_json::from_value(c["matrix"].clone()).unwrap();
    let sd = |k: &str| sensor[k].as_f64().unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    assert!(close(m[0][0], sd("sd_x").powi(2)), "{sensor}");
    assert!(close(m[1][1], sd("sd_y").powi(2)), "{sensor}");
    assert!(close(m[0][1], sd("cov_xy")), "{sensor}");
    assert!(close(m[2][2], sd("sd_bias_deg").powi(2)), "{sensor}");
    if names.len() == 4 {
        assert!(close(m[3][3], sd("sd_clock_s").powi(2)), "{sensor}");
    }
    for i in 0..names.len() {
        for j in 0..names.len() {
            assert_eq!(m[i][j], m[j][i]);
            assert!(m[i][j].abs() <= (m[i][i] * m[j][j]).sqrt() * (1.0 + 1e-12));
        }
    }
}

#[test]
fn a_clock_on_one_straight_leg_is_said_not_identifiable_with_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let o = senloc(&[
        "simulate",
        s(&root().join("examples/appendix-a.toml")),
        "--seed",
        "3",
        "--out",
        s(dir.path()),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = senloc(&[
        "locate",
        "--reports",
        s(&dir.path().join("reports.csv")),
        "--track",
        s(&dir.path().join("track.csv")),
        "--estimate",
        "clock",
        "--format",
        "json",
    ]);
    let e = stderr(&o);
    assert!(e.contains("cannot be told from the position"), "{e}");
    assert!(e.contains("--time-offset"), "{e}");
    let v = json(&o);
    for sensor in v["sensors"].as_array().unwrap() {
        assert_eq!(sensor["status"], "located", "{sensor}");
    }
}

#[test]
fn the_tracks_gps_error_comes_from_its_hdop_or_is_refused_without_it() {
    let d = geodetic();
    let gpx = std::fs::read_to_string(d.path().join("track.gpx")).unwrap();
    let with_hdop = d.path().join("hdop.gpx");
    std::fs::write(
        &with_hdop,
        gpx.replace("</trkpt>", "<hdop>1.5</hdop></trkpt>"),
    )
    .unwrap();
    let reports = d.path().join("reports-utc.csv");
    let run = |track: &Path, extra: &[&str]| {
        let mut a = vec![
            "locate",
            "--reports",
            s(&reports),
            "--track",
            s(track),
            "--ground-alt",
            "250",
            "--format",
            "json",
        ];
        a.extend_from_slice(extra);
        senloc(&a)
    };
    let plain = json(&run(&with_hdop, &[]));
    let o = run(&with_hdop, &["--track-sigma", "hdop:4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 1.5 x 4 m / sqrt 2 per axis.
    assert!(stderr(&o).contains("4.24 m"), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["run"]["track_sigma_uere_m"], 4.0);
    for (a, b) in plain["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .zip(v["sensors"].as_array().unwrap())
    {
        // One pass: the track's error adds its variance to the position's, per axis.
        let (sa, sb) = (a["sd_x"].as_f64().unwrap(), b["sd_x"].as_f64().unwrap());
        let want = (sa * sa + 4.2426f64.powi(2)).sqrt();
        assert!((sb - want).abs() < 0.01 * want, "{sa} -> {sb}, want {want}");
    }
    let o = run(&d.path().join("track.gpx"), &["--track-sigma", "hdop"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("has no HDOP"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

#[test]
fn the_fields_wind_is_estimated_over_its_sensors_and_refused_for_the_1975_method() {
    let d = two_targets();
    let p = |n: &str| d.path().join(n);
    let (reports, track) = (p("reports.csv"), p("track.csv"));
    let base = [
        "locate",
        "--reports",
        s(&reports),
        "--track",
        s(&track),
        "--format",
        "json",
    ];
    let mut a = base.to_vec();
    a.extend_from_slice(&["--estimate", "wind"]);
    let o = senloc(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    let w = &v["wind"];
    assert_eq!(w["sensors"], 3, "{w}");
    // The simulated air is still: the estimate is zero within its uncertainty.
    for (c, sd) in [("east_m_s", "sd_east_m_s"), ("north_m_s", "sd_north_m_s")] {
        let (c, sd) = (w[c].as_f64().unwrap(), w[sd].as_f64().unwrap());
        assert!(sd > 0.0 && c.abs() < 4.0 * sd + 1e-3, "{w}");
    }
    assert_eq!(v["run"]["estimate_wind"], true);
    let mut a = base.to_vec();
    a.extend_from_slice(&["--method", "classic", "--wind", "3,0"]);
    let o = senloc(&a);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}
