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
use std::f64::consts::TAU;

/// The guard on SIMULATE's loop, which the listing does not have: a target that never
/// leaves every sensor's range would otherwise run forever.
pub const MAX_STEPS: u64 = 10_000_000;

/// SIMULATE's "time of last report" before any report (TLR = -50 s): with FREQ(1) below
/// 50 s a sensor may report at its first look.
const TLR_START: f64 = -50.0;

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
}

impl Simulation {
    /// One sensor's reports of one target, in time order, in radians.
    pub fn observations(&self, sensor: &str, target: &str) -> Vec<Observation> {
        self.reports
            .iter()
            .filter(|r| r.sensor == sensor && r.target == target)
            .map(|r| Observation {
                time: r.time,
                bearing: r.bearing_deg.to_radians(),
                weight: r.weight,
                sigma: None,
                snr: None,
            })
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
    pub fn sensor_data<'a>(
        &self,
        sensor: &'a str,
        tracks: &'a [(String, Track)],
    ) -> SensorData<'a> {
        let passes = tracks
            .iter()
            .map(|(id, track)| TargetPass {
                target: id.as_str(),
                track,
                reports: self.observations(sensor, id),
            })
            .filter(|p| !p.reports.is_empty())
            .collect();
        SensorData { sensor, passes }
    }

    /// Runs the 1975 SPL on every sensor with the options the scenario suggests (the bias,
    /// when given, from each sensor's truth): the listing's `CALL SPL(NS)` loop.
    pub fn locate_classic_each(&self) -> Vec<(String, Result<ClassicSolution, CoreError>)> {
        let tracks = self.locator_tracks();
        self.truth
            .par_iter()
            .map(|t| {
                let data = self.sensor_data(&t.sensor, &tracks);
                let opts = self.locator.options_for(t.bias_deg.to_radians());
                (t.sensor.clone(), locate_classic(&data, &opts))
            })
            .collect()
    }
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
struct SensorState {
    x: f64,
    y: f64,
    bias: f64,
    tlr: f64,
    alr: f64,
    in_range: bool,
    rng: ChaCha8Rng,
    /// (reception time, bearing in degrees in [0, 360)).
    reports: Vec<(f64, f64)>,
}

/// The constants SENCHK reads from COMMON.
struct Check {
    freq_change: f64,
    freq_same: f64,
    range: f64,
    bins: f64,
    c_real: f64,
    mean: f64,
    k: f64,
    sn_cpa: f64,
    max_reports: usize,
}

/// SUBROUTINE SENCHK for one sensor at emission time `tau`.
fn senchk(s: &mut SensorState, leg: &Leg, tau: f64, ck: &Check) {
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
    let sigma = ck.k / (ck.sn_cpa / (d + 1.0)).sqrt();
    // One normal per candidate report, drawn where the listing calls NORMAL: after the
    // FREQ(1) and range tests, before the FREQ(2) and report-count tests, so a candidate
    // that is then dropped still uses up its draw.
    let n: f64 = StandardNormal.sample(&mut s.rng);
    let altau = raltau + s.bias + ck.mean + sigma * n;
    // FORTRAN IFIX truncates toward zero, so a negative bearing rounds towards zero from
    // half a bin below; `trunc` keeps that quirk.
    let bin = (ck.bins * altau / TAU + 0.5).trunc();
    let altau = (TAU / ck.bins) * bin;
    if tau - s.tlr < ck.freq_same && altau == s.alr {
        return;
    }
    if s.reports.len() >= ck.max_reports {
        return;
    }
    s.tlr = tau;
    s.alr = altau;
    // The same bearing bin across north is bin k or k + BINS in the listing's unwrapped
    // angle and counts as a change above; only the output is wrapped. Degrees come from the
    // bin number so that they are exact multiples of 360 / BINS.
    let bearing_deg = bin.rem_euclid(ck.bins) * 360.0 / ck.bins;
    s.reports.push((time, bearing_deg));
}

/// Simulates one target's pass; returns each sensor's reports.
fn simulate_target(
    scenario: &Scenario,
    ti: usize,
    leg: &Leg,
    seed: u64,
    ck: &Check,
) -> Result<Vec<Vec<(f64, f64)>>, SimError> {
    let mut sensors: Vec<SensorState> = scenario
        .sensors
        .iter()
        .enumerate()
        .map(|(si, s)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(((si as u64) << 32) | ti as u64);
            SensorState {
                x: s.x,
                y: s.y,
                bias: s.bias_deg.to_radians(),
                tlr: TLR_START,
                alr: 0.0,
                // MFLAG = 0 as SIMULATE sets it: a sensor not looked at yet (only when
                // FREQ(1) exceeds 50 s) keeps the loop going.
                in_range: true,
                rng,
                reports: Vec::new(),
            }
        })
        .collect();
    let delta = scenario.field.delta_s;
    let mut step: u64 = 0;
    loop {
        // TIME = TIME + DELTA in the listing; a product does not drift over many steps.
        let tau = step as f64 * delta;
        for s in sensors.iter_mut() {
            senchk(s, leg, tau, ck);
        }
        step += 1;
        if sensors.iter().all(|s| !s.in_range) {
            break;
        }
        if step >= MAX_STEPS {
            return Err(SimError::NeverLeavesRange {
                target: scenario.targets[ti].id.clone(),
                steps: step,
                time: tau,
            });
        }
    }
    Ok(sensors.into_iter().map(|s| s.reports).collect())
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
    c_in: f64,
) -> Result<SampledTrack, CoreError> {
    let at = |t: f64| {
        let [x, y, z] = leg.position(t);
        TrackSample { t, x, y, z }
    };
    let lead_in = -(2.0 * range / c_in).max(delta);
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

/// Runs SIMULATE on a scenario with a seed.
pub fn simulate(scenario: &Scenario, seed: u64) -> Result<Simulation, SimError> {
    scenario.validate().map_err(SimError::Scenario)?;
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
    };
    let real = real_legs(scenario);
    // by_target[ti][si] = reports of sensor si of target ti.
    let by_target: Vec<Vec<Vec<(f64, f64)>>> = real
        .par_iter()
        .enumerate()
        .map(|(ti, (_, leg))| simulate_target(scenario, ti, leg, seed, &ck))
        .collect::<Result<_, _>>()?;

    let mut reports = Vec::new();
    for (si, s) in scenario.sensors.iter().enumerate() {
        for (ti, t) in scenario.targets.iter().enumerate() {
            // Reception time increases with emission time for a subsonic target, so each
            // list is already in time order.
            reports.extend(
                by_target[ti][si]
                    .iter()
                    .map(|&(time, bearing_deg)| SimReport {
                        sensor: s.id.clone(),
                        target: t.id.clone(),
                        time,
                        bearing_deg,
                        // The listing's W = .001 scales every weight alike, which cancels in SPL's
                        // normal equations and weighted bias mean; 1 is the neutral weight.
                        weight: 1.0,
                    }),
            );
        }
    }

    let locator = locator_inputs(scenario);
    let tracks = input_legs(scenario)
        .into_iter()
        .enumerate()
        .map(|(ti, (id, leg))| {
            let last = by_target[ti]
                .iter()
                .flatten()
                .map(|&(t, _)| t)
                .fold(0.0, f64::max);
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
    })
}
