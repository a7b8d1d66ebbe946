//! Jobs: create (validated into a `JobPayload`), list, get, cancel, the SSE event stream and the
//! reports a job wrote. Every public kind is validated here the way the worker will read it
//! (the `*Overrides` types of dexfly-store), so a queued job never fails on its own payload.

use std::collections::VecDeque;
use std::convert::Infallible;
use std::str::FromStr;
use std::time::Duration;

use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use axum::response::sse::{Event, KeepAlive, Sse};
use dexfly_core::Task;
use dexfly_store::spec::Preset;
use dexfly_store::{
    AugmentOverrides, BaselineOverrides, Callback, CancelOutcome, EvaluateOverrides,
    ExportOverrides, FlywheelOverrides, Job, JobEvent, JobKind, JobPayload, JobStatus, NewJob,
    now_ms,
};
use futures_util::Stream;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::callbacks;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiJson, ApiPath, ApiQuery};
use crate::files;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_job, list_jobs))
        .routes(routes!(get_job))
        .routes(routes!(job_callbacks))
        .routes(routes!(cancel_job))
        .routes(routes!(job_events))
        .routes(routes!(job_report))
        .routes(routes!(job_report_html))
}

/// A job request.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct JobRequest {
    /// flywheel, augment, evaluate, baseline or export (`export` joins a queued or running
    /// export of the same dataset and format instead of queuing a second one).
    kind: JobKind,
    /// grasp, pour, lift or handover.
    task: String,
    /// Seeds to start from (`/seeds/{id}`).
    #[serde(default, deserialize_with = "int64_list")]
    seed_ids: Vec<i64>,
    /// smoke, quick or paper (default smoke).
    preset: Option<String>,
    /// Kind-specific overrides; for augment the fields of `AugmentOverrides`.
    #[schema(value_type = Option<Object>)]
    overrides: Option<serde_json::Value>,
    /// Claims allowed before a job whose worker keeps dying is failed (default 3, kept within
    /// 1..=20).
    #[serde(default, deserialize_with = "int64_opt")]
    max_attempts: Option<i64>,
    /// An `http://` or `https://` URL that the server POSTs a signed JSON summary to when the
    /// job ends (succeeded, failed or canceled), retrying with backoff (docs/callbacks.md).
    callback_url: Option<String>,
    /// The HMAC-SHA256 key of the callback's `X-Dexfly-Signature` (16–256 printable ASCII
    /// characters); without it one is made and shown once, in this request's answer.
    callback_secret: Option<String>,
}

/// A queued job, and with a `callback_url` its delivery and signing secret (shown only here).
#[derive(Debug, Serialize, ToSchema)]
pub struct QueuedJob {
    #[serde(flatten)]
    pub job: Job,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub callback: Option<NewCallback>,
}

/// A callback as registered, with its secret.
#[derive(Debug, Serialize, ToSchema)]
pub struct NewCallback {
    #[serde(flatten)]
    pub delivery: Callback,
    /// The signing key (the one given, or the one made): keep it to check signatures.
    pub secret: String,
}

/// JSON has one number type, and JSON Schema's `integer` includes `3.0`: an id or count written
/// with a zero fraction is that integer; anything else outside int64 is refused.
///
/// serde_json's default float parser may land one ulp off the literal (`2251799813685247.0`
/// reads as `…247.25`), so a value within two ulps of an integer counts as that integer.
fn int64(n: &serde_json::Number) -> Option<i64> {
    const LIMIT: f64 = 9_223_372_036_854_775_808.0; // 2^63
    n.as_i64().or_else(|| {
        let f = n.as_f64()?;
        let r = f.round();
        ((f - r).abs() <= 2.0 * f64::EPSILON * f.abs() && (-LIMIT..LIMIT).contains(&r))
            .then_some(r as i64)
    })
}

pub(crate) fn int64_list<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<i64>, D::Error> {
    Vec::<serde_json::Number>::deserialize(d)?
        .iter()
        .map(|n| int64(n).ok_or_else(|| serde::de::Error::custom(format!("{n} is not an int64"))))
        .collect()
}

pub(crate) fn int64_list_opt<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<Vec<i64>>, D::Error> {
    Option::<Vec<serde_json::Number>>::deserialize(d)?
        .map(|v| {
            v.iter()
                .map(|n| {
                    int64(n).ok_or_else(|| serde::de::Error::custom(format!("{n} is not an int64")))
                })
                .collect()
        })
        .transpose()
}

pub(crate) fn int64_opt<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<i64>, D::Error> {
    Option::<serde_json::Number>::deserialize(d)?
        .map(|n| int64(&n).ok_or_else(|| serde::de::Error::custom(format!("{n} is not an int64"))))
        .transpose()
}

/// Queue a job.
#[utoipa::path(post, path = "/jobs", tag = "jobs", request_body = JobRequest,
    responses((status = 202, body = QueuedJob),
              (status = 409, description = "`run_not_finished`: an evaluate job's `run_job` has not succeeded", body = ErrorBody),
              (status = 422, description = "`unsupported_kind`, `unknown_task`, `unknown_preset`, `unknown_seed`, `unknown_job`, `unknown_dataset`, `task_mismatch`, `invalid_overrides`, `empty_dataset`, `invalid_callback`", body = ErrorBody)),
    security(("bearer" = [])))]
async fn create_job(
    State(st): State<AppState>,
    ApiJson(req): ApiJson<JobRequest>,
) -> ApiResult<(StatusCode, Json<QueuedJob>)> {
    let callback = match &req.callback_url {
        Some(url) => {
            callbacks::check_url(url)?;
            Some((
                url.clone(),
                callbacks::secret_or_new(req.callback_secret.clone())?,
            ))
        }
        None if req.callback_secret.is_some() => {
            return Err(ApiError::new(
                Code::InvalidCallback,
                "callback_secret without a callback_url",
            ));
        }
        None => None,
    };
    let (job, callback) = queue(&st, req, callback).await?;
    tracing::info!(job = job.id, kind = %job.kind, callback = callback.is_some(), "job queued");
    Ok((StatusCode::ACCEPTED, Json(QueuedJob { job, callback })))
}

/// The job a checked request queues (or, for an export, joins), with its callback registered.
async fn queue(
    st: &AppState,
    req: JobRequest,
    callback: Option<(String, String)>,
) -> ApiResult<(Job, Option<NewCallback>)> {
    let with = |delivery: Callback, secret: String| NewCallback { delivery, secret };
    if matches!(
        req.kind,
        JobKind::ReplaySeed
            | JobKind::PrepareObject
            | JobKind::RetargetSeed
            | JobKind::Teleop
            | JobKind::ReplayFailure
            | JobKind::Import
    ) {
        return Err(ApiError::new(
            Code::UnsupportedKind,
            format!(
                "{} jobs are queued by uploads (POST /seeds, POST /objects, POST \
                 /seeds/hand-tracking, POST /imports), live sessions (POST /teleop/sessions) \
                 and replays (POST /failures/{{id}}/replay), not by POST /jobs",
                req.kind
            ),
        ));
    }
    let task =
        Task::from_str(&req.task).map_err(|e| ApiError::new(Code::UnknownTask, e.to_string()))?;
    let preset = match req.preset.as_deref() {
        None => Preset::default(),
        Some(p) => p
            .parse::<Preset>()
            .map_err(|e| ApiError::new(Code::UnknownPreset, e.to_string()))?,
    };
    match req.kind {
        JobKind::Evaluate => {}
        JobKind::Export if !req.seed_ids.is_empty() => {
            return Err(ApiError::new(
                Code::InvalidOverrides,
                "an export job takes no seeds: overrides.dataset_id names its dataset",
            ));
        }
        JobKind::Export => {}
        _ if req.seed_ids.is_empty() => {
            return Err(ApiError::new(
                Code::UnknownSeed,
                "seed_ids must name at least one seed",
            ));
        }
        JobKind::Flywheel | JobKind::Baseline if req.seed_ids.len() > 1 => {
            return Err(ApiError::new(
                Code::InvalidOverrides,
                format!("a {} job starts from exactly one seed", req.kind),
            ));
        }
        _ => {}
    }
    for &id in &req.seed_ids {
        let seed = st
            .store
            .seeds()
            .get(id)
            .await?
            .ok_or_else(|| ApiError::new(Code::UnknownSeed, format!("no seed {id}")))?;
        if seed.task != task.as_str() {
            return Err(ApiError::new(
                Code::TaskMismatch,
                format!("seed {id} is a {} demonstration, not {task}", seed.task),
            ));
        }
    }
    let overrides = req.overrides.unwrap_or(serde_json::Value::Null);
    let invalid = |e: String| ApiError::new(Code::InvalidOverrides, e);
    match req.kind {
        JobKind::Augment => {
            AugmentOverrides::parse(&overrides).map_err(invalid)?;
        }
        JobKind::Flywheel => {
            FlywheelOverrides::parse(&overrides).map_err(invalid)?;
        }
        JobKind::Baseline => {
            BaselineOverrides::parse(&overrides).map_err(invalid)?;
        }
        JobKind::Evaluate => {
            let o = EvaluateOverrides::parse(&overrides).map_err(invalid)?;
            let run =
                st.store.jobs().get(o.run_job).await?.ok_or_else(|| {
                    ApiError::new(Code::UnknownJob, format!("no job {}", o.run_job))
                })?;
            if !matches!(run.kind, JobKind::Flywheel | JobKind::Baseline) {
                return Err(ApiError::new(
                    Code::UnknownJob,
                    format!(
                        "job {} is a {} job, not a flywheel or baseline run",
                        run.id, run.kind
                    ),
                ));
            }
            if run.task.as_deref() != Some(task.as_str()) {
                return Err(ApiError::new(
                    Code::TaskMismatch,
                    format!("job {} is not a {task} run", run.id),
                ));
            }
            if run.status != JobStatus::Succeeded {
                return Err(ApiError::new(
                    Code::RunNotFinished,
                    format!("job {} is {}, not succeeded", run.id, run.status),
                ));
            }
        }
        JobKind::Export => {
            // One build per export: a request for an export already queued or running joins
            // that job, like the archive route does.
            let o = ExportOverrides::parse(&overrides).map_err(invalid)?;
            let ds = st
                .store
                .datasets()
                .summary(o.dataset_id)
                .await?
                .ok_or_else(|| {
                    ApiError::new(Code::UnknownDataset, format!("no dataset {}", o.dataset_id))
                })?;
            if ds.dataset.task != task.as_str() {
                return Err(ApiError::new(
                    Code::TaskMismatch,
                    format!(
                        "dataset {} is a {} dataset, not {task}",
                        o.dataset_id, ds.dataset.task
                    ),
                ));
            }
            let max_attempts = req.max_attempts.unwrap_or(3).clamp(1, 20);
            let job = crate::exports::queue(st, &ds, o, max_attempts).await?;
            let cb = match callback {
                Some((url, secret)) => Some(with(
                    st.store
                        .callbacks()
                        .add(job.id, &url, &secret, now_ms())
                        .await?,
                    secret,
                )),
                None => None,
            };
            return Ok((job, cb));
        }
        JobKind::ReplaySeed
        | JobKind::PrepareObject
        | JobKind::RetargetSeed
        | JobKind::Teleop
        | JobKind::ReplayFailure
        | JobKind::Import => {}
    }
    let payload = JobPayload {
        task,
        seed_ids: req.seed_ids,
        preset,
        overrides,
    };
    let new = NewJob {
        kind: req.kind,
        task: Some(task.as_str().into()),
        payload: serde_json::to_value(&payload)
            .map_err(|e| ApiError::internal("encoding a payload", e))?,
        max_attempts: req.max_attempts.unwrap_or(3).clamp(1, 20),
    };
    Ok(match callback {
        None => (st.store.jobs().enqueue(new, now_ms()).await?, None),
        Some((url, secret)) => {
            let (job, cb) = st
                .store
                .callbacks()
                .enqueue_job(new, &url, &secret, now_ms())
                .await?;
            (job, Some(with(cb, secret)))
        }
    })
}

/// A job's callbacks: where each is sent, whether it was delivered, its tries and last answer.
#[utoipa::path(get, path = "/jobs/{id}/callbacks", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, body = Vec<Callback>), (status = 404, body = ErrorBody)))]
async fn job_callbacks(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<Vec<Callback>>> {
    load(&st, id).await?;
    Ok(Json(st.store.callbacks().of_job(id).await?))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct JobListQuery {
    /// queued, running, succeeded, failed or canceled.
    status: Option<String>,
    limit: Option<i64>,
    offset: Option<i64>,
}

/// Jobs, newest first.
#[utoipa::path(get, path = "/jobs", tag = "jobs", params(JobListQuery),
    responses((status = 200, body = Vec<Job>), (status = 400, body = ErrorBody)))]
async fn list_jobs(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<JobListQuery>,
) -> ApiResult<Json<Vec<Job>>> {
    let status = q
        .status
        .as_deref()
        .map(JobStatus::from_str)
        .transpose()
        .map_err(ApiError::bad_request)?;
    let limit = q.limit.unwrap_or(100).clamp(1, 1000);
    let offset = q.offset.unwrap_or(0).max(0);
    Ok(Json(st.store.jobs().list(status, limit, offset).await?))
}

async fn load(st: &AppState, id: i64) -> ApiResult<Job> {
    st.store
        .jobs()
        .get(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("job {id}")))
}

/// One job: status, stage, iteration, progress, error, result.
#[utoipa::path(get, path = "/jobs/{id}", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, body = Job), (status = 404, body = ErrorBody)))]
async fn get_job(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Job>> {
    Ok(Json(load(&st, id).await?))
}

/// Cancel: a queued job ends at once (200); a running one stops within one heartbeat (202).
#[utoipa::path(post, path = "/jobs/{id}/cancel", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, body = Job), (status = 202, body = Job), (status = 404, body = ErrorBody),
              (status = 409, description = "`job_finished`: the job has already ended", body = ErrorBody)),
    security(("bearer" = [])))]
async fn cancel_job(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<(StatusCode, Json<Job>)> {
    match st.store.jobs().cancel(id, now_ms()).await? {
        CancelOutcome::Canceled(j) => Ok((StatusCode::OK, Json(*j))),
        CancelOutcome::Requested(j) => Ok((StatusCode::ACCEPTED, Json(*j))),
        CancelOutcome::AlreadyFinished(j) => Err(ApiError::new(
            Code::JobFinished,
            format!("job {id} already ended ({})", j.status),
        )),
        CancelOutcome::NotFound => Err(ApiError::not_found(format!("job {id}"))),
    }
}

struct Tail {
    st: AppState,
    job_id: i64,
    after: i64,
    buf: VecDeque<JobEvent>,
    /// The job ended: one more read of the log, then the stream ends.
    last_read: bool,
    done: bool,
}

/// The job's event log as Server-Sent Events (`event:` = the event kind, `data:` = the event as
/// JSON, `id:` = its id; resumes after `Last-Event-ID`). The stream ends after the job's final
/// event (succeeded, failed or canceled).
#[utoipa::path(get, path = "/jobs/{id}/events", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, content_type = "text/event-stream", body = JobEvent), (status = 404, body = ErrorBody)))]
async fn job_events(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
) -> ApiResult<Sse<impl Stream<Item = Result<Event, Infallible>>>> {
    load(&st, id).await?;
    let after = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<i64>().ok())
        .unwrap_or(0);
    let tail = Tail {
        st,
        job_id: id,
        after,
        buf: VecDeque::new(),
        last_read: false,
        done: false,
    };
    let stream = futures_util::stream::unfold(tail, |mut t| async move {
        loop {
            if let Some(ev) = t.buf.pop_front() {
                let event = Event::default()
                    .id(ev.id.to_string())
                    .event(ev.kind.clone())
                    .json_data(&ev)
                    .unwrap_or_else(|_| Event::default().comment("unencodable event"));
                return Some((Ok(event), t));
            }
            if t.done || *t.st.shutdown.borrow() {
                return None;
            }
            let events = match t.st.store.events().after(t.job_id, t.after, 256).await {
                Ok(e) => e,
                Err(e) => {
                    tracing::error!(error = %e, job = t.job_id, "event stream read failed");
                    return None;
                }
            };
            if let Some(last) = events.last() {
                t.after = last.id;
                t.buf.extend(events);
                continue;
            }
            if t.last_read {
                t.done = true;
                continue;
            }
            match t.st.store.jobs().get(t.job_id).await {
                Ok(Some(j)) if j.status.is_terminal() => {
                    // Its final event commits with the status: read the log once more.
                    t.last_read = true;
                    continue;
                }
                Ok(Some(_)) => {}
                _ => return None,
            }
            let mut shutdown = t.st.shutdown.clone();
            tokio::select! {
                _ = tokio::time::sleep(t.st.settings.sse_poll) => {}
                _ = shutdown.changed() => {}
            }
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

async fn report_file(st: &AppState, id: i64, key: &str) -> ApiResult<Response<Body>> {
    let job = load(st, id).await?;
    let rel = job
        .result
        .as_ref()
        .and_then(|r| r.get(key))
        .and_then(|v| v.as_str())
        .ok_or_else(|| ApiError::not_found(format!("report of job {id}")))?;
    files::serve_inline(st.data_path(rel)?).await
}

/// The report (JSON) a finished job wrote.
#[utoipa::path(get, path = "/jobs/{id}/report", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, content_type = "application/json", body = Object), (status = 404, body = ErrorBody)))]
async fn job_report(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Response<Body>> {
    report_file(&st, id, "report_json").await
}

/// The report (HTML) a finished job wrote.
#[utoipa::path(get, path = "/jobs/{id}/report.html", tag = "jobs", params(("id" = i64, Path)),
    responses((status = 200, content_type = "text/html", body = String), (status = 404, body = ErrorBody)))]
async fn job_report_html(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Response<Body>> {
    report_file(&st, id, "report_html").await
}

#[cfg(test)]
mod tests {
    use super::int64;

    fn num(s: &str) -> serde_json::Number {
        serde_json::from_str(s).unwrap()
    }

    #[test]
    fn integral_numbers_are_int64_and_fractions_are_not() {
        assert_eq!(int64(&num("3")), Some(3));
        assert_eq!(int64(&num("3.0")), Some(3));
        assert_eq!(int64(&num("-7.0")), Some(-7));
        // Parsed one ulp off by serde_json's default float parser (schemathesis found it).
        assert_eq!(
            int64(&num("2251799813685247.0")),
            Some(2_251_799_813_685_247)
        );
        assert_eq!(int64(&num("3.5")), None);
        assert_eq!(int64(&num("0.5")), None);
        assert_eq!(int64(&num("1e300")), None);
    }
}
