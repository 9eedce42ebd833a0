//! Robust losses on standardised residuals, for iteratively reweighted least squares.

/// A loss `rho(u)` on the standardised residual `u = r / sigma`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loss {
    /// Plain least squares: the maximum likelihood under Gaussian noise.
    L2,
    /// Huber: quadratic within `k`, linear beyond (k = 1.345 gives 95% efficiency).
    Huber(f64),
    /// Andrews' sine: redescending, zero influence beyond `a pi` (a = 1.339).
    Andrews(f64),
    /// Cauchy: `c^2/2 log(1 + (u/c)^2)` (c = 2.385).
    Cauchy(f64),
}

impl Loss {
    pub const HUBER: Loss = Loss::Huber(1.345);
    pub const ANDREWS: Loss = Loss::Andrews(1.339);
    pub const CAUCHY: Loss = Loss::Cauchy(2.385);

    /// The loss's name, as the outputs give it.
    pub fn name(&self) -> &'static str {
        match self {
            Loss::L2 => "l2",
            Loss::Huber(_) => "huber",
            Loss::Andrews(_) => "andrews",
            Loss::Cauchy(_) => "cauchy",
        }
    }

    /// Whether the loss is redescending, so it needs a start inside the basin (we start
    /// it from the Huber fit).
    pub fn redescending(&self) -> bool {
        matches!(self, Loss::Andrews(_) | Loss::Cauchy(_))
    }

    pub fn rho(&self, u: f64) -> f64 {
        match *self {
            Loss::L2 => 0.5 * u * u,
            Loss::Huber(k) => {
                if u.abs() <= k {
                    0.5 * u * u
                } else {
                    k * u.abs() - 0.5 * k * k
                }
            }
            Loss::Andrews(a) => {
                if u.abs() <= a * std::f64::consts::PI {
                    a * a * (1.0 - (u / a).cos())
                } else {
                    2.0 * a * a
                }
            }
            Loss::Cauchy(c) => 0.5 * c * c * (1.0 + (u / c).powi(2)).ln(),
        }
    }

    /// `psi(u) = rho'(u)`.
    pub fn psi(&self, u: f64) -> f64 {
        match *self {
            Loss::L2 => u,
            Loss::Huber(k) => u.clamp(-k, k),
            Loss::Andrews(a) => {
                if u.abs() <= a * std::f64::consts::PI {
                    a * (u / a).sin()
                } else {
                    0.0
                }
            }
            Loss::Cauchy(c) => u / (1.0 + (u / c).powi(2)),
        }
    }

    /// `psi'(u)`, for the M-estimator's covariance.
    pub fn dpsi(&self, u: f64) -> f64 {
        match *self {
            Loss::L2 => 1.0,
            Loss::Huber(k) => {
                if u.abs() <= k {
                    1.0
                } else {
                    0.0
                }
            }
            Loss::Andrews(a) => {
                if u.abs() <= a * std::f64::consts::PI {
                    (u / a).cos()
                } else {
                    0.0
                }
            }
            Loss::Cauchy(c) => {
                let q = (u / c).powi(2);
                (1.0 - q) / (1.0 + q).powi(2)
            }
        }
    }

    /// IRLS weight `psi(u) / u`, in [0, 1].
    pub fn weight(&self, u: f64) -> f64 {
        if u.abs() < 1e-12 {
            return 1.0;
        }
        (self.psi(u) / u).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn psi_is_the_derivative_of_rho() {
        for loss in [Loss::L2, Loss::HUBER, Loss::ANDREWS, Loss::CAUCHY] {
            for &u in &[-5.0, -1.0, -0.3, 0.2, 1.2, 2.0, 3.9] {
                let h = 1e-6;
                let num = (loss.rho(u + h) - loss.rho(u - h)) / (2.0 * h);
                assert_abs_diff_eq!(num, loss.psi(u), epsilon = 1e-6);
                let num2 = (loss.psi(u + h) - loss.psi(u - h)) / (2.0 * h);
                if (u.abs() - 1.345).abs() > 1e-3
                    && (u.abs() - 1.339 * std::f64::consts::PI).abs() > 1e-3
                {
                    assert_abs_diff_eq!(num2, loss.dpsi(u), epsilon = 1e-5);
                }
            }
        }
        assert_eq!(Loss::HUBER.weight(10.0), 0.1345);
        assert_eq!(Loss::ANDREWS.weight(10.0), 0.0);
    }
}
