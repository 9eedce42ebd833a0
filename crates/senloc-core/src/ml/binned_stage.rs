//! The binned stage of the modern locator: from the least-squares answer, maximise the
//! binned reports' exact likelihood ([`super::binned`]) over the position (and bias), and
//! over the noise without the bins unless the reports give theirs, in turn until the noise
//! settles.

use super::binned::bin_nll;
use super::lm::LmRun;
use super::problem::{Eval, Objective, Problem, Rep};

/// The binned likelihood's floor on the noise, as a fraction of the bin width. Where the
/// bins are all the noise, the likelihood is flat over the set of positions that put every
/// bearing in its bin, and a fit with hard walls stops at the edge it came in by; walls
/// softened by a 25th of a bin centre it. Table 1's bins runs chose the value: a 100th
/// (and a 200th) left ml 8-11% worse than SPL 100 m from the track at 512 bins (1000
/// trials), a 50th 8%, a 25th level with it, and a 14th gave up a fifth of the gain at 64
/// bins.
const BIN_NOISE_FLOOR: f64 = 0.04;

impl Problem<'_> {
    /// Each report's noise without its bins (radians) for the binned likelihood, given
    /// the common sigma (ignored with the reports' own sigma, which then stands less its
    /// bins' share), at least [`BIN_NOISE_FLOOR`] of a bin.
    pub(super) fn bin_noise(&self, width: f64, sigma: f64) -> Vec<f64> {
        self.reps
            .iter()
            .map(|r| self.bin_sd(r, width, sigma))
            .collect()
    }

    /// One report's noise of [`Problem::bin_noise`].
    pub(super) fn bin_sd(&self, r: &Rep<'_>, width: f64, sigma: f64) -> f64 {
        let floor = width * BIN_NOISE_FLOOR;
        let own2 = if self.sigma_known {
            (r.noise().powi(2) - width * width / 12.0 / r.weight).max(0.0)
        } else {
            (sigma * r.noise()).powi(2)
        };
        (own2 + floor * floor).sqrt()
    }

    /// The binned reports' negative log-likelihood at residuals `e.r` with the common
    /// sigma `sigma`: the golden-section search's objective, so without allocating.
    pub(super) fn bin_nll(&self, e: &Eval, width: f64, sigma: f64) -> f64 {
        e.r.iter()
            .zip(&self.reps)
            .map(|(r, rep)| bin_nll(*r, 0.5 * width, self.bin_sd(rep, width, sigma)))
            .sum()
    }
}

impl Problem<'_> {
    /// The binned stage from the least-squares run `run`; returns the refined run, its
    /// iterations added to the earlier ones.
    pub(super) fn binned_stage(
        &self,
        mut run: LmRun,
        width: f64,
        max_iter: usize,
    ) -> Result<LmRun, crate::error::CoreError> {
        let half = 0.5 * width;
        let dof = self.dof();
        // The least-squares residuals bound the noise from above: they hold the bins too.
        let n = run.e.r.len() as f64;
        let ss: f64 = run.e.r.iter().map(|r| r * r).sum::<f64>() * n / dof.max(1) as f64;
        let kk: f64 = self.reps.iter().map(|r| r.noise().powi(2)).sum();
        let upper = (ss / kk).sqrt();
        // Start from the method of moments: the residuals' variance less the bins'.
        let mut sigma = ((ss - n * width * width / 12.0) / kk).max(0.0).sqrt();
        for _round in 0..10 {
            let s = self.bin_noise(width, sigma);
            // Bins far finer than the noise change nothing.
            if !s.iter().any(|&si| half > 0.05 * si) {
                break;
            }
            let obj = Objective::Binned { half, s: &s };
            let before = run.iterations;
            run = self.lm(run.p, run.e, 1.0, &obj, max_iter)?;
            run.iterations += before;
            if self.sigma_known {
                break;
            }
            let next = golden_min(0.0, upper, |sg| self.bin_nll(&run.e, width, sg));
            let settled = (next - sigma).abs() <= 1e-2 * upper;
            sigma = next;
            if settled {
                break;
            }
        }
        Ok(run)
    }
}

/// The minimiser of `f` on `[lo, hi]` by golden-section search to a hundredth of the
/// interval (the binned likelihood is unimodal in the noise for fixed residuals).
fn golden_min(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > 1e-2 * (hi - lo) {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}
