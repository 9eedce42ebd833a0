//! The 1975 report's sensor-field simulator: PROGRAM SIMULATE's time loop and SUBROUTINE
//! SENCHK, turning a [`Scenario`] into sensor reports and the inputs handed to SPL.
//!
//! For each target in turn, time runs from 0 in steps of DELTA; at each step every sensor
//! is asked (SENCHK) whether it reports the sound that leaves the target *now*. A target's
//! simulation ends at the first step after which every sensor has it out of range. A sensor
//! that reported less than FREQ(1) seconds ago is not even looked at, so its in-range flag
//! keeps its last value, exactly as in the listing.
//!
//! Randomness: one ChaCha8 stream per (sensor, target), so every report is the same for a
//! seed whatever the number of threads. Targets are independent (each resets the sensors'
//! last-report state) and run in parallel; the time loop of one target is sequential
//! because the termination rule couples its sensors.
//!
//! Bounds: the listing's loop runs until every sensor has the target out of range, which
//! a target that never leaves (or leaves after 10^9 steps) never gives, and its cost is
//! steps x sensors. [`plan`] bounds both from the geometry before anything runs (each
//! sensor hears a straight leg over one interval of time) and refuses a scenario past
//! [`MAX_STEPS`], [`MAX_LOOKS`] or [`MAX_REPORTS`], naming the keys to change; each
//! target's loop then stops at its planned steps. Memory grows with the reports and the
//! sensors, not with sensors x targets: each target's reports are kept as a list, then
//! grouped by sensor with a counting sort.

use crate::error::SimError;
use crate::scenario::{BiasSpec, Scenario};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use senloc_core::angle::{bearing, wrap_2pi};
use senloc_core::classic::{BiasMode, ClassicOptions, ClassicSolution, locate_classic};
use senloc_core::sound::speed_of_sound;
use senloc_core::{
    CoreError, Leg, Observation, SampledTrack, SensorData, TargetPass, Track, TrackSample,
    Trajectory,
};
use std::collections::HashMap;
use std::f64::consts::TAU;

/// Time steps of all targets together that a simulation may take (each step looks at every
/// sensor). The listing's loop has no guard: a target that never leaves every sensor's
/// range would run it forever. The same cap bounds the sampled tracks handed to the locator
/// (about two samples a step at most, 56 bytes each).
pub const MAX_STEPS: u64 = 10_000_000;

/// Sensor looks (SENCHK calls: time steps x sensors, summed over the targets) that a
/// simulation may take: about a minute of one core at the most (a look costs some 30 ns),
/// and room for 10^5 sensors over a 10^4-step pass.
pub const MAX_LOOKS: u64 = 2_000_000_000;

/// Reports a simulation may give in all (each about 130 bytes in memory, twice that in
/// the CLI while it writes them).
pub const MAX_REPORTS: u64 = 10_000_000;

/// SIMULATE's "time of last report" before any report (TLR = -50 s): with FREQ(1) below
/// 50 s a sensor may report at its first look.
pub(crate) const TLR_START: f64 = -50.0;

/// One report as the sensor gave it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimReport {
    pub sensor: String,
    pub target: String,
    /// Reception time (s).
    pub time: f64,
    /// Reported (binned) bearing, degrees in [0, 360).
    pub bearing_deg: f64,
    pub weight: f64,
    /// The sensor's S/N at emission (eq. 36), with the scenario's `noise.write_snr`.
    pub snr: Option<f64>,
}

/// Where a sensor really is, and its real bias.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub sensor: String,
    pub x: f64,
    pub y: f64,
    pub bias_deg: f64,
}

/// How the locator treats each sensor's bias.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LocatorBias {
    /// KFLAG = 0: estimate it.
    Estimate,
    /// KFLAG = 1: give it the sensor's true bias plus this offset (radians), the listing's
    /// `ALROT = RALROT + BIAS`.
    TruthPlus(f64),
}

/// What the locator is told besides the reports and tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocatorInputs {
    /// The temperature the locator is told (real + input error), Celsius.
    pub temperature_c: f64,
    /// `speed_of_sound(temperature_c)`, m/s.
    pub sound_speed: f64,
    pub bias: LocatorBias,
    pub passes: usize,
    pub increment: usize,
}

impl LocatorInputs {
    /// The bias mode for a sensor whose true bias is `truth_bias_rad`.
    pub fn bias_for(&self, truth_bias_rad: f64) -> BiasMode {
        match self.bias {
            LocatorBias::Estimate => BiasMode::Estimate,
            LocatorBias::TruthPlus(off) => BiasMode::Given(truth_bias_rad + off),
        }
    }

    /// SPL's options for a sensor whose true bias is `truth_bias_rad`.
    pub fn options_for(&self, truth_bias_rad: f64) -> ClassicOptions {
        ClassicOptions {
            bias: self.bias_for(truth_bias_rad),
            passes: self.passes,
            increment: self.increment,
            sound_speed: self.sound_speed,
            ..ClassicOptions::default()
        }
    }
}

/// Everything a simulation produces.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// By sensor (scenario order), then target (scenario order), then time.
    pub reports: Vec<SimReport>,
    /// The *inputed* track of each target, in scenario order, as the locator is told it.
    pub tracks: Vec<(String, SampledTrack)>,
    /// The real sensors, in scenario order.
    pub truth: Vec<Truth>,
    pub locator: LocatorInputs,
    /// SENCHK calls made (time steps x sensors, summed over the targets): the work done,
    /// never more than [`Plan::looks`].
    pub looks: u64,
}

impl Simulation {
    /// One sensor's reports of one target, in time order, in radians. One pass over the
    /// reports; for every sensor at once use [`Simulation::all_sensor_data`].
    pub fn observations(&self, sensor: &str, target: &str) -> Vec<Observation> {
        self.reports
            .iter()
            .filter(|r| r.sensor == sensor && r.target == target)
            .map(observation)
            .collect()
    }

    /// The tracks as [`Track`]s, for [`Simulation::sensor_data`].
    pub fn locator_tracks(&self) -> Vec<(String, Track)> {
        self.tracks
            .iter()
            .map(|(id, t)| (id.clone(), Track::Sampled(t.clone())))
            .collect()
    }

    /// A sensor's reports grouped by target, with the tracks in `tracks` (from
    /// [`Simulation::locator_tracks`]); targets the sensor never reported are left out.
    /// One pass over the reports; for every sensor at once use
    /// [`Simulation::all_sensor_data`], which makes one pass in all, not one a sensor.
    pub fn sensor_data<'a>(
        &self,
        sensor: &'a str,
        tracks: &'a [(String, Track)],
    ) -> SensorData<'a> {
        let mine = self.reports.iter().filter(|r| r.sensor == sensor);
        SensorData {
            sensor,
            passes: group_passes(mine, tracks, &track_index(tracks)),
        }
    }

    /// Every sensor's [`SensorData`], in the order of [`Simulation::truth`], in one pass
    /// over the reports.
    pub fn all_sensor_data<'a>(&'a self, tracks: &'a [(String, Track)]) -> Vec<SensorData<'a>> {
        let index = track_index(tracks);
        let sensor_index: HashMap<&str, usize> = self
            .truth
            .iter()
            .enumerate()
            .map(|(i, t)| (t.sensor.as_str(), i))
            .collect();
        let mut mine: Vec<Vec<&SimReport>> = vec![Vec::new(); self.truth.len()];
        for r in &self.reports {
            if let Some(&i) = sensor_index.get(r.sensor.as_str()) {
                mine[i].push(r);
            }
        }
        self.truth
            .iter()
            .zip(mine)
            .map(|(t, mine)| SensorData {
                sensor: t.sensor.as_str(),
                passes: group_passes(mine.into_iter(), tracks, &index),
            })
            .collect()
    }

    /// Runs the 1975 SPL on every sensor with the options the scenario suggests (the bias,
    /// when given, from each sensor's truth): the listing's `CALL SPL(NS)` loop.
    pub fn locate_classic_each(&self) -> Vec<(String, Result<ClassicSolution, CoreError>)> {
        let tracks = self.locator_tracks();
        let data = self.all_sensor_data(&tracks);
        self.truth
            .par_iter()
            .zip(data)
            .map(|(t, data)| {
                let opts = self.locator.options_for(t.bias_deg.to_radians());
                (t.sensor.clone(), locate_classic(&data, &opts))
            })
            .collect()
    }
}

fn observation(r: &SimReport) -> Observation {
    Observation::from_parts(r.time, r.bearing_deg.to_radians(), r.weight, None, r.snr)
}

/// One sensor's reports as passes over `tracks`, in the order of the tracks, each pass's
/// reports in the order given; targets without reports (or without a track) are left out.
fn group_passes<'r, 'a>(
    reports: impl Iterator<Item = &'r SimReport>,
    tracks: &'a [(String, Track)],
    index: &HashMap<&str, usize>,
) -> Vec<TargetPass<'a>> {
    // (track index, pass), found by the track index: a target's reports come together in
    // a simulation, but nothing here depends on it.
    let mut passes: Vec<(usize, TargetPass<'a>)> = Vec::new();
    let mut at: HashMap<usize, usize> = HashMap::new();
    for r in reports {
        let Some(&ti) = index.get(r.target.as_str()) else {
            continue;
        };
        let k = *at.entry(ti).or_insert_with(|| {
            let (id, track) = &tracks[ti];
            passes.push((
                ti,
                TargetPass {
                    target: id.as_str(),
                    track,
                    reports: Vec::new().into(),
                },
            ));
            passes.len() - 1
        });
        passes[k].1.reports.to_mut().push(observation(r));
    }
    passes.sort_by_key(|(ti, _)| *ti);
    passes.into_iter().map(|(_, p)| p).collect()
}

/// Each track's place in `tracks`, by target id.
fn track_index(tracks: &[(String, Track)]) -> HashMap<&str, usize> {
    tracks
        .iter()
        .enumerate()
        .map(|(i, (id, _))| (id.as_str(), i))
        .collect()
}

/// The real legs of the targets (SIMULATE's RALA, RXA, RYA, RZA, RTA, RVA).
pub fn real_legs(scenario: &Scenario) -> Vec<(String, Leg)> {
    scenario
        .targets
        .iter()
        .map(|t| {
            (
                t.id.clone(),
                Leg {
                    course: t.course_deg.to_radians(),
                    speed: t.speed,
                    x_ref: t.x,
                    y_ref: t.y,
                    t_ref: t.t_ref,
                    z: t.z,
                },
            )
        })
        .collect()
}

/// The legs the locator is told (SIMULATE lines 19-24: real + input error, TA = RTA).
pub fn input_legs(scenario: &Scenario) -> Vec<(String, Leg)> {
    let e = &scenario.input_error;
    real_legs(scenario)
        .into_iter()
        .map(|(id, l)| {
            (
                id,
                Leg {
                    course: l.course + e.course_deg.to_radians(),
                    speed: l.speed + e.speed,
                    x_ref: l.x_ref + e.x,
                    y_ref: l.y_ref + e.y,
                    z: l.z + e.z,
                    t_ref: l.t_ref,
                },
            )
        })
        .collect()
}

/// The locator inputs a scenario implies.
pub fn locator_inputs(scenario: &Scenario) -> LocatorInputs {
    let temperature_c = scenario.field.temperature_c + scenario.input_error.temperature_c;
    LocatorInputs {
        temperature_c,
        sound_speed: speed_of_sound(temperature_c),
        bias: match scenario.locate.bias {
            BiasSpec::Estimate => LocatorBias::Estimate,
            BiasSpec::OffsetDeg(b) => LocatorBias::TruthPlus(b.to_radians()),
        },
        passes: scenario.locate.passes,
        increment: scenario.locate.increment,
    }
}

/// A sensor's state during one target's pass (SIMULATE's TLR, ALR, MFLAG and the NREP
/// count), with its random stream.
pub(crate) struct SensorState {
    x: f64,
    y: f64,
    bias: f64,
    /// The bias from a time on (s, rad), where the sensor was bumped.
    bump: Option<(f64, f64)>,
    /// The bias's harmonics of the bearing (`[k, c, s]`, degrees).
    harmonics: Vec<[f64; 3]>,
    tlr: f64,
    alr: f64,
    in_range: bool,
    rng: ChaCha8Rng,
    n_reports: usize,
}

impl SensorState {
    /// A sensor before a target's pass: nothing reported yet.
    pub(crate) fn new(s: &crate::scenario::SensorSpec, rng: ChaCha8Rng) -> Self {
        SensorState {
            x: s.x,
            y: s.y,
            bias: s.bias_deg.to_radians(),
            bump: s.bump.map(|b| (b.at_s, b.bias_deg.to_radians())),
            harmonics: s.harmonics.clone(),
            tlr: TLR_START,
            alr: 0.0,
            // MFLAG = 0 as SIMULATE sets it: a sensor not looked at yet (only when
            // FREQ(1) exceeds 50 s) keeps the loop going.
            in_range: true,
            rng,
            n_reports: 0,
        }
    }
}

/// One report as SENCHK gives it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RawReport {
    /// The sensor's place in the scenario.
    pub(crate) sensor: usize,
    /// Reception time (s).
    pub(crate) time: f64,
    /// Degrees in [0, 360).
    pub(crate) bearing_deg: f64,
    pub(crate) snr: Option<f64>,
}

/// The constants SENCHK reads from COMMON.
pub(crate) struct Check {
    pub(crate) freq_change: f64,
    pub(crate) freq_same: f64,
    pub(crate) range: f64,
    pub(crate) bins: f64,
    pub(crate) c_real: f64,
    pub(crate) mean: f64,
    pub(crate) k: f64,
    pub(crate) sn_cpa: f64,
    pub(crate) max_reports: usize,
    pub(crate) write_snr: bool,
    /// A constant sigma (radians) in place of the range model (routes only).
    pub(crate) constant_sigma: Option<f64>,
}

/// SUBROUTINE SENCHK for sensor `si` at emission time `tau`; a report is pushed to `out`.
pub(crate) fn senchk<T: Trajectory + ?Sized>(
    s: &mut SensorState,
    si: usize,
    leg: &T,
    tau: f64,
    ck: &Check,
    out: &mut Vec<RawReport>,
) {
    if tau - s.tlr < ck.freq_change {
        return;
    }
    let [px, py, pz] = leg.position(tau);
    // The listing's `PI/2 - ATAN(dy/dx)` (+ PI when dx < 0) is this bearing in [0, 2 pi)
    // except exactly at dx = 0, where FORTRAN would divide by zero.
    let raltau = wrap_2pi(bearing(s.x, s.y, px, py));
    let d = ((px - s.x).powi(2) + (py - s.y).powi(2) + pz * pz).sqrt();
    if d >= ck.range {
        s.in_range = false;
        return;
    }
    s.in_range = true;
    let time = tau + d / ck.c_real;
    let sigma = ck
        .constant_sigma
        .unwrap_or_else(|| ck.k / (ck.sn_cpa / (d + 1.0)).sqrt());
    // One normal per candidate report, drawn where the listing calls NORMAL: after the
    // FREQ(1) and range tests, before the FREQ(2) and report-count tests, so a candidate
    // that is then dropped still uses up its draw.
    let n: f64 = StandardNormal.sample(&mut s.rng);
    let bias = match s.bump {
        Some((at, b)) if time >= at => b,
        _ => s.bias,
    };
    let bias = bias + crate::scenario::harmonic_deg(&s.harmonics, raltau).to_radians();
    let altau = raltau + bias + ck.mean + sigma * n;
    // FORTRAN IFIX truncates toward zero, so a negative bearing rounds towards zero from
    // half a bin below; `trunc` keeps that quirk.
    let bin = (ck.bins * altau / TAU + 0.5).trunc();
    let altau = (TAU / ck.bins) * bin;
    if tau - s.tlr < ck.freq_same && altau == s.alr {
        return;
    }
    if s.n_reports >= ck.max_reports {
        return;
    }
    s.tlr = tau;
    s.alr = altau;
    s.n_reports += 1;
    // The same bearing bin across north is bin k or k + BINS in the listing's unwrapped
    // angle and counts as a change above; only the output is wrapped. Degrees come from the
    // bin number so that they are exact multiples of 360 / BINS.
    let bearing_deg = bin.rem_euclid(ck.bins) * 360.0 / ck.bins;
    out.push(RawReport {
        sensor: si,
        time,
        bearing_deg,
        // Eq. 36 with K2 = 0; with eq. 35 it gives back the sigma drawn above.
        snr: ck.write_snr.then(|| ck.sn_cpa / (d + 1.0).sqrt()),
    });
}

/// The random stream of sensor `sensor` on pass (or target) `pass` of a run seeded `seed`:
/// one ChaCha8 stream each, so that a sensor's noise on a pass does not depend on the other
/// sensors, the other passes or the thread that simulates it; the scenario simulator and the
/// route simulator (a plan's rehearsal) draw the same noise for the same sensor and pass.
pub(crate) fn sensor_rng(seed: u64, sensor: usize, pass: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((sensor as u64) << 32) | pass as u64);
    rng
}

/// Simulates one target's pass, stopping it after `max_steps` steps (its [`Plan`]);
/// returns its reports in emission order (the sensors interleaved) and the looks made.
fn simulate_target(
    scenario: &Scenario,
    ti: usize,
    leg: &Leg,
    seed: u64,
    ck: &Check,
    max_steps: u64,
) -> Result<(Vec<RawReport>, u64), SimError> {
    let mut sensors: Vec<SensorState> = scenario
        .sensors
        .iter()
        .enumerate()
        .map(|(si, s)| SensorState::new(s, sensor_rng(seed, si, ti)))
        .collect();
    let delta = scenario.field.delta_s;
    let mut out = Vec::new();
    let mut step: u64 = 0;
    loop {
        // TIME = TIME + DELTA in the listing; a product does not drift over many steps.
        let tau = step as f64 * delta;
        for (si, s) in sensors.iter_mut().enumerate() {
            senchk(s, si, leg, tau, ck, &mut out);
        }
        step += 1;
        if sensors.iter().all(|s| !s.in_range) {
            break;
        }
        if step >= max_steps {
            return Err(SimError::NeverLeavesRange {
                target: scenario.targets[ti].id.clone(),
                steps: step,
                time: tau,
            });
        }
    }
    Ok((out, step.saturating_mul(sensors.len() as u64)))
}

/// The work a scenario takes, bounded from its geometry before any is done (see
/// [`plan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Per target, the most time steps its loop can take until every sensor has it out of
    /// range; the loop stops there.
    pub steps: Vec<u64>,
    /// The most SENCHK calls: the sum of `steps` times the sensors.
    pub looks: u64,
    /// The most reports the simulation can give.
    pub reports: u64,
}

/// Where a sensor hears a straight leg: the emission times (open interval, possibly
/// empty: `lo >= hi`) at which the target is within `range` (3-D) of it; `None` when it
/// hears it at every time (a target that stands still within range).
fn heard(leg: &Leg, sx: f64, sy: f64, range: f64) -> Option<(f64, f64)> {
    let z = leg.z.abs();
    let never = Some((f64::INFINITY, f64::NEG_INFINITY));
    if range <= z {
        return never;
    }
    // The horizontal reach, and the target's path as p(0) + v t along the unit vector e:
    // within reach while |b + v t| < w, where b is p(0)'s place along e from the sensor's
    // foot and w the half chord. Every product is taken of square roots so that nothing
    // overflows on large but finite inputs.
    let reach = (range - z).sqrt() * (range + z).sqrt();
    let [x0, y0, _] = leg.position(0.0);
    let (ax, ay) = (x0 - sx, y0 - sy);
    let (ex, ey) = (leg.course.sin(), leg.course.cos());
    let b = ax * ex + ay * ey;
    let perp = (ax * ey - ay * ex).abs();
    if !(b.is_finite() && perp.is_finite()) {
        // Where the target is at time 0 is beyond f64 (a t_ref of 1e308 s).
        return Some((f64::NAN, f64::NAN));
    }
    if perp >= reach {
        return never;
    }
    let w = (reach - perp).sqrt() * (reach + perp).sqrt();
    if leg.speed == 0.0 {
        return if b.abs() < w { None } else { never };
    }
    Some(((-w - b) / leg.speed, (w - b) / leg.speed))
}

/// The time steps and sensor looks a run has taken so far, charged target by target
/// against [`MAX_STEPS`] and [`MAX_LOOKS`]: the one place both limits are kept, for the
/// scenario's legs and a planner's routes alike.
pub(crate) struct Budget {
    pub(crate) steps: u64,
    pub(crate) looks: u64,
    sensors: u64,
    targets: usize,
}

impl Budget {
    pub(crate) fn new(sensors: u64, targets: usize) -> Self {
        Budget {
            steps: 0,
            looks: 0,
            sensors,
            targets,
        }
    }

    /// Charges target `index` (`id`) with `n` steps, or says which limit it passes (NaN,
    /// a leg beyond f64, and infinities are refused too).
    pub(crate) fn charge(&mut self, id: &str, index: usize, n: f64) -> Result<u64, SimError> {
        let room = MAX_STEPS - self.steps;
        if !(n.is_finite() && n <= room as f64) {
            return Err(SimError::TooLong {
                target: id.to_string(),
                index,
                steps: n,
                before: self.steps,
                max_steps: MAX_STEPS,
            });
        }
        let n = n as u64;
        self.steps += n;
        self.looks = self.looks.saturating_add(n.saturating_mul(self.sensors));
        if self.looks > MAX_LOOKS {
            return Err(SimError::TooMuchWork {
                looks: self.looks,
                sensors: self.sensors,
                targets: self.targets,
                max_looks: MAX_LOOKS,
            });
        }
        Ok(n)
    }
}

/// Bounds a scenario's work before any is done: per target the time steps its loop can
/// take, the sensor looks in all, and the reports, refusing a scenario over
/// [`MAX_STEPS`], [`MAX_LOOKS`] or [`MAX_REPORTS`] (or one whose target never leaves) with
/// a message naming the fields to change. Costs a pass over the sensors (and a sort of
/// those that hear it) per target, stopping as soon as a bound is passed: no more than
/// the simulation it allows.
///
/// A sensor hears a straight leg over one interval of emission times (the leg is a line,
/// the range a disc). The loop goes on at a step only while some sensor's flag says in
/// range: before the sensors' first look (at FREQ(1) - 50 s, as TLR starts at -50 s), or
/// while a sensor hears the target, or for up to FREQ(1) after (a sensor is looked at
/// again at most FREQ(1) after its last report, and then finds the target gone). So the
/// loop ends by the end of the stretch of such times that starts at the first look; each
/// interval is widened by two steps, so that a gap the time grid steps over, or rounding,
/// never makes the bound short. A sensor reports at most once per FREQ(1) while it hears
/// the target, and at most `max_reports` times.
pub fn plan(scenario: &Scenario) -> Result<Plan, SimError> {
    scenario.validate().map_err(SimError::Scenario)?;
    let f = &scenario.field;
    let n_sensors = scenario.sensors.len() as u64;
    let first_look = (f.freq_change_s + TLR_START).max(0.0);
    let pad = 2.0 * f.delta_s;
    let mut steps = Vec::with_capacity(scenario.targets.len());
    let mut budget = Budget::new(n_sensors, scenario.targets.len());
    let mut reports = 0u64;
    // Every target takes two steps at least: a field too large for that is refused before
    // a sensor is looked at, and otherwise the pass below costs at most half the looks
    // the simulation would be allowed.
    let least = n_sensors.saturating_mul(2 * scenario.targets.len() as u64);
    if least > MAX_LOOKS {
        return Err(SimError::TooMuchWork {
            looks: least,
            sensors: n_sensors,
            targets: scenario.targets.len(),
            max_looks: MAX_LOOKS,
        });
    }
    let mut heard_by: Vec<(f64, f64)> = Vec::with_capacity(scenario.sensors.len());
    for (ti, (id, leg)) in real_legs(scenario).iter().enumerate() {
        heard_by.clear();
        let mut unbounded = false;
        for s in &scenario.sensors {
            let Some((lo, hi)) = heard(leg, s.x, s.y, f.range_m) else {
                return Err(SimError::NeverLeaves {
                    target: id.clone(),
                    index: ti,
                    sensor: s.id.clone(),
                });
            };
            if lo.is_nan() || hi.is_nan() {
                // A leg beyond f64 at time 0.
                unbounded = true;
                continue;
            }
            // A leg so slow that it is heard for longer than f64 holds has hi = infinity,
            // and makes the bound infinite below if the loop reaches it.
            if hi > lo.max(0.0) {
                heard_by.push((lo, hi));
            }
        }
        // The stretch from the first look: merge the widened intervals in order of start.
        let mut end = if unbounded { f64::NAN } else { first_look };
        heard_by.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut target_reports = 0u64;
        for &(lo, hi) in &heard_by {
            if lo - pad > end {
                break;
            }
            end = end.max(hi + f.freq_change_s + pad);
            let len = hi - lo.max(0.0);
            let n = (len / f.freq_change_s).floor() + 2.0;
            target_reports = target_reports.saturating_add(n.min(f.max_reports as f64) as u64);
        }
        let n = budget.charge(id, ti, (end / f.delta_s).ceil() + 2.0)?;
        reports = reports.saturating_add(target_reports);
        if reports > MAX_REPORTS {
            return Err(SimError::TooManyReports {
                max_reports: MAX_REPORTS,
            });
        }
        steps.push(n);
    }
    Ok(Plan {
        steps,
        looks: budget.looks,
        reports,
    })
}

/// Samples the inputed leg every DELTA seconds from t = 0 (the first emission) to at least
/// DELTA after the last reception, so that every report lies inside the span.
///
/// One more sample leads in, before t = 0 by twice the time sound takes to cross RANGE at
/// the inputed speed of sound: a locator told a slower sound or a displaced track computes
/// emission times earlier than the true ones, and a sampled track refuses emissions before
/// its first sample. A straight leg interpolates exactly over that longer first segment.
fn sample_leg(
    leg: &Leg,
    last_reception: f64,
    delta: f64,
    range: f64,
    c_told: f64,
) -> Result<SampledTrack, CoreError> {
    let at = |t: f64| {
        let [x, y, z] = leg.position(t);
        TrackSample { t, x, y, z }
    };
    let lead_in = -(2.0 * range / c_told).max(delta);
    let steps = (last_reception.max(0.0) / delta).ceil();
    if steps.is_nan() || steps >= MAX_STEPS as f64 {
        return Err(CoreError::Track(format!(
            "sampling the track every field.delta_s = {delta} s up to the last report at \
             {last_reception:.1} s would take {steps:.0} samples (at most {MAX_STEPS}); raise \
             field.delta_s or shorten field.range_m"
        )));
    }
    let last = steps as u64 + 1;
    let samples = std::iter::once(at(lead_in))
        .chain((0..=last).map(|k| at(k as f64 * delta)))
        .collect();
    SampledTrack::new(samples)
}

/// Runs SIMULATE on a scenario with a seed, after [`plan`] has bounded its work.
pub fn simulate(scenario: &Scenario, seed: u64) -> Result<Simulation, SimError> {
    let plan = plan(scenario)?;
    let f = &scenario.field;
    let ck = Check {
        freq_change: f.freq_change_s,
        freq_same: f.freq_same_s,
        range: f.range_m,
        bins: f.bins as f64,
        c_real: speed_of_sound(f.temperature_c),
        mean: scenario.noise.mean_deg.to_radians(),
        k: scenario.noise.k,
        sn_cpa: scenario.noise.sn_cpa,
        max_reports: f.max_reports,
        write_snr: scenario.noise.write_snr,
        constant_sigma: None,
    };
    let real = real_legs(scenario);
    // by_target[ti] = target ti's reports, in emission order, the sensors interleaved.
    let done: Vec<(Vec<RawReport>, u64)> = real
        .par_iter()
        .enumerate()
        .map(|(ti, (_, leg))| simulate_target(scenario, ti, leg, seed, &ck, plan.steps[ti]))
        .collect::<Result<_, _>>()?;
    let looks = done.iter().map(|(_, n)| n).sum();
    let by_target: Vec<Vec<RawReport>> = done.into_iter().map(|(r, _)| r).collect();

    // Grouped by sensor, then target, then time, by a counting sort on the sensor: target
    // by target in scenario order, and within a target's list a sensor's reports come in
    // emission order, which is reception order for a subsonic target.
    let n_sensors = scenario.sensors.len();
    let mut start = vec![0usize; n_sensors + 1];
    for r in by_target.iter().flatten() {
        start[r.sensor + 1] += 1;
    }
    for i in 0..n_sensors {
        start[i + 1] += start[i];
    }
    let mut order = vec![(0usize, 0usize); start[n_sensors]];
    for (ti, list) in by_target.iter().enumerate() {
        for (k, r) in list.iter().enumerate() {
            order[start[r.sensor]] = (ti, k);
            start[r.sensor] += 1;
        }
    }
    let reports = order
        .into_iter()
        .map(|(ti, k)| {
            let r = by_target[ti][k];
            SimReport {
                sensor: scenario.sensors[r.sensor].id.clone(),
                target: scenario.targets[ti].id.clone(),
                time: r.time,
                bearing_deg: r.bearing_deg,
                // The listing's W = .001 scales every weight alike, which cancels in SPL's
                // normal equations and weighted bias mean; 1 is the neutral weight.
                weight: 1.0,
                snr: r.snr,
            }
        })
        .collect();

    let locator = locator_inputs(scenario);
    let tracks = input_legs(scenario)
        .into_iter()
        .enumerate()
        .map(|(ti, (id, leg))| {
            let last = by_target[ti].iter().map(|r| r.time).fold(0.0, f64::max);
            sample_leg(&leg, last, f.delta_s, f.range_m, locator.sound_speed)
                .map(|tr| (id.clone(), tr))
                .map_err(|error| SimError::Track { target: id, error })
        })
        .collect::<Result<_, _>>()?;

    let truth = scenario
        .sensors
        .iter()
        .map(|s| Truth {
            sensor: s.id.clone(),
            x: s.x,
            y: s.y,
            bias_deg: s.bias_deg,
        })
        .collect();
    Ok(Simulation {
        reports,
        tracks,
        truth,
        locator,
        looks,
    })
}
