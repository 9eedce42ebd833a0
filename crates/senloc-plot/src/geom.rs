//! Plane geometry for the plots: view windows with a true aspect, clipping of lines to a
//! window, ellipse outlines, and number formats for ticks and legends.

use senloc_core::uncertainty::Ellipse;

/// A rectangle of the map (metres, x east, y north), or of a chart's data space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
}

impl Window {
    /// The smallest window holding every finite point; `None` when there is none.
    pub fn around<I: IntoIterator<Item = [f64; 2]>>(points: I) -> Option<Window> {
        let mut w: Option<Window> = None;
        for [x, y] in points {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            w = Some(match w {
                None => Window {
                    x_min: x,
                    x_max: x,
                    y_min: y,
                    y_max: y,
                },
                Some(w) => Window {
                    x_min: w.x_min.min(x),
                    x_max: w.x_max.max(x),
                    y_min: w.y_min.min(y),
                    y_max: w.y_max.max(y),
                },
            });
        }
        w
    }

    pub fn width(&self) -> f64 {
        self.x_max - self.x_min
    }

    pub fn height(&self) -> f64 {
        self.y_max - self.y_min
    }

    pub fn centre(&self) -> [f64; 2] {
        [
            0.5 * (self.x_min + self.x_max),
            0.5 * (self.y_min + self.y_max),
        ]
    }

    /// Whether the window is finite with positive width and height (a chart needs that).
    pub fn is_usable(&self) -> bool {
        [self.x_min, self.x_max, self.y_min, self.y_max]
            .iter()
            .all(|v| v.is_finite())
            && self.width() > 0.0
            && self.height() > 0.0
            // Plotters' tick search needs a finite span; nothing on a map is 1e9 m wide.
            && self.width() < 1e9
            && self.height() < 1e9
    }

    /// Grows each side by `frac` of the larger span, and to at least `min_span` in each
    /// direction, so that a single point or a line of points still gets a view.
    pub fn padded(&self, frac: f64, min_span: f64) -> Window {
        let pad = frac * self.width().max(self.height());
        let [cx, cy] = self.centre();
        let half_w = (0.5 * self.width() + pad).max(0.5 * min_span);
        let half_h = (0.5 * self.height() + pad).max(0.5 * min_span);
        Window {
            x_min: cx - half_w,
            x_max: cx + half_w,
            y_min: cy - half_h,
            y_max: cy + half_h,
        }
    }

    /// The window grown in one direction so that a metre is as long on x as on y in a
    /// plotting area of `w` by `h` pixels: a circle on the map must look round.
    pub fn with_aspect(&self, w: u32, h: u32) -> Window {
        if w == 0 || h == 0 {
            return *self;
        }
        let scale = (self.width() / f64::from(w)).max(self.height() / f64::from(h));
        let [cx, cy] = self.centre();
        let (half_w, half_h) = (0.5 * scale * f64::from(w), 0.5 * scale * f64::from(h));
        Window {
            x_min: cx - half_w,
            x_max: cx + half_w,
            y_min: cy - half_h,
            y_max: cy + half_h,
        }
    }

    /// Whether the two windows share a point (edges included).
    pub(crate) fn overlaps(&self, o: &Window) -> bool {
        self.x_min <= o.x_max
            && o.x_min <= self.x_max
            && self.y_min <= o.y_max
            && o.y_min <= self.y_max
    }

    pub fn contains(&self, [x, y]: [f64; 2]) -> bool {
        x >= self.x_min && x <= self.x_max && y >= self.y_min && y <= self.y_max
    }
}

/// Boxes packed into a tree (a static R-tree, packed sort-tile-recursive), so that the
/// boxes meeting a window are found in about the time it takes to list them: a map asks
/// for the pieces of track in its frame without testing every piece of every track.
#[derive(Debug, Clone, Default)]
pub(crate) struct BoxTree {
    /// The boxes' indices in the tree's order, the leaves.
    order: Vec<usize>,
    /// From the leaves up: each level's nodes, a node's box and the range of the level
    /// below (or of `order`) it holds. The last level is the root alone.
    levels: Vec<Vec<(Window, std::ops::Range<usize>)>>,
    boxes: Vec<Window>,
}

/// Children per node of a [`BoxTree`].
const FANOUT: usize = 16;

fn union(a: Window, b: &Window) -> Window {
    Window {
        x_min: a.x_min.min(b.x_min),
        x_max: a.x_max.max(b.x_max),
        y_min: a.y_min.min(b.y_min),
        y_max: a.y_max.max(b.y_max),
    }
}

/// Orders `items` sort-tile-recursive: in vertical slices by the centre's x, each slice by
/// the centre's y, so that runs of [`FANOUT`] are boxes near each other.
fn tile<T>(items: &mut [T], centre: impl Fn(&T) -> [f64; 2]) {
    let n = items.len();
    let leaves = n.div_ceil(FANOUT).max(1);
    let slices = (leaves as f64).sqrt().ceil() as usize;
    let per_slice = (slices * FANOUT).max(1);
    items.sort_by(|a, b| centre(a)[0].total_cmp(&centre(b)[0]));
    for slice in items.chunks_mut(per_slice) {
        slice.sort_by(|a, b| centre(a)[1].total_cmp(&centre(b)[1]));
    }
}

impl BoxTree {
    /// The tree of `boxes` (each a finite window); [`BoxTree::query`] answers with their
    /// indices.
    pub(crate) fn new(boxes: Vec<Window>) -> BoxTree {
        let mut order: Vec<usize> = (0..boxes.len()).collect();
        tile(&mut order, |&i| boxes[i].centre());
        let mut levels = Vec::new();
        let mut below: Vec<(Window, std::ops::Range<usize>)> = order
            .chunks(FANOUT)
            .enumerate()
            .map(|(k, c)| {
                let b = c
                    .iter()
                    .skip(1)
                    .fold(boxes[c[0]], |u, &i| union(u, &boxes[i]));
                (b, k * FANOUT..k * FANOUT + c.len())
            })
            .collect();
        while below.len() > 1 {
            // Each level is tiled again, so its nodes gather near nodes; the ranges point
            // into the level as it ends up ordered.
            tile(&mut below, |n| n.0.centre());
            let above = below
                .chunks(FANOUT)
                .enumerate()
                .map(|(k, c)| {
                    let b = c.iter().skip(1).fold(c[0].0, |u, n| union(u, &n.0));
                    (b, k * FANOUT..k * FANOUT + c.len())
                })
                .collect();
            levels.push(below);
            below = above;
        }
        levels.push(below);
        BoxTree {
            order,
            levels,
            boxes,
        }
    }

    /// The indices of the boxes that meet `w`, in no particular order.
    pub(crate) fn query(&self, w: &Window) -> Vec<usize> {
        let mut out = Vec::new();
        if self.boxes.is_empty() {
            return out;
        }
        let top = self.levels.len() - 1;
        let mut stack: Vec<(usize, usize)> =
            (0..self.levels[top].len()).map(|i| (top, i)).collect();
        while let Some((level, i)) = stack.pop() {
            let (b, range) = &self.levels[level][i];
            if !b.overlaps(w) {
                continue;
            }
            if level == 0 {
                out.extend(
                    self.order[range.clone()]
                        .iter()
                        .copied()
                        .filter(|&k| self.boxes[k].overlaps(w)),
                );
            } else {
                stack.extend(range.clone().map(|j| (level - 1, j)));
            }
        }
        out
    }
}

/// The part of the segment a-b inside the window (Liang–Barsky), or `None`.
pub(crate) fn clip_segment(a: [f64; 2], b: [f64; 2], w: &Window) -> Option<([f64; 2], [f64; 2])> {
    if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a[0] - w.x_min),
        (dx, w.x_max - a[0]),
        (-dy, a[1] - w.y_min),
        (dy, w.y_max - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| [a[0] + t * dx, a[1] + t * dy];
    Some((at(t0), at(t1)))
}

/// The pieces of a polyline inside the window, each a polyline of its own; a long track
/// becomes the few hundred metres that the view shows.
pub(crate) fn clip_polyline(points: &[[f64; 2]], w: &Window) -> Vec<Vec<[f64; 2]>> {
    let mut pieces: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut current: Vec<[f64; 2]> = Vec::new();
    for seg in points.windows(2) {
        match clip_segment(seg[0], seg[1], w) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() >= 2 {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if current.len() >= 2 {
                    pieces.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() >= 2 {
        pieces.push(current);
    }
    pieces
}

/// A closed outline of the ellipse around `centre`, `n` points plus the first again.
///
/// The orientation is a compass angle: the major axis points along (sin o, cos o).
pub(crate) fn ellipse_outline(centre: [f64; 2], e: &Ellipse, n: usize) -> Vec<[f64; 2]> {
    let (so, co) = e.orientation.sin_cos();
    let major = [so, co];
    let minor = [co, -so];
    (0..=n)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            let (a, b) = (e.semi_major * t.cos(), e.semi_minor * t.sin());
            [
                centre[0] + a * major[0] + b * minor[0],
                centre[1] + a * major[1] + b * minor[1],
            ]
        })
        .collect()
}

/// Whether an ellipse can be drawn: finite, non-negative axes.
pub(crate) fn ellipse_is_drawable(e: &Ellipse) -> bool {
    e.semi_major.is_finite()
        && e.semi_minor.is_finite()
        && e.orientation.is_finite()
        && e.semi_major >= 0.0
        && e.semi_minor >= 0.0
}

/// Decimals that tell ticks about `span / 10` apart from each other.
pub(crate) fn tick_decimals(span: f64) -> usize {
    if !(span.is_finite() && span > 0.0) {
        return 0;
    }
    (-(span / 10.0).log10()).ceil().clamp(0.0, 9.0) as usize
}

/// A tick label with at most `decimals` decimals (trailing zeros dropped, so that whole
/// ticks read "1", "2"), never "-0".
pub(crate) fn tick_label(v: f64, decimals: usize) -> String {
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if s == "-0" { "0".into() } else { s }
}

/// A tick label on a log axis: 0.1, 1, 10, 1000, 2e+04 ...
pub(crate) fn log_tick_label(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return String::new();
    }
    if (1e-3..1e5).contains(&v) {
        let d = if v >= 1.0 {
            0
        } else {
            (-v.log10()).ceil() as usize
        };
        let s = format!("{v:.d$}");
        // 0.20 -> 0.2: the light ticks of a decade are round numbers.
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.0e}")
    }
}

/// A length with its unit and the digits that matter: 512 m, 26.0 m, 4.89 m, 11.7 mm,
/// 0.0046 mm.
pub(crate) fn length(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() {
        "?".into()
    } else if a == 0.0 {
        "0 m".into()
    } else if a >= 100.0 {
        format!("{v:.0} m")
    } else if a >= 10.0 {
        format!("{v:.1} m")
    } else if a >= 1.0 {
        format!("{v:.2} m")
    } else {
        let mm = 1000.0 * v;
        let am = mm.abs();
        if am >= 100.0 {
            format!("{mm:.0} mm")
        } else if am >= 10.0 {
            format!("{mm:.1} mm")
        } else if am >= 1.0 {
            format!("{mm:.2} mm")
        } else if am >= 1e-3 {
            // Three significant digits below a millimetre.
            let d = (-am.log10()).floor() as usize + 3;
            format!("{mm:.d$} mm")
        } else {
            format!("{v:.2e} m")
        }
    }
}

/// Breaks `text` into lines of at most `width` characters at spaces (a longer word keeps
/// a line of its own).
pub(crate) fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tree finds exactly the boxes a test of every box finds, for boxes of all sizes
    /// and windows of all sizes, from a seeded generator.
    #[test]
    fn the_box_tree_finds_what_a_scan_finds() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            // xorshift64*: enough for spreading test boxes.
            seed ^= seed >> 12;
            seed ^= seed << 25;
            seed ^= seed >> 27;
            (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut rand_box = |scale: f64| {
            let (x, y) = (1000.0 * next(), 1000.0 * next());
            let (w, h) = (scale * next(), scale * next());
            Window {
                x_min: x,
                x_max: x + w,
                y_min: y,
                y_max: y + h,
            }
        };
        for n in [0, 1, 15, 16, 17, 300, 5000] {
            let boxes: Vec<Window> = (0..n)
                .map(|i| rand_box(if i % 50 == 0 { 800.0 } else { 10.0 }))
                .collect();
            let tree = BoxTree::new(boxes.clone());
            for scale in [0.0, 5.0, 100.0, 2000.0] {
                for _ in 0..20 {
                    let w = rand_box(scale);
                    let mut got = tree.query(&w);
                    got.sort_unstable();
                    let want: Vec<usize> = (0..n).filter(|&i| boxes[i].overlaps(&w)).collect();
                    assert_eq!(got, want, "{n} boxes, window {w:?}");
                }
            }
        }
    }

    const W: Window = Window {
        x_min: 0.0,
        x_max: 10.0,
        y_min: 0.0,
        y_max: 10.0,
    };

    #[test]
    fn aspect_makes_metres_equal() {
        let w = Window {
            x_min: 0.0,
            x_max: 100.0,
            y_min: 0.0,
            y_max: 10.0,
        }
        .with_aspect(800, 400);
        // 100 m over 800 px is 0.125 m/px; the y span must be 400 px of that.
        assert!((w.width() / 800.0 - w.height() / 400.0).abs() < 1e-12);
        assert!((w.height() - 50.0).abs() < 1e-9);
        assert_eq!(w.centre(), [50.0, 5.0]);
    }

    #[test]
    fn padding_gives_a_point_a_view() {
        let w = Window::around([[5.0, 5.0]]).unwrap().padded(0.1, 20.0);
        assert!(w.is_usable());
        assert_eq!((w.width(), w.height()), (20.0, 20.0));
        assert!(Window::around([[f64::NAN, 1.0]]).is_none());
    }

    #[test]
    fn clipping() {
        let (a, b) = clip_segment([-5.0, 5.0], [15.0, 5.0], &W).unwrap();
        assert_eq!((a, b), ([0.0, 5.0], [10.0, 5.0]));
        assert!(clip_segment([-5.0, -5.0], [-1.0, 20.0], &W).is_none());
        assert!(clip_segment([f64::NAN, 0.0], [1.0, 1.0], &W).is_none());
        // In, out, in again: two pieces.
        let pieces = clip_polyline(&[[1.0, 1.0], [2.0, 1.0], [20.0, 1.0], [2.0, 2.0]], &W);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0], vec![[1.0, 1.0], [2.0, 1.0], [10.0, 1.0]]);
        assert_eq!(pieces[1][1], [2.0, 2.0]);
    }

    #[test]
    fn ellipse_major_axis_follows_the_compass() {
        // Major axis north-east (45 degrees): the point at t = 0 lies up and right.
        let e = Ellipse {
            semi_major: 2.0,
            semi_minor: 1.0,
            orientation: 45f64.to_radians(),
        };
        let pts = ellipse_outline([10.0, 20.0], &e, 8);
        let s = 2f64.sqrt();
        assert!((pts[0][0] - (10.0 + s)).abs() < 1e-12);
        assert!((pts[0][1] - (20.0 + s)).abs() < 1e-12);
        // A quarter turn on: the minor axis, to the south-east.
        assert!((pts[2][0] - (10.0 + 1.0 / s)).abs() < 1e-12);
        assert!((pts[2][1] - (20.0 - 1.0 / s)).abs() < 1e-12);
        // Closed: the last point is the first again.
        assert!((pts[0][0] - pts[8][0]).abs() < 1e-12 && (pts[0][1] - pts[8][1]).abs() < 1e-12);
    }

    #[test]
    fn labels() {
        assert_eq!(tick_label(-0.0001, 2), "0");
        assert_eq!(tick_label(-1.5, 1), "-1.5");
        assert_eq!(tick_label(2.0, 1), "2");
        assert_eq!(tick_label(2500.0, 0), "2500");
        assert_eq!(tick_label(-0.005, 3), "-0.005");
        assert_eq!(tick_decimals(5000.0), 0);
        assert_eq!(tick_decimals(3.0), 1);
        assert_eq!(log_tick_label(0.1), "0.1");
        assert_eq!(log_tick_label(1000.0), "1000");
        assert_eq!(log_tick_label(0.2), "0.2");
        assert_eq!(length(4.891), "4.89 m");
        assert_eq!(length(512.4), "512 m");
        assert_eq!(length(0.0117), "11.7 mm");
        assert_eq!(length(0.00458), "4.58 mm");
        assert_eq!(length(4.58e-6), "0.00458 mm");
        assert_eq!(length(0.0), "0 m");
        assert_eq!(length(2.27e-13), "2.27e-13 m");
        assert_eq!(wrap("aa bb cc", 5), vec!["aa bb", "cc"]);
    }
}
