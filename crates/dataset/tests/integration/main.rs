//! The crate's one integration test binary (one link step): round trips for every task, a corpus
//! of malformed files with the error each must get, byte-mutation robustness and schema snapshots.

mod common;
mod malformed;
mod mutation;
mod roundtrip;
mod snapshot;
