//! The job queue. A job is `queued → running → succeeded | failed | canceled`. A worker claims
//! the oldest queued job with ONE `UPDATE … WHERE id = (SELECT … LIMIT 1) RETURNING *` and holds a
//! lease (owner, expiry) it renews by heartbeat; [`Jobs::reap_expired`] returns a job whose lease
//! ran out to the queue (or fails it once `max_attempts` claims are used up). Every state change
//! checks the lease owner, so a worker that lost its lease can neither report progress nor
//! register artifacts. Cancel marks the job; the owner sees it at its next heartbeat.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::datasets::{self, NewDataset, NewScenario, NewTrajectory};
use crate::events;
use crate::spec::{JobKind, Stage};
use crate::{Result, StoreError};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Canceled,
}

impl JobStatus {
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Canceled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Canceled => "canceled",
        }
    }

    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Canceled
        )
    }
}

impl fmt::Display for JobStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for JobStatus {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        JobStatus::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("unknown job status `{s}`"))
    }
}

/// A job as the API shows it.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Job {
    pub id: i64,
    pub kind: JobKind,
    pub task: Option<String>,
    pub status: JobStatus,
    /// Current stage of a running job (e.g. `augment`, `replay`).
    pub stage: Option<Stage>,
    /// Flywheel iteration of the current stage.
    pub iteration: Option<i64>,
    pub progress_done: i64,
    pub progress_total: i64,
    /// Claims so far (a lease that expired counts).
    pub attempts: i64,
    pub max_attempts: i64,
    pub error: Option<String>,
    pub cancel_requested: bool,
    pub lease_owner: Option<String>,
    /// Unix ms.
    pub lease_expires_at: Option<i64>,
    #[schema(value_type = Object)]
    pub payload: serde_json::Value,
    /// Written on success: figures, `dataset_id`, report paths.
    #[schema(value_type = Option<Object>)]
    pub result: Option<serde_json::Value>,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    pub updated_at: i64,
}

#[derive(Debug, sqlx::FromRow)]
pub(crate) struct JobRow {
    id: i64,
    kind: String,
    task: Option<String>,
    payload: String,
    status: String,
    stage: Option<String>,
    iteration: Option<i64>,
    progress_done: i64,
    progress_total: i64,
    attempts: i64,
    max_attempts: i64,
    error: Option<String>,
    #[sqlx(try_from = "crate::sql::Flag")]
    cancel_requested: bool,
    lease_owner: Option<String>,
    lease_expires_at: Option<i64>,
    result: Option<String>,
    created_at: i64,
    started_at: Option<i64>,
    finished_at: Option<i64>,
    updated_at: i64,
}

impl TryFrom<JobRow> for Job {
    type Error = StoreError;
    fn try_from(r: JobRow) -> Result<Self> {
        let bad =
            |what: &str, e: String| StoreError::Corrupt(format!("jobs.{what} of {}: {e}", r.id));
        let json =
            |what: &str, s: &str| serde_json::from_str(s).map_err(|e| bad(what, e.to_string()));
        Ok(Job {
            kind: r
                .kind
                .parse()
                .map_err(|e: dexfly_spec::ParseError| bad("kind", e.to_string()))?,
            status: r.status.parse().map_err(|e| bad("status", e))?,
            payload: json("payload", &r.payload)?,
            result: r.result.as_deref().map(|s| json("result", s)).transpose()?,
            id: r.id,
            task: r.task,
            stage: r
                .stage
                .as_deref()
                .map(str::parse)
                .transpose()
                .map_err(|e: dexfly_spec::ParseError| bad("stage", e.to_string()))?,
            iteration: r.iteration,
            progress_done: r.progress_done,
            progress_total: r.progress_total,
            attempts: r.attempts,
            max_attempts: r.max_attempts,
            error: r.error,
            cancel_requested: r.cancel_requested,
            lease_owner: r.lease_owner,
            lease_expires_at: r.lease_expires_at,
            created_at: r.created_at,
            started_at: r.started_at,
            finished_at: r.finished_at,
            updated_at: r.updated_at,
        })
    }
}

/// A job to queue.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub kind: JobKind,
    pub task: Option<String>,
    pub payload: serde_json::Value,
    pub max_attempts: i64,
}

/// Persisted progress of a running job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Progress {
    pub stage: Stage,
    pub iteration: Option<i64>,
    pub done: i64,
    pub total: i64,
    /// Extra figures shown with the event (attempts, successes…).
    pub detail: serde_json::Value,
}

/// What a heartbeat learned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heartbeat {
    /// Lease renewed.
    Alive,
    /// Lease renewed, but the job was asked to cancel: stop and finish it as canceled.
    CancelRequested,
    /// The lease is gone (expired and reclaimed, or the job ended): stop, register nothing.
    Lost,
}

/// Result of [`Jobs::claim`].
#[derive(Debug, Clone, PartialEq)]
pub enum Claimed {
    Job(Box<Job>),
    EmptyQueue,
}

/// Result of a seed replay, stored on the seed record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedReplay {
    pub seed_id: i64,
    pub success: bool,
    pub steps: i64,
}

/// A seed a job made (`retarget_seed`: hand tracking retargeted and simulated; `teleop`: a live
/// session's recording): the seed row appears in the job's finishing transaction, so a job that
/// fails leaves no seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedMade {
    pub seed: crate::seeds::NewSeed,
    pub replay: MadeReplay,
}

/// How a made seed gets its replay result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MadeReplay {
    /// The job's own episode was the replay (`retarget_seed` simulates what it stores).
    Ran { success: bool, steps: i64 },
    /// A `replay_seed` job is queued in the same transaction, as for an uploaded file (a live
    /// session stores what the operator did in real time; the replay checks it re-simulates).
    Queue,
}

/// A dataset with its scenario and trajectory rows, as a job registers it.
pub type DatasetArtifacts = (NewDataset, Vec<NewScenario>, Vec<NewTrajectory>);

/// How a job ends, with what it produced.
#[derive(Debug, Clone)]
pub enum Finish {
    Succeeded {
        result: serde_json::Value,
        /// Registered in the finishing transaction; its id is added to `result` as `dataset_id`.
        dataset: Option<Box<DatasetArtifacts>>,
        seed_replay: Option<SeedReplay>,
        /// A `prepare_object` job's result, registered on its object.
        object_prepared: Option<crate::objects::ObjectPrepared>,
        /// A `retarget_seed` job's seed; its id is added to `result` as `seed_id`.
        seed_made: Option<Box<SeedMade>>,
        /// The failed attempts and rollouts of the job, for the failure browser.
        failures: Vec<crate::NewFailure>,
        /// A `replay_failure` job's trajectory: (failure id, file relative to the data dir).
        failure_file: Option<(i64, String)>,
    },
    Failed {
        error: String,
    },
    Canceled,
}

impl Finish {
    /// Succeeded with `result` and nothing to register (a job that only computes figures).
    pub fn succeeded(result: serde_json::Value) -> Finish {
        Finish::Succeeded {
            result,
            dataset: None,
            seed_replay: None,
            object_prepared: None,
            seed_made: None,
            failures: Vec::new(),
            failure_file: None,
        }
    }
}

/// The claim statement over the queued jobs `$filter` selects. SQLite runs one writer at a
/// time, so the statement's subquery reads under the write lock; PostgreSQL locks the row it
/// picks and skips rows other claimers hold (`FOR UPDATE SKIP LOCKED`), so claimers never wait
/// on each other and never take the same job.
macro_rules! claim_sql {
    ($filter:literal, $lock:literal) => {
        concat!(
            "UPDATE jobs SET status = 'running', lease_owner = $1, \
               lease_expires_at = $2, attempts = attempts + 1, \
               started_at = COALESCE(started_at, $3), updated_at = $3 \
             WHERE id = (SELECT id FROM jobs WHERE status = 'queued' AND ",
            $filter,
            " ORDER BY id LIMIT 1",
            $lock,
            ") AND status = 'queued' RETURNING *"
        )
    };
}
const CLAIM_BATCH: [&str; 2] = [
    claim_sql!("kind <> 'teleop'", ""),
    claim_sql!("kind <> 'teleop'", " FOR UPDATE SKIP LOCKED"),
];
const CLAIM_LIVE: [&str; 2] = [
    claim_sql!("kind = 'teleop'", ""),
    claim_sql!("kind = 'teleop'", " FOR UPDATE SKIP LOCKED"),
];

/// Which jobs a claimer takes: a worker's batch loop everything but live sessions, its live
/// lane only `teleop` jobs, so a person at a headset never waits behind a flywheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lane {
    Batch,
    Live,
}

/// Result of [`Jobs::cancel`].
#[derive(Debug, Clone, PartialEq)]
pub enum CancelOutcome {
    /// It was queued and is now canceled.
    Canceled(Box<Job>),
    /// It is running; its worker stops at the next heartbeat.
    Requested(Box<Job>),
    /// It had already ended.
    AlreadyFinished(Box<Job>),
    NotFound,
}

/// Repository of `jobs` and the queue operations.
#[derive(Debug, Clone, Copy)]
pub struct Jobs<'a> {
    pub(crate) db: crate::Db<'a>,
}

pub(crate) fn status_event(job: &Job) -> serde_json::Value {
    json!({
        "status": job.status,
        "stage": job.stage,
        "iteration": job.iteration,
        "done": job.progress_done,
        "total": job.progress_total,
        "attempt": job.attempts,
        "error": job.error,
    })
}

impl Jobs<'_> {
    pub async fn enqueue(&self, new: NewJob, now: i64) -> Result<Job> {
        let mut tx = self.db.begin().await?;
        let job = enqueue_in(&mut tx, new, now).await?;
        tx.commit().await?;
        Ok(job)
    }

    pub async fn get(&self, id: i64) -> Result<Option<Job>> {
        sqlx::query_as::<_, JobRow>("SELECT * FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_optional(self.db.pool)
            .await?
            .map(Job::try_from)
            .transpose()
    }

    /// Newest first; `status` filters.
    pub async fn list(
        &self,
        status: Option<JobStatus>,
        limit: i64,
        offset: i64,
    ) -> Result<Vec<Job>> {
        sqlx::query_as::<_, JobRow>(
            "SELECT * FROM jobs WHERE ($1 IS NULL OR status = $1) ORDER BY id DESC LIMIT $2 OFFSET $3",
        )
        .bind(status.map(JobStatus::as_str))
        .bind(limit)
        .bind(offset)
        .fetch_all(self.db.pool)
        .await?
        .into_iter()
        .map(Job::try_from)
        .collect()
    }

    /// The newest queued or running `export` job building the export `ov` (dataset, format,
    /// cameras and image size), if any: the archive route joins it instead of queuing a second
    /// build of the same folder.
    /// The queued or running `replay_failure` job of failure `failure_id`, if any.
    pub async fn active_replay(&self, failure_id: i64) -> Result<Option<Job>> {
        let row = sqlx::query_as::<_, JobRow>(self.db.backend.pick(
            "SELECT * FROM jobs WHERE kind = $1 AND status IN ('queued', 'running') \
             AND json_extract(payload, '$.overrides.failure_id') = $2 ORDER BY id DESC LIMIT 1",
            "SELECT * FROM jobs WHERE kind = $1 AND status IN ('queued', 'running') \
             AND (payload::jsonb #>> '{overrides,failure_id}') = CAST($2 AS TEXT) \
             ORDER BY id DESC LIMIT 1",
        ))
        .bind(JobKind::ReplayFailure.as_str())
        .bind(failure_id)
        .fetch_optional(self.db.pool)
        .await?;
        row.map(Job::try_from).transpose()
    }

    pub async fn active_export(&self, ov: &dexfly_spec::ExportOverrides) -> Result<Option<Job>> {
        let rows = sqlx::query_as::<_, JobRow>(self.db.backend.pick(
            "SELECT * FROM jobs WHERE kind = $1 AND status IN ('queued', 'running') \
             AND json_extract(payload, '$.overrides.dataset_id') = $2 \
             AND json_extract(payload, '$.overrides.format') = $3 ORDER BY id DESC",
            "SELECT * FROM jobs WHERE kind = $1 AND status IN ('queued', 'running') \
             AND (payload::jsonb #>> '{overrides,dataset_id}') = CAST($2 AS TEXT) \
             AND (payload::jsonb #>> '{overrides,format}') = $3 ORDER BY id DESC",
        ))
        .bind(JobKind::Export.as_str())
        .bind(ov.dataset_id)
        .bind(ov.format.as_str())
        .fetch_all(self.db.pool)
        .await?;
        // The same export: same cameras in the same order, same image size (compared parsed,
        // not as JSON text).
        for row in rows {
            let job = Job::try_from(row)?;
            let same = job
                .payload
                .get("overrides")
                .and_then(|o| dexfly_spec::ExportOverrides::parse(o).ok())
                .is_some_and(|o| o.dir_name() == ov.dir_name());
            if same {
                return Ok(Some(job));
            }
        }
        Ok(None)
    }

    /// Returns running jobs whose lease expired before `now` to the queue (or fails them when
    /// their attempts are used up; cancels them when cancel was asked). Returns the jobs changed.
    pub async fn reap_expired(&self, now: i64) -> Result<Vec<Job>> {
        let mut tx = self.db.begin().await?;
        let rows = sqlx::query_as::<_, JobRow>(
            "UPDATE jobs SET \
               status = CASE WHEN cancel_requested = 1 THEN 'canceled' \
                             WHEN attempts >= max_attempts THEN 'failed' ELSE 'queued' END, \
               error = CASE WHEN cancel_requested = 0 AND attempts >= max_attempts \
                            THEN 'lease expired on attempt ' || attempts || ' of ' || max_attempts \
                            ELSE error END, \
               finished_at = CASE WHEN cancel_requested = 1 OR attempts >= max_attempts \
                                  THEN $1 ELSE NULL END, \
               lease_owner = NULL, lease_expires_at = NULL, updated_at = $1 \
             WHERE status = 'running' AND lease_expires_at < $1 \
             RETURNING *",
        )
        .bind(now)
        .fetch_all(&mut *tx)
        .await?;
        let jobs = rows
            .into_iter()
            .map(Job::try_from)
            .collect::<Result<Vec<_>>>()?;
        for j in &jobs {
            events::insert(&mut *tx, j.id, now, "lease_expired", &status_event(j)).await?;
            if j.status.is_terminal() {
                end_seed_replay(&mut tx, j.id, j.status).await?;
            }
        }
        tx.commit().await?;
        Ok(jobs)
    }

    /// Claims the oldest queued batch job (any kind but `teleop`) for `owner` with a lease until
    /// `now + lease_ms`.
    pub async fn claim(&self, owner: &str, now: i64, lease_ms: i64) -> Result<Claimed> {
        self.claim_in(Lane::Batch, owner, now, lease_ms).await
    }

    /// Claims the oldest queued job of `lane` for `owner`.
    pub async fn claim_in(
        &self,
        lane: Lane,
        owner: &str,
        now: i64,
        lease_ms: i64,
    ) -> Result<Claimed> {
        let mut tx = self.db.begin().await?;
        // One statement: two claimers can never pick the same row (see `claim_sql`).
        let [sqlite, postgres] = match lane {
            Lane::Batch => CLAIM_BATCH,
            Lane::Live => CLAIM_LIVE,
        };
        let sql = self.db.backend.pick(sqlite, postgres);
        let row = sqlx::query_as::<_, JobRow>(sql)
            .bind(owner)
            .bind(now + lease_ms)
            .bind(now)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(row) = row else {
            return Ok(Claimed::EmptyQueue);
        };
        let job = Job::try_from(row)?;
        let mut data = status_event(&job);
        data["worker"] = json!(owner);
        events::insert(&mut *tx, job.id, now, "started", &data).await?;
        tx.commit().await?;
        Ok(Claimed::Job(Box::new(job)))
    }

    /// Renews the lease of `owner` on job `id` until `now + lease_ms`.
    pub async fn heartbeat(
        &self,
        id: i64,
        owner: &str,
        now: i64,
        lease_ms: i64,
    ) -> Result<Heartbeat> {
        let cancel: Option<crate::sql::Flag> = sqlx::query_scalar(
            "UPDATE jobs SET lease_expires_at = $3, updated_at = $4 \
             WHERE id = $1 AND lease_owner = $2 AND status = 'running' \
             RETURNING cancel_requested",
        )
        .bind(id)
        .bind(owner)
        .bind(now + lease_ms)
        .bind(now)
        .fetch_optional(self.db.pool)
        .await?;
        Ok(match cancel {
            None => Heartbeat::Lost,
            Some(crate::sql::Flag(true)) => Heartbeat::CancelRequested,
            Some(crate::sql::Flag(false)) => Heartbeat::Alive,
        })
    }

    /// Persists progress (and logs a `progress` event); false when `owner` lost the lease.
    pub async fn progress(&self, id: i64, owner: &str, now: i64, p: &Progress) -> Result<bool> {
        let mut tx = self.db.begin().await?;
        let r = sqlx::query(
            "UPDATE jobs SET stage = $3, iteration = $4, progress_done = $5, progress_total = $6, \
               updated_at = $7 \
             WHERE id = $1 AND lease_owner = $2 AND status = 'running'",
        )
        .bind(id)
        .bind(owner)
        .bind(p.stage.as_str())
        .bind(p.iteration)
        .bind(p.done)
        .bind(p.total)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        if r.rows_affected() != 1 {
            return Ok(false);
        }
        let data = json!({
            "status": JobStatus::Running,
            "stage": p.stage,
            "iteration": p.iteration,
            "done": p.done,
            "total": p.total,
            "detail": p.detail,
        });
        events::insert(&mut *tx, id, now, "progress", &data).await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Ends job `id` held by `owner`, registering its artifacts in the same transaction.
    /// Returns `None` (and registers nothing) when `owner` no longer holds the lease.
    pub async fn finish(
        &self,
        id: i64,
        owner: &str,
        now: i64,
        finish: Finish,
    ) -> Result<Option<Job>> {
        let mut tx = self.db.begin().await?;
        let (status, error, mut result) = match &finish {
            Finish::Succeeded { result, .. } => (JobStatus::Succeeded, None, Some(result.clone())),
            Finish::Failed { error } => (JobStatus::Failed, Some(error.clone()), None),
            Finish::Canceled => (JobStatus::Canceled, None, None),
        };
        // The lease check is the first (writing) statement of the transaction.
        let r = sqlx::query(
            "UPDATE jobs SET status = $3, error = $4, finished_at = $5, updated_at = $5, \
               lease_owner = NULL, lease_expires_at = NULL, \
               progress_done = CASE WHEN $3 = 'succeeded' THEN progress_total ELSE progress_done END \
             WHERE id = $1 AND lease_owner = $2 AND status = 'running'",
        )
        .bind(id)
        .bind(owner)
        .bind(status.as_str())
        .bind(&error)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        if r.rows_affected() != 1 {
            return Ok(None);
        }
        if let Finish::Succeeded {
            dataset,
            seed_replay,
            object_prepared,
            seed_made,
            failures,
            failure_file,
            ..
        } = finish
        {
            crate::failures::insert_all(&mut tx, id, &failures, now).await?;
            if let Some((failure, file)) = &failure_file {
                crate::Failures::set_file(&mut tx, *failure, file).await?;
            }
            if let Some(m) = &seed_made {
                let (seed_id, replay_job) = match m.replay {
                    MadeReplay::Ran { success, steps } => {
                        let seed_id =
                            crate::seeds::insert_made(&mut tx, &m.seed, success, steps, id, now)
                                .await?;
                        (seed_id, None)
                    }
                    MadeReplay::Queue => {
                        let (seed_id, job) =
                            crate::seeds::insert_queued(&mut tx, &m.seed, now).await?;
                        (seed_id, Some(job.id))
                    }
                };
                if let Some(serde_json::Value::Object(r)) = result.as_mut() {
                    r.insert("seed_id".into(), json!(seed_id));
                    if let Some(j) = replay_job {
                        r.insert("replay_job_id".into(), json!(j));
                    }
                }
            }
            if let Some(p) = &object_prepared {
                crate::objects::register_prepared(&mut tx, p, now).await?;
            }
            if let Some(artifacts) = dataset {
                let (ds, scenarios, trajectories) = *artifacts;
                let ds_id =
                    datasets::insert(&mut tx, id, &ds, &scenarios, &trajectories, now).await?;
                if let Some(serde_json::Value::Object(m)) = result.as_mut() {
                    m.insert("dataset_id".into(), json!(ds_id));
                }
            }
            if let Some(s) = seed_replay {
                sqlx::query(
                    "UPDATE seeds SET replay_status = 'succeeded', replay_success = $2, \
                     replay_steps = $3 WHERE id = $1",
                )
                .bind(s.seed_id)
                .bind(crate::sql::int(s.success))
                .bind(s.steps)
                .execute(&mut *tx)
                .await?;
            }
        } else {
            end_seed_replay(&mut tx, id, status).await?;
            crate::objects::end_preparation(&mut tx, id, status.as_str(), error.as_deref()).await?;
        }
        let row =
            sqlx::query_as::<_, JobRow>("UPDATE jobs SET result = $2 WHERE id = $1 RETURNING *")
                .bind(id)
                .bind(result.map(|v| v.to_string()))
                .fetch_one(&mut *tx)
                .await?;
        let job = Job::try_from(row)?;
        events::insert(&mut *tx, id, now, status.as_str(), &status_event(&job)).await?;
        tx.commit().await?;
        Ok(Some(job))
    }

    /// Cancels a queued job at once; marks a running one for its worker to stop.
    pub async fn cancel(&self, id: i64, now: i64) -> Result<CancelOutcome> {
        let mut tx = self.db.begin().await?;
        let row = sqlx::query_as::<_, JobRow>(
            "UPDATE jobs SET cancel_requested = 1, updated_at = $2, \
               status = CASE WHEN status = 'queued' THEN 'canceled' ELSE status END, \
               finished_at = CASE WHEN status = 'queued' THEN $2 ELSE finished_at END \
             WHERE id = $1 AND status IN ('queued', 'running') \
             RETURNING *",
        )
        .bind(id)
        .bind(now)
        .fetch_optional(&mut *tx)
        .await?;
        let Some(row) = row else {
            drop(tx);
            return Ok(match self.get(id).await? {
                Some(j) => CancelOutcome::AlreadyFinished(Box::new(j)),
                None => CancelOutcome::NotFound,
            });
        };
        let job = Job::try_from(row)?;
        let out = if job.status == JobStatus::Canceled {
            events::insert(&mut *tx, id, now, "canceled", &status_event(&job)).await?;
            end_seed_replay(&mut tx, id, job.status).await?;
            crate::objects::end_preparation(&mut tx, id, job.status.as_str(), None).await?;
            CancelOutcome::Canceled(Box::new(job))
        } else {
            events::insert(&mut *tx, id, now, "cancel_requested", &status_event(&job)).await?;
            CancelOutcome::Requested(Box::new(job))
        };
        tx.commit().await?;
        Ok(out)
    }
}

pub(crate) async fn enqueue_in(tx: &mut sqlx::AnyConnection, new: NewJob, now: i64) -> Result<Job> {
    let row = sqlx::query_as::<_, JobRow>(
        "INSERT INTO jobs (kind, task, payload, status, max_attempts, created_at, updated_at) \
         VALUES ($1, $2, $3, 'queued', $4, $5, $5) RETURNING *",
    )
    .bind(new.kind.as_str())
    .bind(&new.task)
    .bind(new.payload.to_string())
    .bind(new.max_attempts.max(1))
    .bind(now)
    .fetch_one(&mut *tx)
    .await?;
    let job = Job::try_from(row)?;
    events::insert(&mut *tx, job.id, now, "queued", &status_event(&job)).await?;
    Ok(job)
}

/// A replay job that ended without a result leaves its seed `failed` (or `canceled`).
async fn end_seed_replay(
    tx: &mut sqlx::AnyConnection,
    job_id: i64,
    status: JobStatus,
) -> Result<()> {
    sqlx::query(
        "UPDATE seeds SET replay_status = $2 WHERE replay_job_id = $1 AND replay_status = 'pending'",
    )
    .bind(job_id)
    .bind(status.as_str())
    .execute(tx)
    .await?;
    Ok(())
}
