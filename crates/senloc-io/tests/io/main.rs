//! senloc-io's tests, one test binary: files and their limits, geodesy against
//! GeographicLib, GIS outputs, GPS logs, hostile inputs (proptest).

mod files;
mod geodesy;
mod gis;
mod gis_antimeridian;
mod gps;
mod hostile;
mod util;
