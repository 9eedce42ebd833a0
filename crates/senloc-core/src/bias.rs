//! How a locator treats the sensor's rotation bias: estimated, or given.

/// How a locator treats the rotation bias (the 1975 listing's KFLAG).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BiasMode {
    /// KFLAG = 0: estimate the bias (SPL: from triplets).
    Estimate,
    /// KFLAG = 1: the bias is given (radians, `reported - true`).
    Given(f64),
}
