//! The maps of a located data set: one of the whole field and one per located sensor, built
//! from the data set (tracks, reports), the result records and the truth when known, the
//! same for every front end (`senloc locate --plot`, `senloc plot`, `senloc demo`).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use senloc_core::propagation::emission;
use senloc_core::sound::speed_of_sound;
use senloc_core::uncertainty::Ellipse;
use senloc_core::{Track, Trajectory};
use senloc_io::filename::{UniqueNames, sanitise};
use senloc_io::{Dataset, SensorFailure, SensorReports, SensorResult, TruthRow};

use crate::{
    BearingLines, FieldPlot, PlotError, ReportMark, SensorLayer, TrackLine, Window, field_plot,
};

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

/// Writes `dir/field.png/.svg` (the whole field) and `dir/sensor-<id>.png/.svg` (one per
/// located sensor, the id made safe by [`sanitise`] and distinct by [`UniqueNames`]), with
/// the options given: the speed of sound `locate` used, a note, a window, the sensors to
/// map, the sensors that failed. Returns the files written, the field's first.
pub fn write_plots(
    ds: &Dataset,
    results: &[SensorResult],
    truth: Option<&[TruthRow]>,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Folder {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let tracks = track_lines(ds);
    // Looked up by id, once each: a search per sensor would be quadratic in the field.
    let truth_by_id: HashMap<&str, &TruthRow> = truth
        .into_iter()
        .flatten()
        .map(|t| (t.sensor.as_str(), t))
        .collect();
    let truth_of = |id: &str| truth_by_id.get(id).copied();
    let sensor_by_id: HashMap<&str, &SensorReports> =
        ds.sensors.iter().map(|s| (s.id.as_str(), s)).collect();
    let layer = |r: &SensorResult| {
        layer_of_sensor(
            ds,
            sensor_by_id.get(r.id.as_str()).copied(),
            r,
            truth_of(&r.id),
            opts.sound_speed,
        )
    };
    let mut files = Vec::new();
    let mut names = UniqueNames::default();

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
        let mut l = layer(r);
        l.info.clear();
        field.sensors.push(l);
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
        let shown: HashSet<String> = field.sensors.iter().map(|s| s.id.clone()).collect();
        for row in t {
            if !shown.contains(&row.sensor) {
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
    let stem = dir.join(names.name("field"));
    let out = field_plot(&field, &stem)?;
    files.extend([out.png, out.svg]);

    let only: Option<HashSet<&str>> = opts
        .only
        .as_ref()
        .map(|o| o.iter().map(String::as_str).collect());
    let wanted: Vec<(&SensorResult, PathBuf)> = results
        .iter()
        .filter(|r| only.as_ref().is_none_or(|o| o.contains(r.id.as_str())))
        .map(|r| {
            let name = names.name(&format!("sensor-{}", sanitise(&r.id)));
            (r, dir.join(name))
        })
        .collect();
    // Each map is drawn on its own; a field of thousands of sensors uses every core. The
    // files are named before, and collected in order after, so nothing depends on the
    // threads' timing.
    let per_sensor: Vec<Result<[PathBuf; 2], PlotError>> = wanted
        .par_iter()
        .map(|(r, stem)| {
            let layer = layer(r);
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
            let out = field_plot(&plot, stem)?;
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

/// Every target's track as a polyline; a parametric leg (which no file gives today) as a
/// 200 km segment about its reference point, which the map clips.
pub fn track_lines(ds: &Dataset) -> Vec<TrackLine> {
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
/// (at the emission of the sound, for a sensor at the estimate, with sound at `c` m/s),
/// its ellipse, the truth, and the lines of its side panel.
pub fn layer_of(ds: &Dataset, r: &SensorResult, truth: Option<&TruthRow>, c: f64) -> SensorLayer {
    layer_of_sensor(ds, ds.sensors.iter().find(|s| s.id == r.id), r, truth, c)
}

/// [`layer_of`] with the sensor's reports already found (`None`: it has none).
pub(crate) fn layer_of_sensor(
    ds: &Dataset,
    sensor: Option<&SensorReports>,
    r: &SensorResult,
    truth: Option<&TruthRow>,
    c: f64,
) -> SensorLayer {
    let mut reports = Vec::new();
    if let Some(s) = sensor {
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn counts_and_speeds() {
        assert_eq!(count(1, "bearing"), "1 bearing");
        assert_eq!(count(0, "sensor"), "0 sensors");
        assert_eq!(speed_text(340.29), "340.3 m/s");
        assert_eq!(speed_text(f64::INFINITY), "no delay");
    }
}
