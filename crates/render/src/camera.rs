//! Cameras as data (`assets/cameras.json`): where each named camera sits, what it looks at, its
//! field of view, and which cameras a task records by default. A camera is placed in the world
//! or on a named frame (a wrist camera rides on the flange link). Per environment the pose gets a
//! small deterministic jitter, part of environment variation.

use std::collections::BTreeMap;

use dexfly_core::{EnvId, Pose, Task};
use dexfly_infra::seeds::{Stream, derive};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::Error;

/// `assets/cameras.json`, compiled in.
pub const CAMERAS_JSON: &str = include_str!("../../../assets/cameras.json");

/// One camera as the catalog describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// The frame the camera moves with: `world` or one of a trajectory's frame names.
    #[serde(default = "world")]
    pub frame: String,
    /// Optical centre, in `frame`.
    pub position: [f32; 3],
    /// A point on the optical axis, in `frame`.
    pub look_at: [f32; 3],
    /// Which way is up in the image, in `frame`.
    pub up: [f32; 3],
    /// Vertical field of view.
    pub fov_y_deg: f32,
    /// Nothing nearer than this is drawn (m).
    pub near: f32,
}

fn world() -> String {
    "world".to_owned()
}

/// Pose jitter per environment: uniform in ±`position_m` per axis and ±`rotation_deg` about
/// each axis of the camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jitter {
    pub position_m: f32,
    pub rotation_deg: f32,
}

/// The camera catalog.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraCatalog {
    pub format_version: u32,
    /// Default image width and height (pixels).
    pub image_size: u32,
    pub jitter: Jitter,
    pub cameras: BTreeMap<String, CameraSpec>,
    /// The cameras each task records by default, first = the policy's view (paper: front for
    /// the single-arm tasks, top for the dual-arm ones).
    pub defaults: BTreeMap<Task, Vec<String>>,
    /// Cameras a task may use besides its defaults (wrist cameras).
    pub optional: BTreeMap<Task, Vec<String>>,
}

impl CameraCatalog {
    /// The bundled catalog.
    pub fn bundled() -> Self {
        Self::parse(CAMERAS_JSON).expect("assets/cameras.json is checked by the tests")
    }

    pub fn parse(json: &str) -> Result<Self, Error> {
        let c: CameraCatalog =
            serde_json::from_str(json).map_err(|e| Error::Catalog(e.to_string()))?;
        for (name, cam) in &c.cameras {
            let bad = |m: String| Err(Error::Catalog(format!("camera `{name}`: {m}")));
            if !(1.0..=170.0).contains(&cam.fov_y_deg) {
                return bad(format!("fov_y_deg {} outside 1..=170", cam.fov_y_deg));
            }
            if !(cam.near > 0.0 && cam.near.is_finite()) {
                return bad(format!("near {} must be positive", cam.near));
            }
            let axis = Vector3::from(cam.look_at) - Vector3::from(cam.position);
            if axis.norm() < 1e-6 || axis.cross(&Vector3::from(cam.up)).norm() < 1e-6 {
                return bad("look_at must differ from position and not lie along up".into());
            }
        }
        for (task, names) in c.defaults.iter().chain(&c.optional) {
            if let Some(n) = names.iter().find(|n| !c.cameras.contains_key(*n)) {
                return Err(Error::Catalog(format!(
                    "task {task} names unknown camera `{n}`"
                )));
            }
        }
        Ok(c)
    }

    /// The cameras `task` may render, defaults first.
    pub fn names(&self, task: Task) -> Vec<&str> {
        let list = |m: &BTreeMap<Task, Vec<String>>| m.get(&task).cloned().unwrap_or_default();
        list(&self.defaults)
            .into_iter()
            .chain(list(&self.optional))
            .map(|n| self.cameras.get_key_value(&n).map(|(k, _)| k.as_str()))
            .collect::<Option<Vec<_>>>()
            .unwrap_or_default()
    }

    /// The camera `name` for `task` in environment `env`, at `size` × `size` pixels.
    pub fn camera(&self, task: Task, name: &str, env: EnvId, size: u32) -> Result<Camera, Error> {
        if !self.names(task).contains(&name) {
            return Err(Error::UnknownCamera {
                task,
                name: name.to_owned(),
                known: self.names(task).join(", "),
            });
        }
        if !(8..=4096).contains(&size) {
            return Err(Error::ImageSize(size));
        }
        let spec = &self.cameras[name];
        Ok(Camera::new(spec, self.jitter_pose(name, env), size, size))
    }

    /// The environment's camera jitter: a pose applied in the camera's own frame.
    fn jitter_pose(&self, name: &str, env: EnvId) -> Isometry3<f32> {
        let key = name
            .bytes()
            .fold(0u64, |h, b| h.wrapping_mul(131).wrapping_add(u64::from(b)));
        let seed = derive(0, Stream::CameraJitter, u64::from(env.0), key);
        let u = |k: u64| {
            (derive(seed, Stream::CameraJitter, k, 0) >> 40) as f32 / (1u64 << 24) as f32 * 2.0
                - 1.0
        };
        let (p, r) = (
            self.jitter.position_m,
            self.jitter.rotation_deg.to_radians(),
        );
        Isometry3::from_parts(
            Translation3::new(p * u(0), p * u(1), p * u(2)),
            UnitQuaternion::from_euler_angles(r * u(3), r * u(4), r * u(5)),
        )
    }
}

/// A camera ready to render: pinhole intrinsics (OpenCV convention: x right, y down, z along
/// the optical axis; pixel centres at +0.5) and its pose relative to `frame`.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub frame: String,
    /// Camera frame → `frame`.
    pub pose: Isometry3<f32>,
    pub width: u32,
    pub height: u32,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub near: f32,
}

impl Camera {
    /// `spec` with `jitter` applied in the camera's frame.
    pub fn new(spec: &CameraSpec, jitter: Isometry3<f32>, width: u32, height: u32) -> Camera {
        let eye = Point3::from(spec.position);
        let z = (Point3::from(spec.look_at) - eye).normalize();
        let x = z.cross(&Vector3::from(spec.up)).normalize();
        let y = z.cross(&x);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let pose = Isometry3::from_parts(
            Translation3::from(eye.coords),
            UnitQuaternion::from_rotation_matrix(&rot),
        ) * jitter;
        let f = height as f32 / 2.0 / (spec.fov_y_deg.to_radians() / 2.0).tan();
        Camera {
            frame: spec.frame.clone(),
            pose,
            width,
            height,
            fx: f,
            fy: f,
            cx: width as f32 / 2.0,
            cy: height as f32 / 2.0,
            near: spec.near,
        }
    }

    /// The camera's pose in the world, given the pose of its frame (identity for `world`).
    pub fn world_pose(&self, frame: &Pose) -> Isometry3<f32> {
        frame.to_isometry() * self.pose
    }

    /// `[fx, 0, cx, 0, fy, cy, 0, 0, 1]`, row-major (Foxglove `CameraCalibration.K`).
    pub fn k(&self) -> [f64; 9] {
        let (fx, fy, cx, cy) = (
            self.fx as f64,
            self.fy as f64,
            self.cx as f64,
            self.cy as f64,
        );
        [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    }
}
