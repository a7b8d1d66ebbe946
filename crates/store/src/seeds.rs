//! Seed demonstrations uploaded to the service. Each upload queues a `replay_seed` job in the
//! same transaction; the seed's replay result arrives when that job finishes (replay needs the
//! simulator, which only workers link).

use serde::Serialize;
use serde_json::json;

use crate::Result;
use crate::jobs::{self, Job, NewJob};
use crate::spec::JobKind;

/// A stored seed: what the upload recorded, then its replay's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, sqlx::FromRow, utoipa::ToSchema)]
pub struct Seed {
    pub id: i64,
    #[serde(flatten)]
    #[sqlx(flatten)]
    pub upload: NewSeed,
    /// pending, succeeded (replayed; see `replay_success`), failed or canceled.
    pub replay_status: String,
    /// Whether re-simulating the seed's actions succeeded (null until replayed).
    #[sqlx(try_from = "crate::sql::OptFlag")]
    pub replay_success: Option<bool>,
    pub replay_steps: Option<i64>,
    pub replay_job_id: Option<i64>,
    pub created_at: i64,
}

impl std::ops::Deref for Seed {
    type Target = NewSeed;
    fn deref(&self) -> &NewSeed {
        &self.upload
    }
}

/// A validated upload, already moved to its final path.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, sqlx::FromRow, utoipa::ToSchema)]
pub struct NewSeed {
    pub task: String,
    pub robot: String,
    pub object_id: String,
    pub env_id: i64,
    pub pose_id: i64,
    /// Control steps.
    pub steps: i64,
    /// The success flag the file records.
    #[sqlx(try_from = "crate::sql::Flag")]
    pub recorded_success: bool,
    /// `seed` (an uploaded file) or `teleop` (made from a hand-tracking recording): the
    /// trajectory's own source.
    pub source: String,
    /// Relative to the data directory (not shown by the API).
    #[serde(skip)]
    pub path: String,
    pub size_bytes: i64,
    pub sha256: String,
}

impl NewSeed {
    /// The row of `traj` stored at `path` (relative to the data directory) as `size_bytes`
    /// bytes with that SHA-256: an upload's, a retargeted recording's or a live take's.
    pub fn of(
        traj: &dexfly_core::Trajectory,
        path: String,
        size_bytes: u64,
        sha256: String,
    ) -> NewSeed {
        let meta = &traj.meta;
        NewSeed {
            task: meta.task.as_str().into(),
            robot: meta.robot.as_str().into(),
            object_id: meta.scenario.object_id.to_string(),
            env_id: i64::from(meta.scenario.env_id.0),
            pose_id: i64::from(meta.scenario.pose_id.0),
            steps: traj.steps.len() as i64,
            recorded_success: meta.success,
            source: meta.source.as_str().into(),
            path,
            size_bytes: size_bytes as i64,
            sha256,
        }
    }
}

/// Inserts a seed's row (its replay still pending).
async fn insert(tx: &mut sqlx::AnyConnection, s: &NewSeed, now: i64) -> Result<i64> {
    Ok(sqlx::query_scalar(
        "INSERT INTO seeds (task, robot, object_id, env_id, pose_id, steps, recorded_success, \
           path, size_bytes, sha256, created_at, source) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) RETURNING id",
    )
    .bind(&s.task)
    .bind(&s.robot)
    .bind(&s.object_id)
    .bind(s.env_id)
    .bind(s.pose_id)
    .bind(s.steps)
    .bind(crate::sql::int(s.recorded_success))
    .bind(&s.path)
    .bind(s.size_bytes)
    .bind(&s.sha256)
    .bind(now)
    .bind(&s.source)
    .fetch_one(tx)
    .await?)
}

/// Inserts the seed a job made, with its episode as its replay (`replay_job_id` = the job).
pub(crate) async fn insert_made(
    tx: &mut sqlx::AnyConnection,
    seed: &NewSeed,
    success: bool,
    steps: i64,
    job_id: i64,
    now: i64,
) -> Result<i64> {
    let id = insert(&mut *tx, seed, now).await?;
    sqlx::query(
        "UPDATE seeds SET replay_status = 'succeeded', replay_success = $2, replay_steps = $3, \
           replay_job_id = $4 WHERE id = $1",
    )
    .bind(id)
    .bind(crate::sql::int(success))
    .bind(steps)
    .bind(job_id)
    .execute(tx)
    .await?;
    Ok(id)
}

/// Inserts a seed and queues its `replay_seed` job (the seed's `replay_job_id`).
pub(crate) async fn insert_queued(
    tx: &mut sqlx::AnyConnection,
    s: &NewSeed,
    now: i64,
) -> Result<(i64, Job)> {
    let id = insert(&mut *tx, s, now).await?;
    let job = jobs::enqueue_in(
        &mut *tx,
        NewJob {
            kind: JobKind::ReplaySeed,
            task: Some(s.task.clone()),
            payload: json!({ "task": s.task, "seed_ids": [id], "preset": "smoke" }),
            max_attempts: 3,
        },
        now,
    )
    .await?;
    sqlx::query("UPDATE seeds SET replay_job_id = $2 WHERE id = $1")
        .bind(id)
        .bind(job.id)
        .execute(&mut *tx)
        .await?;
    Ok((id, job))
}

/// Repository of `seeds`.
#[derive(Debug, Clone, Copy)]
pub struct Seeds<'a> {
    pub(crate) db: crate::Db<'a>,
}

impl Seeds<'_> {
    /// Records a seed and queues its replay job, atomically.
    pub async fn create(&self, s: &NewSeed, now: i64) -> Result<(Seed, Job)> {
        let mut tx = self.db.begin().await?;
        let (id, job) = insert_queued(&mut tx, s, now).await?;
        let seed = sqlx::query_as::<_, Seed>("SELECT * FROM seeds WHERE id = $1")
            .bind(id)
            .fetch_one(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok((seed, job))
    }

    pub async fn get(&self, id: i64) -> Result<Option<Seed>> {
        Ok(
            sqlx::query_as::<_, Seed>("SELECT * FROM seeds WHERE id = $1")
                .bind(id)
                .fetch_optional(self.db.pool)
                .await?,
        )
    }

    /// Newest first.
    pub async fn list(&self, limit: i64, offset: i64) -> Result<Vec<Seed>> {
        Ok(
            sqlx::query_as::<_, Seed>("SELECT * FROM seeds ORDER BY id DESC LIMIT $1 OFFSET $2")
                .bind(limit)
                .bind(offset)
                .fetch_all(self.db.pool)
                .await?,
        )
    }
}
