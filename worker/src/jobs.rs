//! Which code runs which job kind: one `match`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Result;
use dexfly_store::{
    DatasetArtifacts, Job, JobKind, ObjectPrepared, Progress, Seed, SeedMade, SeedReplay,
    UserObject,
};
use tokio::sync::watch;

/// What a job runs with (all resolved before the blocking part starts).
#[derive(Debug)]
pub struct JobCtx {
    pub job: Job,
    pub seeds: Vec<Seed>,
    /// The uploaded object (prepare_object jobs; `None` for the other kinds).
    pub object: Option<UserObject>,
    /// Every uploaded object, whatever its status (augment jobs; empty for the other kinds).
    pub uploads: Vec<UserObject>,
    pub data_dir: PathBuf,
    /// The stored dataset's trajectory files, relative to `data_dir`, with their rows' names
    /// (export jobs; empty for the other kinds).
    pub dataset_files: Vec<(String, String)>,
    /// Simulation threads (0 = every core).
    pub threads: usize,
    pub progress: watch::Sender<Option<Progress>>,
    /// Set by the runner when the job is canceled or its lease is lost; the stages poll it.
    pub cancel: Arc<AtomicBool>,
}

impl JobCtx {
    /// This attempt's output directory, relative to the data directory. Each claim gets a fresh
    /// one, so a retried job never mixes files with a dead attempt.
    pub fn out_rel(&self) -> String {
        format!("jobs/{}/attempt-{}", self.job.id, self.job.attempts)
    }

    pub fn report(&self, p: Progress) {
        let hold = crate::fault::is_hold_point(&p).then(|| p.clone());
        self.progress.send_replace(Some(p));
        if let Some(p) = hold {
            crate::fault::hold(&p);
        }
    }
}

/// What a finished job hands to the store, registered in the transaction that ends the job.
#[derive(Debug, Default)]
pub struct JobOutput {
    pub result: serde_json::Value,
    pub dataset: Option<DatasetArtifacts>,
    pub seed_replay: Option<SeedReplay>,
    pub object_prepared: Option<ObjectPrepared>,
    /// The seed a `retarget_seed` job made.
    pub seed_made: Option<SeedMade>,
    /// The job's failed attempts and rollouts (`crate::failures`).
    pub failures: Vec<dexfly_store::NewFailure>,
    /// A `replay_failure` job's trajectory: (failure id, file relative to the data dir).
    pub failure_file: Option<(i64, String)>,
}

/// Runs a claimed job to the end (blocking: call from a blocking thread).
pub fn run(ctx: &JobCtx) -> Result<JobOutput> {
    match ctx.job.kind {
        JobKind::Augment => crate::augment::run(ctx),
        JobKind::ReplaySeed => crate::replay::run(ctx),
        JobKind::Flywheel => crate::flywheel::run_flywheel(ctx),
        JobKind::Baseline => crate::flywheel::run_baseline(ctx),
        JobKind::Evaluate => crate::flywheel::run_evaluate(ctx),
        JobKind::Export => crate::export::run(ctx),
        JobKind::PrepareObject => crate::objects::run(ctx),
        JobKind::RetargetSeed => crate::teleop::run(ctx),
        // Claimed only by the live lane (`crate::live`), which runs it in real time.
        JobKind::Teleop => anyhow::bail!("teleop jobs run in a worker's live lane"),
        JobKind::ReplayFailure => crate::failures::run(ctx),
        JobKind::Import => crate::import::run(ctx),
    }
}
