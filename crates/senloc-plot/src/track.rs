//! The map of a tracking run (`senloc track --plot`): the field's sensors as located, with
//! their 95% ellipses; each target's path, its tracked stretches solid and its gaps
//! dashed, with 95% ellipses along it; and the rays of a bounded, evenly spread part of
//! the reports, each from the path's place when its sound left it back through its sensor
//! (the bias taken off), so that a ray that misses its sensor shows a report the path
//! does not explain. The map is a [`FieldPlot`], drawn as `locate`'s maps are.

use std::path::{Path, PathBuf};

use senloc_core::tracking::{PointStatus, TrackSolution};
use senloc_core::uncertainty::Ellipse;
use senloc_io::SensorResult;

use crate::scene::{MAX_MAP_TRACKS, PlotPaths};
use crate::{
    BearingLines, FieldPlot, PathLayer, PlotError, ReportMark, SensorLayer, Window, field_plot,
};

/// The most rays (bearing lines of reports) the tracking map draws: past it an evenly
/// spread part, which its panel says. Fewer than a locator's map marks: every ray crosses
/// the field, and a thousand already shade it.
pub const MAX_TRACK_RAYS: usize = 1_000;
/// The most 95% ellipses drawn along the paths of one map: past it every k-th of each
/// path's, which the panel says.
pub const MAX_PATH_ELLIPSES: usize = 2_000;

/// One target's path as the map takes it.
#[derive(Debug, Clone, Copy)]
pub struct PathInput<'a> {
    pub name: &'a str,
    pub solution: &'a TrackSolution,
}

/// One report's ray: the path's place when its sound left it (m), the sensor (an index
/// into the field's results), the bearing as reported (radians), and the path (an index
/// into the paths, for its colour).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathRay {
    pub path: usize,
    pub sensor: usize,
    pub at: [f64; 2],
    pub bearing: f64,
}

/// What the tracking map shows beyond the paths.
#[derive(Debug, Clone, Default)]
pub struct TrackPlotOptions {
    pub note: Option<String>,
    pub window: Option<Window>,
    /// A 95% ellipse every this many output points of a tracked stretch (0: none).
    pub ellipse_every: usize,
    /// Lines for the panel (the sound speed, the reports left out, ...).
    pub info: Vec<String>,
    /// The paths are known ones and their ellipses the Cramér–Rao bound
    /// (`track --bound`), not tracked ones.
    pub bound: bool,
}

/// The files of the tracking map: `dir/track.png` and `dir/track.svg`.
pub fn track_plot_paths(dir: &Path) -> PlotPaths {
    PlotPaths::single(dir.join("track"))
}

/// A located sensor's 95% ellipse: its record's, or else the one its standard deviations
/// give (a results file written by hand, or before the ellipse was kept).
fn sensor_ellipse(s: &SensorResult) -> Option<Ellipse> {
    if let Some(e) = s.ellipse95 {
        return Some(Ellipse {
            semi_major: e.semi_major_m,
            semi_minor: e.semi_minor_m,
            orientation: e.orientation_deg.to_radians(),
        });
    }
    let (sx, sy) = (s.sd_x?, s.sd_y?);
    let c = s.cov_xy.unwrap_or(0.0);
    Some(Ellipse::from_cov(
        [[sx * sx, c], [c, sy * sy]],
        senloc_core::dist::CHI2_2_95,
    ))
}

fn ellipse_of(p: &senloc_core::tracking::TrackPoint) -> Ellipse {
    let c = &p.cov;
    Ellipse::from_cov(
        [[c[0][0], c[0][1]], [c[1][0], c[1][1]]],
        senloc_core::dist::CHI2_2_95,
    )
}

/// The tracking map, built and not drawn: at most [`MAX_MAP_TRACKS`] paths,
/// [`MAX_TRACK_RAYS`] rays and [`MAX_PATH_ELLIPSES`] ellipses, whatever the run.
pub fn track_plot(
    sensors: &[SensorResult],
    paths: &[PathInput<'_>],
    rays: &[PathRay],
    opts: &TrackPlotOptions,
) -> FieldPlot {
    let mut plot = FieldPlot::new(format!(
        "{}: {} path{} through {} sensor{}",
        if opts.bound {
            "The bound of tracking"
        } else {
            "Tracking"
        },
        paths.len(),
        if paths.len() == 1 { "" } else { "s" },
        sensors.len(),
        if sensors.len() == 1 { "" } else { "s" }
    ));
    plot.note = opts.note.clone();
    plot.window = opts.window;
    plot.info = opts.info.clone();
    plot.bearing_lines = BearingLines::Thin;
    plot.paths_known = opts.bound;
    let shown = &paths[..paths.len().min(MAX_MAP_TRACKS)];
    if paths.len() > shown.len() {
        plot.info.push(format!(
            "the first {MAX_MAP_TRACKS} of the {} paths drawn",
            paths.len()
        ));
    }
    // Ellipses shared out by the paths' tracked points, every k-th of each.
    let tracked: usize = shown
        .iter()
        .map(|p| {
            p.solution
                .points
                .iter()
                .filter(|q| q.status == PointStatus::Tracked)
                .count()
        })
        .sum();
    let mut every = opts.ellipse_every;
    if every > 0 && tracked / every > MAX_PATH_ELLIPSES {
        every = tracked.div_ceil(MAX_PATH_ELLIPSES);
        plot.info.push(format!(
            "a 95% ellipse every {every} points (at most {MAX_PATH_ELLIPSES} a map)"
        ));
    }
    for p in shown {
        plot.paths.push(path_layer(p, every));
    }
    for s in sensors {
        plot.sensors.push(SensorLayer {
            id: s.id.clone(),
            estimate: Some([s.x, s.y]),
            ellipse: sensor_ellipse(s),
            truth: None,
            // The rays are drawn in the frame: the bias less the convergence.
            bias: (s.bias_deg - s.convergence_deg.unwrap_or(0.0)).to_radians(),
            reports: Vec::new(),
            info: Vec::new(),
        });
    }
    let usable: Vec<&PathRay> = rays
        .iter()
        .filter(|r| r.path < shown.len() && r.sensor < sensors.len())
        .collect();
    let keep = usable.len().min(MAX_TRACK_RAYS);
    for j in 0..keep {
        let r = usable[j * usable.len() / keep];
        plot.sensors[r.sensor].reports.push(ReportMark {
            track: r.path,
            target: r.at,
            bearing: r.bearing,
        });
    }
    if keep < usable.len() {
        plot.info.push(format!(
            "{keep} of the {} reports' rays drawn, evenly spread (at most {MAX_TRACK_RAYS} a map)",
            usable.len()
        ));
    }
    plot
}

/// A path's stretches, gaps (from the last tracked point before to the first after, so
/// that the dashes meet the solid line) and ellipses.
fn path_layer(p: &PathInput<'_>, every: usize) -> PathLayer {
    let pts = &p.solution.points;
    let mut layer = PathLayer {
        name: p.name.to_string(),
        ..PathLayer::default()
    };
    let mut i = 0;
    while i < pts.len() {
        let tracked = pts[i].status == PointStatus::Tracked;
        let mut j = i;
        while j < pts.len() && (pts[j].status == PointStatus::Tracked) == tracked {
            j += 1;
        }
        if tracked {
            layer
                .stretches
                .push(pts[i..j].iter().map(|q| q.pos).collect());
        } else {
            let a = i.saturating_sub(1);
            let z = j.min(pts.len() - 1);
            layer.gaps.push(pts[a..=z].iter().map(|q| q.pos).collect());
        }
        i = j;
    }
    if every > 0 {
        layer.ellipses = pts
            .iter()
            .enumerate()
            .filter(|(k, q)| q.status == PointStatus::Tracked && k % every == 0)
            .map(|(_, q)| (q.pos, ellipse_of(q)))
            .collect();
    }
    layer
}

/// Draws the tracking map into `dir/track.png` and `dir/track.svg` ([`track_plot_paths`];
/// the folder made if missing), every file through [`senloc_io::files`]; returns the
/// files written.
pub fn write_track_plot(
    sensors: &[SensorResult],
    paths: &[PathInput<'_>],
    rays: &[PathRay],
    dir: &Path,
    opts: &TrackPlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let plot = track_plot(sensors, paths, rays, opts);
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Folder {
        dir: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let stem = dir.join("track");
    let out = field_plot(&plot, &stem)?;
    Ok(vec![out.png, out.svg])
}
