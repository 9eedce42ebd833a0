//! Locating every sensor of a data set: in parallel, planar or on the earth, into the
//! result records every output format writes. The records' warnings and reasons are
//! typed ([`senloc_io::Note`]): the front end renders them with its words for the hints
//! ([`Located::rendered`]) where it writes or serves them, and nothing here makes or
//! looks for a warning's text.

use rayon::prelude::*;
use senloc_core::SensorData;
use senloc_core::classic::{BiasMode, ClassicSolution, locate_classic};
use senloc_core::ml::{
    MlSolution, WindOutcome, WindShare, locate_ml, solve_field_wind, wind_share,
};
use senloc_core::reliability::{Unreliable, assess_classic};
use senloc_core::screen::locate_screened;
pub use senloc_core::warning::{HintText, RMS_ABOVE_MEDIAN, no_hints};
use senloc_core::warning::{Warning, worse_than_field};
use senloc_io::geo::LocalFrame;
use senloc_io::write::{Covariance, SKIP_LINES_LISTED};
use senloc_io::{
    Dataset, Ellipse95, Loaded, Note, ResidualRow, SensorFailure, SensorResult, SkipGroup, Status,
    WindMeta,
};

use crate::settings::{LocateSettings, Method};

/// Everything the locators found, sensors in the order of the reports file.
#[derive(Debug, Default, Clone)]
pub struct Located {
    pub ok: Vec<SensorResult>,
    pub failed: Vec<SensorFailure>,
    /// Each report's residual, when asked for (ml).
    pub residuals: Vec<ResidualRow>,
    /// The field's wind, where it was estimated.
    pub wind: Option<WindMeta>,
}

impl Located {
    /// The records with their warnings and reasons rendered in a front end's words for
    /// the hints ([`SensorResult::rendered`]): what the front end writes and prints.
    pub fn rendered(mut self, hints: HintText) -> Located {
        for r in &mut self.ok {
            r.render_notes(hints);
        }
        self
    }
}

/// The full covariance of an ml solution as the results give it: the bias in degrees,
/// as `bias_deg`, the rest as the core has it (m, s).
pub fn covariance_record(s: &MlSolution) -> Covariance {
    covariance_of(s.covariance())
}

/// The record of a covariance of (x, y, bias rad[, clock s]): the bias in degrees, as
/// `bias_deg`, the rest as the core has it (m, s).
pub fn covariance_of(mut m: Vec<Vec<f64>>) -> Covariance {
    let clock = m.len() == 4;
    let scale = [1.0, 1.0, 180.0 / std::f64::consts::PI, 1.0];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v *= scale[i] * scale[j];
        }
    }
    let mut parameters = vec!["x", "y", "bias"];
    let mut units = vec!["m", "m", "deg"];
    if clock {
        parameters.push("clock");
        units.push("s");
    }
    Covariance {
        parameters: parameters.into_iter().map(String::from).collect(),
        units: units.into_iter().map(String::from).collect(),
        matrix: m,
    }
}

/// The output record of an ml solution. Where the noise was estimated from an exact fit
/// (no residual degrees of freedom), the covariance is zero and means nothing: it is left
/// out, never given as a confident ellipse.
pub fn ml_record(id: &str, s: &MlSolution) -> SensorResult {
    let e = s.ellipse95();
    let known = s.uncertainty_known();
    SensorResult {
        id: id.to_string(),
        x: s.x,
        y: s.y,
        bias_deg: s.bias.to_degrees(),
        n_reports: s.n_reports,
        method: Method::Ml.name().into(),
        bias_estimated: s.bias_estimated,
        sd_x: known.then(|| s.cov[0][0].sqrt()),
        sd_y: known.then(|| s.cov[1][1].sqrt()),
        cov_xy: known.then_some(s.cov[0][1]),
        sd_bias_deg: (known && s.bias_estimated).then(|| s.cov[2][2].sqrt().to_degrees()),
        ellipse95: known.then_some(Ellipse95::from(e)),
        sigma_deg: known.then(|| s.sigma.to_degrees()),
        rms_residual_deg: Some(s.rms_residual.to_degrees()),
        iterations: Some(s.iterations),
        converged: Some(s.converged),
        termination: Some(s.termination.code().to_string()),
        clock_offset_s: s.clock_offset,
        sd_clock_s: s.sd_clock.filter(|_| known),
        covariance: known.then(|| covariance_record(s)),
        warnings: s.warnings.iter().cloned().map(Note::Typed).collect(),
        ..SensorResult::default()
    }
    .with_status(&s.unreliable)
}

/// The output record of a 1975 solution; `passes` is the NPASS it ran with. The same
/// diagnostics as the modern method's are run on it ([`assess_classic`]).
pub fn classic_record(
    data: &SensorData<'_>,
    s: &ClassicSolution,
    passes: usize,
    c: f64,
) -> SensorResult {
    let (warnings, unreliable) =
        assess_classic(data, (s.x, s.y, s.bias), s.bias_estimated, s.bias_spread, c);
    SensorResult {
        id: data.sensor.to_string(),
        x: s.x,
        y: s.y,
        bias_deg: s.bias.to_degrees(),
        n_reports: s.n_reports,
        method: Method::Classic.name().into(),
        bias_estimated: s.bias_estimated,
        bias_spread_deg: s.bias_spread.map(f64::to_degrees),
        n_triplets: s.bias_estimated.then_some(s.n_triplets),
        increments: Some(s.increments.clone()),
        passes: Some(passes),
        warnings: warnings.into_iter().map(Note::Typed).collect(),
        ..SensorResult::default()
    }
    .with_status(&unreliable)
}

/// Marks a record unreliable with its reasons, where there are any.
trait WithStatus {
    fn with_status(self, why: &[Unreliable]) -> Self;
}

impl WithStatus for SensorResult {
    fn with_status(mut self, why: &[Unreliable]) -> Self {
        if !why.is_empty() {
            self.status = Status::Unreliable;
            self.status_reasons = why.iter().cloned().map(Note::Typed).collect();
        }
        self
    }
}

/// The skipped reports of a sensor, grouped by reason (in order of first appearance),
/// with the first of their lines; the count over all reasons.
fn skip_groups(
    items: impl IntoIterator<Item = (usize, String, String)>,
) -> (usize, Vec<SkipGroup>) {
    let mut groups: Vec<SkipGroup> = Vec::new();
    // A group per reason and message (a gap each): indexed, so that a track with many gaps
    // costs no search per report.
    let mut index: std::collections::HashMap<(String, String), usize> =
        std::collections::HashMap::new();
    let mut total = 0;
    for (line, code, message) in items {
        total += 1;
        match index.get(&(code.clone(), message.clone())) {
            Some(&k) => {
                let g = &mut groups[k];
                g.count += 1;
                if g.lines.len() < SKIP_LINES_LISTED {
                    g.lines.push(line);
                }
            }
            None => {
                index.insert((code.clone(), message.clone()), groups.len());
                groups.push(SkipGroup {
                    reason: code,
                    message,
                    count: 1,
                    lines: vec![line],
                });
            }
        }
    }
    (total, groups)
}

/// One sensor's answer (its record and residual rows) or why it has none.
type SensorOutcome = Result<(SensorResult, Vec<ResidualRow>), SensorFailure>;

/// Locates sensor `i` of a data set on the reports its tracks cover at emission
/// ([`locate_screened`]); the reports left out while loading and while screening are
/// counted in the record with their reasons. With the covariance of an estimated wind
/// (m/s, east and north), the answer's own covariance includes it.
fn locate_sensor(
    ds: &Dataset,
    i: usize,
    s: &LocateSettings,
    residuals: bool,
    wind_cov: Option<&[[f64; 2]; 2]>,
) -> SensorOutcome {
    let sensor = &ds.sensors[i];
    let data = ds.sensor_data(i);
    let c = s.sound_speed();
    let line_of = |pass: usize, index: usize| {
        sensor
            .passes
            .get(pass)
            .and_then(|p| p.lines.get(index))
            .copied()
            .unwrap_or(0)
    };
    let load_skips = sensor
        .skipped
        .iter()
        .map(|k| (k.line, k.reason.code().to_string(), k.reason.to_string()));
    let screened_skips =
        |sk: &[senloc_core::screen::SkippedReport]| -> Vec<(usize, String, String)> {
            sk.iter()
                .map(|k| {
                    (
                        line_of(k.pass, k.index),
                        k.reason.code().to_string(),
                        k.reason.to_string(),
                    )
                })
                .collect()
        };
    let fail =
        |e: senloc_core::CoreError, n_reports: usize, skipped: Vec<(usize, String, String)>| {
            let (n_skipped, groups) = skip_groups(load_skips.clone().chain(skipped));
            SensorFailure {
                n_reports,
                n_skipped,
                skipped: groups,
                ..SensorFailure::new(data.sensor, e.to_string())
            }
        };
    let finish = |mut r: SensorResult, skipped: Vec<(usize, String, String)>| {
        let (n_skipped, groups) = skip_groups(load_skips.clone().chain(skipped));
        r.n_skipped = n_skipped;
        r.skipped = groups;
        r
    };
    match s.method {
        Method::Classic => {
            let sc = locate_screened(
                &data,
                c,
                |d| locate_classic(d, &s.classic),
                |m| ([m.x, m.y], None),
            );
            let used = data.n_reports() - sc.skipped.len();
            let skipped = screened_skips(&sc.skipped);
            match &sc.result {
                Ok(sol) => {
                    let kept = sc.kept(&data);
                    let r = classic_record(&kept, sol, s.classic.passes, c);
                    Ok((finish(r, skipped), Vec::new()))
                }
                Err(e) => Err(fail(e.clone(), used, skipped)),
            }
        }
        Method::Ml => {
            let sc = locate_screened(
                &data,
                c,
                |d| locate_ml(d, &s.ml),
                |m| ([m.x, m.y], Some(m.emission_times.clone())),
            );
            let used = data.n_reports() - sc.skipped.len();
            let skipped = screened_skips(&sc.skipped);
            match &sc.result {
                Ok(sol) => {
                    // Copied only where the wind's uncertainty is added to it: the
                    // common case, every sensor of a large field, stays a borrow.
                    let mut sol = std::borrow::Cow::Borrowed(sol);
                    if let Some(cw) = wind_cov {
                        // The wind's uncertainty moves the answer too: M Cw M^T.
                        if let Ok(share) = wind_share(&sc.kept(&data), &s.ml, &sol) {
                            senloc_core::ml::add_spread(&mut sol.to_mut().cov, &share.moves, cw, 3);
                        }
                    }
                    let sol = &*sol;
                    let rows = if residuals {
                        sol.residuals
                            .iter()
                            .filter_map(|r| {
                                let (p, _) = sc.original(r.pass, r.index)?;
                                Some(ResidualRow {
                                    sensor: data.sensor.to_string(),
                                    target: data.passes.get(p)?.target.to_string(),
                                    time: r.time,
                                    residual_deg: r.residual.to_degrees(),
                                    weight: r.weight,
                                    outlier: r.outlier,
                                })
                            })
                            .collect()
                    } else {
                        Vec::new()
                    };
                    Ok((finish(ml_record(data.sensor, sol), skipped), rows))
                }
                Err(e) => Err(fail(e.clone(), used, skipped)),
            }
        }
    }
}

/// The field's wind by Gauss-Newton over its sensors ([`solve_field_wind`]), each solved
/// screened, in parallel, at every step. Where the sensors do not fix it, the wind given
/// stands and the record says why. Returns the settings at the wind found.
pub fn estimate_wind(ds: &Dataset, s: &LocateSettings) -> (LocateSettings, WindMeta) {
    let given = s.ml.wind;
    let sound_speed = s.sound_speed();
    let f = solve_field_wind(given, |w| {
        let mut at = *s;
        at.ml.wind = w;
        let shares: Vec<Option<WindShare>> = (0..ds.sensors.len())
            .into_par_iter()
            .map(|i| {
                let data = ds.sensor_data(i);
                let sc = locate_screened(
                    &data,
                    sound_speed,
                    |d| locate_ml(d, &at.ml),
                    |m| ([m.x, m.y], Some(m.emission_times.clone())),
                );
                let sol = sc.result.as_ref().ok()?;
                wind_share(&sc.kept(&data), &at.ml, sol).ok()
            })
            .collect();
        shares.into_iter().flatten().collect()
    });
    let mut out = *s;
    out.ml.wind = f.wind;
    let given_text = format!(
        "{}, {} m/s",
        senloc_core::fmt::rounded(given[0], 1),
        senloc_core::fmt::rounded(given[1], 1)
    );
    let (cov, note) = match f.outcome {
        WindOutcome::Estimated { cov } => (Some(cov), None),
        WindOutcome::TooUncertain { sd } => (
            None,
            Some(format!(
                "the sensors fix the wind only to ± {} m/s: it is taken as given ({given_text}); \
                 more sensors, or passes in more directions, fix it",
                senloc_core::fmt::rounded(sd, 1)
            )),
        ),
        WindOutcome::NotFixed => (
            None,
            Some(format!(
                "the sensors do not fix the wind (fewer than two give it information): it is \
                 taken as given ({given_text})"
            )),
        ),
    };
    let meta = WindMeta {
        east_m_s: f.wind[0],
        north_m_s: f.wind[1],
        sd_east_m_s: cov.map(|m| m[0][0].sqrt()),
        sd_north_m_s: cov.map(|m| m[1][1].sqrt()),
        cov: cov.unwrap_or([[0.0; 2]; 2]),
        estimated: cov.is_some(),
        sensors: f.sensors,
        steps: f.steps,
        note,
    };
    (out, meta)
}

/// The field's median rms residual (degrees), over the finite values: `None` with fewer
/// than three of them, or a median of zero, where no sensor can be said to fit worse.
pub fn median_rms(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut rms: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    if rms.len() < 3 {
        return None;
    }
    rms.sort_by(f64::total_cmp);
    let median = rms[rms.len() / 2];
    (median > 0.0).then_some(median)
}

/// Gives a located sensor the warning the field's `median` (from [`median_rms`]) gives it
/// ([`Warning::WorseThanField`]), in place of any it had (last among its warnings). The
/// old one is found by its variant, so the record must still be typed: a front end
/// renders after this, never before.
pub fn flag_noisy(r: &mut SensorResult, median: Option<f64>) {
    r.warnings
        .retain(|w| !matches!(w.typed(), Some(Warning::WorseThanField { .. })));
    if let (Some(v), Some(m)) = (r.rms_residual_deg, median) {
        r.warnings.extend(worse_than_field(v, m).map(Note::Typed));
    }
}

/// Warns on the sensors whose rms residual is far above the field's median.
fn flag_noisy_sensors(done: &mut Located) {
    let median = median_rms(done.ok.iter().filter_map(|r| r.rms_residual_deg));
    for r in &mut done.ok {
        flag_noisy(r, median);
    }
}

/// A stop hook that never stops.
fn never_stop() -> bool {
    false
}

/// The outcome of every sensor of `which`, in that order, solved in parallel a wave at a
/// time and moved into the answer before the next: a field's records are held once (with
/// the outcomes of one wave beside them), never as a list of all outcomes and the answer
/// at once. `should_stop` is asked (on the calling thread) before each wave: `None` once it
/// says stop (a front end's interrupt, Python's Ctrl-C).
fn solve_in_waves_until(
    which: &[usize],
    solve: impl Fn(usize) -> SensorOutcome + Sync,
    should_stop: &dyn Fn() -> bool,
) -> Option<Located> {
    // Thousands of sensors a wave keep both threads busy to within a sensor's solve.
    const WAVE: usize = 4096;
    let mut done = Located::default();
    // Capacity untouched is memory never used: the located list may take every sensor.
    done.ok.reserve_exact(which.len());
    // One wave's outcomes, its room reused by every wave (its pages touched once).
    let mut out: Vec<SensorOutcome> = Vec::new();
    for wave in which.chunks(WAVE) {
        if should_stop() {
            return None;
        }
        wave.par_iter()
            .map(|&i| solve(i))
            .collect_into_vec(&mut out);
        for r in out.drain(..) {
            match r {
                Ok((v, rows)) => {
                    done.ok.push(v);
                    done.residuals.extend(rows);
                }
                Err(f) => done.failed.push(f),
            }
        }
    }
    Some(done)
}

/// Locates every sensor of a data set in its own plane, in parallel; the order of the
/// results is the order of the sensors in the file, whatever the thread count.
pub fn locate_planar(ds: &Dataset, s: &LocateSettings, residuals: bool) -> Located {
    locate_planar_sensors(ds, &all(ds), s, residuals, None, &never_stop).unwrap_or_default()
}

fn locate_planar_sensors(
    ds: &Dataset,
    which: &[usize],
    s: &LocateSettings,
    residuals: bool,
    wind_cov: Option<&[[f64; 2]; 2]>,
    should_stop: &dyn Fn() -> bool,
) -> Option<Located> {
    solve_in_waves_until(
        which,
        |i| locate_sensor(ds, i, s, residuals, wind_cov),
        should_stop,
    )
}

/// Every sensor of a data set, by index.
fn all(ds: &Dataset) -> Vec<usize> {
    (0..ds.sensors.len()).collect()
}

/// The settings with a given bias or a bias prior (against true north) turned into the
/// frame's, where true north is `convergence` (rad) off the frame's y axis.
fn settings_in_frame(s: &LocateSettings, convergence: f64) -> LocateSettings {
    let shift = |b: BiasMode| match b {
        BiasMode::Given(v) => BiasMode::Given(v - convergence),
        other => other,
    };
    let mut out = *s;
    out.classic.bias = shift(s.classic.bias);
    out.ml.bias = shift(s.ml.bias);
    out.ml.bias_prior = s.ml.bias_prior.map(|(m, sd)| (m - convergence, sd));
    out
}

/// [`locate_planar`] for a data set on the earth: each sensor's bias is against true north
/// at the sensor (the frame's y axis is true north only on the origin's meridian), and its
/// latitude and longitude are added. A given bias or bias prior is turned into the frame's
/// at the sensor's position from a first solve, then the sensor is solved again (the
/// convergence moves by 1e-7 rad per metre of position, so once is enough).
pub fn locate_on_earth(
    ds: &Dataset,
    s: &LocateSettings,
    residuals: bool,
    frame: &LocalFrame,
) -> Located {
    locate_on_earth_sensors(ds, &all(ds), s, residuals, frame, None, &never_stop)
        .unwrap_or_default()
}

fn locate_on_earth_sensors(
    ds: &Dataset,
    which: &[usize],
    s: &LocateSettings,
    residuals: bool,
    frame: &LocalFrame,
    wind_cov: Option<&[[f64; 2]; 2]>,
    should_stop: &dyn Fn() -> bool,
) -> Option<Located> {
    let given = match s.method {
        Method::Classic => !matches!(s.classic.bias, BiasMode::Estimate),
        Method::Ml => !matches!(s.ml.bias, BiasMode::Estimate) || s.ml.bias_prior.is_some(),
    };
    let solve = |i| {
        let on_earth = |r: &SensorResult| {
            let (lat, lon) = frame.ground_to_geodetic(r.x, r.y);
            (lat, lon, frame.convergence(lat, lon))
        };
        let first = locate_sensor(ds, i, s, residuals, wind_cov)?;
        let (mut r, rows) = if given {
            locate_sensor(
                ds,
                i,
                &settings_in_frame(s, on_earth(&first.0).2),
                residuals,
                wind_cov,
            )?
        } else {
            first
        };
        let (lat, lon, g) = on_earth(&r);
        r.bias_deg += g.to_degrees();
        r.lat = Some(lat);
        r.lon = Some(lon);
        r.origin_lat = Some(frame.origin_lat);
        r.origin_lon = Some(frame.origin_lon);
        r.ground_alt_m = Some(frame.origin_h);
        r.convergence_deg = Some(g.to_degrees());
        Ok((r, rows))
    };
    solve_in_waves_until(which, solve, should_stop)
}

/// Locates every sensor of a loaded data set: on the earth when it has a frame, in its
/// plane otherwise; each record carries the data set's UTC epoch when it has one.
pub fn locate(l: &Loaded, s: &LocateSettings, residuals: bool) -> Located {
    locate_until(l, s, residuals, &never_stop).unwrap_or_default()
}

/// [`locate`], asking `should_stop` (on the calling thread) between waves of sensors:
/// `None` when it said stop before the last (an interrupt).
pub fn locate_until(
    l: &Loaded,
    s: &LocateSettings,
    residuals: bool,
    should_stop: &dyn Fn() -> bool,
) -> Option<Located> {
    let mut done = locate_listed(l, &all(&l.dataset), s, residuals, should_stop)?;
    flag_noisy_sensors(&mut done);
    Some(done)
}

/// [`locate`] for some sensors of a loaded data set (indices into its sensors, answered in
/// that order), for a front end that keeps the answers of the others: each answer is the
/// one [`locate`] gives that sensor, less the warning of a sensor that fits far worse than
/// the field's median, which needs the whole field ([`median_rms`], [`flag_noisy`]). An
/// estimated wind is still estimated from every sensor of the data set.
pub fn locate_sensors(l: &Loaded, which: &[usize], s: &LocateSettings, residuals: bool) -> Located {
    let which: Vec<usize> = which
        .iter()
        .copied()
        .filter(|&i| i < l.dataset.sensors.len())
        .collect();
    locate_listed(l, &which, s, residuals, &never_stop).unwrap_or_default()
}

fn locate_listed(
    l: &Loaded,
    which: &[usize],
    s: &LocateSettings,
    residuals: bool,
    should_stop: &dyn Fn() -> bool,
) -> Option<Located> {
    let (s, wind) = if s.method == Method::Ml && s.ml.estimate_wind {
        let (s, w) = estimate_wind(&l.dataset, s);
        (s, Some(w))
    } else {
        (*s, None)
    };
    let s = &s;
    let wind_cov = wind.as_ref().filter(|w| w.estimated).map(|w| w.cov);
    let mut done = match &l.frame {
        Some(f) => locate_on_earth_sensors(
            &l.dataset,
            which,
            s,
            residuals,
            f,
            wind_cov.as_ref(),
            should_stop,
        )?,
        None => locate_planar_sensors(
            &l.dataset,
            which,
            s,
            residuals,
            wind_cov.as_ref(),
            should_stop,
        )?,
    };
    done.wind = wind;
    if let Some(e) = l.epoch {
        let t = senloc_io::time::format_utc(e);
        for r in &mut done.ok {
            r.time_epoch = Some(t.clone());
        }
    }
    Some(done)
}
