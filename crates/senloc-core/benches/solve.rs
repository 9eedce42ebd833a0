//! One sensor's solve: the 1975 SPL and the modern locator on the appendix A field, and
//! the modern locator on a sensor of the field `senloc bench locate` simulates, screened
//! and with its diagnostics as `senloc locate` runs it (`cargo bench -p senloc-core`).

use criterion::{Criterion, criterion_group, criterion_main};
use senloc_core::angle::bearing;
use senloc_core::classic::{ClassicOptions, locate_classic};
use senloc_core::ml::{Loss, MlOptions, locate_ml};
use senloc_core::propagation::emission_time;
use senloc_core::screen::locate_screened;
use senloc_core::{
    Leg, Observation, SampledTrack, SensorData, TargetPass, Track, TrackSample, Trajectory,
};
use std::hint::black_box;

const C: f64 = 340.504;

/// A sensor 500 m off the appendix A track, a report a second, a fixed pseudo-noise.
fn field(track: &Track) -> Vec<Observation> {
    let s = (2500.0, 500.0);
    (0..108)
        .map(|i| {
            let t = i as f64;
            let tau = emission_time(track, [s.0, s.1, 0.0], t, C).unwrap_or(t);
            let p = track.position(tau);
            let noise = 0.01 * (1.7 * t).sin();
            Observation::new(t, bearing(s.0, s.1, p[0], p[1]) + 0.05 + noise)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let leg = Leg {
        course: 90f64.to_radians(),
        speed: 50.0,
        x_ref: 0.0,
        y_ref: 0.0,
        t_ref: 0.0,
        z: 200.0,
    };
    let samples: Vec<TrackSample> = (-20..=240)
        .map(|i| {
            let t = f64::from(i) * 0.5;
            let p = leg.position(t);
            TrackSample {
                t,
                x: p[0],
                y: p[1],
                z: p[2],
            }
        })
        .collect();
    let tracks = [
        ("leg", Track::Leg(leg)),
        (
            "sampled",
            Track::Sampled(SampledTrack::new(samples).expect("track")),
        ),
    ];
    for (name, track) in &tracks {
        let reports = field(track);
        let data = SensorData {
            sensor: "s",
            passes: vec![TargetPass {
                target: "t",
                track,
                reports: reports.into(),
            }],
        };
        let ml = MlOptions {
            sound_speed: C,
            ..MlOptions::default()
        };
        c.bench_function(&format!("ml/{name}/108 reports"), |b| {
            b.iter(|| locate_ml(black_box(&data), &ml))
        });
        let huber = MlOptions {
            loss: Loss::HUBER,
            ..ml
        };
        c.bench_function(&format!("ml-huber/{name}/108 reports"), |b| {
            b.iter(|| locate_ml(black_box(&data), &huber))
        });
        let classic = ClassicOptions {
            sound_speed: C,
            ..ClassicOptions::default()
        };
        c.bench_function(&format!("classic/{name}/108 reports"), |b| {
            b.iter(|| locate_classic(black_box(&data), &classic))
        });
    }
}

/// One sensor of the 10,000 x 60 field, located as the pipeline's `locate_sensor` does
/// with the default settings: screened by emission time, ml with its diagnostics.
fn bench_field(c: &mut Criterion) {
    let sim = senloc_sim::simulate(
        &senloc_sim::scenario::bench_field(10_000, 60).expect("the bench field"),
        1,
    )
    .expect("simulation");
    let tracks = sim.locator_tracks();
    let ml = MlOptions {
        sound_speed: sim.locator.sound_speed,
        ..MlOptions::default()
    };
    let cs = ml.sound_speed;
    for t in [1234, 5001, 7778].map(|i| &sim.truth[i]) {
        let data = sim.sensor_data(&t.sensor, &tracks);
        let n = data.n_reports();
        c.bench_function(&format!("ml/field {}/{n} reports", t.sensor), |b| {
            b.iter(|| {
                locate_screened(
                    black_box(&data),
                    cs,
                    |d| locate_ml(d, &ml),
                    |m| ([m.x, m.y], Some(m.emission_times.clone())),
                )
            })
        });
    }
}

criterion_group!(benches, bench, bench_field);
criterion_main!(benches);
