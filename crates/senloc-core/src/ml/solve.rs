//! Maximum likelihood (and robust M-estimation) of a sensor's position and bias by
//! Levenberg-Marquardt with iteratively reweighted least squares.

use super::binned::{bin_nll, bin_term};
use super::linalg::{Sym, inv_sym, mul_vec};
use super::loss::Loss;
use super::model::predict_hinted;
use super::start::{StartRow, closed_form_start};
use crate::angle::{span, wrap_pi};
use crate::classic::BiasMode;
use crate::error::{CoreError, Degeneracy};
use crate::report::SensorData;
use crate::track::{Track, Trajectory};
use std::cell::Cell;
use std::fmt;

/// How a report's bearing noise depends on where the target was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseModel {
    /// The same sigma for every report (scaled by its weight or given by its own sigma).
    Constant,
    /// Sigma grows as `sqrt(D + 1)`, D the 3-D distance (m) from the sensor to the target
    /// at emission: the report's own sensor model (eq. 35-37, signal to noise falling with
    /// range). The weights follow the current estimate, so they are refined with it.
    SqrtRange,
}

/// Options of the modern locator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlOptions {
    pub bias: BiasMode,
    /// A prior on the bias (mean, standard deviation; radians), e.g. a compass reading.
    pub bias_prior: Option<(f64, f64)>,
    /// Speed of sound (m/s); `f64::INFINITY` for no propagation delay (radio).
    pub sound_speed: f64,
    pub loss: Loss,
    /// Width of the sensor's bearing bins (radians): the least-squares stage adds
    /// `width^2 / 12` to each report's variance where the reports carry their own sigma,
    /// and the answer is then refined by the binned reports' exact likelihood (see
    /// [`super::binned`]; not with a robust loss). The covariance stays least squares'
    /// with the bins as noise of variance `width^2 / 12`: where the bins dominate, the
    /// binned answer is usually closer than that says (the likelihood is flat inside the set of
    /// positions consistent with every bin, so its curvature would be no honest guide).
    pub bin_width: Option<f64>,
    pub noise: NoiseModel,
    pub max_iter: usize,
    /// Run the diagnostics (mirror check, identifiability); off inside the diagnostics.
    pub diagnostics: bool,
    /// With the bias given, test it against the bearings: where the bias they imply
    /// differs from it at the 0.1% level ([`GIVEN_BIAS_LEVEL`]), the answer is the fit with
    /// the bias estimated, with a [`Warning::GivenBiasRejected`]. Off: the given bias is
    /// taken as exact whatever the bearings say.
    pub check_given_bias: bool,
}

/// The binned likelihood's floor on the noise, as a fraction of the bin width. Where the
/// bins are all the noise, the likelihood is flat over the set of positions that put every
/// bearing in its bin, and a fit with hard walls stops at the edge it came in by; walls
/// softened by a 25th of a bin centre it. Table 1's bins runs chose the value: a 100th
/// (and a 200th) left ml 8-11% worse than SPL 100 m from the track at 512 bins (1000
/// trials), a 50th 8%, a 25th level with it, and a 14th gave up a fifth of the gain at 64
/// bins.
const BIN_NOISE_FLOOR: f64 = 0.04;

/// Two-sided level of the test of a given bias against the bearings.
pub const GIVEN_BIAS_LEVEL: f64 = 1e-3;

/// Fewest residual degrees of freedom for the test of a given bias: below them the
/// estimated bias's own uncertainty is too rough to overrule anyone's compass.
pub const GIVEN_BIAS_MIN_DOF: usize = 10;

impl Default for MlOptions {
    fn default() -> Self {
        MlOptions {
            bias: BiasMode::Estimate,
            bias_prior: None,
            sound_speed: crate::sound::speed_of_sound(15.0),
            loss: Loss::L2,
            bin_width: None,
            noise: NoiseModel::Constant,
            max_iter: 100,
            diagnostics: true,
            check_given_bias: true,
        }
    }
}

impl MlOptions {
    /// Checks the options before any sensor is solved, so that a bad option is one error,
    /// not one per sensor.
    pub fn validate(&self) -> Result<(), CoreError> {
        if self.sound_speed.is_nan() || self.sound_speed <= 0.0 {
            return Err(CoreError::InvalidOption(format!(
                "speed of sound {} m/s must be positive",
                self.sound_speed
            )));
        }
        if let Some((m, sd)) = self.bias_prior {
            if !(sd > 0.0 && sd.is_finite() && m.is_finite()) {
                return Err(CoreError::InvalidOption(
                    "the bias prior needs a finite mean and a positive standard deviation".into(),
                ));
            }
        }
        if let Some(w) = self.bin_width {
            if !(w > 0.0 && w.is_finite()) {
                return Err(CoreError::InvalidOption(format!(
                    "bin width {w} rad must be positive and finite"
                )));
            }
        }
        Ok(())
    }
}

/// Something about a fit that a user should know and can act on.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// The bearings span too little angle to tell the bias from the position.
    SmallBearingSpan { span_deg: f64, inflation: f64 },
    /// The track passes through, or nearly through, the sensor.
    TrackNearSensor {
        distance_m: f64,
        typical_range_m: f64,
    },
    /// The negated bearings fit far better: the sensor is probably mirrored.
    Mirrored { rms_deg: f64, mirrored_rms_deg: f64 },
    /// Levenberg-Marquardt stopped before converging.
    NotConverged { iterations: usize },
    /// Reports the robust loss down-weighted below one half.
    Outliers { n: usize, of: usize },
    /// Emission times before the first track sample: the track was extrapolated.
    ExtrapolatedTrack { n: usize },
    /// The bearings contradict the bias given: the answer has the bias estimated.
    GivenBiasRejected {
        given_deg: f64,
        estimated_deg: f64,
        sd_deg: f64,
        z: f64,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::SmallBearingSpan {
                span_deg,
                inflation,
            } => write!(
                f,
                "the bearings span only {span_deg:.1} degrees, too little to separate the bias \
                 from the position: the unknown bias inflates the position uncertainty \
                 {inflation:.1}x; a second leg on the other side of the sensor fixes it (or a \
                 compass reading with --bias-prior)"
            ),
            Warning::TrackNearSensor {
                distance_m,
                typical_range_m,
            } => write!(
                f,
                "the track passes within {distance_m:.1} m of the sensor (typical range \
                 {typical_range_m:.0} m): bearings swing through 180 degrees there and the \
                 position along the track is poorly fixed; a pass offset to one side fixes it"
            ),
            Warning::Mirrored {
                rms_deg,
                mirrored_rms_deg,
            } => write!(
                f,
                "the negated bearings fit far better (rms {mirrored_rms_deg:.2} vs {rms_deg:.2} \
                 degrees): the sensor reports counter-clockwise (mirrored); negate its bearings"
            ),
            Warning::NotConverged { iterations } => write!(
                f,
                "the fit did not converge in {iterations} iterations; the answer is the last \
                 iterate and may be poor"
            ),
            Warning::Outliers { n, of } => write!(
                f,
                "{n} of {of} reports were down-weighted as outliers (see --residuals)"
            ),
            Warning::GivenBiasRejected {
                given_deg,
                estimated_deg,
                sd_deg,
                z,
            } => {
                // Enough decimals for two significant digits of the standard deviation.
                let d = (1.0 - sd_deg.log10().floor()).clamp(2.0, 8.0) as usize;
                write!(
                    f,
                    "the bearings put the bias at {estimated_deg:.d$} ± {sd_deg:.d$} degrees, \
                     {:.1} standard deviations from the {given_deg:.d$} given: the given bias \
                     is wrong (or the data are), so the bias was estimated; check the sensor's \
                     orientation, or pass --trust-bias to keep the given one",
                    z.abs()
                )
            }
            Warning::ExtrapolatedTrack { n } => write!(
                f,
                "{n} report(s) were emitted before the track's first sample; the track was \
                 extrapolated along its first segment: extend the track backwards"
            ),
        }
    }
}

/// One report's fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportResidual {
    /// Index of the target pass in the sensor's data, and of the report within it.
    pub pass: usize,
    pub index: usize,
    pub time: f64,
    /// Reported minus model bearing (radians), wrapped.
    pub residual: f64,
    /// The robust weight the report ended with (1 under L2).
    pub weight: f64,
    pub outlier: bool,
}

/// What the modern locator found for one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct MlSolution {
    pub x: f64,
    pub y: f64,
    /// Bias (radians, in (-pi, pi]): estimated, or the one given.
    pub bias: f64,
    pub bias_estimated: bool,
    /// Covariance of (x, y, bias) (m^2, m rad, rad^2); the bias row is zero when given.
    pub cov: [[f64; 3]; 3],
    /// Bearing noise (radians): estimated from the residuals, or the reports' own.
    pub sigma: f64,
    pub sigma_estimated: bool,
    /// Degrees of freedom of the residuals (reports less unknowns).
    pub dof: usize,
    pub rms_residual: f64,
    pub iterations: usize,
    pub converged: bool,
    pub residuals: Vec<ReportResidual>,
    pub warnings: Vec<Warning>,
    pub n_reports: usize,
}

impl MlSolution {
    /// The factor k^2 of the 95% ellipse `d^T C^-1 d <= k^2`: the chi-square quantile with
    /// the noise known, and `2 F(2, dof)` with it estimated from the residuals, which keeps
    /// the coverage honest on short passes (F's quantile has a closed form for 2 and m
    /// degrees of freedom: `m/2 ((1-p)^(-2/m) - 1)`).
    pub fn ellipse_k2(&self) -> f64 {
        if self.sigma_estimated && self.dof > 0 {
            let m = self.dof as f64;
            m * (0.05f64.powf(-2.0 / m) - 1.0)
        } else {
            -2.0 * 0.05f64.ln()
        }
    }

    /// The 95% error ellipse of the position.
    pub fn ellipse95(&self) -> crate::uncertainty::Ellipse {
        crate::uncertainty::Ellipse::from_cov(
            [
                [self.cov[0][0], self.cov[0][1]],
                [self.cov[1][0], self.cov[1][1]],
            ],
            self.ellipse_k2(),
        )
    }
}

struct Rep<'a> {
    track: &'a Track,
    t: f64,
    alpha: f64,
    /// The report's standard deviation relative to the common sigma (1/sqrt(weight)),
    /// or its absolute one (radians) when the reports carry sigma.
    scale: f64,
    /// The report's relative weight (mean one without the reports' own sigma).
    weight: f64,
    pass: usize,
    index: usize,
    /// The track segment of this report's last emission, to start the next search there.
    hint: Cell<usize>,
    /// The noise model's factor on `scale` at the current estimate (1 for constant noise).
    kf: Cell<f64>,
}

impl Rep<'_> {
    /// The report's noise scale: `scale` times the noise model's factor.
    fn noise(&self) -> f64 {
        self.scale * self.kf.get()
    }
}

/// Residuals and Jacobian rows at one parameter point.
struct Eval {
    r: Vec<f64>,
    j: Vec<[f64; 3]>,
    rho: Vec<f64>,
    tau: Vec<f64>,
    theta: Vec<f64>,
    /// Target positions at emission.
    p: Vec<[f64; 2]>,
    /// 3-D distances from the sensor to the target at emission.
    d: Vec<f64>,
}

/// What Levenberg-Marquardt minimises.
enum Objective<'s> {
    /// Sum of the loss of the standardised residuals (L2: least squares).
    M(Loss),
    /// The binned reports' negative log-likelihood: bin half-width and each report's noise
    /// (radians).
    Binned { half: f64, s: &'s [f64] },
}

struct Problem<'a> {
    reps: Vec<Rep<'a>>,
    np: usize,
    fixed_bias: f64,
    sigma_known: bool,
    c: f64,
    prior: Option<(f64, f64)>,
    noise: NoiseModel,
}

impl Problem<'_> {
    /// Sets the noise model's factors from an evaluation; returns the largest relative
    /// change, so the caller can tell when the weights have settled.
    fn refresh_noise(&self, e: &Eval) -> f64 {
        if self.noise == NoiseModel::Constant {
            return 0.0;
        }
        let mut change: f64 = 0.0;
        for (rep, d) in self.reps.iter().zip(&e.d) {
            let k = (d + 1.0).sqrt();
            change = change.max((k / rep.kf.get() - 1.0).abs());
            rep.kf.set(k);
        }
        change
    }

    fn bias_of(&self, p: &[f64; 3]) -> f64 {
        if self.np == 3 { p[2] } else { self.fixed_bias }
    }

    fn eval(&self, p: &[f64; 3]) -> Result<Eval, CoreError> {
        let n = self.reps.len();
        let mut e = Eval {
            r: Vec::with_capacity(n),
            j: Vec::with_capacity(n),
            rho: Vec::with_capacity(n),
            tau: Vec::with_capacity(n),
            theta: Vec::with_capacity(n),
            p: Vec::with_capacity(n),
            d: Vec::with_capacity(n),
        };
        let b = self.bias_of(p);
        for rep in &self.reps {
            let mut hint = rep.hint.get();
            let pr = predict_hinted(rep.track, p[0], p[1], rep.t, self.c, &mut hint)?;
            rep.hint.set(hint);
            e.r.push(wrap_pi(rep.alpha - pr.theta - b));
            e.j.push([-pr.d_dx, -pr.d_dy, -1.0]);
            e.rho.push(pr.rho);
            e.tau.push(pr.tau);
            e.theta.push(pr.theta);
            e.p.push([pr.p[0], pr.p[1]]);
            e.d.push(pr.rho.hypot(pr.p[2]));
        }
        Ok(e)
    }

    /// Standard deviation of report i given the common sigma.
    fn sd(&self, i: usize, sigma: f64) -> f64 {
        if self.sigma_known {
            self.reps[i].noise()
        } else {
            self.reps[i].noise() * sigma
        }
    }

    fn cost(&self, e: &Eval, p: &[f64; 3], sigma: f64, obj: &Objective<'_>) -> f64 {
        let mut c: f64 = match obj {
            Objective::M(loss) => (0..e.r.len())
                .map(|i| loss.rho(e.r[i] / self.sd(i, sigma)))
                .sum(),
            Objective::Binned { half, s } => (0..e.r.len())
                .map(|i| bin_term(e.r[i], *half, s[i]).cost)
                .sum(),
        };
        if let (Some((m, sd)), 3) = (self.prior, self.np) {
            c += 0.5 * (wrap_pi(p[2] - m) / sd).powi(2);
        }
        c
    }

    /// Gauss-Newton normal equations with IRLS weights (Newton's, per report, for binned
    /// reports): (H, g) with g the gradient.
    fn normal(&self, e: &Eval, p: &[f64; 3], sigma: f64, obj: &Objective<'_>) -> (Sym, [f64; 3]) {
        let mut h = [[0.0; 3]; 3];
        let mut g = [0.0; 3];
        for i in 0..e.r.len() {
            // (curvature, gradient) of the report's term in its residual.
            let (w, gi) = match obj {
                Objective::M(loss) => {
                    let sd = self.sd(i, sigma);
                    let w = loss.weight(e.r[i] / sd) / (sd * sd);
                    (w, w * e.r[i])
                }
                Objective::Binned { half, s } => {
                    let t = bin_term(e.r[i], *half, s[i]);
                    // Deep inside its bin a report's term is flat; a floor of 1% of the
                    // least-squares curvature keeps the steps finite there.
                    let floor = 0.01 / (half * half / 3.0 + s[i] * s[i]);
                    (t.curv.max(floor), t.grad)
                }
            };
            let ji = &e.j[i];
            for a in 0..self.np {
                g[a] += gi * ji[a];
                for b in 0..self.np {
                    h[a][b] += w * ji[a] * ji[b];
                }
            }
        }
        if let (Some((m, sd)), 3) = (self.prior, self.np) {
            h[2][2] += 1.0 / (sd * sd);
            g[2] += wrap_pi(p[2] - m) / (sd * sd);
        }
        (h, g)
    }

    /// Robust scale of the residuals relative to the reports' scales (1.4826 MAD).
    fn mad_sigma(&self, e: &Eval) -> f64 {
        let mut a: Vec<f64> = (0..e.r.len())
            .map(|i| (e.r[i] / self.reps[i].noise()).abs())
            .collect();
        a.sort_by(f64::total_cmp);
        let m = if a.len() % 2 == 1 {
            a[a.len() / 2]
        } else {
            0.5 * (a[a.len() / 2 - 1] + a[a.len() / 2])
        };
        (1.4826 * m).max(1e-9)
    }

    /// Each report's noise without its bins (radians) for the binned likelihood, given
    /// the common sigma (ignored with the reports' own sigma, which then stands less its
    /// bins' share), at least [`BIN_NOISE_FLOOR`] of a bin.
    fn bin_noise(&self, width: f64, sigma: f64) -> Vec<f64> {
        self.reps
            .iter()
            .map(|r| self.bin_sd(r, width, sigma))
            .collect()
    }

    /// One report's noise of [`Problem::bin_noise`].
    fn bin_sd(&self, r: &Rep<'_>, width: f64, sigma: f64) -> f64 {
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
    fn bin_nll(&self, e: &Eval, width: f64, sigma: f64) -> f64 {
        e.r.iter()
            .zip(&self.reps)
            .map(|(r, rep)| bin_nll(*r, 0.5 * width, self.bin_sd(rep, width, sigma)))
            .sum()
    }

    /// The binned stage (see [`super::binned`]): from the least-squares answer, maximise
    /// the binned likelihood over the position (and bias), and over the noise without the
    /// bins unless the reports give theirs, in turn until the noise settles. Returns the
    /// point, its evaluation, the iterations and whether the last fit converged.
    fn binned_stage(
        &self,
        mut p: [f64; 3],
        mut e: Eval,
        width: f64,
        dof: usize,
        max_iter: usize,
    ) -> Result<([f64; 3], Eval, usize, bool), CoreError> {
        let half = 0.5 * width;
        // The least-squares residuals bound the noise from above: they hold the bins too.
        let n = e.r.len() as f64;
        let ss: f64 = e.r.iter().map(|r| r * r).sum::<f64>() * n / dof.max(1) as f64;
        let kk: f64 = self.reps.iter().map(|r| r.noise().powi(2)).sum();
        let upper = (ss / kk).sqrt();
        // Start from the method of moments: the residuals' variance less the bins'.
        let mut sigma = ((ss - n * width * width / 12.0) / kk).max(0.0).sqrt();
        let (mut iterations, mut converged) = (0, true);
        for _round in 0..10 {
            let s = self.bin_noise(width, sigma);
            // Bins far finer than the noise change nothing.
            if !s.iter().any(|&si| half > 0.05 * si) {
                break;
            }
            let obj = Objective::Binned { half, s: &s };
            let (q, eq, it, conv) = self.lm(p, e, 1.0, &obj, max_iter)?;
            iterations += it;
            converged = conv;
            p = q;
            e = eq;
            if self.sigma_known {
                break;
            }
            let next = golden_min(0.0, upper, |sg| self.bin_nll(&e, width, sg));
            let settled = (next - sigma).abs() <= 1e-2 * upper;
            sigma = next;
            if settled {
                break;
            }
        }
        Ok((p, e, iterations, converged))
    }

    /// Root-mean-square sigma relative to the reports' scales, with `dof` degrees of freedom.
    fn rms_sigma(&self, e: &Eval, dof: usize) -> f64 {
        let s: f64 = (0..e.r.len())
            .map(|i| (e.r[i] / self.reps[i].noise()).powi(2))
            .sum();
        (s / dof.max(1) as f64).sqrt().max(1e-12)
    }

    /// Levenberg-Marquardt on the IRLS cost at a fixed sigma; returns the point, its
    /// evaluation, the iterations used and whether it converged.
    /// `e` is the evaluation at `p`.
    fn lm(
        &self,
        mut p: [f64; 3],
        mut e: Eval,
        sigma: f64,
        obj: &Objective<'_>,
        max_iter: usize,
    ) -> Result<([f64; 3], Eval, usize, bool), CoreError> {
        let mut cost = self.cost(&e, &p, sigma, obj);
        let mut lambda = 1e-3;
        for it in 1..=max_iter {
            let (h, g) = self.normal(&e, &p, sigma, obj);
            let mut accepted = false;
            for _ in 0..30 {
                let mut hd = h;
                for a in 0..self.np {
                    hd[a][a] += lambda * h[a][a].max(1e-30);
                }
                let Some(inv) = inv_sym(&hd, self.np) else {
                    lambda *= 10.0;
                    continue;
                };
                let d = mul_vec(&inv, &g, self.np);
                let mut q = p;
                for a in 0..self.np {
                    q[a] -= d[a];
                }
                let eq = self.eval(&q)?;
                let cq = self.cost(&eq, &q, sigma, obj);
                if cq <= cost {
                    // Converged once the step is a thousandth of the estimate's own
                    // standard deviation (inv ~ the covariance), or below a tenth of a
                    // millimetre and a nanoradian: far below any answer's uncertainty.
                    let tiny = |a: usize, abs: f64| {
                        d[a].abs() < abs || d[a].abs() < 1e-3 * inv[a][a].max(0.0).sqrt()
                    };
                    let small = tiny(0, 1e-4) && tiny(1, 1e-4) && (self.np < 3 || tiny(2, 1e-9));
                    let flat = cost - cq <= 1e-15 * cost.max(1e-300);
                    p = q;
                    e = eq;
                    cost = cq;
                    lambda = (lambda / 3.0).max(1e-12);
                    accepted = true;
                    if small || flat {
                        return Ok((p, e, it, true));
                    }
                    break;
                }
                lambda *= 4.0;
            }
            if !accepted {
                // No descent direction improves the cost: a (numerical) minimum.
                return Ok((p, e, it, true));
            }
        }
        Ok((p, e, max_iter, false))
    }
}

/// Locates one sensor by maximum likelihood (or a robust M-estimate).
///
/// Every report of the sensor, from every target, enters one fit; each residual recomputes
/// the exact emission time for the current sensor position. A given bias is tested
/// against the bearings unless [`MlOptions::check_given_bias`] is off.
pub fn locate_ml(data: &SensorData<'_>, opts: &MlOptions) -> Result<MlSolution, CoreError> {
    let given = fit(data, opts)?;
    let BiasMode::Given(b0) = opts.bias else {
        return Ok(given);
    };
    if !opts.check_given_bias || given.dof < GIVEN_BIAS_MIN_DOF {
        return Ok(given);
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
    let Ok(free) = fit(data, &free_opts) else {
        return Ok(given);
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
        return Ok(given);
    }
    let mut free = if opts.diagnostics {
        let Ok(full) = fit(
            data,
            &MlOptions {
                diagnostics: true,
                ..free_opts
            },
        ) else {
            return Ok(given);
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
    Ok(free)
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

/// [`locate_ml`] without the test of a given bias.
fn fit(data: &SensorData<'_>, opts: &MlOptions) -> Result<MlSolution, CoreError> {
    let estimating = matches!(opts.bias, BiasMode::Estimate);
    opts.validate()?;
    let with_sigma = data
        .passes
        .iter()
        .flat_map(|p| &p.reports)
        .filter(|o| o.sigma.is_some())
        .count();
    let n = data.n_reports();
    if with_sigma != 0 && with_sigma != n {
        return Err(CoreError::InvalidOption(format!(
            "{with_sigma} of {n} reports give a sigma: give it for all of a sensor's reports \
             or for none"
        )));
    }
    let sigma_known = with_sigma == n && n > 0;
    let q2 = opts.bin_width.map_or(0.0, |w| w * w / 12.0);
    // Without the reports' own sigma the weights are relative: scale them to a mean of one,
    // so that their absolute size cannot push the sums under or over the floating range.
    let mean_w = if sigma_known {
        1.0
    } else {
        let s: f64 = data
            .passes
            .iter()
            .flat_map(|p| &p.reports)
            .map(|o| o.weight)
            .sum();
        if s > 0.0 && s.is_finite() {
            s / n as f64
        } else {
            1.0
        }
    };
    let mut reps = Vec::with_capacity(n);
    for (pi, pass) in data.passes.iter().enumerate() {
        for (k, o) in pass.reports.iter().enumerate() {
            let w = (o.weight / mean_w).max(f64::MIN_POSITIVE);
            let scale = match o.sigma {
                Some(s) if sigma_known => ((s * s + q2) / w).sqrt(),
                _ => 1.0 / w.sqrt(),
            };
            reps.push(Rep {
                track: pass.track,
                t: o.time,
                alpha: o.bearing,
                scale,
                weight: w,
                pass: pi,
                index: k,
                hint: Cell::new(usize::MAX),
                kf: Cell::new(1.0),
            });
        }
    }
    let np = if estimating { 3 } else { 2 };
    let at_reception = check_geometry(&reps, np)?;
    let prob = Problem {
        reps,
        np,
        fixed_bias: match opts.bias {
            BiasMode::Given(b) => b,
            BiasMode::Estimate => 0.0,
        },
        sigma_known,
        c: opts.sound_speed,
        prior: opts.bias_prior,
        noise: opts.noise,
    };
    let dof = n.saturating_sub(np);
    let p0 = start(&prob, opts, &at_reception)?;

    // Outer loop: the robust weights and the prior need a noise scale; re-estimate it
    // from the residuals until it settles. Plain least squares without a prior does not
    // depend on it, and converges in one round.
    let needs_scale = !sigma_known && (opts.loss != Loss::L2 || opts.bias_prior.is_some());
    // A range-dependent noise model moves the weights with the estimate: iterate them too.
    let needs_rounds = needs_scale || opts.noise != NoiseModel::Constant;
    let stages: Vec<Loss> = if opts.loss.redescending() {
        vec![Loss::HUBER, opts.loss]
    } else {
        vec![opts.loss]
    };
    let mut p = p0;
    let mut e = prob.eval(&p)?;
    prob.refresh_noise(&e);
    let mut sigma = if sigma_known {
        1.0
    } else if opts.loss == Loss::L2 {
        prob.rms_sigma(&e, dof)
    } else {
        prob.mad_sigma(&e)
    };
    let mut iterations = 0;
    let mut converged = false;
    for loss in stages {
        for _round in 0..20 {
            let (q, eq, it, conv) = prob.lm(p, e, sigma, &Objective::M(loss), opts.max_iter)?;
            iterations += it;
            converged = conv;
            p = q;
            e = eq;
            if !needs_rounds {
                break;
            }
            let moved = prob.refresh_noise(&e);
            let s_new = if sigma_known {
                sigma
            } else if loss == Loss::L2 {
                prob.rms_sigma(&e, dof)
            } else {
                prob.mad_sigma(&e)
            };
            let settled = (s_new - sigma).abs() <= 1e-6 * sigma && moved <= 1e-6;
            sigma = s_new;
            if settled {
                break;
            }
        }
    }

    // Binned reports: refine by their exact likelihood (see `binned`), from the least
    // squares answer. A robust loss keeps its own objective, since under the interval
    // likelihood one wild bearing would weigh as much as its distance from its bin.
    if let (Some(width), Loss::L2) = (opts.bin_width, opts.loss) {
        let (q, eq, it, conv) = prob.binned_stage(p, e, width, dof, opts.max_iter)?;
        iterations += it;
        converged = conv;
        p = q;
        e = eq;
    }

    // The noise, and the covariance of the estimate.
    let loss = opts.loss;
    if !sigma_known {
        sigma = if loss == Loss::L2 {
            prob.rms_sigma(&e, dof)
        } else {
            prob.mad_sigma(&e)
        };
    }
    let mut info = [[0.0; 3]; 3];
    let (mut s_psi2, mut s_dpsi) = (0.0, 0.0);
    for i in 0..n {
        let sd = prob.sd(i, sigma);
        let u = e.r[i] / sd;
        s_psi2 += loss.psi(u).powi(2);
        s_dpsi += loss.dpsi(u);
        for a in 0..np {
            for b in 0..np {
                info[a][b] += e.j[i][a] * e.j[i][b] / (sd * sd);
            }
        }
    }
    // The M-estimator's sandwich reduces to a scalar factor on the Fisher information
    // (Huber 1981, 7.6): E psi^2 / (E psi')^2, with the small-sample dof correction.
    let kfac = if loss == Loss::L2 {
        1.0
    } else {
        let a = s_psi2 / dof.max(1) as f64;
        let b = (s_dpsi / n as f64).max(1e-6);
        a / (b * b)
    };
    let mut cov = [[0.0; 3]; 3];
    let mut prior_info = info;
    if let (Some((_, sd)), 3) = (opts.bias_prior, np) {
        prior_info[2][2] += 1.0 / (sd * sd) / kfac;
    }
    if let Some(inv) = inv_sym(&prior_info, np) {
        for a in 0..np {
            for b in 0..np {
                cov[a][b] = kfac * inv[a][b];
            }
        }
    } else {
        return Err(Degeneracy::ParallelLines { cond: 0.0 }.into());
    }

    let residuals: Vec<ReportResidual> = (0..n)
        .map(|i| {
            let u = e.r[i] / prob.sd(i, sigma);
            let w = loss.weight(u);
            ReportResidual {
                pass: prob.reps[i].pass,
                index: prob.reps[i].index,
                time: prob.reps[i].t,
                residual: e.r[i],
                weight: w,
                outlier: if loss == Loss::L2 {
                    u.abs() > 3.0
                } else {
                    w < 0.5
                },
            }
        })
        .collect();
    let rms = (e.r.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();

    let mut warnings = Vec::new();
    if !converged {
        warnings.push(Warning::NotConverged { iterations });
    }
    let n_out = residuals.iter().filter(|r| r.outlier).count();
    if n_out > 0 && loss != Loss::L2 {
        warnings.push(Warning::Outliers { n: n_out, of: n });
    }
    let n_extrap = prob
        .reps
        .iter()
        .zip(&e.tau)
        .filter(|(r, tau)| matches!(r.track, Track::Sampled(_)) && **tau < r.track.span().0 - 1e-9)
        .count();
    if n_extrap > 0 {
        warnings.push(Warning::ExtrapolatedTrack { n: n_extrap });
    }
    if opts.diagnostics {
        diagnose(&prob, &e, &info, data, opts, rms, sigma, &mut warnings)?;
    }

    Ok(MlSolution {
        x: p[0],
        y: p[1],
        bias: wrap_pi(prob.bias_of(&p)),
        bias_estimated: estimating,
        cov,
        sigma: if sigma_known {
            // The reports' own: report the rms of their sigmas.
            (prob.reps.iter().map(|r| r.noise().powi(2)).sum::<f64>() / n as f64).sqrt()
        } else {
            sigma
        },
        sigma_estimated: !sigma_known,
        dof,
        rms_residual: rms,
        iterations,
        converged,
        residuals,
        warnings,
        n_reports: n,
    })
}

/// The closed-form start, iterated twice on delay-corrected positions with weights
/// 1/(sigma rho); with a robust loss, the worst residuals are dropped before the last round.
fn start(
    prob: &Problem<'_>,
    opts: &MlOptions,
    at_reception: &[[f64; 2]],
) -> Result<[f64; 3], CoreError> {
    let given = match opts.bias {
        BiasMode::Given(b) => Some(b),
        BiasMode::Estimate => None,
    };
    let mut rows: Vec<StartRow> = prob
        .reps
        .iter()
        .zip(at_reception)
        .map(|(r, p)| StartRow {
            px: p[0],
            py: p[1],
            alpha: r.alpha,
            w: 1.0 / r.noise(),
        })
        .collect();
    let fail = || -> CoreError { Degeneracy::ParallelLines { cond: 0.0 }.into() };
    let (mut x, mut y, mut b) = closed_form_start(&rows, given).ok_or_else(fail)?;
    // One weighted round on delay-corrected positions brings the start close enough for
    // Levenberg-Marquardt; a robust loss gets a second that drops the worst residuals.
    let rounds = if opts.loss == Loss::L2 { 1 } else { 2 };
    for round in 0..rounds {
        let e = prob.eval(&[x, y, b])?;
        prob.refresh_noise(&e);
        let cut = if round == 0 {
            f64::INFINITY
        } else {
            3.0 * prob.mad_sigma(&e)
        };
        rows.clear();
        for (i, r) in prob.reps.iter().enumerate() {
            if (e.r[i] / r.noise()).abs() > cut {
                continue;
            }
            rows.push(StartRow {
                px: e.p[i][0],
                py: e.p[i][1],
                alpha: r.alpha,
                w: 1.0 / (r.noise() * e.rho[i].max(1.0)),
            });
        }
        match closed_form_start(&rows, given) {
            Some(s) => (x, y, b) = s,
            None => break,
        }
    }
    if let Some((m, _)) = opts.bias_prior {
        if given.is_none() && wrap_pi(b - m).abs() > std::f64::consts::FRAC_PI_2 {
            // The data's branch contradicts the compass: trust the compass for the start.
            b = m;
        }
    }
    Ok([x, y, b])
}

/// The shared checks on the reports' target positions at reception and bearings; the
/// positions are returned for the start, which begins from them.
fn check_geometry(reps: &[Rep<'_>], np: usize) -> Result<Vec<[f64; 2]>, Degeneracy> {
    let points: Vec<[f64; 2]> = reps
        .iter()
        .map(|r| {
            let p = r.track.position(r.t);
            [p[0], p[1]]
        })
        .collect();
    let bearings: Vec<f64> = reps.iter().map(|r| r.alpha).collect();
    crate::report::check_geometry(&points, &bearings, np)?;
    Ok(points)
}

#[allow(clippy::too_many_arguments)]
fn diagnose(
    prob: &Problem<'_>,
    e: &Eval,
    info: &Sym,
    data: &SensorData<'_>,
    opts: &MlOptions,
    rms: f64,
    sigma: f64,
    warnings: &mut Vec<Warning>,
) -> Result<(), CoreError> {
    let n = e.r.len();
    // Identifiability of the bias: how much does not knowing it cost the position?
    if prob.np == 3 && opts.bias_prior.is_none() {
        if let (Some(full), Some(known)) = (inv_sym(info, 3), inv_sym(info, 2)) {
            let inflation = ((full[0][0] + full[1][1]) / (known[0][0] + known[1][1])).sqrt();
            if inflation > 2.5 {
                warnings.push(Warning::SmallBearingSpan {
                    span_deg: span(&e.theta).to_degrees(),
                    inflation,
                });
            }
        }
    }
    let mut rhos = e.rho.clone();
    rhos.sort_by(f64::total_cmp);
    let median = rhos[n / 2];
    if rhos[0] < 0.05 * median {
        warnings.push(Warning::TrackNearSensor {
            distance_m: rhos[0],
            typical_range_m: median,
        });
    }
    // A fit far worse than the noise: is the sensor mirrored?
    let poor = if prob.sigma_known {
        let chi2: f64 = (0..n)
            .map(|i| (e.r[i] / prob.reps[i].noise()).powi(2))
            .sum();
        chi2 / (n.saturating_sub(prob.np).max(1) as f64) > 4.0
    } else {
        sigma > 3f64.to_radians()
    };
    if poor && n > prob.np + 1 {
        let mirrored = SensorData {
            sensor: data.sensor,
            passes: data
                .passes
                .iter()
                .map(|p| crate::report::TargetPass {
                    target: p.target,
                    track: p.track,
                    reports: p
                        .reports
                        .iter()
                        .map(|o| crate::report::Observation {
                            bearing: -o.bearing,
                            ..*o
                        })
                        .collect(),
                })
                .collect(),
        };
        let mopts = MlOptions {
            diagnostics: false,
            bias: match opts.bias {
                BiasMode::Given(b) => BiasMode::Given(-b),
                BiasMode::Estimate => BiasMode::Estimate,
            },
            bias_prior: None,
            ..*opts
        };
        if let Ok(m) = locate_ml(&mirrored, &mopts) {
            if m.rms_residual < 0.5 * rms {
                warnings.push(Warning::Mirrored {
                    rms_deg: rms.to_degrees(),
                    mirrored_rms_deg: m.rms_residual.to_degrees(),
                });
            }
        }
    }
    Ok(())
}
