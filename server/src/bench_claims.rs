//! `dexfly-server --db URL bench-claims`: how many jobs the queue hands out per second with 1, 4
//! and 16 claimers, each with a pool of its own as separate worker processes have, each job
//! claimed and then finished (the least a worker does with a job). For BENCHMARKS.md and the
//! capacity model of docs/deploy.md; wall-clock figures, not a test.

use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use dexfly_store::{Claimed, Finish, JobKind, JobStatus, NewJob, Store, StoreOptions, now_ms};
use serde_json::json;

#[derive(Args, Debug)]
pub struct ClaimBenchArgs {
    /// Jobs queued for each claimer count.
    #[arg(long, default_value_t = 2000)]
    jobs: usize,
    /// Claimer counts to measure, in order.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 4, 16])]
    claimers: Vec<usize>,
    /// Print one JSON object (the figures) as the last stdout line.
    #[arg(long)]
    json: bool,
}

pub async fn run(db: &str, a: ClaimBenchArgs) -> Result<()> {
    let store = crate::open(db).await?;
    // It claims every queued job: a database in use would lose its queue.
    for status in [JobStatus::Queued, JobStatus::Running] {
        if !store.jobs().list(Some(status), 1, 0).await?.is_empty() {
            bail!(
                "bench-claims claims and finishes every queued job: point --db at a scratch \
                 database (this one has {status} jobs)"
            );
        }
    }
    if a.jobs == 0 || a.claimers.contains(&0) {
        bail!("--jobs and every --claimers count must be at least 1");
    }
    let mut rows = Vec::new();
    for &claimers in &a.claimers {
        for n in 0..a.jobs {
            store
                .jobs()
                .enqueue(
                    NewJob {
                        kind: JobKind::Augment,
                        task: Some("grasp".into()),
                        payload: json!({ "task": "grasp", "bench": n }),
                        max_attempts: 1,
                    },
                    now_ms(),
                )
                .await?;
        }
        // Every claimer's pool is open before the clock starts.
        let mut pools = Vec::new();
        for _ in 0..claimers {
            let mut opts = StoreOptions::new(db);
            opts.max_connections = 2;
            pools.push(Store::open(&opts).await?);
        }
        let t0 = Instant::now();
        let mut tasks = Vec::new();
        for (c, pool) in pools.into_iter().enumerate() {
            tasks.push(tokio::spawn(async move { claimer(pool, c).await }));
        }
        let mut claimed = 0usize;
        for t in tasks {
            claimed += t.await.context("a claimer panicked")??;
        }
        let wall = t0.elapsed().as_secs_f64();
        if claimed != a.jobs {
            bail!("{claimers} claimers took {claimed} of {} jobs", a.jobs);
        }
        let per_s = claimed as f64 / wall;
        if !a.json {
            println!(
                "{} ({}): {claimers:>2} claimers, {claimed} jobs claimed and finished in {wall:.2} s = {per_s:.0} jobs/s",
                store.backend().as_str(),
                dexfly_store::redact_url(db)
            );
        }
        rows.push(
            json!({ "claimers": claimers, "jobs": claimed, "wall_s": wall, "jobs_per_s": per_s }),
        );
    }
    if a.json {
        println!(
            "{}",
            json!({ "backend": store.backend().as_str(), "runs": rows })
        );
    }
    store.close().await;
    Ok(())
}

/// Claims and finishes jobs until the queue is empty; returns how many.
async fn claimer(store: Store, c: usize) -> Result<usize> {
    let owner = format!("bench-claimer-{c}");
    let mut n = 0;
    loop {
        let now = now_ms();
        match store.jobs().claim(&owner, now, 60_000).await? {
            Claimed::EmptyQueue => break,
            Claimed::Job(job) => {
                let finish = Finish::succeeded(json!({}));
                if store
                    .jobs()
                    .finish(job.id, &owner, now_ms(), finish)
                    .await?
                    .is_none()
                {
                    bail!(
                        "{owner} lost the lease of job {} it had just claimed",
                        job.id
                    );
                }
                n += 1;
            }
        }
    }
    store.close().await;
    Ok(n)
}
