//! Datasets and trajectories: listings with filters, single-file downloads (Range, ETag) and
//! whole-dataset archives streamed as tar.

use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, Response};
use dexfly_store::{Dataset, DatasetSummary, TrajectoryFilter, TrajectoryRecord};
use serde::Deserialize;
use utoipa::IntoParams;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiPath, ApiQuery};
use crate::files::{self, TarMember};
use crate::seeds::Page;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_datasets))
        .routes(routes!(get_dataset))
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

/// A dataset: O, E, P, configurations, trajectory and success counts, scenarios.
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
}

/// The whole dataset as one streamed tar: `dataset.json` (the records) and `trajectories/*.mcap`;
/// or, with `format=lerobot|hdf5`, its export (built once on first request, then kept under
/// `data/exports/`: a stored dataset never changes).
#[utoipa::path(get, path = "/datasets/{id}/archive", tag = "datasets",
    params(("id" = i64, Path), ArchiveQuery),
    responses((status = 200, content_type = "application/x-tar", body = Vec<u8>), (status = 404, body = ErrorBody),
              (status = 422, description = "`unsupported_format`, `empty_dataset` (an export of a dataset without trajectories)", body = ErrorBody)))]
async fn dataset_archive(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<ArchiveQuery>,
) -> ApiResult<Response<Body>> {
    let format = match q.format.as_deref().unwrap_or("mcap") {
        "mcap" => None,
        f => Some(f.parse::<dexfly_export::Format>().map_err(|_| {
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
    let all = TrajectoryFilter {
        limit: i64::MAX,
        ..Default::default()
    };
    let trajectories = st.store.datasets().trajectories(id, &all).await?;
    if let Some(format) = format {
        return export_archive(&st, id, format, &trajectories).await;
    }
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
        let size = tokio::fs::metadata(&path)
            .await
            .map_err(|e| ApiError::internal("stat of a trajectory file", e))?
            .len();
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
        });
    }
    Ok(files::tar_response(members, &root))
}

/// Serialises export builds: two first requests for one export must not both build it.
static EXPORT_LOCK: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// The `format` export of dataset `id` (whose `trajectories` the caller listed) as a streamed
/// tar of its folder.
async fn export_archive(
    st: &AppState,
    id: i64,
    format: dexfly_export::Format,
    trajectories: &[TrajectoryRecord],
) -> ApiResult<Response<Body>> {
    if trajectories.is_empty() {
        return Err(ApiError::new(
            Code::EmptyDataset,
            format!("dataset {id} has no trajectories to export"),
        ));
    }
    let name = format!("dataset-{id}-{}", format.as_str());
    let dir = st.data_path(&format!("exports/{name}"))?;
    {
        let _guard = EXPORT_LOCK.lock().await;
        if !dir.is_dir() {
            let files = trajectories
                .iter()
                .map(|t| st.data_path(&t.path))
                .collect::<ApiResult<Vec<_>>>()?;
            let root = st.settings.data_dir.clone();
            let out = dir.clone();
            let report = tokio::task::spawn_blocking(move || {
                let options = dexfly_export::ExportOptions {
                    // Leave a core to the server's other requests.
                    threads: 1,
                    ..Default::default()
                };
                dexfly_export::export_files(&root, files, format, &out, &options, &|_, _| {})
            })
            .await
            .map_err(|e| ApiError::internal("export task", e))?
            .map_err(|e| ApiError::internal("exporting the dataset", e))?;
            tracing::info!(
                dataset = id,
                format = format.as_str(),
                episodes = report.episodes,
                frames = report.frames,
                wall_s = report.wall_s,
                "export built"
            );
        }
    }
    let mut members = Vec::new();
    let mut stack = vec![dir.clone()];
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
                    .strip_prefix(&dir)
                    .map_err(|e| ApiError::internal("export path", e))?;
                members.push(TarMember::File {
                    name: format!("{name}/{}", rel.to_string_lossy()),
                    path,
                    size: meta.len(),
                });
            }
        }
    }
    members.sort_by(|a, b| a.name().cmp(b.name()));
    Ok(files::tar_response(members, &name))
}
