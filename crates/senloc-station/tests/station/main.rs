//! The station's tests, one binary: the schema and its migrations, the API's answers to
//! bad input (and random bodies), access with a token, the estimates against the library
//! pipeline run on the same data, export, and a full database; export and import of
//! files (outputs never over the database, every bad row, conflicting reports); one value
//! rule for the station and the readers; stalled and slow clients, the stop's deadline,
//! one station per database and the token's rules (network.rs); every answer received held
//! to the OpenAPI document, and the document to OpenAPI 3.1 (openapi.rs). The answers of the API
//! (status codes, JSON errors, access, the OpenAPI document, random bodies) go through
//! the router in memory (tower's `oneshot`, `common::in_memory`); the estimates against
//! the pipeline, the event stream, the migrated database's start and the network's
//! rules go through a real socket, as a client meets them.

mod api;
mod auth;
mod common;
mod documented;
mod http;
mod migrate;
mod network;
mod openapi;
mod ops;
mod paths;
mod pipeline;
mod props;
mod refine;
mod rules;
