//! Drawing in pixels on the whole figure: markers, plain and dashed polylines, text, and
//! the title and note that frame every figure. The charts map their data to pixels first,
//! so that legends, insets and maps share these.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::FAMILY;

pub(crate) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The shape of a point marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    /// An "x".
    Cross,
    /// A "+".
    Plus,
    /// A hollow circle.
    Ring,
}

/// Where a text's reference point lies on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Anchor {
    TopLeft,
    CentreLeft,
    CentreRight,
    TopCentre,
    Centre,
}

fn pos(a: Anchor) -> Pos {
    match a {
        Anchor::TopLeft => Pos::new(HPos::Left, VPos::Top),
        Anchor::CentreLeft => Pos::new(HPos::Left, VPos::Center),
        Anchor::CentreRight => Pos::new(HPos::Right, VPos::Center),
        Anchor::TopCentre => Pos::new(HPos::Center, VPos::Top),
        Anchor::Centre => Pos::new(HPos::Center, VPos::Center),
    }
}

/// A text as a figure shows it: the one rule for showing text from a file
/// ([`senloc_io::error::visible`]): every control character (C0, DEL, C1) and the two
/// noncharacters XML 1.0 excludes written out as Rust escapes them (`\u{1}`, `\u{1b}`,
/// `\t`), so that an id with an ESC in it stays readable and its SVG well-formed (XML 1.0
/// cannot carry them even as character references); plotters' SVG backend escapes the
/// markup characters (`<`, `&`, quotes) itself. Both images of a figure show the same text.
pub(crate) fn visible(s: &str) -> std::borrow::Cow<'_, str> {
    senloc_io::error::visible(s)
}

/// Draws a text, made [`visible`] first: every text of a figure passes here (axis titles
/// pass through [`visible`] on their own).
pub(crate) fn text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &str,
    at: (i32, i32),
    size: u32,
    colour: RGBColor,
    anchor: Anchor,
) -> DrawResult<DB> {
    let style = TextStyle::from((FAMILY, size).into_font())
        .color(&colour)
        .pos(pos(anchor));
    root.draw(&Text::new(visible(s).into_owned(), at, style))
}

/// A polyline of `width` pixels; dashed with 12 px dashes and 7 px gaps when asked.
pub(crate) fn polyline<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: &[(i32, i32)],
    colour: RGBAColor,
    width: u32,
    dashed: bool,
) -> DrawResult<DB> {
    if pts.len() < 2 {
        return Ok(());
    }
    let style = ShapeStyle {
        color: colour,
        filled: false,
        stroke_width: width,
    };
    if !dashed {
        return root.draw(&PathElement::new(pts.to_vec(), style));
    }
    let (dash, gap) = (12.0, 7.0);
    // Walk the path carrying the phase across vertices, so short segments still dash.
    let mut phase = 0.0f64;
    let mut on = true;
    let mut current: Vec<(f64, f64)> = vec![(f64::from(pts[0].0), f64::from(pts[0].1))];
    for w in pts.windows(2) {
        let (a, b) = (
            (f64::from(w[0].0), f64::from(w[0].1)),
            (f64::from(w[1].0), f64::from(w[1].1)),
        );
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let mut s = 0.0;
        while s < len {
            let left = if on { dash } else { gap } - phase;
            let step = left.min(len - s);
            s += step;
            phase += step;
            let p = (a.0 + (b.0 - a.0) * s / len, a.1 + (b.1 - a.1) * s / len);
            if on {
                current.push(p);
            }
            if phase >= if on { dash } else { gap } - 1e-9 {
                if on {
                    flush(root, &mut current, style)?;
                } else {
                    current = vec![p];
                }
                on = !on;
                phase = 0.0;
            }
        }
    }
    if on {
        flush(root, &mut current, style)?;
    }
    Ok(())
}

fn flush<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    current: &mut Vec<(f64, f64)>,
    style: ShapeStyle,
) -> DrawResult<DB> {
    let pts: Vec<(i32, i32)> = current
        .iter()
        .map(|&(x, y)| (x.round() as i32, y.round() as i32))
        .collect();
    current.clear();
    if pts.len() >= 2 {
        root.draw(&PathElement::new(pts, style))?;
    }
    Ok(())
}

/// A marker of radius about `r` pixels centred on `at`; filled shapes get a dark edge so
/// they stay visible over lines of their own colour.
pub(crate) fn marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    m: Marker,
    colour: RGBColor,
    r: i32,
) -> DrawResult<DB> {
    let (x, y) = at;
    let fill = colour.filled();
    let edge = ShapeStyle {
        color: RGBColor(30, 30, 30).to_rgba(),
        filled: false,
        stroke_width: 1,
    };
    let line = ShapeStyle {
        color: colour.to_rgba(),
        filled: false,
        stroke_width: 2,
    };
    let poly = |pts: Vec<(i32, i32)>| -> DrawResult<DB> {
        root.draw(&Polygon::new(pts.clone(), fill))?;
        let mut closed = pts;
        if let Some(&first) = closed.first() {
            closed.push(first);
        }
        root.draw(&PathElement::new(closed, edge))
    };
    match m {
        Marker::Circle => {
            root.draw(&Circle::new(at, r, fill))?;
            root.draw(&Circle::new(at, r, edge))
        }
        Marker::Ring => root.draw(&Circle::new(at, r, line)),
        Marker::Square => poly(vec![
            (x - r, y - r),
            (x + r, y - r),
            (x + r, y + r),
            (x - r, y + r),
        ]),
        Marker::Triangle => {
            let h = r + r / 3;
            poly(vec![(x, y - h), (x + h, y + r), (x - h, y + r)])
        }
        Marker::Diamond => {
            let h = r + r / 3;
            poly(vec![(x, y - h), (x + h, y), (x, y + h), (x - h, y)])
        }
        Marker::Cross => {
            let thick = ShapeStyle {
                stroke_width: 3,
                ..line
            };
            root.draw(&PathElement::new(
                vec![(x - r, y - r), (x + r, y + r)],
                thick,
            ))?;
            root.draw(&PathElement::new(
                vec![(x - r, y + r), (x + r, y - r)],
                thick,
            ))
        }
        Marker::Plus => {
            let thick = ShapeStyle {
                stroke_width: 3,
                ..line
            };
            root.draw(&PathElement::new(vec![(x - r, y), (x + r, y)], thick))?;
            root.draw(&PathElement::new(vec![(x, y - r), (x, y + r)], thick))
        }
    }
}

/// A filled polygon, for the inside of an error ellipse.
pub(crate) fn fill_polygon<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: &[(i32, i32)],
    colour: RGBAColor,
) -> DrawResult<DB> {
    if pts.len() < 3 {
        return Ok(());
    }
    root.draw(&Polygon::new(pts.to_vec(), colour.filled()))
}

/// A frame around a box of the figure (legends, insets).
pub(crate) fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    top_left: (i32, i32),
    bottom_right: (i32, i32),
) -> DrawResult<DB> {
    root.draw(&Rectangle::new(
        [top_left, bottom_right],
        ShapeStyle {
            color: RGBColor(160, 160, 160).to_rgba(),
            filled: false,
            stroke_width: 1,
        },
    ))
}

/// The text every figure frames itself with: a title centred at the top and a note wrapped
/// under the figure (where the values come from, what was assumed). Charts and maps differ
/// only in these sizes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Heading {
    pub title_size: u32,
    /// Pixels from the top of the figure to the top of the title.
    pub title_top: i32,
    pub note_size: u32,
    /// Pixels from one line of the note to the next.
    pub note_line: i32,
    /// Pixels the note's block takes beyond its lines.
    pub note_pad: i32,
    /// Pixels from the top of the note's block to its first line.
    pub note_inset: i32,
    pub note_colour: RGBColor,
}

/// The most lines of a note under a figure; a longer note is cut with an ellipsis, so that
/// the note never takes the figure over.
pub(crate) const MAX_NOTE_LINES: usize = 6;

/// A note wrapped to a figure's width, and the height it takes at the bottom.
#[derive(Debug, Clone, Default)]
pub(crate) struct Note {
    pub lines: Vec<String>,
    pub height: i32,
}

impl Heading {
    /// The note wrapped to a figure `width` pixels wide (20 pixels clear each side); no
    /// note takes no height.
    pub(crate) fn note(&self, note: Option<&str>, width: i32) -> Note {
        let chars = (f64::from(width - 40) / (f64::from(self.note_size) * 0.55)) as usize;
        let mut lines = note
            .map(|n| crate::geom::wrap(n, chars))
            .unwrap_or_default();
        if lines.len() > MAX_NOTE_LINES {
            lines.truncate(MAX_NOTE_LINES);
            if let Some(last) = lines.last_mut() {
                last.push_str(" …");
            }
        }
        let height = if lines.is_empty() {
            0
        } else {
            self.note_pad + self.note_line * lines.len() as i32
        };
        Note { lines, height }
    }

    /// Draws the title and the note on a figure of `w` x `h` pixels.
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        title: &str,
        note: &Note,
        (w, h): (i32, i32),
    ) -> DrawResult<DB> {
        text(
            root,
            title,
            (w / 2, self.title_top),
            self.title_size,
            BLACK,
            Anchor::TopCentre,
        )?;
        let top = h - note.height + self.note_inset;
        for (i, l) in note.lines.iter().enumerate() {
            text(
                root,
                l,
                (20, top + self.note_line * i as i32),
                self.note_size,
                self.note_colour,
                Anchor::TopLeft,
            )?;
        }
        Ok(())
    }
}
