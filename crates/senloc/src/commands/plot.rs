//! `senloc plot`: a map of every located sensor and one of the whole field, from the
//! reports, the track and the results that `senloc locate` wrote; [`write_plots_with`]
//! makes the same maps for a command that has located the sensors itself.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use rayon::prelude::*;
use senloc_core::propagation::emission;
use senloc_core::sound::speed_of_sound;
use senloc_core::uncertainty::Ellipse;
use senloc_core::{Track, Trajectory};
use senloc_io::filename::{UniqueNames, sanitise};
use senloc_io::plot::{
    BearingLines, FieldPlot, ReportMark, SensorLayer, TrackLine, Window, field_plot,
};
use senloc_io::{Dataset, ResultsFile, SensorFailure, SensorResult, TruthRow};

use crate::commands::input::{InputArgs, SoundArgs};
use crate::exit::{DataContext, Failure, OtherContext};

#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The reports and tracks `locate` read. The frame (origin, ground altitude), the time
    /// offset, the largest gap and the speed of sound are those the results file records,
    /// unless given here.
    #[command(flatten)]
    pub input: InputArgs,
    /// Results JSON, as `senloc locate --output FILE` writes it.
    #[arg(long)]
    pub results: PathBuf,
    /// Truth CSV as `senloc simulate` writes it: sensor, x, y (m, in the results' frame)
    /// or sensor, lat, lon (WGS84, truth-latlon.csv), optional bias_deg.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Folder for the plots (made if missing): field.png/.svg and sensor-ID.png/.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Map only this sensor (repeat for more); the whole-field map still shows every one.
    #[arg(long = "sensor", value_name = "ID")]
    pub sensors: Vec<String>,
    /// The speed of sound that places the target at each report (default: the one the
    /// results record).
    #[command(flatten)]
    pub sound: SoundArgs,
    /// A line printed under every map, e.g. "track ASSUMED: not given in the report".
    #[arg(long)]
    pub note: Option<String>,
    /// The part of the plane every map shows, `XMIN,XMAX,YMIN,YMAX` in metres (default:
    /// around the reports and the estimates).
    #[arg(long, allow_hyphen_values = true, value_name = "XMIN,XMAX,YMIN,YMAX")]
    pub window: Option<String>,
}

/// What the maps assume beyond the data.
#[derive(Debug, Clone)]
pub struct PlotOptions {
    /// Speed of sound (m/s; infinite for none) that places the target at each report.
    pub sound_speed: f64,
    pub note: Option<String>,
    pub window: Option<Window>,
    /// Map only these sensors; `None` maps every one.
    pub only: Option<Vec<String>>,
    /// Sensors that could not be located, named on the whole-field map.
    pub failed: Vec<SensorFailure>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            sound_speed: speed_of_sound(15.0),
            note: None,
            window: None,
            only: None,
            failed: Vec::new(),
        }
    }
}

pub fn run(a: &PlotArgs) -> Result<(), Failure> {
    let window = a.window.as_deref().map(parse_window).transpose()?;
    let ResultsFile {
        sensors: results,
        failed,
        meta,
    } = read_results(&a.results)?;
    // The frame, time base and sound of the run that made the results, unless overridden.
    let mut options = a.input.load_options();
    if let Some(o) = &meta.origin {
        options.origin = options.origin.or(Some((o.lat, o.lon)));
        options.ground_alt = options.ground_alt.or(Some(o.ground_alt_m));
    }
    if let Some(run) = &meta.run {
        if a.input.time_offset == 0.0 {
            options.time_offset = run.time_offset_s;
        }
        options.max_gap = options.max_gap.or(run.max_gap_s);
        options.skip_bad_rows |= run.skip_bad_rows;
    }
    if options.time_epoch.is_none() {
        options.time_epoch = meta
            .time_epoch
            .as_deref()
            .and_then(|t| senloc_io::time::parse_rfc3339(t).ok());
    }
    let sound_speed = match (&meta.run, a.sound.given()) {
        (Some(run), false) => run.sound_speed_m_s.unwrap_or(f64::INFINITY),
        _ => a.sound.speed(),
    };
    let loaded = a.input.load_with(&options)?;
    let ds = &loaded.dataset;
    let ids: HashSet<&str> = ds.sensors.iter().map(|s| s.id.as_str()).collect();
    for r in &results {
        if !ids.contains(r.id.as_str()) {
            return Err(Failure::Data(anyhow!(
                "{}: sensor '{}' is not in the reports {} (its sensors: {}); are these the \
                 results of those reports?",
                a.results.display(),
                r.id,
                a.input.reports.display(),
                id_list(ds.sensors.iter().map(|s| s.id.as_str()))
            )));
        }
    }
    let located: HashSet<&str> = results.iter().map(|r| r.id.as_str()).collect();
    for id in &a.sensors {
        if !located.contains(id.as_str()) {
            return Err(Failure::Data(anyhow!(
                "--sensor '{id}': not among the located sensors of {} ({})",
                a.results.display(),
                id_list(results.iter().map(|r| r.id.as_str()))
            )));
        }
    }
    let truth = a
        .truth
        .as_deref()
        .map(|t| senloc_io::truth::read_truth_in(t, loaded.truth_frame(), ds.track_extent()))
        .transpose()
        .data_err()?;
    let opts = PlotOptions {
        sound_speed,
        note: a.note.clone(),
        window,
        only: (!a.sensors.is_empty()).then(|| a.sensors.clone()),
        failed,
    };
    let files = write_plots_with(ds, &results, truth.as_deref(), &a.out, &opts)?;
    eprintln!(
        "senloc: wrote {} plots to {} ({})",
        files.len(),
        a.out.display(),
        files
            .iter()
            .filter_map(|f| f.file_name().and_then(|n| n.to_str()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// Writes `dir/field.png/.svg` (the whole field) and `dir/sensor-<id>.png/.svg` (one per
/// located sensor), with the options given: the speed of sound `locate` used, a note, a
/// window, the sensors to map, the sensors that failed.
pub fn write_plots_with(
    ds: &Dataset,
    results: &[SensorResult],
    truth: Option<&[TruthRow]>,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, Failure> {
    std::fs::create_dir_all(dir).other_ctx(format!("creating {}", dir.display()))?;
    let tracks = track_lines(ds);
    let truth_of = |id: &str| truth.and_then(|t| t.iter().find(|r| r.sensor == id));
    let mut files = Vec::new();
    let mut taken = UniqueNames::default();

    let mut field = FieldPlot::new(format!(
        "Sensor field: {} located{}",
        count(results.len(), "sensor"),
        if opts.failed.is_empty() {
            String::new()
        } else {
            format!(", {} not", opts.failed.len())
        }
    ));
    field.note = opts.note.clone();
    field.window = opts.window;
    field.tracks = tracks.clone();
    field.bearing_lines = BearingLines::None;
    field.info = vec![format!(
        "target at each report placed with sound at {}",
        speed_text(opts.sound_speed)
    )];
    for r in results {
        let mut layer = layer_of(ds, r, truth_of(&r.id), opts.sound_speed);
        layer.info.clear();
        field.sensors.push(layer);
    }
    for f in &opts.failed {
        field.sensors.push(SensorLayer {
            id: f.id.clone(),
            estimate: None,
            ellipse: None,
            truth: truth_of(&f.id).map(|t| [t.x, t.y]),
            bias: 0.0,
            reports: Vec::new(),
            info: vec![f.error.clone()],
        });
    }
    // Truth of sensors neither located nor failed (absent from the reports, say) is
    // still worth seeing on the map of the field.
    if let Some(t) = truth {
        for row in t {
            if !field.sensors.iter().any(|s| s.id == row.sensor) {
                field.sensors.push(SensorLayer {
                    id: row.sensor.clone(),
                    estimate: None,
                    ellipse: None,
                    truth: Some([row.x, row.y]),
                    bias: 0.0,
                    reports: Vec::new(),
                    info: vec!["in the truth file only".into()],
                });
            }
        }
    }
    let stem = dir.join(taken.name("field"));
    let out = field_plot(&field, &stem).other_ctx("plotting the whole field")?;
    files.extend([out.png, out.svg]);

    let wanted: Vec<(&SensorResult, PathBuf)> = results
        .iter()
        .filter(|r| opts.only.as_ref().is_none_or(|o| o.contains(&r.id)))
        .map(|r| {
            let name = taken.name(&format!("sensor-{}", sanitise(&r.id)));
            (r, dir.join(name))
        })
        .collect();
    // Each map is drawn on its own; a field of thousands of sensors uses every core.
    let per_sensor: Vec<Result<[PathBuf; 2], Failure>> = wanted
        .par_iter()
        .map(|(r, stem)| {
            let layer = layer_of(ds, r, truth_of(&r.id), opts.sound_speed);
            let mut plot = FieldPlot::new(format!(
                "Sensor {}: located by {} from {}",
                r.id,
                if r.method.is_empty() { "?" } else { &r.method },
                count(layer.reports.len(), "bearing")
            ));
            plot.note = opts.note.clone();
            plot.window = opts.window;
            plot.tracks = tracks.clone();
            plot.info = vec![format!(
                "target placed with sound at {}",
                speed_text(opts.sound_speed)
            )];
            plot.sensors.push(layer);
            let out = field_plot(&plot, stem).other_ctx(format!("plotting sensor '{}'", r.id))?;
            Ok([out.png, out.svg])
        })
        .collect();
    for r in per_sensor {
        files.extend(r?);
    }
    Ok(files)
}

/// An angle with three significant digits but no more than four decimals, never "-0".
fn sig(v: f64) -> String {
    if !v.is_finite() {
        return "?".into();
    }
    let a = v.abs();
    let d = if a >= 100.0 || a == 0.0 {
        0
    } else {
        ((2.0 - a.log10().floor()) as usize).min(4)
    };
    let s = format!("{v:.d$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

fn count(n: usize, what: &str) -> String {
    format!("{n} {what}{}", if n == 1 { "" } else { "s" })
}

fn speed_text(c: f64) -> String {
    if c.is_finite() {
        format!("{c:.1} m/s")
    } else {
        "no delay".into()
    }
}

fn id_list<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = ids.map(|s| format!("'{s}'")).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Every target's track as a polyline; a parametric leg (which no file gives today) as a
/// 200 km segment about its reference point, which the map clips.
fn track_lines(ds: &Dataset) -> Vec<TrackLine> {
    ds.tracks
        .iter()
        .map(|(name, track)| TrackLine {
            name: name.clone(),
            points: match track {
                Track::Sampled(s) => s.samples().iter().map(|p| [p.x, p.y]).collect(),
                Track::Leg(l) => {
                    let dt = 1e5 / l.speed.abs().max(1e-9);
                    [l.t_ref - dt, l.t_ref + dt]
                        .iter()
                        .map(|&t| {
                            let p = l.position(t);
                            [p[0], p[1]]
                        })
                        .collect()
                }
            },
        })
        .collect()
}

/// The map layer of one located sensor: where the target was at each of its reports
/// (at the emission of the sound, for a sensor at the estimate), its ellipse, the truth.
fn layer_of(ds: &Dataset, r: &SensorResult, truth: Option<&TruthRow>, c: f64) -> SensorLayer {
    let mut reports = Vec::new();
    if let Some(s) = ds.sensors.iter().find(|s| s.id == r.id) {
        for pass in &s.passes {
            let Some((_, track)) = ds.tracks.get(pass.track_index) else {
                continue;
            };
            for o in &pass.reports {
                let p = match emission(track, [r.x, r.y, 0.0], o.time, c) {
                    Ok(e) => e.p,
                    // A supersonic track has no single emission; the reception-time
                    // position is the best a map can do.
                    Err(_) => track.position(o.time),
                };
                reports.push(ReportMark {
                    track: pass.track_index,
                    target: [p[0], p[1]],
                    bearing: o.bearing,
                });
            }
        }
    }
    let mut info = vec![format!(
        "method {}, {}{}",
        if r.method.is_empty() { "?" } else { &r.method },
        count(r.n_reports.max(reports.len()), "report"),
        if r.bias_estimated {
            ", bias estimated"
        } else {
            ", bias given"
        }
    )];
    info.push(format!("estimate: x {:.2} m, y {:.2} m", r.x, r.y));
    info.push(match r.sd_bias_deg {
        Some(sd) => format!("bias {} deg (sd {} deg)", sig(r.bias_deg), sig(sd)),
        None => format!("bias {} deg", sig(r.bias_deg)),
    });
    if let Some(s) = r.sigma_deg {
        info.push(format!("bearing noise (sigma) {} deg", sig(s)));
    }
    if let Some(t) = truth {
        info.push(format!(
            "truth: x {:.2} m, y {:.2} m, bias {} deg",
            t.x,
            t.y,
            sig(t.bias_deg)
        ));
    }
    info.extend(r.warnings.iter().map(|w| format!("warning: {w}")));
    SensorLayer {
        id: r.id.clone(),
        estimate: Some([r.x, r.y]),
        ellipse: r.ellipse95.map(|e| Ellipse {
            semi_major: e.semi_major_m,
            semi_minor: e.semi_minor_m,
            orientation: e.orientation_deg.to_radians(),
        }),
        truth: truth.map(|t| [t.x, t.y]),
        bias: r.bias_deg.to_radians(),
        reports,
        info,
    }
}

fn parse_window(s: &str) -> Result<Window, Failure> {
    let bad = || {
        Failure::Data(anyhow!(
            "--window '{s}': expected XMIN,XMAX,YMIN,YMAX in metres with XMIN < XMAX and \
             YMIN < YMAX"
        ))
    };
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    let [x_min, x_max, y_min, y_max] = v[..] else {
        return Err(bad());
    };
    let w = Window {
        x_min,
        x_max,
        y_min,
        y_max,
    };
    if w.is_usable() { Ok(w) } else { Err(bad()) }
}

/// Reads the results JSON of `senloc locate`; errors name the file and, where they can,
/// the line, the sensor and the field.
pub fn read_results(path: &Path) -> Result<ResultsFile, Failure> {
    let text = std::fs::read_to_string(path)
        .data_ctx(format!("{}: cannot read the results", path.display()))?;
    parse_results(&text, path)
}

fn parse_results(text: &str, path: &Path) -> Result<ResultsFile, Failure> {
    senloc_io::write::parse_results_json(text, path).data_err()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitised_names() {
        // The rules themselves are senloc_io::filename's; these are the plots' names.
        assert_eq!(sanitise("DR100"), "DR100");
        assert_eq!(sanitise("a/b c"), "a_b_c");
        let mut taken = UniqueNames::default();
        assert_eq!(taken.name("sensor-a"), "sensor-a");
        assert_eq!(taken.name("sensor-A"), "sensor-A-2");
    }

    #[test]
    fn angles() {
        assert_eq!(sig(-0.00007976), "-0.0001");
        assert_eq!(sig(-0.00004), "0.0000");
        assert_eq!(sig(0.1564), "0.156");
        assert_eq!(sig(12.5), "12.5");
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig(-3.0), "-3.00");
    }

    #[test]
    fn windows() {
        let w = parse_window("-10,10,0,5").unwrap();
        assert_eq!((w.x_min, w.y_max), (-10.0, 5.0));
        assert!(parse_window("1,0,0,1").is_err());
        assert!(parse_window("0,1,0").is_err());
    }
}
