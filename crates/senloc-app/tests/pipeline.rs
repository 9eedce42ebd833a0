//! The shared pipeline's invariants at scale: linear paths, whatever the sensor count.

use senloc_app::{Located, rays};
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
