//! End-to-end tests of `senloc fix` on telemetry as it comes: the synthetic otter survey
//! (78 fixes of 4 bearings from 4 stations, with a fix on a station and one of nearly
//! parallel bearings), the RADIOTRK sample azimuths (real, 276 fixes from 3 towers) against
//! the fixes RADIOTRK printed, Lenth's 1981 data, stations in latitude and longitude against
//! GeographicLib, the antimeridian, and every output format, status and exit code.

use crate::util::{json, senloc, stderr, stdout};

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use serde_json::Value;

fn data(name: &str) -> String {
    let p: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fix");
    p.join(name).to_str().unwrap().to_string()
}

fn fix(obs: &str, extra: &[&str]) -> Output {
    let mut a = vec!["fix", "--observations", obs];
    a.extend_from_slice(extra);
    senloc(&a)
}

/// Every group's status, by group, from the JSON.
fn statuses(v: &Value) -> HashMap<String, String> {
    let mut m = HashMap::new();
    for r in v["fixes"]
        .as_array()
        .unwrap()
        .iter()
        .chain(v["failed"].as_array().unwrap())
    {
        m.insert(
            r["group"].as_str().unwrap().to_string(),
            r["status"].as_str().unwrap().to_string(),
        );
    }
    m
}

fn truth() -> HashMap<String, (f64, f64)> {
    std::fs::read_to_string(data("otter-synthetic-truth.csv"))
        .unwrap()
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

#[test]
fn the_otter_survey_fixes_every_group_and_says_which_to_trust() {
    let o = fix(&data("otter-synthetic.csv"), &[]);
    // Piped: JSON; some groups unreliable: exit 3 with the results written.
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let v = json(&o);
    let st = statuses(&v);
    assert_eq!(st.len(), 78, "every group is in the output");
    let s = &v["summary"];
    assert_eq!(s["groups"], 78);
    let (located, unreliable, failed) = (
        s["located"].as_u64().unwrap(),
        s["unreliable"].as_u64().unwrap(),
        s["failed"].as_u64().unwrap(),
    );
    assert_eq!(located + unreliable + failed, 78);
    assert!(located >= 60, "{s}");
    let t = truth();
    let fixes = v["fixes"].as_array().unwrap();
    // The groups come in file order.
    let order: Vec<&str> = fixes.iter().map(|r| r["group"].as_str().unwrap()).collect();
    let mut sorted = order.clone();
    sorted.sort();
    assert_eq!(order, sorted);
    let mut inside = 0;
    for r in fixes {
        for k in [
            "id",
            "group",
            "status",
            "x",
            "y",
            "sd_x",
            "sd_y",
            "cov_xy",
            "ellipse95",
            "sigma_deg",
            "iterations",
            "converged",
            "termination",
            "warnings",
            "n",
            "kappa",
            "estimator",
        ] {
            assert!(r.get(k).is_some(), "{k} missing in {r}");
        }
        assert!(r["x"].as_f64().unwrap().is_finite());
        assert_ne!(r["termination"], "max iterations", "{r}");
        if r["status"] == "unreliable" {
            assert!(r["reason"].as_str().is_some_and(|s| !s.is_empty()), "{r}");
        } else {
            assert!(r["reason"].is_null());
            // A located fix holds its truth in the 95% ellipse in most groups.
            let (tx, ty) = t[r["group"].as_str().unwrap()];
            let (dx, dy) = (tx - r["x"].as_f64().unwrap(), ty - r["y"].as_f64().unwrap());
            let (sx, sy, c) = (
                r["sd_x"].as_f64().unwrap(),
                r["sd_y"].as_f64().unwrap(),
                r["cov_xy"].as_f64().unwrap(),
            );
            let det = sx * sx * sy * sy - c * c;
            let q = (dx * dx * sy * sy - 2.0 * dx * dy * c + dy * dy * sx * sx) / det;
            if q <= r["ellipse_quantile"].as_f64().unwrap() {
                inside += 1;
            }
        }
    }
    assert!(
        inside as f64 >= 0.85 * located as f64,
        "{inside} of {located}"
    );
    // F31: the otter in its holt beside base B, whose own bearing points up the bank: the
    // likelihood peaks on B, which is the fix, with a warning naming the station.
    let f31 = fixes.iter().find(|r| r["group"] == "F31").unwrap();
    assert_eq!(f31["termination"], "on station");
    assert_eq!(
        (f31["x"].as_f64(), f31["y"].as_f64()),
        (Some(351950.0), Some(462900.0))
    );
    assert!(
        f31["on_station"]
            .as_str()
            .unwrap()
            .starts_with("station 'B'")
    );
    let w = f31["warnings"][0].as_str().unwrap();
    assert!(
        w.starts_with("the likelihood peaks on station 'B' (line "),
        "{w}"
    );
    let (tx, ty) = t["F31"];
    assert!((tx - 351950.0).hypot(ty - 462900.0) < 10.0);
    // F56: far down the valley beyond the line of bases; the bearings barely cross.
    let f56 = fixes.iter().find(|r| r["group"] == "F56").unwrap();
    assert_eq!(f56["status"], "unreliable");
    assert!(
        f56["reason"].as_str().unwrap().contains("barely cross"),
        "{f56}"
    );
    // Messages speak of stations and bearings, never of tracks, legs or sensors (the
    // file's own path, which names the checkout's folder, is not the messages' words).
    let all = (stdout(&o) + &stderr(&o)).replace(&data("otter-synthetic.csv"), "FILE");
    for word in ["track", " leg", "sensor", "reports"] {
        assert!(!all.contains(word), "'{word}' in the output");
    }
    assert!(stderr(&o).contains("78 groups: "), "{}", stderr(&o));
}

#[test]
fn a_known_bearing_error_sets_the_ellipse() {
    let o = fix(&data("otter-synthetic.csv"), &["--sigma", "3"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["sigma_deg_given"], 3.0);
    for r in v["fixes"].as_array().unwrap() {
        assert_eq!(r["sigma_deg"], 3.0);
        assert_eq!(r["sigma_estimated"], false);
        if !r["ellipse95"].is_null() {
            let k2 = r["ellipse_quantile"].as_f64().unwrap();
            assert!((k2 - 5.991_464_547_107_979).abs() < 1e-12);
        }
    }
    // With the error known, a fix whose residuals are far beyond it is unreliable: their
    // chi-square, computed here from the file, lies beyond its 99.9% point on n - 2
    // degrees of freedom (13.816 for the 4 bearings of most groups), and within it for
    // every located fix.
    let mut groups: HashMap<String, Vec<(f64, f64, f64)>> = HashMap::new();
    for l in std::fs::read_to_string(data("otter-synthetic.csv"))
        .unwrap()
        .lines()
        .skip(1)
    {
        let f: Vec<&str> = l.split(',').collect();
        let p = |k: usize| f[k].parse::<f64>().unwrap();
        groups
            .entry(f[0].to_string())
            .or_default()
            .push((p(2), p(3), p(4)));
    }
    let mut too_wide = 0;
    for r in v["fixes"].as_array().unwrap() {
        let b = &groups[r["group"].as_str().unwrap()];
        if b.len() != 4 || r["on_station"].is_string() {
            continue;
        }
        let chi2 = objective(b, r["x"].as_f64().unwrap(), r["y"].as_f64().unwrap())
            / 3f64.to_radians().powi(2);
        let flagged = r["reason"]
            .as_str()
            .is_some_and(|s| s.contains("degrees rms against the 3 degrees given"));
        assert_eq!(flagged, chi2 > 13.816, "{chi2}: {r}");
        if r["status"] == "located" {
            assert!(chi2 <= 13.816);
        }
        too_wide += usize::from(flagged);
    }
    assert!(too_wide >= 5, "the wild bearings show: {too_wide}");
    let o = fix(&data("otter-synthetic.csv"), &["--sigma", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--sigma 0"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

/// The objective `sum (2 sin(r/2))^2` of a fix of RADIOTRK's bearings.
fn objective(bearings: &[(f64, f64, f64)], x: f64, y: f64) -> f64 {
    bearings
        .iter()
        .map(|&(sx, sy, b)| {
            let mu = (x - sx).atan2(y - sy).to_degrees();
            let r = ((b - mu + 540.0).rem_euclid(360.0) - 180.0).to_radians();
            (2.0 * (0.5 * r).sin()).powi(2)
        })
        .sum()
}

#[test]
fn radiotrk_real_azimuths_against_the_fixes_radiotrk_printed() {
    let obs = data("radiotrk.csv");
    let o = fix(&obs, &[]);
    // 2 and 3 bearings: the error cannot be estimated from them, every group unreliable.
    assert_eq!(o.status.code(), Some(3));
    let v = json(&o);
    assert_eq!(v["summary"]["groups"], 276);
    assert_eq!(v["summary"]["unreliable"], 276, "{}", v["summary"]);
    let by: HashMap<&str, &Value> = v["fixes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["group"].as_str().unwrap(), r))
        .collect();
    // The fixes RADIOTRK printed (telemetr's inst/samples/fixes.dat), to the metre.
    for (g, x, y) in [
        ("1984-06-10T13:31:34", 751147.0, 4394578.0),
        ("1984-06-10T14:34:55", 751087.0, 4394506.0),
        ("1984-06-10T20:09:15", 751643.0, 4393672.0),
        ("1984-06-13T05:06:45", 751222.0, 4394435.0),
        ("1984-06-22T12:39:42", 751169.0, 4394566.0),
        ("1984-08-03T03:02:35", 751287.0, 4394709.0),
        ("1984-08-21T01:07:06", 751178.0, 4394381.0),
    ] {
        let r = by[g];
        let d = (r["x"].as_f64().unwrap() - x).hypot(r["y"].as_f64().unwrap() - y);
        assert!(d < 2.0, "{g}: {d} m from RADIOTRK's fix");
    }
    // 06/10/84 15:04:53: RADIOTRK stopped at (750815, 4394301), which fits towers 6 and 7
    // exactly and leaves tower 8 27 degrees off; the likelihood is higher at our fix.
    let b = [
        (750142.0, 4393673.0, 47.0),
        (751674.0, 4393630.0, 308.0),
        (750985.0, 4395022.0, 166.0),
    ];
    let r = by["1984-06-10T15:04:53"];
    let ours = objective(&b, r["x"].as_f64().unwrap(), r["y"].as_f64().unwrap());
    assert!(ours < 0.5 * objective(&b, 750815.0, 4394301.0), "{ours}");
    // Where RADIOTRK ran away (printed as ******** or -7295485) the fix is finite; on
    // 09/15/84 16:07:11 the likelihood peaks on tower 8.
    for g in [
        "1984-06-13T07:36:08",
        "1984-06-22T16:35:30",
        "1984-07-15T17:10:52",
        "1984-07-15T23:13:28",
        "1984-09-15T16:07:11",
    ] {
        let r = by[g];
        let (x, y) = (r["x"].as_f64().unwrap(), r["y"].as_f64().unwrap());
        assert!(
            (x - 751_000.0).hypot(y - 4_394_400.0) < 3000.0,
            "{g}: {x} {y}"
        );
    }
    assert_eq!(
        by["1984-09-15T16:07:11"]["on_station"],
        "station 'T8' (line 716)"
    );
    // With a bearing error of 5 degrees given, most groups are located; the others' bearings
    // barely cross or miss the fix by far more than 5 degrees.
    let v = json(&fix(&obs, &["--sigma", "5"]));
    assert_eq!(v["summary"]["failed"], 0);
    assert!(
        v["summary"]["located"].as_u64().unwrap() >= 250,
        "{}",
        v["summary"]
    );
    for r in v["fixes"].as_array().unwrap() {
        if let Some(why) = r["reason"].as_str() {
            assert!(
                why.contains("against the 5 degrees given") || why.contains("barely cross"),
                "{why}"
            );
        }
    }
}

#[test]
fn lenth_1981_through_the_command_line() {
    let o = fix(
        &data("lenth1981.csv"),
        &["--estimator", "andrews", "--format", "csv"],
    );
    let out = stdout(&o);
    let mut lines = out.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..14],
        &[
            "group",
            "x",
            "y",
            "sd_x",
            "sd_y",
            "cov_xy",
            "ellipse95_semi_major_m",
            "ellipse95_semi_minor_m",
            "ellipse95_orientation_deg",
            "n",
            "kappa",
            "estimator",
            "iterations",
            "converged"
        ],
        "the original columns, in their order"
    );
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        // Lenth's Table 2: Andrews gives (7.21, 1.97) with and without the wild bearing.
        let (x, y): (f64, f64) = (f[col("x")].parse().unwrap(), f[col("y")].parse().unwrap());
        assert!((x - 7.21).abs() < 0.006 && (y - 1.97).abs() < 0.006, "{l}");
        assert_eq!(f[col("status")], "located");
    }
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Stations around an emitter on the earth, with the bearings GeographicLib gives
/// (geodesic azimuths from each station to the emitter, against true north).
fn geodetic_field(dir: &Path, lat: f64, lon: f64, noise: [f64; 4]) -> String {
    let g = Geodesic::wgs84();
    let mut text = String::from("group,station,lat,lon,bearing\n");
    for (k, (azi, dist)) in [
        (20.0, 9000.0),
        (130.0, 7000.0),
        (235.0, 8000.0),
        (300.0, 6000.0),
    ]
    .into_iter()
    .enumerate()
    {
        // The station `dist` from the emitter along `azi`; its bearing is the azimuth back.
        let (slat, slon, _): (f64, f64, f64) = g.direct(lat, lon, azi, dist);
        let (_, azi1, _, _): (f64, f64, f64, f64) = g.inverse(slat, slon, lat, lon);
        let slon = if slon > 180.0 { slon - 360.0 } else { slon };
        text.push_str(&format!(
            "E,S{k},{slat:.10},{slon:.10},{:.10}\n",
            azi1 + noise[k]
        ));
    }
    let p = dir.join("geo.csv");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn stations_in_latitude_and_longitude_fix_the_emitter_geodesically() {
    let dir = tempfile::tempdir().unwrap();
    let (lat, lon) = (45.07, 7.68);
    let obs = geodetic_field(dir.path(), lat, lon, [0.0; 4]);
    let o = fix(&obs, &["--sigma", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    let r = &v["fixes"][0];
    let g = Geodesic::wgs84();
    let (d, _, _, _): (f64, f64, f64, f64) = g.inverse(
        lat,
        lon,
        r["lat"].as_f64().unwrap(),
        r["lon"].as_f64().unwrap(),
    );
    // Exact azimuths 6-9 km out: the local frame's angle error is a few 1e-5 degrees.
    eprintln!("lat/lon fix: {d} m from the emitter");
    assert!(d < 0.5, "{d} m from the emitter");
    assert_eq!(v["origin"]["source"], "the stations' centroid");
    // The origin LON,LAT swapped lies 4000 km from every station.
    let o = fix(&obs, &["--origin", "7.68,45.07"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("swapped"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

#[test]
fn at_longitude_179_999_the_ellipse_is_cut_at_the_antimeridian() {
    let dir = tempfile::tempdir().unwrap();
    let obs = geodetic_field(dir.path(), -16.5, 179.999, [1.0, -2.0, 1.5, -0.5]);
    let o = fix(&obs, &["--sigma", "3", "--format", "geojson", "--rays"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let gj: geojson::GeoJson = stdout(&o).parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = gj else {
        panic!("not a FeatureCollection")
    };
    let kinds: Vec<String> = fc
        .features
        .iter()
        .map(|f| {
            f.properties.as_ref().unwrap()["kind"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(kinds, ["fix", "ellipse95", "ray", "ray", "ray", "ray"]);
    let ellipse = fc.features[1].geometry.as_ref().unwrap();
    let geojson::GeometryValue::MultiPolygon { coordinates } = &ellipse.value else {
        panic!("the ellipse is not cut: {ellipse:?}")
    };
    assert_eq!(coordinates.len(), 2);
    for ring in coordinates.iter().flatten() {
        assert!(ring.iter().all(|p| (-180.0..=180.0).contains(&p[0])));
    }
    // Some rays cross too: from stations west of 180 to the fix east of it, or back.
    let cut = fc.features[2..]
        .iter()
        .filter(|f| {
            matches!(
                f.geometry.as_ref().unwrap().value,
                geojson::GeometryValue::MultiLineString { .. }
            )
        })
        .count();
    assert!(cut >= 1, "{cut}");
    assert_eq!(
        fc.foreign_members.as_ref().unwrap()["summary"]["located"],
        1
    );
}

#[test]
fn every_format_lists_every_group_with_its_status() {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("o.csv");
    std::fs::write(
        &obs,
        "group,x,y,bearing\n\
         good,0,0,40\ngood,1000,0,-40\ngood,500,-800,2\ngood,-200,600,75\n\
         two,0,0,45\ntwo,100,0,-45\n\
         lonely,0,0,10\n",
    )
    .unwrap();
    let obs = obs.to_str().unwrap();
    let v = json(&fix(obs, &[]));
    let st = statuses(&v);
    assert_eq!(st["good"], "located");
    assert_eq!(st["two"], "unreliable");
    assert_eq!(st["lonely"], "failed");
    let two = v["fixes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["group"] == "two")
        .unwrap();
    assert!(
        two["reason"]
            .as_str()
            .unwrap()
            .starts_with("2 bearings fix 2 unknowns exactly: no uncertainty can be estimated"),
        "{two}"
    );
    assert!(two["ellipse95"].is_null(), "never a confident ellipse");
    assert!(two["sd_x"].is_null());
    let csv = stdout(&fix(obs, &["--format", "csv"]));
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 3);
    assert!(
        rows[0].starts_with("good,") && rows[0].contains(",located,"),
        "{csv}"
    );
    assert!(
        rows[1].starts_with("two,") && rows[1].contains(",unreliable,"),
        "{csv}"
    );
    assert!(
        rows[2].starts_with("lonely,") && rows[2].contains(",failed,"),
        "{csv}"
    );
    let o = fix(obs, &["--format", "table"]);
    assert_eq!(o.status.code(), Some(3));
    let table = stdout(&o);
    for (g, s) in [
        ("good", "located"),
        ("two", "unreliable"),
        ("lonely", "failed"),
    ] {
        let line = table.lines().find(|l| l.starts_with(g)).unwrap();
        assert!(line.contains(s), "{line}");
    }
    assert!(
        table.contains("3 groups: 1 located, 1 unreliable, 1 failed"),
        "{table}"
    );
    assert!(
        table.contains("[1] two: 2 bearings fix 2 unknowns exactly"),
        "{table}"
    );
    // The table shows the reasons, so standard error carries only the summary.
    assert!(!stderr(&o).contains("group 'two'"), "{}", stderr(&o));
    // GIS formats need the earth: x, y stations with no origin are refused.
    let o = fix(obs, &["--format", "kml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("give --origin"), "{}", stderr(&o));
    let o = fix(obs, &["--format", "kml", "--origin", "45.07,7.68"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let kml: kml::Kml = stdout(&o).parse().unwrap();
    let text = format!("{kml:?}");
    assert!(
        text.contains("lonely") && text.contains("failed:"),
        "the failed group"
    );
    let o = fix(obs, &["--rays"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bad_input_is_named_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("o.csv");
    std::fs::write(&obs, "group,x,y,bearing\ng,0,0,40\ng,1000,0,fourty\n").unwrap();
    let o = fix(obs.to_str().unwrap(), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    assert!(
        stderr(&o).contains("o.csv:3: field 'bearing': 'fourty' is not a number"),
        "{}",
        stderr(&o)
    );
    let o = fix(obs.to_str().unwrap(), &["--tuning", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn help_states_the_quantile_the_statuses_and_the_exit_codes() {
    let o = senloc(&["fix", "--help"]);
    assert!(o.status.success());
    let h = stdout(&o);
    for s in [
        "5.991",
        "2 F(2, n - 2)",
        "unreliable",
        "Exit codes: 0 every group located; 3",
        "2 bad input or usage, nothing written; 1",
        "--sigma",
        "lat, lon",
    ] {
        assert!(h.contains(s), "'{s}' not in the help:\n{h}");
    }
}

#[test]
fn every_bad_row_is_named_at_once_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("o.csv");
    std::fs::write(
        &obs,
        "group,x,y,bearing\ng,0,0,40\ng,1000,0,fourty\nh,0,,10\n,5,5,5\nh,0,0,900\n",
    )
    .unwrap();
    let out = dir.path().join("fixes.json");
    let o = fix(obs.to_str().unwrap(), &["--output", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("o.csv: 4 bad rows (and 1 good)"), "{e}");
    for at in [
        "o.csv:3: field 'bearing'",
        "o.csv:4: field 'y'",
        "o.csv:5: field 'group'",
        "o.csv:6: field 'bearing'",
    ] {
        assert!(e.contains(at), "{at} in:\n{e}");
    }
    assert!(!out.exists(), "nothing written");
    // The output is checked before anything is read: never over the input.
    let o = fix(obs.to_str().unwrap(), &["--output", obs.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("never writes over an input"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn many_unreliable_groups_tell_a_few_lines_and_count_the_rest() {
    // 300 groups of 3 bearings without --sigma: each unreliable (1 degree of freedom).
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("group,x,y,bearing\n");
    for g in 0..300 {
        text.push_str(&format!(
            "g{g},0,0,45\ng{g},1000,0,315\ng{g},500,1000,181\n"
        ));
    }
    let obs = dir.path().join("o.csv");
    std::fs::write(&obs, text).unwrap();
    let out = dir.path().join("fixes.csv");
    let o = fix(
        obs.to_str().unwrap(),
        &["--format", "csv", "--output", out.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    let told = e.lines().filter(|l| l.contains("group 'g")).count();
    assert_eq!(told, 10, "{e}");
    assert!(
        e.contains("290 more groups unreliable, failed or with warnings"),
        "{e}"
    );
    assert!(e.lines().count() <= 13, "{e}");
    // Every group is in the output with its status.
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(csv.lines().count(), 301);
    assert_eq!(
        csv.lines().filter(|l| l.contains(",unreliable,")).count(),
        300
    );
}

#[test]
fn streamed_json_and_csv_hold_every_group_in_file_order() {
    // More groups than one solving chunk, some failing, through both streamed formats.
    let dir = tempfile::tempdir().unwrap();
    let n = senloc_app::fix::SOLVE_CHUNK + 7;
    let mut text = String::from("group,x,y,bearing\n");
    for g in 0..n {
        if g % 1000 == 3 {
            // One bearing: no fix.
            text.push_str(&format!("g{g},0,0,45\n"));
            continue;
        }
        text.push_str(&format!(
            "g{g},0,0,45\ng{g},1000,0,315\ng{g},500,1000,180\ng{g},0,1000,135\n"
        ));
    }
    let obs = dir.path().join("o.csv");
    std::fs::write(&obs, text).unwrap();
    let o = fix(obs.to_str().unwrap(), &["--format", "json", "--sigma", "2"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let v = json(&o);
    let failed = v["failed"].as_array().unwrap();
    let fixes = v["fixes"].as_array().unwrap();
    let n_failed = (0..n).filter(|g| g % 1000 == 3).count();
    assert_eq!(failed.len(), n_failed);
    assert_eq!(fixes.len(), n - n_failed);
    assert_eq!(v["summary"]["groups"], n);
    let order: Vec<usize> = fixes
        .iter()
        .map(|r| r["group"].as_str().unwrap()[1..].parse().unwrap())
        .collect();
    assert!(order.windows(2).all(|w| w[0] < w[1]), "file order");
    // The 4 bearings all point at (500, 500): every fix is there.
    for r in fixes {
        let (x, y) = (r["x"].as_f64().unwrap(), r["y"].as_f64().unwrap());
        assert!((x - 500.0).hypot(y - 500.0) < 1e-3, "{r}");
    }
    assert_eq!(failed[0]["group"], "g3");
    let o = fix(obs.to_str().unwrap(), &["--format", "csv", "--sigma", "2"]);
    let csv = stdout(&o);
    assert_eq!(csv.lines().count(), n + 1);
    assert!(csv.lines().nth(4).unwrap().starts_with("g3,"), "{csv:.300}");
}

/// Every placemark of a KML document, however deep.
fn placemarks(k: &kml::Kml, out: &mut Vec<kml::types::Placemark>) {
    match k {
        kml::Kml::KmlDocument(d) => d.elements.iter().for_each(|e| placemarks(e, out)),
        kml::Kml::Document { elements, .. }
        | kml::Kml::Folder(kml::types::Folder { elements, .. }) => {
            elements.iter().for_each(|e| placemarks(e, out));
        }
        kml::Kml::Placemark(p) => out.push(p.clone()),
        _ => {}
    }
}

#[test]
fn geojson_and_kml_written_in_pieces_are_one_document_with_every_group() {
    // More groups than two GIS pieces, some failing, with their rays.
    let dir = tempfile::tempdir().unwrap();
    let n = 2 * senloc_app::fix::GIS_CHUNK + 5;
    let mut text = String::from("group,x,y,bearing\n");
    let failing = |g: usize| g % 100 == 7;
    for g in 0..n {
        if failing(g) {
            text.push_str(&format!("g{g},0,0,45\n"));
            continue;
        }
        text.push_str(&format!(
            "g{g},0,0,45\ng{g},1000,0,315\ng{g},500,1000,180.5\ng{g},0,1000,135\n"
        ));
    }
    let obs = dir.path().join("o.csv");
    std::fs::write(&obs, text).unwrap();
    let n_failed = (0..n).filter(|&g| failing(g)).count();
    let n_fixed = n - n_failed;
    let args = ["--origin", "45.07,7.68", "--rays", "--sigma", "2"];
    let mut a = vec!["--format", "geojson"];
    a.extend(args);
    let o = fix(obs.to_str().unwrap(), &a);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let gj: geojson::GeoJson = stdout(&o).parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = gj else {
        panic!("not a FeatureCollection")
    };
    let kind = |f: &geojson::Feature| {
        f.properties.as_ref().unwrap()["kind"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let count = |k: &str| fc.features.iter().filter(|f| kind(f) == k).count();
    assert_eq!(count("fix"), n_fixed);
    assert_eq!(count("ray"), 4 * n_fixed);
    let ellipses = count("ellipse95");
    assert_eq!(fc.features.len(), n_fixed + ellipses + 4 * n_fixed);
    let fm = fc.foreign_members.as_ref().unwrap();
    assert_eq!(fm["failed"].as_array().unwrap().len(), n_failed);
    assert_eq!(fm["summary"]["groups"], n);
    assert_eq!(fm["origin"]["lat"], 45.07);
    // The fixes in file order.
    let ids: Vec<usize> = fc
        .features
        .iter()
        .filter(|f| kind(f) == "fix")
        .map(|f| {
            f.properties.as_ref().unwrap()["group"].as_str().unwrap()[1..]
                .parse()
                .unwrap()
        })
        .collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]));
    let mut a = vec!["--format", "kml"];
    a.extend(args);
    let o = fix(obs.to_str().unwrap(), &a);
    let k: kml::Kml = stdout(&o).parse().unwrap();
    let mut p = Vec::new();
    placemarks(&k, &mut p);
    assert_eq!(p.len(), n_fixed + ellipses + 4 * n_fixed + n_failed);
    let unplaced = p.iter().filter(|p| p.geometry.is_none()).count();
    assert_eq!(unplaced, n_failed);
}

#[test]
fn control_characters_in_a_group_id_are_shown_not_sent_in_the_table_and_on_stderr() {
    let d = tempfile::tempdir().unwrap();
    let id = "\"g\u{1}\u{1b}[31m\"";
    let mut text = String::from("group,station,x,y,bearing\n");
    for (st, x, y, b) in [
        ("s1", 0, 0, 45),
        ("s2", 1000, 0, 315),
        ("s3", 0, 1000, 135),
        ("s4", 1000, 1000, 225),
    ] {
        text.push_str(&format!("{id},{st},{x},{y},{b}\n"));
    }
    let obs = d.path().join("fc.csv");
    std::fs::write(&obs, text).unwrap();
    let table = d.path().join("fc.txt");
    let o = crate::util::senloc(&[
        "fix",
        "--observations",
        crate::util::s(&obs),
        "--format",
        "table",
        "--output",
        crate::util::s(&table),
    ]);
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        crate::util::stderr(&o)
    );
    let raw = |b: &[u8]| b.iter().filter(|c| **c == 0x1b || **c == 0x01).count();
    let t = std::fs::read(&table).unwrap();
    assert_eq!(raw(&t), 0, "{}", String::from_utf8_lossy(&t));
    assert_eq!(raw(&o.stderr), 0, "{}", crate::util::stderr(&o));
    assert!(String::from_utf8_lossy(&t).contains("g\\u{1}\\u{1b}[31m"));
}
