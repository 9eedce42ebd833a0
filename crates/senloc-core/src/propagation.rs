//! The exact acoustic propagation delay: when did the sound heard at time t leave the target?
//!
//! The emission time `tau` for a reception at `t` solves `|p(tau) - s| = c (t - tau)`,
//! `tau <= t`. On a constant-velocity leg this is a quadratic with one admissible root while
//! the target is subsonic; on any other track we use a safeguarded Newton iteration on
//! `f(tau) = |p(tau) - s| - c (t - tau)`, whose derivative `u.v + c` is positive while the
//! target is subsonic, so the root is unique and bracketed.

use crate::error::CoreError;
use crate::track::{Leg, SampledTrack, Track, Trajectory};

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The delay `d = t - tau` of a target in uniform motion `p(tau) = p(t) - v d`, with
/// `q = p(t) - s`: the root `d >= 0` of `(c^2 - |v|^2) d^2 + 2 (q.v) d - |q|^2 = 0`.
fn linear_delay(q: [f64; 3], v: [f64; 3], c: f64) -> f64 {
    let k = c * c - dot(v, v);
    let qv = dot(q, v);
    let qq = dot(q, q);
    let root = (qv * qv + k * qq).sqrt();
    // Two algebraically equal forms; each is free of cancellation on its side of qv = 0.
    if qv >= 0.0 {
        if qq == 0.0 { 0.0 } else { qq / (qv + root) }
    } else {
        (root - qv) / k
    }
}

/// Where and how the target moved when the sound heard at a reception time left it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Emission {
    pub tau: f64,
    /// Position at emission.
    pub p: [f64; 3],
    /// Velocity at emission.
    pub v: [f64; 3],
}

/// Closed-form emission time on a leg, for a sensor at `s` (3-D) and reception at `t`.
pub fn emission_time_leg(leg: &Leg, s: [f64; 3], t: f64, c: f64) -> Result<f64, CoreError> {
    if !c.is_finite() {
        return Ok(t);
    }
    if leg.speed.abs() >= c {
        return Err(CoreError::Supersonic {
            speed: leg.speed.abs(),
            c,
        });
    }
    Ok(t - linear_delay(sub(leg.position(t), s), leg.velocity(t), c))
}

/// Emission on a sampled track, exact: the track is linear on each segment, so the root
/// on a segment is a quadratic's. Start on the segment of `t - |p(t) - s| / c`, solve
/// there, and step to the neighbouring segment while the root falls outside; since
/// `f(tau) = |p(tau) - s| - c (t - tau)` is continuous and increasing, the walk never turns
/// back. Beyond the ends the end segments are extended.
pub fn emission_sampled(
    tr: &SampledTrack,
    s: [f64; 3],
    t: f64,
    c: f64,
) -> Result<Emission, CoreError> {
    emission_sampled_from(tr, s, t, c, None).map(|(e, _)| e)
}

/// [`emission_sampled`] starting the walk on segment `start` (the answer of a nearby
/// earlier call, as a solver iterating on one report has), and returning the segment the
/// root lies on. With a good start this skips both searches.
pub fn emission_sampled_from(
    tr: &SampledTrack,
    s: [f64; 3],
    t: f64,
    c: f64,
    start: Option<usize>,
) -> Result<(Emission, usize), CoreError> {
    emission_in_wind_from(tr, s, t, c, [0.0, 0.0], start)
}

/// [`emission_sampled_from`] in a wind `w` (east, north; m/s): the air carries the sound,
/// so the wavefront that left the target at `p(tau)` is, at `t`, a sphere of radius
/// `c (t - tau)` about `p(tau) + w (t - tau)`. The emission time solves
/// `|s - p(tau) - w (t - tau)| = c (t - tau)`: on a segment of velocity `v` the same
/// quadratic as without wind, for the velocity `v - w` relative to the air, so the walk
/// and its proof stand with `|v - w| < c`.
pub fn emission_in_wind_from(
    tr: &SampledTrack,
    s: [f64; 3],
    t: f64,
    c: f64,
    w: [f64; 2],
    start: Option<usize>,
) -> Result<(Emission, usize), CoreError> {
    emission_in_wind_near(tr, s, t, c, w, start, None)
}

/// [`emission_in_wind_from`] with, where no `start` is given, the searches for the
/// segments of `t` and of the first guess at the emission begun from segment `near` (a
/// cursor: [`SampledTrack::segment_near`]) rather than over the whole track. The answer is
/// the same for any `near`. Inlined into the solver's evaluation: returned through
/// memory, its result cost more than its arithmetic.
#[inline(always)]
pub(crate) fn emission_in_wind_near(
    tr: &SampledTrack,
    s: [f64; 3],
    t: f64,
    c: f64,
    w: [f64; 2],
    start: Option<usize>,
    near: Option<usize>,
) -> Result<(Emission, usize), CoreError> {
    let smp = tr.samples();
    let air = |v: [f64; 3]| [v[0] - w[0], v[1] - w[1], v[2]];
    let (p_t, v_t, k_t) = match (start, near) {
        (Some(k), _) if k + 1 < smp.len() && c.is_finite() => {
            // The walk starts there: the state at t is not needed.
            ([0.0; 3], [0.0; 3], k)
        }
        (_, Some(n)) => tr.state_near(t, n),
        _ => {
            let (p, v) = tr.state(t);
            (p, v, tr.segment_of(t))
        }
    };
    if !c.is_finite() {
        return Ok((
            Emission {
                tau: t,
                p: p_t,
                v: v_t,
            },
            k_t,
        ));
    }
    let k = match start {
        Some(k) if k + 1 < smp.len() => k,
        _ => {
            // The root for the segment under t: exact on a straight stretch, so the walk
            // below usually ends where it starts.
            let guess = t - linear_delay(sub(p_t, s), air(v_t), c);
            tr.segment_near(guess, k_t)
        }
    };
    // Only the segments the sound comes from matter: one GPS glitch elsewhere on a long
    // track must not stop every sensor. What must be subsonic is the motion through the air.
    match emission_root_from(tr, s, t, c, w, k) {
        Ok((tau, k)) => Ok((emission_on_segment(tr, tau, k), k)),
        Err(k) => {
            let va = air(tr.segment_velocity(k));
            Err(CoreError::SupersonicSegment {
                speed: dot(va, va).sqrt(),
                c,
                from: smp[k].t,
                to: smp[k + 1].t,
            })
        }
    }
}

/// The emission at time `tau` on segment `k` of a sampled track (the walk's answer).
#[inline(always)]
pub(crate) fn emission_on_segment(tr: &SampledTrack, tau: f64, k: usize) -> Emission {
    let v = tr.segment_velocity(k);
    let a = &tr.samples()[k];
    let f = tau - a.t;
    Emission {
        tau,
        p: [a.x + f * v[0], a.y + f * v[1], a.z + f * v[2]],
        v,
    }
}

/// The walk from segment `k` (one the track has) to the segment the sound left from, with
/// sound at a finite `c`: the emission time and its segment, in registers where the solver
/// inlines it (a `Result` of an [`Emission`] went through memory, and reading it back cost
/// more than the root). `Err(k)`: segment `k`, one the sound comes from, is supersonic in
/// the air ([`emission_in_wind_near`] makes the error of it). The one walk of every
/// emission on a sampled track.
#[inline(always)]
pub(crate) fn emission_root_from(
    tr: &SampledTrack,
    s: [f64; 3],
    t: f64,
    c: f64,
    w: [f64; 2],
    mut k: usize,
) -> Result<(f64, usize), usize> {
    let smp = tr.samples();
    let mut dir = 0i8;
    loop {
        let (a, b) = (&smp[k], &smp[k + 1]);
        let v = tr.segment_velocity(k);
        let va = [v[0] - w[0], v[1] - w[1], v[2]];
        if dot(va, va) >= c * c {
            return Err(k);
        }
        let pk = [
            a.x + v[0] * (t - a.t),
            a.y + v[1] * (t - a.t),
            a.z + v[2] * (t - a.t),
        ];
        let tau = t - linear_delay(sub(pk, s), va, c);
        let below = tau < a.t && k > 0;
        let above = tau > b.t && k + 2 < smp.len();
        if below && dir <= 0 {
            k -= 1;
            dir = -1;
        } else if above && dir >= 0 {
            k += 1;
            dir = 1;
        } else {
            return Ok((tau, k));
        }
    }
}

/// Emission on any track in a wind `w` (east, north; m/s), extrapolating a sampled track
/// beyond its ends: see [`emission_in_wind_from`].
pub fn emission_in_wind(
    track: &Track,
    s: [f64; 3],
    t: f64,
    c: f64,
    w: [f64; 2],
) -> Result<Emission, CoreError> {
    match track {
        Track::Leg(l) => {
            let tau = if !c.is_finite() {
                t
            } else {
                let v = l.velocity(t);
                let va = [v[0] - w[0], v[1] - w[1], v[2]];
                let speed = dot(va, va).sqrt();
                if speed >= c {
                    return Err(CoreError::Supersonic { speed, c });
                }
                t - linear_delay(sub(l.position(t), s), va, c)
            };
            Ok(Emission {
                tau,
                p: l.position(tau),
                v: l.velocity(tau),
            })
        }
        Track::Sampled(tr) => emission_in_wind_from(tr, s, t, c, w, None).map(|(e, _)| e),
    }
}

/// Emission on any track, extrapolating a sampled track beyond its ends.
pub fn emission(track: &Track, s: [f64; 3], t: f64, c: f64) -> Result<Emission, CoreError> {
    match track {
        Track::Leg(l) => {
            let tau = emission_time_leg(l, s, t, c)?;
            Ok(Emission {
                tau,
                p: l.position(tau),
                v: l.velocity(tau),
            })
        }
        Track::Sampled(tr) => emission_sampled(tr, s, t, c),
    }
}

/// Emission time on any trajectory by safeguarded Newton (bisection when a step leaves the
/// bracket). Converges to the root to about 1e-12 s.
pub fn emission_time_newton<T: Trajectory + ?Sized>(
    track: &T,
    s: [f64; 3],
    t: f64,
    c: f64,
) -> Result<f64, CoreError> {
    if !c.is_finite() {
        return Ok(t);
    }
    let vmax = track.max_speed();
    if vmax >= c {
        return Err(CoreError::Supersonic { speed: vmax, c });
    }
    let f = |tau: f64| {
        let d = sub(track.position(tau), s);
        let r = dot(d, d).sqrt();
        let fv = r - c * (t - tau);
        let u_dot_v = if r > 0.0 {
            dot(d, track.velocity(tau)) / r
        } else {
            0.0
        };
        (fv, u_dot_v + c)
    };
    let (f_hi, _) = f(t);
    if f_hi <= 0.0 {
        return Ok(t);
    }
    Ok(bracketed_newton(
        f,
        t,
        f_hi,
        c,
        vmax,
        1e-9 * c.max(1.0) * 1e-3,
        1e-13 * t.abs().max(1.0),
    ))
}

/// The emission time: the root of `f` (value and derivative; increasing, with
/// `f(t) = f_hi > 0`) by Newton steps kept inside a bracket that shrinks each step, a
/// bisection where a step would leave it, until `|f| < f_tol` or the bracket is under
/// `t_tol`. The bracket starts at `t - f_hi / (c - vmax) ..= t`: the path moves at most
/// `vmax`, so the distance at `tau` is at most `f_hi + vmax (t - tau)`, and `f <= 0` there.
/// The one root finder of every emission time on a path (a sampled track, the tracker's
/// spline).
#[inline]
pub(crate) fn bracketed_newton(
    f: impl Fn(f64) -> (f64, f64),
    t: f64,
    f_hi: f64,
    c: f64,
    vmax: f64,
    f_tol: f64,
    t_tol: f64,
) -> f64 {
    let (mut lo, mut hi) = (t - f_hi / (c - vmax), t);
    let mut tau = t - f_hi / c;
    for _ in 0..100 {
        let (fv, dfv) = f(tau);
        if fv > 0.0 {
            hi = tau;
        } else {
            lo = tau;
        }
        if fv.abs() < f_tol || hi - lo < t_tol {
            break;
        }
        let step = tau - fv / dfv;
        tau = if step > lo && step < hi {
            step
        } else {
            0.5 * (lo + hi)
        };
    }
    tau
}

/// Emission time on a [`Track`]: closed form on a leg, Newton on samples. On a sampled
/// track an emission before the first sample is an error, since the track says nothing
/// about where the target was then.
pub fn emission_time(track: &Track, s: [f64; 3], t: f64, c: f64) -> Result<f64, CoreError> {
    match track {
        Track::Leg(l) => emission_time_leg(l, s, t, c),
        Track::Sampled(tr) => {
            let tau = emission_sampled(tr, s, t, c)?.tau;
            let (start, _) = tr.span();
            if tau < start - 1e-9 {
                Err(CoreError::EmissionBeforeTrack {
                    t_rx: t,
                    tau,
                    start,
                })
            } else {
                Ok(tau)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::{SampledTrack, TrackSample};
    use approx::assert_abs_diff_eq;

    fn leg() -> Leg {
        Leg {
            course: 90f64.to_radians(),
            speed: 50.0,
            x_ref: 0.0,
            y_ref: 0.0,
            t_ref: 0.0,
            z: 200.0,
        }
    }

    #[test]
    fn leg_emission_satisfies_light_cone() {
        let l = leg();
        let s = [2500.0, 100.0, 0.0];
        for &t in &[0.0, 20.0, 50.0, 55.3, 90.0] {
            let tau = emission_time_leg(&l, s, t, 340.0).unwrap();
            let p = l.position(tau);
            let r = ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (p[2] - s[2]).powi(2)).sqrt();
            assert!(tau <= t);
            assert_abs_diff_eq!(r, 340.0 * (t - tau), epsilon = 1e-8);
        }
    }

    #[test]
    fn leg_emission_hand_value() {
        // Target passing overhead-free: sensor at origin, target on the x axis at 30 m/s,
        // at x = 300 at t = 10; c = 330. Delay d solves (330^2 - 30^2) d^2 + 2*300*30 d - 300^2 = 0.
        let l = Leg {
            course: 90f64.to_radians(),
            speed: 30.0,
            x_ref: 300.0,
            y_ref: 0.0,
            t_ref: 10.0,
            z: 0.0,
        };
        let a = 330.0f64 * 330.0 - 900.0;
        let d = (-18000.0 + (18000.0f64 * 18000.0 + 4.0 * a * 90000.0).sqrt()) / (2.0 * a);
        let tau = emission_time_leg(&l, [0.0, 0.0, 0.0], 10.0, 330.0).unwrap();
        assert_abs_diff_eq!(10.0 - tau, d, epsilon = 1e-12);
        // Moving away at 30 m/s from 300 m: d = 300 / (330 + 30) exactly... but it is
        // the target *arriving* here, 300 m out receding: |p(tau)| = 300 - 30 d = 330 d.
        assert_abs_diff_eq!(d, 300.0 / 360.0, epsilon = 1e-12);
    }

    #[test]
    fn newton_matches_closed_form_on_a_leg() {
        let l = leg();
        let s = [2500.0, 100.0, 0.0];
        for &t in &[5.0, 49.0, 50.0, 51.0, 100.0] {
            let a = emission_time_leg(&l, s, t, 331.36).unwrap();
            let b = emission_time_newton(&l, s, t, 331.36).unwrap();
            assert_abs_diff_eq!(a, b, epsilon = 1e-9);
        }
    }

    #[test]
    fn newton_against_brute_force_on_a_turning_track() {
        // An L-shaped track: east then north; check the root by dense bisection-free scan.
        let tr = SampledTrack::new(vec![
            TrackSample {
                t: 0.0,
                x: 0.0,
                y: 0.0,
                z: 100.0,
            },
            TrackSample {
                t: 20.0,
                x: 1000.0,
                y: 0.0,
                z: 100.0,
            },
            TrackSample {
                t: 40.0,
                x: 1000.0,
                y: 1000.0,
                z: 100.0,
            },
        ])
        .unwrap();
        let s = [800.0, 300.0, 0.0];
        let c = 340.0;
        for &t in &[10.0, 21.0, 22.5, 30.0, 40.0] {
            let tau = emission_time(&Track::Sampled(tr.clone()), s, t, c).unwrap();
            // Brute force: scan tau on a 1 microsecond grid for the sign change of f.
            let f = |x: f64| {
                let p = tr.position(x);
                ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (p[2] - s[2]).powi(2)).sqrt()
                    - c * (t - x)
            };
            let mut x = t;
            while f(x) > 0.0 {
                x -= 1e-4;
            }
            let (mut a, mut b) = (x, x + 1e-4);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if f(m) > 0.0 { b = m } else { a = m }
            }
            assert_abs_diff_eq!(tau, a, epsilon = 1e-9);
        }
    }

    #[test]
    fn segment_walk_matches_newton_on_many_segments() {
        // A zig-zag sampled every second: the root sits several segments back.
        let samples: Vec<TrackSample> = (0..200)
            .map(|i| {
                let t = i as f64;
                TrackSample {
                    t,
                    x: 40.0 * t,
                    y: 30.0 * (0.3 * t).sin(),
                    z: 150.0 + (0.1 * t).cos(),
                }
            })
            .collect();
        let tr = SampledTrack::new(samples).unwrap();
        for &(sx, sy) in &[(3000.0, 500.0), (0.0, -2000.0), (7900.0, 0.0)] {
            for &t in &[3.0, 50.5, 120.0, 199.0] {
                let s = [sx, sy, 0.0];
                let a = emission_sampled(&tr, s, t, 340.0).unwrap();
                let b = emission_time_newton(&tr, s, t, 340.0).unwrap();
                assert_abs_diff_eq!(a.tau, b, epsilon = 1e-8);
                let p = tr.position(a.tau);
                for i in 0..3 {
                    assert_abs_diff_eq!(a.p[i], p[i], epsilon = 1e-6);
                }
                assert_eq!(a.v, tr.velocity(a.tau.clamp(0.0, 198.999)));
            }
        }
    }

    #[test]
    fn a_search_from_a_nearby_segment_finds_the_same_emission() {
        // The first guess's searches started from any segment (the solver's cursor at the
        // reception) give the emission the searches over the whole track give.
        let samples: Vec<TrackSample> = (0..300)
            .map(|i| TrackSample {
                t: 0.5 * i as f64,
                x: 25.0 * i as f64,
                y: 40.0 * (0.05 * i as f64).sin(),
                z: 150.0,
            })
            .collect();
        let tr = SampledTrack::new(samples).unwrap();
        for &(sx, sy) in &[(2000.0, 600.0), (5000.0, -1500.0)] {
            for &t in &[-3.0, 20.0, 75.25, 149.5, 160.0] {
                let s = [sx, sy, 10.0];
                let (e0, k0) = emission_in_wind_from(&tr, s, t, 340.0, [4.0, -2.0], None).unwrap();
                for near in [0, 17, 150, 298, 5000] {
                    let (e, k) =
                        emission_in_wind_near(&tr, s, t, 340.0, [4.0, -2.0], None, Some(near))
                            .unwrap();
                    assert_eq!((e, k), (e0, k0), "t {t} from {near}");
                }
            }
        }
    }

    #[test]
    fn walk_from_any_start_segment_finds_the_same_root() {
        let samples: Vec<TrackSample> = (0..100)
            .map(|i| TrackSample {
                t: i as f64,
                x: 30.0 * i as f64,
                y: (i * i) as f64,
                z: 0.0,
            })
            .collect();
        let tr = SampledTrack::new(samples).unwrap();
        let s = [1500.0, -800.0, 0.0];
        let (e0, k0) = emission_sampled_from(&tr, s, 60.0, 330.0, None).unwrap();
        for start in [0, 10, k0, 70, 98, 500] {
            let (e, k) = emission_sampled_from(&tr, s, 60.0, 330.0, Some(start)).unwrap();
            assert_abs_diff_eq!(e.tau, e0.tau, epsilon = 1e-9);
            // A root on a knot belongs to both segments beside it.
            assert!(k.abs_diff(k0) <= 1 && tr.samples()[k].t <= e.tau + 1e-9);
            assert!(e.tau <= tr.samples()[k + 1].t + 1e-9);
        }
    }

    #[test]
    fn a_fast_segment_only_matters_where_the_sound_comes_from() {
        // A GPS glitch (a 9 km jump in one second) at t = 80 s on a 50 m/s track.
        let samples: Vec<TrackSample> = (0..100)
            .map(|i| {
                let t = i as f64;
                let jump = if i >= 80 { 9000.0 } else { 0.0 };
                TrackSample {
                    t,
                    x: 50.0 * t + jump,
                    y: 0.0,
                    z: 0.0,
                }
            })
            .collect();
        let tr = SampledTrack::new(samples).unwrap();
        let s = [1000.0, 300.0, 0.0];
        assert!(emission_sampled(&tr, s, 30.0, 340.0).is_ok());
        // Heard from right beside the jump: the sound left the target during it.
        let e = emission_sampled(&tr, [3970.0, 50.0, 0.0], 79.5, 340.0).unwrap_err();
        assert!(
            matches!(e, CoreError::SupersonicSegment { from, .. } if from == 79.0),
            "{e}"
        );
        assert!(e.to_string().contains("glitch"));
    }

    #[test]
    fn errors_are_reported() {
        let mut l = leg();
        l.speed = 400.0;
        assert!(matches!(
            emission_time_leg(&l, [0.0; 3], 0.0, 340.0),
            Err(CoreError::Supersonic { .. })
        ));
        let tr = SampledTrack::new(vec![
            TrackSample {
                t: 0.0,
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            TrackSample {
                t: 10.0,
                x: 100.0,
                y: 0.0,
                z: 0.0,
            },
        ])
        .unwrap();
        assert!(matches!(
            emission_time(&Track::Sampled(tr), [0.0, 3000.0, 0.0], 1.0, 340.0),
            Err(CoreError::EmissionBeforeTrack { .. })
        ));
        assert_eq!(
            emission_time_leg(&leg(), [0.0; 3], 3.0, f64::INFINITY).unwrap(),
            3.0
        );
    }
}
