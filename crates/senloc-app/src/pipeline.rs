//! Locating every sensor of a data set: in parallel, planar or on the earth, into the
//! result records every output format writes.

use rayon::prelude::*;
use senloc_core::classic::{BiasMode, ClassicSolution, locate_classic};
use senloc_core::ml::{MlSolution, locate_ml};
use senloc_io::geo::LocalFrame;
use senloc_io::{Dataset, Ellipse95, Loaded, ResidualRow, SensorFailure, SensorResult};

use crate::settings::{LocateSettings, Method};

/// Everything the locators found, sensors in the order of the reports file.
#[derive(Debug, Default, Clone)]
pub struct Located {
    pub ok: Vec<SensorResult>,
    pub failed: Vec<SensorFailure>,
    /// Each report's residual, when asked for (ml).
    pub residuals: Vec<ResidualRow>,
}

/// The output record of an ml solution.
pub fn ml_record(id: &str, s: &MlSolution) -> SensorResult {
    let e = s.ellipse95();
    SensorResult {
        id: id.to_string(),
        x: s.x,
        y: s.y,
        bias_deg: s.bias.to_degrees(),
        n_reports: s.n_reports,
        method: Method::Ml.name().into(),
        bias_estimated: s.bias_estimated,
        sd_x: Some(s.cov[0][0].sqrt()),
        sd_y: Some(s.cov[1][1].sqrt()),
        cov_xy: Some(s.cov[0][1]),
        sd_bias_deg: s.bias_estimated.then(|| s.cov[2][2].sqrt().to_degrees()),
        ellipse95: Some(Ellipse95 {
            semi_major_m: e.semi_major,
            semi_minor_m: e.semi_minor,
            orientation_deg: e.orientation.to_degrees(),
        }),
        sigma_deg: Some(s.sigma.to_degrees()),
        rms_residual_deg: Some(s.rms_residual.to_degrees()),
        iterations: Some(s.iterations),
        converged: Some(s.converged),
        warnings: s.warnings.iter().map(ToString::to_string).collect(),
        ..SensorResult::default()
    }
}

/// The output record of a 1975 solution; `passes` is the NPASS it ran with.
pub fn classic_record(id: &str, s: &ClassicSolution, passes: usize) -> SensorResult {
    SensorResult {
        id: id.to_string(),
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
        ..SensorResult::default()
    }
}

type One = Result<(SensorResult, Vec<ResidualRow>), SensorFailure>;

/// Locates sensor `i` of a data set.
fn locate_one(ds: &Dataset, i: usize, s: &LocateSettings, residuals: bool) -> One {
    let data = ds.sensor_data(i);
    let fail = |e: senloc_core::CoreError| SensorFailure {
        id: data.sensor.to_string(),
        error: e.to_string(),
    };
    match s.method {
        Method::Classic => locate_classic(&data, &s.classic)
            .map(|sol| {
                (
                    classic_record(data.sensor, &sol, s.classic.passes),
                    Vec::new(),
                )
            })
            .map_err(fail),
        Method::Ml => locate_ml(&data, &s.ml)
            .map(|sol| {
                let rows = if residuals {
                    sol.residuals
                        .iter()
                        .map(|r| ResidualRow {
                            sensor: data.sensor.to_string(),
                            target: data.passes[r.pass].target.to_string(),
                            time: r.time,
                            residual_deg: r.residual.to_degrees(),
                            weight: r.weight,
                            outlier: r.outlier,
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                (ml_record(data.sensor, &sol), rows)
            })
            .map_err(fail),
    }
}

fn collect(out: Vec<One>) -> Located {
    let mut done = Located::default();
    for r in out {
        match r {
            Ok((v, rows)) => {
                done.ok.push(v);
                done.residuals.extend(rows);
            }
            Err(f) => done.failed.push(f),
        }
    }
    done
}

/// Locates every sensor of a data set in its own plane, in parallel; the order of the
/// results is the order of the sensors in the file, whatever the thread count.
pub fn locate_planar(ds: &Dataset, s: &LocateSettings, residuals: bool) -> Located {
    collect(
        (0..ds.sensors.len())
            .into_par_iter()
            .map(|i| locate_one(ds, i, s, residuals))
            .collect(),
    )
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
    let given = match s.method {
        Method::Classic => !matches!(s.classic.bias, BiasMode::Estimate),
        Method::Ml => !matches!(s.ml.bias, BiasMode::Estimate) || s.ml.bias_prior.is_some(),
    };
    let out: Vec<One> = (0..ds.sensors.len())
        .into_par_iter()
        .map(|i| {
            let on_earth = |r: &SensorResult| {
                let (lat, lon) = frame.ground_to_geodetic(r.x, r.y);
                (lat, lon, frame.convergence(lat, lon))
            };
            let first = locate_one(ds, i, s, residuals)?;
            let (mut r, rows) = if given {
                locate_one(
                    ds,
                    i,
                    &settings_in_frame(s, on_earth(&first.0).2),
                    residuals,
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
        })
        .collect();
    collect(out)
}

/// Locates every sensor of a loaded data set: on the earth when it has a frame, in its
/// plane otherwise; each record carries the data set's UTC epoch when it has one.
pub fn locate(l: &Loaded, s: &LocateSettings, residuals: bool) -> Located {
    let mut done = match &l.frame {
        Some(f) => locate_on_earth(&l.dataset, s, residuals, f),
        None => locate_planar(&l.dataset, s, residuals),
    };
    if let Some(e) = l.epoch {
        let t = senloc_io::time::format_utc(e);
        for r in &mut done.ok {
            r.time_epoch = Some(t.clone());
        }
    }
    done
}
