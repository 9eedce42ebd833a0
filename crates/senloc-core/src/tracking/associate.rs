//! Several targets at once, unlabelled: which report came from which vehicle, and which
//! from none (clutter).
//!
//! The method, and why:
//! 1. **Detect** in windows of `window_s`: the bias-corrected lines of reports from two
//!    sensors heard within `pair_dt_s` of each other are intersected (in front of both, at
//!    a useful angle) and the crossings vote on a grid; a target heard by `k` sensors
//!    gathers about `k (k - 1) / 2` crossings in one place, a ghost (two lines of two
//!    targets) is a single scattered one. The peaks are the window's detections.
//! 2. **Link** the detections window to window by global-nearest-neighbour on a
//!    constant-velocity prediction, so two vehicles that cross at an angle keep their
//!    identities through the window where their detections merge (the one not detected
//!    coasts).
//! 3. **Assign and refit**, a few passes: each report is gated against every tentative
//!    path by its normalised residual (chi-square, one degree of freedom, with the path's
//!    own uncertainty at that range added); a report inside one gate goes to that path;
//!    inside several, to the best only where it is clearly better (the likelihood ratio
//!    over the next at least [`AssociateOptions::ambiguity_ratio`]), otherwise it is
//!    **shared**: used by the two paths it fits best, each with the weight of its
//!    likelihood's share (JPDA's association probabilities between the two); inside none,
//!    it is **clutter**. Each path is then fitted again by [`super::track`] on its reports.
//!
//! Why this mix of nearest-neighbour and JPDA rather than JPDA throughout or multiple
//! hypotheses: away from a crossing a report's likelihood under one path is many times
//! its likelihood under any other, so a hard label loses nothing and keeps each path's
//! fit the one-target spline (its robust loss absorbs the odd clutter report inside a
//! gate); near a crossing, where a bearing fits both, committing it to either would bias
//! that path towards the other and withholding it would lose its information, so it is
//! split by probability as JPDA does. Multiple hypotheses would pay a combinatorial search
//! for the same few reports. No well-kept Rust crate implements
//! bearing-only association with a propagation delay, hence this module.

use super::{MAX_TRACK_REPORTS, TrackOptions, TrackReport, TrackSensor, TrackSolution, track};
use crate::angle::wrap_pi;
use crate::error::CoreError;
use std::collections::HashMap;

/// Most reports one association takes.
pub const MAX_ASSOCIATE_REPORTS: usize = MAX_TRACK_REPORTS;
/// Most reports of one detection window that are paired (a window with more is thinned
/// evenly: the pairing is quadratic in the window, never in the record).
pub const MAX_WINDOW_REPORTS: usize = 600;
/// A detection's least votes as a share of the window's strongest.
pub const RELATIVE_VOTES: f64 = 0.25;
/// The least common time (s) over which two paths that agree are taken for one target.
pub const MIN_COMMON_S: f64 = 8.0;
/// How far (s) a path is extended beyond its ends to gate reports, each pass.
pub const EXTEND_S: f64 = 12.0;
/// Most targets tracked at once.
pub const MAX_TARGETS: usize = 64;

/// How to associate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssociateOptions {
    /// How each path is tracked.
    pub track: TrackOptions,
    /// Detection window (s).
    pub window_s: f64,
    /// Two reports' lines are crossed when heard within this of each other (s).
    pub pair_dt_s: f64,
    /// The voting grid's cell (m).
    pub cell_m: f64,
    /// Least crossings a detection needs.
    pub min_votes: usize,
    /// The fastest target (m/s), for linking.
    pub max_speed_m_s: f64,
    /// The gate: a report is a candidate for a path where its squared normalised residual
    /// is below this (9: three standard deviations).
    pub gate_chi2: f64,
    /// A report in several gates goes to the best where its likelihood is this many times
    /// the next one's; otherwise it is shared.
    pub ambiguity_ratio: f64,
    /// Least detections a tentative path needs.
    pub min_detections: usize,
    /// Most assign-and-refit passes.
    pub max_passes: usize,
}

impl AssociateOptions {
    pub fn new(track: TrackOptions) -> Self {
        AssociateOptions {
            track,
            window_s: 8.0,
            pair_dt_s: 1.5,
            cell_m: 75.0,
            min_votes: 6,
            max_speed_m_s: 60.0,
            gate_chi2: 9.0,
            ambiguity_ratio: 30.0,
            min_detections: 3,
            max_passes: 16,
        }
    }
}

/// Where a report went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Label {
    /// To this path (an index into [`Association::tracks`]).
    Target(usize),
    /// Inside the gates of several paths, none clearly better: used by the two it fits
    /// best, each with the weight of its likelihood's share.
    Shared {
        paths: [usize; 2],
        weights: [f64; 2],
    },
    /// Inside no path's gate.
    Clutter,
}

/// The paths found and each report's label, in the order the reports were given.
#[derive(Debug, Clone, PartialEq)]
pub struct Association {
    pub tracks: Vec<TrackSolution>,
    pub labels: Vec<Label>,
    pub assigned: usize,
    pub shared: usize,
    pub clutter: usize,
    /// Assign-and-refit passes run.
    pub passes: usize,
}

/// One window's detection: the window's centre time, the place, the crossings behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Detection {
    t: f64,
    p: [f64; 2],
    votes: usize,
}

fn check(opts: &AssociateOptions, n: usize) -> Result<(), CoreError> {
    let bad = |m: &str| Err(CoreError::InvalidOption(m.into()));
    if n > MAX_ASSOCIATE_REPORTS {
        return bad("too many reports to associate at once");
    }
    let positive = [
        opts.window_s,
        opts.pair_dt_s,
        opts.cell_m,
        opts.max_speed_m_s,
        opts.gate_chi2,
    ];
    if positive.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return bad("the window, pair time, cell, speed and gate must be positive and finite");
    }
    if !(opts.ambiguity_ratio.is_finite() && opts.ambiguity_ratio >= 1.0) {
        return bad("the ambiguity ratio must be 1 or more");
    }
    if opts.min_votes == 0 || opts.min_detections < 2 {
        return bad("a detection needs a crossing and a path two detections");
    }
    Ok(())
}

/// The crossing of two bearing lines (bias corrected), in front of both sensors and at
/// `sin^2` of their angle at least `min_sin2`.
fn cross(a: [f64; 2], ba: f64, b: [f64; 2], bb: f64, min_sin2: f64) -> Option<[f64; 2]> {
    let (ua, ub) = ([ba.sin(), ba.cos()], [bb.sin(), bb.cos()]);
    let det = ua[0] * (-ub[1]) - ua[1] * (-ub[0]);
    if det * det < min_sin2 {
        return None;
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let sa = (d[0] * (-ub[1]) - d[1] * (-ub[0])) / det;
    let sb = (ua[0] * d[1] - ua[1] * d[0]) / det;
    (sa > 0.0 && sb > 0.0).then(|| [a[0] + sa * ua[0], a[1] + sa * ua[1]])
}

/// The detections of one window's reports (indices into `reports`, sorted by time).
fn detect(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    members: &[usize],
    t: f64,
    opts: &AssociateOptions,
    min_sin2: f64,
) -> Vec<Detection> {
    let stride = members.len().div_ceil(MAX_WINDOW_REPORTS).max(1);
    let m: Vec<usize> = members.iter().copied().step_by(stride).collect();
    let mut votes: HashMap<(i64, i64), (usize, [f64; 2])> = HashMap::new();
    let cell = opts.cell_m;
    for (k, &i) in m.iter().enumerate() {
        let ri = &reports[i];
        let si = &sensors[ri.sensor];
        for &j in &m[k + 1..] {
            let rj = &reports[j];
            if rj.t - ri.t > opts.pair_dt_s {
                break;
            }
            if rj.sensor == ri.sensor {
                continue;
            }
            let sj = &sensors[rj.sensor];
            let Some(p) = cross(
                [si.x, si.y],
                ri.bearing - si.bias,
                [sj.x, sj.y],
                rj.bearing - sj.bias,
                min_sin2,
            ) else {
                continue;
            };
            let key = ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
            let e = votes.entry(key).or_insert((0, [0.0; 2]));
            e.0 += 1;
            e.1[0] += p[0];
            e.1[1] += p[1];
        }
    }
    // Peaks of the 3x3 sums, strongest first, each suppressing its 3x3 neighbourhood (two
    // targets two cells apart are still two).
    let sum3 = |c: (i64, i64), votes: &HashMap<(i64, i64), (usize, [f64; 2])>| {
        let mut n = 0;
        let mut s = [0.0; 2];
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(v) = votes.get(&(c.0 + dx, c.1 + dy)) {
                    n += v.0;
                    s[0] += v.1[0];
                    s[1] += v.1[1];
                }
            }
        }
        (n, s)
    };
    let mut peaks: Vec<((i64, i64), usize)> =
        votes.keys().map(|&c| (c, sum3(c, &votes).0)).collect();
    // The order is total (votes, then the cell), so the result does not depend on the
    // map's iteration order.
    peaks.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut out: Vec<Detection> = Vec::new();
    let mut taken: Vec<(i64, i64)> = Vec::new();
    // Ghost crossings pile up too where many lines cross at random; a target's pile is
    // of the order of the strongest one's (each target heard by a similar share of the
    // field), hence a floor relative to the strongest.
    let floor = opts
        .min_votes
        .max((RELATIVE_VOTES * peaks.first().map_or(0, |p| p.1) as f64) as usize);
    for (c, n) in peaks {
        if n < floor || out.len() >= MAX_TARGETS {
            break;
        }
        if taken
            .iter()
            .any(|t| (t.0 - c.0).abs() <= 1 && (t.1 - c.1).abs() <= 1)
        {
            continue;
        }
        let (_, s) = sum3(c, &votes);
        taken.push(c);
        out.push(Detection {
            t,
            p: [s[0] / n as f64, s[1] / n as f64],
            votes: n,
        });
    }
    out
}

/// A path being linked: its detections so far.
struct Chain {
    dets: Vec<Detection>,
}

impl Chain {
    /// The position at `t` by a straight line fitted to the last four detections (one
    /// pair's velocity is too noisy to carry a path through a crossing).
    fn predict(&self, t: f64) -> [f64; 2] {
        let last = &self.dets[self.dets.len().saturating_sub(4)..];
        let n = last.len() as f64;
        let tm = last.iter().map(|d| d.t).sum::<f64>() / n;
        let pm = [
            last.iter().map(|d| d.p[0]).sum::<f64>() / n,
            last.iter().map(|d| d.p[1]).sum::<f64>() / n,
        ];
        let stt: f64 = last.iter().map(|d| (d.t - tm).powi(2)).sum();
        if last.len() < 2 || stt <= 0.0 {
            return pm;
        }
        let v = [0, 1].map(|a| {
            last.iter()
                .map(|d| (d.t - tm) * (d.p[a] - pm[a]))
                .sum::<f64>()
                / stt
        });
        [pm[0] + v[0] * (t - tm), pm[1] + v[1] * (t - tm)]
    }
}

/// Links the windows' detections into chains (global nearest neighbour, one detection to
/// one chain, on a constant-velocity prediction).
fn link(windows: &[Vec<Detection>], opts: &AssociateOptions) -> Vec<Chain> {
    let mut open: Vec<Chain> = Vec::new();
    let mut closed: Vec<Chain> = Vec::new();
    // A chain not extended for this many windows is closed: long enough to coast through
    // a crossing, where the two targets' detections merge for tens of seconds.
    const COAST: f64 = 8.5;
    for dets in windows {
        let Some(t) = dets.first().map(|d| d.t) else {
            continue;
        };
        let (keep, done): (Vec<Chain>, Vec<Chain>) = open
            .into_iter()
            .partition(|c| t - c.dets[c.dets.len() - 1].t <= COAST * opts.window_s);
        closed.extend(done);
        open = keep;
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (ci, c) in open.iter().enumerate() {
            let dt = t - c.dets[c.dets.len() - 1].t;
            let q = c.predict(t);
            // With a velocity, what a 3 m/s^2 manoeuvre and the detections' spread allow;
            // without one, anywhere the fastest target reaches.
            let radius = if c.dets.len() >= 2 {
                3.0 * opts.cell_m + 1.5 * dt * dt
            } else {
                3.0 * opts.cell_m + opts.max_speed_m_s * dt
            };
            for (di, d) in dets.iter().enumerate() {
                let dist = (d.p[0] - q[0]).hypot(d.p[1] - q[1]);
                if dist <= radius {
                    pairs.push((dist, ci, di));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut chain_used = vec![false; open.len()];
        let mut det_used = vec![false; dets.len()];
        for (_, ci, di) in pairs {
            if !chain_used[ci] && !det_used[di] {
                chain_used[ci] = true;
                det_used[di] = true;
                open[ci].dets.push(dets[di]);
            }
        }
        for (di, d) in dets.iter().enumerate() {
            if !det_used[di] && open.len() + closed.len() < 16 * MAX_TARGETS {
                open.push(Chain { dets: vec![*d] });
            }
        }
    }
    closed.extend(open);
    closed.retain(|c| c.dets.len() >= opts.min_detections);
    closed.sort_by(|a, b| {
        b.dets
            .len()
            .cmp(&a.dets.len())
            .then(a.dets[0].t.total_cmp(&b.dets[0].t))
    });
    closed.truncate(MAX_TARGETS);
    closed
}

/// A path's prediction of a report: the residual (radians) and its variance (the
/// report's noise, the sensor's bias variance and the path's own uncertainty at that
/// range), or `None` where the report falls outside the path's time.
fn residual(
    sensors: &[TrackSensor],
    r: &TrackReport,
    path: &Path,
    opts: &TrackOptions,
) -> Option<(f64, f64)> {
    let s = &sensors[r.sensor];
    let t = r.t - s.clock;
    let (t0, t1) = path.span;
    if !(t > t0 - EXTEND_S && t - t1 < 60.0 + EXTEND_S) {
        return None;
    }
    let tau =
        super::model::emission_on(&path.spline, [s.x, s.y], t, &opts.medium, path.vmax).ok()?;
    // A path is extended straight beyond its ends (the spline's own extension) by at most
    // EXTEND_S a pass, with the uncertainty of a 1.5 m/s^2 manoeuvre: so a path the linking
    // lost for a while grows back over the gap, pass by pass.
    let past = (t0 - tau).max(tau - t1).max(0.0);
    if past > EXTEND_S {
        return None;
    }
    let (p, _) = path.spline.eval(tau);
    let d = t - tau;
    let m = &opts.medium;
    let dx = p[0] + m.wind[0] * d - s.x;
    let dy = p[1] + m.wind[1] * d - s.y;
    let rho2 = (dx * dx + dy * dy).max(1.0);
    let theta = dx.atan2(dy);
    let drift = 0.75 * past * past;
    let var = s.sigma * s.sigma + s.cov[2][2] + (path.pos_var(tau) + drift * drift) / rho2;
    Some((wrap_pi(r.bearing - s.bias - theta), var))
}

/// A tentative path as the gating sees it.
struct Path {
    spline: super::Spline,
    span: (f64, f64),
    vmax: f64,
    /// Position variance (m^2 per axis) at the output points' times, or one value for a
    /// path fitted through detections.
    var_at: Vec<(f64, f64)>,
    var_default: f64,
}

impl Path {
    fn pos_var(&self, t: f64) -> f64 {
        if self.var_at.is_empty() {
            return self.var_default;
        }
        let k = self
            .var_at
            .partition_point(|v| v.0 < t)
            .min(self.var_at.len() - 1);
        self.var_at[k].1.max(1.0)
    }

    fn of_solution(s: &TrackSolution, m: &crate::ml::Medium) -> Path {
        Path {
            span: (s.spline.t0, s.spline.t_end()),
            vmax: super::model::air_speed_bound(&s.spline, m),
            var_at: s
                .points
                .iter()
                .map(|p| (p.t, 0.5 * (p.cov_exact[0][0] + p.cov_exact[1][1])))
                .collect(),
            var_default: 100.0,
            spline: s.spline.clone(),
        }
    }
}

/// The labels of the reports against the paths; for a shared report, the two paths it
/// fits best and its weight in each (their likelihoods' shares, JPDA's association
/// probabilities between the two).
fn assign(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    paths: &[Path],
    opts: &AssociateOptions,
) -> Vec<Label> {
    let gap = 2.0 * opts.ambiguity_ratio.ln();
    reports
        .iter()
        .map(|r| {
            let mut best: Option<(f64, usize)> = None;
            let mut second: Option<(f64, usize)> = None;
            for (k, p) in paths.iter().enumerate() {
                let Some((res, var)) = residual(sensors, r, p, &opts.track) else {
                    continue;
                };
                let z2 = res * res / var;
                if z2 > opts.gate_chi2 {
                    continue;
                }
                // Likelihoods, not distances: the log-variance term counts.
                let cost = z2 + var.ln();
                if best.is_none_or(|b| cost < b.0) {
                    second = best;
                    best = Some((cost, k));
                } else if second.is_none_or(|b| cost < b.0) {
                    second = Some((cost, k));
                }
            }
            match (best, second) {
                (None, _) => Label::Clutter,
                (Some((_, k)), None) => Label::Target(k),
                (Some((b, k)), Some((c, _))) if c - b >= gap => Label::Target(k),
                (Some((b, k)), Some((c, j))) => {
                    let w = 1.0 / (1.0 + (-(c - b) / 2.0).exp());
                    Label::Shared {
                        paths: [k, j],
                        weights: [w, 1.0 - w],
                    }
                }
            }
        })
        .collect()
}

/// Whether two labellings put every report in the same place (the shares' weights aside).
fn same_labels(a: &[Label], b: &[Label]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| match (x, y) {
            (Label::Shared { paths: p, .. }, Label::Shared { paths: q, .. }) => p == q,
            _ => x == y,
        })
}

/// Associates unlabelled reports of several targets and tracks each.
pub fn associate(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    opts: &AssociateOptions,
) -> Result<Association, CoreError> {
    check(opts, reports.len())?;
    if let Some(r) = reports
        .iter()
        .find(|r| r.sensor >= sensors.len() || !r.t.is_finite() || !r.bearing.is_finite())
    {
        return Err(CoreError::InvalidOption(format!(
            "a report (t = {}) names no sensor or is not finite",
            r.t
        )));
    }
    let min_sin2 = opts.track.min_crossing_deg.to_radians().sin().powi(2);
    // Detection on reception times less the clocks, sorted.
    let rep = super::received(reports, |i| sensors[i].clock);
    let mut order: Vec<usize> = (0..rep.len()).collect();
    order.sort_by(|&a, &b| rep[a].t.total_cmp(&rep[b].t).then(a.cmp(&b)));
    let mut windows: Vec<Vec<Detection>> = Vec::new();
    let mut lo = 0;
    while lo < order.len() {
        let t_start = rep[order[lo]].t;
        let mut hi = lo;
        while hi < order.len() && rep[order[hi]].t < t_start + opts.window_s {
            hi += 1;
        }
        let centre = t_start + 0.5 * opts.window_s;
        windows.push(detect(
            sensors,
            &rep,
            &order[lo..hi],
            centre,
            opts,
            min_sin2,
        ));
        lo = hi;
    }
    let chains = link(&windows, opts);
    let h = super::KNOT_SPACING_S.max(opts.window_s * 0.5);
    let mut paths: Vec<Path> = Vec::new();
    for c in &chains {
        // The sound reached the sensors later than it left the target: the detections'
        // times are reception times, a range's delay late (about 1 km / c: 3 s).
        let pts: Vec<(f64, [f64; 2])> = c.dets.iter().map(|d| (d.t, d.p)).collect();
        let (a, b) = (pts[0].0, pts[pts.len() - 1].0);
        let t0 = a - opts.window_s - h;
        let spans = (((b - t0) + opts.window_s) / h).ceil().max(1.0) as usize;
        let Ok(sp) = super::solve::fit_points(&pts, t0, h, spans, opts.cell_m, opts.track.accel_sd)
        else {
            continue;
        };
        paths.push(Path {
            span: (sp.t0, sp.t_end()),
            vmax: super::model::air_speed_bound(&sp, &opts.track.medium),
            var_at: Vec::new(),
            var_default: (2.0 * opts.cell_m).powi(2),
            spline: sp,
        });
    }
    let weights: Vec<usize> = chains.iter().map(|c| c.dets.len()).collect();
    drop_duplicates(&mut paths, &weights, opts.cell_m);
    // The first labels go to the best path in gate: the tentative paths are too rough to
    // call a report ambiguous yet.
    let mut labels = assign(
        sensors,
        reports,
        &paths,
        &AssociateOptions {
            ambiguity_ratio: 1.0,
            ..*opts
        },
    );
    let mut tracks: Vec<TrackSolution> = Vec::new();
    let mut passes = 0;
    let mut settled = false;
    while passes < opts.max_passes {
        passes += 1;
        (paths, tracks) = fit_all(sensors, reports, &mut labels, paths.len(), opts);
        // One target found in pieces (the linking lost it at a crossing): the pieces'
        // reports go together and are fitted again.
        if let Some((weak, strong)) = same_target(&paths, &tracks, opts.cell_m) {
            let moved = |k: usize| {
                let k = if k == weak { strong } else { k };
                if k > weak { k - 1 } else { k }
            };
            for l in labels.iter_mut() {
                *l = match *l {
                    Label::Target(k) => Label::Target(moved(k)),
                    Label::Shared { paths, weights } => {
                        let p = paths.map(moved);
                        if p[0] == p[1] {
                            Label::Target(p[0])
                        } else {
                            Label::Shared { paths: p, weights }
                        }
                    }
                    Label::Clutter => Label::Clutter,
                };
            }
            paths.remove(weak);
            tracks.remove(weak);
            continue;
        }
        let keep = explained_away(sensors, reports, &paths, &tracks, opts);
        if keep.iter().any(|k| !k) {
            let mut k = keep.iter().copied();
            paths.retain(|_| k.next().unwrap_or(true));
            labels = assign(sensors, reports, &paths, opts);
            continue;
        }
        let next = assign(sensors, reports, &paths, opts);
        if same_labels(&next, &labels) {
            settled = true;
            break;
        }
        labels = next;
    }
    if !settled {
        // The passes ran out: the paths fitted on the last labels, so that the two agree.
        (_, tracks) = fit_all(sensors, reports, &mut labels, paths.len(), opts);
    }
    let count = |f: &dyn Fn(&Label) -> bool| labels.iter().filter(|l| f(l)).count();
    Ok(Association {
        assigned: count(&|l| matches!(l, Label::Target(_))),
        shared: count(&|l| matches!(l, Label::Shared { .. })),
        clutter: count(&|l| *l == Label::Clutter),
        tracks,
        labels,
        passes,
    })
}

/// Fits every path on its labelled reports; a path that cannot be fitted goes and its
/// reports become clutter (the labels renumbered to the paths kept).
fn fit_all(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    labels: &mut [Label],
    n: usize,
    opts: &AssociateOptions,
) -> (Vec<Path>, Vec<TrackSolution>) {
    let mut own: Vec<Vec<TrackReport>> = vec![Vec::new(); n];
    for (r, l) in reports.iter().zip(labels.iter()) {
        match *l {
            Label::Target(k) if k < n => own[k].push(*r),
            Label::Shared { paths, weights } => {
                for (k, w) in paths.into_iter().zip(weights) {
                    // A share under a twentieth adds nothing but the risk of a pull.
                    if k < n && w >= 0.05 {
                        own[k].push(TrackReport {
                            weight: r.weight * w,
                            ..*r
                        });
                    }
                }
            }
            _ => {}
        }
    }
    let mut renumber = vec![None; n];
    let mut paths = Vec::new();
    let mut tracks = Vec::new();
    for (k, own) in own.iter().enumerate() {
        if let Ok(sol) = track(sensors, own, &opts.track) {
            renumber[k] = Some(tracks.len());
            paths.push(Path::of_solution(&sol, &opts.track.medium));
            tracks.push(sol);
        }
    }
    let new = |k: usize| renumber.get(k).copied().flatten();
    for l in labels.iter_mut() {
        *l = match *l {
            Label::Target(k) => new(k).map_or(Label::Clutter, Label::Target),
            Label::Shared { paths, weights } => match (new(paths[0]), new(paths[1])) {
                (Some(a), Some(b)) => Label::Shared {
                    paths: [a, b],
                    weights,
                },
                (Some(a), None) | (None, Some(a)) => Label::Target(a),
                (None, None) => Label::Clutter,
            },
            Label::Clutter => Label::Clutter,
        };
    }
    (paths, tracks)
}

/// Whether two paths are within three cells of each other at three quarters of 21
/// evenly spread times of `lo..hi`.
fn run_together(a: &Path, b: &Path, lo: f64, hi: f64, cell: f64) -> bool {
    let n = 20;
    let close = (0..=n)
        .filter(|k| {
            let t = lo + (hi - lo) * *k as f64 / n as f64;
            let (p, _) = a.spline.eval(t);
            let (q, _) = b.spline.eval(t);
            (p[0] - q[0]).hypot(p[1] - q[1]) < 3.0 * cell
        })
        .count();
    close * 4 >= 3 * (n + 1)
}

/// Two fitted paths that agree (within three cells) at three quarters of their common
/// time, over at least [`MIN_COMMON_S`], are one target: the weaker (fewer reports) and
/// the stronger, or `None`.
fn same_target(paths: &[Path], tracks: &[TrackSolution], cell: f64) -> Option<(usize, usize)> {
    for i in 0..paths.len() {
        for j in i + 1..paths.len() {
            let (a, b) = (&paths[i], &paths[j]);
            let lo = a.span.0.max(b.span.0);
            let hi = a.span.1.min(b.span.1);
            if hi - lo < MIN_COMMON_S {
                continue;
            }
            if run_together(a, b, lo, hi, cell) {
                let (wi, wj) = (tracks[i].residuals.len(), tracks[j].residuals.len());
                return Some(if wi < wj { (i, j) } else { (j, i) });
            }
        }
    }
    None
}

/// A path most of whose own reports also fit another path is a ghost (the crossing of
/// two sensors' lines to two other targets, which moves as smoothly as a target but is
/// seen by those two sensors only) or a target found twice: it goes, the weakest first,
/// and its reports are gated again. Returns which were kept.
fn explained_away(
    sensors: &[TrackSensor],
    reports: &[TrackReport],
    paths: &[Path],
    tracks: &[TrackSolution],
    opts: &AssociateOptions,
) -> Vec<bool> {
    let mut keep = vec![true; paths.len()];
    let labels = assign(
        sensors,
        reports,
        paths,
        &AssociateOptions {
            ambiguity_ratio: 1.0,
            ..*opts
        },
    );
    let mut order: Vec<usize> = (0..paths.len()).collect();
    order.sort_by_key(|&k| (tracks[k].residuals.len(), k));
    for &k in &order {
        let (mut own, mut elsewhere) = (0usize, 0usize);
        for (r, l) in reports.iter().zip(&labels) {
            if *l != Label::Target(k) {
                continue;
            }
            own += 1;
            let fits_other = paths.iter().enumerate().any(|(j, p)| {
                j != k
                    && keep[j]
                    && residual(sensors, r, p, &opts.track)
                        .is_some_and(|(res, var)| res * res / var <= opts.gate_chi2)
            });
            if fits_other {
                elsewhere += 1;
            }
        }
        if own == 0 || 2 * elsewhere > own {
            keep[k] = false;
        }
    }
    keep
}

/// Two tentative paths that run within a few cells of each other over most of their
/// common time are one target found twice: the one of less weight (detections or
/// reports) goes. Returns which were kept.
fn drop_duplicates(paths: &mut Vec<Path>, weight: &[usize], cell: f64) -> Vec<bool> {
    let mut keep = vec![true; paths.len()];
    for i in 0..paths.len() {
        for j in 0..paths.len() {
            if i == j || !keep[i] || !keep[j] {
                continue;
            }
            let (a, b) = (&paths[i], &paths[j]);
            let lo = a.span.0.max(b.span.0);
            let hi = a.span.1.min(b.span.1);
            let shorter = (a.span.1 - a.span.0).min(b.span.1 - b.span.0);
            if hi - lo <= 0.5 * shorter {
                continue;
            }
            if run_together(a, b, lo, hi, cell) {
                let (wi, wj) = (weight[i], weight[j]);
                if wi < wj || (wi == wj && i > j) {
                    keep[i] = false;
                } else {
                    keep[j] = false;
                }
            }
        }
    }
    let mut k = keep.iter().copied();
    paths.retain(|_| k.next().unwrap_or(true));
    keep
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ml::Medium;

    fn opts() -> AssociateOptions {
        AssociateOptions::new(TrackOptions::new(Medium::still(340.0)))
    }

    #[test]
    fn no_reports_give_no_paths_and_bad_options_are_refused() {
        let out = associate(&[], &[], &opts()).unwrap();
        assert!(out.tracks.is_empty() && out.labels.is_empty());
        for bad in [
            AssociateOptions {
                window_s: 0.0,
                ..opts()
            },
            AssociateOptions {
                ambiguity_ratio: 0.5,
                ..opts()
            },
            AssociateOptions {
                gate_chi2: f64::NAN,
                ..opts()
            },
            AssociateOptions {
                min_detections: 1,
                ..opts()
            },
        ] {
            assert!(matches!(
                associate(&[], &[], &bad),
                Err(CoreError::InvalidOption(_))
            ));
        }
        let s = TrackSensor {
            x: 0.0,
            y: 0.0,
            bias: 0.0,
            sigma: 0.01,
            cov: [[0.0; 3]; 3],
            clock: 0.0,
        };
        let r = TrackReport::new(1, 0.0, 0.0);
        assert!(
            associate(&[s], &[r], &opts()).is_err(),
            "a report of no sensor"
        );
    }

    /// Two lines cross where they should, and not behind a sensor or at a grazing angle.
    #[test]
    fn lines_cross_in_front_of_both_sensors() {
        let min = 15f64.to_radians().sin().powi(2);
        let p = cross(
            [0.0, 0.0],
            45f64.to_radians(),
            [100.0, 0.0],
            -45f64.to_radians(),
            min,
        )
        .unwrap();
        assert!(
            (p[0] - 50.0).abs() < 1e-9 && (p[1] - 50.0).abs() < 1e-9,
            "{p:?}"
        );
        // Behind: the same lines turned round.
        assert!(
            cross(
                [0.0, 0.0],
                225f64.to_radians(),
                [100.0, 0.0],
                135f64.to_radians(),
                min
            )
            .is_none()
        );
        // Nearly parallel.
        assert!(cross([0.0, 0.0], 0.0, [100.0, 0.0], 0.05, min).is_none());
    }

    /// The passes settle when every report stays where it went; a shared report's weights
    /// move with the paths and do not count.
    #[test]
    fn same_labels_ignores_the_shares_weights() {
        let a = [Label::Shared {
            paths: [0, 1],
            weights: [0.5, 0.5],
        }];
        let b = [Label::Shared {
            paths: [0, 1],
            weights: [0.6, 0.4],
        }];
        let c = [Label::Shared {
            paths: [1, 0],
            weights: [0.5, 0.5],
        }];
        assert!(same_labels(&a, &b));
        assert!(!same_labels(&a, &c));
        assert!(!same_labels(&a, &[Label::Clutter]));
    }
}
