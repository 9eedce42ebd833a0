//! The station's tests, one binary: the schema and its migrations, the API's answers to
//! bad input (and random bodies), access with a token, the estimates against the library
//! pipeline run on the same data, export, and a full database.

mod api;
mod auth;
mod common;
mod documented;
mod http;
mod migrate;
mod pipeline;
mod props;
