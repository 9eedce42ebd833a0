//! `senloc fix`: emitter fixes from bearings taken at known stations (Lenth 1981); the
//! flags become [`senloc_app::fix::FixSettings`], the library fixes every group.

use crate::cli::{FixArgs, FixEstimatorArg, FixFormatArg};
use crate::exit::{DataContext, Failure};
use anyhow::anyhow;
use senloc_app::fix::{FixFormat, FixOutputError, FixSettings, FixStatus, GroupOutcome};
use senloc_core::fix::{FixEstimator, FixOptions};
use std::io::IsTerminal;

impl From<FixFormatArg> for FixFormat {
    fn from(f: FixFormatArg) -> Self {
        match f {
            FixFormatArg::Json => FixFormat::Json,
            FixFormatArg::Csv => FixFormat::Csv,
            FixFormatArg::Geojson => FixFormat::Geojson,
            FixFormatArg::Kml => FixFormat::Kml,
            FixFormatArg::Table => FixFormat::Table,
        }
    }
}

fn parse_origin(s: &str) -> Result<(f64, f64), Failure> {
    let bad = |why: &str| {
        Failure::Data(anyhow!(
            "--origin '{s}': {why}; expected LAT,LON in degrees, e.g. 45.07,7.68"
        ))
    };
    let (a, b) = s.split_once(',').ok_or_else(|| bad("no comma"))?;
    let lat: f64 = a
        .trim()
        .parse()
        .map_err(|_| bad("the latitude is not a number"))?;
    let lon: f64 = b
        .trim()
        .parse()
        .map_err(|_| bad("the longitude is not a number"))?;
    senloc_io::geo::check_geodetic(lat, lon, 0.0).map_err(|e| bad(&e.to_string()))?;
    Ok((lat, lon))
}

/// The settings of `fix`'s flags.
fn settings(a: &FixArgs) -> Result<FixSettings, Failure> {
    if !(a.tuning.is_finite() && a.tuning > 0.0) {
        return Err(Failure::Data(anyhow!(
            "--tuning {}: expected a positive constant",
            a.tuning
        )));
    }
    if let Some(s) = a.sigma {
        if !(s.is_finite() && s > 0.0 && s < 90.0) {
            return Err(Failure::Data(anyhow!(
                "--sigma {s}: expected the bearing error in degrees, above 0 and below 90"
            )));
        }
    }
    let estimator = match a.estimator {
        FixEstimatorArg::Mle => FixEstimator::Mle,
        FixEstimatorArg::Huber => FixEstimator::Huber(a.tuning),
        FixEstimatorArg::Andrews => FixEstimator::Andrews(a.tuning),
        FixEstimatorArg::Lsq => FixEstimator::Lsq,
    };
    let options = FixOptions {
        estimator,
        sigma: a.sigma.map(f64::to_radians),
        ..FixOptions::default()
    };
    options.validate().data_err()?;
    Ok(FixSettings {
        options,
        sigma_deg: a.sigma,
        origin: a.origin.as_deref().map(parse_origin).transpose()?,
    })
}

pub(super) fn run(a: &FixArgs) -> Result<(), Failure> {
    if let Some(out) = &a.output {
        senloc_io::files::check_outputs(
            &[("--observations", a.observations.as_path())],
            &[("--output", out.as_path())],
        )
        .map_err(|e| Failure::Data(anyhow!(e)))?;
    }
    let settings = settings(a)?;
    let format = match a.format {
        Some(f) => FixFormat::from(f),
        None if a.output.is_none() && std::io::stdout().is_terminal() => FixFormat::Table,
        None => FixFormat::Json,
    };
    if a.rays && !format.is_geographic() {
        return Err(Failure::Data(anyhow!(
            "--rays draws the bearing rays in --format geojson or kml"
        )));
    }
    let obs = senloc_io::read_observations(&a.observations).map_err(super::input::input_failure)?;
    if format.is_geographic() && !obs.geodetic && settings.origin.is_none() {
        return Err(Failure::Data(anyhow!(
            "--format {} places the fixes on the earth, but the stations are x, y in local \
             metres: give --origin LAT,LON, the WGS84 point where x = y = 0 (or the \
             stations as lat, lon)",
            format.name()
        )));
    }
    let run = senloc_app::fix::fix_observations(obs, &settings).data_err()?;
    let buf = senloc_app::fix::format_fixes(&run, format, a.rays).map_err(|e| match e {
        FixOutputError::NoOrigin { .. } => Failure::Data(anyhow!(e)),
        FixOutputError::Io(e) => Failure::Other(anyhow!(e).context("formatting the fixes")),
    })?;
    super::emit(&buf, a.output.as_deref())?;
    // The table shows every reason and warning; the other formats get them on stderr.
    let file = a.observations.display();
    if format != FixFormat::Table || a.output.is_some() {
        for o in &run.outcomes {
            match o {
                GroupOutcome::Fixed(r) => {
                    if let Some(reason) = &r.reason {
                        eprintln!("senloc: {file}: group '{}': unreliable: {reason}", r.group);
                    }
                    for w in &r.warnings {
                        eprintln!("senloc: warning: {file}: group '{}': {w}", r.group);
                    }
                }
                GroupOutcome::Failed(f) => {
                    eprintln!("senloc: {file}: group '{}': failed: {}", f.group, f.error);
                }
            }
        }
    }
    let s = run.summary();
    if s.located == s.groups {
        return Ok(());
    }
    debug_assert!(
        run.outcomes
            .iter()
            .any(|o| o.status() != FixStatus::Located)
    );
    Err(Failure::Partial(anyhow!(
        "{} groups: {} located, {} unreliable, {} failed (every group is in the output with \
         its status)",
        s.groups,
        s.located,
        s.unreliable,
        s.failed
    )))
}
