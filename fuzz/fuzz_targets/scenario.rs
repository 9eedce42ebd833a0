//! A scenario file through the simulator, then the modern locator on a few of its sensors.
//!
//! The simulator's work grows with the sensors times the steps a target takes to leave
//! them all (up to `MAX_STEPS`, 10^7): scenarios beyond a few thousand sensor-steps are
//! skipped here so that each input runs in milliseconds (the simulator's own bound is
//! issue 10's business, not the fuzzer's).
#![no_main]

use libfuzzer_sys::fuzz_target;
use senloc_core::Trajectory;
use senloc_core::ml::{MlOptions, locate_ml};
use senloc_sim::scenario::Scenario;
use senloc_sim::simulate::{real_legs, simulate};

const MAX_SENSORS: usize = 8;
const MAX_TARGETS: usize = 3;
const MAX_STEPS: f64 = 20_000.0;

/// Whether every target leaves every sensor within [`MAX_STEPS`] steps.
fn small(s: &Scenario) -> bool {
    let f = &s.field;
    if s.sensors.len() > MAX_SENSORS || s.targets.len() > MAX_TARGETS || f.max_reports > 500 {
        return false;
    }
    if !(f.delta_s > 0.0 && f.range_m.is_finite()) {
        return false;
    }
    real_legs(s).iter().zip(&s.targets).all(|((_, leg), t)| {
        let [x0, y0, z0] = leg.position(0.0);
        let far = s
            .sensors
            .iter()
            .map(|p| (p.x - x0).hypot(p.y - y0).hypot(z0))
            .fold(0.0, f64::max);
        let steps = (far + f.range_m) / (t.speed.abs() * f.delta_s) + f.freq_change_s / f.delta_s;
        steps.is_finite() && steps < MAX_STEPS
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(scenario) = Scenario::from_toml_str(text) else {
        return;
    };
    if !small(&scenario) {
        return;
    }
    let Ok(sim) = simulate(&scenario, scenario.default_seed()) else {
        return;
    };
    let tracks = sim.locator_tracks();
    let opts = MlOptions {
        sound_speed: sim.locator.sound_speed,
        ..MlOptions::default()
    };
    for t in sim.truth.iter().take(4) {
        let data = sim.sensor_data(&t.sensor, &tracks);
        let _ = locate_ml(&data, &opts);
    }
});
