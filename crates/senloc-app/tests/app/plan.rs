//! Planning through `plan` and `plan_with` as `senloc plan` calls them: the grid of a box
//! is its cell centres; the predicted error at a point is the core's bound
//! ([`senloc_core::bound::crlb`]) on the reports the reporting rules give there, worked out
//! here look by look; a second pass never raises a point's error and lowers it where it is
//! heard; a sensor's prediction is its own, whatever other sensors are listed.

use senloc_app::plan::{Area, Grid, grid, plan, plan_with};
use senloc_core::{Observation, SensorData, TargetPass, Track};
use senloc_sim::route::Route;
use senloc_sim::survey::{PlanNoise, PlanRules, Suggestion, Worst};

/// East along y = 0 at 200 m, 50 m/s for 160 s.
const EAST: &str = r#"
[[leg]]
id = "east"
course_deg = 90.0
x = -1000.0
y = 0.0
z = 200.0
speed = 50.0
duration_s = 160.0
"#;

/// North along x = 2000 at 200 m, 50 m/s for 100 s.
const NORTH: &str = r#"
[[leg]]
id = "north"
course_deg = 0.0
x = 2000.0
y = -1500.0
z = 200.0
speed = 50.0
duration_s = 100.0
"#;

const SIGMA_DEG: f64 = 0.5;

fn rules() -> PlanRules {
    PlanRules {
        range: 3000.0,
        delta: 0.5,
        interval: 2.5,
        max_reports: 50,
        sound_speed: 340.0,
        noise: PlanNoise::Constant(SIGMA_DEG.to_radians()),
        bin_width: 0.0,
        bias_known: false,
        track_sigma: 0.0,
        sensor_height: 0.0,
    }
}

fn route(text: &str) -> Route {
    Route::from_toml_str(text, None).unwrap()
}

/// The reports a sensor at `s` takes of a pass, by the rules as the planner documents
/// them: a look every `delta` of emission time from 0, the first look within `range`
/// (3-D) reported, then the first look at least `interval` after the last report while in
/// range, at most `max_reports`; each report received when its sound arrives.
fn reports_by_hand(track: &Track, s: [f64; 2], r: &PlanRules) -> Vec<Observation> {
    use senloc_core::Trajectory;
    let end = match track {
        Track::Sampled(t) => t.samples().last().unwrap().t,
        _ => unreachable!("a route's passes are sampled"),
    };
    let mut out: Vec<Observation> = Vec::new();
    let mut last: Option<f64> = None;
    let mut k = 0u32;
    loop {
        let tau = f64::from(k) * r.delta;
        if tau > end || out.len() == r.max_reports {
            break;
        }
        k += 1;
        let p = track.position(tau);
        let d = ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + p[2].powi(2)).sqrt();
        if d >= r.range || last.is_some_and(|t| tau - t < r.interval) {
            continue;
        }
        last = Some(tau);
        // The bearing does not enter the bound, only the time.
        out.push(Observation::new(tau + d / r.sound_speed, 0.0));
    }
    out
}

#[test]
fn the_grid_of_a_box_is_its_cell_centres() {
    let g = grid(&Area::Box([1000.0, 200.0, 3000.0, 1200.0]), 500.0).unwrap();
    let mut want = Vec::new();
    for y in [450.0, 950.0] {
        for x in [1250.0, 1750.0, 2250.0, 2750.0] {
            want.push([x, y]);
        }
    }
    assert_eq!(g.points, want);
    assert_eq!((g.ids, g.spacing), (None, Some(500.0)));
    // A spacing wider than the box leaves no point; none at all is no grid.
    assert!(grid(&Area::Box([0.0, 0.0, 100.0, 100.0]), 250.0).is_err());
    assert!(grid(&Area::Box([0.0, 0.0, 100.0, 100.0]), 0.0).is_err());
}

#[test]
fn the_predicted_error_at_a_point_is_the_core_bound() {
    let east = route(EAST);
    let r = rules();
    let g = grid(&Area::Box([1000.0, 200.0, 3000.0, 1200.0]), 500.0).unwrap();
    let points = g.points.clone();
    let o = plan(&east, &r, g, 20.0, &|| true).unwrap();
    assert_eq!(o.predictions.len(), points.len());
    let track = Track::Sampled(east.passes[0].track.clone());
    for (p, pred) in points.iter().zip(&o.predictions) {
        let reports = reports_by_hand(&track, *p, &r);
        assert_eq!(reports.len() as u32, pred.reports, "{p:?}");
        let data = SensorData {
            sensor: "s",
            passes: vec![TargetPass {
                target: "east",
                track: &track,
                reports: reports.into(),
            }],
        };
        let b = senloc_core::bound::crlb(
            &data,
            p[0],
            p[1],
            SIGMA_DEG.to_radians(),
            r.sound_speed,
            false,
        )
        .unwrap();
        assert!(
            (pred.rmse / b.rmse - 1.0).abs() < 1e-6,
            "{p:?}: plan {} vs bound {}",
            pred.rmse,
            b.rmse
        );
        let c = pred.cov.unwrap();
        for (a, e) in [
            (c[0][0], b.cov_xy[0][0]),
            (c[0][1], b.cov_xy[0][1]),
            (c[1][1], b.cov_xy[1][1]),
        ] {
            assert!((a - e).abs() < 1e-6 * b.rmse * b.rmse, "{p:?}: {a} vs {e}");
        }
        // The 95% radius lies between a line's 1.96 and a circle's 2.448 sigma.
        let l1 = 0.5 * (c[0][0] + c[1][1])
            + (0.25 * (c[0][0] - c[1][1]).powi(2) + c[0][1].powi(2)).sqrt();
        assert!(pred.r95 >= 1.959 * l1.sqrt() && pred.r95 <= 2.449 * l1.sqrt());
    }
    // The summary is the predictions'.
    let under = o.predictions.iter().filter(|p| p.r95 <= 20.0).count();
    assert_eq!(o.share_under, under as f64 / points.len() as f64);
    let worst = o.predictions.iter().map(|p| p.r95).fold(0.0, f64::max);
    assert_eq!((o.worst.max_r95, o.worst.unlocatable), (worst, 0));
}

#[test]
fn a_second_pass_lowers_the_error_and_never_raises_it() {
    let east = route(EAST);
    let north = route(NORTH);
    let r = rules();
    let area = Area::Box([1000.0, 200.0, 3000.0, 1200.0]);
    let one = plan(&east, &r, grid(&area, 250.0).unwrap(), 20.0, &|| true).unwrap();
    let leg = Suggestion {
        direction_deg: 0.0,
        offset_m: 0.0,
        height_m: 200.0,
        speed: 50.0,
        pass: north.passes[0].clone(),
        before: Worst::of([]),
        after: Worst::of([]),
        tried: 1,
    };
    let two = plan_with(&east, &leg, &r, grid(&area, 250.0).unwrap(), 20.0, &|| true).unwrap();
    assert_eq!(one.grid, two.grid);
    let mut lower = 0;
    for (a, b) in one.predictions.iter().zip(&two.predictions) {
        // Information only adds: the bound never grows (rounding aside).
        assert!(b.r95 <= a.r95 * (1.0 + 1e-9), "{a:?} -> {b:?}");
        assert!(b.reports > a.reports, "every point hears the north pass");
        lower += usize::from(b.r95 < 0.9 * a.r95);
    }
    // The crossing pass fixes the range along the first: most points gain a lot.
    assert!(lower * 2 > one.predictions.len(), "{lower}");
    assert!(two.worst.max_r95 < one.worst.max_r95);
    assert!(two.median_r95 < one.median_r95);
}

#[test]
fn a_sensors_prediction_is_its_own() {
    // A sensor's bound depends on its reports only: more sensors listed change no other's,
    // and each is the grid's at its position.
    let east = route(EAST);
    let r = rules();
    let box_grid = grid(&Area::Box([1000.0, 200.0, 3000.0, 1200.0]), 500.0).unwrap();
    let on_grid = plan(&east, &r, box_grid.clone(), 20.0, &|| true).unwrap();
    let sensors = |n: usize| {
        Area::Points(
            box_grid.points[..n]
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("S{i}"), *p))
                .collect(),
        )
    };
    let few = plan(&east, &r, grid(&sensors(2), 0.0).unwrap(), 20.0, &|| true).unwrap();
    let all = plan(&east, &r, grid(&sensors(8), 0.0).unwrap(), 20.0, &|| true).unwrap();
    assert_eq!(
        few.grid,
        Grid {
            points: box_grid.points[..2].to_vec(),
            ids: Some(vec!["S0".into(), "S1".into()]),
            spacing: None,
        }
    );
    assert_eq!(few.predictions[..], all.predictions[..2]);
    assert_eq!(all.predictions, on_grid.predictions);
}
