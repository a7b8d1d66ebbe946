//! Schema snapshots: the channel/schema table of a written file (with a hash of each embedded
//! schema, so a foxglove upgrade that changes a descriptor shows up) and a sample of the metadata
//! JSON. A format change is a visible diff in tests/snapshots/ (the step `.proto` is no snapshot:
//! `src/step.proto` is itself the text the descriptor is checked against).
//! Regenerate with `UPDATE_SNAPSHOTS=1 cargo test -p dexfly-dataset --test integration snapshot`.

use std::path::PathBuf;

use dexfly_dataset::META_RECORD_NAME;
use sha2::{Digest, Sha256};

use crate::common::{good_bytes, good_trajectory};

fn check_snapshot(name: &str, actual: &str) {
    let path =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"))
            .join("tests/snapshots")
            .join(name);
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (run with UPDATE_SNAPSHOTS=1)", path.display()));
    assert!(
        expected == actual,
        "{name} changed: if intended, bump FORMAT_VERSION where needed and rerun with \
         UPDATE_SNAPSHOTS=1.\n--- expected\n{expected}\n--- actual\n{actual}"
    );
}

#[test]
fn channel_table_snapshot() {
    let bytes = good_bytes();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut out = String::from(
        "# topic | message encoding | schema (encoding) | schema sha256 | channel metadata keys\n",
    );
    let mut channels: Vec<_> = summary.channels.values().collect();
    channels.sort_by(|a, b| a.topic.cmp(&b.topic));
    for c in channels {
        let s = c.schema.as_ref().unwrap();
        let keys: Vec<_> = c.metadata.keys().map(String::as_str).collect();
        let keys = if keys.is_empty() {
            "-".to_owned()
        } else {
            keys.join(",")
        };
        out.push_str(&format!(
            "{} | {} | {} ({}) | {} | {}\n",
            c.topic,
            c.message_encoding,
            s.name,
            s.encoding,
            hex::encode(Sha256::digest(&s.data)),
            keys
        ));
    }
    for i in &summary.metadata_indexes {
        let m = mcap::read::metadata(&bytes, i).unwrap();
        assert_eq!(m.name, META_RECORD_NAME);
        let keys: Vec<_> = m.metadata.keys().map(String::as_str).collect();
        out.push_str(&format!("metadata {} | {}\n", m.name, keys.join(",")));
    }
    check_snapshot("channels.txt", &out);
}

#[test]
fn meta_json_snapshot() {
    let meta = serde_json::to_string_pretty(&good_trajectory().meta).unwrap();
    check_snapshot("meta.json", &format!("{meta}\n"));
}
