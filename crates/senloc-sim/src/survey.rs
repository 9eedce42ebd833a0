//! Survey planning: the 95% radial error a route will leave at every point of an area,
//! from the Cramér–Rao bound with the sensors' reporting rules and the exact delay, and
//! the second leg that most reduces the worst of it.
//!
//! The model is the simulator's (SENCHK): a sensor looks at the target every DELTA seconds
//! of emission time from each pass's time 0, reports the first look within RANGE (3-D)
//! and then at the first look at least FREQ(1) later while in range, at most
//! `max_reports` times a pass; a report's noise is constant or the report's range model
//! `sigma0 sqrt(D + 1)`, plus the bins' `w^2 / 12`. The bound is
//! [`senloc_core::bound::crlb`]'s: the information of (x, y, bias) from each report's
//! bearing gradient at its reception time, the delay exact. FREQ(2) is not modelled: it
//! drops a report only when the bearing stays in its bin, which noise well above a bin
//! makes rare.
//!
//! Speed: each pass is sampled once at the look times ([`SampledRoute`]); a point walks
//! the samples, jumping over the stretches the target cannot reach it in (it moves at most
//! its top speed a step), so a point costs its reports, not the route's length. The
//! gradient at a sample comes in closed form from the emission geometry (no emission time
//! to solve). Points run in parallel (rayon) and come back in their order.
//!
//! Bounds: the work of a plan, each point walking each look, is charged before any is done
//! to the simulator's budget ([`check_work`]: at most [`crate::simulate::MAX_LOOKS`]
//! point-looks), and so is the whole second-leg search; a point costs at most the looks of
//! the route, so the budget bounds the time too.

use rayon::prelude::*;
use senloc_core::Trajectory;
use std::f64::consts::FRAC_PI_2;
use std::sync::OnceLock;

use crate::error::SimError;
use crate::route::{Route, RoutePass};
use crate::scenario::{Field, Noise};
use crate::simulate::Budget;

/// The cosine of the steepest elevation the elevation noise model follows (80 degrees), as
/// the core's model caps it.
const MIN_COS_ELEVATION: f64 = 0.173_648_177_666_930_33;

/// The most grid points a plan may evaluate (about 200 bytes each while it runs).
pub const MAX_POINTS: usize = 10_000_000;

/// The most look samples of a route, all passes together (48 bytes each).
pub const MAX_SAMPLES: usize = 10_000_000;

/// How each report's bearing noise is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanNoise {
    /// The same sigma (radians) for every report.
    Constant(f64),
    /// `sigma0 * sqrt(D + 1)` radians, D the 3-D distance at emission (m): the report's
    /// range model, `sigma0 = XK / sqrt(SNCPA)`.
    SqrtRange(f64),
    /// `sigma / cos(elevation)` radians, the elevation capped at 80 degrees: an
    /// azimuth-only sensor hearing a source above it (the core's `NoiseModel::Elevation`).
    Elevation(f64),
}

/// The sensors' reporting rules and what the locator knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRules {
    /// RANGE (m, 3-D).
    pub range: f64,
    /// DELTA (s): the look interval.
    pub delta: f64,
    /// FREQ(1) (s): the least time between reports.
    pub interval: f64,
    pub max_reports: usize,
    /// Speed of sound (m/s).
    pub sound_speed: f64,
    pub noise: PlanNoise,
    /// The width of a bearing bin (radians).
    pub bin_width: f64,
    pub bias_known: bool,
    /// The track's GPS error (m per axis, common to a pass), carried into the bound; 0 for
    /// none.
    pub track_sigma: f64,
    /// The sensors' height above the ground plane the route's z is measured from (m).
    pub sensor_height: f64,
}

impl PlanRules {
    /// The rules of a scenario's `[field]` and `[noise]`, the noise replaced by a constant
    /// sigma (radians) when one is given.
    pub fn of(field: &Field, noise: &Noise, sigma: Option<f64>, bias_known: bool) -> PlanRules {
        PlanRules {
            range: field.range_m,
            delta: field.delta_s,
            interval: field.freq_change_s,
            max_reports: field.max_reports,
            sound_speed: senloc_core::sound::speed_of_sound(field.temperature_c),
            noise: match sigma {
                Some(s) => PlanNoise::Constant(s),
                None => PlanNoise::SqrtRange(noise.k / noise.sn_cpa.sqrt()),
            },
            bin_width: std::f64::consts::TAU / field.bins as f64,
            bias_known,
            track_sigma: 0.0,
            sensor_height: 0.0,
        }
    }

    fn check(&self) -> Result<(), String> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !(pos(self.range) && pos(self.delta) && pos(self.interval) && pos(self.sound_speed)) {
            return Err(
                "the range, the look and report intervals and the speed of sound must \
                        be positive numbers"
                    .into(),
            );
        }
        let s = match self.noise {
            PlanNoise::Constant(s) | PlanNoise::SqrtRange(s) | PlanNoise::Elevation(s) => s,
        };
        if !self.sensor_height.is_finite() {
            return Err("the sensors' height must be a finite number".into());
        }
        if !(s.is_finite() && s >= 0.0 && self.bin_width.is_finite() && self.bin_width >= 0.0) {
            return Err("the bearing noise must be a number of at least 0".into());
        }
        if s == 0.0 && self.bin_width == 0.0 {
            return Err("with no bearing noise and no bins the bound is zero everywhere".into());
        }
        if !(self.track_sigma.is_finite() && self.track_sigma >= 0.0) {
            return Err("the track's GPS error must be a number of at least 0".into());
        }
        if self.max_reports == 0 {
            return Err("at least one report per pass must be kept".into());
        }
        Ok(())
    }
}

/// The looks of a pass: `k * delta` from its time 0 to its last waypoint.
fn looks_of(p: &RoutePass, rules: &PlanRules) -> f64 {
    (p.track.span().1 / rules.delta).floor() + 1.0
}

/// Bounds the work of evaluating `points` points on `passes` before any is done, by the
/// simulator's budget ([`crate::simulate::MAX_STEPS`] looks of the passes, each point
/// walking each look: [`crate::simulate::MAX_LOOKS`] point-looks in all), the message
/// naming what to change. Returns the point-looks charged.
pub fn check_work<'a>(
    passes: impl Iterator<Item = &'a RoutePass>,
    rules: &PlanRules,
    points: usize,
) -> Result<u64, String> {
    rules.check()?;
    let passes: Vec<&RoutePass> = passes.collect();
    let mut budget = Budget::new(points as u64, passes.len());
    for (i, p) in passes.iter().enumerate() {
        budget
            .charge(&p.id, i, looks_of(p, rules))
            .map_err(|e| work_message(&e, points, rules, "the plan"))?;
    }
    Ok(budget.looks)
}

/// The budget's refusal in the words of a plan.
fn work_message(e: &SimError, points: usize, rules: &PlanRules, what: &str) -> String {
    match e {
        SimError::TooLong {
            target,
            steps,
            before,
            max_steps,
            ..
        } => format!(
            "{what}: pass {target} takes {steps:.0} looks of {} s (after {before} looks of \
             the passes before it), more than the {max_steps} senloc samples: raise \
             field.delta_s (the look interval) or shorten the route",
            rules.delta
        ),
        SimError::TooMuchWork {
            looks,
            targets,
            max_looks,
            ..
        } => format!(
            "{what} would walk each of its {points} points along the looks of its {targets} \
             pass(es), over {looks} point-looks, beyond the {max_looks} senloc allows: make \
             the grid coarser or the area smaller, raise field.delta_s (the look interval), \
             or shorten the route"
        ),
        other => format!("{what}: {other}"),
    }
}

/// One pass sampled at its look times.
#[derive(Debug, Clone)]
struct PassSamples {
    tau: Vec<f64>,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    /// The most the target moves in one look (m).
    step_len: f64,
}

/// A route sampled once at the looks of its rules.
#[derive(Debug, Clone)]
pub struct SampledRoute {
    passes: Vec<PassSamples>,
    rules: PlanRules,
}

impl SampledRoute {
    /// Samples every pass at `k * delta` from its time 0 to its last waypoint.
    pub fn new(route: &Route, rules: &PlanRules) -> Result<SampledRoute, String> {
        Self::of_passes(route.passes.iter(), rules)
    }

    /// [`SampledRoute::new`] of some passes.
    pub fn of_passes<'a>(
        passes: impl Iterator<Item = &'a RoutePass>,
        rules: &PlanRules,
    ) -> Result<SampledRoute, String> {
        rules.check()?;
        let mut out = Vec::new();
        let mut total = 0usize;
        for p in passes {
            let tr = &p.track;
            if tr.max_speed() >= rules.sound_speed {
                return Err(format!(
                    "pass {} moves at {:.1} m/s, not slower than sound ({:.1} m/s): the \
                     emission time would not be unique",
                    p.id,
                    tr.max_speed(),
                    rules.sound_speed
                ));
            }
            let end = tr.span().1;
            let n = (end / rules.delta).floor() + 1.0;
            if !(n.is_finite() && total as f64 + n <= MAX_SAMPLES as f64) {
                return Err(format!(
                    "the route takes over {MAX_SAMPLES} looks; make the look interval longer"
                ));
            }
            let n = n as usize;
            total += n;
            let mut s = PassSamples {
                tau: Vec::with_capacity(n),
                pos: Vec::with_capacity(n),
                vel: Vec::with_capacity(n),
                step_len: tr.max_speed() * rules.delta,
            };
            for k in 0..n {
                let t = k as f64 * rules.delta;
                let (p, v) = tr.state(t);
                s.tau.push(t);
                s.pos.push(p);
                s.vel.push(v);
            }
            out.push(s);
        }
        Ok(SampledRoute {
            passes: out,
            rules: *rules,
        })
    }

    /// The rules the route was sampled with.
    pub fn rules(&self) -> &PlanRules {
        &self.rules
    }
}

/// The Fisher information of (x, y, bias) at one point, and its reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointInfo {
    /// Upper triangle of the symmetric 3x3: xx, xy, xb, yy, yb, bb.
    pub f: [f64; 6],
    /// The track's GPS error carried: `sum_k sigma_k^2 M_k M_k^T` over the passes, `M_k`
    /// the pass's `sum_i h_i h_i,xy^T / s_i^2` (how a common shift of its track moves the
    /// information, as [`senloc_core::bound::Information`] has it), upper triangle as `f`.
    pub g: [f64; 6],
    pub reports: u32,
}

impl PointInfo {
    /// The information of two independent sets of reports on one sensor.
    pub fn plus(&self, o: &PointInfo) -> PointInfo {
        let (mut f, mut g) = (self.f, self.g);
        for (a, b) in f.iter_mut().zip(o.f) {
            *a += b;
        }
        for (a, b) in g.iter_mut().zip(o.g) {
            *a += b;
        }
        PointInfo {
            f,
            g,
            reports: self.reports + o.reports,
        }
    }

    /// The position covariance bound (m^2); `None` where the information is singular, or
    /// where there are fewer reports than unknowns (x, y and an unknown bias): one report
    /// fixes a line, never a point, whatever rounding leaves in its information.
    pub fn covariance(&self, bias_known: bool) -> Option<[[f64; 2]; 2]> {
        let unknowns = if bias_known { 2 } else { 3 };
        if self.reports < unknowns {
            return None;
        }
        let [xx, xy, xb, yy, yb, bb] = self.f;
        let (a, b, d) = if bias_known {
            (xx, xy, yy)
        } else {
            if bb.is_nan() || bb <= 0.0 {
                return None;
            }
            (xx - xb * xb / bb, xy - xb * yb / bb, yy - yb * yb / bb)
        };
        let det = a * d - b * b;
        // A relative floor, against the information before the bias is eliminated: rounding
        // leaves a singular matrix a tiny determinant, and its Schur complement tiny terms
        // whose own product would make any floor pass.
        if !det.is_finite() || det <= 1e-12 * (xx * yy).abs() {
            return None;
        }
        let p = [[d / det, -b / det], [-b / det, a / det]];
        if self.g.iter().all(|v| *v == 0.0) {
            return Some(p);
        }
        // The rows of F^-1 for x and y, [S^-1 | -S^-1 c / bb] (zero bias column with the
        // bias known), then the carried error R G R^T, as the core bound adds it.
        let r3 = if bias_known {
            [0.0, 0.0]
        } else {
            [
                -(p[0][0] * xb + p[0][1] * yb) / bb,
                -(p[1][0] * xb + p[1][1] * yb) / bb,
            ]
        };
        let r = [[p[0][0], p[0][1], r3[0]], [p[1][0], p[1][1], r3[1]]];
        let [gxx, gxy, gxb, gyy, gyb, gbb] = self.g;
        let gm = [[gxx, gxy, gxb], [gxy, gyy, gyb], [gxb, gyb, gbb]];
        let mut c = p;
        for i in 0..2 {
            for j in 0..2 {
                let mut v = 0.0;
                for (a, ga) in gm.iter().enumerate() {
                    for (b, gab) in ga.iter().enumerate() {
                        v += r[i][a] * gab * r[j][b];
                    }
                }
                c[i][j] += v;
            }
        }
        Some(c)
    }
}

/// The prediction at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// The 95% radial error (m): the radius that holds the position error with
    /// probability 0.95; infinite where the route cannot locate a sensor here.
    pub r95: f64,
    /// `sqrt(trace)` of the bound (m); infinite where unlocatable.
    pub rmse: f64,
    /// The position covariance bound (m^2), where it exists.
    pub cov: Option<[[f64; 2]; 2]>,
    pub reports: u32,
}

/// The information a sensor at (`x`, `y`) gets from a sampled route.
pub fn point_info(route: &SampledRoute, x: f64, y: f64) -> PointInfo {
    let r = &route.rules;
    let c = r.sound_speed;
    let bin_var = r.bin_width * r.bin_width / 12.0;
    let mut info = PointInfo::default();
    for ps in &route.passes {
        let n = ps.tau.len();
        let mut k = 0usize;
        let mut got = 0usize;
        // The pass's M (rows x, y, bias; columns x, y).
        let mut m = [[0.0; 2]; 3];
        while k < n {
            let p = ps.pos[k];
            let (dx, dy, dz) = (p[0] - x, p[1] - y, p[2] - r.sensor_height);
            let d = (dx * dx + dy * dy + dz * dz).sqrt();
            if d >= r.range {
                // Out of range: the target needs at least this many looks to come in.
                let jump = if ps.step_len > 0.0 {
                    ((d - r.range) / ps.step_len).floor()
                } else {
                    f64::INFINITY
                };
                if jump >= (n - k) as f64 {
                    break;
                }
                k += (jump as usize).max(1);
                continue;
            }
            let v = ps.vel[k];
            let rho2 = dx * dx + dy * dy;
            if rho2 > 0.0 {
                // d tau / d s = u / (c + u . v), u the unit vector from the sensor to the
                // target at emission: the reception time stays fixed as the sensor moves.
                let (ux, uy, uz) = (dx / d, dy / d, dz / d);
                let g = 1.0 / (c + ux * v[0] + uy * v[1] + uz * v[2]);
                let (gx, gy) = (ux * g, uy * g);
                let bx = (dy * (v[0] * gx - 1.0) - dx * v[1] * gx) / rho2;
                let by = (dy * v[0] * gy - dx * (v[1] * gy - 1.0)) / rho2;
                let s = match r.noise {
                    PlanNoise::Constant(s) => s,
                    PlanNoise::SqrtRange(s0) => s0 * (d + 1.0).sqrt(),
                    PlanNoise::Elevation(s) => s / (rho2.sqrt() / d).max(MIN_COS_ELEVATION),
                };
                let w = 1.0 / (s * s + bin_var);
                let f = &mut info.f;
                f[0] += w * bx * bx;
                f[1] += w * bx * by;
                f[2] += w * bx;
                f[3] += w * by * by;
                f[4] += w * by;
                f[5] += w;
                for (row, h) in m.iter_mut().zip([bx, by, 1.0]) {
                    row[0] += w * h * bx;
                    row[1] += w * h * by;
                }
            }
            info.reports += 1;
            got += 1;
            if got >= r.max_reports {
                break;
            }
            // The next look at least FREQ(1) after this one, as SENCHK compares them.
            let t0 = ps.tau[k];
            let mut j = k + 1;
            while j < n && ps.tau[j] - t0 < r.interval {
                j += 1;
            }
            k = j;
        }
        if r.track_sigma > 0.0 {
            let s2 = r.track_sigma * r.track_sigma;
            let dot = |a: usize, b: usize| s2 * (m[a][0] * m[b][0] + m[a][1] * m[b][1]);
            let g = &mut info.g;
            g[0] += dot(0, 0);
            g[1] += dot(0, 1);
            g[2] += dot(0, 2);
            g[3] += dot(1, 1);
            g[4] += dot(1, 2);
            g[5] += dot(2, 2);
        }
    }
    info
}

/// The prediction of an information.
pub fn prediction(info: &PointInfo, bias_known: bool) -> Prediction {
    match info.covariance(bias_known) {
        Some(cov) => Prediction {
            r95: radial95(cov),
            rmse: (cov[0][0] + cov[1][1]).sqrt(),
            cov: Some(cov),
            reports: info.reports,
        },
        None => Prediction {
            r95: f64::INFINITY,
            rmse: f64::INFINITY,
            cov: None,
            reports: info.reports,
        },
    }
}

/// The information at every point, in parallel, in the points' order.
pub fn infos(route: &SampledRoute, points: &[[f64; 2]]) -> Vec<PointInfo> {
    points
        .par_iter()
        .with_min_len(256)
        .map(|p| point_info(route, p[0], p[1]))
        .collect()
}

/// The prediction at every point, in parallel, in the points' order.
pub fn predict(route: &SampledRoute, points: &[[f64; 2]]) -> Vec<Prediction> {
    predict_until(route, points, &|| true).unwrap_or_default()
}

/// Points a block of [`predict_until`] holds: a few milliseconds of work on a short
/// route, so a stop is seen soon, and enough for every thread to share a block.
pub const PREDICT_BLOCK: usize = 16_384;

/// [`predict`], asking `go_on` between blocks of [`PREDICT_BLOCK`] points (on the calling
/// thread, where a front end can look at its interrupt): `None` once it says no. The
/// predictions are the same either way.
pub fn predict_until(
    route: &SampledRoute,
    points: &[[f64; 2]],
    go_on: &dyn Fn() -> bool,
) -> Option<Vec<Prediction>> {
    let known = route.rules.bias_known;
    let mut out = Vec::with_capacity(points.len());
    for block in points.chunks(PREDICT_BLOCK) {
        if !go_on() {
            return None;
        }
        out.par_extend(
            block
                .par_iter()
                .with_min_len(256)
                .map(|p| prediction(&point_info(route, p[0], p[1]), known)),
        );
    }
    Some(out)
}

/// P(|e| < r) for a 2-D normal error with covariance eigenvalues 1 and `q` (0 <= q <= 1):
/// `E_theta[1 - exp(-r^2 / (2 (cos^2 + q sin^2)))]` over a uniform angle, by the midpoint
/// rule on a quarter turn (exact to rounding: the integrand is smooth and periodic), and
/// its derivative in r.
fn radial_cdf(q: f64, r: f64) -> (f64, f64) {
    const M: usize = 2048;
    let (mut p, mut dp) = (0.0, 0.0);
    for i in 0..M {
        let th = (i as f64 + 0.5) * FRAC_PI_2 / M as f64;
        let (s, c) = th.sin_cos();
        let g = c * c + q * s * s;
        let e = (-r * r / (2.0 * g)).exp();
        p += 1.0 - e;
        dp += r / g * e;
    }
    (p / M as f64, dp / M as f64)
}

/// Table nodes of the 95% radius, at `q = (i / N)^2`.
const N_TABLE: usize = 128;

fn table() -> &'static [f64; N_TABLE + 1] {
    static T: OnceLock<[f64; N_TABLE + 1]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [0.0; N_TABLE + 1];
        for (i, v) in t.iter_mut().enumerate() {
            let s = i as f64 / N_TABLE as f64;
            let q = s * s;
            // Between the line's 1.96 and the circle's 2.448; Newton from their blend.
            let mut r = 1.959_963_984_540_054 + q * 0.487_783;
            for _ in 0..30 {
                let (p, dp) = radial_cdf(q, r);
                let step = (p - 0.95) / dp;
                r = (r - step).clamp(1.95, 2.46);
                if step.abs() < 1e-13 {
                    break;
                }
            }
            *v = r;
        }
        t
    })
}

/// The 95% radial error of a 2-D normal position error of covariance `cov` (m^2): the
/// radius r with `P(|e| < r) = 0.95`, between `1.960 sqrt(l1)` (a line) and
/// `2.448 sqrt(l1)` (a circle), l1 the larger eigenvalue. Interpolated in a table of the
/// exact values (relative error under 1e-5).
pub fn radial95(cov: [[f64; 2]; 2]) -> f64 {
    let (a, b, d) = (cov[0][0], 0.5 * (cov[0][1] + cov[1][0]), cov[1][1]);
    let m = 0.5 * (a + d);
    let h = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let (l1, l2) = (m + h, (m - h).max(0.0));
    if l1.is_nan() || l1 <= 0.0 || !l1.is_finite() {
        return if l1 == 0.0 { 0.0 } else { f64::INFINITY };
    }
    let s = (l2 / l1).clamp(0.0, 1.0).sqrt() * N_TABLE as f64;
    let i = (s.floor() as usize).min(N_TABLE - 1);
    let f = s - i as f64;
    let t = table();
    l1.sqrt() * (t[i] + f * (t[i + 1] - t[i]))
}

/// The share of `values` at or under `target` (non-finite values are over it); 0 for none.
pub fn share_under(values: &[f64], target: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.iter().filter(|v| **v <= target).count() as f64 / values.len() as f64
}

/// The worst of the predictions: unlocatable points first, then the largest radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Worst {
    /// Points the route cannot locate a sensor at.
    pub unlocatable: usize,
    /// Points it can: those with a finite radius.
    pub located: usize,
    /// The largest finite 95% radius (m); 0 where there is none (`located` is then 0).
    pub max_r95: f64,
}

impl Worst {
    pub fn of(r95: impl IntoIterator<Item = f64>) -> Worst {
        let mut w = Worst {
            unlocatable: 0,
            located: 0,
            max_r95: 0.0,
        };
        for r in r95 {
            if r.is_finite() {
                w.max_r95 = w.max_r95.max(r);
                w.located += 1;
            } else {
                w.unlocatable += 1;
            }
        }
        w
    }

    fn better_than(&self, o: &Worst) -> bool {
        (self.unlocatable, self.max_r95) < (o.unlocatable, o.max_r95)
    }
}

/// The search space of [`suggest`].
#[derive(Debug, Clone, PartialEq)]
pub struct SuggestOptions {
    /// The area's box `[x_min, y_min, x_max, y_max]` (m), across which second legs run.
    pub area: [f64; 4],
    /// Compass directions tried (degrees).
    pub directions_deg: Vec<f64>,
    /// Offsets of the leg's line from the area's centre, across its direction (m).
    pub offsets_m: Vec<f64>,
    /// Heights tried (m above the sensors).
    pub heights_m: Vec<f64>,
    /// The second leg's speed (m/s).
    pub speed: f64,
}

impl SuggestOptions {
    /// The candidates [`suggest`] evaluates: the grid, then 24 around its best.
    pub fn candidates(&self) -> usize {
        self.heights_m.len() * self.directions_deg.len() * self.offsets_m.len() + 24
    }

    /// The default search: every 15 degrees, 11 offsets across the area and its range
    /// margin, and for an aircraft (`z > 0`) half, the same and twice the first leg's
    /// height.
    pub fn around(area: [f64; 4], first: &RoutePass, range: f64) -> SuggestOptions {
        let half = 0.5 * (area[2] - area[0]).hypot(area[3] - area[1]);
        let reach = half + 0.5 * range;
        let z = first.track.samples().first().map_or(0.0, |s| s.z);
        // The first leg's mean speed along its path.
        let end = first.track.span().1.max(f64::MIN_POSITIVE);
        let length: f64 = first
            .track
            .samples()
            .windows(2)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
            .sum();
        let speed = length / end;
        SuggestOptions {
            area,
            directions_deg: (0..24).map(|i| f64::from(i) * 15.0).collect(),
            offsets_m: (0..11)
                .map(|i| reach * (f64::from(i) / 5.0 - 1.0))
                .collect(),
            heights_m: if z > 0.0 {
                vec![0.5 * z, z, 2.0 * z]
            } else {
                vec![z]
            },
            speed: if speed > 0.0 {
                speed
            } else {
                first.track.max_speed()
            },
        }
    }
}

/// A proposed second leg.
#[derive(Debug, Clone, PartialEq)]
pub struct Suggestion {
    pub direction_deg: f64,
    pub offset_m: f64,
    pub height_m: f64,
    pub speed: f64,
    /// The leg as a pass, across the area and its range margin.
    pub pass: RoutePass,
    pub before: Worst,
    pub after: Worst,
    /// Candidates evaluated.
    pub tried: usize,
}

/// The straight leg of a candidate: through the area's centre offset across its
/// direction, long enough to run past the area and the range on both sides.
pub fn candidate_leg(
    area: [f64; 4],
    direction_deg: f64,
    offset_m: f64,
    height_m: f64,
    speed: f64,
    range: f64,
) -> Result<RoutePass, String> {
    let c = [0.5 * (area[0] + area[2]), 0.5 * (area[1] + area[3])];
    let half = 0.5 * (area[2] - area[0]).hypot(area[3] - area[1]);
    let along = half + range;
    let th = direction_deg.to_radians();
    let (ex, ey) = (th.sin(), th.cos());
    // Offsets to the right of the direction of travel.
    let o = [c[0] + offset_m * ey, c[1] - offset_m * ex];
    let a = [o[0] - along * ex, o[1] - along * ey];
    let b = [o[0] + along * ex, o[1] + along * ey];
    if !(speed > 0.0 && speed.is_finite()) {
        return Err("the second leg's speed must be positive".into());
    }
    let samples = vec![
        senloc_core::TrackSample {
            t: 0.0,
            x: a[0],
            y: a[1],
            z: height_m,
        },
        senloc_core::TrackSample {
            t: 2.0 * along / speed,
            x: b[0],
            y: b[1],
            z: height_m,
        },
    ];
    let track = senloc_core::SampledTrack::new(samples).map_err(|e| e.to_string())?;
    Ok(RoutePass {
        id: "suggested".into(),
        track,
        line: 0,
    })
}

/// The second leg that most reduces the worst predicted error over `points`, given the
/// route so far (`first`): a grid search over directions, offsets and heights, then a
/// finer one around the best. The search runs on at most `search_points` of the points
/// (every k-th); the answer is evaluated on all of them. `tick` after each candidate
/// tried; `go_on` asked before each and between blocks of the points (on the calling
/// thread): `None` once it says no.
pub fn suggest(
    first: &Route,
    rules: &PlanRules,
    points: &[[f64; 2]],
    opts: &SuggestOptions,
    search_points: usize,
    tick: &dyn Fn(),
    go_on: &dyn Fn() -> bool,
) -> Result<Option<Suggestion>, String> {
    let stride = points.len().div_ceil(search_points.max(1)).max(1);
    let sub: Vec<[f64; 2]> = points.iter().step_by(stride).copied().collect();
    // The whole search bounded before it starts: every candidate leg (all are as long)
    // over the subsample, then the route with the best over every point.
    check_work(first.passes.iter(), rules, points.len())?;
    let z0 = opts.heights_m.first().copied().unwrap_or(0.0);
    let probe = candidate_leg(opts.area, 0.0, 0.0, z0, opts.speed, rules.range)?;
    let mut budget = Budget::new(sub.len() as u64, opts.candidates());
    for i in 0..opts.candidates() {
        budget
            .charge(&probe.id, i, looks_of(&probe, rules))
            .map_err(|e| {
                work_message(&e, sub.len(), rules, "the search for a second leg")
                    + ", or shorten field.range_m (the legs run past the area by it)"
            })?;
    }
    check_work(
        first.passes.iter().chain(std::iter::once(&probe)),
        rules,
        points.len(),
    )?;
    let base = SampledRoute::new(first, rules)?;
    let base_sub = infos(&base, &sub);
    let known = rules.bias_known;
    let eval = |dir: f64, off: f64, z: f64| -> Result<Worst, String> {
        let leg = candidate_leg(opts.area, dir, off, z, opts.speed, rules.range)?;
        let s = SampledRoute::of_passes(std::iter::once(&leg), rules)?;
        let add = infos(&s, &sub);
        Ok(Worst::of(
            base_sub
                .iter()
                .zip(&add)
                .map(|(a, b)| prediction(&a.plus(b), known).r95),
        ))
    };
    let mut best: Option<(Worst, f64, f64, f64)> = None;
    let mut tried = 0usize;
    let consider = |w: Worst, d: f64, o: f64, z: f64, best: &mut Option<(Worst, f64, f64, f64)>| {
        if best.as_ref().is_none_or(|b| w.better_than(&b.0)) {
            *best = Some((w, d, o, z));
        }
    };
    for &z in &opts.heights_m {
        for &d in &opts.directions_deg {
            for &o in &opts.offsets_m {
                if !go_on() {
                    return Ok(None);
                }
                let w = eval(d, o, z)?;
                tried += 1;
                tick();
                consider(w, d, o, z, &mut best);
            }
        }
    }
    let Some((_, d0, o0, z0)) = best else {
        return Err("no second leg to try".into());
    };
    // A finer look around the best: a third of the steps either way.
    let dstep = opts
        .directions_deg
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    let ostep = opts
        .offsets_m
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    if dstep.is_finite() && ostep.is_finite() {
        for i in -2..=2 {
            for j in -2..=2 {
                if i == 0 && j == 0 {
                    continue;
                }
                let (d, o) = (
                    d0 + f64::from(i) * dstep / 3.0,
                    o0 + f64::from(j) * ostep / 3.0,
                );
                if !go_on() {
                    return Ok(None);
                }
                let w = eval(d, o, z0)?;
                tried += 1;
                tick();
                consider(w, d, o, z0, &mut best);
            }
        }
    }
    let (_, d, o, z) = best.unwrap_or_else(|| unreachable!());
    let pass = candidate_leg(opts.area, d, o, z, opts.speed, rules.range)?;
    let Some(before) = predict_until(&base, points, go_on) else {
        return Ok(None);
    };
    let before = Worst::of(before.iter().map(|p| p.r95));
    let both = SampledRoute::of_passes(first.passes.iter().chain(std::iter::once(&pass)), rules)?;
    let Some(after) = predict_until(&both, points, go_on) else {
        return Ok(None);
    };
    let after = Worst::of(after.iter().map(|p| p.r95));
    Ok(Some(Suggestion {
        direction_deg: d.rem_euclid(360.0),
        offset_m: o,
        height_m: z,
        speed: opts.speed,
        pass,
        before,
        after,
        tried,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radial95_closed_forms() {
        // A circle: r^2 = -2 ln 0.05 sigma^2; a line: the normal's 97.5% point.
        let circle = radial95([[4.0, 0.0], [0.0, 4.0]]);
        assert!(
            (circle - 2.0 * (-2.0 * 0.05f64.ln()).sqrt()).abs() < 1e-9,
            "{circle}"
        );
        let line = radial95([[9.0, 0.0], [0.0, 0.0]]);
        assert!((line - 3.0 * 1.959_963_984_540_054).abs() < 1e-9, "{line}");
        // Rotation changes nothing.
        let r = radial95([[2.5, 1.5], [1.5, 2.5]]);
        let s = radial95([[4.0, 0.0], [0.0, 1.0]]);
        assert!((r - s).abs() < 1e-9 * s);
    }

    #[test]
    fn radial95_between_nodes_matches_the_integral() {
        for q in [1e-4, 0.003, 0.07, 0.31, 0.77] {
            let r = radial95([[1.0, 0.0], [0.0, q]]);
            let (p, _) = radial_cdf(q, r);
            assert!((p - 0.95).abs() < 1e-5, "q {q}: P = {p}");
        }
    }
}
