//! The modern locator's diagnostics: what a user should know about an answer and can act
//! on: a bias the bearings barely tell from the position, a track through the sensor, a
//! sensor that reports counter-clockwise.

use super::linalg::Sym;
use super::linalg::{eliminate_slot, inv_sym};
use super::options::MlOptions;
use super::problem::{Eval, Problem};
use crate::bias::BiasMode;
use crate::error::CoreError;
use crate::report::{SensorData, TargetPass};
use crate::warning::{SPAN_INFLATION_LIMIT, Warning, small_span_warning, track_near_warning};

/// What the diagnostics look at: the problem, its evaluation at the answer, the Fisher
/// information there, the data and options it was fitted with, the rms residual and the
/// noise scale (radians).
pub(super) struct Context<'c, 'd> {
    pub(super) prob: &'c Problem<'d>,
    pub(super) e: &'c Eval,
    /// The answer's parameters.
    pub(super) p: &'c [f64; 4],
    pub(super) info: &'c Sym,
    pub(super) data: &'c SensorData<'d>,
    pub(super) opts: &'c MlOptions,
    pub(super) rms: f64,
    pub(super) sigma: f64,
}

impl Context<'_, '_> {
    /// The factor from the information's unit noise to the answer's: the estimated sigma,
    /// or 1 where the reports give theirs.
    fn sigma_scale(&self) -> f64 {
        if self.prob.sigma_known {
            1.0
        } else {
            self.sigma
        }
    }
}

/// The information with slot `k` removed (the slots above it move down one).
fn drop_slot(info: &Sym, n: usize, k: usize) -> Sym {
    let mut out = [[0.0; 4]; 4];
    let idx: Vec<usize> = (0..n).filter(|&i| i != k).collect();
    for (a, &i) in idx.iter().enumerate() {
        for (b, &j) in idx.iter().enumerate() {
            out[a][b] = info[i][j];
        }
    }
    out
}

/// Adds the diagnostics' warnings.
pub(super) fn diagnose(c: &Context<'_, '_>, warnings: &mut Vec<Warning>) -> Result<(), CoreError> {
    let (prob, e) = (c.prob, c.e);
    let n = e.r.len();
    // The position's information with the bias (x, y, bias), the clock offset eliminated
    // where it is free (its Schur complement), for the span test.
    if let (Some(kb), None) = (prob.bias_slot, c.opts.bias_prior) {
        let reduced = prob
            .clock_slot
            .map_or(*c.info, |k| eliminate_slot(c.info, prob.np, k));
        let mut info3 = [[0.0; 3]; 3];
        let keep = [0, 1, kb];
        for (a, &i) in keep.iter().enumerate() {
            for (b, &j) in keep.iter().enumerate() {
                info3[a][b] = reduced[i][j];
            }
        }
        // The model bearings, from the residuals (r = alpha - b - theta).
        let b = prob.bias_of(c.p);
        let thetas = || {
            (prob.reps.iter().zip(&e.r))
                .map(|(rep, r)| rep.alpha - b - r)
                .collect()
        };
        warnings.extend(small_span_warning(&info3, thetas));
    }
    // A clock offset barely told from the position: how much not knowing it costs.
    if let Some(kc) = prob.clock_slot {
        let without = drop_slot(c.info, prob.np, kc);
        if let (Some(full), Some(known)) =
            (inv_sym(c.info, prob.np), inv_sym(&without, prob.np - 1))
        {
            let inflation = ((full[0][0] + full[1][1]) / (known[0][0] + known[1][1])).sqrt();
            if inflation > SPAN_INFLATION_LIMIT || !inflation.is_finite() {
                warnings.push(Warning::ClockConfounded {
                    inflation,
                    sd_s: full[kc][kc].max(0.0).sqrt() * c.sigma_scale(),
                });
            }
        }
    }
    warnings.extend(track_near_warning(e.rho2.iter().map(|r2| r2.sqrt())));
    // A fit far worse than the noise: is the sensor mirrored?
    let poor = if prob.sigma_known {
        let chi2: f64 = (0..n)
            .map(|i| (e.r[i] / prob.reps[i].noise()).powi(2))
            .sum();
        chi2 / (n.saturating_sub(prob.np).max(1) as f64) > 4.0
    } else {
        c.sigma > 3f64.to_radians()
    };
    if poor && n > prob.np + 1 {
        let mirrored = SensorData {
            sensor: c.data.sensor,
            passes: c
                .data
                .passes
                .iter()
                .map(|p| TargetPass {
                    target: p.target,
                    track: p.track,
                    reports: p
                        .reports
                        .iter()
                        .map(|o| o.with_bearing(-o.bearing))
                        .collect(),
                })
                .collect(),
        };
        let mopts = MlOptions {
            diagnostics: false,
            bias: match c.opts.bias {
                BiasMode::Given(b) => BiasMode::Given(-b),
                BiasMode::Estimate => BiasMode::Estimate,
            },
            bias_prior: None,
            ..*c.opts
        };
        if let Ok(m) = super::locate_ml(&mirrored, &mopts) {
            if m.rms_residual < 0.5 * c.rms {
                warnings.push(Warning::Mirrored {
                    rms_deg: c.rms.to_degrees(),
                    mirrored_rms_deg: m.rms_residual.to_degrees(),
                });
            }
        }
    }
    Ok(())
}
