//! The `senloc` binary's tests, one test binary: the commands end to end, field data as it
//! comes, fixes, geodetic inputs, plots, the README's transcripts, Table 1, and the tidy
//! checks of ARCHITECTURE.md's invariants.

mod calibrate_cli;
mod cli;
mod field_data;
mod fix_cli;
mod formats_cli;
mod geo_cli;
mod outputs_cli;
mod plan_cli;
mod plot_cli;
mod readme;
mod station_kill;
mod station_net;
mod table1_cli;
mod tidy;
mod track_cli;
mod track_example;
mod util;
