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

/// Found by CI (proptest case in proptest-regressions/mutation.txt): one byte of an inner
/// record length in an uncompressed chunk made mcap's reader overrun the chunk and panic on a
/// u64 subtraction. Every byte of each chunk's records length and of its first inner record
/// header in the uncompressed file is set to a few values here: none may panic, and the overruns must get
/// their own typed error.
#[test]
fn inner_record_length_edits_are_an_error_not_a_panic() {
    use dexfly_dataset::DatasetError;
    let raw = &inputs()[1];
    let u64_at = |at: usize| u64::from_le_bytes(raw[at..at + 8].try_into().unwrap()) as usize;
    // Top-level records after the 8-byte magic: opcode u8, length u64, body.
    let mut inner_starts = Vec::new();
    let mut at = 8;
    while at + 9 <= raw.len() {
        let (opcode, len) = (raw[at], u64_at(at + 1));
        let body = at + 9;
        if opcode == 0x06 {
            // Chunk: start, end, uncompressed size (u64 each), crc u32, compression string,
            // records length u64, then the records.
            let clen = u32::from_le_bytes(raw[body + 28..body + 32].try_into().unwrap()) as usize;
            inner_starts.push(body + 32 + clen + 8);
        }
        if opcode == 0x02 || len > raw.len() {
            break; // the footer (or garbage): the data section is done
        }
        at = body + len;
    }
    assert!(
        !inner_starts.is_empty(),
        "the uncompressed file has no chunk"
    );
    let mut overruns = 0;
    for start in inner_starts {
        for i in start - 8..start + 9 {
            for b in [0x05u8, 0x40, 0xff] {
                let mut bytes = raw.clone();
                bytes[i] = b;
                if matches!(read_bytes(&bytes), Err(DatasetError::ChunkOverrun)) {
                    overruns += 1;
                }
            }
        }
    }
    assert!(
        overruns > 0,
        "no edit overran a chunk: the regression is not exercised"
    );
}
