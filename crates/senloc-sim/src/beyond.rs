//! Monte Carlo of what the 1975 model takes as known, against its Cramér–Rao bound: a
//! clock offset between the reports and the track, the field's wind, and the track's GPS
//! error (a nuisance the ellipse must carry). Seeded trials in parallel, one ChaCha stream
//! per trial, so the numbers do not depend on the thread count.
//!
//! The fields: for the clock, one sensor under two legs at right angles and different
//! speeds (one straight leg cannot tell the offset from the position); for the wind, six
//! sensors around two crossing legs at 100 m; for the GPS error, the appendix A sensors
//! 100, 500 and 1000 m off the 50 m/s leg, the logged track 3 m (per axis) off the truth
//! for the whole pass.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use senloc_core::angle::bearing;
use senloc_core::bound::{BoundModel, crlb_with, field_bound, information};
use senloc_core::ml::{
    Medium, MlOptions, WindOutcome, WindShare, locate_ml, solve_field_wind, wind_share,
};
use senloc_core::propagation::emission_in_wind;
use senloc_core::{CoreError, Leg, Observation, SensorData, TargetPass, Track};

/// One row of the summary: an unknown (or a position under a new unknown), its bound and
/// what ml achieved.
#[derive(Debug, Clone, PartialEq)]
pub struct BeyondRow {
    /// What is measured, in words.
    pub what: String,
    pub unit: &'static str,
    /// The truth (for an unknown), or `None` for a position.
    pub truth: Option<f64>,
    /// The bound's standard deviation (an unknown) or rms radial error (a position).
    pub bound: f64,
    /// ml's rms error over the trials that gave an answer.
    pub rmse: f64,
    /// The share of trials whose 95% interval (an unknown) or ellipse (a position) held
    /// the truth.
    pub coverage: Option<f64>,
    pub trials: usize,
    pub failures: usize,
}

const C: f64 = 340.5;

fn leg(course_deg: f64, speed: f64, through: [f64; 2], z: f64) -> Track {
    Track::Leg(Leg {
        course: course_deg.to_radians(),
        speed,
        x_ref: through[0],
        y_ref: through[1],
        t_ref: 0.0,
        z,
    })
}

/// Reports every `dt` s of track time in [t0, t1]: stamped `clock` s late, toward the
/// wind-carried wavefront centre, rotated by `bias`, with Gaussian noise `sigma`.
#[allow(clippy::too_many_arguments)]
fn reports(
    track: &Track,
    s: [f64; 2],
    m: &Medium,
    clock: f64,
    bias: f64,
    sigma: f64,
    (t0, t1, dt): (f64, f64, f64),
    rng: Option<&mut ChaCha8Rng>,
) -> Result<Vec<Observation>, CoreError> {
    let n = ((t1 - t0) / dt).round() as usize;
    let mut rng = rng;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            let e = emission_in_wind(track, [s[0], s[1], m.sensor_z], t, m.c, m.wind)?;
            let d = t - e.tau;
            let a = [e.p[0] + m.wind[0] * d, e.p[1] + m.wind[1] * d];
            let noise: f64 = match rng.as_deref_mut() {
                Some(r) => StandardNormal.sample(r),
                None => 0.0,
            };
            Ok(Observation::new(
                t + clock,
                bearing(s[0], s[1], a[0], a[1]) + bias + sigma * noise,
            ))
        })
        .collect()
}

fn stream(seed: u64, trial: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(trial);
    rng
}

fn data<'a>(tracks: &'a [Track], reps: Vec<Vec<Observation>>) -> SensorData<'a> {
    SensorData {
        sensor: "mc",
        passes: tracks
            .iter()
            .zip(reps)
            .map(|(track, r)| TargetPass {
                target: "mc",
                track,
                reports: r.into(),
            })
            .collect(),
    }
}

/// Whether `d` lies in the 95% ellipse of covariance `c` with quantile `k2`.
fn inside(d: [f64; 2], c: [[f64; 3]; 3], k2: f64) -> bool {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    (c[1][1] * d[0] * d[0] - 2.0 * c[0][1] * d[0] * d[1] + c[0][0] * d[1] * d[1]) / det <= k2
}

/// One clock trial: the offset's error, whether its 95% interval held the truth, the
/// position's error and whether its ellipse did.
type ClockTrial = (f64, bool, [f64; 2], bool);

/// One track-error trial: with the track's error carried, the radial error and coverage;
/// without it, the same.
type TrackTrial = (f64, bool, f64, bool);

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// The clock offset (0.8 s) as an unknown: its bound and ml's error, and the position's.
pub fn clock(
    trials: u64,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<BeyondRow>, CoreError> {
    let tracks = [
        leg(90.0, 30.0, [0.0, 0.0], 0.0),
        leg(0.0, 15.0, [-300.0, 0.0], 0.0),
    ];
    let (s, bias, sigma, offset) = ([400.0, 600.0], 3f64.to_radians(), 0.5f64.to_radians(), 0.8);
    let m = Medium::still(C);
    let span = (-60.0, 60.0, 1.0);
    let exact = tracks
        .iter()
        .map(|t| reports(t, s, &m, offset, bias, sigma, span, None))
        .collect::<Result<Vec<_>, _>>()?;
    let model = BoundModel {
        clock_unknown: true,
        clock_offset: offset,
        ..BoundModel::still(C, false)
    };
    let bound = crlb_with(&data(&tracks, exact), s[0], s[1], sigma, &model)?;
    let opts = MlOptions {
        sound_speed: C,
        estimate_clock: true,
        diagnostics: false,
        ..MlOptions::default()
    };
    let out: Vec<Option<ClockTrial>> = (0..trials)
        .into_par_iter()
        .map(|k| {
            let mut rng = stream(seed, k);
            let reps = tracks
                .iter()
                .map(|t| reports(t, s, &m, offset, bias, sigma, span, Some(&mut rng)))
                .collect::<Result<Vec<_>, _>>()
                .ok();
            let sol = reps.and_then(|r| locate_ml(&data(&tracks, r), &opts).ok());
            progress();
            let sol = sol?;
            let dc = sol.clock_offset? - offset;
            let d = [sol.x - s[0], sol.y - s[1]];
            Some((
                dc,
                (dc / sol.sd_clock?).abs() <= 1.96,
                d,
                inside(d, sol.cov, sol.ellipse_k2()),
            ))
        })
        .collect();
    let ok: Vec<_> = out.iter().flatten().collect();
    let n = ok.len().max(1) as f64;
    let failures = out.len() - ok.len();
    Ok(vec![
        BeyondRow {
            what: "clock offset, 2 crossing legs".into(),
            unit: "s",
            truth: Some(offset),
            bound: bound.sd_clock.unwrap_or(f64::NAN),
            rmse: rms(&ok.iter().map(|o| o.0).collect::<Vec<_>>()),
            coverage: Some(ok.iter().filter(|o| o.1).count() as f64 / n),
            trials: out.len(),
            failures,
        },
        BeyondRow {
            what: "position, clock unknown".into(),
            unit: "m",
            truth: None,
            bound: bound.rmse,
            rmse: rms(&ok.iter().map(|o| o.2[0].hypot(o.2[1])).collect::<Vec<_>>()),
            coverage: Some(ok.iter().filter(|o| o.3).count() as f64 / n),
            trials: out.len(),
            failures,
        },
    ])
}

/// The field's wind (5, -3 m/s) as an unknown shared by six sensors: its bound (the
/// sensors' Schur complements summed) and ml's error by Gauss-Newton across them.
pub fn wind(
    trials: u64,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<BeyondRow>, CoreError> {
    let tracks = [
        leg(90.0, 30.0, [0.0, 0.0], 100.0),
        leg(0.0, 25.0, [0.0, 0.0], 100.0),
    ];
    let sensors = [
        [500.0, 400.0],
        [-450.0, 550.0],
        [600.0, -500.0],
        [-550.0, -450.0],
        [150.0, 700.0],
        [-700.0, 100.0],
    ];
    let w = [5.0, -3.0];
    let sigma = 0.25f64.to_radians();
    let m = Medium {
        wind: w,
        ..Medium::still(C)
    };
    let span = (-50.0, 50.0, 0.5);
    let bias = |i: usize| (2.0 + i as f64).to_radians();
    let model = BoundModel {
        medium: m,
        ..BoundModel::still(C, false)
    };
    let mut infos = Vec::new();
    for (i, s) in sensors.iter().enumerate() {
        let exact = tracks
            .iter()
            .map(|t| reports(t, *s, &m, 0.0, bias(i), sigma, span, None))
            .collect::<Result<Vec<_>, _>>()?;
        infos.push(information(
            &data(&tracks, exact),
            s[0],
            s[1],
            sigma,
            &model,
        )?);
    }
    let fb = field_bound(&infos).ok_or(CoreError::Degenerate(
        senloc_core::Degeneracy::SingularInformation,
    ))?;
    let pos_bound = rms(&fb
        .sensors
        .iter()
        .map(|b| b.map_or(f64::NAN, |b| b.rmse))
        .collect::<Vec<_>>());
    // Trials one after another, the sensors of each in parallel: a trial's Gauss-Newton
    // steps solve all six at every step.
    let mut out = Vec::new();
    for k in 0..trials {
        let mut rng = stream(seed, k);
        let mut reps = Vec::new();
        for (i, s) in sensors.iter().enumerate() {
            let r = tracks
                .iter()
                .map(|t| reports(t, *s, &m, 0.0, bias(i), sigma, span, Some(&mut rng)))
                .collect::<Result<Vec<_>, _>>()?;
            reps.push(r);
        }
        let datas: Vec<SensorData<'_>> = reps.iter().map(|r| data(&tracks, r.clone())).collect();
        let solve = |wind: [f64; 2]| {
            let opts = MlOptions {
                sound_speed: C,
                wind,
                diagnostics: false,
                ..MlOptions::default()
            };
            datas
                .par_iter()
                .map(|d| {
                    let sol = locate_ml(d, &opts).ok()?;
                    Some((sol.clone(), wind_share(d, &opts, &sol).ok()?))
                })
                .collect::<Vec<_>>()
        };
        let f = solve_field_wind([0.0, 0.0], |wind| {
            solve(wind)
                .into_iter()
                .flatten()
                .map(|(_, s)| s)
                .collect::<Vec<WindShare>>()
        });
        progress();
        if let WindOutcome::Estimated { cov } = f.outcome {
            let sols = solve(f.wind);
            let pos: Vec<f64> = sols
                .iter()
                .zip(&sensors)
                .filter_map(|(s, t)| s.as_ref().map(|(s, _)| (s.x - t[0]).hypot(s.y - t[1])))
                .collect();
            out.push(Some((
                [f.wind[0] - w[0], f.wind[1] - w[1]],
                [cov[0][0].sqrt(), cov[1][1].sqrt()],
                pos,
            )));
        } else {
            out.push(None);
        }
    }
    let ok: Vec<_> = out.iter().flatten().collect();
    let n = ok.len().max(1) as f64;
    let failures = out.len() - ok.len();
    let axis = |a: usize, name: &str| BeyondRow {
        what: format!("wind {name}, 6 sensors, 2 legs"),
        unit: "m/s",
        truth: Some(w[a]),
        bound: fb.wind_cov[a][a].sqrt(),
        rmse: rms(&ok.iter().map(|o| o.0[a]).collect::<Vec<_>>()),
        coverage: Some(
            ok.iter()
                .filter(|o| (o.0[a] / o.1[a]).abs() <= 1.96)
                .count() as f64
                / n,
        ),
        trials: out.len(),
        failures,
    };
    Ok(vec![
        axis(0, "east"),
        axis(1, "north"),
        BeyondRow {
            what: "position, wind unknown (rms of 6)".into(),
            unit: "m",
            truth: None,
            bound: pos_bound,
            rmse: rms(&ok
                .iter()
                .flat_map(|o| o.2.iter().copied())
                .collect::<Vec<_>>()),
            coverage: None,
            trials: out.len(),
            failures,
        },
    ])
}

/// A 3 m (per axis) GPS error of the logged track, common to the pass: the ellipse's
/// coverage without the track's error and with it (`track_sigma`), against the bound with
/// the track error carried.
pub fn track_error(
    trials: u64,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<BeyondRow>, CoreError> {
    let truth_leg = |dx: f64, dy: f64| leg(90.0, 50.0, [dx, dy], 200.0);
    let (bias, sigma, gps) = (2f64.to_radians(), 0.2f64.to_radians(), 3.0);
    let m = Medium::still(C);
    let span = (-60.0, 60.0, 0.5);
    let mut rows = Vec::new();
    for range in [100.0, 500.0, 1000.0] {
        let s = [0.0, range];
        let tracks = [truth_leg(0.0, 0.0)];
        let exact = vec![reports(&tracks[0], s, &m, 0.0, bias, sigma, span, None)?];
        let model = BoundModel {
            track_sigma: Some(gps),
            ..BoundModel::still(C, false)
        };
        let bound = crlb_with(&data(&tracks, exact), s[0], s[1], sigma, &model)?;
        let out: Vec<Option<TrackTrial>> = (0..trials)
            .into_par_iter()
            .map(|k| {
                let mut rng = stream(seed, k);
                let r = reports(&tracks[0], s, &m, 0.0, bias, sigma, span, Some(&mut rng)).ok();
                let ex: f64 = StandardNormal.sample(&mut rng);
                let ey: f64 = StandardNormal.sample(&mut rng);
                let logged = [truth_leg(gps * ex, gps * ey)];
                let solve = |track_sigma| {
                    let opts = MlOptions {
                        sound_speed: C,
                        track_sigma,
                        diagnostics: false,
                        ..MlOptions::default()
                    };
                    locate_ml(&data(&logged, vec![r.clone()?]), &opts).ok()
                };
                let with = solve(Some(gps));
                let without = solve(None);
                progress();
                let (with, without) = (with?, without?);
                let d = [with.x - s[0], with.y - s[1]];
                let d0 = [without.x - s[0], without.y - s[1]];
                Some((
                    d[0].hypot(d[1]),
                    inside(d, with.cov, with.ellipse_k2()),
                    d0[0].hypot(d0[1]),
                    inside(d0, without.cov, without.ellipse_k2()),
                ))
            })
            .collect();
        let ok: Vec<_> = out.iter().flatten().collect();
        let n = ok.len().max(1) as f64;
        rows.push(BeyondRow {
            what: format!("position {range} m off, 3 m GPS error, bearing noise only"),
            unit: "m",
            truth: None,
            bound: bound.rmse,
            rmse: rms(&ok.iter().map(|o| o.2).collect::<Vec<_>>()),
            coverage: Some(ok.iter().filter(|o| o.3).count() as f64 / n),
            trials: out.len(),
            failures: out.len() - ok.len(),
        });
        rows.push(BeyondRow {
            what: format!("position {range} m off, 3 m GPS error, track sigma 3 m"),
            unit: "m",
            truth: None,
            bound: bound.rmse,
            rmse: rms(&ok.iter().map(|o| o.0).collect::<Vec<_>>()),
            coverage: Some(ok.iter().filter(|o| o.1).count() as f64 / n),
            trials: out.len(),
            failures: out.len() - ok.len(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_few_trials_of_each_run_and_land_near_their_bounds() {
        // Not the Monte Carlo claim (that is the bench's and the integration tests'): each
        // experiment runs, fails no trial, and its errors are of the bound's size.
        let none = || {};
        for rows in [
            clock(20, 1, &none).unwrap(),
            wind(3, 1, &none).unwrap(),
            track_error(20, 1, &none).unwrap(),
        ] {
            for r in rows {
                assert_eq!(r.failures, 0, "{r:?}");
                assert!(r.rmse > 0.2 * r.bound && r.rmse < 3.0 * r.bound, "{r:?}");
            }
        }
    }
}
