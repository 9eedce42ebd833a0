//! Maps of a sensor field in metres, at a true aspect: the target's track, where the target
//! was at each report, the bias-corrected bearings drawn back toward the sensor, the
//! estimate with its 95% error ellipse, and the truth when known (the 1975 report's Figures
//! 12, 13 and 15). One sensor per map, or the whole field on one.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use senloc_core::uncertainty::Ellipse;

use crate::draw::{self, Anchor, DrawResult, Heading, Marker, Note};
use crate::geom::{self, Window};
use crate::{Figure, PlotError, PlotFiles, palette, write_figure};

/// A target's track as a polyline (m); clipped to the view when drawn, so a 50 km track
/// costs nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLine {
    pub name: String,
    /// Positions in time order.
    pub points: Vec<[f64; 2]>,
}

/// One report as the map shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportMark {
    /// Index into `FieldPlot::tracks` of the target heard (for its colour).
    pub track: usize,
    /// Where the target was when the sound of this report left it (m).
    pub target: [f64; 2],
    /// The bearing as the sensor reported it (radians, compass): true bearing + bias.
    pub bearing: f64,
}

/// One sensor on the map.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorLayer {
    pub id: String,
    /// The estimated position (m); `None` for a sensor that could not be located.
    pub estimate: Option<[f64; 2]>,
    /// The 95% error ellipse around the estimate.
    pub ellipse: Option<Ellipse>,
    /// The true position, when known.
    pub truth: Option<[f64; 2]>,
    /// The estimated bias (radians), taken off each reported bearing before it is drawn.
    pub bias: f64,
    pub reports: Vec<ReportMark>,
    /// Lines for the side panel (method, bias, number of reports, ...).
    pub info: Vec<String>,
}

/// A tracked path (`senloc track`): its tracked stretches drawn solid, its gaps dashed
/// (the path's guess there, never to be read as tracked), and 95% ellipses along it; in
/// the colour of the track of the same index, which its reports' marks share.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PathLayer {
    pub name: String,
    /// Each tracked stretch, in time order (m).
    pub stretches: Vec<Vec<[f64; 2]>>,
    /// Each gap, the path's guess across it (m).
    pub gaps: Vec<Vec<[f64; 2]>>,
    /// 95% ellipses of position along the tracked stretches: centre (m) and ellipse.
    pub ellipses: Vec<([f64; 2], Ellipse)>,
}

/// Which bearing lines a map draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BearingLines {
    /// Every report's bearing, from the target back toward the sensor.
    Full,
    /// The same, faint (a whole field).
    Thin,
    /// None; the target positions at the reports are still marked.
    None,
}

/// A map of one sensor or a whole field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldPlot {
    pub title: String,
    /// A line under the map, e.g. "track ASSUMED: not given in the report".
    pub note: Option<String>,
    pub tracks: Vec<TrackLine>,
    /// Tracked paths, drawn over the tracks (a tracker's map has paths and no tracks).
    pub paths: Vec<PathLayer>,
    /// The paths are known (true) paths and their ellipses a bound, not a tracker's
    /// estimate and its uncertainty (the legend says which).
    pub paths_known: bool,
    pub sensors: Vec<SensorLayer>,
    pub bearing_lines: BearingLines,
    /// The part of the plane to show; by default the target positions at the reports, the
    /// estimates, ellipses and truths, with margins. Widened to a true aspect either way.
    pub window: Option<Window>,
    /// Lines for the side panel about the whole plot (files, sound speed, ...).
    pub info: Vec<String>,
    /// Pixels of the PNG (and SVG canvas); with `fit_height` the height is the most the
    /// figure takes.
    pub size: (u32, u32),
    /// Makes the figure only as tall as the view needs at a true aspect (at least 800
    /// pixels, for the side panel), so that a long, narrow field fills its map.
    pub fit_height: bool,
}

impl FieldPlot {
    /// An empty map of 1600 pixels wide and at most 1000 high (fitted), with full
    /// bearing lines.
    pub fn new(title: impl Into<String>) -> FieldPlot {
        FieldPlot {
            title: title.into(),
            note: None,
            tracks: Vec::new(),
            paths: Vec::new(),
            paths_known: false,
            sensors: Vec::new(),
            bearing_lines: BearingLines::Full,
            window: None,
            info: Vec::new(),
            size: (1600, 1000),
            fit_height: true,
        }
    }
}

/// Writes the map to `stem.png` and `stem.svg`.
pub fn field_plot(plot: &FieldPlot, stem: &Path) -> Result<PlotFiles, PlotError> {
    write_figure(plot, stem)
}

const HEADING: Heading = Heading {
    title_size: 26,
    title_top: 14,
    note_size: 15,
    note_line: 22,
    note_pad: 10,
    note_inset: 4,
    note_colour: RGBColor(150, 40, 30),
};
const LABEL_SIZE: u32 = 20;
const TICK_SIZE: u32 = 16;
const PANEL_SIZE: u32 = 16;
const PANEL_WIDTH: i32 = 540;
/// The most tracks the legend names one by one; the others are counted.
const LEGEND_TRACKS: usize = 6;
/// An ellipse whose major semi-axis is shorter than this on the map gets a zoomed inset.
const INSET_BELOW_PX: f64 = 12.0;
/// The least size of an inset (pixels) worth drawing.
const MIN_INSET: i32 = 240;

const TRACK_COLOURS: [RGBColor; 4] = [
    RGBColor(70, 70, 70),
    RGBColor(0, 128, 128),
    RGBColor(140, 86, 75),
    RGBColor(128, 128, 0),
];
/// Sensor colours of a whole field: the palette less the colours the tracks use.
const SENSOR_COLOURS: [usize; 6] = [0, 3, 2, 1, 4, 6];
const ESTIMATE_ONE: RGBColor = RGBColor(214, 39, 40);
const TRUTH: RGBColor = RGBColor(20, 20, 20);
/// A path's gaps: grey and dashed, whatever the path's colour.
const GAP: RGBColor = RGBColor(150, 150, 150);

fn track_colour(i: usize) -> RGBColor {
    TRACK_COLOURS[i % TRACK_COLOURS.len()]
}

fn finite(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A drawable ellipse with some extent, or none.
fn drawable(e: Option<&Ellipse>) -> Option<&Ellipse> {
    e.filter(|e| geom::ellipse_is_drawable(e))
}

impl FieldPlot {
    fn sensor_colour(&self, i: usize) -> RGBColor {
        if self.sensors.len() == 1 {
            ESTIMATE_ONE
        } else {
            palette(SENSOR_COLOURS[i % SENSOR_COLOURS.len()])
        }
    }

    /// The view before it is widened to the plotting area's aspect.
    fn view(&self) -> Window {
        if let Some(w) = self.window.filter(Window::is_usable) {
            return w;
        }
        let w = self
            .points_view()
            .or_else(|| Window::around(self.tracks.iter().flat_map(|t| t.points.iter().copied())));
        match w {
            Some(w) => w.padded(0.08, 100.0),
            None => Window {
                x_min: -1000.0,
                x_max: 1000.0,
                y_min: -1000.0,
                y_max: 1000.0,
            },
        }
    }

    /// The smallest window around what the sensors put on the map (the target at each
    /// report, the estimates with their ellipses, the truths), before any padding; `None`
    /// when they put nothing there, and the view is the tracks'.
    pub(crate) fn points_view(&self) -> Option<Window> {
        let mut pts: Vec<[f64; 2]> = Vec::new();
        for p in &self.paths {
            pts.extend(p.stretches.iter().flatten().copied());
            for (c, e) in &p.ellipses {
                pts.push([c[0] - e.semi_major, c[1] - e.semi_major]);
                pts.push([c[0] + e.semi_major, c[1] + e.semi_major]);
            }
        }
        for s in &self.sensors {
            pts.extend(s.reports.iter().map(|r| r.target));
            for c in [s.estimate, s.truth].into_iter().flatten() {
                pts.push(c);
                if let (Some(e), true) = (drawable(s.ellipse.as_ref()), s.estimate == Some(c)) {
                    pts.push([c[0] - e.semi_major, c[1] - e.semi_major]);
                    pts.push([c[0] + e.semi_major, c[1] + e.semi_major]);
                }
            }
        }
        Window::around(pts)
    }

    /// The far end of a report's bias-corrected bearing line, from the target back past the
    /// estimate (or across the view when there is none).
    fn bearing_end(
        r: &ReportMark,
        bias: f64,
        estimate: Option<[f64; 2]>,
        view: &Window,
    ) -> [f64; 2] {
        let back = r.bearing - bias + std::f64::consts::PI;
        let (s, c) = back.sin_cos();
        let diag = view.width().hypot(view.height());
        let len = match estimate.filter(|e| finite(*e)) {
            Some(e) => {
                let d = dist(r.target, e);
                d + 0.06 * d + 0.015 * diag
            }
            None => diag,
        };
        [r.target[0] + len * s, r.target[1] + len * c]
    }
}

/// Where the parts of a map figure go, in pixels.
struct Layout {
    w: i32,
    h: i32,
    title_h: i32,
    note: Note,
    map_w: i32,
}

const MAP_MARGIN: u32 = 16;
const MAP_LABELS: (u32, u32) = (60, 86);
/// The least height of a fitted map figure: the side panel needs about this much, and
/// more for one sensor, whose panel holds its facts and a zoomed inset.
const MIN_FITTED_HEIGHT: i32 = 800;
const MIN_FITTED_HEIGHT_ONE: i32 = 920;

impl FieldPlot {
    fn layout(&self) -> Layout {
        let w = self.size.0.max(400) as i32;
        let title_h = 54;
        let note = HEADING.note(self.note.as_deref(), w);
        let note_h = note.height;
        let map_w = (w - PANEL_WIDTH).max(200);
        let max_h = self.size.1.max(300) as i32;
        let h = if self.fit_height {
            // The height at which the view fills the map at a true aspect.
            let view = self.view();
            let pw = f64::from(map_w - 2 * MAP_MARGIN as i32 - MAP_LABELS.1 as i32);
            let ph = pw * view.height() / view.width();
            let need = title_h + note_h + 2 * MAP_MARGIN as i32 + MAP_LABELS.0 as i32;
            let want = if ph.is_finite() {
                need + ph.ceil() as i32
            } else {
                max_h
            };
            let least = if self.sensors.len() == 1 {
                MIN_FITTED_HEIGHT_ONE
            } else {
                MIN_FITTED_HEIGHT
            };
            want.clamp(least.min(max_h), max_h)
        } else {
            max_h
        };
        Layout {
            w,
            h,
            title_h,
            note,
            map_w,
        }
    }
}

impl FieldPlot {
    /// The part of the plane the map shows, before it is drawn: the view widened to the
    /// map's plotting area, whose size is the layout's less the chart's margins and label
    /// areas (as [`MapArea::build`] finds it from plotters). A scene selects the tracks to
    /// give a map by it, so that a map costs what it shows.
    pub(crate) fn shown_window(&self) -> Window {
        let Layout {
            h,
            title_h,
            note,
            map_w,
            ..
        } = self.layout();
        let area_h = (h - title_h - note.height).max(200);
        let pw = map_w - 2 * MAP_MARGIN as i32 - MAP_LABELS.1 as i32;
        let ph = area_h - 2 * MAP_MARGIN as i32 - MAP_LABELS.0 as i32;
        self.view().with_aspect(pw.max(0) as u32, ph.max(0) as u32)
    }
}

impl Figure for FieldPlot {
    fn size(&self) -> (u32, u32) {
        let l = self.layout();
        (l.w as u32, l.h as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let Layout {
            w,
            h,
            title_h,
            note,
            map_w,
        } = self.layout();
        HEADING.draw(root, &self.title, &note, (w, h))?;
        let note_h = note.height;
        let map_area = map_area(root, title_h, map_w, h - title_h - note_h);
        let map = MapArea::build(&map_area, self.view(), MAP_MARGIN, MAP_LABELS)?;
        self.draw_map(root, map.mesh(&map_area, "x (m, east)", "y (m, north)")?)?;
        let panel = (map_w + 4, title_h + 8, w - 16, h - note_h - 8);
        self.draw_panel(root, panel, &map)
    }
}

/// The part of the figure the map takes: under the title, left of the panel, above the
/// note (`height` pixels less any note, at least 200).
fn map_area<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title_h: i32,
    map_w: i32,
    height: i32,
) -> DrawingArea<DB, Shift> {
    root.clone()
        .shrink((0, title_h), (map_w as u32, height.max(200) as u32))
}

/// A chart area in metres at a true aspect, and the pixel mapping of its plotting area.
struct MapArea {
    window: Window,
    /// Pixels of the plotting area: left, top, width, height.
    px: (i32, i32, u32, u32),
    margin: u32,
    labels: (u32, u32),
    /// Map offsets: data drawn here is `(p - origin) * unit` (an inset draws about its
    /// estimate, in millimetres when it is that small).
    origin: [f64; 2],
    unit: f64,
}

impl MapArea {
    /// Lays out a chart on `area` once to learn its plotting area, then widens `view` to
    /// that area's aspect.
    fn build<DB: DrawingBackend>(
        area: &DrawingArea<DB, Shift>,
        view: Window,
        margin: u32,
        labels: (u32, u32),
    ) -> Result<MapArea, DrawingAreaErrorKind<DB::ErrorType>> {
        let probe = ChartBuilder::on(area)
            .margin(margin)
            .x_label_area_size(labels.0)
            .y_label_area_size(labels.1)
            .build_cartesian_2d(0f64..1f64, 0f64..1f64)?;
        let (pw, ph) = probe.plotting_area().dim_in_pixel();
        let (bx, by) = probe.plotting_area().get_base_pixel();
        Ok(MapArea {
            window: view.with_aspect(pw, ph),
            px: (bx, by, pw, ph),
            margin,
            labels,
            origin: [0.0, 0.0],
            unit: 1.0,
        })
    }

    /// Metres per pixel.
    fn scale(&self) -> f64 {
        self.window.width() / f64::from(self.px.2.max(1)) / self.unit
    }

    /// Draws the axes, with labels in metres; returns the mapping from the plane to pixels.
    fn mesh<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x_desc: &str,
        y_desc: &str,
    ) -> Result<Mapper, DrawingAreaErrorKind<DB::ErrorType>> {
        let win = self.window;
        let mut chart = ChartBuilder::on(area)
            .margin(self.margin)
            .x_label_area_size(self.labels.0)
            .y_label_area_size(self.labels.1)
            .build_cartesian_2d(win.x_min..win.x_max, win.y_min..win.y_max)?;
        let d = geom::tick_decimals(win.width().min(win.height()));
        let f = move |v: &f64| geom::tick_label(*v, d);
        let small = self.labels.1 < 80;
        let (label, tick) = if small {
            (15, 13)
        } else {
            (LABEL_SIZE, TICK_SIZE)
        };
        chart
            .configure_mesh()
            .x_desc(draw::visible(x_desc))
            .y_desc(draw::visible(y_desc))
            .axis_desc_style((crate::FAMILY, label))
            .label_style((crate::FAMILY, tick))
            .x_label_formatter(&f)
            .y_label_formatter(&f)
            .x_labels((self.px.2 / 110).max(3) as usize)
            .y_labels((self.px.3 / 90).max(3) as usize)
            .bold_line_style(RGBColor(222, 222, 222))
            .light_line_style(RGBColor(243, 243, 243))
            .draw()?;
        // Our own mapping, the same linear one plotters uses, so that drawing helpers
        // need not carry the chart's types.
        Ok(Mapper {
            window: win,
            px: self.px,
            origin: self.origin,
            unit: self.unit,
        })
    }
}

/// From the plane (m) to figure pixels.
#[derive(Clone, Copy)]
struct Mapper {
    window: Window,
    px: (i32, i32, u32, u32),
    origin: [f64; 2],
    unit: f64,
}

impl Mapper {
    fn at(&self, p: [f64; 2]) -> (i32, i32) {
        let w = &self.window;
        let (x, y) = (
            (p[0] - self.origin[0]) * self.unit,
            (p[1] - self.origin[1]) * self.unit,
        );
        let fx = (x - w.x_min) / w.width();
        let fy = (w.y_max - y) / w.height();
        let px = f64::from(self.px.0) + fx * f64::from(self.px.2);
        let py = f64::from(self.px.1) + fy * f64::from(self.px.3);
        // Clipped data stays on the chart; the clamp only guards the conversion.
        (
            px.round().clamp(-1e6, 1e6) as i32,
            py.round().clamp(-1e6, 1e6) as i32,
        )
    }

    /// The visible window in plane coordinates (before the origin shift).
    fn plane_window(&self) -> Window {
        let w = &self.window;
        Window {
            x_min: w.x_min / self.unit + self.origin[0],
            x_max: w.x_max / self.unit + self.origin[0],
            y_min: w.y_min / self.unit + self.origin[1],
            y_max: w.y_max / self.unit + self.origin[1],
        }
    }

    /// Metres per pixel.
    fn scale(&self) -> f64 {
        self.window.width() / f64::from(self.px.2.max(1)) / self.unit
    }

    /// Draws the parts of a polyline in view.
    fn polyline<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        pts: &[[f64; 2]],
        colour: RGBAColor,
        width: u32,
        dashed: bool,
    ) -> DrawResult<DB> {
        for piece in geom::clip_polyline(pts, &self.plane_window()) {
            let mut px: Vec<(i32, i32)> = piece.iter().map(|&p| self.at(p)).collect();
            // Points that fall on one pixel draw nothing more: a track sampled every metre
            // costs the SVG what its path on the map is long, not what its file is.
            px.dedup();
            draw::polyline(root, &px, colour, width, dashed)?;
        }
        Ok(())
    }

    /// An estimate's ellipse: filled faintly when it is wholly in view, outlined always.
    fn ellipse<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        centre: [f64; 2],
        e: &Ellipse,
        colour: RGBColor,
    ) -> DrawResult<DB> {
        let outline = geom::ellipse_outline(centre, e, 96);
        let view = self.plane_window();
        if outline.iter().all(|&p| view.contains(p)) {
            let px: Vec<(i32, i32)> = outline.iter().map(|&p| self.at(p)).collect();
            draw::fill_polygon(root, &px, colour.mix(0.18))?;
        }
        self.polyline(root, &outline, colour.to_rgba(), 2, false)
    }
}

impl FieldPlot {
    /// The map's contents: tracks, bearing lines, target positions, ellipses, markers.
    fn draw_map<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        m: Mapper,
    ) -> DrawResult<DB> {
        let view = m.plane_window();
        for (i, t) in self.tracks.iter().enumerate() {
            let colour = track_colour(i);
            m.polyline(root, &t.points, colour.mix(0.6), 2, false)?;
            self.track_arrow(root, &m, t, colour)?;
        }
        for (i, p) in self.paths.iter().enumerate() {
            let colour = track_colour(i);
            for g in &p.gaps {
                m.polyline(root, g, GAP.mix(0.8), 2, true)?;
            }
            for (c, e) in &p.ellipses {
                if finite(*c) && geom::ellipse_is_drawable(e) && e.semi_major > 0.0 {
                    m.polyline(
                        root,
                        &geom::ellipse_outline(*c, e, 48),
                        colour.mix(0.5),
                        1,
                        false,
                    )?;
                }
            }
            for st in &p.stretches {
                m.polyline(root, st, colour.mix(0.9), 3, false)?;
            }
            // The arrow and the name on the longest stretch, as a track has them.
            if let Some(longest) = p.stretches.iter().max_by_key(|s| s.len()) {
                let line = TrackLine {
                    name: p.name.clone(),
                    points: longest.clone(),
                };
                self.track_arrow(root, &m, &line, colour)?;
            }
        }
        if self.bearing_lines != BearingLines::None {
            let alpha = if self.bearing_lines == BearingLines::Full {
                0.45
            } else {
                0.18
            };
            for s in &self.sensors {
                for r in &s.reports {
                    if !(finite(r.target) && r.bearing.is_finite() && s.bias.is_finite()) {
                        continue;
                    }
                    let end = Self::bearing_end(r, s.bias, s.estimate, &view);
                    m.polyline(
                        root,
                        &[r.target, end],
                        track_colour(r.track).mix(alpha),
                        1,
                        false,
                    )?;
                }
            }
        }
        for s in &self.sensors {
            for r in &s.reports {
                if finite(r.target) && view.contains(r.target) {
                    let c = track_colour(r.track);
                    root.draw(&Circle::new(m.at(r.target), 4, c.filled()))?;
                }
            }
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let colour = self.sensor_colour(i);
            if let (Some(c), Some(e)) = (s.estimate, drawable(s.ellipse.as_ref())) {
                if finite(c) && e.semi_major > 0.0 {
                    m.ellipse(root, c, e, colour)?;
                }
            }
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let colour = self.sensor_colour(i);
            if let Some(t) = s.truth.filter(|&t| finite(t) && view.contains(t)) {
                draw::marker(root, m.at(t), Marker::Cross, TRUTH, 7)?;
            }
            if let Some(c) = s.estimate.filter(|&c| finite(c) && view.contains(c)) {
                draw::marker(root, m.at(c), Marker::Circle, colour, 6)?;
            }
            // A whole field names its sensors on the map.
            if self.sensors.len() > 1 {
                if let Some(c) = s
                    .estimate
                    .or(s.truth)
                    .filter(|&c| finite(c) && view.contains(c))
                {
                    let (x, y) = m.at(c);
                    draw::text(root, &s.id, (x + 10, y - 22), 15, colour, Anchor::TopLeft)?;
                }
            }
        }
        Ok(())
    }

    /// An arrowhead on the longest visible piece of a track, pointing the way the target
    /// went, with the target's name beside it.
    fn track_arrow<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        m: &Mapper,
        t: &TrackLine,
        colour: RGBColor,
    ) -> DrawResult<DB> {
        let pieces = geom::clip_polyline(&t.points, &m.plane_window());
        let Some(piece) = pieces.iter().max_by(|a, b| {
            let len = |p: &Vec<[f64; 2]>| p.windows(2).map(|w| dist(w[0], w[1])).sum::<f64>();
            len(a).total_cmp(&len(b))
        }) else {
            return Ok(());
        };
        let px: Vec<(f64, f64)> = piece
            .iter()
            .map(|&p| {
                let (x, y) = m.at(p);
                (f64::from(x), f64::from(y))
            })
            .collect();
        let total: f64 = px
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum();
        if total < 40.0 {
            return Ok(());
        }
        // The arrow sits a quarter of the way along, clear of the sensor in the middle.
        let mut left = 0.25 * total;
        for w in px.windows(2) {
            let seg = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            if seg <= 0.0 {
                continue;
            }
            if left <= seg {
                let (ux, uy) = ((w[1].0 - w[0].0) / seg, (w[1].1 - w[0].1) / seg);
                let (x, y) = (w[0].0 + ux * left, w[0].1 + uy * left);
                let pt = |a: f64, b: f64| ((x + a).round() as i32, (y + b).round() as i32);
                let tip = pt(ux * 9.0, uy * 9.0);
                let l = pt(-ux * 9.0 - uy * 7.0, -uy * 9.0 + ux * 7.0);
                let r = pt(-ux * 9.0 + uy * 7.0, -uy * 9.0 - ux * 7.0);
                root.draw(&Polygon::new(vec![tip, l, r], colour.filled()))?;
                // The name goes on the side of the track away from the arrow's left wing.
                let (nx, ny) = (uy * 16.0, -ux * 16.0);
                let at = pt(nx - 6.0, ny - 8.0);
                draw::text(root, &t.name, at, 15, colour, Anchor::TopLeft)?;
                return Ok(());
            }
            left -= seg;
        }
        Ok(())
    }

    /// The panel beside the map: legend, facts, and the inset for a tiny ellipse.
    fn draw_panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        (left, top, right, bottom): (i32, i32, i32, i32),
        map: &MapArea,
    ) -> DrawResult<DB> {
        let line_h = 22;
        let chars = ((right - left - 56) as f64 / (f64::from(PANEL_SIZE) * 0.55)) as usize;
        let mut y = top + 10;
        let one = self.sensors.len() == 1;
        let view = map.window;

        // Legend.
        let mut entries: Vec<(Glyph, String)> = Vec::new();
        let mut tracks_shown = 0usize;
        for (i, t) in self.tracks.iter().enumerate() {
            if !geom::clip_polyline(&t.points, &view).is_empty() {
                tracks_shown += 1;
                if tracks_shown <= LEGEND_TRACKS {
                    entries.push((
                        Glyph::Line(track_colour(i).mix(0.6)),
                        format!("track {} (arrow: direction of travel)", t.name),
                    ));
                }
            }
        }
        if tracks_shown > LEGEND_TRACKS {
            entries.push((
                Glyph::Line(track_colour(LEGEND_TRACKS).mix(0.6)),
                format!(
                    "and {} more tracks, named on the map",
                    tracks_shown - LEGEND_TRACKS
                ),
            ));
        }
        for (i, p) in self.paths.iter().enumerate().take(LEGEND_TRACKS) {
            entries.push((
                Glyph::Line(track_colour(i).mix(0.9)),
                if self.paths_known {
                    format!("path {} as known (arrow: direction of travel)", p.name)
                } else {
                    format!("path {} as tracked (arrow: direction of travel)", p.name)
                },
            ));
        }
        if self.paths.len() > LEGEND_TRACKS {
            entries.push((
                Glyph::Line(track_colour(LEGEND_TRACKS).mix(0.9)),
                format!(
                    "and {} more paths, named on the map",
                    self.paths.len() - LEGEND_TRACKS
                ),
            ));
        }
        if self.paths.iter().any(|p| !p.gaps.is_empty()) {
            entries.push((
                Glyph::Dashed(GAP.mix(0.8)),
                "gap: too few sensors or too narrow an angle (the path's guess, dashed)".into(),
            ));
        }
        if let Some(i) = self.paths.iter().position(|p| !p.ellipses.is_empty()) {
            entries.push((
                Glyph::Ellipse(track_colour(i)),
                if self.paths_known {
                    "the bound's 95% ellipses along the path".into()
                } else {
                    "95% ellipses along the path".into()
                },
            ));
        }
        let n_reports: usize = self.sensors.iter().map(|s| s.reports.len()).sum();
        if n_reports > 0 {
            entries.push((
                Glyph::Dot(track_colour(0)),
                format!("target when each report's sound left it ({n_reports})"),
            ));
            if self.bearing_lines != BearingLines::None {
                entries.push((
                    Glyph::Line(track_colour(0).mix(0.45)),
                    "reported bearing minus bias, drawn back toward the sensor".into(),
                ));
            }
        }
        let any_est = self.sensors.iter().any(|s| s.estimate.is_some());
        if any_est {
            let c = if one {
                ESTIMATE_ONE
            } else {
                RGBColor(90, 90, 90)
            };
            entries.push((Glyph::Marker(Marker::Circle, c), "estimate".into()));
        }
        let ellipses: Vec<(usize, &Ellipse)> = self
            .sensors
            .iter()
            .enumerate()
            .filter_map(|(i, s)| {
                drawable(s.ellipse.as_ref())
                    .filter(|_| s.estimate.is_some())
                    .map(|e| (i, e))
            })
            .collect();
        if let Some((i, e)) = ellipses.first() {
            let text = if one {
                format!(
                    "95% error ellipse: semi-axes {} and {}, major axis toward {:.0} deg",
                    geom::length(e.semi_major),
                    geom::length(e.semi_minor),
                    e.orientation.to_degrees()
                )
            } else {
                "95% error ellipses (semi-axes below)".into()
            };
            entries.push((Glyph::Ellipse(self.sensor_colour(*i)), text));
        }
        if self.sensors.iter().any(|s| s.truth.is_some()) {
            entries.push((Glyph::Marker(Marker::Cross, TRUTH), "truth".into()));
        }
        let box_top = y;
        y += 8;
        let mut drawn = Vec::new();
        for (g, text) in &entries {
            let lines = geom::wrap(text, chars.max(10));
            drawn.push((g, y, lines.clone()));
            y += line_h * lines.len().max(1) as i32 + 4;
        }
        if !entries.is_empty() {
            draw::frame(root, (left, box_top), (right, y + 4))?;
            for (g, gy, lines) in drawn {
                g.draw(root, (left + 24, gy + 10))?;
                for (k, l) in lines.iter().enumerate() {
                    draw::text(
                        root,
                        l,
                        (left + 50, gy + 10 + line_h * k as i32),
                        PANEL_SIZE,
                        BLACK,
                        Anchor::CentreLeft,
                    )?;
                }
            }
            y += 18;
        }

        // Facts.
        let mut facts: Vec<(Option<RGBColor>, String)> = Vec::new();
        for l in &self.info {
            facts.push((None, l.clone()));
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let err = match (s.estimate, s.truth) {
                (Some(e), Some(t)) if finite(e) && finite(t) => Some(dist(e, t)),
                _ => None,
            };
            if one {
                facts.extend(s.info.iter().map(|l| (None, l.clone())));
                if s.estimate.is_some() && drawable(s.ellipse.as_ref()).is_none() {
                    facts.push((None, "no error ellipse: the method gives none".into()));
                }
                if let Some(d) = err {
                    facts.push((
                        None,
                        format!("distance from the truth: {}", geom::length(d)),
                    ));
                }
            } else {
                let mut l = s.id.clone();
                match drawable(s.ellipse.as_ref()) {
                    Some(e) if s.estimate.is_some() => l.push_str(&format!(
                        ": 95% semi-axes {} and {}",
                        geom::length(e.semi_major),
                        geom::length(e.semi_minor)
                    )),
                    _ if s.estimate.is_none() => l.push_str(": not located"),
                    _ => l.push_str(": no ellipse"),
                }
                if let Some(d) = err {
                    l.push_str(&format!(", {} from the truth", geom::length(d)));
                }
                facts.push((Some(self.sensor_colour(i)), l));
                facts.extend(s.info.iter().map(|l| (None, format!("    {l}"))));
            }
        }
        let inset = if one { self.inset_plan(map) } else { None };
        let reserve = if inset.is_some() { MIN_INSET } else { 0 };
        let max_y = bottom - reserve;
        for (k, (c, l)) in facts.iter().enumerate() {
            let lines = geom::wrap(l, chars.max(10));
            if y + line_h * lines.len() as i32 > max_y {
                let more = facts.len() - k;
                draw::text(
                    root,
                    &format!("... and {more} more"),
                    (left + 8, y),
                    PANEL_SIZE,
                    BLACK,
                    Anchor::TopLeft,
                )?;
                y += line_h;
                break;
            }
            for (j, l) in lines.iter().enumerate() {
                if let (Some(c), 0) = (c, j) {
                    root.draw(&Rectangle::new(
                        [(left + 8, y + 4), (left + 20, y + 16)],
                        c.filled(),
                    ))?;
                }
                draw::text(root, l, (left + 28, y), PANEL_SIZE, BLACK, Anchor::TopLeft)?;
                y += line_h;
            }
        }

        if let Some(plan) = inset {
            let size = (bottom - y - 10).min(right - left).max(0);
            if size >= MIN_INSET - 20 {
                let top = bottom - size;
                self.draw_inset(
                    root,
                    (left, top, left + size.min(right - left), bottom),
                    map,
                    &plan,
                )?;
            }
        }
        Ok(())
    }

    /// The zoom around the estimate when its ellipse (or its distance from the truth) is
    /// too small to see on the map: the half-size of the inset's view, in metres.
    fn inset_plan(&self, map: &MapArea) -> Option<InsetPlan> {
        let s = self.sensors.first()?;
        let c = s.estimate.filter(|c| finite(*c))?;
        let a = drawable(s.ellipse.as_ref()).map_or(0.0, |e| e.semi_major);
        let off = s.truth.filter(|t| finite(*t)).map_or(0.0, |t| dist(c, t));
        let feature = a.max(off);
        if feature <= 0.0 || feature / map.scale() >= INSET_BELOW_PX {
            return None;
        }
        let half = (1.5 * a).max(1.25 * off);
        Some(InsetPlan { centre: c, half })
    }

    fn draw_inset<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        (left, top, right, bottom): (i32, i32, i32, i32),
        map: &MapArea,
        plan: &InsetPlan,
    ) -> DrawResult<DB> {
        let Some(s) = self.sensors.first() else {
            return Ok(());
        };
        let title_h = 26;
        draw::frame(root, (left, top), (right, bottom))?;
        let area = root.clone().shrink(
            ((left + 1) as u32, (top + title_h) as u32),
            (
                (right - left - 2).max(10) as u32,
                (bottom - top - title_h - 1).max(10) as u32,
            ),
        );
        // Below a metre the inset counts in millimetres, so its ticks stay short.
        let (unit, name) = if plan.half < 1.0 {
            (1000.0, "mm")
        } else {
            (1.0, "m")
        };
        let half = plan.half * unit;
        let view = Window {
            x_min: -half,
            x_max: half,
            y_min: -half,
            y_max: half,
        };
        let mut inset = MapArea::build(&area, view, 8, (46, 70))?;
        inset.origin = plan.centre;
        inset.unit = unit;
        let m = inset.mesh(
            &area,
            &format!("east of the estimate ({name})"),
            &format!("north of the estimate ({name})"),
        )?;
        let zoom = map.scale() / m.scale();
        draw::text(
            root,
            &format!("zoom around the estimate (x{})", round_zoom(zoom)),
            ((left + right) / 2, top + 5),
            PANEL_SIZE,
            BLACK,
            Anchor::TopCentre,
        )?;
        let map_view = map.window;
        if self.bearing_lines != BearingLines::None {
            for r in &s.reports {
                if !(finite(r.target) && r.bearing.is_finite() && s.bias.is_finite()) {
                    continue;
                }
                let end = Self::bearing_end(r, s.bias, s.estimate, &map_view);
                m.polyline(
                    root,
                    &[r.target, end],
                    track_colour(r.track).mix(0.45),
                    1,
                    false,
                )?;
            }
        }
        let colour = ESTIMATE_ONE;
        if let Some(e) = drawable(s.ellipse.as_ref()).filter(|e| e.semi_major > 0.0) {
            m.ellipse(root, plan.centre, e, colour)?;
        }
        if let Some(t) = s
            .truth
            .filter(|&t| finite(t) && m.plane_window().contains(t))
        {
            draw::marker(root, m.at(t), Marker::Cross, TRUTH, 7)?;
        }
        draw::marker(root, m.at(plan.centre), Marker::Circle, colour, 6)
    }
}

fn round_zoom(z: f64) -> String {
    if !z.is_finite() || z <= 0.0 {
        return "?".into();
    }
    let p = 10f64.powf(z.log10().floor() - 1.0).max(1.0);
    format!("{:.0}", (z / p).round() * p)
}

struct InsetPlan {
    centre: [f64; 2],
    half: f64,
}

/// A legend sample.
enum Glyph {
    Line(RGBAColor),
    Dashed(RGBAColor),
    Dot(RGBColor),
    Marker(Marker, RGBColor),
    Ellipse(RGBColor),
}

impl Glyph {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        (x, y): (i32, i32),
    ) -> DrawResult<DB> {
        match *self {
            Glyph::Line(c) => draw::polyline(root, &[(x - 14, y), (x + 14, y)], c, 2, false),
            Glyph::Dashed(c) => draw::polyline(root, &[(x - 16, y), (x + 16, y)], c, 2, true),
            Glyph::Dot(c) => root.draw(&Circle::new((x, y), 4, c.filled())),
            Glyph::Marker(mk, c) => draw::marker(root, (x, y), mk, c, 6),
            Glyph::Ellipse(c) => {
                let e = Ellipse {
                    semi_major: 14.0,
                    semi_minor: 7.0,
                    orientation: 60f64.to_radians(),
                };
                // In pixels, y down: flip the outline's north.
                let pts: Vec<(i32, i32)> = geom::ellipse_outline([0.0, 0.0], &e, 48)
                    .iter()
                    .map(|p| (x + p[0].round() as i32, y - p[1].round() as i32))
                    .collect();
                draw::fill_polygon(root, &pts, c.mix(0.18))?;
                draw::polyline(root, &pts, c.to_rgba(), 2, false)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The window a scene selects tracks by is the one plotters draws: for one sensor and
    /// for a field, fitted or not, with and without a note, long east-west and north-south.
    #[test]
    fn the_shown_window_is_the_one_drawn() {
        let layer = |id: &str, at: [f64; 2]| SensorLayer {
            id: id.into(),
            estimate: Some(at),
            ellipse: None,
            truth: None,
            bias: 0.0,
            reports: Vec::new(),
            info: Vec::new(),
        };
        let mut cases = Vec::new();
        for (n, far, note, fit) in [
            (1, [5000.0, 10.0], None, true),
            (2, [10.0, 5000.0], Some("a note".to_string()), true),
            (3, [300.0, 200.0], Some("a longer note ".repeat(40)), false),
        ] {
            let mut p = FieldPlot::new("t");
            p.note = note;
            p.fit_height = fit;
            p.sensors.push(layer("a", [0.0, 0.0]));
            for i in 1..n {
                p.sensors
                    .push(layer(&format!("s{i}"), [far[0] / f64::from(i), far[1]]));
            }
            cases.push(p);
        }
        for p in cases {
            let l = p.layout();
            let mut text = String::new();
            let root = SVGBackend::with_string(&mut text, p.size()).into_drawing_area();
            let area = map_area(&root, l.title_h, l.map_w, l.h - l.title_h - l.note.height);
            let drawn = MapArea::build(&area, p.view(), MAP_MARGIN, MAP_LABELS)
                .unwrap()
                .window;
            let shown = p.shown_window();
            let tol = 1e-9 * drawn.width().max(drawn.height());
            for (a, b) in [
                (drawn.x_min, shown.x_min),
                (drawn.x_max, shown.x_max),
                (drawn.y_min, shown.y_min),
                (drawn.y_max, shown.y_max),
            ] {
                assert!((a - b).abs() <= tol, "{drawn:?} drawn, {shown:?} shown");
            }
        }
    }

    /// A bias-corrected bearing drawn from the target passes through the sensor and ends a
    /// little beyond it.
    #[test]
    fn bearing_lines_run_back_through_the_sensor() {
        let sensor = [100.0f64, 100.0];
        let target = [0.0f64, 0.0];
        let bias = 5f64.to_radians();
        // From the sensor the target lies to the south-west: -135 degrees.
        let truth = (target[0] - sensor[0]).atan2(target[1] - sensor[1]);
        let r = ReportMark {
            track: 0,
            target,
            bearing: truth + bias,
        };
        let view = Window {
            x_min: -50.0,
            x_max: 150.0,
            y_min: -50.0,
            y_max: 150.0,
        };
        let end = FieldPlot::bearing_end(&r, bias, Some(sensor), &view);
        // On the line through target and sensor (north-east), past the sensor.
        assert!((end[0] - end[1]).abs() < 1e-9, "{end:?}");
        let d = dist(target, sensor);
        let len = dist(target, end);
        assert!(
            len > d && len < 1.2 * d,
            "length {len} for a sensor {d} away"
        );
    }
}
