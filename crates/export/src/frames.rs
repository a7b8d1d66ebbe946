//! Camera frames of an export: every step of an episode rendered from its recorded scene and
//! frame poses (`dexfly-render`, the look of the episode's environment), on the reader threads,
//! so they arrive with the episode in file order and are the same for any thread count. HDF5's
//! frames are compressed here too, into the chunks its filter pipeline would have stored, so the
//! single writer only copies finished chunks into the file (`robomimic.rs`, `direct_chunk.rs`).

use std::sync::LazyLock;

use dexfly_core::Trajectory;
use dexfly_render::{CameraCatalog, Looks, RenderOptions, TrajectoryView};

use crate::stats::Stats;

/// What to render for each episode.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSpec {
    /// Camera names, in the order the export lists them.
    pub cameras: Vec<String>,
    /// Image width and height in pixels.
    pub image_size: u32,
    /// Keep PNG bytes per frame (LeRobot's image features store PNG).
    pub png: bool,
    /// Keep raw RGB and depth arrays.
    pub raw: bool,
    /// Keep each frame as the chunks of HDF5's image datasets ([`DeflatedFrame`]).
    pub deflate: bool,
    /// Per-channel image statistics (LeRobot's `stats.json`; HDF5 has none).
    pub stats: bool,
}

/// Deflate level of HDF5's image chunks, as their gzip filter records it.
pub const DEFLATE_LEVEL: u8 = 1;

/// One frame of one camera as the chunks HDF5's filter pipeline would have stored: zlib streams
/// (RFC 1950, what the gzip filter writes) of the bytes in the dataset's native types.
#[derive(Debug, Clone, PartialEq)]
pub struct DeflatedFrame {
    /// `height × width × 3` sRGB bytes, deflated (the image dataset's filters: gzip).
    pub rgb: Vec<u8>,
    /// `height × width` float32 metres in native byte order, byte-shuffled as HDF5's shuffle
    /// filter does, then deflated (the depth dataset's filters: shuffle, gzip).
    pub depth: Vec<u8>,
}

impl DeflatedFrame {
    fn new(rgb: &[u8], depth: &[f32]) -> DeflatedFrame {
        DeflatedFrame {
            rgb: deflate(rgb),
            depth: deflate(&shuffle(depth)),
        }
    }
}

/// A zlib stream at [`DEFLATE_LEVEL`]. miniz_oxide is plain Rust without run-time CPU dispatch,
/// so a frame compresses to the same bytes on every thread (and machine).
fn deflate(bytes: &[u8]) -> Vec<u8> {
    miniz_oxide::deflate::compress_to_vec_zlib(bytes, DEFLATE_LEVEL)
}

/// HDF5's shuffle filter for 4-byte elements: byte `k` of element `i` goes to `k × n + i`, so the
/// slowly varying high bytes of neighbouring depths sit together. Halves a depth frame's deflated
/// size and its compression time (BENCHMARKS.md "Export time with frames").
fn shuffle(values: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(4 * values.len());
    // One pass per byte plane: plain `extend`s, fast even at the workspace's dev opt-level.
    for k in 0..4 {
        out.extend(values.iter().map(|v| v.to_ne_bytes()[k]));
    }
    out
}

/// One camera's images for every step of an episode.
#[derive(Debug, Clone)]
pub struct CameraFrames {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// `len × height × width × 3` bytes (sRGB) when the spec asked for raw arrays.
    pub rgb: Vec<u8>,
    /// `len × height × width` metres along the optical axis (0 = nothing hit), when raw.
    pub depth: Vec<f32>,
    /// One PNG per step, when the spec asked for PNG.
    pub png: Vec<Vec<u8>>,
    /// One [`DeflatedFrame`] per step, when the spec asked for deflate.
    pub deflated: Vec<DeflatedFrame>,
    /// Per-channel statistics over every pixel of every step, in 0..255 (empty unless asked).
    pub(crate) stats: Stats,
}

/// The camera catalog and the environments' looks, parsed once for every episode.
static CATALOGS: LazyLock<(CameraCatalog, Looks)> =
    LazyLock::new(|| (CameraCatalog::bundled(), Looks::bundled()));

/// Renders `spec.cameras` for every step of `traj`.
pub(crate) fn render_episode(
    traj: &Trajectory,
    spec: &FrameSpec,
) -> Result<Vec<CameraFrames>, String> {
    if spec.cameras.is_empty() {
        return Ok(Vec::new());
    }
    if traj.steps.iter().any(|s| s.frames.is_empty()) {
        return Err(
            "the trajectory recorded no frame poses: nothing to place the scene with".into(),
        );
    }
    let (cams, looks) = &*CATALOGS;
    let opts = RenderOptions::default();
    let render_err = |e: dexfly_render::Error| e.to_string();
    let mut out = Vec::with_capacity(spec.cameras.len());
    for name in &spec.cameras {
        let view = TrajectoryView::new(&traj.meta, name, spec.image_size, cams, looks)
            .map_err(render_err)?;
        let (w, h) = (view.camera().width, view.camera().height);
        let px = w as usize * h as usize;
        let n = traj.steps.len();
        let mut cf = CameraFrames {
            name: name.clone(),
            width: w,
            height: h,
            rgb: Vec::with_capacity(if spec.raw { n * px * 3 } else { 0 }),
            depth: Vec::with_capacity(if spec.raw { n * px } else { 0 }),
            png: Vec::with_capacity(if spec.png { n } else { 0 }),
            deflated: Vec::with_capacity(if spec.deflate { n } else { 0 }),
            stats: Stats::new(3),
        };
        for s in &traj.steps {
            let frame = view.render(&s.frames, &opts).map_err(render_err)?;
            if spec.stats {
                for p in frame.rgb.chunks_exact(3) {
                    cf.stats.push(p.iter().map(|&c| f64::from(c)));
                }
            }
            if spec.png {
                cf.png.push(frame.png().map_err(render_err)?);
            }
            if spec.deflate {
                cf.deflated
                    .push(DeflatedFrame::new(&frame.rgb, &frame.depth));
            }
            if spec.raw {
                cf.rgb.extend_from_slice(&frame.rgb);
                cf.depth.extend_from_slice(&frame.depth);
            }
        }
        out.push(cf);
    }
    Ok(out)
}

/// LeRobot's image statistics: per channel, in 0..1, each shaped `[3, 1, 1]`; `count` is the
/// number of frames.
pub(crate) fn image_stats_json(stats: &Stats, frames: u64) -> serde_json::Value {
    let shape = |v: Vec<f64>| -> serde_json::Value {
        v.iter().map(|x| serde_json::json!([[x / 255.0]])).collect()
    };
    serde_json::json!({
        "min": shape(stats.min()),
        "max": shape(stats.max()),
        "mean": shape(stats.mean()),
        "std": shape(stats.std()),
        "count": [frames],
    })
}
