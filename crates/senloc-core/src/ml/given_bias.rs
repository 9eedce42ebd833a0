//! The test of a given bias against the bearings: where the bias the bearings imply
//! differs from the one given at the [`GIVEN_BIAS_LEVEL`](super::GIVEN_BIAS_LEVEL) level, the answer is the fit with
//! the bias estimated, with a [`Warning::GivenBiasRejected`].

use super::options::{GIVEN_BIAS_MIN_DOF, MlOptions};
use super::solution::MlSolution;
use crate::angle::wrap_pi;
use crate::bias::BiasMode;
use crate::report::SensorData;
use crate::warning::Warning;

/// With the bias given, `given` (the fit with it) unless the bearings contradict it;
/// then the fit with the bias estimated, warned. Without enough degrees of freedom for
/// the test ([`GIVEN_BIAS_MIN_DOF`]), or where the bias cannot be estimated, the given
/// one stands.
pub(super) fn test_given_bias(
    data: &SensorData<'_>,
    opts: &MlOptions,
    given: MlSolution,
) -> MlSolution {
    let BiasMode::Given(b0) = opts.bias else {
        return given;
    };
    if !opts.check_given_bias || given.dof < GIVEN_BIAS_MIN_DOF {
        return given;
    }
    // The test needs only the free fit's bias and covariance: its diagnostics (the mirror
    // check is a fit of its own) are run only where the free fit becomes the answer.
    let free_opts = MlOptions {
        bias: BiasMode::Estimate,
        bias_prior: None,
        diagnostics: false,
        ..*opts
    };
    // Where the bias cannot be estimated at all, the given one stands.
    let Ok(free) = super::fit::fit(data, &free_opts) else {
        return given;
    };
    let sd = free.cov[2][2].sqrt();
    // Below ten nanoradians a difference is the fits' convergence, not the data.
    let z = wrap_pi(free.bias - b0) / sd.max(1e-8);
    let crit = if free.sigma_estimated {
        t_given_bias(free.dof)
    } else {
        Z_GIVEN_BIAS
    };
    if !(sd > 0.0 && z.abs() > crit && free.converged) {
        return given;
    }
    let mut free = if opts.diagnostics {
        let Ok(full) = super::fit::fit(
            data,
            &MlOptions {
                diagnostics: true,
                ..free_opts
            },
        ) else {
            return given;
        };
        full
    } else {
        free
    };
    free.warnings.push(Warning::GivenBiasRejected {
        given_deg: b0.to_degrees(),
        estimated_deg: free.bias.to_degrees(),
        sd_deg: sd.to_degrees(),
        z,
    });
    free
}

/// The standard normal's 1 - GIVEN_BIAS_LEVEL / 2 quantile.
const Z_GIVEN_BIAS: f64 = 3.290_526_731_491_9;

/// Student's t quantile at 1 - GIVEN_BIAS_LEVEL / 2 with `dof` degrees of freedom, by the
/// Cornish-Fisher expansion about the normal quantile (Abramowitz & Stegun 26.7.5): 4.577
/// for 10 dof against the exact 4.587, and closer above.
fn t_given_bias(dof: usize) -> f64 {
    let z = Z_GIVEN_BIAS;
    let v = dof.max(1) as f64;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * v)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
}
