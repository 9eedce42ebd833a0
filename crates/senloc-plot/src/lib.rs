//! Plots of senloc: sensor-field maps (the 1975 report's Figures 12, 13 and 15) and line
//! charts (its Figures 16-22), each written as PNG and SVG with the font shipped in the
//! repository, so that no system font is needed; the maps of a data set and its results
//! ([`write_plots`]); the map of a tracking run ([`write_track_plot`]); with the `paper` feature, the report's figures from our runs.
//!
//! Only this crate knows plotters: senloc-io reads and writes the records, this crate turns
//! them into pictures.
//!
//! ```no_run
//! use senloc_plot::{LineChart, Series, line_chart};
//! let mut chart = LineChart::new("Radial error", "course error (deg)", "radial error (m)");
//! chart.log_y = true;
//! chart.series.push(Series::line("classic, 100 m", vec![(0.0, 0.5), (1.0, 43.0)], 0));
//! let files = line_chart(&chart, std::path::Path::new("fig16"))?; // fig16.png, fig16.svg
//! # Ok::<(), senloc_plot::PlotError>(())
//! ```

// A library prints nothing: its callers decide what reaches the terminal.
#![warn(clippy::print_stdout, clippy::print_stderr)]

mod draw;
mod field;
mod geom;
mod line;
#[cfg(feature = "paper")]
pub mod paper;
mod plan;
mod scene;
mod track;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use thiserror::Error;

pub use field::{
    BearingLines, FieldPlot, PathLayer, ReportMark, SensorLayer, TrackLine, field_plot,
};
pub use geom::Window;
pub use line::{LineChart, Marker, Series, SeriesStyle, line_chart};
pub use plan::{HeatMap, MAX_DRAWN_CELLS, heat_map};
pub use scene::{
    MAX_FIELD_SENSORS, MAX_MAP_REPORTS, MAX_MAP_TRACKS, MAX_SENSOR_MAPS, PlotOptions, PlotPaths,
    Scene, Scenes, layer_of, plot_paths, plot_scenes, track_lines, write_plots,
};
pub use track::{
    MAX_PATH_ELLIPSES, MAX_TRACK_RAYS, PathInput, PathRay, TrackPlotOptions, track_plot,
    track_plot_paths, write_track_plot,
};

/// What went wrong writing a plot; every variant names the file or folder.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum PlotError {
    /// The folder for the plots could not be made.
    #[error("{}: could not make the folder for the plots: {message}", dir.display())]
    Folder { dir: PathBuf, message: String },
    /// Drawing failed before anything was written (a font or backend problem).
    #[error("{}: could not draw the plot: {message}", file.display())]
    Draw { file: PathBuf, message: String },
    /// The file could not be written (no such folder, no permission, disk full).
    #[error("{}: could not write the plot: {message}", file.display())]
    Write { file: PathBuf, message: String },
    /// The shipped font did not load, so no text could be drawn.
    #[error("{}: the plot font (DejaVu Sans, shipped in assets/fonts) did not load", file.display())]
    Font { file: PathBuf },
}

/// The two files of a plot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotFiles {
    pub png: PathBuf,
    pub svg: PathBuf,
}

impl PlotFiles {
    /// The two paths `stem.png` and `stem.svg`; a dot in the stem (`sensor-DR1.5`) is
    /// kept, not taken for an extension.
    pub fn of(stem: &Path) -> PlotFiles {
        let with = |ext: &str| {
            let mut s = stem.as_os_str().to_owned();
            s.push(".");
            s.push(ext);
            PathBuf::from(s)
        };
        PlotFiles {
            png: with("png"),
            svg: with("svg"),
        }
    }
}

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family every text of the plots uses. plotters' own defaults ask for "sans-serif",
/// so registering the shipped font under that name covers them too.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the shipped font with plotters, once per process.
fn font_ready() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok())
}

/// Something that draws itself on any plotters backend at a fixed size in pixels.
pub(crate) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Draws the figure twice, into `stem.png` and `stem.svg`, each drawn whole in memory and
/// then written by the one output rule ([`senloc_io::files`]): a file replaced atomically,
/// a symbolic link kept and its target replaced, a FIFO written in place.
pub(crate) fn write_figure(fig: &impl Figure, stem: &Path) -> Result<PlotFiles, PlotError> {
    let files = PlotFiles::of(stem);
    if !font_ready() {
        return Err(PlotError::Font {
            file: files.png.clone(),
        });
    }
    let draw_err = |file: &Path, e: &dyn std::fmt::Display| PlotError::Draw {
        file: file.to_path_buf(),
        message: e.to_string(),
    };
    let write_err = |file: &Path, e: &dyn std::fmt::Display| PlotError::Write {
        file: file.to_path_buf(),
        message: e.to_string(),
    };
    let (w, h) = fig.size();
    // A figure's size is its caller's; the bitmap is held whole while it is drawn, so
    // the size is bounded before it is allocated.
    let len = (w as usize)
        .checked_mul(h as usize)
        .and_then(|n| n.checked_mul(3))
        .filter(|&n| n <= MAX_PIXELS * 3)
        .ok_or_else(|| {
            draw_err(
                &files.png,
                &format!("{w} x {h} pixels is more than the {MAX_PIXELS} a plot may have"),
            )
        })?;
    let mut rgb = vec![0u8; len];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&files.png, &e))?;
        fig.draw(&root).map_err(|e| draw_err(&files.png, &e))?;
        root.present().map_err(|e| draw_err(&files.png, &e))?;
    }
    senloc_io::files::write_with(&files.png, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // A filter chosen per line, as plotters' own encoder does: a map of flat colours
        // and thin lines shrinks to a third of its size with it.
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&rgb)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| write_err(&files.png, &e))?;
    drop(rgb);
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&files.svg, &e))?;
        fig.draw(&root).map_err(|e| draw_err(&files.svg, &e))?;
        root.present().map_err(|e| draw_err(&files.svg, &e))?;
    }
    senloc_io::files::write_atomic(&files.svg, text.as_bytes())
        .map_err(|e| write_err(&files.svg, &e))?;
    Ok(files)
}

/// The most pixels one plot may have (a 4000 x 4000 image, 48 MB of RGB while it is drawn);
/// every figure of senloc is far smaller.
pub const MAX_PIXELS: usize = 16_000_000;

/// The colours of series and sensors (matplotlib's "tab10", which stays apart in print and
/// for most colour-blind readers); an index wraps around.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Palette colour `i`, wrapping.
pub(crate) fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}
