//! Workers with a working folder of their own (issue 23, step 2, the workers' half). With
//! `--store URL` a worker's `--data` folder is its own scratch space: before a job runs, the
//! runner downloads the files and folders the job reads ([`inputs`]) from the store into the
//! same relative paths under it; after the job succeeds, and before the transaction that
//! registers its artifacts, it uploads the folder the job wrote ([`outputs`]). An upload cut off
//! (the worker killed) registers nothing: the rows are written only after every file is in the
//! store. Without `--store` nothing is copied: `--data` is the server's folder, as before.
//!
//! The server still reads its own data folder, so for now the store must be that folder
//! ([`open_store`] refuses another kind); the server reading the store is the next step.

use anyhow::{Context, Result};
use dexfly_blobs::Blobs;
use dexfly_store::spec::{
    EvaluateOverrides, ExportOverrides, ImportOverrides, ReplayFailureOverrides,
    RetargetSeedOverrides,
};
use dexfly_store::{JobKind, JobPayload, Store};

use crate::jobs::JobCtx;

/// What a job reads from the store: single files and whole folders (key prefixes).
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Inputs {
    pub files: Vec<String>,
    pub prefixes: Vec<String>,
}

/// The first `n` segments of a relative path (`jobs/3/run/iter-1/rollout` → `jobs/3/run`).
fn head(rel: &str, n: usize) -> String {
    rel.split('/').take(n).collect::<Vec<_>>().join("/")
}

/// The files and folders `ctx`'s job reads that another job or the server wrote.
pub async fn inputs(ctx: &JobCtx, store: &Store) -> Result<Inputs> {
    let payload: JobPayload = serde_json::from_value(ctx.job.payload.clone())?;
    let ov = &payload.overrides;
    let mut i = Inputs::default();
    i.files.extend(ctx.seeds.iter().map(|s| s.path.clone()));
    i.files.extend(
        ctx.uploads
            .iter()
            .filter(|o| o.status == "ready")
            .filter_map(|o| o.prepared_path.clone()),
    );
    match ctx.job.kind {
        // `Worker::prepare` resolved the object and an export's files from the overrides.
        JobKind::PrepareObject => i
            .files
            .extend(ctx.object.iter().map(|o| o.mesh_path.clone())),
        JobKind::RetargetSeed => {
            let o = RetargetSeedOverrides::parse(ov).map_err(anyhow::Error::msg)?;
            i.files.push(o.recording);
        }
        JobKind::Import => {
            let o = ImportOverrides::parse(ov).map_err(anyhow::Error::msg)?;
            // `imports/<sha256>/…`: the whole unpacked upload.
            i.prefixes.push(head(&o.input, 2));
        }
        JobKind::Export => i
            .files
            .extend(ctx.dataset_files.iter().map(|(p, _)| p.clone())),
        JobKind::Evaluate => {
            let o = EvaluateOverrides::parse(ov).map_err(anyhow::Error::msg)?;
            i.prefixes.push(crate::flywheel::run_rel(o.run_job));
        }
        // A retried run resumes from the stages its earlier attempts published.
        JobKind::Flywheel | JobKind::Baseline => {
            i.prefixes.push(crate::flywheel::run_rel(ctx.job.id));
        }
        JobKind::ReplayFailure => {
            let o = ReplayFailureOverrides::parse(ov).map_err(anyhow::Error::msg)?;
            let f = store
                .failures()
                .get(o.failure_id)
                .await?
                .with_context(|| format!("failure {} does not exist", o.failure_id))?;
            // The producing job's folder: an A_EP output with its `.sources/`, or a run with its
            // `run.json` and policies.
            i.prefixes.push(head(&f.dir, 3));
        }
        JobKind::Augment | JobKind::ReplaySeed | JobKind::Teleop => {}
    }
    i.files.sort();
    i.files.dedup();
    i.prefixes.sort();
    i.prefixes.dedup();
    Ok(i)
}

/// The folder `ctx`'s job writes (relative to the data folder), uploaded whole when it succeeds.
pub fn outputs(ctx: &JobCtx) -> Result<Option<String>> {
    let payload: JobPayload = serde_json::from_value(ctx.job.payload.clone())?;
    Ok(match ctx.job.kind {
        JobKind::Augment
        | JobKind::Import
        | JobKind::ReplayFailure
        | JobKind::RetargetSeed
        | JobKind::Teleop => Some(ctx.out_rel()),
        JobKind::Flywheel | JobKind::Baseline => Some(crate::flywheel::run_rel(ctx.job.id)),
        JobKind::Export => Some(
            ExportOverrides::parse(&payload.overrides)
                .map_err(anyhow::Error::msg)?
                .rel_dir(),
        ),
        JobKind::PrepareObject => ctx
            .object
            .as_ref()
            .map(|o| format!("objects/{}/v{}", o.id, o.version)),
        JobKind::Evaluate | JobKind::ReplaySeed => None,
    })
}

/// Downloads `inputs` into `ctx.data_dir`, skipping files already there with the store's size.
pub async fn download(blobs: &Blobs, ctx: &JobCtx, inputs: &Inputs) -> Result<()> {
    for key in &inputs.files {
        let local = ctx.data_dir.join(key);
        let meta = blobs
            .head(key)
            .await?
            .with_context(|| format!("the job's input {key} is not in the store"))?;
        let have = std::fs::metadata(&local).map(|m| m.len()).ok();
        if have != Some(meta.size) {
            blobs.download(key, &local).await?;
        }
    }
    for prefix in &inputs.prefixes {
        blobs
            .download_prefix(prefix, &ctx.data_dir.join(prefix))
            .await?;
    }
    Ok(())
}

/// Uploads the job's output folder, if it wrote one; returns how many files.
pub async fn upload(blobs: &Blobs, ctx: &JobCtx, out: Option<&str>) -> Result<usize> {
    let Some(rel) = out else { return Ok(0) };
    let dir = ctx.data_dir.join(rel);
    if !dir.is_dir() {
        return Ok(0);
    }
    // The server streams an export as soon as its folder exists (no row names it), so in a
    // folder store an export appears whole: uploaded under a hidden name beside it (which a
    // dataset's delete removes with its exports), then renamed. Every other output is read only
    // once the finishing transaction names it.
    if let (Some(name), Some(root)) = (rel.strip_prefix("exports/"), blobs.local_path(rel)) {
        let staged_rel = format!("exports/.{name}.upload-{}-{}", ctx.job.id, ctx.job.attempts);
        let n = blobs.upload_dir(&dir, &staged_rel).await?.len();
        let staged = blobs
            .local_path(&staged_rel)
            .context("a folder store has a path for every key")?;
        if root.exists() {
            // Another worker published the same export meanwhile: the same bytes (exports are
            // deterministic); keep the one being served.
            std::fs::remove_dir_all(&staged)
                .with_context(|| format!("removing {}", staged.display()))?;
        } else {
            std::fs::rename(&staged, &root)
                .with_context(|| format!("publishing {}", root.display()))?;
        }
        return Ok(n);
    }
    Ok(blobs.upload_dir(&dir, rel).await?.len())
}

/// The store `--store` names, refused unless it is a folder: the server serves artifacts from
/// its data folder until it reads the store itself (issue 23), so a worker storing them
/// anywhere else would register files the server cannot find.
pub fn open_store(url: &str) -> Result<Blobs> {
    let blobs = Blobs::open(url).with_context(|| format!("opening the object store {url}"))?;
    match blobs.backing() {
        dexfly_blobs::Backing::Folder(_) => Ok(blobs),
        _ => anyhow::bail!(
            "--store {url}: the server reads artifacts from its data folder (reading them from an \
             object store is not built yet), so give that folder, as this host mounts it"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_folder_is_taken_as_the_store_for_now() {
        let dir = std::env::temp_dir().join(format!("dexfly-staging-{}", std::process::id()));
        assert!(open_store(dir.to_str().unwrap()).is_ok());
        for url in [
            "memory://",
            "s3://bucket/prefix?endpoint=http://127.0.0.1:9&region=x",
        ] {
            let err = format!("{:#}", open_store(url).unwrap_err());
            assert!(err.contains(url) && err.contains("data folder"), "{err}");
        }
        assert!(open_store("ftp://nowhere").is_err());
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn the_first_segments_of_a_key() {
        assert_eq!(head("jobs/3/run/iter-1/rollout", 3), "jobs/3/run");
        assert_eq!(head("imports/ab12/dataset.hdf5", 2), "imports/ab12");
        assert_eq!(head("jobs", 3), "jobs");
    }
}
