//! Simulate the appendix A fields noise-free and locate every sensor with the 1975 SPL.

use crate::util::example as load;
use senloc_core::angle::wrap_pi;
use senloc_core::classic::locate_classic;
use senloc_sim::{BiasSpec, Scenario, simulate};

fn check(mut sc: Scenario, bias: BiasSpec, tol_m: f64) {
    sc.locate.bias = bias;
    let sim = simulate(&sc, 1).unwrap();
    let tracks = sim.locator_tracks();
    for t in &sim.truth {
        let data = sim.sensor_data(&t.sensor, &tracks);
        let opts = sim.locator.options_for(t.bias_deg.to_radians());
        let s = locate_classic(&data, &opts).unwrap();
        let err = (s.x - t.x).hypot(s.y - t.y);
        let berr = wrap_pi(s.bias - t.bias_deg.to_radians()).to_degrees();
        eprintln!(
            "{:?} {}: ({:.3}, {:.3}) {:.3} m off, bias {:.4} deg off",
            bias, t.sensor, s.x, s.y, err, berr
        );
        assert!(err < tol_m, "{}: {err} m off", t.sensor);
        if bias == BiasSpec::Estimate {
            assert!(berr.abs() < 0.5, "{}: bias {berr} deg off", t.sensor);
        }
    }
    // The convenience loop gives the same answers.
    for (id, r) in sim.locate_classic_each() {
        let t = sim.truth.iter().find(|t| t.sensor == id).unwrap();
        let s = r.unwrap();
        assert!((s.x - t.x).hypot(s.y - t.y) < tol_m);
    }
}

#[test]
fn appendix_a_bias_given_within_1m() {
    check(load("appendix-a.toml"), BiasSpec::OffsetDeg(0.0), 1.0);
}

#[test]
fn appendix_a_bias_estimated() {
    check(load("appendix-a.toml"), BiasSpec::Estimate, 1.0);
}

#[test]
fn appendix_a_with_sensor_biases() {
    let mut sc = load("appendix-a.toml");
    for (s, b) in sc.sensors.iter_mut().zip([-25.0, 9.0, 3.0]) {
        s.bias_deg = b;
    }
    check(sc.clone(), BiasSpec::OffsetDeg(0.0), 1.0);
    check(sc, BiasSpec::Estimate, 1.0);
}

#[test]
fn two_targets_bias_given_and_estimated() {
    check(
        load("appendix-a-two-targets.toml"),
        BiasSpec::OffsetDeg(0.0),
        1.0,
    );
    check(load("appendix-a-two-targets.toml"), BiasSpec::Estimate, 1.0);
}

#[test]
fn a_bias_error_moves_the_answer() {
    // Table 1 runs 2-9: with the bias set wrong SPL misses by tens of metres per degree.
    let mut sc = load("appendix-a.toml");
    sc.locate.bias = BiasSpec::OffsetDeg(5.0);
    let sim = simulate(&sc, 1).unwrap();
    for (id, r) in sim.locate_classic_each() {
        let t = sim.truth.iter().find(|t| t.sensor == id).unwrap();
        let s = r.unwrap();
        let err = (s.x - t.x).hypot(s.y - t.y);
        eprintln!("bias +5: {id} {err:.1} m off (Table 1 run 4: 21, 63, 108)");
        assert!(err > 5.0);
    }
}
