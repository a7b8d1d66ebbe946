//! Job callbacks: URLs a job's requester asked to be told at when the job ends. The server's
//! delivery loop takes due deliveries of ended jobs (`due`), POSTs them and records the outcome
//! (`delivered`, `retry`, `give_up`). Taking a delivery moves its `next_at` past a lease in the
//! same statement that checks it is due, so two servers on one database never both send it.

use serde::Serialize;

use crate::Result;
use crate::jobs::{Job, JobRow};

/// A delivery as the API shows it (the secret never leaves the server after creation).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, sqlx::FromRow, utoipa::ToSchema)]
pub struct Callback {
    pub id: i64,
    pub job_id: i64,
    pub url: String,
    /// pending (the job has not ended, or a retry is due), delivered (a 2xx) or failed (every
    /// retry spent).
    pub state: String,
    /// POSTs made so far.
    pub attempts: i64,
    /// Unix ms of the next try while pending.
    pub next_at: i64,
    /// The last answer's HTTP status, if one came.
    pub last_status: Option<i64>,
    /// Why the last try failed (connection refused, a non-2xx, a timeout).
    pub last_error: Option<String>,
    pub delivered_at: Option<i64>,
    pub created_at: i64,
}

/// A delivery that is due, with its job and its key.
#[derive(Debug, Clone)]
pub struct DueCallback {
    pub callback: Callback,
    pub secret: String,
    pub job: Job,
}

#[derive(Debug, sqlx::FromRow)]
struct DueRow {
    #[sqlx(flatten)]
    callback: Callback,
    secret: String,
}

/// Repository of `job_callbacks`.
#[derive(Debug, Clone, Copy)]
pub struct Callbacks<'a> {
    pub(crate) db: crate::Db<'a>,
}

impl Callbacks<'_> {
    /// Registers a delivery for job `job_id` (due as soon as the job has ended).
    pub async fn add(&self, job_id: i64, url: &str, secret: &str, now: i64) -> Result<Callback> {
        let mut conn = self.db.pool.acquire().await?;
        insert(&mut conn, job_id, url, secret, now).await
    }

    /// Queues a job and its delivery in one transaction.
    pub async fn enqueue_job(
        &self,
        new: crate::NewJob,
        url: &str,
        secret: &str,
        now: i64,
    ) -> Result<(Job, Callback)> {
        let mut tx = self.db.begin().await?;
        let job = crate::jobs::enqueue_in(&mut tx, new, now).await?;
        let cb = insert(&mut tx, job.id, url, secret, now).await?;
        tx.commit().await?;
        Ok((job, cb))
    }

    /// A job's deliveries, oldest first.
    pub async fn of_job(&self, job_id: i64) -> Result<Vec<Callback>> {
        Ok(sqlx::query_as::<_, Callback>(
            "SELECT id, job_id, url, state, attempts, next_at, last_status, last_error, \
               delivered_at, created_at FROM job_callbacks WHERE job_id = $1 ORDER BY id",
        )
        .bind(job_id)
        .fetch_all(self.db.pool)
        .await?)
    }

    /// Takes up to `limit` pending deliveries of ended jobs that are due at `now`, leasing each
    /// for `lease_ms` (a server that dies mid-POST leaves it due again then).
    pub async fn due(&self, now: i64, lease_ms: i64, limit: i64) -> Result<Vec<DueCallback>> {
        let ids: Vec<i64> = sqlx::query_scalar(
            "SELECT c.id FROM job_callbacks c JOIN jobs j ON j.id = c.job_id \
             WHERE c.state = 'pending' AND c.next_at <= $1 \
               AND j.status IN ('succeeded', 'failed', 'canceled') \
             ORDER BY c.next_at, c.id LIMIT $2",
        )
        .bind(now)
        .bind(limit)
        .fetch_all(self.db.pool)
        .await?;
        let mut out = Vec::with_capacity(ids.len());
        for id in ids {
            // Taken only if still due: another server may have taken it meanwhile.
            let Some(row) = sqlx::query_as::<_, DueRow>(
                "UPDATE job_callbacks SET next_at = $2 + $3 \
                 WHERE id = $1 AND state = 'pending' AND next_at <= $2 \
                 RETURNING id, job_id, url, state, attempts, next_at, last_status, last_error, \
                   delivered_at, created_at, secret",
            )
            .bind(id)
            .bind(now)
            .bind(lease_ms)
            .fetch_optional(self.db.pool)
            .await?
            else {
                continue;
            };
            let job = sqlx::query_as::<_, JobRow>("SELECT * FROM jobs WHERE id = $1")
                .bind(row.callback.job_id)
                .fetch_one(self.db.pool)
                .await?;
            out.push(DueCallback {
                callback: row.callback,
                secret: row.secret,
                job: Job::try_from(job)?,
            });
        }
        Ok(out)
    }

    /// A 2xx came back.
    pub async fn delivered(&self, id: i64, status: i64, now: i64) -> Result<()> {
        sqlx::query(
            "UPDATE job_callbacks SET state = 'delivered', attempts = attempts + 1, \
               last_status = $2, last_error = NULL, delivered_at = $3 WHERE id = $1",
        )
        .bind(id)
        .bind(status)
        .bind(now)
        .execute(self.db.pool)
        .await?;
        Ok(())
    }

    /// A try failed; the next is due at `next_at`.
    pub async fn retry(
        &self,
        id: i64,
        status: Option<i64>,
        error: &str,
        next_at: i64,
    ) -> Result<()> {
        sqlx::query(
            "UPDATE job_callbacks SET attempts = attempts + 1, last_status = $2, \
               last_error = $3, next_at = $4 WHERE id = $1",
        )
        .bind(id)
        .bind(status)
        .bind(error)
        .bind(next_at)
        .execute(self.db.pool)
        .await?;
        Ok(())
    }

    /// The last try failed too: no more.
    pub async fn give_up(&self, id: i64, status: Option<i64>, error: &str) -> Result<()> {
        sqlx::query(
            "UPDATE job_callbacks SET state = 'failed', attempts = attempts + 1, \
               last_status = $2, last_error = $3 WHERE id = $1",
        )
        .bind(id)
        .bind(status)
        .bind(error)
        .execute(self.db.pool)
        .await?;
        Ok(())
    }
}

async fn insert(
    conn: &mut sqlx::AnyConnection,
    job_id: i64,
    url: &str,
    secret: &str,
    now: i64,
) -> Result<Callback> {
    Ok(sqlx::query_as::<_, Callback>(
        "INSERT INTO job_callbacks (job_id, url, secret, next_at, created_at) \
         VALUES ($1, $2, $3, $4, $4) \
         RETURNING id, job_id, url, state, attempts, next_at, last_status, last_error, \
           delivered_at, created_at",
    )
    .bind(job_id)
    .bind(url)
    .bind(secret)
    .bind(now)
    .fetch_one(&mut *conn)
    .await?)
}
