//! `senloc track`: the paths of targets nobody logged, from the reports of a located
//! field (its results JSON), with each point's 95% ellipse carrying the field's own
//! uncertainty; gaps where too few sensors, or too narrow an angle, hear the target.

use crate::commands::input::SoundArgs;
use crate::commands::locate::LossArg;
use crate::exit::{Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::settings::LossName;
use senloc_app::tracking::{TrackRun, TrackSettings, gap_words, track_geojson, track_reports};
use senloc_core::ml::Medium;
use std::path::PathBuf;

/// Output formats of `track`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TrackFormat {
    /// CSV: target, t, x, y, vx, vy, sds, the 95% ellipse, status and gap reason.
    Csv,
    /// A GeoJSON FeatureCollection: each path's tracked runs, its gaps (apart), and 95%
    /// ellipses along it.
    Geojson,
}

const TRACK_AFTER_HELP: &str = "\
The path is a cubic B-spline in x(t), y(t) (knots every 4 s, wider where reports are
sparse), fitted by maximum likelihood with the exact propagation delay and a robust loss.
Each point's covariance carries every sensor's (x, y, bias) covariance from the field's
results (sd_x, sd_y, cov_xy, sd_bias_deg); sd_x_exact, sd_y_exact are what it would be
with the sensors taken as exact. A span heard by fewer than two sensors, or only at a
crossing angle under --min-crossing, is a gap: its rows give the reason and no position.

Exit codes: 0 every target tracked over its whole record; 3 the paths were written but a
target has a gap, failed or did not converge, or a sensor or report was left out; 2 bad
input or usage, nothing written; 1 an internal error (a file that cannot be written, ...).";

#[derive(Debug, clap::Args)]
#[command(after_help = TRACK_AFTER_HELP)]
pub(crate) struct TrackArgs {
    /// The located field: the results JSON of `senloc locate` (ml).
    #[arg(long)]
    pub field: PathBuf,
    /// Reports CSV of the targets: sensor, time (s in the field's time base, or RFC 3339
    /// when the field has a time_epoch), bearing (deg, as reported), optional target (one
    /// path per target; all one path without the column), weight.
    #[arg(long)]
    pub reports: PathBuf,
    #[command(flatten)]
    pub sound: SoundArgs,
    /// Wind E,N (m/s) carrying the sound.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_wind, value_name = "E,N")]
    pub wind: Option<[f64; 2]>,
    /// The sensors' height above the ground the targets move on (m).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_height, default_value_t = 0.0)]
    pub sensor_height: f64,
    /// Seconds added to every report time.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_offset, default_value_t = 0.0)]
    pub time_offset: f64,
    /// Every sensor's bearing noise (degrees), instead of each one's sigma_deg in the field.
    #[arg(long, value_parser = positive)]
    pub sigma: Option<f64>,
    /// Knot spacing of the path (s; default: 4, widened until a span holds 8 reports).
    #[arg(long, value_parser = positive)]
    pub knots: Option<f64>,
    /// Output step (s).
    #[arg(long, value_parser = positive, default_value_t = 1.0)]
    pub step: f64,
    /// The least crossing angle (degrees) of two sensors' lines for a span to be tracked.
    #[arg(long, default_value_t = 15.0)]
    pub min_crossing: f64,
    #[arg(long, value_enum, default_value_t = LossArg::Huber)]
    pub loss: LossArg,
    #[arg(long, value_enum, default_value_t = TrackFormat::Csv)]
    pub format: TrackFormat,
    /// With --format geojson: an ellipse every this many output points.
    #[arg(long, default_value_t = 10)]
    pub ellipse_every: usize,
    /// Write here instead of standard output.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("'{}' is not a number", senloc_io::error::show_value(s)))
}

fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{v} must be a positive number"))
    }
}

fn parse_wind(s: &str) -> Result<[f64; 2], String> {
    let bad = || "expected E,N in m/s, e.g. 3,-1.5".to_string();
    let (e, n) = s.split_once(',').ok_or_else(bad)?;
    let w = [number(e).map_err(|_| bad())?, number(n).map_err(|_| bad())?];
    match senloc_app::options::wind_problem(w) {
        Some(m) => Err(m),
        None => Ok(w),
    }
}

fn parse_height(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    senloc_core::ml::sensor_height_problem(v).map_or(Ok(v), Err)
}

fn parse_offset(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    senloc_app::options::time_offset_problem(v).map_or(Ok(v), Err)
}

fn loss_of(a: LossArg) -> LossName {
    match a {
        LossArg::L2 => LossName::L2,
        LossArg::Huber => LossName::Huber,
        LossArg::Andrews => LossName::Andrews,
        LossArg::Cauchy => LossName::Cauchy,
    }
}

pub(crate) fn run(a: &TrackArgs) -> Result<(), Failure> {
    if !(0.0..=90.0).contains(&a.min_crossing) {
        return Err(Failure::Data(anyhow!(
            "--min-crossing {} must lie in 0 to 90 degrees",
            a.min_crossing
        )));
    }
    let text = senloc_io::read_text(&a.field).map_err(crate::commands::input::input_failure)?;
    let field = senloc_io::write::parse_results_json(&text, &a.field)
        .map_err(crate::commands::input::input_failure)?;
    let (reports, bad) = senloc_io::reports::read_reports_all(&a.reports)
        .map_err(crate::commands::input::input_failure)?;
    if let Some(b) = bad.into_iter().next() {
        return Err(crate::commands::input::input_failure(b.error));
    }
    let settings = TrackSettings {
        medium: Medium {
            c: a.sound.speed(),
            wind: a.wind.unwrap_or([0.0, 0.0]),
            sensor_z: a.sensor_height,
        },
        time_offset: a.time_offset,
        sigma_deg: a.sigma,
        knot_spacing_s: a.knots,
        step_s: a.step,
        min_crossing_deg: a.min_crossing,
        loss: loss_of(a.loss).loss(),
    };
    let frame = match a.format {
        TrackFormat::Geojson => Some(frame_of(&field)?),
        TrackFormat::Csv => None,
    };
    let run =
        track_reports(&field, &reports, &settings).map_err(|e| Failure::Data(anyhow!("{e}")))?;
    // Unlabelled reports in which no path is found are a result (exit 3, the note says
    // why), not bad input: the file was read and every report weighed.
    if run.targets.is_empty() && run.association.is_none() {
        return Err(Failure::Data(anyhow!(
            "no report names a sensor of the field ({} reports of other sensors)",
            run.reports_unplaced
        )));
    }
    let mut bytes = Vec::new();
    match frame {
        Some(f) => {
            let v = track_geojson(&f, &run, a.ellipse_every);
            serde_json::to_writer_pretty(&mut bytes, &v).other_ctx("formatting the GeoJSON")?;
            bytes.push(b'\n');
        }
        None => senloc_app::tracking::write_track_csv(&mut bytes, &run)
            .other_ctx("formatting the CSV")?,
    }
    super::emit(&bytes, a.output.as_deref())?;
    say(&run);
    if run.complete() {
        Ok(())
    } else {
        Err(Failure::Partial(anyhow!(
            "some of the record is not tracked (see above)"
        )))
    }
}

/// The field's frame on the earth, from its results' origin.
fn frame_of(field: &senloc_io::write::ResultsFile) -> Result<senloc_io::geo::LocalFrame, Failure> {
    let s = field.sensors.iter().find(|s| s.origin_lat.is_some());
    let (lat, lon, h) = match s {
        Some(s) => (
            s.origin_lat.unwrap_or(0.0),
            s.origin_lon.unwrap_or(0.0),
            s.ground_alt_m.unwrap_or(0.0),
        ),
        None => {
            return Err(Failure::Data(anyhow!(
                "--format geojson places the paths on the earth, but the field's results \
                 are in local metres with no origin: locate the field with --origin LAT,LON"
            )));
        }
    };
    senloc_io::geo::LocalFrame::new(lat, lon, h).map_err(|e| Failure::Data(anyhow!("{e}")))
}

/// What a user should know, on standard error.
fn say(run: &TrackRun) {
    for n in &run.notes {
        eprintln!("senloc: warning: {n}");
    }
    if let Some(a) = run.association {
        eprintln!(
            "senloc: the reports name no target: {} paths found; {} reports assigned to one, \
             {} shared between two (weighted), {} fit none (clutter)",
            run.targets.len(),
            a.assigned,
            a.shared,
            a.clutter
        );
    }
    if run.reports_unplaced > 0 {
        eprintln!(
            "senloc: warning: {} reports name sensors the field does not hold (or left out): \
             not used",
            run.reports_unplaced
        );
    }
    for t in &run.targets {
        match &t.result {
            Err(e) => eprintln!("senloc: target {}: failed: {e}", t.target),
            Ok(s) => {
                if !s.converged {
                    eprintln!("senloc: target {}: did not converge", t.target);
                }
                for g in &s.gaps {
                    eprintln!(
                        "senloc: target {}: gap from t = {:.1} to {:.1} s: {}",
                        t.target,
                        g.from,
                        g.to,
                        gap_words(&g.reason)
                    );
                }
                if s.outliers > 0 {
                    eprintln!(
                        "senloc: target {}: {} wild bearings (over 4 sd) carried no weight",
                        t.target, s.outliers
                    );
                }
            }
        }
    }
}
