//! The 1975 SPL subroutine with ENTER, SHIFT and TXY (report chapters 3-4, appendix B).
//!
//! When SPL updates its answer. The bias mean and the position are recomputed at the end
//! of every chain (every starting report NFIRST), not once per pass. The listing's lines
//! 00068-00077 (`IF (WI .EQ. 0.0 .OR. KFLAG .EQ. 1) GO TO 465`, `ALROT(NS)=BSI/WI`,
//! `IFLAG=1`, `465 DENOM=...`, `X0(NS)=...`, `Y0(NS)=...`, `JFLAG=1`) stand before
//! `470 CONTINUE`, `480 CONTINUE` and `490 CONTINUE` (the ends of the NFIRST, NT and NP
//! loops), under the comment "WE HAVE NOW FINISHED ONE LOOP THROUGH THE ARRAYS. CONTROL WILL
//! BE HERE ABOUT INC(NT) TIMES FOR EACH TARGET AND FOR EACH PASS AND FOR EACH SENSOR". The
//! sums and BSI/WI are reset only at the start of a pass (lines 00013-00019, "EACH PASS
//! STARTS WITH FRESH SUMS"), so each update uses everything the pass has summed so far, and
//! later chains of a pass use the bias and position of the earlier ones: with the bias
//! estimated, the first chain of the first pass only estimates the bias, and the second
//! already enters its lines. [`Update::PerPass`] keeps the other reading (one update after
//! the target loop), which the comment at line 00013, "BUT USES THE CALCULATIONS FROM THE
//! PREVIOUS PASS", might suggest; it is a named option for comparison, never the default.
//!
//! What the scan lost, and how it is reconstructed here (each piece pinned by a test):
//! - SPL lines 20-35 and 48-67 (the chain walk and the bias formula) are rebuilt from
//!   chapter 3, the surviving comments and the variable cross-reference: for each target,
//!   `INC = 1 + NREP / M`; for each start `1..=INC` the chain start, start+INC, ... is walked;
//!   every report of a chain goes through ENTER once; each consecutive triplet of the chain
//!   gives one bias value; a zero first angle difference at a chain's start raises that
//!   target's INC by one and restarts SPL from its first pass (`GO TO 401`).
//! - A chain of fewer than two reports still reaches the update (the listing's update
//!   stands at the end of the NFIRST loop, and nothing survives that would skip it).
//! - A triplet's bias enters eq. 8 with weight `W2`, the ENTER-adjusted weight of its
//!   middle report ([`TripletWeight::Middle`]). The cross-reference puts W2 on line 00056
//!   (`BSI`, twice, with `BS`: the bias sum) and on line 00057 (`WI`, twice: the weight sum),
//!   and W3 on 00056 only; `ALROT = BSI / WI` (line 00070) is the weighted mean of eq. 8 only
//!   if one weight enters both sums, and the weight sum names W2 alone. Read with `W2 * W3`
//!   in both sums ([`TripletWeight::LastTwo`], the reading before), Table 1's bias-calculated
//!   cells of the dZ, dV and dTEMP runs lean 3-10% from the print at DR500 and DR1000 (143
//!   of the 180 one-target cells to the printed digit); with W2, 162 (`senloc paper
//!   table1`). The chain then shifts (1 <- 2, 2 <- 3), so triplets are consecutive even when
//!   one is skipped.
//! - Eq. 9 as printed takes a square root inside the sum, which is undefined for values
//!   below the mean; we read it as the weighted standard deviation
//!   `sqrt(sum W B^2 / sum W - BIAS^2)`, with the values wrapped about the previous bias,
//!   over the last pass's triplets (the listing keeps no sum of squares: it is ours).
//! - On a sampled track, the report's course, speed and track line (ALA, VA, AT/BT/CT) are
//!   the target's local ones at each report; on a leg they are the leg's, as in the listing.
//! - FORTRAN's `DENOM .EQ. 0` test becomes a relative conditioning test, so nearly parallel
//!   bearing lines are reported instead of giving a wild point.

use crate::angle::{wrap_around, wrap_pi};
pub use crate::bias::BiasMode;
use crate::error::{CoreError, Degeneracy};
use crate::report::SensorData;
use crate::sound::{sound_lag_angle, speed_of_sound};
use crate::track::Trajectory;
use std::f64::consts::PI;

use super::triplet::triplet_bias;

/// When SPL recomputes the bias mean and the position (see the module comment).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Update {
    /// At the end of every chain, as the listing's lines 00068-00077 stand (the default).
    #[default]
    PerChain,
    /// Once per pass, after all targets' chains: not the listing; kept for comparison.
    PerPass,
}

/// The weight a triplet's bias enters eq. 8 with (see the module comment).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TripletWeight {
    /// `W2`, the ENTER-adjusted weight of the triplet's middle report: the listing's
    /// reading (the default).
    #[default]
    Middle,
    /// `W2 * W3`, the product of its last two reports' weights: the reading before, kept for
    /// comparison, never the default.
    LastTwo,
}

/// SPL's options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassicOptions {
    pub bias: BiasMode,
    /// NPASS: passes over the reports; each uses the previous pass's bias and position.
    pub passes: usize,
    /// M, the increment factor: chains step by `1 + NREP / M` reports.
    pub increment: usize,
    /// Speed of sound (m/s) the locator assumes; `f64::INFINITY` for no delay.
    pub sound_speed: f64,
    /// When the bias and position are updated: per chain, as the listing does.
    pub update: Update,
    /// The weight of each triplet's bias in the mean: `W2`, as the listing does.
    pub triplet_weight: TripletWeight,
}

impl Default for ClassicOptions {
    fn default() -> Self {
        ClassicOptions {
            bias: BiasMode::Estimate,
            passes: 5,
            // The listing's example (NREP = 50 gives INC = 13) implies M = 4.
            increment: 4,
            sound_speed: speed_of_sound(15.0),
            update: Update::PerChain,
            triplet_weight: TripletWeight::Middle,
        }
    }
}

impl ClassicOptions {
    /// Checks the options before any sensor is solved, so that a bad option is one error,
    /// not one per sensor.
    pub fn validate(&self) -> Result<(), CoreError> {
        let estimating = matches!(self.bias, BiasMode::Estimate);
        if self.increment == 0 {
            return Err(CoreError::InvalidOption(
                "the increment factor M must be at least 1".into(),
            ));
        }
        if self.passes > 1000 {
            return Err(CoreError::InvalidOption(format!(
                "{} passes: SPL converges in a handful; at most 1000",
                self.passes
            )));
        }
        if self.passes == 0 || (estimating && self.passes < 2) {
            return Err(CoreError::InvalidOption(format!(
                "{} pass(es): SPL needs at least {} (with the bias estimated, the first pass \
                 enters its lines before the bias is known and, updating once per pass, places \
                 nothing)",
                self.passes,
                if estimating { 2 } else { 1 }
            )));
        }
        if self.sound_speed.is_nan() || self.sound_speed <= 0.0 {
            return Err(CoreError::InvalidOption(format!(
                "speed of sound {} m/s must be positive",
                self.sound_speed
            )));
        }
        Ok(())
    }
}

/// What SPL found for one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassicSolution {
    pub x: f64,
    pub y: f64,
    /// Bias (radians, in (-pi, pi]): estimated, or the one given.
    pub bias: f64,
    pub bias_estimated: bool,
    /// Weighted spread of the triplet biases (eq. 9), radians; `None` with the bias given.
    pub bias_spread: Option<f64>,
    /// Triplets that gave a bias value in the last pass.
    pub n_triplets: usize,
    /// Position after each pass (the last is `(x, y)`), for a look at whether SPL's
    /// iteration settles; `NaN` where a pass had no position yet.
    pub pass_positions: Vec<(f64, f64)>,
    /// The increment INC used for each target pass, in order (the listing's INCSAVE).
    pub increments: Vec<usize>,
    /// Times SPL restarted because a chain began with a zero angle difference.
    pub restarts: usize,
    pub n_reports: usize,
}

/// Where the target was at a report, as the locator is told (TXY and the leg parameters).
#[derive(Debug, Clone, Copy)]
struct Point {
    alpha: f64,
    w: f64,
    x: f64,
    y: f64,
    z: f64,
    course: f64,
    speed: f64,
}

/// The normal-equation sums of eq. 30-31.
#[derive(Debug, Default, Clone, Copy)]
struct Sums {
    aa: f64,
    bb: f64,
    ab: f64,
    ac: f64,
    bc: f64,
    n: usize,
}

impl Sums {
    /// Solves the normal equations; `None` when the lines fix no point.
    fn solve(&self) -> Result<(f64, f64), f64> {
        let d = self.aa * self.bb - self.ab * self.ab;
        let tr = self.aa + self.bb;
        // 4 D / tr^2 is the product of the eigenvalues over their mean squared, in [0, 1].
        let cond = if tr > 0.0 { 4.0 * d / (tr * tr) } else { 0.0 };
        if self.n < 2 || cond.is_nan() || cond <= 1e-12 {
            return Err(cond.max(0.0));
        }
        Ok((
            (self.bc * self.ab - self.ac * self.bb) / d,
            (self.ac * self.ab - self.bc * self.aa) / d,
        ))
    }
}

/// SPL's state carried from pass to pass.
struct State {
    estimating: bool,
    iflag: bool,
    jflag: bool,
    alrot: f64,
    x0: f64,
    y0: f64,
    c: f64,
    triplet_weight: TripletWeight,
}

/// ENTER: corrects one report for the speed of sound, enters its line into the sums and
/// returns the corrected bearing (bias kept) and the adjusted weight.
fn enter(p: &Point, st: &State, sums: &mut Sums) -> (f64, f64) {
    let mut w = p.w;
    if !st.iflag && st.estimating {
        return (p.alpha, w);
    }
    let beta = PI + p.course - (p.alpha - st.alrot);
    let mut ratio = if p.speed > 0.0 {
        st.c / p.speed
    } else {
        f64::INFINITY
    };
    let mut r = 10000.0;
    if st.jflag {
        // Distance from the sensor to the track line through the report's point (XP, YP
        // of eq. 23-24 need only this distance).
        let (dx, dy) = (st.x0 - p.x, st.y0 - p.y);
        let dist = (dx * p.course.cos() - dy * p.course.sin()).abs();
        r = dist / beta.sin().abs();
        ratio = ratio * r / (p.z * p.z + r * r).sqrt();
        if r.is_nan() || r > 5000.0 {
            r = 5000.0;
        }
        w = 1000.0 * w * (-(r / 1000.0).powi(2)).exp();
    }
    let theta = if ratio.is_nan() {
        0.0
    } else {
        sound_lag_angle(beta, ratio)
    };
    let calpha = (p.alpha - st.alrot) - theta;
    let (a, b) = (calpha.cos(), -calpha.sin());
    let c = -(a * p.x + b * p.y);
    let den = (a * a + b * b) * r * r;
    sums.aa += w * a * a / den;
    sums.bb += w * b * b / den;
    sums.ab += w * a * b / den;
    sums.ac += w * a * c / den;
    sums.bc += w * b * c / den;
    sums.n += 1;
    (p.alpha - theta, w)
}

/// The weighted sums of the triplet biases of eq. 8-9 (BSI, WI and our sum of squares).
#[derive(Debug, Default, Clone, Copy)]
struct BiasSums {
    b: f64,
    b2: f64,
    w: f64,
    n: usize,
}

/// Walks one chain (`start`, `start + n`, ...): every report through ENTER, and with the
/// bias estimated each consecutive triplet's bias into `acc`. Returns `true` when the chain
/// begins with a zero angle difference and SPL must restart with a larger increment.
fn walk_chain(
    pts: &[Point],
    start: usize,
    n: usize,
    st: &State,
    sums: &mut Sums,
    acc: &mut BiasSums,
) -> bool {
    let mut chain = (start..pts.len()).step_by(n).map(|k| &pts[k]);
    let Some(p1) = chain.next() else {
        return false;
    };
    let (mut a1, _) = enter(p1, st, sums);
    let Some(p2) = chain.next() else {
        return false;
    };
    let (mut a2, mut w2) = enter(p2, st, sums);
    if st.estimating && wrap_pi(a1 - a2) == 0.0 && n + 1 < pts.len() {
        return true;
    }
    let (mut p1, mut p2) = (p1, p2);
    for p3 in chain {
        let (a3, w3) = enter(p3, st, sums);
        if st.estimating {
            let d12 = (p2.x - p1.x).hypot(p2.y - p1.y);
            let d23 = (p3.x - p2.x).hypot(p3.y - p2.y);
            let course = (p3.x - p1.x).atan2(p3.y - p1.y);
            if let Some(bs) = triplet_bias(a1, a2, a3, course, d12, d23) {
                let bs = wrap_around(bs, st.alrot);
                let w = match st.triplet_weight {
                    TripletWeight::Middle => w2,
                    TripletWeight::LastTwo => w2 * w3,
                };
                acc.b += w * bs;
                acc.b2 += w * bs * bs;
                acc.w += w;
                acc.n += 1;
            }
        }
        (a1, p1) = (a2, p2);
        (a2, w2, p2) = (a3, w3, p3);
    }
    false
}

/// The listing's lines 00068-00077: the bias mean (with the bias estimated and a triplet
/// summed) and the position (where the sums fix a point) from what the pass summed so far.
fn update(st: &mut State, sums: &Sums, acc: &BiasSums, last_cond: &mut f64) {
    if st.estimating && acc.w > 0.0 {
        st.alrot = acc.b / acc.w;
        st.iflag = true;
    }
    match sums.solve() {
        Ok((x, y)) => {
            st.x0 = x;
            st.y0 = y;
            st.jflag = true;
        }
        Err(cond) => *last_cond = cond,
    }
}

/// Runs the 1975 Sensor Position Locator on one sensor's reports.
///
/// # Examples
///
/// ```
/// use senloc_core::angle::bearing;
/// use senloc_core::propagation::emission_time;
/// use senloc_core::{Leg, Observation, SensorData, TargetPass, Track, Trajectory};
///
/// // A target flying east at 50 m/s, 200 m up; a sensor 500 m north of its track,
/// // rotated 3 degrees; sound at 340.5 m/s.
/// let c = 340.5;
/// let track = Track::Leg(Leg { course: 90f64.to_radians(), speed: 50.0,
///     x_ref: 0.0, y_ref: 0.0, t_ref: 0.0, z: 200.0 });
/// let (sx, sy, bias) = (2500.0, 500.0, 3f64.to_radians());
/// let reports: Vec<Observation> = (0..100)
///     .map(|k| {
///         let t = k as f64;
///         let tau = emission_time(&track, [sx, sy, 0.0], t, c).unwrap();
///         let p = track.position(tau);
///         Observation::new(t, bearing(sx, sy, p[0], p[1]) + bias)
///     })
///     .collect();
/// let data = SensorData {
///     sensor: "DR500",
///     passes: vec![TargetPass { target: "T1", track: &track, reports: reports.into() }],
/// };
/// use senloc_core::classic::{ClassicOptions, locate_classic};
/// let sol = locate_classic(&data, &ClassicOptions { sound_speed: c, ..ClassicOptions::default() })
///     .unwrap();
/// // Exact reports: the 1975 method, with its lag-angle correction, lands within a metre.
/// assert!((sol.x - sx).hypot(sol.y - sy) < 1.0, "{} {}", sol.x, sol.y);
/// ```
pub fn locate_classic(
    data: &SensorData<'_>,
    opts: &ClassicOptions,
) -> Result<ClassicSolution, CoreError> {
    let estimating = matches!(opts.bias, BiasMode::Estimate);
    opts.validate()?;

    let passes: Vec<Vec<Point>> = data
        .passes
        .iter()
        .map(|tp| {
            tp.reports
                .iter()
                .map(|o| {
                    let [x, y, z] = tp.track.position(o.time);
                    let [vx, vy, _] = tp.track.velocity(o.time);
                    Point {
                        alpha: o.bearing,
                        w: o.weight,
                        x,
                        y,
                        z,
                        course: vx.atan2(vy),
                        speed: vx.hypot(vy),
                    }
                })
                .collect()
        })
        .collect();
    check_geometry(&passes, estimating)?;

    let mut inc: Vec<usize> = passes
        .iter()
        .map(|p| 1 + p.len() / opts.increment)
        .collect();
    let mut st = State {
        estimating,
        iflag: false,
        jflag: false,
        alrot: match opts.bias {
            BiasMode::Given(b) => b,
            BiasMode::Estimate => 0.0,
        },
        x0: 0.0,
        y0: 0.0,
        c: opts.sound_speed,
        triplet_weight: opts.triplet_weight,
    };
    let mut restarts = 0;
    let mut spread = None;
    let mut n_triplets = 0;
    let mut last_cond = 0.0;
    let mut pass_positions = Vec::with_capacity(opts.passes);
    let per_chain = opts.update == Update::PerChain;

    'restart: loop {
        st.iflag = false;
        st.jflag = false;
        pass_positions.clear();
        for _pass in 0..opts.passes {
            let mut sums = Sums::default();
            let mut acc = BiasSums::default();
            for (nt, pts) in passes.iter().enumerate() {
                let n = inc[nt];
                for start in 0..n.min(pts.len()) {
                    if walk_chain(pts, start, n, &st, &mut sums, &mut acc) {
                        inc[nt] += 1;
                        restarts += 1;
                        continue 'restart;
                    }
                    if per_chain {
                        update(&mut st, &sums, &acc, &mut last_cond);
                    }
                }
            }
            if !per_chain {
                update(&mut st, &sums, &acc, &mut last_cond);
            }
            if estimating && acc.w > 0.0 {
                let mean = acc.b / acc.w;
                spread = Some((acc.b2 / acc.w - mean * mean).max(0.0).sqrt());
            }
            n_triplets = acc.n;
            pass_positions.push(if st.jflag {
                (st.x0, st.y0)
            } else {
                (f64::NAN, f64::NAN)
            });
        }
        break;
    }

    if estimating && !st.iflag {
        return Err(Degeneracy::NoBiasTriplet {
            why: "no triplet of reports had its bearings turning one way with the target \
                  moving between them"
                .into(),
        }
        .into());
    }
    if !st.jflag {
        return Err(Degeneracy::ParallelLines { cond: last_cond }.into());
    }
    Ok(ClassicSolution {
        x: st.x0,
        y: st.y0,
        bias: wrap_pi(st.alrot),
        bias_estimated: estimating,
        bias_spread: if estimating { spread } else { None },
        n_triplets,
        pass_positions,
        increments: inc,
        restarts,
        n_reports: data.n_reports(),
    })
}

/// The shared checks, plus SPL's own: the triplet bias needs three reports of one target.
fn check_geometry(passes: &[Vec<Point>], estimating: bool) -> Result<(), Degeneracy> {
    let all: Vec<&Point> = passes.iter().flatten().collect();
    let points: Vec<[f64; 2]> = all.iter().map(|p| [p.x, p.y]).collect();
    let bearings: Vec<f64> = all.iter().map(|p| p.alpha).collect();
    let extra: &[&str] = if estimating { &["the bias"] } else { &[] };
    crate::report::check_geometry(&points, &bearings, extra)?;
    if estimating && passes.iter().all(|p| p.len() < 3) {
        return Err(Degeneracy::TooFewReports {
            have: passes.iter().map(Vec::len).max().unwrap_or(0),
            need: 3,
            why: "the triplet bias needs three reports of one target".into(),
        });
    }
    Ok(())
}
