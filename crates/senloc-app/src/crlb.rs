//! The Cramér–Rao bound of each sensor of a loaded data set at its true position
//! (`senloc crlb`, and the Python package's `crlb`): the bounds, the field's wind bound when
//! the wind is an unknown, and the sensors the truth leaves out.

use std::collections::HashMap;

use senloc_core::bound::{BoundModel, crlb_with, field_bound, information};
use senloc_io::{Loaded, TruthRow};
use serde::Serialize;

/// The bound of one sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundRow {
    pub id: String,
    pub n_reports: usize,
    pub bias_known: bool,
    pub sigma_deg: f64,
    pub crlb_rmse_m: f64,
    pub sd_x: f64,
    pub sd_y: f64,
    pub cov_xy: f64,
    pub sd_bias_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sd_clock_s: Option<f64>,
}

/// The bound of the field's wind, when it is an unknown.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindBound {
    pub east_m_s: f64,
    pub north_m_s: f64,
    pub sd_east_m_s: f64,
    pub sd_north_m_s: f64,
    pub cov: [[f64; 2]; 2],
    pub sensors: usize,
}

/// Every bound of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    pub rows: Vec<BoundRow>,
    pub wind: Option<WindBound>,
    /// The sensors with reports but no row in the truth (left out).
    pub no_truth: Vec<String>,
}

/// Why the bounds could not be had.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CrlbError {
    /// The bearing noise is not a number of degrees in (0, 180].
    #[error("expected a bearing noise in degrees, greater than 0 and at most 180")]
    Sigma,
    /// A sensor's bound failed (its id, why).
    #[error("sensor {0}: {1}")]
    Sensor(String, String),
    /// The wind is an unknown but the sensors' reports do not fix it.
    #[error(
        "these sensors' reports do not fix the wind (it needs sensors on both sides of passes \
         in more than one direction)"
    )]
    WindNotFixed,
}

/// The bounds of every sensor of `loaded` with a row in `truth` (in its frame), bearing
/// noise `sigma_deg`, the model `model`; with `wind_unknown` the field's wind is an unknown
/// shared by the sensors.
pub fn crlb(
    loaded: &Loaded,
    truth: &[TruthRow],
    sigma_deg: f64,
    model: &BoundModel,
    wind_unknown: bool,
) -> Result<Bounds, CrlbError> {
    check_sigma(sigma_deg)?;
    let ds = &loaded.dataset;
    let by_id: HashMap<&str, &TruthRow> = truth.iter().map(|t| (t.sensor.as_str(), t)).collect();
    let mut rows = Vec::new();
    let mut infos = Vec::new();
    let mut no_truth = Vec::new();
    let sensor_err = |id: &str, e: senloc_core::CoreError| {
        CrlbError::Sensor(senloc_io::error::show_value(id), e.to_string())
    };
    for (i, s) in ds.sensors.iter().enumerate() {
        let Some(t) = by_id.get(s.id.as_str()) else {
            no_truth.push(s.id.clone());
            continue;
        };
        let data = ds.sensor_data(i);
        let info = information(&data, t.x, t.y, sigma_deg.to_radians(), model)
            .map_err(|e| sensor_err(&s.id, e))?;
        let b = crlb_with(&data, t.x, t.y, sigma_deg.to_radians(), model)
            .map_err(|e| sensor_err(&s.id, e))?;
        infos.push(info);
        rows.push(BoundRow {
            id: s.id.clone(),
            n_reports: data.n_reports(),
            bias_known: model.bias_known,
            sigma_deg,
            crlb_rmse_m: b.rmse,
            sd_x: b.cov_xy[0][0].sqrt(),
            sd_y: b.cov_xy[1][1].sqrt(),
            cov_xy: b.cov_xy[0][1],
            sd_bias_deg: b.sd_bias.map(f64::to_degrees),
            sd_clock_s: b.sd_clock,
        });
    }
    let mut wind = None;
    if wind_unknown {
        let fb = field_bound(&infos).ok_or(CrlbError::WindNotFixed)?;
        for (r, b) in rows.iter_mut().zip(&fb.sensors) {
            if let Some(b) = b {
                r.crlb_rmse_m = b.rmse;
                r.sd_x = b.cov_xy[0][0].sqrt();
                r.sd_y = b.cov_xy[1][1].sqrt();
                r.cov_xy = b.cov_xy[0][1];
                r.sd_bias_deg = b.sd_bias.map(f64::to_degrees);
                r.sd_clock_s = b.sd_clock;
            }
        }
        wind = Some(WindBound {
            east_m_s: model.medium.wind[0],
            north_m_s: model.medium.wind[1],
            sd_east_m_s: fb.wind_cov[0][0].sqrt(),
            sd_north_m_s: fb.wind_cov[1][1].sqrt(),
            cov: fb.wind_cov,
            sensors: fb.sensors.iter().filter(|b| b.is_some()).count(),
        });
    }
    Ok(Bounds {
        rows,
        wind,
        no_truth,
    })
}

/// The bound's model of a run's options: the sound speed (m/s; infinite for none), whether
/// the bias is known, and the model options of `o` (wind, sensor height, clock, noise
/// model, track error), as `locate` takes them.
pub fn bound_model(
    sound_speed: f64,
    bias_known: bool,
    o: &crate::options::LocateOptions,
) -> BoundModel {
    use crate::options::NoiseModelName;
    use senloc_core::ml::NoiseModel;
    BoundModel {
        medium: senloc_core::ml::Medium {
            c: sound_speed,
            wind: o.wind.unwrap_or([0.0, 0.0]),
            sensor_z: o.sensor_height.unwrap_or(0.0),
        },
        bias_known,
        clock_unknown: o.estimate_clock,
        clock_offset: 0.0,
        noise: match o.noise_model {
            NoiseModelName::Constant => NoiseModel::Constant,
            NoiseModelName::Range => NoiseModel::SqrtRange,
            NoiseModelName::Elevation => NoiseModel::Elevation,
        },
        track_sigma: o.track_sigma_m(),
    }
}

/// Refuses a bearing noise that is not a number of degrees in (0, 180].
pub fn check_sigma(sigma_deg: f64) -> Result<(), CrlbError> {
    if sigma_deg.is_finite() && sigma_deg > 0.0 && sigma_deg <= 180.0 {
        Ok(())
    } else {
        Err(CrlbError::Sigma)
    }
}

/// The JSON document of the bounds, as `senloc crlb --format json` writes it.
pub fn bounds_json(b: &Bounds) -> serde_json::Value {
    match &b.wind {
        Some(w) => serde_json::json!({ "bounds": b.rows, "wind": w }),
        None => serde_json::json!({ "bounds": b.rows }),
    }
}
