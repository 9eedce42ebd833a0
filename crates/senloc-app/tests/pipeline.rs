//! The shared pipeline's invariants: linear paths at scale, whatever the sensor count; a
//! solve of some sensors of a field gives each the answer a solve of all gives it.

use senloc_app::{Located, rays};
use senloc_core::warning::Warning;
use senloc_core::{Observation, SampledTrack, Track, TrackSample};
use senloc_io::{Dataset, SensorPass, SensorReports, SensorResult};

#[test]
fn rays_are_linear_in_the_sensors() {
    // 200,000 sensors of one report each, located in the reverse of the file's order: a
    // search through the sensors per located one would be 2e10 string comparisons
    // (minutes); one lookup each is a fraction of a second. The bound is generous.
    let n = 200_000;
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
    let start = std::time::Instant::now();
    let out = rays(&ds, &done, f64::INFINITY);
    assert_eq!(out.len(), n);
    // The first ray is the first located sensor's: straight down to the track.
    assert_eq!(out[0].sensor, format!("s{}", n - 1));
    assert!((out[0].to[1] - 0.0).abs() < 1e-6, "{:?}", out[0]);
    assert!(
        start.elapsed().as_secs() < 60,
        "rays took {:?}",
        start.elapsed()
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
    senloc_io::Loaded {
        dataset: Dataset {
            tracks: vec![("T".into(), track)],
            sensors,
        },
        frame: None,
        epoch: None,
        epoch_source: None,
        origin_source: None,
        geodetic: false,
        origin_given: false,
        notes: Vec::new(),
        bad_rows: Vec::new(),
    }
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
