//! The wgpu half of the renderer engine study (issue 19): the very triangles `dexfly-render`
//! draws (its `Scene`, tessellated by the same code, and its cameras and looks), drawn by wgpu
//! offscreen into a 224² render target with a depth buffer, flat Lambert + ambient as ours,
//! and read back to the CPU every frame (RGB bytes and metric depth, what an export needs).
//! Our software renderer runs on the same scenes in the same process, so that the ratio means
//! something on a noisy shared machine.
//!
//! Modes: `flat` (three vertices a triangle, lit per vertex) and `indexed` (shared corners,
//! lit per pixel from screen derivatives), each one frame a submission and 8; `no_triangles`
//! (clear, copy, readback: the per-frame floor).
//!
//! Left out on the wgpu side: the table's and background's procedural textures (plain colours
//! instead) and supersampling. Run it through `scripts/bench-wgpu.sh` (LP_NUM_THREADS per run;
//! see README.md here); by hand:
//! `cargo run --release -- [--passes N] [--out DIR]`, one JSON object a task on stdout.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dexfly_core::{Look, Pose, Task, Trajectory};
use dexfly_render::{Camera, CameraCatalog, Frame, Looks, Material, RenderOptions, Scene, render};
use nalgebra::{Isometry3, Matrix4, Vector3};
use sha2::{Digest, Sha256};
use wgpu::util::DeviceExt;

const SHADER: &str = r#"
struct Globals {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    to_light: vec4<f32>,
    // rgb: light colour x intensity (linear), w: ambient share
    light: vec4<f32>,
    eye: vec4<f32>,
};
struct Part {
    model: mat4x4<f32>,
    color: vec4<f32>,
};
@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var<storage, read> parts: array<Part>;

struct VOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) color: vec3<f32>,
    @location(1) z: f32,
};

@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) part: u32) -> VOut {
    let m = parts[part].model;
    let w = m * vec4<f32>(p, 1.0);
    let nw = (m * vec4<f32>(n, 0.0)).xyz;
    let lambert = max(dot(nw, g.to_light.xyz), 0.0);
    let a = g.light.w;
    var o: VOut;
    o.pos = g.view_proj * w;
    o.color = parts[part].color.rgb * g.light.rgb * ((1.0 - a) * lambert + a);
    o.z = (g.view * w).z;
    return o;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) depth: f32,
};

@fragment
fn fs(i: VOut) -> FOut {
    var o: FOut;
    o.color = vec4<f32>(i.color, 1.0);
    o.depth = i.z;
    return o;
}

// Indexed: each part's distinct corners once (as our renderer keeps them), the face normal
// from the world position's screen derivatives, turned toward the eye (back faces are culled).
struct IOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) albedo: vec3<f32>,
    @location(1) world: vec3<f32>,
    @location(2) z: f32,
};

@vertex
fn vs_indexed(@location(0) p: vec3<f32>, @location(1) part: u32) -> IOut {
    let w = parts[part].model * vec4<f32>(p, 1.0);
    var o: IOut;
    o.pos = g.view_proj * w;
    o.albedo = parts[part].color.rgb;
    o.world = w.xyz;
    o.z = (g.view * w).z;
    return o;
}

@fragment
fn fs_indexed(i: IOut) -> FOut {
    var n = normalize(cross(dpdx(i.world), dpdy(i.world)));
    if dot(n, g.eye.xyz - i.world) < 0.0 {
        n = -n;
    }
    let lambert = max(dot(n, g.to_light.xyz), 0.0);
    let a = g.light.w;
    var o: FOut;
    o.color = vec4<f32>(i.albedo * g.light.rgb * ((1.0 - a) * lambert + a), 1.0);
    o.depth = i.z;
    return o;
}
"#;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    pos: [f32; 3],
    normal: [f32; 3],
    part: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [f32; 16],
    view: [f32; 16],
    to_light: [f32; 4],
    light: [f32; 4],
    eye: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Corner {
    pos: [f32; 3],
    part: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PartData {
    model: [f32; 16],
    color: [f32; 4],
}

/// Row pitch of a readback buffer: copies need multiples of 256 bytes.
fn padded(width: u32, bytes_per_texel: u32) -> u32 {
    (width * bytes_per_texel).div_ceil(256) * 256
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let passes: usize = value("--passes").map_or(3, |v| v.parse().expect("--passes N"));
    let out = value("--out").map(PathBuf::from);
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir).expect("create --out");
    }
    let gpu = Gpu::new();
    let cams = CameraCatalog::bundled();
    let looks = Looks::bundled();
    let size = cams.image_size;
    for task in Task::ALL {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../../assets/seeds")
            .join(format!("{}.mcap", task.as_str()));
        let traj = dexfly_dataset::read_trajectory(&path).expect("read the bundled seed");
        let scene = Scene::new(&traj.meta.scene, &traj.meta.frame_names).expect("scene");
        let env = traj.meta.scenario.env_id;
        let name = cams.names(task)[0];
        let cam = cams.camera(task, name, env, size).expect("camera");
        let look = *looks.get(env).expect("look");
        let report = study(
            &gpu,
            &traj,
            &scene,
            &look,
            &cam,
            passes,
            out.as_deref(),
            task,
        );
        println!(
            "{}",
            serde_json::json!({
                "task": task.as_str(),
                "camera": name,
                "env": env.0,
                "size": size,
                "steps": traj.steps.len(),
                "triangles": scene.triangles(),
                "adapter": gpu.adapter,
                "backend": gpu.backend,
                "lp_num_threads": std::env::var("LP_NUM_THREADS").ok(),
                "llvmpipe_threads_seen": gpu.llvmpipe_threads,
                "wgpu": report.wgpu,
                "software": report.software,
                "wgpu_sha256": report.wgpu_hash,
                "wgpu_passes_identical": report.passes_identical,
                "agreement": report.agreement,
            })
        );
    }
}

/// Wall and CPU seconds of the best pass.
#[derive(Debug, Clone, Copy)]
struct Timing {
    wall_s: f64,
    cpu_s: f64,
}

impl Timing {
    fn json(&self, frames: usize) -> serde_json::Value {
        serde_json::json!({
            "frames_per_s": frames as f64 / self.wall_s,
            "frames_per_cpu_s": frames as f64 / self.cpu_s,
            "cores_busy": self.cpu_s / self.wall_s,
        })
    }
}

/// CPU time of every thread of this process (ns precision, scheduler accounting).
fn cpu_seconds() -> f64 {
    let mut ns = 0u64;
    if let Ok(dir) = std::fs::read_dir("/proc/self/task") {
        for t in dir.flatten() {
            if let Ok(s) = std::fs::read_to_string(t.path().join("schedstat")) {
                ns += s
                    .split_whitespace()
                    .next()
                    .and_then(|v| v.parse::<u64>().ok())
                    .unwrap_or(0);
            }
        }
    }
    ns as f64 * 1e-9
}

/// Threads of this process whose name says llvmpipe started them (its rasterizer pool).
fn llvmpipe_threads() -> usize {
    std::fs::read_dir("/proc/self/task")
        .map(|d| {
            d.flatten()
                .filter(|t| {
                    std::fs::read_to_string(t.path().join("comm"))
                        .is_ok_and(|c| c.starts_with("llvmpipe"))
                })
                .count()
        })
        .unwrap_or(0)
}

struct Report {
    wgpu: serde_json::Value,
    software: serde_json::Value,
    wgpu_hash: String,
    passes_identical: bool,
    agreement: serde_json::Value,
}

/// Timing of one pass of `frames` over every step of `traj`, `batch` steps a call, and the
/// hash of the frames' bytes.
fn time_pass(
    traj: &Trajectory,
    batch: usize,
    mut frames: impl FnMut(&[&[Pose]]) -> Vec<Frame>,
) -> (Timing, String) {
    let steps: Vec<&[Pose]> = traj.steps.iter().map(|s| s.frames.as_slice()).collect();
    let mut out = Vec::with_capacity(steps.len());
    let (t0, c0) = (Instant::now(), cpu_seconds());
    for chunk in steps.chunks(batch) {
        out.extend(frames(chunk));
    }
    let timing = Timing {
        wall_s: t0.elapsed().as_secs_f64(),
        cpu_s: cpu_seconds() - c0,
    };
    // Hashed outside the timing.
    let mut h = Sha256::new();
    for f in &out {
        h.update(&f.rgb);
        h.update(bytemuck::cast_slice(&f.depth));
    }
    (timing, hex::encode(h.finalize()))
}

/// Frames in flight per submission in the batched wgpu mode.
const BATCH: usize = 8;

#[allow(clippy::too_many_arguments)]
fn study(
    gpu: &Gpu,
    traj: &Trajectory,
    scene: &Scene,
    look: &Look,
    cam: &Camera,
    passes: usize,
    out: Option<&Path>,
    task: Task,
) -> Report {
    let target = gpu.scene(scene, look, cam, BATCH);
    // The same target drawing no triangles: clear, copy and readback alone.
    let mut empty = gpu.scene(scene, look, cam, 1);
    empty.vertex_count = 0;
    let opts = RenderOptions::default();
    let soft = |steps: &[&[Pose]]| {
        steps
            .iter()
            .map(|f| render(scene, f, look, cam, &opts).expect("render"))
            .collect::<Vec<_>>()
    };
    let flat = |steps: &[&[Pose]]| target.draw_batch(gpu, scene, steps, Mode::Flat);
    let indexed = |steps: &[&[Pose]]| target.draw_batch(gpu, scene, steps, Mode::Indexed);
    let bare = |steps: &[&[Pose]]| empty.draw_batch(gpu, scene, steps, Mode::Flat);
    // Warm every mode (shader compilation, memos), then take turns so that load hits all alike.
    let first = [traj.steps[0].frames.as_slice()];
    soft(&first);
    flat(&first);
    indexed(&first);
    bare(&first);
    let mut best: [Option<Timing>; 6] = [None; 6];
    let (mut flat_hashes, mut indexed_hashes) = (Vec::new(), Vec::new());
    for _ in 0..passes {
        let runs = [
            time_pass(traj, 1, soft),
            time_pass(traj, 1, flat),
            time_pass(traj, BATCH, flat),
            time_pass(traj, 1, indexed),
            time_pass(traj, BATCH, indexed),
            time_pass(traj, 1, bare),
        ];
        for (b, (t, _)) in best.iter_mut().zip(&runs) {
            if b.is_none_or(|b| t.wall_s < b.wall_s) {
                *b = Some(*t);
            }
        }
        flat_hashes.extend([runs[1].1.clone(), runs[2].1.clone()]);
        indexed_hashes.extend([runs[3].1.clone(), runs[4].1.clone()]);
    }
    // Closeness to ours on the same input: ours drawn with the textures wgpu leaves out.
    let plain = Look {
        table_texture: Default::default(),
        background_texture: Default::default(),
        ..*look
    };
    let n = traj.steps.len();
    let mut agreement = Vec::new();
    for k in [0, n / 2, n - 1] {
        let frames = traj.steps[k].frames.as_slice();
        let a = render(scene, frames, &plain, cam, &opts).expect("render");
        let b = target.draw(gpu, scene, frames, Mode::Flat);
        let c = target.draw(gpu, scene, frames, Mode::Indexed);
        agreement.push(serde_json::json!({
            "flat": compare(k, &a, &b),
            "indexed": compare(k, &a, &c),
        }));
        if let (Some(dir), 0) = (out, k) {
            let t = task.as_str();
            let ours = render(scene, frames, look, cam, &opts).expect("render");
            std::fs::write(dir.join(format!("{t}-software.png")), ours.png().unwrap()).unwrap();
            std::fs::write(
                dir.join(format!("{t}-software-plain.png")),
                a.png().unwrap(),
            )
            .unwrap();
            std::fs::write(dir.join(format!("{t}-wgpu.png")), b.png().unwrap()).unwrap();
            std::fs::write(dir.join(format!("{t}-wgpu-indexed.png")), c.png().unwrap()).unwrap();
        }
    }
    let [s, f1, f8, i1, i8, e] = best.map(|b| b.expect("passes > 0").json(n));
    let same = |h: &[String]| h.windows(2).all(|w| w[0] == w[1]);
    Report {
        software: s,
        wgpu: serde_json::json!({
            "flat": f1,
            "flat_batch_8": f8,
            "indexed": i1,
            "indexed_batch_8": i8,
            "no_triangles": e,
        }),
        passes_identical: same(&flat_hashes) && same(&indexed_hashes),
        wgpu_hash: format!("{} {}", flat_hashes[0], indexed_hashes[0]),
        agreement: serde_json::Value::Array(agreement),
    }
}

/// How close wgpu's frame is to ours: pixels hit by both / by one, depth and colour
/// differences.
fn compare(step: usize, a: &Frame, b: &Frame) -> serde_json::Value {
    let px = a.depth.len();
    let (mut both, mut one, mut depth_1mm, mut rgb_2) = (0usize, 0usize, 0usize, 0usize);
    let mut max_depth_diff = 0f32;
    for i in 0..px {
        let (da, db) = (a.depth[i], b.depth[i]);
        match (da > 0.0, db > 0.0) {
            (true, true) => {
                both += 1;
                let d = (da - db).abs();
                max_depth_diff = max_depth_diff.max(d);
                depth_1mm += usize::from(d <= 1e-3);
            }
            (false, false) => {}
            _ => one += 1,
        }
        let close = (0..3).all(|c| a.rgb[3 * i + c].abs_diff(b.rgb[3 * i + c]) <= 2);
        rgb_2 += usize::from(close);
    }
    serde_json::json!({
        "step": step,
        "hit_by_one_only_pct": 100.0 * one as f64 / px as f64,
        "depth_within_1mm_pct_of_common": 100.0 * depth_1mm as f64 / both.max(1) as f64,
        "rgb_within_2_levels_pct": 100.0 * rgb_2 as f64 / px as f64,
        "rgb_identical": a.rgb == b.rgb,
        "max_depth_diff_m": max_depth_diff,
    })
}

/// The device and the pipeline every scene shares.
struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    indexed: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    adapter: String,
    backend: String,
    llvmpipe_threads: usize,
}

const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_OUT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const ZBUF: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

impl Gpu {
    fn new() -> Gpu {
        // WGPU_BACKEND (vulkan, gl) and the other WGPU_* variables pick the backend.
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = [false, true]
            .into_iter()
            .find_map(|fallback| {
                pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::None,
                    force_fallback_adapter: fallback,
                    compatible_surface: None,
                    apply_limit_buckets: false,
                }))
                .map_err(|e| eprintln!("request_adapter (fallback {fallback}): {e}"))
                .ok()
            })
            .expect("no wgpu adapter (is mesa-vulkan-drivers installed? see README.md)");
        let info = adapter.get_info();
        eprintln!("adapter: {info:?}");
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: None,
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults(),
            ..Default::default()
        }))
        .expect("request_device");
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("flat"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: None,
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, wgpu::BufferBindingType::Storage { read_only: true }),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let make = |vs: &str, fs: &str, layout: wgpu::VertexBufferLayout| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("flat"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(layout)],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    // Outward-wound triangles facing the camera stay counter-clockwise in NDC
                    // (y up) through the projection below, which flips the image's y down.
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                // Reverse z (n / z): larger is nearer, as our 1/z buffer.
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: ZBUF,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(COLOR.into()), Some(DEPTH_OUT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pipeline = make(
            "vs",
            "fs",
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32],
            },
        );
        let indexed = make(
            "vs_indexed",
            "fs_indexed",
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Corner>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32],
            },
        );
        Gpu {
            device,
            queue,
            pipeline,
            indexed,
            layout,
            adapter: info.name.clone(),
            backend: format!("{:?}", info.backend),
            llvmpipe_threads: llvmpipe_threads(),
        }
    }

    /// A scene's vertices uploaded once, and `slots` sets of per-frame buffers, render targets
    /// and readback buffers (one frame a slot in flight per submission).
    fn scene(&self, scene: &Scene, look: &Look, cam: &Camera, slots: usize) -> Target {
        let d = &self.device;
        let lin = |c: &[f32]| Vector3::new(lin(c[0]), lin(c[1]), lin(c[2]));
        let table = lin(&look.table_color);
        let mut verts = Vec::new();
        let (mut corners, mut indices) = (Vec::new(), Vec::new());
        let mut colors = Vec::new();
        // World poses are irrelevant here: the vertices stay in each part's frame.
        let frames = vec![Pose::IDENTITY; scene.frame_names().len()];
        for (i, (part, _)) in scene.placed(&frames).expect("frames").enumerate() {
            let c = match part.material {
                Material::Solid => Vector3::from(part.color),
                Material::Table => table,
            };
            colors.push([c.x, c.y, c.z, 1.0]);
            let base = corners.len() as u32;
            corners.extend(part.verts.iter().map(|p| Corner {
                pos: [p.x, p.y, p.z],
                part: i as u32,
            }));
            indices.extend(part.tris.iter().flatten().map(|k| base + k));
            for (t, n) in part.tris.iter().zip(&part.normals) {
                for &k in t {
                    let p = part.verts[k as usize];
                    verts.push(Vertex {
                        pos: [p.x, p.y, p.z],
                        normal: [n.x, n.y, n.z],
                        part: i as u32,
                    });
                }
            }
        }
        let vertices = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let corners = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("corners"),
            contents: bytemuck::cast_slice(&corners),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_count = indices.len() as u32;
        let indices = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let a = look.ambient;
        let light = Vector3::from(look.lighting.color) * look.lighting.intensity;
        let bg = lin(&look.background_color).component_mul(&light) * (a + (1.0 - a) * 0.6);
        let dir = Vector3::from(look.lighting.direction);
        let to_light = -dir / dir.norm().max(1e-9);
        Target {
            vertex_count: verts.len() as u32,
            index_count,
            corners,
            indices,
            slots: (0..slots).map(|_| self.slot(cam, colors.len())).collect(),
            part_colors: colors,
            vertices,
            camera: cam.clone(),
            background: [f64::from(bg.x), f64::from(bg.y), f64::from(bg.z)],
            to_light: [to_light.x, to_light.y, to_light.z, 0.0],
            light: [light.x, light.y, light.z, a],
        }
    }

    fn slot(&self, cam: &Camera, parts: usize) -> Slot {
        let d = &self.device;
        let globals = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let parts = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("parts"),
            size: (std::mem::size_of::<PartData>() * parts.max(1)) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: parts.as_entire_binding(),
                },
            ],
        });
        let (w, h) = (cam.width, cam.height);
        let tex = |format, usage, label| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
                texture_binding_view_dimension: None,
            })
        };
        let target = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let color = tex(COLOR, target, "color");
        let depth = tex(DEPTH_OUT, target, "depth");
        let zbuf = tex(ZBUF, wgpu::TextureUsages::RENDER_ATTACHMENT, "zbuf");
        let readback = |bytes: u32, label| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: u64::from(padded(w, bytes) * h),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        Slot {
            globals,
            parts,
            bind,
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            zbuf_view: zbuf.create_view(&Default::default()),
            color,
            depth,
            rgba_buf: readback(4, "rgba readback"),
            depth_buf: readback(4, "depth readback"),
        }
    }
}

/// sRGB component → linear, as `dexfly-render` converts colours.
fn lin(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// How the triangles are fed.
#[derive(Debug, Clone, Copy)]
enum Mode {
    /// Three vertices a triangle, each with the face normal (lit per vertex, flat).
    Flat,
    /// Shared corners and an index buffer; lit per pixel from screen derivatives.
    Indexed,
}

/// A scene on the device.
struct Target {
    vertex_count: u32,
    index_count: u32,
    corners: wgpu::Buffer,
    indices: wgpu::Buffer,
    part_colors: Vec<[f32; 4]>,
    vertices: wgpu::Buffer,
    slots: Vec<Slot>,
    camera: Camera,
    background: [f64; 3],
    to_light: [f32; 4],
    light: [f32; 4],
}

/// What one frame in flight needs of its own.
struct Slot {
    globals: wgpu::Buffer,
    parts: wgpu::Buffer,
    bind: wgpu::BindGroup,
    color: wgpu::Texture,
    depth: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    zbuf_view: wgpu::TextureView,
    rgba_buf: wgpu::Buffer,
    depth_buf: wgpu::Buffer,
}

/// Camera frame (OpenCV: x right, y down, z forward) → clip space, reverse z without a far
/// plane: NDC z = near / z, so near maps to 1 and infinity to 0.
fn projection(cam: &Camera) -> Matrix4<f32> {
    let (w, h) = (cam.width as f32, cam.height as f32);
    Matrix4::new(
        2.0 * cam.fx / w,
        0.0,
        2.0 * cam.cx / w - 1.0,
        0.0,
        0.0,
        -2.0 * cam.fy / h,
        1.0 - 2.0 * cam.cy / h,
        0.0,
        0.0,
        0.0,
        0.0,
        cam.near,
        0.0,
        0.0,
        1.0,
        0.0,
    )
}

fn mat(m: &Matrix4<f32>) -> [f32; 16] {
    m.as_slice().try_into().expect("4x4")
}

impl Target {
    /// One frame at the step with frame poses `frames`, read back.
    fn draw(&self, gpu: &Gpu, scene: &Scene, frames: &[Pose], mode: Mode) -> Frame {
        self.draw_batch(gpu, scene, &[frames], mode)
            .pop()
            .expect("one frame")
    }

    /// One frame per entry of `steps` (at most one a slot), in one submission with one wait,
    /// each read back into a `Frame` (RGB, depth in metres, 0 where nothing was hit).
    fn draw_batch(&self, gpu: &Gpu, scene: &Scene, steps: &[&[Pose]], mode: Mode) -> Vec<Frame> {
        assert!(steps.len() <= self.slots.len(), "more frames than slots");
        let q = &gpu.queue;
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        let (w, h) = (self.camera.width, self.camera.height);
        for (slot, frames) in self.slots.iter().zip(steps) {
            let cam_world: Isometry3<f32> = self.camera.world_pose(
                &scene
                    .frame_pose(&self.camera.frame, frames)
                    .expect("camera frame"),
            );
            let view = cam_world.inverse().to_homogeneous();
            let globals = Globals {
                view_proj: mat(&(projection(&self.camera) * view)),
                view: mat(&view),
                to_light: self.to_light,
                light: self.light,
                eye: {
                    let e = cam_world.translation.vector;
                    [e.x, e.y, e.z, 1.0]
                },
            };
            let parts: Vec<PartData> = scene
                .placed(frames)
                .expect("frames")
                .zip(&self.part_colors)
                .map(|((_, iso), c)| PartData {
                    model: mat(&iso.to_homogeneous()),
                    color: *c,
                })
                .collect();
            q.write_buffer(&slot.globals, 0, bytemuck::bytes_of(&globals));
            q.write_buffer(&slot.parts, 0, bytemuck::cast_slice(&parts));
            {
                let clear = |c: wgpu::Color| wgpu::Operations {
                    load: wgpu::LoadOp::Clear(c),
                    store: wgpu::StoreOp::Store,
                };
                let [r, g, b] = self.background;
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: None,
                    color_attachments: &[
                        Some(wgpu::RenderPassColorAttachment {
                            view: &slot.color_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: clear(wgpu::Color { r, g, b, a: 1.0 }),
                        }),
                        Some(wgpu::RenderPassColorAttachment {
                            view: &slot.depth_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: clear(wgpu::Color::TRANSPARENT),
                        }),
                    ],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &slot.zbuf_view,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(0.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_bind_group(0, &slot.bind, &[]);
                match mode {
                    Mode::Flat => {
                        pass.set_pipeline(&gpu.pipeline);
                        pass.set_vertex_buffer(0, self.vertices.slice(..));
                        pass.draw(0..self.vertex_count, 0..1);
                    }
                    Mode::Indexed => {
                        pass.set_pipeline(&gpu.indexed);
                        pass.set_vertex_buffer(0, self.corners.slice(..));
                        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                        pass.draw_indexed(0..self.index_count, 0, 0..1);
                    }
                }
            }
            let extent = wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            };
            for (tex, buf) in [
                (&slot.color, &slot.rgba_buf),
                (&slot.depth, &slot.depth_buf),
            ] {
                enc.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture: tex,
                        mip_level: 0,
                        origin: wgpu::Origin3d::ZERO,
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer: buf,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(padded(w, 4)),
                            rows_per_image: Some(h),
                        },
                    },
                    extent,
                );
            }
        }
        q.submit([enc.finish()]);
        let used = &self.slots[..steps.len()];
        for slot in used {
            for buf in [&slot.rgba_buf, &slot.depth_buf] {
                buf.map_async(wgpu::MapMode::Read, .., |r| r.expect("map"));
            }
        }
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
        let pitch = padded(w, 4) as usize;
        let (wu, hu) = (w as usize, h as usize);
        used.iter()
            .map(|slot| {
                let mut rgb = Vec::with_capacity(wu * hu * 3);
                let mut depth = Vec::with_capacity(wu * hu);
                {
                    let bytes = slot.rgba_buf.get_mapped_range(..).expect("mapped");
                    for row in bytes.chunks_exact(pitch).take(hu) {
                        for px in row[..wu * 4].chunks_exact(4) {
                            rgb.extend_from_slice(&px[..3]);
                        }
                    }
                    let bytes = slot.depth_buf.get_mapped_range(..).expect("mapped");
                    for row in bytes.chunks_exact(pitch).take(hu) {
                        depth.extend(
                            row[..wu * 4]
                                .chunks_exact(4)
                                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                        );
                    }
                }
                slot.rgba_buf.unmap();
                slot.depth_buf.unmap();
                Frame {
                    width: w,
                    height: h,
                    rgb,
                    depth,
                }
            })
            .collect()
    }
}
