//! Imports: a LeRobot v3.0 dataset (a tar of its folder, as `/datasets/{id}/archive?format=lerobot`
//! serves one) or a robomimic HDF5 file whose features follow this project's layout becomes a
//! dataset, or one of its episodes a seed. The server checks the headers at the edge with
//! `dexfly-formats` (no data is read): anything that does not fit is a 422 naming the first
//! mismatching feature and stores nothing. What fits is kept under `data/imports/<sha256>/`
//! and an `import` job reads it (`dexfly_export::import` in the worker).

use std::path::{Path, PathBuf};

use axum::Json;
use axum::extract::{Request, State};
use axum::http::StatusCode;
use dexfly_core::Task;
use dexfly_formats::{FormatError, InspectOptions, Inspected};
use dexfly_store::spec::ImportOverrides;
use dexfly_store::{Job, JobKind, JobPayload, NewJob, now_ms};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::ApiQuery;
use crate::seeds::{Upload, receive};
use crate::untar::{self, UntarError};

const HDF5_MAGIC: &[u8] = b"\x89HDF\r\n\x1a\n";

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(create_import))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ImportQuery {
    /// `dataset` (every episode; the default) or `seed` (episode `episode`).
    #[serde(rename = "as")]
    #[param(rename = "as")]
    target: Option<String>,
    /// The episode a seed import takes (default 0).
    episode: Option<usize>,
    /// The task to check against (default: the one the file records, else the one whose layout
    /// fits).
    task: Option<String>,
    /// For files without this project's metadata: the scenario's object (default: the task's
    /// seed object), environment and pose.
    object: Option<String>,
    env: Option<u32>,
    pose: Option<u32>,
}

/// An accepted import: its job and what the headers said.
#[derive(Debug, Serialize, ToSchema)]
pub struct ImportAccepted {
    pub job: Job,
    /// `lerobot` or `hdf5`.
    pub format: String,
    pub task: String,
    pub episodes: usize,
    pub frames: u64,
    /// The features that will be imported.
    pub features: Vec<String>,
    /// Features that will not be, with why (camera frames: exports render them again).
    pub ignored: Vec<String>,
    /// Written by this project's exports: each episode's own metadata is restored.
    pub dexfly_meta: bool,
}

fn invalid(m: impl Into<String>) -> ApiError {
    ApiError::new(Code::InvalidImport, m)
}

/// A header check's refusal, with the upload's folder shown as "the upload".
fn format_error(e: FormatError, dir: &Path) -> ApiError {
    let msg = e
        .to_string()
        .replace(&dir.display().to_string(), "the upload");
    match e {
        FormatError::Mismatch { .. } | FormatError::UnsupportedVersion { .. } => {
            ApiError::new(Code::ImportMismatch, msg)
        }
        _ => invalid(msg),
    }
}

/// Import a dataset or one episode as a seed: the body is a robomimic HDF5 file or a tar of a
/// LeRobot v3.0 dataset folder (raw, or the first file field of a multipart form). Its headers are
/// checked against the task's layout at once; the `import` job then reads the data.
#[utoipa::path(post, path = "/imports", tag = "datasets", params(ImportQuery),
    request_body(description = "An HDF5 file, or a tar of a LeRobot v3.0 dataset folder",
        content((Vec<u8> = "application/octet-stream"))),
    responses((status = 202, description = "checked; the import job is queued", body = ImportAccepted),
              (status = 413, description = "`payload_too_large`", body = ErrorBody),
              (status = 422, description = "`import_mismatch`: the first feature that does not fit the layout (`observation.state: 57 dimensions, …`); `invalid_import`: neither format, a damaged tar, a task the layouts cannot tell apart, an episode out of range; `unknown_task`", body = ErrorBody)),
    security(("bearer" = [])))]
async fn create_import(
    State(st): State<AppState>,
    ApiQuery(q): ApiQuery<ImportQuery>,
    req: Request,
) -> ApiResult<(StatusCode, Json<ImportAccepted>)> {
    let task = q
        .task
        .as_deref()
        .map(|t| {
            t.parse::<Task>()
                .map_err(|e| ApiError::new(Code::UnknownTask, e.to_string()))
        })
        .transpose()?;
    let target = q.target.clone().unwrap_or_else(|| "dataset".into());
    if target != "dataset" && target != "seed" {
        return Err(invalid(format!(
            "as={target:?}: an import makes a `dataset` or a `seed`"
        )));
    }
    let Upload {
        tmp, size, sha256, ..
    } = receive(&st, req, ".import").await?;
    if size == 0 {
        return Err(invalid("the upload is empty"));
    }
    let rel_dir = format!("imports/{sha256}");
    let dir = st.settings.data_dir.join(&rel_dir);
    let cap = st.settings.max_upload_bytes.saturating_mul(4);
    let tmp_path = tmp.path().to_owned();
    let dir2 = dir.clone();
    // Unpacked beside its final place, then renamed: a refused or broken upload leaves nothing.
    let inspected =
        tokio::task::spawn_blocking(move || unpack_and_inspect(&tmp_path, &dir2, cap, task))
            .await
            .map_err(|e| ApiError::internal("checking an import", e))??;
    drop(tmp);
    let episode = q.episode.unwrap_or(0);
    if target == "seed" && episode >= inspected.episodes {
        return Err(invalid(format!(
            "episode {episode} asked for, the dataset has {} (0..{})",
            inspected.episodes,
            inspected.episodes.saturating_sub(1)
        )));
    }
    let input = inspected
        .path
        .strip_prefix(&st.settings.data_dir)
        .map_err(|e| ApiError::internal("an import's path", e))?
        .to_string_lossy()
        .into_owned();
    let ov = ImportOverrides {
        input,
        target: target.clone(),
        episode,
        object: q.object.clone(),
        env: q.env.unwrap_or(0),
        pose: q.pose.unwrap_or(0),
    };
    let payload = JobPayload {
        task: inspected.task,
        seed_ids: Vec::new(),
        preset: Default::default(),
        overrides: serde_json::to_value(&ov)
            .map_err(|e| ApiError::internal("encoding import overrides", e))?,
    };
    let job = st
        .store
        .jobs()
        .enqueue(
            NewJob {
                kind: JobKind::Import,
                task: Some(inspected.task.as_str().into()),
                payload: serde_json::to_value(&payload)
                    .map_err(|e| ApiError::internal("encoding a payload", e))?,
                max_attempts: 3,
            },
            now_ms(),
        )
        .await?;
    tracing::info!(job = job.id, format = %inspected.format, episodes = inspected.episodes, %target, "import queued");
    Ok((
        StatusCode::ACCEPTED,
        Json(ImportAccepted {
            job,
            format: inspected.format.as_str().into(),
            task: inspected.task.as_str().into(),
            episodes: inspected.episodes,
            frames: inspected.frames,
            features: inspected.features,
            ignored: inspected.ignored,
            dexfly_meta: inspected.dexfly_meta,
        }),
    ))
}

/// The upload at `tmp` unpacked (a tar) or copied (HDF5) to `dir` and checked. An upload seen
/// before (same SHA-256) is checked where it already is.
fn unpack_and_inspect(
    tmp: &Path,
    dir: &Path,
    cap: u64,
    task: Option<Task>,
) -> ApiResult<Inspected> {
    let opts = InspectOptions { task };
    if dir.exists() {
        let root = dataset_root(dir).unwrap_or_else(|| dir.to_owned());
        return dexfly_formats::inspect(&root, &opts).map_err(|e| format_error(e, dir));
    }
    let mut head = Vec::with_capacity(512);
    {
        use std::io::Read;
        let f = std::fs::File::open(tmp).map_err(|e| ApiError::io("reading an import", e))?;
        f.take(512)
            .read_to_end(&mut head)
            .map_err(|e| ApiError::io("reading an import", e))?;
    }
    let parent = dir.parent().unwrap_or(dir);
    std::fs::create_dir_all(parent).map_err(|e| ApiError::io("creating data/imports", e))?;
    let staging = tempfile::Builder::new()
        .prefix(".import-")
        .tempdir_in(parent)
        .map_err(|e| ApiError::io("creating an import folder", e))?;
    if head.starts_with(HDF5_MAGIC) {
        std::fs::copy(tmp, staging.path().join(dexfly_formats::HDF5_FILE_NAME))
            .map_err(|e| ApiError::io("storing an import", e))?;
    } else if untar::is_tar(&head) {
        untar::extract(tmp, staging.path(), cap).map_err(|e| match e {
            UntarError::Refused(m) => invalid(m),
            UntarError::Io(e) => ApiError::io("unpacking an import", e),
        })?;
    } else {
        return Err(invalid(
            "the upload is neither an HDF5 file nor a tar of a LeRobot dataset folder",
        ));
    }
    let root = dataset_root(staging.path()).unwrap_or_else(|| staging.path().to_owned());
    let mut inspected =
        dexfly_formats::inspect(&root, &opts).map_err(|e| format_error(e, staging.path()))?;
    let kept = staging.keep();
    // The same place in the published folder (one request's, or another's that stored the same
    // bytes meanwhile).
    inspected.path = dir.join(
        inspected
            .path
            .strip_prefix(&kept)
            .map_err(|e| ApiError::internal("an import's path", e))?,
    );
    if let Err(e) = std::fs::rename(&kept, dir) {
        let _ = std::fs::remove_dir_all(&kept);
        if !dir.exists() {
            return Err(ApiError::io("storing an import", e));
        }
    }
    Ok(inspected)
}

/// What to inspect in an unpacked upload: the folder holding `meta/info.json` (LeRobot) or the
/// one `.hdf5`/`.h5` file (an HDF5 archive's `dataset.hdf5`), in `dir` itself or one folder down
/// (a tar of the folder, as the server's archives are).
fn dataset_root(dir: &Path) -> Option<PathBuf> {
    let here = |d: &Path| -> Option<PathBuf> {
        if d.join(dexfly_formats::lerobot::INFO_FILE).is_file() {
            return Some(d.to_owned());
        }
        let h5: Vec<PathBuf> = std::fs::read_dir(d)
            .ok()?
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.is_file()
                    && p.extension().is_some_and(|x| {
                        x.eq_ignore_ascii_case("hdf5") || x.eq_ignore_ascii_case("h5")
                    })
            })
            .collect();
        (h5.len() == 1).then(|| h5[0].clone())
    };
    if let Some(p) = here(dir) {
        return Some(p);
    }
    let subdirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    match subdirs.as_slice() {
        [one] => here(one),
        _ => None,
    }
}
