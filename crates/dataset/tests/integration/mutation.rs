//! Random byte mutations never panic the reader (a cheap, always-on cousin of the fuzz target).
//! Both a normal file and an uncompressed, CRC-free one are mutated, so mutations also reach the
//! record parsers, the protobuf decoder and the validators instead of stopping at a CRC.

use std::sync::OnceLock;

use dexfly_dataset::read_bytes;
use proptest::prelude::*;

use crate::common::{BuildOpts, Parts, good_bytes};

fn inputs() -> &'static [Vec<u8>; 2] {
    static INPUTS: OnceLock<[Vec<u8>; 2]> = OnceLock::new();
    INPUTS.get_or_init(|| {
        let raw = Parts::good().build_with(BuildOpts {
            compressed: false,
            ..Default::default()
        });
        [good_bytes(), raw]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, ..ProptestConfig::default() })]

    #[test]
    fn byte_mutations_never_panic(
        which in 0usize..2,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let mut bytes = inputs()[which].clone();
        for (at, b) in edits {
            let i = at.index(bytes.len());
            bytes[i] = b;
        }
        if let Some(c) = cut {
            bytes.truncate(c.index(bytes.len()));
        }
        // Ok or a typed error, both fine; a panic fails the test.
        let _ = read_bytes(&bytes);
    }

    #[test]
    fn length_field_mutations_never_panic(
        which in 0usize..2,
        at in any::<prop::sample::Index>(),
        v in any::<u64>(),
    ) {
        // Overwrite 8 bytes with an arbitrary u64: hits record lengths, offsets and counts.
        let mut bytes = inputs()[which].clone();
        let i = at.index(bytes.len() - 8);
        bytes[i..i + 8].copy_from_slice(&v.to_le_bytes());
        let _ = read_bytes(&bytes);
    }
}

/// Seeds for the fuzz target (crates/dataset/fuzz): small files of every task, compressed and
/// not. `cargo test -p dexfly-dataset --test integration write_fuzz_seeds -- --ignored`
#[test]
#[ignore = "writes the fuzz seed corpus; run on demand"]
fn write_fuzz_seeds() {
    use dexfly_core::Task;
    use dexfly_dataset::{synthetic_trajectory, write_bytes};
    let dir = std::path::Path::new(
        &std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"),
    )
    .join("fuzz/corpus/read_trajectory");
    std::fs::create_dir_all(&dir).unwrap();
    for task in Task::ALL {
        let mut traj = synthetic_trajectory(task, 2);
        // Fewer frames and shapes keep seeds small, so the fuzzer runs faster.
        traj.meta.scene.truncate(3);
        let bytes = write_bytes(&traj).unwrap();
        std::fs::write(dir.join(format!("{task}-zstd.mcap")), &bytes).unwrap();
        let raw = Parts::from_bytes(&bytes).build_with(BuildOpts {
            compressed: false,
            ..Default::default()
        });
        std::fs::write(dir.join(format!("{task}-raw.mcap")), raw).unwrap();
    }
}
