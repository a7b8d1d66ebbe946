//! `dexfly-server`: the HTTP API of the dataset service (DESIGN.md, "HTTP API contract") over the
//! store, plus the dashboard's static files. It never links the simulator or libtorch: anything
//! that simulates or trains is a job for `dexfly-worker`. The binary (`src/main.rs`) parses the
//! command line and serves `app::router`; the fuzz targets (`server/fuzz/`) drive the same router
//! in-process.

pub mod app;
mod auth;
pub mod callbacks;
mod datasets;
pub mod derive;
mod environments;
pub mod error;
mod exports;
mod extract;
mod failures;
mod files;
mod frames;
#[cfg(test)]
mod hostile_tests;
mod imports;
mod jobs;
pub mod live;
mod objects;
pub mod openapi;
mod replay;
mod seeds;
mod teleop;
#[cfg(any(test, feature = "test-support"))]
pub mod test_support;
pub mod tls;
mod untar;
