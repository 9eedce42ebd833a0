//! Planned routes: straight legs and waypoint paths (TOML or CSV) or timed samples (a GPX),
//! each pass a piecewise-straight track from time 0, and the simulator run along them.
//!
//! A route TOML file holds `[[leg]]` and `[[path]]` tables (each a pass of its own, heard
//! from its time 0 as the simulator runs each target from 0), and may hold a scenario's
//! `[[target]]` tables, `[field]` and `[noise]`, so that a scenario file is a route file
//! too (its `[[sensor]]`, `[input_error]`, `[locate]` and `seed` are read past):
//!
//! ```toml
//! [[leg]]                # a straight leg: the keys of a scenario's [[target]] ...
//! id = "L1"              # optional: leg1, leg2, ... in file order
//! course_deg = 90.0
//! x = -4000.0            # at t_ref the target is at (x, y), height z
//! y = 0.0
//! z = 200.0
//! t_ref = 0.0
//! speed = 50.0
//! duration_s = 160.0     # ... and how long it runs from time 0 (optional: until it is out
//!                        # of range of the whole area)
//!
//! [[path]]               # waypoints flown in order at one speed
//! id = "P1"
//! speed = 20.0
//! z = 0.0                # optional height of points given as [x, y]
//! points = [[0.0, 2000.0], [3000.0, 2500.0, 10.0], [6000.0, 2000.0]]
//! ```
//!
//! A route CSV (read by senloc-io's `plan::parse_route_csv`, into [`Route::from_waypoints`])
//! has a header with `x`, `y` and `speed` (m/s, from this waypoint to the next; the last
//! row's is read past) and optionally `z` and `pass` (a new id starts a new pass); `#`
//! starts a comment line. Every error names its line.
//!
//! Bounds: a route holds at most [`MAX_WAYPOINTS`] points in all; the simulator along it
//! is bounded as the scenario simulator is ([`crate::simulate::MAX_STEPS`],
//! [`crate::simulate::MAX_LOOKS`], [`crate::simulate::MAX_REPORTS`]) before it runs.

use crate::error::SimError;
use crate::scenario::{Field, Noise, SensorSpec, TargetSpec};
use crate::simulate::{
    Budget, Check, LocatorBias, LocatorInputs, MAX_REPORTS, RawReport, SensorState, SimReport,
    Simulation, Truth, senchk,
};
use rayon::prelude::*;
use senloc_core::sound::speed_of_sound;
use senloc_core::{Leg, SampledTrack, TrackSample, Trajectory};
use serde::Deserialize;
use std::fmt;

/// The most waypoints (samples) a route may hold, all passes together.
pub const MAX_WAYPOINTS: usize = 1_000_000;

/// The most passes a route may hold.
pub const MAX_PASSES: usize = 10_000;

/// What is wrong with a route, and on which line of its file (1-based), where known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RouteError {
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for RouteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for RouteError {}

fn err(line: Option<usize>, message: impl Into<String>) -> RouteError {
    RouteError {
        line,
        message: message.into(),
    }
}

/// One pass of a route: a target heard on its own from its time 0.
#[derive(Debug, Clone, PartialEq)]
pub struct RoutePass {
    pub id: String,
    /// Straight between its samples, which are the route's waypoints.
    pub track: SampledTrack,
    /// Line of the file where the pass starts (0 when it came from no file).
    pub line: usize,
}

/// A planned route: its passes in order, and the reporting rules a scenario-style route
/// file gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub passes: Vec<RoutePass>,
    pub field: Option<Field>,
    pub noise: Option<Noise>,
}

/// Where the area of interest lies, for legs given without a duration: such a leg runs
/// until it is farther than `range` from every point of the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLegs {
    /// `[x_min, y_min, x_max, y_max]` (m).
    pub area: [f64; 4],
    pub range: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LegSpec {
    id: Option<String>,
    course_deg: f64,
    x: f64,
    y: f64,
    #[serde(default)]
    z: f64,
    #[serde(default)]
    t_ref: f64,
    speed: f64,
    duration_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathSpec {
    id: Option<String>,
    speed: f64,
    #[serde(default)]
    z: f64,
    points: Vec<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RouteFile {
    #[serde(default)]
    leg: Vec<toml::Spanned<LegSpec>>,
    #[serde(default)]
    path: Vec<toml::Spanned<PathSpec>>,
    #[serde(default)]
    target: Vec<toml::Spanned<TargetSpec>>,
    field: Option<Field>,
    noise: Option<Noise>,
    // A scenario's other keys, read past.
    #[serde(default, rename = "seed")]
    _seed: Option<toml::Value>,
    #[serde(default, rename = "sensor")]
    _sensor: Option<toml::Value>,
    #[serde(default, rename = "input_error")]
    _input_error: Option<toml::Value>,
    #[serde(default, rename = "locate")]
    _locate: Option<toml::Value>,
}

/// The 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    1 + text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

fn finite(line: usize, key: &str, v: f64) -> Result<f64, RouteError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(
            Some(line),
            format!("{key} = {v} is not a finite number"),
        ))
    }
}

fn check_speed(line: usize, v: f64) -> Result<f64, RouteError> {
    finite(line, "speed", v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(err(
            Some(line),
            format!("speed = {v} m/s: a planned route must move (speed above 0)"),
        ))
    }
}

/// A straight leg in scenario terms, from time 0 to `duration` (s).
fn leg_pass(
    id: String,
    line: usize,
    leg: &Leg,
    duration: Option<f64>,
    open: Option<&OpenLegs>,
) -> Result<RoutePass, RouteError> {
    let end = match duration {
        Some(d) => {
            if !(d.is_finite() && d > 0.0) {
                return Err(err(
                    Some(line),
                    format!("duration_s = {d}: it must be a positive number of seconds"),
                ));
            }
            d
        }
        None => {
            let Some(o) = open else {
                return Err(err(
                    Some(line),
                    "the leg has no duration_s, and there is no area to run it across",
                ));
            };
            // Past this time the leg is farther along its course from the box's centre
            // than the box's half diagonal and the range together: out of everyone's range.
            let c = [0.5 * (o.area[0] + o.area[2]), 0.5 * (o.area[1] + o.area[3])];
            let half = 0.5 * (o.area[2] - o.area[0]).hypot(o.area[3] - o.area[1]);
            let p0 = leg.position(0.0);
            let (ex, ey) = (leg.course.sin(), leg.course.cos());
            let along = (c[0] - p0[0]) * ex + (c[1] - p0[1]) * ey;
            ((along + half + o.range) / leg.speed).max(1.0)
        }
    };
    let at = |t: f64| {
        let [x, y, z] = leg.position(t);
        TrackSample { t, x, y, z }
    };
    let track =
        SampledTrack::new(vec![at(0.0), at(end)]).map_err(|e| err(Some(line), e.to_string()))?;
    Ok(RoutePass { id, track, line })
}

/// A pass through `points` (x, y, z) at `speed`, from time 0.
fn path_pass(
    id: String,
    line: usize,
    points: &[[f64; 3]],
    speeds: &[f64],
    lines: &[usize],
) -> Result<RoutePass, RouteError> {
    if points.len() < 2 {
        return Err(err(
            Some(line),
            format!("{} waypoint(s); a path needs at least 2", points.len()),
        ));
    }
    let mut samples = Vec::with_capacity(points.len());
    let mut t = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            let q = points[i - 1];
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            if d == 0.0 {
                return Err(err(
                    Some(lines[i]),
                    format!("waypoint {} repeats the one before it", i + 1),
                ));
            }
            t += d / speeds[i - 1];
        }
        samples.push(TrackSample {
            t,
            x: p[0],
            y: p[1],
            z: p[2],
        });
    }
    let track = SampledTrack::new(samples).map_err(|e| err(Some(line), e.to_string()))?;
    Ok(RoutePass { id, track, line })
}

impl Route {
    /// Parses a route TOML file's text (legs, paths, or a scenario's targets).
    pub fn from_toml_str(text: &str, open: Option<&OpenLegs>) -> Result<Route, RouteError> {
        if text.len() as u64 > crate::scenario::MAX_SCENARIO_BYTES {
            return Err(err(
                None,
                format!(
                    "the route file is over {} bytes",
                    crate::scenario::MAX_SCENARIO_BYTES
                ),
            ));
        }
        let f: RouteFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start));
            err(line, e.message().trim().to_string())
        })?;
        let mut passes = Vec::new();
        let mut waypoints = 0usize;
        let next_id = |given: Option<String>, kind: &str, n: usize| {
            given.unwrap_or_else(|| format!("{kind}{n}"))
        };
        for (i, t) in f.target.iter().enumerate() {
            let line = line_of(text, t.span().start);
            let s = t.get_ref();
            for (k, v) in [
                ("x", s.x),
                ("y", s.y),
                ("z", s.z),
                ("t_ref", s.t_ref),
                ("course_deg", s.course_deg),
            ] {
                finite(line, k, v)?;
            }
            let leg = Leg {
                course: s.course_deg.to_radians(),
                speed: check_speed(line, s.speed)?,
                x_ref: s.x,
                y_ref: s.y,
                t_ref: s.t_ref,
                z: s.z,
            };
            let id = next_id(
                Some(s.id.clone()).filter(|x| !x.trim().is_empty()),
                "target",
                i + 1,
            );
            passes.push(leg_pass(id, line, &leg, None, open)?);
        }
        for (i, l) in f.leg.iter().enumerate() {
            let line = line_of(text, l.span().start);
            let s = l.get_ref();
            for (k, v) in [
                ("x", s.x),
                ("y", s.y),
                ("z", s.z),
                ("t_ref", s.t_ref),
                ("course_deg", s.course_deg),
            ] {
                finite(line, k, v)?;
            }
            let leg = Leg {
                course: s.course_deg.to_radians(),
                speed: check_speed(line, s.speed)?,
                x_ref: s.x,
                y_ref: s.y,
                t_ref: s.t_ref,
                z: s.z,
            };
            let id = next_id(s.id.clone(), "leg", i + 1);
            passes.push(leg_pass(id, line, &leg, s.duration_s, open)?);
        }
        for (i, p) in f.path.iter().enumerate() {
            let line = line_of(text, p.span().start);
            let s = p.get_ref();
            let speed = check_speed(line, s.speed)?;
            finite(line, "z", s.z)?;
            waypoints += s.points.len();
            if waypoints > MAX_WAYPOINTS {
                return Err(err(
                    Some(line),
                    format!("the route has over {MAX_WAYPOINTS} waypoints"),
                ));
            }
            let mut pts = Vec::with_capacity(s.points.len());
            for (k, q) in s.points.iter().enumerate() {
                let xyz = match q.as_slice() {
                    [x, y] => [*x, *y, s.z],
                    [x, y, z] => [*x, *y, *z],
                    _ => {
                        return Err(err(
                            Some(line),
                            format!(
                                "points[{k}] has {} numbers; a waypoint is [x, y] or [x, y, z]",
                                q.len()
                            ),
                        ));
                    }
                };
                if !xyz.iter().all(|v| v.is_finite()) {
                    return Err(err(Some(line), format!("points[{k}] is not finite")));
                }
                pts.push(xyz);
            }
            let speeds = vec![speed; pts.len()];
            let lines = vec![line; pts.len()];
            let id = next_id(s.id.clone(), "path", i + 1);
            passes.push(path_pass(id, line, &pts, &speeds, &lines)?);
        }
        if passes.is_empty() {
            return Err(err(
                None,
                "the route has no [[leg]], [[path]] or [[target]] table",
            ));
        }
        if passes.len() > MAX_PASSES {
            return Err(err(None, format!("the route has over {MAX_PASSES} passes")));
        }
        if let Some(field) = &f.field {
            check_field(field)?;
        }
        Ok(Route {
            passes,
            field: f.field,
            noise: f.noise,
        })
    }

    /// A route of waypoints in file order, as senloc-io reads a route CSV: each `(pass,
    /// line, [x, y, z], speed)`, a new pass id starting a new pass, each waypoint flown to
    /// the next at its speed (the last one's is read past).
    pub fn from_waypoints(
        waypoints: impl IntoIterator<Item = (String, usize, [f64; 3], f64)>,
    ) -> Result<Route, RouteError> {
        // (id, first line, points, speeds, lines)
        type Building = (String, usize, Vec<[f64; 3]>, Vec<f64>, Vec<usize>);
        let mut building: Vec<Building> = Vec::new();
        let mut total = 0usize;
        for (id, line, p, v) in waypoints {
            for (n, c) in ["x", "y", "z", "speed"]
                .into_iter()
                .zip([p[0], p[1], p[2], v])
            {
                finite(line, n, c)?;
            }
            total += 1;
            if total > MAX_WAYPOINTS {
                return Err(err(Some(line), format!("over {MAX_WAYPOINTS} waypoints")));
            }
            if building.last().is_none_or(|b| b.0 != id) {
                if building.len() >= MAX_PASSES {
                    return Err(err(Some(line), format!("over {MAX_PASSES} passes")));
                }
                building.push((id, line, Vec::new(), Vec::new(), Vec::new()));
            }
            let b = building.last_mut().unwrap_or_else(|| unreachable!());
            b.2.push(p);
            b.3.push(v);
            b.4.push(line);
        }
        if building.is_empty() {
            return Err(err(None, "the route has no waypoint"));
        }
        let mut passes = Vec::with_capacity(building.len());
        for (id, line, pts, speeds, lines) in building {
            // Every speed but the last waypoint's is flown.
            for (k, &v) in speeds
                .iter()
                .enumerate()
                .take(speeds.len().saturating_sub(1))
            {
                check_speed(lines[k], v)?;
            }
            passes.push(path_pass(id, line, &pts, &speeds, &lines)?);
        }
        Ok(Route {
            passes,
            field: None,
            noise: None,
        })
    }

    /// A route of timed samples (a GPX of planned waypoints read elsewhere): each pass's
    /// times are shifted to start at 0.
    pub fn from_samples(
        passes: Vec<(String, usize, Vec<TrackSample>)>,
    ) -> Result<Route, RouteError> {
        if passes.len() > MAX_PASSES {
            return Err(err(None, format!("the route has over {MAX_PASSES} passes")));
        }
        let total: usize = passes.iter().map(|p| p.2.len()).sum();
        if total > MAX_WAYPOINTS {
            return Err(err(
                None,
                format!("the route has over {MAX_WAYPOINTS} waypoints"),
            ));
        }
        let passes = passes
            .into_iter()
            .map(|(id, line, mut s)| {
                let t0 = s.first().map_or(0.0, |s| s.t);
                for p in &mut s {
                    p.t -= t0;
                }
                let track = SampledTrack::new(s).map_err(|e| err(Some(line), e.to_string()))?;
                Ok(RoutePass { id, track, line })
            })
            .collect::<Result<Vec<_>, RouteError>>()?;
        if passes.is_empty() {
            return Err(err(None, "the route has no pass"));
        }
        Ok(Route {
            passes,
            field: None,
            noise: None,
        })
    }

    /// Every waypoint's (x, y), pass by pass, for drawing.
    pub fn lines(&self) -> Vec<Vec<[f64; 2]>> {
        self.passes
            .iter()
            .map(|p| p.track.samples().iter().map(|s| [s.x, s.y]).collect())
            .collect()
    }
}

/// The field keys a route's `[field]` must hold, as a scenario's.
fn check_field(f: &Field) -> Result<(), RouteError> {
    for (k, v) in [
        ("field.range_m", f.range_m),
        ("field.delta_s", f.delta_s),
        ("field.freq_change_s", f.freq_change_s),
        ("field.freq_same_s", f.freq_same_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(err(
                None,
                format!("{k} = {v}: it must be a positive number"),
            ));
        }
    }
    if f.bins < 1 || f.max_reports < 1 || f.temperature_c.is_nan() || f.temperature_c <= -273.15 {
        return Err(err(
            None,
            "field.bins and field.max_reports must be at least 1, field.temperature_c above \
             absolute zero",
        ));
    }
    Ok(())
}

/// The noise of a simulation along a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RouteNoise {
    /// The same sigma (radians) for every report.
    Constant(f64),
    /// The report's range model, as a scenario's `[noise]` gives it.
    Range { k: f64, sn_cpa: f64 },
}

/// Simulates the sensors' reports along a route with the scenario simulator's reporting
/// rules (SENCHK: FREQ(1), FREQ(2), the range, the bins and the cap), each pass from its
/// time 0 to its last waypoint, with one ChaCha8 stream per (sensor, pass).
pub fn simulate_route(
    route: &Route,
    sensors: &[SensorSpec],
    field: &Field,
    noise: RouteNoise,
    mean_deg: f64,
    seed: u64,
) -> Result<Simulation, SimError> {
    let c_real = speed_of_sound(field.temperature_c);
    let ns = sensors.len() as u64;
    let mut steps = Vec::with_capacity(route.passes.len());
    let mut budget = Budget::new(ns, route.passes.len());
    for (i, p) in route.passes.iter().enumerate() {
        let end = p.track.span().1;
        steps.push(budget.charge(&p.id, i, (end / field.delta_s).floor() + 1.0)?);
    }
    let most = ns
        .saturating_mul(route.passes.len() as u64)
        .saturating_mul(field.max_reports as u64);
    if most > MAX_REPORTS {
        return Err(SimError::TooManyReports {
            max_reports: MAX_REPORTS,
        });
    }
    let (k, sn_cpa, constant) = match noise {
        RouteNoise::Constant(s) => (0.0, 1.0, Some(s)),
        RouteNoise::Range { k, sn_cpa } => (k, sn_cpa, None),
    };
    let ck = Check {
        freq_change: field.freq_change_s,
        freq_same: field.freq_same_s,
        range: field.range_m,
        bins: field.bins as f64,
        c_real,
        mean: mean_deg.to_radians(),
        k,
        sn_cpa,
        max_reports: field.max_reports,
        write_snr: false,
        constant_sigma: constant,
    };
    let by_pass: Vec<Vec<RawReport>> = route
        .passes
        .par_iter()
        .enumerate()
        .map(|(pi, pass)| {
            let mut state: Vec<SensorState> = sensors
                .iter()
                .enumerate()
                .map(|(si, s)| SensorState::new(s, crate::simulate::sensor_rng(seed, si, pi)))
                .collect();
            let mut out = Vec::new();
            for step in 0..steps[pi] {
                let tau = step as f64 * field.delta_s;
                for (si, s) in state.iter_mut().enumerate() {
                    senchk(s, si, &pass.track, tau, &ck, &mut out);
                }
            }
            out
        })
        .collect();
    // By sensor, then pass, then time: a stable sort of the passes' lists by sensor.
    let mut all: Vec<(usize, RawReport)> = by_pass
        .iter()
        .enumerate()
        .flat_map(|(pi, l)| l.iter().map(move |r| (pi, *r)))
        .collect();
    all.sort_by_key(|(_, r)| r.sensor);
    let reports = all
        .into_iter()
        .map(|(pi, r)| SimReport {
            sensor: sensors[r.sensor].id.clone(),
            target: route.passes[pi].id.clone(),
            time: r.time,
            bearing_deg: r.bearing_deg,
            weight: 1.0,
            snr: None,
        })
        .collect();
    Ok(Simulation {
        reports,
        tracks: route
            .passes
            .iter()
            .map(|p| (p.id.clone(), p.track.clone()))
            .collect(),
        truth: sensors
            .iter()
            .map(|s| Truth {
                sensor: s.id.clone(),
                x: s.x,
                y: s.y,
                bias_deg: s.bias_deg,
            })
            .collect(),
        locator: LocatorInputs {
            temperature_c: field.temperature_c,
            sound_speed: c_real,
            bias: LocatorBias::Estimate,
            passes: 5,
            increment: 4,
        },
        looks: budget.looks,
    })
}
