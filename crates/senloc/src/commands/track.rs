//! `senloc track`: the paths of targets nobody logged, from the reports of a located
//! field (its results JSON), with each point's 95% ellipse carrying the field's own
//! uncertainty; gaps where too few sensors, or too narrow an angle, hear the target.

use crate::commands::input::{SoundArgs, finite_seconds, number, parse_wind, sensor_height};
use crate::commands::locate::LossArg;
use crate::exit::{Failure, OtherContext};
use anyhow::anyhow;
use clap::ValueEnum;
use senloc_app::settings::LossName;
use senloc_app::tracking::{
    TrackRun, TrackSettings, field_epoch, field_frame, gap_words, report_places, track_reports,
};
use senloc_core::ml::Medium;
use senloc_io::gis::GisFormat;
use std::path::{Path, PathBuf};

/// Output formats of `track`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TrackFormat {
    /// CSV: target, t, x, y, vx, vy, sds, the 95% ellipse, status and gap reason (and
    /// lat, lon when the field is on the earth).
    Csv,
    /// A GeoJSON FeatureCollection: each path's tracked runs, its gaps (apart), and 95%
    /// ellipses along it.
    Geojson,
    /// KML for Google Earth: the same features (tracked runs and gaps as LineStrings, the
    /// ellipses as polygons).
    Kml,
    /// GPX 1.1: a trk per target, a trkseg per tracked stretch (a gap ends one), times in
    /// RFC 3339 when the field has a time_epoch, the ellipse in desc and extensions.
    Gpx,
}

impl TrackFormat {
    fn name(self) -> &'static str {
        match self {
            TrackFormat::Csv => "csv",
            TrackFormat::Geojson => "geojson",
            TrackFormat::Kml => "kml",
            TrackFormat::Gpx => "gpx",
        }
    }

    /// Whether the format places the paths on the earth (and so needs the field's origin).
    fn is_geographic(self) -> bool {
        !matches!(self, TrackFormat::Csv)
    }
}

const TRACK_AFTER_HELP: &str = "\
The path is a cubic B-spline in x(t), y(t) (knots every 4 s, wider where reports are
sparse), fitted by maximum likelihood with the exact propagation delay and a robust loss.
Each point's covariance carries every sensor's (x, y, bias) covariance from the field's
results (sd_x, sd_y, cov_xy, sd_bias_deg); sd_x_exact, sd_y_exact are what it would be
with the sensors taken as exact. A span heard by fewer than two sensors, or only at a
crossing angle under --min-crossing, is a gap: its rows give the reason and no position.

With --bound PATHS the rows are the Cramér–Rao bound along the known paths instead (the
same columns and formats; x, y the true path, the sds and ellipses the bound with the
field's uncertainty, sd_x_exact, sd_y_exact with the sensors exact), for least squares
on these reports' sensors and times; stderr gives each path's RMS of the bound.

Exit codes: 0 every target tracked over its whole record; 3 the paths were written but a
target has a gap, failed or did not converge, or a sensor or report was left out; 2 bad
input or usage, nothing written; 1 an internal error (a file that cannot be written, ...).";

/// What `track` and `calibrate` share: the sound, the wind, the time base, the sensors'
/// noise and the path model of the vehicles.
#[derive(Debug, clap::Args)]
pub(crate) struct PathArgs {
    #[command(flatten)]
    pub sound: SoundArgs,
    /// Wind E,N (m/s) carrying the sound.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_wind, value_name = "E,N")]
    pub wind: Option<[f64; 2]>,
    /// The sensors' height above the ground the targets move on (m), -10000 to 10000.
    #[arg(long, allow_hyphen_values = true, value_parser = sensor_height, default_value_t = 0.0)]
    pub sensor_height: f64,
    /// Seconds added to every report time.
    #[arg(long, allow_hyphen_values = true, value_parser = finite_seconds, default_value_t = 0.0)]
    pub time_offset: f64,
    /// Every sensor's bearing noise (degrees), instead of each one's sigma_deg in the field.
    #[arg(long, value_parser = positive)]
    pub sigma: Option<f64>,
    /// Knot spacing of the path (s; default: 4, widened until a span holds 8 reports).
    #[arg(long, value_parser = positive)]
    pub knots: Option<f64>,
    /// The least crossing angle (degrees) of two sensors' lines for a span to be tracked.
    #[arg(long, default_value_t = senloc_app::tracking::DEFAULT_MIN_CROSSING_DEG)]
    pub min_crossing: f64,
    #[arg(long, value_enum, default_value_t = LossArg::Huber)]
    pub loss: LossArg,
}

impl PathArgs {
    /// The app's settings, with the output step `step` (s); the least crossing angle
    /// checked.
    pub(crate) fn settings(&self, step: f64) -> Result<TrackSettings, Failure> {
        if !(0.0..=90.0).contains(&self.min_crossing) {
            return Err(Failure::Data(anyhow!(
                "--min-crossing {} must lie in 0 to 90 degrees",
                self.min_crossing
            )));
        }
        Ok(TrackSettings {
            medium: Medium {
                c: self.sound.speed(),
                wind: self.wind.unwrap_or([0.0, 0.0]),
                sensor_z: self.sensor_height,
            },
            time_offset: self.time_offset,
            sigma_deg: self.sigma,
            knot_spacing_s: self.knots,
            step_s: step,
            min_crossing_deg: self.min_crossing,
            loss: LossName::from(self.loss).loss(),
        })
    }
}

/// The located field's results and the vehicles' reports, read; every bad row of the
/// reports in one message.
pub(crate) fn read_field_and_reports(
    field: &Path,
    reports: &Path,
) -> Result<
    (
        senloc_io::write::ResultsFile,
        Vec<senloc_io::reports::TimedReport>,
    ),
    Failure,
> {
    let text = senloc_io::read_text(field).map_err(crate::commands::input::input_failure)?;
    let parsed = senloc_io::write::parse_results_json(&text, field)
        .map_err(crate::commands::input::input_failure)?;
    let (rows, bad) = senloc_io::reports::read_reports_all(reports)
        .map_err(crate::commands::input::input_failure)?;
    // Every bad row at once, in the one message shape of every front end.
    if !bad.is_empty() {
        let b = senloc_io::BadRows {
            file: reports.to_path_buf(),
            good: rows.len(),
            rows: bad,
        };
        return Err(Failure::Data(anyhow!(
            "{}",
            crate::commands::input::bad_rows_text(&b)
        )));
    }
    Ok((parsed, rows))
}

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
    /// The sound, the wind, the time base and the path model.
    #[command(flatten)]
    pub path: PathArgs,
    /// Output step (s).
    #[arg(long, value_parser = positive, default_value_t = 1.0)]
    pub step: f64,
    #[arg(long, value_enum, default_value_t = TrackFormat::Csv)]
    pub format: TrackFormat,
    /// With --format geojson or kml and --plot: a 95% ellipse every this many output
    /// points (0: none; a map draws at most 2000).
    #[arg(long, default_value_t = 10)]
    pub ellipse_every: usize,
    /// Draw the run into this folder: track.png and track.svg (the sensors as located
    /// with their ellipses, each path with its gaps and ellipses, the rays of up to 1000
    /// reports).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Instead of tracking, the Cramér–Rao bound along the targets' known paths in this
    /// track file (CSV of t, x, y in the field's metres or time, lat, lon; GPX; NMEA; a
    /// target column naming each path, as `simulate` writes vehicles-truth.csv): the rows
    /// are the true path, their sds and ellipses the bound with the field's uncertainty
    /// carried, sd_x_exact, sd_y_exact the bound with the sensors exact. The reports give
    /// only their sensors and times (and the residuals); least squares.
    #[arg(long, value_name = "PATHS")]
    pub bound: Option<PathBuf>,
    /// Write here instead of standard output.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

pub(crate) fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{v} must be a positive number"))
    }
}

/// The CLI's words for a geodetic format asked of a field with no place on the earth.
fn no_origin(format: TrackFormat) -> Failure {
    Failure::Data(anyhow!(
        "--format {} places the paths on the earth, but the field's results are in local \
         metres with no origin: locate the field with --origin LAT,LON",
        format.name()
    ))
}

/// The output rule of `track` and `calibrate`: no output (`files`) or folder (`folders`)
/// over an input or another output, and each file's folder there.
pub(crate) fn check_io(
    inputs: &[(&str, &Path)],
    files: &[(&str, &Path)],
    folders: &[(&str, &Path)],
) -> Result<(), Failure> {
    let mut all = files.to_vec();
    all.extend_from_slice(folders);
    senloc_io::files::check_outputs(inputs, &all).map_err(|e| Failure::Data(anyhow!(e)))?;
    for (flag, p) in files {
        if let Some(why) = senloc_io::files::folder_missing(p) {
            return Err(Failure::Data(anyhow!("{flag} {why}")));
        }
    }
    Ok(())
}

/// Refuses, before anything is read or written, outputs over the inputs or each other, and
/// a plot folder that is a file (the one output rule, as `locate` keeps it).
fn check_files(a: &TrackArgs) -> Result<(), Failure> {
    let mut inputs: Vec<(&str, &Path)> = vec![
        ("--field", a.field.as_path()),
        ("--reports", a.reports.as_path()),
    ];
    inputs.extend(a.bound.iter().map(|p| ("--bound", p.as_path())));
    let outputs: Vec<(&str, &Path)> = a.output.iter().map(|p| ("--output", p.as_path())).collect();
    let plots: Vec<(&str, &Path)> = a.plot.iter().map(|p| ("--plot", p.as_path())).collect();
    check_io(&inputs, &outputs, &plots)?;
    if let Some(dir) = &a.plot {
        let paths = senloc_plot::track_plot_paths(dir);
        super::plot::check_plots("--plot", dir, &paths, &inputs, &outputs)?;
    }
    Ok(())
}

pub(crate) fn run(a: &TrackArgs) -> Result<(), Failure> {
    let settings = a.path.settings(a.step)?;
    check_files(a)?;
    let (field, reports) = read_field_and_reports(&a.field, &a.reports)?;
    let frame = field_frame(&field).map_err(|e| Failure::Data(anyhow!("{e}")))?;
    if a.format.is_geographic() && frame.is_none() {
        return Err(no_origin(a.format));
    }
    let epoch = field_epoch(&field).map_err(|e| Failure::Data(anyhow!("{e}")))?;
    let medium = settings.medium;
    let run = match &a.bound {
        None => track_reports(&field, &reports, &settings),
        Some(p) => {
            let (paths, notes) = senloc_io::input::read_paths_in_frame(p, frame.as_ref(), epoch)
                .map_err(crate::commands::input::input_failure)?;
            for n in notes {
                eprintln!("senloc: note: {n}");
            }
            // The bound is of the least-squares tracker, every report counted.
            let settings = TrackSettings {
                loss: senloc_core::ml::Loss::L2,
                ..settings
            };
            senloc_app::tracking::bound_reports(&field, &reports, &settings, &paths)
        }
    }
    .map_err(|e| Failure::Data(anyhow!("{e}")))?;
    // Unlabelled reports in which no path is found are a result (exit 3, the note says
    // why), not bad input: the file was read and every report weighed.
    if run.targets.is_empty() && run.association.is_none() {
        return Err(Failure::Data(anyhow!(
            "no report names a sensor of the field ({} reports of other sensors)",
            run.reports_unplaced
        )));
    }
    // Streamed into the output as it is made; a geodetic format without a frame was
    // refused above, before anything was written.
    super::emit_with(a.output.as_deref(), |w| match (a.format, frame.as_ref()) {
        (TrackFormat::Csv, f) => senloc_app::tracking::write_track_csv(w, &run, f),
        (TrackFormat::Geojson, Some(f)) => senloc_app::tracking::write_track_gis(
            w,
            GisFormat::GeoJson,
            f,
            &run,
            a.ellipse_every,
            epoch,
        ),
        (TrackFormat::Kml, Some(f)) => senloc_app::tracking::write_track_gis(
            w,
            GisFormat::Kml,
            f,
            &run,
            a.ellipse_every,
            epoch,
        ),
        (TrackFormat::Gpx, Some(f)) => senloc_app::tracking::write_track_gpx(w, f, &run, epoch),
        (_, None) => Err(std::io::Error::other("no frame for a geodetic format")),
    })?;
    if let Some(dir) = &a.plot {
        let files = write_plot(a, &field, &run, &medium, dir)?;
        eprintln!("senloc: wrote {} plots to {}", files.len(), dir.display());
    }
    say(&run, a.bound.is_some());
    if run.complete() {
        Ok(())
    } else {
        Err(Failure::Partial(anyhow!(
            "some of the record is not tracked (see above)"
        )))
    }
}

/// The tracking map: the field's sensors the tracker took, the paths, and the rays of
/// an evenly spread part of the reports.
fn write_plot(
    a: &TrackArgs,
    field: &senloc_io::write::ResultsFile,
    run: &TrackRun,
    medium: &Medium,
    dir: &Path,
) -> Result<Vec<PathBuf>, Failure> {
    let by_id: std::collections::HashMap<&str, &senloc_io::SensorResult> =
        field.sensors.iter().map(|s| (s.id.as_str(), s)).collect();
    // The map's sensors in the run's order, so that a ray's sensor index is the run's.
    let sensors: Vec<senloc_io::SensorResult> = run
        .sensors
        .iter()
        .filter_map(|(id, _)| by_id.get(id.as_str()).map(|s| (*s).clone()))
        .collect();
    if sensors.len() != run.sensors.len() {
        return Err(Failure::Other(anyhow!(
            "a tracked sensor is missing from the field"
        )));
    }
    let paths: Vec<senloc_plot::PathInput<'_>> = run
        .targets
        .iter()
        .filter_map(|t| {
            t.result.as_ref().ok().map(|s| senloc_plot::PathInput {
                name: &t.target,
                solution: s,
            })
        })
        .collect();
    // Ray paths are indices of the run's targets; the map's are of the paths it has.
    let mut place = vec![usize::MAX; run.targets.len()];
    let mut k = 0;
    for (i, t) in run.targets.iter().enumerate() {
        if t.result.is_ok() {
            place[i] = k;
            k += 1;
        }
    }
    let rays: Vec<senloc_plot::PathRay> = report_places(run, medium, senloc_plot::MAX_TRACK_RAYS)
        .into_iter()
        .map(|r| senloc_plot::PathRay {
            path: place[r.path],
            sensor: r.sensor,
            at: r.at,
            bearing: r.bearing,
        })
        .collect();
    let speed = if medium.c.is_finite() {
        format!("{:.1} m/s", medium.c)
    } else {
        "no delay".into()
    };
    let opts = senloc_plot::TrackPlotOptions {
        ellipse_every: a.ellipse_every,
        bound: a.bound.is_some(),
        info: vec![format!(
            "each ray from the path where the report's sound left it (sound at {speed}), \
             back through its sensor"
        )],
        ..Default::default()
    };
    senloc_plot::write_track_plot(&sensors, &paths, &rays, dir, &opts).other_ctx("plotting")
}

/// What a user should know, on standard error; of a bound (`bound`), each path's figure.
fn say(run: &TrackRun, bound: bool) {
    for n in &run.notes {
        eprintln!("senloc: warning: {n}");
    }
    if let Some(a) = run.association {
        eprintln!(
            "senloc: the reports name no target: {} path{} found; {} reports assigned to one, \
             {} shared between two (weighted), {} fit none (clutter)",
            run.targets.len(),
            if run.targets.len() == 1 { "" } else { "s" },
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
            Ok(s) if bound => {
                match senloc_app::tracking::rms_position_sd(s) {
                    Some((with, exact, n)) => eprintln!(
                        "senloc: target {}: the bound along its path, RMS over {n} tracked \
                         points: {with:.2} m with the field's uncertainty, {exact:.2} m with \
                         the sensors exact",
                        t.target
                    ),
                    None => eprintln!(
                        "senloc: target {}: no point of its path is tracked: no bound",
                        t.target
                    ),
                }
                say_gaps(&t.target, s);
            }
            Ok(s) => {
                if !s.converged {
                    eprintln!("senloc: target {}: did not converge", t.target);
                }
                say_gaps(&t.target, s);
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

fn say_gaps(target: &str, s: &senloc_core::tracking::TrackSolution) {
    for g in &s.gaps {
        eprintln!(
            "senloc: target {target}: gap from t = {:.1} to {:.1} s: {}",
            g.from,
            g.to,
            gap_words(&g.reason)
        );
    }
}
