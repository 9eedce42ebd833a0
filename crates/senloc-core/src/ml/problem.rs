//! The problem the modern locator solves: each report's residual (reported minus model
//! bearing, with the exact delay) and Jacobian row at a parameter point, and the costs
//! Levenberg-Marquardt minimises.

use std::cell::Cell;

use super::binned::bin_term;
use super::linalg::Sym;
use super::loss::Loss;
use super::model::{Medium, emission_hinted, view};
use super::options::{MlOptions, NoiseModel};
use crate::angle::wrap_pi;
use crate::bias::BiasMode;
use crate::error::{CoreError, Degeneracy};
use crate::propagation::{Emission, emission_on_segment, emission_root_from};
use crate::report::SensorData;
use crate::track::{Track, Trajectory};

pub(super) struct Rep<'a> {
    pub(super) track: &'a Track,
    pub(super) t: f64,
    pub(super) alpha: f64,
    /// The reported bearing's sine and cosine, for the residual.
    pub(super) sin_cos: (f64, f64),
    /// The report's standard deviation relative to the common sigma (1/sqrt(weight)),
    /// or its absolute one (radians) when the reports carry sigma.
    pub(super) scale: f64,
    /// The report's relative weight (mean one without the reports' own sigma).
    pub(super) weight: f64,
    pub(super) pass: usize,
    pub(super) index: usize,
    /// The track segment of this report's last emission, to start the next search there.
    pub(super) hint: Cell<usize>,
    /// The segment of a sampled track at the report's reception, to search from for its
    /// first emission.
    pub(super) rx_segment: Option<usize>,
    /// The noise model's factor on `scale` at the current estimate (1 for constant noise).
    pub(super) kf: Cell<f64>,
}

impl Rep<'_> {
    /// The report's noise scale: `scale` times the noise model's factor.
    pub(super) fn noise(&self) -> f64 {
        self.scale * self.kf.get()
    }
}

/// Residuals and Jacobian rows at one parameter point.
pub(super) struct Eval {
    pub(super) r: Vec<f64>,
    /// d r / d p over the parameter slots (x, y, then the bias and the clock offset where
    /// they are free: see [`Problem::bias_slot`]).
    pub(super) j: Vec<[f64; 4]>,
    /// Squared horizontal ranges from the sensor to the source: the solver's evaluations
    /// never need the range itself, whose root is taken where it is used (the root is
    /// monotone, so the closest range is the root of the least square).
    pub(super) rho2: Vec<f64>,
    pub(super) tau: Vec<f64>,
    /// Target positions at emission.
    pub(super) p: Vec<[f64; 2]>,
    /// 3-D distances from the sensor to the source at emission.
    pub(super) d: Vec<f64>,
    /// The emissions themselves, between the evaluation's two passes.
    em: Vec<Emission>,
}

/// Evaluations' buffers a thread keeps for its next fits, at most this many: a fit holds
/// three at once (four with a robust loss's comparison), its mirror check as many again.
const SPARE_EVALS: usize = 8;

/// The most reports an evaluation kept for reuse holds room for: a sensor of a million
/// reports does not leave a hundred megabytes a thread behind it.
const SPARE_EVAL_REPORTS: usize = 4096;

thread_local! {
    /// Buffers of evaluations dropped on this thread: a field of thousands of sensors
    /// makes three evaluations a sensor, and each is seven vectors, fourteen calls to the
    /// allocator and fresh memory otherwise. What a buffer held is never read: every
    /// evaluation sets each length and writes every element it keeps.
    static SPARE: std::cell::RefCell<Vec<Spare>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// An evaluation's buffers, kept for the next (without [`Eval`]'s `Drop`, so that one
/// dropped here is freed, not kept again).
#[derive(Default)]
struct Spare {
    r: Vec<f64>,
    j: Vec<[f64; 4]>,
    rho2: Vec<f64>,
    tau: Vec<f64>,
    p: Vec<[f64; 2]>,
    d: Vec<f64>,
    em: Vec<Emission>,
}

impl Eval {
    /// Buffers with room for `n` reports: a thread's spare, or new ones.
    pub(super) fn with_capacity(n: usize) -> Self {
        let b: Spare = SPARE
            .try_with(|s| s.try_borrow_mut().ok().and_then(|mut s| s.pop()))
            .ok()
            .flatten()
            .unwrap_or_default();
        // Emptied, then room made: exactly `n` in new buffers, as `with_capacity` gives.
        fn room<T>(mut v: Vec<T>, n: usize) -> Vec<T> {
            v.clear();
            v.reserve_exact(n);
            v
        }
        Eval {
            r: room(b.r, n),
            j: room(b.j, n),
            rho2: room(b.rho2, n),
            tau: room(b.tau, n),
            p: room(b.p, n),
            d: room(b.d, n),
            em: room(b.em, n),
        }
    }

    /// Sets every buffer's length to `n` (the residuals and the Jacobian to none unless
    /// `full`), their contents to be overwritten.
    fn resize(&mut self, n: usize, full: bool) {
        let m = if full { n } else { 0 };
        self.r.resize(m, 0.0);
        self.j.resize(m, [0.0; 4]);
        self.rho2.resize(n, 0.0);
        self.tau.resize(n, 0.0);
        self.p.resize(n, [0.0; 2]);
        self.d.resize(n, 0.0);
        self.em.resize(
            n,
            Emission {
                tau: 0.0,
                p: [0.0; 3],
                v: [0.0; 3],
            },
        );
    }
}

impl Drop for Eval {
    /// Gives the buffers to the thread's spares, where there is room and they are not too
    /// large; otherwise they are freed.
    fn drop(&mut self) {
        if self.em.capacity() == 0 || self.em.capacity() > SPARE_EVAL_REPORTS {
            return;
        }
        let e = Spare {
            r: std::mem::take(&mut self.r),
            j: std::mem::take(&mut self.j),
            rho2: std::mem::take(&mut self.rho2),
            tau: std::mem::take(&mut self.tau),
            p: std::mem::take(&mut self.p),
            d: std::mem::take(&mut self.d),
            em: std::mem::take(&mut self.em),
        };
        // A thread ending (its spares already gone) or a spare list in use frees them.
        let _ = SPARE.try_with(|s| {
            if let Ok(mut s) = s.try_borrow_mut() {
                if s.len() < SPARE_EVALS {
                    s.push(e);
                }
            }
        });
    }
}

/// The angle `atan2(y, x)` of a residual's direction, in (-pi, pi]. Within 90 degrees of
/// the model (x > 0) it is the arctangent of z = y / x (atan2's own for x > 0, without its
/// cases): libm's, but within [`SMALL_RESIDUAL`] (nearly every residual: the bearings'
/// noise is a degree or two) the arctangent's Taylor series to z^15, in registers rather
/// than a call. The
/// series alternates with falling terms, so its truncation is below the first term left
/// out, z^17 / 17 <= 2^-64 / 17 |z| (3e-21 |z|), far below an ulp (1.1e-16 |z|): what is
/// left is the rounding of its eight terms, within two ulps of the true arctangent, as
/// libm's is within one.
#[inline(always)]
fn residual_angle(y: f64, x: f64) -> f64 {
    if x > 0.0 {
        let z = y / x;
        if z.abs() <= SMALL_RESIDUAL {
            let z2 = z * z;
            // 1 - z^2/3 + z^4/5 - ... - z^14/15, by Estrin's scheme: four short chains
            // rather than one of seven.
            let z4 = z2 * z2;
            let z8 = z4 * z4;
            let a = 1.0 - z2 * (1.0 / 3.0);
            let b = 1.0 / 5.0 - z2 * (1.0 / 7.0);
            let c = 1.0 / 9.0 - z2 * (1.0 / 11.0);
            let d = 1.0 / 13.0 - z2 * (1.0 / 15.0);
            let q = (a + z4 * b) + z8 * (c + z4 * d);
            z * q
        } else {
            libm::atan(z)
        }
    } else {
        wrap_pi(libm::atan2(y, x))
    }
}

/// The largest |y / x| (1/16) [`residual_angle`] takes by its series.
const SMALL_RESIDUAL: f64 = 0.0625;

/// What Levenberg-Marquardt minimises.
pub(super) enum Objective<'s> {
    /// Sum of the loss of the standardised residuals (L2: least squares).
    M(Loss),
    /// The binned reports' negative log-likelihood: bin half-width and each report's noise
    /// (radians).
    Binned { half: f64, s: &'s [f64] },
}

/// One sensor's problem. The parameters are slots of a vector of four: x and y, then the
/// bias where it is estimated, then the clock offset where it is; `np` are used.
pub(super) struct Problem<'a> {
    pub(super) reps: Vec<Rep<'a>>,
    pub(super) np: usize,
    /// The bias's slot, where it is estimated.
    pub(super) bias_slot: Option<usize>,
    /// The clock offset's slot (s: the reports' clock minus the track's), where it is
    /// estimated.
    pub(super) clock_slot: Option<usize>,
    pub(super) fixed_bias: f64,
    pub(super) sigma_known: bool,
    pub(super) medium: Medium,
    pub(super) prior: Option<(f64, f64)>,
    pub(super) noise: NoiseModel,
}

impl Problem<'_> {
    /// Sets the noise model's factors from an evaluation; returns the largest relative
    /// change, so the caller can tell when the weights have settled.
    pub(super) fn refresh_noise(&self, e: &Eval) -> f64 {
        if self.noise == NoiseModel::Constant {
            return 0.0;
        }
        let mut change: f64 = 0.0;
        for ((rep, d), rho2) in self.reps.iter().zip(&e.d).zip(&e.rho2) {
            let k = match self.noise {
                // The report's eq. 37: signal to noise falls with range.
                NoiseModel::SqrtRange => (d + 1.0).sqrt(),
                // An azimuth-only sensor's noise grows as 1 / cos(elevation); capped at 80
                // degrees, where the model is no guide.
                NoiseModel::Elevation => {
                    let cos = (rho2.sqrt() / d.max(f64::MIN_POSITIVE)).max(0.0);
                    1.0 / cos.max(10f64.to_radians().sin())
                }
                NoiseModel::Constant => 1.0,
            };
            change = change.max((k / rep.kf.get() - 1.0).abs());
            rep.kf.set(k);
        }
        change
    }

    pub(super) fn bias_of(&self, p: &[f64; 4]) -> f64 {
        self.bias_slot.map_or(self.fixed_bias, |k| p[k])
    }

    /// The clock offset at `p` (s; 0 where it is not estimated).
    pub(super) fn clock_of(&self, p: &[f64; 4]) -> f64 {
        self.clock_slot.map_or(0.0, |k| p[k])
    }

    /// The parameter vector of a position, a bias and a clock offset, each in its slot.
    pub(super) fn point(&self, x: f64, y: f64, bias: f64, clock: f64) -> [f64; 4] {
        let mut p = [x, y, 0.0, 0.0];
        if let Some(k) = self.bias_slot {
            p[k] = bias;
        }
        if let Some(k) = self.clock_slot {
            p[k] = clock;
        }
        p
    }

    pub(super) fn eval(&self, p: &[f64; 4]) -> Result<Eval, CoreError> {
        let mut e = Eval::with_capacity(self.reps.len());
        self.eval_into(p, &mut e)?;
        Ok(e)
    }

    /// [`Problem::eval`] into `e`, reusing its buffers: Levenberg-Marquardt evaluates
    /// again and again, and need not allocate for each trial point.
    pub(super) fn eval_into(&self, p: &[f64; 4], e: &mut Eval) -> Result<(), CoreError> {
        self.eval_with::<true>(p, e)
    }

    /// Where the sound of each report left the target, for a sensor at `p`: the emission
    /// times, the target positions, the ranges and distances of an [`Eval`], without the
    /// residuals and the Jacobian (left empty), as the start needs them.
    pub(super) fn emissions(&self, p: &[f64; 4]) -> Result<Eval, CoreError> {
        let mut e = Eval::with_capacity(self.reps.len());
        self.eval_with::<false>(p, &mut e)?;
        Ok(e)
    }

    fn eval_with<const FULL: bool>(&self, p: &[f64; 4], e: &mut Eval) -> Result<(), CoreError> {
        let n = self.reps.len();
        // Every buffer sized once and written in place: no length to check and bump for
        // each report (in the first evaluation into a buffer only, a fill).
        e.resize(n, FULL);
        let (sin_b, cos_b) = libm::sincos(self.bias_of(p));
        let delta = self.clock_of(p);
        // Two passes: the emissions (a search and a root each), then the model and the
        // residuals from them. Short loops of independent reports let the processor
        // overlap one report's divisions and roots with the next's.
        // A report's first emission is searched for from its predecessor's in the pass:
        // their delays differ by a fraction of a second, so the walk starts a segment or
        // two from the root (the walk finds the same root from any segment).
        let mut previous: Option<(usize, f64, usize)> = None;
        let s3 = [p[0], p[1], self.medium.sensor_z];
        let (c, wind) = (self.medium.c, self.medium.wind);
        for (rep, slot) in self.reps.iter().zip(&mut e.em[..n]) {
            let mut hint = rep.hint.get();
            // The report's time is the track's plus the clock offset.
            let t = rep.t - delta;
            // Asked again with its last segment, as every evaluation after the first is: the
            // walk alone, its answer kept in registers.
            if let Track::Sampled(tr) = rep.track {
                if c.is_finite() && hint.checked_add(1).is_some_and(|h| h < tr.samples().len()) {
                    if let Ok((tau, k)) = emission_root_from(tr, s3, t, c, wind, hint) {
                        *slot = emission_on_segment(tr, tau, k);
                        rep.hint.set(k);
                        previous = Some((rep.pass, t - tau, k));
                        continue;
                    }
                }
            }
            if let (usize::MAX, Track::Sampled(tr), Some((pass, delay, k))) =
                (hint, rep.track, previous)
            {
                if pass == rep.pass && k != usize::MAX {
                    hint = tr.segment_near(t - delay, k);
                }
            }
            let em = emission_hinted(
                rep.track,
                [p[0], p[1], self.medium.sensor_z],
                t,
                &self.medium,
                &mut hint,
                rep.rx_segment,
            )?;
            rep.hint.set(hint);
            previous = Some((rep.pass, t - em.tau, hint));
            *slot = em;
        }
        let (rho2, tau, at, dist) = (
            &mut e.rho2[..n],
            &mut e.tau[..n],
            &mut e.p[..n],
            &mut e.d[..n],
        );
        let ems = &e.em[..n];
        if !FULL {
            for i in 0..n {
                let pr = view(ems[i], p[0], p[1], self.reps[i].t - delta, &self.medium);
                rho2[i] = pr.east * pr.east + pr.north * pr.north;
                tau[i] = pr.tau;
                at[i] = [pr.p[0], pr.p[1]];
                dist[i] = pr.dist;
            }
            return Ok(());
        }
        let (r, jac) = (&mut e.r[..n], &mut e.j[..n]);
        for i in 0..n {
            let rep = &self.reps[i];
            let pr = view(ems[i], p[0], p[1], rep.t - delta, &self.medium);
            rho2[i] = pr.east * pr.east + pr.north * pr.north;
            tau[i] = pr.tau;
            at[i] = [pr.p[0], pr.p[1]];
            dist[i] = pr.dist;
            // The residual alpha - b - theta as the angle from the model's direction
            // (east, north) to the reported one less the bias, (sin, cos)(alpha - b): an
            // arctangent near zero, exact without the model bearing's own.
            let (sin_a, cos_a) = rep.sin_cos;
            let (s, c) = (sin_a * cos_b - cos_a * sin_b, cos_a * cos_b + sin_a * sin_b);
            let (east, north) = (pr.east, pr.north);
            let (y, x) = (s * north - c * east, c * north + s * east);
            r[i] = residual_angle(y, x);
            // The bias's column -1, the clock's + d theta / d t (r = alpha - theta(t - delta)
            // - b): chosen by the slots rather than written at an index, which put the row
            // through the stack.
            let slot = |k: usize| {
                if self.bias_slot == Some(k) {
                    -1.0
                } else if self.clock_slot == Some(k) {
                    pr.d_dt
                } else {
                    0.0
                }
            };
            jac[i] = [-pr.d_dx, -pr.d_dy, slot(2), slot(3)];
        }
        Ok(())
    }

    /// Standard deviation of report i given the common sigma.
    pub(super) fn sd(&self, i: usize, sigma: f64) -> f64 {
        if self.sigma_known {
            self.reps[i].noise()
        } else {
            self.reps[i].noise() * sigma
        }
    }

    /// Each report's reciprocal standard deviation at `sigma` (1 / [`Problem::sd`]), into
    /// `out`: a run at a fixed sigma divides by them at every evaluation, and multiplies by
    /// these instead.
    pub(super) fn inv_sds(&self, sigma: f64, out: &mut Vec<f64>) {
        out.clear();
        out.extend((0..self.n()).map(|i| 1.0 / self.sd(i, sigma)));
    }

    /// The objective at `e` and `p`; `inv_sd` from [`Problem::inv_sds`] at the run's sigma.
    pub(super) fn cost(&self, e: &Eval, p: &[f64; 4], inv_sd: &[f64], obj: &Objective<'_>) -> f64 {
        let c: f64 = match obj {
            Objective::M(loss) => (e.r.iter().zip(inv_sd)).map(|(r, s)| loss.rho(r * s)).sum(),
            Objective::Binned { half, s } => (0..e.r.len())
                .map(|i| bin_term(e.r[i], *half, s[i]).cost)
                .sum(),
        };
        c + self.prior_cost(p)
    }

    /// Gauss-Newton normal equations with IRLS weights (Newton's, per report, for binned
    /// reports): (H, g) with g the gradient.
    pub(super) fn normal(
        &self,
        e: &Eval,
        p: &[f64; 4],
        inv_sd: &[f64],
        obj: &Objective<'_>,
    ) -> (Sym, [f64; 4]) {
        // The loops over the slots the problem uses, known to the compiler: the unused
        // slots' sums (zero rows) skipped rather than added.
        let (mut h, mut g) = match self.np {
            2 => normal_sums::<2>(e, inv_sd, obj),
            3 => normal_sums::<3>(e, inv_sd, obj),
            _ => normal_sums::<4>(e, inv_sd, obj),
        };
        if let (Some((m, sd)), Some(k)) = (self.prior, self.bias_slot) {
            h[k][k] += 1.0 / (sd * sd);
            g[k] += wrap_pi(p[k] - m) / (sd * sd);
        }
        (h, g)
    }

    /// The residuals' root mean square in their standard deviations at `sigma` (over the
    /// degrees of freedom), capped at one. `cost` is `obj`'s at `e` and `p`: least
    /// squares' is half that sum of squares, less the prior's term; `inv_sd` as for
    /// [`Problem::cost`].
    pub(super) fn fit_scale(
        &self,
        e: &Eval,
        p: &[f64; 4],
        inv_sd: &[f64],
        obj: &Objective<'_>,
        cost: f64,
    ) -> f64 {
        let chi2: f64 = match obj {
            Objective::M(Loss::L2) => 2.0 * (cost - self.prior_cost(p)),
            _ => (e.r.iter().zip(inv_sd)).map(|(r, s)| (r * s).powi(2)).sum(),
        };
        (chi2.max(0.0) / self.dof().max(1) as f64).min(1.0).sqrt()
    }

    /// The bias prior's term of the costs at `p` (0 without a prior).
    fn prior_cost(&self, p: &[f64; 4]) -> f64 {
        match (self.prior, self.bias_slot) {
            (Some((m, sd)), Some(k)) => 0.5 * (wrap_pi(p[k] - m) / sd).powi(2),
            _ => 0.0,
        }
    }

    /// Robust scale of the residuals relative to the reports' scales (1.4826 MAD).
    pub(super) fn mad_sigma(&self, e: &Eval) -> f64 {
        let mut a: Vec<f64> = (0..e.r.len())
            .map(|i| (e.r[i] / self.reps[i].noise()).abs())
            .collect();
        // The middle one or two by selection, not a sort.
        let (h, odd) = (a.len() / 2, a.len() % 2 == 1);
        let (below, mid, _) = a.select_nth_unstable_by(h, f64::total_cmp);
        let upper = *mid;
        let m = if odd {
            upper
        } else {
            // The largest below the upper middle is the lower middle.
            let lower = below.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            0.5 * (lower + upper)
        };
        (1.4826 * m).max(1e-9)
    }

    /// Root-mean-square sigma relative to the reports' scales, with `dof` degrees of freedom.
    pub(super) fn rms_sigma(&self, e: &Eval, dof: usize) -> f64 {
        let s: f64 = (0..e.r.len())
            .map(|i| (e.r[i] / self.reps[i].noise()).powi(2))
            .sum();
        (s / dof.max(1) as f64).sqrt().max(1e-12)
    }
}

/// [`Problem::normal`]'s sums over the reports in the first `N` slots, the objective's
/// case chosen once rather than at every report.
fn normal_sums<const N: usize>(e: &Eval, inv_sd: &[f64], obj: &Objective<'_>) -> (Sym, [f64; 4]) {
    match obj {
        // Least squares' weight is u / u, one wherever u is finite: the division skipped,
        // not changed.
        Objective::M(Loss::L2) => accumulate::<N>(&e.j, |i| {
            let s = inv_sd[i];
            let u = e.r[i] * s;
            let w = if u.is_finite() { s * s } else { f64::NAN };
            (w, w * e.r[i])
        }),
        Objective::M(loss) => accumulate::<N>(&e.j, |i| {
            let s = inv_sd[i];
            let w = loss.weight(e.r[i] * s) * (s * s);
            (w, w * e.r[i])
        }),
        Objective::Binned { half, s } => accumulate::<N>(&e.j, |i| {
            let t = bin_term(e.r[i], *half, s[i]);
            // Deep inside its bin a report's term is flat; a floor of 1% of the
            // least-squares curvature keeps the steps finite there.
            let floor = 0.01 / (half * half / 3.0 + s[i] * s[i]);
            (t.curv.max(floor), t.grad)
        }),
    }
}

/// Sum over the rows `j` of `w j j^T` and `gi j`, (`w`, `gi`) = `term(i)` (a report's
/// curvature and gradient in its residual), in the first `N` slots. The lower triangle
/// (what the Cholesky factorisation reads) is summed, the upper copied from it.
#[inline(always)]
fn accumulate<const N: usize>(
    j: &[[f64; 4]],
    term: impl Fn(usize) -> (f64, f64),
) -> (Sym, [f64; 4]) {
    let mut h = [[0.0; 4]; 4];
    let mut g = [0.0; 4];
    for (i, ji) in j.iter().enumerate() {
        let (w, gi) = term(i);
        for a in 0..N {
            g[a] += gi * ji[a];
            let wa = w * ji[a];
            for b in 0..=a {
                h[a][b] += wa * ji[b];
            }
        }
    }
    for a in 0..N {
        for b in 0..a {
            h[b][a] = h[a][b];
        }
    }
    (h, g)
}

impl<'a> Problem<'a> {
    /// The problem of one sensor's reports: each report's noise scale from its weight (or
    /// its own sigma, with the bins' variance added), and the parameters the options leave
    /// free. Returns the target positions at reception beside it, for the start; an error
    /// where the data cannot fix the sensor at all.
    pub(super) fn new(
        data: &SensorData<'a>,
        opts: &MlOptions,
    ) -> Result<(Self, Vec<[f64; 2]>), CoreError> {
        let n = data.n_reports();
        // Eq. 35: the noise is K1 / SNR; each report's scale relative to K1 is 1 / SNR.
        let snr_scale = |o: &crate::report::Observation| o.snr().map_or(1.0, |s| 1.0 / s);
        let own = |o: &crate::report::Observation| {
            o.sigma()
                .or_else(|| opts.k1.zip(o.snr()).map(|(k, s)| k / s))
                .or(opts.sigma)
        };
        // One pass for the counts the checks need and the weights' sum. Whether a report
        // has a sigma is asked without the division `own` makes: a division by an absent
        // SNR's leftover bits can cost a hundred cycles.
        let (mut with_snr, mut with_sigma, mut sum_w) = (0usize, 0usize, 0.0);
        for o in data.passes.iter().flat_map(|p| p.reports.iter()) {
            with_snr += usize::from(o.snr().is_some());
            let has_own = o.sigma().is_some()
                || (opts.k1.is_some() && o.snr().is_some())
                || opts.sigma.is_some();
            with_sigma += usize::from(has_own);
            sum_w += o.weight;
        }
        if with_snr != 0 && with_snr != n {
            return Err(CoreError::InvalidOption(format!(
                "{with_snr} of {n} reports give an SNR: give it for all of a sensor's reports \
                 or for none"
            )));
        }
        if with_sigma != 0 && with_sigma != n {
            return Err(CoreError::InvalidOption(format!(
                "{with_sigma} of {n} reports give a sigma: give it for all of a sensor's \
                 reports or for none"
            )));
        }
        let sigma_known = with_sigma == n && n > 0;
        let q2 = opts.bin_width.map_or(0.0, |w| w * w / 12.0);
        // Without the reports' own sigma the weights are relative: scale them to a mean of
        // one, so that their absolute size cannot push the sums under or over the floating
        // range.
        let mean_w = if sigma_known {
            1.0
        } else if sum_w > 0.0 && sum_w.is_finite() {
            sum_w / n as f64
        } else {
            1.0
        };
        let mut reps = Vec::with_capacity(n);
        for (pi, pass) in data.passes.iter().enumerate() {
            for (k, o) in pass.reports.iter().enumerate() {
                // A weight equal to the mean (every weight alike) is exactly one: the
                // divisions are skipped, not changed.
                let w = if o.weight == mean_w {
                    1.0
                } else {
                    (o.weight / mean_w).max(f64::MIN_POSITIVE)
                };
                let own = if sigma_known { own(o) } else { None };
                let snr = if with_snr == 0 { 1.0 } else { snr_scale(o) };
                let scale = match own {
                    Some(s) => ((s * s + q2) / w).sqrt(),
                    None if w == 1.0 => snr,
                    None => snr / w.sqrt(),
                };
                reps.push(Rep {
                    track: pass.track,
                    t: o.time,
                    alpha: o.bearing,
                    sin_cos: libm::sincos(o.bearing),
                    scale,
                    weight: w,
                    pass: pi,
                    index: k,
                    hint: Cell::new(usize::MAX),
                    rx_segment: None,
                    kf: Cell::new(1.0),
                });
            }
        }
        let bias_slot = matches!(opts.bias, BiasMode::Estimate).then_some(2);
        let clock_slot = opts
            .estimate_clock
            .then_some(2 + usize::from(bias_slot.is_some()));
        let np = 2 + usize::from(bias_slot.is_some()) + usize::from(clock_slot.is_some());
        let mut extra = Vec::with_capacity(2);
        if bias_slot.is_some() {
            extra.push("the bias");
        }
        if clock_slot.is_some() {
            extra.push("the clock offset");
        }
        debug_assert_eq!(np, 2 + extra.len());
        let at_reception = check_geometry(&mut reps, &extra)?;
        let prob = Problem {
            reps,
            np,
            bias_slot,
            clock_slot,
            fixed_bias: match opts.bias {
                BiasMode::Given(b) => b,
                BiasMode::Estimate => 0.0,
            },
            sigma_known,
            medium: Medium {
                c: opts.sound_speed,
                wind: opts.wind,
                sensor_z: opts.sensor_height,
            },
            prior: opts.bias_prior,
            noise: opts.noise,
        };
        Ok((prob, at_reception))
    }

    /// The number of reports.
    pub(super) fn n(&self) -> usize {
        self.reps.len()
    }

    /// Degrees of freedom of the residuals: reports less free parameters.
    pub(super) fn dof(&self) -> usize {
        self.n().saturating_sub(self.np)
    }

    /// The noise scale estimate the loss goes with: rms for least squares, a robust one
    /// otherwise.
    pub(super) fn scale_for(&self, loss: Loss, e: &Eval) -> f64 {
        if loss == Loss::L2 {
            self.rms_sigma(e, self.dof())
        } else {
            self.mad_sigma(e)
        }
    }
}

/// The shared checks on the reports' target positions at reception and bearings; the
/// positions are returned for the start, which begins from them. Each report on a sampled
/// track keeps its reception's segment, found from its predecessor's in the pass.
fn check_geometry(reps: &mut [Rep<'_>], extra: &[&str]) -> Result<Vec<[f64; 2]>, Degeneracy> {
    let mut cursor: Option<(usize, usize)> = None;
    let points: Vec<[f64; 2]> = reps
        .iter_mut()
        .map(|r| {
            let p = match r.track {
                Track::Sampled(tr) => {
                    let k = match cursor {
                        Some((pass, k)) if pass == r.pass => tr.segment_near(r.t, k),
                        _ => tr.segment_of(r.t),
                    };
                    cursor = Some((r.pass, k));
                    r.rx_segment = Some(k);
                    tr.position_on(r.t, k)
                }
                Track::Leg(_) => r.track.position(r.t),
            };
            [p[0], p[1]]
        })
        .collect();
    let bearings: Vec<f64> = reps.iter().map(|r| r.alpha).collect();
    crate::report::check_geometry(&points, &bearings, extra)?;
    Ok(points)
}
