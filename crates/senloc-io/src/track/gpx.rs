//! GPX tracks (1.1, and 1.0, which has the same track elements): each `trk` is a target,
//! its `trkseg`s joined in order, each `trkpt` a sample with its `time` and optional `ele`.
//!
//! The XML is read by quick-xml as a stream of events, and the track is built as they
//! come: memory grows with the points, not with the markup, and every step is linear in
//! the file. quick-xml gives byte offsets (`buffer_position`, `error_position`); a line
//! counter that only moves forward turns them into the line numbers every message names,
//! because a point without a time or with a latitude out of range must be named by its
//! line (the gpx crate keeps no positions, which is why it is not used). Elements nest at
//! most [`MAX_DEPTH`] deep: real GPX needs five levels, and the limit keeps a hostile file
//! from growing the stack of open elements without bound.
//!
//! A point repeated at the same time and place as the point before it (some loggers write
//! each fix twice) is skipped, and a note names its lines; the same time at another place
//! is an error.
//!
//! The same events read a planned route ([`parse_planned`]): a GPX whose points have no
//! times, each `rte` (its `rtept`s) and each `trk` (its `trkpt`s) a pass, for the plan to
//! fly at a speed; one reader and one line index, with times or without.

use std::borrow::Cow;
use std::cmp::Ordering;
use std::path::Path;

use quick_xml::XmlVersion;
use quick_xml::errors::{Error as XmlError, IllFormedError};
use quick_xml::escape::resolve_predefined_entity;
use quick_xml::events::{BytesStart, Event};
use quick_xml::reader::Reader;

use super::{
    RawSample, RawTrack, SamplePos, altitude_problem, check_intervals, latitude_problem,
    longitude_problem, order_message, plural, show_time, some_lines, time_cmp,
};
use crate::error::{InputError, SHOWN_CHARS, show_value};
use crate::text::LineCounter as Lines;
use crate::time::{TimeValue, parse_gpx_time};

/// The deepest nesting of elements the reader accepts.
pub const MAX_DEPTH: usize = 64;

/// The elements the reader tells apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tag {
    Gpx,
    Trk,
    Name,
    Trkseg,
    Trkpt,
    Time,
    Ele,
    Hdop,
    Wpt,
    Rte,
    Rtept,
    Other,
}

impl Tag {
    fn of(local: &[u8]) -> Tag {
        match local {
            b"gpx" => Tag::Gpx,
            b"trk" => Tag::Trk,
            b"name" => Tag::Name,
            b"trkseg" => Tag::Trkseg,
            b"trkpt" => Tag::Trkpt,
            b"time" => Tag::Time,
            b"ele" => Tag::Ele,
            b"hdop" => Tag::Hdop,
            b"wpt" => Tag::Wpt,
            b"rte" => Tag::Rte,
            b"rtept" => Tag::Rtept,
            _ => Tag::Other,
        }
    }
}

/// An open element.
struct Open {
    tag: Tag,
    /// The name as written (with any prefix), for messages.
    name: String,
    line: usize,
}

/// A text being gathered: a track's name, a point's time or elevation.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Gather {
    Name,
    Time,
    Ele,
    Hdop,
}

/// A `trkpt` being read.
struct Point {
    line: usize,
    lat: Option<String>,
    lon: Option<String>,
    time: Option<(String, usize)>,
    ele: Option<(String, usize)>,
    hdop: Option<(String, usize)>,
}

/// A `trk` being read.
struct TrackState {
    line: usize,
    /// 1-based among the file's `trk`s.
    index: usize,
    name: Option<String>,
    samples: Vec<RawSample>,
    first_ele: Option<(bool, usize)>,
    /// (line, line of the point it repeats) of each skipped point.
    repeats: Vec<(usize, usize)>,
    segments: usize,
}

impl TrackState {
    fn shown(&self) -> String {
        match &self.name {
            Some(n) => show_value(n),
            None => format!("#{}", self.index),
        }
    }
}

/// A finished track, before its id is known.
struct Finished {
    name: Option<String>,
    index: usize,
    samples: Vec<RawSample>,
}

/// An element name for a message: `<trk>`, cut when it is long.
fn shown_tag(name: &str) -> String {
    if name.chars().nth(SHOWN_CHARS).is_some() {
        format!("the element {}", show_value(name))
    } else {
        format!("<{name}>")
    }
}

fn number(path: &Path, line: usize, field: &str, text: &str) -> Result<f64, InputError> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(InputError::at(
            path,
            line,
            field,
            format!("{} is not a number", show_value(t)),
        )),
    }
}

/// A point's latitude and longitude, each checked against sense.
fn lat_lon(path: &Path, p: &Point) -> Result<(f64, f64), InputError> {
    let coord = |name: &str, v: &Option<String>| -> Result<f64, InputError> {
        let v = v.as_deref().ok_or_else(|| {
            InputError::at(
                path,
                p.line,
                name,
                format!("the track point has no '{name}' attribute"),
            )
        })?;
        number(path, p.line, name, v)
    };
    let lat = coord("lat", &p.lat)?;
    let lon = coord("lon", &p.lon)?;
    if let Some(m) = latitude_problem(lat) {
        return Err(InputError::at(path, p.line, "lat", m));
    }
    if let Some(m) = longitude_problem(lon) {
        return Err(InputError::at(path, p.line, "lon", m));
    }
    Ok((lat, lon))
}

/// A point's elevation, where it has one, checked against sense.
fn elevation(path: &Path, p: &Point) -> Result<Option<f64>, InputError> {
    match &p.ele {
        Some((e, e_line)) => {
            let a = number(path, *e_line, "ele", e)?;
            if let Some(m) = altitude_problem(a) {
                return Err(InputError::at(path, *e_line, "ele", m));
            }
            Ok(Some(a))
        }
        None => Ok(None),
    }
}

/// A finished point as a sample, and whether it has an elevation.
fn sample(
    path: &Path,
    p: &Point,
    bad_hdops: &mut super::BadHdops,
) -> Result<(RawSample, bool), InputError> {
    let (lat, lon) = lat_lon(path, p)?;
    let Some((t, t_line)) = &p.time else {
        return Err(InputError::at(
            path,
            p.line,
            "time",
            "the track point has no <time>; senloc needs the time of every point (a track \
             saved without times, or a route, cannot be matched to the reports)",
        ));
    };
    let time = parse_gpx_time(t).map_err(|m| {
        InputError::at(
            path,
            *t_line,
            "time",
            format!("{}: {m}", show_value(t.trim())),
        )
    })?;
    let alt = elevation(path, p)?;
    let hdop = p.hdop.as_ref().and_then(|(h, h_line)| {
        bad_hdops.read(h, *h_line, |m| InputError::at(path, *h_line, "hdop", m))
    });
    Ok((
        RawSample {
            line: p.line,
            time: TimeValue::Utc(time),
            pos: SamplePos::Geodetic { lat, lon, alt },
            hdop,
        },
        alt.is_some(),
    ))
}

/// Adds a finished point to its track: refuses a point that mixes elevations with the
/// track's other points or comes before the point before it; skips one that repeats it.
fn add_point(
    path: &Path,
    trk: &mut TrackState,
    p: &Point,
    bad_hdops: &mut super::BadHdops,
) -> Result<(), InputError> {
    let (s, has_ele) = sample(path, p, bad_hdops)?;
    match trk.first_ele {
        None => trk.first_ele = Some((has_ele, p.line)),
        Some((had, at)) if had != has_ele => {
            let (with, without) = if has_ele { (p.line, at) } else { (at, p.line) };
            return Err(InputError::at(
                path,
                without,
                "ele",
                format!(
                    "this point has no <ele> but the point on line {with} has one: give every \
                     point of the track its elevation, or none"
                ),
            ));
        }
        Some(_) => {}
    }
    if let Some(prev) = trk.samples.last() {
        match time_cmp(&s.time, &prev.time) {
            Some(Ordering::Greater) => {}
            Some(Ordering::Equal) if s.pos == prev.pos => {
                trk.repeats.push((p.line, prev.line));
                return Ok(());
            }
            Some(Ordering::Equal) => {
                return Err(InputError::at(
                    path,
                    p.line,
                    "time",
                    format!(
                        "time {} repeats the time of line {} at another place: a track is in \
                         one place at a time, so one of the two points is wrong",
                        show_time(&s.time),
                        prev.line
                    ),
                ));
            }
            _ => {
                return Err(InputError::at(
                    path,
                    p.line,
                    "time",
                    order_message(
                        &s.time,
                        &prev.time,
                        prev.line,
                        &format!(" of track {}", trk.shown()),
                    ),
                ));
            }
        }
    }
    trk.samples.push(s);
    Ok(())
}

/// The `lat` and `lon` of a `trkpt`, entities decoded; every attribute is checked for form.
fn point_attrs(
    e: &BytesStart<'_>,
    err: impl Fn(String) -> InputError,
) -> Result<(Option<String>, Option<String>), InputError> {
    let mut coords: [Option<String>; 2] = [None, None];
    // Without quick-xml's check for repeated attributes, which compares each attribute with
    // every other (quadratic in a hostile tag's attributes); `lat` and `lon` are checked
    // here.
    for a in e.attributes().with_checks(false) {
        let a = a.map_err(|x| err(cut(&x.to_string())))?;
        let (k, name) = match a.key.local_name().as_ref() {
            b"lat" => (0, "lat"),
            b"lon" => (1, "lon"),
            _ => continue,
        };
        if coords[k].is_some() {
            return Err(err(format!("the track point gives '{name}' twice")));
        }
        let v = a
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|x| err(cut(&format!("attribute '{name}': {x}"))))?;
        coords[k] = Some(v.into_owned());
    }
    let [lat, lon] = coords;
    Ok((lat, lon))
}

/// A message of quick-xml, which may quote a name of any length, cut to a readable size.
fn cut(m: &str) -> String {
    const MAX: usize = 3 * SHOWN_CHARS;
    if m.chars().nth(MAX).is_some() {
        let kept: String = m.chars().take(MAX).collect();
        format!("{kept}…")
    } else {
        m.to_string()
    }
}

/// What is being gathered, the depth of the element that holds it, the text so far and the
/// element's line.
struct Gathering {
    what: Gather,
    depth: usize,
    text: String,
    line: usize,
}

/// The reading of one document: the open elements and the track and point being read.
struct Doc<'p> {
    path: &'p Path,
    stack: Vec<Open>,
    root_line: Option<usize>,
    wpt: usize,
    rte: usize,
    n_trk: usize,
    trk: Option<TrackState>,
    point: Option<Point>,
    gather: Option<Gathering>,
    finished: Vec<Finished>,
    notes: Vec<String>,
    bad_hdops: super::BadHdops,
    /// Reading a planned route: its passes, in place of the tracks.
    planned: Option<Planned>,
}

/// A point of a planned route, in degrees (its elevation in metres, where given).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedPoint {
    pub lat: f64,
    pub lon: f64,
    pub ele: Option<f64>,
    pub line: usize,
}

/// A pass of a planned route: an `rte` or a `trk`, its name (the first `<name>` it holds),
/// the line it starts on and its points.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPass {
    pub name: Option<String>,
    pub line: usize,
    pub points: Vec<PlannedPoint>,
}

/// The reading of a planned route.
struct Planned {
    passes: Vec<PlannedPass>,
    current: Option<PlannedPass>,
    /// A point has a `<time>`: the file is a timed track, for [`parse_gpx`].
    timed: bool,
    points: usize,
    max_points: usize,
}

impl Doc<'_> {
    fn xml_error(&self, line: usize, message: impl Into<String>) -> InputError {
        InputError::new(
            self.path,
            format!("the GPX file is not well-formed XML: {}", message.into()),
        )
        .with_line(line)
    }

    /// A start tag (`empty`: one that closes itself) on `line`.
    fn start(&mut self, e: &BytesStart<'_>, empty: bool, line: usize) -> Result<(), InputError> {
        if e.name().as_ref().is_empty() {
            return Err(self.xml_error(line, "a '<' that starts no tag (write &lt; for a '<')"));
        }
        let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let tag = Tag::of(e.local_name().as_ref());
        let depth = self.stack.len();
        if depth == 0 {
            if self.root_line.is_some() {
                return Err(self.xml_error(line, "a second root element: an XML file has one"));
            }
            self.root_line = Some(line);
            if tag != Tag::Gpx {
                return Err(InputError::new(
                    self.path,
                    format!(
                        "the root element is {}, not <gpx>: this is not a GPX file",
                        shown_tag(&name)
                    ),
                )
                .with_line(line));
            }
        }
        let attr_err = |m: String| self.xml_error(line, m);
        let parent = self.stack.last().map(|o| o.tag);
        let planning = self.planned.is_some();
        let is_point = matches!((parent, tag, depth), (Some(Tag::Trkseg), Tag::Trkpt, 3))
            || (planning && (parent, tag, depth) == (Some(Tag::Rte), Tag::Rtept, 2));
        if !is_point {
            // Read for form only; a track point's are read below.
            for a in e.attributes().with_checks(false) {
                a.map_err(|x| attr_err(cut(&x.to_string())))?;
            }
        }
        let mut start_gather = None;
        match (parent, tag, depth) {
            (Some(Tag::Gpx), Tag::Wpt, 1) => self.wpt += 1,
            (Some(Tag::Gpx), Tag::Rte | Tag::Trk, 1) if planning => {
                if let Some(p) = self.planned.as_mut() {
                    p.current = Some(PlannedPass {
                        name: None,
                        line,
                        points: Vec::new(),
                    });
                }
            }
            (Some(Tag::Rte | Tag::Trk), Tag::Name, 2)
                if planning
                    && self
                        .planned
                        .as_ref()
                        .and_then(|p| p.current.as_ref())
                        .is_some_and(|c| c.name.is_none()) =>
            {
                start_gather = Some(Gather::Name);
            }
            (Some(Tag::Gpx), Tag::Rte, 1) => self.rte += 1,
            (Some(Tag::Gpx), Tag::Trk, 1) => {
                self.n_trk += 1;
                self.trk = Some(TrackState {
                    line,
                    index: self.n_trk,
                    name: None,
                    samples: Vec::new(),
                    first_ele: None,
                    repeats: Vec::new(),
                    segments: 0,
                });
            }
            (Some(Tag::Trk), Tag::Name, 2)
                if self.trk.as_ref().is_some_and(|t| t.name.is_none()) =>
            {
                start_gather = Some(Gather::Name);
            }
            (Some(Tag::Trk), Tag::Trkseg, 2) => {
                if let Some(t) = self.trk.as_mut() {
                    t.segments += 1;
                }
            }
            _ if is_point => {
                let (lat, lon) = point_attrs(e, attr_err)?;
                self.point = Some(Point {
                    line,
                    lat,
                    lon,
                    time: None,
                    ele: None,
                    hdop: None,
                });
            }
            (Some(Tag::Trkpt | Tag::Rtept), Tag::Time, _) if planning => {
                // A timed point: the file is a track, read by parse_gpx.
                if let Some(p) = self.planned.as_mut() {
                    p.timed = true;
                }
            }
            (Some(Tag::Trkpt), Tag::Time, 4)
                if self.point.as_ref().is_some_and(|p| p.time.is_none()) =>
            {
                start_gather = Some(Gather::Time);
            }
            (Some(Tag::Trkpt), Tag::Ele, 4) | (Some(Tag::Rtept), Tag::Ele, 3)
                if self.point.as_ref().is_some_and(|p| p.ele.is_none()) =>
            {
                start_gather = Some(Gather::Ele);
            }
            (Some(Tag::Trkpt), Tag::Hdop, 4)
                if !planning && self.point.as_ref().is_some_and(|p| p.hdop.is_none()) =>
            {
                start_gather = Some(Gather::Hdop);
            }
            _ => {}
        }
        if let Some(what) = start_gather {
            self.gather = Some(Gathering {
                what,
                depth: depth + 1,
                text: String::new(),
                line,
            });
        }
        if empty {
            return self.close(tag, depth + 1);
        }
        if depth >= MAX_DEPTH {
            return Err(self.xml_error(
                line,
                format!("elements are nested more than {MAX_DEPTH} deep; this is no GPX file"),
            ));
        }
        self.stack.push(Open { tag, name, line });
        Ok(())
    }

    /// Text of the innermost open element (an element's own text, as GPX readers take it).
    fn text(&mut self, s: &str, line: usize) -> Result<(), InputError> {
        if self.stack.is_empty() {
            return Err(self.xml_error(line, "text outside the root element"));
        }
        if let Some(g) = self.gather.as_mut() {
            if g.depth == self.stack.len() {
                g.text.push_str(s);
            }
        }
        Ok(())
    }

    /// Closes the element `tag` that was open at `depth` (1: the root).
    fn close(&mut self, tag: Tag, depth: usize) -> Result<(), InputError> {
        if self.gather.as_ref().is_some_and(|g| g.depth == depth) {
            if let Some(g) = self.gather.take() {
                match g.what {
                    Gather::Name => {
                        let name = Some(g.text.trim().to_string()).filter(|n| !n.is_empty());
                        if let Some(c) = self.planned.as_mut().and_then(|p| p.current.as_mut()) {
                            c.name = name;
                        } else if let Some(t) = self.trk.as_mut() {
                            t.name = name;
                        }
                    }
                    Gather::Time => {
                        if let Some(p) = self.point.as_mut() {
                            p.time = Some((g.text, g.line));
                        }
                    }
                    Gather::Ele => {
                        if let Some(p) = self.point.as_mut() {
                            p.ele = Some((g.text, g.line));
                        }
                    }
                    Gather::Hdop => {
                        if let Some(p) = self.point.as_mut() {
                            p.hdop = Some((g.text, g.line));
                        }
                    }
                }
            }
            return Ok(());
        }
        if self.planned.is_some() {
            return self.close_planned(tag, depth);
        }
        match (tag, depth) {
            (Tag::Trkpt, 4) => {
                if let (Some(p), Some(t)) = (self.point.take(), self.trk.as_mut()) {
                    add_point(self.path, t, &p, &mut self.bad_hdops)?;
                }
            }
            (Tag::Trk, 2) => {
                if let Some(t) = self.trk.take() {
                    self.finish_track(t)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// Closes an element of a planned route: a point joins its pass, a pass the route.
    fn close_planned(&mut self, tag: Tag, depth: usize) -> Result<(), InputError> {
        let Some(pl) = self.planned.as_mut() else {
            return Ok(());
        };
        match (tag, depth) {
            (Tag::Trkpt, 4) | (Tag::Rtept, 3) => {
                let Some(p) = self.point.take() else {
                    return Ok(());
                };
                let (lat, lon) = lat_lon(self.path, &p)?;
                let ele = elevation(self.path, &p)?;
                pl.points += 1;
                if pl.points > pl.max_points {
                    return Err(InputError::new(
                        self.path,
                        format!("over {} points", pl.max_points),
                    )
                    .with_line(p.line));
                }
                if let Some(c) = pl.current.as_mut() {
                    c.points.push(PlannedPoint {
                        lat,
                        lon,
                        ele,
                        line: p.line,
                    });
                }
            }
            (Tag::Rte | Tag::Trk, 2) => {
                if let Some(c) = pl.current.take().filter(|c| !c.points.is_empty()) {
                    pl.passes.push(c);
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn finish_track(&mut self, t: TrackState) -> Result<(), InputError> {
        let p = self.path.display();
        let shown = t.shown();
        if !t.repeats.is_empty() {
            let lines: Vec<String> = t
                .repeats
                .iter()
                .map(|(l, of)| format!("line {l} (as line {of})"))
                .collect();
            self.notes.push(format!(
                "{p}: track {shown}: skipped {}, each at the same time and place as the point \
                 before it: {}",
                plural(t.repeats.len(), "repeated point", "repeated points"),
                some_lines(&lines)
            ));
        }
        if t.segments > 1 {
            self.notes.push(format!(
                "{p}: track {shown}: joined its {} segments (<trkseg>) into one track",
                t.segments
            ));
        }
        match t.samples.len() {
            0 => {
                self.notes.push(format!(
                    "{p}:{}: skipped track {shown}: it has no points",
                    t.line
                ));
                return Ok(());
            }
            1 => {
                return Err(InputError::new(
                    self.path,
                    format!("track {shown} has only 1 point; a track needs at least 2"),
                )
                .with_line(t.line));
            }
            _ => {}
        }
        self.finished.push(Finished {
            name: t.name,
            index: t.index,
            samples: t.samples,
        });
        Ok(())
    }
}

/// The message for an error of quick-xml; `open` is the innermost open element.
fn xml_message(e: &XmlError, open: Option<&Open>) -> String {
    match e {
        XmlError::IllFormed(IllFormedError::MismatchedEndTag { expected, found }) => format!(
            "{} closes {}, which opened on line {}",
            cut(&format!("</{found}>")),
            shown_tag(expected),
            open.map_or(0, |o| o.line)
        ),
        XmlError::IllFormed(IllFormedError::UnmatchedEndTag(name)) => {
            cut(&format!("</{name}> closes nothing"))
        }
        other => cut(&other.to_string()),
    }
}

/// Parses a GPX document: one [`RawTrack`] per `trk` with points, and notes on what was
/// skipped. Tracks get their `name`; unnamed ones in a file of several get
/// "{file stem}#{index}" (1-based, counting every `trk`).
pub fn parse_gpx(text: &str, path: &Path) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc = read_doc(text, path, None)?;
    finish_tracks(doc, path)
}

/// What a GPX route file holds: tracks of timed points (as [`parse_gpx`] reads them), or
/// the passes of planned points without times.
#[derive(Debug, Clone, PartialEq)]
pub enum Planning {
    Timed(Vec<RawTrack>, Vec<String>),
    Planned(Vec<PlannedPass>),
}

/// Parses a GPX route: without a `<time>` in any point (one in the file's `<metadata>`
/// makes no point timed), each `rte` and `trk` with points a pass of planned points (at
/// most `max_points` in all, named by their lines as a track's are); with times, the
/// tracks, as [`parse_gpx`] reads them.
pub fn parse_planned(text: &str, path: &Path, max_points: usize) -> Result<Planning, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let planned = Planned {
        passes: Vec::new(),
        current: None,
        timed: false,
        points: 0,
        max_points,
    };
    let doc = read_doc(text, path, Some(planned))?;
    match doc.planned {
        Some(p) if !p.timed => Ok(Planning::Planned(p.passes)),
        _ => {
            let (tracks, notes) = parse_gpx(text, path)?;
            Ok(Planning::Timed(tracks, notes))
        }
    }
}

/// Reads the events of a document into its tracks (or with `planned`, its planned passes,
/// stopping at the first timed point).
fn read_doc<'p>(
    text: &str,
    path: &'p Path,
    planned: Option<Planned>,
) -> Result<Doc<'p>, InputError> {
    let bytes = text.as_bytes();
    let mut lines = Lines::new(text);
    let mut reader = Reader::from_str(text);
    let mut doc = Doc {
        path,
        stack: Vec::new(),
        root_line: None,
        wpt: 0,
        rte: 0,
        n_trk: 0,
        trk: None,
        point: None,
        gather: None,
        finished: Vec::new(),
        notes: Vec::new(),
        bad_hdops: super::BadHdops::default(),
        planned,
    };
    loop {
        if doc.planned.as_ref().is_some_and(|p| p.timed) {
            return Ok(doc);
        }
        let before = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        let event = match reader.read_event() {
            Ok(e) => e,
            Err(e) => {
                let at = usize::try_from(reader.error_position()).unwrap_or(before);
                let message = xml_message(&e, doc.stack.last());
                return Err(doc.xml_error(lines.of(at), message));
            }
        };
        let after = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        // Markup starts right where the last event ended; text, at its first character
        // that is not white space (the line a message names).
        let first = |markup: bool| {
            bytes
                .get(before..after)
                .and_then(|s| {
                    s.iter().position(|&c| {
                        if markup {
                            c == b'<'
                        } else {
                            !c.is_ascii_whitespace()
                        }
                    })
                })
                .map_or(before, |i| before + i)
        };
        match event {
            Event::Start(e) => {
                let line = lines.of(first(true));
                doc.start(&e, false, line)?;
            }
            Event::Empty(e) => {
                let line = lines.of(first(true));
                doc.start(&e, true, line)?;
            }
            Event::End(_) => {
                let depth = doc.stack.len();
                match doc.stack.pop() {
                    Some(open) => doc.close(open.tag, depth)?,
                    None => {
                        let line = lines.of(first(true));
                        return Err(doc.xml_error(line, "an end tag closes nothing"));
                    }
                }
            }
            Event::Text(t) => {
                let line = lines.of(first(false));
                let s = t
                    .xml10_content()
                    .map_err(|x| doc.xml_error(line, cut(&x.to_string())))?;
                // White space around the root is no text.
                if !doc.stack.is_empty() || !s.trim().is_empty() {
                    doc.text(&s, line)?;
                }
            }
            Event::CData(c) => {
                let line = lines.of(first(true));
                let s = c
                    .xml10_content()
                    .map_err(|x| doc.xml_error(line, cut(&x.to_string())))?;
                doc.text(&s, line)?;
            }
            Event::GeneralRef(r) => {
                let line = lines.of(first(true));
                let name = r
                    .decode()
                    .map_err(|x| doc.xml_error(line, cut(&x.to_string())))?;
                let c: Cow<'_, str> = match r.resolve_char_ref() {
                    Ok(Some(c)) => Cow::Owned(c.to_string()),
                    Ok(None) => match resolve_predefined_entity(&name) {
                        Some(s) => Cow::Borrowed(s),
                        None => {
                            let shown = show_value(&format!("&{name};"));
                            return Err(doc.xml_error(line, format!("unknown entity {shown}")));
                        }
                    },
                    Err(x) => return Err(doc.xml_error(line, cut(&x.to_string()))),
                };
                doc.text(&c, line)?;
            }
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
            Event::Eof => break,
        }
    }
    if let Some(open) = doc.stack.last() {
        return Err(doc.xml_error(
            open.line,
            format!(
                "{} is never closed (the file ends first)",
                shown_tag(&open.name)
            ),
        ));
    }
    if doc.root_line.is_none() {
        return Err(doc.xml_error(1, "the file holds no XML element"));
    }
    Ok(doc)
}

/// The tracks of a document read, and its notes.
fn finish_tracks(
    mut doc: Doc<'_>,
    path: &Path,
) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
    let root_line = doc.root_line.unwrap_or(1);
    std::mem::take(&mut doc.bad_hdops).finish()?;

    let mut notes = Vec::new();
    if doc.wpt + doc.rte > 0 {
        notes.push(format!(
            "{}: ignored {} and {}: senloc reads tracks (<trk>) only",
            path.display(),
            plural(doc.wpt, "waypoint (<wpt>)", "waypoints (<wpt>)"),
            plural(doc.rte, "route (<rte>)", "routes (<rte>)")
        ));
    }
    notes.append(&mut doc.notes);
    if doc.n_trk == 0 {
        return Err(InputError::new(
            path,
            "the GPX file has no track (<trk>); senloc needs a track with timed points",
        )
        .with_line(root_line));
    }
    if doc.finished.is_empty() {
        return Err(InputError::new(
            path,
            "no track of the GPX file has points; senloc needs a track with timed points",
        )
        .with_line(root_line));
    }
    let stem = path
        .file_stem()
        .map_or_else(|| "track".to_string(), |s| s.to_string_lossy().into_owned());
    let n_trk = doc.n_trk;
    let mut out = Vec::with_capacity(doc.finished.len());
    for f in doc.finished {
        let id = match (f.name, n_trk) {
            (Some(n), _) => Some(n),
            (None, 1) => None,
            (None, _) => Some(format!("{stem}#{}", f.index)),
        };
        let first_line = f.samples.first().map_or(1, |s| s.line);
        let track = RawTrack {
            id,
            first_line,
            samples: f.samples,
        };
        check_intervals(&track, path, "time")?;
        out.push(track);
    }
    Ok((out, notes))
}
#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<(Vec<RawTrack>, Vec<String>), InputError> {
        parse_gpx(text, Path::new("t.gpx"))
    }

    const HEAD: &str = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
        <gpx version=\"1.1\" creator=\"x\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n";

    #[test]
    fn tracks_segments_and_names() {
        let text = format!(
            "{HEAD}<wpt lat=\"1\" lon=\"2\"/>\n<trk><name>Truck</name><trkseg>\n\
             <trkpt lat=\"45.5\" lon=\"7.25\"><ele>300.5</ele><time>2024-05-14T09:30:00Z</time></trkpt>\n\
             <trkpt lat=\"45.6\" lon=\"7.25\"><ele>301</ele><time>2024-05-14T09:30:01Z</time></trkpt>\n\
             </trkseg><trkseg>\n\
             <trkpt lat=\"45.7\" lon=\"7.25\"><ele>302</ele><time>2024-05-14T09:30:02Z</time></trkpt>\n\
             </trkseg></trk>\n<trk><trkseg>\n\
             <trkpt lat=\"-1\" lon=\"-2\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
             <trkpt lat=\"-1\" lon=\"-2\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
             <trkpt lat=\"-1\" lon=\"-3\"><time>2024-05-14T09:30:01Z</time></trkpt>\n\
             </trkseg></trk></gpx>\n"
        );
        let (tracks, notes) = parse(&text).unwrap();
        assert_eq!(tracks.len(), 2);
        assert_eq!(tracks[0].id.as_deref(), Some("Truck"));
        assert_eq!(tracks[0].samples.len(), 3);
        assert_eq!(tracks[0].first_line, 5);
        assert_eq!(
            tracks[0].samples[2].pos,
            SamplePos::Geodetic {
                lat: 45.7,
                lon: 7.25,
                alt: Some(302.0)
            }
        );
        assert_eq!(tracks[1].id.as_deref(), Some("t#2"));
        assert_eq!(tracks[1].samples.len(), 2);
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(
            notes[0].contains("ignored 1 waypoint (<wpt>) and 0 routes"),
            "{notes:?}"
        );
        assert!(
            notes.iter().any(|n| n.contains("skipped 1 repeated point")),
            "{notes:?}"
        );
    }

    #[test]
    fn located_errors() {
        let pt = |attrs: &str, inner: &str| {
            format!(
                "{HEAD}<trk><trkseg>\n<trkpt lat=\"1\" lon=\"1\"><time>2024-05-14T09:30:00Z</time></trkpt>\n\
                 <trkpt {attrs}>{inner}</trkpt>\n</trkseg></trk></gpx>"
            )
        };
        let t1 = "<time>2024-05-14T09:30:01Z</time>";
        let cases = [
            (pt("lat=\"2\" lon=\"1\"", ""), 5, "time", "has no <time>"),
            (
                pt("lat=\"91\" lon=\"1\"", t1),
                5,
                "lat",
                "latitude 91 is outside",
            ),
            (
                pt("lat=\"1\" lon=\"-190\"", t1),
                5,
                "lon",
                "longitude -190 is outside",
            ),
            (pt("lon=\"1\"", t1), 5, "lat", "no 'lat' attribute"),
            (
                pt("lat=\"x\" lon=\"1\"", t1),
                5,
                "lat",
                "'x' is not a number",
            ),
            (
                pt("lat=\"1\" lon=\"1\"", "<time>2024-05-14T09:29:00Z</time>"),
                5,
                "time",
                "comes before",
            ),
            (
                pt("lat=\"1\" lon=\"1\"", &format!("{t1}<ele>3</ele>")),
                4,
                "ele",
                "has no <ele>",
            ),
            (
                pt("lat=\"1\" lon=\"1\"", "<time>noon</time>"),
                5,
                "time",
                "'noon'",
            ),
        ];
        for (text, line, field, what) in cases {
            let e = parse(&text).unwrap_err();
            assert_eq!(e.line, Some(line), "{e}");
            assert_eq!(e.field.as_deref(), Some(field), "{e}");
            assert!(e.message.contains(what), "{e}");
        }
        let e = parse("<gpx>\n<trk>\n</gpx>").unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(
            e.message.starts_with("the GPX file is not well-formed XML"),
            "{e}"
        );
        let e = parse("<kml></kml>").unwrap_err();
        assert!(e.message.contains("not a GPX file"), "{e}");
        let e = parse(&format!("{HEAD}</gpx>")).unwrap_err();
        assert!(e.message.contains("has no track"), "{e}");
    }

    fn points(body: &str) -> String {
        format!("{HEAD}<trk><trkseg>\n{body}</trkseg></trk></gpx>\n")
    }

    fn pt(lat: &str, lon: &str, time: &str) -> String {
        format!("<trkpt lat=\"{lat}\" lon=\"{lon}\"><time>{time}</time></trkpt>\n")
    }

    #[test]
    fn entities_prefixes_cdata_and_comments() {
        let text = String::from(
            "<?xml version=\"1.0\"?>\n<!DOCTYPE gpx [<!ENTITY x \"y\">]>\n<!-- a\ncomment -->\n\
             <g:gpx xmlns:g=\"http://www.topografix.com/GPX/1/1\">\n<g:trk><g:name>A &lt;1&gt; \
             &#x41;&#66;<![CDATA[<raw>]]></g:name><g:trkseg>\n\
             <g:trkpt lat=\"&#52;5\" lon='7'><g:time>2024-05-14T09:30:00Z</g:time></g:trkpt>\n\
             <?pi x?><g:trkpt lat=\"45\" lon=\"7.1\"><g:time><!-- c -->2024-05-14T09:30:01Z</g:time></g:trkpt>\n\
             </g:trkseg></g:trk></g:gpx>\n",
        );
        let (tracks, _) = parse(&text).unwrap();
        assert_eq!(tracks[0].id.as_deref(), Some("A <1> AB<raw>"));
        assert_eq!(tracks[0].samples[0].line, 7);
        assert_eq!(tracks[0].samples[1].line, 8);
        assert_eq!(
            tracks[0].samples[0].pos,
            SamplePos::Geodetic {
                lat: 45.0,
                lon: 7.0,
                alt: None
            }
        );
    }

    #[test]
    fn xml_errors_have_lines() {
        let cases = [
            (
                "<gpx>\n<trk>\n</gpx>",
                3,
                "</gpx> closes <trk>, which opened on line 2",
            ),
            (
                "<gpx>\n<trk>",
                2,
                "<trk> is never closed (the file ends first)",
            ),
            ("<gpx>\n&bogus;</gpx>", 2, "unknown entity '&bogus;'"),
            ("<gpx>\n<trk x=1/></gpx>", 2, ""),
            ("<gpx/>\n<gpx/>", 2, "a second root element"),
            ("\n\nhello<gpx/>", 3, "text outside the root element"),
            ("<gpx>\n< trk/></gpx>", 2, "starts no tag"),
            ("", 1, "holds no XML element"),
            (
                "<gpx>\n<trk>\n<trkseg>\n<trkpt lat=\"1\" lat=\"2\" lon=\"3\"/>",
                4,
                "gives 'lat' twice",
            ),
        ];
        for (text, line, what) in cases {
            let e = parse(text).unwrap_err();
            assert_eq!(e.line, Some(line), "{text:?}: {e}");
            assert!(e.message.contains(what), "{text:?}: {e}");
        }
        let deep = format!("<gpx>{}", "<a>".repeat(MAX_DEPTH + 1));
        let e = parse(&deep).unwrap_err();
        assert!(e.message.contains("nested more than 64 deep"), "{e}");
        // An end tag of any length is cut in the message.
        let long = format!("<gpx>\n</{}>", "x".repeat(100_000));
        let e = parse(&long).unwrap_err();
        assert!(e.message.len() < 400, "{}", e.message.len());
    }

    #[test]
    fn repeated_points_are_noted_by_line_and_a_moved_repeat_is_an_error() {
        let t0 = "2024-05-14T09:30:00Z";
        let t1 = "2024-05-14T09:30:01Z";
        let text = points(&[pt("1", "1", t0), pt("1", "1", t0), pt("1", "2", t1)].concat());
        let (tracks, notes) = parse(&text).unwrap();
        assert_eq!(tracks[0].samples.len(), 2);
        assert_eq!(
            notes,
            vec![
                "t.gpx: track #1: skipped 1 repeated point, each at the same time and place as \
                 the point before it: line 5 (as line 4)"
            ]
        );
        let text = points(&[pt("1", "1", t0), pt("1", "1.001", t0)].concat());
        let e = parse(&text).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(5), Some("time")), "{e}");
        assert!(
            e.message.starts_with(
                "time 2024-05-14T09:30:00Z repeats the time of line 4 at another place"
            ),
            "{e}"
        );
    }

    #[test]
    fn a_planned_route_is_read_by_the_same_events() {
        // An rte and a trk without times: two passes, their points by line; a <time> in
        // the metadata makes no point timed.
        let text = format!(
            "{HEAD}<metadata><time>2024-05-14T09:30:00Z</time></metadata>\n\
             <rte><name>R</name>\n<rtept lat=\"1\" lon=\"2\"><ele>5</ele></rtept>\n\
             <rtept lat=\"1.5\" lon=\"2\"/>\n</rte>\n\
             <trk><trkseg>\n<trkpt lat=\"3\" lon=\"4\"/>\n</trkseg></trk></gpx>\n"
        );
        let Planning::Planned(passes) = parse_planned(&text, Path::new("r.gpx"), 10).unwrap()
        else {
            panic!("planned points")
        };
        assert_eq!(passes.len(), 2);
        assert_eq!((passes[0].name.as_deref(), passes[0].line), (Some("R"), 4));
        let p = passes[0].points[0];
        assert_eq!((p.lat, p.lon, p.ele, p.line), (1.0, 2.0, Some(5.0), 5));
        assert_eq!(passes[0].points[1].ele, None);
        assert_eq!(
            (passes[1].name.as_deref(), passes[1].points[0].line),
            (None, 9)
        );
        // A point's own time makes it a track, read as parse_gpx reads it.
        let timed = points(
            &[
                pt("1", "1", "2024-05-14T09:30:00Z"),
                pt("1", "2", "2024-05-14T09:30:01Z"),
            ]
            .concat(),
        );
        let Planning::Timed(tracks, _) = parse_planned(&timed, Path::new("t.gpx"), 10).unwrap()
        else {
            panic!("a timed track")
        };
        assert_eq!(tracks, parse(&timed).unwrap().0);
        // A bad latitude is the track reader's message, on its line.
        let e = parse_planned(
            &text.replace("lat=\"1.5\"", "lat=\"95\""),
            Path::new("r.gpx"),
            10,
        )
        .unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(6), Some("lat")), "{e}");
    }

    #[test]
    fn values_beyond_sense_are_refused_readably() {
        let t0 = "2024-05-14T09:30:00Z";
        let e = parse(&points(&pt("1e308", "1", t0))).unwrap_err();
        assert_eq!(e.message, "latitude 1e308 is outside [-90, 90] degrees");
        let text = points(
            "<trkpt lat=\"1\" lon=\"1\"><ele>123456</ele><time>2024-05-14T09:30:00Z</time></trkpt>\n",
        );
        let e = parse(&text).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(4), Some("ele")), "{e}");
        assert!(
            e.message
                .starts_with("altitude 123456 m is outside -1000 to 100000 m"),
            "{e}"
        );
        let long = "9".repeat(5000);
        let e = parse(&points(&pt(&long, "1", t0))).unwrap_err();
        assert!(
            e.message.ends_with("…' (5000 characters) is not a number"),
            "{e}"
        );
        // The last fix a year late: 3e7 median intervals of 1 s.
        let text = points(
            &[
                pt("1", "1", t0),
                pt("1", "1", "2024-05-14T09:30:01Z"),
                pt("1", "1", "2024-05-14T09:30:02Z"),
                pt("1", "1", "2025-05-14T09:30:03Z"),
            ]
            .concat(),
        );
        let e = parse(&text).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(7), Some("time")), "{e}");
        assert!(
            e.message
                .contains("times the track's median interval of 1 s"),
            "{e}"
        );
    }
}
