//! RGB-D camera frames of a DexFlyWheel scene, drawn on the CPU by a small rasterizer of our
//! own (the engine study is in this crate's README). The input is the scene description a
//! trajectory file carries (shapes attached to named frames, `TrajectoryMeta::scene`), the
//! frames' poses at a step, an environment's [`Look`] and a [`Camera`] from the camera catalog
//! (`assets/cameras.json`). No physics: the server, the exports and the worker can all render.
//!
//! ```no_run
//! # fn main() -> Result<(), dexfly_render::Error> {
//! # let traj: dexfly_core::Trajectory = unimplemented!();
//! # let look: dexfly_core::Look = unimplemented!();
//! use dexfly_render::{CameraCatalog, RenderOptions, Scene, render};
//! let scene = Scene::new(&traj.meta.scene, &traj.meta.frame_names)?;
//! let cam = CameraCatalog::bundled().camera(traj.meta.task, "front", traj.meta.scenario.env_id, 224)?;
//! let frame = render(&scene, &traj.steps[0].frames, &look, &cam, &RenderOptions::default())?;
//! std::fs::write("front.png", frame.png()?).unwrap();
//! # Ok(()) }
//! ```

mod camera;
mod looks;
mod mesh;
mod raster;
mod scene;
mod texture;
mod view;

pub use camera::{CAMERAS_JSON, Camera, CameraCatalog, CameraSpec, Jitter};
pub use dexfly_core::Look;
pub use looks::{ENVIRONMENTS_JSON, EnvironmentLook, Looks};
pub use raster::{Frame, RenderOptions, render};
pub use scene::{Material, Part, Scene};
pub use view::TrajectoryView;

use dexfly_core::Task;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("camera catalog: {0}")]
    Catalog(String),
    #[error("task {task} has no camera `{name}` (it has: {known})")]
    UnknownCamera {
        task: Task,
        name: String,
        known: String,
    },
    #[error("environment {0} is not in the environment catalog")]
    UnknownEnvironment(u32),
    #[error("image size {0} outside 8..=4096")]
    ImageSize(u32),
    #[error("shape `{shape}` is attached to frame `{frame}`, which the scene does not have")]
    UnknownFrame { shape: String, frame: String },
    #[error("the step has {found} frame poses, the scene names {expected} frames")]
    MissingFrames { expected: usize, found: usize },
    #[error("render options: {0}")]
    Options(String),
    #[error("PNG encoding: {0}")]
    Png(String),
}

impl Frame {
    /// The RGB image as an 8-bit PNG.
    pub fn png(&self) -> Result<Vec<u8>, Error> {
        encode_png(
            self.width,
            self.height,
            png::ColorType::Rgb,
            png::BitDepth::Eight,
            &self.rgb,
        )
    }

    /// Depth as a 16-bit greyscale PNG in millimetres (0 = nothing hit; farther than 65.535 m
    /// saturates).
    pub fn depth_png_mm(&self) -> Result<Vec<u8>, Error> {
        let data: Vec<u8> = self
            .depth
            .iter()
            .flat_map(|d| ((d * 1000.0).round().clamp(0.0, 65535.0) as u16).to_be_bytes())
            .collect();
        encode_png(
            self.width,
            self.height,
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
            &data,
        )
    }

    /// RGB of pixel (`x`, `y`).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

fn encode_png(
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> Result<Vec<u8>, Error> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(color);
    enc.set_depth(depth);
    // fdeflate's PNG-tuned mode: several times faster than the default level for a few per
    // cent more bytes on rendered frames (BENCHMARKS.md, camera frames).
    enc.set_compression(png::Compression::Fast);
    let mut wr = enc.write_header().map_err(|e| Error::Png(e.to_string()))?;
    wr.write_image_data(data)
        .map_err(|e| Error::Png(e.to_string()))?;
    wr.finish().map_err(|e| Error::Png(e.to_string()))?;
    Ok(out)
}
