//! `senloc crlb`: the Cramér–Rao bound of each sensor, at its true position.

use super::locate::{load, sound_speed};
use crate::cli::{CrlbArgs, OutFormat};
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use serde::Serialize;
use std::io::Write;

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

pub fn run(a: &CrlbArgs) -> Result<(), Failure> {
    if !(a.sigma.is_finite() && a.sigma > 0.0) {
        return Err(Failure::Data(anyhow!(
            "--sigma {}: expected a bearing noise in degrees, greater than 0",
            a.sigma
        )));
    }
    let c = sound_speed(a.temperature, a.sound_speed.as_deref())?;
    let truth = senloc_io::read_truth(&a.truth).data_err()?;
    let ds = load(&a.reports, &a.track)?;
    let mut rows = Vec::new();
    for (i, s) in ds.sensors.iter().enumerate() {
        let Some(t) = truth.iter().find(|t| t.sensor == s.id) else {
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
