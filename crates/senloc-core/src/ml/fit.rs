//! One fit of the modern locator, as a pipeline of its stages: the problem, the start, the
//! (robust) least-squares stages, the binned stage, the noise, the covariance, the
//! residuals and the diagnostics.

use super::covariance::{covariance, residual_rows};
use super::diagnostics::{Context, diagnose};
use super::linalg::{Sym, inv_sym};
use super::lm::LmRun;
use super::loss::Loss;
use super::options::{MlOptions, NoiseModel};
use super::problem::{Objective, Problem};
use super::solution::MlSolution;
use super::solution::{Termination, ellipse_k2};
use super::start::start;
use crate::angle::wrap_pi;
use crate::bias::BiasMode;
use crate::error::CoreError;
use crate::reliability::assess;
use crate::report::SensorData;
use crate::track::{Track, Trajectory};
use crate::warning::{WILD_BEARING_SD, Warning};

/// [`super::locate_ml`] without the test of a given bias.
pub(super) fn fit(data: &SensorData<'_>, opts: &MlOptions) -> Result<MlSolution, CoreError> {
    opts.validate()?;
    let (prob, at_reception) = Problem::new(data, opts)?;
    let (p0, spare) = start(&prob, opts, &at_reception)?;
    let mut run = m_stages(&prob, opts, p0, spare)?;
    // Binned reports: refine by their exact likelihood, from the least-squares answer. A
    // robust loss keeps its own objective, since under the interval likelihood one wild
    // bearing would weigh as much as its distance from its bin.
    if let (Some(width), Loss::L2) = (opts.bin_width, opts.loss) {
        run = prob.binned_stage(run, width, opts.max_iter)?;
    }
    let sigma = if prob.sigma_known {
        1.0
    } else {
        prob.scale_for(opts.loss, &run.e)
    };
    let cov = covariance(&prob, &run.e, sigma, opts)?;
    let residuals = residual_rows(&prob, &run.e, sigma, opts.loss);
    let n = prob.n();
    let rms = (run.e.r.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();

    let mut warnings = Vec::new();
    if !run.termination.converged() {
        warnings.push(Warning::NotConverged {
            iterations: run.iterations,
        });
    }
    let n_out = residuals.iter().filter(|r| r.outlier).count();
    if n_out > 0 && opts.loss != Loss::L2 {
        // Said only where the down-weighting mattered: the robust answer stands more than
        // a standard deviation from least squares' from the same point.
        let moved = moved_from_least_squares(&prob, &run, sigma, &cov.cov, opts.max_iter)?;
        if moved > 1.0 {
            warnings.push(Warning::Outliers {
                n: n_out,
                of: n,
                moved_sd: moved,
            });
        }
    }
    if opts.loss == Loss::L2 && n > prob.np {
        warnings.extend(wild_bearings(&prob, &run.e, sigma, &cov.cov));
    }
    let n_extrap = prob
        .reps
        .iter()
        .zip(&run.e.tau)
        .filter(|(r, tau)| {
            let (a, b) = r.track.span();
            matches!(r.track, Track::Sampled(_)) && (**tau < a - 1e-9 || **tau > b + 1e-9)
        })
        .count();
    if n_extrap > 0 {
        warnings.push(Warning::ExtrapolatedTrack { n: n_extrap });
    }
    if opts.diagnostics {
        let ctx = Context {
            prob: &prob,
            e: &run.e,
            p: &run.p,
            info: &cov.info,
            data,
            opts,
            rms,
            sigma,
        };
        diagnose(&ctx, &mut warnings)?;
    }

    // The root of the least squared range: the root is monotone.
    let closest = run
        .e
        .rho2
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .sqrt();
    let estimating = matches!(opts.bias, BiasMode::Estimate);
    let ellipse = crate::uncertainty::Ellipse::from_cov(
        [
            [cov.cov[0][0], cov.cov[0][1]],
            [cov.cov[1][0], cov.cov[1][1]],
        ],
        ellipse_k2(!prob.sigma_known, prob.dof()),
    );
    let mut unreliable = assess(
        n,
        prob.np,
        !prob.sigma_known,
        prob.bias_slot.map(|k| cov.cov[k][k].sqrt()),
        ellipse.semi_major,
        closest,
        run.termination.converged(),
    );
    if prob.sigma_known {
        unreliable.extend(known_noise_test(&prob, &run.e, &residuals, opts.loss));
    }
    // The public covariance is (x, y, bias); the clock's variance beside it.
    let mut cov3 = [[0.0; 3]; 3];
    let slots = [Some(0), Some(1), prob.bias_slot];
    for (a, sa) in slots.iter().enumerate() {
        for (b, sb) in slots.iter().enumerate() {
            if let (Some(i), Some(j)) = (sa, sb) {
                cov3[a][b] = cov.cov[*i][*j];
            }
        }
    }

    Ok(MlSolution {
        x: run.p[0],
        y: run.p[1],
        bias: wrap_pi(prob.bias_of(&run.p)),
        bias_estimated: estimating,
        cov: cov3,
        clock_offset: prob.clock_slot.map(|k| run.p[k]),
        sd_clock: prob.clock_slot.map(|k| cov.cov[k][k].sqrt()),
        cov_clock: prob.clock_slot.map(|k| {
            let at = |s: Option<usize>| s.map_or(0.0, |i| cov.cov[k][i]);
            [at(Some(0)), at(Some(1)), at(prob.bias_slot), cov.cov[k][k]]
        }),
        sigma: if prob.sigma_known {
            // The reports' own: report the rms of their sigmas.
            (prob.reps.iter().map(|r| r.noise().powi(2)).sum::<f64>() / n as f64).sqrt()
        } else {
            sigma
        },
        sigma_estimated: !prob.sigma_known,
        dof: prob.dof(),
        rms_residual: rms,
        iterations: run.iterations,
        converged: run.termination.converged(),
        termination: run.termination,
        residuals,
        warnings,
        unreliable,
        closest_range_m: closest,
        emission_times: run.e.tau.clone(),
        n_reports: n,
    })
}

/// A given noise against the residuals ([`crate::reliability::noise_contradicted`]): each
/// residual over the standard deviation its report was given (its sigma, or K1 / SNR, with
/// the bins' width^2/12 and its weight), over the reports the loss kept (a robust loss's
/// rejected reports are not counted: rejecting them is what it was asked to do).
fn known_noise_test(
    prob: &Problem<'_>,
    e: &super::problem::Eval,
    residuals: &[super::solution::ReportResidual],
    loss: Loss,
) -> Option<crate::reliability::Unreliable> {
    let (mut chi2, mut ss, mut s2, mut used) = (0.0, 0.0, 0.0, 0usize);
    for (i, rep) in prob.reps.iter().enumerate() {
        if loss != Loss::L2 && residuals[i].outlier {
            continue;
        }
        let sd = prob.sd(i, 1.0);
        chi2 += (e.r[i] / sd).powi(2);
        ss += e.r[i] * e.r[i];
        s2 += rep.noise().powi(2);
        used += 1;
    }
    let dof = used.saturating_sub(prob.np);
    crate::reliability::noise_contradicted(chi2, dof as f64).then(|| {
        crate::reliability::Unreliable::NoiseContradicted {
            rms_deg: (ss / used as f64).sqrt().to_degrees(),
            sigma_deg: (s2 / used as f64).sqrt().to_degrees(),
            chi2,
            dof,
        }
    })
}

/// The least-squares stage, or the robust stages (Huber first for a redescending loss),
/// from `p0`. The robust weights and a bias prior need a noise scale: it is re-estimated
/// from the residuals until it settles, as are the weights of a range-dependent noise
/// model. Plain least squares without a prior does not depend on the scale, and takes one
/// round. `spare` is an evaluation whose buffers the first is made in.
fn m_stages(
    prob: &Problem<'_>,
    opts: &MlOptions,
    p0: [f64; 4],
    spare: super::problem::Eval,
) -> Result<LmRun, CoreError> {
    let needs_scale = !prob.sigma_known && (opts.loss != Loss::L2 || opts.bias_prior.is_some());
    let needs_rounds = needs_scale || opts.noise != NoiseModel::Constant;
    let stages: &[Loss] = if opts.loss.redescending() {
        &[Loss::HUBER, opts.loss]
    } else {
        std::slice::from_ref(&opts.loss)
    };
    let mut e = spare;
    prob.eval_into(&p0, &mut e)?;
    prob.refresh_noise(&e);
    let mut sigma = if prob.sigma_known {
        1.0
    } else {
        prob.scale_for(opts.loss, &e)
    };
    let mut run = LmRun {
        p: p0,
        e,
        iterations: 0,
        termination: Termination::MaxIterations,
    };
    for &loss in stages {
        for _round in 0..20 {
            let before = run.iterations;
            run = prob.lm(run.p, run.e, sigma, &Objective::M(loss), opts.max_iter)?;
            run.iterations += before;
            if !needs_rounds {
                break;
            }
            let moved = prob.refresh_noise(&run.e);
            let s_new = if prob.sigma_known {
                sigma
            } else {
                prob.scale_for(loss, &run.e)
            };
            let settled = (s_new - sigma).abs() <= 1e-6 * sigma && moved <= 1e-6;
            sigma = s_new;
            if settled {
                break;
            }
        }
    }
    Ok(run)
}

/// How far (in standard deviations, the Mahalanobis distance under `cov`) the answer of
/// `run` stands from least squares' started at it.
fn moved_from_least_squares(
    prob: &Problem<'_>,
    run: &LmRun,
    sigma: f64,
    cov: &Sym,
    max_iter: usize,
) -> Result<f64, CoreError> {
    let e = prob.eval(&run.p)?;
    let l2 = prob.lm(run.p, e, sigma, &Objective::M(Loss::L2), max_iter)?;
    let np = prob.np;
    let Some(inv) = inv_sym(cov, np) else {
        return Ok(f64::INFINITY);
    };
    let mut d = [0.0; 4];
    for a in 0..np {
        d[a] = l2.p[a] - run.p[a];
    }
    if let Some(k) = prob.bias_slot {
        d[k] = wrap_pi(d[k]);
    }
    let mut q = 0.0;
    for a in 0..np {
        for b in 0..np {
            q += d[a] * inv[a][b] * d[b];
        }
    }
    Ok(q.max(0.0).sqrt())
}

/// Under least squares, the bearings far from the fit that pull the answer: a residual
/// beyond [`WILD_BEARING_SD`] robust standard deviations (and beyond what the largest of
/// `n` Gaussian residuals reaches at the 0.1% level), whose removal would move the answer
/// by more than its standard deviation. The robust scale keeps one wild bearing from
/// hiding itself by inflating sigma; the move, from the report's influence with its
/// leverage, keeps the noise that merely grows with range from being called wild.
fn wild_bearings(
    prob: &Problem<'_>,
    e: &super::problem::Eval,
    sigma: f64,
    cov: &Sym,
) -> Option<Warning> {
    let n = prob.n();
    let np = prob.np;
    let robust = if prob.sigma_known {
        1.0
    } else {
        // Where the robust scale is surely large enough that no residual stands beyond
        // WILD_BEARING_SD of it, the scale (a selection) is not needed: the median of
        // |r| / noise is at least t once more than half of them are, and with it the
        // scale 1.4826 t, a little above the largest over WILD_BEARING_SD.
        let a = |i: usize| (e.r[i] / prob.reps[i].noise()).abs();
        let largest = (0..n).map(a).fold(0.0, f64::max);
        let t = 1.001 * largest / (WILD_BEARING_SD * 1.4826);
        let above = (0..n).filter(|&i| a(i) >= t).count();
        if n > 0 && above > n / 2 + 1 && largest.is_finite() {
            return None;
        }
        prob.mad_sigma(e)
    };
    // The limit is the larger of WILD_BEARING_SD and the normal quantile of
    // 1e-3 / (2 n); beyond the floor, a residual is compared with the quantile by its
    // tail (smaller past it), one tail a residual rather than the quantile's search.
    let ln_level = (1e-3 / (2.0 * n as f64)).ln();
    let (mut count, mut worst) = (0, 0.0f64);
    for i in 0..n {
        let u = (e.r[i] / prob.sd(i, robust)).abs();
        if u <= WILD_BEARING_SD || crate::normal::ln_upper_tail(u) >= ln_level {
            continue;
        }
        // The answer without report i: dp = C g / (1 - h), g its gradient contribution.
        let sd = prob.sd(i, sigma);
        let j = &e.j[i];
        let mut cj = [0.0; 4];
        for a in 0..np {
            for b in 0..np {
                cj[a] += cov[a][b] * j[b];
            }
        }
        let h: f64 = (0..np).map(|a| j[a] * cj[a]).sum::<f64>() / (sd * sd);
        // The move's Mahalanobis length: |r| / sd^2 sqrt(j C j) / (1 - h).
        let moved =
            (e.r[i].abs() / (sd * sd)) * (h * sd * sd).max(0.0).sqrt() / (1.0 - h).max(1e-9);
        if moved > 1.0 {
            count += 1;
            worst = worst.max(u);
        }
    }
    (count > 0).then_some(Warning::WildBearings {
        n: count,
        of: n,
        worst_sd: worst,
    })
}
