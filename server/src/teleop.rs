//! Teleoperated seeds over HTTP: `POST /seeds/hand-tracking` takes a recording of a person's
//! hands (`dexfly.hand-tracking/1` JSON or a Vuer `HAND_MOVE` log), checks it at the edge with
//! `dexfly-teleop` (frames, joints, units, the hands the task needs), stores it under
//! `data/hand_tracking/<sha256>` and queues a `retarget_seed` job; the worker retargets and
//! simulates it, and the seed appears in `/seeds` when the job finishes.

use std::str::FromStr;

use axum::Json;
use axum::extract::{Request, State};
use axum::http::StatusCode;
use dexfly_core::Task;
use dexfly_store::spec::{JobKind, JobPayload, Preset, RecordingFormat, RetargetSeedOverrides};
use dexfly_store::{Job, NewJob, now_ms};
use serde::Deserialize;
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::ApiQuery;
use crate::files;
use crate::seeds::{Upload, receive};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(upload_hand_tracking))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct HandTrackingQuery {
    /// The task the recording demonstrates (grasp, pour, lift, handover).
    task: Option<String>,
    /// `dexfly` (default): `dexfly.hand-tracking/1` JSON; `vuer`: a Vuer `HAND_MOVE` log.
    format: Option<String>,
    /// The scenario's object (default: the task's seed object): a built-in id or an upload's key.
    object: Option<String>,
    /// The scenario's environment (default 0).
    env: Option<u32>,
    /// The scenario's pose (default 0).
    pose: Option<u32>,
    /// α of the retargeting: robot hand size / the operator's (0.5–2, default 1).
    scale: Option<f32>,
}

/// The multipart form of a recording upload (the schema only).
#[derive(Debug, ToSchema)]
#[allow(dead_code)]
pub struct RecordingForm {
    /// The recording file.
    #[schema(value_type = String, format = Binary)]
    file: Vec<u8>,
}

/// Upload a hand-tracking recording; a worker retargets it into a seed.
#[utoipa::path(
    post,
    path = "/seeds/hand-tracking",
    tag = "seeds",
    params(HandTrackingQuery),
    request_body(
        description = "The recording: the raw body (a `dexfly.hand-tracking/1` document, or with `format=vuer` a Vuer log, one JSON event per line), or the first file field of a multipart form",
        content(
            (String = "application/json"),
            (RecordingForm = "multipart/form-data"),
        )
    ),
    responses(
        (status = 202, description = "Stored; its `retarget_seed` job is queued (the seed's id is in the job's result)", body = Job),
        (status = 400, description = "`bad_request`: a malformed multipart form", body = ErrorBody),
        (status = 413, description = "`payload_too_large`", body = ErrorBody),
        (status = 422, description = "`unknown_task`, `unsupported_format`, `invalid_overrides` (scale), `invalid_recording` (the message names the frame, hand, joint or field)", body = ErrorBody),
        (status = 507, description = "`insufficient_storage`", body = ErrorBody),
    ),
    security(("bearer" = []))
)]
async fn upload_hand_tracking(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<HandTrackingQuery>,
    req: Request,
) -> ApiResult<(StatusCode, Json<Job>)> {
    let task = match q.task.as_deref() {
        None => {
            return Err(ApiError::new(
                Code::UnknownTask,
                "say which task the recording demonstrates: ?task=grasp|pour|lift|handover",
            ));
        }
        Some(t) => {
            Task::from_str(t).map_err(|e| ApiError::new(Code::UnknownTask, e.to_string()))?
        }
    };
    let format = match q.format.as_deref() {
        None => RecordingFormat::default(),
        Some(f) => RecordingFormat::from_str(f)
            .map_err(|e| ApiError::new(Code::UnsupportedFormat, e.to_string()))?,
    };
    let scale = q.scale.unwrap_or(1.0);
    if !(scale.is_finite() && (0.5..=2.0).contains(&scale)) {
        return Err(ApiError::new(
            Code::InvalidOverrides,
            format!("scale {scale} is outside 0.5–2 (robot hand size / the operator's)"),
        ));
    }
    let Upload {
        tmp, size, sha256, ..
    } = receive(&st, req, ".json").await?;
    if size == 0 {
        return Err(ApiError::new(Code::InvalidRecording, "the upload is empty"));
    }
    let path = tmp.path().to_owned();
    let vuer = format == RecordingFormat::Vuer;
    let arms = task.robot().arms();
    let checked = tokio::task::spawn_blocking(move || -> Result<(usize, f64), String> {
        let bytes = std::fs::read(&path).map_err(|e| format!("reading the upload: {e}"))?;
        let rec = dexfly_teleop::recording::parse(&bytes, vuer).map_err(|e| e.to_string())?;
        rec.require_hands(arms).map_err(|e| e.to_string())?;
        Ok((rec.frames.len(), rec.duration_s()))
    })
    .await
    .map_err(|e| ApiError::internal("checking the recording", e))?;
    let (frames, duration_s) = checked.map_err(|m| ApiError::new(Code::InvalidRecording, m))?;
    let ext = if vuer { "jsonl" } else { "json" };
    let rel = format!("hand_tracking/{sha256}.{ext}");
    files::persist(tmp, &st.settings.data_dir.join(&rel)).await?;
    let payload = JobPayload {
        task,
        seed_ids: Vec::new(),
        preset: Preset::default(),
        overrides: serde_json::to_value(RetargetSeedOverrides {
            recording: rel,
            sha256,
            format,
            object: q.object,
            env: q.env.unwrap_or(0),
            pose: q.pose.unwrap_or(0),
            scale,
        })
        .map_err(|e| ApiError::internal("encoding a payload", e))?,
    };
    let job = st
        .store
        .jobs()
        .enqueue(
            NewJob {
                kind: JobKind::RetargetSeed,
                task: Some(task.as_str().into()),
                payload: serde_json::to_value(&payload)
                    .map_err(|e| ApiError::internal("encoding a payload", e))?,
                max_attempts: 3,
            },
            now_ms(),
        )
        .await?;
    tracing::info!(job = job.id, %task, frames, duration_s, size, "hand-tracking recording stored");
    Ok((StatusCode::ACCEPTED, Json(job)))
}
