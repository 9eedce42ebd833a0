//! Writers of real-world files: GPS tracks as GPX, NMEA and lat/lon CSV, reports with
//! RFC 3339 times, and truth in latitude and longitude. `senloc simulate --geodetic` uses
//! them to make fixtures whose answer is known; the readers take every one back. The GPX
//! writer ([`GpxWriter`]) is the project's one: `senloc track` writes its paths with it.
//!
//! Precision: GPX and CSV positions as Rust prints f64 (exact); NMEA positions with 7
//! decimals of minutes (0.2 mm), times to the millisecond, altitudes to the millimetre.

use std::io::{self, Write};

use chrono::{Datelike, Timelike};

use crate::reports::ReportRow;
use crate::time::{UtcTime, add_seconds, format_utc};
use crate::track::nmea::with_checksum;
use crate::write::cell;

/// One GPS fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoFix {
    pub time: UtcTime,
    pub lat: f64,
    pub lon: f64,
    /// Altitude (m), written as GPX `ele`, NMEA GGA altitude, CSV `alt`.
    pub alt: Option<f64>,
}

/// What about a fix the track readers would refuse, if anything: its time (which field:
/// `time`) or its altitude (`alt`), each by the readers' own rule, so that a writer checks
/// before it writes what it cannot take back. Latitudes and longitudes come from
/// [`crate::geo::LocalFrame`], inside their ranges.
pub fn fix_problem(f: &GeoFix) -> Option<(&'static str, String)> {
    if let Some(m) = crate::time::rfc3339_problem(f.time)
        .or_else(|| crate::track::nmea::nmea_time_problem(f.time))
    {
        return Some(("time", m));
    }
    if let Some(m) = f.alt.and_then(crate::track::altitude_problem) {
        return Some(("alt", m));
    }
    crate::track::latitude_problem(f.lat)
        .or_else(|| crate::track::longitude_problem(f.lon))
        .map(|m| ("position", m))
}

/// A sensor's true place on the earth and its bias against true north.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoTruthRow {
    pub sensor: String,
    pub lat: f64,
    pub lon: f64,
    pub bias_deg: f64,
}

/// Text as XML carries it: its markup escaped, its control characters shown
/// ([`crate::error::visible`]: XML 1.0 cannot carry most of them at all).
fn escape(s: &str) -> String {
    crate::error::visible(s)
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The namespace of senloc's GPX extensions (a tracked point's velocity, standard
/// deviations and 95% ellipse, `senloc track --format gpx`): GPX 1.1 keeps such facts in
/// a point's `<extensions>`, each element in its writer's own namespace, which readers
/// that do not know it skip.
pub const GPX_EXTENSIONS_NS: &str = "https://example.invalid/senloc/gpx/1";

/// One point of a GPX track as [`GpxWriter`] writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct GpxPoint {
    pub lat: f64,
    pub lon: f64,
    /// Altitude (m), written as `ele`.
    pub ele: Option<f64>,
    /// Where the time base is absolute; no `time` element otherwise.
    pub time: Option<UtcTime>,
    /// Words a GPS tool shows beside the point (`desc`).
    pub desc: Option<String>,
    /// `<senloc:NAME>value</senloc:NAME>` in the point's `extensions`
    /// ([`GPX_EXTENSIONS_NS`]); a value that is not finite is left out.
    pub extensions: Vec<(&'static str, f64)>,
}

impl From<&GeoFix> for GpxPoint {
    fn from(f: &GeoFix) -> Self {
        GpxPoint {
            lat: f.lat,
            lon: f.lon,
            ele: f.alt,
            time: Some(f.time),
            desc: None,
            extensions: Vec::new(),
        }
    }
}

/// The one GPX 1.1 writer: tracks written a segment at a time ([`GpxWriter::begin`],
/// then per track [`GpxWriter::begin_track`], any number of [`GpxWriter::segment`],
/// [`GpxWriter::end_track`], and [`GpxWriter::finish`]), so that no document is held
/// whole. The simulator's fixtures ([`write_gpx`]) and the tracker's paths use it alike;
/// the elements come in the order the GPX 1.1 schema gives them (`ele`, `time`, `desc`,
/// `extensions`).
pub struct GpxWriter<W: Write> {
    w: W,
}

impl<W: Write> GpxWriter<W> {
    /// Writes the document's opening; `extensions` declares [`GPX_EXTENSIONS_NS`] (as
    /// `senloc:`) for points that carry some.
    pub fn begin(mut w: W, extensions: bool) -> io::Result<Self> {
        writeln!(w, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>")?;
        write!(
            w,
            "<gpx version=\"1.1\" creator=\"senloc\" xmlns=\"http://www.topografix.com/GPX/1/1\""
        )?;
        if extensions {
            write!(w, " xmlns:senloc=\"{GPX_EXTENSIONS_NS}\"")?;
        }
        writeln!(w, ">")?;
        Ok(GpxWriter { w })
    }

    /// Opens a `trk` named `name`, with a `desc` when given.
    pub fn begin_track(&mut self, name: &str, desc: Option<&str>) -> io::Result<()> {
        write!(self.w, "  <trk>\n    <name>{}</name>\n", escape(name))?;
        if let Some(d) = desc {
            writeln!(self.w, "    <desc>{}</desc>", escape(d))?;
        }
        Ok(())
    }

    /// Writes one `trkseg` of `points`.
    pub fn segment<P: std::borrow::Borrow<GpxPoint>>(
        &mut self,
        points: impl IntoIterator<Item = P>,
    ) -> io::Result<()> {
        writeln!(self.w, "    <trkseg>")?;
        for p in points {
            let p = p.borrow();
            let w = &mut self.w;
            write!(w, "      <trkpt lat=\"{}\" lon=\"{}\">", p.lat, p.lon)?;
            if let Some(a) = p.ele {
                write!(w, "<ele>{a}</ele>")?;
            }
            if let Some(t) = p.time {
                write!(w, "<time>{}</time>", format_utc(t))?;
            }
            if let Some(d) = &p.desc {
                write!(w, "<desc>{}</desc>", escape(d))?;
            }
            if p.extensions.iter().any(|(_, v)| v.is_finite()) {
                write!(w, "<extensions>")?;
                for (name, v) in p.extensions.iter().filter(|(_, v)| v.is_finite()) {
                    write!(w, "<senloc:{name}>{v}</senloc:{name}>")?;
                }
                write!(w, "</extensions>")?;
            }
            writeln!(w, "</trkpt>")?;
        }
        writeln!(self.w, "    </trkseg>")
    }

    /// Closes the `trk`.
    pub fn end_track(&mut self) -> io::Result<()> {
        writeln!(self.w, "  </trk>")
    }

    /// Writes the document's end and hands the writer back.
    pub fn finish(mut self) -> io::Result<W> {
        writeln!(self.w, "</gpx>")?;
        self.w.flush()?;
        Ok(self.w)
    }
}

/// Writes a GPX 1.1 file, one `trk` (named) per target, one `trkseg` each.
pub fn write_gpx<W: Write>(w: W, tracks: &[(String, Vec<GeoFix>)]) -> io::Result<()> {
    let mut out = GpxWriter::begin(w, false)?;
    for (name, fixes) in tracks {
        out.begin_track(name, None)?;
        out.segment(fixes.iter().map(GpxPoint::from))?;
        out.end_track()?;
    }
    out.finish().map(drop)
}

/// `ddmm.mmmmmmm,N` or `dddmm.mmmmmmm,E`.
fn nmea_angle(v: f64, deg_digits: usize, pos: char, neg: char) -> String {
    let a = v.abs();
    let mut deg = a.floor();
    let mut min = ((a - deg) * 60.0 * 1e7).round() / 1e7;
    if min >= 60.0 {
        deg += 1.0;
        min = 0.0;
    }
    let hemi = if v < 0.0 { neg } else { pos };
    format!("{:0w$}{:010.7},{hemi}", deg as u32, min, w = deg_digits)
}

/// Writes an NMEA 0183 log of one receiver: per fix a GNRMC and a GPGGA sentence (two
/// talkers, as multi-constellation receivers mix them), with checksums, CRLF line ends.
pub fn write_nmea<W: Write>(mut w: W, fixes: &[GeoFix]) -> io::Result<()> {
    for f in fixes {
        // Rounded to the millisecond first, so that a time like 59.9996 s does not print
        // as second 60.
        let t = add_seconds(f.time, 0.0005).unwrap_or(f.time);
        let tod = format!(
            "{:02}{:02}{:02}.{:03}",
            t.hour(),
            t.minute(),
            t.second(),
            t.nanosecond() / 1_000_000
        );
        let date = format!("{:02}{:02}{:02}", t.day(), t.month(), t.year() % 100);
        let lat = nmea_angle(f.lat, 2, 'N', 'S');
        let lon = nmea_angle(f.lon, 3, 'E', 'W');
        let rmc = with_checksum(&format!("$GNRMC,{tod},A,{lat},{lon},0.0,0.0,{date},,,A"));
        write!(w, "{rmc}\r\n")?;
        let alt = f.alt.map_or_else(String::new, |a| format!("{a:.3}"));
        let gga = with_checksum(&format!(
            "$GPGGA,{tod},{lat},{lon},1,12,0.8,{alt},M,0.0,M,,"
        ));
        write!(w, "{gga}\r\n")?;
    }
    w.flush()
}

/// Writes a lat/lon track CSV: `target,time,lat,lon[,alt]`, times in RFC 3339; `alt` when
/// every fix has one.
pub fn write_geo_track_csv<W: Write>(w: W, tracks: &[(String, Vec<GeoFix>)]) -> io::Result<()> {
    let with_alt = tracks
        .iter()
        .all(|(_, f)| f.iter().all(|f| f.alt.is_some()));
    let columns = crate::write::TrackColumns {
        geodetic: true,
        alt: with_alt,
        hdop: false,
    };
    let mut out = crate::write::TrackCsvWriter::new(w, columns)?;
    for (name, fixes) in tracks {
        for f in fixes {
            let pos = crate::track::SamplePos::Geodetic {
                lat: f.lat,
                lon: f.lon,
                alt: f.alt,
            };
            out.write(name, &format_utc(f.time), pos, None)?;
        }
    }
    out.finish()
}

/// Writes reports like [`crate::write_reports_csv`] (with its `sigma` and `snr` columns
/// where any row has one) but with each time as the RFC 3339 time `epoch + time`, to the
/// nanosecond.
pub fn write_reports_utc_csv<W: Write>(w: W, rows: &[ReportRow], epoch: UtcTime) -> io::Result<()> {
    let mut out = crate::write::ReportsCsvWriter::new(w, crate::write::whole_file_columns(rows))?;
    for r in rows {
        let t = add_seconds(epoch, r.time).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("time {} s is out of range", r.time),
            )
        })?;
        let (target, time) = (r.target.as_deref().unwrap_or("1"), format_utc(t));
        out.write(&crate::write::ReportCells::of(r, target, &time))?;
    }
    out.finish()
}

/// Writes `sensor,lat,lon,bias_deg`.
pub fn write_geo_truth_csv<W: Write>(w: W, rows: &[GeoTruthRow]) -> io::Result<()> {
    let mut out = csv::WriterBuilder::new().has_headers(false).from_writer(w);
    out.write_record(["sensor", "lat", "lon", "bias_deg"])?;
    for r in rows {
        out.write_record([
            cell(&r.sensor),
            r.lat.to_string(),
            r.lon.to_string(),
            r.bias_deg.to_string(),
        ])?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Segments, descriptions and extensions as GPX 1.1 orders them; the project's reader
    /// takes the track back, its segments joined; a value that is not finite is left out.
    #[test]
    fn gpx_writer_writes_segments_and_extensions() {
        let t0 = crate::time::parse_rfc3339("2024-05-01T12:00:00Z").unwrap();
        let pt = |k: f64, ext: f64| GpxPoint {
            lat: 48.0 + k * 1e-4,
            lon: 11.0,
            ele: None,
            time: add_seconds(t0, k),
            desc: Some("a <b> & c".into()),
            extensions: vec![("semi_major_m", ext)],
        };
        let mut out = GpxWriter::begin(Vec::new(), true).unwrap();
        out.begin_track("T<1>", Some("gap from 2 to 3 s")).unwrap();
        out.segment([pt(0.0, 1.5), pt(1.0, f64::NAN)]).unwrap();
        out.segment([pt(4.0, 2.5)]).unwrap();
        out.end_track().unwrap();
        let text = String::from_utf8(out.finish().unwrap()).unwrap();
        assert_eq!(text.matches("<trkseg>").count(), 2);
        assert_eq!(text.matches("<senloc:semi_major_m>").count(), 2);
        assert!(text.contains("xmlns:senloc=\"https://example.invalid/senloc/gpx/1\""));
        assert!(text.contains("<name>T&lt;1&gt;</name>"));
        assert!(text.contains("</time><desc>a &lt;b&gt; &amp; c</desc><extensions>"));
        let (tracks, _) =
            crate::track::gpx::parse_gpx(&text, std::path::Path::new("t.gpx")).unwrap();
        assert_eq!(tracks.len(), 1);
        assert_eq!(tracks[0].samples.len(), 3);
        assert_eq!(tracks[0].id.as_deref(), Some("T<1>"));
    }

    #[test]
    fn nmea_angles_carry_rounded_minutes() {
        assert_eq!(nmea_angle(48.1173, 2, 'N', 'S'), "4807.0380000,N");
        assert_eq!(nmea_angle(-11.5, 3, 'E', 'W'), "01130.0000000,W");
        assert_eq!(nmea_angle(7.999_999_999_9, 3, 'E', 'W'), "00800.0000000,E");
    }
}
