//! Datasets and trajectories: listings with filters, single-file downloads (Range, ETag) and
//! whole-dataset archives streamed as tar.

use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, Response, StatusCode};
use dexfly_store::spec::{ExportFormat, ExportOverrides};
use dexfly_store::{Dataset, DatasetSummary, Job, TrajectoryFilter, TrajectoryRecord};
use serde::Deserialize;
use utoipa::IntoParams;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::derive::{self, DatasetDeleted, DeriveRequest};
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiJson, ApiPath, ApiQuery};
use crate::files::{self, TarMember};
use crate::seeds::Page;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_datasets, derive_datasets))
        .routes(routes!(get_dataset, delete_dataset))
        .routes(routes!(list_trajectories))
        .routes(routes!(get_trajectory))
        .routes(routes!(trajectory_file))
        .routes(routes!(dataset_archive))
}

/// Datasets, newest first.
#[utoipa::path(get, path = "/datasets", tag = "datasets", params(Page),
    responses((status = 200, body = Vec<Dataset>)))]
async fn list_datasets(
    State(st): State<AppState>,
    ApiQuery(p): ApiQuery<Page>,
) -> ApiResult<Json<Vec<Dataset>>> {
    let (limit, offset) = p.get();
    Ok(Json(st.store.datasets().list(limit, offset).await?))
}

/// Derive datasets from stored ones: `filter` (one parent's trajectories matching `select`),
/// `merge` (two or more parents of one task), `split` (one parent's scenarios into a train and a
/// validation dataset, none in both) or `sample` (at most `per_scenario` trajectories of each
/// scenario). Nothing is copied on disk: a derived dataset's trajectories are its parents'
/// files. It has its own counts, scenarios, lineage (`lineage.parents`, the parent's
/// `lineage.children`), archive and exports. Answers the new datasets (a split: train, then
/// validation).
#[utoipa::path(post, path = "/datasets", tag = "datasets", request_body = DeriveRequest,
    responses((status = 201, body = Vec<DatasetSummary>),
              (status = 422, description = "`invalid_derivation` (fields that do not fit the operation, a selection naming a value the parent lacks), `empty_selection` (nothing would be kept; a split of one scenario), `unknown_dataset`, `unknown_task`, `task_mismatch` (a merge across tasks), `empty_dataset`", body = ErrorBody)),
    security(("bearer" = [])))]
async fn derive_datasets(
    State(st): State<AppState>,
    ApiJson(req): ApiJson<DeriveRequest>,
) -> ApiResult<(StatusCode, Json<Vec<DatasetSummary>>)> {
    let made = derive::derive(&st.store, &req).await?;
    let ids: Vec<i64> = made.iter().map(|d| d.dataset.id).collect();
    tracing::info!(op = ?req.op, parents = ?req.parents, made = ?ids, "derived datasets");
    Ok((StatusCode::CREATED, Json(made)))
}

/// Delete a dataset: its rows, the trajectory files no other dataset references (a derived
/// dataset's parent keeps the files its children use, and the other way round) and its exports.
/// Refused with 409 `dataset_in_use` while a queued or running job uses it. The producing job's
/// other outputs (reports, checkpoints) stay with the job.
#[utoipa::path(delete, path = "/datasets/{id}", tag = "datasets", params(("id" = i64, Path)),
    responses((status = 200, body = DatasetDeleted),
              (status = 404, description = "`not_found`", body = ErrorBody),
              (status = 409, description = "`dataset_in_use`: a queued or running job uses it (the message names the jobs)", body = ErrorBody)),
    security(("bearer" = [])))]
async fn delete_dataset(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<DatasetDeleted>> {
    let d = derive::delete(&st.store, &st.settings.data_dir, id).await?;
    tracing::info!(
        dataset = id,
        files_removed = d.files_removed,
        files_kept = d.files_kept,
        "dataset deleted"
    );
    Ok(Json(d))
}

/// A dataset: O, E, P, configurations, trajectory and success counts, scenarios, lineage.
#[utoipa::path(get, path = "/datasets/{id}", tag = "datasets", params(("id" = i64, Path)),
    responses((status = 200, body = DatasetSummary), (status = 404, body = ErrorBody)))]
async fn get_dataset(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<DatasetSummary>> {
    st.store
        .datasets()
        .summary(id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found(format!("dataset {id}")))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct TrajectoryQuery {
    /// Object id.
    object: Option<String>,
    /// Environment id.
    env: Option<i64>,
    success: Option<bool>,
    limit: Option<i64>,
    offset: Option<i64>,
}

/// Trajectories of a dataset, filtered.
#[utoipa::path(get, path = "/datasets/{id}/trajectories", tag = "datasets",
    params(("id" = i64, Path), TrajectoryQuery),
    responses((status = 200, body = Vec<TrajectoryRecord>), (status = 404, body = ErrorBody)))]
async fn list_trajectories(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<TrajectoryQuery>,
) -> ApiResult<Json<Vec<TrajectoryRecord>>> {
    if st.store.datasets().get(id).await?.is_none() {
        return Err(ApiError::not_found(format!("dataset {id}")));
    }
    let f = TrajectoryFilter {
        object: q.object,
        env: q.env,
        success: q.success,
        limit: q.limit.unwrap_or(1000).clamp(1, 10_000),
        offset: q.offset.unwrap_or(0).max(0),
    };
    Ok(Json(st.store.datasets().trajectories(id, &f).await?))
}

async fn load_trajectory(st: &AppState, id: i64) -> ApiResult<TrajectoryRecord> {
    st.store
        .datasets()
        .trajectory(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("trajectory {id}")))
}

/// One trajectory's metadata.
#[utoipa::path(get, path = "/trajectories/{id}", tag = "datasets", params(("id" = i64, Path)),
    responses((status = 200, body = TrajectoryRecord), (status = 404, body = ErrorBody)))]
async fn get_trajectory(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<TrajectoryRecord>> {
    Ok(Json(load_trajectory(&st, id).await?))
}

/// The trajectory's MCAP file; `Range` gives 206, the ETag is its SHA-256.
#[utoipa::path(get, path = "/trajectories/{id}/file", tag = "datasets", params(("id" = i64, Path)),
    responses((status = 200, content_type = "application/octet-stream", body = Vec<u8>),
              (status = 206, description = "The `Range` asked for"),
              (status = 304, description = "`If-None-Match` names the file's ETag (its SHA-256)"),
              (status = 404, description = "`not_found`", body = ErrorBody),
              (status = 416, description = "A `Range` outside the file")))]
async fn trajectory_file(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    headers: HeaderMap,
) -> ApiResult<Response<Body>> {
    let t = load_trajectory(&st, id).await?;
    let path = st.data_path(&t.path)?;
    files::serve(path, &t.sha256, &format!("{}.mcap", t.name), &headers).await
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ArchiveQuery {
    /// mcap (default: the trajectory files plus dataset.json), lerobot (a LeRobot v3.0 dataset
    /// folder) or hdf5 (a robomimic HDF5 file).
    format: Option<String>,
    /// With lerobot or hdf5: cameras rendered into the export, comma-separated (e.g.
    /// `front,wrist`); each camera list is its own export.
    cameras: Option<String>,
    /// With cameras: image width and height in pixels (default 224).
    image_size: Option<u32>,
}

/// The whole dataset as one streamed tar: `dataset.json` (the records) and `trajectories/*.mcap`
/// (byte ranges and a strong ETag, so an interrupted download resumes);
/// or, with `format=lerobot|hdf5`, its export. An export is built once by an `export` job of
/// the worker and kept under `data/exports/` (a stored dataset never changes): until it exists
/// the answer is 202 with that job (queued by the first request, joined by later ones); ask
/// again when it has succeeded.
#[utoipa::path(get, path = "/datasets/{id}/archive", tag = "datasets",
    params(("id" = i64, Path), ArchiveQuery),
    responses((status = 200, content_type = "application/x-tar", body = Vec<u8>),
              (status = 206, description = "The `Range` asked for (the ETag names the archive's bytes: resume with `If-Range`)"),
              (status = 304, description = "`If-None-Match` names the archive's ETag"),
              (status = 416, description = "A `Range` outside the archive"),
              (status = 202, description = "The export is being built: the `export` job building it", body = Job,
               headers(("Location" = String, description = "The job's URL"),
                       ("Retry-After" = u32, description = "Seconds to wait before asking again"))),
              (status = 404, body = ErrorBody),
              (status = 422, description = "`unsupported_format`, `empty_dataset` (an export of a dataset without trajectories), `unknown_camera` (a camera the dataset's task does not have), `invalid_overrides` (a bad camera list or image size)", body = ErrorBody)))]
async fn dataset_archive(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<ArchiveQuery>,
    headers: HeaderMap,
) -> ApiResult<Response<Body>> {
    let format = match q.format.as_deref().unwrap_or("mcap") {
        "mcap" => None,
        f => Some(f.parse::<ExportFormat>().map_err(|_| {
            ApiError::new(
                Code::UnsupportedFormat,
                format!("unknown format `{f}` (mcap, lerobot or hdf5)"),
            )
        })?),
    };
    let ds = st
        .store
        .datasets()
        .summary(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("dataset {id}")))?;
    let cameras: Vec<String> = q
        .cameras
        .iter()
        .flat_map(|c| c.split(','))
        .map(|c| c.trim().to_owned())
        .filter(|c| !c.is_empty())
        .collect();
    let Some(format) = format else {
        if !cameras.is_empty() || q.image_size.is_some() {
            return Err(ApiError::new(
                Code::InvalidOverrides,
                "cameras and image_size go with format=lerobot or format=hdf5",
            ));
        }
        return mcap_archive(&st, &ds, &headers).await;
    };
    let ov = ExportOverrides {
        dataset_id: id,
        format,
        cameras,
        image_size: q.image_size,
    };
    crate::exports::archive(&st, &ds, ov, &headers).await
}

/// The dataset's own files as a tar: `dataset.json` and `trajectories/*.mcap`.
async fn mcap_archive(
    st: &AppState,
    ds: &DatasetSummary,
    headers: &HeaderMap,
) -> ApiResult<Response<Body>> {
    let id = ds.dataset.id;
    let trajectories = st.store.datasets().all_trajectories(id).await?;
    let root = format!("dataset-{id}");
    let manifest = serde_json::to_vec_pretty(&serde_json::json!({
        "dataset": ds,
        "trajectories": trajectories,
    }))
    .map_err(|e| ApiError::internal("encoding dataset.json", e))?;
    let mut members = vec![TarMember::Bytes {
        name: format!("{root}/dataset.json"),
        data: manifest,
    }];
    for t in &trajectories {
        let path = st.data_path(&t.path)?;
        let meta = tokio::fs::metadata(&path)
            .await
            .map_err(|e| ApiError::internal("stat of a trajectory file", e))?;
        let size = meta.len();
        if size != t.size_bytes as u64 {
            return Err(ApiError::Internal(format!(
                "trajectory {} is {size} bytes on disk, {} recorded",
                t.id, t.size_bytes
            )));
        }
        members.push(TarMember::File {
            name: format!("{root}/trajectories/{}.mcap", t.name),
            path,
            size,
            mtime: files::mtime_s(&meta),
        });
    }
    Ok(files::tar_response(members, &root, headers))
}
