//! The shared pipeline against independent expectations: a field simulated by senloc-sim
//! (seeded) is located within its 95% ellipses as often as they promise; moving the whole
//! field moves every answer by as much; a field on the earth is located at its latitude
//! and longitude, its bias against true north; a bad sensor fails alone, counted with its
//! reason, and a report the track cannot place is skipped with its own; linear paths at
//! scale, whatever the sensor count; a solve of some sensors of a field gives each the
//! answer a solve of all gives it.

use senloc_app::{Located, rays};
use senloc_core::warning::Warning;
use senloc_core::{Observation, SampledTrack, Track, TrackSample};
use senloc_io::{Dataset, SensorPass, SensorReports, SensorResult};

/// `n` sensors of one report each, and their answers in the reverse of the file's order.
fn many(n: usize) -> (Dataset, Located) {
    let track = Track::Sampled(
        SampledTrack::new(vec![
            TrackSample {
                t: 0.0,
                x: -1000.0,
                y: 0.0,
                z: 0.0,
            },
            TrackSample {
                t: 100.0,
                x: 1000.0,
                y: 0.0,
                z: 0.0,
            },
        ])
        .unwrap(),
    );
    let ds = Dataset {
        tracks: vec![("T".into(), track)],
        sensors: (0..n)
            .map(|i| SensorReports {
                id: format!("s{i}"),
                passes: vec![SensorPass {
                    track_index: 0,
                    reports: vec![Observation::new(50.0, std::f64::consts::PI)],
                    lines: vec![i + 2],
                }],
                skipped: Vec::new(),
            })
            .collect(),
    };
    let done = Located {
        ok: (0..n)
            .rev()
            .map(|i| SensorResult {
                id: format!("s{i}"),
                x: 0.0,
                y: 100.0 + i as f64,
                ..SensorResult::default()
            })
            .collect(),
        ..Located::default()
    };
    (ds, done)
}

#[test]
fn rays_are_linear_in_the_sensors() {
    // Sensors located in the reverse of the file's order: a search through the sensors
    // per located one grows 100-fold from 5,000 to 50,000 sensors; one lookup each,
    // 10-fold.
    let (ds, done) = many(50_000);
    let out = rays(&ds, &done, f64::INFINITY);
    assert_eq!(out.len(), 50_000);
    // The first ray is the first located sensor's: straight down to the track.
    assert_eq!(out[0].sensor, "s49999");
    assert!((out[0].to[1] - 0.0).abs() < 1e-6, "{:?}", out[0]);
    let (small_ds, small_done) = many(5_000);
    let ratio = senloc_testkit::growth(
        &|| {
            rays(&small_ds, &small_done, f64::INFINITY);
        },
        &|| {
            rays(&ds, &done, f64::INFINITY);
        },
    );
    assert!(
        ratio < 20.0,
        "rays of 10 times the sensors took {ratio:.1} times as long"
    );
}

/// A field of sensors heard along a straight track, one of them far noisier than the rest
/// (the field's median then warns on it), as a loaded data set in local metres.
fn field() -> senloc_io::Loaded {
    let c = 340.0;
    let track = senloc_testkit::leg(90.0, 50.0, [0.0, 0.0], 200.0);
    let times = senloc_testkit::times(-60.0, 60.0, 1.0);
    let sensors: Vec<SensorReports> = (0..7)
        .map(|i| {
            let s = [-1500.0 + 500.0 * i as f64, 300.0 + 150.0 * (i % 3) as f64];
            let mut reports = senloc_testkit::exact_reports(&track, s, 0.05 * i as f64, &times, c);
            // A deterministic wobble, 30 times larger on sensor 5.
            let scale = if i == 5 { 0.3 } else { 0.01 };
            for (k, o) in reports.iter_mut().enumerate() {
                o.bearing += scale * (((k * 7 + i * 3) % 11) as f64 - 5.0).to_radians() / 5.0;
            }
            let lines = (0..reports.len()).map(|k| 2 + k + 1000 * i).collect();
            SensorReports {
                id: format!("S{i}"),
                passes: vec![SensorPass {
                    track_index: 0,
                    reports,
                    lines,
                }],
                skipped: Vec::new(),
            }
        })
        .collect();
    crate::util::loaded(Dataset {
        tracks: vec![("T".into(), track)],
        sensors,
    })
}

fn ml_settings() -> senloc_app::LocateSettings {
    senloc_app::LocateSettings {
        method: senloc_app::Method::Ml,
        classic: senloc_core::classic::ClassicOptions::default(),
        ml: senloc_core::ml::MlOptions {
            sound_speed: 340.0,
            ..senloc_core::ml::MlOptions::default()
        },
        temperature_c: None,
    }
}

/// Whether a record's warning is the field's median one, by its variant.
fn is_noisy(w: &senloc_io::WarningNote) -> bool {
    matches!(w.typed(), Some(Warning::WorseThanField { .. }))
}

#[test]
fn some_sensors_get_the_answers_a_solve_of_all_gives_them() {
    use senloc_app::pipeline::{flag_noisy, median_rms};
    let l = field();
    let s = ml_settings();
    let all = senloc_app::locate(&l, &s, true);
    assert_eq!(all.ok.len(), 7);
    // The noisy sensor is told so by the field's median.
    assert!(all.ok[5].warnings.iter().any(is_noisy));
    let which = [5, 1, 3];
    let some = senloc_app::locate_sensors(&l, &which, &s, true);
    let ids: Vec<&str> = some.ok.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["S5", "S1", "S3"]);
    // Without the field, no median warning; given the field's median, the same records.
    assert!(
        some.ok
            .iter()
            .flat_map(|r| &r.warnings)
            .all(|w| !is_noisy(w))
    );
    let median = median_rms(all.ok.iter().filter_map(|r| r.rms_residual_deg));
    for (mut r, &i) in some.ok.into_iter().zip(&which) {
        flag_noisy(&mut r, median);
        assert_eq!(
            serde_json::to_value(&r).unwrap(),
            serde_json::to_value(&all.ok[i]).unwrap()
        );
    }
    // Each sensor's residuals, as the solve of all gives them.
    for id in ["S5", "S1", "S3"] {
        let mine: Vec<_> = some.residuals.iter().filter(|r| r.sensor == id).collect();
        let theirs: Vec<_> = all.residuals.iter().filter(|r| r.sensor == id).collect();
        assert_eq!(mine.len(), 121);
        assert_eq!(mine, theirs);
    }
    // An index past the field is no sensor.
    let none = senloc_app::locate_sensors(&l, &[99], &s, true);
    assert!(none.ok.is_empty() && none.failed.is_empty());
}

#[test]
fn the_field_median_warning_is_replaced_by_its_variant_not_its_text() {
    use senloc_app::pipeline::flag_noisy;
    use senloc_io::Note;
    let stale = Warning::WorseThanField {
        rms_deg: 2.0,
        median_deg: 0.1,
    };
    // A text that reads exactly as a median warning: read back from a file, it is what it
    // was written as, and no longer the pipeline's to replace.
    let lookalike = "the rms residual, 2 degrees, is 20 times the field's median (0.1 \
                     degrees): this sensor fits far worse than the others; a mirrored or \
                     misread sensor, reports of another target, or its clock off?";
    assert_eq!(stale.to_string(), lookalike);
    let other = Warning::NotConverged { iterations: 7 };
    let mut r = SensorResult {
        id: "S".into(),
        rms_residual_deg: Some(3.0),
        warnings: vec![
            Note::Typed(stale),
            Note::Typed(other.clone()),
            lookalike.into(),
        ],
        ..SensorResult::default()
    };
    // A new median: the old warning goes wherever it was, the new one comes last, with the
    // record's rms over the median given (3 / 0.25 = 12 times).
    flag_noisy(&mut r, Some(0.25));
    let now = Warning::WorseThanField {
        rms_deg: 3.0,
        median_deg: 0.25,
    };
    assert_eq!(
        r.warnings,
        vec![
            Note::Typed(other.clone()),
            lookalike.into(),
            Note::Typed(now.clone())
        ]
    );
    // Once more with the same median: still one, not two.
    flag_noisy(&mut r, Some(0.25));
    assert_eq!(r.warnings.iter().filter(|w| is_noisy(w)).count(), 1);
    // Within five times the median, or with no median, none; the others stay.
    flag_noisy(&mut r, Some(0.6));
    assert_eq!(
        r.warnings,
        vec![Note::Typed(other.clone()), lookalike.into()]
    );
    flag_noisy(&mut r, Some(0.25));
    flag_noisy(&mut r, None);
    assert_eq!(r.warnings, vec![Note::Typed(other), lookalike.into()]);
}

#[test]
fn latest_rays_are_the_last_of_each_sensors_rays() {
    let l = field();
    let done = senloc_app::locate(&l, &ml_settings(), false);
    let every = rays(&l.dataset, &done, 340.0);
    let latest = senloc_app::latest_rays(&l.dataset, &done, 340.0, 3);
    assert_eq!(latest.len(), 7 * 3);
    for r in &done.ok {
        let mine: Vec<_> = every.iter().filter(|x| x.sensor == r.id).collect();
        let want = &mine[mine.len() - 3..];
        let got: Vec<_> = latest.iter().filter(|x| x.sensor == r.id).collect();
        assert_eq!(got, want);
        // The latest are the last reports heard: 58, 59 and 60 s.
        let times: Vec<f64> = got.iter().map(|x| x.time).collect();
        assert_eq!(times, [58.0, 59.0, 60.0]);
    }
}

/// The report's appendix A field (one target, sensors 100, 500 and 1000 m off its track).
const APPENDIX_A: &str = include_str!("../../../../examples/appendix-a.toml");

/// XK of the simulated noise: sigma = XK sqrt(D + 1) radians, 0.06 to 0.3 degrees over
/// the ranges the sensors hear the target at.
const XK: f64 = 1e-4;

/// Appendix A simulated with noise XK by senloc-sim (seeded), as a loaded data set; the
/// truth; the speed of sound the locator is told; the track's last time.
fn simulated(seed: u64) -> (senloc_io::Loaded, Vec<senloc_sim::Truth>, f64, f64) {
    let mut sc = senloc_sim::Scenario::from_toml_str(APPENDIX_A).unwrap();
    sc.noise.k = XK;
    let sim = senloc_sim::simulate(&sc, seed).unwrap();
    let tracks = sim.locator_tracks();
    let end = sim.tracks[0].1.samples().last().unwrap().t;
    let sensors = sim
        .truth
        .iter()
        .enumerate()
        .map(|(i, t)| SensorReports {
            id: t.sensor.clone(),
            passes: tracks
                .iter()
                .enumerate()
                .filter_map(|(j, (target, _))| {
                    let reports = sim.observations(&t.sensor, target);
                    let lines = (0..reports.len()).map(|k| 2 + k + 1000 * i).collect();
                    (!reports.is_empty()).then_some(SensorPass {
                        track_index: j,
                        reports,
                        lines,
                    })
                })
                .collect(),
            skipped: Vec::new(),
        })
        .collect();
    let l = crate::util::loaded(Dataset { tracks, sensors });
    (l, sim.truth, sim.locator.sound_speed, end)
}

/// The settings `senloc demo` locates a noisy appendix A with: the bias estimated, ml told
/// that the noise grows with range.
fn sim_settings(method: senloc_app::Method, c: f64) -> senloc_app::LocateSettings {
    senloc_app::LocateSettings {
        method,
        classic: senloc_core::classic::ClassicOptions {
            sound_speed: c,
            ..senloc_core::classic::ClassicOptions::default()
        },
        ml: senloc_core::ml::MlOptions {
            sound_speed: c,
            noise: senloc_core::ml::NoiseModel::SqrtRange,
            ..senloc_core::ml::MlOptions::default()
        },
        temperature_c: None,
    }
}

/// Whether a point lies inside a record's 95% ellipse, from the ellipse's own axes (the
/// major axis along the compass direction `orientation_deg`), not from its covariance.
fn inside_ellipse(r: &SensorResult, p: [f64; 2]) -> bool {
    let e = r.ellipse95.as_ref().expect("an ml record has its ellipse");
    let (s, c) = e.orientation_deg.to_radians().sin_cos();
    let (dx, dy) = (p[0] - r.x, p[1] - r.y);
    let along = dx * s + dy * c;
    let across = dx * c - dy * s;
    (along / e.semi_major_m).powi(2) + (across / e.semi_minor_m).powi(2) <= 1.0
}

#[test]
fn a_simulated_field_is_located_within_its_ellipses() {
    // 20 seeds of 3 sensors: a 95% ellipse holds the truth in 57 of 60 on average; 51 or
    // more holds with probability 0.999 where the ellipses are right, and fails where they
    // are half as wide (coverage 53%).
    let (mut inside, mut n) = (0, 0);
    for seed in 1..=20 {
        let (l, truth, c, _) = simulated(seed);
        let done = senloc_app::locate(&l, &sim_settings(senloc_app::Method::Ml, c), false);
        assert!(done.failed.is_empty(), "seed {seed}: {:?}", done.failed);
        assert_eq!(done.ok.len(), 3);
        for (r, t) in done.ok.iter().zip(&truth) {
            assert_eq!(r.id, t.sensor);
            n += 1;
            inside += usize::from(inside_ellipse(r, [t.x, t.y]));
            // No answer is wildly off its own covariance: d' C^-1 d of 20 is a chance of
            // 5e-5 for a correct covariance.
            let (sx, sy, cxy) = (r.sd_x.unwrap(), r.sd_y.unwrap(), r.cov_xy.unwrap());
            let det = sx * sx * sy * sy - cxy * cxy;
            let (dx, dy) = (t.x - r.x, t.y - r.y);
            let d2 = (dx * dx * sy * sy - 2.0 * dx * dy * cxy + dy * dy * sx * sx) / det;
            assert!(d2 < 20.0, "seed {seed} {}: d2 {d2}, {r:?}", r.id);
            // The truth's bias is 0.
            assert!(r.bias_deg.abs() < 1.0, "seed {seed} {}: {r:?}", r.id);
        }
    }
    assert_eq!(n, 60);
    assert!(inside >= 51, "{inside} of {n} inside their 95% ellipses");
}

#[test]
fn moving_the_field_moves_every_answer_by_as_much() {
    // The track moved 10 m (6 east, 8 north) with its sensors: every bearing is the same,
    // so each answer moves by (6, 8) and nothing else changes, whichever locator.
    let (l, _, c, _) = simulated(3);
    let mut moved = l.clone();
    for (_, t) in &mut moved.dataset.tracks {
        *t = t.translated(6.0, 8.0);
    }
    for method in [senloc_app::Method::Ml, senloc_app::Method::Classic] {
        let s = sim_settings(method, c);
        let a = senloc_app::locate(&l, &s, false);
        let b = senloc_app::locate(&moved, &s, false);
        assert_eq!(a.ok.len(), 3, "{method:?}: {:?}", a.failed);
        assert_eq!(b.ok.len(), 3, "{method:?}: {:?}", b.failed);
        for (a, b) in a.ok.iter().zip(&b.ok) {
            let tell = format!("{method:?} {}: {a:?} vs {b:?}", a.id);
            assert!((b.x - a.x - 6.0).abs() < 1e-6, "{tell}");
            assert!((b.y - a.y - 8.0).abs() < 1e-6, "{tell}");
            assert!((b.bias_deg - a.bias_deg).abs() < 1e-9, "{tell}");
            assert_eq!((a.n_reports, a.status), (b.n_reports, b.status), "{tell}");
            for (u, v) in [(a.sd_x, b.sd_x), (a.sd_y, b.sd_y)] {
                match (u, v) {
                    (Some(u), Some(v)) => assert!((u / v - 1.0).abs() < 1e-6, "{tell}"),
                    (u, v) => assert_eq!(u, v, "{tell}"),
                }
            }
        }
    }
}

#[test]
fn a_bad_sensor_fails_alone_and_skips_are_counted_with_their_reasons() {
    use senloc_io::dataset::{LoadSkip, LoadSkipReason};
    let (mut l, _, c, end) = simulated(5);
    let s = sim_settings(senloc_app::Method::Ml, c);
    let before = senloc_app::locate(&l, &s, false);
    assert_eq!(before.ok.len(), 3);
    let dr500 = l.dataset.sensors[1].clone();
    // TWO: two reports, fewer than the three unknowns (x, y, bias).
    let mut two = dr500.clone();
    two.id = "TWO".into();
    two.passes[0].reports.truncate(2);
    two.passes[0].lines.truncate(2);
    // LATE: DR500's reports, three heard 1000 s after the track's last fix (the track
    // cannot say where their sound left), and a row the reader skipped.
    let mut late = dr500.clone();
    late.id = "LATE".into();
    for k in 0..3 {
        let pass = &mut late.passes[0];
        pass.reports
            .push(senloc_core::Observation::new(end + 1000.0 + k as f64, 0.5));
        pass.lines.push(5000 + k);
    }
    late.skipped.push(LoadSkip {
        line: 4999,
        reason: LoadSkipReason::BadRow {
            field: Some("bearing".into()),
            message: "not a number".into(),
        },
    });
    l.dataset.sensors.insert(1, two);
    l.dataset.sensors.push(late);
    let done = senloc_app::locate(&l, &s, false);
    let ids: Vec<&str> = done.ok.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["DR100", "DR500", "DR1000", "LATE"]);
    assert_eq!(done.failed.len(), 1);
    let f = &done.failed[0];
    assert_eq!((f.id.as_str(), f.n_reports, f.n_skipped), ("TWO", 2, 0));
    assert!(f.error.contains("at least 3 are needed"), "{}", f.error);
    // The others answer as they did without the bad sensor.
    for (a, b) in before.ok.iter().zip(&done.ok) {
        assert_eq!(a.id, b.id);
        assert_eq!((a.x, a.y, a.bias_deg), (b.x, b.y, b.bias_deg), "{}", a.id);
    }
    // LATE is DR500 on the reports the track places, its skips counted by reason with
    // their lines, the reader's first.
    let r = &done.ok[3];
    assert_eq!(
        (r.x, r.y, r.bias_deg),
        (done.ok[1].x, done.ok[1].y, done.ok[1].bias_deg)
    );
    assert_eq!((r.n_reports, r.n_skipped), (dr500.n_reports(), 4));
    let groups: Vec<(&str, usize, &[usize])> = r
        .skipped
        .iter()
        .map(|g| (g.reason.as_str(), g.count, g.lines.as_slice()))
        .collect();
    assert_eq!(
        groups,
        [
            ("bad_row", 1, &[4999][..]),
            ("emitted_after_track", 3, &[5000, 5001, 5002][..])
        ]
    );
}

#[test]
fn a_field_on_the_earth_is_located_at_its_latitude_and_longitude() {
    // A vehicle on the ground drives east through the frame's origin (55 N, 12 E); a
    // radio direction finder (no propagation delay) at 55.01 N, 12.04 E, 2.6 km east of
    // the origin, reports the true (geodesic, GeographicLib) azimuth to it every second.
    // The frame's north is 0.033 degrees off true north there; located on the earth, the
    // sensor is at its latitude and longitude, its bias 0 against true north, whether the
    // bias is estimated or given as 0.
    use geographiclib_rs::{Geodesic, InverseGeodesic};
    let g = Geodesic::wgs84();
    let frame = senloc_io::geo::LocalFrame::new(55.0, 12.0, 0.0).unwrap();
    let sensor = (55.01, 12.04);
    let track = senloc_testkit::leg(90.0, 20.0, [0.0, 0.0], 0.0);
    let reports: Vec<Observation> = senloc_testkit::times(-100.0, 400.0, 1.0)
        .into_iter()
        .map(|t| {
            use senloc_core::Trajectory;
            let p = track.position(t);
            let (lat, lon) = frame.ground_to_geodetic(p[0], p[1]);
            let (_s, azi1, _azi2, _a): (f64, f64, f64, f64) =
                g.inverse(sensor.0, sensor.1, lat, lon);
            Observation::new(t, azi1.to_radians())
        })
        .collect();
    let lines = (0..reports.len()).map(|k| k + 2).collect();
    let mut l = crate::util::loaded(Dataset {
        tracks: vec![("T".into(), track)],
        sensors: vec![SensorReports {
            id: "DF".into(),
            passes: vec![SensorPass {
                track_index: 0,
                reports,
                lines,
            }],
            skipped: Vec::new(),
        }],
    });
    l.frame = Some(frame);
    l.geodetic = true;
    for bias in [
        senloc_core::BiasMode::Estimate,
        senloc_core::BiasMode::Given(0.0),
    ] {
        let mut s = sim_settings(senloc_app::Method::Ml, f64::INFINITY);
        s.ml.noise = senloc_core::ml::NoiseModel::Constant;
        s.ml.bias = bias;
        let done = senloc_app::locate(&l, &s, false);
        assert_eq!(done.ok.len(), 1, "{bias:?}: {:?}", done.failed);
        let r = &done.ok[0];
        let (lat, lon) = (r.lat.unwrap(), r.lon.unwrap());
        let off: f64 = g.inverse(lat, lon, sensor.0, sensor.1);
        assert!(off < 0.01, "{bias:?}: {off} m off: {r:?}");
        // The plane's approximation leaves 1e-5 degrees, the convergence 3,000 times that.
        assert!(r.bias_deg.abs() < 1e-4, "{bias:?}: {r:?}");
        // True north's grid azimuth east of the origin: the meridians converge, by the
        // longitude difference times the sine of the latitude, westward.
        let conv = r.convergence_deg.unwrap();
        let want = -0.04 * 55.005f64.to_radians().sin();
        assert!((conv - want).abs() < 1e-4, "{conv} vs {want}");
        assert_eq!((r.origin_lat, r.origin_lon), (Some(55.0), Some(12.0)));
    }
}
