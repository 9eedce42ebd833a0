//! `senloc crlb`: the Cramér–Rao bound of each sensor, at its true position.

use super::input::{EstimateArg, InputArgs, ModelArgs, SoundArgs};
use super::locate::NoiseArg;
use crate::cli::OutFormat;
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use serde::Serialize;
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;

/// One sensor's bound. Field names are a contract, like `locate`'s.
#[derive(Debug, Serialize)]
struct BoundRow {
    id: String,
    n_reports: usize,
    bias_known: bool,
    sigma_deg: f64,
    crlb_rmse_m: f64,
    sd_x: f64,
    sd_y: f64,
    cov_xy: f64,
    sd_bias_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sd_clock_s: Option<f64>,
}

/// The bound of the field's wind, with `--estimate wind`.
#[derive(Debug, Serialize)]
struct WindBound {
    east_m_s: f64,
    north_m_s: f64,
    sd_east_m_s: f64,
    sd_north_m_s: f64,
    cov: [[f64; 2]; 2],
    sensors: usize,
}

/// The Cramér–Rao bound at each sensor's true position, in the same frame as `locate`.
#[derive(Debug, clap::Args)]
pub(crate) struct CrlbArgs {
    /// Truth CSV as `senloc simulate` writes it: sensor, x, y (m, in the data's frame) or
    /// sensor, lat, lon (WGS84, e.g. truth-latlon.csv), optional bias_deg.
    #[arg(long)]
    pub truth: PathBuf,
    /// The reports, the tracks and their frame, exactly as for `locate` (the bearings are
    /// not used, only the reception times; a `sigma` column overrides --sigma per report).
    #[command(flatten)]
    pub input: InputArgs,
    /// Bearing noise, degrees.
    #[arg(long)]
    pub sigma: f64,
    /// The bound with the bias known (default: unknown).
    #[arg(long)]
    pub bias_known: bool,
    #[command(flatten)]
    pub sound: SoundArgs,
    /// The model beyond the 1975 report's, as for `locate`: with `--estimate clock` the
    /// clock offset is an unknown, with `--estimate wind` the field's wind is (the bound of
    /// every sensor then includes the wind's uncertainty), `--track-sigma` adds the track's
    /// GPS error.
    #[command(flatten)]
    pub model: ModelArgs,
    /// How the bearing noise depends on the geometry, as for `locate`.
    #[arg(long, value_enum, default_value_t = NoiseArg::Constant)]
    pub noise_model: NoiseArg,
    #[arg(long, value_enum, default_value_t = OutFormat::Json)]
    pub format: OutFormat,
}

pub(crate) fn run(a: &CrlbArgs) -> Result<(), Failure> {
    if !(a.sigma.is_finite() && a.sigma > 0.0 && a.sigma <= 180.0) {
        return Err(Failure::Data(anyhow!(
            "--sigma {}: expected a bearing noise in degrees, greater than 0 and at most 180",
            senloc_core::fmt::number(a.sigma)
        )));
    }
    let c = a.sound.speed();
    let mut options = a.input.load_options();
    options.track_sigma_from_hdop = a.model.hdop_uere();
    let loaded = a.input.load_with(&options)?;
    let model = senloc_core::bound::BoundModel {
        medium: senloc_core::ml::Medium {
            c,
            wind: a.model.wind.unwrap_or([0.0, 0.0]),
            sensor_z: a.model.sensor_height.unwrap_or(0.0),
        },
        bias_known: a.bias_known,
        clock_unknown: a.model.estimates(EstimateArg::Clock),
        clock_offset: 0.0,
        noise: match a.noise_model {
            NoiseArg::Constant => senloc_core::ml::NoiseModel::Constant,
            NoiseArg::Range => senloc_core::ml::NoiseModel::SqrtRange,
            NoiseArg::Elevation => senloc_core::ml::NoiseModel::Elevation,
        },
        track_sigma: a.model.track_sigma_m(),
    };
    let wind_unknown = a.model.estimates(EstimateArg::Wind);
    let ds = &loaded.dataset;
    let truth =
        senloc_io::truth::read_truth_in_frame(&a.truth, loaded.truth_frame(), ds.track_extent())
            .map_err(super::input::input_failure)?;
    let by_id: HashMap<&str, &senloc_io::TruthRow> =
        truth.iter().map(|t| (t.sensor.as_str(), t)).collect();
    let mut rows = Vec::new();
    let mut infos = Vec::new();
    for (i, s) in ds.sensors.iter().enumerate() {
        let Some(t) = by_id.get(s.id.as_str()) else {
            eprintln!(
                "senloc: warning: sensor {} has reports but no row in {}",
                senloc_io::error::show_value(&s.id),
                a.truth.display()
            );
            continue;
        };
        let data = ds.sensor_data(i);
        let info = senloc_core::bound::information(&data, t.x, t.y, a.sigma.to_radians(), &model)
            .data_ctx(format!("sensor {}", senloc_io::error::show_value(&s.id)))?;
        let b = senloc_core::bound::crlb_with(&data, t.x, t.y, a.sigma.to_radians(), &model)
            .data_ctx(format!("sensor {}", senloc_io::error::show_value(&s.id)))?;
        infos.push(info);
        rows.push(BoundRow {
            id: s.id.clone(),
            n_reports: data.n_reports(),
            bias_known: a.bias_known,
            sigma_deg: a.sigma,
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
        let fb = senloc_core::bound::field_bound(&infos).ok_or_else(|| {
            Failure::Data(anyhow!(
                "--estimate wind: these sensors' reports do not fix the wind (it needs sensors \
                 on both sides of passes in more than one direction)"
            ))
        })?;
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
    let clock = model.clock_unknown;
    let mut out = Vec::new();
    match a.format {
        OutFormat::Json => {
            let doc = match &wind {
                Some(w) => serde_json::json!({ "bounds": rows, "wind": w }),
                None => serde_json::json!({ "bounds": rows }),
            };
            serde_json::to_writer_pretty(&mut out, &doc).other_ctx("formatting")?;
            out.push(b'\n');
        }
        OutFormat::Csv => {
            out.extend_from_slice(
                b"id,n_reports,bias_known,sigma_deg,crlb_rmse_m,sd_x,sd_y,cov_xy,sd_bias_deg",
            );
            out.extend_from_slice(if clock { b",sd_clock_s\n" } else { b"\n" });
            for r in &rows {
                let _ = write!(
                    out,
                    "{},{},{},{},{},{},{},{},{}",
                    senloc_io::write::csv_text(&r.id),
                    r.n_reports,
                    r.bias_known,
                    r.sigma_deg,
                    r.crlb_rmse_m,
                    r.sd_x,
                    r.sd_y,
                    r.cov_xy,
                    r.sd_bias_deg.map(|v| v.to_string()).unwrap_or_default()
                );
                if clock {
                    let _ = write!(
                        out,
                        ",{}",
                        r.sd_clock_s.map(|v| v.to_string()).unwrap_or_default()
                    );
                }
                out.push(b'\n');
            }
        }
    }
    super::emit(&out, None)
}
