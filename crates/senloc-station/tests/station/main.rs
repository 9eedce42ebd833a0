//! The station's tests, one binary: the schema and its migrations, the API's answers to
//! bad input (and random bodies), access with a token, the estimates against the library
//! pipeline run on the same data, export, and a full database; export and import of
//! files (outputs never over the database, every bad row, conflicting reports); one value
//! rule for the station and the readers.

mod api;
mod auth;
mod common;
mod documented;
mod http;
mod migrate;
mod ops;
mod pipeline;
mod props;
mod rules;
