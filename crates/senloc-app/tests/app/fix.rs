//! Emitter fixes through `fix_observations` as `senloc fix` runs them on an observations
//! file: exact bearings from three known stations land on the source, in local metres and
//! (geodesic azimuths) on the earth; a group that cannot be fixed fails alone, with its
//! reason, and the others are fixed in file order.

use senloc_app::fix::{FixSettings, FixStatus, GroupOutcome, fix_observations};
use senloc_core::fix::FixOptions;

/// The compass bearing (degrees) from `from` toward `to`, in local metres.
fn bearing_deg(from: [f64; 2], to: [f64; 2]) -> f64 {
    (to[0] - from[0]).atan2(to[1] - from[1]).to_degrees()
}

const STATIONS: [[f64; 2]; 3] = [[0.0, 0.0], [5000.0, 0.0], [2000.0, 4500.0]];

/// An observations file: group A (the source at `a`, seen from the three stations), group
/// B (one bearing: no fix), group C (the source at `c`).
fn observations(a: [f64; 2], c: [f64; 2]) -> String {
    let mut text = String::from("group,x,y,bearing\n");
    for s in STATIONS {
        text.push_str(&format!("A,{},{},{}\n", s[0], s[1], bearing_deg(s, a)));
    }
    text.push_str(&format!("B,0,0,{}\n", bearing_deg([0.0, 0.0], a)));
    for s in STATIONS {
        text.push_str(&format!("C,{},{},{}\n", s[0], s[1], bearing_deg(s, c)));
    }
    text
}

#[test]
fn exact_bearings_from_three_stations_land_on_the_source() {
    let (a, c) = ([1234.5, 1678.9], [3100.0, -2200.0]);
    let obs = senloc_io::observations::parse_observations(
        &observations(a, c),
        std::path::Path::new("obs.csv"),
    )
    .unwrap();
    let settings = FixSettings {
        options: FixOptions::default(),
        sigma_deg: Some(1.0),
        origin: None,
    };
    let run = fix_observations(obs, &settings).unwrap();
    assert!(run.frame.is_none());
    let groups: Vec<&str> = run.outcomes.iter().map(GroupOutcome::group).collect();
    assert_eq!(groups, ["A", "B", "C"]);
    let fixes: Vec<_> = run.fixes().collect();
    assert_eq!(fixes.len(), 2);
    for (f, want) in fixes.iter().zip([a, c]) {
        assert!(
            (f.x - want[0]).abs() < 1e-6 && (f.y - want[1]).abs() < 1e-6,
            "group {}: {} {} vs {want:?}",
            f.group,
            f.x,
            f.y
        );
        assert_eq!((f.n, f.n_used), (3, 3));
        assert!(!f.sigma_estimated);
        assert_eq!(f.sigma_deg, Some(1.0));
        assert!(f.ellipse95.is_some());
    }
    // The file's line of each group's first bearing (the header is line 1).
    assert_eq!((fixes[0].line, fixes[1].line), (2, 6));
    let failed: Vec<_> = run.failures().collect();
    assert_eq!(failed.len(), 1);
    assert_eq!((failed[0].group.as_str(), failed[0].n), ("B", 1));
    assert_eq!(failed[0].status, FixStatus::Failed);
    assert!(!failed[0].error.is_empty());
    let s = run.summary();
    assert_eq!((s.groups, s.failed, s.located + s.unreliable), (3, 1, 2));
}

#[test]
fn true_bearings_from_stations_on_the_earth_land_on_the_source() {
    // Stations about 5 km apart given as lat, lon; each bearing the geodesic azimuth to the
    // source (GeographicLib, not senloc's frame): solved in the stations' local frame with
    // each bearing turned by the meridians' convergence, the fix is the source to the
    // plane's approximation over 5 km (under a millimetre; without the convergence, 0.03
    // degrees here, it would be metres off).
    use geographiclib_rs::{Geodesic, InverseGeodesic};
    let g = Geodesic::wgs84();
    let stations = [(55.0, 12.0), (55.0, 12.08), (55.04, 12.03)];
    let source = (55.02, 12.05);
    let mut text = String::from("group,lat,lon,bearing\n");
    for (lat, lon) in stations {
        let (_s12, azi1, _azi2, _a12): (f64, f64, f64, f64) =
            g.inverse(lat, lon, source.0, source.1);
        text.push_str(&format!("E,{lat},{lon},{azi1}\n"));
    }
    let obs = senloc_io::observations::parse_observations(&text, std::path::Path::new("obs.csv"))
        .unwrap();
    assert!(obs.geodetic);
    let settings = FixSettings {
        options: FixOptions::default(),
        sigma_deg: Some(1.0),
        origin: None,
    };
    let run = fix_observations(obs, &settings).unwrap();
    let origin = run.origin.as_ref().unwrap();
    assert_eq!(origin.source, "the stations' centroid");
    let f = run.fixes().next().expect("a fix");
    let (lat, lon) = (f.lat.unwrap(), f.lon.unwrap());
    let off: f64 = g.inverse(lat, lon, source.0, source.1);
    assert!(off < 0.01, "{off} m from the source: {lat}, {lon}");
}

#[test]
fn the_settings_of_a_front_end_are_checked_once_here_and_named_its_way() {
    use senloc_app::fix::{DEFAULT_TUNING, FixEstimatorName, FixOpt};
    use senloc_core::fix::FixEstimator;
    let s = FixSettings::new(FixEstimatorName::Huber, 2.0, Some(3.0), None).unwrap();
    assert_eq!(s.options.estimator, FixEstimator::Huber(2.0));
    assert_eq!(s.options.sigma, Some(3f64.to_radians()));
    assert_eq!(s.sigma_deg, Some(3.0));
    // Every name the outputs give is an estimator, and the default tuning is Lenth's.
    for (name, e) in FixEstimatorName::ALL {
        assert_eq!(FixEstimatorName::from_name(name), Some(e));
        let s = FixSettings::new(e, DEFAULT_TUNING, None, None).unwrap();
        assert_eq!(s.options.estimator.name(), name);
    }
    assert_eq!(FixEstimatorName::from_name("median"), None);
    let flag = |o: FixOpt| match o {
        FixOpt::Tuning => "--tuning",
        FixOpt::Sigma => "--sigma",
    };
    // The tuning is checked whatever the estimator (a typo is caught before it matters).
    let e = FixSettings::new(FixEstimatorName::Mle, 0.0, None, None).unwrap_err();
    assert_eq!(e.render(flag), "--tuning 0: expected a positive constant");
    let e = FixSettings::new(FixEstimatorName::Mle, 1.5, Some(90.0), None).unwrap_err();
    assert_eq!(e.option, Some(FixOpt::Sigma));
    assert!(
        e.render(flag).starts_with("--sigma 90: "),
        "{}",
        e.render(flag)
    );
}
