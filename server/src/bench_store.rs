//! `dexfly-server bench-store --store URL`: upload and download MB/s of one large artifact
//! through the object store (`dexfly-blobs`: multipart parts of 8 MiB, streamed download to a
//! file) and ranged reads per second, for BENCHMARKS.md. Writes under `bench/` and removes it.

use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use dexfly_blobs::Blobs;
use serde_json::json;

#[derive(Args, Debug)]
pub struct StoreBenchArgs {
    /// The store: a folder, file:///PATH, s3://BUCKET[/PREFIX][?endpoint=URL&region=R].
    #[arg(long)]
    store: String,
    /// Size of the artifact, MiB.
    #[arg(long, default_value_t = 256)]
    mib: usize,
    /// Ranged reads of 1 MiB at spread offsets.
    #[arg(long, default_value_t = 64)]
    ranges: usize,
    /// Print one JSON object (the figures) as the last stdout line.
    #[arg(long)]
    json: bool,
}

pub async fn run(a: StoreBenchArgs) -> Result<()> {
    if a.mib == 0 {
        bail!("--mib must be at least 1");
    }
    let blobs = Blobs::open(&a.store)?;
    let dir = tempfile::tempdir().context("a temp directory")?;
    let src = dir.path().join("artifact.bin");
    let bytes = a.mib << 20;
    // Incompressible, deterministic content.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let data: Vec<u8> = (0..bytes)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    std::fs::write(&src, &data).context("writing the artifact")?;
    let key = format!("bench/{}/artifact.bin", std::process::id());
    let mb = bytes as f64 / 1e6;

    let t = Instant::now();
    blobs.put_file(&key, &src).await?;
    let up_s = t.elapsed().as_secs_f64();

    let back = dir.path().join("back.bin");
    let t = Instant::now();
    blobs.download(&key, &back).await?;
    let down_s = t.elapsed().as_secs_f64();
    if std::fs::read(&back)? != data {
        bail!("the downloaded artifact differs from the uploaded one");
    }

    let t = Instant::now();
    let span = (bytes - (1 << 20)).max(1) as u64;
    for i in 0..a.ranges {
        let start = (i as u64 * 7919 * 4096) % span;
        let got = blobs.get_range(&key, start..start + (1 << 20)).await?;
        if got.as_ref() != &data[start as usize..start as usize + (1 << 20)] {
            bail!("ranged read at {start} differs");
        }
    }
    let range_s = t.elapsed().as_secs_f64();
    blobs.delete_prefix("bench").await?;

    let figures = json!({
        "store": a.store,
        "mib": a.mib,
        "upload_mb_per_s": mb / up_s,
        "download_mb_per_s": mb / down_s,
        "ranged_reads_per_s": a.ranges as f64 / range_s,
        "upload_s": up_s,
        "download_s": down_s,
    });
    if a.json {
        println!("{figures}");
    } else {
        println!(
            "{}: {} MiB up {:.0} MB/s, down {:.0} MB/s, {:.0} ranged 1 MiB reads/s",
            a.store,
            a.mib,
            mb / up_s,
            mb / down_s,
            a.ranges as f64 / range_s
        );
    }
    Ok(())
}
