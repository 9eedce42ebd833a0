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

use crate::geom::BoxTree;
use crate::{
    BearingLines, FieldPlot, PlotError, PlotFiles, ReportMark, SensorLayer, TrackLine, Window,
    field_plot,
};

/// The most sensors a run maps one by one (`sensor-<id>.png/.svg`); the whole field's map
/// shows them all (up to [`MAX_FIELD_SENSORS`]). Past it the first ones by id are mapped, and
/// [`PlotPaths::left_out`] counts the others (`senloc plot --sensor ID` picks them).
pub const MAX_SENSOR_MAPS: usize = 100;
/// The most tracks one map draws: those whose box meets the map's frame, in the order of
/// the data set; the map's panel counts any left out.
pub const MAX_MAP_TRACKS: usize = 500;
/// The most reports one map marks (with their bearing lines): past it an evenly spread
/// part of them, which the panel says; the whole field's map shares it among its sensors
/// (at least one report each).
pub const MAX_MAP_REPORTS: usize = 5_000;
/// The most sensors the whole field's map draws (located, failed and known only from the
/// truth): past it the first ones by id, which the panel says.
pub const MAX_FIELD_SENSORS: usize = 2_000;
/// Segments of a track per piece: a map takes a track piece by piece, each piece with the
/// box of its points, so that a long track costs a map only the pieces that it shows.
const PIECE: usize = 64;

/// What the maps assume beyond the data.
#[derive(Debug, Clone)]
pub struct PlotOptions {
    /// Speed of sound (m/s; infinite for none) that places the target at each report.
    pub sound_speed: f64,
    pub note: Option<String>,
    pub window: Option<Window>,
    /// Map only these sensors; `None` maps every one (at most `max_maps`).
    pub only: Option<Vec<String>>,
    /// Sensors that could not be located, named on the whole-field map.
    pub failed: Vec<SensorFailure>,
    /// The most sensors mapped one by one: [`MAX_SENSOR_MAPS`] unless a caller of the
    /// library wants another bound.
    pub max_maps: usize,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            sound_speed: speed_of_sound(15.0),
            note: None,
            window: None,
            only: None,
            failed: Vec::new(),
            max_maps: MAX_SENSOR_MAPS,
        }
    }
}

/// The files of a run's maps, known before anything is drawn, so that a caller can check
/// them against its inputs and other outputs ([`senloc_io::files::check_outputs`]) first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotPaths {
    /// The whole field's stem (`dir/field`).
    field: PathBuf,
    /// Each mapped sensor: its index among the results and its stem.
    maps: Vec<(usize, PathBuf)>,
    /// Sensors that would be mapped but for [`PlotOptions::max_maps`].
    pub left_out: usize,
}

impl PlotPaths {
    /// The paths of one map at `stem` (`stem.png`, `stem.svg`) and no sensor's.
    pub(crate) fn single(stem: PathBuf) -> PlotPaths {
        PlotPaths {
            field: stem,
            maps: Vec::new(),
            left_out: 0,
        }
    }

    /// Every file, the field's first, each map's PNG before its SVG.
    pub fn files(&self) -> Vec<PathBuf> {
        std::iter::once(&self.field)
            .chain(self.maps.iter().map(|(_, s)| s))
            .flat_map(|s| {
                let f = PlotFiles::of(s);
                [f.png, f.svg]
            })
            .collect()
    }

    /// How many sensors get a map of their own.
    pub fn maps(&self) -> usize {
        self.maps.len()
    }
}

/// The files [`write_plots`] writes into `dir` for these results: `field.png/.svg`, then
/// `sensor-<id>.png/.svg` for each located sensor asked for (`opts.only`, else all), the
/// id made safe by [`sanitise`] and distinct by [`UniqueNames`], in the results' order; past
/// `opts.max_maps` sensors only the first ones by id.
pub fn plot_paths(results: &[SensorResult], dir: &Path, opts: &PlotOptions) -> PlotPaths {
    let only: Option<HashSet<&str>> = opts
        .only
        .as_ref()
        .map(|o| o.iter().map(String::as_str).collect());
    let mut wanted: Vec<usize> = (0..results.len())
        .filter(|&i| {
            only.as_ref()
                .is_none_or(|o| o.contains(results[i].id.as_str()))
        })
        .collect();
    let left_out = wanted.len().saturating_sub(opts.max_maps);
    if left_out > 0 {
        wanted.sort_by(|&a, &b| results[a].id.cmp(&results[b].id).then(a.cmp(&b)));
        wanted.truncate(opts.max_maps);
        wanted.sort_unstable();
    }
    let mut names = UniqueNames::default();
    let field = dir.join(names.name("field"));
    let maps = wanted
        .into_iter()
        .map(|i| {
            let name = names.name(&format!("sensor-{}", sanitise(&results[i].id)));
            (i, dir.join(name))
        })
        .collect();
    PlotPaths {
        field,
        maps,
        left_out,
    }
}

/// One map of a run, built and not yet drawn.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Where it goes: `stem.png` and `stem.svg`.
    pub stem: PathBuf,
    pub plot: FieldPlot,
}

/// The maps of a run: the whole field's, then each mapped sensor's.
#[derive(Debug, Clone)]
pub struct Scenes {
    pub field: Scene,
    pub maps: Vec<Scene>,
    pub paths: PlotPaths,
}

/// Writes the maps of [`plot_scenes`]: `dir/field.png/.svg` (the whole field) and
/// `dir/sensor-<id>.png/.svg` (one per located sensor, [`plot_paths`] names them), with
/// the options given: the speed of sound `locate` used, a note, a window, the sensors to
/// map, the sensors that failed. Every file goes through [`senloc_io::files`]; a caller
/// checks [`plot_paths`] against its inputs first. Returns the files written, the
/// field's first.
pub fn write_plots(
    ds: &Dataset,
    results: &[SensorResult],
    truth: Option<&[TruthRow]>,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let scenes = plot_scenes(ds, results, truth, dir, opts);
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Folder {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut files = Vec::new();
    let out = field_plot(&scenes.field.plot, &scenes.field.stem)?;
    files.extend([out.png, out.svg]);
    // Each map is drawn on its own; many sensors use every core. The files are named
    // before, and collected in order after, so nothing depends on the threads' timing.
    let per_sensor: Vec<Result<[PathBuf; 2], PlotError>> = scenes
        .maps
        .par_iter()
        .map(|m| {
            let out = field_plot(&m.plot, &m.stem)?;
            Ok([out.png, out.svg])
        })
        .collect();
    for r in per_sensor {
        files.extend(r?);
    }
    Ok(files)
}

/// The maps of a run, built but not drawn: what each shows is bounded (at most
/// [`MAX_MAP_TRACKS`] tracks, only the pieces of them in its frame, and
/// [`MAX_MAP_REPORTS`] reports), so that building and drawing them costs about what the
/// data set holds plus what the maps show, never sensors times targets.
pub fn plot_scenes(
    ds: &Dataset,
    results: &[SensorResult],
    truth: Option<&[TruthRow]>,
    dir: &Path,
    opts: &PlotOptions,
) -> Scenes {
    let paths = plot_paths(results, dir, opts);
    let tracks = Tracks::new(track_lines(ds));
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
    let all = field.sensors.len();
    if all > MAX_FIELD_SENSORS {
        // Stable: a located sensor before a failed one of the same id.
        field.sensors.sort_by(|a, b| a.id.cmp(&b.id));
        field.sensors.truncate(MAX_FIELD_SENSORS);
        field.info.push(format!(
            "the first {MAX_FIELD_SENSORS} of the {all} sensors by id drawn (at most \
             {MAX_FIELD_SENSORS} on the field's map)"
        ));
    }
    let total: usize = field.sensors.iter().map(|s| s.reports.len()).sum();
    if total > MAX_MAP_REPORTS {
        for s in &mut field.sensors {
            let keep = (s.reports.len() * MAX_MAP_REPORTS).div_ceil(total);
            spread(&mut s.reports, keep);
        }
        let kept: usize = field.sensors.iter().map(|s| s.reports.len()).sum();
        field.info.push(format!(
            "{kept} of the {total} reports marked, evenly spread (at most about \
             {MAX_MAP_REPORTS} a map)"
        ));
    }
    tracks.give(&mut field);
    let field = Scene {
        stem: paths.field.clone(),
        plot: field,
    };

    let maps = paths
        .maps
        .iter()
        .map(|(i, stem)| {
            let r = &results[*i];
            let mut layer = layer(r);
            let n = layer.reports.len();
            let mut plot = FieldPlot::new(format!(
                "Sensor {}: located by {} from {}",
                r.id,
                if r.method.is_empty() { "?" } else { &r.method },
                count(n, "bearing")
            ));
            plot.note = opts.note.clone();
            plot.window = opts.window;
            plot.info = vec![format!(
                "target placed with sound at {}",
                speed_text(opts.sound_speed)
            )];
            if n > MAX_MAP_REPORTS {
                spread(&mut layer.reports, MAX_MAP_REPORTS);
                plot.info.push(format!(
                    "{MAX_MAP_REPORTS} of its {n} reports drawn, evenly spread (at most \
                     {MAX_MAP_REPORTS} a map)"
                ));
            }
            plot.sensors.push(layer);
            tracks.give(&mut plot);
            Scene {
                stem: stem.clone(),
                plot,
            }
        })
        .collect();
    Scenes { field, maps, paths }
}

/// Keeps `keep` of the reports, evenly spread over them (the first always).
fn spread(reports: &mut Vec<ReportMark>, keep: usize) {
    let n = reports.len();
    if n <= keep {
        return;
    }
    let kept: Vec<ReportMark> = (0..keep).map(|k| reports[k * n / keep]).collect();
    *reports = kept;
}

/// A data set's tracks cut into pieces of [`PIECE`] segments, the pieces' boxes in a
/// [`BoxTree`], made once a run: a map asks the tree for the pieces in its frame.
struct Tracks {
    lines: Vec<TrackLine>,
    /// Each piece: its track and the range of its points (the last shared with the next).
    pieces: Vec<(usize, std::ops::RangeInclusive<usize>)>,
    tree: BoxTree,
    extent: Option<Window>,
}

impl Tracks {
    fn new(lines: Vec<TrackLine>) -> Tracks {
        let mut pieces = Vec::new();
        let mut boxes = Vec::new();
        for (t, line) in lines.iter().enumerate() {
            let n = line.points.len();
            for a in (0..n.saturating_sub(1)).step_by(PIECE) {
                let z = (a + PIECE).min(n - 1);
                // A piece with no finite point draws nothing and is left out of the tree.
                if let Some(b) = Window::around(line.points[a..=z].iter().copied()) {
                    pieces.push((t, a..=z));
                    boxes.push(b);
                }
            }
        }
        let extent = Window::around(
            boxes
                .iter()
                .flat_map(|b| [[b.x_min, b.y_min], [b.x_max, b.y_max]]),
        );
        Tracks {
            lines,
            pieces,
            tree: BoxTree::new(boxes),
            extent,
        }
    }

    /// Gives the map the tracks of its frame, in the data set's order: each track with a
    /// piece in the frame, cut to those pieces (a non-finite point breaks the line between
    /// pieces apart); at most [`MAX_MAP_TRACKS`] of them, those its sensors heard first;
    /// and points each report at its track's place in the map's list (for its colour). A
    /// map with nothing of its own to frame it is framed by all the tracks, as
    /// [`FieldPlot`]'s view would be.
    fn give(&self, plot: &mut FieldPlot) {
        if plot.window.is_none() && plot.points_view().is_none() {
            plot.window = self.extent.map(|w| w.padded(0.08, 100.0));
        }
        let frame = plot.shown_window().padded(0.01, 0.0);
        let mut found = self.tree.query(&frame);
        found.sort_unstable_by_key(|&k| (self.pieces[k].0, *self.pieces[k].1.start()));
        // The tracks met, each with its run of pieces in `found`.
        let mut runs: Vec<(usize, std::ops::Range<usize>)> = Vec::new();
        for (j, &k) in found.iter().enumerate() {
            let t = self.pieces[k].0;
            match runs.last_mut() {
                Some((last, r)) if *last == t => r.end = j + 1,
                _ => runs.push((t, j..j + 1)),
            }
        }
        let mut left_out = 0;
        if runs.len() > MAX_MAP_TRACKS {
            let heard: HashSet<usize> = plot
                .sensors
                .iter()
                .flat_map(|s| s.reports.iter().map(|r| r.track))
                .collect();
            left_out = runs.len() - MAX_MAP_TRACKS;
            // Stable: the heard ones first, each group in the data set's order.
            runs.sort_by_key(|(t, _)| !heard.contains(t));
            runs.truncate(MAX_MAP_TRACKS);
            runs.sort_unstable_by_key(|(t, _)| *t);
        }
        let mut place: HashMap<usize, usize> = HashMap::with_capacity(runs.len());
        plot.tracks = runs
            .iter()
            .enumerate()
            .map(|(i, (t, run))| {
                place.insert(*t, i);
                let line = &self.lines[*t];
                let mut points: Vec<[f64; 2]> = Vec::new();
                let mut end = None;
                for &k in &found[run.clone()] {
                    let (a, z) = (*self.pieces[k].1.start(), *self.pieces[k].1.end());
                    if end == Some(a) {
                        points.extend_from_slice(&line.points[a + 1..=z]);
                    } else {
                        if end.is_some() {
                            points.push([f64::NAN, f64::NAN]);
                        }
                        points.extend_from_slice(&line.points[a..=z]);
                    }
                    end = Some(z);
                }
                TrackLine {
                    name: line.name.clone(),
                    points,
                }
            })
            .collect();
        // A report of a track not on the map keeps a colour of its own, past the others.
        let n = plot.tracks.len();
        for s in &mut plot.sensors {
            for r in &mut s.reports {
                r.track = place.get(&r.track).copied().unwrap_or(n + r.track);
            }
        }
        if left_out > 0 {
            plot.info.push(format!(
                "{left_out} more tracks cross the map, not drawn (at most {MAX_MAP_TRACKS} a map)"
            ));
        }
    }
}

/// An angle with three significant digits but no more than four decimals, never "-0".
/// Apart from [`senloc_core::fmt::significant`] on purpose: a label on a picture stops at
/// a ten-thousandth of a degree (nothing drawn shows finer, and the label must stay short)
/// and says `?` where a message would spell the value out.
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
