//! Monte Carlo against the Cramér–Rao bound: seeded trials in parallel, one random stream
//! per trial, so the numbers do not depend on the thread count.
//!
//! The field is the report's appendix A geometry with an idealised sensor: a report every
//! `report_interval` seconds of reception time while the target is within range, each the
//! true bearing at emission plus the bias plus Gaussian noise of constant sigma, optionally
//! with a fraction of the bearings replaced by uniformly random ones (wild bearings).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use senloc_core::angle::bearing;
use senloc_core::bound::{Bound, crlb};
use senloc_core::classic::{BiasMode, ClassicOptions, locate_classic};
use senloc_core::ml::{Loss, MlOptions, NoiseModel, locate_ml};
use senloc_core::propagation::emission_time;
use senloc_core::{CoreError, Leg, Observation, SensorData, TargetPass, Track, Trajectory};

/// Most trials a run takes: each keeps its outcome (32 bytes) until the summary, so a run
/// holds at most 32 MB, and at a few thousand trials a second a run this long already
/// takes minutes a cell.
pub const MAX_TRIALS: u64 = 1_000_000;

/// One sensor of an idealised Monte Carlo field.
#[derive(Debug, Clone)]
pub struct McField {
    pub tracks: Vec<Track>,
    pub sensor: (f64, f64),
    pub bias: f64,
    pub sigma: f64,
    pub sound_speed: f64,
    /// Reception times of the reports, per track.
    pub times: Vec<Vec<f64>>,
    /// Fraction of bearings replaced by uniformly random ones.
    pub contamination: f64,
    /// Noise growing with range: sigma_i = `sigma * sqrt(D_i + 1)` (the report's eq. 37,
    /// `sigma` then playing XK), D_i the 3-D distance at emission; constant when false.
    pub range_noise: bool,
    /// The noise model the modern locator assumes.
    pub ml_noise: NoiseModel,
}

impl McField {
    /// The appendix A geometry: a 50 m/s leg east at 200 m through (0, 0) at t = 0, the
    /// sensor `offset` metres off the track at x = 2500, a report every second of
    /// reception time while within 3000 m (3-D) of the target.
    pub fn appendix_a(offset: f64, sigma_deg: f64, bias_deg: f64) -> Self {
        let leg = Track::Leg(Leg {
            course: 90f64.to_radians(),
            speed: 50.0,
            x_ref: 0.0,
            y_ref: 0.0,
            t_ref: 0.0,
            z: 200.0,
        });
        let c = senloc_core::sound::speed_of_sound(15.0);
        let s = (2500.0, offset);
        let mut times = Vec::new();
        for k in 0..400 {
            let t = k as f64;
            let Ok(tau) = emission_time(&leg, [s.0, s.1, 0.0], t, c) else {
                continue;
            };
            let p = leg.position(tau);
            let d = ((p[0] - s.0).powi(2) + (p[1] - s.1).powi(2) + p[2] * p[2]).sqrt();
            if tau >= 0.0 && d < 3000.0 {
                times.push(t);
            }
        }
        McField {
            tracks: vec![leg],
            sensor: s,
            bias: bias_deg.to_radians(),
            sigma: sigma_deg.to_radians(),
            sound_speed: c,
            times: vec![times],
            contamination: 0.0,
            range_noise: false,
            ml_noise: NoiseModel::Constant,
        }
    }

    fn data<'a>(&'a self, reports: Vec<Vec<Observation>>) -> SensorData<'a> {
        SensorData {
            sensor: "mc",
            passes: self
                .tracks
                .iter()
                .zip(reports)
                .map(|(track, reports)| TargetPass {
                    target: "mc",
                    track,
                    reports: reports.into(),
                })
                .collect(),
        }
    }

    /// Noise-free reports (the truth's model bearings).
    pub fn exact(&self) -> Result<Vec<Vec<Observation>>, CoreError> {
        let (sx, sy) = self.sensor;
        self.tracks
            .iter()
            .zip(&self.times)
            .map(|(tr, ts)| {
                ts.iter()
                    .map(|&t| {
                        let tau = emission_time(tr, [sx, sy, 0.0], t, self.sound_speed)?;
                        let p = tr.position(tau);
                        let mut o = Observation::new(t, bearing(sx, sy, p[0], p[1]) + self.bias);
                        if self.range_noise {
                            let d =
                                ((p[0] - sx).powi(2) + (p[1] - sy).powi(2) + p[2] * p[2]).sqrt();
                            o = o.with_sigma(Some(self.sigma * (d + 1.0).sqrt()));
                        }
                        Ok(o)
                    })
                    .collect()
            })
            .collect()
    }

    /// The reports of trial `trial` of a run seeded `seed`.
    pub fn trial(&self, seed: u64, trial: u64) -> Result<Vec<Vec<Observation>>, CoreError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(trial);
        let mut reps = self.exact()?;
        for pass in &mut reps {
            for o in pass.iter_mut() {
                let n: f64 = StandardNormal.sample(&mut rng);
                let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                if u < self.contamination {
                    let v = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    o.bearing = v * std::f64::consts::TAU;
                } else {
                    o.bearing += o.sigma().unwrap_or(self.sigma) * n;
                }
                // The locator is not told the noise: it estimates it (or its model's scale).
                *o = o.with_sigma(None);
            }
        }
        Ok(reps)
    }

    /// The bound at the truth, bias unknown or known.
    pub fn bound(&self, bias_known: bool) -> Result<Bound, CoreError> {
        let exact = self.exact()?;
        crlb(
            &self.data(exact),
            self.sensor.0,
            self.sensor.1,
            self.sigma,
            self.sound_speed,
            bias_known,
        )
    }
}

/// Which locator a Monte Carlo run exercises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum McMethod {
    Ml(Loss),
    Classic,
}

/// One trial's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    pub dx: f64,
    pub dy: f64,
    /// Whether the 95% ellipse covered the truth (ml only).
    pub covered: Option<bool>,
    pub failed: bool,
}

/// Summary of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McSummary {
    pub trials: usize,
    pub failures: usize,
    /// Root-mean-square radial error over the trials that gave an answer (m).
    pub rmse: f64,
    /// Fraction of trials whose 95% ellipse covered the truth (ml only).
    pub coverage: Option<f64>,
}

/// Runs `trials` trials of `method` on `field` in parallel; `progress` is called once per
/// finished trial (from any thread).
pub fn run(
    field: &McField,
    method: McMethod,
    bias_known: bool,
    trials: u64,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> McSummary {
    let outcomes: Vec<TrialOutcome> = (0..trials)
        .into_par_iter()
        .map(|k| {
            let out = one(field, method, bias_known, seed, k);
            progress();
            out
        })
        .collect();
    summarise(&outcomes)
}

fn one(field: &McField, method: McMethod, bias_known: bool, seed: u64, k: u64) -> TrialOutcome {
    let fail = TrialOutcome {
        dx: 0.0,
        dy: 0.0,
        covered: None,
        failed: true,
    };
    let Ok(reps) = field.trial(seed, k) else {
        return fail;
    };
    let data = field.data(reps);
    let bias = if bias_known {
        BiasMode::Given(field.bias)
    } else {
        BiasMode::Estimate
    };
    let (sx, sy) = field.sensor;
    match method {
        McMethod::Ml(loss) => {
            let opts = MlOptions {
                bias,
                sound_speed: field.sound_speed,
                loss,
                noise: field.ml_noise,
                diagnostics: false,
                // A known bias is the true one here, and the bound it is held to takes it
                // as exact.
                check_given_bias: false,
                ..MlOptions::default()
            };
            match locate_ml(&data, &opts) {
                Ok(s) => {
                    let (dx, dy) = (s.x - sx, s.y - sy);
                    let c = [[s.cov[0][0], s.cov[0][1]], [s.cov[1][0], s.cov[1][1]]];
                    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
                    let m = (c[1][1] * dx * dx - 2.0 * c[0][1] * dx * dy + c[0][0] * dy * dy) / det;
                    TrialOutcome {
                        dx,
                        dy,
                        covered: Some(m <= s.ellipse_k2()),
                        failed: false,
                    }
                }
                Err(_) => fail,
            }
        }
        McMethod::Classic => {
            let opts = ClassicOptions {
                bias,
                sound_speed: field.sound_speed,
                ..ClassicOptions::default()
            };
            match locate_classic(&data, &opts) {
                Ok(s) => TrialOutcome {
                    dx: s.x - sx,
                    dy: s.y - sy,
                    covered: None,
                    failed: false,
                },
                Err(_) => fail,
            }
        }
    }
}

fn summarise(o: &[TrialOutcome]) -> McSummary {
    let ok: Vec<&TrialOutcome> = o.iter().filter(|t| !t.failed).collect();
    let n = ok.len().max(1) as f64;
    let rmse = (ok.iter().map(|t| t.dx * t.dx + t.dy * t.dy).sum::<f64>() / n).sqrt();
    let cov: Vec<bool> = ok.iter().filter_map(|t| t.covered).collect();
    McSummary {
        trials: o.len(),
        failures: o.len() - ok.len(),
        rmse,
        coverage: (!cov.is_empty())
            .then(|| cov.iter().filter(|&&c| c).count() as f64 / cov.len() as f64),
    }
}
