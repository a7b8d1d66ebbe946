//! Seed derivation: every random choice of a run (scenario sampling, source choice, pose jitter,
//! action noise, the simulator's own seed) comes from the run seed and the attempt's coordinates
//! alone, so results do not depend on thread count or on the order attempts finish in.

/// What a derived seed is for; each purpose gets an independent stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    Sampler = 1,
    Sim = 2,
    Source = 3,
    Jitter = 4,
    Noise = 5,
    Downsample = 6,
}

/// SplitMix64 finaliser: a bijective mix with full avalanche, so nearby inputs give unrelated
/// seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed for `stream` at (`scenario`, `try_index`) of the run seeded with `run_seed`.
pub fn derive(run_seed: u64, stream: Stream, scenario: u64, try_index: u64) -> u64 {
    let mut h = mix(run_seed);
    for v in [stream as u64, scenario, try_index] {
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
}
