//! Levenberg-Marquardt on the problem's cost at a fixed noise scale, with the reason it
//! stopped.
//!
//! Hand-written rather than taken from a crate: the problem has two or three unknowns, the
//! cost is a sum over reports whose residuals need the exact emission time recomputed at
//! every trial point (with a per-report search hint), and the binned objective needs
//! Newton's per-report curvature in place of Gauss-Newton's; a 3x3 solve per step is all
//! the linear algebra.

use super::linalg::{Sym, inv_sym, mul_vec};
use super::problem::{Eval, Objective, Problem};
use super::solution::Termination;
use crate::error::CoreError;

/// Where a run of Levenberg-Marquardt ended.
pub(super) struct LmRun {
    pub(super) p: [f64; 4],
    pub(super) e: Eval,
    pub(super) iterations: usize,
    pub(super) termination: Termination,
}

/// Damping tries per iteration before the step is given up.
const MAX_DAMPING_TRIES: usize = 30;

/// The step, in the estimate's standard deviations, below which the fit has converged.
const STEP_SD: f64 = 1e-2;

/// The most damping under which a step's size still tells how far the minimum is: the
/// diagonal grows by at most 1%, and the step shrinks by at most as much.
const LIGHT_DAMPING: f64 = 1e-2;

impl Problem<'_> {
    /// Levenberg-Marquardt on the IRLS cost at a fixed sigma from `p` (`e` its
    /// evaluation).
    pub(super) fn lm(
        &self,
        mut p: [f64; 4],
        mut e: Eval,
        sigma: f64,
        obj: &Objective<'_>,
        max_iter: usize,
    ) -> Result<LmRun, CoreError> {
        // Each report's 1 / sd at this sigma, once for the run.
        let mut inv_sd = Vec::with_capacity(self.n());
        self.inv_sds(sigma, &mut inv_sd);
        let mut cost = self.cost(&e, &p, &inv_sd, obj);
        let mut lambda = 1e-3;
        // The trial point's evaluation, its buffers reused from step to step.
        let mut eq = Eval::with_capacity(self.n());
        for it in 1..=max_iter {
            let (h, g) = self.normal(&e, &p, &inv_sd, obj);
            // The residuals' own scale against sigma's, at most one: where the bearings
            // fit far better than sigma says (noise-free data, a sigma estimated at the
            // start), the estimate's deviation, and with it the tolerance, is as much
            // smaller.
            let fit = self.fit_scale(&e, &p, &inv_sd, obj, cost);
            // Converged once the step is a hundredth of the estimate's own standard
            // deviation (inv ~ the covariance, times the fit's scale), or below a tenth of
            // a millimetre, a nanoradian and a microsecond: far below any answer's
            // uncertainty.
            // `floors`: whether the absolute sizes count.
            let small = |d: &[f64; 4], inv: &Sym, floors: bool| {
                let tiny = |a: usize, abs: f64| {
                    (floors && d[a].abs() < abs)
                        || d[a].abs() < STEP_SD * fit * inv[a][a].max(0.0).sqrt()
                };
                tiny(0, 1e-4)
                    && tiny(1, 1e-4)
                    && self.bias_slot.is_none_or(|k| tiny(k, 1e-9))
                    && self.clock_slot.is_none_or(|k| tiny(k, 1e-6))
            };
            let mut accepted = false;
            for attempt in 0..MAX_DAMPING_TRIES {
                let mut hd = h;
                for a in 0..self.np {
                    hd[a][a] += lambda * h[a][a].max(1e-30);
                }
                let Some(inv) = inv_sym(&hd, self.np) else {
                    lambda *= 10.0;
                    continue;
                };
                let d = mul_vec(&inv, &g, self.np);
                // The step from here is already below the tolerance: `p` is within it of
                // the minimum, and the evaluation at `p` is the answer's, so the trial
                // point is not evaluated (one evaluation of the two or three a fit makes).
                // Asked of the first, lightly damped step only (a step shortened by heavy
                // damping says nothing of the distance left), and against the estimate's
                // deviation alone: a step under the absolute floors may still be most of
                // what the residuals of noise-free bearings are, and is taken.
                if attempt == 0 && lambda <= LIGHT_DAMPING && small(&d, &inv, false) {
                    return Ok(LmRun {
                        p,
                        e,
                        iterations: it - 1,
                        termination: Termination::StepSmall,
                    });
                }
                let mut q = p;
                for a in 0..self.np {
                    q[a] -= d[a];
                }
                self.eval_into(&q, &mut eq)?;
                let cq = self.cost(&eq, &q, &inv_sd, obj);
                if cq <= cost {
                    // The step is taken; Gauss-Newton's next, what remains, is smaller
                    // again by about as much.
                    let small = small(&d, &inv, true);
                    let flat = cost - cq <= 1e-15 * cost.max(1e-300);
                    p = q;
                    std::mem::swap(&mut e, &mut eq);
                    cost = cq;
                    lambda = (lambda / 3.0).max(1e-12);
                    accepted = true;
                    if small || flat {
                        let termination = if small {
                            Termination::StepSmall
                        } else {
                            Termination::CostFlat
                        };
                        return Ok(LmRun {
                            p,
                            e,
                            iterations: it,
                            termination,
                        });
                    }
                    break;
                }
                lambda *= 4.0;
            }
            if !accepted {
                // No damped step lowers the cost. At a minimum the undamped Newton step
                // is itself below the estimate's uncertainty: the arithmetic's floor.
                let at_minimum = inv_sym(&h, self.np).is_some_and(|inv| {
                    let d = mul_vec(&inv, &g, self.np);
                    (0..self.np).all(|a| d[a].abs() <= 1e-2 * inv[a][a].max(0.0).sqrt())
                });
                return Ok(LmRun {
                    p,
                    e,
                    iterations: it,
                    termination: Termination::NoDescent { at_minimum },
                });
            }
        }
        Ok(LmRun {
            p,
            e,
            iterations: max_iter,
            termination: Termination::MaxIterations,
        })
    }
}
