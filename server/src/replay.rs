//! The dashboard's 3D replay: a trajectory (or seed) file read back with the dataset reader and
//! cut down to what a browser needs to draw it — the scene geometry attached to named frames and
//! the world pose of every frame at ≤ [`MAX_SAMPLES`] evenly spaced steps. The step channel is the
//! source of truth (the same `frames` the writer turns into Foxglove `/tf`), so the dashboard and
//! Foxglove show the same motion. `frames.rs` draws the same files' camera images.

use axum::Json;
use axum::extract::State;
use dexfly_core::{SceneObject, Shape, Task, Trajectory};
use dexfly_dataset::DatasetError;
use serde::Serialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::app::AppState;
use crate::error::{ApiError, ApiResult, ErrorBody};
use crate::extract::ApiPath;

/// Most samples a replay carries; longer trajectories are strided (the last step always kept).
pub const MAX_SAMPLES: usize = 300;
/// Positions and quaternion components are rounded to 1 / this (0.1 mm): a third of the JSON
/// size, invisible on screen.
const STEPS_PER_UNIT: f64 = 1e4;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(trajectory_replay))
        .routes(routes!(seed_replay))
}

/// A trajectory in the form the dashboard's viewer draws.
#[derive(Debug, Serialize, ToSchema)]
pub struct Replay {
    pub task: String,
    pub robot: String,
    pub source: String,
    pub object_id: String,
    /// An uploaded object's upload id, preparation version and mesh SHA-256 (absent for the
    /// catalog's own objects).
    #[schema(value_type = Option<Object>)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object_source: Option<dexfly_core::ObjectSource>,
    /// The trajectory's own success flag (from its metadata).
    pub success: bool,
    /// Control steps in the file.
    pub steps: usize,
    /// Steps between two samples.
    pub stride: usize,
    /// Samples per second of episode time (control rate / stride).
    pub fps: f64,
    /// Names of the moving frames (robot links, then objects), in the order of `poses`.
    pub frames: Vec<String>,
    /// Geometry attached to frames (or to `world`): the table, links, objects.
    #[schema(value_type = Vec<Object>)]
    pub shapes: Vec<SceneObject>,
    /// Table top: the `table` cuboid's full size and centre (world frame), when the scene has one.
    pub table: Option<Table>,
    /// Episode time of each sample, seconds.
    pub t: Vec<f64>,
    /// Per sample, per frame: `[x, y, z, qx, qy, qz, qw]` (world frame); empty when the file
    /// recorded no frames.
    pub poses: Vec<Vec<[f64; 7]>>,
    /// Per sample: the step's success flag.
    pub success_flags: Vec<bool>,
    /// First sample at which the task counted as solved.
    pub success_sample: Option<usize>,
    /// The cameras `/trajectories/{id}/frame` (or the seed's) renders for this task, the
    /// default first.
    pub cameras: Vec<String>,
}

#[derive(Debug, Serialize, ToSchema)]
pub struct Table {
    pub size: [f32; 3],
    pub center: [f32; 3],
}

/// Divides last, so the result is the double nearest to a 4-decimal number and prints as one
/// (`1234.0 * 1e-4` would print as 0.12340000000000001).
fn q(v: f32) -> f64 {
    (f64::from(v) * STEPS_PER_UNIT).round() / STEPS_PER_UNIT
}

/// Sample indices: every `stride`-th step and the last one.
fn sample_indices(n: usize) -> (usize, Vec<usize>) {
    if n == 0 {
        return (1, Vec::new());
    }
    let stride = n.div_ceil(MAX_SAMPLES).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(stride).collect();
    if idx.last() != Some(&(n - 1)) {
        if idx.len() == MAX_SAMPLES {
            idx.pop();
        }
        idx.push(n - 1);
    }
    (stride, idx)
}

impl Replay {
    pub fn from_trajectory(traj: &Trajectory) -> Replay {
        let meta = &traj.meta;
        let (stride, idx) = sample_indices(traj.steps.len());
        let recorded = traj
            .steps
            .iter()
            .all(|s| s.frames.len() == meta.frame_names.len())
            && !meta.frame_names.is_empty();
        let poses = if recorded {
            idx.iter()
                .map(|&i| {
                    traj.steps[i]
                        .frames
                        .iter()
                        .map(|p| {
                            let [x, y, z] = p.pos.map(q);
                            let [qx, qy, qz, qw] = p.quat.map(q);
                            [x, y, z, qx, qy, qz, qw]
                        })
                        .collect()
                })
                .collect()
        } else {
            Vec::new()
        };
        let success_flags: Vec<bool> = idx.iter().map(|&i| traj.steps[i].success).collect();
        let table = meta
            .scene
            .iter()
            .find_map(|o| match (&o.shape, o.name.as_str()) {
                (Shape::Cuboid { half_extents }, "table")
                    if o.frame == dexfly_dataset::WORLD_FRAME =>
                {
                    Some(Table {
                        size: half_extents.map(|h| 2.0 * h),
                        center: o.local.pos,
                    })
                }
                _ => None,
            });
        Replay {
            task: meta.task.as_str().into(),
            robot: meta.robot.as_str().into(),
            source: meta.source.as_str().into(),
            object_id: meta.scenario.object_id.to_string(),
            object_source: meta.object_source.clone(),
            success: meta.success,
            steps: traj.steps.len(),
            stride,
            fps: f64::from(meta.control_hz) / stride as f64,
            frames: meta.frame_names.clone(),
            shapes: meta.scene.clone(),
            table,
            t: idx.iter().map(|&i| q(traj.steps[i].t)).collect(),
            poses,
            success_sample: success_flags.iter().position(|&s| s),
            success_flags,
            cameras: crate::frames::cameras(meta.task),
        }
    }
}

/// A stored trajectory or seed file, as the routes that read it back need it.
#[derive(Debug)]
pub struct StoredFile {
    /// Relative to the data directory.
    pub path: String,
    pub sha256: String,
    pub task: Task,
    /// Control steps in the file.
    pub steps: usize,
}

/// A task name the store holds; the store only holds valid ones, so a bad one is a 500.
pub fn parse_task(name: &str) -> ApiResult<Task> {
    name.parse()
        .map_err(|e| ApiError::internal("a stored task name", e))
}

/// Trajectory `id`'s file (404 if there is none).
pub async fn stored_trajectory(st: &AppState, id: i64) -> ApiResult<StoredFile> {
    let t = st
        .store
        .datasets()
        .trajectory(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("trajectory {id}")))?;
    Ok(StoredFile {
        task: parse_task(&t.task)?,
        steps: usize::try_from(t.length).unwrap_or(0),
        path: t.meta.path,
        sha256: t.meta.sha256,
    })
}

/// Seed `id`'s file (404 if there is none).
pub async fn stored_seed(st: &AppState, id: i64) -> ApiResult<StoredFile> {
    let s = st
        .store
        .seeds()
        .get(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("seed {id}")))?;
    Ok(StoredFile {
        task: parse_task(&s.task)?,
        steps: usize::try_from(s.steps).unwrap_or(0),
        path: s.upload.path,
        sha256: s.upload.sha256,
    })
}

/// Reads a stored file off the async runtime. The file was validated when it was stored, so a
/// failure here is the server's problem (500), not the client's.
pub(crate) async fn load(st: &AppState, rel: &str) -> ApiResult<Json<Replay>> {
    let path = st.data_path(rel)?;
    let replay = tokio::task::spawn_blocking(move || {
        dexfly_dataset::read_trajectory(&path).map(|t| Replay::from_trajectory(&t))
    })
    .await
    .map_err(|e| ApiError::internal("building a replay", e))?
    .map_err(|e: DatasetError| ApiError::internal("reading a stored trajectory", e))?;
    Ok(Json(replay))
}

/// A trajectory as a light replay for the dashboard's 3D viewer: scene shapes, frame poses at
/// ≤ 300 samples, success, the cameras it can be seen through.
#[utoipa::path(get, path = "/trajectories/{id}/replay", tag = "datasets", params(("id" = i64, Path)),
    responses((status = 200, body = Replay), (status = 404, body = ErrorBody)))]
async fn trajectory_replay(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<Replay>> {
    load(&st, &stored_trajectory(&st, id).await?.path).await
}

/// A seed demonstration as a replay (same form as `/trajectories/{id}/replay`).
#[utoipa::path(get, path = "/seeds/{id}/replay", tag = "seeds", params(("id" = i64, Path)),
    responses((status = 200, body = Replay), (status = 404, body = ErrorBody)))]
async fn seed_replay(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<Replay>> {
    load(&st, &stored_seed(&st, id).await?.path).await
}

#[cfg(test)]
mod tests {
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use dexfly_core::Task;

    use super::*;
    use crate::test_support::{send, state};

    #[test]
    fn samples_are_capped_and_keep_both_ends() {
        for n in [1, 2, 299, 300, 301, 599, 600, 601, 1000, 20_000] {
            let (stride, idx) = sample_indices(n);
            assert!(idx.len() <= MAX_SAMPLES, "{n}: {}", idx.len());
            assert_eq!(idx[0], 0);
            assert_eq!(*idx.last().unwrap(), n - 1, "{n}");
            assert!(idx.windows(2).all(|w| w[0] < w[1]));
            assert!(n <= MAX_SAMPLES || stride > 1);
        }
        assert!(sample_indices(0).1.is_empty());
    }

    #[test]
    fn rounded_values_print_short() {
        for (v, text) in [
            (0.12345f32, "0.1235"),
            (-1.5, "-1.5"),
            (0.1234, "0.1234"),
            (3.0e-5, "0.0"),
        ] {
            assert_eq!(serde_json::to_string(&q(v)).unwrap(), text);
        }
    }

    #[test]
    fn replay_carries_frames_shapes_and_table() {
        let traj = dexfly_dataset::synthetic_trajectory(Task::Grasp, 700);
        let r = Replay::from_trajectory(&traj);
        assert_eq!(r.steps, 700);
        assert!(r.t.len() <= MAX_SAMPLES && r.t.len() == r.poses.len());
        assert_eq!(r.success_flags.len(), r.t.len());
        assert_eq!(r.frames, traj.meta.frame_names);
        assert!(r.poses.iter().all(|p| p.len() == r.frames.len()));
        assert_eq!(r.shapes.len(), traj.meta.scene.len());
        assert!(r.table.is_some());
        assert_eq!(r.success, traj.meta.success);
        let last = &traj.steps[699].frames[0];
        assert!((r.poses.last().unwrap()[0][0] - f64::from(last.pos[0])).abs() < 1e-4);
    }

    async fn get(st: &AppState, uri: &str) -> (StatusCode, serde_json::Value) {
        let r = send(st, Request::get(uri).body(Body::empty()).unwrap()).await;
        (r.status, r.json())
    }

    #[tokio::test]
    async fn seed_replay_over_http_and_json_errors() {
        let dir = tempfile::tempdir().unwrap();
        let st = state(dir.path()).await;
        let traj = dexfly_dataset::synthetic_trajectory(Task::Grasp, 120);
        let seed_id = crate::test_support::store_seed(&st, "seeds/synthetic.mcap", &traj).await;

        let (status, r) = get(&st, &format!("/api/v1/seeds/{seed_id}/replay")).await;
        assert_eq!(status, StatusCode::OK, "{r}");
        assert_eq!(r["task"], "grasp");
        assert_eq!(r["steps"], 120);
        assert_eq!(r["stride"], 1);
        assert_eq!(r["t"].as_array().unwrap().len(), 120);
        assert_eq!(
            r["frames"].as_array().unwrap().len(),
            traj.meta.frame_names.len()
        );
        assert_eq!(r["poses"][0][0].as_array().unwrap().len(), 7);
        assert!(r["shapes"][0]["shape"]["type"].is_string());

        for uri in [
            "/api/v1/trajectories/999/replay",
            "/api/v1/seeds/999/replay",
        ] {
            let (status, e) = get(&st, uri).await;
            assert_eq!(status, StatusCode::NOT_FOUND);
            assert_eq!(e["code"], "not_found");
        }
        let (status, e) = get(&st, "/api/v1/trajectories/abc/replay").await;
        assert_eq!(status, StatusCode::BAD_REQUEST);
        assert!(e["message"].is_string());
    }
}
