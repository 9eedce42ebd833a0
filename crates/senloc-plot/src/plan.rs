//! The survey plan's heat map: the predicted 95% radial error over the area on a log
//! colour scale, the route drawn over it (a suggested leg dashed), the cells at or under
//! the target error outlined by the scale's mark, sensors of a list as coloured markers.
//!
//! A grid of more cells than [`MAX_DRAWN_CELLS`] is drawn on a coarser raster, each
//! raster cell the worst of the grid cells in it, so that the SVG stays small whatever
//! the grid (the CSV and GeoJSON hold every point).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::draw::{self, Anchor, DrawResult, Heading, Marker};
use crate::geom::{self, Window};
use crate::{Figure, PlotError, PlotFiles, write_figure};

/// The most cells the map draws (a raster of 160 x 160: an SVG of about 1.6 MB).
pub const MAX_DRAWN_CELLS: usize = 25_600;

/// A heat map of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    pub title: String,
    pub note: Option<String>,
    /// The points (m) and their 95% radius (m; infinite where unlocatable).
    pub points: Vec<[f64; 2]>,
    pub values: Vec<f64>,
    /// The grid spacing (m) for a grid; `None` for sensors, drawn as markers.
    pub spacing: Option<f64>,
    /// The route's passes, as polylines (m).
    pub route: Vec<Vec<[f64; 2]>>,
    /// Passes drawn dashed (a suggested leg).
    pub suggested: Vec<Vec<[f64; 2]>>,
    /// The target error (m), marked on the scale.
    pub target: f64,
    pub size: (u32, u32),
}

impl HeatMap {
    pub fn new(title: impl Into<String>) -> HeatMap {
        HeatMap {
            title: title.into(),
            note: None,
            points: Vec::new(),
            values: Vec::new(),
            spacing: None,
            route: Vec::new(),
            suggested: Vec::new(),
            target: f64::NAN,
            size: (1200, 960),
        }
    }
}

/// Writes the map to `stem.png` and `stem.svg`.
pub fn heat_map(map: &HeatMap, stem: &Path) -> Result<PlotFiles, PlotError> {
    write_figure(map, stem)
}

const HEADING: Heading = Heading {
    title_size: 26,
    title_top: 14,
    note_size: 15,
    note_line: 22,
    note_pad: 10,
    note_inset: 4,
    note_colour: RGBColor(90, 90, 90),
};
const BAR_WIDTH: i32 = 150;
const UNLOCATABLE: RGBColor = RGBColor(190, 190, 190);

/// Viridis at a fraction in [0, 1] (8 stops, linear between them): ordered in lightness,
/// readable in grey and by most colour-blind readers.
fn viridis(f: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 8] = [
        (68, 1, 84),
        (70, 50, 126),
        (54, 92, 141),
        (39, 127, 142),
        (31, 161, 135),
        (74, 193, 109),
        (160, 218, 57),
        (253, 231, 37),
    ];
    let f = if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f64;
    let i = (f.floor() as usize).min(STOPS.len() - 2);
    let t = f - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + t * (f64::from(y) - f64::from(x))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The log scale of the values: (lo, hi) of the finite positive ones, at least a decade
/// apart around their middle when they are nearly equal.
fn scale_of(values: &[f64]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    for &v in values {
        if v.is_finite() && v > 0.0 {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    // Worse than 1000 times the best is drawn as the top of the scale.
    let hi = hi.min(lo * 1000.0);
    if hi < lo * 1.5 {
        let m = (lo * hi).sqrt();
        return (m / 3.0, m * 3.0);
    }
    (lo, hi)
}

fn colour_of(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    if !v.is_finite() {
        return UNLOCATABLE;
    }
    viridis((v.max(lo).ln() - lo.ln()) / (hi.ln() - lo.ln()))
}

/// The cells to draw: the grid itself, or a coarser raster of its worst values.
fn raster(map: &HeatMap, g: f64) -> (Vec<([f64; 2], f64)>, f64) {
    if map.points.len() <= MAX_DRAWN_CELLS {
        return (
            map.points
                .iter()
                .copied()
                .zip(map.values.iter().copied())
                .collect(),
            g,
        );
    }
    let Some(w) = Window::around(map.points.iter().copied()) else {
        return (Vec::new(), g);
    };
    let side = (MAX_DRAWN_CELLS as f64).sqrt();
    let cell = (w.width().max(w.height()) / (side - 1.0)).max(g);
    let nx = (w.width() / cell).floor() as usize + 1;
    let ny = (w.height() / cell).floor() as usize + 1;
    let mut worst = vec![f64::NAN; nx * ny];
    for (p, &v) in map.points.iter().zip(&map.values) {
        let i = (((p[0] - w.x_min) / cell).floor() as usize).min(nx - 1);
        let j = (((p[1] - w.y_min) / cell).floor() as usize).min(ny - 1);
        let k = j * nx + i;
        // NaN marks an empty cell; infinity (unlocatable) is the worst.
        if worst[k].is_nan() || v > worst[k] || v.is_nan() {
            worst[k] = v;
        }
    }
    let cells = worst
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_nan())
        .map(|(k, &v)| {
            let (i, j) = (k % nx, k / nx);
            (
                [
                    w.x_min + (i as f64 + 0.5) * cell,
                    w.y_min + (j as f64 + 0.5) * cell,
                ],
                v,
            )
        })
        .collect();
    (cells, cell)
}

impl HeatMap {
    fn view(&self) -> Window {
        let h = 0.5 * self.spacing.unwrap_or(0.0);
        let corners = self
            .points
            .iter()
            .flat_map(|p| [[p[0] - h, p[1] - h], [p[0] + h, p[1] + h]]);
        let w = Window::around(corners.chain(self.route.iter().flatten().copied()))
            .or_else(|| Window::around(self.suggested.iter().flatten().copied()));
        match w {
            Some(w) => w.padded(0.03, 100.0),
            None => Window {
                x_min: -1000.0,
                x_max: 1000.0,
                y_min: -1000.0,
                y_max: 1000.0,
            },
        }
    }
}

impl Figure for HeatMap {
    fn size(&self) -> (u32, u32) {
        (self.size.0.max(500), self.size.1.max(400))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (w, h) = self.size();
        let (w, h) = (w as i32, h as i32);
        let note = HEADING.note(self.note.as_deref(), w);
        HEADING.draw(root, &self.title, &note, (w, h))?;
        let title_h = 54;
        let map_w = (w - BAR_WIDTH).max(200);
        let map_h = (h - title_h - note.height).max(200);
        let area = root
            .clone()
            .shrink((0, title_h), (map_w as u32, map_h as u32));
        // Lay the chart out once to learn its plotting area, then widen the view to its
        // aspect so that a metre is as long across as up.
        let (margin, xl, yl) = (16u32, 60u32, 86u32);
        let probe = ChartBuilder::on(&area)
            .margin(margin)
            .x_label_area_size(xl)
            .y_label_area_size(yl)
            .build_cartesian_2d(0f64..1f64, 0f64..1f64)?;
        let (pw, ph) = probe.plotting_area().dim_in_pixel();
        let win = self.view().with_aspect(pw, ph);
        drop(probe);
        let mut chart = ChartBuilder::on(&area)
            .margin(margin)
            .x_label_area_size(xl)
            .y_label_area_size(yl)
            .build_cartesian_2d(win.x_min..win.x_max, win.y_min..win.y_max)?;
        let d = geom::tick_decimals(win.width().min(win.height()));
        let f = move |v: &f64| geom::tick_label(*v, d);
        chart
            .configure_mesh()
            .x_desc("x (m, east)")
            .y_desc("y (m, north)")
            .axis_desc_style((crate::FAMILY, 20))
            .label_style((crate::FAMILY, 16))
            .x_label_formatter(&f)
            .y_label_formatter(&f)
            .x_labels((pw / 110).max(3) as usize)
            .y_labels((ph / 90).max(3) as usize)
            .disable_mesh()
            .draw()?;
        let scale = scale_of(&self.values);
        match self.spacing {
            Some(g) => {
                let (cells, c) = raster(self, g);
                let hc = 0.5 * c;
                chart.draw_series(cells.iter().map(|&(p, v)| {
                    Rectangle::new(
                        [(p[0] - hc, p[1] - hc), (p[0] + hc, p[1] + hc)],
                        colour_of(v, scale).filled(),
                    )
                }))?;
            }
            None => {
                for (p, &v) in self.points.iter().zip(&self.values) {
                    if win.contains(*p) {
                        let at = chart.backend_coord(&(p[0], p[1]));
                        draw::marker(root, at, Marker::Circle, colour_of(v, scale), 7)?;
                    }
                }
            }
        }
        let to_px = |line: &[[f64; 2]]| -> Vec<(i32, i32)> {
            line.iter()
                .map(|p| chart.backend_coord(&(p[0], p[1])))
                .collect()
        };
        for line in &self.route {
            for part in geom::clip_polyline(line, &win) {
                draw::polyline(
                    root,
                    &to_px(&part),
                    RGBColor(230, 30, 30).to_rgba(),
                    3,
                    false,
                )?;
            }
        }
        for line in &self.suggested {
            for part in geom::clip_polyline(line, &win) {
                draw::polyline(
                    root,
                    &to_px(&part),
                    RGBColor(255, 255, 255).to_rgba(),
                    5,
                    false,
                )?;
                draw::polyline(
                    root,
                    &to_px(&part),
                    RGBColor(230, 30, 30).to_rgba(),
                    3,
                    true,
                )?;
            }
        }
        self.draw_bar(
            root,
            (map_w + 10, title_h + 30, h - note.height - 90),
            scale,
        )
    }
}

impl HeatMap {
    /// The colour bar: log scale from lo (bottom) to hi (top), the target marked.
    fn draw_bar<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        (x, top, bottom): (i32, i32, i32),
        (lo, hi): (f64, f64),
    ) -> DrawResult<DB> {
        draw::text(
            root,
            "95% radial error (m)",
            (x, top - 18),
            15,
            BLACK,
            Anchor::CentreLeft,
        )?;
        let steps = 100;
        let bh = (bottom - top).max(50);
        for i in 0..steps {
            let f = (f64::from(i) + 0.5) / f64::from(steps);
            let y0 = bottom - bh * (i + 1) / steps;
            let y1 = bottom - bh * i / steps;
            root.draw(&Rectangle::new(
                [(x, y0), (x + 24, y1)],
                viridis(f).filled(),
            ))?;
        }
        draw::frame(root, (x, bottom - bh), (x + 24, bottom))?;
        let at = |v: f64| {
            let f = (v.ln() - lo.ln()) / (hi.ln() - lo.ln());
            bottom - (f * f64::from(bh)).round() as i32
        };
        // Ticks at 1, 2, 5 times the powers of ten inside the scale, and its ends.
        let mut ticks = vec![lo, hi];
        let mut p = 10f64.powf(lo.log10().floor());
        while p <= hi {
            for m in [1.0, 2.0, 5.0] {
                let v = m * p;
                if v > lo * 1.15 && v < hi / 1.15 {
                    ticks.push(v);
                }
            }
            p *= 10.0;
        }
        for v in ticks {
            let y = at(v);
            root.draw(&PathElement::new(vec![(x + 24, y), (x + 30, y)], BLACK))?;
            draw::text(
                root,
                &geom::length(v),
                (x + 33, y),
                13,
                BLACK,
                Anchor::CentreLeft,
            )?;
        }
        if self.target.is_finite() && self.target > 0.0 {
            let y = at(self.target.clamp(lo, hi));
            draw::polyline(
                root,
                &[(x - 4, y), (x + 28, y)],
                RGBColor(230, 30, 30).to_rgba(),
                3,
                false,
            )?;
            draw::text(
                root,
                &format!("target {}", geom::length(self.target)),
                (x, bottom + 18),
                14,
                RGBColor(230, 30, 30),
                Anchor::CentreLeft,
            )?;
        }
        let y = bottom + 42;
        root.draw(&Rectangle::new(
            [(x, y - 7), (x + 24, y + 7)],
            UNLOCATABLE.filled(),
        ))?;
        draw::text(
            root,
            "unlocatable",
            (x + 30, y),
            13,
            BLACK,
            Anchor::CentreLeft,
        )?;
        let y = bottom + 64;
        draw::polyline(
            root,
            &[(x, y), (x + 24, y)],
            RGBColor(230, 30, 30).to_rgba(),
            3,
            false,
        )?;
        draw::text(root, "route", (x + 30, y), 13, BLACK, Anchor::CentreLeft)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_runs_dark_to_light() {
        let lum =
            |c: RGBColor| 0.3 * f64::from(c.0) + 0.59 * f64::from(c.1) + 0.11 * f64::from(c.2);
        let mut last = -1.0;
        for i in 0..=20 {
            let l = lum(viridis(f64::from(i) / 20.0));
            assert!(l > last, "step {i}");
            last = l;
        }
    }

    #[test]
    fn a_large_grid_is_drawn_on_a_raster_of_its_worst_cells() {
        let mut m = HeatMap::new("t");
        for j in 0..400 {
            for i in 0..400 {
                m.points.push([f64::from(i), f64::from(j)]);
                m.values
                    .push(if i == 7 && j == 9 { f64::INFINITY } else { 1.0 });
            }
        }
        m.spacing = Some(1.0);
        let (cells, c) = raster(&m, 1.0);
        assert!(cells.len() <= MAX_DRAWN_CELLS && c > 1.0);
        assert_eq!(cells.iter().filter(|(_, v)| v.is_infinite()).count(), 1);
    }
}
