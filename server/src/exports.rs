//! Dataset exports (LeRobot v3.0, robomimic HDF5). The server builds none: an `export` job of
//! `dexfly-worker` writes `data/exports/dataset-<id>-<format>/` (with cameras
//! `dataset-<id>-<format>-<camera>+…-<size>/`) once, published by one rename,
//! and the server streams that folder as a tar. Until it exists, `GET
//! /datasets/{id}/archive?format=` answers 202 with the job building it (queued on the first
//! request, joined by the ones after), so arrow, parquet and libhdf5 stay out of this process.

use axum::Json;
use axum::body::Body;
use axum::http::{Response, StatusCode, header};
use axum::response::IntoResponse;
use dexfly_store::{DatasetSummary, ExportOverrides, Job, JobKind, JobPayload, NewJob, now_ms};

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code};
use crate::files::{self, TarMember};

/// Seconds a client is told to wait before asking for an export again.
pub const RETRY_AFTER_S: u32 = 2;

/// The `format` export of `ds`: the finished folder as a streamed tar (200), or 202 with the
/// `export` job that is building it, its URL in `Location`.
pub async fn archive(
    st: &AppState,
    ds: &DatasetSummary,
    ov: ExportOverrides,
    headers: &axum::http::HeaderMap,
) -> ApiResult<Response<Body>> {
    let dir = st.data_path(&ov.rel_dir())?;
    if dir.is_dir() {
        return stream_folder(&dir, &ov.dir_name(), headers).await;
    }
    let job = queue(st, ds, ov, 3).await?;
    Ok((
        StatusCode::ACCEPTED,
        [
            (header::LOCATION, format!("/api/v1/jobs/{}", job.id)),
            (header::RETRY_AFTER, RETRY_AFTER_S.to_string()),
        ],
        Json(job),
    )
        .into_response())
}

/// Serialises find-or-queue: two first requests for one export join one job (the build itself
/// runs in a worker, outside this lock).
static QUEUE_LOCK: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// The queued or running `export` job building `ov` of `ds`, queuing one if there is none.
/// The cameras must be ones the dataset's task has.
pub async fn queue(
    st: &AppState,
    ds: &DatasetSummary,
    ov: ExportOverrides,
    max_attempts: i64,
) -> ApiResult<Job> {
    let id = ds.dataset.id;
    let format = ov.format;
    if ds.trajectories == 0 {
        return Err(ApiError::new(
            Code::EmptyDataset,
            format!("dataset {id} has no trajectories to export"),
        ));
    }
    let task = ds
        .dataset
        .task
        .parse::<dexfly_core::Task>()
        .map_err(|e| ApiError::internal("a stored dataset's task", e))?;
    ov.check()
        .map_err(|e| ApiError::new(Code::InvalidOverrides, e))?;
    let cams = dexfly_render::CameraCatalog::bundled();
    let known = cams.names(task);
    if let Some(c) = ov.cameras.iter().find(|c| !known.contains(&c.as_str())) {
        return Err(ApiError::new(
            Code::UnknownCamera,
            format!(
                "a {task} dataset has no camera `{c}` (it has: {})",
                known.join(", ")
            ),
        ));
    }
    let _guard = QUEUE_LOCK.lock().await;
    let jobs = st.store.jobs();
    if let Some(job) = jobs.active_export(&ov).await? {
        return Ok(job);
    }
    let overrides = serde_json::to_value(&ov)
        .map_err(|e| ApiError::internal("encoding export overrides", e))?;
    let payload = JobPayload {
        task,
        seed_ids: Vec::new(),
        preset: Default::default(),
        overrides,
    };
    let job = jobs
        .enqueue(
            NewJob {
                kind: JobKind::Export,
                task: Some(task.as_str().into()),
                payload: serde_json::to_value(&payload)
                    .map_err(|e| ApiError::internal("encoding a payload", e))?,
                max_attempts,
            },
            now_ms(),
        )
        .await?;
    tracing::info!(job = job.id, dataset = id, %format, "export job queued");
    Ok(job)
}

/// A finished export folder as a tar whose members sit under `name/`, in name order.
async fn stream_folder(
    dir: &std::path::Path,
    name: &str,
    headers: &axum::http::HeaderMap,
) -> ApiResult<Response<Body>> {
    let mut members = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let mut entries = tokio::fs::read_dir(&d)
            .await
            .map_err(|e| ApiError::internal("listing an export", e))?;
        while let Some(e) = entries
            .next_entry()
            .await
            .map_err(|e| ApiError::internal("listing an export", e))?
        {
            let path = e.path();
            let meta = e
                .metadata()
                .await
                .map_err(|e| ApiError::internal("stat in an export", e))?;
            if meta.is_dir() {
                stack.push(path);
            } else if meta.is_file() {
                let rel = path
                    .strip_prefix(dir)
                    .map_err(|e| ApiError::internal("export path", e))?;
                members.push(TarMember::File {
                    name: format!("{name}/{}", rel.to_string_lossy()),
                    path,
                    size: meta.len(),
                    mtime: files::mtime_s(&meta),
                });
            }
        }
    }
    members.sort_by(|a, b| a.name().cmp(b.name()));
    Ok(files::tar_response(members, name, headers))
}
