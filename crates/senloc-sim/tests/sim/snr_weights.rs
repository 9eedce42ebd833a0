//! The sensors' own quality indicator (the 1975 report's chapter 2): with each report's
//! S/N from the simulator (eq. 36), ml weighs the reports by eq. 35 and reaches the
//! heteroscedastic Cramér–Rao bound; the same reports weighed alike do measurably worse,
//! by what the sandwich covariance of least squares with wrong weights predicts.
//!
//! Field: the report's appendix A (one target at 50 m/s, 200 m up; sensors 100, 500 and
//! 1000 m off its track), noise XK = 0.0005 rad, SNCPA = 4: sigma = XK sqrt((D + 1) /
//! SNCPA), from 0.21 degrees at the closest approach of the 100 m sensor to 0.79 degrees at
//! the range's edge, and S/N = SNCPA / sqrt(D + 1), so K1 = sigma S/N = XK sqrt(SNCPA) =
//! 0.001 rad. The bias is estimated, and so is K1. 2000 trials, seeded; tolerances come
//! from the Monte Carlo error, estimated from the trials themselves.

use rayon::prelude::*;
use senloc_core::bound::crlb;
use senloc_core::ml::{MlOptions, locate_ml, predict};
use senloc_core::{SensorData, Track};
use senloc_sim::{Scenario, simulate};
use senloc_testkit::mean_se;

const TRIALS: u64 = 2000;
const SEED: u64 = 20_250_611;
const XK: f64 = 0.0005;
const SN_CPA: f64 = 4.0;

fn scenario() -> Scenario {
    let mut sc = crate::util::example("appendix-a.toml");
    sc.noise.k = XK;
    sc.noise.sn_cpa = SN_CPA;
    sc.noise.write_snr = true;
    sc
}

/// The reports with each one's own sigma, K1 / S/N (eq. 35).
fn with_sigma<'a>(data: &SensorData<'a>, k1: f64) -> SensorData<'a> {
    let mut d = data.clone();
    for p in &mut d.passes {
        for o in p.reports.to_mut() {
            *o = o.with_sigma(Some(k1 / o.snr().unwrap()));
        }
    }
    d
}

/// The same reports without their S/N: every one weighed alike.
fn without_snr<'a>(data: &SensorData<'a>) -> SensorData<'a> {
    let mut d = data.clone();
    for p in &mut d.passes {
        for o in p.reports.to_mut() {
            *o = o.with_snr(None);
        }
    }
    d
}

/// Position MSE (trace) of least squares with equal weights when the noise is
/// `o.sigma`: the sandwich `A^-1 B A^-1`, A = sum h h^T, B = sum sigma_i^2 h h^T, h the
/// model bearing's gradient in (x, y, bias), at the truth.
fn sandwich_trace(data: &SensorData<'_>, x: f64, y: f64, c: f64) -> f64 {
    let (mut a, mut b) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
    for p in &data.passes {
        for o in p.reports.iter() {
            let pr = predict(p.track, x, y, o.time, c).unwrap();
            let h = [pr.d_dx, pr.d_dy, 1.0];
            let s2 = o.sigma().unwrap().powi(2);
            for i in 0..3 {
                for j in 0..3 {
                    a[i][j] += h[i] * h[j];
                    b[i][j] += s2 * h[i] * h[j];
                }
            }
        }
    }
    let ai = inv3(&a);
    let mut t = 0.0;
    for (k, row) in ai.iter().enumerate().take(2) {
        for i in 0..3 {
            for j in 0..3 {
                t += row[i] * b[i][j] * ai[j][k];
            }
        }
    }
    t
}

fn inv3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    out
}

/// One sensor in one trial: squared position errors with and without the S/N, the CRLB's
/// trace and the sandwich's.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    e2_snr: f64,
    e2_equal: f64,
    crlb: f64,
    sandwich: f64,
    /// K1 as ml estimated it with the S/N (radians).
    k1: f64,
}

fn trial(sc: &Scenario, k: u64) -> Vec<Outcome> {
    let sim = simulate(sc, SEED + k).unwrap();
    let tracks: Vec<(String, Track)> = sim.locator_tracks();
    let c = sim.locator.sound_speed;
    let k1 = sc.noise.k1();
    let opts = MlOptions {
        sound_speed: c,
        diagnostics: false,
        ..MlOptions::default()
    };
    sim.all_sensor_data(&tracks)
        .iter()
        .zip(&sim.truth)
        .map(|(data, t)| {
            let exact = with_sigma(data, k1);
            let bound = crlb(&exact, t.x, t.y, f64::NAN, c, false).unwrap();
            let snr = locate_ml(data, &opts).unwrap();
            let equal = locate_ml(&without_snr(data), &opts).unwrap();
            Outcome {
                e2_snr: (snr.x - t.x).powi(2) + (snr.y - t.y).powi(2),
                e2_equal: (equal.x - t.x).powi(2) + (equal.y - t.y).powi(2),
                crlb: bound.rmse.powi(2),
                sandwich: sandwich_trace(&exact, t.x, t.y, c),
                k1: snr.sigma,
            }
        })
        .collect()
}

#[test]
fn snr_weights_reach_the_heteroscedastic_bound_and_equal_weights_do_not() {
    let sc = scenario();
    let runs: Vec<Vec<Outcome>> = (0..TRIALS).into_par_iter().map(|k| trial(&sc, k)).collect();
    let n_sensors = runs[0].len();
    // Each (sensor, trial) error normalised by its own bound: a locator at the bound has
    // E[z] = 1 whatever the geometry, so the three sensors pool.
    let z = |f: fn(&Outcome) -> f64| -> Vec<f64> { runs.iter().flatten().map(f).collect() };
    let z_snr = z(|o| o.e2_snr / o.crlb);
    let z_equal = z(|o| o.e2_equal / o.crlb);
    let z_diff: Vec<f64> = z_equal.iter().zip(&z_snr).map(|(a, b)| a - b).collect();
    let (m_snr, se_snr) = mean_se(&z_snr);
    let (m_equal, se_equal) = mean_se(&z_equal);
    let (_, se_diff) = mean_se(&z_diff);
    // RMSE / CRLB = sqrt(mean z); its standard error is se / (2 sqrt(mean z)).
    let (r_snr, r_equal) = (m_snr.sqrt(), m_equal.sqrt());
    let (rse_snr, rse_equal) = (se_snr / (2.0 * r_snr), se_equal / (2.0 * r_equal));
    // The difference of the ratios, from the paired difference of the z (same reports).
    let (d, se_d) = (r_equal - r_snr, se_diff / (r_equal + r_snr));
    // What equal weights should give: the sandwich over the bound, per sensor.
    let predicted: Vec<f64> = (0..n_sensors)
        .map(|i| (runs[0][i].sandwich / runs[0][i].crlb).sqrt())
        .collect();
    let r_pred = (runs
        .iter()
        .flatten()
        .map(|o| o.sandwich / o.crlb)
        .sum::<f64>()
        / z_snr.len() as f64)
        .sqrt();
    for i in 0..n_sensors {
        let per = |f: fn(&Outcome) -> f64| {
            let s: f64 = runs.iter().map(|r| f(&r[i])).sum();
            s / TRIALS as f64
        };
        eprintln!(
            "sensor {i}: CRLB {:.3} m, RMSE/CRLB with S/N {:.3}, equal weights {:.3} (sandwich \
             predicts {:.3})",
            runs[0][i].crlb.sqrt(),
            (per(|o| o.e2_snr) / per(|o| o.crlb)).sqrt(),
            (per(|o| o.e2_equal) / per(|o| o.crlb)).sqrt(),
            predicted[i]
        );
    }
    eprintln!(
        "{TRIALS} trials x {n_sensors} sensors, seed {SEED}: RMSE/CRLB with S/N weights \
         {r_snr:.4} +- {rse_snr:.4}, equal weights {r_equal:.4} +- {rse_equal:.4} (sandwich \
         {r_pred:.4}); difference {d:.4} +- {se_d:.4}"
    );
    // The tolerances mean something: each ratio is known to better than 1.1%.
    assert!(
        rse_snr < 0.011 && rse_equal < 0.011,
        "{rse_snr} {rse_equal}"
    );
    // With its S/N, ml is at the bound: within 5%, about three standard errors.
    assert!((0.95..1.05).contains(&r_snr), "RMSE/CRLB with S/N {r_snr}");
    // Alike, the same reports do worse, by more than four standard errors of the paired
    // difference and by at least 0.05, as the sandwich says (within the larger of three
    // standard errors and 5%).
    assert!(d > 4.0 * se_d && d > 0.05, "difference {d} +- {se_d}");
    assert!(
        (r_equal - r_pred).abs() < (3.0 * rse_equal).max(0.05 * r_pred),
        "equal weights {r_equal}, sandwich {r_pred}"
    );
    // The K1 ml estimates is eq. 35's, XK sqrt(SNCPA): its square (unbiased, dof-scaled)
    // within 2% (each of the 6000 estimates has some 40 degrees of freedom: the mean's
    // standard error is about 0.3%).
    let k1 = sc.noise.k1();
    assert!((k1 - 2.0 * XK).abs() < 1e-15);
    let (m_k1, se_k1) = mean_se(&z(|o| o.k1 * o.k1));
    eprintln!(
        "K1 estimated: rms {:.6} rad +- {:.6} (eq. 35: {k1})",
        m_k1.sqrt(),
        se_k1 / (2.0 * m_k1.sqrt())
    );
    assert!(
        (m_k1 / (k1 * k1) - 1.0).abs() < 0.02,
        "K1^2 {m_k1} vs {}",
        k1 * k1
    );
}

/// Whether the truth lies inside the answer's 95% ellipse: `d' C^-1 d <= k2`.
fn covers(s: &senloc_core::ml::MlSolution, x: f64, y: f64) -> bool {
    let c = s.cov;
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    let (dx, dy) = (s.x - x, s.y - y);
    let q = (c[1][1] * dx * dx - 2.0 * c[0][1] * dx * dy + c[0][0] * dy * dy) / det;
    q <= s.ellipse_k2()
}

/// A K1 given (`--k1`) is tested against the residuals by the one rule of a given noise
/// (`senloc_core::reliability::noise_contradicted`, fix's too): the right K1 leaves the
/// sensors located with ellipses that hold the truth about 95% of the time; a K1 100 times
/// too small (ellipses of centimetres for errors of metres) makes every sensor unreliable,
/// with the reason and the hint to let the noise be estimated.
#[test]
fn a_given_k1_the_residuals_contradict_makes_a_sensor_unreliable() {
    use senloc_core::reliability::Unreliable;
    use senloc_core::warning::Hint;
    const N: u64 = 200;
    let sc = scenario();
    let k1 = sc.noise.k1();
    let runs: Vec<Vec<(bool, bool, bool)>> = (0..N)
        .into_par_iter()
        .map(|k| {
            let sim = simulate(&sc, SEED + 7_000 + k).unwrap();
            let tracks: Vec<(String, Track)> = sim.locator_tracks();
            let opts = |k1: f64| MlOptions {
                sound_speed: sim.locator.sound_speed,
                k1: Some(k1),
                ..MlOptions::default()
            };
            sim.all_sensor_data(&tracks)
                .iter()
                .zip(&sim.truth)
                .map(|(data, t)| {
                    let right = locate_ml(data, &opts(k1)).unwrap();
                    let small = locate_ml(data, &opts(k1 / 100.0)).unwrap();
                    let flagged = |s: &senloc_core::ml::MlSolution| {
                        s.unreliable
                            .iter()
                            .any(|u| matches!(u, Unreliable::NoiseContradicted { .. }))
                    };
                    // Too small a K1: the reason, its numbers and its hint.
                    let u = small
                        .unreliable
                        .iter()
                        .find(|u| matches!(u, Unreliable::NoiseContradicted { .. }))
                        .unwrap_or_else(|| panic!("{}: {:?}", t.sensor, small.unreliable));
                    let Unreliable::NoiseContradicted {
                        rms_deg,
                        sigma_deg,
                        dof,
                        ..
                    } = u
                    else {
                        unreachable!()
                    };
                    assert!(rms_deg / sigma_deg > 30.0, "{u}");
                    assert_eq!(*dof, small.n_reports - 3);
                    assert_eq!(u.hint(), Some(Hint::EstimateSigma));
                    assert!(u.to_string().contains("let the noise be estimated"), "{u}");
                    (
                        flagged(&right),
                        right.unreliable.is_empty(),
                        covers(&right, t.x, t.y),
                    )
                })
                .collect()
        })
        .collect();
    let all: Vec<&(bool, bool, bool)> = runs.iter().flatten().collect();
    let n = all.len() as f64;
    let false_alarms = all.iter().filter(|r| r.0).count();
    let clean = all.iter().filter(|r| r.1).count() as f64 / n;
    let coverage = all.iter().filter(|r| r.2).count() as f64 / n;
    eprintln!(
        "{} answers with the right K1: {false_alarms} said contradicted, {:.1}% clean, 95% \
         ellipses cover {:.1}%",
        all.len(),
        100.0 * clean,
        100.0 * coverage
    );
    // Under the right noise the test fires once in a thousand answers: of 600, more than 4
    // would happen with probability below 0.2%.
    assert!(false_alarms <= 4, "{false_alarms}");
    assert!(clean > 0.95, "{clean}");
    // Coverage: 95% with a binomial standard error of 0.9% at 600 answers.
    assert!((0.92..=0.98).contains(&coverage), "{coverage}");
}
