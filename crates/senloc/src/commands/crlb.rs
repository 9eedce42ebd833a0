//! `senloc crlb`: the Cramér–Rao bound of each sensor, at its true position.

use super::input::{EstimateArg, InputArgs, ModelArgs, SoundArgs};
use super::locate::NoiseArg;
use crate::cli::OutFormat;
use crate::exit::{Failure, OtherContext};
use anyhow::anyhow;
use std::io::Write;
use std::path::PathBuf;

/// One sensor's bound. Field names are a contract, like `locate`'s.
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
    if senloc_app::crlb::check_sigma(a.sigma).is_err() {
        return Err(Failure::Data(anyhow!(
            "--sigma {}: {}",
            senloc_core::fmt::number(a.sigma),
            senloc_app::crlb::CrlbError::Sigma
        )));
    }
    let c = a.sound.speed();
    let mut options = a.input.load_options();
    options.track_sigma_from_hdop = a.model.hdop_uere();
    let loaded = a.input.load_with(&options)?;
    let model = senloc_app::crlb::bound_model(
        c,
        a.bias_known,
        &senloc_app::options::LocateOptions {
            noise_model: match a.noise_model {
                NoiseArg::Constant => senloc_app::options::NoiseModelName::Constant,
                NoiseArg::Range => senloc_app::options::NoiseModelName::Range,
                NoiseArg::Elevation => senloc_app::options::NoiseModelName::Elevation,
            },
            estimate_clock: a.model.estimates(EstimateArg::Clock),
            wind: a.model.wind,
            sensor_height: a.model.sensor_height,
            track_sigma: a.model.track_sigma.map(|t| match t {
                super::input::TrackSigmaArg::Metres(m) => {
                    senloc_app::options::TrackSigma::Metres(m)
                }
                super::input::TrackSigmaArg::Hdop { uere } => {
                    senloc_app::options::TrackSigma::Hdop { uere }
                }
            }),
            ..senloc_app::options::LocateOptions::default()
        },
    );
    let wind_unknown = a.model.estimates(EstimateArg::Wind);
    let ds = &loaded.dataset;
    let truth =
        senloc_io::truth::read_truth_in_frame(&a.truth, loaded.truth_frame(), ds.track_extent())
            .map_err(super::input::input_failure)?;
    let bounds = senloc_app::crlb::crlb(&loaded, &truth, a.sigma, &model, wind_unknown).map_err(
        |e| match e {
            senloc_app::crlb::CrlbError::Sigma => Failure::Data(anyhow!(
                "--sigma {}: {e}",
                senloc_core::fmt::number(a.sigma)
            )),
            senloc_app::crlb::CrlbError::WindNotFixed => {
                Failure::Data(anyhow!("--estimate wind: {e}"))
            }
            other => Failure::Data(anyhow!(other)),
        },
    )?;
    for id in &bounds.no_truth {
        eprintln!(
            "senloc: warning: sensor {} has reports but no row in {}",
            senloc_io::error::show_value(id),
            a.truth.display()
        );
    }
    let rows = &bounds.rows;
    let clock = model.clock_unknown;
    let mut out = Vec::new();
    match a.format {
        OutFormat::Json => {
            let doc = senloc_app::crlb::bounds_json(&bounds);
            serde_json::to_writer_pretty(&mut out, &doc).other_ctx("formatting")?;
            out.push(b'\n');
        }
        OutFormat::Csv => {
            out.extend_from_slice(
                b"id,n_reports,bias_known,sigma_deg,crlb_rmse_m,sd_x,sd_y,cov_xy,sd_bias_deg",
            );
            out.extend_from_slice(if clock { b",sd_clock_s\n" } else { b"\n" });
            for r in rows {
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
