//! End-to-end tests of `senloc plan`: bad routes and areas refused with their file and
//! line (exit 2, nothing written), every output written whole, the GeoJSON a
//! FeatureCollection QGIS can read, the share under the target error a fraction that
//! grows with the target, and `--suggest` never making the worst point worse.

use crate::util::{examples, names, s, senloc, stderr};
use std::path::{Path, PathBuf};

fn example(name: &str) -> PathBuf {
    examples().join(name)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap()
}

#[test]
fn a_bad_route_is_refused_with_its_line_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let route = dir.path().join("route.toml");
    std::fs::write(
        &route,
        "[[leg]]\ncourse_deg = 90.0\nx = 0.0\ny = 0.0\nspeed = 50.0\nduration_s = 100.0\n\n\
         [[leg]]\ncourse_deg = 0.0\nx = 0.0\ny = 0.0\nspeed = -5.0\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = senloc(&[
        "plan",
        "--route",
        s(&route),
        "--area=0,0,1000,1000",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("{}:8:", route.display())), "{e}");
    assert!(e.contains("speed"), "{e}");
    assert!(!out.exists());

    // A CSV route: the row with the bad speed.
    let csv = dir.path().join("route.csv");
    std::fs::write(&csv, "x,y,speed\n0,0,10\n100,0,ten\n200,0,10\n").unwrap();
    let o = senloc(&[
        "plan",
        "--route",
        s(&csv),
        "--area=0,0,1000,1000",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("{}:3:", csv.display())),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

#[test]
fn a_bad_area_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let area = dir.path().join("sensors.csv");
    std::fs::write(&area, "id,x,y\nA,100,200\nB,abc,300\n").unwrap();
    let out = dir.path().join("out");
    let route = example("survey.toml");
    let o = senloc(&[
        "plan",
        "--route",
        s(&route),
        "--area",
        s(&area),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("{}:3:", area.display())),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    // A box the wrong way round, and a GeoJSON without an area.
    let o = senloc(&[
        "plan",
        "--route",
        s(&route),
        "--area=10,0,0,10",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let gj = dir.path().join("a.geojson");
    std::fs::write(&gj, r#"{"type": "FeatureCollection", "features": []}"#).unwrap();
    let o = senloc(&[
        "plan",
        "--route",
        s(&route),
        "--area",
        s(&gj),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn the_outputs_are_whole_and_the_geojson_parses() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = senloc(&[
        "plan",
        "--route",
        s(&example("survey.toml")),
        "--area=0,0,3000,2000",
        "--grid",
        "100",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Every file in place, no temporary left behind.
    assert_eq!(
        names(&out),
        [
            "plan.csv",
            "plan.geojson",
            "plan.json",
            "plan.png",
            "plan.svg"
        ]
    );
    let text = std::fs::read_to_string(out.join("plan.geojson")).unwrap();
    let gj: geojson::GeoJson = text.parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = gj else {
        panic!("not a FeatureCollection");
    };
    assert_eq!(fc.features.len(), 30 * 20);
    for f in &fc.features {
        let g = f.geometry.as_ref().unwrap();
        assert!(matches!(g.value, geojson::GeometryValue::Polygon { .. }));
        let r = f.property("r95_m").unwrap();
        assert!(r.as_f64().is_some_and(|v| v > 0.0) || r.is_null());
        assert!(f.property("under_target").unwrap().is_boolean());
    }
    let csv = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 600);
    assert!(csv.starts_with("x,y,r95_m,rmse_m,reports,under_target\n"));
    let j = summary(&out);
    assert_eq!(j["plan"]["points"], 600);
    assert!(j["rules"]["noise"]["model"] == "sqrt_range", "{j}");

    // On the earth: lon/lat out, sensors as points.
    let out2 = dir.path().join("geo");
    let sensors = dir.path().join("s.geojson");
    std::fs::write(
        &sensors,
        r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"id": "A"},
             "geometry": {"type": "Point", "coordinates": [7.6900, 45.0750]}},
            {"type": "Feature", "properties": {"name": "B"},
             "geometry": {"type": "Point", "coordinates": [7.7050, 45.0800]}}]}"#,
    )
    .unwrap();
    let o = senloc(&[
        "plan",
        "--route",
        s(&example("survey.toml")),
        "--area",
        s(&sensors),
        "--origin",
        "45.07,7.68",
        "--out",
        s(&out2),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out2.join("plan.csv")).unwrap();
    assert!(csv.starts_with("id,lon,lat,"), "{csv}");
    assert!(
        csv.contains("\nA,7.69") && csv.contains("\nB,7.70"),
        "{csv}"
    );
}

#[test]
fn the_share_under_the_target_is_a_fraction_that_grows_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut last = -1.0;
    for t in ["2", "10", "30", "100", "100000"] {
        let out = dir.path().join(t);
        let o = senloc(&[
            "plan",
            "--route",
            s(&example("survey.toml")),
            "--area=-500,-500,3500,2500",
            "--grid",
            "200",
            "--target-error",
            t,
            "--out",
            s(&out),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let share = summary(&out)["plan"]["share_under_target"]
            .as_f64()
            .unwrap();
        assert!((0.0..=1.0).contains(&share), "{share}");
        assert!(share >= last, "target {t}: {share} < {last}");
        last = share;
    }
    // Far above every radius, the whole area is under it.
    assert_eq!(last, 1.0);
}

#[test]
fn suggest_writes_both_maps_and_never_worsens_the_worst_point() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = senloc(&[
        "plan",
        "--route",
        s(&example("survey-first-leg.toml")),
        "--area=0,0,3000,2000",
        "--grid",
        "200",
        "--suggest",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("before") && stdout.contains("after"),
        "{stdout}"
    );
    for f in [
        "plan-suggested.png",
        "plan-suggested.svg",
        "plan-suggested.geojson",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let j = summary(&out);
    let before = j["plan"]["max_finite_r95_m"].as_f64().unwrap();
    let after = j["suggestion"]["plan"]["max_finite_r95_m"]
        .as_f64()
        .unwrap();
    assert_eq!(j["suggestion"]["plan"]["unlocatable"], 0);
    assert!(after <= before, "{after} > {before}");
}

#[test]
fn an_output_over_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let route = dir.path().join("plan.csv");
    std::fs::write(&route, "x,y,speed\n0,-500,20\n3000,-500,20\n").unwrap();
    let before = std::fs::read_to_string(&route).unwrap();
    let o = senloc(&[
        "plan",
        "--route",
        s(&route),
        "--area=0,0,1000,1000",
        "--out",
        s(dir.path()),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("never writes over an input"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&route).unwrap(), before);
}

/// Every key of a JSON value, nested.
fn keys(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.push(k.clone());
                keys(x, out);
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| keys(x, out)),
        _ => {}
    }
}

#[test]
fn every_field_written_is_documented() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/output.md"))
            .unwrap();
    let plan = doc.split("## `senloc plan`").nth(1).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let sim = dir.path().join("sim");
    let o = senloc(&[
        "plan",
        "--route",
        s(&example("survey-first-leg.toml")),
        "--area",
        s(&example("survey-sensors.csv")),
        "--suggest",
        "--simulate",
        s(&sim),
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(sim.join("reports.csv").exists());
    let mut all = Vec::new();
    keys(&summary(&out), &mut all);
    let gj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.geojson")).unwrap()).unwrap();
    for f in gj["features"].as_array().unwrap() {
        keys(&f["properties"], &mut all);
    }
    let csv = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    all.extend(csv.lines().next().unwrap().split(',').map(str::to_string));
    all.extend(["x", "y", "lon", "lat"].map(String::from));
    let missing: Vec<&String> = all
        .iter()
        .filter(|k| !plan.contains(&format!("`{k}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "not in docs/output.md's plan section: {missing:?}"
    );
}

#[test]
fn a_gpx_route_is_planned_on_the_earth() {
    let dir = tempfile::tempdir().unwrap();
    let gpx = dir.path().join("route.gpx");
    // East along 45.0 N for 5 minutes, 20 m up: about 1.6 km at 5.4 m/s.
    std::fs::write(
        &gpx,
        r#"<?xml version="1.0"?><gpx version="1.1" creator="test"><trk><name>T</name><trkseg>
<trkpt lat="45.000" lon="7.000"><ele>120</ele><time>2024-05-14T09:30:00Z</time></trkpt>
<trkpt lat="45.000" lon="7.020"><ele>120</ele><time>2024-05-14T09:35:00Z</time></trkpt>
</trkseg></trk></gpx>"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let args = |origin: bool| {
        let mut v = vec![
            "plan".to_string(),
            "--route".into(),
            s(&gpx).into(),
            "--area=7.002,45.001,7.018,45.006".into(),
            "--grid".into(),
            "100".into(),
            "--ground-alt".into(),
            "100".into(),
            "--out".into(),
            s(&out).into(),
        ];
        if origin {
            v.extend(["--origin".into(), "45.0,7.01".into()]);
        }
        v
    };
    let run = |v: Vec<String>| senloc(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let o = run(args(false));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--origin"), "{}", stderr(&o));
    assert!(!out.exists());
    let o = run(args(true));
    assert!(o.status.success(), "{}", stderr(&o));
    let j = summary(&out);
    assert_eq!(j["route"]["passes"][0]["id"], "T");
    assert_eq!(j["route"]["passes"][0]["duration_s"], 300.0);
    let gj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.geojson")).unwrap()).unwrap();
    // Planned points without times: a route flown at --speed.
    let rte = dir.path().join("planned.gpx");
    std::fs::write(
        &rte,
        r#"<?xml version="1.0"?><gpx version="1.1" creator="test"><rte><name>R</name>
<rtept lat="45.000" lon="7.000"><ele>120</ele></rtept>
<rtept lat="45.000" lon="7.020"><ele>120</ele></rtept></rte></gpx>"#,
    )
    .unwrap();
    let out2 = dir.path().join("out2");
    let mut v = args(true);
    v[2] = s(&rte).into();
    let k = v.iter().position(|x| x == s(&out)).unwrap();
    v[k] = s(&out2).into();
    let o = run(v.clone());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--speed"), "{}", stderr(&o));
    v.extend(["--speed".into(), "10".into()]);
    let o = run(v);
    assert!(o.status.success(), "{}", stderr(&o));
    let j2 = summary(&out2);
    assert_eq!(j2["route"]["passes"][0]["id"], "R");
    // 0.02 degree of longitude at 45 N is 1576.6 m: 157.7 s at 10 m/s.
    let d = j2["route"]["passes"][0]["duration_s"].as_f64().unwrap();
    assert!((d - 157.66).abs() < 0.1, "{d}");

    // Cells in lon/lat inside the box asked for.
    let c = &gj["features"][0]["geometry"]["coordinates"][0][0];
    let (lon, lat) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
    assert!(
        (7.0..7.02).contains(&lon) && (45.0..45.01).contains(&lat),
        "{c}"
    );
}

/// `senloc plan` with these arguments after `--route ROUTE --out OUT`.
fn plan_with(route: &Path, out: &Path, more: &[&str]) -> std::process::Output {
    let mut v = vec!["plan", "--route", s(route), "--out", s(out)];
    v.extend_from_slice(more);
    senloc(&v)
}

#[test]
fn every_output_is_checked_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let route = example("survey.toml");
    let sensors = dir.path().join("sensors.csv");
    std::fs::write(&sensors, "id,x,y\nA,500,500\nB,1500,800\n").unwrap();
    // --simulate onto a file: refused before the plan is written, the file as it was.
    let out = dir.path().join("out");
    let file = dir.path().join("taken.txt");
    std::fs::write(&file, "mine").unwrap();
    let o = plan_with(
        &route,
        &out,
        &["--area", s(&sensors), "--simulate", s(&file)],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--simulate"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("os error"), "{}", stderr(&o));
    assert!(!out.exists());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    // An output that is a folder: nothing else written either.
    std::fs::create_dir_all(out.join("plan.json")).unwrap();
    let o = plan_with(&route, &out, &["--area=0,0,1000,1000", "--grid", "200"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("plan.json"), "{}", stderr(&o));
    assert_eq!(names(&out), vec!["plan.json".to_string()]);
    // With every output free, --simulate writes its three files beside the plan's.
    let sim = dir.path().join("sim");
    let out2 = dir.path().join("out2");
    let o = plan_with(
        &route,
        &out2,
        &["--area", s(&sensors), "--simulate", s(&sim)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(&sim), vec!["reports.csv", "track.csv", "truth.csv"]);
}

#[test]
fn small_messages_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let route = example("survey.toml");
    let out = dir.path().join("out");
    let refused = |more: &[&str], want: &str| {
        let o = plan_with(&route, &out, more);
        assert_eq!(o.status.code(), Some(2), "{more:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{more:?}: {}", stderr(&o));
        assert!(!out.exists());
    };
    refused(
        &["--area=0,0,1000,1000", "--ground-alt", "NaN"],
        "--ground-alt NaN: expected metres",
    );
    refused(&["--area=1,2,3"], "a box is four numbers");
    // The flag that fixes it comes from the error's typed hint, not from its words: a
    // count of numbers is not fixed by an origin, though the message names the origin.
    let o = plan_with(&route, &out, &["--area=1,2,3"]);
    assert!(!stderr(&o).contains("(--origin"), "{}", stderr(&o));
    refused(&["--area=7.68,45.07,7.72,45.09"], "(--origin LAT,LON)");
    refused(
        &["--area=0,0,1000,1000", "--grid", "1e9"],
        "no 1000000000 m grid point",
    );
    refused(
        &["--area=-200,45,-199,46", "--origin", "45.07,7.68"],
        "longitude",
    );
    refused(
        &["--area=0,40,20,50", "--origin", "45.07,7.68"],
        "km from the origin",
    );
    refused(&["--area=0,0,1000,1000", "--speed=0"], "--speed 0");
}

#[test]
fn a_plan_with_no_locatable_point_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // 200 km from the route, far beyond the sensors' range.
    let o = plan_with(
        &example("survey.toml"),
        &out,
        &["--area=200000,200000,201000,201000", "--grid", "500"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("worst all 4 point(s) unlocatable"), "{text}");
    assert!(!text.contains("worst of the rest"), "{text}");
    let j = summary(&out);
    assert!(j["plan"]["max_finite_r95_m"].is_null(), "{j}");
    assert!(j["plan"]["worst_r95_m"].is_null(), "{j}");
    assert_eq!(j["plan"]["unlocatable"], 4);
}

#[test]
fn a_plan_past_its_work_is_refused_with_what_to_change() {
    let dir = tempfile::tempdir().unwrap();
    // 84 bytes: a leg flown until out of a range of 1000 km.
    let route = dir.path().join("wide.toml");
    std::fs::write(
        &route,
        "[field]\nrange_m = 1000000.0\n\n[[leg]]\ncourse_deg = 90.0\nx = 0.0\ny = 0.0\nspeed = 10.0\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let t = std::time::Instant::now();
    let o = plan_with(&route, &out, &["--area=0,0,30000,30000", "--grid", "10"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("point-looks") && e.contains("field.delta_s") && e.contains("--grid"),
        "{e}"
    );
    assert!(t.elapsed().as_secs_f64() < 10.0);
    assert!(!out.exists());
}

#[test]
fn simulate_speaks_of_the_area_and_the_route() {
    let dir = tempfile::tempdir().unwrap();
    let sensors = dir.path().join("many.csv");
    let mut text = String::from("id,x,y\n");
    for i in 0..2000 {
        text.push_str(&format!("S{i},{},{}\n", i * 10, (i % 7) * 10));
    }
    std::fs::write(&sensors, text).unwrap();
    let route = dir.path().join("rep.toml");
    std::fs::write(
        &route,
        "[field]\nmax_reports = 6000\nfreq_change_s = 0.5\n\n[[leg]]\ncourse_deg = 90.0\n\
         x = -1000.0\ny = 0.0\nspeed = 10.0\nduration_s = 100.0\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let sim = dir.path().join("sim");
    let o = plan_with(
        &route,
        &out,
        &["--area", s(&sensors), "--simulate", s(&sim)],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("sensors of --area") && !e.contains("[[sensor]]"),
        "{e}"
    );
    assert!(!out.exists() && !sim.exists());
}

#[test]
fn the_plans_sensor_csv_reads_back_as_its_area() {
    let dir = tempfile::tempdir().unwrap();
    let sensors = dir.path().join("sensors.csv");
    std::fs::write(
        &sensors,
        "id,x,y\n\"north, by the river\",500,900\n\"the \"\"old\"\" mast\",1500,800\nC,2500,400\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let route = example("survey.toml");
    let o = plan_with(&route, &out, &["--area", s(&sensors)]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Its plan.csv, ids quoted by the CSV rules, is an area again with the same sensors.
    let again = dir.path().join("again.csv");
    std::fs::copy(out.join("plan.csv"), &again).unwrap();
    let out2 = dir.path().join("out2");
    let o = plan_with(&route, &out2, &["--area", s(&again)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ids = |d: &Path| -> Vec<String> {
        let gj: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("plan.geojson")).unwrap())
                .unwrap();
        gj["features"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["properties"]["id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        ids(&out2),
        vec!["north, by the river", "the \"old\" mast", "C"]
    );
    assert_eq!(ids(&out), ids(&out2));
}

#[test]
fn an_untimed_gpx_with_a_timed_metadata_is_planned_at_the_speed() {
    let dir = tempfile::tempdir().unwrap();
    let rte = dir.path().join("planned.gpx");
    std::fs::write(
        &rte,
        r#"<?xml version="1.0"?><gpx version="1.1" creator="test">
<metadata><time>2024-05-14T09:30:00Z</time></metadata><rte><name>R</name>
<rtept lat="45.000" lon="7.000"><ele>120</ele></rtept>
<rtept lat="45.000" lon="7.020"><ele>120</ele></rtept></rte></gpx>"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = plan_with(
        &rte,
        &out,
        &[
            "--area=7.002,45.001,7.018,45.006",
            "--origin",
            "45.0,7.01",
            "--speed",
            "10",
            "--grid",
            "200",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // 0.02 degree of longitude at 45 N is 1576.6 m: 157.7 s at 10 m/s.
    let d = summary(&out)["route"]["passes"][0]["duration_s"]
        .as_f64()
        .unwrap();
    assert!((d - 157.66).abs() < 0.1, "{d}");
}

#[test]
fn plan_and_locate_take_the_sigma_a_report_may_give() {
    // One rule for a bearing sigma, the reports CSV's: 1e-6 to 180 degrees, refused by
    // plan and locate in the same words (locate took up to 1e6, plan under 180).
    let dir = tempfile::tempdir().unwrap();
    let route = example("survey.toml");
    let out = dir.path().join("out");
    let data = crate::util::simulated("appendix-a.toml", 1, &[]);
    let p = |f: &str| data.path().join(f).to_str().unwrap().to_string();
    for (v, want) in [
        (
            "200",
            "--sigma: sigma (degrees) 200 is beyond sense: expected 1e-6 to 180",
        ),
        (
            "0",
            "--sigma: sigma (degrees) must be greater than 0, got 0",
        ),
        ("1e-7", "--sigma: sigma (degrees) 1e-7 is beyond sense"),
    ] {
        let o = plan_with(&route, &out, &["--area=0,0,1000,1000", "--sigma", v]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "plan {v}: {}", stderr(&o));
        let o = senloc(&[
            "locate",
            "--reports",
            &p("reports.csv"),
            "--track",
            &p("track.csv"),
            "--sigma",
            v,
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "locate {v}: {}", stderr(&o));
    }
    assert!(!out.exists());
    // The top of the range is a report's sigma, so a plan's too.
    let o = plan_with(
        &route,
        &out,
        &["--area=0,0,1000,1000", "--grid", "500", "--sigma", "180"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}
