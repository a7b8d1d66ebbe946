//! Seed derivation: every random choice of a run (scenario sampling, source choice, pose jitter,
//! action noise, the simulator's own seeds, policy sampling, training) comes from the run seed
//! and the choice's coordinates alone, so results do not depend on thread count, on the order
//! work finishes in, or on whether a run was resumed.
//!
//! One registry of streams for every crate: each purpose has its own discriminant, so two
//! purposes can never draw the same seed sequence by accident (a test checks they are distinct).

/// What a derived seed is for; each purpose gets an independent stream. The discriminants are
/// part of every recorded result: never renumber one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, strum::EnumIter)]
#[repr(u64)]
pub enum Stream {
    // A_EP (dexfly-augment), coordinates (scenario, try).
    /// Scenario sampling.
    Sampler = 1,
    /// The simulator of an attempt.
    Sim = 2,
    /// Which source demo an attempt edits.
    Source = 3,
    /// Object pose jitter.
    Jitter = 4,
    /// Action noise.
    Noise = 5,
    /// Downsampling the kept trajectories to the target.
    Downsample = 6,
    // The flywheel's stages (dexfly-flywheel), coordinates (iteration or set, index).
    /// The seed of an A_EP stage.
    Augment = 11,
    /// Base policy training.
    Base = 12,
    /// Residual policy training.
    Residual = 13,
    /// The simulator of a rollout episode.
    RolloutSim = 14,
    /// The policy sampling of a rollout episode.
    RolloutPolicy = 15,
    /// The simulator of an evaluation episode.
    EvalSim = 16,
    /// The policy sampling of an evaluation episode.
    EvalPolicy = 17,
    /// The physical perturbation (object start pose, friction, mass) of an evaluation episode.
    EvalPerturb = 18,
    // The renderer (dexfly-render), coordinates (environment, camera).
    /// A camera's pose jitter in one environment.
    CameraJitter = 21,
}

/// SplitMix64 finaliser: a bijective mix with full avalanche, so nearby inputs give unrelated
/// seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed for `stream` at coordinates (`a`, `b`) of the run seeded with `run_seed`.
pub fn derive(run_seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    let mut h = mix(run_seed);
    for v in [stream as u64, a, b] {
        h = mix(h ^ v);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ_by_every_coordinate() {
        let base = derive(7, Stream::Sim, 3, 1);
        assert_eq!(base, derive(7, Stream::Sim, 3, 1));
        for other in [
            derive(8, Stream::Sim, 3, 1),
            derive(7, Stream::Noise, 3, 1),
            derive(7, Stream::Sim, 4, 1),
            derive(7, Stream::Sim, 3, 2),
            derive(7, Stream::Sim, 1, 3),
        ] {
            assert_ne!(base, other);
        }
    }

    #[test]
    fn streams_are_distinct() {
        use strum::IntoEnumIterator;
        let mut ids: Vec<u64> = Stream::iter().map(|s| s as u64).collect();
        let n = ids.len();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), n);
    }

    /// The derivation is part of every recorded result: pin one value.
    #[test]
    fn derivation_is_pinned() {
        // Computed independently (Python, 64-bit wrapping arithmetic).
        assert_eq!(derive(0, Stream::Sampler, 0, 0), 0xd1c0_2706_8798_4b37);
        assert_eq!(derive(1, Stream::EvalSim, 2, 3), 0x67d7_d3fd_a3ac_92fe);
        assert_eq!(derive(1, Stream::EvalPerturb, 2, 3), 0xdcea_dd8b_f7e1_9594);
    }
}
