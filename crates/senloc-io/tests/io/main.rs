//! senloc-io's tests, one test binary: files and their limits, geodesy against
//! GeographicLib, GIS outputs, GPS logs, hostile inputs (proptest), a data set grown in
//! place against a load of all of it, the one output rule on links, FIFOs and devices.

mod files;
mod geodesy;
mod gis;
mod gis_antimeridian;
mod gis_stream;
mod gps;
mod hostile;
mod live;
mod outputs;
mod util;
