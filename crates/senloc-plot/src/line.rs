//! Line charts: several named series against one x axis, a legend beside the chart, an
//! optional log-scale y axis (radial errors run from 0.1 m to 5000 m).

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

pub use crate::draw::Marker;
use crate::draw::{self, Anchor, DrawResult, Heading};
use crate::geom::{self, Window};
use crate::{Figure, PlotError, PlotFiles, palette, write_figure};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A line through the points, with a marker at each.
    LineMarkers,
    /// Markers only (printed values, measurements).
    Markers,
    /// A line only.
    Line,
}

/// One named series of a line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry.
    pub name: String,
    /// (x, y) in data units; points that are not finite (or not positive on a log axis)
    /// are left out, and a line breaks there.
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
    /// Index into the fixed palette (wraps).
    pub colour: usize,
    /// A dashed line, e.g. for a second method beside a solid first one.
    pub dashed: bool,
    pub marker: Marker,
}

impl Series {
    /// A solid line with circle markers.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series {
            name: name.into(),
            points,
            style: SeriesStyle::LineMarkers,
            colour,
            dashed: false,
            marker: Marker::Circle,
        }
    }

    /// Square markers without a line.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>, colour: usize) -> Series {
        Series {
            name: name.into(),
            points,
            style: SeriesStyle::Markers,
            colour,
            dashed: false,
            marker: Marker::Square,
        }
    }

    /// The same series with a dashed line.
    pub fn dashed(mut self) -> Series {
        self.dashed = true;
        self
    }

    /// The same series with another marker.
    pub fn with_marker(mut self, m: Marker) -> Series {
        self.marker = m;
        self
    }

    /// The same series drawn as `style`.
    pub fn with_style(mut self, style: SeriesStyle) -> Series {
        self.style = style;
        self
    }
}

/// A line chart: title, axis labels (with units), series, legend.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    pub title: String,
    /// The x axis label, with its unit: "course error (deg)".
    pub x_label: String,
    /// The y axis label, with its unit: "radial error (m)".
    pub y_label: String,
    pub series: Vec<Series>,
    /// A log-scale y axis.
    pub log_y: bool,
    /// The x range; by default the data's, padded a little.
    pub x_range: Option<(f64, f64)>,
    /// The y range; by default the data's (whole decades on a log axis).
    pub y_range: Option<(f64, f64)>,
    /// A line under the chart, e.g. where the printed values come from.
    pub note: Option<String>,
    /// Pixels of the PNG (and SVG canvas).
    pub size: (u32, u32),
}

impl LineChart {
    /// An empty chart of 1400 x 900 pixels with a linear y axis.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> LineChart {
        LineChart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            log_y: false,
            x_range: None,
            y_range: None,
            note: None,
            size: (1400, 900),
        }
    }
}

/// Writes the chart to `stem.png` and `stem.svg`.
pub fn line_chart(chart: &LineChart, stem: &Path) -> Result<PlotFiles, PlotError> {
    write_figure(chart, stem)
}

const HEADING: Heading = Heading {
    title_size: 28,
    title_top: 16,
    note_size: 14,
    note_line: 20,
    note_pad: 12,
    note_inset: 6,
    note_colour: RGBColor(120, 40, 30),
};
const LABEL_SIZE: u32 = 20;
const TICK_SIZE: u32 = 16;
const LEGEND_SIZE: u32 = 16;
const LEGEND_WIDTH: i32 = 330;
const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);

/// The grid and labels of a log y axis: a bold line and a label at each decade, light
/// lines at 2..9 times it, and labels at 2 and 5 too when the axis spans two decades or
/// less.
fn log_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &dyn Fn([f64; 2]) -> (i32, i32),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> DrawResult<DB> {
    let (k0, k1) = (y0.log10().floor() as i32, y1.log10().ceil() as i32);
    let few = k1 - k0 <= 2;
    for k in k0..=k1 {
        for m in 1..=9 {
            let v = f64::from(m) * 10f64.powi(k);
            // A hair of slack so that the ends of the range, 0.1 and 1000, count as in.
            if v < y0 * (1.0 - 1e-9) || v > y1 * (1.0 + 1e-9) {
                continue;
            }
            let (a, b) = (map([x0, v.log10()]), map([x1, v.log10()]));
            let edge = (v / y0 - 1.0).abs() < 1e-9 || (v / y1 - 1.0).abs() < 1e-9;
            if !edge {
                let c = if m == 1 { GRID_BOLD } else { GRID_LIGHT };
                draw::polyline(root, &[a, b], c.to_rgba(), 1, false)?;
            }
            if m == 1 || (few && (m == 2 || m == 5)) {
                draw::polyline(
                    root,
                    &[(a.0 - 6, a.1), (a.0, a.1)],
                    BLACK.to_rgba(),
                    1,
                    false,
                )?;
                draw::text(
                    root,
                    &geom::log_tick_label(v),
                    (a.0 - 10, a.1),
                    TICK_SIZE,
                    BLACK,
                    Anchor::CentreRight,
                )?;
            }
        }
    }
    Ok(())
}

/// The y value the chart works with: log10 on a log axis, so clipping stays linear.
fn ty(log: bool, y: f64) -> f64 {
    if log { y.log10() } else { y }
}

fn ty_inv(log: bool, t: f64) -> f64 {
    if log { 10f64.powf(t) } else { t }
}

fn usable(log: bool, (x, y): (f64, f64)) -> bool {
    x.is_finite() && y.is_finite() && (!log || y > 0.0)
}

impl LineChart {
    /// The data ranges: the user's, or the data's padded; always usable.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let log = self.log_y;
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|&p| usable(log, p))
            .collect();
        let xr = match self.x_range {
            Some((a, b)) if a.is_finite() && b.is_finite() && a < b => (a, b),
            _ => {
                let (lo, hi) = pts
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                        (lo.min(p.0), hi.max(p.0))
                    });
                if lo.is_finite() && hi > lo {
                    let pad = 0.03 * (hi - lo);
                    (lo - pad, hi + pad)
                } else if lo.is_finite() {
                    (lo - 1.0, lo + 1.0)
                } else {
                    (0.0, 1.0)
                }
            }
        };
        let user_y = self
            .y_range
            .filter(|&(a, b)| a.is_finite() && b.is_finite() && a < b && (!log || a > 0.0));
        let yr = match user_y {
            Some(r) => r,
            None => {
                let (lo, hi) = pts
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                        (lo.min(p.1), hi.max(p.1))
                    });
                match (log, lo.is_finite()) {
                    (true, true) => {
                        // Whole decades: a reader takes values off a log axis by them.
                        let a = 10f64.powf(lo.log10().floor());
                        let mut b = 10f64.powf(hi.log10().ceil());
                        if b <= a {
                            b = a * 10.0;
                        }
                        (a, b)
                    }
                    (true, false) => (1.0, 10.0),
                    (false, true) => {
                        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
                        // A chart of errors reads best from 0 when the data are near it.
                        let lo = if lo >= 0.0 && lo < 0.5 * span {
                            0.0
                        } else {
                            lo - 0.05 * span
                        };
                        (lo, hi + 0.05 * span)
                    }
                    (false, false) => (0.0, 1.0),
                }
            }
        };
        (xr, yr)
    }
}

impl Figure for LineChart {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (w, h) = self.size;
        let (w, h) = (w as i32, h as i32);
        let title_h = 56;
        let note = HEADING.note(self.note.as_deref(), w);
        let note_h = note.height;
        HEADING.draw(root, &self.title, &note, (w, h))?;
        let chart_area = root.clone().shrink(
            (0, title_h),
            (
                (w - LEGEND_WIDTH).max(100) as u32,
                (h - title_h - note_h).max(100) as u32,
            ),
        );
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut b = ChartBuilder::on(&chart_area);
        b.margin(16).x_label_area_size(64).y_label_area_size(96);
        if self.log_y {
            let mut chart = b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            self.mesh_and_series(root, &mut chart, (x0, x1), (y0, y1))?;
        } else {
            let mut chart = b.build_cartesian_2d(x0..x1, y0..y1)?;
            self.mesh_and_series(root, &mut chart, (x0, x1), (y0, y1))?;
        }
        let legend_left = w - LEGEND_WIDTH + 8;
        self.legend(root, (legend_left, title_h + 16))
    }
}

impl LineChart {
    fn mesh_and_series<DB: DrawingBackend, Y>(
        &self,
        root: &DrawingArea<DB, Shift>,
        chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
    ) -> DrawResult<DB>
    where
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let log = self.log_y;
        let xd = geom::tick_decimals(x1 - x0);
        let yd = geom::tick_decimals(y1 - y0);
        let xf = move |v: &f64| geom::tick_label(*v, xd);
        let yf = move |v: &f64| {
            if log {
                geom::log_tick_label(*v)
            } else {
                geom::tick_label(*v, yd)
            }
        };
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(draw::visible(&self.x_label))
            .y_desc(draw::visible(&self.y_label))
            .axis_desc_style((crate::FAMILY, LABEL_SIZE))
            .label_style((crate::FAMILY, TICK_SIZE))
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .x_labels(10)
            .y_labels(10)
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT);
        if log {
            // plotters' log ticks skip the lowest decade at times; the decades are drawn
            // here instead.
            mesh.disable_y_mesh()
                .set_tick_mark_size(LabelAreaPosition::Left, 0)
                .y_label_formatter(&|_| String::new());
        }
        mesh.draw()?;
        let win = Window {
            x_min: x0,
            x_max: x1,
            y_min: ty(log, y0),
            y_max: ty(log, y1),
        };
        let map = |p: [f64; 2]| chart.backend_coord(&(p[0], ty_inv(log, p[1])));
        if log {
            log_grid(root, &map, (x0, x1), (y0, y1))?;
        }
        let mut plotted = 0;
        for s in &self.series {
            let colour = palette(s.colour);
            // Runs of usable points; a line breaks where a point is missing.
            let mut runs: Vec<Vec<[f64; 2]>> = vec![Vec::new()];
            for &p in &s.points {
                if usable(log, p) {
                    if let Some(run) = runs.last_mut() {
                        run.push([p.0, ty(log, p.1)]);
                    }
                } else if runs.last().is_some_and(|r| !r.is_empty()) {
                    runs.push(Vec::new());
                }
            }
            if s.style != SeriesStyle::Markers {
                for run in &runs {
                    for piece in geom::clip_polyline(run, &win) {
                        let px: Vec<(i32, i32)> = piece.iter().map(|&p| map(p)).collect();
                        draw::polyline(root, &px, colour.to_rgba(), 2, s.dashed)?;
                    }
                }
            }
            if s.style != SeriesStyle::Line {
                for p in runs.iter().flatten() {
                    if win.contains(*p) {
                        draw::marker(root, map(*p), s.marker, colour, 5)?;
                    }
                }
            }
            if runs.iter().any(|r| !r.is_empty()) {
                plotted += 1;
            }
        }
        if plotted == 0 {
            let c = map(win.centre());
            draw::text(
                root,
                "no data to plot",
                c,
                LABEL_SIZE,
                RGBColor(120, 120, 120),
                Anchor::Centre,
            )?;
        }
        Ok(())
    }

    /// The legend, in a box beside the chart so that it never covers the data.
    fn legend<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        (left, top): (i32, i32),
    ) -> DrawResult<DB> {
        if self.series.is_empty() {
            return Ok(());
        }
        let width = LEGEND_WIDTH - 24;
        let chars = ((width - 70) as f64 / (f64::from(LEGEND_SIZE) * 0.55)) as usize;
        let mut y = top + 12;
        let mut entries = Vec::new();
        for s in &self.series {
            let lines = geom::wrap(&s.name, chars.max(8));
            entries.push((s, y, lines.clone()));
            y += 8 + 22 * lines.len().max(1) as i32;
        }
        draw::frame(root, (left, top), (left + width, y + 4))?;
        for (s, y, lines) in entries {
            let colour = palette(s.colour);
            let mid = y + 10;
            if s.style != SeriesStyle::Markers {
                draw::polyline(
                    root,
                    &[(left + 12, mid), (left + 56, mid)],
                    colour.to_rgba(),
                    2,
                    s.dashed,
                )?;
            }
            if s.style != SeriesStyle::Line {
                draw::marker(root, (left + 34, mid), s.marker, colour, 5)?;
            }
            for (i, l) in lines.iter().enumerate() {
                draw::text(
                    root,
                    l,
                    (left + 66, mid + 22 * i as i32),
                    LEGEND_SIZE,
                    BLACK,
                    Anchor::CentreLeft,
                )?;
            }
        }
        Ok(())
    }
}
