//! What senloc's test suites share (a dev-dependency only, never published): the report's
//! appendix A field, reports made exactly, Monte Carlo summaries, and the growth ratio of a
//! path's time (how the tests tell a linear path from a quadratic one without timing it).
//!
//! The reports are made by bisection on the propagation equation, not by the library's
//! closed form or segment walk, so a test that locates them checks the library's model
//! rather than reusing it.
//!
//! With the feature `oas`, the module `oas` holds HTTP answers to an OpenAPI document: the one
//! checker of the station's suites and the CLI's.

#[cfg(feature = "oas")]
pub mod oas;

use senloc_core::angle::bearing;
use senloc_core::{Leg, Observation, SensorData, TargetPass, Track, Trajectory};

/// The speed of sound at 15 C (m/s): `331.36 + 0.6096 * 15`, the report's eq. 13.
pub const C_15C: f64 = 340.504;

/// A straight leg at a constant speed through `through` at t = 0, `z` above the sensors.
pub fn leg(course_deg: f64, speed: f64, through: [f64; 2], z: f64) -> Track {
    Track::Leg(Leg {
        course: course_deg.to_radians(),
        speed,
        x_ref: through[0],
        y_ref: through[1],
        t_ref: 0.0,
        z,
    })
}

/// The report's appendix A field: the target flies east at 50 m/s, 200 m up, through the
/// origin at t = 0; the sensors stand 100, 500 and 1000 m north of the track at x = 2500.
pub struct AppendixA {
    pub track: Track,
    pub sensors: [(&'static str, [f64; 2]); 3],
}

/// The appendix A field (`examples/appendix-a.toml` describes the same).
pub fn appendix_a() -> AppendixA {
    AppendixA {
        track: leg(90.0, 50.0, [0.0, 0.0], 200.0),
        sensors: [
            ("DR100", [2500.0, 100.0]),
            ("DR500", [2500.0, 500.0]),
            ("DR1000", [2500.0, 1000.0]),
        ],
    }
}

/// The delay `d` of the sound heard at `s` at time `t`, and where the air had carried its
/// wavefront's centre: the root of `|p(t - d) + w d - s| = c d` by bisection. The left side
/// minus the right falls strictly from `d = 0` while the target is subsonic in the air.
pub fn emission(
    track: &impl Trajectory,
    s: [f64; 3],
    t: f64,
    c: f64,
    w: [f64; 2],
) -> (f64, [f64; 3]) {
    let centre = |d: f64| {
        let p = track.position(t - d);
        [p[0] + w[0] * d, p[1] + w[1] * d, p[2]]
    };
    let f = |d: f64| {
        let a = centre(d);
        ((a[0] - s[0]).powi(2) + (a[1] - s[1]).powi(2) + (a[2] - s[2]).powi(2)).sqrt() - c * d
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while f(hi) > 0.0 && hi < 1e9 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let d = 0.5 * (lo + hi);
    (d, centre(d))
}

/// Noise-free reports of a sensor at `s` (on the ground) with bias `bias` (radians),
/// received at `times` in still air with sound at `c`.
pub fn exact_reports(
    track: &impl Trajectory,
    s: [f64; 2],
    bias: f64,
    times: &[f64],
    c: f64,
) -> Vec<Observation> {
    times
        .iter()
        .map(|&t| {
            let (_, p) = emission(track, [s[0], s[1], 0.0], t, c, [0.0, 0.0]);
            Observation::new(t, bearing(s[0], s[1], p[0], p[1]) + bias)
        })
        .collect()
}

/// `a, a + dt, ...` up to `b` (inclusive where it lands on it), by index so no error
/// accumulates.
pub fn times(a: f64, b: f64, dt: f64) -> Vec<f64> {
    let n = ((b - a) / dt + 1e-9).floor();
    if n.is_nan() || n < 0.0 {
        return Vec::new();
    }
    (0..=n as usize).map(|k| a + k as f64 * dt).collect()
}

/// One sensor's data: a single pass of target "t" (sensor "s").
pub fn one_pass(track: &Track, reports: Vec<Observation>) -> SensorData<'_> {
    SensorData {
        sensor: "s",
        passes: vec![TargetPass {
            target: "t",
            track,
            reports: reports.into(),
        }],
    }
}

/// Mean and standard error of the mean.
pub fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// The share of `hits` in `n` trials and its binomial standard error.
pub fn share(hits: usize, n: usize) -> (f64, f64) {
    let p = hits as f64 / n as f64;
    (p, (p * (1.0 - p) / n as f64).sqrt())
}

/// The least of three timings (s) of `f` run `times` times.
fn best(f: &dyn Fn(), times: usize) -> f64 {
    (0..3)
        .map(|_| {
            let t = std::time::Instant::now();
            for _ in 0..times {
                f();
            }
            t.elapsed().as_secs_f64() / times as f64
        })
        .fold(f64::INFINITY, f64::min)
        .max(1e-9)
}

/// How many times as long `large` (ten times `small`) takes: no time is asserted, only the
/// growth, so a test of a linear path asks for a ratio under 20. The small one is timed ten
/// times over, so that both timings are as long and a machine shared with other work
/// (builds, the other tests) slows both alike; the least ratio of a few tries, so that a
/// moment of it does not fail a linear path, while a quadratic one (a ratio near 100) fails
/// every try.
pub fn growth(small: &dyn Fn(), large: &dyn Fn()) -> f64 {
    let mut least = f64::INFINITY;
    for _ in 0..10 {
        least = least.min(best(large, 1) / best(small, 10));
        if least < 20.0 {
            break;
        }
    }
    least
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bisection_meets_the_propagation_equation() {
        let f = appendix_a();
        let s = [2500.0, 500.0, 0.0];
        for t in [0.0, 50.0, 120.0] {
            let (d, a) = emission(&f.track, s, t, C_15C, [3.0, -2.0]);
            let r = ((a[0] - s[0]).powi(2) + (a[1] - s[1]).powi(2) + a[2].powi(2)).sqrt();
            assert!((r - C_15C * d).abs() < 1e-6, "{r} vs {}", C_15C * d);
            let p = f.track.position(t - d);
            assert!((a[0] - p[0] - 3.0 * d).abs() < 1e-9);
        }
    }

    #[test]
    fn times_land_on_both_ends() {
        let v = times(0.0, 1.0, 0.1);
        assert_eq!(v.len(), 11);
        assert!((v[10] - 1.0).abs() < 1e-12);
        assert!(times(2.0, 1.0, 0.5).is_empty());
    }
}
