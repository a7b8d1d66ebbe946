//! Live teleoperation: the workers' live lanes announce themselves (`workers`), a session is a
//! `teleop` job opened only while a live slot is free (checked and queued in one statement, so
//! two requests cannot take the same slot), and each session has the key its worker presents
//! to the server's bridge (`teleop_sessions`).

use serde_json::Value;

use crate::Result;
use crate::jobs::{Job, JobRow, status_event};
use crate::spec::JobKind;

/// A worker counts as up while its live lane announced itself this recently.
pub const WORKER_FRESH_MS: i64 = 10_000;

/// Live slots of the workers that are up, and the sessions holding or waiting for one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveCapacity {
    /// Workers whose live lane announced itself in the last [`WORKER_FRESH_MS`].
    pub workers: i64,
    pub slots: i64,
    /// `teleop` jobs queued or running.
    pub sessions: i64,
}

/// Repository of `workers` and `teleop_sessions`.
#[derive(Debug, Clone, Copy)]
pub struct Teleop<'a> {
    pub(crate) db: crate::Db<'a>,
}

const OPEN_SESSION: &str = "INSERT INTO jobs (kind, task, payload, status, max_attempts, \
       created_at, updated_at) \
     SELECT $1, $2, $3, 'queued', 1, $4, $4 \
     WHERE (SELECT CAST(COALESCE(SUM(live_slots), 0) AS BIGINT) FROM workers WHERE seen_at > $5) \
         > (SELECT COUNT(*) FROM jobs WHERE kind = $1 AND status IN ('queued', 'running')) \
     RETURNING *";

impl Teleop<'_> {
    /// A worker's live lane is up with `slots` sessions it can run (renewed every few seconds).
    pub async fn announce(&self, worker: &str, slots: i64, now: i64) -> Result<()> {
        sqlx::query(
            "INSERT INTO workers (id, live_slots, seen_at) VALUES ($1, $2, $3) \
             ON CONFLICT (id) DO UPDATE SET live_slots = $2, seen_at = $3",
        )
        .bind(worker)
        .bind(slots)
        .bind(now)
        .execute(self.db.pool)
        .await?;
        Ok(())
    }

    /// A worker's live lane stopped (a clean shutdown; a killed one just goes stale).
    pub async fn retire(&self, worker: &str) -> Result<()> {
        sqlx::query("DELETE FROM workers WHERE id = $1")
            .bind(worker)
            .execute(self.db.pool)
            .await?;
        Ok(())
    }

    pub async fn capacity(&self, now: i64) -> Result<LiveCapacity> {
        let (workers, slots): (i64, i64) = sqlx::query_as(
            "SELECT COUNT(*), CAST(COALESCE(SUM(live_slots), 0) AS BIGINT) FROM workers \
             WHERE seen_at > $1",
        )
        .bind(now - WORKER_FRESH_MS)
        .fetch_one(self.db.pool)
        .await?;
        let sessions: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE kind = 'teleop' AND status IN ('queued', 'running')",
        )
        .fetch_one(self.db.pool)
        .await?;
        Ok(LiveCapacity {
            workers,
            slots,
            sessions,
        })
    }

    /// Queues a `teleop` job with its worker key if a live slot is free; otherwise returns the
    /// capacity that was full, and stores nothing.
    pub async fn open_session(
        &self,
        task: &str,
        payload: &Value,
        worker_key: &str,
        now: i64,
    ) -> Result<std::result::Result<Job, LiveCapacity>> {
        let mut tx = self.db.begin().await?;
        if self.db.backend == crate::Backend::Postgres {
            // SQLite runs one writer at a time; on PostgreSQL two sessions opened at once could
            // both count the same free slot, so opening a session is serialised by a lock held
            // until the transaction ends.
            sqlx::query(
                "SELECT CAST(1 AS BIGINT) FROM (SELECT pg_advisory_xact_lock(7001)) AS held",
            )
            .execute(&mut *tx)
            .await?;
        }
        let row = sqlx::query_as::<_, JobRow>(OPEN_SESSION)
            .bind(JobKind::Teleop.as_str())
            .bind(task)
            .bind(payload.to_string())
            .bind(now)
            .bind(now - WORKER_FRESH_MS)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(row) = row else {
            drop(tx);
            return Ok(Err(self.capacity(now).await?));
        };
        let job = Job::try_from(row)?;
        crate::events::insert(&mut *tx, job.id, now, "queued", &status_event(&job)).await?;
        sqlx::query(
            "INSERT INTO teleop_sessions (job_id, worker_key, created_at) VALUES ($1, $2, $3)",
        )
        .bind(job.id)
        .bind(worker_key)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Ok(job))
    }

    /// The key the worker of session `job_id` presents to the bridge.
    pub async fn worker_key(&self, job_id: i64) -> Result<Option<String>> {
        Ok(
            sqlx::query_scalar("SELECT worker_key FROM teleop_sessions WHERE job_id = $1")
                .bind(job_id)
                .fetch_optional(self.db.pool)
                .await?,
        )
    }
}
