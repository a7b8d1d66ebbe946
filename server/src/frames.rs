//! Camera images on request: a stored trajectory's (or seed's) step drawn by `dexfly-render`
//! from the scene and frame poses the file carries, in the look of its environment, and a
//! dataset's contact sheet (first and last frame of its first trajectories). Stored files never
//! change, so every image is cached twice: in memory here ([`FrameCache`], bounded) and in the
//! browser (ETag, `Cache-Control`). Rendering is CPU work: it runs on the blocking pool, at most
//! one render per core at once.

use std::collections::HashMap;
use std::hash::Hash;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, LazyLock, Mutex};

use axum::body::{Body, Bytes};
use axum::extract::State;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::Response;
use dexfly_core::{EnvId, Task, Trajectory};
use dexfly_render::{CameraCatalog, Frame, RenderOptions, Scene};
use dexfly_store::TrajectoryFilter;
use serde::Deserialize;
use sha2::{Digest, Sha256};
use utoipa::IntoParams;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::environments;
use crate::error::{ApiError, ApiResult, Code, ErrorBody};
use crate::extract::{ApiPath, ApiQuery};
use crate::files;
use crate::replay::{self, StoredFile};

/// Largest image side the server renders (the renderer itself goes to 4096).
pub const MAX_IMAGE_SIZE: u32 = 1024;
/// Smallest image side (the renderer's own floor).
pub const MIN_IMAGE_SIZE: u32 = 8;
/// Trajectories a contact sheet shows: the first ones of `/datasets/{id}/trajectories`.
pub const SHEET_ROWS: usize = 12;
/// Side of one image on a contact sheet, pixels.
pub const SHEET_CELL: u32 = 112;
/// White between a contact sheet's images, and the width of its success strip, pixels.
const SHEET_GAP: usize = 2;
const SHEET_STRIP: usize = 4;
/// Memory the rendered PNGs may hold (a 224 px frame is 30–60 KB).
const PNG_CACHE_BYTES: usize = 64 << 20;
/// Parsed files kept for the next frame of the same trajectory (a viewer asks for many).
const FILE_CACHE_ENTRIES: usize = 4;
/// How long a browser may reuse an image without asking again.
const CACHE_CONTROL: &str = "private, max-age=3600";

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(trajectory_frame))
        .routes(routes!(failure_frame))
        .routes(routes!(seed_frame))
        .routes(routes!(dataset_contact_sheet))
}

static CAMERAS: LazyLock<CameraCatalog> = LazyLock::new(CameraCatalog::bundled);

/// Every camera of the catalog (for the OpenAPI document's `camera` enum).
pub fn all_camera_names() -> Vec<String> {
    CAMERAS.cameras.keys().cloned().collect()
}

/// The cameras `task` may render, its default (the policy's view) first.
pub fn cameras(task: Task) -> Vec<String> {
    CAMERAS.names(task).into_iter().map(str::to_owned).collect()
}

/// The task's default camera.
pub fn default_camera(task: Task) -> ApiResult<String> {
    cameras(task)
        .into_iter()
        .next()
        .ok_or_else(|| ApiError::Internal(format!("the camera catalog has no camera for {task}")))
}

/// The camera asked for, or the task's default; 422 `unknown_camera` for one the task lacks.
fn camera_name(task: Task, asked: Option<String>) -> ApiResult<String> {
    let Some(name) = asked else {
        return default_camera(task);
    };
    let known = cameras(task);
    if known.contains(&name) {
        return Ok(name);
    }
    Err(ApiError::new(
        Code::UnknownCamera,
        format!(
            "task {task} has no camera `{name}` (it has: {})",
            known.join(", ")
        ),
    ))
}

/// The image side asked for, or the catalog's `image_size`; 400 outside 8..=1024.
pub fn image_size(asked: Option<u32>) -> ApiResult<u32> {
    let size = asked.unwrap_or(CAMERAS.image_size);
    if (MIN_IMAGE_SIZE..=MAX_IMAGE_SIZE).contains(&size) {
        Ok(size)
    } else {
        Err(ApiError::bad_request(format!(
            "size {size} outside {MIN_IMAGE_SIZE}..={MAX_IMAGE_SIZE}"
        )))
    }
}

/// A trajectory read back, with its scene built once for all the frames drawn from it.
#[derive(Debug)]
pub struct Loaded {
    pub traj: Trajectory,
    pub scene: Scene,
}

impl Loaded {
    pub fn new(traj: Trajectory) -> Result<Loaded, dexfly_render::Error> {
        let scene = Scene::new(&traj.meta.scene, &traj.meta.frame_names)?;
        Ok(Loaded { traj, scene })
    }
}

/// A renderer error as the client sees it: a file the renderer cannot place is 422
/// `not_renderable`; anything else is the server's (500).
fn render_error(e: dexfly_render::Error) -> ApiError {
    use dexfly_render::Error as E;
    match e {
        E::UnknownCamera { .. } => ApiError::new(Code::UnknownCamera, e.to_string()),
        E::ImageSize(_) => ApiError::bad_request(e.to_string()),
        E::UnknownFrame { .. } | E::MissingFrames { .. } => {
            ApiError::new(Code::NotRenderable, e.to_string())
        }
        e => ApiError::internal("rendering a camera frame", e),
    }
}

/// Step `step` of `l` from camera `camera` at `size` × `size`, in environment `env`'s look and
/// camera jitter.
pub fn render_frame(
    l: &Loaded,
    step: usize,
    camera: &str,
    size: u32,
    env: EnvId,
) -> ApiResult<Frame> {
    let steps = l.traj.steps.len();
    let s = l
        .traj
        .steps
        .get(step)
        .ok_or_else(|| step_out_of_range(step, steps))?;
    if s.frames.is_empty() {
        return Err(ApiError::new(
            Code::NotRenderable,
            "the file recorded no frame poses: nothing to place the scene with",
        ));
    }
    let look = environments::look(env).ok_or_else(|| {
        ApiError::new(
            Code::NotRenderable,
            format!("environment {} has no look in the catalog", env.0),
        )
    })?;
    let cam = CAMERAS
        .camera(l.traj.meta.task, camera, env, size)
        .map_err(render_error)?;
    dexfly_render::render(&l.scene, &s.frames, look, &cam, &RenderOptions::default())
        .map_err(render_error)
}

/// [`render_frame`] as a PNG.
pub fn render_png(
    l: &Loaded,
    step: usize,
    camera: &str,
    size: u32,
    env: EnvId,
) -> ApiResult<Vec<u8>> {
    render_frame(l, step, camera, size, env)?
        .png()
        .map_err(|e| ApiError::internal("encoding a PNG", e))
}

fn step_out_of_range(step: usize, steps: usize) -> ApiError {
    ApiError::new(
        Code::StepOutOfRange,
        format!(
            "step {step} is past the trajectory's last step {}",
            steps.saturating_sub(1)
        ),
    )
}

/// A map bounded by the total weight of its values; the least recently used go first.
#[derive(Debug)]
struct Lru<K, V> {
    map: HashMap<K, (V, usize, u64)>,
    weight: usize,
    max_weight: usize,
    tick: u64,
}

impl<K: Eq + Hash + Clone, V: Clone> Lru<K, V> {
    fn new(max_weight: usize) -> Self {
        Lru {
            map: HashMap::new(),
            weight: 0,
            max_weight,
            tick: 0,
        }
    }

    fn get(&mut self, k: &K) -> Option<V> {
        self.tick += 1;
        let e = self.map.get_mut(k)?;
        e.2 = self.tick;
        Some(e.0.clone())
    }

    /// Keeps `v` unless it alone outweighs the bound. Eviction scans the map: it holds at most
    /// a few thousand entries.
    fn insert(&mut self, k: K, v: V, weight: usize) {
        if weight > self.max_weight {
            return;
        }
        self.tick += 1;
        if let Some((_, w, _)) = self.map.insert(k, (v, weight, self.tick)) {
            self.weight -= w;
        }
        self.weight += weight;
        while self.weight > self.max_weight {
            let Some(oldest) = self
                .map
                .iter()
                .min_by_key(|(_, (_, _, t))| *t)
                .map(|(k, _)| k.clone())
            else {
                break;
            };
            if let Some((_, w, _)) = self.map.remove(&oldest) {
                self.weight -= w;
            }
        }
    }
}

/// The server's rendered images and recently parsed files, shared by every request.
pub struct FrameCache {
    pngs: Mutex<Lru<String, Bytes>>,
    files: Mutex<Lru<String, Arc<Loaded>>>,
    /// One render per core at once: a burst of large frames queues instead of taking every
    /// blocking thread.
    slots: tokio::sync::Semaphore,
    renders: AtomicU64,
    reads: AtomicU64,
}

impl std::fmt::Debug for FrameCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameCache")
            .field("renders", &self.renders())
            .field("reads", &self.reads())
            .finish_non_exhaustive()
    }
}

impl Default for FrameCache {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        FrameCache {
            pngs: Mutex::new(Lru::new(PNG_CACHE_BYTES)),
            files: Mutex::new(Lru::new(FILE_CACHE_ENTRIES)),
            slots: tokio::sync::Semaphore::new(cores),
            renders: AtomicU64::new(0),
            reads: AtomicU64::new(0),
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl FrameCache {
    /// Images made so far (a cache hit makes none).
    pub fn renders(&self) -> u64 {
        self.renders.load(Ordering::Relaxed)
    }

    /// Trajectory files parsed so far.
    pub fn reads(&self) -> u64 {
        self.reads.load(Ordering::Relaxed)
    }

    /// The stored file with content `sha256` at `path`, parsed (or from the cache). Blocking.
    fn file(&self, sha256: &str, path: &std::path::Path) -> ApiResult<Arc<Loaded>> {
        if let Some(l) = lock(&self.files).get(&sha256.to_owned()) {
            return Ok(l);
        }
        let l = Arc::new(read(&self.reads, path)?);
        lock(&self.files).insert(sha256.to_owned(), l.clone(), 1);
        Ok(l)
    }
}

/// Reads and prepares a stored file. It was validated when it was stored, so a read failure is
/// the server's problem (500).
fn read(counter: &AtomicU64, path: &std::path::Path) -> ApiResult<Loaded> {
    let traj = dexfly_dataset::read_trajectory(path)
        .map_err(|e| ApiError::internal("reading a stored trajectory", e))?;
    counter.fetch_add(1, Ordering::Relaxed);
    Loaded::new(traj).map_err(render_error)
}

/// What every image depends on besides its cache key: the catalogs, the reference scene and
/// the renderer's version. Part of each ETag, so a new build does not answer 304 for old pixels.
static RENDER_INPUTS: LazyLock<Sha256> = LazyLock::new(|| {
    let mut h = Sha256::new();
    h.update(environments::ENVIRONMENTS_JSON);
    h.update(dexfly_render::CAMERAS_JSON);
    h.update(environments::REFERENCE_SEED);
    h.update(env!("CARGO_PKG_VERSION"));
    h
});

fn etag_of(key: &str) -> String {
    let mut h = RENDER_INPUTS.clone();
    h.update(key);
    format!("\"{}\"", &hex::encode(h.finalize())[..32])
}

fn image_response(status: StatusCode, etag: &str, body: Bytes) -> ApiResult<Response> {
    let mut b = Response::builder()
        .status(status)
        .header(
            header::CACHE_CONTROL,
            HeaderValue::from_static(CACHE_CONTROL),
        )
        .header(header::ETAG, etag);
    if status == StatusCode::OK {
        b = b.header(header::CONTENT_TYPE, "image/png");
    }
    b.body(Body::from(body))
        .map_err(|e| ApiError::internal("building a response", e))
}

/// The PNG cached under `key`, or made by `make` on the blocking pool and cached; 304 when
/// `If-None-Match` already names it.
pub async fn cached_png(
    st: &AppState,
    key: &str,
    headers: &HeaderMap,
    make: impl FnOnce() -> ApiResult<Vec<u8>> + Send + 'static,
) -> ApiResult<Response> {
    let etag = etag_of(key);
    if files::if_none_match(headers, &etag) {
        return image_response(StatusCode::NOT_MODIFIED, &etag, Bytes::new());
    }
    let cache = &st.frames;
    let key = key.to_owned();
    if let Some(png) = lock(&cache.pngs).get(&key) {
        return image_response(StatusCode::OK, &etag, png);
    }
    let _slot = cache
        .slots
        .acquire()
        .await
        .map_err(|e| ApiError::internal("waiting for a render slot", e))?;
    // Another request may have made it while this one waited.
    if let Some(png) = lock(&cache.pngs).get(&key) {
        return image_response(StatusCode::OK, &etag, png);
    }
    let png = Bytes::from(
        tokio::task::spawn_blocking(make)
            .await
            .map_err(|e| ApiError::internal("rendering a camera frame", e))??,
    );
    cache.renders.fetch_add(1, Ordering::Relaxed);
    lock(&cache.pngs).insert(key, png.clone(), png.len());
    image_response(StatusCode::OK, &etag, png)
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct FrameQuery {
    /// One of the task's cameras (`cameras` of the replay); the task's default camera (`front`
    /// for grasp and pour, `top` for lift and handover) if left out.
    camera: Option<String>,
    /// Control step, 0-based (default 0).
    #[param(minimum = 0, maximum = 2_147_483_647)]
    step: Option<u32>,
    /// Width and height in pixels (default: the camera catalog's `image_size`, 224).
    #[param(minimum = 8, maximum = 1024)]
    size: Option<u32>,
}

async fn frame(
    st: &AppState,
    file: StoredFile,
    q: FrameQuery,
    headers: &HeaderMap,
) -> ApiResult<Response> {
    let camera = camera_name(file.task, q.camera)?;
    let size = image_size(q.size)?;
    let step = q.step.unwrap_or(0) as usize;
    if step >= file.steps {
        return Err(step_out_of_range(step, file.steps));
    }
    let key = format!("frame/{}/{camera}/{step}/{size}", file.sha256);
    let path = st.data_path(&file.path)?;
    let cache = st.frames.clone();
    cached_png(st, &key, headers, move || {
        let l = cache.file(&file.sha256, &path)?;
        render_png(&l, step, &camera, size, l.traj.meta.scenario.env_id)
    })
    .await
}

/// One camera image (RGB PNG) of a trajectory's step, rendered from the scene and frame poses
/// the file carries in its environment's look. Cached; ETag and `Cache-Control` let a browser
/// keep it.
#[utoipa::path(get, path = "/trajectories/{id}/frame", tag = "datasets",
    params(("id" = i64, Path), FrameQuery),
    responses((status = 200, content_type = "image/png", body = Vec<u8>),
              (status = 304, description = "`If-None-Match` names the image's ETag"),
              (status = 404, body = ErrorBody),
              (status = 422, description = "`unknown_camera`, `step_out_of_range`, \
                                            `not_renderable` (no frame poses recorded)", body = ErrorBody)))]
async fn trajectory_frame(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<FrameQuery>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let file = replay::stored_trajectory(&st, id).await?;
    frame(&st, file, q, &headers).await
}

/// One camera image of a seed demonstration's step (as `/trajectories/{id}/frame`).
#[utoipa::path(get, path = "/seeds/{id}/frame", tag = "seeds",
    params(("id" = i64, Path), FrameQuery),
    responses((status = 200, content_type = "image/png", body = Vec<u8>),
              (status = 304, description = "`If-None-Match` names the image's ETag"),
              (status = 404, body = ErrorBody),
              (status = 422, description = "`unknown_camera`, `step_out_of_range`, \
                                            `not_renderable` (no frame poses recorded)", body = ErrorBody)))]
async fn seed_frame(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<FrameQuery>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let file = replay::stored_seed(&st, id).await?;
    frame(&st, file, q, &headers).await
}

/// One camera image of a failed attempt's step (as `/trajectories/{id}/frame`; 404 until
/// `POST /failures/{id}/replay` has made its trajectory).
#[utoipa::path(get, path = "/failures/{id}/frame", tag = "jobs",
    params(("id" = i64, Path), FrameQuery),
    responses((status = 200, content_type = "image/png", body = Vec<u8>),
              (status = 304, description = "`If-None-Match` names the image's ETag"),
              (status = 404, body = ErrorBody),
              (status = 422, description = "`unknown_camera`, `step_out_of_range`, \
                                            `not_renderable` (no frame poses recorded)", body = ErrorBody)))]
async fn failure_frame(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<FrameQuery>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let file = crate::failures::stored_failure(&st, id).await?;
    frame(&st, file, q, &headers).await
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct SheetQuery {
    /// One of the dataset task's cameras; its default camera if left out.
    camera: Option<String>,
}

/// One row of a contact sheet: a file and whether its trajectory succeeded.
struct SheetRow {
    path: PathBuf,
    success: bool,
}

/// The contact sheet's pixels: per row a success strip (green or red), the first frame and the
/// last one; a frame that cannot be drawn is left grey.
fn sheet_png(rows: &[SheetRow], camera: &str, reads: &AtomicU64) -> ApiResult<Vec<u8>> {
    let c = SHEET_CELL as usize;
    let width = SHEET_STRIP + 2 * (SHEET_GAP + c);
    let height = rows.len() * c + rows.len().saturating_sub(1) * SHEET_GAP;
    let mut rgb = vec![255u8; width * height * 3];
    let mut fill = |x0: usize, y0: usize, w: usize, color: [u8; 3]| {
        for y in y0..y0 + c {
            for x in x0..x0 + w {
                rgb[(y * width + x) * 3..][..3].copy_from_slice(&color);
            }
        }
    };
    let mut cells = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let y0 = r * (c + SHEET_GAP);
        let strip = if row.success {
            [0x1f, 0x9d, 0x55]
        } else {
            [0xd6, 0x45, 0x45]
        };
        fill(0, y0, SHEET_STRIP, strip);
        let frames = read(reads, &row.path).and_then(|l| {
            let last = l.traj.steps.len().saturating_sub(1);
            let env = l.traj.meta.scenario.env_id;
            Ok([
                render_frame(&l, 0, camera, SHEET_CELL, env)?,
                render_frame(&l, last, camera, SHEET_CELL, env)?,
            ])
        });
        match frames {
            Ok(pair) => cells.push((y0, pair)),
            Err(e) => {
                tracing::warn!(path = %row.path.display(), error = %e, "contact sheet: a grey row");
                for col in 0..2 {
                    fill(
                        SHEET_STRIP + SHEET_GAP + col * (c + SHEET_GAP),
                        y0,
                        c,
                        [0xc8; 3],
                    );
                }
            }
        }
    }
    for (y0, pair) in cells {
        for (col, f) in pair.iter().enumerate() {
            let x0 = SHEET_STRIP + SHEET_GAP + col * (c + SHEET_GAP);
            for y in 0..c {
                let dst = ((y0 + y) * width + x0) * 3;
                rgb[dst..dst + 3 * c].copy_from_slice(&f.rgb[y * c * 3..(y + 1) * c * 3]);
            }
        }
    }
    Frame {
        width: width as u32,
        height: height as u32,
        rgb,
        depth: Vec::new(),
    }
    .png()
    .map_err(|e| ApiError::internal("encoding a PNG", e))
}

/// A contact sheet of the dataset (PNG): one row for each of its first 12 trajectories (the
/// order of `/datasets/{id}/trajectories`), each a success strip (green or red) and the first
/// and last camera frame, 112 px. Cached like the frames.
#[utoipa::path(get, path = "/datasets/{id}/contact-sheet", tag = "datasets",
    params(("id" = i64, Path), SheetQuery),
    responses((status = 200, content_type = "image/png", body = Vec<u8>),
              (status = 304, description = "`If-None-Match` names the image's ETag"),
              (status = 404, body = ErrorBody),
              (status = 422, description = "`unknown_camera`, `empty_dataset` (no trajectories)", body = ErrorBody)))]
async fn dataset_contact_sheet(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<SheetQuery>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let ds = st
        .store
        .datasets()
        .get(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("dataset {id}")))?;
    let task = replay::parse_task(&ds.task)?;
    let camera = camera_name(task, q.camera)?;
    let first = TrajectoryFilter {
        limit: SHEET_ROWS as i64,
        ..Default::default()
    };
    let trajectories = st.store.datasets().trajectories(id, &first).await?;
    if trajectories.is_empty() {
        return Err(ApiError::new(
            Code::EmptyDataset,
            format!("dataset {id} has no trajectories to show"),
        ));
    }
    let shas: Vec<&str> = trajectories.iter().map(|t| t.sha256.as_str()).collect();
    let key = format!("sheet/{camera}/{SHEET_CELL}/{}", shas.join(","));
    let rows = trajectories
        .iter()
        .map(|t| {
            Ok(SheetRow {
                path: st.data_path(&t.path)?,
                success: t.success,
            })
        })
        .collect::<ApiResult<Vec<_>>>()?;
    let cache = st.frames.clone();
    cached_png(&st, &key, &headers, move || {
        sheet_png(&rows, &camera, &cache.reads)
    })
    .await
}

#[cfg(test)]
mod tests {
    use axum::http::Request;
    use dexfly_store::{Claimed, Finish, JobKind, NewDataset, NewJob, NewTrajectory};

    use super::*;
    use crate::test_support::{Reply, send, state, write_trajectory};

    const GRASP_SEED: &[u8] = include_bytes!("../../assets/seeds/grasp.mcap");

    /// The body of an image answer.
    trait Png {
        /// The body as a PNG: (width, height, RGB bytes).
        fn png(&self) -> (u32, u32, Vec<u8>);
    }

    impl Png for Reply {
        fn png(&self) -> (u32, u32, Vec<u8>) {
            assert_eq!(
                self.status,
                StatusCode::OK,
                "{}",
                String::from_utf8_lossy(&self.body)
            );
            assert_eq!(self.headers[header::CONTENT_TYPE], "image/png");
            let mut r = png::Decoder::new(std::io::Cursor::new(&self.body))
                .read_info()
                .unwrap();
            let mut buf = vec![0; r.output_buffer_size().unwrap()];
            let info = r.next_frame(&mut buf).unwrap();
            assert_eq!(info.color_type, png::ColorType::Rgb);
            buf.truncate(info.buffer_size());
            (info.width, info.height, buf)
        }
    }

    async fn get(st: &AppState, uri: &str, headers: &[(header::HeaderName, &str)]) -> Reply {
        let mut req = Request::get(uri);
        for (k, v) in headers {
            req = req.header(k, *v);
        }
        send(st, req.body(Body::empty()).unwrap()).await
    }

    /// The bundled grasp seed as a stored seed; its id.
    async fn store_seed(st: &AppState) -> i64 {
        let traj = dexfly_dataset::read_bytes(GRASP_SEED).unwrap();
        crate::test_support::store_seed(st, "seeds/grasp.mcap", &traj).await
    }

    /// A dataset of `trajs` as a finished job registers it; its id.
    async fn store_dataset(st: &AppState, trajs: &[Trajectory]) -> i64 {
        let q = st.store.jobs();
        let job = NewJob {
            kind: JobKind::Augment,
            task: Some("grasp".into()),
            payload: serde_json::json!({ "task": "grasp", "seed_ids": [] }),
            max_attempts: 1,
        };
        let id = q.enqueue(job, 1).await.unwrap().id;
        let Claimed::Job(_) = q.claim("w", 2, 60_000).await.unwrap() else {
            panic!("nothing to claim")
        };
        let rows = trajs
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let (path, size_bytes, sha256) =
                    write_trajectory(st, &format!("jobs/{id}/t{i}.mcap"), t);
                NewTrajectory {
                    name: format!("t{i}"),
                    task: "grasp".into(),
                    source: "augmented".into(),
                    object_id: t.meta.scenario.object_id.to_string(),
                    env_id: i64::from(t.meta.scenario.env_id.0),
                    pose_id: 0,
                    iteration: 0,
                    sim_seed: "0".into(),
                    success: i % 2 == 0,
                    length: t.steps.len() as i64,
                    config_hash: "h".into(),
                    parent: None,
                    path,
                    size_bytes,
                    sha256,
                }
            })
            .collect();
        let ds = NewDataset {
            task: "grasp".into(),
            source: "augmented".into(),
            dir: format!("jobs/{id}"),
            config_hash: "h".into(),
            objects: 1,
            envs: 1,
            poses: 1,
            configs: 1,
            attempts: trajs.len() as i64,
            successes: 0,
        };
        let fin = Finish::Succeeded {
            result: serde_json::json!({}),
            dataset: Some(Box::new((ds, vec![], rows))),
            seed_replay: None,
            object_prepared: None,
            seed_made: None,
            failures: Vec::new(),
            failure_file: None,
        };
        let done = q.finish(id, "w", 3, fin).await.unwrap().unwrap();
        done.result.unwrap()["dataset_id"].as_i64().unwrap()
    }

    #[test]
    fn the_lru_keeps_the_recently_used_within_its_weight() {
        let mut l = Lru::new(10);
        l.insert("a", 1, 4);
        l.insert("b", 2, 4);
        assert_eq!(l.get(&"a"), Some(1));
        l.insert("c", 3, 4);
        assert_eq!(
            (l.get(&"a"), l.get(&"b"), l.get(&"c")),
            (Some(1), None, Some(3))
        );
        l.insert("big", 4, 11);
        assert_eq!(l.get(&"big"), None, "heavier than the whole bound");
        l.insert("a", 5, 2);
        assert_eq!((l.get(&"a"), l.weight), (Some(5), 6));
    }

    #[tokio::test]
    async fn a_seed_frame_is_a_png_rendered_once_then_cached() {
        let dir = tempfile::tempdir().unwrap();
        let st = state(dir.path()).await;
        let id = store_seed(&st).await;
        let uri = format!("/api/v1/seeds/{id}/frame?camera=front&step=0");
        let first = get(&st, &uri, &[]).await;
        let (w, h, rgb) = first.png();
        assert_eq!((w, h), (224, 224));
        assert!(rgb.chunks(3).any(|p| p != &rgb[..3]), "a flat image");
        assert_eq!((st.frames.renders(), st.frames.reads()), (1, 1));
        let etag = first.headers[header::ETAG].to_str().unwrap().to_owned();
        assert!(
            first.headers[header::CACHE_CONTROL]
                .to_str()
                .unwrap()
                .contains("max-age")
        );

        // The same image again: from the cache, byte-identical; the defaults name the same one.
        let again = get(&st, &format!("/api/v1/seeds/{id}/frame"), &[]).await;
        assert_eq!(again.body, first.body);
        assert_eq!(again.headers[header::ETAG], etag.as_str());
        assert_eq!((st.frames.renders(), st.frames.reads()), (1, 1));
        let not_modified = get(&st, &uri, &[(header::IF_NONE_MATCH, &etag)]).await;
        assert_eq!(not_modified.status, StatusCode::NOT_MODIFIED);
        assert!(not_modified.body.is_empty());

        // Another step and size: a new render from the file parsed once.
        let last = get(
            &st,
            &format!("/api/v1/seeds/{id}/frame?step=80&size=64"),
            &[],
        )
        .await;
        assert_eq!(last.png().0, 64);
        let wrist = get(&st, &format!("/api/v1/seeds/{id}/frame?camera=wrist"), &[]).await;
        assert_ne!(wrist.png().2, rgb);
        assert_eq!((st.frames.renders(), st.frames.reads()), (3, 1));
        assert_ne!(last.headers[header::ETAG], etag.as_str());
    }

    #[tokio::test]
    async fn bad_frame_requests_get_4xx_json() {
        let dir = tempfile::tempdir().unwrap();
        let st = state(dir.path()).await;
        let id = store_seed(&st).await;
        let steps = dexfly_dataset::read_bytes(GRASP_SEED).unwrap().steps.len();
        let seed = format!("/api/v1/seeds/{id}/frame");
        let cases = [
            (format!("{seed}?camera=nope"), 422, "unknown_camera"),
            (format!("{seed}?camera=wrist_left"), 422, "unknown_camera"),
            (format!("{seed}?step={steps}"), 422, "step_out_of_range"),
            (format!("{seed}?step=-1"), 400, "bad_request"),
            (format!("{seed}?size=7"), 400, "bad_request"),
            (format!("{seed}?size=1025"), 400, "bad_request"),
            (format!("{seed}?size=big"), 400, "bad_request"),
            ("/api/v1/seeds/999/frame".into(), 404, "not_found"),
            ("/api/v1/trajectories/999/frame".into(), 404, "not_found"),
            (
                "/api/v1/datasets/999/contact-sheet".into(),
                404,
                "not_found",
            ),
            (
                "/api/v1/environments/12/thumbnail.png".into(),
                404,
                "not_found",
            ),
            (
                "/api/v1/environments/-1/thumbnail.png".into(),
                404,
                "not_found",
            ),
            (
                "/api/v1/environments/0/thumbnail.png?size=2000".into(),
                400,
                "bad_request",
            ),
        ];
        for (uri, status, code) in cases {
            let r = get(&st, &uri, &[]).await;
            assert_eq!(r.status.as_u16(), status, "{uri}: {:?}", r.json());
            let j = r.json();
            assert_eq!(j["code"], code, "{uri}: {j}");
            assert!(
                j["message"].as_str().is_some_and(|m| !m.is_empty()),
                "{uri}"
            );
        }
        let r = get(&st, &format!("{seed}?camera=nope"), &[]).await;
        assert!(
            r.json()["message"]
                .as_str()
                .unwrap()
                .contains("front, wrist")
        );
        assert_eq!(
            st.frames.renders(),
            0,
            "nothing rendered for a refused request"
        );
    }

    #[tokio::test]
    async fn environments_list_twelve_looks_with_distinct_thumbnails() {
        let dir = tempfile::tempdir().unwrap();
        let st = state(dir.path()).await;
        let list = get(&st, "/api/v1/environments", &[]).await.json();
        let list = list.as_array().unwrap();
        assert_eq!(list.len(), 12);
        assert_eq!(list[0]["id"], 0);
        assert_eq!(list[0]["name"], "lab_default");
        assert!(list[0]["look"]["lighting"]["intensity"].is_number());
        let a = get(&st, "/api/v1/environments/0/thumbnail.png", &[])
            .await
            .png();
        let b = get(&st, "/api/v1/environments/3/thumbnail.png", &[])
            .await
            .png();
        assert_eq!((a.0, a.1, b.0, b.1), (224, 224, 224, 224));
        let differing = a.2.iter().zip(&b.2).filter(|(x, y)| x != y).count();
        assert!(differing > a.2.len() / 4, "only {differing} bytes differ");
        let small = get(&st, "/api/v1/environments/3/thumbnail.png?size=32", &[]).await;
        assert_eq!(small.png().0, 32);
        get(&st, "/api/v1/environments/0/thumbnail.png", &[])
            .await
            .png();
        assert_eq!(
            st.frames.renders(),
            3,
            "the second env 0 thumbnail is a cache hit"
        );
    }

    #[tokio::test]
    async fn a_contact_sheet_has_a_row_per_trajectory_and_replays_list_cameras() {
        let dir = tempfile::tempdir().unwrap();
        let st = state(dir.path()).await;
        let trajs: Vec<Trajectory> = [40, 60, 90]
            .map(|n| dexfly_dataset::synthetic_trajectory(Task::Grasp, n))
            .into();
        let ds = store_dataset(&st, &trajs).await;
        let sheet = get(&st, &format!("/api/v1/datasets/{ds}/contact-sheet"), &[]).await;
        let (w, h, rgb) = sheet.png();
        let c = SHEET_CELL as usize;
        assert_eq!(w as usize, SHEET_STRIP + 2 * (SHEET_GAP + c));
        assert_eq!(h as usize, 3 * c + 2 * SHEET_GAP);
        let px = |x: usize, y: usize| &rgb[(y * w as usize + x) * 3..][..3];
        // The strips: trajectory 0 succeeded (green), 1 did not (red).
        assert_eq!(px(1, c / 2), [0x1f, 0x9d, 0x55]);
        assert_eq!(px(1, c + SHEET_GAP + c / 2), [0xd6, 0x45, 0x45]);
        assert_eq!(st.frames.reads(), 3);
        let again = get(
            &st,
            &format!("/api/v1/datasets/{ds}/contact-sheet?camera=front"),
            &[],
        )
        .await;
        assert_eq!(again.body, sheet.body);
        assert_eq!((st.frames.renders(), st.frames.reads()), (1, 3));
        let bad = get(
            &st,
            &format!("/api/v1/datasets/{ds}/contact-sheet?camera=top"),
            &[],
        )
        .await;
        assert_eq!(bad.json()["code"], "unknown_camera");

        let empty = store_dataset(&st, &[]).await;
        let r = get(&st, &format!("/api/v1/datasets/{empty}/contact-sheet"), &[]).await;
        assert_eq!(
            (r.status.as_u16(), r.json()["code"].as_str()),
            (422, Some("empty_dataset"))
        );

        // A trajectory of the dataset: its frame, and its replay naming the cameras.
        let t = st
            .store
            .datasets()
            .trajectories(
                ds,
                &TrajectoryFilter {
                    limit: 1,
                    ..Default::default()
                },
            )
            .await
            .unwrap();
        let frame = get(
            &st,
            &format!("/api/v1/trajectories/{}/frame?step=39", t[0].id),
            &[],
        )
        .await;
        assert_eq!(frame.png().0, 224);
        let replay = get(
            &st,
            &format!("/api/v1/trajectories/{}/replay", t[0].id),
            &[],
        )
        .await
        .json();
        assert_eq!(replay["cameras"], serde_json::json!(["front", "wrist"]));
    }
}
