//! `senloc fix`: emitter fixes from bearings taken at known stations (Lenth 1981).

use crate::cli::{FixArgs, FixEstimatorArg, OutFormat};
use crate::exit::{DataContext, Failure, OtherContext};
use anyhow::anyhow;
use senloc_core::fix::{FixEstimator, fix};
use senloc_io::{Ellipse95, SensorFailure};
use serde::Serialize;
use std::io::Write;

/// One fix. Field names are a contract: extend, never rename.
#[derive(Debug, Serialize)]
struct FixRow {
    group: String,
    x: f64,
    y: f64,
    sd_x: Option<f64>,
    sd_y: Option<f64>,
    cov_xy: Option<f64>,
    ellipse95: Option<Ellipse95>,
    n: usize,
    kappa: Option<f64>,
    estimator: &'static str,
    iterations: usize,
    converged: bool,
}

pub fn run(a: &FixArgs) -> Result<(), Failure> {
    if !(a.tuning.is_finite() && a.tuning > 0.0) {
        return Err(Failure::Data(anyhow!(
            "--tuning {}: expected a positive constant",
            a.tuning
        )));
    }
    let (est, name) = match a.estimator {
        FixEstimatorArg::Mle => (FixEstimator::Mle, "mle"),
        FixEstimatorArg::Huber => (FixEstimator::Huber(a.tuning), "huber"),
        FixEstimatorArg::Andrews => (FixEstimator::Andrews(a.tuning), "andrews"),
        FixEstimatorArg::Lsq => (FixEstimator::Lsq, "lsq"),
    };
    let groups = senloc_io::read_observations(&a.observations).data_err()?;
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    for g in &groups {
        match fix(&g.bearings, est) {
            Ok(f) => {
                let e = f.ellipse95();
                rows.push(FixRow {
                    group: g.group.clone(),
                    x: f.x,
                    y: f.y,
                    sd_x: f.cov.map(|c| c[0][0].sqrt()),
                    sd_y: f.cov.map(|c| c[1][1].sqrt()),
                    cov_xy: f.cov.map(|c| c[0][1]),
                    ellipse95: e.map(|e| Ellipse95 {
                        semi_major_m: e.semi_major,
                        semi_minor_m: e.semi_minor,
                        orientation_deg: e.orientation.to_degrees(),
                    }),
                    n: f.n,
                    kappa: f.kappa.is_finite().then_some(f.kappa),
                    estimator: name,
                    iterations: f.iterations,
                    converged: f.converged,
                });
            }
            Err(e) => failed.push(SensorFailure::new(g.group.clone(), e.to_string())),
        }
    }
    let mut out = Vec::new();
    match a.format {
        OutFormat::Json => {
            serde_json::to_writer_pretty(
                &mut out,
                &serde_json::json!({ "fixes": rows, "failed": failed }),
            )
            .other_ctx("formatting")?;
            out.push(b'\n');
        }
        OutFormat::Csv => {
            out.extend_from_slice(
                b"group,x,y,sd_x,sd_y,cov_xy,ellipse95_semi_major_m,ellipse95_semi_minor_m,\
                  ellipse95_orientation_deg,n,kappa,estimator,iterations,converged\n",
            );
            let o = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
            for r in &rows {
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    r.group,
                    r.x,
                    r.y,
                    o(r.sd_x),
                    o(r.sd_y),
                    o(r.cov_xy),
                    o(r.ellipse95.map(|e| e.semi_major_m)),
                    o(r.ellipse95.map(|e| e.semi_minor_m)),
                    o(r.ellipse95.map(|e| e.orientation_deg)),
                    r.n,
                    o(r.kappa),
                    r.estimator,
                    r.iterations,
                    r.converged
                );
            }
        }
    }
    super::emit(&out, a.output.as_deref())?;
    for f in &failed {
        eprintln!(
            "senloc: {}: group '{}': {}",
            a.observations.display(),
            f.id,
            f.error
        );
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Failure::Data(anyhow!(
            "{} of {} groups could not be fixed (the others are in the output)",
            failed.len(),
            groups.len()
        )))
    }
}
