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
        crate::normal::upper_quantile(0.5 * super::GIVEN_BIAS_LEVEL)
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

/// Student's t quantile at 1 - GIVEN_BIAS_LEVEL / 2 with `dof` degrees of freedom, exact
/// (4.587 at 10 dof, where the Cornish-Fisher expansion used before gave 4.577).
fn t_given_bias(dof: usize) -> f64 {
    crate::dist::t_two_sided_quantile(super::GIVEN_BIAS_LEVEL, dof.max(1) as f64)
}

#[cfg(test)]
mod tests {
    /// NIST/SEMATECH e-Handbook 1.3.6.7.2, upper tail 0.0005: 4.587 at 10 degrees of
    /// freedom, 3.850 at 20 (the Cornish-Fisher form used before gave 4.577 at 10).
    #[test]
    fn t_point_matches_the_table() {
        assert!((super::t_given_bias(10) - 4.587).abs() < 5e-4);
        assert!((super::t_given_bias(20) - 3.850).abs() < 5e-4);
    }
}
