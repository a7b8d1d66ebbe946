//! Seed derivation: every random choice of a run (scenario sampling, source choice, pose jitter,
//! action noise, the simulator's own seed) comes from the run seed and the attempt's coordinates
//! (scenario, try) alone, so results do not depend on thread count or on the order attempts
//! finish in. The streams are registered with every other crate's in `dexfly_infra::seeds`.

pub use dexfly_infra::seeds::{Stream, derive};
