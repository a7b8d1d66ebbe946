//! The failure browser: a job's failed A_EP attempts and rollouts with the success test's
//! reason, scenario and seed (`GET /jobs/{id}/failures`, counted per object and per scenario),
//! one failure (`GET /failures/{id}`), and its replay in the 3D viewer: `POST
//! /failures/{id}/replay` answers 200 when its trajectory is there (kept by the run, or
//! simulated again before) and otherwise queues a `replay_failure` job (202), which simulates
//! the attempt (or plays the rollout) again from its record; `GET /failures/{id}/replay` and `/frame` then draw it.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use dexfly_store::spec::ReplayFailureOverrides;
use dexfly_store::{
    Failure, FailureCount, FailureFilter, Job, JobKind, JobPayload, NewJob, now_ms,
};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, ErrorBody};
use crate::extract::{ApiPath, ApiQuery};
use crate::replay::{self, Replay, StoredFile};

/// One replay job at a time per failure: the check for an active one and the enqueue.
static QUEUE_LOCK: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(job_failures))
        .routes(routes!(get_failure))
        .routes(routes!(replay_failure, failure_replay))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct FailureQuery {
    /// `augment` (A_EP attempts) or `rollout`.
    stage: Option<String>,
    /// Object id.
    object: Option<String>,
    /// The condition missed (`lift_short`, …).
    kind: Option<String>,
    /// Environment id.
    env: Option<i64>,
    /// Pose id.
    pose: Option<i64>,
    #[param(default = 100)]
    limit: Option<i64>,
    offset: Option<i64>,
}

/// A job's failures: one page of them and the counts of all.
#[derive(Debug, Serialize, ToSchema)]
pub struct FailurePage {
    pub job_id: i64,
    /// Failures matching the query (every page).
    pub total: i64,
    pub items: Vec<Failure>,
    /// Every failure of the job counted per object and condition.
    pub by_object: Vec<FailureCount>,
    /// Every failure of the job counted per scenario (object, environment, pose) and
    /// condition, largest first.
    pub by_scenario: Vec<FailureCount>,
}

/// A failure's replay: ready (`replay` is the viewer's URL) or a job simulating it again.
#[derive(Debug, Serialize, ToSchema)]
pub struct FailureReplay {
    pub failure: Failure,
    /// `/api/v1/failures/{id}/replay` once the trajectory is there.
    pub replay: Option<String>,
    /// The `replay_failure` job simulating it (202).
    pub job: Option<Job>,
}

/// The failed A_EP attempts and rollouts of a job, with the success test's reason in words and
/// its condition (`kind`), scenario and seed; filtered, a page at a time, with the counts of all
/// of them per object and per scenario.
#[utoipa::path(get, path = "/jobs/{id}/failures", tag = "jobs",
    params(("id" = i64, Path), FailureQuery),
    responses((status = 200, body = FailurePage),
              (status = 404, description = "`not_found`: no such job", body = ErrorBody)))]
async fn job_failures(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<FailureQuery>,
) -> ApiResult<Json<FailurePage>> {
    if st.store.jobs().get(id).await?.is_none() {
        return Err(ApiError::not_found(format!("job {id}")));
    }
    let filter = FailureFilter {
        stage: q.stage,
        object_id: q.object,
        kind: q.kind,
        env_id: q.env,
        pose_id: q.pose,
    };
    let limit = q.limit.unwrap_or(100).clamp(1, 1000);
    let offset = q.offset.unwrap_or(0).max(0);
    let f = st.store.failures();
    let (items, total) = f.of_job(id, &filter, limit, offset).await?;
    Ok(Json(FailurePage {
        job_id: id,
        total,
        items,
        by_object: f.counts(id, false).await?,
        by_scenario: f.counts(id, true).await?,
    }))
}

async fn load(st: &AppState, id: i64) -> ApiResult<Failure> {
    st.store
        .failures()
        .get(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("failure {id}")))
}

/// One failure.
#[utoipa::path(get, path = "/failures/{id}", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, body = Failure), (status = 404, body = ErrorBody)))]
async fn get_failure(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<Failure>> {
    Ok(Json(load(&st, id).await?))
}

/// Make a failure replayable: 200 when its trajectory is there (kept by the run with
/// `keep_failed`, or simulated again before); otherwise 202 with the `replay_failure` job that
/// simulates it again from its seed and scenario (an A_EP attempt from the run's source demo and
/// configuration, a rollout with the iteration's policies): the same episode the run simulated.
#[utoipa::path(post, path = "/failures/{id}/replay", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, description = "the trajectory is there: `replay` names it", body = FailureReplay),
              (status = 202, description = "a `replay_failure` job simulates it again", body = FailureReplay),
              (status = 404, body = ErrorBody)),
    security(("bearer" = [])))]
async fn replay_failure(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<(StatusCode, Json<FailureReplay>)> {
    let failure = load(&st, id).await?;
    if failure.replayable {
        return Ok((
            StatusCode::OK,
            Json(FailureReplay {
                replay: Some(format!("/api/v1/failures/{id}/replay")),
                failure,
                job: None,
            }),
        ));
    }
    let _guard = QUEUE_LOCK.lock().await;
    let jobs = st.store.jobs();
    if let Some(job) = jobs.active_replay(id).await? {
        return Ok((
            StatusCode::ACCEPTED,
            Json(FailureReplay {
                failure,
                replay: None,
                job: Some(job),
            }),
        ));
    }
    let origin = jobs
        .get(failure.job_id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("job {}", failure.job_id)))?;
    let objects: Vec<String> = origin
        .payload
        .pointer("/overrides/objects")
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .unwrap_or_default();
    let record: serde_json::Value = serde_json::from_str(&failure.record)
        .map_err(|e| ApiError::internal("a stored failure record", e))?;
    let task = origin
        .task
        .as_deref()
        .map(replay::parse_task)
        .transpose()?
        .ok_or_else(|| ApiError::internal("a failure's job", "no task"))?;
    let ov = ReplayFailureOverrides {
        failure_id: id,
        stage: failure.stage.clone(),
        dir: failure.dir.clone(),
        record,
        objects,
    };
    let payload = JobPayload {
        task,
        seed_ids: Vec::new(),
        preset: Default::default(),
        overrides: serde_json::to_value(&ov)
            .map_err(|e| ApiError::internal("encoding replay overrides", e))?,
    };
    let job = jobs
        .enqueue(
            NewJob {
                kind: JobKind::ReplayFailure,
                task: Some(task.as_str().into()),
                payload: serde_json::to_value(&payload)
                    .map_err(|e| ApiError::internal("encoding a payload", e))?,
                max_attempts: 2,
            },
            now_ms(),
        )
        .await?;
    tracing::info!(job = job.id, failure = id, "failure replay queued");
    Ok((
        StatusCode::ACCEPTED,
        Json(FailureReplay {
            failure,
            replay: None,
            job: Some(job),
        }),
    ))
}

/// The failure's file (404 until it is replayable).
pub async fn stored_failure(st: &AppState, id: i64) -> ApiResult<StoredFile> {
    let f = load(st, id).await?;
    let job = st
        .store
        .jobs()
        .get(f.job_id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("job {}", f.job_id)))?;
    let Some(path) = f.file else {
        return Err(ApiError::not_found(format!(
            "failure {id}'s trajectory (POST /failures/{id}/replay makes it)"
        )));
    };
    let task = job
        .task
        .as_deref()
        .map(replay::parse_task)
        .transpose()?
        .ok_or_else(|| ApiError::internal("a failure's job", "no task"))?;
    Ok(StoredFile {
        // The file is written once and never replaced: its path names its version.
        sha256: format!("failure:{path}"),
        path,
        task,
        steps: usize::try_from(f.steps).unwrap_or(0),
    })
}

/// A failed attempt as a light replay for the 3D viewer (the form of
/// `/trajectories/{id}/replay`); 404 until `POST /failures/{id}/replay` has made it.
#[utoipa::path(get, path = "/failures/{id}/replay", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, body = Replay), (status = 404, body = ErrorBody)))]
async fn failure_replay(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<Replay>> {
    replay::load(&st, &stored_failure(&st, id).await?.path).await
}
