//! The modern locator's diagnostics: what a user should know about an answer and can act
//! on: a bias the bearings barely tell from the position, a track through the sensor, a
//! sensor that reports counter-clockwise.

use super::linalg::Sym;
use super::options::MlOptions;
use super::problem::{Eval, Problem};
use crate::bias::BiasMode;
use crate::error::CoreError;
use crate::report::{Observation, SensorData, TargetPass};
use crate::warning::{Warning, small_span_warning, track_near_warning};

/// What the diagnostics look at: the problem, its evaluation at the answer, the Fisher
/// information there, the data and options it was fitted with, the rms residual and the
/// noise scale (radians).
pub(super) struct Context<'c, 'd> {
    pub(super) prob: &'c Problem<'d>,
    pub(super) e: &'c Eval,
    pub(super) info: &'c Sym,
    pub(super) data: &'c SensorData<'d>,
    pub(super) opts: &'c MlOptions,
    pub(super) rms: f64,
    pub(super) sigma: f64,
}

/// Adds the diagnostics' warnings.
pub(super) fn diagnose(c: &Context<'_, '_>, warnings: &mut Vec<Warning>) -> Result<(), CoreError> {
    let (prob, e) = (c.prob, c.e);
    let n = e.r.len();
    if prob.np == 3 && c.opts.bias_prior.is_none() {
        warnings.extend(small_span_warning(c.info, &e.theta));
    }
    warnings.extend(track_near_warning(&e.rho));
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
                        .map(|o| Observation {
                            bearing: -o.bearing,
                            ..*o
                        })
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
