//! One step of the worker loop: reap expired leases, claim a job, run it on a blocking thread
//! while this task heartbeats and persists progress, then finish it (registering its artifacts
//! in the finishing transaction). The step's outcome is an enum, so the loop stays dumb.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result};
use dexfly_store::{
    Claimed, ExportOverrides, Finish, Heartbeat, Job, JobKind, JobPayload, Store, now_ms,
    spec::PrepareObjectOverrides,
};
use tokio::sync::watch;

use crate::jobs::{self, JobCtx, JobOutput};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// A job was claimed and ended (in whatever status).
    Completed,
    EmptyQueue,
}

#[derive(Debug, Clone)]
pub struct Worker {
    pub store: Store,
    pub id: String,
    pub data_dir: PathBuf,
    pub lease_ms: i64,
    pub heartbeat: Duration,
    pub threads: usize,
    /// The object store artifacts live in when this worker shares no disk with the server
    /// (`--store`): inputs come down into `data_dir` before a job, outputs go up before its
    /// finish (`crate::staging`). `None`: `data_dir` is the store.
    pub blobs: Option<dexfly_blobs::Blobs>,
}

enum End {
    Done(Box<Result<JobOutput>>),
    Cancel,
    Lost,
}

impl Worker {
    pub async fn step(&self) -> Result<Outcome> {
        let jobs = self.store.jobs();
        for j in jobs.reap_expired(now_ms()).await? {
            tracing::warn!(job = j.id, status = %j.status, "lease expired");
        }
        let job = match jobs.claim(&self.id, now_ms(), self.lease_ms).await? {
            Claimed::EmptyQueue => return Ok(Outcome::EmptyQueue),
            Claimed::Job(j) => *j,
        };
        tracing::info!(job = job.id, kind = %job.kind, attempt = job.attempts, "claimed");
        let (id, kind) = (job.id, job.kind);
        let ctx = match self.prepare(job).await {
            Ok(ctx) => ctx,
            Err(e) => {
                self.finish(
                    id,
                    Finish::Failed {
                        error: format!("{e:#}"),
                    },
                )
                .await?;
                return Ok(Outcome::Completed);
            }
        };
        // With a store: the job's inputs fetched, and the folder it will write (to store).
        let out_rel = match &self.blobs {
            None => None,
            Some(blobs) => {
                let staged = async {
                    let inputs = crate::staging::inputs(&ctx, &self.store).await?;
                    crate::staging::download(blobs, &ctx, &inputs).await?;
                    crate::staging::outputs(&ctx)
                }
                .await;
                match staged {
                    Ok(out) => out,
                    Err(e) => {
                        let error = format!("fetching the job's inputs from the store: {e:#}");
                        self.finish(id, Finish::Failed { error }).await?;
                        return Ok(Outcome::Completed);
                    }
                }
            }
        };
        let ctx = Arc::new(ctx);
        let mut progress = ctx.progress.subscribe();
        let cancel = ctx.cancel.clone();
        let run_ctx = ctx.clone();
        let mut work = tokio::task::spawn_blocking(move || jobs::run(&run_ctx));
        let mut beat = tokio::time::interval(self.heartbeat);
        beat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let end = loop {
            tokio::select! {
                r = &mut work => break End::Done(Box::new(r.unwrap_or_else(|e| Err(anyhow::anyhow!("the job thread panicked: {e}"))))),
                _ = beat.tick() => match jobs.heartbeat(id, &self.id, now_ms(), self.lease_ms).await {
                    Ok(Heartbeat::Alive) => {}
                    Ok(Heartbeat::CancelRequested) => break End::Cancel,
                    Ok(Heartbeat::Lost) => break End::Lost,
                    // The lease has slack for a few missed beats.
                    Err(e) => tracing::warn!(job = id, error = %e, "heartbeat failed"),
                },
                Ok(()) = progress.changed() => {
                    let p = progress.borrow_and_update().clone();
                    if let Some(p) = p {
                        match jobs.progress(id, &self.id, now_ms(), &p).await {
                            Ok(true) => {}
                            Ok(false) => break End::Lost,
                            Err(e) => tracing::warn!(job = id, error = %e, "progress update failed"),
                        }
                    }
                }
            }
        };
        match end {
            End::Done(r) => match *r {
                Ok(out) => {
                    // Every file in the store before a row names it: an upload cut off leaves
                    // the job to its lease, with nothing registered.
                    if let Some(blobs) = &self.blobs
                        && let Err(e) =
                            crate::staging::upload(blobs, &ctx, out_rel.as_deref()).await
                    {
                        let error = format!("storing the job's outputs: {e:#}");
                        self.finish(id, Finish::Failed { error }).await?;
                        return Ok(Outcome::Completed);
                    }
                    let finish = Finish::Succeeded {
                        result: out.result,
                        dataset: out.dataset.map(Box::new),
                        seed_replay: out.seed_replay,
                        object_prepared: out.object_prepared,
                        seed_made: out.seed_made.map(Box::new),
                        failures: out.failures,
                        failure_file: out.failure_file,
                    };
                    self.finish(id, finish).await?;
                }
                Err(e) => {
                    tracing::warn!(job = id, %kind, error = %format!("{e:#}"), "job failed");
                    self.finish(
                        id,
                        Finish::Failed {
                            error: format!("{e:#}"),
                        },
                    )
                    .await?;
                }
            },
            End::Cancel => {
                // The stages poll the flag between attempts, episodes and stages. The job ends
                // now (no heartbeats while we wait); then wait for the thread so this worker
                // does not start a second job on busy cores.
                cancel.store(true, Ordering::Relaxed);
                self.finish(id, Finish::Canceled).await?;
                tracing::info!(job = id, "canceled; waiting for its computation to stop");
                let _ = work.await;
            }
            End::Lost => {
                cancel.store(true, Ordering::Relaxed);
                tracing::warn!(job = id, "lease lost; abandoning the job's results");
                let _ = work.await;
            }
        }
        Ok(Outcome::Completed)
    }

    pub(crate) async fn prepare(&self, job: Job) -> Result<JobCtx> {
        let payload: JobPayload =
            serde_json::from_value(job.payload.clone()).context("reading the job payload")?;
        let mut seeds = Vec::with_capacity(payload.seed_ids.len());
        for &sid in &payload.seed_ids {
            seeds.push(
                self.store
                    .seeds()
                    .get(sid)
                    .await?
                    .with_context(|| format!("seed {sid} does not exist"))?,
            );
        }
        let mut dataset_files = Vec::new();
        if job.kind == JobKind::Export {
            let o = ExportOverrides::parse(&payload.overrides).map_err(anyhow::Error::msg)?;
            dataset_files = self
                .store
                .datasets()
                .all_trajectories(o.dataset_id)
                .await?
                .into_iter()
                .map(|t| (t.meta.path.clone(), t.name.clone()))
                .collect();
        }
        // Every uploaded object, for jobs that name one (`crate::objects::uploaded`).
        let uploads = if matches!(
            job.kind,
            JobKind::Augment
                | JobKind::Flywheel
                | JobKind::Baseline
                | JobKind::RetargetSeed
                | JobKind::Teleop
                | JobKind::ReplayFailure
                | JobKind::Import
        ) {
            self.store.objects().list(i64::MAX, 0).await?
        } else {
            Vec::new()
        };
        let object = if job.kind == JobKind::PrepareObject {
            let o =
                PrepareObjectOverrides::parse(&payload.overrides).map_err(anyhow::Error::msg)?;
            Some(
                self.store
                    .objects()
                    .get(o.object_id)
                    .await?
                    .with_context(|| format!("object {} does not exist", o.object_id))?,
            )
        } else {
            None
        };
        let (progress, _) = watch::channel(None);
        Ok(JobCtx {
            job,
            seeds,
            object,
            uploads,
            data_dir: self.data_dir.clone(),
            dataset_files,
            threads: self.threads,
            progress,
            cancel: Arc::new(AtomicBool::new(false)),
        })
    }

    async fn finish(&self, id: i64, finish: Finish) -> Result<()> {
        match self
            .store
            .jobs()
            .finish(id, &self.id, now_ms(), finish)
            .await?
        {
            Some(j) => tracing::info!(job = id, status = %j.status, "finished"),
            None => tracing::warn!(job = id, "lease lost before finishing; nothing registered"),
        }
        Ok(())
    }
}
