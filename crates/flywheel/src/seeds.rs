//! Seed derivation for the flywheel's stages: every random choice comes from the run seed and the
//! stage's coordinates (stream, iteration or set, index), so a resumed run replays the same seeds.

/// What a derived seed is for; each purpose gets an independent stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    Augment = 11,
    Base = 12,
    Residual = 13,
    RolloutSim = 14,
    RolloutPolicy = 15,
    EvalSim = 16,
    EvalPolicy = 17,
}

/// SplitMix64 finaliser (the same mix as dexfly-augment's seeds).
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub fn derive(run_seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    let mut h = mix(run_seed);
    for v in [stream as u64, a, b] {
        h = mix(h ^ v);
    }
    h
}
