//! Seed derivation for the flywheel's stages: every random choice comes from the run seed and the
//! stage's coordinates (stream, iteration or set, index), so a resumed run replays the same seeds.
//! The streams are registered with every other crate's in `dexfly_infra::seeds`.

pub use dexfly_infra::seeds::{Stream, derive};
