//! `dexfly-worker` as a library: the job loop's step ([`runner::Worker::step`]) and the code each
//! job kind runs. The binary (`src/main.rs`) only parses the command line and loops over `step`;
//! the end-to-end helper in `tests/e2e` drives the same `Worker` in-process.

mod augment;
mod export;
mod failures;
mod fault;
mod flywheel;
mod import;
pub mod jobs;
pub mod live;
mod objects;
mod replay;
mod rows;
pub mod runner;
pub mod staging;
mod teleop;

pub use live::LiveLane;
pub use runner::{Outcome, Worker};
