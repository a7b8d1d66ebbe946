//! The artifact store on a folder, in memory and (with `DEXFLY_TEST_S3`, an S3-compatible
//! server's endpoint such as `scripts/s3.sh` starts) on S3: what is put is what comes back, whole,
//! by range and as folders; bad keys and URLs are refused; an upload cut off leaves nothing.

use std::path::Path;

use dexfly_blobs::{Blobs, BlobsError, PART_BYTES};

/// Deterministic bytes, different at every offset of a part.
fn pattern(n: usize, salt: u8) -> Vec<u8> {
    (0..n)
        .map(|i| ((i as u64).wrapping_mul(2654435761) >> 7) as u8 ^ salt)
        .collect()
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// The stores under test: a folder, memory, and S3 when an endpoint is given (a bucket per run).
async fn stores(dir: &Path) -> Vec<(String, Blobs)> {
    let mut out = vec![
        (
            "folder".to_string(),
            Blobs::open(dir.join("store").to_str().unwrap()).unwrap(),
        ),
        ("memory".to_string(), Blobs::open("memory://").unwrap()),
    ];
    match std::env::var("DEXFLY_TEST_S3") {
        Ok(endpoint) if !endpoint.is_empty() => {
            let bucket =
                std::env::var("DEXFLY_TEST_S3_BUCKET").unwrap_or_else(|_| "dexfly-test".into());
            let prefix = format!(
                "run-{}-{}",
                std::process::id(),
                dir.file_name().unwrap().to_string_lossy()
            );
            let url = format!("s3://{bucket}/{prefix}?endpoint={endpoint}&region=us-east-1");
            out.push(("s3".to_string(), Blobs::open(&url).unwrap()));
        }
        _ if std::env::var_os("CI").is_some() => {
            panic!("DEXFLY_TEST_S3 is not set under CI: scripts/test.sh starts an S3 server")
        }
        _ => eprintln!("S3 not tested: DEXFLY_TEST_S3 is not set"),
    }
    out
}

#[tokio::test]
async fn what_is_put_comes_back_whole_by_range_and_listed() {
    let tmp = tempfile::tempdir().unwrap();
    let small = pattern(1000, 1);
    // Three parts and a short tail: the multipart path.
    let large = pattern(2 * PART_BYTES + 12345, 2);
    write(&tmp.path().join("src/small.bin"), &small);
    write(&tmp.path().join("src/large.bin"), &large);
    for (name, blobs) in stores(tmp.path()).await {
        let m = blobs
            .put_file(
                "jobs/1/attempt-1/trajectories/a.mcap",
                &tmp.path().join("src/small.bin"),
            )
            .await
            .unwrap();
        assert_eq!(m.size, 1000, "{name}");
        let m = blobs
            .put_file(
                "jobs/1/attempt-1/iter-1/base/model",
                &tmp.path().join("src/large.bin"),
            )
            .await
            .unwrap();
        assert_eq!(m.size as usize, large.len(), "{name}");
        assert_eq!(
            blobs
                .get("jobs/1/attempt-1/iter-1/base/model")
                .await
                .unwrap()
                .as_ref(),
            &large[..],
            "{name}: the multipart upload reads back whole"
        );
        let r = PART_BYTES as u64 - 10..PART_BYTES as u64 + 10;
        assert_eq!(
            blobs
                .get_range("jobs/1/attempt-1/iter-1/base/model", r.clone())
                .await
                .unwrap()
                .as_ref(),
            &large[r.start as usize..r.end as usize],
            "{name}: a range across a part boundary"
        );
        let keys: Vec<_> = blobs
            .list("jobs/1")
            .await
            .unwrap()
            .into_iter()
            .map(|m| m.key)
            .collect();
        assert_eq!(
            keys,
            [
                "jobs/1/attempt-1/iter-1/base/model",
                "jobs/1/attempt-1/trajectories/a.mcap"
            ],
            "{name}"
        );
        assert!(
            blobs.head("jobs/2/nothing").await.unwrap().is_none(),
            "{name}"
        );
        assert!(
            matches!(blobs.get("jobs/2/nothing").await, Err(BlobsError::NotFound(k)) if k == "jobs/2/nothing"),
            "{name}"
        );
        let out = tmp.path().join(format!("down-{name}/model"));
        blobs
            .download("jobs/1/attempt-1/iter-1/base/model", &out)
            .await
            .unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), large, "{name}");
        assert_eq!(blobs.delete_prefix("jobs/1").await.unwrap(), 2, "{name}");
        assert!(blobs.list("jobs/1").await.unwrap().is_empty(), "{name}");
        blobs.delete("jobs/1/gone").await.unwrap();
    }
}

#[tokio::test]
async fn a_folder_with_hidden_entries_goes_up_and_comes_down_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("run");
    let files = [
        ("manifest.json", pattern(300, 3)),
        ("trajectories/0a.mcap", pattern(5000, 4)),
        ("trajectories/0b.mcap", pattern(7000, 5)),
        (".sources/seed.mcap", pattern(4000, 6)),
        (".failed/1-0.mcap", pattern(100, 7)),
        ("iter-1/stages/iter-1-train_base.json", pattern(50, 8)),
    ];
    for (rel, bytes) in &files {
        write(&src.join(rel), bytes);
    }
    for (name, blobs) in stores(tmp.path()).await {
        let keys = blobs.upload_dir(&src, "jobs/7/run").await.unwrap();
        let mut want: Vec<String> = files
            .iter()
            .map(|(r, _)| format!("jobs/7/run/{r}"))
            .collect();
        want.sort();
        assert_eq!(
            keys, want,
            "{name}: every file, hidden ones too, in key order"
        );
        let back = tmp.path().join(format!("back-{name}"));
        assert_eq!(
            blobs.download_prefix("jobs/7/run", &back).await.unwrap(),
            files.len()
        );
        for (rel, bytes) in &files {
            assert_eq!(
                &std::fs::read(back.join(rel)).unwrap(),
                bytes,
                "{name}: {rel}"
            );
        }
    }
}

#[tokio::test]
async fn an_upload_cut_off_leaves_nothing_under_its_key() {
    let tmp = tempfile::tempdir().unwrap();
    let big = tmp.path().join("big.bin");
    write(&big, &pattern(6 * PART_BYTES, 9));
    for (name, blobs) in stores(tmp.path()).await {
        // Dropped after its first parts went out: the worker killed mid-upload.
        let cut = tokio::time::timeout(
            std::time::Duration::from_millis(20),
            blobs.put_file("jobs/9/attempt-1/iter-1/base/ckpt", &big),
        )
        .await;
        assert!(cut.is_err(), "{name}: the upload was cut off");
        assert!(
            blobs
                .head("jobs/9/attempt-1/iter-1/base/ckpt")
                .await
                .unwrap()
                .is_none(),
            "{name}: no object under the key"
        );
        assert!(
            blobs.list("jobs/9").await.unwrap().is_empty(),
            "{name}: nothing listed"
        );
        // The same upload again completes.
        let m = blobs
            .put_file("jobs/9/attempt-1/iter-1/base/ckpt", &big)
            .await
            .unwrap();
        assert_eq!(m.size, 6 * PART_BYTES as u64, "{name}");
    }
}

#[tokio::test]
async fn bad_keys_and_urls_are_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let blobs = Blobs::open(tmp.path().to_str().unwrap()).unwrap();
    for key in ["../etc/passwd", "/abs", "a//b", "a/./b", "a/../b", "a\\b"] {
        let err = blobs.head(key).await.unwrap_err();
        assert!(
            matches!(&err, BlobsError::Key(k) if k == key),
            "{key}: {err}"
        );
    }
    for url in ["ftp://host/x", "s3://", "s3://bucket?colour=blue", ""] {
        let err = Blobs::open(url).unwrap_err();
        assert!(err.to_string().contains(url), "{url}: {err}");
    }
    let folder = Blobs::open(&format!("file://{}", tmp.path().display())).unwrap();
    assert_eq!(
        folder.local_path("jobs/1/a.mcap"),
        Some(tmp.path().canonicalize().unwrap().join("jobs/1/a.mcap"))
    );
}
