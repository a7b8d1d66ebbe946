//! Job events: an append-only log per job (queued, started, progress, lease expiry, the end),
//! written in the same transaction as the state change it describes. The SSE endpoint tails it
//! by id, so a reconnecting client resumes with `Last-Event-ID`.

use serde::Serialize;
use sqlx::any::AnyExecutor;

use crate::{Result, StoreError};

#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct JobEvent {
    pub id: i64,
    pub job_id: i64,
    /// Unix ms.
    pub at: i64,
    /// queued, started, progress, cancel_requested, lease_expired, succeeded, failed, canceled.
    pub kind: String,
    #[schema(value_type = Object)]
    pub data: serde_json::Value,
}

#[derive(Debug, sqlx::FromRow)]
struct EventRow {
    id: i64,
    job_id: i64,
    at: i64,
    kind: String,
    data: String,
}

impl TryFrom<EventRow> for JobEvent {
    type Error = StoreError;
    fn try_from(r: EventRow) -> Result<Self> {
        Ok(JobEvent {
            id: r.id,
            job_id: r.job_id,
            at: r.at,
            kind: r.kind,
            data: serde_json::from_str(&r.data)
                .map_err(|e| StoreError::Corrupt(format!("job_events.data of {}: {e}", r.id)))?,
        })
    }
}

/// Repository of `job_events`.
#[derive(Debug, Clone, Copy)]
pub struct JobEvents<'a> {
    pub(crate) db: crate::Db<'a>,
}

impl JobEvents<'_> {
    /// Events of `job_id` with id greater than `after`, oldest first.
    pub async fn after(&self, job_id: i64, after: i64, limit: i64) -> Result<Vec<JobEvent>> {
        sqlx::query_as::<_, EventRow>(
            "SELECT id, job_id, at, kind, data FROM job_events \
             WHERE job_id = $1 AND id > $2 ORDER BY id LIMIT $3",
        )
        .bind(job_id)
        .bind(after)
        .bind(limit)
        .fetch_all(self.db.pool)
        .await?
        .into_iter()
        .map(JobEvent::try_from)
        .collect()
    }
}

pub(crate) async fn insert<'c>(
    ex: impl AnyExecutor<'c>,
    job_id: i64,
    at: i64,
    kind: &str,
    data: &serde_json::Value,
) -> Result<()> {
    sqlx::query("INSERT INTO job_events (job_id, at, kind, data) VALUES ($1, $2, $3, $4)")
        .bind(job_id)
        .bind(at)
        .bind(kind)
        .bind(data.to_string())
        .execute(ex)
        .await?;
    Ok(())
}
