//! One camera of one recorded trajectory: its scene, the camera placed for the trajectory's
//! environment (with that environment's jitter) and the environment's look, ready to render any
//! step. What the exports, the MCAP frame embedding and the server's frame route share.

use dexfly_core::{Look, Pose, TrajectoryMeta};

use crate::{Camera, CameraCatalog, Error, Frame, Looks, RenderOptions, Scene, render};

/// A trajectory seen through one named camera.
#[derive(Debug, Clone)]
pub struct TrajectoryView {
    name: String,
    scene: Scene,
    camera: Camera,
    look: Look,
}

impl TrajectoryView {
    /// Camera `name` of the trajectory described by `meta`, at `size` × `size` pixels, in the
    /// look of the environment it recorded.
    pub fn new(
        meta: &TrajectoryMeta,
        name: &str,
        size: u32,
        cameras: &CameraCatalog,
        looks: &Looks,
    ) -> Result<Self, Error> {
        let env = meta.scenario.env_id;
        Ok(TrajectoryView {
            name: name.to_owned(),
            scene: Scene::new(&meta.scene, &meta.frame_names)?,
            camera: cameras.camera(meta.task, name, env, size)?,
            look: *looks.get(env)?,
        })
    }

    /// Every camera named in `names` (or the task's default cameras when `names` is empty).
    pub fn all(
        meta: &TrajectoryMeta,
        names: &[String],
        size: u32,
        cameras: &CameraCatalog,
        looks: &Looks,
    ) -> Result<Vec<Self>, Error> {
        let defaults: Vec<String>;
        let names = if names.is_empty() {
            defaults = cameras
                .defaults
                .get(&meta.task)
                .cloned()
                .unwrap_or_default();
            &defaults
        } else {
            names
        };
        names
            .iter()
            .map(|n| Self::new(meta, n, size, cameras, looks))
            .collect()
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The image at the step whose frame poses are `frames`.
    pub fn render(&self, frames: &[Pose], opts: &RenderOptions) -> Result<Frame, Error> {
        render(&self.scene, frames, &self.look, &self.camera, opts)
    }
}
