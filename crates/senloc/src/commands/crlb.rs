//! `senloc crlb`: the Cramér–Rao bound of each sensor, at its true position.

use super::input::{InputArgs, SoundArgs};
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
    let loaded = a.input.load_with(&a.input.load_options())?;
    let ds = &loaded.dataset;
    let truth = senloc_io::truth::read_truth_in(&a.truth, loaded.truth_frame(), ds.track_extent())
        .map_err(super::input::input_failure)?;
    let by_id: HashMap<&str, &senloc_io::TruthRow> =
        truth.iter().map(|t| (t.sensor.as_str(), t)).collect();
    let mut rows = Vec::new();
    for (i, s) in ds.sensors.iter().enumerate() {
        let Some(t) = by_id.get(s.id.as_str()) else {
            eprintln!(
                "senloc: warning: sensor '{}' has reports but no row in {}",
                s.id,
                a.truth.display()
            );
            continue;
        };
        let data = ds.sensor_data(i);
        let b = senloc_core::bound::crlb(&data, t.x, t.y, a.sigma.to_radians(), c, a.bias_known)
            .data_ctx(format!("sensor '{}'", s.id))?;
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
        });
    }
    let mut out = Vec::new();
    match a.format {
        OutFormat::Json => {
            serde_json::to_writer_pretty(&mut out, &serde_json::json!({ "bounds": rows }))
                .other_ctx("formatting")?;
            out.push(b'\n');
        }
        OutFormat::Csv => {
            out.extend_from_slice(
                b"id,n_reports,bias_known,sigma_deg,crlb_rmse_m,sd_x,sd_y,cov_xy,sd_bias_deg\n",
            );
            for r in &rows {
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{}",
                    r.id,
                    r.n_reports,
                    r.bias_known,
                    r.sigma_deg,
                    r.crlb_rmse_m,
                    r.sd_x,
                    r.sd_y,
                    r.cov_xy,
                    r.sd_bias_deg.map(|v| v.to_string()).unwrap_or_default()
                );
            }
        }
    }
    super::emit(&out, None)
}
