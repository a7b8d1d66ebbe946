//! Seeds: `POST /seeds` streams an MCAP body (raw, or the first file of a multipart form) to a
//! temp file under `data/tmp` with a size cap, validates it with the trajectory format's reader,
//! and renames it to `data/seeds/<sha256>.mcap`. A bad upload gets a 4xx and leaves nothing: the
//! temp file is deleted when the handler returns without persisting it. The replay runs in a
//! worker (`replay_seed` job queued with the record), since the server never links the simulator.

use std::path::PathBuf;
use std::str::FromStr;

use axum::Json;
use axum::body::{Body, Bytes};
use axum::extract::{FromRequest, Multipart, Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::Response;
use dexfly_core::Task;
use dexfly_dataset::DatasetError;
use dexfly_store::{NewSeed, Seed, now_ms};
use futures_util::{Stream, StreamExt};
use serde::Deserialize;
use sha2::{Digest, Sha256};
use tokio::io::AsyncWriteExt;
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiPath, ApiQuery, rejection};
use crate::files;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(upload_seed, list_seeds))
        .routes(routes!(get_seed))
        .routes(routes!(seed_file))
}

/// The multipart form of an upload (the schema only: the handler reads the form as a stream).
#[derive(Debug, ToSchema)]
#[allow(dead_code)]
pub struct UploadForm {
    /// The MCAP file.
    #[schema(value_type = String, format = Binary)]
    file: Vec<u8>,
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct UploadQuery {
    /// The task the seed must demonstrate (grasp, pour, lift, handover).
    task: Option<String>,
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct Page {
    #[param(default = 100)]
    limit: Option<i64>,
    offset: Option<i64>,
}

impl Page {
    pub fn get(&self) -> (i64, i64) {
        (
            self.limit.unwrap_or(100).clamp(1, 1000),
            self.offset.unwrap_or(0).max(0),
        )
    }
}

/// Stop reading an oversized body after this many bytes beyond the cap (the client still gets
/// its 413 once it has sent the rest, instead of a reset connection).
const DRAIN_BYTES: u64 = 64 * 1024 * 1024;

/// Upload a seed demonstration (MCAP).
#[utoipa::path(
    post,
    path = "/seeds",
    tag = "seeds",
    params(UploadQuery),
    request_body(
        description = "The MCAP file: the raw body, or the first file field of a multipart form",
        content(
            (Vec<u8> = "application/octet-stream"),
            (UploadForm = "multipart/form-data"),
        )
    ),
    responses(
        (status = 201, description = "Stored; its replay job is queued", body = Seed),
        (status = 400, description = "`bad_request`: a malformed multipart form, or one without a file field", body = ErrorBody),
        (status = 413, description = "`payload_too_large`: larger than `--max-upload-bytes`", body = ErrorBody),
        (status = 422, description = "`truncated_file`, `not_mcap`, `invalid_trajectory`, `task_mismatch`, `unknown_task`", body = ErrorBody),
        (status = 507, description = "`insufficient_storage`: the disk is full; nothing was stored", body = ErrorBody),
    ),
    security(("bearer" = []))
)]
async fn upload_seed(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<UploadQuery>,
    req: Request,
) -> ApiResult<(StatusCode, Json<Seed>)> {
    let task = q
        .task
        .as_deref()
        .map(|t| Task::from_str(t).map_err(|e| ApiError::new(Code::UnknownTask, e.to_string())))
        .transpose()?;
    let Upload {
        tmp, size, sha256, ..
    } = receive(&st, req, ".mcap").await?;
    if size == 0 {
        return Err(ApiError::new(Code::NotMcap, "the upload is empty"));
    }

    // Parse at the edge: the file becomes a validated Trajectory or a typed error.
    let path = tmp.path().to_owned();
    let traj = tokio::task::spawn_blocking(move || dexfly_dataset::read_trajectory(path))
        .await
        .map_err(|e| ApiError::internal("validating the upload", e))?
        .map_err(dataset_error)?;
    let meta = &traj.meta;
    if let Some(t) = task
        && t != meta.task
    {
        return Err(ApiError::new(
            Code::TaskMismatch,
            format!("the file is a {} demonstration, not {t}", meta.task),
        ));
    }
    let rel = format!("seeds/{sha256}.mcap");
    let dest = st.settings.data_dir.join(&rel);
    files::persist(tmp, &dest).await?;
    let (seed, _job) = st
        .store
        .seeds()
        .create(&NewSeed::of(&traj, rel, size, sha256), now_ms())
        .await?;
    tracing::info!(seed = seed.id, task = %seed.task, size, "seed stored");
    Ok((StatusCode::CREATED, Json(seed)))
}

/// An upload spooled to a synced temp file under `data/tmp` (deleted when dropped unless
/// persisted), with what the request said about it.
pub(crate) struct Upload {
    pub tmp: tempfile::NamedTempFile,
    pub size: u64,
    pub sha256: String,
    /// The body's media type, or the multipart file field's.
    pub content_type: Option<String>,
    /// The multipart file field's name.
    pub file_name: Option<String>,
}

/// Reads an upload: the raw body, or the first file field of a multipart form; 413 past the
/// server's cap, 400 for a form without a file.
pub(crate) async fn receive(st: &AppState, req: Request, suffix: &str) -> ApiResult<Upload> {
    let cap = st.settings.max_upload_bytes;
    let tmp = tempfile::Builder::new()
        .prefix("upload-")
        .suffix(suffix)
        .tempfile_in(st.settings.data_dir.join("tmp"))
        .map_err(|e| ApiError::io("creating the upload temp file", e))?;
    let file = tmp
        .as_file()
        .try_clone()
        .map_err(|e| ApiError::internal("opening the upload temp file", e))?;
    let mut file = tokio::fs::File::from_std(file);
    let (content_type, file_name, (size, sha256)) = if is_multipart(req.headers()) {
        let mut mp = Multipart::from_request(req, st)
            .await
            .map_err(|e| rejection(e.status(), e.body_text()))?;
        let field = loop {
            match mp
                .next_field()
                .await
                .map_err(|e| rejection(e.status(), e.body_text()))?
            {
                Some(f) if f.file_name().is_some() || f.name() == Some("file") => break f,
                Some(_) => continue,
                None => return Err(ApiError::bad_request("the form has no file field")),
            }
        };
        let (ct, name) = (
            field.content_type().map(str::to_owned),
            field.file_name().map(str::to_owned),
        );
        let field = field.map(|r| {
            r.map_err(|e| rejection(e.status(), format!("reading the upload: {}", e.body_text())))
        });
        (ct, name, spool(field, &mut file, cap).await?)
    } else {
        let ct = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .map(str::to_owned);
        let body = req
            .into_body()
            .into_data_stream()
            .map(|r| r.map_err(|e| ApiError::bad_request(format!("reading the upload: {e}"))));
        (ct, None, spool(body, &mut file, cap).await?)
    };
    file.sync_all()
        .await
        .map_err(|e| ApiError::io("syncing the upload", e))?;
    Ok(Upload {
        tmp,
        size,
        sha256,
        content_type,
        file_name,
    })
}

pub(crate) fn is_multipart(h: &HeaderMap) -> bool {
    h.get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("multipart/form-data"))
}

/// Writes the body to `file`, hashing it; 413 once past `cap`.
async fn spool<S>(body: S, file: &mut tokio::fs::File, cap: u64) -> ApiResult<(u64, String)>
where
    S: Stream<Item = ApiResult<Bytes>>,
{
    let mut body = std::pin::pin!(body);
    let mut hasher = Sha256::new();
    let mut size = 0u64;
    while let Some(chunk) = body.next().await {
        let chunk = chunk?;
        size += chunk.len() as u64;
        if size > cap {
            while size <= cap + DRAIN_BYTES {
                match body.next().await {
                    Some(Ok(c)) => size += c.len() as u64,
                    _ => break,
                }
            }
            return Err(ApiError::payload_too_large(cap));
        }
        hasher.update(&chunk);
        file.write_all(&chunk)
            .await
            .map_err(|e| ApiError::io("writing the upload", e))?;
    }
    Ok((size, hex::encode(hasher.finalize())))
}

fn dataset_error(e: DatasetError) -> ApiError {
    match e {
        DatasetError::Io { .. } => ApiError::internal("reading the upload", e),
        DatasetError::FileTooLarge { max, .. } => ApiError::payload_too_large(max),
        DatasetError::Truncated => ApiError::new(Code::TruncatedFile, e.to_string()),
        DatasetError::BadMagic => ApiError::new(Code::NotMcap, e.to_string()),
        e => ApiError::new(Code::InvalidTrajectory, e.to_string()),
    }
}

/// Seeds, newest first.
#[utoipa::path(get, path = "/seeds", tag = "seeds", params(Page),
    responses((status = 200, body = Vec<Seed>)))]
async fn list_seeds(
    State(st): State<AppState>,
    ApiQuery(p): ApiQuery<Page>,
) -> ApiResult<Json<Vec<Seed>>> {
    let (limit, offset) = p.get();
    Ok(Json(st.store.seeds().list(limit, offset).await?))
}

/// One seed, with its replay result once its replay job has finished.
#[utoipa::path(get, path = "/seeds/{id}", tag = "seeds", params(("id" = i64, Path)),
    responses((status = 200, body = Seed), (status = 404, description = "`not_found`", body = ErrorBody)))]
async fn get_seed(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Seed>> {
    st.store
        .seeds()
        .get(id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found(format!("seed {id}")))
}

/// The seed's MCAP file (Range and ETag supported).
#[utoipa::path(get, path = "/seeds/{id}/file", tag = "seeds", params(("id" = i64, Path)),
    responses((status = 200, content_type = "application/octet-stream", body = Vec<u8>),
              (status = 206, description = "The `Range` asked for"),
              (status = 304, description = "`If-None-Match` names the file's ETag (its SHA-256)"),
              (status = 404, description = "`not_found`", body = ErrorBody),
              (status = 416, description = "A `Range` outside the file")))]
async fn seed_file(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
) -> ApiResult<Response<Body>> {
    let seed = st
        .store
        .seeds()
        .get(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("seed {id}")))?;
    let path: PathBuf = st.data_path(&seed.path)?;
    files::serve(
        path,
        &seed.sha256,
        &format!("seed-{id}-{}.mcap", seed.task),
        &headers,
    )
    .await
}
