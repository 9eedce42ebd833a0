//! The tests of senloc-plot: the figures ([`figures`]), the maps of a data set and its
//! results ([`scenes`]) and, with the `paper` feature, the report's figures ([`paper`]).
//!
//! Set SENLOC_PLOT_KEEP=DIR to keep the plots these tests draw, to look at them.

mod figures;
#[cfg(feature = "paper")]
mod paper;
mod scenes;
mod util;
